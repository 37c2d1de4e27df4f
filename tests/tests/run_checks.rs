//! The run checks (issue 11, `oif_scenarios::checks`): each hard case of `tests/hard-cases/`
//! ends with the exit status and the diagnosis it deserves, the control case and every
//! built-in scene (shortened) are not flagged, and the fluid guard keeps a state without
//! negative densities.

use oif_scenarios::error::UnstableKind;
use oif_scenarios::{LoadOptions, RunError, Scene, SceneSource, load, runner};
use std::path::PathBuf;

fn hard_case(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("hard-cases")
        .join(file)
}

fn options() -> LoadOptions {
    LoadOptions {
        mesh_dir: oif_scenarios::meshes::MeshDir::built_in(),
        ..LoadOptions::default()
    }
}

/// The hard case `file` with `checks` added as its last section.
fn with_checks(file: &str, checks: &str) -> SceneSource {
    let text = std::fs::read_to_string(hard_case(file)).unwrap();
    let end = text.trim_end().rfind(')').unwrap();
    let mut src = SceneSource::find(hard_case(file).to_str().unwrap()).unwrap();
    src.text = format!("{}    checks: {checks},\n)\n", &text[..end]);
    src
}

fn load_case(file: &str) -> Scene {
    let src = SceneSource::find(hard_case(file).to_str().unwrap()).unwrap();
    load(&src, &options()).unwrap_or_else(|e| panic!("{file}: {e}"))
}

/// Runs `scene` into a temporary folder; the error and `summary.json`.
fn run(scene: &mut Scene) -> (Result<runner::Outcome, RunError>, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let r = runner::run(scene, Some(dir.path()), &mut |_, _| {});
    let summary =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    (r, summary)
}

fn unstable(r: Result<runner::Outcome, RunError>) -> oif_scenarios::error::Unstable {
    match r {
        Err(RunError::Unstable(u)) => u,
        Err(e) => panic!("expected exit 3, got {e}"),
        Ok(o) => panic!("expected exit 3, the run ended after {} steps", o.steps),
    }
}

#[test]
fn the_overdamped_oscillation_of_a_stiff_sphere_is_dt_too_large() {
    let mut s = load_case("stiff-sphere-overdamped.ron");
    let (r, summary) = run(&mut s);
    let u = unstable(r);
    assert_eq!(u.kind, UnstableKind::DtTooLarge, "{u}");
    assert!(u.detail.contains("dt too large"), "{u}");
    assert_eq!(summary["status"], "unstable");
    assert_eq!(summary["diagnosis"]["kind"], "dt_too_large");
    // The state kept is that of the last check that passed, before the failing one.
    assert!(s.sim.step_count() < u.step);
    assert!(s.sim.step_count().is_multiple_of(10));
}

#[test]
fn the_same_sphere_below_the_stable_dt_is_not_flagged() {
    let mut src = with_checks("stiff-sphere-overdamped.ron", "()");
    src.text = src.text.replace("dt: 1.2e-4", "dt: 0.8e-4");
    let mut s = load(&src, &options()).unwrap();
    s.stop.max_steps = 1000;
    let (r, summary) = run(&mut s);
    r.unwrap();
    assert_eq!(summary["status"], "done");
}

#[test]
fn the_proportional_flutter_of_rbc670_is_the_laws_not_the_time_step() {
    let mut s = load_case("rbc670-proportional-flutter.ron");
    let (r, summary) = run(&mut s);
    let u = unstable(r);
    assert_eq!(u.kind, UnstableKind::LawsUnstable, "{u}");
    for needle in [
        "these laws are unstable here",
        "lowering dt will not help",
        "non-conservative",
        "volume_proportional",
        "global_area_proportional",
        "stretching",
        "bending",
    ] {
        assert!(u.detail.contains(needle), "`{needle}` missing: {u}");
    }
    assert_eq!(summary["diagnosis"]["kind"], "laws_unstable");
}

#[test]
fn the_uniform_volume_control_of_rbc670_ends_done() {
    let mut s = load_case("rbc670-uniform-volume.ron");
    let (r, summary) = run(&mut s);
    let o = r.unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(o.steps, 100_000);
    assert_eq!(summary["status"], "done");
    assert!(summary["diagnosis"].is_null());
}

#[test]
fn the_sphere_stretched_ten_times_degenerates() {
    let mut s = load_case("sphere-10x.ron");
    let (r, _) = run(&mut s);
    let u = unstable(r);
    assert_eq!(u.kind, UnstableKind::MeshDegenerate, "{u}");
}

#[test]
fn a_mirroring_deformation_is_refused_at_load_time() {
    let src = SceneSource::find(hard_case("mirrored.ron").to_str().unwrap()).unwrap();
    let e = load(&src, &options()).unwrap_err();
    let text = e.to_string();
    assert!(text.contains("inside out"), "{text}");
    assert!(text.contains("odd number of negative factors"), "{text}");
    assert_eq!(RunError::from(e).exit_code(), 2);
}

#[test]
fn the_taylor_green_vortex_at_mach_0_8_fails_the_mach_check() {
    let mut s = load_case("taylor-green-late-guard.ron");
    let (r, summary) = run(&mut s);
    let u = unstable(r);
    assert_eq!(u.kind, UnstableKind::FlowTooFast, "{u}");
    assert!(u.fluid);
    assert_eq!(summary["diagnosis"]["kind"], "flow_too_fast");
    assert_eq!(s.sim.step_count(), 0);
}

fn densities_positive(s: &Scene) -> bool {
    s.sim
        .fluid()
        .unwrap()
        .lattice
        .density_field()
        .iter()
        .all(|r| r.is_finite() && *r > 0.0)
}

#[test]
fn the_fluid_guard_keeps_the_state_before_the_lb_step_that_made_a_negative_density() {
    // The guard alone (no check before the failing step): step until it fires.
    let mut src = with_checks("taylor-green-late-guard.ron", "(mach: off)");
    src.text = src.text.replace(
        "record: (series_every: 1, vtk_every: 1)",
        "record: (series_every: 100000, vtk: false)",
    );
    let mut s = load(&src, &options()).unwrap();
    let u = loop {
        if let Err(u) = s.sim.step() {
            break u;
        }
    };
    assert!(u.fluid, "{u}");
    assert!(densities_positive(&s), "{u}");
    assert_eq!(s.sim.step_count() + 2, u.step, "{u}");
}

#[test]
fn the_last_written_fluid_state_has_no_negative_density() {
    // With outputs at every step the checks refuse the bad state before it is written.
    // The `.vti` files are read as text below: ASCII frames.
    let mut src = with_checks("taylor-green-late-guard.ron", "(mach: off)");
    src.text = src
        .text
        .replace("vtk_every: 1)", "vtk_every: 1, vtk_format: ascii)");
    assert!(src.text.contains("vtk_format: ascii"), "{}", src.text);
    let mut s = load(&src, &options()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let u = unstable(runner::run(&mut s, Some(dir.path()), &mut |_, _| {}));
    assert!(densities_positive(&s), "{u}");
    let mut vti: Vec<_> = std::fs::read_dir(dir.path().join("vtk"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "vti"))
        .collect();
    vti.sort();
    let last = std::fs::read_to_string(vti.last().unwrap()).unwrap();
    let density = last.split("Name=\"density\"").nth(1).unwrap();
    let values = density
        .split('>')
        .nth(1)
        .unwrap()
        .split('<')
        .next()
        .unwrap();
    let min = values
        .split_whitespace()
        .map(|v| v.parse::<f64>().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(min > 0.0, "the last .vti holds density {min}");
}

#[test]
fn no_built_in_scene_is_flagged_in_a_shortened_run() {
    for name in oif_scenarios::scene::builtin_names() {
        let src = SceneSource::find(name).unwrap();
        let mut s = load(&src, &options()).unwrap_or_else(|e| panic!("{name}: {e}"));
        // Heavy scenes (a fluid coupled to a fine membrane) get fewer steps.
        let heavy = s.sim.fluid().is_some() && !s.sim.objects().is_empty();
        s.stop.max_steps = s.stop.max_steps.min(if heavy { 200 } else { 1500 });
        let (r, summary) = run(&mut s);
        if let Err(e) = r {
            panic!("{name}: {e}");
        }
        assert_ne!(summary["status"], "unstable", "{name}");
    }
}

#[test]
fn an_unknown_check_or_a_bad_threshold_is_refused() {
    for (checks, needle) in [
        ("(wobble: off)", "wobble"),
        ("(min_quality: on(below: 2.0))", "min_quality"),
        ("(every: 0)", "every"),
    ] {
        let src = with_checks("stiff-sphere-overdamped.ron", checks);
        let e = load(&src, &options()).unwrap_err().to_string();
        assert!(e.contains(needle), "{checks}: {e}");
    }
    let src = with_checks(
        "stiff-sphere-overdamped.ron",
        "(oscillation: off, min_quality: on(below: 0.01))",
    );
    assert!(load(&src, &options()).is_ok());
}

/// `lb/poiseuille-slab` from rest with a Mach limit that its accelerating flow crosses after
/// a hundred-odd LB steps, checked (and written) every 7 steps, stopped after `stop`.
fn accelerating_slab(stop: &str) -> Scene {
    let mut src = SceneSource::find("lb/poiseuille-slab").unwrap();
    src.text = src
        .text
        .replace("stop: time(200.0)", &format!("stop: {stop}"))
        .replace(
            "series_every: 100, vtk_every: 1000",
            "series_every: 7, vtk_every: 7",
        );
    let end = src.text.trim_end().rfind(')').unwrap();
    src.text = format!(
        "{}    checks: (mach: on(warn: 0.01, fail: 0.012)),\n)\n",
        &src.text[..end]
    );
    load(&src, &options()).unwrap()
}

/// The step of `s` and its fluid's whole state as bits (populations, force fields, boundary
/// momenta), from an exact copy.
fn exact_state(s: &Scene) -> (u64, Vec<u64>) {
    let mut snap = oif_core::fluid::FluidSnapshot::default();
    s.sim.fluid().unwrap().lattice.save_state(&mut snap);
    let mut bits: Vec<u64> = match &snap.populations {
        oif_core::fluid::Populations::F64(p) => p.iter().map(|x| x.to_bits()).collect(),
        oif_core::fluid::Populations::F32(p) => p.iter().map(|x| u64::from(x.to_bits())).collect(),
    };
    bits.push(snap.steps);
    for v in [
        &snap.pending_forces,
        &snap.last_forces,
        &snap.boundary_momentum,
    ] {
        bits.extend(v.iter().flatten().map(|x| x.to_bits()));
    }
    (s.sim.step_count(), bits)
}

#[test]
fn the_state_a_failed_check_puts_back_is_the_one_a_run_stopped_at_that_step_writes() {
    // The checks' last passed state is replayed from the simulation's one lattice copy: it
    // must hold the bits of the run that stops there, and write the same last frame.
    let mut failing = accelerating_slab("time(200.0)");
    let dir_a = tempfile::tempdir().unwrap();
    let u = unstable(runner::run(
        &mut failing,
        Some(dir_a.path()),
        &mut |_, _| {},
    ));
    assert_eq!(u.kind, UnstableKind::FlowTooFast, "{u}");
    let passed = failing.sim.step_count();
    assert_eq!(passed + 7, u.step, "{u}");
    // Far enough that the lattice copy was refreshed at a passed check step and the replay
    // starts from a later copy than the start.
    assert!(
        passed > 2 * oif_scenarios::simulation::SNAPSHOT_EVERY,
        "{u}"
    );
    let mut stopped = accelerating_slab(&format!("steps({passed})"));
    let dir_b = tempfile::tempdir().unwrap();
    runner::run(&mut stopped, Some(dir_b.path()), &mut |_, _| {}).unwrap();
    assert_eq!(stopped.sim.step_count(), passed);
    assert!(exact_state(&failing) == exact_state(&stopped));
    let frame = format!("vtk/fluid_{passed:08}.vti");
    let a = std::fs::read(dir_a.path().join(&frame)).unwrap();
    let b = std::fs::read(dir_b.path().join(&frame)).unwrap();
    assert!(a == b, "{frame} differs");
    let profile = |d: &tempfile::TempDir| std::fs::read(d.path().join("profile.csv")).unwrap();
    assert_eq!(profile(&dir_a), profile(&dir_b));
}
