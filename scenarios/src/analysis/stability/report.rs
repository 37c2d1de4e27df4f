//! What `oif check` and `oif stability` print from the analysis.

use super::{At, ObjectAnalysis, ObjectReport, Options, StabilityError, along_path, analyse};
use crate::simulation::Simulation;
use crate::{LoadOptions, SceneSource};
use std::fmt::Write as _;

/// The lines `oif check` prints and the warnings it raises.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CheckSummary {
    /// One line per object, then the scene's.
    pub lines: Vec<String>,
    /// Warnings: a dynamically unstable object, a scheme unstable at every dt, a dt above
    /// the prediction.
    pub warnings: Vec<String>,
    /// The scene's predicted stable dt, when every object was analysed and has a finite one.
    pub dt: Option<f64>,
}

fn complex(z: nalgebra::Complex<f64>) -> String {
    format!("{:.4e}{:+.4e}i", z.re, z.im)
}

/// The predictions of `reports` with the relaxation samples added ([`along_path`], run at
/// half the two states' prediction) when `src` is given.
pub fn with_path(
    mut reports: Vec<ObjectReport>,
    src: Option<(&SceneSource, &LoadOptions)>,
    opts: &Options,
) -> Result<Vec<ObjectReport>, StabilityError> {
    let predicted = reports
        .iter()
        .filter_map(ObjectReport::dt)
        .fold(f64::INFINITY, f64::min);
    if let Some((src, load)) = src
        && predicted.is_finite()
        && opts.path_steps > 0
    {
        along_path(&mut reports, src, load, 0.5 * predicted, opts)?;
    }
    Ok(reports)
}

/// The analysis `oif check` runs (no per-modulus removals; the relaxation samples when `src`
/// is given) and what it prints. `None` when no integrator moves the nodes.
pub fn check(
    sim: &mut Simulation,
    scene: &str,
    src: Option<(&SceneSource, &LoadOptions)>,
    opts: &Options,
) -> Result<Option<CheckSummary>, StabilityError> {
    let Some(reports) = analyse(sim, opts, false)? else {
        return Ok(None);
    };
    let reports = with_path(reports, src, opts)?;
    let mut out = CheckSummary::default();
    let mut all = reports.len() == sim.objects().len();
    let mut scene_dt = f64::INFINITY;
    for o in sim.objects() {
        if !reports.iter().any(|r| r.object == o.name) {
            out.lines.push(format!(
                "object `{}`: {} nodes, above the analysis's {} — the cheap bound stands for it",
                o.name,
                o.mesh.nodes(),
                opts.max_nodes
            ));
        }
    }
    for r in &reports {
        let seconds: f64 = r.states.iter().chain(&r.path).map(|a| a.seconds).sum();
        let evals: usize = r.states.iter().chain(&r.path).map(|a| a.force_evals).sum();
        let mut per_state: Vec<String> = r
            .states
            .iter()
            .map(|a| format!("{}: {}", a.at, a.dt))
            .collect();
        if let Some(p) = r
            .path
            .iter()
            .filter(|a| a.dt.dt().is_some())
            .min_by(|a, b| {
                a.dt.dt()
                    .unwrap_or(f64::INFINITY)
                    .total_cmp(&b.dt.dt().unwrap_or(f64::INFINITY))
            })
        {
            per_state.push(format!(
                "smallest along the relaxation, at the {}: {}",
                p.at, p.dt
            ));
        }
        let dominant = r.states[0]
            .dominant
            .map_or(String::new(), |d| format!("; stiffest mode mostly `{d}`"));
        match r.dt() {
            Some(dt) => {
                scene_dt = scene_dt.min(dt);
                let guard = r.guard_dt().map_or(String::new(), |g| {
                    format!("; the guard's first-move limit {g:.4e}")
                });
                out.lines.push(format!(
                    "object `{}`: predicted stable dt ≈ {dt:.4e} ({}{guard}{dominant}; {evals} force evaluations, {seconds:.2} s)",
                    r.object,
                    per_state.join(", ")
                ));
            }
            None => {
                all = false;
                out.lines.push(format!(
                    "object `{}`: no finite stable dt from the spectrum ({}; {evals} force evaluations, {seconds:.2} s)",
                    r.object,
                    per_state.join(", ")
                ));
            }
        }
        if let Some(reason) = r.every_dt() {
            out.warnings.push(format!(
                "object `{}`: the integrator is unstable at every dt: {reason}; hint: a smaller dt does not help, lower the viscosity below the friction or change the integrator",
                r.object
            ));
        }
        if let Some(a) = r.rest().filter(|a| a.unstable) {
            out.warnings.push(format!(
                "object `{}` is dynamically unstable at its rest shape: the linearised dynamics has the eigenvalue s = {} (Re s > 0), which no time step cures; hint: `oif stability {scene}` names the moduli whose removal makes it stable",
                r.object,
                complex(a.rightmost[0].value)
            ));
        }
    }
    if all && scene_dt.is_finite() {
        out.dt = Some(scene_dt);
        out.lines.push(format!(
            "scene: predicted stable dt ≈ {scene_dt:.4e} (the smallest over its objects)"
        ));
        if sim.dt() > scene_dt {
            out.warnings.push(format!(
                "dt = {} is above the predicted stable time step {scene_dt:.4e}; hint: lower dt",
                sim.dt()
            ));
        }
    }
    Ok(Some(out))
}

fn write_analysis(s: &mut String, a: &ObjectAnalysis) {
    let _ = writeln!(
        s,
        "  at the {}{}: {}{}",
        a.at,
        a.without
            .map_or(String::new(), |w| format!(" without `{w}`")),
        a.dt,
        a.guard_dt.map_or(String::new(), |g| format!(
            "; the guard's first-move limit dt ≤ {g:.4e}"
        ))
    );
    let _ = writeln!(
        s,
        "    K asymmetry {:.2e} ({}; the laws {}){}",
        a.asymmetry,
        if a.asymmetry < 1e-6 {
            "symmetric"
        } else {
            "non-symmetric"
        },
        if a.claim_contradicted() {
            "claim to be conservative, which the probe contradicts"
        } else if a.conservative {
            "are conservative"
        } else {
            "are not all conservative"
        },
        a.lanczos
            .map_or(String::new(), |l| format!("; Lanczos λ_max(K) = {l:.6e}"))
    );
    let ks: Vec<String> = a
        .stiffness
        .iter()
        .map(|e| format!("{} (res {:.1e})", complex(e.value), e.residual))
        .collect();
    let _ = writeln!(s, "    largest |κ| of K: {}", ks.join(", "));
    if let Some(c) = a.viscosity {
        let _ = writeln!(s, "    largest eigenvalue of C = −∂F/∂v: {c:.6e}");
    }
    if let Some(d) = a.dominant {
        let _ = writeln!(s, "    stiffest mode dominated by `{d}`");
    }
    let rs: Vec<String> = a
        .rightmost
        .iter()
        .map(|e| format!("{} (res {:.1e})", complex(e.value), e.residual))
        .collect();
    let _ = writeln!(
        s,
        "    rightmost s of the continuous system (scale ρ = {:.4e}): {}",
        a.scale,
        rs.join(", ")
    );
    let _ = writeln!(
        s,
        "    {}; {} force evaluations, {} products, {:.3} s",
        match (a.at, a.unstable) {
            (At::Rest, true) => "DYNAMICALLY UNSTABLE (Re s > 1e-6 ρ and above its residual)",
            (At::Rest, false) => "dynamically stable",
            (_, true) =>
                "locally diverging (Re s > 0 of a frozen linearisation away from equilibrium: no verdict)",
            (_, false) => "locally contracting",
        },
        a.force_evals,
        a.products,
        a.seconds
    );
}

/// The details `oif stability` prints: per object and state, the extreme eigenvalues, the
/// dominating modulus, the stable dt, and for an unstable state each modulus's removal.
pub fn details(reports: &[ObjectReport]) -> String {
    let mut s = String::new();
    for r in reports {
        let _ = writeln!(s, "object `{}` ({} nodes)", r.object, r.nodes);
        for a in &r.states {
            write_analysis(&mut s, a);
        }
        for a in &r.path {
            let top = a
                .stiffness
                .first()
                .map_or(String::new(), |e| complex(e.value));
            let _ = writeln!(
                s,
                "  at the {}: {}{} (largest |κ| {top}; {} force evaluations, {:.3} s)",
                a.at,
                a.dt,
                a.guard_dt
                    .map_or(String::new(), |g| format!("; guard dt ≤ {g:.4e}")),
                a.force_evals,
                a.seconds
            );
        }
        if !r.removals.is_empty() {
            let _ = writeln!(s, "  each modulus removed in turn, at the rest shape:");
            for a in &r.removals {
                let top = a
                    .rightmost
                    .first()
                    .map_or(String::new(), |e| complex(e.value));
                let _ = writeln!(
                    s,
                    "    without `{}` at the {}: {} (rightmost s = {top}), {}",
                    a.without.unwrap_or("?"),
                    a.at,
                    if a.unstable { "unstable" } else { "stable" },
                    a.dt
                );
            }
            let culprits = r.culprits();
            let _ = writeln!(
                s,
                "  {}",
                if culprits.is_empty() {
                    "no single modulus's removal makes it stable".to_string()
                } else {
                    format!(
                        "removing any one of {} makes it stable",
                        culprits
                            .iter()
                            .map(|c| format!("`{c}`"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                }
            );
        }
        let _ = writeln!(
            s,
            "  predicted stable dt: {} (spectrum {}, guard {})",
            r.dt()
                .map_or("none finite".to_string(), |d| format!("{d:.4e}")),
            r.spectral_dt()
                .map_or("-".to_string(), |d| format!("{d:.4e}")),
            r.guard_dt().map_or("-".to_string(), |d| format!("{d:.4e}"))
        );
    }
    s
}

/// The state names, for tables.
pub fn state_name(at: At) -> &'static str {
    match at {
        At::Initial => "initial",
        At::Rest => "rest",
        At::Path { .. } => "path",
    }
}
