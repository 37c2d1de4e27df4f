//! `node_force`: the same constant external force on every node of the object.
//!
//! ```text
//! F_i = f                                  for every node i
//! E   = −f · Σ_i (x_i − x_i,rest)          (so F_i = −∂E/∂x_i exactly)
//! ```
//!
//! Parameter `f = (fx, fy, fz)`: a force (mass · length / time², scene units) per node; the
//! object receives N f in total, with N its number of nodes. It is not a membrane modulus but
//! the load of a drag experiment: a capsule pulled through a fluid by a known force, as
//! ESPResSo's `ext_force` on the particles of an object does (each particle's constant external
//! force, `espressomd.particle_data.ParticleHandle.ext_force`), used for the Stokes-drag
//! validation of `docs/COUPLING.md`. The energy is the potential of the uniform force field
//! measured from the rest shape; the law is not force-free (it is the point) and stores no
//! stiffness.
//!
//! ```
//! use oif_core::{shapes, Mesh, RestShape, Surface, Vec3, ObjectQuantities, ForceContext, BuildContext, ModulusSpec, Needs};
//! use oif_forces::node_force::NodeForce;
//! let (p0, t) = shapes::icosphere(1);
//! let (mesh, _) = Mesh::new(&p0, &t, Surface::Closed).unwrap();
//! let rest = RestShape::new(&mesh, &p0).unwrap();
//! let mut law = NodeForce { f: (0.0, 0.0, 2.0) }
//!     .build(&BuildContext { object: "s", mesh: &mesh, rest: &rest })
//!     .unwrap();
//! // every node moved by 0.5 along z: E = −2 · 0.5 · 42 nodes = −42
//! let p: Vec<Vec3> = p0.iter().map(|x| x + Vec3::new(0.0, 0.0, 0.5)).collect();
//! let v = vec![Vec3::zeros(); p.len()];
//! let q = ObjectQuantities::compute(&mesh, &p, Needs::NONE);
//! let ctx = ForceContext { mesh: &mesh, rest: &rest, positions: &p, velocities: &v, object: &q };
//! assert_eq!(p.len(), 42);
//! assert!((law.energy(&ctx) + 42.0).abs() < 1e-12);
//! ```

use oif_core::ModulusFactory;
use oif_core::engine::Law;
use oif_core::{BuildContext, ForceContext, Modulus, ModulusError, ModulusSpec, Vec3, parallel};
use serde::Deserialize;

/// Parameters of `node_force`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeForce {
    /// The force on each node, (fx, fy, fz) in scene units.
    pub f: (f64, f64, f64),
}

const NAME: &str = "node_force";

inventory::submit! {
    ModulusFactory {
        name: NAME,
        summary: "constant external force on every node: F_i = f, E = −f·Σ(x_i − x_i,rest); parameter f: (fx, fy, fz)",
        parse: ModulusFactory::parse_spec::<NodeForce>,
    }
}

impl ModulusSpec for NodeForce {
    fn name(&self) -> &'static str {
        NAME
    }
    fn build(&self, _ctx: &BuildContext<'_>) -> Result<Law, ModulusError> {
        let (fx, fy, fz) = self.f;
        for (parameter, value) in [("f.0 (fx)", fx), ("f.1 (fy)", fy), ("f.2 (fz)", fz)] {
            if !value.is_finite() {
                return Err(ModulusError::Parameter {
                    modulus: NAME,
                    parameter,
                    value,
                    expected: "must be finite; hint: f is a force per node in scene units",
                });
            }
        }
        Ok(Law::object(NodeForceModulus {
            f: Vec3::new(fx, fy, fz),
        }))
    }
}

/// The built `node_force` law of one object.
#[derive(Debug)]
pub struct NodeForceModulus {
    f: Vec3,
}

impl NodeForceModulus {
    /// The force on each node.
    pub fn force(&self) -> Vec3 {
        self.f
    }
}

impl Modulus for NodeForceModulus {
    /// A constant force: minus the gradient of its energy −f·Σ(x − x_rest), no stiffness.
    fn conservative(&self) -> bool {
        true
    }

    fn name(&self) -> &'static str {
        NAME
    }
    fn add_forces(
        &mut self,
        _ctx: &ForceContext<'_>,
        forces: &mut [Vec3],
    ) -> Result<(), ModulusError> {
        let f = self.f;
        parallel::for_each_chunk_mut(forces, |_, chunk| {
            for x in chunk {
                *x += f;
            }
        });
        Ok(())
    }
    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        let (x, x0) = (ctx.positions, &ctx.rest.positions);
        -parallel::sum(x.len(), |i| self.f.dot(&(x[i] - x0[i])))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::{test_body, with_context};

    fn built(f: (f64, f64, f64)) -> Result<Law, ModulusError> {
        let (mesh, rest, _, _) = test_body();
        NodeForce { f }.build(&BuildContext {
            object: "t",
            mesh: &mesh,
            rest: &rest,
        })
    }

    #[test]
    fn non_finite_components_are_refused_by_name() {
        for (f, which) in [
            ((f64::NAN, 0.0, 0.0), "f.0 (fx)"),
            ((0.0, f64::INFINITY, 0.0), "f.1 (fy)"),
            ((0.0, 0.0, f64::NEG_INFINITY), "f.2 (fz)"),
        ] {
            match built(f) {
                Err(ModulusError::Parameter {
                    modulus, parameter, ..
                }) => {
                    assert_eq!((modulus, parameter), (NAME, which));
                }
                other => panic!("{f:?}: expected a parameter error, got {other:?}"),
            }
        }
        assert!(built((0.0, -1e300, 3.0)).is_ok());
    }

    #[test]
    fn forces_are_minus_the_energy_gradient_and_sum_to_n_f() {
        let (mesh, rest, x, v) = test_body();
        let f = Vec3::new(0.25, -1.5, 0.75);
        let mut law = NodeForceModulus { f };
        let mut forces = vec![Vec3::new(1.0, 2.0, 3.0); x.len()];
        with_context(&mesh, &rest, &x, &v, |ctx| {
            law.add_forces(ctx, &mut forces).unwrap()
        });
        // Added, not overwritten (dyadic values: the sums are exact).
        assert!(forces.iter().all(|g| *g == Vec3::new(1.25, 0.5, 3.75)));
        let mut only = vec![Vec3::zeros(); x.len()];
        with_context(&mesh, &rest, &x, &v, |ctx| {
            law.add_forces(ctx, &mut only).unwrap()
        });
        let total: Vec3 = only.iter().sum();
        assert!((total - f * x.len() as f64).norm() < 1e-12 * x.len() as f64);
        // Central differences of E: exact for a linear energy up to rounding.
        let h = 1e-4;
        let energy = |y: &[Vec3]| with_context(&mesh, &rest, y, &v, |ctx| law.energy(ctx));
        for i in [0, 5, 17, 300, x.len() - 1] {
            for c in 0..3 {
                let (mut up, mut down) = (x.clone(), x.clone());
                up[i][c] += h;
                down[i][c] -= h;
                let g = -(energy(&up) - energy(&down)) / (2.0 * h);
                assert!(
                    (g - only[i][c]).abs() < 1e-8,
                    "node {i} component {c}: −∂E/∂x = {g} vs F = {}",
                    only[i][c]
                );
            }
        }
        // At rest the energy is zero.
        assert_eq!(
            with_context(&mesh, &rest, &rest.positions, &v, |ctx| law.energy(ctx)),
            0.0
        );
    }
}
