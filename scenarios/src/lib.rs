//! # oif-scenarios
//!
//! Scenes in RON, mesh sources, observers, outputs and the `oif` command. The only crate that
//! does I/O.
//!
//! Data flows one way: a [`SceneSource`](scene::SceneSource) is parsed into the RON schema
//! ([`spec`]), validated by [`build`] into its parts, assembled into a
//! [`Simulation`](simulation::Simulation) with its [`Plan`](plan::Plan) and loaded as a
//! [`Scene`](loaded::Scene) with its run checks and outlines, and [`runner::run`] steps it
//! while the observers of [`output`] write the output contract.
//!
//! The modules sit in layers, one folder each, and a module names only modules of its own
//! layer or of the layers above it in this list (`tests/tests/scenarios_layers.rs` checks it;
//! `docs/ARCHITECTURE.md` draws it): [`schema`] → [`build`] → [`sim`] → [`analysis`] →
//! [`run`] → [`study`] → the `oif` binary. Each module is also re-exported here under its
//! own name (`crate::spec`, `oif_scenarios::runner`), the paths the code uses.

pub mod analysis;
pub mod build;
pub mod run;
pub mod schema;
pub mod sim;
pub mod study;

pub use analysis::{checks, stability};
pub use build::{analytic, fluid, memory, meshes, seeding, tritri};
pub use run::{
    cells, checkpoint, checkpoint_error, describe, loaded, outdir, outlines, output, plot, predict,
    protocol, run_error, runner, session, suspension, vtk,
};
pub use schema::{error, moduli, names, overrides, scene, spec, units};
pub use sim::{plan, simulation};
pub use study::{accuracy, studies, suspension_bench, sweep, vtk_bench};

pub use build::LoadOptions;
pub use error::{SceneError, Unstable};
pub use loaded::{Scene, load};
pub use run::run_error::RunError;
pub use scene::SceneSource;

use oif_forces as _;
