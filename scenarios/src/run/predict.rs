//! The run-time prediction of `oif check`: what a scene's run will cost on this machine, from
//! per-element costs measured on the scene itself.
//!
//! [`predict`] steps the built scene for a short probe (at least [`MIN_PROBE_STEPS`] steps
//! and two LB steps, until [`PROBE_SECONDS`] have passed or [`MAX_PROBE_STEPS`] were taken),
//! after one warm-up step that is not counted. From the seconds each effect of the plan spent
//! it derives a cost per element and run: nanoseconds per lattice node and LB step for the
//! fluid, per membrane node for an object's reductions, force passes, walls and integration,
//! per coupled node for the coupling and per node of all objects for the interactions. What a
//! step spends outside its effects (the blow-up guard, the snapshot copies) is one more line,
//! per step. The prediction is those costs times the elements and the runs of the whole run
//! (`stop`'s step cap).
//!
//! [`predict_run`] adds what the runner does besides the steps, each timed on the probed
//! state and counted at the scene's own cadence: the run checks of a check step
//! ([`crate::checks`]), a `series.csv` row, and a VTK frame (its copy on the step thread, the
//! encoding and the write, into a temporary folder; an upper bound, since a run's writer
//! thread overlaps the steps). What it leaves out: the set-up (building the scene, the
//! analysis `oif run` makes before its first step), the outline picture, checkpoints, and any
//! change of cost along the run (the walls skip nodes far from the boundaries, contact gets
//! dearer as cells meet). `oif sweep` and `docs/ACCURACY.md` put the prediction beside the measured
//! wall time.
//!
//! The probe changes the simulation it runs on (it advances it): `oif check` runs it last, on
//! a scene it does not run afterwards.

use crate::error::Unstable;
use crate::loaded::Scene;
use crate::output::{Series, VtkWriter};
use crate::plan::EffectKind;
use crate::simulation::Simulation;
use crate::units::Units;
use std::fmt;
use std::time::Instant;

/// Wall seconds the probe runs for, at most (unless [`MIN_PROBE_STEPS`] take longer).
pub const PROBE_SECONDS: f64 = 0.25;
/// Steps the probe takes at least (after the warm-up step), and at least two LB steps.
pub const MIN_PROBE_STEPS: u64 = 3;
/// Steps the probe takes at most.
pub const MAX_PROBE_STEPS: u64 = 2000;

/// The cost of one effect of the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct EffectCost {
    /// The effect's name in the plan (`fluid/lb`, `cell/stretching`, ..), or `step overhead`.
    pub name: String,
    /// What it runs over, as counted: `lattice nodes`, `nodes`, `coupled nodes`.
    pub per: &'static str,
    /// How many of them.
    pub elements: u64,
    /// Measured nanoseconds per element and run.
    pub ns_per_element: f64,
    /// Runs per scene step (1/`lb_every` for the fluid).
    pub runs_per_step: f64,
    /// Predicted seconds over the whole run.
    pub seconds: f64,
    /// The object it runs on, for the effects of one object.
    pub object: Option<usize>,
}

/// A scene's predicted run time.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// Steps the run will take (its step cap).
    pub steps: u64,
    /// Steps the probe measured (the warm-up step not counted).
    pub probe_steps: u64,
    /// Rayon threads the probe ran with.
    pub threads: usize,
    /// Per effect, in plan order, then the step overhead.
    pub effects: Vec<EffectCost>,
    /// Predicted seconds of the whole run (the sum of [`Prediction::effects`]).
    pub seconds: f64,
    /// Whether the outputs and run checks are in it ([`predict_run`]).
    pub with_outputs: bool,
}

impl Prediction {
    /// Predicted seconds per step.
    pub fn seconds_per_step(&self) -> f64 {
        self.seconds / self.steps.max(1) as f64
    }

    /// The prediction with the effects of each run of copies in `runs`
    /// ([`crate::describe::object_runs`] of `sim`) summed into one line per effect: the
    /// seconds and elements added, the cost per element their mean weighted by elements.
    pub fn grouped(&self, sim: &Simulation, runs: &[crate::describe::ObjectRun]) -> Prediction {
        let objects = sim.objects();
        let mut run_of = vec![0; objects.len()];
        for (i, r) in runs.iter().enumerate() {
            run_of[r.objects.clone()].fill(i);
        }
        let mut out = self.clone();
        out.effects.clear();
        // Per (run, effect name without the object's): its line in `out.effects`.
        let mut line: std::collections::HashMap<(usize, String), usize> = Default::default();
        for e in &self.effects {
            let Some(o) = e.object.filter(|&o| runs[run_of[o]].objects.len() > 1) else {
                out.effects.push(e.clone());
                continue;
            };
            let r = run_of[o];
            let rest = e
                .name
                .strip_prefix(objects[o].name.as_str())
                .unwrap_or(&e.name)
                .to_owned();
            match line.get(&(r, rest.clone())) {
                Some(&k) => {
                    let m = &mut out.effects[k];
                    let n = m.elements + e.elements;
                    if n > 0 {
                        m.ns_per_element = (m.ns_per_element * m.elements as f64
                            + e.ns_per_element * e.elements as f64)
                            / n as f64;
                    }
                    m.elements = n;
                    m.seconds += e.seconds;
                }
                None => {
                    line.insert((r, rest.clone()), out.effects.len());
                    out.effects.push(EffectCost {
                        name: format!("{}{rest}", runs[r].label(sim)),
                        ..e.clone()
                    });
                }
            }
        }
        out
    }

    /// The report of `oif check`: [`Prediction::grouped`] by `runs`, as text.
    pub fn report(&self, sim: &Simulation, runs: &[crate::describe::ObjectRun]) -> String {
        self.grouped(sim, runs).to_string()
    }
}

/// Seconds as a person reads them: `840 ms`, `12.3 s`, `4 min 05 s`, `2 h 13 min`.
pub fn human_seconds(s: f64) -> String {
    if !s.is_finite() {
        return format!("{s}");
    }
    if s < 1.0 {
        format!("{:.0} ms", s * 1e3)
    } else if s < 60.0 {
        format!("{s:.1} s")
    } else if s < 3600.0 {
        let m = (s / 60.0).floor();
        format!("{m:.0} min {:02.0} s", s - 60.0 * m)
    } else {
        let h = (s / 3600.0).floor();
        format!("{h:.0} h {:02.0} min", (s - 3600.0 * h) / 60.0)
    }
}

impl fmt::Display for Prediction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "predicted run time: {} for {} steps ({:.4} ms per step) on {} thread(s), from a probe of {} steps on this scene; {}",
            human_seconds(self.seconds),
            self.steps,
            self.seconds_per_step() * 1e3,
            self.threads,
            self.probe_steps,
            if self.with_outputs {
                "set-up not included"
            } else {
                "outputs, run checks and set-up not included"
            }
        )?;
        for e in &self.effects {
            let share = if self.seconds > 0.0 {
                100.0 * e.seconds / self.seconds
            } else {
                0.0
            };
            let cost = if e.elements == 1 {
                format!(
                    "{:.3} ms × {} {}s",
                    e.ns_per_element * 1e-6,
                    (e.runs_per_step * self.steps as f64).round(),
                    e.per
                )
            } else if e.elements > 0 {
                format!(
                    "{:.2} ns × {} {} × {} per step",
                    e.ns_per_element,
                    e.elements,
                    e.per,
                    trim(e.runs_per_step)
                )
            } else {
                format!("{:.2} µs per step", e.ns_per_element * 1e-3)
            };
            writeln!(
                f,
                "  {share:>5.1} % {:>11}  {cost:<44} {}",
                human_seconds(e.seconds),
                e.name
            )?;
        }
        Ok(())
    }
}

fn trim(x: f64) -> String {
    if x == x.round() {
        format!("{x:.0}")
    } else {
        format!("{x:.4}")
    }
}

/// What one run of effect `e` runs over: (what, how many).
fn elements(sim: &Simulation, kind: &EffectKind) -> (&'static str, u64) {
    let all_nodes = || sim.particles().len() as u64;
    match kind {
        EffectKind::Quantities { object, .. }
        | EffectKind::Forces { object, .. }
        | EffectKind::Walls { object } => ("nodes", sim.objects()[*object].range.len() as u64),
        EffectKind::Interaction { .. } => ("nodes", all_nodes()),
        EffectKind::Coupling { .. } => ("coupled nodes", all_nodes()),
        EffectKind::Integrate => ("nodes", all_nodes()),
        EffectKind::Fluid { .. } => (
            "lattice nodes",
            sim.fluid()
                .map(|f| f.lattice.grid().iter().product::<usize>() as u64)
                .unwrap_or(0),
        ),
    }
}

/// Probes `sim` (advancing it) and predicts a run of `steps` steps. An unstable probe step
/// is returned as the error: the run would stop there too.
pub fn predict(sim: &mut Simulation, steps: u64) -> Result<Prediction, Unstable> {
    // The warm-up step: first-touch page faults, caches, the thread pool's start.
    sim.step()?;
    let lb_every = sim.fluid().map(|f| f.every).unwrap_or(1);
    // Whole cycles of the fluid's and the forces' rates, at least two of each.
    let cycle = lb_every.max(sim.plan().forces_every());
    let min_steps = MIN_PROBE_STEPS.max(2 * cycle).div_ceil(cycle) * cycle;
    let seconds0 = sim.effect_seconds().to_vec();
    let runs0 = sim.effect_runs().to_vec();
    let start = Instant::now();
    let mut taken = 0u64;
    while taken < MAX_PROBE_STEPS
        && (taken < min_steps || start.elapsed().as_secs_f64() < PROBE_SECONDS)
    {
        sim.step()?;
        taken += 1;
    }
    let wall = start.elapsed().as_secs_f64();
    let mut effects = Vec::new();
    let mut in_effects = 0.0;
    for (i, e) in sim.plan().effects().iter().enumerate() {
        let secs = sim.effect_seconds()[i] - seconds0[i];
        let runs = sim.effect_runs()[i] - runs0[i];
        in_effects += secs;
        let (per, n) = elements(sim, &e.kind);
        let per_run = if runs > 0 { secs / runs as f64 } else { 0.0 };
        let rps = sim.plan().runs_per_step(i);
        effects.push(EffectCost {
            name: e.name.clone(),
            per,
            elements: n,
            ns_per_element: if n > 0 { per_run * 1e9 / n as f64 } else { 0.0 },
            runs_per_step: rps,
            seconds: per_run * rps * steps as f64,
            object: e.kind.object(),
        });
    }
    let overhead = ((wall - in_effects) / taken as f64).max(0.0);
    effects.push(EffectCost {
        name: "step overhead".into(),
        per: "",
        elements: 0,
        ns_per_element: overhead * 1e9,
        runs_per_step: 1.0,
        seconds: overhead * steps as f64,
        object: None,
    });
    let seconds = effects.iter().map(|e| e.seconds).sum();
    Ok(Prediction {
        steps,
        probe_steps: taken,
        threads: rayon::current_num_threads(),
        effects,
        seconds,
        with_outputs: false,
    })
}

/// Wall seconds of `f`, the fastest of `n` calls (the first may fault pages in).
fn fastest<E>(n: usize, mut f: impl FnMut() -> Result<(), E>) -> Result<f64, E> {
    let mut best = f64::INFINITY;
    for _ in 0..n {
        let t = Instant::now();
        f()?;
        best = best.min(t.elapsed().as_secs_f64());
    }
    Ok(best)
}

/// Check steps of a run of `steps` steps (counted up to 10⁷ steps, then scaled).
fn check_steps(scene: &Scene, steps: u64) -> u64 {
    let counted = steps.min(10_000_000);
    let n = (1..=counted)
        .filter(|&s| scene.checks.is_check_step(s))
        .count() as u64;
    if counted == steps {
        n
    } else {
        (n as f64 * steps as f64 / counted as f64).round() as u64
    }
}

/// [`predict`] for a run of `scene` as `oif run` makes it: the steps, then the run checks,
/// the `series.csv` rows and the VTK frames at the scene's cadence (module docs). Advances
/// the scene's simulation.
pub fn predict_run(scene: &mut Scene) -> Result<Prediction, Unstable> {
    let steps = scene.stop.max_steps;
    let mut p = predict(&mut scene.sim, steps)?;
    let mut add = |name: &str, per: &'static str, count: u64, seconds_each: f64| {
        p.effects.push(EffectCost {
            name: name.to_owned(),
            per,
            elements: 1,
            ns_per_element: seconds_each * 1e9,
            runs_per_step: count as f64 / steps.max(1) as f64,
            seconds: seconds_each * count as f64,
            object: None,
        });
    };
    let checks = check_steps(scene, steps);
    if checks > 0 {
        let sim = &scene.sim;
        let each = fastest(3, || scene.checks.check_once(sim))?;
        add("run checks", "check step", checks, each);
    }
    let units = Units::new(&scene.units);
    let rows = steps / scene.record.series_every.max(1) + 2;
    let mut series = Series::new(&scene.sim, &units, Series::per_object(&scene.record));
    let mut cells = scene
        .record
        .populations
        .as_ref()
        .map(|p| crate::cells::CellTable::new(p, &scene.sim));
    let each = fastest::<Unstable>(3, || {
        series.record(&scene.sim);
        if let Some(c) = &mut cells {
            c.record(&scene.sim);
        }
        Ok(())
    })?;
    let what = if cells.is_some() {
        "series.csv and cells.csv rows"
    } else {
        "series.csv rows"
    };
    add(what, "row", rows, each);
    if scene.record.vtk {
        let frames = scene.record.vtk_every.map_or(0, |k| steps / k.max(1)) + 2;
        let dir = std::env::temp_dir().join(format!("oif-predict-{}", std::process::id()));
        let groups = crate::output::groups(&scene.sim, &scene.record);
        let sim = &scene.sim;
        // A frame whole: the copy, then the writer thread's encoding and write waited for; a
        // new writer each time (a writer skips a second frame of the same time).
        let each = fastest(2, || {
            let mut w = VtkWriter::new(
                dir.join("vtk"),
                groups.clone(),
                scene.record.vtk_format,
                units.clone(),
            );
            w.write(sim).and_then(|()| w.finish())
        });
        let _ = std::fs::remove_dir_all(&dir);
        // A frame that cannot be written here (a full temporary folder) is left out, not an
        // error of the check.
        if let Ok(each) = each {
            add("VTK frames", "frame", frames, each);
        }
    }
    p.seconds = p.effects.iter().map(|e| e.seconds).sum();
    p.with_outputs = true;
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{LoadOptions, SceneSource, load};

    fn scene(name: &str) -> crate::Scene {
        load(&SceneSource::find(name).unwrap(), &LoadOptions::default())
            .unwrap_or_else(|e| panic!("{e}"))
    }

    /// Every effect of the plan gets a line with its elements, in plan order, the overhead
    /// last, and the total is their sum; a coupled scene counts lattice and coupled nodes.
    #[test]
    fn a_coupled_scene_is_predicted_effect_by_effect() {
        let mut s = scene("espresso/motivation");
        let names = s.sim.plan().names();
        let lattice = s
            .sim
            .fluid()
            .unwrap()
            .lattice
            .grid()
            .iter()
            .product::<usize>() as u64;
        let nodes = s.sim.particles().len() as u64;
        let every = s.sim.fluid().unwrap().every;
        let p = predict(&mut s.sim, 10_000).unwrap();
        assert_eq!(p.effects.len(), names.len() + 1);
        for (e, n) in p.effects.iter().zip(&names) {
            assert_eq!(&e.name, n);
            assert!(e.seconds.is_finite() && e.seconds >= 0.0, "{e:?}");
        }
        assert_eq!(p.effects.last().unwrap().name, "step overhead");
        let lb = p.effects.iter().find(|e| e.name == "fluid/lb").unwrap();
        assert_eq!((lb.per, lb.elements), ("lattice nodes", lattice));
        assert_eq!(lb.runs_per_step, 1.0 / every as f64);
        assert!(lb.ns_per_element > 0.0);
        let c = p
            .effects
            .iter()
            .find(|e| e.name.starts_with("coupling/"))
            .unwrap();
        assert_eq!((c.per, c.elements), ("coupled nodes", nodes));
        let sum: f64 = p.effects.iter().map(|e| e.seconds).sum();
        assert!((p.seconds - sum).abs() <= 1e-12 * sum);
        assert!(p.probe_steps >= MIN_PROBE_STEPS.max(2 * every));
        assert_eq!(p.steps, 10_000);
        assert!(p.to_string().starts_with("predicted run time: "));
    }

    /// A probe that goes unstable returns the run's own error instead of a prediction.
    #[test]
    fn an_unstable_probe_is_the_runs_error() {
        let text = include_str!("../../../tests/hard-cases/stiff-sphere-overdamped.ron");
        assert!(text.contains("dt: 1.2e-4,"));
        // Twenty times the step the hard case is already unstable at.
        let text = text.replace("dt: 1.2e-4,", "dt: 2.4e-3,");
        let mut s = load(
            &SceneSource::from_text("stiff", text),
            &LoadOptions::default(),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert!(predict(&mut s.sim, 1000).is_err());
    }

    #[test]
    fn seconds_read_like_a_clock() {
        assert_eq!(human_seconds(0.0123), "12 ms");
        assert_eq!(human_seconds(12.34), "12.3 s");
        assert_eq!(human_seconds(245.0), "4 min 05 s");
        assert_eq!(human_seconds(7980.0), "2 h 13 min");
    }
}
