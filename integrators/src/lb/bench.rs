//! Throughput benchmark of the fused stream–collide, behind `oif bench lb`.
//!
//! A periodic $N^3$ box, TRT with $\tau^+ = 1/1.8$ (the relaxation rate lbmpy's peer benchmark
//! uses), no force, is stepped `steps` times on a rayon pool of `threads` threads after two
//! warm-up steps. Reported: million lattice updates per second
//! $\text{MLUPS} = N^3 \cdot \text{steps} / t / 10^6$, the bytes held per node (populations
//! and flags) and the bytes a node update moves ($2\cdot19\cdot$ `size_of::<T>()`), whose
//! product with the MLUPS is the achieved memory bandwidth.
//!
//! ```
//! use oif_integrators::lb::{bench, Precision};
//! let r = bench::run(8, Precision::F32, 1, 2).unwrap();
//! assert_eq!(r.traffic_per_cell, 152);
//! assert!(r.mlups > 0.0);
//! ```

use std::time::Instant;

use super::collision::Collision;
use super::lattice::Q;
use super::params::FluidParams;
use super::real::{Precision, Real};
use super::solver::LbFluid;
use super::units::LbError;

/// What one benchmark run measured.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchReport {
    /// Edge of the cubic box, nodes.
    pub size: usize,
    /// Storage precision.
    pub precision: Precision,
    /// Threads in the rayon pool.
    pub threads: usize,
    /// Timed steps.
    pub steps: usize,
    /// Wall time of the timed steps, seconds.
    pub seconds: f64,
    /// Million lattice-node updates per second.
    pub mlups: f64,
    /// Bytes held in memory per node.
    pub bytes_per_cell: usize,
    /// Bytes moved per node update (populations read and written once).
    pub traffic_per_cell: usize,
    /// `mlups * traffic_per_cell` in GB/s.
    pub bandwidth_gbs: f64,
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "oif lb trt {} N={} threads={}: {:.2} MLUPS ({:.1} GB/s at {} B/update, {} B/cell held)",
            self.precision,
            self.size,
            self.threads,
            self.mlups,
            self.bandwidth_gbs,
            self.traffic_per_cell,
            self.bytes_per_cell
        )
    }
}

fn run_typed<T: Real>(size: usize, steps: usize) -> Result<(f64, usize), LbError> {
    let tau_plus = 1.0 / 1.8;
    let nu = (tau_plus - 0.5) / 3.0;
    let params =
        FluidParams::new([size; 3], 1.0, 1.0, 1.0, nu).with_collision(Collision::default());
    let mut fluid = LbFluid::<T>::new(params)?;
    // a gentle shear wave so that the kernel works on non-trivial data
    let k = 2.0 * std::f64::consts::PI / size as f64;
    fluid.initialize_with(|x| (1.0, oif_core::Vec3::new(0.01 * (k * x[1]).sin(), 0.0, 0.0)));
    fluid.run(2)?;
    let t0 = Instant::now();
    fluid.run(steps)?;
    let secs = t0.elapsed().as_secs_f64();
    let held = Q * std::mem::size_of::<T>() + 1;
    Ok((secs, held))
}

/// Runs the benchmark on a fresh pool of `threads` threads.
pub fn run(
    size: usize,
    precision: Precision,
    threads: usize,
    steps: usize,
) -> Result<BenchReport, LbError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| LbError::ThreadPool(e.to_string()))?;
    let (seconds, bytes_per_cell) = pool.install(|| match precision {
        Precision::F64 => run_typed::<f64>(size, steps),
        Precision::F32 => run_typed::<f32>(size, steps),
    })?;
    let traffic_per_cell = 2 * Q * precision.bytes();
    let mlups = (size * size * size * steps) as f64 / seconds / 1e6;
    Ok(BenchReport {
        size,
        precision,
        threads,
        steps,
        seconds,
        mlups,
        bytes_per_cell,
        traffic_per_cell,
        bandwidth_gbs: mlups * traffic_per_cell as f64 / 1e3,
    })
}
