//! A law defined in a crate of its own (`docs/examples/custom-modulus`) is found by name,
//! runs in the shared pass as its scalar law says, and behaves as documented.

use oif_core::{Bond, ForceContext, ForceSet, ObjectQuantities, Vec3};
use oif_custom_modulus::{NAME, Spring};
use oif_tests::{Body, Rng, perturb};

#[test]
fn harmonic_spring_is_registered_and_its_gradient_is_its_force() {
    assert!(oif_core::ModulusFactory::names().contains(&NAME));
    let body = Body::icosphere(1);
    let mut m = body.modulus(NAME, "(k: 2.5)");
    let mut rng = Rng(1);
    let x = perturb(&body.x0(), 0.1, &mut rng);
    let f = body.forces(&mut m, &x, &vec![Vec3::zeros(); x.len()]);
    // It is the gradient of the energy it reports.
    let h = 1e-6;
    for i in [0, 7, 41] {
        for k in 0..3 {
            let (mut plus, mut minus) = (x.clone(), x.clone());
            plus[i][k] += h;
            minus[i][k] -= h;
            let fd = -(body.energy(&m, &plus) - body.energy(&m, &minus)) / (2.0 * h);
            assert!(
                (fd - f[i][k]).abs() < 1e-8,
                "node {i}, axis {k}: {fd} vs {}",
                f[i][k]
            );
        }
    }
}

/// In the shared pass (here the hinge pass of a closed mesh, with a built-in hinge law), its
/// forces are its scalar law summed per node, and its energy the sum of its edges'.
#[test]
fn harmonic_spring_in_the_shared_pass_is_its_scalar_law_summed_per_node() {
    let body = Body::icosphere(2);
    let mut rng = Rng(4);
    let x = perturb(&body.x0(), 0.05, &mut rng);
    let v = vec![Vec3::zeros(); x.len()];
    let law = Spring { k: 1.7 };
    let mut set = ForceSet::new(
        vec![
            body.modulus(NAME, "(k: 1.7)"),
            body.modulus("bending", "(kb: 0.0)"),
        ],
        &body.mesh,
    );
    assert_eq!(set.step_name(0), "edges+hinges[bending+harmonic_spring]");
    let pass = body.set_forces(&mut set, &x, &v).unwrap();
    let q = ObjectQuantities::compute(&body.mesh, &x, set.needs());
    let ctx = ForceContext {
        mesh: &body.mesh,
        rest: &body.rest,
        positions: &x,
        velocities: &v,
        object: &q,
    };
    let mut summed = vec![Vec3::zeros(); x.len()];
    let mut energy = 0.0;
    for (i, e) in body.mesh.edges().iter().enumerate() {
        let f = law.forces(i, [x[e.a], x[e.b]], &ctx);
        summed[e.a] += f[0];
        summed[e.b] += f[1];
        energy += law.element_energy(i, [x[e.a], x[e.b]], &ctx);
    }
    let scale: f64 = summed.iter().map(|f| f.norm()).sum();
    assert!(scale > 1e-3, "the springs are stretched");
    for (i, (a, b)) in pass.iter().zip(&summed).enumerate() {
        assert!((a - b).norm() <= 1e-14 * scale, "node {i}: {a:?} vs {b:?}");
    }
    let reported = set.moduli()[0].energy(&ctx);
    assert!((reported - energy).abs() <= 1e-14 * energy);
}
