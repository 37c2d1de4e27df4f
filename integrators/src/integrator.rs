//! The [`Integrator`] trait every particle integrator implements.

use oif_core::Particles;
use std::fmt::Debug;

/// Moves particles over one time step in two halves around the force calculation.
///
/// A step is `drift` (with the forces of the current configuration, which the caller computed
/// at the end of the previous step), then the caller recomputes forces at the new positions,
/// then `kick`. After a step, `particles.forces` therefore always holds the forces of the
/// current positions. Pinned particles never move and keep zero velocity.
pub trait Integrator: Send + Sync + Debug {
    /// The integrator's name, as written in scenes (`overdamped`, `verlet`, `langevin`).
    fn name(&self) -> &'static str;

    /// First half: moves positions (and velocities) using the current forces.
    fn drift(&mut self, particles: &mut Particles, dt: f64);

    /// Second half: finishes the step with the forces of the new positions (and may add
    /// forces of its own, such as a thermostat's, into `particles.forces`).
    fn kick(&mut self, particles: &mut Particles, dt: f64);

    /// The largest stable time step for a node of mass `mass` held by a spring of stiffness
    /// `stiffness` (force per length), with a safety factor already applied.
    fn stable_dt(&self, stiffness: f64, mass: f64) -> f64;
}

/// Velocity Verlet's stability bound dt < 2/ω with ω = √(k/m), halved for safety.
pub(crate) fn verlet_stable_dt(stiffness: f64, mass: f64) -> f64 {
    if stiffness <= 0.0 {
        return f64::INFINITY;
    }
    (mass / stiffness).sqrt()
}
