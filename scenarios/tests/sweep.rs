//! `oif sweep` end to end: two time steps of a tiny membrane scene, an exact observable and
//! the observed order of a second-order LB case (`tests/sweep/poiseuille-bgk.ron`), and the
//! exit status 2 of a bad `--vary` path or value and of a bad `--observe` key, each naming
//! what is wrong and what is valid.

use std::path::Path;

mod common;
use common::{oif, text};

fn scene(name: &str) -> String {
    format!("{}/tests/sweep/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn two_time_steps_of_a_tiny_membrane_scene_are_two_rows_with_their_costs() {
    let dir = tempfile::tempdir().unwrap();
    let o = oif(
        &[
            "sweep",
            "paper/tetrahedron-uniform",
            "--vary",
            "dt=0.01,0.005",
            "--observe",
            "objects.0.centroid_displacement.0",
            "--observe",
            "series:max_force",
            "--steps",
            "300",
            "--out",
            "s",
        ],
        dir.path(),
    );
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("one at a time"), "{t}");
    let out = dir.path().join("s");
    let doc = read_json(&out.join("sweep.json"));
    let rows = doc["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{doc}");
    for (r, dt) in rows.iter().zip(["0.01", "0.005"]) {
        assert_eq!(r["values"][0], dt);
        assert_eq!(r["status"], "done", "{r}");
        let x = r["observed"][0].as_f64().unwrap();
        let f = r["observed"][1].as_f64().unwrap();
        assert!(x.is_finite() && f > 0.0, "{r}");
        assert!(r["wall_seconds"].as_f64().unwrap() > 0.0);
        assert!(r["peak_rss_bytes"].as_u64().unwrap() > 1 << 20, "{r}");
        // The prediction of `oif check` beside the run's own seconds.
        assert!(r["predicted_seconds"].as_f64().unwrap() > 0.0, "{r}");
        assert!(r["run_seconds"].as_f64().unwrap() > 0.0, "{r}");
        // Each member ran its own scene: 300 steps of its own dt.
        let s = read_json(&out.join(r["dir"].as_str().unwrap()).join("summary.json"));
        assert_eq!(s["steps"], 300);
        let time = s["time"].as_f64().unwrap();
        assert!(
            (time - 300.0 * dt.parse::<f64>().unwrap()).abs() < 1e-9,
            "{s}"
        );
    }
    // The two runs relax by different times, so they differ.
    assert_ne!(rows[0]["observed"][0], rows[1]["observed"][0]);
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.contains("seconds:integrate/overdamped"), "{header}");
    assert!(header.contains("peak_rss_mib"), "{header}");
    assert!(header.contains("predicted_seconds"), "{header}");
    assert_eq!(csv.lines().count(), 3);
    assert!(out.join("sweep.md").exists());
    // Two levels and no exact value: no errors, and the sweep says why.
    assert_eq!(rows[0]["errors"][0], serde_json::Value::Null);
    assert!(t.contains("give --exact"), "{t}");
}

#[test]
fn poiseuille_bgk_over_resolution_is_second_order_against_the_exact_peak_and_by_richardson() {
    let dir = tempfile::tempdir().unwrap();
    let o = oif(
        &[
            "sweep",
            &scene("poiseuille-bgk.ron"),
            "--vary",
            "fluid.resolution=1,2,4",
            "--observe",
            "fluid.max_velocity",
            "--exact",
            "fluid.max_velocity=0.02",
            "--target-error",
            "0.01",
            "--out",
            "s",
        ],
        dir.path(),
    );
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let out = dir.path().join("s");
    let doc = read_json(&out.join("sweep.json"));
    let rows = doc["rows"].as_array().unwrap();
    assert!(rows.iter().all(|r| r["status"] == "done"), "{doc}");
    // The refined members ran on the refined lattice with the box fixed.
    let s = read_json(
        &out.join(rows[2]["dir"].as_str().unwrap())
            .join("summary.json"),
    );
    assert_eq!(s["fluid"]["grid"], serde_json::json!([4, 24, 4]), "{s}");
    assert_eq!(s["fluid"]["agrid"], 0.25);
    let g = &doc["observables"][0]["groups"][0];
    let pairs: Vec<f64> = g["pair_orders"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(pairs.len(), 2, "{g}");
    assert!(pairs.iter().all(|p| (p - 2.0).abs() < 0.2), "{g}");
    let p = g["richardson"]["order"].as_f64().unwrap();
    assert!((p - 2.0).abs() < 0.2, "{g}");
    let limit = g["richardson"]["extrapolated"].as_f64().unwrap();
    assert!((limit - 0.02).abs() < 2e-4, "{g}");
    // Errors fall with resolution; the target is met by a measured setting.
    let e: Vec<f64> = rows
        .iter()
        .map(|r| r["rel_errors"][0].as_f64().unwrap())
        .collect();
    assert!(e[0] > e[1] && e[1] > e[2], "{e:?}");
    let best = doc["target"]["run"].as_str().expect("a run meets 1 %");
    let k = rows.iter().position(|r| r["dir"] == best).unwrap();
    assert!(
        e[k] <= 0.01 && e[..k].iter().all(|&x| x > 0.01),
        "{e:?} {best}"
    );
    assert!(t.contains("cheapest measured setting"), "{t}");
    for ext in ["png", "svg"] {
        assert!(out.join(format!("error-fluid-max-velocity.{ext}")).exists());
    }
}

#[test]
fn a_bad_vary_path_or_value_and_a_bad_observe_key_are_exit_2_naming_the_valid_choices() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        let mut a = vec!["sweep", "paper/tetrahedron-uniform", "--out", "s"];
        a.extend_from_slice(args);
        oif(&a, dir.path())
    };
    let o = run(&["--vary", "dtt=0.1,0.2", "--observe", "series:max_force"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("`dtt` does not exist"), "{t}");
    assert!(t.contains("dt") && t.contains("integrator"), "{t}");
    let o = run(&["--vary", "dt=0.1,fast", "--observe", "series:max_force"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("--vary dt=fast"), "{t}");
    let o = run(&["--vary", "dt=0.01,0.02", "--observe", "objects.0.volumee"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("--observe objects.0.volumee"), "{t}");
    assert!(t.contains("objects.0.volume,"), "{t}");
    let o = run(&["--vary", "dt=0.01,0.02", "--observe", "series:nope"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("series:max_force"), "{t}");
    let o = run(&[
        "--vary",
        "fluid.resolution=2",
        "--observe",
        "series:max_force",
    ]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("no `fluid`"), "{t}");
}

#[test]
fn set_changes_the_scene_of_every_member_before_the_knobs() {
    let dir = tempfile::tempdir().unwrap();
    let o = oif(
        &[
            "sweep",
            "paper/tetrahedron-uniform",
            "--set",
            "stop=steps(40)",
            "--set",
            "dt=0.02",
            "--vary",
            "dt=0.01,0.005",
            "--observe",
            "objects.0.centroid_displacement.0",
            "--out",
            "s",
        ],
        dir.path(),
    );
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let out = dir.path().join("s");
    let doc = read_json(&out.join("sweep.json"));
    assert_eq!(doc["set"][0], "stop=steps(40)", "{doc}");
    for (r, dt) in doc["rows"].as_array().unwrap().iter().zip([0.01, 0.005]) {
        // the shared stop rule, the knob's dt (it wins over the shared one)
        let s = read_json(&out.join(r["dir"].as_str().unwrap()).join("summary.json"));
        assert_eq!(s["steps"], 40, "{s}");
        assert!(
            (s["time"].as_f64().unwrap() - 40.0 * dt).abs() < 1e-9,
            "{s}"
        );
    }
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(
        md.contains("Every member with `--set stop=steps(40)`"),
        "{md}"
    );
    // a bad --set is exit 2 before anything runs
    let o = oif(
        &[
            "sweep",
            "paper/tetrahedron-uniform",
            "--set",
            "nope=1",
            "--vary",
            "dt=0.01",
            "--observe",
            "steps",
            "--out",
            "t",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(!dir.path().join("t/runs").exists());
}
