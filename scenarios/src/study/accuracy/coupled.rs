//! `oif study accuracy/coupled` (issue 12, study 3): what the accuracy of the coupled fluid–
//! membrane problems costs, in three parts.
//!
//! - **Capsule in shear** (`paper/capsule-shear`): the steady Taylor deformation D at Ca = 0.1
//!   against the capsule radius a in lattice units (the box, Re and Ca fixed in units of a, so
//!   only the resolution changes), the immersed-boundary kernel and `lb_every`. Each member is
//!   [`studies::capsule_shear_member`], run to its own steady criterion, in this process.
//!   D's reference is Richardson's extrapolation over the trilinear radius ladder (h = 1/a,
//!   ratio √2), so every member's error is |D − D*| / D*.
//! - **Stokes drag** (`coupling/stokes-drag`): the drag of a capsule pulled through a periodic
//!   box (L = 8a) over 6πηaU·K(φ) (Hasimoto), against kernel and radius; each member is
//!   [`studies::drag_run`]. The exact ratio is 1; its error is the kernel's widening of the
//!   sphere the fluid sees, ≈ δ/a, so first order in h = 1/a.
//! - **Red cell in the opening** (`paper/rbc-opening`, the default scene): one
//!   [`crate::sweep::run`] over dt = tau/`lb_every` (every member a child process of this
//!   binary), observing the times at which each cell's centroid reaches the opening's entry
//!   (x = 30 µm) and exit (x = 40 µm) and its length along the channel when the centroid is at
//!   the middle (x = 35 µm), with the series observables `cross:` and `at:`
//!   ([`crate::sweep::observe`]). The transit time is exit − entry.
//!
//! What is not run (larger radii, the red cell's finer lattice) is predicted with
//! [`crate::predict::predict`] on the built member (a probe of a fraction of a second) times
//! the steps it would take, and the section says so. The knob that buys the most accuracy per
//! second is found by [`gains`] from the measured rows: from the cheapest member, each knob's
//! one-step change is scored by the decades of error it removes per decade of seconds it adds.

use super::Section;
use crate::build::LoadOptions;
use crate::plot::{self, Curve, Figure};
use crate::run_error::RunError;
use crate::studies::{self, DragCase, ShearSetup};
use crate::sweep::{self, estimate};
use oif_integrators::coupling::kernels::KernelChoice;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The study's name.
pub const NAME: &str = "accuracy/coupled";

/// The capillary number of the capsule part (the built-in `paper/capsule-shear`'s).
pub const CAPSULE_CA: f64 = 0.1;
/// The capsule radii run with the trilinear kernel: 4, 4√2, 8 (ratio √2).
pub const CAPSULE_RADII: [f64; 3] = [4.0, 4.0 * std::f64::consts::SQRT_2, 8.0];
/// The capsule radii only predicted: 8√2 and 16 (the issue's 4…16).
pub const CAPSULE_PREDICTED: [f64; 2] = [8.0 * std::f64::consts::SQRT_2, 16.0];
/// The drag radii (ratio 1.5), L = 8a.
pub const DRAG_RADII: [f64; 3] = [2.0, 3.0, 4.5];
/// The drag radius only predicted.
pub const DRAG_PREDICTED: f64 = 6.75;
/// The red cell's time steps (µs; tau = 0.2, so `lb_every` 1, 2, 4).
pub const RBC_DT: [f64; 3] = [0.2, 0.1, 0.05];
/// The red cell's run (µs): the centroid leaves the opening at ≈ 1600 µs; beyond ≈ 1800 µs,
/// as the cell's rear leaves the slot, its mesh degenerates (min Q_T ≈ 0.02, the run checks'
/// bound) at every dt tried.
pub const RBC_TIME: f64 = 1700.0;
/// The opening's entry, middle and exit along x (µm).
pub const RBC_ENTRY: f64 = 30.0;
/// The opening's middle.
pub const RBC_MIDDLE: f64 = 35.0;
/// The opening's exit.
pub const RBC_EXIT: f64 = 40.0;

pub use super::SAME_COST;

/// One measured member of a part: its knobs, the observable, what it cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// (knob, value) in the part's knob order.
    pub knobs: Vec<(String, String)>,
    /// The observable.
    pub value: f64,
    /// Wall seconds of the member.
    pub seconds: f64,
    /// |value − reference| / |reference| (NaN until [`set_errors`]).
    pub rel_error: f64,
}

impl Point {
    fn new(knobs: &[(&str, String)], value: f64, seconds: f64) -> Self {
        Self {
            knobs: knobs
                .iter()
                .map(|(k, v)| ((*k).to_owned(), v.clone()))
                .collect(),
            value,
            seconds,
            rel_error: f64::NAN,
        }
    }

    /// The value of knob `k`.
    pub fn knob(&self, k: &str) -> Option<&str> {
        self.knobs
            .iter()
            .find(|(n, _)| n == k)
            .map(|(_, v)| v.as_str())
    }

    /// `a=4, kernel=trilinear`.
    pub fn label(&self) -> String {
        self.knobs
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Sets every point's relative error against `reference`.
pub fn set_errors(points: &mut [Point], reference: f64) {
    for p in points {
        p.rel_error = (p.value - reference).abs() / reference.abs();
    }
}

/// The levels (h, value) along `knob` of the points whose other knobs are those of `like`;
/// `spacing` turns the knob's value into h.
pub fn levels(
    points: &[Point],
    knob: &str,
    like: &Point,
    spacing: fn(f64) -> f64,
) -> Vec<(f64, f64)> {
    points
        .iter()
        .filter(|p| {
            p.knobs
                .iter()
                .all(|(k, v)| k == knob || like.knob(k) == Some(v.as_str()))
        })
        .filter_map(|p| {
            let x: f64 = p.knob(knob)?.parse().ok()?;
            Some((spacing(x), p.value))
        })
        .collect()
}

/// What changing one knob from the base member bought.
#[derive(Debug, Clone, PartialEq)]
pub struct Gain {
    /// The knob.
    pub knob: String,
    /// Its value at the base and at the changed member.
    pub from: String,
    /// The changed value.
    pub to: String,
    /// Relative error at the base over that of the changed member (> 1: more accurate).
    pub error_ratio: f64,
    /// Seconds of the changed member over the base's.
    pub cost_ratio: f64,
    /// log₁₀(error ratio) / log₁₀(cost ratio): decades of error removed per decade of seconds
    /// added; +∞ when the change is more accurate and not dearer (at most [`SAME_COST`] times
    /// the seconds), −∞ when it is less accurate and not dearer.
    pub per_decade: f64,
}

/// The one-knob changes from `points[base]` (the members that differ from it in exactly one
/// knob), best first: the knob that buys the most accuracy per second leads.
pub fn gains(points: &[Point], base: usize) -> Vec<Gain> {
    let b = &points[base];
    let mut out: Vec<Gain> = points
        .iter()
        .enumerate()
        .filter(|&(i, p)| {
            i != base
                && p.knobs.len() == b.knobs.len()
                && p.knobs.iter().zip(&b.knobs).filter(|(x, y)| x != y).count() == 1
        })
        .filter(|(_, p)| p.rel_error.is_finite() && b.rel_error.is_finite())
        .map(|(_, p)| {
            let (k, (_, from)) = p
                .knobs
                .iter()
                .zip(&b.knobs)
                .find(|(x, y)| x != y)
                .map(|(x, y)| (x.0.clone(), y.clone()))
                .unwrap_or_default();
            let error_ratio = b.rel_error / p.rel_error;
            let cost_ratio = p.seconds / b.seconds;
            let per_decade = if cost_ratio <= SAME_COST {
                if error_ratio > 1.0 {
                    f64::INFINITY
                } else {
                    f64::NEG_INFINITY
                }
            } else {
                error_ratio.log10() / cost_ratio.log10()
            };
            let to = p.knob(&k).unwrap_or_default().to_owned();
            Gain {
                knob: k,
                from,
                to,
                error_ratio,
                cost_ratio,
                per_decade,
            }
        })
        .collect();
    out.sort_by(|x, y| {
        y.per_decade
            .total_cmp(&x.per_decade)
            .then(y.error_ratio.total_cmp(&x.error_ratio))
    });
    out
}

/// The study's error when a member gave no usable result.
pub fn member_failed(part: &str, member: &str, why: &str) -> RunError {
    let hint = match part {
        "capsule in shear" => {
            "`oif study paper/capsule-shear` runs the same member family alone".to_owned()
        }
        "Stokes drag" => {
            "`oif study coupling/stokes-drag` runs the same member family alone".to_owned()
        }
        _ => "the member's folder holds its summary.json, series.csv and stderr.txt; `oif run \
              paper/rbc-opening --set dt=…` reproduces it"
            .to_owned(),
    };
    RunError::Study {
        study: NAME.into(),
        message: format!("{part}, member {member}: {why}; hint: {hint}"),
    }
}

/// Runs one in-process member and times it; its failure is [`member_failed`].
pub fn timed<T>(
    part: &str,
    member: &str,
    f: impl FnOnce() -> Result<T, RunError>,
) -> Result<(T, f64), RunError> {
    eprintln!("{NAME}: {part}: {member}");
    let t0 = Instant::now();
    let v = f().map_err(|e| member_failed(part, member, &e.to_string()))?;
    Ok((v, t0.elapsed().as_secs_f64()))
}

/// Every row of a sweep must have ended as its stop rule says and have every observable:
/// else [`member_failed`] with the row's folder, status and diagnosis.
pub fn check_rows(part: &str, s: &sweep::Sweep) -> Result<(), RunError> {
    for r in &s.rows {
        let member = format!("{} ({})", r.dir, sweep::describe(&s.knobs, &r.choice));
        if !sweep::usable(r) {
            let why = if r.diagnosis.is_empty() {
                format!("ended `{}`", r.status)
            } else {
                format!("ended `{}`: {}", r.status, r.diagnosis)
            };
            return Err(member_failed(part, &member, &why));
        }
        if let Some((o, _)) = s
            .observables
            .iter()
            .zip(&r.values)
            .find(|(_, v)| !v.is_finite())
        {
            return Err(member_failed(
                part,
                &member,
                &format!("`{o}` has no value (the cell never got there: a longer `stop`?)"),
            ));
        }
    }
    Ok(())
}

/// The smallest icosphere level ≥ `min` whose mean edge stays within one lattice unit at
/// radius `a`: `edge` is the mean edge at level `min` and unit radius, halved per level.
fn level_for(a: f64, min: u32, edge: f64) -> u32 {
    let mut l = min;
    while edge * a / f64::from(1u32 << (l - min)) > 1.0 {
        l += 1;
    }
    l
}

/// The capsule setup at radius `a`: the coarse study's box and flow in units of a
/// (L = 16a/3, H = 8a, Re = 0.1), a level-3 icosphere while its mean edge (0.15 a) is within
/// one lattice unit, finer above.
pub fn shear_setup(a: f64, kernel: KernelChoice, lb_every: u32) -> ShearSetup {
    ShearSetup {
        radius: a,
        level: level_for(a, 3, 0.15),
        length: (16.0 * a / 3.0).round() as usize,
        gap: (8.0 * a).round() as usize,
        kernel: kernel.name(),
        lb_every,
        ..ShearSetup::COARSE
    }
}

/// The drag case at radius `a`: L = 8a, a level-2 icosphere while its mean edge (0.263 a) is
/// within one lattice unit, finer above.
pub fn drag_case(a: f64, kernel: KernelChoice) -> DragCase {
    DragCase {
        kernel,
        radius: a,
        box_nodes: (8.0 * a).round() as usize,
        level: level_for(a, 2, 0.263),
    }
}

/// A log–log figure of relative error against seconds: one marker curve per group, and the
/// Pareto front of all points.
fn error_figure(
    stem: &Path,
    title: &str,
    y: &str,
    groups: &[(String, Vec<(f64, f64)>)],
) -> Result<(), RunError> {
    let all: Vec<(f64, f64)> = groups
        .iter()
        .flat_map(|(_, p)| p.iter().copied())
        .filter(|&(s, e)| s > 0.0 && e > 0.0 && e.is_finite())
        .collect();
    let log = |p: &[(f64, f64)]| -> Vec<(f64, f64)> {
        p.iter()
            .filter(|&&(s, e)| s > 0.0 && e > 0.0 && e.is_finite())
            .map(|&(s, e)| (s.log10(), e.log10()))
            .collect()
    };
    let front: Vec<(f64, f64)> = estimate::pareto(&all).into_iter().map(|i| all[i]).collect();
    let mut curves: Vec<Curve> = groups
        .iter()
        .map(|(label, p)| Curve {
            label: label.clone(),
            points: log(p),
            markers: true,
        })
        .collect();
    curves.push(Curve {
        label: "Pareto front".into(),
        points: log(&front),
        markers: false,
    });
    plot::write(
        stem,
        &Figure {
            title,
            x_label: "log10 wall seconds per member",
            y_label: y,
            curves,
        },
    )
}

/// A relative error for a table; the reference member has none.
fn fmt_error(e: f64) -> String {
    if e.is_finite() {
        format!("{e:.2e}")
    } else {
        "(reference)".into()
    }
}

fn fmt_orders(x: &[f64]) -> String {
    x.iter()
        .map(|p| {
            if p.is_finite() {
                format!("{p:.2}")
            } else {
                "–".into()
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn fmt_gain(g: &Gain) -> String {
    let per = if g.per_decade == f64::INFINITY {
        format!("more accurate, not dearer (≤ {SAME_COST}×)")
    } else if g.per_decade == f64::NEG_INFINITY {
        format!("less accurate, not dearer (≤ {SAME_COST}×)")
    } else {
        format!("{:.2}", g.per_decade)
    };
    format!(
        "| {} | {} → {} | {:.3} | {:.2} | {per} |",
        g.knob,
        short(&g.from),
        short(&g.to),
        g.error_ratio,
        g.cost_ratio
    )
}

/// A knob value for a table: a long number to 3 decimals.
fn short(v: &str) -> String {
    match v.parse::<f64>() {
        Ok(x) if v.len() > 6 => format!("{x:.3}"),
        _ => v.to_owned(),
    }
}

fn gains_table(points: &[Point], base: usize, md: &mut String) -> Option<Gain> {
    let g = gains(points, base);
    writeln!(
        md,
        "From the cheapest member ({}, {:.1} s, relative error {:.2e}), each knob changed alone:\n\n\
         | knob | change | error ratio (base / changed) | cost ratio | decades of error per decade of seconds |\n\
         |---|---|---|---|---|",
        points[base].label(),
        points[base].seconds,
        points[base].rel_error
    )
    .ok();
    for x in &g {
        writeln!(md, "{}", fmt_gain(x)).ok();
    }
    md.push('\n');
    g.into_iter().next()
}

fn describe_best(part: &str, g: Option<&Gain>) -> String {
    match g {
        Some(g) if g.error_ratio > 1.0 => format!(
            "{part}: `{}` {} → {} (error ÷{:.2} for ×{:.2} seconds)",
            g.knob,
            short(&g.from),
            short(&g.to),
            g.error_ratio,
            g.cost_ratio
        ),
        Some(g) => format!(
            "{part}: no knob measured here lowers the error; the least bad is `{}` {} → {}",
            g.knob,
            short(&g.from),
            short(&g.to)
        ),
        None => format!("{part}: no one-knob change was measured"),
    }
}

/// Seconds the member would take for `steps` steps, by [`crate::predict::predict`] on the
/// built scene (None when it does not build or its probe is unstable).
fn predicted(scene: &str, text: String, steps: u64, opts: &LoadOptions) -> Option<f64> {
    let mut s = crate::load(&crate::SceneSource::from_text(scene, text), opts).ok()?;
    crate::predict::predict(&mut s.sim, steps)
        .ok()
        .map(|p| p.seconds)
}

/// The capsule part: the rows, its markdown, the best knob.
fn capsule(out: &Path, opts: &LoadOptions) -> Result<(String, Option<Gain>), RunError> {
    const PART: &str = "capsule in shear";
    let mut members: Vec<(f64, KernelChoice, u32)> = CAPSULE_RADII
        .iter()
        .map(|&a| (a, KernelChoice::Trilinear, 1))
        .collect();
    for k in [KernelChoice::Roma3, KernelChoice::Peskin4] {
        for &a in &CAPSULE_RADII[..2] {
            members.push((a, k, 1));
        }
    }
    members.push((CAPSULE_RADII[0], KernelChoice::Trilinear, 2));
    let mut points = Vec::new();
    let mut rows = Vec::new();
    for &(a, k, lb) in &members {
        let setup = shear_setup(a, k, lb);
        let label = format!("a = {a:.3}, {k}, lb_every {lb}");
        let (row, secs) = timed(PART, &label, || {
            studies::capsule_shear_member(&setup, CAPSULE_CA, opts)
        })?;
        points.push(Point::new(
            &[
                // NOTE: full precision: the ladder's ratio is checked to 10⁻⁶ from this text.
                ("a", format!("{a}")),
                ("kernel", k.name().to_owned()),
                ("lb_every", lb.to_string()),
            ],
            row.deformation,
            secs,
        ));
        rows.push((setup, row));
    }
    // D* from the trilinear ladder, else the finest run.
    let ladder = levels(&points, "a", &points[0], |a| 1.0 / a);
    let rich = estimate::richardson(&ladder);
    let (reference, basis) = match &rich {
        Ok(r) => (
            r.extrapolated,
            format!(
                "Richardson's extrapolation over the trilinear radius ladder (h = 1/a, ratio {:.3}): \
                 observed order p = {:.2}, D* = {:.5}",
                r.ratio, r.order, r.extrapolated
            ),
        ),
        Err(why) => {
            let finest = points[CAPSULE_RADII.len() - 1].value;
            (
                finest,
                format!(
                    "the finest trilinear run (a = {:.3}), D = {finest:.5}: Richardson gave no \
                     estimate ({why})",
                    CAPSULE_RADII[CAPSULE_RADII.len() - 1]
                ),
            )
        }
    };
    set_errors(&mut points, reference);
    if rich.is_err() {
        // The reference itself has no error to compare.
        points[CAPSULE_RADII.len() - 1].rel_error = f64::NAN;
    }
    let mut md = format!(
        "### Capsule in shear: D against radius, kernel and `lb_every`\n\n\
         The capsule of `paper/capsule-shear` (K_A = 3 G_s, Ca = {CAPSULE_CA}, Re = γ̇a²/ν = 0.1, \
         box 16a/3 × 8a × 16a/3 rounded to whole nodes, kb = 0.005 G_s a²) at radius a lattice \
         units, run to the study's steady criterion (mean D over the last 3 strain units within \
         1 % of the 3 before, at most γ̇t = 12). Reference: {basis}. Errors are |D − D*|/D*.\n\n\
         | a | level | box (x × y × z) | kernel | lb_every | steady | γ̇t | steps | wall s | D | ± | rel. error |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for ((setup, row), p) in rows.iter().zip(&points) {
        writeln!(
            md,
            "| {:.3} | {} | {} × {} × {} | {} | {} | {} | {:.2} | {} | {:.1} | {:.5} | {:.1e} | {} |",
            setup.radius,
            setup.level,
            setup.length,
            setup.gap + 2,
            setup.length,
            setup.kernel,
            setup.lb_every,
            if row.steady { "yes" } else { "no" },
            row.strain,
            row.steps,
            p.seconds,
            row.deformation,
            row.oscillation,
            fmt_error(p.rel_error)
        )
        .ok();
    }
    md.push('\n');
    if let Ok(r) = &rich {
        writeln!(
            md,
            "Richardson over a (trilinear): order {:.2} from the three radii.",
            r.order
        )
        .ok();
    } else {
        // How the ladder's spread compares with the noise of a steady D.
        let tri = &rows[..CAPSULE_RADII.len()];
        let (lo, hi) = tri
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), (_, r)| {
                (l.min(r.deformation), h.max(r.deformation))
            });
        let osc = tri.iter().map(|(_, r)| r.oscillation).fold(0.0, f64::max);
        writeln!(
            md,
            "Across the trilinear radii D spans {:.5} ({:.1} % of the finest), against a \
             tank-treading oscillation of up to ±{osc:.4} (half the spread of D over each run's \
             last window, {:.1} %) and the steady criterion's 1 %: at this Ca the ladder does not \
             resolve D's convergence, and the errors below are differences from the finest run.",
            hi - lo,
            100.0 * (hi - lo) / reference,
            100.0 * osc / reference
        )
        .ok();
    }
    for k in KernelChoice::ALL {
        let like = points.iter().find(|p| p.knob("kernel") == Some(k.name()));
        if let Some(like) = like {
            let e: Vec<(f64, f64)> = levels(&points, "a", like, |a| 1.0 / a)
                .into_iter()
                .map(|(h, d)| (h, (d - reference).abs()))
                .filter(|&(_, e)| e > 0.0)
                .collect();
            if e.len() >= 2 {
                writeln!(
                    md,
                    "- {k}: order of |D − D*| between successive radii, finest first: {}",
                    fmt_orders(&estimate::pair_orders(&e))
                )
                .ok();
            }
        }
    }
    // What the finest run's strain would cost at the larger radii.
    let (fs, fr) = &rows[CAPSULE_RADII.len() - 1];
    md.push_str("\nNot run (the budget of this study is about 15 minutes):\n\n");
    for &a in &CAPSULE_PREDICTED {
        let setup = shear_setup(a, KernelChoice::Trilinear, 1);
        let steps = (fr.strain / setup.shear_rate()).ceil() as u64;
        let p = predicted(
            "paper/capsule-shear",
            studies::capsule_shear_scene(&setup, CAPSULE_CA),
            steps,
            opts,
        );
        writeln!(
            md,
            "- a = {a:.2} (level {}, {} × {} × {} nodes), trilinear: {steps} steps to γ̇t = {:.2} \
             (the strain the a = {:.2} run needed), predicted {}.",
            setup.level,
            setup.length,
            setup.gap + 2,
            setup.length,
            fr.strain,
            fs.radius,
            p.map_or("— (the probe failed)".into(), crate::predict::human_seconds)
        )
        .ok();
    }
    md.push_str(
        "- roma3 and peskin4 at a = 8, and `lb_every` 2 beyond a = 4: cost like their trilinear, \
         `lb_every` 1 neighbours in the table (plus their share of the coupling).\n\n",
    );
    let mut groups: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for p in &points {
        let g = format!(
            "{}, lb_every {}",
            p.knob("kernel").unwrap_or(""),
            p.knob("lb_every").unwrap_or("")
        );
        match groups.iter_mut().find(|(l, _)| *l == g) {
            Some((_, v)) => v.push((p.seconds, p.rel_error)),
            None => groups.push((g, vec![(p.seconds, p.rel_error)])),
        }
    }
    error_figure(
        &out.join("figures").join("accuracy-coupled-capsule"),
        "Capsule in shear: relative error of D against cost",
        "log10 |D − D*| / D*",
        &groups,
    )?;
    md.push_str("![capsule](figures/accuracy-coupled-capsule.svg)\n\n");
    let best = gains_table(&points, 0, &mut md);
    Ok((md, best))
}

/// The drag part.
fn drag(out: &Path, opts: &LoadOptions) -> Result<(String, Option<Gain>), RunError> {
    const PART: &str = "Stokes drag";
    let mut points = Vec::new();
    let mut md = String::from(
        "### Stokes drag: error against kernel and radius\n\n\
         The capsule of `coupling/stokes-drag` (stiff, pulled along x, the opposite force on the \
         fluid) in a periodic box of L = 8a (φ = 0.0082), 8 decay times L²/(4π²ν) to its terminal \
         speed and 8 more to measure it. The ratio is the drag over 6πηaU·K(φ) (Hasimoto's array \
         factor), exact value 1; its error |ratio − 1| is the kernel's widening of the sphere the \
         fluid sees.\n\n\
         | kernel | a | L | level | wall s | U | U halves (rel. diff.) | drag / 6πηaUK | rel. error |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    let mut results = Vec::new();
    for k in KernelChoice::ALL {
        for &a in &DRAG_RADII {
            let case = drag_case(a, k);
            let label = format!("{k}, a = {a}");
            let (r, secs) = timed(PART, &label, || studies::drag_run(&case, opts))?;
            let ratio = r.radius_nominal_k / a;
            let mut p = Point::new(
                &[("a", format!("{a}")), ("kernel", k.name().to_owned())],
                ratio,
                secs,
            );
            p.rel_error = (ratio - 1.0).abs();
            points.push(p);
            results.push((case, r));
        }
    }
    for ((case, r), p) in results.iter().zip(&points) {
        writeln!(
            md,
            "| {} | {} | {} | {} | {:.1} | {:.4e} | {:.1e} | {:.4} | {:.2e} |",
            case.kernel,
            case.radius,
            case.box_nodes,
            case.level,
            p.seconds,
            r.velocity,
            (r.velocity_halves[1] - r.velocity_halves[0]) / r.velocity,
            p.value,
            p.rel_error
        )
        .ok();
    }
    md.push('\n');
    for k in KernelChoice::ALL {
        let Some(like) = points.iter().find(|p| p.knob("kernel") == Some(k.name())) else {
            continue;
        };
        let lv = levels(&points, "a", like, |a| 1.0 / a);
        let e: Vec<(f64, f64)> = lv.iter().map(|&(h, v)| (h, (v - 1.0).abs())).collect();
        let rich = match estimate::richardson(&lv) {
            Ok(r) => format!(
                "Richardson's order {:.2}, extrapolated ratio {:.4}{}",
                r.order,
                r.extrapolated,
                if estimate::credible(r.order) {
                    ""
                } else {
                    " (an order outside 0.5–4: the radii are not in the asymptotic range, and \
                     this limit is rough)"
                }
            ),
            Err(why) => format!("no Richardson estimate ({why})"),
        };
        writeln!(
            md,
            "- {k}: order of the error between successive radii, finest first: {}; {rich}.",
            fmt_orders(&estimate::pair_orders(&e))
        )
        .ok();
    }
    let steps_of = |c: &DragCase| (16.0 * c.decay_steps()).ceil() as u64 + 2;
    md.push_str("\nNot run:\n\n");
    for k in KernelChoice::ALL {
        let c = drag_case(DRAG_PREDICTED, k);
        let n = steps_of(&c);
        let p = predicted("coupling/stokes-drag", c.scene(), n, opts);
        writeln!(
            md,
            "- {k}, a = {DRAG_PREDICTED} (L = {}, level {}): {n} steps, predicted {}.",
            c.box_nodes,
            c.level,
            p.map_or("— (the probe failed)".into(), crate::predict::human_seconds)
        )
        .ok();
    }
    md.push('\n');
    let groups: Vec<(String, Vec<(f64, f64)>)> = KernelChoice::ALL
        .iter()
        .map(|k| {
            (
                k.name().to_owned(),
                points
                    .iter()
                    .filter(|p| p.knob("kernel") == Some(k.name()))
                    .map(|p| (p.seconds, p.rel_error))
                    .collect(),
            )
        })
        .collect();
    error_figure(
        &out.join("figures").join("accuracy-coupled-drag"),
        "Stokes drag: relative error against cost",
        "log10 |drag / 6πηaUK − 1|",
        &groups,
    )?;
    md.push_str("![drag](figures/accuracy-coupled-drag.svg)\n\n");
    let best = gains_table(&points, 0, &mut md);
    Ok((md, best))
}

/// The observables of the red-cell sweep, per cell: entry, exit, length in the middle.
fn rbc_observables(cell: &str) -> [String; 3] {
    [
        format!("cross:{cell}.centroid_x={RBC_ENTRY}"),
        format!("cross:{cell}.centroid_x={RBC_EXIT}"),
        format!("at:{cell}.extent_x@{cell}.centroid_x={RBC_MIDDLE}"),
    ]
}

/// The red-cell part.
fn rbc(out: &Path, opts: &LoadOptions) -> Result<(String, Option<Gain>), RunError> {
    const PART: &str = "red cell in the opening";
    const CELLS: [&str; 2] = ["uniform", "proportional"];
    let dts = RBC_DT.map(|d| format!("{d}")).join(",");
    let options = sweep::Options {
        scene: "paper/rbc-opening".into(),
        set: Vec::new(),
        vary: vec![
            format!("dt={dts}"),
            format!("stop=time({RBC_TIME:?})"),
            "record.vtk=false".into(),
        ],
        observe: CELLS.iter().flat_map(|c| rbc_observables(c)).collect(),
        exact: vec![],
        out: out.join("rbc-sweep"),
        target_error: None,
        jobs: 1,
        steps: None,
        launcher: sweep::member::Launcher::this_binary(opts)?,
    };
    eprintln!(
        "{NAME}: {PART}: sweep over dt into {}",
        options.out.display()
    );
    let s = sweep::run(&options)?;
    check_rows(PART, &s)?;
    // Per cell: transit = exit − entry and the length, as points over dt.
    let mut transit: Vec<Vec<Point>> = Vec::new();
    let mut length: Vec<Vec<Point>> = Vec::new();
    for c in 0..CELLS.len() {
        let mut t = Vec::new();
        let mut l = Vec::new();
        for r in &s.rows {
            let dt = s.knobs[0].values[r.choice[0]].clone();
            let v = &r.values[3 * c..3 * c + 3];
            t.push(Point::new(
                &[("dt", dt.clone())],
                v[1] - v[0],
                r.wall_seconds,
            ));
            l.push(Point::new(&[("dt", dt)], v[2], r.wall_seconds));
        }
        transit.push(t);
        length.push(l);
    }
    let mut md = format!(
        "### Red cell in the opening: transit time and length against dt\n\n\
         `paper/rbc-opening` (the default scene's physics: two rbc670 cells, uniform and \
         proportional local area law, in body-force driven plasma towards a 7 µm slot between \
         x = {RBC_ENTRY} and {RBC_EXIT} µm), run to {RBC_TIME} µs by one `oif sweep` over dt = \
         tau/`lb_every` (tau = 0.2 µs), one member at a time. Transit: the time from the centroid \
         at x = {RBC_ENTRY} (`cross:CELL.centroid_x={RBC_ENTRY}`) to x = {RBC_EXIT}; length: the \
         cell's extent along x when its centroid is at x = {RBC_MIDDLE} \
         (`at:CELL.extent_x@CELL.centroid_x={RBC_MIDDLE}`), both linearly interpolated between \
         `series.csv` rows (every 50 steps). Errors are against Richardson's extrapolation over dt \
         (ratio 2) where the three runs converge monotonically. The runs stop at {RBC_TIME} µs, after the centroid has \
         left the slot: further on, as the cells' rear leaves it, their meshes degenerate to the \
         run checks' bound (min Q_T 0.02; `RBC_TIME` in `scenarios/src/study/accuracy/coupled.rs`).\n\n"
    );
    let mut refs = Vec::new();
    for (name, family) in [("transit", &mut transit), ("length", &mut length)] {
        for (c, pts) in family.iter_mut().enumerate() {
            let lv = levels(pts, "dt", &pts[0].clone(), |d| d);
            match estimate::richardson(&lv) {
                Ok(r) => {
                    set_errors(pts, r.extrapolated);
                    refs.push(format!(
                        "- {} {name}: Richardson's order {:.2}, extrapolated {:.4}",
                        CELLS[c], r.order, r.extrapolated
                    ));
                }
                Err(why) => {
                    let finest = pts[pts.len() - 1].value;
                    set_errors(pts, finest);
                    refs.push(format!(
                        "- {} {name}: no Richardson estimate ({why}); errors against the finest dt, {finest:.4}",
                        CELLS[c]
                    ));
                }
            }
        }
    }
    md.push_str(
        "| dt (µs) | lb_every | wall s | predicted s | peak MiB | uniform transit (µs) | rel. error | uniform length (µm) | rel. error | proportional transit (µs) | rel. error | proportional length (µm) | rel. error |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (i, r) in s.rows.iter().enumerate() {
        let dt: f64 = s.knobs[0].values[r.choice[0]].parse().unwrap_or(f64::NAN);
        write!(
            md,
            "| {dt} | {} | {:.1} | {} | {} |",
            (0.2 / dt).round(),
            r.wall_seconds,
            r.predicted_seconds
                .map_or("–".into(), |p| format!("{p:.1}")),
            r.peak_rss_bytes
                .map_or("–".into(), |b| format!("{:.0}", b as f64 / 1048576.0)),
        )
        .ok();
        for c in 0..CELLS.len() {
            for fam in [&transit, &length] {
                let p = &fam[c][i];
                write!(md, " {:.2} | {:.2e} |", p.value, p.rel_error).ok();
            }
        }
        md.push('\n');
    }
    md.push('\n');
    md.push_str(&refs.join("\n"));
    md.push_str("\n\n");
    // The finer lattice: fluid.resolution = 2 at the scene's dt (which it scales by 1/4).
    let src = crate::SceneSource::find("paper/rbc-opening")?;
    let knob = sweep::knobs::Knob::parse("fluid.resolution=2").map_err(|e| RunError::Usage(e.0))?;
    let mut ov = knob.overrides(&src, 0).map_err(|e| RunError::Usage(e.0))?;
    ov.push(
        crate::overrides::Override::parse("record.vtk=false")
            .map_err(crate::error::SceneError::from)?,
    );
    let steps = (RBC_TIME / 0.05).round() as u64;
    let fine = src
        .with_overrides(&ov)
        .ok()
        .and_then(|t| predicted("paper/rbc-opening", t.text, steps, opts));
    writeln!(
        md,
        "Not run: the lattice refined by 2 (`--vary fluid.resolution=2`: agrid 0.5 µm, 140 × 36 × \
         70 nodes, tau and dt 0.05 µs, {steps} steps to {RBC_TIME} µs), predicted {} for one \
         member, about 32× the dt = 0.2 run; a resolution ladder of three (1, 2, 4) would need \
         ≈ 1000× more again for its finest member. The cell's mesh (rbc670) is fixed.\n",
        fine.map_or("— (the probe failed)".into(), crate::predict::human_seconds)
    )
    .ok();
    let groups: Vec<(String, Vec<(f64, f64)>)> = CELLS
        .iter()
        .enumerate()
        .flat_map(|(c, cell)| {
            [
                (
                    format!("{cell}: transit"),
                    transit[c]
                        .iter()
                        .map(|p| (p.seconds, p.rel_error))
                        .collect(),
                ),
                (
                    format!("{cell}: length"),
                    length[c].iter().map(|p| (p.seconds, p.rel_error)).collect(),
                ),
            ]
        })
        .collect();
    error_figure(
        &out.join("figures").join("accuracy-coupled-rbc"),
        "Red cell in the opening: relative error against cost",
        "log10 relative error",
        &groups,
    )?;
    md.push_str("![rbc](figures/accuracy-coupled-rbc.svg)\n\n");
    md.push_str("For the uniform cell's transit time:\n\n");
    let best = gains_table(&transit[0], 0, &mut md);
    Ok((md, best))
}

/// Runs the study into `out` (module docs).
pub fn run(out: &Path, opts: &LoadOptions) -> Result<Section, RunError> {
    let figures = out.join("figures");
    std::fs::create_dir_all(&figures).map_err(|source| RunError::Write {
        path: figures.clone(),
        source,
    })?;
    let t0 = Instant::now();
    let host = super::Host::now();
    // The cheap parts first, so that a failure shows early.
    let (dr, dr_best) = drag(out, opts)?;
    let (rb, rb_best) = rbc(out, opts)?;
    let (cap, cap_best) = capsule(out, opts)?;
    let total = t0.elapsed().as_secs_f64();
    let best = [
        describe_best("capsule in shear (D)", cap_best.as_ref()),
        describe_best("Stokes drag", dr_best.as_ref()),
        describe_best("red cell (uniform cell's transit time)", rb_best.as_ref()),
    ];
    let mut md = format!(
        "## Coupled: capsule in shear, Stokes drag, red cell in the opening\n\n\
         ```sh\noif study {NAME} --out out/accuracy-coupled --docs docs/ACCURACY.md\n```\n\n\
         This section was {} (the members run one at a time). Wall seconds of the capsule and drag members are taken \
         in this process around each member (building the scene included); the red cell's are \
         the sweep's, spawn to exit of each member.\n\n\
         **Which knob buys the most accuracy per second** (from each part's cheapest member, \
         one knob changed, scored by the decades of error removed per decade of seconds \
         added; tables below):\n\n- {}\n- {}\n- {}\n\n",
        host.sentence(total),
        best[0],
        best[1],
        best[2],
    );
    md.push_str(&cap);
    md.push_str(&dr);
    md.push_str(&rb);
    let report = format!(
        "study {NAME}: {total:.0} s; best knobs:\n  {}\n  {}\n  {}",
        best[0], best[1], best[2]
    );
    Ok(Section {
        markdown: md,
        figures: ["capsule", "drag", "rbc"]
            .iter()
            .flat_map(|p| {
                ["svg", "png"].map(|e| PathBuf::from(format!("accuracy-coupled-{p}.{e}")))
            })
            .collect(),
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(knobs: &[(&str, &str)], value: f64, seconds: f64) -> Point {
        let k: Vec<(&str, String)> = knobs.iter().map(|(a, b)| (*a, (*b).to_owned())).collect();
        Point::new(&k, value, seconds)
    }

    /// A first-order observable D(a) = 0.2 (1 + 0.5/a) over a √2 ladder, two kernels and two
    /// `lb_every`: the ladder's Richardson recovers order 1 and the limit, and the gains rank
    /// the knobs by error removed per cost.
    #[test]
    fn the_analysis_finds_the_order_the_limit_and_the_best_knob() {
        let d = |a: f64, widen: f64| 0.2 * (1.0 + widen / a);
        let mut pts = Vec::new();
        for (i, &a) in CAPSULE_RADII.iter().enumerate() {
            let s = format!("{a}");
            // The cost grows as a⁵ (a³ nodes, a² steps).
            pts.push(pt(
                &[("a", &s), ("kernel", "trilinear"), ("lb_every", "1")],
                d(a, 0.5),
                a.powi(5) / 1000.0,
            ));
            if i < 2 {
                // A wider kernel: more error, a little dearer.
                pts.push(pt(
                    &[("a", &s), ("kernel", "peskin4"), ("lb_every", "1")],
                    d(a, 1.5),
                    1.3 * a.powi(5) / 1000.0,
                ));
            }
        }
        // lb_every 2: the same D (the time step does not matter here) at twice the cost.
        pts.push(pt(
            &[("a", "4"), ("kernel", "trilinear"), ("lb_every", "2")],
            d(4.0, 0.5) * (1.0 + 1e-6),
            2.0 * 4f64.powi(5) / 1000.0,
        ));
        let lv = levels(&pts, "a", &pts[0], |a| 1.0 / a);
        assert_eq!(lv.len(), 3, "{lv:?}");
        let r = estimate::richardson(&lv).unwrap();
        assert!((r.order - 1.0).abs() < 1e-6, "{r:?}");
        assert!((r.extrapolated - 0.2).abs() < 1e-9, "{r:?}");
        set_errors(&mut pts, r.extrapolated);
        assert!((pts[0].rel_error - 0.125).abs() < 1e-9);
        let g = gains(&pts, 0);
        assert_eq!(g.len(), 4, "{g:?}");
        // Refining a (by √2 or by 2) removes one decade of error per five decades of seconds.
        for x in &g[..2] {
            assert_eq!((x.knob.as_str(), x.from.as_str()), ("a", "4"), "{g:?}");
            assert!((x.per_decade - 0.2).abs() < 1e-6, "{g:?}");
        }
        // lb_every buys nothing (error ratio ≈ 1), the wide kernel loses accuracy.
        assert!(
            g[2].knob == "lb_every" && g[2].per_decade.abs() < 1e-4,
            "{g:?}"
        );
        assert!(g[3].knob == "kernel" && g[3].per_decade < 0.0, "{g:?}");
        // A change that is cheaper and more accurate ranks first.
        pts.push(pt(
            &[("a", "4"), ("kernel", "roma3"), ("lb_every", "1")],
            d(4.0, 0.1),
            0.5,
        ));
        set_errors(&mut pts, 0.2);
        let g = gains(&pts, 0);
        assert_eq!(
            (g[0].knob.as_str(), g[0].per_decade),
            ("kernel", f64::INFINITY)
        );
        assert!(describe_best("x", g.first()).contains("`kernel` trilinear → roma3"));
        // Within SAME_COST of the base's seconds a change is not dearer: no score from noise.
        let mut two = vec![
            pt(&[("k", "a")], 1.0, 10.0),
            pt(&[("k", "b")], 1.0, 10.0 * 1.05),
        ];
        two[0].rel_error = 0.104;
        two[1].rel_error = 0.1;
        assert_eq!(gains(&two, 0)[0].per_decade, f64::INFINITY);
        assert_eq!(short("5.656854249492381"), "5.657");
        assert_eq!(short("4"), "4");
    }

    #[test]
    fn the_setups_keep_the_box_in_units_of_a_and_the_mesh_edge_within_a_lattice_unit() {
        let s = shear_setup(6.0, KernelChoice::Trilinear, 1);
        assert_eq!(
            (s.length, s.gap, s.level, s.kernel, s.lb_every),
            (32, 48, 3, "trilinear", 1)
        );
        assert_eq!(s, ShearSetup::COARSE);
        assert_eq!(shear_setup(8.0, KernelChoice::Roma3, 2).level, 4);
        assert_eq!(shear_setup(16.0, KernelChoice::Roma3, 2).level, 5);
        let c = drag_case(4.5, KernelChoice::Peskin4);
        assert_eq!((c.box_nodes, c.level), (36, 3));
        assert_eq!(drag_case(3.0, KernelChoice::Peskin4).level, 2);
        // lb_every sets dt = tau / lb_every in the scene (tau = 1), and only then.
        let text = studies::capsule_shear_scene(&shear_setup(4.0, KernelChoice::Trilinear, 2), 0.1);
        assert!(text.contains("dt: 0.5, "), "{text}");
        assert!(!studies::capsule_shear_scene(&ShearSetup::COARSE, 0.1).contains("dt:"));
    }

    #[test]
    fn a_failing_member_is_a_typed_study_error_naming_it() {
        let e = timed(
            "capsule in shear",
            "a = 4, roma3",
            || -> Result<(), RunError> { Err(RunError::Usage("boom".into())) },
        )
        .unwrap_err();
        let RunError::Study { study, message } = &e else {
            panic!("{e:?}")
        };
        assert_eq!(study, NAME);
        assert!(
            message.contains("a = 4, roma3") && message.contains("boom"),
            "{message}"
        );
        assert!(message.contains("hint"), "{message}");
        assert_eq!(e.exit_code(), 1);

        // A sweep member that went unstable, and one whose cell never reached the opening.
        let knobs = vec![sweep::knobs::Knob::parse("dt=0.2,0.1").unwrap()];
        let observables = vec![sweep::observe::Observable::parse("cross:c.centroid_x=30").unwrap()];
        let row = |status: &str, value: f64| sweep::Row {
            choice: vec![1],
            dir: "runs/001".into(),
            status: status.into(),
            diagnosis: if status == "unstable" {
                "non-finite: step 12".into()
            } else {
                String::new()
            },
            exit_code: Some(if status == "unstable" { 3 } else { 0 }),
            wall_seconds: 1.0,
            run_seconds: Some(1.0),
            predicted_seconds: None,
            peak_rss_bytes: None,
            effect_seconds: vec![],
            values: vec![value],
            errors: vec![f64::NAN],
            rel_errors: vec![f64::NAN],
        };
        let mut s = sweep::Sweep {
            scene: "paper/rbc-opening".into(),
            set: Vec::new(),
            knobs,
            observables,
            rows: vec![row("done", 700.0)],
            bases: vec![],
            jobs: 1,
            target: None,
        };
        assert!(check_rows("red cell in the opening", &s).is_ok());
        s.rows.push(row("unstable", f64::NAN));
        let e = check_rows("red cell in the opening", &s).unwrap_err();
        let msg = e.to_string();
        assert!(
            matches!(e, RunError::Study { .. })
                && msg.contains("runs/001 (dt=0.1)")
                && msg.contains("unstable")
                && msg.contains("step 12"),
            "{msg}"
        );
        s.rows[1] = row("done", f64::NAN);
        let msg = check_rows("red cell in the opening", &s)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("`cross:c.centroid_x=30` has no value"),
            "{msg}"
        );
    }
}
