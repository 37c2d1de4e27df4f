//! Forces of the conservative laws are −∇E, checked by central finite differences of the
//! reported energy (MODEL §2).

use oif_core::{Surface, Vec3, geometry};
use oif_tests::{Body, CONSERVATIVE, Rng, perturb};
use std::f64::consts::{PI, TAU};

/// Compares `F` with `−∇E` component by component; returns the worst error relative to max|F|.
fn gradient_error(body: &Body, name: &str, params: &str, x: &[Vec3]) -> f64 {
    let mut m = body.modulus(name, params);
    let v = vec![Vec3::zeros(); x.len()];
    let f = body.forces(&mut m, x, &v);
    let scale = f.iter().map(|f| f.amax()).fold(0.0, f64::max);
    assert!(
        scale > 0.0,
        "{name}{params}: the configuration stores no force, the check would be empty"
    );
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for i in 0..x.len() {
        for k in 0..3 {
            let mut plus = x.to_vec();
            let mut minus = x.to_vec();
            plus[i][k] += h;
            minus[i][k] -= h;
            let fd = -(body.energy(&m, &plus) - body.energy(&m, &minus)) / (2.0 * h);
            worst = worst.max((fd - f[i][k]).abs() / scale);
        }
    }
    worst
}

#[test]
fn conservative_laws_on_a_perturbed_sphere() {
    let mut rng = Rng(7);
    let sphere = Body::icosphere(1);
    let rest = perturb(&sphere.x0(), 0.03, &mut rng);
    let tris: Vec<[usize; 3]> = sphere.mesh.triangles().iter().map(|t| t.0).collect();
    let body = Body::new(&rest, &tris, Surface::Closed);
    let x: Vec<Vec3> = perturb(&rest, 0.08, &mut rng)
        .iter()
        .map(|p| p * 1.15)
        .collect();
    for (name, params) in CONSERVATIVE {
        let err = gradient_error(&body, name, params, &x);
        assert!(err < 1e-6, "{name}: |F + ∇E| / max|F| = {err:e}");
    }
}

#[test]
fn stretching_each_form_alone_and_under_compression() {
    let mut rng = Rng(11);
    let body = Body::icosphere(1);
    for (params, scale) in [
        ("(ks: 1.0)", 1.6),
        ("(ks: 1.0)", 0.55),
        ("(ks: 0.0, kslin: 2.0)", 0.7),
    ] {
        let x: Vec<Vec3> = perturb(&body.x0(), 0.05, &mut rng)
            .iter()
            .map(|p| p * scale)
            .collect();
        let err = gradient_error(&body, "stretching", params, &x);
        assert!(err < 1e-6, "stretching{params} at scale {scale}: {err:e}");
    }
}

#[test]
fn bending_with_concave_rest_angles_and_normalize() {
    // Push a cap of the sphere inward: a dimple with concave rest hinges, as on a red cell.
    let sphere = Body::icosphere(2);
    let rest: Vec<Vec3> = sphere
        .x0()
        .iter()
        .map(|p| {
            if p.z > 0.75 {
                Vec3::new(p.x, p.y, 1.5 - p.z)
            } else {
                *p
            }
        })
        .collect();
    let tris: Vec<[usize; 3]> = sphere.mesh.triangles().iter().map(|t| t.0).collect();
    let body = Body::new(&rest, &tris, Surface::Closed);
    let concave = body.rest.hinge_angles.iter().filter(|&&t| t > PI).count();
    assert!(
        concave > 10,
        "the dimple must have concave hinges, found {concave}"
    );
    let mut rng = Rng(3);
    let x = perturb(&rest, 0.04, &mut rng);
    for params in ["(kb: 1.0)", "(kb: 1.0, normalize: true)"] {
        let err = gradient_error(&body, "bending", params, &x);
        assert!(err < 1e-6, "bending{params}: {err:e}");
    }
}

/// One hinge of two triangles (an open surface): a = 0, b = x̂, c above the edge, d folded by
/// `fold` from flat (positive folds d away from the outside, a convex ridge).
fn hinge(fold: f64) -> Vec<Vec3> {
    vec![
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.45, 1.0, 0.0),
        Vec3::new(0.55, -fold.cos(), -fold.sin()),
    ]
}

#[test]
fn bending_near_zero_and_two_pi_and_across_the_cut() {
    let tris = [[0, 1, 2], [1, 0, 3]];
    for (fold, expect_theta) in [(PI - 0.04, 0.04), (-(PI - 0.04), TAU - 0.04)] {
        let rest = hinge(fold);
        let body = Body::new(&rest, &tris, Surface::Open);
        assert_eq!(body.mesh.hinges().len(), 1);
        let theta0 = body.rest.hinge_angles[0];
        assert!(
            (theta0 - expect_theta).abs() < 1e-9,
            "θ0 = {theta0}, expected {expect_theta}"
        );
        // Small deformations around the rest angle.
        let mut rng = Rng(19);
        let x = perturb(&rest, 0.01, &mut rng);
        for params in ["(kb: 1.0)", "(kb: 1.0, normalize: true)"] {
            let err = gradient_error(&body, "bending", params, &x);
            assert!(err < 1e-6, "θ0 = {theta0}, bending{params}: {err:e}");
        }
        // Across the 0/2π cut: the wing passes to the other side of c.
        let across = hinge(-fold.signum() * (PI - 0.03));
        let a = &across;
        let theta = geometry::dihedral_angle(&a[0], &a[1], &a[2], &a[3]);
        assert!(
            (theta - theta0).abs() > PI,
            "the test configuration must straddle the cut (θ = {theta}, θ0 = {theta0})"
        );
        let m = body.modulus("bending", "(kb: 2.0)");
        let expected = 0.5 * 2.0 * geometry::wrap_angle(theta - theta0).powi(2);
        assert!((body.energy(&m, &across) - expected).abs() < 1e-12);
        assert!(
            geometry::wrap_angle(theta - theta0).abs() < 0.1,
            "the wrapped difference is the short way round"
        );
        let err = gradient_error(&body, "bending", "(kb: 2.0)", &across);
        assert!(err < 1e-6, "across the cut: {err:e}");
    }
}
