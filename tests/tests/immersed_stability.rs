//! The immersed-boundary step's stability (`scenarios/src/analysis/stability/immersed.rs`):
//! μ(1), the largest eigenvalue of the lattice's one-step response times the membrane's
//! stiffness, predicts the plain step (k = 1) stable below 2; a cell whose moduli are scaled
//! from below to above the limit is predicted and found stable, then predicted and found
//! unstable; μ grows in proportion to the moduli; the analysis leaves the simulation's state
//! as it found it.

use oif_scenarios::stability::immersed;
use oif_scenarios::{LoadOptions, Scene, SceneSource, load};

/// One cell between two walls in a body-force flow, its moduli scaled by `s`.
fn cell(s: f64) -> Scene {
    let text = format!(
        "(fluid: (grid: (20, 12, 12), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1666666,
                  body_force_density: (1e-3, 0.0, 0.0)),
          coupling: immersed_boundary(kernel: trilinear),
          boundaries: [(shape: wall(normal: (0.0, 0.0, 1.0), offset: 1.0)),
                       (shape: wall(normal: (0.0, 0.0, -1.0), offset: -11.0))],
          objects: [(name: \"c0\", mesh: icosphere(level: 2, radius: 2.4), place: (translate: (10.0, 6.0, 6.0)),
              deform: [scale(factors: (1.1, 1.0, 0.90909))],
              moduli: [stretching(ks: {}), bending(kb: {}), local_area_proportional(kal: {}),
                       global_area_uniform(kag: {}), volume_uniform(kv: {})],
              walls: soft_sphere(a: 1e-3, n: 1.2, cutoff: 1.0))],
          stop: steps(600), record: (vtk: false))",
        0.1 * s,
        0.01 * s,
        0.1 * s,
        0.1 * s,
        0.5 * s
    );
    load(
        &SceneSource::from_text("ib-cell", text),
        &LoadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn mu1(scene: &mut Scene) -> f64 {
    immersed::analyse(&mut scene.sim, 0, &[1])
        .unwrap()
        .expect("an immersed-boundary scene")
        .mu(1)
        .unwrap()
}

/// Whether 600 steps run without the guard stopping them.
fn runs(scene: &mut Scene) -> bool {
    (0..600).all(|_| scene.sim.step().is_ok())
}

#[test]
fn mu_of_one_step_predicts_the_plain_step_on_both_sides_of_the_limit() {
    // Measured: stable at μ(1) = 1.59 (s = 4) and 2.38 (s = 6), unstable at 3.17 (s = 8).
    let mut soft = cell(4.0);
    let m = mu1(&mut soft);
    assert!(m < 2.0, "μ(1) = {m}");
    assert!(runs(&mut soft), "s = 4 (μ(1) = {m}) runs");
    let mut stiff = cell(8.0);
    let m = mu1(&mut stiff);
    assert!(m > 2.0, "μ(1) = {m}");
    assert!(!runs(&mut stiff), "s = 8 (μ(1) = {m}) fails");
    // linear in the stiffness
    let (a, b) = (mu1(&mut cell(1.0)), mu1(&mut cell(2.0)));
    assert!((b / a - 2.0).abs() < 0.05, "μ(1) at s = 1, 2: {a}, {b}");
}

#[test]
fn the_analysis_leaves_the_state_as_it_found_it() {
    let mut a = cell(1.0);
    let mut b = cell(1.0);
    for _ in 0..7 {
        a.sim.step().unwrap();
        b.sim.step().unwrap();
    }
    let an = immersed::analyse(&mut a.sim, 0, &[1, 3]).unwrap().unwrap();
    assert_eq!(an.rates.len(), 2);
    assert!(an.rates.iter().all(|r| r.converged && r.mu > 0.0), "{an:?}");
    assert!(an.mu(3).unwrap() > an.mu(1).unwrap(), "{an:?}");
    for _ in 0..9 {
        a.sim.step().unwrap();
        b.sim.step().unwrap();
    }
    let bits = |s: &Scene| {
        let p = s.sim.particles();
        let mut v: Vec<u64> = p
            .positions
            .iter()
            .chain(&p.velocities)
            .chain(&p.forces)
            .flat_map(|x| x.iter().map(|c| c.to_bits()))
            .collect();
        v.extend(
            s.sim
                .fluid()
                .unwrap()
                .lattice
                .velocity_field()
                .iter()
                .flatten()
                .map(|c| c.to_bits()),
        );
        v
    };
    assert_eq!(
        bits(&a),
        bits(&b),
        "the analysed run continues with the same bits"
    );
}
