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
//! | [`params`] | [`FluidParams`], [`Boundary`] and their validation |
//! | [`report`] | [`LbReport`]: the conversion and stability figures (`oif check`) |
//! | [`force_field`] | the force field that spreading fills between steps |
//! | [`exchange`] | interpolation and spreading through any kernel, parallel and deterministic |
//! | [`solver`] | [`LbFluid`]: set-up, step, core's `Fluid` trait |
//! | [`snapshot`] | the fluid's state as core's `FluidSnapshot` (save, restore) |
//! | [`lattice_fluid`] | [`LatticeFluid`]: either precision behind one object-safe trait |
//! | [`observables`] | mass, momentum, velocity, profiles, fields for output |
//! | [`bench`](mod@bench) | the throughput benchmark behind `oif bench lb` |
//!
//! Public quantities are in physical units unless a name ends in `_lb`.

// NOTE: loops over directions q and components a index several arrays at once, as the
// formulas do; iterator chains would hide the correspondence.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod boundary;
pub mod collision;
pub mod exchange;
pub mod force_field;
pub mod forcing;
pub mod lattice;
pub mod lattice_fluid;
pub mod mrt;
pub mod observables;
pub mod params;
pub mod periodic;
pub mod real;
pub mod report;
pub mod shapes;
pub mod snapshot;
pub mod solver;
pub mod stream;
pub mod trt;
pub mod units;

pub use boundary::WallPlane;
pub use collision::{Collision, Rates};
pub use exchange::NodeVelocity;
pub use lattice_fluid::{LatticeFluid, new_fluid};
pub use observables::ProfilePoint;
pub use params::{Boundary, FluidParams};
pub use periodic::PeriodicShape;
pub use real::{Precision, Real, Scalar};
pub use report::LbReport;
pub use shapes::Shape;
pub use solver::LbFluid;
pub use units::{LbError, LbUnits};
