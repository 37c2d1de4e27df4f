//! `local_area_uniform` and `local_area_proportional`: each triangle's area held near its rest
//! area S₀.
//!
//! With S the current area, T the centroid, m_X = T − X, t_X = |m_X|, w_X = m_X / t_X for each
//! vertex X ∈ {A, B, C}, and τ = √(S/S₀) − 1, φ(τ) = τ + τ²/2 − ln(1 + τ):
//!
//! ```text
//! uniform (Dupin et al. 2007):   F_X = k_al (S − S₀)/√S · w_X
//!                                E   = k_al (t_A0 + t_B0 + t_C0) √S₀ φ(τ),  t_X0 = t_X/(1 + τ)
//! proportional (the paper):      F_X = k_al (S − S₀) · m_X / (t_A² + t_B² + t_C²)
//!                                E   = k_al S₀ φ(τ)
//! ```
//!
//! Neither law is the gradient of an energy; E is the work the force does along the homothety
//! of the triangle about its centroid from the rest area to the current one (`MODEL.md` §2).
//! The paper prints k_al S₀ (τ² + τ³/3)/(1 + τ) for the proportional law: that is a
//! third-order expansion of the same integral; φ is exact.
//!
//! The proportional law is force-free and torque-free per triangle (Σ m_X = 0, m_X ∥ X − T),
//! so a triangle relaxes through similar triangles. The uniform law is neither: its three unit
//! vectors do not cancel unless the triangle is equilateral, and it drifts an object's
//! centroid. Strain softening of the proportional law on an equilateral triangle scaled by
//! (1 + τ): |F_X| = ⅓ k_al (S₀/t₀)(2 + τ)τ/(1 + τ).
//!
//! Parameter `kal`: force per length in scene units. Source: Jančigová & Cimrák, Int. J. Numer.
//! Meth. Biomed. Eng. (2016).
//!
//! ```
//! use oif_core::{shapes, Mesh, RestShape, Surface, Vec3, ObjectQuantities, Needs, ForceContext, BuildContext, ModulusSpec};
//! use oif_forces::local_area::LocalAreaProportional;
//! let (p0, t) = shapes::unit_triangle();
//! let (mesh, _) = Mesh::new(&p0, &t, Surface::Open).unwrap();
//! let rest = RestShape::new(&mesh, &p0).unwrap();
//! let mut m = LocalAreaProportional { kal: 1.0 }
//!     .build(&BuildContext { object: "tri", mesh: &mesh, rest: &rest }).unwrap();
//! let c = (p0[0] + p0[1] + p0[2]) / 3.0;
//! let p: Vec<Vec3> = p0.iter().map(|x| c + (x - c) * 2.0).collect(); // τ = 1
//! let v = vec![Vec3::zeros(); 3];
//! let q = ObjectQuantities::compute(&mesh, &p, Needs::NONE);
//! let ctx = ForceContext { mesh: &mesh, rest: &rest, positions: &p, velocities: &v, object: &q };
//! let mut f = vec![Vec3::zeros(); 3];
//! m.add_forces(&ctx, &mut f).unwrap();
//! // ⅓ kal (S0/t0)(2+τ)τ/(1+τ) with S0 = √3/4, t0 = 1/√3: ¾ · 3/2 · ⅓ = 0.375
//! assert!((f[0].norm() - 0.375).abs() < 1e-12);
//! ```

use crate::common::{PROPORTIONAL_FRAME, non_negative, phi};
use oif_core::ModulusFactory;
use oif_core::engine::frame::FrameX4;
use oif_core::engine::kernels::{self, LaneKernel};
use oif_core::engine::lanes::{self, V4};
use oif_core::engine::{LaneChunk, Law, TriangleLanes};
use oif_core::{
    BuildContext, ForceContext, FrameNeeds, ModulusError, ModulusSpec, Triangle, TriangleFrame,
    Vec3, geometry,
};
use serde::Deserialize;

/// Parameters of `local_area_uniform`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalAreaUniform {
    /// Local area stiffness k_al (force / length).
    pub kal: f64,
}

/// Parameters of `local_area_proportional`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalAreaProportional {
    /// Local area stiffness k_al (force / length).
    pub kal: f64,
}

const UNIFORM: &str = "local_area_uniform";
const PROPORTIONAL: &str = "local_area_proportional";

inventory::submit! {
    ModulusFactory {
        name: UNIFORM,
        summary: "local area, Dupin allocation: F_X = kal (S−S0)/√S · w_X; parameter kal",
        parse: ModulusFactory::parse_spec::<LocalAreaUniform>,
    }
}

inventory::submit! {
    ModulusFactory {
        name: PROPORTIONAL,
        summary: "local area, proportional allocation: F_X = kal (S−S0) m_X / Σt²; force- and torque-free; parameter kal",
        parse: ModulusFactory::parse_spec::<LocalAreaProportional>,
    }
}

/// Which allocation a local area law uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Allocation {
    Uniform,
    Proportional,
}

impl ModulusSpec for LocalAreaUniform {
    fn name(&self) -> &'static str {
        UNIFORM
    }
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Law, ModulusError> {
        LocalAreaModulus::boxed(Allocation::Uniform, self.kal, ctx)
    }
}

impl ModulusSpec for LocalAreaProportional {
    fn name(&self) -> &'static str {
        PROPORTIONAL
    }
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Law, ModulusError> {
        LocalAreaModulus::boxed(Allocation::Proportional, self.kal, ctx)
    }
}

/// A built local area law of one object.
#[derive(Debug)]
pub struct LocalAreaModulus {
    allocation: Allocation,
    kal: f64,
}

/// One step's inputs of a local area law, and the chunk's triangle frames
/// ([`oif_core::frame`]; group `g` at `g − first`).
#[derive(Clone, Copy)]
struct Kernel<'a> {
    s0: &'a [f64],
    kal: f64,
    frames: &'a [f64],
    first: usize,
}

/// The frame quantities of `local_area_uniform`.
const UNIFORM_FRAME: FrameNeeds = FrameNeeds {
    area: true,
    lengths: true,
    ..FrameNeeds::NORMAL
};

/// F_X = k_al (S − S₀)/√S · w_X.
struct Uniform<'a>(Kernel<'a>);

/// F_X = k_al (S − S₀) · m_X / (t_A² + t_B² + t_C²).
struct Proportional<'a>(Kernel<'a>);

impl LaneKernel<3> for Uniform<'_> {
    #[inline(always)]
    fn compute(&self, g: usize, x: &[V4; 3]) -> [V4; 3] {
        let Kernel {
            s0,
            kal,
            frames,
            first,
        } = self.0;
        let f = FrameX4::get(frames, first, g, x, UNIFORM_FRAME);
        let (s, [ma, mb, mc], [la, lb, lc]) = (f.s, f.m, f.t);
        // NOTE: one division for the four reciprocals √S⁻¹, t_A⁻¹, t_B⁻¹, t_C⁻¹.
        let q = (s - lanes::load(s0, g)) * kal / (s.sqrt() * la * lb * lc);
        [ma * (q * lb * lc), mb * (q * la * lc), mc * (q * la * lb)]
    }
}

impl LaneKernel<3> for Proportional<'_> {
    #[inline(always)]
    fn compute(&self, g: usize, x: &[V4; 3]) -> [V4; 3] {
        let Kernel {
            s0,
            kal,
            frames,
            first,
        } = self.0;
        let f = FrameX4::get(frames, first, g, x, PROPORTIONAL_FRAME);
        let [ma, mb, mc] = f.m;
        let k = (f.s - lanes::load(s0, g)) * kal * f.inv_spread;
        [ma * k, mb * k, mc * k]
    }
}

impl LocalAreaModulus {
    fn boxed(
        allocation: Allocation,
        kal: f64,
        _ctx: &BuildContext<'_>,
    ) -> Result<Law, ModulusError> {
        let name = match allocation {
            Allocation::Uniform => UNIFORM,
            Allocation::Proportional => PROPORTIONAL,
        };
        Ok(Law::triangle_lanes(LocalAreaModulus {
            allocation,
            kal: non_negative(name, "kal", kal)?,
        }))
    }
}

impl Triangle for LocalAreaModulus {
    /// Neither allocation is a gradient: w_X and m_X are not ∂S/∂X (MODEL.md §2).
    fn conservative(&self) -> bool {
        false
    }

    fn name(&self) -> &'static str {
        match self.allocation {
            Allocation::Uniform => UNIFORM,
            Allocation::Proportional => PROPORTIONAL,
        }
    }

    fn frame(&self) -> FrameNeeds {
        match self.allocation {
            Allocation::Uniform => UNIFORM_FRAME,
            Allocation::Proportional => PROPORTIONAL_FRAME,
        }
    }

    fn forces(
        &self,
        i: usize,
        _x: [Vec3; 3],
        f: &TriangleFrame,
        ctx: &ForceContext<'_>,
    ) -> [Vec3; 3] {
        let (s0, kal) = (ctx.rest.triangle_areas[i], self.kal);
        match self.allocation {
            Allocation::Uniform => {
                let (s, [ma, mb, mc], [la, lb, lc]) = (f.s, f.m, f.t);
                let q = (s - s0) * kal / (s.sqrt() * la * lb * lc);
                [ma * (q * lb * lc), mb * (q * la * lc), mc * (q * la * lb)]
            }
            Allocation::Proportional => {
                let [ma, mb, mc] = f.m;
                let k = (f.s - s0) * kal * f.inv_spread;
                [ma * k, mb * k, mc * k]
            }
        }
    }

    fn element_energy(&self, i: usize, [a, b, c]: [Vec3; 3], ctx: &ForceContext<'_>) -> f64 {
        let s0 = &ctx.rest.triangle_areas;
        let s = geometry::area(&a, &b, &c);
        let tau = (s / s0[i]).sqrt() - 1.0;
        match self.allocation {
            Allocation::Proportional => self.kal * s0[i] * phi(tau),
            Allocation::Uniform => {
                let t = (a + b + c) / 3.0;
                let perimeter0 = ((t - a).norm() + (t - b).norm() + (t - c).norm()) / (1.0 + tau);
                self.kal * perimeter0 * s0[i].sqrt() * phi(tau)
            }
        }
    }

    fn node_stiffness(&self, ctx: &BuildContext<'_>) -> f64 {
        // dF/dx ≈ k_al · 2S/(Σt² · ...) ~ 2 k_al for a well-shaped triangle; a node shares it with
        // all its triangles.
        let inc = ctx.mesh.triangle_incidence();
        let deg = (0..inc.nodes()).map(|i| inc.of(i).len()).max().unwrap_or(0);
        2.0 * self.kal * deg as f64
    }
}

impl TriangleLanes for LocalAreaModulus {
    fn add_lane_chunk(&self, ctx: &ForceContext<'_>, chunk: &LaneChunk<'_>, acc: &mut [f64]) {
        let kernel = Kernel {
            s0: &ctx.rest.triangle_areas,
            kal: self.kal,
            frames: chunk.frames,
            first: chunk.first_group,
        };
        // NOTE: the allocation is matched once per chunk, outside the element loop.
        match self.allocation {
            Allocation::Uniform => {
                kernels::add_lane_chunk(chunk, acc, &Uniform(kernel));
            }
            Allocation::Proportional => {
                kernels::add_lane_chunk(chunk, acc, &Proportional(kernel));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::{assert_lanes_match, test_body, test_frames, with_context};

    #[test]
    fn lane_kernels_give_the_scalar_bits() {
        let (mesh, rest, x, _) = test_body();
        let n = mesh.triangles().len() - 2; // a partial last lane group
        let tris = &mesh.triangles()[..n];
        let corners = lanes::index_table(&tris.iter().map(|t| t.0).collect::<Vec<_>>());
        let law = |allocation| LocalAreaModulus {
            allocation,
            kal: 1.3,
        };
        let (uniform_law, proportional_law) =
            (law(Allocation::Uniform), law(Allocation::Proportional));
        with_context(&mesh, &rest, &x, &x, |ctx| {
            let scalar = |law: &LocalAreaModulus, i: usize| {
                let [a, b, c] = tris[i].0;
                let (a, b, c) = (x[a], x[b], x[c]);
                law.forces(i, [a, b, c], &TriangleFrame::new(&a, &b, &c), ctx)
            };
            for shared in [true, false] {
                // With a frame buffer, and without one (a single framed law in its pass
                // computes its own).
                let frames = test_frames(&corners, &x, UNIFORM_FRAME);
                let kernel = Kernel {
                    s0: &rest.triangle_areas,
                    kal: 1.3,
                    frames: if shared { &frames } else { &[] },
                    first: 0,
                };
                assert_lanes_match(n, &corners, &x, &Uniform(kernel), |i| {
                    scalar(&uniform_law, i)
                });
                let frames = test_frames(&corners, &x, PROPORTIONAL_FRAME);
                let kernel = Kernel {
                    frames: if shared { &frames } else { &[] },
                    ..kernel
                };
                assert_lanes_match(n, &corners, &x, &Proportional(kernel), |i| {
                    scalar(&proportional_law, i)
                });
            }
        });
    }
}
