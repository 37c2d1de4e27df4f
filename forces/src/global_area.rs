//! `global_area_uniform` and `global_area_proportional`: the object's total area S_g held near
//! its rest value S_g0.
//!
//! Per triangle, with S its current area, m_X = T − X, t_X = |m_X|, w_X = m_X / t_X and
//! ΔS_g = S_g − S_g0:
//!
//! ```text
//! uniform:       F_X = k_ag ΔS_g / S_g0 · w_X
//! proportional:  F_X = k_ag S ΔS_g / S_g0 · m_X / (t_A² + t_B² + t_C²)   (ESPResSo's weighting)
//! ```
//!
//! Energies are the work along the homothety of the whole object about its node centroid W,
//! with 1 + τ = √(S_g / S_g0):
//!
//! ```text
//! proportional:  E = k_ag ΔS_g² / (4 S_g0)
//! uniform:       E = k_ag Q₀ (τ² + τ³/3),  Q₀ = −Σ_triangles Σ_X w_X · (X − W) / (1 + τ)
//! ```
//!
//! (For the uniform law the three unit vectors of a triangle do not cancel, so the work depends
//! on where each triangle sits relative to W; Q₀ is that lever, ≈ the sum of all t_X0.) The
//! paper prints the proportional law as k_ag ΔS_g m_X / Σt² per triangle; weighting by the
//! triangle's own area S makes k_ag independent of the mesh density, as in ESPResSo. The
//! proportional law is force-free and torque-free. Parameter `kag`: force per length.
//!
//! ```
//! use oif_core::{shapes, Mesh, RestShape, Surface, Vec3, ObjectQuantities, Needs, ForceContext, BuildContext, ModulusSpec};
//! use oif_forces::global_area::GlobalAreaProportional;
//! let (p0, t) = shapes::icosphere(1);
//! let (mesh, _) = Mesh::new(&p0, &t, Surface::Closed).unwrap();
//! let rest = RestShape::new(&mesh, &p0).unwrap();
//! let m = GlobalAreaProportional { kag: 1.0 }
//!     .build(&BuildContext { object: "sphere", mesh: &mesh, rest: &rest }).unwrap();
//! let p: Vec<Vec3> = p0.iter().map(|x| x * 2.0).collect(); // S_g = 4 S_g0
//! let v = vec![Vec3::zeros(); p.len()];
//! let q = ObjectQuantities::compute(&mesh, &p, m.needs());
//! let ctx = ForceContext { mesh: &mesh, rest: &rest, positions: &p, velocities: &v, object: &q };
//! // k_ag (3 S_g0)² / (4 S_g0) = 9/4 S_g0
//! assert!((m.energy(&ctx) - 2.25 * rest.area).abs() < 1e-12 * rest.area);
//! ```

use crate::common::{PROPORTIONAL_FRAME, corners, non_negative};
use oif_core::ModulusFactory;
use oif_core::engine::frame::FrameX4;
use oif_core::engine::kernels::{self, LaneKernel};
#[cfg(test)]
use oif_core::engine::lanes;
use oif_core::engine::lanes::V4;
use oif_core::engine::{LaneChunk, Law, TriangleLanes};
use oif_core::{
    BuildContext, ForceContext, FrameNeeds, ModulusError, ModulusSpec, Needs, Triangle,
    TriangleFrame, Vec3, parallel,
};
use serde::Deserialize;

/// Parameters of `global_area_uniform`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GlobalAreaUniform {
    /// Global area stiffness k_ag (force / length).
    pub kag: f64,
}

/// Parameters of `global_area_proportional`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GlobalAreaProportional {
    /// Global area stiffness k_ag (force / length).
    pub kag: f64,
}

const UNIFORM: &str = "global_area_uniform";
const PROPORTIONAL: &str = "global_area_proportional";

inventory::submit! {
    ModulusFactory {
        name: UNIFORM,
        summary: "global area, uniform allocation: F_X = kag ΔSg/Sg0 · w_X; parameter kag",
        parse: ModulusFactory::parse_spec::<GlobalAreaUniform>,
    }
}

inventory::submit! {
    ModulusFactory {
        name: PROPORTIONAL,
        summary: "global area, proportional allocation: F_X = kag S ΔSg/Sg0 · m_X/Σt²; force- and torque-free; parameter kag",
        parse: ModulusFactory::parse_spec::<GlobalAreaProportional>,
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Allocation {
    Uniform,
    Proportional,
}

impl ModulusSpec for GlobalAreaUniform {
    fn name(&self) -> &'static str {
        UNIFORM
    }
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Law, ModulusError> {
        GlobalAreaModulus::boxed(Allocation::Uniform, self.kag, ctx)
    }
}

impl ModulusSpec for GlobalAreaProportional {
    fn name(&self) -> &'static str {
        PROPORTIONAL
    }
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Law, ModulusError> {
        GlobalAreaModulus::boxed(Allocation::Proportional, self.kag, ctx)
    }
}

/// A built global area law of one object.
#[derive(Debug)]
pub struct GlobalAreaModulus {
    allocation: Allocation,
    kag: f64,
}

/// One step's inputs of a global area law, `strain` = k_ag ΔS_g / S_g0, and the chunk's
/// triangle frames ([`oif_core::frame`]; group `g` at `g − first`).
#[derive(Clone, Copy)]
struct Kernel<'a> {
    strain: f64,
    frames: &'a [f64],
    first: usize,
}

/// The frame quantities of `global_area_uniform`.
const UNIFORM_FRAME: FrameNeeds = FrameNeeds {
    lengths: true,
    ..FrameNeeds::NORMAL
};

/// F_X = k_ag ΔS_g / S_g0 · w_X.
struct Uniform<'a>(Kernel<'a>);

/// F_X = k_ag S ΔS_g / S_g0 · m_X / (t_A² + t_B² + t_C²).
struct Proportional<'a>(Kernel<'a>);

impl LaneKernel<3> for Uniform<'_> {
    #[inline(always)]
    fn compute(&self, g: usize, x: &[V4; 3]) -> [V4; 3] {
        let Kernel {
            strain,
            frames,
            first,
        } = self.0;
        let f = FrameX4::get(frames, first, g, x, UNIFORM_FRAME);
        let ([ma, mb, mc], [la, lb, lc]) = (f.m, f.t);
        // NOTE: one division for the three reciprocals t_A⁻¹, t_B⁻¹, t_C⁻¹.
        let q = strain / (la * lb * lc);
        [ma * (q * lb * lc), mb * (q * la * lc), mc * (q * la * lb)]
    }
}

impl LaneKernel<3> for Proportional<'_> {
    #[inline(always)]
    fn compute(&self, g: usize, x: &[V4; 3]) -> [V4; 3] {
        let Kernel {
            strain,
            frames,
            first,
        } = self.0;
        let f = FrameX4::get(frames, first, g, x, PROPORTIONAL_FRAME);
        let [ma, mb, mc] = f.m;
        let k = f.s * strain * f.inv_spread;
        [ma * k, mb * k, mc * k]
    }
}

impl GlobalAreaModulus {
    fn boxed(
        allocation: Allocation,
        kag: f64,
        _ctx: &BuildContext<'_>,
    ) -> Result<Law, ModulusError> {
        let name = match allocation {
            Allocation::Uniform => UNIFORM,
            Allocation::Proportional => PROPORTIONAL,
        };
        Ok(Law::triangle_lanes(GlobalAreaModulus {
            allocation,
            kag: non_negative(name, "kag", kag)?,
        }))
    }
}

impl GlobalAreaModulus {
    /// k_ag ΔS_g / S_g0 at the current area.
    #[inline]
    fn strain(&self, ctx: &ForceContext<'_>) -> f64 {
        self.kag * (ctx.object.area() - ctx.rest.area) / ctx.rest.area
    }
}

impl Triangle for GlobalAreaModulus {
    /// Neither allocation is a gradient: w_X and m_X are not ∂S_g/∂X (MODEL.md §2).
    fn conservative(&self) -> bool {
        false
    }

    fn name(&self) -> &'static str {
        match self.allocation {
            Allocation::Uniform => UNIFORM,
            Allocation::Proportional => PROPORTIONAL,
        }
    }

    fn needs(&self) -> Needs {
        Needs {
            area: true,
            ..Needs::NONE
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
        _i: usize,
        _x: [Vec3; 3],
        f: &TriangleFrame,
        ctx: &ForceContext<'_>,
    ) -> [Vec3; 3] {
        let strain = self.strain(ctx);
        match self.allocation {
            Allocation::Uniform => {
                let ([ma, mb, mc], [la, lb, lc]) = (f.m, f.t);
                let q = strain / (la * lb * lc);
                [ma * (q * lb * lc), mb * (q * la * lc), mc * (q * la * lb)]
            }
            Allocation::Proportional => {
                let [ma, mb, mc] = f.m;
                let k = f.s * strain * f.inv_spread;
                [ma * k, mb * k, mc * k]
            }
        }
    }

    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        let (sg, sg0) = (ctx.object.area(), ctx.rest.area);
        match self.allocation {
            Allocation::Proportional => self.kag * (sg - sg0) * (sg - sg0) / (4.0 * sg0),
            Allocation::Uniform => {
                let tau = (sg / sg0).sqrt() - 1.0;
                let x = ctx.positions;
                // The centroid is needed for the energy only, so it is computed here rather than
                // declared as a per-step need.
                let w = parallel::sum_vec3(x.len(), |i| x[i]) / x.len() as f64;
                let tris = ctx.mesh.triangles();
                let lever = -parallel::sum(tris.len(), |i| {
                    let [a, b, c] = corners(&tris[i], x);
                    let t = (a + b + c) / 3.0;
                    [a, b, c]
                        .iter()
                        .map(|p| (t - p).normalize().dot(&(p - w)))
                        .sum::<f64>()
                });
                let q0 = lever / (1.0 + tau);
                self.kag * q0 * tau * tau * (1.0 + tau / 3.0)
            }
        }
    }

    fn node_stiffness(&self, ctx: &BuildContext<'_>) -> f64 {
        // dF_X/dx ≈ k_ag · (dS_g/dx) t / S_g0 ~ k_ag · (local area)/S_g0: small per node, but the
        // mode is global; bound it by k_ag.
        let _ = ctx;
        self.kag
    }
}

impl TriangleLanes for GlobalAreaModulus {
    fn add_lane_chunk(&self, ctx: &ForceContext<'_>, chunk: &LaneChunk<'_>, acc: &mut [f64]) {
        let kernel = Kernel {
            strain: self.strain(ctx),
            frames: chunk.frames,
            first: chunk.first_group,
        };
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
        let n = mesh.triangles().len() - 1; // a partial last lane group
        let tris = &mesh.triangles()[..n];
        let corners = lanes::index_table(&tris.iter().map(|t| t.0).collect::<Vec<_>>());
        let law = |allocation| GlobalAreaModulus {
            allocation,
            kag: 0.37,
        };
        let (uniform_law, proportional_law) =
            (law(Allocation::Uniform), law(Allocation::Proportional));
        with_context(&mesh, &rest, &x, &x, |ctx| {
            let scalar = |law: &GlobalAreaModulus, i: usize| {
                let [a, b, c] = tris[i].0;
                let (a, b, c) = (x[a], x[b], x[c]);
                law.forces(i, [a, b, c], &TriangleFrame::new(&a, &b, &c), ctx)
            };
            let strain = uniform_law.strain(ctx);
            assert!(strain != 0.0);
            for shared in [true, false] {
                // With a frame buffer, and without one (a single framed law in its pass
                // computes its own).
                let frames = test_frames(&corners, &x, UNIFORM_FRAME);
                let kernel = Kernel {
                    strain,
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
