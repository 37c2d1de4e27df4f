//! The [`Coupling`] trait: how a scheme exchanges momentum between membrane nodes and a lattice
//! fluid within one step, in two halves that the simulation's plan places.
//!
//! - [`Coupling::exchange`] runs after the membrane forces of the step are known. A scheme
//!   adds the fluid's force on each node to the node forces (friction's drag) and spreads the
//!   force each node exerts on the fluid into the fluid's pending force field (immersed
//!   boundary: the membrane force; friction: minus the drag).
//! - [`Coupling::carry`] runs after the fluid step, for schemes whose nodes are massless and
//!   move with the fluid ([`Coupling::carries_nodes`]): each node gets the interpolated
//!   velocity and moves by it.
//!
//! Both read the fluid's half-force velocity $u = (\sum_i f_i c_i + F/2)/\rho$, the velocity
//! `LatticeFluid::interpolate_by` returns. When the membrane takes `every` steps per LB step,
//! each exchange spreads `share` = 1/`every` of its force, so that the momentum the fluid
//! receives over one LB step equals the impulse the nodes received over the same time
//! (force × `dt` summed over the membrane steps = force × `tau`).
//!
//! All nodes of all objects cross the trait in one batch (one dynamic call per half per step);
//! positions, velocities and forces are in scene units.

use crate::lb::LatticeFluid;
use oif_core::Vec3;

/// The nodes a coupling exchanges with: every node of every object, in the particle store's
/// order.
#[derive(Debug)]
pub struct Nodes<'a> {
    /// Positions.
    pub positions: &'a [Vec3],
    /// Velocities (for the integrators' schemes, the half-step velocity after the drift).
    pub velocities: &'a [Vec3],
    /// Forces of the step so far; a scheme adds the fluid's force on the node.
    pub forces: &'a mut [Vec3],
    /// Nodes held in place.
    pub pinned: &'a [bool],
}

/// A fluid–membrane coupling scheme (MODEL §5).
pub trait Coupling: Send + Sync + std::fmt::Debug {
    /// The registered name, e.g. `"immersed_boundary"`.
    fn name(&self) -> &'static str;
    /// The scheme with its parameters as a scene writes it, e.g.
    /// `immersed_boundary(kernel: roma3)`.
    fn label(&self) -> String;
    /// Whether the nodes are massless and carried by the fluid ([`Coupling::carry`]), instead of
    /// being moved by the particle integrator.
    fn carries_nodes(&self) -> bool;
    /// The friction coefficient γ (mass / time) between a node and the fluid, for schemes
    /// that couple through a drag.
    fn friction(&self) -> Option<f64> {
        None
    }
    /// Whether [`Coupling::exchange`] reads the forces it is handed, rather than only adding
    /// to them. A scheme that does not (friction: its drag depends on positions, velocities
    /// and the fluid alone) may run at the same time as the step's force effects, into a
    /// buffer of forces that starts at −0 and is added to theirs afterwards, which gives the
    /// bits of adding in place. The default is the safe answer: it reads them.
    fn reads_forces(&self) -> bool {
        true
    }
    /// The force half of the step: adds the fluid's force on each node to `nodes.forces` and
    /// spreads `share` times each node's force on the fluid.
    fn exchange(&mut self, fluid: &mut dyn LatticeFluid, nodes: Nodes<'_>, share: f64);
    /// The motion half, for schemes that carry the nodes: every free node takes the fluid
    /// velocity interpolated at its position and moves by it for `dt`; pinned nodes keep their
    /// place with zero velocity. The default does nothing.
    fn carry(
        &mut self,
        fluid: &dyn LatticeFluid,
        positions: &mut [Vec3],
        velocities: &mut [Vec3],
        pinned: &[bool],
        dt: f64,
    ) {
        let _ = (fluid, positions, velocities, pinned, dt);
    }
}
