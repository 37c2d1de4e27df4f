//! The `oif` binary stopped by signals: SIGINT and SIGTERM write a final checkpoint, the
//! outputs so far and `summary.json` with `status: "interrupted"`, and exit 130 and 143;
//! `kill -9` loses at most one checkpoint interval, also when it strikes 20 times at moments
//! drawn at random (the run, then each resume of it, killed in turn). In each case `oif
//! resume` continues the run, and its files are those of a run that was never stopped (same
//! bits).
//!
//! The scene's step cap is far beyond what the tests wait for, so the signal always finds the
//! run going; the uninterrupted reference then runs to the step the resumed run ended at.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Langevin noise on a membrane, VTK files and a row every step: everything a checkpoint
/// carries except a fluid (tests/tests/scene_checkpoints.rs covers those).
const SCENE: &str = "(objects: [(name: \"cell\", mesh: icosphere(level: 2),
      deform: [scale(factors: (1.3, 1.0, 0.8))],
      moduli: [stretching(ks: 1.0), bending(kb: 0.05), volume_uniform(kv: 1.0)], mass: 1.0)],
    integrator: langevin(gamma: 1.0, kT: 0.001, seed: 3), dt: 0.02, stop: steps(1000000000),
    record: (series_every: 1, vtk: true, vtk_every: 37))";

const EVERY: u64 = 50;

mod common;
use common::{oif, text, walk};

/// Starts `oif run scene.ron --checkpoint-every EVERY --out NAME` in `dir`.
fn start(dir: &Path, name: &str) -> Child {
    let every = EVERY.to_string();
    spawn(
        dir,
        &[
            "run",
            "scene.ron",
            "--checkpoint-every",
            &every,
            "--out",
            name,
        ],
    )
}

/// Starts `oif ARGS` in `dir`, its output captured.
fn spawn(dir: &Path, args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_oif"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the oif binary starts")
}

/// Waits until the run in `out` has written its first checkpoint.
fn wait_for_checkpoint(out: &Path, child: &mut Child) {
    let t0 = Instant::now();
    while !out.join("checkpoint/state.bin").exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before its first checkpoint"
        );
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "no checkpoint after 300 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn signal(child: &Child, name: &str) {
    let ok = Command::new("kill")
        .args(["-s", name, &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -s {name}");
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// Resumes `out` for 20 more steps, then runs the scene afresh to the same step into
/// `reference` and compares every file.
fn resume_and_compare(dir: &Path, out: &str, reference: &str) {
    let o = oif(&["resume", out, "--steps", "20"], dir);
    assert!(o.status.success(), "{}", text(&o));
    let end = summary(&dir.join(out))["steps"].as_u64().unwrap();
    let (every, steps) = (EVERY.to_string(), end.to_string());
    let o = oif(
        &[
            "run",
            "scene.ron",
            "--checkpoint-every",
            &every,
            "--steps",
            &steps,
            "--out",
            reference,
        ],
        dir,
    );
    assert!(o.status.success(), "{}", text(&o));
    let (a, b) = (dir.join(out), dir.join(reference));
    let files = |d: &Path| {
        let mut v: Vec<PathBuf> = walk(d)
            .into_iter()
            .map(|p| p.strip_prefix(d).unwrap().to_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(files(&a), files(&b));
    for f in files(&a) {
        if f == Path::new("summary.json") {
            let strip = |d: &Path| {
                let mut v = summary(d);
                let m = v.as_object_mut().unwrap();
                m.remove("wall_seconds");
                m.remove("effect_seconds");
                v
            };
            assert_eq!(strip(&a), strip(&b));
        } else {
            assert!(
                std::fs::read(a.join(&f)).unwrap() == std::fs::read(b.join(&f)).unwrap(),
                "{} differs from the uninterrupted run's",
                f.display()
            );
        }
    }
}

fn scene_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.ron"), SCENE).unwrap();
    dir
}

#[test]
fn sigint_and_sigterm_write_a_checkpoint_and_the_outputs_and_exit_130_and_143() {
    let dir = scene_dir();
    for (sig, code, out) in [("INT", 130, "int"), ("TERM", 143, "term")] {
        let mut child = start(dir.path(), out);
        let run = dir.path().join(out);
        wait_for_checkpoint(&run, &mut child);
        signal(&child, sig);
        let o = child.wait_with_output().unwrap();
        let t = text(&o);
        assert_eq!(o.status.code(), Some(code), "SIG{sig}: {t}");
        assert!(
            t.contains("interrupted by SIG") && t.contains("oif resume"),
            "{t}"
        );
        let s = summary(&run);
        assert_eq!(s["status"], "interrupted");
        let steps = s["steps"].as_u64().unwrap();
        // The outputs so far: a series row per step up to the last one.
        let series = std::fs::read_to_string(run.join("series.csv")).unwrap();
        assert_eq!(
            series.lines().count() as u64,
            steps + 2,
            "header, rows 0..=steps"
        );
        resume_and_compare(dir.path(), out, &format!("{out}-reference"));
    }
}

#[test]
fn kill_9_loses_at_most_one_checkpoint_interval() {
    let dir = scene_dir();
    let mut child = start(dir.path(), "killed");
    let run = dir.path().join("killed");
    wait_for_checkpoint(&run, &mut child);
    // Let it write a few more checkpoints, then kill it without a chance to react.
    std::thread::sleep(Duration::from_millis(300));
    child.kill().unwrap();
    child.wait().unwrap();
    // series.csv is flushed row by row: its last row is the last step the run finished.
    let series = std::fs::read_to_string(run.join("series.csv")).unwrap();
    let last: u64 = series
        .lines()
        .last()
        .and_then(|l| l.split(',').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let o = oif(&["resume", "killed", "--steps", "1"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let resumed_from = summary(&run)["steps"].as_u64().unwrap() - 1;
    assert_eq!(
        resumed_from % EVERY,
        0,
        "checkpoints are at multiples of {EVERY}"
    );
    assert!(
        last >= resumed_from && last - resumed_from <= EVERY,
        "killed after step {last}, resumed from {resumed_from}: more than one interval lost"
    );
    resume_and_compare(dir.path(), "killed", "killed-reference");
}

/// The step of the checkpoint in run folder `out`, read and checked as `oif resume` reads it.
fn checkpoint_step(out: &Path) -> u64 {
    oif_scenarios::checkpoint::read(&out.join("checkpoint/state.bin"))
        .unwrap_or_else(|e| panic!("{e}"))
        .snapshot
        .step()
}

#[test]
fn twenty_kill_9_at_random_moments_lose_nothing_a_resume_cannot_restore() {
    let dir = scene_dir();
    let run = dir.path().join("killed");
    let mut child = start(dir.path(), "killed");
    wait_for_checkpoint(&run, &mut child);
    // the moments: 0 to 199 ms after the start of each process (a fixed-seed LCG; every fifth
    // one 0, 2, 4 or 6 ms), so that kills fall before a process has read its checkpoint,
    // while it steps, while it writes rows, VTK files or a checkpoint
    let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
    let (mut moments, mut first) = (Vec::new(), 0);
    for kill in 0..20 {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let ms = if kill % 5 == 0 {
            2 * kill / 5
        } else {
            (seed >> 33) % 200
        };
        moments.push(ms);
        std::thread::sleep(Duration::from_millis(ms));
        let _ = child.kill();
        child.wait().unwrap();
        // the checkpoint on disk is always a whole one: the next process resumes from it
        let step = checkpoint_step(&run);
        assert_eq!(
            step % EVERY,
            0,
            "kill {kill} at {ms} ms: a checkpoint of step {step}"
        );
        if kill == 0 {
            first = step;
        }
        child = spawn(dir.path(), &["resume", "killed"]);
    }
    let _ = child.kill();
    child.wait().unwrap();
    assert!(moments.iter().any(|&m| m > 150), "{moments:?}");
    // no kill took the run back before a checkpoint it had written
    let last = checkpoint_step(&run);
    assert!(last >= first, "checkpoints of steps {first} and {last}");
    resume_and_compare(dir.path(), "killed", "killed-reference");
}

#[test]
fn resume_without_a_checkpoint_exits_2_naming_the_folder() {
    let dir = tempfile::tempdir().unwrap();
    let o = oif(&["resume", "nothing-here"], dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("no checkpoint in nothing-here"),
        "{}",
        text(&o)
    );
}
