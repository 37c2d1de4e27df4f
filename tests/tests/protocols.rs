//! A scene's `protocol` (`scenarios/src/run/protocol.rs`): a ramp and a set of the fluid's body
//! force drive a periodic box whose uniform velocity is, to rounding, the sum of the forces
//! applied step by step (Guo forcing: u(t_n) = (Σ_{k<n} f(t_k)·dt + f(t_{n−1})·dt/2)/ρ), with the values in effect in
//! the series and the changes logged to `changes.csv`; a load set by the protocol at t = 0
//! runs with the bits of the scene that gives that load; an interaction switched off runs
//! with the bits of the scene without it, and switched on again differs.

use oif_scenarios::runner;
use oif_scenarios::{LoadOptions, Scene, SceneSource, load};
use std::path::Path;

fn scene(text: &str) -> Scene {
    load(
        &SceneSource::from_text("protocol", text.to_owned()),
        &LoadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn run(text: &str, out: &Path) -> Scene {
    let mut s = scene(text);
    runner::run(&mut s, Some(out), &mut |_, _| {}).unwrap_or_else(|e| panic!("{e}"));
    s
}

/// The columns of `series.csv` in `out` by name.
fn series(out: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn a_ramped_body_force_drives_the_fluid_by_the_sum_of_its_steps() {
    const F: f64 = 1e-5;
    let text = format!(
        "(fluid: (grid: (4, 4, 4), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1666666),
          protocol: [
            ramp(from: 10.0, to: 50.0, path: \"fluid.body_force_density\", value: ({F:e}, 0.0, 0.0)),
            set(at: 80.0, path: \"fluid.body_force_density\", value: (0.0, 0.0, 0.0)),
          ],
          stop: steps(100), record: (series_every: 10, vtk: false))"
    );
    let dir = tempfile::tempdir().unwrap();
    let report = oif_scenarios::describe::check(&scene(&text), None, false);
    assert!(
        report.contains("protocol (each from the first step whose start time reaches it):\n  protocol[0]: fluid.body_force_density ramps from (0e0, 0e0, 0e0) at t = 1e1 to (1e-5, 0e0, 0e0) at t = 5e1\n"),
        "oif check lists the protocol: {report}"
    );
    let s = run(&text, dir.path());
    // The force applied in the step from t_n: the ramp's value at t_n.
    let f = |t: f64| match t {
        t if t < 10.0 => 0.0,
        t if t < 50.0 => F * (t - 10.0) / 40.0,
        t if t < 80.0 => F,
        _ => 0.0,
    };
    let (header, rows) = series(dir.path());
    let col = |n: &str| {
        header
            .iter()
            .position(|h| h == n)
            .unwrap_or_else(|| panic!("{n}: {header:?}"))
    };
    let (t, u, fx) = (
        col("time"),
        col("fluid.max_velocity"),
        col("protocol.fluid.body_force_density.x"),
    );
    assert_eq!(rows.len(), 11);
    for r in &rows {
        let n = r[t] as u64;
        assert_eq!(r[fx], f(r[t]), "the value in effect at t = {}", r[t]);
        // The velocity holds half the force of the step that led to it.
        let sum: f64 = (0..n).map(|k| f(k as f64)).sum();
        let last = if n > 0 { f((n - 1) as f64) } else { 0.0 };
        let want = sum + 0.5 * last;
        assert!(
            (r[u] - want).abs() <= 1e-9 * want.max(1e-12),
            "t = {}: u = {}, Σ f dt + f dt/2 = {want}",
            r[t],
            r[u]
        );
    }
    let body = s.sim.fluid().unwrap().lattice.params().body_force_density;
    assert_eq!(body.x, 0.0, "the last set is in effect at the end");
    let changes = std::fs::read_to_string(dir.path().join("changes.csv")).unwrap();
    let lines: Vec<&str> = changes.lines().collect();
    assert_eq!(lines.len(), 4, "{changes}");
    assert!(lines[1].starts_with("10,1e1,\"protocol[0]: fluid.body_force_density ramps from (0e0, 0e0, 0e0) at t = 1e1 to (1e-5, 0e0, 0e0) at t = 5e1\""), "{changes}");
    assert!(
        lines[2].starts_with("50,5e1,\"protocol[0]: fluid.body_force_density reached"),
        "{changes}"
    );
    assert!(
        lines[3].starts_with("80,8e1,\"protocol[1]: fluid.body_force_density=(0e0, 0e0, 0e0)\""),
        "{changes}"
    );
}

/// A membrane pulled at both ends, overdamped; `total` and `protocol` appended.
fn stretched(total: &str, protocol: &str) -> String {
    format!(
        "(objects: [(name: \"cell\", mesh: icosphere(level: 2),
            moduli: [stretching(ks: 1.0), bending(kb: 0.05), volume_uniform(kv: 1.0)])],
          loads: [(object: \"cell\", nodes: largest(axis: x, fraction: 0.05), total: {total}),
                  (object: \"cell\", nodes: smallest(axis: x, fraction: 0.05), total: (-0.2, 0.0, 0.0))],
          integrator: overdamped(gamma: 1.0), dt: 0.01, stop: steps(50),
          protocol: [{protocol}], record: (series_every: 10, vtk: false))"
    )
}

fn positions(s: &Scene) -> Vec<u64> {
    s.sim
        .particles()
        .positions
        .iter()
        .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

#[test]
fn a_load_set_at_the_start_runs_with_the_bits_of_the_scene_that_gives_it() {
    let dir = tempfile::tempdir().unwrap();
    let given = run(&stretched("(0.2, 0.0, 0.0)", ""), &dir.path().join("a"));
    let set = run(
        &stretched(
            "(0.0, 0.0, 0.0)",
            "set(at: 0.0, path: \"loads[0].total\", value: (0.2, 0.0, 0.0))",
        ),
        &dir.path().join("b"),
    );
    assert_eq!(positions(&given), positions(&set));
    // A ramp to the same total ends elsewhere (the history differs), and is in the series.
    let ramped = run(
        &stretched(
            "(0.0, 0.0, 0.0)",
            "ramp(from: 0.0, to: 0.3, path: \"loads[0].total\", value: (0.2, 0.0, 0.0))",
        ),
        &dir.path().join("c"),
    );
    assert_ne!(positions(&given), positions(&ramped));
    let (header, rows) = series(&dir.path().join("c"));
    let c = header
        .iter()
        .position(|h| h == "protocol.loads[0].total.x")
        .unwrap();
    let values: Vec<f64> = rows.iter().map(|r| r[c]).collect();
    let want = [0.0, 0.2 / 3.0, 2.0 * 0.2 / 3.0, 0.2, 0.2, 0.2];
    for (v, w) in values.iter().zip(want) {
        assert!((v - w).abs() < 1e-15, "{values:?}");
    }
}

/// Two spheres pushed into each other's contact range by a body-force-free overdamped pull.
fn contact(protocol: &str, interactions: &str) -> String {
    format!(
        "(objects: [
            (name: \"a\", mesh: icosphere(level: 1), moduli: [stretching(ks: 1.0), volume_uniform(kv: 1.0)]),
            (name: \"b\", mesh: icosphere(level: 1), place: (translate: (2.1, 0.0, 0.0)),
             moduli: [stretching(ks: 1.0), volume_uniform(kv: 1.0)])],
          loads: [(object: \"a\", nodes: largest(axis: x, fraction: 0.2), total: (0.5, 0.0, 0.0))],
          interactions: [{interactions}],
          integrator: overdamped(gamma: 1.0), dt: 0.01, stop: steps(60),
          protocol: [{protocol}], record: (series_every: 20, vtk: false))"
    )
}

#[test]
fn an_interaction_switched_off_runs_as_the_scene_without_it() {
    let dir = tempfile::tempdir().unwrap();
    let contact_law = "soft_sphere(a: 1e-2, n: 1.2, cutoff: 0.3)";
    let without = run(&contact("", ""), &dir.path().join("without"));
    let off = run(
        &contact(
            "off(at: 0.0, effect: \"interactions/soft_sphere\")",
            contact_law,
        ),
        &dir.path().join("off"),
    );
    assert_eq!(positions(&without), positions(&off));
    let with = run(&contact("", contact_law), &dir.path().join("with"));
    assert_ne!(
        positions(&without),
        positions(&with),
        "the contact acts in this scene"
    );
    let back = run(
        &contact(
            "off(at: 0.0, effect: \"interactions/soft_sphere\"), on(at: 0.3, effect: \"interactions/soft_sphere\")",
            contact_law,
        ),
        &dir.path().join("back"),
    );
    assert_ne!(positions(&without), positions(&back));
    let (header, rows) = series(&dir.path().join("back"));
    let c = header
        .iter()
        .position(|h| h == "protocol.interactions/soft_sphere")
        .unwrap();
    let on: Vec<f64> = rows.iter().map(|r| r[c]).collect();
    assert_eq!(on, [0.0, 0.0, 1.0, 1.0]);
}
