//! The scene's `loads` (`oif_forces::load`): a pair of opposite loads on the 5 % of nodes at
//! each end of a cell, as in an optical-tweezers stretch, adds exactly its total force to its
//! set, leaves the object force-free, stretches the cell along the axis and narrows it across,
//! more for a larger force; its energy is in the run's (no false energy growth), and its laws
//! are named in the plan and the series.

use oif_core::Vec3;
use oif_scenarios::{LoadOptions, Scene, SceneSource, load};

/// A sphere pulled along x at both ends by `f` each, relaxed by damped Verlet.
fn pulled(f: f64, steps: u64) -> String {
    format!(
        "(objects: [(name: \"cell\", mesh: icosphere(level: 3, radius: 2.0),
            moduli: [stretching(ks: 0.5), bending(kb: 0.05), local_area_uniform(kal: 0.5),
                     global_area_uniform(kag: 1.0), volume_uniform(kv: 1.0)])],
          loads: [
            (object: \"cell\", nodes: largest(axis: x, fraction: 0.05), total: ({f}, 0.0, 0.0)),
            (object: \"cell\", nodes: smallest(axis: x, fraction: 0.05), total: ({}, 0.0, 0.0)),
          ],
          integrator: verlet(damping: 2.0), dt: 0.02, stop: steps({steps}),
          record: (series_every: 50))",
        -f
    )
}

fn scene(text: &str) -> Scene {
    load(
        &SceneSource::from_text("loads", text.to_owned()),
        &LoadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_loads_add_their_totals_to_their_sets_and_leave_the_cell_force_free() {
    let s = scene(&pulled(0.4, 10));
    let names = s.sim.plan().names();
    assert!(
        names.iter().any(|n| n == "cell/load") && names.iter().any(|n| n == "cell/load#2"),
        "{names:?}"
    );
    // At the rest shape the moduli add nothing: the forces are the loads alone.
    let f = &s.sim.particles().forces;
    let x = &s.sim.particles().positions;
    let (mut plus, mut minus, mut loaded) = (Vec3::zeros(), Vec3::zeros(), 0);
    for (fi, xi) in f.iter().zip(x) {
        if fi.norm() > 1e-9 {
            loaded += 1;
            if xi.x > 0.0 { plus += fi } else { minus += fi }
        }
    }
    // 5 % of 642 nodes at each end
    assert_eq!(loaded, 2 * 32);
    assert!((plus - Vec3::new(0.4, 0.0, 0.0)).norm() < 1e-9, "{plus}");
    assert!((minus + Vec3::new(0.4, 0.0, 0.0)).norm() < 1e-9, "{minus}");
}

#[test]
fn a_larger_force_stretches_the_cell_more_and_the_run_passes_its_checks() {
    let mut extents = Vec::new();
    for f in [0.0, 0.2, 0.4] {
        let mut s = scene(&pulled(f, 1500));
        let dir = tempfile::tempdir().unwrap();
        let o = oif_scenarios::runner::run(&mut s, Some(dir.path()), &mut |_, _| {})
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(o.steps, 1500);
        let summary: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join("summary.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(summary["status"], "done", "{summary}");
        let e = &summary["objects"][0]["extent"];
        let (ax, tr) = (e[0].as_f64().unwrap(), e[1].as_f64().unwrap());
        // the load's energy is reported (negative: it does work on the cell)
        let energy = summary["objects"][0]["energies"]["load"].as_f64().unwrap();
        assert!(f == 0.0 || energy < 0.0, "{summary}");
        // force-free: the centroid stays
        let c = &summary["objects"][0]["centroid"];
        assert!(c[0].as_f64().unwrap().abs() < 1e-9, "{c}");
        extents.push((ax, tr));
    }
    assert!(
        (extents[0].0 - 4.0).abs() < 1e-6 && (extents[0].1 - 4.0).abs() < 1e-6,
        "{extents:?}"
    );
    assert!(
        extents[0].0 < extents[1].0 && extents[1].0 < extents[2].0,
        "axial: {extents:?}"
    );
    assert!(
        extents[0].1 > extents[1].1 && extents[1].1 > extents[2].1,
        "transverse: {extents:?}"
    );
}
