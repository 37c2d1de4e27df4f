//! `bending`: dihedral-angle springs on every hinge.
//!
//! For the hinge with edge AB and wings C (triangle ABC) and D (triangle BAD), θ is the
//! dihedral angle in ESPResSo's convention (π flat, < π convex, > π concave, θ ∈ [0, 2π)) and
//! Δθ = wrap(θ − θ₀) ∈ (−π, π] so concave rest angles (red-cell dimples) are safe:
//!
//! ```text
//! E = ½ k_b Δθ²            (normalize: false, default)
//! E = ½ k_b Δθ² / θ₀       (normalize: true, the paper's k_b Δθ/θ₀ wing scaling)
//! F_X = −∂E/∂X = −k_b Δθ (/θ₀) ∇_X θ,  X ∈ {A, B, C, D}
//! ∇_C θ = n̂₁ |AB| / (2 S₁),  ∇_D θ = n̂₂ |AB| / (2 S₂),  edge ends balance by projection
//! ```
//!
//! The forces are the exact gradient of E: force-free and torque-free (ESPResSo since 2019).
//! Parameter `kb`: energy per radian² in scene units. Source: `MODEL.md` §2; Jančigová & Cimrák
//! (2016); ESPResSo's `oif_local_forces`.
//!
//! ```
//! use oif_core::{shapes, Mesh, RestShape, Surface, Vec3, ObjectQuantities, Needs, ForceContext, BuildContext, ModulusSpec};
//! use oif_forces::bending::Bending;
//! let (mut p, t) = shapes::tetrahedron();
//! let (mesh, _) = Mesh::new(&p, &t, Surface::Closed).unwrap();
//! let rest = RestShape::new(&mesh, &p).unwrap();
//! let m = Bending { kb: 1.0, normalize: false }
//!     .build(&BuildContext { object: "tet", mesh: &mesh, rest: &rest }).unwrap();
//! let v = vec![Vec3::zeros(); 4];
//! let q = ObjectQuantities::compute(&mesh, &p, Needs::NONE);
//! let ctx = ForceContext { mesh: &mesh, rest: &rest, positions: &p, velocities: &v, object: &q };
//! assert_eq!(m.energy(&ctx), 0.0); // at rest
//! ```

use crate::common::non_negative;
use oif_core::ModulusFactory;
use oif_core::engine::geometry::{dihedral_angle_and_gradient_x4, wrap_angle_x4};
use oif_core::engine::kernels::{self, LaneKernel};
use oif_core::engine::lanes::{self, F4, V4};
use oif_core::engine::{BondLanes, LaneChunk, Law};
use oif_core::geometry::{dihedral_angle, wrap_angle};
use oif_core::{Bond, BuildContext, ForceContext, ModulusError, ModulusSpec, Vec3};
use serde::Deserialize;

/// Parameters of `bending`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bending {
    /// Bending stiffness k_b (energy / rad²).
    pub kb: f64,
    /// Divide by the rest angle θ₀ (the paper's scaling). Default false (ESPResSo).
    #[serde(default)]
    pub normalize: bool,
}

const NAME: &str = "bending";

inventory::submit! {
    ModulusFactory {
        name: NAME,
        summary: "dihedral springs: E = ½ kb (θ−θ0)² [/θ0 with normalize: true], exact gradient; parameters kb, normalize",
        parse: ModulusFactory::parse_spec::<Bending>,
    }
}

impl ModulusSpec for Bending {
    fn name(&self) -> &'static str {
        NAME
    }
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Law, ModulusError> {
        let kb = non_negative(NAME, "kb", self.kb)?;
        let scale: Vec<f64> = if self.normalize {
            ctx.rest
                .hinge_angles
                .iter()
                .map(|&t0| {
                    if t0 > 1e-6 {
                        Ok(kb / t0)
                    } else {
                        Err(ModulusError::Parameter {
                            modulus: NAME,
                            parameter: "normalize",
                            value: t0,
                            expected: "needs every rest angle θ0 > 0 (a hinge is folded flat at rest); hint: use normalize: false",
                        })
                    }
                })
                .collect::<Result<_, _>>()?
        } else {
            Vec::new()
        };
        Ok(Law::hinge_lanes(BendingModulus { kb, scale }))
    }
}

/// The built `bending` law of one object.
#[derive(Debug)]
pub struct BendingModulus {
    kb: f64,
    /// k_b / θ₀ per hinge when normalized; empty otherwise.
    scale: Vec<f64>,
}

impl BendingModulus {
    #[inline]
    fn stiffness(&self, hinge: usize) -> f64 {
        if self.scale.is_empty() {
            self.kb
        } else {
            self.scale[hinge]
        }
    }
}

/// One step's inputs of the hinge force F_X = −k Δθ ∇_X θ.
struct Kernel<'a> {
    theta0: &'a [f64],
    kb: f64,
    scale: &'a [f64],
}

impl LaneKernel<4> for Kernel<'_> {
    #[inline(always)]
    fn compute(&self, g: usize, x: &[V4; 4]) -> [V4; 4] {
        let [a, b, c, d] = x;
        let (theta, grad) = dihedral_angle_and_gradient_x4(a, b, c, d);
        let delta = wrap_angle_x4(theta - lanes::load(self.theta0, g));
        let k = if self.scale.is_empty() {
            F4::splat(self.kb)
        } else {
            lanes::load(self.scale, g)
        };
        let s = -k * delta;
        [grad[0] * s, grad[1] * s, grad[2] * s, grad[3] * s]
    }
}

impl Bond<4> for BendingModulus {
    /// The exact gradient of ½ kb (θ−θ0)².
    fn conservative(&self) -> bool {
        true
    }

    fn name(&self) -> &'static str {
        NAME
    }

    fn forces(&self, i: usize, [a, b, c, d]: [Vec3; 4], ctx: &ForceContext<'_>) -> [Vec3; 4] {
        let (theta, g) = oif_core::geometry::dihedral_angle_and_gradient(&a, &b, &c, &d);
        let delta = wrap_angle(theta - ctx.rest.hinge_angles[i]);
        let s = -self.stiffness(i) * delta;
        [g[0] * s, g[1] * s, g[2] * s, g[3] * s]
    }

    fn element_energy(&self, i: usize, [a, b, c, d]: [Vec3; 4], ctx: &ForceContext<'_>) -> f64 {
        let delta = wrap_angle(dihedral_angle(&a, &b, &c, &d) - ctx.rest.hinge_angles[i]);
        0.5 * self.stiffness(i) * delta * delta
    }

    fn node_stiffness(&self, ctx: &BuildContext<'_>) -> f64 {
        // A wing displaced by δ along its normal turns the hinge by ≈ δ/h, h the wing's height
        // over the edge: stiffness ≈ k_b / h², summed over the hinges a node belongs to.
        let x = &ctx.rest.positions;
        let inc = ctx.mesh.hinge_incidence();
        let mut worst: f64 = 0.0;
        for node in 0..inc.nodes() {
            let mut k = 0.0;
            for &slot in inc.of(node) {
                let i = slot as usize / 4;
                let h = ctx.mesh.hinges()[i];
                let e = (x[h.b] - x[h.a]).norm();
                let s1 = oif_core::geometry::area(&x[h.a], &x[h.b], &x[h.c]);
                let height = 2.0 * s1 / e;
                k += self.stiffness(i) / (height * height);
            }
            worst = worst.max(k);
        }
        worst
    }
}

impl BondLanes<4> for BendingModulus {
    fn add_lane_chunk(&self, ctx: &ForceContext<'_>, chunk: &LaneChunk<'_>, acc: &mut [f64]) {
        let kernel = Kernel {
            theta0: &ctx.rest.hinge_angles,
            kb: self.kb,
            scale: &self.scale,
        };
        kernels::add_lane_chunk(chunk, acc, &kernel);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_kernel_gives_the_scalar_bits() {
        let (mesh, rest, x, _) = crate::common::test_body();
        let n = mesh.hinges().len() - 3; // a partial last lane group
        let scale: Vec<f64> = rest.hinge_angles.iter().map(|t| 1.0 / t).collect();
        let hinges = &mesh.hinges()[..n];
        let corners: Vec<[usize; 4]> = hinges.iter().map(|h| [h.a, h.b, h.c, h.d]).collect();
        let corners = lanes::index_table(&corners);
        for scale in [&[][..], &scale[..]] {
            let kernel = Kernel {
                theta0: &rest.hinge_angles,
                kb: 1.5,
                scale,
            };
            let law = BendingModulus {
                kb: 1.5,
                scale: scale.to_vec(),
            };
            crate::common::with_context(&mesh, &rest, &x, &x, |ctx| {
                crate::common::assert_lanes_match(n, &corners, &x, &kernel, |i| {
                    let h = hinges[i];
                    law.forces(i, [x[h.a], x[h.b], x[h.c], x[h.d]], ctx)
                })
            });
        }
    }
}
