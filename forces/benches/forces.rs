//! `forces::<law>`: each modulus alone and all together on icospheres of 642 and 10,242
//! nodes, with 1 and 2 rayon threads. Throughput is per vertex, so criterion's
//! "elements/s" reads directly as vertices per second.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use oif_core::Vec3;
use oif_forces::bench::{Workload, specs};

fn forces(c: &mut Criterion) {
    for level in [3u32, 5] {
        let work = Workload::icosphere(level).expect("icosphere");
        let nodes = work.mesh.nodes();
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let all = specs();
            let mut cases: Vec<(String, Vec<Box<dyn oif_core::ModulusSpec>>)> = all
                .into_iter()
                .map(|s| (s.name().to_owned(), vec![s]))
                .collect();
            cases.push(("all".to_owned(), specs()));
            for (name, case) in cases {
                let mut group = c.benchmark_group(format!("forces::{name}"));
                group.throughput(Throughput::Elements(nodes as u64));
                let mut moduli = work.build(&case).unwrap();
                let mut f = vec![Vec3::zeros(); nodes];
                group.bench_function(
                    BenchmarkId::new(format!("{nodes}n"), format!("{threads}t")),
                    |b| pool.install(|| b.iter(|| work.step(&mut moduli, &mut f).unwrap())),
                );
                group.finish();
            }
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(1));
    targets = forces
}
criterion_main!(benches);
