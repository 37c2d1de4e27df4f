//! A modulus defined in a crate of its own (`docs/examples/custom-modulus`) is found by name
//! and behaves as documented.

use oif_core::{Vec3, registry};
use oif_tests::{Body, Rng, perturb};

#[test]
fn tether_is_registered_and_pulls_nodes_home() {
    assert!(registry::names().contains(&"tether"));
    let body = Body::icosphere(1);
    let mut m = body.modulus("tether", "(k: 2.5)");
    let mut rng = Rng(1);
    let x = perturb(&body.x0(), 0.1, &mut rng);
    let f = body.forces(m.as_mut(), &x, &vec![Vec3::zeros(); x.len()]);
    for ((f, x), x0) in f.iter().zip(&x).zip(&body.rest.positions) {
        assert!((f + (x - x0) * 2.5).norm() < 1e-15);
    }
    // And it is the gradient of the energy it reports.
    let h = 1e-6;
    for i in [0, 7, 41] {
        for k in 0..3 {
            let (mut plus, mut minus) = (x.clone(), x.clone());
            plus[i][k] += h;
            minus[i][k] -= h;
            let fd =
                -(body.energy(m.as_ref(), &plus) - body.energy(m.as_ref(), &minus)) / (2.0 * h);
            assert!(
                (fd - f[i][k]).abs() < 1e-8,
                "node {i}, axis {k}: {fd} vs {}",
                f[i][k]
            );
        }
    }
}
