//! The paper's claims about the proportional local area law (MODEL §2, §6.1–6.4): closed-form
//! strain softening, relaxation through similar triangles, and a centroid that stays put.

use oif_core::{Surface, Vec3, geometry, shapes};
use oif_tests::{Body, Rng, centroid};

#[test]
fn strain_softening_matches_the_closed_form() {
    let (p, t) = shapes::unit_triangle();
    let body = Body::new(&p, &t, Surface::Open);
    let c = centroid(&p);
    let (s0, t0) = (3f64.sqrt() / 4.0, 1.0 / 3f64.sqrt());
    let mut m = body.modulus("local_area_proportional", "(kal: 1.3)");
    for i in 0..=20 {
        let tau = i as f64 / 20.0;
        let x: Vec<Vec3> = p.iter().map(|q| c + (q - c) * (1.0 + tau)).collect();
        let f = body.forces(&mut m, &x, &[Vec3::zeros(); 3]);
        let closed = 1.3 / 3.0 * (s0 / t0) * (2.0 + tau) * tau / (1.0 + tau);
        for (k, fk) in f.iter().enumerate() {
            assert!(
                (fk.norm() - closed).abs() <= 1e-12 * closed.max(1e-300),
                "τ = {tau}, vertex {k}: {} vs {closed}",
                fk.norm()
            );
            // Pointing at the centroid: the stretched triangle is pulled back.
            assert!(fk.dot(&(c - x[k])) >= 0.0);
        }
    }
    // The linearisation ⅓ kal (S0/t0) 2τ is the slope at τ = 0 and overestimates beyond it
    // (strain softening).
    let tau = 1e-6;
    let x: Vec<Vec3> = p.iter().map(|q| c + (q - c) * (1.0 + tau)).collect();
    let f = body.forces(&mut m, &x, &[Vec3::zeros(); 3]);
    let linear = 1.3 / 3.0 * (s0 / t0) * 2.0 * tau;
    assert!((f[0].norm() - linear).abs() < 1e-5 * linear);
}

/// Overdamped relaxation x' = F (γ = 1) by explicit Euler, until max|F| < tol.
fn relax(body: &Body, name: &str, x: &mut [Vec3], dt: f64, tol: f64, cap: usize) -> usize {
    let mut m = body.modulus(name, "(kal: 1.0)");
    let v = vec![Vec3::zeros(); x.len()];
    for step in 0..cap {
        let f = body.forces(&mut m, x, &v);
        if f.iter().map(|f| f.norm()).fold(0.0, f64::max) < tol {
            return step;
        }
        for (p, f) in x.iter_mut().zip(&f) {
            *p += f * dt;
        }
    }
    panic!("{name} did not converge in {cap} steps");
}

#[test]
fn a_scaled_triangle_relaxes_through_similar_triangles() {
    let mut rng = Rng(31);
    for _ in 0..5 {
        let rest = vec![rng.vec(1.0), rng.vec(1.0), rng.vec(1.0)];
        let body = Body::new(&rest, &[[0, 1, 2]], Surface::Open);
        let q_rest = geometry::quality(&rest[0], &rest[1], &rest[2]);
        for scale in [1.6, 0.6] {
            let c = centroid(&rest);
            let start: Vec<Vec3> = rest.iter().map(|p| c + (p - c) * scale).collect();
            let mut x = start.clone();
            let mut m = body.modulus("local_area_proportional", "(kal: 1.0)");
            let v = vec![Vec3::zeros(); 3];
            let mut worst: f64 = 0.0;
            for _ in 0..4000 {
                let f = body.forces(&mut m, &x, &v);
                for (p, f) in x.iter_mut().zip(&f) {
                    *p += f * 0.05;
                }
                worst = worst.max((geometry::quality(&x[0], &x[1], &x[2]) - q_rest).abs());
            }
            assert!(worst < 1e-10, "Q_T drifted by {worst:e}");
            let s = geometry::area(&x[0], &x[1], &x[2]);
            assert!(
                (s - body.rest.triangle_areas[0]).abs() < 1e-9,
                "relaxed to the rest area"
            );
        }
        // The uniform law does not keep the shape of a generic triangle.
        let c = centroid(&rest);
        let mut x: Vec<Vec3> = rest.iter().map(|p| c + (p - c) * 1.6).collect();
        relax(&body, "local_area_uniform", &mut x, 0.05, 1e-10, 200_000);
        let q = geometry::quality(&x[0], &x[1], &x[2]);
        assert!(
            (q - q_rest).abs() > 1e-4,
            "uniform law kept Q_T: {q} vs {q_rest}"
        );
    }
}

#[test]
fn tetrahedron_centroid_moves_under_uniform_and_stays_under_proportional() {
    let (p, t) = shapes::tetrahedron();
    let body = Body::new(&p, &t, Surface::Closed);
    let mut start = body.x0();
    start[1] = Vec3::new(5.0, 0.0, 0.0);
    let w0 = centroid(&start);

    let mut x = start.clone();
    relax(
        &body,
        "local_area_proportional",
        &mut x,
        0.02,
        1e-9,
        400_000,
    );
    let drift = (centroid(&x) - w0).norm();
    assert!(
        drift < 1e-12,
        "proportional law moved the centroid by {drift:e}"
    );

    let mut x = start.clone();
    relax(&body, "local_area_uniform", &mut x, 0.02, 1e-9, 400_000);
    let drift = (centroid(&x) - w0).norm();
    assert!(
        drift > 1e-3,
        "uniform law should move the centroid, moved {drift:e}"
    );
}
