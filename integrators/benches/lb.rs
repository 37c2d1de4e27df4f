//! `lb::stream_collide`: one fused stream–collide step of a periodic D3Q19 box (TRT), f64 and
//! f32 storage, on the global rayon pool.
//!
//! `OIF_LB_BENCH="N PRECISION THREADS STEPS"` instead runs [`oif_integrators::lb::bench::run`]
//! once and prints its report (the same measurement `oif bench lb` makes), e.g.
//! `OIF_LB_BENCH="96 f64 1 40" cargo bench -p oif-integrators --bench lb`.

use criterion::{BenchmarkId, Criterion, Throughput};
use oif_integrators::lb::{FluidParams, LbFluid, Precision, Real, bench};

fn fluid<T: Real>(n: usize) -> LbFluid<T> {
    let nu = (1.0 / 1.8 - 0.5) / 3.0;
    LbFluid::new(FluidParams::new([n; 3], 1.0, 1.0, 1.0, nu)).expect("valid benchmark fluid")
}

fn stream_collide(c: &mut Criterion) {
    let mut g = c.benchmark_group("lb::stream_collide");
    g.sample_size(10);
    for n in [32usize, 64] {
        g.throughput(Throughput::Elements((n * n * n) as u64));
        let mut f64_fluid = fluid::<f64>(n);
        g.bench_function(BenchmarkId::new("f64", n), |b| {
            b.iter(|| f64_fluid.advance().expect("stable"))
        });
        let mut f32_fluid = fluid::<f32>(n);
        g.bench_function(BenchmarkId::new("f32", n), |b| {
            b.iter(|| f32_fluid.advance().expect("stable"))
        });
    }
    g.finish();
}

fn main() {
    if let Ok(spec) = std::env::var("OIF_LB_BENCH") {
        let w: Vec<&str> = spec.split_whitespace().collect();
        let (n, p, t, s) = match w.as_slice() {
            [n, p, t, s] => (
                n.parse().expect("size"),
                p.parse::<Precision>().expect("precision"),
                t.parse().expect("threads"),
                s.parse().expect("steps"),
            ),
            _ => panic!("OIF_LB_BENCH=\"N f64|f32 THREADS STEPS\""),
        };
        println!("{}", bench::run(n, p, t, s).expect("benchmark"));
        return;
    }
    let mut c = Criterion::default().configure_from_args();
    stream_collide(&mut c);
    c.final_summary();
}
