//! `Friction::exchange` on the fluid of `espresso/motivation-4.2`: a 22 × 14 × 15 channel
//! (agrid 1, walls at y and z, the sample's three cylinders) and two 374-point spheres of
//! radius 3.9 where the sample's two cells sit, the points spread like mesh vertices (golden
//! spiral). Only the exchange is timed; an untimed LB step between calls alternates the AA
//! parities and lets the flow develop, as in the scene. The points do not move, so every call
//! after the first keeps every point's slots: in the scene, 213–255 of the 748 nodes entered
//! another cell per 1000 calls (`docs/perf-log/coupled-scenes.md`, "Slots kept across calls").
//!
//! `OIF_FRICTION_BENCH=STEPS` instead times STEPS exchanges and prints the median, min and
//! max ns per point (`cargo bench -p oif-integrators --bench friction`), the figure
//! `docs/PERFORMANCE.md` quotes beside the scene's coupling effect.

use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput};
use oif_core::Vec3;
use oif_integrators::coupling::{Coupling, Friction, Nodes};
use oif_integrators::lb::{
    Boundary, Collision, FluidParams, LatticeFluid, Precision, Shape, new_fluid,
};

fn channel() -> Box<dyn LatticeFluid> {
    let mut p = FluidParams::new([22, 14, 15], 1.0, 0.1, 1.0, 1.5);
    p.body_force_density = Vec3::new(0.002, 0.0, 0.0);
    p.collision = Collision::Trt { magic: 0.225 };
    let wall = |n: Vec3, d: f64| {
        Boundary::fixed(Shape::HalfSpace {
            normal: n,
            offset: d,
        })
    };
    p.boundaries = vec![
        wall(Vec3::new(0.0, 0.0, 1.0), 1.0),
        wall(Vec3::new(0.0, 0.0, -1.0), -14.0),
        wall(Vec3::new(0.0, 1.0, 0.0), 1.0),
        wall(Vec3::new(0.0, -1.0, 0.0), -13.0),
    ];
    for (x, y) in [(11.0, 2.0), (16.0, 8.0), (11.0, 12.0)] {
        p.boundaries.push(Boundary::fixed(Shape::Cylinder {
            center: Vec3::new(x, y, 7.5),
            axis: Vec3::new(0.0, 0.0, 1.0),
            radius: 2.0,
            length: 15.0,
        }));
    }
    new_fluid(p, Precision::F64).expect("valid benchmark fluid")
}

/// Two spheres of 374 points each.
fn points() -> Vec<Vec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut x = Vec::new();
    for c in [Vec3::new(9.0, 7.0, 4.5), Vec3::new(9.0, 7.0, 10.0)] {
        for i in 0..374 {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / 374.0;
            let r = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            x.push(c + Vec3::new(3.9 * r * phi.cos(), 3.9 * r * phi.sin(), 1.2 * z));
        }
    }
    x
}

struct Case {
    fluid: Box<dyn LatticeFluid>,
    coupling: Friction,
    x: Vec<Vec3>,
    v: Vec<Vec3>,
    f: Vec<Vec3>,
    pinned: Vec<bool>,
}

impl Case {
    fn new() -> Self {
        let x = points();
        let n = x.len();
        let mut fluid = channel();
        for _ in 0..50 {
            fluid.step().expect("stable");
        }
        Case {
            fluid,
            coupling: Friction::new(1.5),
            v: vec![Vec3::new(0.001, 0.0, 0.0); n],
            f: vec![Vec3::zeros(); n],
            pinned: vec![false; n],
            x,
        }
    }

    /// One timed exchange after an untimed LB step.
    fn exchange(&mut self) -> Duration {
        self.fluid.step().expect("stable");
        self.f.iter_mut().for_each(|f| *f = Vec3::zeros());
        let nodes = Nodes {
            positions: &self.x,
            velocities: &self.v,
            forces: &mut self.f,
            pinned: &self.pinned,
        };
        let t0 = Instant::now();
        self.coupling.exchange(self.fluid.as_mut(), nodes, 1.0);
        t0.elapsed()
    }
}

fn main() {
    if let Ok(steps) = std::env::var("OIF_FRICTION_BENCH") {
        let steps: usize = steps.parse().expect("OIF_FRICTION_BENCH=STEPS");
        let mut case = Case::new();
        let per_point = case.x.len() as f64;
        let mut ns: Vec<f64> = (0..steps)
            .map(|_| case.exchange().as_secs_f64() * 1e9 / per_point)
            .collect();
        ns.sort_by(f64::total_cmp);
        println!(
            "friction exchange, motivation-4.2 channel, {} points, {steps} calls: median {:.1} ns/point (min {:.1}, max {:.1})",
            case.x.len(),
            ns[steps / 2],
            ns[0],
            ns[steps - 1]
        );
        return;
    }
    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("coupling::friction");
    let mut case = Case::new();
    g.throughput(Throughput::Elements(case.x.len() as u64));
    g.bench_function("motivation-4.2", |b| {
        b.iter_custom(|iters| (0..iters).map(|_| case.exchange()).sum())
    });
    g.finish();
    c.final_summary();
}
