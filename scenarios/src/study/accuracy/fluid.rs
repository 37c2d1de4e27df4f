//! `oif study accuracy/fluid`: the fluid's accuracy against its cost (issue 12, study 1).
//!
//! Two flows with an analytic field ([`crate::analytic`]): the square-duct Poiseuille flow of
//! `lb/poiseuille-duct` (the steady series solution) and the decaying Taylor–Green vortex of
//! `lb/taylor-green` (the analytic decay), each swept ([`crate::sweep::run`], one member at a
//! time) over the resolution in diffusive scaling (`fluid.resolution`), the collision operator
//! (BGK, TRT and MRT, both with Λ = 3/16) and the storage precision (f32, f64). The observable
//! is `summary.json`'s `fluid.analytic.l2_error`, the relative L2 error of the velocity field
//! at the end of the run; the cost is the member's wall seconds and peak resident memory.
//!
//! From the rows the study computes ([`analyse`]): the observed order and the slope of
//! log error against log seconds along the resolution, per (collision, precision); the
//! cheapest run meeting 10 %, 1 % and 0.1 %; what each knob buys at the finest resolution
//! every collision reached, as the factor on the error and on the seconds of one move (the
//! resolution doubled, the worst collision replaced by the best, f64 replaced by f32), and
//! which move buys the most decades of error per decade of seconds ([`Gain`]); and where f32
//! parts from f64 ([`parting`]): the first resolution at which their errors differ by more
//! than [`PART_TOLERANCE`], with the f64 error there.
//!
//! Each flow's scene is the built-in one with a few overrides written into
//! `DIR/scenes/` (no VTK output; the duct one node thick along its axis, where the flow is
//! uniform and periodic, so that N = 64 fits the time budget). A member that does not end as
//! its stop rule says, or ends without the error, stops the study with [`RunError::Study`]
//! naming it.

use super::Section;
use crate::build::LoadOptions;
use crate::outdir::write_atomic;
use crate::overrides::Override;
use crate::plot::{Curve, Figure};
use crate::run_error::RunError;
use crate::scene::SceneSource;
use crate::sweep::{self, member::Launcher};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The study's name.
pub const NAME: &str = "accuracy/fluid";

/// The observable: the relative L2 error of the velocity field against the analytic one.
pub const OBSERVABLE: &str = "fluid.analytic.l2_error";

/// f32 and f64 part where their errors differ by more than this fraction of the f64 error.
pub const PART_TOLERANCE: f64 = 0.1;

/// The error targets of the "cheapest run" table.
pub const TARGETS: [f64; 3] = [0.1, 0.01, 0.001];

pub use super::SAME_COST;

/// Collisions whose errors differ by less than this fraction are tied: of them the cheapest is
/// the one the knobs compare with.
pub const TIE: f64 = 0.01;

/// One flow of the study: a scene, its overrides and the knobs' values.
#[derive(Debug, Clone)]
pub struct FlowPlan {
    /// Short name: the sweep's folder and the figure's stem (`duct`, `taylor-green`).
    pub key: String,
    /// The section's heading for it.
    pub title: String,
    /// The built-in scene or file.
    pub scene: String,
    /// `--set` overrides applied to it (written as `DIR/scenes/KEY.ron`).
    pub set: Vec<String>,
    /// Fluid nodes across the flow at resolution 1.
    pub nodes_at_1: f64,
    /// `fluid.resolution` values.
    pub resolutions: Vec<String>,
    /// `fluid.collision` values.
    pub collisions: Vec<String>,
    /// `fluid.precision` values.
    pub precisions: Vec<String>,
    /// What was run and why, for the section.
    pub note: String,
}

/// The study's two flows.
pub fn plan() -> Vec<FlowPlan> {
    let collisions = ["bgk", "trt(magic: 0.1875)", "mrt(magic: 0.1875)"].map(String::from);
    let precisions = ["f64", "f32"].map(String::from);
    vec![
        FlowPlan {
            key: "duct".into(),
            title: "Square-duct Poiseuille flow".into(),
            scene: "lb/poiseuille-duct".into(),
            set: vec!["fluid.grid=(1, 18, 18)".into(), "record.vtk=false".into()],
            nodes_at_1: 16.0,
            resolutions: ["1", "2", "4"].map(String::from).to_vec(),
            collisions: collisions.to_vec(),
            precisions: precisions.to_vec(),
            note: "`lb/poiseuille-duct` (16 × 16 µm duct, walls at y, z = 1 and 17 µm of an 18 µm box, \
                   f = 0.01, ν = 1, 200 µs ≈ 15 decay times of the slowest mode) one node thick along \
                   the duct (`--set \"fluid.grid=(1, 18, 18)\"`: the flow is uniform and periodic along \
                   x, so this changes no number but the cost) and without VTK output, at resolution \
                   1, 2, 4: N = 16, 32, 64 nodes across. N = 8 does not exist for this scene: at agrid \
                   = 2 µm the walls at 1 and 17 µm fall on node centres."
                .into(),
        },
        FlowPlan {
            key: "taylor-green".into(),
            title: "Taylor–Green vortex".into(),
            scene: "lb/taylor-green".into(),
            set: [
                "fluid.grid=(8, 8, 1)",
                "fluid.agrid=4.0",
                "fluid.tau=1.6",
                "record.vtk=false",
            ]
            .map(String::from)
            .to_vec(),
            nodes_at_1: 8.0,
            resolutions: ["1", "2", "4", "8", "16"].map(String::from).to_vec(),
            collisions: collisions.to_vec(),
            precisions: precisions.to_vec(),
            note: "`lb/taylor-green` (32 × 32 µm periodic box one node thick, u0 = 0.1 µm/µs, ν = 1, \
                   one lifetime 1/(2νk²) ≈ 13 µs) without VTK output, its lattice coarsened to N = 8 \
                   (`--set \"fluid.grid=(8, 8, 1)\" --set fluid.agrid=4.0 --set fluid.tau=1.6`, the \
                   same lattice viscosity, so that every side stays whole under the resolution knob) \
                   and refined from there by 1 … 16: N = 8, 16, 32, 64 and 128 nodes across. The \
                   resolution knob refines every side, the one node along z too: at N the box is N/8 \
                   nodes thick, the flow the same (uniform in z), the cost that of a 3-D lattice (at N \
                   = 128, 128 × 128 × 16 nodes: 16 times what one layer would cost)."
                .into(),
        },
    ]
}

/// One run: its knobs, its cost and its error.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Fluid nodes across.
    pub n: f64,
    /// `fluid.collision` as given.
    pub collision: String,
    /// `f32` or `f64`.
    pub precision: String,
    /// Wall seconds of the member (spawn to exit, less the prediction's probe).
    pub seconds: f64,
    /// Peak resident memory, MiB.
    pub mib: Option<f64>,
    /// The relative L2 error.
    pub error: f64,
}

/// `BGK`, `TRT`, `MRT`: the operator's name without its parameters.
pub fn collision_label(c: &str) -> String {
    c.split('(').next().unwrap_or(c).trim().to_uppercase()
}

/// `TRT f64`.
pub fn curve_label(collision: &str, precision: &str) -> String {
    format!("{} {precision}", collision_label(collision))
}

/// The cheapest point (by seconds) whose error is at most `target`.
pub fn cheapest(points: &[Point], target: f64) -> Option<&Point> {
    points
        .iter()
        .filter(|p| p.error <= target)
        .min_by(|a, b| a.seconds.total_cmp(&b.seconds))
}

/// The points of one (collision, precision), coarsest first.
pub fn curve<'a>(points: &'a [Point], collision: &str, precision: &str) -> Vec<&'a Point> {
    let mut c: Vec<&Point> = points
        .iter()
        .filter(|p| p.collision == collision && p.precision == precision)
        .collect();
    c.sort_by(|a, b| a.n.total_cmp(&b.n));
    c
}

/// What one move of a knob does: the factor by which it divides the error and multiplies
/// the seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct Gain {
    /// What the move is (`N 32 → 64`, `BGK → TRT`, `f64 → f32`).
    pub what: String,
    /// error before / error after.
    pub error_divided: f64,
    /// seconds after / seconds before.
    pub seconds_times: f64,
    /// The move is f64 → f32: an error it divides is rounding, not accuracy (see
    /// [`Knobs::winner`]).
    pub precision: bool,
}

impl Gain {
    /// The move between two points.
    pub fn between(what: String, from: &Point, to: &Point) -> Self {
        Self {
            what,
            error_divided: from.error / to.error,
            seconds_times: to.seconds / from.seconds,
            precision: from.precision != to.precision,
        }
    }

    /// Decades of error gained per decade of seconds spent: log(error ÷) / log(seconds ×).
    /// `None` when the move costs less than [`SAME_COST`] more (no measurable price).
    pub fn decades_per_decade(&self) -> Option<f64> {
        (self.seconds_times > SAME_COST)
            .then(|| self.error_divided.log10() / self.seconds_times.log10())
    }

    /// How much accuracy per second, for ranking: a gain at no measurable cost ranks above
    /// any priced one, a move that loses accuracy below every gain.
    fn rank(&self) -> f64 {
        if self.error_divided <= 1.0 {
            return f64::NEG_INFINITY;
        }
        self.decades_per_decade().unwrap_or(f64::INFINITY)
    }

    /// One line.
    pub fn describe(&self) -> String {
        let per = match self.decades_per_decade() {
            _ if self.precision && self.error_divided > 1.0 => {
                "f32's error below f64's is its rounding cancelling part of the discretisation \
                 error, no accuracy bought"
                    .into()
            }
            Some(d) => format!("{d:.2} decades of error per decade of seconds"),
            None if self.error_divided > 1.0 && self.seconds_times * SAME_COST < 1.0 => {
                "and cheaper".into()
            }
            None if self.error_divided > 1.0 => "at no measurable cost".into(),
            None => "no gain".into(),
        };
        format!(
            "{}: error ÷ {:.3}, seconds × {:.3} ({per})",
            self.what, self.error_divided, self.seconds_times
        )
    }
}

/// What each knob buys at the finest resolution every collision reached in f64.
#[derive(Debug, Clone, PartialEq)]
pub struct Knobs {
    /// The resolution compared at (nodes across).
    pub n: f64,
    /// The collision with the smallest f64 error there.
    pub best: String,
    /// The resolution doubled (the previous level to `n`), with `best` in f64.
    pub refine: Option<Gain>,
    /// The worst collision replaced by `best` at `n` in f64.
    pub collision: Option<Gain>,
    /// f64 replaced by f32 at `n` with `best`.
    pub precision: Option<Gain>,
}

impl Knobs {
    /// The move that buys the most accuracy per second, among those that gain accuracy: the
    /// resolution or the collision. Not the precision: f64's error is the discretisation
    /// error, and an f32 error below it is rounding that happens to cancel part of it, not
    /// accuracy bought (f32's gain is seconds and memory at the accuracy [`parting`] states).
    pub fn winner(&self) -> Option<&Gain> {
        [&self.refine, &self.collision]
            .into_iter()
            .flatten()
            .filter(|g| g.error_divided > 1.0)
            .max_by(|a, b| a.rank().total_cmp(&b.rank()))
    }
}

/// [`Knobs`] of the points, `None` when no resolution has an f64 point of every collision.
pub fn knobs(points: &[Point], collisions: &[String]) -> Option<Knobs> {
    let at = |n: f64, c: &str, p: &str| {
        points
            .iter()
            .find(|x| x.n == n && x.collision == c && x.precision == p)
    };
    let mut ns: Vec<f64> = points.iter().map(|p| p.n).collect();
    ns.sort_by(f64::total_cmp);
    ns.dedup();
    let n = *ns
        .iter()
        .rev()
        .find(|&&n| collisions.iter().all(|c| at(n, c, "f64").is_some()))?;
    let f64s: Vec<&Point> = collisions.iter().filter_map(|c| at(n, c, "f64")).collect();
    // The smallest error, and of the collisions within TIE of it the cheapest: MRT with
    // TRT's magic parameter gives TRT's error to four digits at up to ten times its price.
    let least = f64s.iter().map(|p| p.error).fold(f64::INFINITY, f64::min);
    let best = f64s
        .iter()
        .filter(|p| p.error <= least * (1.0 + TIE))
        .min_by(|a, b| a.seconds.total_cmp(&b.seconds))?;
    let worst = f64s.iter().max_by(|a, b| a.error.total_cmp(&b.error))?;
    let prev = ns
        .iter()
        .rev()
        .find(|&&m| m < n && at(m, &best.collision, "f64").is_some());
    let refine = prev.and_then(|&m| {
        Some(Gain::between(
            format!("N {m} → {n} with {}", curve_label(&best.collision, "f64")),
            at(m, &best.collision, "f64")?,
            best,
        ))
    });
    let collision = (worst.collision != best.collision).then(|| {
        Gain::between(
            format!(
                "{} → {} at N {n}, f64",
                collision_label(&worst.collision),
                collision_label(&best.collision)
            ),
            worst,
            best,
        )
    });
    let precision = at(n, &best.collision, "f32").map(|p| {
        Gain::between(
            format!(
                "f64 → f32 at N {n} with {}",
                collision_label(&best.collision)
            ),
            best,
            p,
        )
    });
    Some(Knobs {
        n,
        best: best.collision.clone(),
        refine,
        collision,
        precision,
    })
}

/// Where f32 parts from f64 for one collision.
#[derive(Debug, Clone, PartialEq)]
pub struct Parting {
    /// The collision.
    pub collision: String,
    /// The finest resolution before the parting at which they agree, with the f64 error.
    pub agree: Option<(f64, f64)>,
    /// The first resolution at which they part: (N, f64 error, f32 error).
    pub parts: Option<(f64, f64, f64)>,
}

/// Walks the resolutions at which both precisions ran, coarsest first, to the first where
/// |e₃₂ − e₆₄| > [`PART_TOLERANCE`]·e₆₄.
pub fn parting(points: &[Point], collision: &str) -> Parting {
    let (a, b) = (
        curve(points, collision, "f64"),
        curve(points, collision, "f32"),
    );
    let mut out = Parting {
        collision: collision.to_owned(),
        agree: None,
        parts: None,
    };
    for p in &a {
        let Some(q) = b.iter().find(|q| q.n == p.n) else {
            continue;
        };
        if (q.error - p.error).abs() > PART_TOLERANCE * p.error {
            out.parts = Some((p.n, p.error, q.error));
            break;
        }
        out.agree = Some((p.n, p.error));
    }
    out
}

/// The slope of log₁₀ error against log₁₀ seconds and the observed order (against N)
/// between successive levels of a curve, coarsest pair first: (N₁, N₂, slope, order).
pub fn slopes(curve: &[&Point]) -> Vec<(f64, f64, f64, f64)> {
    curve
        .windows(2)
        .map(|w| {
            let de = (w[1].error / w[0].error).log10();
            (
                w[0].n,
                w[1].n,
                de / (w[1].seconds / w[0].seconds).log10(),
                -de / (w[1].n / w[0].n).log10(),
            )
        })
        .collect()
}

/// The measured rows of one flow and what they say.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// The flow.
    pub plan: FlowPlan,
    /// Every run.
    pub points: Vec<Point>,
    /// The knobs at the finest common resolution.
    pub knobs: Option<Knobs>,
    /// f32 against f64, per collision.
    pub partings: Vec<Parting>,
}

/// The analysis of one flow's points.
pub fn analyse(plan: &FlowPlan, points: Vec<Point>) -> Analysis {
    Analysis {
        knobs: knobs(&points, &plan.collisions),
        partings: plan
            .collisions
            .iter()
            .map(|c| parting(&points, c))
            .collect(),
        plan: plan.clone(),
        points,
    }
}

fn e(x: f64) -> String {
    format!("{x:.3e}")
}

fn n_label(n: f64) -> String {
    format!("{n}")
}

impl Analysis {
    /// This flow's subsection of the section.
    pub fn markdown(&self, figure: &str) -> String {
        let mut t = String::new();
        let p = &self.plan;
        let _ = writeln!(t, "### {}\n", p.title);
        let _ = writeln!(t, "{}\n", p.note);
        // The table: one row per (N, precision), the collisions side by side.
        let mut head = vec!["N".to_owned(), "precision".to_owned()];
        for c in &p.collisions {
            let l = collision_label(c);
            head.push(format!("{l} error"));
            head.push(format!("{l} s"));
        }
        head.push("peak MiB".into());
        let _ = writeln!(t, "| {} |", head.join(" | "));
        let _ = writeln!(t, "|{}", "---|".repeat(head.len()));
        let mut ns: Vec<f64> = self.points.iter().map(|x| x.n).collect();
        ns.sort_by(f64::total_cmp);
        ns.dedup();
        for &n in &ns {
            for prec in &p.precisions {
                let mut f = vec![n_label(n), prec.clone()];
                let mut mib: Option<f64> = None;
                for c in &p.collisions {
                    match self
                        .points
                        .iter()
                        .find(|x| x.n == n && &x.collision == c && &x.precision == prec)
                    {
                        Some(x) => {
                            f.push(e(x.error));
                            f.push(format!("{:.3}", x.seconds));
                            mib = x.mib.map(|m| mib.map_or(m, |o| o.max(m)));
                        }
                        None => f.extend(["–".to_owned(), "–".to_owned()]),
                    }
                }
                f.push(mib.map_or("–".into(), |m| format!("{m:.1}")));
                let _ = writeln!(t, "| {} |", f.join(" | "));
            }
        }
        let _ = writeln!(t, "\n![{}: error against seconds]({figure}.svg)\n", p.title);
        // Refinement: order and slope per curve.
        let _ = writeln!(
            t,
            "Along the resolution, per curve: the observed order −Δlog e/Δlog N and the slope \
             Δlog e/Δlog s of the error against the seconds, between successive levels:\n"
        );
        let _ = writeln!(t, "| curve | levels | order | slope against seconds |");
        let _ = writeln!(t, "|---|---|---|---|");
        for c in &p.collisions {
            for prec in &p.precisions {
                for (a, b, s, o) in slopes(&curve(&self.points, c, prec)) {
                    let _ = writeln!(
                        t,
                        "| {} | N {a} → {b} | {o:.2} | {s:.2} |",
                        curve_label(c, prec)
                    );
                }
            }
        }
        let _ = writeln!(t);
        for target in TARGETS {
            let line = match cheapest(&self.points, target) {
                Some(x) => format!(
                    "cheapest run with error ≤ {}: {} at N = {} ({:.3} s, {} MiB, error {})",
                    pct(target),
                    curve_label(&x.collision, &x.precision),
                    n_label(x.n),
                    x.seconds,
                    x.mib.map_or("–".into(), |m| format!("{m:.1}")),
                    e(x.error)
                ),
                None => format!("no run reached an error ≤ {}", pct(target)),
            };
            let _ = writeln!(t, "- {line}");
        }
        if let Some(k) = &self.knobs {
            let _ = writeln!(
                t,
                "\nWhat each knob buys at N = {}, the finest resolution every collision ran (f64: {} has the smallest error there, the cheapest of those within 1 % of it):\n",
                n_label(k.n),
                collision_label(&k.best)
            );
            for g in [&k.refine, &k.collision, &k.precision]
                .into_iter()
                .flatten()
            {
                let _ = writeln!(t, "- {}", g.describe());
            }
            if let Some(w) = k.winner() {
                let _ = writeln!(t, "\nMost accuracy per second: **{}**.", w.what);
            }
        }
        let _ = writeln!(
            t,
            "\nf32 against f64 (they part where their errors differ by more than {} %):\n",
            PART_TOLERANCE * 100.0
        );
        for pt in &self.partings {
            let _ = writeln!(t, "- {}", parting_line(pt));
        }
        t
    }

    /// The figure: log₁₀ error against log₁₀ seconds, one line with markers per
    /// (collision, precision).
    pub fn figure(&self, stem: &Path) -> Result<(), RunError> {
        let mut lines = Vec::new();
        let mut marks = Vec::new();
        for c in &self.plan.collisions {
            for prec in &self.plan.precisions {
                let pts: Vec<(f64, f64)> = curve(&self.points, c, prec)
                    .iter()
                    .filter(|x| x.seconds > 0.0 && x.error > 0.0)
                    .map(|x| (x.seconds.log10(), x.error.log10()))
                    .collect();
                lines.push(Curve {
                    label: curve_label(c, prec),
                    points: pts.clone(),
                    markers: false,
                });
                marks.push(Curve {
                    label: String::new(),
                    points: pts,
                    markers: true,
                });
            }
        }
        lines.extend(marks);
        let title = format!("{}: L2 error against cost (N = {})", self.plan.title, {
            let mut ns: Vec<f64> = self.points.iter().map(|x| x.n).collect();
            ns.sort_by(f64::total_cmp);
            ns.dedup();
            ns.iter()
                .map(|n| n_label(*n))
                .collect::<Vec<_>>()
                .join(", ")
        });
        crate::plot::write(
            stem,
            &Figure {
                title: &title,
                x_label: "log10 wall seconds per run",
                y_label: "log10 relative L2 error of the velocity",
                curves: lines,
            },
        )
    }
}

fn pct(x: f64) -> String {
    format!("{} %", x * 100.0)
}

/// One line on where f32 parts.
pub fn parting_line(p: &Parting) -> String {
    let l = collision_label(&p.collision);
    match (p.agree, p.parts) {
        (_, Some((n, e64, e32))) => {
            let before = p.agree.map_or(String::new(), |(m, ea)| {
                format!("they agree down to N = {} (error {}); ", n_label(m), e(ea))
            });
            format!(
                "{l}: {before}they part at N = {} where f64 reaches {} and f32 {}",
                n_label(n),
                e(e64),
                e(e32)
            )
        }
        (Some((n, ea)), None) => format!(
            "{l}: they agree at every resolution run, down to N = {} (error {})",
            n_label(n),
            e(ea)
        ),
        (None, None) => format!("{l}: no resolution ran in both precisions"),
    }
}

/// `oif study accuracy/fluid --out DIR`.
pub fn run(out: &Path, opts: &LoadOptions) -> Result<Section, RunError> {
    run_plan(out, &plan(), &Launcher::this_binary(opts)?)
}

fn study_error(message: String) -> RunError {
    RunError::Study {
        study: NAME.into(),
        message,
    }
}

/// Writes the flow's scene (the built-in one with its overrides) into `dir`.
fn derived_scene(flow: &FlowPlan, dir: &Path) -> Result<String, RunError> {
    if flow.set.is_empty() {
        return Ok(flow.scene.clone());
    }
    let overrides = flow
        .set
        .iter()
        .map(|s| Override::parse(s).map_err(|e| study_error(format!("--set {s}: {e}"))))
        .collect::<Result<Vec<_>, _>>()?;
    let src = SceneSource::find(&flow.scene)?.with_overrides(&overrides)?;
    let path = dir.join(format!("{}.ron", flow.key));
    let header = format!(
        "// {} with {} (written by `oif study {NAME}`)\n",
        flow.scene,
        flow.set.join(", ")
    );
    write_atomic(&path, format!("{header}{}", src.text).as_bytes())?;
    Ok(path.display().to_string())
}

/// Runs one flow's sweep into `dir` and returns its points; a member without a usable error
/// is an error naming it.
fn sweep_flow(flow: &FlowPlan, dir: &Path, launcher: &Launcher) -> Result<Vec<Point>, RunError> {
    let scene = derived_scene(flow, &dir.join("scenes"))?;
    let out = dir.join(&flow.key);
    let s = sweep::run(&sweep::Options {
        scene,
        set: Vec::new(),
        vary: vec![
            format!("fluid.collision={}", flow.collisions.join(",")),
            format!("fluid.precision={}", flow.precisions.join(",")),
            format!("fluid.resolution={}", flow.resolutions.join(",")),
        ],
        observe: vec![OBSERVABLE.into()],
        exact: vec![format!("{OBSERVABLE}=0")],
        out: out.clone(),
        target_error: None,
        jobs: 1,
        steps: None,
        launcher: launcher.clone(),
    })?;
    let mut points = Vec::with_capacity(s.rows.len());
    for r in &s.rows {
        let what = sweep::describe(&s.knobs, &r.choice);
        let at = out.join(&r.dir);
        if !sweep::usable(r) {
            return Err(study_error(format!(
                "the {} member {what} ({}) ended `{}`{}; hint: see {} and {}, and `oif check` the scene with those values",
                flow.key,
                r.dir,
                r.status,
                if r.diagnosis.is_empty() {
                    String::new()
                } else {
                    format!(": {}", r.diagnosis.lines().next().unwrap_or(""))
                },
                at.join("stderr.txt").display(),
                at.join("summary.json").display()
            )));
        }
        let error = r.values[0];
        if !(error.is_finite() && error >= 0.0) {
            return Err(study_error(format!(
                "the {} member {what} ({}) wrote no finite {OBSERVABLE} (found {error}); hint: the scene's fluid must be one with an analytic field (docs/SCENES.md, `fluid.analytic`)",
                flow.key, r.dir
            )));
        }
        let [c, p, res] = [0, 1, 2].map(|k| s.knobs[k].values[r.choice[k]].clone());
        let res: f64 = res
            .parse()
            .map_err(|_| study_error(format!("resolution `{res}` is not a number")))?;
        points.push(Point {
            n: flow.nodes_at_1 * res,
            collision: c,
            precision: p,
            seconds: r.wall_seconds,
            mib: r.peak_rss_bytes.map(|b| b as f64 / 1048576.0),
            error,
        });
    }
    Ok(points)
}

/// Runs the flows of `plan` into `out` with the members started by `launcher`, draws the
/// figures into `out/figures/` and returns the section.
pub fn run_plan(out: &Path, plan: &[FlowPlan], launcher: &Launcher) -> Result<Section, RunError> {
    let host = super::Host::now();
    let t0 = std::time::Instant::now();
    let mut analyses = Vec::new();
    for flow in plan {
        let points = sweep_flow(flow, out, launcher)?;
        analyses.push(analyse(flow, points));
    }
    let total = t0.elapsed().as_secs_f64();
    let mut figures = Vec::new();
    let mut body = String::new();
    for a in &analyses {
        let stem = format!("accuracy-fluid-{}", a.plan.key);
        a.figure(&out.join("figures").join(&stem))?;
        figures.push(PathBuf::from(format!("{stem}.png")));
        figures.push(PathBuf::from(format!("{stem}.svg")));
        body.push_str(&a.markdown(&format!("figures/{stem}")));
        body.push('\n');
    }
    let mut t = String::new();
    let _ = writeln!(t, "## Fluid: square-duct Poiseuille and Taylor–Green\n");
    let _ = writeln!(
        t,
        "Generated by `oif study {NAME} --out DIR --docs docs/ACCURACY.md` ({}; the members \
         run one at a time). The error is `{OBSERVABLE}`, the \
         relative L2 error of the velocity field at the end of the run against the analytic one \
         (`docs/SCENES.md`); the seconds are each member's wall time (building the scene and \
         writing its files included), the memory its peak resident set. Every value of \
         `fluid.resolution` refines the lattice in diffusive scaling (τ ∝ agrid²), so the cost \
         grows as N³·N² for both flows (the knob refines every side, the Taylor–Green box's \
         thickness too). BGK, TRT and MRT use Λ = 3/16. The sweeps' own \
         tables, with the run folders, are in `DIR/duct/` and `DIR/taylor-green/`.\n",
        host.sentence(total)
    );
    t.push_str(&body);
    let _ = writeln!(t, "### What the numbers say\n");
    for a in &analyses {
        let _ = writeln!(t, "- {}: {}", a.plan.title, conclusion(a));
    }
    let report = format!(
        "study {NAME}: {} runs in {:.0} s; figures in {}",
        analyses.iter().map(|a| a.points.len()).sum::<usize>(),
        total,
        out.join("figures").display()
    );
    Ok(Section {
        markdown: t,
        figures,
        report,
    })
}

/// The closing sentence of one flow, from its numbers.
pub fn conclusion(a: &Analysis) -> String {
    let mut t = String::new();
    if let Some(k) = &a.knobs
        && let Some(w) = k.winner()
    {
        let _ = write!(
            t,
            "the most accuracy per second is bought by {}",
            w.describe()
        );
        let others: Vec<String> = [&k.refine, &k.collision, &k.precision]
            .into_iter()
            .flatten()
            .filter(|g| g.what != w.what)
            .map(Gain::describe)
            .collect();
        if !others.is_empty() {
            let _ = write!(t, ", against {}", others.join("; "));
        }
        t.push_str(". ");
    }
    // Where f32 stops being enough: the largest f64 error at which any collision parts.
    let parted = a
        .partings
        .iter()
        .filter_map(|p| p.parts.map(|(n, e64, e32)| (n, e64, e32, &p.collision)))
        .max_by(|x, y| x.1.total_cmp(&y.1));
    match parted {
        Some((n, e64, e32, c)) => {
            let _ = write!(
                t,
                "f32 stops being enough below an error of about {}: the first parting is {} at N = {} (f64 {}, f32 {})",
                e(e64),
                collision_label(c),
                n_label(n),
                e(e64),
                e(e32)
            );
            let floor = a
                .points
                .iter()
                .filter(|p| p.precision == "f32")
                .map(|p| p.error)
                .fold(f64::INFINITY, f64::min);
            if floor.is_finite() {
                let _ = write!(t, "; the smallest f32 error measured is {}", e(floor));
            }
            t.push('.');
        }
        None => {
            let least = a
                .partings
                .iter()
                .filter_map(|p| p.agree.map(|x| x.1))
                .fold(f64::INFINITY, f64::min);
            let _ = write!(
                t,
                "f32 is enough at every resolution run: it agrees with f64 within {} % down to an error of {}.",
                PART_TOLERANCE * 100.0,
                e(least)
            );
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(n: f64, c: &str, p: &str, seconds: f64, error: f64) -> Point {
        Point {
            n,
            collision: c.into(),
            precision: p.into(),
            seconds,
            mib: Some(8.0),
            error,
        }
    }

    /// Synthetic rows: second order in N, cost ∝ N⁴; TRT a third of BGK's error for 2 % more
    /// seconds; f32 10 % cheaper with an error floor of 2e-4.
    fn synthetic() -> (Vec<Point>, Vec<String>) {
        let cols = vec!["bgk".to_owned(), "trt(magic: 0.1875)".to_owned()];
        let mut v = Vec::new();
        for n in [8.0f64, 16.0, 32.0, 64.0] {
            let s = 1e-4 * n.powi(4) / 4096.0;
            let e_bgk = 0.3 * (8.0 / n).powi(2);
            for (c, k, cost) in [(&cols[0], 1.0, 1.0), (&cols[1], 1.0 / 3.0, 1.02)] {
                let e64 = e_bgk * k;
                v.push(pt(n, c, "f64", s * cost, e64));
                v.push(pt(n, c, "f32", 0.9 * s * cost, e64 + 2e-4));
            }
        }
        (v, cols)
    }

    #[test]
    fn the_cheapest_run_meeting_a_target_is_found() {
        let (v, _) = synthetic();
        // 10 %: TRT f64 at N = 8 has 0.1 (to round-off); its f32 twin's 0.1002 does not meet it.
        let c = cheapest(&v, 0.1).unwrap();
        assert_eq!(
            (c.n, c.collision.as_str(), c.precision.as_str()),
            (8.0, "trt(magic: 0.1875)", "f64")
        );
        // 1 %: TRT at N = 32 (6.25e-3) f32 (6.45e-3) is cheaper than f64.
        let c = cheapest(&v, 0.01).unwrap();
        assert_eq!((c.n, c.precision.as_str()), (32.0, "f32"));
        assert!(c.collision.starts_with("trt"));
        assert!(cheapest(&v, 1e-4).is_none());
    }

    #[test]
    fn which_knob_compares_moves_at_the_finest_common_resolution() {
        let (v, cols) = synthetic();
        let k = knobs(&v, &cols).unwrap();
        assert_eq!(k.n, 64.0);
        assert!(k.best.starts_with("trt"));
        let r = k.refine.as_ref().unwrap();
        assert!((r.error_divided - 4.0).abs() < 1e-12 && (r.seconds_times - 16.0).abs() < 1e-9);
        assert!((r.decades_per_decade().unwrap() - 0.5).abs() < 1e-9);
        let c = k.collision.as_ref().unwrap();
        assert!((c.error_divided - 3.0).abs() < 1e-12 && (c.seconds_times - 1.02).abs() < 1e-12);
        // 2 % more seconds is below SAME_COST: no measurable price.
        assert_eq!(c.decades_per_decade(), None);
        let p = k.precision.as_ref().unwrap();
        assert!(p.error_divided < 1.0);
        assert_eq!(k.winner().unwrap().what, c.what);
        // With a priced collision move, the steeper of the two wins.
        let mut dear = v.clone();
        for x in dear.iter_mut().filter(|x| x.collision.starts_with("trt")) {
            x.seconds *= 10.0;
        }
        let k = knobs(&dear, &cols).unwrap();
        let c = k.collision.as_ref().unwrap();
        // log 3 / log 10.2 ≈ 0.47 < refine's 0.5.
        assert!((c.decades_per_decade().unwrap() - 3f64.log10() / 10.2f64.log10()).abs() < 1e-9);
        assert!(k.winner().unwrap().what.starts_with("N 32 → 64"), "{k:?}");
    }

    /// MRT with TRT's magic parameter ties TRT's error at ten times its seconds: the knobs
    /// compare with TRT, the cheaper of the tied two, not with MRT's marginally smaller error.
    #[test]
    fn of_collisions_tied_on_error_the_cheapest_is_the_best() {
        let (mut v, mut cols) = synthetic();
        let trt: Vec<Point> = v
            .iter()
            .filter(|p| p.collision.starts_with("trt"))
            .cloned()
            .collect();
        for p in trt {
            let mut m = p.clone();
            m.collision = "mrt(magic: 0.1875)".into();
            m.error *= 1.0 - 1e-4;
            m.seconds *= 10.0;
            v.push(m);
        }
        cols.push("mrt(magic: 0.1875)".into());
        let k = knobs(&v, &cols).unwrap();
        assert!(k.best.starts_with("trt"), "{k:?}");
        assert!(k.collision.as_ref().unwrap().what.starts_with("BGK → TRT"));
        // Beyond the tie, the smaller error wins whatever it costs.
        for p in v.iter_mut().filter(|p| p.collision.starts_with("mrt")) {
            p.error *= 0.9;
        }
        assert!(knobs(&v, &cols).unwrap().best.starts_with("mrt"));
    }

    /// An f32 error below f64's at the finest level (rounding that cancels part of the
    /// discretisation error, as the Taylor–Green vortex showed at N = 128) is not a move that
    /// buys accuracy: it never wins, and its line says why.
    #[test]
    fn an_f32_error_below_f64_is_rounding_not_accuracy() {
        let (mut v, cols) = synthetic();
        for p in v.iter_mut().filter(|p| p.n == 64.0 && p.precision == "f32") {
            p.error *= 0.1;
        }
        let k = knobs(&v, &cols).unwrap();
        let p = k.precision.as_ref().unwrap();
        assert!(p.error_divided > 1.0 && p.precision);
        assert!(
            p.describe().contains("no accuracy bought"),
            "{}",
            p.describe()
        );
        assert!(!k.winner().unwrap().precision);
    }

    #[test]
    fn f32_parts_from_f64_where_its_floor_reaches_a_tenth_of_the_error() {
        let (v, _) = synthetic();
        // TRT f64 errors 0.1, 0.025, 6.25e-3, 1.5625e-3: + 2e-4 is 0.2 %, 0.8 %, 3.2 %, 12.8 %.
        let p = parting(&v, "trt(magic: 0.1875)");
        let (n, ea) = p.agree.unwrap();
        assert!(n == 32.0 && (ea - 0.1 / 16.0).abs() < 1e-15, "{p:?}");
        let (n, e64, e32) = p.parts.unwrap();
        assert_eq!(n, 64.0);
        assert!((e64 - 0.1 / 64.0).abs() < 1e-15 && (e32 - e64 - 2e-4).abs() < 1e-15);
        // BGK's errors are three times larger: 2e-4 is 4.3 % at N = 64, never parted.
        let b = parting(&v, "bgk");
        assert_eq!(b.parts, None);
        assert_eq!(b.agree.unwrap().0, 64.0);
        assert!(parting_line(&b).contains("agree at every resolution"));
        let a = analyse(
            &FlowPlan {
                key: "x".into(),
                title: "X".into(),
                scene: "lb/x".into(),
                set: vec![],
                nodes_at_1: 8.0,
                resolutions: vec![],
                collisions: vec!["bgk".into(), "trt(magic: 0.1875)".into()],
                precisions: vec!["f64".into(), "f32".into()],
                note: String::new(),
            },
            v,
        );
        let c = conclusion(&a);
        assert!(
            c.contains(
                "BGK → TRT at N 64, f64: error ÷ 3.000, seconds × 1.020 (at no measurable cost)"
            ),
            "{c}"
        );
        assert!(
            c.contains("f32 stops being enough below an error of about 1.56"),
            "{c}"
        );
        assert!(c.contains("TRT at N = 64"), "{c}");
        let md = a.markdown("figures/x");
        assert!(md.contains("| 64 | f32 |"), "{md}");
        assert!(
            md.contains("| TRT f64 | N 32 → 64 | 2.00 | -0.50 |"),
            "{md}"
        );
    }

    #[test]
    fn slopes_of_a_second_order_curve_with_cost_n4() {
        let (v, _) = synthetic();
        let c = curve(&v, "bgk", "f64");
        for (_, _, slope, order) in slopes(&c) {
            assert!((order - 2.0).abs() < 1e-12 && (slope + 0.5).abs() < 1e-12);
        }
    }
}
