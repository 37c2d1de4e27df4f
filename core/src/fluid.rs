//! Extension points for a fluid and for the scheme that couples membranes to it, so that the
//! lattice-Boltzmann solver and the coupling schemes are replaceable.
//!
//! Positions, velocities and forces cross these traits in scene units; an implementation
//! converts to its own (lattice) units inside.

use crate::Vec3;

/// Why a fluid step failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "fluid became unstable at step {step}, node {node:?}: {what}; hint: lower the time step or the driving force"
)]
pub struct FluidError {
    /// The fluid step at which it was detected.
    pub step: u64,
    /// Lattice node (i, j, k).
    pub node: [usize; 3],
    /// What was found (a NaN population, a non-positive density, ...).
    pub what: String,
}

/// A fluid that membranes can be immersed in.
pub trait Fluid: Send + Sync {
    /// Advances the fluid by one of its time steps with the forces spread so far, then clears
    /// the spread forces.
    fn step(&mut self) -> Result<(), FluidError>;
    /// The fluid velocity at `x`, interpolated.
    fn velocity_at(&self, x: &Vec3) -> Vec3;
    /// Spreads the point force `force` at `x` onto the fluid's force field.
    fn spread_force(&mut self, x: &Vec3, force: &Vec3);
    /// Whether `x` lies inside a solid boundary.
    fn is_solid(&self, x: &Vec3) -> bool;
}

/// A scheme that exchanges momentum between particles and a fluid.
pub trait Coupling: Send + Sync {
    /// Registered name of the scheme.
    fn name(&self) -> &'static str;
    /// Adds the fluid's force on each particle to `forces` and the reaction to the fluid.
    fn couple(
        &mut self,
        fluid: &mut dyn Fluid,
        positions: &[Vec3],
        velocities: &[Vec3],
        forces: &mut [Vec3],
    );
}
