//! The analysis `oif run` makes before its first step, and the diagnosis of a failed run it
//! refines.
//!
//! The cheap per-node bound (`Simulation::stable_dt`) ignores the viscous laws and the
//! spectrum, so a run of issue 11's case 9 (explicit membrane viscosity under overdamped
//! dynamics, C's largest eigenvalue above γ) ended on the blow-up guard with "hint: lower dt",
//! which no dt cures. Before a run, [`preflight`] analyses each object at its initial state
//! and its rest shape ([`super::analyse_object`]) without the relaxation samples and the
//! per-modulus removals of `oif check`, and looks for the rightmost eigenvalues (dynamic
//! instability) only for objects whose laws are not all conservative (`Law::conservative`: a
//! damped conservative set cannot be unstable at its rest shape). Objects with more than
//! [`PREFLIGHT_MAX_NODES`] nodes are skipped with a notice. [`RunAnalysis::diagnose`] then
//! turns a failure of the guard or of the run checks into `viscosity_unstable` or
//! `laws_unstable` when the analysis found the object unstable at every dt, and says whether
//! the run's dt was above the predicted stable dt otherwise.

use super::{At, DtLimit, Options, StabilityError, analyse_object, scheme_of};
use crate::error::{Unstable, UnstableKind};
use crate::simulation::Simulation;
use oif_integrators::Scheme;

/// Objects with more nodes are not analysed before a run (the analysis's cost grows with the
/// node count; about a second for a 670-node cell including `oif check`'s relaxation samples).
pub const PREFLIGHT_MAX_NODES: usize = 3000;

/// What the analysis says of one object.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectVerdict {
    /// The object's name.
    pub object: String,
    /// The predicted stable dt (spectral and guard limits of both states), if finite.
    pub dt: Option<f64>,
    /// Why the scheme is unstable at every dt, if it is.
    pub every_dt: Option<String>,
    /// C's largest eigenvalue and γ when the overdamped scheme's explicit viscous force makes
    /// it unstable at every dt (c ≥ γ).
    pub viscous: Option<(f64, f64)>,
    /// Whether the rest shape is dynamically unstable (`None`: not looked at, the laws are
    /// conservative).
    pub unstable_rest: Option<bool>,
}

/// The analysis of a scene before its run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunAnalysis {
    /// One verdict per analysed object.
    pub objects: Vec<ObjectVerdict>,
    /// Warnings to print before the run (a dt above the prediction, an object unstable at
    /// every dt or at its rest shape, an object skipped).
    pub warnings: Vec<String>,
    /// Wall-clock seconds spent.
    pub seconds: f64,
}

/// Analyses every object of `sim` with at most [`PREFLIGHT_MAX_NODES`] nodes, leaving the
/// simulation's state as it was. `None` when no integrator moves the nodes.
pub fn preflight(sim: &mut Simulation) -> Result<Option<RunAnalysis>, StabilityError> {
    let t0 = std::time::Instant::now();
    let Some(scheme) = scheme_of(sim) else {
        return Ok(None);
    };
    let mut out = RunAnalysis::default();
    let dt = sim.dt();
    for o in 0..sim.objects().len() {
        let obj = &sim.objects()[o];
        let (name, nodes) = (obj.name.clone(), obj.mesh.nodes());
        if nodes > PREFLIGHT_MAX_NODES {
            out.warnings.push(format!(
                "object `{name}`: {nodes} nodes, above the {PREFLIGHT_MAX_NODES} that `oif run` analyses before a run; only the cheap bound was checked (`oif check` analyses up to {} nodes)",
                Options::default().max_nodes
            ));
            continue;
        }
        let conservative = obj.forces.moduli().iter().all(|m| m.conservative());
        let mut verdict = ObjectVerdict {
            object: name.clone(),
            dt: None,
            every_dt: None,
            viscous: None,
            unstable_rest: None,
        };
        let mut limit = f64::INFINITY;
        let mut finite = true;
        for at in [At::Initial, At::Rest] {
            let opts = Options {
                rightmost: at == At::Rest && !conservative,
                path_steps: 0,
                ..Options::default()
            };
            let a = analyse_object(sim, o, at, scheme, None, &opts)?;
            match &a.dt {
                DtLimit::Below(d) => limit = limit.min(*d),
                DtLimit::Unbounded => {}
                DtLimit::EveryDt { reason } => {
                    finite = false;
                    verdict.every_dt.get_or_insert_with(|| reason.clone());
                    if let (Scheme::Overdamped { gamma }, Some(c)) = (scheme, a.viscosity)
                        && c >= gamma
                    {
                        verdict.viscous.get_or_insert((c, gamma));
                    }
                }
            }
            if let Some(g) = a.guard_dt {
                limit = limit.min(g);
            }
            if at == At::Rest && opts.rightmost {
                verdict.unstable_rest = Some(a.unstable);
            }
        }
        verdict.dt = (finite && limit.is_finite()).then_some(limit);
        if let Some(reason) = &verdict.every_dt {
            out.warnings.push(format!(
                "object `{name}` is unstable at every dt: {reason}; hint: {}",
                verdict.hint()
            ));
        } else if let Some(p) = verdict.dt
            && dt > p
        {
            out.warnings.push(format!(
                "object `{name}`: dt = {dt} is above the predicted stable dt {p:.4e} (the stability analysis); hint: lower dt below it"
            ));
        }
        if verdict.unstable_rest == Some(true) {
            out.warnings.push(format!(
                "object `{name}` is dynamically unstable at its rest shape (a rightmost eigenvalue with Re s > 0): its laws are not all conservative, and no dt cures it; `oif stability` names the moduli whose removal helps"
            ));
        }
        out.objects.push(verdict);
    }
    out.seconds = t0.elapsed().as_secs_f64();
    Ok(Some(out))
}

impl ObjectVerdict {
    /// What to change when the object is unstable at every dt.
    fn hint(&self) -> String {
        match self.viscous {
            Some((c, gamma)) => format!(
                "the overdamped integrator applies the viscous force explicitly, stable only while C's largest eigenvalue c = {c:.4e} stays below γ = {gamma}: lower the viscous moduli (membrane_viscosity's kvisc) by more than c/γ = {:.3}×, or raise γ above {c:.4e}; lowering dt will not help",
                c / gamma
            ),
            None => "lowering dt will not help; change the laws or their moduli (`oif stability` for the details)".to_owned(),
        }
    }
}

impl RunAnalysis {
    /// The verdict of object `name`, if it was analysed.
    pub fn object(&self, name: &str) -> Option<&ObjectVerdict> {
        self.objects.iter().find(|v| v.object == name)
    }

    /// `u` (a failure of the blow-up guard or of the run checks at `dt`) with the diagnosis
    /// the analysis gives: an object unstable at every dt fails as `viscosity_unstable` (the
    /// explicit viscous force) or `laws_unstable`, whatever check caught it first; a
    /// `blow_up` or `dt_too_large` at a dt above the predicted stable dt says so. A fluid
    /// failure, or one of an object not analysed, is returned as it was.
    pub fn diagnose(&self, mut u: Unstable, dt: f64) -> Unstable {
        if u.fluid || u.kind == UnstableKind::ObjectsMet {
            return u;
        }
        let Some(v) = self.object(&u.object) else {
            return u;
        };
        if let Some(reason) = &v.every_dt {
            let kind = if v.viscous.is_some() {
                UnstableKind::ViscosityUnstable
            } else {
                UnstableKind::LawsUnstable
            };
            if u.kind != kind {
                u.detail = format!(
                    "{} (caught as `{}`); the stability analysis found the object unstable at every dt: {reason}",
                    u.detail,
                    u.kind.name()
                );
                u.kind = kind;
                u.hint = v.hint();
            }
            return u;
        }
        if matches!(u.kind, UnstableKind::BlowUp | UnstableKind::DtTooLarge)
            && let Some(p) = v.dt
        {
            if dt > p {
                u.detail = format!(
                    "{}; dt = {dt} is above the predicted stable dt {p:.4e}",
                    u.detail
                );
                u.hint = format!("lower dt below {p:.4e} (the stability analysis)");
            } else {
                u.detail = format!(
                    "{}; dt = {dt} is below the stable dt {p:.4e} predicted at the initial state and the rest shape (a state along the run was stiffer: `oif stability` samples the relaxation)",
                    u.detail
                );
            }
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{LoadOptions, RunError, SceneSource, load, runner};

    fn scene(kvisc: f64, gamma: f64) -> crate::Scene {
        let text = format!(
            "(objects: [(name: \"s\", mesh: icosphere(level: 2), deform: [scale(factors: (1.2, 1.0, 0.9))], \
             moduli: [stretching(ks: 1.0), local_area_uniform(kal: 1.0), volume_uniform(kv: 1.0), membrane_viscosity(kvisc: {kvisc:?})])], \
             integrator: overdamped(gamma: {gamma:?}), dt: 0.001, stop: steps(300), record: (series_every: 100))"
        );
        load(&SceneSource::from_text("t", text), &LoadOptions::default()).unwrap()
    }

    fn failure(s: &mut crate::Scene) -> Unstable {
        match runner::run(s, None, &mut |_, _| {}) {
            Err(RunError::Unstable(u)) => u,
            other => panic!("expected a failure: {other:?}"),
        }
    }

    #[test]
    fn the_viscous_case_fails_as_viscosity_unstable_only_with_the_analysis() {
        let mut s = scene(0.5, 1.0);
        let a = preflight(&mut s.sim).unwrap().unwrap();
        let v = a.object("s").unwrap();
        let (c, gamma) = v.viscous.expect("c ≥ γ");
        assert!(c > gamma, "{c} vs {gamma}");
        assert!(v.every_dt.is_some() && v.dt.is_none(), "{v:?}");
        assert!(
            a.warnings[0].contains("unstable at every dt"),
            "{:?}",
            a.warnings
        );
        // Without the analysis the guard or the checks catch it as a time-step problem.
        let plain = failure(&mut scene(0.5, 1.0));
        assert_ne!(plain.kind, UnstableKind::ViscosityUnstable, "{plain}");
        s.checks.set_analysis(a);
        let u = failure(&mut s);
        assert_eq!(u.kind, UnstableKind::ViscosityUnstable, "{u}");
        assert_eq!(u.step, plain.step, "the same failure, diagnosed");
        assert!(
            u.hint.contains("kvisc") && u.hint.contains("raise γ"),
            "{u}"
        );
    }

    #[test]
    fn the_analysis_leaves_the_run_bit_for_bit_unchanged() {
        // γ = 4 > c: stable; a run after the analysis equals one without it.
        let mut a = scene(0.5, 4.0);
        let r = preflight(&mut a.sim).unwrap().unwrap();
        let v = r.object("s").unwrap();
        assert!(v.every_dt.is_none() && v.dt.is_some(), "{v:?}");
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
        a.checks.set_analysis(r);
        let mut b = scene(0.5, 4.0);
        runner::run(&mut a, None, &mut |_, _| {}).unwrap();
        runner::run(&mut b, None, &mut |_, _| {}).unwrap();
        let bits = |s: &crate::Scene| {
            s.sim
                .particles()
                .positions
                .iter()
                .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
                .collect::<Vec<u64>>()
        };
        assert_eq!(bits(&a), bits(&b));
    }

    #[test]
    fn a_dt_above_the_prediction_is_said_in_the_warning_and_the_diagnosis() {
        let mut s = scene(0.0, 1.0);
        let a = preflight(&mut s.sim).unwrap().unwrap();
        let p = a.object("s").unwrap().dt.unwrap();
        let u = Unstable {
            step: 5,
            object: "s".into(),
            fluid: false,
            detail: "a node moved too far".into(),
            hint: "lower dt".into(),
            kind: UnstableKind::BlowUp,
        };
        let above = a.diagnose(u.clone(), 2.0 * p);
        assert_eq!(above.kind, UnstableKind::BlowUp);
        assert!(
            above.detail.contains("above the predicted stable dt"),
            "{above}"
        );
        let below = a.diagnose(u, 0.5 * p);
        assert!(below.detail.contains("below the stable dt"), "{below}");
    }
}
