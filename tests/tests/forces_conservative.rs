//! Every registered law's `conservative()` claim against its linearisation: a law claims it
//! cannot feed energy into an object exactly when its stiffness K = −∂F/∂x (finite
//! differences of the real forces, at a deformed state with the nodes at rest) is symmetric
//! and, if it reads velocities, its damping C = −∂F/∂v is symmetric and positive
//! semi-definite. The run checks and the stability analysis trust the claim.

use oif_core::{BuildContext, Law, ModulusFactory, ModulusSpec, Vec3};
use oif_tests::{Body, Rng, build, perturb};

/// The parameters each registered law is built with here: oif-forces's benchmark set, and the
/// example crate's spring. A newly registered law without an entry fails the test.
fn law(name: &str, body: &Body) -> Law {
    let ctx = BuildContext {
        object: "test",
        mesh: &body.mesh,
        rest: &body.rest,
    };
    let specs: Vec<Box<dyn ModulusSpec>> = oif_forces::bench::specs();
    if let Some(s) = specs.iter().find(|s| s.name() == name) {
        return s.build(&ctx).expect("the benchmark parameters build");
    }
    match name {
        "harmonic_spring" => build(name, "(k: 1.0)", body).expect("builds"),
        other => panic!("registered law {other} has no parameters in forces_conservative.rs"),
    }
}

fn dot(a: &[Vec3], b: &[Vec3]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p.dot(q)).sum()
}

fn norm(a: &[Vec3]) -> f64 {
    dot(a, a).sqrt()
}

/// −(F(x + h d) − F(x − h d)) / 2h at velocities `v`, or with `velocity` the same along the
/// velocities at positions `x`.
fn product(
    body: &Body,
    m: &mut Law,
    x: &[Vec3],
    v: &[Vec3],
    d: &[Vec3],
    velocity: bool,
) -> Vec<Vec3> {
    let h = 1e-6;
    let shift = |base: &[Vec3], s: f64| -> Vec<Vec3> {
        base.iter().zip(d).map(|(b, e)| b + e * s).collect()
    };
    let (fp, fm) = if velocity {
        (
            body.forces(m, x, &shift(v, h)),
            body.forces(m, x, &shift(v, -h)),
        )
    } else {
        (
            body.forces(m, &shift(x, h), v),
            body.forces(m, &shift(x, -h), v),
        )
    };
    fp.iter()
        .zip(&fm)
        .map(|(p, q)| (q - p) / (2.0 * h))
        .collect()
}

/// The largest |uᵀAv − vᵀAu| over three random pairs, relative to ‖A‖ as the pairs see it
/// (0 when A vanishes), and the smallest uᵀAu / (‖Au‖ ‖u‖).
fn asymmetry(body: &Body, m: &mut Law, x: &[Vec3], velocity: bool) -> (f64, f64) {
    let zero = vec![Vec3::zeros(); x.len()];
    let mut rng = Rng(7);
    let (mut worst, mut scale, mut definite) = (0.0f64, 0.0f64, f64::INFINITY);
    for _ in 0..3 {
        let u = perturb(&zero, 1.0, &mut rng);
        let w = perturb(&zero, 1.0, &mut rng);
        let au = product(body, m, x, &zero, &u, velocity);
        let aw = product(body, m, x, &zero, &w, velocity);
        worst = worst.max((dot(&u, &aw) - dot(&w, &au)).abs() / (norm(&u) * norm(&w)));
        scale = scale.max(norm(&au) / norm(&u)).max(norm(&aw) / norm(&w));
        if norm(&au) > 0.0 {
            definite = definite.min(dot(&u, &au) / (norm(&au) * norm(&u)));
        }
    }
    if scale < 1e-9 {
        (0.0, f64::INFINITY)
    } else {
        (worst / scale, definite)
    }
}

#[test]
fn every_registered_claim_matches_the_symmetry_of_its_stiffness() {
    let body = Body::icosphere(1);
    // A deformed state (an ellipsoid with every node moved by up to 5 % of the radius): at
    // the rest shape some laws' force vanishes with its non-symmetric part.
    let mut rng = Rng(11);
    let x: Vec<Vec3> = perturb(&body.x0(), 0.05, &mut rng)
        .iter()
        .map(|p| Vec3::new(1.2 * p.x, p.y, 0.9 * p.z))
        .collect();
    let mut seen = Vec::new();
    for f in ModulusFactory::all() {
        let mut m = law(f.name, &body);
        let (k_asym, _) = asymmetry(&body, &mut m, &x, false);
        let dissipates = if m.needs().velocities {
            let (c_asym, definite) = asymmetry(&body, &mut m, &x, true);
            c_asym < 1e-6 && definite > -1e-9
        } else {
            true
        };
        assert!(
            !(1e-6..1e-3).contains(&k_asym),
            "{}: stiffness asymmetry {k_asym:e} is neither round-off nor a clear asymmetry",
            f.name
        );
        let symmetric = k_asym < 1e-6 && dissipates;
        assert_eq!(
            m.conservative(),
            symmetric,
            "{} claims conservative() = {} but its stiffness asymmetry is {k_asym:e} (velocity part dissipative: {dissipates})",
            f.name,
            m.conservative()
        );
        seen.push((f.name, m.conservative(), k_asym));
    }
    // The claims themselves, so that a law cannot change its mind unnoticed.
    let claimed: Vec<&str> = seen
        .iter()
        .filter(|(_, c, _)| *c)
        .map(|(n, _, _)| *n)
        .collect();
    assert_eq!(
        claimed,
        [
            "bending",
            "harmonic_spring",
            "membrane_viscosity",
            "node_force",
            "stretching",
            "volume_uniform"
        ],
        "{seen:?}"
    );
}

/// The parameters each registered interaction is built with here. A newly registered
/// interaction without an entry fails the test.
fn interaction(name: &str) -> Box<dyn oif_core::interaction::InteractionSpec> {
    match name {
        "soft_sphere" => Box::new(oif_forces::contact::SoftSphereContact {
            a: 0.01,
            n: 1.2,
            cutoff: 0.3,
            offset: 0.02,
        }),
        "membrane_normal" => Box::new(oif_forces::membrane_normal::MembraneNormalContact {
            a: 0.01,
            n: 1.2,
            cutoff: 0.3,
            offset: 0.02,
        }),
        other => {
            panic!("registered interaction {other} has no parameters in forces_conservative.rs")
        }
    }
}

#[test]
fn every_registered_interaction_claims_what_its_stiffness_shows() {
    use oif_core::interaction::{InteractionBuild, InteractionNodes, InteractionObject};
    // A coarse sphere (level 1) and a fine one (level 2), deformed, 0.1 apart.
    let (coarse, fine) = (Body::icosphere(1), Body::icosphere(2));
    let mut rng = Rng(23);
    let mut x = perturb(&coarse.x0(), 0.03, &mut rng);
    x.extend(
        perturb(&fine.x0(), 0.03, &mut rng)
            .iter()
            .map(|p| p + Vec3::new(2.1, 0.0, 0.0)),
    );
    let owner: Vec<u32> = (0..x.len())
        .map(|i| u32::from(i >= coarse.mesh.nodes()))
        .collect();
    let objects = [
        InteractionObject {
            first: 0,
            mesh: &coarse.mesh,
        },
        InteractionObject {
            first: coarse.mesh.nodes(),
            mesh: &fine.mesh,
        },
    ];
    let ctx = InteractionBuild {
        periods: [None; 3],
        objects: &objects,
    };
    let mut claimed = Vec::new();
    for f in oif_core::interaction::InteractionFactory::all() {
        let mut i = interaction(f.name)
            .build(&ctx)
            .expect("the parameters build");
        let mut forces = |y: &[Vec3]| {
            let mut out = vec![Vec3::zeros(); y.len()];
            i.add_forces(
                InteractionNodes {
                    positions: y,
                    owner: &owner,
                },
                &mut out,
            )
            .expect("no node inside the other sphere");
            out
        };
        assert!(
            norm(&forces(&x)) > 0.0,
            "{}: the spheres do not touch",
            f.name
        );
        let h = 1e-6;
        let mut product = |d: &[Vec3]| -> Vec<Vec3> {
            let shift = |s: f64| -> Vec<Vec3> { x.iter().zip(d).map(|(p, e)| p + e * s).collect() };
            let (fp, fm) = (forces(&shift(h)), forces(&shift(-h)));
            fp.iter()
                .zip(&fm)
                .map(|(p, q)| (q - p) / (2.0 * h))
                .collect()
        };
        let zero = vec![Vec3::zeros(); x.len()];
        let (mut worst, mut scale) = (0.0f64, 0.0f64);
        for _ in 0..3 {
            let u = perturb(&zero, 1.0, &mut rng);
            let w = perturb(&zero, 1.0, &mut rng);
            let (au, aw) = (product(&u), product(&w));
            worst = worst.max((dot(&u, &aw) - dot(&w, &au)).abs() / (norm(&u) * norm(&w)));
            scale = scale.max(norm(&au) / norm(&u)).max(norm(&aw) / norm(&w));
        }
        let k_asym = worst / scale;
        assert!(
            !(1e-6..1e-3).contains(&k_asym),
            "{}: stiffness asymmetry {k_asym:e} is neither round-off nor a clear asymmetry",
            f.name
        );
        let built = interaction(f.name).build(&ctx).unwrap();
        assert_eq!(
            built.conservative(),
            k_asym < 1e-6,
            "{} claims conservative() = {} but its stiffness asymmetry is {k_asym:e}",
            f.name,
            built.conservative()
        );
        if built.conservative() {
            claimed.push(f.name);
        }
    }
    assert_eq!(claimed, ["membrane_normal", "soft_sphere"]);
}
