//! Forces on a 10,242-node icosphere are bit-identical with 1 and 2 threads: every reduction
//! and gather runs in a fixed order (STYLE §7).

use oif_core::Vec3;
use oif_tests::{Body, Rng, all_laws, perturb};

fn all_forces(body: &Body, x: &[Vec3], v: &[Vec3], threads: usize) -> Vec<(Vec<[u64; 3]>, u64)> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        all_laws(body)
            .into_iter()
            .map(|mut m| {
                let f = body.forces(&mut m, x, v);
                let bits = f
                    .iter()
                    .map(|f| [f.x.to_bits(), f.y.to_bits(), f.z.to_bits()])
                    .collect();
                (bits, body.energy(&m, x).to_bits())
            })
            .collect()
    })
}

#[test]
fn thread_count_determinism_on_a_10242_node_sphere() {
    let sphere = Body::icosphere(5);
    assert_eq!(sphere.mesh.nodes(), 10_242);
    let mut rng = Rng(99);
    let x = perturb(&sphere.x0(), 0.003, &mut rng);
    let v: Vec<Vec3> = (0..x.len()).map(|_| rng.vec(1.0)).collect();
    let one = all_forces(&sphere, &x, &v, 1);
    let two = all_forces(&sphere, &x, &v, 2);
    for (name, (a, b)) in oif_forces::bench::specs()
        .iter()
        .map(|s| s.name())
        .zip(one.iter().zip(&two))
    {
        assert!(a.0 == b.0, "{name}: forces differ between 1 and 2 threads");
        assert_eq!(a.1, b.1, "{name}: energies differ between 1 and 2 threads");
        assert!(
            a.0.iter()
                .any(|f| f.iter().any(|&c| f64::from_bits(c) != 0.0)),
            "{name}: all forces zero"
        );
    }
}
