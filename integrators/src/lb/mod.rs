//! The D3Q19 lattice-Boltzmann fluid (MODEL §4).
//!
//! | file | what |
//! |---|---|
//! | [`lattice`] | velocities, weights, equilibrium |
//! | [`units`] | physical ↔ lattice conversions, [`LbError`] |
//! | [`shapes`] | boundary shapes |
//! | [`collision`] | BGK / TRT / MRT choice and rates |
//! | [`trt`] | the TRT (and BGK) collision kernel |
//! | [`mrt`] | the MRT collision |
//! | [`forcing`] | Guo forcing |
//! | [`stream`] | AA-pattern fused stream–collide (the only `unsafe`) |
//! | [`boundary`] | boundary flags, halfway bounce-back with moving walls |
//! | [`solver`] | [`LbFluid`]: set-up, step, core's `Fluid` trait |
//! | [`observables`] | mass, momentum, velocity, profiles, fields for output |
//! | [`bench`] | the throughput benchmark behind `oif bench lb` |
//!
//! Public quantities are in physical units unless a name ends in `_lb`.

// NOTE: loops over directions q and components a index several arrays at once, as the
// formulas do; iterator chains would hide the correspondence.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod boundary;
pub mod collision;
pub mod forcing;
pub mod lattice;
pub mod mrt;
pub mod observables;
pub mod real;
pub mod shapes;
pub mod solver;
pub mod stream;
pub mod trt;
pub mod units;

pub use boundary::WallPlane;
pub use collision::{Collision, Rates};
pub use observables::ProfilePoint;
pub use real::{Precision, Real, Scalar};
pub use shapes::Shape;
pub use solver::{Boundary, FluidParams, LbFluid, LbReport};
pub use units::{LbError, LbUnits};
