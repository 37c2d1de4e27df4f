//! A checkpoint holds only a state the run checks accepted (issue 11): `--checkpoint-every N`
//! makes every multiple of N a check step, the checkpoint is written after that step's checks,
//! and the last checkpoint of a run that ends or is interrupted off the check steps is taken
//! after checks run on its state.

use oif_scenarios::checkpoint::{self, Checkpointer};
use oif_scenarios::error::UnstableKind;
use oif_scenarios::runner::{self, Control};
use oif_scenarios::{LoadOptions, RunError, SceneSource, load};
use std::path::PathBuf;

fn hard_case(file: &str) -> SceneSource {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("hard-cases")
        .join(file);
    SceneSource::find(path.to_str().unwrap()).unwrap()
}

/// Issue 11's case 3 (a sphere stretched ten times, min Q_T collapsing by step 100) with its
/// checks every 50 steps, checkpointed every 7: a checkpoint off the check steps would hold
/// the collapsing mesh.
#[test]
fn the_last_checkpoint_of_a_failing_run_passes_the_checks() {
    let mut src = hard_case("sphere-10x.ron");
    let end = src.text.trim_end().rfind(')').unwrap();
    src.text = format!("{}    checks: (every: 50),\n)\n", &src.text[..end]);
    let opts = LoadOptions::default();
    let mut scene = load(&src, &opts).unwrap();
    scene.stop.max_steps = 400;
    let dir = tempfile::tempdir().unwrap();
    let every = 7;
    assert!(
        !scene.checks.is_check_step(every),
        "step {every} is no check step before the run"
    );
    let checkpointer = Checkpointer::new(dir.path(), &src, &opts, 400, Some(every));
    let r = runner::run_with(
        &mut scene,
        Some(dir.path()),
        Control {
            checkpoint: Some(checkpointer),
            resume: None,
            interrupt: None,
        },
        &mut |_, _| {},
    );
    let Err(RunError::Unstable(u)) = r else {
        panic!("case 3 must fail its checks: {r:?}")
    };
    assert_eq!(u.kind, UnstableKind::MeshDegenerate, "{u}");
    // The checkpoint steps were check steps.
    assert!(scene.checks.is_check_step(every));
    assert!(
        u.step.is_multiple_of(every) || u.step.is_multiple_of(50),
        "failed at step {}, no check step",
        u.step
    );
    let state = dir.path().join("checkpoint").join("state.bin");
    let ck = checkpoint::read(&state).unwrap();
    let at = ck.snapshot.step();
    assert!(
        at < u.step && at.is_multiple_of(every),
        "checkpoint at step {at}, failure at {}",
        u.step
    );
    // Its state passes the checks of a fresh run of the same scene.
    let mut fresh = load(&src, &opts).unwrap();
    ck.restore_into(&mut fresh.sim, &state).unwrap();
    fresh
        .checks
        .check_now(&mut fresh.sim)
        .unwrap_or_else(|e| panic!("the checkpoint at step {at} fails the checks: {e}"));
}

/// A run that ends off the check steps: its final checkpoint comes after checks at the last
/// step, and a run whose last state fails them writes no checkpoint of it.
#[test]
fn the_final_checkpoint_is_checked_too() {
    let mut src = hard_case("sphere-10x.ron");
    let end = src.text.trim_end().rfind(')').unwrap();
    src.text = format!("{}    checks: (every: 1000),\n)\n", &src.text[..end])
        .replace("series_every: 100", "series_every: 1000");
    let opts = LoadOptions::default();
    for (steps, every, fails) in [(40, 1000, false), (130, 1000, true)] {
        let mut scene = load(&src, &opts).unwrap();
        scene.stop.max_steps = steps;
        let dir = tempfile::tempdir().unwrap();
        let checkpointer = Checkpointer::new(dir.path(), &src, &opts, steps, Some(every));
        let r = runner::run_with(
            &mut scene,
            Some(dir.path()),
            Control {
                checkpoint: Some(checkpointer),
                resume: None,
                interrupt: None,
            },
            &mut |_, _| {},
        );
        let state = dir.path().join("checkpoint").join("state.bin");
        if fails {
            // Step 130 is no series row (every 1000) and no check step: only the final
            // checkpoint's checks see the collapsed mesh.
            let Err(RunError::Unstable(u)) = r else {
                panic!("the collapsed mesh at step {steps} must fail: {r:?}")
            };
            assert_eq!(u.step, steps, "{u}");
            assert_eq!(u.kind, UnstableKind::MeshDegenerate, "{u}");
            assert!(!state.exists(), "no checkpoint of a refused state");
        } else {
            r.unwrap();
            assert_eq!(checkpoint::read(&state).unwrap().snapshot.step(), steps);
        }
    }
}
