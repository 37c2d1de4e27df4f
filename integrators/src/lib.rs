//! # oif-integrators
//!
//! Particle integrators, the lattice-Boltzmann fluid and the fluid couplings. Depends on
//! `oif-core` only, never on `oif-forces`.

pub mod coupling;
pub mod integrator;
pub mod langevin;
pub mod lb;
pub mod overdamped;
pub mod verlet;

pub use integrator::{
    Integrator, IntegratorError, IntegratorFactory, IntegratorSpec, IntegratorState, Scheme,
};
pub use langevin::Langevin;
pub use overdamped::Overdamped;
pub use verlet::Verlet;
