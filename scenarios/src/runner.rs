//! Running a scene to its stop rule, with observers writing the output contract.

use crate::build::Scene;
use crate::error::{RunError, Unstable};
use crate::outlines::Outlines;
use crate::output::{Series, VtkWriter, profile_csv, summary, write_atomic};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Steps taken.
    pub steps: u64,
    /// Time reached.
    pub time: f64,
    /// Whether a convergence stop rule was met (always false for `steps` and `time`).
    pub converged: bool,
    /// Wall-clock seconds of the run.
    pub wall_seconds: f64,
    /// The ParaView collections (`vtk/*.pvd`) and pictures (`outlines.png`, `.svg`) written.
    pub files: Vec<PathBuf>,
    /// What the run checks warned of (`crate::checks`), also in `summary.json`.
    pub warnings: Vec<String>,
}

/// Runs `scene` to its stop rule. With `out`, writes `summary.json`, `series.csv`, (if the
/// scene records them) `vtk/`, `profile.csv` and the outline picture (`scene.outlines`, written
/// at the end, also after an unstable step with the last good state as its final panel).
/// `progress(step, max_steps)` is called after every step.
///
/// If the run becomes unstable, the last good state is written and
/// [`RunError::Unstable`] returned.
pub fn run(
    scene: &mut Scene,
    out: Option<&Path>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Outcome, RunError> {
    let mut outlines = scene.outlines.take();
    let result = run_recording(scene, out, outlines.as_mut(), progress);
    scene.outlines = outlines;
    result
}

fn run_recording(
    scene: &mut Scene,
    out: Option<&Path>,
    mut outlines: Option<&mut Outlines>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Outcome, RunError> {
    let t0 = Instant::now();
    let max = scene.stop.max_steps;
    let mut series = out.map(|_| Series::new(&scene.sim));
    let mut vtk = match out {
        Some(dir) if scene.record.vtk => {
            Some(VtkWriter::new(dir.join("vtk"), scene.sim.objects().len()))
        }
        _ => None,
    };
    let mut last_row = None;
    let mut observe = |scene: &Scene,
                       series: &mut Option<Series>,
                       vtk: &mut Option<VtkWriter>,
                       force_all: bool|
     -> Result<(), RunError> {
        let step = scene.sim.step_count();
        if let Some(s) = series
            && (force_all || step.is_multiple_of(scene.record.series_every))
            && last_row != Some(step)
        {
            s.record(&scene.sim);
            last_row = Some(step);
        }
        if let Some(w) = vtk
            && (force_all
                || scene
                    .record
                    .vtk_every
                    .is_some_and(|k| step.is_multiple_of(k)))
        {
            w.write(&scene.sim)?;
        }
        Ok(())
    };
    observe(scene, &mut series, &mut vtk, true)?;
    if let Some(o) = outlines.as_deref_mut() {
        o.observe(&scene.sim);
    }
    let converged_now = |scene: &Scene| {
        let (f, v) = scene.sim.max_force_and_velocity();
        scene.stop.converged(f, v)
    };
    // A velocity-only rule is met by any scene that starts at rest, so it is first checked
    // after a step; a force tolerance met at the start means equilibrium already.
    let mut converged = scene.stop.max_force.is_some() && converged_now(scene);
    let mut unstable: Option<Unstable> = None;
    while !converged && scene.sim.step_count() < max {
        if let Err(u) = scene.sim.step() {
            unstable = Some(u);
            break;
        }
        // A failed check puts back the last state that passed one, which every output
        // written so far precedes or equals.
        if let Err(u) = scene.checks.after_step(&scene.sim) {
            scene.sim.restore(scene.checks.last_passed());
            unstable = Some(u);
            break;
        }
        converged = converged_now(scene);
        observe(scene, &mut series, &mut vtk, false)?;
        if let Some(o) = outlines.as_deref_mut() {
            o.observe(&scene.sim);
        }
        progress(scene.sim.step_count(), max);
    }
    observe(scene, &mut series, &mut vtk, true)?;
    let wall_seconds = t0.elapsed().as_secs_f64();
    let mut files = vtk.as_ref().map(VtkWriter::collections).unwrap_or_default();
    if let Some(dir) = out {
        if let Some(o) = outlines {
            o.finish(&scene.sim);
            files.extend(o.write(dir)?);
        }
        if let Some(s) = &series {
            write_atomic(&dir.join("series.csv"), s.text().as_bytes())?;
        }
        if let (Some(p), Some(f)) = (&scene.record.profile, scene.sim.fluid()) {
            write_atomic(&dir.join("profile.csv"), profile_csv(f, p).as_bytes())?;
        }
        let mut doc = summary(scene, wall_seconds, converged);
        doc["status"] = serde_json::json!(match (&unstable, converged) {
            (Some(_), _) => "unstable",
            (None, true) => "converged",
            (None, false) => "done",
        });
        doc["diagnosis"] = unstable.as_ref().map_or(serde_json::Value::Null, |u| {
            serde_json::json!({
                "kind": u.kind.name(),
                "step": u.step,
                "object": u.object,
                "detail": u.detail,
                "hint": u.hint,
            })
        });
        doc["warnings"] = serde_json::json!(scene.checks.warnings());
        let text = serde_json::to_string_pretty(&doc).unwrap_or_default();
        write_atomic(&dir.join("summary.json"), text.as_bytes())?;
    }
    if let Some(u) = unstable {
        return Err(u.into());
    }
    Ok(Outcome {
        steps: scene.sim.step_count(),
        time: scene.sim.time(),
        converged,
        wall_seconds,
        files,
        warnings: scene.checks.warnings().to_vec(),
    })
}
