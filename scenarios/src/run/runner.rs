//! Running a scene to its stop rule, with observers writing the output contract.

use crate::cells::CellTable;
use crate::checkpoint::{Checkpointer, OutputState, Outputs};
use crate::error::Unstable;
use crate::loaded::Scene;
use crate::outdir::write_atomic;
use crate::outlines::Outlines;
use crate::output::{Series, VtkWriter, profile_csv, summary};
use crate::run_error::RunError;
use crate::units::Units;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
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

/// Runs `scene` to its stop rule. With `out`, writes `summary.json`, `series.csv` with the
/// units of its columns in `series.units.json`, (if the scene records them) `vtk/`,
/// `profile.csv` and the outline picture (`scene.outlines`, written at the end, also after an
/// unstable step with the last good state as its final panel), after removing what an earlier
/// run wrote there ([`crate::outdir`]).
/// `progress(step, max_steps)` is called after every step.
///
/// If the run becomes unstable, the last good state is written and
/// [`RunError::Unstable`] returned.
pub fn run(
    scene: &mut Scene,
    out: Option<&Path>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Outcome, RunError> {
    run_with(scene, out, Control::default(), progress)
}

/// What a run does besides its scene: checkpoints, a start from a checkpoint, and stopping
/// when a signal arrives.
#[derive(Debug, Default)]
pub struct Control<'a> {
    /// Writes a checkpoint when [`Checkpointer::due`], at the end of a run with periodic
    /// checkpoints that did not blow up, and when interrupted.
    pub checkpoint: Option<Checkpointer>,
    /// The outputs' state of the checkpoint the scene's simulation was restored from
    /// ([`crate::checkpoint::resume`]): the run continues `series.csv`, the `.pvd`
    /// collections and the outlines instead of starting them.
    pub resume: Option<OutputState>,
    /// Set to a signal's number (non-zero) to stop the run before its next step: the outputs
    /// so far and a final checkpoint are written and [`RunError::Interrupted`] returned.
    pub interrupt: Option<&'a AtomicUsize>,
}

/// [`run`] with checkpoints, a resumed start or interruption ([`Control`]). `series.csv` is
/// written as the run goes (the header at the start, each row appended and flushed when
/// recorded) and rewritten whole at the end.
pub fn run_with(
    scene: &mut Scene,
    out: Option<&Path>,
    control: Control<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Outcome, RunError> {
    // A fresh run owns its folder: what an earlier run wrote there goes first. A resumed run
    // continues its own outputs, so nothing is cleared.
    if let Some(dir) = out
        && control.resume.is_none()
    {
        crate::outdir::clear_previous(dir)?;
    }
    let mut outlines = scene.outlines.take();
    let result = run_recording(scene, out, outlines.as_mut(), control, progress);
    scene.outlines = outlines;
    result
}

/// A file a run appends to as it goes, which holds whole rows at every moment: `series.csv`
/// and `cells.csv` (their text kept in memory too, written whole at the end).
struct Appended {
    file: std::fs::File,
    path: PathBuf,
    /// How many bytes of the text the file holds.
    flushed: usize,
}

impl Appended {
    /// `dir/name`, created empty.
    fn create(dir: &Path, name: &str) -> Result<Self, RunError> {
        let path = dir.join(name);
        let file = std::fs::create_dir_all(dir)
            .and_then(|()| std::fs::File::create(&path))
            .map_err(|source| RunError::Write {
                path: path.clone(),
                source,
            })?;
        Ok(Self {
            file,
            path,
            flushed: 0,
        })
    }

    /// Appends what `text` holds past the bytes flushed.
    fn flush(&mut self, text: &str) -> Result<(), RunError> {
        if text.len() > self.flushed {
            self.file
                .write_all(&text.as_bytes()[self.flushed..])
                .and_then(|()| self.file.flush())
                .map_err(|source| {
                    // NOTE: a row written in part (a full disk) is cut off again, so that
                    // the file holds whole rows; shortening a file needs no space
                    let _ = self.file.set_len(self.flushed as u64);
                    RunError::Write {
                        path: self.path.clone(),
                        source,
                    }
                })?;
            self.flushed = text.len();
        }
        Ok(())
    }
}

/// What a run writes as it goes: `series.csv` and, in the `table` layout, `cells.csv` (their
/// rows kept in memory, appended to the open files as they are recorded), the VTK collections,
/// and the step of the last row.
struct Recorders {
    series: Option<Series>,
    cells: Option<CellTable>,
    vtk: Option<VtkWriter>,
    /// The open `series.csv` and `cells.csv`.
    series_file: Option<Appended>,
    cells_file: Option<Appended>,
    last_row: Option<u64>,
    /// The run folder's `changes.csv`, which a protocol's changes are logged to.
    changes: Option<PathBuf>,
}

impl Recorders {
    /// The recorders of `scene` writing into `out` (none without it), continuing `resume`'s
    /// series and collections for a resumed run.
    fn new(scene: &Scene, out: Option<&Path>, resume: &OutputState) -> Result<Self, RunError> {
        let units = Units::new(&scene.units);
        let series = out.map(|_| Series::of_scene(scene, &units, resume.series.clone()));
        let cells = match (out, &scene.record.populations) {
            (Some(_), Some(pops)) => Some(match resume.cells.clone() {
                Some(text) => CellTable::resumed(text, pops, &scene.sim),
                None => CellTable::new(pops, &scene.sim),
            }),
            _ => None,
        };
        let format = scene.record.vtk_format;
        let groups = crate::output::groups(&scene.sim, &scene.record);
        let vtk = match out {
            Some(dir) if scene.record.vtk => Some(match resume.vtk.clone() {
                Some((objects, fluid)) => {
                    let n = objects.len();
                    VtkWriter::resumed(
                        dir.join("vtk"),
                        groups,
                        objects,
                        fluid,
                        format,
                        units.clone(),
                    )
                    .ok_or_else(|| {
                        RunError::Checkpoint(crate::checkpoint::CheckpointError::Layout {
                            dir: dir.to_owned(),
                            detail: format!(
                                "it lists {n} VTK collections of objects, the scene writes {}",
                                crate::output::groups(&scene.sim, &scene.record).len()
                            ),
                        })
                    })?
                }
                None => VtkWriter::new(dir.join("vtk"), groups, format, units.clone()),
            }),
            _ => None,
        };
        let (mut series_file, mut cells_file) = (None, None);
        if let Some(dir) = out {
            if series.is_some() {
                series_file = Some(Appended::create(dir, "series.csv")?);
            }
            if cells.is_some() {
                cells_file = Some(Appended::create(dir, "cells.csv")?);
            }
        }
        Ok(Recorders {
            series,
            cells,
            vtk,
            series_file,
            cells_file,
            last_row: resume.last_row,
            changes: out.map(|d| d.join(crate::checkpoint::CHANGES_FILE)),
        })
    }

    /// Records the current step where it is due (every step when `force_all`): a series row
    /// (once per step) and the VTK frames.
    fn observe(&mut self, scene: &Scene, force_all: bool) -> Result<(), RunError> {
        let step = scene.sim.step_count();
        if let Some(s) = &mut self.series
            && (force_all || step.is_multiple_of(scene.record.series_every))
            && self.last_row != Some(step)
        {
            s.record(&scene.sim);
            if let Some(c) = &mut self.cells {
                c.record(&scene.sim);
            }
            self.last_row = Some(step);
        }
        if let Some(w) = &mut self.vtk
            && (force_all
                || scene
                    .record
                    .vtk_every
                    .is_some_and(|k| step.is_multiple_of(k)))
        {
            w.write(&scene.sim)?;
        }
        Ok(())
    }

    /// Appends what the series and the cell table hold past the bytes flushed to their files.
    fn flush(&mut self) -> Result<(), RunError> {
        if let (Some(f), Some(s)) = (self.series_file.as_mut(), &self.series) {
            f.flush(s.text())?;
        }
        if let (Some(f), Some(c)) = (self.cells_file.as_mut(), &self.cells) {
            f.flush(c.text())?;
        }
        Ok(())
    }

    /// Writes the checkpoint of the current step with what the outputs hold (before the run's
    /// end forces a last row and VTK frame, which a resumed run must not see).
    fn checkpoint(
        &mut self,
        checkpointer: &mut Option<Checkpointer>,
        scene: &Scene,
        outlines: Option<&Outlines>,
    ) -> Result<(), RunError> {
        if let Some(c) = checkpointer {
            // The files a checkpoint lists must be on disk: the frame in flight first.
            if let Some(w) = self.vtk.as_mut() {
                w.finish()?;
            }
            c.write(
                &scene.sim,
                Outputs {
                    series: self.series.as_ref().map(Series::text),
                    last_row: self.last_row,
                    vtk: self.vtk.as_ref().map(VtkWriter::written),
                    outlines: outlines.map(Outlines::progress),
                    cells: self.cells.as_ref().map(CellTable::text),
                },
            )?;
        }
        Ok(())
    }

    /// Records the last state, closes `series.csv` and the VTK collections, and returns the
    /// collections written.
    fn close(&mut self, scene: &Scene) -> Result<Vec<PathBuf>, RunError> {
        self.observe(scene, true)?;
        self.flush()?;
        self.series_file = None;
        self.cells_file = None;
        if let Some(w) = self.vtk.as_mut() {
            w.finish()?;
        }
        Ok(self
            .vtk
            .as_ref()
            .map(VtkWriter::collections)
            .unwrap_or_default())
    }
}

/// Sets the values of the scene's protocol for the next step (`crate::protocol`) and logs the
/// changes that start, and the ramps that end, at this step to `changes` (`changes.csv`):
/// step n logs those of times in ((n − 1)·dt, n·dt], step 0 those at or before 0.
pub(crate) fn protocol_step(scene: &mut Scene, changes: Option<&Path>) -> Result<(), RunError> {
    let Some(p) = scene.protocol.as_ref() else {
        return Ok(());
    };
    let (n, dt, t) = (scene.sim.step_count(), scene.sim.dt(), scene.sim.time());
    let events = p.events((n > 0).then(|| (n - 1) as f64 * dt), t);
    p.apply(&mut scene.sim)
        .map_err(|e| RunError::Usage(format!("protocol at step {n}: {e}")))?;
    if let Some(path) = changes
        && !events.is_empty()
    {
        crate::checkpoint::append_changes(path, n, t, &events)?;
    }
    Ok(())
}

/// How the step loop ended, for `summary.json` and the result.
struct End {
    converged: bool,
    unstable: Option<Unstable>,
    interrupted: Option<i32>,
}

fn run_recording(
    scene: &mut Scene,
    out: Option<&Path>,
    mut outlines: Option<&mut Outlines>,
    control: Control<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Outcome, RunError> {
    let t0 = Instant::now();
    let Control {
        checkpoint: mut checkpointer,
        resume,
        interrupt,
    } = control;
    let resumed = resume.is_some();
    let resume = resume.unwrap_or_default();
    let mut rec = Recorders::new(scene, out, &resume)?;
    if let (Some(dir), Some(text)) = (out, &scene.placements) {
        write_atomic(&dir.join("placements.ron"), text.as_bytes())?;
    }
    if let (Some(o), Some((next, frames))) = (outlines.as_deref_mut(), resume.outlines.clone()) {
        o.resume_from(next, frames);
    }
    if let Some(c) = &checkpointer
        && !resumed
    {
        c.clear()?;
    }
    // A periodic checkpoint falls on a check step, after its checks (`docs/STABILITY.md`).
    if let Some(every) = checkpointer.as_ref().and_then(Checkpointer::every) {
        scene.checks.check_checkpoints(every);
    }
    // A resumed run's first step was observed by the run that wrote the checkpoint.
    if !resumed {
        rec.observe(scene, true)?;
        if let Some(o) = outlines.as_deref_mut() {
            o.observe(&scene.sim);
        }
    }
    rec.flush()?;
    let end = step_loop(
        scene,
        &mut rec,
        outlines.as_deref_mut(),
        &mut checkpointer,
        resumed,
        interrupt,
        progress,
    )?;
    let mut files = rec.close(scene)?;
    let wall_seconds = t0.elapsed().as_secs_f64();
    if let Some(dir) = out {
        if let Some(o) = outlines {
            o.finish(&scene.sim);
            files.extend(o.write(dir)?);
        }
        write_final(scene, dir, &rec, &end, wall_seconds)?;
    }
    let End {
        converged,
        unstable,
        interrupted,
    } = end;
    if let Some(u) = unstable {
        return Err(u.into());
    }
    if let Some(signal) = interrupted {
        return Err(RunError::Interrupted {
            signal,
            step: scene.sim.step_count(),
            checkpoint: checkpointer.map(|c| c.out().to_owned()),
        });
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

/// Steps `scene` until its stop rule, a signal or a failed step or check, recording and
/// checkpointing as due; then the final checkpoint of a run that has periodic ones or was
/// stopped by a signal, after checks on its state.
fn step_loop(
    scene: &mut Scene,
    rec: &mut Recorders,
    mut outlines: Option<&mut Outlines>,
    checkpointer: &mut Option<Checkpointer>,
    resumed: bool,
    interrupt: Option<&AtomicUsize>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<End, RunError> {
    let max = scene.stop.max_steps;
    let converged_now = |scene: &Scene| {
        let (f, v) = scene.sim.max_force_and_velocity();
        scene.stop.converged(f, v)
    };
    // A velocity-only rule is met by any scene that starts at rest, so it is first checked
    // after a step; a force tolerance met at the start means equilibrium already. A resumed
    // run starts after a step.
    let mut converged = (resumed || scene.stop.max_force.is_some()) && converged_now(scene);
    // A failed run check puts back the last state that passed one: the start until then.
    scene.sim.mark();
    let mut unstable: Option<Unstable> = None;
    let mut interrupted = None;
    while !converged && scene.sim.step_count() < max {
        if let Some(flag) = interrupt {
            let signal = flag.load(Ordering::Relaxed);
            if signal != 0 {
                interrupted = Some(signal as i32);
                break;
            }
        }
        protocol_step(scene, rec.changes.as_deref())?;
        if let Err(u) = scene.sim.step() {
            unstable = Some(scene.checks.diagnose(u, &scene.sim));
            break;
        }
        // A failed check puts back the last state that passed one, which every output
        // written so far precedes or equals.
        if let Err(u) = scene.checks.after_step(&mut scene.sim) {
            scene.sim.restore_mark();
            unstable = Some(scene.checks.diagnose(u, &scene.sim));
            break;
        }
        converged = converged_now(scene);
        rec.observe(scene, false)?;
        if let Some(o) = outlines.as_deref_mut() {
            o.observe(&scene.sim);
        }
        rec.flush()?;
        if checkpointer
            .as_ref()
            .is_some_and(|c| c.due(scene.sim.step_count()))
        {
            rec.checkpoint(checkpointer, scene, outlines.as_deref())?;
        }
        progress(scene.sim.step_count(), max);
    }
    // A run with periodic checkpoints ends with one (so that it can be continued with
    // `oif resume --steps`); any run that a signal stopped ends with one. Its state passes the
    // checks first (the last step need not be a check step).
    let final_checkpoint = unstable.is_none()
        && (interrupted.is_some() || checkpointer.as_ref().is_some_and(Checkpointer::periodic));
    if final_checkpoint && let Err(u) = scene.checks.check_now(&mut scene.sim) {
        scene.sim.restore_mark();
        unstable = Some(scene.checks.diagnose(u, &scene.sim));
    }
    if final_checkpoint && unstable.is_none() {
        rec.checkpoint(checkpointer, scene, outlines.as_deref())?;
    }
    Ok(End {
        converged,
        unstable,
        interrupted,
    })
}

/// The files written once at the end into `dir`: `series.csv` whole with its units, the
/// profile, and `summary.json` with how the run ended.
fn write_final(
    scene: &Scene,
    dir: &Path,
    rec: &Recorders,
    end: &End,
    wall_seconds: f64,
) -> Result<(), RunError> {
    if let Some(s) = &rec.series {
        write_atomic(&dir.join("series.csv"), s.text().as_bytes())?;
        let text = serde_json::to_string_pretty(&s.units()).unwrap_or_default();
        write_atomic(&dir.join("series.units.json"), text.as_bytes())?;
    }
    if let Some(c) = &rec.cells {
        write_atomic(&dir.join("cells.csv"), c.text().as_bytes())?;
        let units = crate::cells::units(&Units::new(&scene.units));
        let text = serde_json::to_string_pretty(&units).unwrap_or_default();
        write_atomic(&dir.join("cells.units.json"), text.as_bytes())?;
    }
    if let (Some(p), Some(f)) = (&scene.record.profile, scene.sim.fluid()) {
        write_atomic(&dir.join("profile.csv"), profile_csv(f, p).as_bytes())?;
    }
    let mut doc = summary(scene, wall_seconds, end.converged);
    doc["status"] = serde_json::json!(match (&end.unstable, end.interrupted, end.converged) {
        (Some(_), _, _) => "unstable",
        (None, Some(_), _) => "interrupted",
        (None, None, true) => "converged",
        (None, None, false) => "done",
    });
    doc["diagnosis"] = end.unstable.as_ref().map_or(serde_json::Value::Null, |u| {
        serde_json::json!({
            "kind": u.kind.name(),
            "step": u.step,
            "object": u.object,
            "detail": u.detail,
            "hint": u.hint,
        })
    });
    doc["warnings"] = serde_json::json!(scene.checks.warnings());
    if let Some(spec) = &scene.record.suspension {
        doc["suspension"] =
            crate::suspension::summary(&scene.sim, spec, rec.series.as_ref().map(Series::text));
    }
    let text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    write_atomic(&dir.join("summary.json"), text.as_bytes())
}
