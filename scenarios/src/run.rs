//! Running a scene and writing what it gives: the runner, the outputs (series, summary, VTK,
//! outlines, plots), checkpoints, the run-time prediction, the suspension observables and the
//! run's errors.

pub mod cells;
pub mod checkpoint;
pub mod checkpoint_error;
pub mod describe;
pub mod loaded;
pub mod outdir;
pub mod outlines;
pub mod output;
pub mod plot;
pub mod predict;
pub mod protocol;
pub mod run_error;
pub mod runner;
pub mod session;
pub mod suspension;
pub mod vtk;
