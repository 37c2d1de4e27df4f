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
