//! Net force and net torque vanish for every law that should conserve them (MODEL §2, §6.5),
//! on randomly perturbed closed meshes placed anywhere in space.

use oif_core::Vec3;
use oif_tests::{BALANCED, Body, Rng, net, perturb};
use proptest::prelude::*;

/// Σ|F| and the largest distance from the origin, the scales the residuals are measured in.
fn scales(x: &[Vec3], f: &[Vec3]) -> (f64, f64) {
    let sum: f64 = f.iter().map(|f| f.norm()).sum();
    let reach = x.iter().map(|p| p.norm()).fold(0.0, f64::max);
    (sum, reach)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn balanced_laws_are_force_free_and_torque_free(
        seed in any::<u64>(),
        rest_noise in 0.0..0.04f64,
        noise in 0.0..0.12f64,
        scale in 0.6..1.5f64,
        ox in -10.0..10.0f64, oy in -10.0..10.0f64, oz in -10.0..10.0f64,
    ) {
        let mut rng = Rng(seed);
        let sphere = Body::icosphere(2);
        let offset = Vec3::new(ox, oy, oz);
        let rest: Vec<Vec3> = perturb(&sphere.x0(), rest_noise, &mut rng).iter().map(|p| p + offset).collect();
        let triangles: Vec<[usize; 3]> = sphere.mesh.triangles().iter().map(|t| t.0).collect();
        let body = Body::new(&rest, &triangles, oif_core::Surface::Closed);
        let x: Vec<Vec3> = perturb(&rest, noise, &mut rng).iter().map(|p| offset + (p - offset) * scale).collect();
        let v: Vec<Vec3> = (0..x.len()).map(|_| rng.vec(1.0)).collect();
        for (name, params) in BALANCED {
            let mut m = body.modulus(name, params);
            let f = body.forces(&mut m, &x, &v);
            let (force, torque) = net(&x, &f);
            let (sum, reach) = scales(&x, &f);
            prop_assert!(sum > 0.0, "{name}: no force at all, the check would be empty");
            prop_assert!(force.norm() <= 1e-12 * sum, "{name}: |ΣF| = {:e}, Σ|F| = {sum:e}", force.norm());
            prop_assert!(torque.norm() <= 1e-12 * sum * reach, "{name}: |Σx×F| = {:e}, Σ|F|·R = {:e}", torque.norm(), sum * reach);
        }
    }
}

/// The uniform allocations are not balanced: MODEL §6.2's deformed tetrahedron feels a net
/// force under `local_area_uniform` (and `global_area_uniform`), none under the proportional
/// laws.
#[test]
fn uniform_area_laws_push_the_deformed_tetrahedron() {
    let (p, t) = oif_core::shapes::tetrahedron();
    let body = Body::new(&p, &t, oif_core::Surface::Closed);
    let mut x = body.x0();
    x[1] = Vec3::new(5.0, 0.0, 0.0);
    let v = vec![Vec3::zeros(); 4];
    for (name, params, balanced) in [
        ("local_area_uniform", "(kal: 1.0)", false),
        ("global_area_uniform", "(kag: 1.0)", false),
        ("local_area_proportional", "(kal: 1.0)", true),
        ("global_area_proportional", "(kag: 1.0)", true),
    ] {
        let mut m = body.modulus(name, params);
        let f = body.forces(&mut m, &x, &v);
        let (force, _) = net(&x, &f);
        let sum: f64 = f.iter().map(|f| f.norm()).sum();
        if balanced {
            assert!(
                force.norm() <= 1e-12 * sum,
                "{name}: |ΣF| = {:e}",
                force.norm()
            );
        } else {
            assert!(
                force.norm() > 1e-2 * sum,
                "{name}: expected a net force, |ΣF| = {:e} of Σ|F| = {sum:e}",
                force.norm()
            );
        }
    }
}
