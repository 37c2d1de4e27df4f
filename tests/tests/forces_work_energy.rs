//! For the non-conservative area and volume laws the reported energy is the work the force
//! does along the homothety from the same-shape configuration with the rest value to the
//! current one (MODEL §2). Integrate that work numerically and compare, to 1e-9 relative.

use oif_core::{Surface, Vec3, geometry};
use oif_tests::{Body, Rng, centroid, perturb};

/// −∫ ΣF(X(s))·(X − c) ds over s ∈ [s0, 1], X(s) = c + s (X − c): 8-point Gauss–Legendre on
/// 64 panels.
fn homothety_work(body: &Body, name: &str, params: &str, x: &[Vec3], c: Vec3, s0: f64) -> f64 {
    const G: [f64; 4] = [
        0.183_434_642_495_649_8,
        0.525_532_409_916_329,
        0.796_666_477_413_626_7,
        0.960_289_856_497_536_3,
    ];
    const W: [f64; 4] = [
        0.362_683_783_378_362,
        0.313_706_645_877_887_3,
        0.222_381_034_453_374_5,
        0.101_228_536_290_376_3,
    ];
    let mut m = body.modulus(name, params);
    let v = vec![Vec3::zeros(); x.len()];
    let integrand = |s: f64, m: &mut oif_core::Law| {
        let xs: Vec<Vec3> = x.iter().map(|p| c + (p - c) * s).collect();
        let f = body.forces(m, &xs, &v);
        f.iter().zip(x).map(|(f, p)| f.dot(&(p - c))).sum::<f64>()
    };
    let panels = 64;
    let h = (1.0 - s0) / panels as f64;
    let mut work = 0.0;
    for p in 0..panels {
        let mid = s0 + (p as f64 + 0.5) * h;
        for k in 0..4 {
            for sign in [-1.0, 1.0] {
                work += W[k] * 0.5 * h * integrand(mid + sign * G[k] * 0.5 * h, &mut m);
            }
        }
    }
    -work
}

fn assert_work_matches(body: &Body, name: &str, params: &str, x: &[Vec3], c: Vec3, s0: f64) {
    let m = body.modulus(name, params);
    let energy = body.energy(&m, x);
    let work = homothety_work(body, name, params, x, c, s0);
    assert!(
        energy > 0.0,
        "{name}: a deformed configuration must store energy"
    );
    assert!(
        (energy - work).abs() <= 1e-9 * energy,
        "{name}: energy {energy:.15e} vs homothety work {work:.15e} (s0 = {s0})"
    );
}

#[test]
fn local_area_laws_on_single_random_triangles() {
    let mut rng = Rng(5);
    for _ in 0..12 {
        let rest = vec![rng.vec(1.0), rng.vec(1.0), rng.vec(1.0)];
        let body = Body::new(&rest, &[[0, 1, 2]], Surface::Open);
        // Another shape and size entirely: the energy must depend only on the area.
        let x = vec![rng.vec(1.5), rng.vec(1.5), rng.vec(1.5)];
        let s = geometry::area(&x[0], &x[1], &x[2]);
        let s0 = (body.rest.triangle_areas[0] / s).sqrt();
        let c = centroid(&x);
        for name in ["local_area_uniform", "local_area_proportional"] {
            assert_work_matches(&body, name, "(kal: 1.7)", &x, c, s0);
        }
    }
}

#[test]
fn area_and_volume_laws_on_a_perturbed_sphere() {
    let mut rng = Rng(23);
    let sphere = Body::icosphere(2);
    let tris: Vec<[usize; 3]> = sphere.mesh.triangles().iter().map(|t| t.0).collect();
    let rest = perturb(&sphere.x0(), 0.03, &mut rng);
    let body = Body::new(&rest, &tris, Surface::Closed);
    for scale in [1.3, 0.8] {
        let x: Vec<Vec3> = perturb(&rest, 0.06, &mut rng)
            .iter()
            .map(|p| p * scale + Vec3::new(0.3, -0.2, 0.1))
            .collect();
        let w = centroid(&x);
        let area: f64 = tris
            .iter()
            .map(|t| geometry::area(&x[t[0]], &x[t[1]], &x[t[2]]))
            .sum();
        let volume: f64 = tris
            .iter()
            .map(|t| geometry::signed_volume_term(&x[t[0]], &x[t[1]], &x[t[2]]))
            .sum();
        let s_area = (body.rest.area / area).sqrt();
        let s_volume = (body.rest.volume.unwrap() / volume).cbrt();
        assert_work_matches(&body, "global_area_uniform", "(kag: 0.9)", &x, w, s_area);
        assert_work_matches(
            &body,
            "global_area_proportional",
            "(kag: 0.9)",
            &x,
            w,
            s_area,
        );
        assert_work_matches(&body, "volume_uniform", "(kv: 1.3)", &x, w, s_volume);
        assert_work_matches(&body, "volume_proportional", "(kv: 1.3)", &x, w, s_volume);
    }
}
