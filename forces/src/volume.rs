//! `volume_uniform` and `volume_proportional`: the enclosed volume V held near V₀.
//!
//! ```text
//! uniform (per triangle, n̂ outward):  F_X = −k_v (V − V₀)/V₀ · S n̂ / 3     for X ∈ {A, B, C}
//!                                      E   = k_v (V − V₀)² / (2 V₀)         (exact gradient)
//! proportional (per node, m_i = W − x_i, W the node centroid):
//!                                      F_i = k_v (V − V₀) · m_i / Σ_j |m_j|²
//!                                      E   = k_v V₀ [((1+τ)³ − 1)/3 − ln(1+τ)],  1+τ = (V/V₀)^⅓
//!                                          = k_v V₀ (r − 1 − ln r)/3,  r = V/V₀
//! ```
//!
//! The uniform law is −∇E because Σ_{t∋i} S n̂/3 = ∂V/∂x_i on a closed fan; the paper prints it
//! without the ⅓, ESPResSo has it. The proportional law (the paper's extension) is force-free
//! and torque-free; its E is the work along the homothety about W. Parameter `kv`: energy per
//! volume (force / area). Both need a closed mesh.
//!
//! ```
//! use oif_core::{shapes, Mesh, RestShape, Surface, Vec3, ObjectQuantities, ForceContext, BuildContext, ModulusSpec};
//! use oif_forces::volume::VolumeUniform;
//! let (p0, t) = shapes::icosphere(2);
//! let (mesh, _) = Mesh::new(&p0, &t, Surface::Closed).unwrap();
//! let rest = RestShape::new(&mesh, &p0).unwrap();
//! let m = VolumeUniform { kv: 2.0 }.build(&BuildContext { object: "s", mesh: &mesh, rest: &rest }).unwrap();
//! let p: Vec<Vec3> = p0.iter().map(|x| x * 2f64.cbrt()).collect(); // V = 2 V0
//! let v = vec![Vec3::zeros(); p.len()];
//! let q = ObjectQuantities::compute(&mesh, &p, m.needs());
//! let ctx = ForceContext { mesh: &mesh, rest: &rest, positions: &p, velocities: &v, object: &q };
//! let v0 = rest.volume.unwrap();
//! assert!((m.energy(&ctx) - v0).abs() < 1e-12 * v0); // k_v V0² / (2 V0) = V0
//! ```

use crate::common::{non_negative, x_minus_ln1p};
use oif_core::ModulusFactory;
use oif_core::engine::frame::FrameX4;
use oif_core::engine::kernels::{self, LaneKernel};
#[cfg(test)]
use oif_core::engine::lanes;
use oif_core::engine::lanes::{F4, V4};
use oif_core::engine::{LaneChunk, Law, TriangleLanes};
use oif_core::mesh::Surface;
use oif_core::{
    BuildContext, ForceContext, FrameNeeds, Modulus, ModulusError, ModulusSpec, Needs, Triangle,
    TriangleFrame, Vec3, parallel,
};
use serde::Deserialize;

/// Parameters of `volume_uniform`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VolumeUniform {
    /// Volume stiffness k_v (energy / volume).
    pub kv: f64,
}

/// Parameters of `volume_proportional`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VolumeProportional {
    /// Volume stiffness k_v (energy / volume).
    pub kv: f64,
}

const UNIFORM: &str = "volume_uniform";
const PROPORTIONAL: &str = "volume_proportional";

inventory::submit! {
    ModulusFactory {
        name: UNIFORM,
        summary: "volume, per triangle: F_X = −kv ΔV/V0 · S n̂/3, E = kv ΔV²/(2 V0); parameter kv",
        parse: ModulusFactory::parse_spec::<VolumeUniform>,
    }
}

inventory::submit! {
    ModulusFactory {
        name: PROPORTIONAL,
        summary: "volume, per node: F_i = kv ΔV m_i/Σ|m_j|² towards the centroid; force- and torque-free; parameter kv",
        parse: ModulusFactory::parse_spec::<VolumeProportional>,
    }
}

fn closed(name: &'static str, ctx: &BuildContext<'_>) -> Result<f64, ModulusError> {
    match (ctx.mesh.surface(), ctx.rest.volume) {
        (Surface::Closed, Some(v0)) => Ok(v0),
        _ => Err(ModulusError::NeedsClosedMesh {
            modulus: name,
            why: "it acts on the enclosed volume",
        }),
    }
}

impl ModulusSpec for VolumeUniform {
    fn name(&self) -> &'static str {
        UNIFORM
    }
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Law, ModulusError> {
        let v0 = closed(UNIFORM, ctx)?;
        Ok(Law::triangle_lanes(VolumeUniformModulus {
            kv: non_negative(UNIFORM, "kv", self.kv)?,
            v0,
        }))
    }
}

impl ModulusSpec for VolumeProportional {
    fn name(&self) -> &'static str {
        PROPORTIONAL
    }
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Law, ModulusError> {
        let v0 = closed(PROPORTIONAL, ctx)?;
        Ok(Law::object(VolumeProportionalModulus {
            kv: non_negative(PROPORTIONAL, "kv", self.kv)?,
            v0,
        }))
    }
}

/// The built `volume_uniform` law of one object.
#[derive(Debug)]
pub struct VolumeUniformModulus {
    kv: f64,
    v0: f64,
}

/// One step's inputs of F_X = k · (B − A) × (C − A), k = −k_v (V − V₀)/V₀ / 6, and the
/// chunk's triangle frames, whose double-area vector it reads when other laws of its pass had
/// them computed ([`FrameX4::get`]; it asks for none itself).
struct Kernel<'a> {
    k: f64,
    frames: &'a [f64],
    first: usize,
}

impl LaneKernel<3> for Kernel<'_> {
    #[inline(always)]
    fn compute(&self, g: usize, x: &[V4; 3]) -> [V4; 3] {
        let n = FrameX4::get(self.frames, self.first, g, x, FrameNeeds::NORMAL).n;
        let f = n * F4::splat(self.k);
        [f, f, f]
    }
}

impl VolumeUniformModulus {
    /// −k_v (V − V₀)/V₀ / 6 at the current volume: S n̂ / 3 = (double-area vector) / 6.
    #[inline]
    fn k(&self, ctx: &ForceContext<'_>) -> f64 {
        -self.kv * (ctx.object.volume() - self.v0) / self.v0 / 6.0
    }
}

impl Triangle for VolumeUniformModulus {
    /// Minus the gradient of kv ΔV²/(2 V0): S n̂/3 is ∂V/∂X summed over the triangles.
    fn conservative(&self) -> bool {
        true
    }

    fn name(&self) -> &'static str {
        UNIFORM
    }
    fn needs(&self) -> Needs {
        Needs {
            volume: true,
            ..Needs::NONE
        }
    }
    /// Reads the double-area vector only, which every frame holds: it declares nothing.
    fn forces(
        &self,
        _i: usize,
        _x: [Vec3; 3],
        frame: &TriangleFrame,
        ctx: &ForceContext<'_>,
    ) -> [Vec3; 3] {
        let f = frame.n * self.k(ctx);
        [f, f, f]
    }
    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        let dv = ctx.object.volume() - self.v0;
        self.kv * dv * dv / (2.0 * self.v0)
    }
    fn node_stiffness(&self, ctx: &BuildContext<'_>) -> f64 {
        // ∂²E/∂x² ≈ k_v |∂V/∂x|² / V0 with |∂V/∂x| ≈ the node's share of area.
        let share = ctx.rest.area / ctx.mesh.nodes() as f64;
        self.kv * share * share / self.v0
    }
}

impl TriangleLanes for VolumeUniformModulus {
    fn add_lane_chunk(&self, ctx: &ForceContext<'_>, chunk: &LaneChunk<'_>, acc: &mut [f64]) {
        let kernel = Kernel {
            k: self.k(ctx),
            frames: chunk.frames,
            first: chunk.first_group,
        };
        kernels::add_lane_chunk(chunk, acc, &kernel);
    }
}

/// The built `volume_proportional` law of one object.
#[derive(Debug)]
pub struct VolumeProportionalModulus {
    kv: f64,
    v0: f64,
}

impl Modulus for VolumeProportionalModulus {
    /// Along m_i towards the centroid, not ∂V/∂x_i: no gradient (MODEL.md §2).
    fn conservative(&self) -> bool {
        false
    }

    fn name(&self) -> &'static str {
        PROPORTIONAL
    }
    fn needs(&self) -> Needs {
        Needs {
            volume: true,
            centroid: true,
            ..Needs::NONE
        }
    }
    fn add_forces(
        &mut self,
        ctx: &ForceContext<'_>,
        forces: &mut [Vec3],
    ) -> Result<(), ModulusError> {
        let x = ctx.positions;
        let w = ctx.object.centroid();
        let spread = parallel::sum(x.len(), |i| (w - x[i]).norm_squared());
        let k = self.kv * (ctx.object.volume() - self.v0) / spread;
        if !k.is_finite() {
            return Err(ModulusError::Degenerate {
                modulus: PROPORTIONAL,
                element: "node",
                index: 0,
            });
        }
        parallel::for_each_chunk_mut(forces, |c, chunk| {
            let xs = &x[c * parallel::CHUNK..][..chunk.len()];
            for (f, x) in chunk.iter_mut().zip(xs) {
                *f += (w - x) * k;
            }
        });
        Ok(())
    }
    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        let r = ctx.object.volume() / self.v0;
        self.kv * self.v0 * x_minus_ln1p(r - 1.0) / 3.0
    }
    fn node_stiffness(&self, ctx: &BuildContext<'_>) -> f64 {
        let share = ctx.rest.area / ctx.mesh.nodes() as f64;
        self.kv * share * share / self.v0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::{assert_lanes_match, test_body, with_context};

    #[test]
    fn lane_kernel_gives_the_scalar_bits() {
        let (mesh, rest, x, _) = test_body();
        let n = mesh.triangles().len() - 3; // a partial last lane group
        let tris = &mesh.triangles()[..n];
        let corners = lanes::index_table(&tris.iter().map(|t| t.0).collect::<Vec<_>>());
        let law = VolumeUniformModulus {
            kv: 0.8,
            v0: rest.volume.unwrap(),
        };
        with_context(&mesh, &rest, &x, &x, |ctx| {
            let scalar = |i: usize| {
                let [a, b, c] = tris[i].0;
                let (a, b, c) = (x[a], x[b], x[c]);
                law.forces(i, [a, b, c], &TriangleFrame::new(&a, &b, &c), ctx)
            };
            assert!(law.k(ctx) != 0.0);
            // Without a frame buffer (computing the double-area vector) and with one.
            let kernel = Kernel {
                k: law.k(ctx),
                frames: &[],
                first: 0,
            };
            assert_lanes_match(n, &corners, &x, &kernel, scalar);
            let frames = crate::common::test_frames(&corners, &x, FrameNeeds::NORMAL);
            let from_frames = Kernel {
                frames: &frames,
                ..kernel
            };
            assert_lanes_match(n, &corners, &x, &from_frames, scalar);
        });
    }
}
