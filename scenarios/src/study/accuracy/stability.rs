//! `oif study accuracy/stability`: issue 12's study 4, stability as a cost.
//!
//! For each built-in scene with membranes that an integrator moves (the membrane-only scenes
//! of `paper/` and `espresso/`, and `espresso/motivation` for the fluid-coupled family), the
//! stability analysis (`crate::stability`, what `oif check` prints: both states and the
//! relaxation samples) predicts the largest stable dt, beside the cheaper prediction `oif run`
//! makes before its first step (`stability::preflight`). One sweep per scene (`time_step`, so
//! every run covers the scene's own physical time or step cap) then runs it at its own dt, at
//! half the prediction, at the prediction and at 1.25 × the prediction, and the section puts
//! the time to solution (wall seconds to the scene's stop: its step count, or convergence)
//! at the predicted dt beside the scene's own. With a fluid the step must divide the LB step
//! tau, so the candidates are rounded down to tau/n.

use super::Section;
use crate::build::LoadOptions;
use crate::outdir::write_atomic;
use crate::plot::{self, Curve, Figure};
use crate::run_error::RunError;
use crate::stability::{self as analysis, preflight};
use crate::sweep::{self, Sweep, member::Launcher};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

const STUDY: &str = "accuracy/stability";

/// The scenes of the study, by family.
pub const SCENES: [(&str, &str); 9] = [
    ("paper/triangle", "membrane, overdamped"),
    ("paper/tetrahedron-uniform", "membrane, overdamped"),
    ("paper/tetrahedron-proportional", "membrane, overdamped"),
    ("paper/sphere-3x2x1", "membrane, overdamped"),
    ("paper/sphere-3x2x1-proportional", "membrane, overdamped"),
    ("paper/rbc", "membrane, damped Verlet"),
    ("espresso/sphere393-ks", "membrane, Langevin"),
    ("espresso/sphere393-kslin", "membrane, Langevin"),
    ("espresso/motivation", "fluid-coupled (friction), Verlet"),
];

/// The factor above the prediction of the run expected to fail.
pub const ABOVE: f64 = 1.25;

/// One run of a scene at one dt.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The time step.
    pub dt: f64,
    /// The member's status (`done`, `converged`, `unstable`, `invalid`, `failed`).
    pub status: String,
    /// Whether it converged, when the stop rule is a convergence test (None otherwise).
    pub converged: Option<bool>,
    /// Wall seconds.
    pub seconds: f64,
    /// Steps taken.
    pub steps: f64,
    /// What went wrong, if anything.
    pub diagnosis: String,
}

impl Trial {
    /// Whether the run ran to its stop without failing.
    pub fn stable(&self) -> bool {
        matches!(self.status.as_str(), "done" | "converged")
    }

    /// Whether it reached the scene's stop: its step count or time, or its convergence test
    /// (converged or at its step cap: a cell says which).
    pub fn solved(&self) -> bool {
        self.stable()
    }
}

/// What the runs of one scene say.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The run at the scene's own dt.
    pub own: Trial,
    /// At half the prediction.
    pub half: Option<Trial>,
    /// At the prediction.
    pub at: Option<Trial>,
    /// At the preflight's prediction, when it differs from the full one.
    pub preflight: Option<Trial>,
    /// Above it.
    pub above: Option<Trial>,
    /// Of the runs at half the prediction and at it that reached the scene's stop, the one
    /// with fewer steps (the wall time of a run of a few milliseconds is the process's fixed
    /// cost), over the scene's own: own seconds / its seconds.
    pub speedup: Option<f64>,
    /// The same in steps: own steps / that run's steps.
    pub step_ratio: Option<f64>,
}

/// Sorts the trials of one scene into an [`Outcome`]; an error when the run at the scene's own
/// dt did not reach its stop (the scene itself is broken, not the prediction).
/// The half and the predicted dt are rounded as [`candidate`] does with `tau`, the one above
/// without (with a fluid it is the run above tau that the scene refuses).
pub fn outcome(
    scene: &str,
    own_dt: f64,
    predicted: Option<f64>,
    preflight_dt: Option<f64>,
    tau: Option<f64>,
    trials: &[Trial],
) -> Result<Outcome, String> {
    let find = |dt: f64| {
        trials
            .iter()
            .find(|t| ((t.dt - dt) / dt).abs() < 1e-9)
            .cloned()
    };
    let own = find(own_dt).ok_or(format!("{scene}: no run at its own dt {own_dt}"))?;
    if !own.stable() {
        return Err(format!(
            "{scene}: the run at its own dt = {own_dt} ended `{}`{}; hint: the scene as shipped must run, see the member's stderr.txt",
            own.status,
            if own.diagnosis.is_empty() {
                String::new()
            } else {
                format!(": {}", own.diagnosis)
            }
        ));
    }
    let (half, at, above) = match predicted {
        Some(p) => (
            find(candidate(p / 2.0, tau)),
            find(candidate(p, tau)),
            find(candidate(ABOVE * p, None)),
        ),
        None => (None, None, None),
    };
    let preflight = preflight_dt
        .map(|d| candidate(d, tau))
        .filter(|&d| predicted.is_none_or(|p| (d / candidate(p, tau) - 1.0).abs() > 1e-9))
        .and_then(find);
    let best = [&half, &at]
        .into_iter()
        .flatten()
        .filter(|t| t.solved())
        .min_by(|a, b| a.steps.total_cmp(&b.steps));
    let speedup = best
        .filter(|b| own.solved() && b.seconds > 0.0)
        .map(|b| own.seconds / b.seconds);
    let step_ratio = best
        .filter(|b| own.solved() && b.steps > 0.0)
        .map(|b| own.steps / b.steps);
    Ok(Outcome {
        own,
        half,
        at,
        preflight,
        above,
        speedup,
        step_ratio,
    })
}

/// A candidate time step: `dt` to 5 significant digits, rounded down to tau/n with a fluid
/// of LB step `tau`.
pub fn candidate(dt: f64, tau: Option<f64>) -> f64 {
    let dt = match tau {
        Some(t) if t > 0.0 => t / (t / dt).ceil().max(1.0),
        _ => dt,
    };
    // NOTE: × (1 + 10⁻¹²) so that a value whose decimal digits end there (0.1265 is
    // 12649.999… × 10⁻⁵ in binary) keeps them.
    let p = 10f64.powi(4 - dt.abs().log10().floor() as i32);
    (dt * p * (1.0 + 1e-12)).floor() / p
}

/// The analysis of one scene.
struct Predicted {
    full: Option<f64>,
    preflight: Option<f64>,
    seconds: f64,
    tau: Option<f64>,
}

fn predict(name: &str, opts: &LoadOptions) -> Result<Predicted, RunError> {
    let src = crate::SceneSource::find(name)?;
    let tau = src.parse()?.fluid.map(|f| f.tau);
    let mut scene = crate::load(&src, opts)?;
    let study = |e: analysis::StabilityError| RunError::Study {
        study: STUDY.into(),
        message: format!("{name}: {e}"),
    };
    let pre = preflight::preflight(&mut scene.sim)
        .map_err(study)?
        .and_then(|a| {
            a.objects
                .iter()
                .map(|o| o.dt)
                .collect::<Option<Vec<f64>>>()
                .and_then(|v| v.into_iter().reduce(f64::min))
        });
    let t0 = Instant::now();
    let full = analysis::report::check(
        &mut scene.sim,
        name,
        Some((&src, opts)),
        &analysis::Options::default(),
    )
    .map_err(study)?
    .and_then(|s| s.dt);
    Ok(Predicted {
        full,
        preflight: pre,
        seconds: t0.elapsed().as_secs_f64(),
        tau,
    })
}

fn trials(s: &Sweep, dir: &Path, convergence: bool) -> Vec<Trial> {
    s.rows
        .iter()
        .map(|r| {
            let summary: Option<serde_json::Value> =
                std::fs::read_to_string(dir.join(&r.dir).join("summary.json"))
                    .ok()
                    .and_then(|t| serde_json::from_str(&t).ok());
            Trial {
                dt: s.knobs[0].number(r.choice[0]).unwrap_or(f64::NAN),
                status: r.status.clone(),
                converged: summary
                    .as_ref()
                    .and_then(|v| v["converged"].as_bool())
                    .filter(|_| convergence),
                seconds: r.wall_seconds,
                steps: r.values[0],
                diagnosis: r.diagnosis.lines().next().unwrap_or("").to_owned(),
            }
        })
        .collect()
}

fn sci(x: Option<f64>) -> String {
    x.map_or("–".into(), |x| format!("{x:.4e}"))
}

fn trial_cell(t: &Option<Trial>) -> String {
    match t {
        None => "–".into(),
        Some(t) if t.stable() => format!(
            "{} in {:.3} s ({} steps{})",
            t.status,
            t.seconds,
            t.steps,
            if t.converged == Some(false) {
                ", step cap, not converged"
            } else {
                ""
            }
        ),
        Some(t) => format!(
            "**{}** after {:.3} s ({})",
            t.status,
            t.seconds,
            if t.status == "invalid" {
                // `file:line:col: message`: the message.
                t.diagnosis
                    .split_once(": ")
                    .map_or(t.diagnosis.as_str(), |(_, m)| m)
                    .split(';')
                    .next()
                    .unwrap_or("")
                    .trim()
                    .replace('|', "/")
            } else {
                t.diagnosis.split(':').next().unwrap_or("").to_owned()
            }
        ),
    }
}

/// The study (module docs).
pub fn run(out: &Path, opts: &LoadOptions) -> Result<Section, RunError> {
    let host = super::Host::now();
    let t0 = Instant::now();
    let launcher = Launcher::this_binary(opts)?;
    let figures = out.join("figures");
    std::fs::create_dir_all(&figures).map_err(|source| RunError::Write {
        path: figures.clone(),
        source,
    })?;
    let mut rows = String::new();
    let mut curves = Vec::new();
    let mut report = String::new();
    let mut notes = Vec::new();
    let mut doc = Vec::new();
    for (name, family) in SCENES {
        let spec = crate::SceneSource::find(name)?.parse()?;
        let own_dt = spec.dt.ok_or_else(|| RunError::Study {
            study: STUDY.into(),
            message: format!("{name} sets no dt; hint: the study varies `time_step`, which scales from the scene's dt"),
        })?;
        let p = predict(name, opts)?;
        let mut dts = vec![own_dt];
        if let Some(d) = p.full {
            let mut c = vec![
                candidate(d / 2.0, p.tau),
                candidate(d, p.tau),
                candidate(ABOVE * d, None),
            ];
            c.extend(p.preflight.map(|x| candidate(x, p.tau)));
            for c in c {
                if !dts.iter().any(|y| ((y - c) / c).abs() < 1e-9) {
                    dts.push(c);
                }
            }
        }
        dts.sort_by(|a, b| b.total_cmp(a));
        let dir = out.join(name.replace('/', "-"));
        let s = sweep::run(&sweep::Options {
            scene: name.to_owned(),
            set: Vec::new(),
            vary: vec![crate::sweep::knobs::vary_time_step(&dts)],
            observe: vec!["steps".into(), "time".into()],
            exact: Vec::new(),
            out: dir.clone(),
            target_error: None,
            jobs: 1,
            steps: None,
            launcher: launcher.clone(),
        })?;
        let convergence = matches!(spec.stop, crate::spec::StopSpec::Converged { .. });
        let tr = trials(&s, &dir, convergence);
        let o = outcome(name, own_dt, p.full, p.preflight, p.tau, &tr).map_err(|m| {
            RunError::Study {
                study: STUDY.into(),
                message: m,
            }
        })?;
        let _ = writeln!(
            rows,
            "| `{name}` | {family} | {own_dt} | {} | {} ({:.2} s) | {} | {} | {} | {} | {} | {} / {} |",
            sci(p.preflight),
            sci(p.full),
            p.seconds,
            trial_cell(&Some(o.own.clone())),
            trial_cell(&o.half),
            trial_cell(&o.at),
            if o.preflight.is_some() {
                trial_cell(&o.preflight)
            } else {
                "(same)".into()
            },
            trial_cell(&o.above),
            o.speedup.map_or("–".into(), |x| format!("{x:.2}×")),
            o.step_ratio.map_or("–".into(), |x| format!("{x:.2}×"))
        );
        // The figure: relative to the scene's own run, those long enough to time (≥ 0.05 s).
        if o.own.seconds >= 0.05 {
            let mut pts: Vec<(f64, f64)> = tr
                .iter()
                .filter(|t| t.solved() && t.seconds > 0.0)
                .map(|t| ((t.dt / own_dt).log10(), (t.seconds / o.own.seconds).log10()))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            curves.push(Curve {
                label: name.to_owned(),
                points: pts,
                markers: true,
            });
        }
        if let Some(t) = p.tau
            && p.full.is_some_and(|d| d > t)
        {
            notes.push(format!(
                "`{name}`: the membrane alone would be stable up to dt = {}, but a coupled membrane step must divide the LB step tau = {t}, which the fluid's viscosity and grid fix: the fluid, not the membrane, limits its time step, and nothing is gained by the prediction",
                sci(p.full)
            ));
        }
        let _ = writeln!(
            report,
            "{name}: own dt {own_dt}, predicted {} (preflight {}), speed-up {}",
            sci(p.full),
            sci(p.preflight),
            o.speedup.map_or("–".into(), |x| format!("{x:.2}×"))
        );
        doc.push(serde_json::json!({
            "scene": name,
            "dt": own_dt,
            "predicted_dt": p.full,
            "preflight_dt": p.preflight,
            "analysis_seconds": p.seconds,
            "trials": tr.iter().map(|t| serde_json::json!({
                "dt": t.dt, "status": t.status, "converged": t.converged,
                "wall_seconds": t.seconds, "steps": t.steps, "diagnosis": t.diagnosis,
            })).collect::<Vec<_>>(),
            "speedup": o.speedup,
        }));
    }
    write_atomic(
        &out.join("stability.json"),
        serde_json::to_string_pretty(&doc)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    plot::write(
        &figures.join("stability-cost"),
        &Figure {
            title: "time to solution against dt, relative to the scene's own dt",
            x_label: "log10 (dt / the scene's dt)",
            y_label: "log10 (wall seconds / the scene's own run's)",
            curves,
        },
    )?;
    let seconds = t0.elapsed().as_secs_f64();
    let markdown = format!(
        "## Stability as a cost: the largest stable dt and the time to solution there\n\n\
         `oif study accuracy/stability --out out/accuracy-stability --docs docs/ACCURACY.md` (issue 12, study 4). \
         This section was {}.\n\n\
         For each scene: the predicted stable dt of `oif check` (the stability analysis of `docs/STABILITY.md`, both states and the relaxation samples; its seconds beside it) and the cheaper one `oif run` makes before its first step (`preflight`: both states, no relaxation samples); \
         then one sweep (`--vary time_step=…`: the step counts of the stop rule and the recording follow dt, so every run covers the scene's own physical time, or its own step cap in time for a convergence rule) at the scene's own dt, at half the prediction, at the prediction (5 significant digits, rounded down), at the preflight's prediction when it differs and at {ABOVE} × the prediction, each a child process, run one at a time. \
         A cell gives the run's status and its wall seconds to the scene's stop (for a `converged` rule: to convergence, or \"step cap\" when it ran into `max_steps`, which `time_step` keeps at the same physical time), the steps taken, and for a failed run its diagnosis. \
         The speed-up is the scene's own run's wall seconds (and steps) over those of the run at half the prediction or at it that took fewer steps; below about 0.05 s a run's wall time is mostly the process's fixed cost (starting, building, writing), so for the triangle and the tetrahedra the steps tell the gain.\n\n\
         | scene | family | own dt | preflight dt | predicted dt (analysis s) | at own dt | at ½ prediction | at prediction | at preflight dt | at {ABOVE} × prediction | speed-up (wall / steps) |\n|---|---|---|---|---|---|---|---|---|---|---|\n{rows}\n\
         {}\n\
         ![time to solution against dt](figures/stability-cost.svg)\n\n\
         (Wall seconds to the scene's stop over the scene's own run's, against dt over the scene's own, log₁₀ both; one curve per scene whose own run took 0.05 s or more, only the runs that reached the stop.)\n",
        host.sentence(seconds),
        notes
            .iter()
            .map(|n| format!("- {n}.\n"))
            .collect::<String>()
    );
    Ok(Section {
        markdown,
        figures: vec![
            PathBuf::from("stability-cost.svg"),
            PathBuf::from("stability-cost.png"),
        ],
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(dt: f64, status: &str, converged: Option<bool>, seconds: f64) -> Trial {
        Trial {
            dt,
            status: status.into(),
            converged,
            seconds,
            steps: (2.0 / dt).round(),
            diagnosis: if status == "unstable" {
                "blow_up: node 0 moved".into()
            } else {
                String::new()
            },
        }
    }

    #[test]
    fn candidates_round_down_and_divide_the_lb_step() {
        assert_eq!(candidate(0.436834567, None), 0.43683);
        assert!(candidate(0.436834567, None) <= 0.436834567);
        assert_eq!(candidate(0.05, None), 0.05);
        assert_eq!(candidate(1.2650e-1, None), 0.1265);
        // With tau = 0.05 every candidate is tau/n.
        assert_eq!(candidate(0.41, Some(0.05)), 0.05);
        assert_eq!(candidate(0.03, Some(0.05)), 0.025);
    }

    #[test]
    fn the_outcome_sorts_the_runs_and_takes_the_fastest_solution() {
        let p = 0.4;
        let trials = [
            t(0.05, "converged", Some(true), 8.0),
            t(0.2, "converged", Some(true), 1.0),
            t(0.4, "done", Some(false), 4.0),
            t(0.5, "unstable", None, 0.01),
        ];
        let o = outcome("s", 0.05, Some(p), Some(0.2), None, &trials).unwrap();
        assert_eq!(o.half.as_ref().unwrap().dt, 0.2);
        assert_eq!(o.at.as_ref().unwrap().converged, Some(false));
        assert!(!o.above.as_ref().unwrap().stable());
        assert_eq!(o.preflight.as_ref().unwrap().dt, 0.2);
        // The one of the half and the predicted run with fewer steps counts.
        assert_eq!(o.speedup, Some(2.0));
        assert_eq!(o.step_ratio, Some(8.0));
        // The preflight agreeing with the prediction is not listed twice.
        let o = outcome("s", 0.05, Some(p), Some(0.4), None, &trials).unwrap();
        assert!(o.preflight.is_none());
        // No prediction: no speed-up.
        assert_eq!(
            outcome("s", 0.05, None, None, None, &trials)
                .unwrap()
                .speedup,
            None
        );
        // With a fluid (tau = 0.05) the half and the prediction round to tau: no gain.
        let fluid = [t(0.05, "done", None, 4.0), t(0.5125, "invalid", None, 0.01)];
        let o = outcome("f", 0.05, Some(0.41), None, Some(0.05), &fluid).unwrap();
        assert_eq!(o.at.as_ref().unwrap().dt, 0.05);
        assert_eq!(o.above.as_ref().unwrap().status, "invalid");
        assert_eq!(o.speedup, Some(1.0));
    }

    #[test]
    fn a_failed_run_at_the_scenes_own_dt_is_an_error_naming_it() {
        let trials = [t(0.05, "unstable", None, 0.1), t(0.2, "done", None, 0.1)];
        let e = outcome("paper/x", 0.05, Some(0.4), None, None, &trials).unwrap_err();
        assert!(
            e.contains("paper/x") && e.contains("`unstable`: blow_up"),
            "{e}"
        );
        assert!(e.contains("hint:"), "{e}");
        assert!(outcome("paper/x", 0.01, None, None, None, &trials).is_err());
    }
}
