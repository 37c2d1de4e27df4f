//! `friction(gamma: γ)`: ESPResSo's point coupling of object-in-fluid (MODEL §5). The nodes are
//! massive particles moved by the integrator; each feels the drag
//!
//! ```text
//! F_i = γ (u(X_i) − V_i)
//! ```
//!
//! with u trilinearly interpolated from the 8 surrounding nodes and V_i the node's velocity at
//! force time (velocity Verlet's half-step velocity, as in ESPResSo). The fluid velocity read
//! is ESPResSo's: the stored populations' Σ f c / ρ, which after an LB step is the velocity of
//! that step plus half of its force (MODEL §5: "the velocity it stores, and that the coupling
//! reads next, includes ½ of the force spread before the step"; ESPResSo 4.x `node_u` is
//! `modes[1..3] / density`), not the immersed boundary's (Σ f c + F/2)/ρ, which adds the last
//! force once more. The difference is of the order of one step's force and matters for
//! stability: adding it feeds the fluid's reaction back into the drag within the step, and
//! ESPResSo's object-in-fluid sample (`espresso/motivation-4.2`, γ = 1.5, 10.8 nodes per unit
//! area) blew up at step 28 with it and runs without it, and the fluid receives −F_i · share spread onto the same 8 nodes with the same
//! weights, so momentum passes exactly from the nodes to the fluid. ESPResSo's order:
//! velocity Verlet's first half → forces (membrane, walls, then this drag, spreading −F) →
//! second half → LB step.
//!
//! Choosing γ (mass / time). A point particle's effective friction with the fluid is lower
//! than the bare γ because the particle drags the fluid along: 1/Γ_eff = 1/γ + 1/(g η a) with
//! g ≈ 25, η the dynamic viscosity and a the grid spacing (Ahlrichs & Dünweg 1999). The
//! object-in-fluid group calibrates γ so that a cell's drag matches the continuum (Stokes) drag,
//! and finds γ ∝ √S / N_nodes for a cell of surface S meshed with N_nodes nodes (Bušík,
//! Slavík & Cimrák 2018): refining the mesh at fixed γ adds friction. Stability of the drag
//! alone: a node of mass m relaxes to the fluid velocity at the rate γ/m, and the explicit step
//! is non-oscillatory for γ·dt/m < 1 and unstable beyond 2; `oif check` prints γ·dt/m.
//!
//! Pinned nodes feel and spread the drag but do not move (the integrator keeps them).
//!
//! ```
//! use oif_integrators::coupling::{Friction, Coupling, Nodes};
//! use oif_integrators::lb::{FluidParams, Precision, new_fluid};
//! use oif_core::Vec3;
//! let mut c = Friction::new(2.0);
//! let mut fluid = new_fluid(FluidParams::new([8, 8, 8], 1.0, 1.0, 1.0, 0.1), Precision::F64).unwrap();
//! fluid.initialize_with(&|_| (1.0, Vec3::new(0.01, 0.0, 0.0)));
//! let x = [Vec3::new(2.3, 4.1, 5.7)];
//! let v = [Vec3::new(0.0, 0.02, 0.0)];
//! let mut f = [Vec3::zeros()];
//! c.exchange(fluid.as_mut(), Nodes { positions: &x, velocities: &v, forces: &mut f, pinned: &[false] }, 1.0);
//! assert!((f[0] - Vec3::new(0.02, -0.04, 0.0)).norm() < 1e-15);
//! // the fluid received the opposite force
//! fluid.step().unwrap();
//! assert!((fluid.applied_force() + f[0]).norm() < 1e-15);
//! ```

use super::registry::{CouplingError, CouplingFactory, CouplingSpec};
use super::scheme::{Coupling, Nodes};
use crate::lb::{LatticeFluid, NodeVelocity};

/// The parameters.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionSpec {
    /// The friction coefficient γ (mass / time).
    pub gamma: f64,
}

impl CouplingSpec for FrictionSpec {
    fn name(&self) -> &'static str {
        "friction"
    }

    fn build(&self) -> Result<Box<dyn Coupling>, CouplingError> {
        if !(self.gamma.is_finite() && self.gamma > 0.0) {
            return Err(CouplingError {
                scheme: "friction",
                what: format!(
                    "`gamma` must be finite and > 0, found {}; hint: ESPResSo's object-in-fluid samples use γ of order 1 in their units (see docs/SCENES.md on choosing γ)",
                    self.gamma
                ),
            });
        }
        Ok(Box::new(Friction::new(self.gamma)))
    }
}

inventory::submit! {
    CouplingFactory {
        name: "friction",
        summary: "massive nodes feel the drag F = gamma (u(x) − v) of the trilinearly interpolated fluid velocity; the fluid gets −F at the same 8 nodes",
        parse: CouplingFactory::parse_spec::<FrictionSpec>,
    }
}

/// The scheme.
#[derive(Debug, Clone)]
pub struct Friction {
    gamma: f64,
}

impl Friction {
    /// The scheme with friction coefficient `gamma`.
    pub fn new(gamma: f64) -> Self {
        Self { gamma }
    }
}

impl Coupling for Friction {
    fn name(&self) -> &'static str {
        "friction"
    }

    fn label(&self) -> String {
        format!("friction(gamma: {})", self.gamma)
    }

    fn carries_nodes(&self) -> bool {
        false
    }

    fn friction(&self) -> Option<f64> {
        Some(self.gamma)
    }

    fn reads_forces(&self) -> bool {
        false
    }

    fn exchange(&mut self, fluid: &mut dyn LatticeFluid, nodes: Nodes<'_>, share: f64) {
        // One call, one trilinear stencil per node for the interpolation of u and the spread
        // of −F (the bits of the two passes: `LbFluid::interpolate_and_spread`).
        let (gamma, velocities, forces) = (self.gamma, nodes.velocities, nodes.forces);
        // the law below zips the slices: one check per call instead of a silent truncation
        assert!(
            velocities.len() == nodes.positions.len() && forces.len() == nodes.positions.len(),
            "friction exchange: {} positions, {} velocities, {} forces",
            nodes.positions.len(),
            velocities.len(),
            forces.len()
        );
        fluid.interpolate_and_spread(NodeVelocity::Populations, nodes.positions, &mut |u, out| {
            for (((o, u), v), f) in out.iter_mut().zip(u).zip(velocities).zip(forces.iter_mut()) {
                let drag = (u - v) * gamma;
                *f += drag;
                *o = -drag * share;
            }
        });
    }
}
