//! # oif-scenarios
//!
//! Scenes in RON, mesh sources, observers, outputs and the `oif` command. The only crate that
//! does I/O.
//!
//! Data flows one way: a [`SceneSource`](scene::SceneSource) is parsed into the RON schema
//! ([`spec`]), validated by [`build`] into a [`Scene`](build::Scene) that owns a
//! [`Simulation`](simulation::Simulation) and its [`Plan`](plan::Plan), and [`runner::run`]
//! steps it while the observers of [`output`] write the output contract.

pub mod accuracy;
pub mod analytic;
pub mod build;
pub mod checkpoint;
pub mod checks;
pub mod error;
pub mod fluid;
pub mod memory;
pub mod meshes;
pub mod moduli;
pub mod names;
pub mod outdir;
pub mod outlines;
pub mod output;
pub mod overrides;
pub mod plan;
pub mod plot;
pub mod predict;
pub mod run_error;
pub mod runner;
pub mod scene;
pub mod seeding;
pub mod simulation;
pub mod spec;
pub mod stability;
pub mod studies;
pub mod suspension;
pub mod suspension_bench;
pub mod sweep;
pub mod tritri;
pub mod units;
pub mod vtk;
pub mod vtk_bench;

pub use build::{LoadOptions, Scene, load};
pub use error::{SceneError, Unstable};
pub use run_error::RunError;
pub use scene::SceneSource;

// NOTE: the moduli register through `inventory`; linking oif-forces here keeps them in every
// binary and test that uses this crate.
use oif_forces as _;
