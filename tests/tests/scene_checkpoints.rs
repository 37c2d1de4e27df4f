//! Checkpoints (`scenarios/src/run/checkpoint.rs`): a run of 2N steps and a run of N steps resumed
//! for N give the same bits — the final `state.bin`, `series.csv`, the VTK files and their
//! collections, the outlines and the numbers of `summary.json` — for a membrane alone (with
//! outlines), a fluid alone, Langevin noise, and the friction and immersed-boundary couplings;
//! an interrupted run writes its outputs so far and a checkpoint it resumes from with the same
//! bits; `series.csv` is on disk as the run goes; and a checkpoint of another format version,
//! a damaged one or one of another scene is refused with a typed error (exit status 2).
//!
//! The signals themselves (SIGINT, SIGTERM, `kill -9`) are sent to the `oif` binary in
//! `scenarios/tests/checkpoint_signals.rs`.

use oif_scenarios::checkpoint::{self, CheckpointError, Checkpointer};
use oif_scenarios::overrides::Override;
use oif_scenarios::runner::{self, Control};
use oif_scenarios::{LoadOptions, RunError, Scene, SceneSource, load};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A damped membrane with VTK files and outlines (off the series and VTK schedule at N).
const MEMBRANE: &str = "(objects: [(name: \"cell\", mesh: icosphere(level: 2),
      deform: [scale(factors: (1.4, 1.0, 0.7))],
      moduli: [stretching(ks: 1.0), bending(kb: 0.05), local_area_uniform(kal: 1.0), global_area_proportional(kag: 1.0), volume_uniform(kv: 1.0)],
      mass: 1.0)],
    integrator: verlet(damping: 0.5), dt: 0.05, stop: steps(1000),
    record: (series_every: 4, vtk: true, vtk_every: 7, outlines: (normal: z, at: [0.3, 1.2, 2.5])))";

/// A fluid alone: a decaying shear wave between two walls, one of them moving.
const FLUID: &str =
    "(fluid: (grid: (4, 10, 4), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1,
      initial: shear(rate: 0.005, y0: 5.0)),
    boundaries: [(shape: wall(normal: (0.0, 1.0, 0.0), offset: 1.0)),
      (shape: wall(normal: (0.0, -1.0, 0.0), offset: -9.0), velocity: (0.05, 0.0, 0.0))],
    stop: steps(1000), record: (series_every: 3, vtk_every: 5))";

/// Langevin noise on a membrane: the random stream must continue where it stopped.
const LANGEVIN: &str = "(objects: [(name: \"cell\", mesh: icosphere(level: 2),
      moduli: [stretching(ks: 1.0), bending(kb: 0.05), volume_uniform(kv: 1.0)], mass: 1.0)],
    integrator: langevin(gamma: 1.0, kT: 0.01, seed: 42), dt: 0.05, stop: steps(1000),
    record: (series_every: 2))";

/// A capsule in a periodic box, friction-coupled, the fluid stepping every second step: N odd
/// stops between the spread and the fluid step that reads it.
const FRICTION: &str = "(fluid: (grid: (10, 10, 10), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1666666,
      body_force_density: (0.001, 0.0, 0.0)),
    coupling: friction(gamma: 0.2), integrator: verlet(damping: 0.0), dt: 0.5,
    objects: [(name: \"capsule\", mesh: icosphere(level: 2, radius: 2.5),
      place: (translate: (5.3, 4.8, 5.1)), deform: [scale(factors: (1.3, 1.0, 0.8))],
      moduli: [stretching(ks: 0.05), bending(kb: 0.005), local_area_proportional(kal: 0.05), volume_uniform(kv: 0.5)], mass: 1.0)],
    stop: steps(1000), record: (series_every: 2, vtk: true, vtk_every: 4))";

/// The same capsule carried by the fluid (immersed boundary), with outlines.
const IBM: &str = "(fluid: (grid: (10, 10, 10), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1666666,
      body_force_density: (0.001, 0.0, 0.0)),
    coupling: immersed_boundary(kernel: roma3),
    objects: [(name: \"capsule\", mesh: icosphere(level: 2, radius: 2.5),
      place: (translate: (5.3, 4.8, 5.1)), deform: [scale(factors: (1.3, 1.0, 0.8))],
      moduli: [stretching(ks: 0.05), bending(kb: 0.005), local_area_proportional(kal: 0.05), volume_uniform(kv: 0.5)])],
    stop: steps(1000), record: (series_every: 3, vtk: true, vtk_every: 5, outlines: (normal: z, at: [4.0, 11.0])))";

/// A suspension: red cells seeded between two walls, soft-sphere contact between them and
/// with the walls, immersed boundary, body force, the `suspension` columns (whose averages
/// `summary.json` reads back from the whole `series.csv`).
const SUSPENSION: &str = "(templates: { \"rbc\": (mesh: rbc(level: 1, radius: 2.0),
      moduli: [stretching(ks: 0.01), bending(kb: 0.01), local_area_proportional(kal: 0.01), volume_uniform(kv: 0.5)],
      walls: soft_sphere(a: 1e-3, n: 1.2, cutoff: 0.5)) },
    seeding: [(template: \"rbc\", count: 3, region: fluid, gap: 0.3, seed: 5)],
    interactions: [soft_sphere(a: 1e-3, n: 1.2, cutoff: 0.5)],
    fluid: (grid: (12, 10, 8), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1666666,
      body_force_density: (0.001, 0.0, 0.0)),
    coupling: immersed_boundary(kernel: trilinear),
    boundaries: [(shape: wall(normal: (0.0, 1.0, 0.0), offset: 1.0)), (shape: wall(normal: (0.0, -1.0, 0.0), offset: -9.0))],
    stop: steps(1000),
    record: (series_every: 3, vtk: true, vtk_every: 5, suspension: (across: y, flow: x, average_from: 4.0)))";

/// Runs scene `text` afresh into `out` for `steps` steps, a checkpoint every `every`.
fn run_fresh(
    text: &str,
    steps: u64,
    every: u64,
    out: &Path,
    interrupt: Option<&AtomicUsize>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<runner::Outcome, RunError> {
    let src = SceneSource::from_text("ckpt", text.to_owned());
    let opts = LoadOptions::default();
    let mut scene = load(&src, &opts).unwrap_or_else(|e| panic!("{e}"));
    scene.stop.max_steps = steps;
    let checkpointer = Checkpointer::new(out, &src, &opts, steps, Some(every));
    runner::run_with(
        &mut scene,
        Some(out),
        Control {
            checkpoint: Some(checkpointer),
            resume: None,
            interrupt,
        },
        progress,
    )
}

/// Resumes the run in `out` for at most `steps` more steps.
fn resume(out: &Path, steps: Option<u64>) -> Result<runner::Outcome, RunError> {
    resume_with(out, steps, &[]).map(|(o, _)| o)
}

/// Resumes the run in `out` for at most `steps` more steps with `changes` (`--set`), returning
/// the outcome and the scene after the run.
fn resume_with(
    out: &Path,
    steps: Option<u64>,
    changes: &[&str],
) -> Result<(runner::Outcome, Scene), RunError> {
    let changes: Vec<Override> = changes
        .iter()
        .map(|c| Override::parse(c).unwrap())
        .collect();
    let mut r = checkpoint::resume_with(out, steps, Default::default(), &changes)?;
    let o = runner::run_with(
        &mut r.scene,
        Some(&r.out),
        Control {
            checkpoint: Some(r.checkpointer),
            resume: Some(r.outputs),
            interrupt: None,
        },
        &mut |_, _| {},
    )?;
    Ok((o, r.scene))
}

/// `summary.json` without what measures the wall clock.
fn numbers(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let m = v.as_object_mut().unwrap();
    m.remove("wall_seconds");
    m.remove("effect_seconds");
    v
}

/// Every output file of run folder `a` equals `b`'s, byte for byte (summary.json: its
/// numbers), and both hold the same files.
fn same_outputs(a: &Path, b: &Path) {
    let files = |d: &Path| {
        let mut v: Vec<String> = walk(d)
            .into_iter()
            .map(|p| p.strip_prefix(d).unwrap().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let (fa, fb) = (files(a), files(b));
    assert_eq!(fa, fb, "the two runs wrote different files");
    assert!(fa.iter().any(|f| f.ends_with("state.bin")), "{fa:?}");
    for f in &fa {
        if f == "summary.json" {
            assert_eq!(numbers(a), numbers(b), "summary.json differs");
        } else if !f.ends_with(".png") {
            // NOTE: the PNG encoder's bytes are not part of the contract; outlines.csv and
            // .svg hold the same segments.
            let (x, y) = (
                std::fs::read(a.join(f)).unwrap(),
                std::fs::read(b.join(f)).unwrap(),
            );
            assert!(x == y, "{f} differs between the runs");
        }
    }
}

fn walk(d: &Path) -> Vec<std::path::PathBuf> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(d).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            v.extend(walk(&p));
        } else {
            v.push(p);
        }
    }
    v
}

/// A run of 2N steps against a run of N resumed for N.
fn two_n_equals_n_plus_n(text: &str, n: u64, every: u64) {
    let dir = tempfile::tempdir().unwrap();
    let (whole, split) = (dir.path().join("whole"), dir.path().join("split"));
    run_fresh(text, 2 * n, every, &whole, None, &mut |_, _| {}).unwrap();
    run_fresh(text, n, every, &split, None, &mut |_, _| {}).unwrap();
    let half = checkpoint::read(&split.join("checkpoint/state.bin")).unwrap();
    assert_eq!(
        half.snapshot.step(),
        n,
        "the run of N ends with a checkpoint of step N"
    );
    let o = resume(&split, Some(n)).unwrap();
    assert_eq!(o.steps, 2 * n);
    same_outputs(&whole, &split);
}

#[test]
fn membrane_with_vtk_and_outlines_resumes_bit_for_bit() {
    two_n_equals_n_plus_n(MEMBRANE, 33, 10);
}

#[test]
fn fluid_alone_resumes_bit_for_bit() {
    two_n_equals_n_plus_n(FLUID, 41, 16);
}

#[test]
fn a_protocol_resumes_bit_for_bit_with_its_log() {
    // A ramp that ends at the split (step 10, t = 10) and a set after it: the resumed run
    // applies and logs each once, as the run never stopped does.
    let text = FLUID.replace(
        "stop: steps(1000),",
        "stop: steps(1000), protocol: [ramp(from: 3.0, to: 10.0, path: \"fluid.body_force_density\", value: (1e-4, 0.0, 0.0)), set(at: 15.0, path: \"fluid.body_force_density\", value: (-1e-4, 0.0, 0.0))],",
    );
    assert_ne!(text, FLUID);
    two_n_equals_n_plus_n(&text, 10, 4);
}

#[test]
fn langevin_noise_resumes_bit_for_bit() {
    two_n_equals_n_plus_n(LANGEVIN, 25, 7);
}

#[test]
fn friction_coupling_resumes_bit_for_bit_between_fluid_steps() {
    two_n_equals_n_plus_n(FRICTION, 21, 6);
}

#[test]
fn immersed_boundary_resumes_bit_for_bit_with_outlines() {
    two_n_equals_n_plus_n(IBM, 17, 5);
}

#[test]
fn a_suspension_with_contact_resumes_bit_for_bit_with_its_averages() {
    two_n_equals_n_plus_n(SUSPENSION, 13, 4);
    // The averages of the resumed run cover its whole series, not the rows after the resume.
    let dir = tempfile::tempdir().unwrap();
    run_fresh(SUSPENSION, 20, 7, dir.path(), None, &mut |_, _| {}).unwrap();
    let s = numbers(dir.path());
    assert_eq!(s["objects"].as_array().unwrap().len(), 3, "{s}");
    assert!(
        s["suspension"]["average"]["flow_rate"].as_f64().unwrap() > 0.0,
        "{s}"
    );
}

#[test]
fn held_forces_resume_bit_for_bit_between_evaluations() {
    // Multi-rate stepping: N is no multiple of k, so the resumed run starts by applying the
    // held forces the checkpoint kept.
    let held = |text: &str, k: u64| {
        text.replacen(
            "stop: steps(1000)",
            &format!("forces_every: {k}, stop: steps(1000)"),
            1,
        )
    };
    two_n_equals_n_plus_n(&held(SUSPENSION, 4), 13, 5);
    two_n_equals_n_plus_n(&held(FRICTION, 3), 22, 5);
}

/// Rewrites the version-3 checkpoint of `out` (a run without a cell table) as one of version
/// `v`: without the `cells.csv` flag (its last byte) for 2, and without the held forces' list
/// too (its length, 0, after the forces) for 1.
fn downgrade(out: &Path, v: u32) {
    damage(out, |b| {
        assert_eq!(
            b.pop(),
            Some(0),
            "the version-3 file ends with no cells.csv"
        );
        if v == 1 {
            // No held forces, then the four words of the Langevin noise.
            let mut pattern = vec![0u8; 8];
            pattern.extend(4u64.to_le_bytes());
            let at: Vec<usize> = (32..b.len() - 16)
                .filter(|&i| b[i..i + 16] == pattern[..])
                .collect();
            assert_eq!(at.len(), 1, "{at:?}");
            b.drain(at[0]..at[0] + 8);
        }
        b[8..12].copy_from_slice(&v.to_le_bytes());
        let len = (b.len() - 32) as u64;
        b[16..24].copy_from_slice(&len.to_le_bytes());
        let sum = checkpoint::checksum(&b[32..]);
        b[24..32].copy_from_slice(&sum.to_le_bytes());
    });
    let info = out.join("checkpoint/run.json");
    let text = std::fs::read_to_string(&info).unwrap();
    assert!(text.contains("\"version\": 3"), "{text}");
    std::fs::write(
        &info,
        text.replace("\"version\": 3", &format!("\"version\": {v}")),
    )
    .unwrap();
}

#[test]
fn version_1_and_2_checkpoints_resume_bit_for_bit() {
    for v in [1, 2] {
        let dir = tempfile::tempdir().unwrap();
        let (whole, split) = (dir.path().join("whole"), dir.path().join("split"));
        run_fresh(LANGEVIN, 16, 50, &whole, None, &mut |_, _| {}).unwrap();
        run_fresh(LANGEVIN, 8, 50, &split, None, &mut |_, _| {}).unwrap();
        downgrade(&split, v);
        assert_eq!(
            checkpoint::read(&split.join("checkpoint/state.bin"))
                .unwrap()
                .snapshot
                .step(),
            8
        );
        resume(&split, Some(8)).unwrap();
        same_outputs(&whole, &split);
    }
}

#[test]
fn a_resume_keeps_the_layout_the_run_began_with() {
    // A seeded suspension has the `table` layout (cells.csv, one collection per template);
    // written with `columns` it keeps its columns. A resume that would switch is refused
    // before anything is written, naming both layouts.
    let columns = SUSPENSION.replace("record: (", "record: (cells: columns, ");
    for (text, set, began) in [
        (SUSPENSION.to_owned(), "record.cells=columns", "table"),
        (columns, "record.cells=table", "columns"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run");
        run_fresh(&text, 4, 2, &out, None, &mut |_, _| {}).unwrap();
        assert_eq!(out.join("cells.csv").exists(), began == "table");
        let e = resume_changed(&out, 2, &[set]).unwrap_err();
        assert_eq!(e.exit_code(), 2, "{e}");
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("the run began with the `{began}` layout")),
            "{msg}"
        );
        assert!(!out.join("changes.csv").exists());
        // And without the change it goes on.
        resume_changed(&out, 2, &[]).unwrap();
    }
}

/// [`resume_with`] for `steps` more steps, the scene after the run.
fn resume_changed(out: &Path, steps: u64, changes: &[&str]) -> Result<Scene, RunError> {
    resume_with(out, Some(steps), changes).map(|(_, s)| s)
}

#[test]
fn a_resume_with_a_change_applies_it_whole_from_the_resumed_step() {
    // The capsule at rest in a fluid without forcing, then the body force switched on and the
    // volume law stiffened: "equilibrate, then switch on the flow".
    let still = IBM.replace(
        "body_force_density: (0.001, 0.0, 0.0)",
        "body_force_density: (0.0, 0.0, 0.0)",
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    run_fresh(&still, 12, 6, &out, None, &mut |_, _| {}).unwrap();
    let changes = [
        "fluid.body_force_density=(0.002, 0.0, 0.0)",
        "objects[capsule].moduli[volume_uniform].kv=0.8",
    ];
    let resumed = resume_changed(&out, 12, &changes).unwrap();
    // The same bits as the scene changed in place at step 12: the change applies whole there.
    let src = SceneSource::from_text("ckpt", still.clone());
    let mut reference = load(&src, &LoadOptions::default()).unwrap();
    for _ in 0..12 {
        reference.sim.step().unwrap();
    }
    let changed = src
        .with_overrides(&[Override::parse(changes[1]).unwrap()])
        .unwrap();
    let mut reference_changed = load(&changed, &LoadOptions::default()).unwrap();
    reference_changed.sim.restore(&reference.sim.snapshot());
    reference_changed
        .sim
        .fluid_mut()
        .unwrap()
        .lattice
        .set_body_force_density(oif_core::Vec3::new(0.002, 0.0, 0.0));
    for _ in 0..12 {
        reference_changed.sim.step().unwrap();
    }
    let bits = |s: &Scene| {
        s.sim
            .particles()
            .positions
            .iter()
            .flat_map(|x| x.iter().map(|c| c.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(resumed.sim.step_count(), 24);
    assert_eq!(bits(&resumed), bits(&reference_changed));
    assert_ne!(bits(&resumed), {
        let mut r = reference;
        for _ in 0..12 {
            r.sim.step().unwrap();
        }
        bits(&r)
    });
    // Recorded: the changes with their step, the checkpoint's scene carries them, and a
    // later resume without --set continues with them.
    let log = std::fs::read_to_string(out.join("changes.csv")).unwrap();
    assert_eq!(
        log,
        "step,time,set\n12,1.2e1,\"fluid.body_force_density=(0.002, 0.0, 0.0)\"\n12,1.2e1,objects[capsule].moduli[volume_uniform].kv=0.8\n"
    );
    let scene = std::fs::read_to_string(out.join("checkpoint/scene.ron")).unwrap();
    assert!(
        scene.contains("(0.002, 0.0, 0.0)") && scene.contains("kv: 0.8"),
        "{scene}"
    );
    resume(&out, Some(3)).unwrap();
    let s = numbers(&out);
    assert_eq!(s["steps"], 27);
    assert_eq!(s["fluid"]["body_force_density"][0], 0.002);
}

#[test]
fn a_resume_refuses_a_change_a_running_state_cannot_take_and_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    run_fresh(IBM, 6, 3, &out, None, &mut |_, _| {}).unwrap();
    let before: Vec<(std::path::PathBuf, Vec<u8>)> = walk(&out)
        .into_iter()
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    for (change, what) in [
        (
            "objects[0].mesh.level=3",
            "`objects[0].mesh.level` cannot change in a running state",
        ),
        (
            "fluid.grid=(12, 10, 10)",
            "`fluid.grid` cannot change in a running state",
        ),
        ("dt=0.5", "`dt` cannot change in a running state"),
        ("seeding=[]", "`seeding` cannot change in a running state"),
        (
            "interactions=[soft_sphere(a: 1e-3, n: 1.2, cutoff: 0.4)]",
            "would change the columns of `series.csv`",
        ),
    ] {
        let e = resume_changed(&out, 3, &[change]).unwrap_err();
        assert_eq!(e.exit_code(), 2, "{change}: {e}");
        assert!(e.to_string().contains(what), "{change}: {e}");
    }
    // an integrator the coupling refuses: the scene's own error
    let e = resume_changed(&out, 3, &["integrator=verlet()"]).unwrap_err();
    assert!(matches!(e, RunError::Scene(_)), "{e}");
    for (p, b) in &before {
        assert_eq!(&std::fs::read(p).unwrap(), b, "{} changed", p.display());
    }
    assert!(!out.join("changes.csv").exists());
}

#[test]
fn an_interrupted_run_writes_its_outputs_and_a_checkpoint_that_resumes_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, cut) = (dir.path().join("whole"), dir.path().join("cut"));
    run_fresh(LANGEVIN, 40, 10, &whole, None, &mut |_, _| {}).unwrap();
    // The flag is set after step 13, as a signal handler would: the run stops before step 14.
    let flag = AtomicUsize::new(0);
    let mut rows_on_disk = Vec::new();
    let e = run_fresh(LANGEVIN, 40, 10, &cut, Some(&flag), &mut |s, _| {
        // series.csv is on disk as the run goes: header, then the rows recorded so far.
        let text = std::fs::read_to_string(cut.join("series.csv")).unwrap();
        rows_on_disk.push((s, text.lines().count() - 1));
        if s == 13 {
            flag.store(2, Ordering::Relaxed);
        }
    })
    .unwrap_err();
    // series_every 2: rows at 0, 2, .., the last even step.
    for &(s, rows) in &rows_on_disk {
        assert_eq!(
            rows as u64,
            s / 2 + 1,
            "series.csv rows on disk after step {s}"
        );
    }
    assert!(
        matches!(
            e,
            RunError::Interrupted {
                signal: 2,
                step: 13,
                checkpoint: Some(_)
            }
        ),
        "{e:?}"
    );
    assert_eq!(e.exit_code(), 130);
    let summary = numbers(&cut);
    assert_eq!(summary["status"], "interrupted");
    assert_eq!(summary["steps"], 13);
    let series = std::fs::read_to_string(cut.join("series.csv")).unwrap();
    assert!(
        series.lines().last().unwrap().starts_with("13,"),
        "{series}"
    );
    // The checkpoint is of step 13; resumed to the run's cap, it is the uninterrupted run.
    let at = checkpoint::read(&cut.join("checkpoint/state.bin")).unwrap();
    assert_eq!(at.snapshot.step(), 13);
    resume(&cut, None).unwrap();
    same_outputs(&whole, &cut);
}

/// Rewrites `state.bin` of `out` through `f`.
fn damage(out: &Path, f: impl FnOnce(&mut Vec<u8>)) {
    let p = out.join("checkpoint/state.bin");
    let mut b = std::fs::read(&p).unwrap();
    f(&mut b);
    std::fs::write(&p, b).unwrap();
}

#[test]
fn another_format_version_a_damaged_file_and_another_scene_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    run_fresh(LANGEVIN, 5, 5, &out, None, &mut |_, _| {}).unwrap();
    let good = std::fs::read(out.join("checkpoint/state.bin")).unwrap();
    let restore = || std::fs::write(out.join("checkpoint/state.bin"), &good).unwrap();

    damage(&out, |b| b[8] = 7);
    let e = resume(&out, Some(1)).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    let msg = e.to_string();
    assert!(
        matches!(
            e,
            RunError::Checkpoint(CheckpointError::Version {
                found: 7,
                expected: 3,
                ..
            })
        ),
        "{msg}"
    );
    assert!(
        msg.contains("state.bin") && msg.contains("version 7") && msg.contains("versions 1 to 3"),
        "{msg}"
    );

    restore();
    damage(&out, |b| {
        let last = b.len() - 3;
        b[last] ^= 0x10;
    });
    let e = resume(&out, Some(1)).unwrap_err();
    assert!(
        matches!(e, RunError::Checkpoint(CheckpointError::Checksum { .. })),
        "{e}"
    );
    assert_eq!(e.exit_code(), 2);

    restore();
    damage(&out, |b| b.truncate(b.len() - 100));
    let e = resume(&out, Some(1)).unwrap_err();
    assert!(
        matches!(e, RunError::Checkpoint(CheckpointError::Damaged { .. })),
        "{e}"
    );

    restore();
    damage(&out, |b| b[0] = b'X');
    let e = resume(&out, Some(1)).unwrap_err();
    assert!(
        matches!(
            e,
            RunError::Checkpoint(CheckpointError::NotACheckpoint { .. })
        ),
        "{e}"
    );

    // The scene's mesh no longer has the checkpoint's node count.
    restore();
    let scene = out.join("checkpoint/scene.ron");
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(
        &scene,
        text.replace("icosphere(level: 2)", "icosphere(level: 1)"),
    )
    .unwrap();
    // The edit itself is refused first, naming the line.
    let e = resume(&out, Some(1)).unwrap_err();
    assert!(
        matches!(
            e,
            RunError::Checkpoint(CheckpointError::SceneEdited { line: 1, .. })
        ),
        "{e}"
    );
    // A checkpoint without the scene's text (written before it was kept), or a mesh file
    // changed under the same text: the sizes do not fit.
    let run = out.join("checkpoint/run.json");
    let mut info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&run).unwrap()).unwrap();
    info.as_object_mut().unwrap().remove("scene");
    std::fs::write(&run, info.to_string()).unwrap();
    let e = resume(&out, Some(1)).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(e, RunError::Checkpoint(CheckpointError::Mismatch { .. })),
        "{msg}"
    );
    assert!(
        msg.contains("162 nodes") && msg.contains("42 nodes"),
        "{msg}"
    );

    // A folder without a checkpoint.
    let e = resume(dir.path(), None).unwrap_err();
    assert!(
        matches!(e, RunError::Checkpoint(CheckpointError::Missing { .. })),
        "{e}"
    );
}

#[test]
fn periodic_checkpoints_replace_each_other_and_a_fresh_run_drops_an_old_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut seen = Vec::new();
    run_fresh(MEMBRANE, 25, 10, &out, None, &mut |s, _| {
        if let Ok(c) = checkpoint::read(&out.join("checkpoint/state.bin")) {
            seen.push((s, c.snapshot.step()));
        }
    })
    .unwrap();
    // After step s the checkpoint on disk is of the last multiple of 10 at or before s.
    assert!(!seen.is_empty());
    for &(s, c) in &seen {
        assert_eq!(c, s / 10 * 10, "after step {s}");
    }
    assert!(!out.join("checkpoint/state.bin.tmp").exists());
    let last = checkpoint::read(&out.join("checkpoint/state.bin")).unwrap();
    assert_eq!(last.snapshot.step(), 25, "the run ends with a checkpoint");
    // A fresh run into the same folder removes the old state before its first checkpoint.
    let mut before_first = None;
    run_fresh(LANGEVIN, 3, 10, &out, None, &mut |s, _| {
        if s == 1 {
            before_first = Some(out.join("checkpoint/state.bin").exists());
        }
    })
    .unwrap();
    assert_eq!(before_first, Some(false));
}

/// A `scene.ron` edited between the checkpoint and the resume is refused with the line it
/// changed (before, a new body force was dropped while a new stop rule took effect: half an
/// edit); undone, the same checkpoint resumes to the bits of an uninterrupted run.
#[test]
fn an_edited_scene_is_refused_at_resume_naming_the_line_and_resumes_once_undone() {
    let whole = tempfile::tempdir().unwrap();
    run_fresh(SUSPENSION, 40, 20, whole.path(), None, &mut |_, _| {}).unwrap();
    let cut = tempfile::tempdir().unwrap();
    run_fresh(SUSPENSION, 20, 20, cut.path(), None, &mut |_, _| {}).unwrap();
    let scene = cut.path().join("checkpoint").join("scene.ron");
    let original = std::fs::read_to_string(&scene).unwrap();
    let edited = original.replace(
        "body_force_density: (0.001, 0.0, 0.0)",
        "body_force_density: (0.002, 0.0, 0.0)",
    );
    assert_ne!(edited, original);
    std::fs::write(&scene, &edited).unwrap();
    let err = resume(cut.path(), Some(20)).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, RunError::Checkpoint(_)), "{err:?}");
    assert_eq!(err.exit_code(), 2);
    let line = original
        .lines()
        .position(|l| l.contains("body_force_density"))
        .unwrap()
        + 1;
    assert!(
        msg.contains(&format!("scene.ron:{line}: the scene was edited")),
        "{msg}"
    );
    assert!(
        msg.contains("(0.001, 0.0, 0.0)") && msg.contains("(0.002, 0.0, 0.0)"),
        "{msg}"
    );
    assert!(msg.contains("hint:"), "{msg}");
    // A line removed at the end is named too.
    let shorter: String = original.lines().take(2).collect::<Vec<_>>().join("\n");
    std::fs::write(&scene, shorter).unwrap();
    let msg = resume(cut.path(), Some(20)).unwrap_err().to_string();
    assert!(msg.contains("now `end of file`"), "{msg}");
    // Undone: the resume runs, to the uninterrupted run's outputs.
    std::fs::write(&scene, &original).unwrap();
    resume(cut.path(), Some(20)).unwrap();
    same_outputs(whole.path(), cut.path());
}
