//! `oif run` and `oif resume`: a scene run into its output folder with its checkpoints and
//! progress line, stopped cleanly by SIGINT or SIGTERM.

use crate::check::warn_unstable_dt;
use crate::{LoadOptions, load_source, source};
use oif_scenarios::Scene;
use oif_scenarios::checkpoint::{self, Checkpointer};
use oif_scenarios::outlines::Outlines;
use oif_scenarios::run_error::RunError;
use oif_scenarios::{runner, stability};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::time::Instant;

/// `oif run`: the scene (the built-in default without one) with `--set`, shortened to
/// `steps`, into `out` (default `out/NAME`).
pub(crate) fn run(
    scene: Option<String>,
    out: Option<PathBuf>,
    steps: Option<u64>,
    checkpoint_every: Option<u64>,
    progress: bool,
    set: &[String],
    opts: &LoadOptions,
) -> Result<(), RunError> {
    let name = scene.unwrap_or_else(|| "default".to_owned());
    let src = source(&name, set)?;
    let mut scene = load_source(&src, opts)?;
    if let Some(n) = steps {
        if n == 0 {
            return Err(RunError::Usage("--steps must be ≥ 1".into()));
        }
        scene.stop.max_steps = scene.stop.max_steps.min(n);
    }
    // The scene's name is checked to stay inside `out/` (`build::scene_name`).
    if checkpoint_every == Some(0) {
        return Err(RunError::Usage("--checkpoint-every must be ≥ 1".into()));
    }
    let out = out.unwrap_or_else(|| PathBuf::from("out").join(&scene.name));
    let checkpointer = Checkpointer::new(&out, &src, opts, scene.stop.max_steps, checkpoint_every);
    run_scene(&mut scene, &out, checkpointer, None, progress)
}

/// `oif resume`: the run of the checkpoint in `dir`, continued by `steps` or to its end.
pub(crate) fn resume(
    dir: &Path,
    steps: Option<u64>,
    progress: bool,
    set: &[String],
    opts: &LoadOptions,
) -> Result<(), RunError> {
    if steps == Some(0) {
        return Err(RunError::Usage("--steps must be ≥ 1".into()));
    }
    let changes = set
        .iter()
        .map(|a| oif_scenarios::overrides::Override::parse(a))
        .collect::<Result<Vec<_>, _>>()
        .map_err(oif_scenarios::SceneError::from)?;
    let r = checkpoint::resume_with(dir, steps, opts.max_memory, &changes)?;
    for n in &r.scene.notices {
        eprintln!("notice: {n}");
    }
    let mut scene = r.scene;
    let with = if set.is_empty() {
        String::new()
    } else {
        format!(
            " with {} (listed in {})",
            set.join(", "),
            r.out.join(checkpoint::CHANGES_FILE).display()
        )
    };
    eprintln!(
        "resuming `{}` at step {} (t = {}){with} up to step {}, outputs in {}",
        scene.name,
        scene.sim.step_count(),
        oif_scenarios::units::Units::new(&scene.units).time_text(scene.sim.time()),
        scene.stop.max_steps,
        r.out.display()
    );
    run_scene(
        &mut scene,
        &r.out,
        r.checkpointer,
        Some(r.outputs),
        progress,
    )
}

/// A flag that SIGINT and SIGTERM set to their number, for the run loop to stop at; a second
/// signal while the first is handled ends the process at once (exit status 128 + signal).
fn watch_signals() -> Arc<AtomicUsize> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let signal = Arc::new(AtomicUsize::new(0));
    let seen = Arc::new(AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        // NOTE: the order matters: the shutdown hook looks at `seen` before this signal sets it.
        let registered =
            signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, seen.clone())
                .and_then(|_| signal_hook::flag::register(sig, seen.clone()))
                .and_then(|_| signal_hook::flag::register_usize(sig, signal.clone(), sig as usize));
        if let Err(e) = registered {
            eprintln!(
                "warning: cannot watch signal {sig} ({e}): an interrupted run will not write its outputs"
            );
        }
    }
    signal
}

/// The progress line of a run on stderr: a bar when stderr is a terminal, otherwise (with
/// `--progress`) a plain line every second; the step, the simulated time, steps per second
/// and the ETA, at most four times a second.
struct ProgressLine {
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
    name: String,
    dt: f64,
    units: oif_scenarios::units::Units,
    first: u64,
    t0: Instant,
    last: Instant,
}

impl ProgressLine {
    fn new(scene: &Scene, forced: bool) -> Self {
        let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
        let now = Instant::now();
        let bar = tty.then(|| {
            let bar = indicatif::ProgressBar::with_draw_target(
                Some(scene.stop.max_steps),
                indicatif::ProgressDrawTarget::stderr_with_hz(4),
            );
            bar.set_style(
                indicatif::ProgressStyle::with_template("{spinner} [{bar:30}] {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar.set_position(scene.sim.step_count());
            bar
        });
        Self {
            bar,
            plain: !tty && forced,
            name: scene.name.clone(),
            dt: scene.sim.dt(),
            units: oif_scenarios::units::Units::new(&scene.units),
            first: scene.sim.step_count(),
            t0: now,
            last: now,
        }
    }

    fn update(&mut self, step: u64, max: u64) {
        if self.bar.is_none() && !self.plain {
            return;
        }
        let now = Instant::now();
        let every = if self.plain { 1.0 } else { 0.25 };
        if now.duration_since(self.last).as_secs_f64() < every {
            return;
        }
        self.last = now;
        let rate = (step - self.first) as f64 / now.duration_since(self.t0).as_secs_f64();
        let eta = max.saturating_sub(step) as f64 / rate;
        let line = format!(
            "{}: step {step}/{max}, t = {}, {rate:.1} steps/s, ETA {}",
            self.name,
            self.units.time_text(step as f64 * self.dt),
            if eta.is_finite() {
                format!("{:.0} s", eta.ceil())
            } else {
                "?".to_owned()
            }
        );
        match &self.bar {
            Some(bar) => {
                bar.set_position(step);
                bar.set_message(line);
            }
            None => eprintln!("{line}"),
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// Runs `scene` into `out` with its checkpoints, stopping at SIGINT or SIGTERM, and prints
/// how it ended.
fn run_scene(
    scene: &mut Scene,
    out: &std::path::Path,
    checkpointer: Checkpointer,
    resume: Option<checkpoint::OutputState>,
    progress: bool,
) -> Result<(), RunError> {
    analyse_before_run(scene);
    if let Some(f) = scene.sim.fluid() {
        for w in &f.report.warnings {
            eprintln!("warning: fluid: {w}");
        }
    }
    let signal = watch_signals();
    let mut line = ProgressLine::new(scene, progress);
    let result = runner::run_with(
        scene,
        Some(out),
        runner::Control {
            checkpoint: Some(checkpointer),
            resume,
            interrupt: Some(&signal),
        },
        &mut |s, max| line.update(s, max),
    );
    line.finish();
    let o = result?;
    for w in &o.warnings {
        eprintln!("warning: {w}");
    }
    say!(
        "{}: {} steps, t = {}, {}, {:.2} s wall; outputs in {}",
        scene.name,
        o.steps,
        oif_scenarios::units::Units::new(&scene.units).time_text(o.time),
        if scene.stop.is_convergence() {
            if o.converged {
                "converged"
            } else {
                "not converged (step cap reached)"
            }
        } else {
            "done"
        },
        o.wall_seconds,
        out.display()
    );
    for f in &o.files {
        say!("  {}", f.display());
    }
    if let Some(left) = scene.outlines.as_ref().map(Outlines::pending)
        && !left.is_empty()
    {
        say!("  (outlines: the run ended before t = {left:?})");
    }
    Ok(())
}

/// The stability analysis before a run (`stability::preflight`): its warnings, and its
/// verdicts handed to the run checks for the diagnosis of a failure. The cheap bound's
/// warning stands for what it did not analyse.
fn analyse_before_run(scene: &mut Scene) {
    match stability::preflight::preflight(&mut scene.sim) {
        Ok(Some(a)) => {
            for w in &a.warnings {
                eprintln!("warning: {w}");
            }
            if a.objects.len() < scene.sim.objects().len() {
                warn_unstable_dt(scene);
            }
            scene.checks.set_analysis(a);
        }
        Ok(None) => warn_unstable_dt(scene),
        Err(e) => {
            eprintln!("warning: {e}; only the cheap bound was checked");
            warn_unstable_dt(scene);
        }
    }
}
