//! Many runs: the studies, sweeps, accuracy studies and benches. The highest layer below the
//! binary.

pub mod accuracy;
pub mod studies;
pub mod suspension_bench;
pub mod sweep;
pub mod vtk_bench;
