//! The built-in lattice-Boltzmann scenes and the fluid's place in a run: every `lb/*` scene
//! loads and validates; `lb/poiseuille-slab` run end to end reproduces the analytic parabola
//! from its `profile.csv`; a fluid that blows up stops the run with exit status 3 naming the
//! node and step and leaves the last good state; membranes next to a fluid are not coupled to it.

use oif_scenarios::{LoadOptions, RunError, SceneSource, load, runner};
use serde_json::Value;

fn builtin(name: &str) -> oif_scenarios::Scene {
    load(&SceneSource::find(name).unwrap(), &LoadOptions::default())
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn every_builtin_lb_scene_loads_and_validates() {
    let names: Vec<&str> = oif_scenarios::scene::builtin_names()
        .into_iter()
        .filter(|n| n.starts_with("lb/"))
        .collect();
    assert_eq!(
        names,
        [
            "lb/poiseuille-slab",
            "lb/poiseuille-duct",
            "lb/couette",
            "lb/taylor-green",
            "lb/channel-constriction"
        ]
    );
    for name in names {
        let s = builtin(name);
        assert_eq!(s.sim.plan().names(), ["fluid/lb"], "{name}");
        assert!(s.sim.objects().is_empty(), "{name}");
        let f = s.sim.fluid().unwrap();
        let r = &f.report;
        assert!(r.tau_plus > 0.5, "{name}: {r}");
        assert!(r.warnings.is_empty(), "{name}: {r}");
        // Every built-in flow is slow in lattice units: Mach estimate known and small.
        let mach = r.mach_estimate.unwrap_or(f64::INFINITY);
        assert!(mach > 0.0 && mach < 0.1, "{name}: Mach {mach}");
        assert_eq!(f.every, 1);
        assert_eq!(s.sim.dt(), f.lattice.params().tau, "{name}");
    }
    // The narrowing leaves 7 µm open above the bottom wall at y = 1.
    let s = builtin("lb/channel-constriction");
    let walls = &s.sim.fluid().unwrap().report.walls;
    for (axis, at) in [
        (1, 1.0),
        (1, 17.0),
        (2, 1.0),
        (2, 17.0),
        (1, 8.0),
        (0, 30.0),
        (0, 40.0),
    ] {
        assert!(
            walls.iter().any(|w| w.axis == axis && w.position == at),
            "no wall {axis} = {at}: {walls:?}"
        );
    }
}

#[test]
fn poiseuille_slab_reproduces_the_analytic_parabola() {
    let mut s = builtin("lb/poiseuille-slab");
    let fluid = s.sim.fluid().unwrap();
    let p = fluid.lattice.params().clone();
    // The channel between the two halfway wall planes normal to y.
    let mut ys: Vec<f64> = fluid
        .report
        .walls
        .iter()
        .filter(|w| w.axis == 1)
        .map(|w| w.position)
        .collect();
    ys.sort_by(f64::total_cmp);
    assert_eq!(ys.len(), 2, "{:?}", fluid.report.walls);
    let (y0, y1) = (ys[0], ys[1]);
    let h = y1 - y0;
    let f = p.body_force_density[0];
    let (rho, nu) = (p.density, p.kinematic_viscosity);
    let peak = f * h * h / (8.0 * rho * nu);

    let dir = tempfile::tempdir().unwrap();
    runner::run(&mut s, Some(dir.path()), &mut |_, _| {}).unwrap();
    let csv = std::fs::read_to_string(dir.path().join("profile.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("y,ux"));
    let rows: Vec<(f64, f64)> = lines
        .map(|l| {
            let (y, u) = l.split_once(',').unwrap();
            (y.parse().unwrap(), u.parse().unwrap())
        })
        .collect();
    // One row per layer of fluid nodes, all inside the channel.
    assert_eq!(rows.len(), (h / p.agrid).round() as usize);
    assert!(rows.iter().all(|(y, _)| *y > y0 && *y < y1));
    let mut max: f64 = 0.0;
    for &(y, u) in &rows {
        let exact = f / (2.0 * rho * nu) * (y - y0) * (y1 - y);
        assert!(
            (u - exact).abs() < 1e-6 * peak,
            "u_x({y}) = {u}, analytic {exact}"
        );
        max = max.max(u);
    }
    // Nine layers: the middle one sits on the centre line.
    assert!((max - peak).abs() < 1e-6 * peak, "peak {max} vs {peak}");
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert!((summary["fluid"]["max_velocity"].as_f64().unwrap() - peak).abs() < 1e-6 * peak);
}

fn finite_numbers(v: &Value) -> bool {
    match v {
        Value::Number(n) => n.as_f64().is_some_and(f64::is_finite),
        Value::Array(a) => a.iter().all(finite_numbers),
        Value::Object(o) => o.values().all(finite_numbers),
        _ => true,
    }
}

#[test]
fn a_fluid_that_blows_up_stops_with_exit_3_naming_node_and_step() {
    // A strong vortex in a nearly inviscid BGK fluid (tau+ = 0.50003): it blows up at LB step
    // 40, found by the lattice while streaming (at u0 = 0.45, since the vortex starts at its
    // own pressure, it lasts to the run checks of step 100, which find it first).
    let text = "(fluid: (grid: (16, 16, 1), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 1e-5, \
                 collision: bgk, initial: taylor_green(u0: 0.5)), stop: steps(20000), record: (vtk: false))";
    let mut s = load(
        &SceneSource::from_text("lb-blowup", text.into()),
        &LoadOptions::default(),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let err = runner::run(&mut s, Some(dir.path()), &mut |_, _| {}).unwrap_err();
    assert_eq!(err.exit_code(), 3);
    let RunError::Unstable(u) = &err else {
        panic!("expected Unstable, got {err}")
    };
    assert!(u.fluid && u.step > 1 && u.step < 20000, "{u:?}");
    assert!(
        u.detail.contains("node (") && u.detail.contains(", 0) at ("),
        "{u}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains(&format!(
            "numerically unstable at step {}: the fluid",
            u.step
        )) && msg.contains("hint:"),
        "{msg}"
    );
    // The last good state, with finite numbers and the mass of the start: the lattice finds a
    // bad density while it streams in the populations that the previous LB step made, so the
    // state kept is the one before that step, two steps before the failing one.
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["steps"], u.step - 2);
    assert_eq!(summary["fluid"]["lb_steps"], u.step - 2);
    assert!(finite_numbers(&summary), "{summary}");
    let (m, m0) = (
        summary["fluid"]["mass"].as_f64().unwrap(),
        summary["fluid"]["initial_mass"].as_f64().unwrap(),
    );
    assert!((m - m0).abs() < 1e-9 * m0, "{m} vs {m0}");
}

#[test]
fn membranes_next_to_a_fluid_move_exactly_as_without_it() {
    let object = "(name: \"cell\", mesh: icosphere(level: 1), deform: [scale(factors: (1.3, 1.0, 0.8))], \
                  moduli: [local_area_uniform(kal: 1.0), volume_uniform(kv: 1.0)])";
    let membrane = format!(
        "(objects: [{object}], integrator: verlet(damping: 1.0), dt: 0.01, stop: steps(40))"
    );
    let both = format!(
        "(objects: [{object}], integrator: verlet(damping: 1.0), dt: 0.01, stop: steps(40), \
         fluid: (grid: (6, 6, 6), agrid: 1.0, tau: 0.02, density: 1.0, kinematic_viscosity: 5.0, initial: uniform(velocity: (1.0, 0.0, 0.0))))"
    );
    let run = |text: String| {
        let mut s = load(
            &SceneSource::from_text("side-by-side", text),
            &LoadOptions::default(),
        )
        .unwrap();
        runner::run(&mut s, None, &mut |_, _| {}).unwrap();
        s
    };
    let a = run(membrane);
    let b = run(both);
    assert_eq!(a.sim.particles().positions, b.sim.particles().positions);
    let f = b.sim.fluid().unwrap();
    assert_eq!(f.lattice.steps(), 20);
    // And the fluid kept its uniform flow (periodic box, no force): nothing pushed it.
    assert!((f.lattice.max_velocity() - 1.0).abs() < 1e-12);
}

/// The bits of a lattice's velocity field and mass.
fn lattice_bits(l: &dyn oif_integrators::lb::LatticeFluid) -> (Vec<[u64; 3]>, u64) {
    let v = l
        .velocity_field()
        .iter()
        .map(|u| u.map(f64::to_bits))
        .collect();
    (v, l.total_mass().to_bits())
}

#[test]
fn a_scene_fluid_lends_itself_as_dyn_fluid_and_its_snapshot_continues_bit_for_bit() {
    use oif_core::Vec3;
    use oif_core::fluid::{Fluid, FluidSnapshot};
    for name in ["lb/couette", "lb/taylor-green"] {
        let mut s = builtin(name);
        let state = s.sim.fluid_mut().unwrap();
        // what a coupling holds: the scene's lattice as a plain fluid
        let fluid: &mut dyn Fluid = &mut *state.lattice;
        let x = [Vec3::new(3.0, 4.0, 1.0), Vec3::new(7.5, 2.5, 0.5)];
        fluid.spread(&x, &[Vec3::new(1e-3, 0.0, 0.0), Vec3::new(0.0, -2e-3, 0.0)]);
        fluid.step().unwrap();
        fluid.spread(&x, &[Vec3::new(0.0, 1e-3, 0.0), Vec3::new(2e-3, 0.0, 0.0)]);
        let mut snap = FluidSnapshot::default();
        fluid.save_state(&mut snap);
        for _ in 0..5 {
            fluid.step().unwrap();
        }
        let mut u = [Vec3::zeros(); 2];
        fluid.interpolate(&x, &mut u);
        let expected = lattice_bits(&*state.lattice);
        let fluid: &mut dyn Fluid = &mut *state.lattice;
        fluid.restore_state(&snap).unwrap();
        for _ in 0..5 {
            fluid.step().unwrap();
        }
        let mut again = [Vec3::zeros(); 2];
        fluid.interpolate(&x, &mut again);
        assert_eq!(u, again, "{name}");
        assert_eq!(lattice_bits(&*state.lattice), expected, "{name}");
        assert_eq!(state.lattice.steps(), 6, "{name}");
    }
}
