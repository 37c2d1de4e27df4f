//! The fluid accuracy study's observable and its failure: `summary.json`'s
//! `fluid.analytic.l2_error` of a small Taylor–Green vortex and a small square duct is the L2
//! error computed here, independently, from the lattice's velocity field, and falls at second
//! order; a moving wall has no analytic field; `oif study accuracy/fluid` is listed, and a
//! member that blows up stops the study with a typed error naming it.

use oif_scenarios::accuracy::fluid::{self, FlowPlan};
use oif_scenarios::sweep::member::Launcher;
use oif_scenarios::{LoadOptions, RunError, SceneSource, load, runner};
use serde_json::Value;
use std::f64::consts::PI;

mod common;
use common::{oif, text};

/// Runs `text` to its end in a temporary folder; its scene and `summary.json`.
fn run(name: &str, text: String) -> (oif_scenarios::Scene, Value) {
    let mut s = load(&SceneSource::from_text(name, text), &LoadOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    runner::run(&mut s, Some(dir.path()), &mut |_, _| {}).unwrap();
    let summary =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    (s, summary)
}

/// √(Σ|u − u*|² / Σ|u*|²) over the fluid nodes, with `exact(x, y, z)`.
fn l2(s: &oif_scenarios::Scene, exact: &dyn Fn(f64, f64, f64) -> [f64; 3]) -> f64 {
    let l = &s.sim.fluid().unwrap().lattice;
    let [nx, ny, nz] = l.grid();
    let (u, flags) = (l.velocity_field(), l.flags());
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let idx = i + nx * (j + ny * k);
                if flags[idx] != 0 {
                    continue;
                }
                let x = l.node_position([i, j, k]);
                let e = exact(x[0], x[1], x[2]);
                for a in 0..3 {
                    num += (u[idx][a] - e[a]).powi(2);
                    den += e[a] * e[a];
                }
            }
        }
    }
    (num / den).sqrt()
}

fn analytic(summary: &Value) -> &Value {
    &summary["fluid"]["analytic"]
}

#[test]
fn the_taylor_green_error_is_the_l2_error_of_the_field_and_falls_at_second_order() {
    let mut errors = Vec::new();
    for n in [16usize, 32] {
        // A 16 µm box at agrid 16/n, diffusive scaling: tau ∝ agrid².
        let agrid = 16.0 / n as f64;
        let tau = 0.4 * agrid * agrid;
        let text = format!(
            "(fluid: (grid: ({n}, {n}, 1), agrid: {agrid}, tau: {tau}, density: 1.0, \
             kinematic_viscosity: 1.0, initial: taylor_green(u0: 0.05)), stop: time(3.2), \
             record: (vtk: false))"
        );
        let (s, summary) = run("tg", text);
        let a = analytic(&summary);
        assert_eq!(a["flow"], "taylor_green", "{summary}");
        let t = a["time"].as_f64().unwrap();
        assert!((t - s.sim.fluid().unwrap().lattice.time()).abs() < 1e-12);
        let k = 2.0 * PI / 16.0;
        let amp = 0.05 * (-2.0 * k * k * t).exp();
        let mine = l2(&s, &|x, y, _| {
            [
                -amp * (k * x).cos() * (k * y).sin(),
                amp * (k * x).sin() * (k * y).cos(),
                0.0,
            ]
        });
        let got = a["l2_error"].as_f64().unwrap();
        assert!((got - mine).abs() < 1e-9 * mine, "{got} vs {mine}");
        assert!(got > 0.0 && got < 0.05, "{got}");
        assert!(a["max_error"].as_f64().unwrap() >= got * 0.5);
        // The largest |u*| over the node centres, a little under the amplitude.
        let peak = a["peak"].as_f64().unwrap();
        assert!(peak <= amp && peak > 0.9 * amp, "{peak} vs {amp}");
        errors.push(got);
    }
    let order = (errors[0] / errors[1]).log2();
    assert!((order - 2.0).abs() < 0.3, "order {order} ({errors:?})");
}

/// The plain series of the square duct (0, L)² (`integrators/tests/lb_flows.rs`).
fn square_duct(y: f64, z: f64, l: f64, f: f64, mu: f64) -> f64 {
    let a = 0.5 * l;
    let (yy, zz) = (y - a, z - a);
    let mut s = 0.0;
    let mut n = 1;
    while n < 400 {
        let nf = n as f64;
        let sign = if (n / 2) % 2 == 0 { 1.0 } else { -1.0 };
        let ratio = (nf * PI * zz / (2.0 * a)).cosh() / (nf * PI / 2.0).cosh();
        s += sign * (1.0 - ratio) * (nf * PI * yy / (2.0 * a)).cos() / nf.powi(3);
        n += 2;
    }
    16.0 * a * a * f / (mu * PI.powi(3)) * s
}

#[test]
fn the_duct_error_is_the_l2_error_against_the_series_solution() {
    // 8 × 8 fluid nodes between walls at y, z = 1 and 9, one node along x; 60 time units are
    // about 19 decay times of the slowest mode (L²/(2π²ν) ≈ 3.2).
    let text = "(fluid: (grid: (1, 10, 10), agrid: 1.0, tau: 0.1, density: 1.0, \
                kinematic_viscosity: 1.0, body_force_density: (0.01, 0.0, 0.0)), \
                boundaries: [(shape: complement(box(lower: (-1.0, 1.0, 1.0), upper: (2.0, 9.0, 9.0))))], \
                stop: time(60.0), record: (vtk: false))";
    let (s, summary) = run("duct", text.into());
    let a = analytic(&summary);
    assert_eq!(a["flow"], "duct", "{summary}");
    let mine = l2(&s, &|_, y, z| {
        [square_duct(y - 1.0, z - 1.0, 8.0, 0.01, 1.0), 0.0, 0.0]
    });
    let got = a["l2_error"].as_f64().unwrap();
    // The plain series stops at n = 400 (cosh overflows beyond): ~1e-8 of the field.
    assert!((got - mine).abs() < 1e-3 * mine, "{got} vs {mine}");
    // TRT's second-order walls: well under a percent at 8 nodes across.
    assert!(got > 0.0 && got < 0.01, "{got}");
    let peak = 0.073_671_35 * 0.01 * 64.0;
    assert!((a["peak"].as_f64().unwrap() - peak).abs() < 0.05 * peak);
}

#[test]
fn a_moving_wall_has_no_analytic_field() {
    let (_, summary) = run(
        "couette",
        "(fluid: (grid: (2, 10, 1), agrid: 1.0, tau: 0.1, density: 1.0, kinematic_viscosity: 1.0), \
         boundaries: [(shape: wall(normal: (0.0, 1.0, 0.0), offset: 1.0)), \
                      (shape: wall(normal: (0.0, -1.0, 0.0), offset: -9.0), velocity: (0.01, 0.0, 0.0))], \
         stop: steps(5), record: (vtk: false))"
            .into(),
    );
    assert!(summary["fluid"].is_object(), "{summary}");
    assert!(analytic(&summary).is_null(), "{summary}");
}

#[test]
fn the_study_is_listed() {
    let dir = tempfile::tempdir().unwrap();
    let o = oif(&["list", "studies"], dir.path());
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("accuracy/fluid"), "{t}");
}

#[test]
fn a_member_that_blows_up_stops_the_study_with_a_typed_error_naming_it() {
    // The blow-up of `tests/tests/lb_scenes.rs`: a strong vortex in a nearly inviscid BGK fluid.
    let plan = [FlowPlan {
        key: "blowup".into(),
        title: "Blow-up".into(),
        scene: "lb/taylor-green".into(),
        set: [
            "fluid.grid=(16, 16, 1)",
            "fluid.tau=1.0",
            "fluid.kinematic_viscosity=1e-5",
            "fluid.initial=taylor_green(u0: 0.5)",
            "stop=steps(20000)",
            "record.vtk=false",
        ]
        .map(String::from)
        .to_vec(),
        nodes_at_1: 16.0,
        resolutions: vec!["1".into()],
        collisions: vec!["bgk".into()],
        precisions: vec!["f64".into()],
        note: String::new(),
    }];
    let launcher = Launcher {
        exe: env!("CARGO_BIN_EXE_oif").into(),
        global: Vec::new(),
    };
    let dir = tempfile::tempdir().unwrap();
    let err = fluid::run_plan(dir.path(), &plan, &launcher).unwrap_err();
    let RunError::Study { study, message } = &err else {
        panic!("expected RunError::Study, got {err}")
    };
    assert_eq!(study, "accuracy/fluid");
    assert!(message.contains("the blowup member"), "{message}");
    assert!(
        message.contains("runs/000") && message.contains("ended `unstable`"),
        "{message}"
    );
    assert!(
        message.contains("hint:") && message.contains("stderr.txt"),
        "{message}"
    );
    assert_eq!(err.exit_code(), 1);
    // The member's own folder holds what it wrote.
    assert!(dir.path().join("blowup/runs/000/summary.json").exists());
}
