//! Throughput benchmark of a kernel's exchange with the fluid, for `oif bench coupling`.
//!
//! `nodes` points on a sphere of radius $N/4$ at the centre of a periodic $N^3$ box (spacing 1,
//! the points spread like a membrane's vertices by a golden-angle spiral), a fluid at rest in
//! f64. One timed step is one [`LbFluid::spread_with`] of a force on every point followed by
//! one [`LbFluid::interpolate_with`] at every point, the points shifted by 10⁻³ along each
//! axis every other step (so that each spread computes its stencils, as in a run where the
//! membrane moves, and the interpolation after it finds them made, as the carry of a step
//! does); the LB step itself is not run, so the
//! spread forces accumulate in the pending field (adding costs the same). Reported:
//! nanoseconds per node per step for each half and their sum, run on a worker of the current
//! rayon pool (`RAYON_NUM_THREADS` sets its size; the exchange is parallel over the points
//! when the batch is large, [`crate::lb::exchange::worth_parallel`]).
//!
//! ```
//! use oif_integrators::coupling::bench;
//! let r = bench::run("peskin4", 100, 16, 2).unwrap();
//! assert_eq!(r.kernel, "peskin4");
//! assert!(r.ns_per_node_step > 0.0);
//! assert!(bench::run("gauss", 100, 16, 2).is_err());
//! ```

use std::time::Instant;

use oif_core::Vec3;

use super::kernels::{Kernel, KernelChoice, KernelVisitor, UnknownKernel};
use crate::lb::{FluidParams, LbError, LbFluid};

/// What one benchmark run measured.
#[derive(Debug, Clone, PartialEq)]
pub struct CouplingBenchReport {
    /// Kernel name, one of [`KernelChoice::ALL`]'s.
    pub kernel: &'static str,
    /// Points exchanged per step.
    pub nodes: usize,
    /// Edge of the cubic box, nodes.
    pub size: usize,
    /// Timed steps.
    pub steps: usize,
    /// Spreading, ns per point per step.
    pub spread_ns: f64,
    /// Interpolation, ns per point per step.
    pub interpolate_ns: f64,
    /// Their sum, ns per point per step.
    pub ns_per_node_step: f64,
}

impl std::fmt::Display for CouplingBenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "oif coupling {} nodes={} N={}: {:.1} ns/node/step (spread {:.1}, interpolate {:.1})",
            self.kernel,
            self.nodes,
            self.size,
            self.ns_per_node_step,
            self.spread_ns,
            self.interpolate_ns
        )
    }
}

/// Why the benchmark did not run.
#[derive(Debug, thiserror::Error)]
pub enum CouplingBenchError {
    /// The kernel name is none of [`KernelChoice::ALL`]'s.
    #[error(transparent)]
    UnknownKernel(#[from] UnknownKernel),
    /// The box is too small for the sphere (`size` < 8) or there are no nodes or steps.
    #[error(
        "--nodes, --steps must be ≥ 1 and --size ≥ 8 (got nodes {nodes}, size {size}, steps {steps})"
    )]
    Size {
        /// Points requested.
        nodes: usize,
        /// Box edge requested.
        size: usize,
        /// Steps requested.
        steps: usize,
    },
    /// The fluid could not be built.
    #[error(transparent)]
    Fluid(#[from] LbError),
}

/// Runs the benchmark of the kernel named `kernel` (`trilinear`, `roma3` or `peskin4`).
pub fn run(
    kernel: &str,
    nodes: usize,
    size: usize,
    steps: usize,
) -> Result<CouplingBenchReport, CouplingBenchError> {
    if nodes == 0 || steps == 0 || size < 8 {
        return Err(CouplingBenchError::Size { nodes, size, steps });
    }
    let choice: KernelChoice = kernel.parse()?;
    // NOTE: on a worker of the current pool, as a scene's step runs (`Simulation::step`), so
    // that the parallel regions are not handed from the calling thread to the pool.
    rayon::scope(|_| {
        choice.visit(Run {
            name: choice.name(),
            nodes,
            size,
            steps,
        })
    })
}

struct Run {
    name: &'static str,
    nodes: usize,
    size: usize,
    steps: usize,
}

impl KernelVisitor for Run {
    type Output = Result<CouplingBenchReport, CouplingBenchError>;

    fn visit<K: Kernel + Copy + Send + Sync>(self, kernel: K) -> Self::Output {
        run_kernel(kernel, self.name, self.nodes, self.size, self.steps)
    }
}

fn run_kernel<K: Kernel + Copy>(
    kernel: K,
    name: &'static str,
    nodes: usize,
    size: usize,
    steps: usize,
) -> Result<CouplingBenchReport, CouplingBenchError> {
    let mut fluid = LbFluid::<f64>::new(FluidParams::new([size; 3], 1.0, 1.0, 1.0, 1.0 / 6.0))?;
    let c = size as f64 / 2.0;
    let r = size as f64 / 4.0;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let points: Vec<Vec3> = (0..nodes)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / nodes as f64;
            let rho = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            Vec3::new(c + r * rho * phi.cos(), c + r * rho * phi.sin(), c + r * z)
        })
        .collect();
    let forces: Vec<Vec3> = points
        .iter()
        .map(|p| (p - Vec3::new(c, c, c)) * 1e-6)
        .collect();
    let mut out = vec![Vec3::zeros(); nodes];
    // one untimed round touches the force field and warms the caches
    fluid.spread_with(kernel, &points, &forces);
    fluid.interpolate_with(kernel, &points, &mut out);
    // the points move between steps, as a membrane's do, by a small shift alternately on and
    // off: each step's spread makes new stencils, its interpolation reads them again
    let shifted: Vec<Vec3> = points.iter().map(|p| p + Vec3::repeat(1e-3)).collect();
    let (mut spread, mut interp) = (0.0, 0.0);
    for step in 0..steps {
        let points = if step % 2 == 0 { &shifted } else { &points };
        let t0 = Instant::now();
        fluid.spread_with(kernel, points, &forces);
        let t1 = Instant::now();
        fluid.interpolate_with(kernel, points, &mut out);
        let t2 = Instant::now();
        spread += (t1 - t0).as_secs_f64();
        interp += (t2 - t1).as_secs_f64();
    }
    std::hint::black_box(&out);
    let per = 1e9 / (nodes * steps) as f64;
    Ok(CouplingBenchReport {
        kernel: name,
        nodes,
        size,
        steps,
        spread_ns: spread * per,
        interpolate_ns: interp * per,
        ns_per_node_step: (spread + interp) * per,
    })
}
