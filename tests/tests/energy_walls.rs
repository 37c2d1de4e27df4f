//! The energy-growth check follows objects with walls too (issue 11): their soft-sphere
//! potential against the scene's boundaries is part of the energy, so a growing oscillation
//! next to a wall is caught as for a free object, and an object pressed onto a wall under
//! damping is not flagged.

use oif_scenarios::error::UnstableKind;
use oif_scenarios::{LoadOptions, RunError, SceneSource, load, runner};

/// The stiff sphere of issue 11's case 2 at 1.17 × its predicted stable dt (measured: the energy
/// rises from 61.0 to 110.7 by step 22, `oif run` release), checked every step with the
/// oscillation detector off (so that the energy check is the one to catch it), with `extra`
/// in the object and `scene` at the top level.
fn stiff_sphere(extra: &str, scene: &str) -> String {
    format!(
        "(objects: [(name: \"sphere\", mesh: icosphere(level: 3), deform: [scale(factors: (1.2, 1.0, 0.9))],
            moduli: [stretching(ks: 100.0), bending(kb: 10.0), local_area_uniform(kal: 100.0),
                     global_area_uniform(kag: 100.0), volume_uniform(kv: 100.0)]{extra})],
          integrator: overdamped(gamma: 1.0), dt: 1.3e-4, stop: steps(2000),
          record: (series_every: 10), checks: (every: 1, oscillation: off){scene})"
    )
}

fn failure(text: String) -> oif_scenarios::error::Unstable {
    let mut s = load(&SceneSource::from_text("t", text), &LoadOptions::default()).unwrap();
    match runner::run(&mut s, None, &mut |_, _| {}) {
        Err(RunError::Unstable(u)) => u,
        other => panic!("expected exit 3: {other:?}"),
    }
}

#[test]
fn a_growing_oscillation_beside_a_wall_is_caught_by_the_energy_check() {
    let free = failure(stiff_sphere("", ""));
    assert_eq!(free.kind, UnstableKind::EnergyGrowth, "{free}");
    let walled = failure(stiff_sphere(
        ", walls: soft_sphere(a: 1e-3, n: 1.2, cutoff: 0.5)",
        ", boundaries: [(shape: wall(normal: (0.0, 1.0, 0.0), offset: -3.0))]",
    ));
    assert_eq!(walled.kind, UnstableKind::EnergyGrowth, "{walled}");
    assert_eq!(walled.step, free.step, "{walled}");
}

#[test]
fn a_sphere_pressed_onto_a_wall_under_damping_is_not_flagged() {
    let text = "(objects: [(name: \"s\", mesh: icosphere(level: 2),
            moduli: [stretching(ks: 1.0), bending(kb: 0.05), volume_uniform(kv: 1.0), node_force(f: (0.0, -2e-3, 0.0))],
            walls: soft_sphere(a: 1e-3, n: 1.2, cutoff: 0.5))],
          boundaries: [(shape: wall(normal: (0.0, 1.0, 0.0), offset: -1.3))],
          integrator: overdamped(gamma: 1.0), dt: 0.01, stop: steps(4000),
          record: (series_every: 20))";
    let mut s = load(
        &SceneSource::from_text("t", text.into()),
        &LoadOptions::default(),
    )
    .unwrap();
    let o = runner::run(&mut s, None, &mut |_, _| {}).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(o.steps, 4000);
    // It reached the wall: the lowest node is within the walls' range.
    let lowest = s
        .sim
        .particles()
        .positions
        .iter()
        .map(|p| p.y)
        .fold(f64::INFINITY, f64::min);
    assert!(lowest < -1.3 + 0.5, "lowest node at y = {lowest}");
}
