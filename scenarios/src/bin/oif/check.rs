//! `oif check`, `oif plan` and `oif stability`: what a scene is, what its steps run, and
//! whether its time step is stable.

use crate::{LoadOptions, load_source, source, stdout_error};
use oif_scenarios::run_error::RunError;
use oif_scenarios::{Scene, SceneSource, describe, predict, stability};
use std::io::Write;

/// `oif check`: the scene validated, its units, plan, memory, fluid, objects and time step,
/// the stability analysis and the run-time prediction.
/// With `verbose`, one line per object and effect; else the copies of a template share theirs.
pub(crate) fn check(
    name: &str,
    set: &[String],
    verbose: bool,
    opts: &LoadOptions,
) -> Result<(), RunError> {
    let src = source(name, set)?;
    let meshes = src.text.contains("@meshes/").then_some(&opts.mesh_dir);
    let mut scene = load_source(&src, opts)?;
    write!(
        std::io::stdout(),
        "{}",
        describe::check(&scene, meshes, verbose)
    )
    .map_err(stdout_error)?;
    if scene.sim.stable_dt().is_some() && !check_stability(&mut scene, name, &src, opts)? {
        warn_unstable_dt(&scene);
    }
    print_hold_limits(&mut scene)?;
    print_prediction(&mut scene, verbose)
}

/// The immersed-boundary step's stability ([`stability::immersed`]): whether the plain step
/// is stable at the scene's dt, and the same number for forces held over `forces_every` steps.
fn print_hold_limits(scene: &mut Scene) -> Result<(), RunError> {
    let Some((lines, warnings)) = stability::immersed::report(&mut scene.sim) else {
        return Ok(());
    };
    say!(
        "immersed boundary: μ(k), the largest eigenvalue of M_k·K (the lattice's k-step response at rest times the membrane's stiffness), predicted stable while μ(1) < 2 (docs/STABILITY.md):"
    );
    for line in &lines {
        say!("  {line}");
    }
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    Ok(())
}

/// The run-time prediction of `oif check` ([`predict`]): a probe of the scene's first steps,
/// run last because it advances the simulation. A probe step that goes unstable is a warning
/// here (the scene is valid; its run would stop there too).
fn print_prediction(scene: &mut Scene, verbose: bool) -> Result<(), RunError> {
    let runs = describe::object_runs(&scene.sim, verbose);
    match predict::predict_run(scene) {
        Ok(p) => {
            write!(std::io::stdout(), "{}", p.report(&scene.sim, &runs)).map_err(stdout_error)?
        }
        Err(u) => say!(
            "predicted run time: none; warning: the probe run became unstable at step {} ({}): {} (hint: {})",
            u.step,
            u.object,
            u.detail,
            u.hint
        ),
    }
    Ok(())
}

/// `oif plan`'s report ([`describe::plan`]), printed.
pub(crate) fn print_plan(scene: &Scene, verbose: bool) -> Result<(), RunError> {
    write!(std::io::stdout(), "{}", describe::plan(scene, verbose)).map_err(stdout_error)
}

/// Prints the stability analysis's lines and warnings for `oif check`; whether it replaced
/// the cheap bound's warning (false: no analysis, the cheap bound's warning stands).
fn check_stability(
    scene: &mut Scene,
    name: &str,
    src: &SceneSource,
    load: &LoadOptions,
) -> Result<bool, RunError> {
    let opts = stability::Options::default();
    match stability::report::check(&mut scene.sim, name, Some((src, load)), &opts) {
        Ok(Some(summary)) => {
            say!(
                "stability analysis (the linearised dynamics' spectrum; the estimate above is the cheap per-node bound):"
            );
            for line in &summary.lines {
                say!("  {line}");
            }
            for w in &summary.warnings {
                eprintln!("warning: {w}");
            }
            Ok(summary.dt.is_some() || !summary.warnings.is_empty())
        }
        Ok(None) => Ok(false),
        Err(e) => {
            eprintln!("warning: {e}; the cheap bound above stands");
            Ok(false)
        }
    }
}

/// `oif stability`: the details, and the bisection when asked.
pub(crate) fn stability(
    name: &str,
    set: &[String],
    bisect: bool,
    steps: u64,
    tolerance: f64,
    opts: &LoadOptions,
) -> Result<(), RunError> {
    if !(tolerance > 0.0 && tolerance < 1.0) {
        return Err(RunError::Usage(format!(
            "--tolerance must be in (0, 1), found {tolerance}"
        )));
    }
    if steps < 10 {
        return Err(RunError::Usage(format!(
            "--steps must be at least 10, found {steps}"
        )));
    }
    let src = source(name, set)?;
    let mut scene = load_source(&src, opts)?;
    let sopts = stability::Options {
        max_nodes: usize::MAX,
        ..Default::default()
    };
    let Some(reports) =
        stability::analyse(&mut scene.sim, &sopts, true).map_err(|e| RunError::Study {
            study: "stability".into(),
            message: e.to_string(),
        })?
    else {
        say!(
            "scene `{}`: no integrator moves the nodes (none, or a coupling carries them); nothing to analyse",
            scene.name
        );
        return Ok(());
    };
    let reports =
        stability::report::with_path(reports, Some((&src, opts)), &sopts).map_err(|e| {
            RunError::Study {
                study: "stability".into(),
                message: e.to_string(),
            }
        })?;
    write!(
        std::io::stdout(),
        "{}",
        stability::report::details(&reports)
    )
    .map_err(stdout_error)?;
    let predicted = reports
        .iter()
        .map(|r| r.dt())
        .try_fold(f64::INFINITY, |m, d| d.map(|d| m.min(d)))
        .filter(|d| d.is_finite());
    let seconds: f64 = reports
        .iter()
        .flat_map(|r| r.states.iter().chain(&r.path))
        .map(|a| a.seconds)
        .sum();
    match predicted {
        Some(dt) => say!(
            "scene `{}`: predicted stable dt {dt:.4e} (analysis {seconds:.2} s: both states and the relaxation samples)",
            scene.name
        ),
        None => say!(
            "scene `{}`: no finite predicted stable dt (analysis {seconds:.2} s)",
            scene.name
        ),
    }
    if bisect {
        let start = predicted
            .or_else(|| scene.sim.stable_dt())
            .unwrap_or(scene.sim.dt());
        let b = stability::bisect::bisect(&src, opts, start, steps, tolerance)?;
        for t in &b.trials {
            say!(
                "  trial dt = {:.4e}: {} ({})",
                t.dt,
                if t.stable { "stable" } else { "unstable" },
                t.detail
            );
        }
        let fmt = |d: Option<f64>| d.map_or("-".to_string(), |d| format!("{d:.4e}"));
        say!(
            "bisection ({steps} steps per trial, {} trials, {:.1} s): largest stable dt {}, smallest unstable {}{}",
            b.trials.len(),
            b.seconds,
            fmt(b.stable),
            fmt(b.unstable),
            match (predicted, b.stable) {
                (Some(p), Some(s)) => format!("; predicted / bisected = {:.3}", p / s),
                _ => String::new(),
            }
        );
    }
    Ok(())
}

/// The cheap bound's warning: dt above the integrator's estimated stable step.
pub(crate) fn warn_unstable_dt(scene: &Scene) {
    if let Some(stable) = scene.sim.stable_dt()
        && scene.sim.dt() > stable
    {
        eprintln!(
            "warning: dt = {} is above the estimated stable time step {:.4e}; hint: lower dt if the run blows up",
            scene.sim.dt(),
            stable
        );
    }
}
