//! `oif study accuracy/membrane`: issue 12's study 2, what the membrane's accuracy costs.
//!
//! - ESPResSo's sphere393 relaxation (`espresso/sphere393-ks`, `-kslin`): the fitted rate λ
//!   of the x-extent from t = 40 on (`rate:sphere393.extent_x@40`) and the final x-extent (the diameter) against
//!   the time step (the sweep's `time_step` knob, so the same times are run and sampled) and
//!   the integrator (Langevin at kT = 0, damped Verlet, overdamped).
//! - The same relaxation on icospheres of levels 2–5 of the same radius and moduli: the
//!   moduli are per element and their continuum moduli do not depend on the edge length, but
//!   the node mass and friction are per node and are scaled with the area per node
//!   ([`per_node`]; the derivation is in the section's text, the test
//!   `tests::the_relaxation_rate_of_a_smooth_mode_is_the_same_at_every_level` checks it).
//! - The paper's sphere relaxation (`paper/sphere-3x2x1`: both local area laws): the final
//!   mean Q_T and mean sphere distance against dt at level 3 and against the level.
//!
//! Every run is a sweep member (a child process); the section's tables, orders, figures and
//! the cheapest settings for 1 % come from what they measured.

use super::Section;
use crate::build::LoadOptions;
use crate::outdir::write_atomic;
use crate::plot::{self, Curve, Figure};
use crate::run_error::RunError;
use crate::sweep::{self, Sweep, estimate, member::Launcher};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const STUDY: &str = "accuracy/membrane";

/// The relative error the study looks for the cheapest setting of.
pub const TARGET: f64 = 0.01;

/// The nodes of an icosphere of level `level` (10·4^L + 2).
pub fn icosphere_nodes(level: u32) -> usize {
    10 * 4usize.pow(level) + 2
}

/// A per-node quantity (a node's mass, its friction γ) on a mesh of `n` nodes that carries the
/// same amount per area as `value_ref` does on a mesh of `n_ref` nodes of the same surface:
/// `value_ref · n_ref / n` (the area per node is A/n).
pub fn per_node(value_ref: f64, n_ref: usize, n: usize) -> f64 {
    value_ref * n_ref as f64 / n as f64
}

/// ESPResSo's sphere393 mesh.
pub const SPHERE393_NODES: usize = 393;

/// sphere393's relaxation on an icosphere of level `level` instead of ESPResSo's mesh: the
/// same radius 12, centre, deformation and moduli; the node mass 1 and friction γ = 0.7 of
/// the 393-node mesh scaled by [`per_node`], the blow-up guard's move limit (one shortest rest
/// edge there, 1.55) scaled like the edge length, run to t = 360 (two relaxation times past
/// where `rate:` needs its asymptote).
pub fn sphere393_icosphere_scene(level: u32, dt: f64) -> String {
    let n = icosphere_nodes(level);
    let mass = per_node(1.0, SPHERE393_NODES, n);
    let gamma = per_node(0.7, SPHERE393_NODES, n);
    let guard = 1.55 * (SPHERE393_NODES as f64 / n as f64).sqrt();
    let steps = (360.0 / dt).round() as u64;
    format!(
        "(name: \"sphere393-icosphere{level}\", objects: [(name: \"sphere\", mesh: icosphere(level: {level}), \
         place: (scale: (12.0, 12.0, 12.0), translate: (25.0, 25.0, 25.0)), \
         deform: [scale(factors: (1.5, 1.5, 1.5), about: centroid), scale(factors: (0.96, 1.05, 1.02), about: origin)], \
         moduli: [stretching(ks: 1.0), bending(kb: 1.0), local_area_proportional(kal: 1.0), \
         global_area_proportional(kag: 0.1), volume_uniform(kv: 0.1)], mass: {mass:?}, max_step_move: {guard:?})], \
         integrator: langevin(gamma: {gamma:?}, kT: 0.0, seed: 0), dt: {dt:?}, stop: steps({steps}), \
         record: (series_every: {every}, vtk: false))",
        every = ((4.0 / dt).round() as u64).max(1),
    )
}

/// The time step of the level-`level` runs of sphere393's relaxation: 0.2 at level 3, ∝ h²
/// (÷ 4 per level: the bending stiffness per node grows as 1/h² while the mass falls as h²),
/// at most 0.4 (level 2, where the guard limits it to 0.51).
pub fn sphere393_dt(level: u32) -> f64 {
    (0.2 * 4f64.powi(3 - level as i32)).min(0.4)
}

/// The time step of the level-`level` runs of the paper's sphere: 0.05 at level 3 (the
/// scene's own), ∝ γ ∝ h² with the friction.
pub fn paper_dt(level: u32) -> f64 {
    0.05 * 4f64.powi(3 - level as i32)
}

/// The time the level runs of the paper's sphere are run to (the scene's own 2000 would take
/// level 5 about 20 minutes at its dt).
pub const PAPER_LEVEL_TIME: f64 = 200.0;

/// The paper's sphere relaxation (`paper/sphere-3x2x1`: the unit sphere deformed 3×2×1,
/// local area alone, uniform and proportional law side by side) at level `level`, with the
/// friction γ = 1 of level 3 scaled by [`per_node`], run to t = [`PAPER_LEVEL_TIME`]; only the
/// objects of `laws` (`uniform`, `proportional`).
pub fn paper_sphere_scene(level: u32, dt: f64, laws: &[&str]) -> String {
    let n = icosphere_nodes(level);
    let gamma = per_node(1.0, icosphere_nodes(3), n);
    let every = ((5.0 / dt).round() as u64).max(1);
    let object = |name: &str, x: f64, law: &str| {
        format!(
            "(name: \"{name}\", mesh: icosphere(level: {level}), place: (translate: ({x:?}, 0.0, 0.0)), \
             deform: [scale(factors: (3.0, 2.0, 1.0))], moduli: [{law}(kal: 1.0)])"
        )
    };
    format!(
        "(name: \"paper-sphere-3x2x1-level{level}\", objects: [{}], integrator: overdamped(gamma: {gamma:?}), \
         dt: {dt:?}, stop: steps({steps}), record: (series_every: {every}, vtk: false))",
        laws.iter()
            .map(|law| object(
                law,
                if *law == "uniform" { -4.0 } else { 4.0 },
                &format!("local_area_{law}")
            ))
            .collect::<Vec<_>>()
            .join(", "),
        steps = (PAPER_LEVEL_TIME / dt).round() as u64,
    )
}

/// Runs one sweep (serial, `--target-error` [`TARGET`]) into `out`.
pub fn run_sweep(
    launcher: &Launcher,
    scene: &str,
    vary: &[String],
    observe: &[&str],
    out: &Path,
) -> Result<Sweep, RunError> {
    sweep::run(&sweep::Options {
        scene: scene.to_owned(),
        set: Vec::new(),
        vary: vary.to_vec(),
        observe: observe.iter().map(|s| (*s).to_owned()).collect(),
        exact: Vec::new(),
        out: out.to_owned(),
        target_error: Some(TARGET),
        jobs: 1,
        steps: None,
        launcher: launcher.clone(),
    })
}

/// A typed error naming the first member of `s` that did not end as its stop rule says (each
/// run of these studies is chosen stable: a failure is the study's failure, not a data point),
/// with its status and diagnosis.
pub fn require_usable(study: &str, s: &Sweep, dir: &Path) -> Result<(), RunError> {
    require_usable_if(study, s, dir, |_| true)
}

/// [`require_usable`] for the members that `keep` selects (the others may fail: a run chosen
/// above a stability limit to show it).
pub fn require_usable_if(
    study: &str,
    s: &Sweep,
    dir: &Path,
    keep: impl Fn(&sweep::Row) -> bool,
) -> Result<(), RunError> {
    match s.rows.iter().find(|r| keep(r) && !sweep::usable(r)) {
        None => Ok(()),
        Some(r) => Err(RunError::Study {
            study: study.to_owned(),
            message: format!(
                "sweep of `{}`, member {} ({}) ended `{}`{}; hint: see {} (stderr.txt, summary.json); a study's runs are chosen stable, so lower the time step or report the regression",
                s.scene,
                r.dir,
                sweep::describe(&s.knobs, &r.choice),
                r.status,
                if r.diagnosis.is_empty() {
                    String::new()
                } else {
                    format!(": {}", r.diagnosis.lines().next().unwrap_or(""))
                },
                dir.join(&r.dir).display()
            ),
        }),
    }
}

/// One measured run, as the section's tables and figures use it.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// The mesh level (0: ESPResSo's mesh).
    pub level: u32,
    /// The time step.
    pub dt: f64,
    /// Wall seconds of the member.
    pub seconds: f64,
    /// The observables, in the sweep's order.
    pub values: Vec<f64>,
}

/// The points of a sweep whose only knob is `time_step`, at mesh level `level`.
pub fn points(s: &Sweep, level: u32) -> Vec<Point> {
    s.rows
        .iter()
        .filter(|r| sweep::usable(r))
        .map(|r| Point {
            level,
            dt: s.knobs[0].number(r.choice[0]).unwrap_or(f64::NAN),
            seconds: r.wall_seconds,
            values: r.values.clone(),
        })
        .collect()
}

/// The continuum limit of an observable from its values at mesh levels (level, value): Richardson
/// over the three finest levels (h = 2^−L), or, when the convergence is not monotone there,
/// the finest level's value with the reason.
#[derive(Debug, Clone, PartialEq)]
pub struct Limit {
    /// The reference value.
    pub value: f64,
    /// The observed order, when Richardson's estimate exists.
    pub order: Option<f64>,
    /// How the reference was taken.
    pub basis: String,
}

/// [`Limit`] from (level, value) pairs.
pub fn level_limit(levels: &[(u32, f64)]) -> Result<Limit, String> {
    let mut l: Vec<(f64, f64)> = levels
        .iter()
        .filter(|(_, v)| v.is_finite())
        .map(|&(k, v)| ((-(k as f64)).exp2(), v))
        .collect();
    l.sort_by(|a, b| a.0.total_cmp(&b.0));
    let finest = l.first().ok_or("no level has a finite value")?.1;
    let three = &l[..l.len().min(3)];
    Ok(match estimate::richardson(three) {
        Ok(r) => Limit {
            value: r.extrapolated,
            order: Some(r.order),
            basis: format!(
                "Richardson over the three finest levels (h = 2^−L): order {:.2}{}",
                r.order,
                if credible(r.order) {
                    ""
                } else {
                    ", outside 0.5–4: the levels are not in the asymptotic range and this reference, and the errors against it, are rough"
                }
            ),
        },
        Err(why) => Limit {
            value: finest,
            order: None,
            basis: format!("the finest level's value (no Richardson estimate: {why})"),
        },
    })
}

/// The relative error of `v` against `reference`.
pub fn rel_error(v: f64, reference: f64) -> f64 {
    ((v - reference) / reference).abs()
}

/// The cheapest point whose relative errors of observables `obs` against `refs` are all at
/// most `target`.
pub fn cheapest<'a>(
    pts: &'a [Point],
    obs: &[usize],
    refs: &[f64],
    target: f64,
) -> Option<&'a Point> {
    pts.iter()
        .filter(|p| {
            obs.iter()
                .zip(refs)
                .all(|(&o, &r)| rel_error(p.values[o], r) <= target)
        })
        .min_by(|a, b| a.seconds.total_cmp(&b.seconds))
}

fn log_points(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    pts.iter()
        .filter(|(c, e)| *c > 0.0 && *e > 0.0 && c.is_finite() && e.is_finite())
        .map(|(c, e)| (c.log10(), e.log10()))
        .collect()
}

/// The error-against-seconds curves of one group of points and its Pareto front.
fn error_curves(label: &str, pts: &[(f64, f64)]) -> Vec<Curve> {
    let lp = log_points(pts);
    vec![Curve {
        label: label.to_owned(),
        points: lp,
        markers: true,
    }]
}

fn pareto_curve(label: &str, all: &[(f64, f64)]) -> Curve {
    let lp = log_points(all);
    let front = estimate::pareto(&lp);
    Curve {
        label: format!("Pareto front, {label}"),
        points: front.into_iter().map(|i| lp[i]).collect(),
        markers: false,
    }
}

fn sig(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.5e}")
    } else {
        "–".into()
    }
}

fn pct(x: f64) -> String {
    if !x.is_finite() {
        "–".into()
    } else if x < 1e-4 {
        format!("{:.1e} %", 100.0 * x)
    } else {
        format!("{:.3} %", 100.0 * x)
    }
}

fn orders_line(s: &Sweep) -> String {
    let mut t = String::new();
    for b in &s.bases {
        for g in &b.groups {
            let _ = write!(
                t,
                "\n  - `{}`{}: {}",
                b.key,
                if g.label.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", g.label)
                },
                match &g.richardson {
                    Ok(r) => format!(
                        "order {:.2} over dt (triples finest first: {}), limit {:.6e}",
                        r.order,
                        r.orders
                            .iter()
                            .map(|p| if p.is_finite() {
                                format!("{p:.2}")
                            } else {
                                "–".into()
                            })
                            .collect::<Vec<_>>()
                            .join(", "),
                        r.extrapolated
                    ),
                    Err(why) => format!("no estimate: {why}"),
                }
            );
        }
    }
    t
}

/// The sweep's Richardson limit of observable `o` in the group labelled `label` (the only one
/// when `label` is empty).
fn sweep_limit(s: &Sweep, o: usize, label: &str) -> Option<f64> {
    s.bases[o]
        .groups
        .iter()
        .find(|g| label.is_empty() || g.label.contains(label))
        .and_then(|g| g.richardson.as_ref().ok())
        .filter(|r| credible(r.order))
        .map(|r| r.extrapolated)
}

pub use crate::sweep::estimate::credible;

/// What a sweep's `--target-error` found, as a sentence.
fn target_sentence(s: &Sweep) -> String {
    match s.target {
        Some((_, Some(i))) => {
            let r = &s.rows[i];
            format!(
                "{} ({:.3} s)",
                sweep::describe(&s.knobs, &r.choice),
                r.wall_seconds
            )
        }
        _ => "none of the runs".into(),
    }
}

/// The study (module docs).
pub fn run(out: &Path, opts: &LoadOptions) -> Result<Section, RunError> {
    let host = super::Host::now();
    let t0 = std::time::Instant::now();
    let launcher = Launcher::this_binary(opts)?;
    let write = |path: &Path, source| RunError::Write {
        path: path.to_owned(),
        source,
    };
    let scenes = out.join("scenes");
    std::fs::create_dir_all(&scenes).map_err(|e| write(&scenes, e))?;
    let figures = out.join("figures");
    std::fs::create_dir_all(&figures).map_err(|e| write(&figures, e))?;
    let scene_file = |name: &str, text: &str| -> Result<String, RunError> {
        let p = scenes.join(format!("{name}.ron"));
        write_atomic(&p, text.as_bytes())?;
        Ok(p.display().to_string())
    };

    // 1. sphere393 against dt and integrator, on ESPResSo's mesh, to t = 360.
    let obs393 = ["rate:sphere393.extent_x@40", "objects.0.extent.0"];
    let dts_inertial = "time_step=0.4,0.2,0.1,0.05,0.025";
    // 0.2 is above the overdamped scheme's limit (dt < 2γ/k): the run shows it.
    let dts_overdamped = "time_step=0.2,0.1,0.05,0.025";
    let mut espresso = Vec::new();
    for law in ["ks", "kslin"] {
        let src = crate::SceneSource::find(&format!("espresso/sphere393-{law}"))?
            .with_overrides(&[crate::overrides::Override::parse("stop=steps(900)")
                .map_err(crate::error::SceneError::from)?])?;
        let file = scene_file(&format!("sphere393-{law}"), &src.text)?;
        let dir = out.join(format!("sphere393-{law}-dt"));
        let s = run_sweep(
            &launcher,
            &file,
            &[
                dts_inertial.into(),
                "integrator=langevin(gamma: 0.7, kT: 0.0, seed: 0),verlet(damping: 0.7)".into(),
            ],
            &obs393,
            &dir,
        )?;
        require_usable(STUDY, &s, &dir)?;
        let dir_o = out.join(format!("sphere393-{law}-overdamped"));
        let so = run_sweep(
            &launcher,
            &file,
            &[
                dts_overdamped.into(),
                "integrator=overdamped(gamma: 0.7)".into(),
            ],
            &obs393,
            &dir_o,
        )?;
        require_usable_if(STUDY, &so, &dir_o, |r| {
            so.knobs[0].number(r.choice[0]).is_some_and(|d| d <= 0.1)
        })?;
        espresso.push((law, s, so));
    }

    // 2. The same relaxation on icospheres of levels 2–5.
    let ico_dt = sphere393_dt;
    let ico_ladder = |l: u32| -> Vec<f64> {
        if l >= 5 {
            vec![ico_dt(l)]
        } else {
            vec![ico_dt(l), ico_dt(l) / 2.0]
        }
    };
    let obs_ico = ["rate:sphere.extent_x@40", "objects.0.extent.0"];
    let mut ico = Vec::new();
    for l in 2..=5u32 {
        let file = scene_file(
            &format!("sphere393-icosphere{l}"),
            &sphere393_icosphere_scene(l, ico_dt(l)),
        )?;
        let dir = out.join(format!("sphere393-icosphere{l}"));
        let vary = crate::sweep::knobs::vary_time_step(&ico_ladder(l));
        let s = run_sweep(&launcher, &file, &[vary], &obs_ico, &dir)?;
        require_usable(STUDY, &s, &dir)?;
        ico.push((l, s));
    }

    // 3. The paper's sphere relaxation against dt (level 3) and level.
    let obs_paper = [
        "objects.uniform.mean_quality",
        "objects.uniform.mean_sphere_distance",
        "objects.proportional.mean_quality",
        "objects.proportional.mean_sphere_distance",
    ];
    // Against dt: the scene itself (level 3, to its own stop), without its VTK output.
    let src = crate::SceneSource::find("paper/sphere-3x2x1")?
        .with_overrides(&[crate::overrides::Override::parse("record.vtk=false")
            .map_err(crate::error::SceneError::from)?])?;
    let file = scene_file("paper-sphere-3x2x1", &src.text)?;
    let dir = out.join("paper-sphere-dt");
    let paper_dts = run_sweep(
        &launcher,
        &file,
        &["time_step=0.2,0.1,0.05,0.025,0.0125".into()],
        &obs_paper,
        &dir,
    )?;
    require_usable(STUDY, &paper_dts, &dir)?;
    let paper_ladder = |l: u32| -> Vec<f64> {
        let d = paper_dt(l);
        match l {
            2 | 3 => vec![2.0 * d, d, d / 2.0],
            4 => vec![2.0 * d, d],
            _ => vec![d],
        }
    };
    // The uniform law folds the level-4 mesh (a hinge's normals 150° apart near t = 190, at
    // every dt tried): from level 4 on the data are the proportional law's, and the uniform
    // object runs once on its own at dt_L to show the fold.
    let mut paper = Vec::new();
    let mut folds = Vec::new();
    for l in 2..=5u32 {
        let laws: &[&str] = if l <= 3 {
            &["uniform", "proportional"]
        } else {
            &["proportional"]
        };
        let file = scene_file(
            &format!("paper-sphere-level{l}"),
            &paper_sphere_scene(l, paper_dt(l), laws),
        )?;
        let dir = out.join(format!("paper-sphere-level{l}"));
        let vary = crate::sweep::knobs::vary_time_step(&paper_ladder(l));
        let obs: Vec<&str> = obs_paper
            .iter()
            .copied()
            .filter(|o| laws.iter().any(|law| o.contains(&format!(".{law}."))))
            .collect();
        let s = run_sweep(&launcher, &file, &[vary], &obs, &dir)?;
        require_usable(STUDY, &s, &dir)?;
        paper.push((l, s));
    }
    {
        let l = 4;
        let file = scene_file(
            "paper-sphere-level4-uniform",
            &paper_sphere_scene(l, paper_dt(l), &["uniform"]),
        )?;
        let dir = out.join("paper-sphere-level4-uniform");
        let s = run_sweep(
            &launcher,
            &file,
            &[format!("time_step={:?}", paper_dt(l))],
            &obs_paper[..2],
            &dir,
        )?;
        for r in &s.rows {
            let time = crate::sweep::observe::RunFiles::read(&dir.join(&r.dir))
                .summary
                .and_then(|v| v["time"].as_f64());
            folds.push(format!(
                "level {l}, dt = {}: `{}` at t = {} of {PAPER_LEVEL_TIME} after {:.3} s{}",
                paper_dt(l),
                r.status,
                time.map_or("–".into(), |t| format!("{t}")),
                r.wall_seconds,
                if r.diagnosis.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", r.diagnosis.lines().next().unwrap_or(""))
                }
            ));
        }
    }

    let analysis = analyse(&espresso, &ico, &paper_dts, &paper, &folds, &figures)?;
    let seconds = t0.elapsed().as_secs_f64();
    let markdown = section(&analysis, &host.sentence(seconds));
    write_atomic(
        &out.join("membrane.json"),
        serde_json::to_string_pretty(&analysis.json)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    Ok(Section {
        markdown,
        figures: vec![
            PathBuf::from("membrane-sphere393.svg"),
            PathBuf::from("membrane-sphere393.png"),
            PathBuf::from("membrane-paper.svg"),
            PathBuf::from("membrane-paper.png"),
        ],
        report: analysis.report,
    })
}

/// What [`analyse`] found: the section's text pieces.
pub struct Analysis {
    /// Markdown of the measured parts.
    pub body: String,
    /// The terminal report.
    pub report: String,
    /// The numbers, for `membrane.json`.
    pub json: serde_json::Value,
}

type EspressoSweeps<'a> = [(&'a str, Sweep, Sweep)];

fn analyse(
    espresso: &EspressoSweeps<'_>,
    ico: &[(u32, Sweep)],
    l3: &Sweep,
    paper: &[(u32, Sweep)],
    folds: &[String],
    figures: &Path,
) -> Result<Analysis, RunError> {
    let mut body = String::new();
    let mut report = String::new();
    let mut json = serde_json::Map::new();
    let study_err = |m: String| RunError::Study {
        study: STUDY.into(),
        message: m,
    };

    // --- 1. sphere393 against dt and integrator.
    let _ = writeln!(
        body,
        "### sphere393 against the time step and the integrator\n\n\
         ESPResSo's 393-node mesh (`espresso/sphere393-ks` and `-kslin`, run to t = 360 instead of 180 so that the last row stands in for the asymptote of `rate:`; Langevin γ = 0.7 at kT = 0, node mass 1), the time step varied with `time_step` (the step counts of the stop rule and of `series_every` follow, so every run samples the same times). \
         λ is `rate:sphere393.extent_x@40`, the fitted rate of the x-extent's approach to its end value from t = 40 on (before, the x-extent overshoots through 24 near t = 4 and the inertial schemes ring until about t = 20: with those rows the overdamped fit drifted with dt instead of converging); the final diameter is the x-extent at t = 360 (`objects.0.extent.0`; the rest diameter is 24). \
         Errors are against each integrator's own dt → 0 limit (Richardson over the three smallest dt).\n"
    );
    let _ = writeln!(
        body,
        "| law | integrator | dt | status | wall s | λ | rel. error | final diameter | rel. error |\n|---|---|---|---|---|---|---|---|---|"
    );
    let mut groups393: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    let mut limits = serde_json::Map::new();
    let mut orders = String::new();
    for (law, s, so) in espresso {
        for sw in [s, so] {
            for r in &sw.rows {
                let integrator = sw.knobs[1].values[r.choice[1]].clone();
                let ok = sweep::usable(r);
                let short = integrator.split('(').next().unwrap_or("").to_owned();
                let _ = writeln!(
                    body,
                    "| {law} | `{integrator}` | {} | {} | {:.3} | {} | {} | {} | {} |",
                    sw.knobs[0].values[r.choice[0]],
                    r.status,
                    r.wall_seconds,
                    // A failed run's numbers are its last good state, not a result.
                    sig(if ok { r.values[0] } else { f64::NAN }),
                    pct(if ok { r.rel_errors[0] } else { f64::NAN }),
                    sig(if ok { r.values[1] } else { f64::NAN }),
                    pct(if ok { r.rel_errors[1] } else { f64::NAN })
                );
                // Verlet's points are Langevin's (the table checks it): not drawn twice.
                if short == "verlet" {
                    continue;
                }
                let key = format!("{law}, {short}");
                match groups393.iter_mut().find(|(k, _)| *k == key) {
                    Some((_, v)) => v.push((r.wall_seconds, r.rel_errors[0])),
                    None => groups393.push((key, vec![(r.wall_seconds, r.rel_errors[0])])),
                }
            }
            let _ = write!(
                orders,
                "\n- {law}, sweep `{}`:{}",
                sw.scene,
                orders_line(sw)
            );
            for g in &sw.bases[0].groups {
                if let Ok(r) = &g.richardson {
                    limits.insert(
                        format!("{law} {}", g.label),
                        serde_json::json!({"lambda": r.extrapolated, "order": r.order}),
                    );
                }
            }
        }
    }
    let _ = writeln!(
        body,
        "\nObserved orders (the sweeps' Richardson estimates):{orders}\n"
    );
    // The integrators compared: Langevin at kT = 0 and damped Verlet are the same scheme.
    let mut same = true;
    let mut inertial_vs_overdamped = Vec::new();
    for (law, s, so) in espresso {
        for r in s.rows.iter().filter(|r| r.choice[1] == 0) {
            let twin = s
                .rows
                .iter()
                .find(|q| q.choice[0] == r.choice[0] && q.choice[1] == 1);
            if let Some(q) = twin
                && (q.values[0].to_bits() != r.values[0].to_bits()
                    || q.values[1].to_bits() != r.values[1].to_bits())
            {
                same = false;
            }
        }
        let lang = sweep_limit(s, 0, "langevin");
        let over = sweep_limit(so, 0, "");
        if let (Some(a), Some(b)) = (lang, over) {
            inertial_vs_overdamped.push(format!(
                "{law}: Langevin's limit λ = {a:.6e}, overdamped's {b:.6e} ({:+.2} %)",
                100.0 * (b - a) / a
            ));
        }
    }
    let _ = writeln!(
        body,
        "Langevin at kT = 0 and `verlet(damping: 0.7)` {} at every dt (the same half-step friction). The overdamped model (no inertia) is another model, not another discretisation of the same one: {}; the inertial time m/γ = 1.43 is {} of the relaxation time 1/λ. \
         The overdamped scheme at dt = 0.2: {}; the inertial schemes run at 0.4.\n",
        if same {
            "gave bit-identical λ and diameter"
        } else {
            "did NOT give identical results"
        },
        if inertial_vs_overdamped.is_empty() {
            "no credible limits to compare".to_owned()
        } else {
            inertial_vs_overdamped.join("; ")
        },
        sweep_limit(&espresso[0].1, 0, "langevin").map_or("–".into(), |l| pct(1.43 * l)),
        espresso
            .iter()
            .flat_map(|(law, _, so)| {
                so.rows
                    .iter()
                    .filter(|r| so.knobs[0].values[r.choice[0]] == "0.2")
                    .map(move |r| {
                        format!(
                            "{law} `{}`{}",
                            r.status,
                            r.diagnosis
                                .split(':')
                                .next()
                                .filter(|d| !d.is_empty())
                                .map_or(String::new(), |d| format!(" ({d})"))
                        )
                    })
            })
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mut target_lines = Vec::new();
    for (law, s, so) in espresso {
        target_lines.push(format!(
            "{law}: {} (Langevin/Verlet), {} (overdamped)",
            target_sentence(s),
            target_sentence(so)
        ));
    }
    let _ = writeln!(
        body,
        "Cheapest run within {:.0} % of its own dt → 0 limit on both λ and the diameter (the sweeps' `--target-error`): {}.\n",
        100.0 * TARGET,
        target_lines.join("; ")
    );
    json.insert(
        "sphere393_dt_limits".into(),
        serde_json::Value::Object(limits),
    );

    // --- 2. icosphere levels.
    let mut ico_pts: Vec<Point> = Vec::new();
    for (l, s) in ico {
        ico_pts.extend(points(s, *l));
    }
    let at_dt_l = |pts: &[Point], dt_of: &dyn Fn(u32) -> f64, o: usize| -> Vec<(u32, f64)> {
        pts.iter()
            .filter(|p| (p.dt / dt_of(p.level) - 1.0).abs() < 1e-9)
            .map(|p| (p.level, p.values[o]))
            .collect()
    };
    let lam_limit = level_limit(&at_dt_l(&ico_pts, &sphere393_dt, 0)).map_err(&study_err)?;
    let d_limit = level_limit(&at_dt_l(&ico_pts, &sphere393_dt, 1)).map_err(&study_err)?;
    let _ = writeln!(
        body,
        "### sphere393 against the mesh level\n\n\
         The same relaxation on icospheres of levels 2–5 (162, 642, 2562, 10242 nodes) of radius 12, at the same moduli, with the node mass and friction scaled by the area per node (393/N × the 393-node mesh's 1 and 0.7) and the guard's move limit by the edge length (√(393/N) × 1.55). \
         The time step follows the stiffest mode, bending, whose node stiffness grows as 1/h² while the mass falls as h²: dt_L = 0.2 · 4^(3−L) (0.2 at level 3, where `oif check` predicts 0.40 stable, 0.05 at level 4, predicted 0.103), capped at 0.4 at level 2 (predicted 0.51, the guard's limit); each level also at dt_L/2 but level 5, run once at 0.0125 (its dt_L/2 run would take about two minutes alone). \
         The reference is the continuum: {} of the runs at dt_L (a joint refinement, dt ∝ h²), λ∞ = {:.6e}, diameter {:.6e} ({}).\n",
        lam_limit.basis, lam_limit.value, d_limit.value, d_limit.basis
    );
    let _ = writeln!(
        body,
        "| level | nodes | dt | wall s | λ | rel. error | final diameter | rel. error |\n|---|---|---|---|---|---|---|---|"
    );
    for p in &ico_pts {
        let _ = writeln!(
            body,
            "| {} | {} | {} | {:.3} | {} | {} | {} | {} |",
            p.level,
            icosphere_nodes(p.level),
            p.dt,
            p.seconds,
            sig(p.values[0]),
            pct(rel_error(p.values[0], lam_limit.value)),
            sig(p.values[1]),
            pct(rel_error(p.values[1], d_limit.value))
        );
    }
    let ico_best = cheapest(&ico_pts, &[0, 1], &[lam_limit.value, d_limit.value], TARGET);
    let esp_vs = espresso
        .iter()
        .find(|(l, _, _)| *l == "ks")
        .and_then(|(_, s, _)| sweep_limit(s, 0, "langevin"));
    let _ = writeln!(
        body,
        "\nCheapest run within {:.0} % of the continuum λ and diameter: {}. ESPResSo's 393-node mesh (between levels 2 and 3 in node count) relaxes at λ = {} in the dt → 0 limit (ks), {} from λ∞.\n",
        100.0 * TARGET,
        match ico_best {
            Some(p) => format!("level {} at dt = {} ({:.3} s)", p.level, p.dt, p.seconds),
            None => "none of the runs".into(),
        },
        esp_vs.map_or("–".into(), sig),
        esp_vs.map_or("–".into(), |v| pct(rel_error(v, lam_limit.value)))
    );
    json.insert(
        "icosphere_limit".into(),
        serde_json::json!({"lambda": lam_limit.value, "lambda_order": lam_limit.order, "diameter": d_limit.value, "diameter_order": d_limit.order}),
    );

    // Figure 1: λ's relative error against wall seconds.
    let mut curves = Vec::new();
    for (k, v) in &groups393 {
        curves.extend(error_curves(
            &format!("393 mesh, {k} (vs its dt→0 limit)"),
            v,
        ));
    }
    let ico_err: Vec<(f64, f64)> = ico_pts
        .iter()
        .map(|p| (p.seconds, rel_error(p.values[0], lam_limit.value)))
        .collect();
    curves.extend(error_curves(
        "icosphere L2–L5, ks (vs the continuum)",
        &ico_err,
    ));
    curves.push(pareto_curve("icosphere runs", &ico_err));
    plot::write(
        &figures.join("membrane-sphere393"),
        &Figure {
            title: "sphere393 relaxation: relative error of λ against cost",
            x_label: "log10 wall seconds per run",
            y_label: "log10 relative error of λ",
            curves,
        },
    )?;
    let _ = writeln!(
        body,
        "![sphere393: relative error of λ against wall seconds](figures/membrane-sphere393.svg)\n\n\
         (Every run a marker, log₁₀ axes; the 393-mesh runs' errors are against their own dt → 0 limit (the time error alone), the icosphere runs' against the continuum (mesh and time error); the line is the Pareto front of the icosphere runs: no other is cheaper and closer to the continuum.)\n"
    );

    // --- 3. The paper's sphere.
    let keys = [
        "objects.uniform.mean_quality",
        "objects.uniform.mean_sphere_distance",
        "objects.proportional.mean_quality",
        "objects.proportional.mean_sphere_distance",
    ];
    let mut paper_pts: Vec<Point> = Vec::new();
    for (l, s) in paper {
        // Onto the four observables (a sweep of one law has NaN for the other's).
        for mut p in points(s, *l) {
            p.values = keys
                .iter()
                .map(|k| {
                    s.observables
                        .iter()
                        .position(|o| o.key == *k)
                        .map_or(f64::NAN, |i| p.values[i])
                })
                .collect();
            paper_pts.push(p);
        }
    }
    let names = [
        "uniform mean Q_T",
        "uniform mean sphere distance",
        "proportional mean Q_T",
        "proportional mean sphere distance",
    ];
    let mut plimits = Vec::new();
    for o in 0..names.len() {
        let lv = at_dt_l(&paper_pts, &paper_dt, o);
        let finite = lv.iter().filter(|(_, v)| v.is_finite()).count();
        plimits.push(if finite >= 3 {
            level_limit(&lv).map_err(&study_err)?
        } else {
            Limit {
                value: f64::NAN,
                order: None,
                basis: format!("none: {finite} level(s) only"),
            }
        });
    }
    let _ = writeln!(
        body,
        "### The paper's sphere relaxation against dt and the mesh level\n\n\
         `paper/sphere-3x2x1` (the unit sphere deformed 3×2×1, local area alone, the uniform and the proportional law side by side; overdamped, γ = 1), without its VTK output, observing each object's final mean Q_T and mean sphere distance. \
         Against dt: the scene itself at level 3 to its own stop, max |F| < 10⁻⁶ or t = 2000 (`time_step` keeps t = 2000: 40000 steps of 0.05; it never converges to 10⁻⁶ before, the proportional law's shape keeps creeping), dt = 0.2 … 0.0125 (`oif check` predicts 0.30 stable). \
         Against the level: the same two objects on levels 2–5 with the friction scaled by the area per node (γ = 642/N), so that the long-wavelength modes, which relax at a rate ∝ (area per node)/γ, run at the same speed at every level; the final state of an overdamped relaxation does not depend on γ, but where a run stands at a given t does, and this one never reaches its end. The stable dt scales with γ: dt_L = 0.05 · 4^(3−L). These runs stop at t = {PAPER_LEVEL_TIME} (level 5 to t = 2000 would take about 20 minutes at dt = 0.003125); level 2 and 3 at 2dt_L, dt_L and dt_L/2, level 4 at 2dt_L and dt_L, level 5 at dt_L only (about a minute). \
         The uniform law folds the level-4 mesh near t = 190 whatever the time step (0.025, 0.0125 and 0.00625 tried while setting the study up: a hinge's triangles 150° apart, the run check `mesh_degenerate`), so from level 4 on only the proportional object runs, and the uniform one runs once alone to show it: {}.\n",
        if folds.is_empty() {
            "not run".to_owned()
        } else {
            folds.join("; ")
        }
    );
    let _ = writeln!(
        body,
        "Against dt at level 3 (errors against the sweep's dt → 0 limit):\n\n| dt | wall s | {} |\n|---|---|{}",
        names
            .iter()
            .map(|n| format!("{n} | rel. error"))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|---|".repeat(names.len())
    );
    for r in &l3.rows {
        let mut f = vec![
            l3.knobs[0].values[r.choice[0]].clone(),
            format!("{:.3}", r.wall_seconds),
        ];
        for o in 0..names.len() {
            f.push(sig(r.values[o]));
            f.push(pct(r.rel_errors[o]));
        }
        let _ = writeln!(body, "| {} |", f.join(" | "));
    }
    let _ = writeln!(
        body,
        "\nObserved orders over dt at level 3:{}\n\nCheapest level-3 run within {:.0} % of the dt → 0 limit on all four: {}.\n",
        orders_line(l3),
        100.0 * TARGET,
        target_sentence(l3)
    );
    let _ = writeln!(
        body,
        "Against the level (errors against the continuum: {}):\n",
        names
            .iter()
            .zip(&plimits)
            .map(|(n, l)| format!("{n} {} ({})", sig(l.value), l.basis))
            .collect::<Vec<_>>()
            .join("; ")
    );
    let _ = writeln!(
        body,
        "| level | nodes | dt | wall s | {} |\n|---|---|---|---|{}",
        names
            .iter()
            .map(|n| format!("{n} | rel. error"))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|---|".repeat(names.len())
    );
    for p in &paper_pts {
        let mut f = vec![
            p.level.to_string(),
            icosphere_nodes(p.level).to_string(),
            format!("{:.6}", p.dt),
            format!("{:.3}", p.seconds),
        ];
        for (o, lim) in plimits.iter().enumerate() {
            f.push(sig(p.values[o]));
            f.push(pct(rel_error(p.values[o], lim.value)));
        }
        let _ = writeln!(body, "| {} |", f.join(" | "));
    }
    let refs: Vec<f64> = plimits.iter().map(|l| l.value).collect();
    let mut best_lines = Vec::new();
    for (k, n) in names.iter().enumerate() {
        best_lines.push(format!(
            "{n}: {}",
            match cheapest(&paper_pts, &[k], &refs[k..=k], TARGET) {
                Some(p) => format!("level {} at dt = {} ({:.3} s)", p.level, p.dt, p.seconds),
                None => "none".into(),
            }
        ));
    }
    // All the observables that have a reference at once.
    let with_ref: Vec<usize> = (0..refs.len()).filter(|&o| refs[o].is_finite()).collect();
    let all = cheapest(
        &paper_pts,
        &with_ref,
        &with_ref.iter().map(|&o| refs[o]).collect::<Vec<_>>(),
        TARGET,
    );
    let _ = writeln!(
        body,
        "\nCheapest run within {:.0} % of the continuum: {}; on all of those with a reference at once ({}): {}.\n",
        100.0 * TARGET,
        best_lines.join("; "),
        with_ref
            .iter()
            .map(|&o| names[o])
            .collect::<Vec<_>>()
            .join(", "),
        match all {
            Some(p) => format!("level {} at dt = {} ({:.3} s)", p.level, p.dt, p.seconds),
            None => "none of the runs".into(),
        }
    );
    json.insert(
        "paper_limits".into(),
        serde_json::json!(
            names
                .iter()
                .zip(&plimits)
                .map(|(n, l)| serde_json::json!({"observable": n, "value": l.value, "order": l.order}))
                .collect::<Vec<_>>()
        ),
    );
    // Figure 2: the paper's observables' errors against seconds (levels and dt together).
    // The proportional law across levels against the continuum, each with its front; the
    // uniform law (no continuum reference: it folds the finer meshes) at level 3 against its
    // dt → 0 limit.
    let mut curves = Vec::new();
    for o in [2, 3] {
        let pts: Vec<(f64, f64)> = paper_pts
            .iter()
            .map(|p| (p.seconds, rel_error(p.values[o], refs[o])))
            .collect();
        curves.extend(error_curves(
            &format!("{}, L2–L5 (vs the continuum)", names[o]),
            &pts,
        ));
        curves.push(pareto_curve(names[o], &pts));
    }
    for o in [0, 1] {
        let pts: Vec<(f64, f64)> = l3
            .rows
            .iter()
            .filter(|r| sweep::usable(r))
            .map(|r| (r.wall_seconds, r.rel_errors[o]))
            .collect();
        curves.extend(error_curves(
            &format!("{}, L3 to t = 2000 (vs its dt→0 limit)", names[o]),
            &pts,
        ));
    }
    plot::write(
        &figures.join("membrane-paper"),
        &Figure {
            title: "paper sphere 3x2x1: relative error against cost",
            x_label: "log10 wall seconds per run",
            y_label: "log10 relative error",
            curves,
        },
    )?;
    let _ = writeln!(
        body,
        "![paper sphere: relative errors against wall seconds](figures/membrane-paper.svg)\n\n\
         (log₁₀ axes. The proportional law's runs of every level and dt, errors against the level → ∞ reference, each observable with its Pareto front; the uniform law's level-3 runs to t = 2000 against their dt → 0 limit, the time error alone: it has no continuum reference here.)\n"
    );
    let _ = writeln!(
        report,
        "sphere393: λ∞ = {:.6e} ({}); paper sphere: {}",
        lam_limit.value,
        lam_limit.basis,
        names
            .iter()
            .zip(&plimits)
            .map(|(n, l)| format!("{n} → {}", sig(l.value)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(Analysis {
        body,
        report,
        json: serde_json::Value::Object(json),
    })
}

/// The section's Markdown.
fn section(a: &Analysis, host: &str) -> String {
    format!(
        "## Membrane: sphere393 and the paper's sphere against dt, integrator and mesh\n\n\
         `oif study accuracy/membrane --out out/accuracy-membrane --docs docs/ACCURACY.md` (issue 12, study 2). \
         This section was {host}. Every run is a sweep member run one at a time (`--jobs 1`), wall seconds from its start to its exit.\n\n\
         ### The same continuum at every mesh level\n\n\
         MODEL.md's moduli are per element, but each one's continuum modulus does not depend on the edge length h: \
         a spring network with `stretching` (force k ΔL on an edge) has the 2-D shear modulus G_s = √3 (ks + kslin)/4 and the area modulus K_A = √3 (ks + kslin)/2 + kal/2 (MODEL.md, `tests/tests/membrane_moduli.rs`), force per length like ks itself, with no h; \
         a hinge's ½ kb Δθ² on a surface bent to curvature 1/R has Δθ ∝ h/R over ∝ 1/h² hinges per area, an energy density ∝ kb/R², so the bending rigidity is a fixed multiple of kb; \
         `local_area_proportional` gives the energy density kal φ(τ) (energy k_al S0 φ per triangle over S0); the global area and volume laws are of the whole object. \
         So the moduli stay as written at every level. What is per node and does scale is the node's mass and friction: a node stands for the area A/N, and the same continuum (mass and friction per area) needs m and γ ∝ 1/N, here 393/N times the 393-node mesh's values (the paper's sphere: 642/N times level 3's γ = 1). \
         Without it the rate of a smooth mode falls as 1/N (4× per level), as the test `accuracy::membrane::tests::the_relaxation_rate_of_a_smooth_mode_is_the_same_at_every_level` checks: it computes −Σ F·u / (γ Σ |u|²) for the ellipsoidal mode u = ε (x, 0, −z) on levels 2, 3 and 4 and requires it converge with the scaled γ and fall about 4× per level without. \
         The price: with m ∝ h² a node's stiffness from bending grows as 1/h², so the stable dt falls as h² and the cost of a relaxation grows as N², 16× per level.\n\n{}",
        a.body
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::{ErrorBasis, Row, knobs::Knob, observe::Observable};

    #[test]
    fn per_node_scaling_keeps_the_amount_per_area() {
        assert_eq!(icosphere_nodes(3), 642);
        assert_eq!(icosphere_nodes(5), 10242);
        let n = icosphere_nodes(4);
        // γ per node × nodes = γ per area × area: the same at every level.
        let total = |n: usize| per_node(0.7, SPHERE393_NODES, n) * n as f64;
        assert!((total(n) - total(SPHERE393_NODES)).abs() < 1e-12);
        assert!((per_node(1.0, 642, 162) - 642.0 / 162.0).abs() < 1e-15);
    }

    /// −Σ F·u / (γ Σ|u|²) of the ellipsoidal mode u = ε (x, 0, −z) about the centre, on the
    /// sphere393 icosphere of `level` with node friction `gamma`: the decay rate that mode's
    /// linearised overdamped dynamics has (its Rayleigh quotient).
    fn mode_rate(level: u32, gamma: f64) -> f64 {
        // The rest shape undeformed: the same scene with its deformation removed.
        let text = sphere393_icosphere_scene(level, 0.01).replace(
            "deform: [scale(factors: (1.5, 1.5, 1.5), about: centroid), scale(factors: (0.96, 1.05, 1.02), about: origin)], ",
            "",
        );
        let src = crate::SceneSource::from_text("t", text);
        let mut scene = crate::load(&src, &LoadOptions::default()).unwrap();
        let rest = scene.sim.objects()[0].rest.positions.clone();
        let c = rest.iter().sum::<oif_core::Vec3>() / rest.len() as f64;
        let eps = 1e-4;
        let u: Vec<oif_core::Vec3> = rest
            .iter()
            .map(|x| {
                let d = x - c;
                oif_core::Vec3::new(d.x, 0.0, -d.z) * eps
            })
            .collect();
        let x: Vec<oif_core::Vec3> = rest.iter().zip(&u).map(|(a, b)| a + b).collect();
        let v = vec![oif_core::Vec3::zeros(); x.len()];
        let mut f = vec![oif_core::Vec3::zeros(); x.len()];
        scene.sim.object_forces(0, &x, &v, None, &mut f).unwrap();
        let fu: f64 = f.iter().zip(&u).map(|(f, u)| f.dot(u)).sum();
        let uu: f64 = u.iter().map(|u| u.norm_squared()).sum();
        -fu / (gamma * uu)
    }

    #[test]
    fn the_relaxation_rate_of_a_smooth_mode_is_the_same_at_every_level() {
        let scaled: Vec<f64> = (2..=4)
            .map(|l| mode_rate(l, per_node(0.7, SPHERE393_NODES, icosphere_nodes(l))))
            .collect();
        assert!(scaled.iter().all(|q| *q > 0.0), "{scaled:?}");
        // Converging: the change from 3 to 4 smaller than from 2 to 3, and within 5 %.
        let (d1, d2) = ((scaled[1] - scaled[0]).abs(), (scaled[2] - scaled[1]).abs());
        assert!(d2 < d1, "{scaled:?}");
        assert!(d2 / scaled[2] < 0.05, "{scaled:?}");
        // Unscaled friction: the rate falls about 4× per level.
        let plain: Vec<f64> = (2..=4).map(|l| mode_rate(l, 0.7)).collect();
        for w in plain.windows(2) {
            let ratio = w[0] / w[1];
            assert!((3.5..4.5).contains(&ratio), "{plain:?}");
        }
    }

    #[test]
    fn the_continuum_limit_of_a_second_order_sequence_is_found() {
        // v(L) = 2 + 3 h², h = 2^−L.
        let lv: Vec<(u32, f64)> = (2..=5)
            .map(|l| (l, 2.0 + 3.0 * (-(l as f64)).exp2().powi(2)))
            .collect();
        let lim = level_limit(&lv).unwrap();
        assert!((lim.value - 2.0).abs() < 1e-12, "{lim:?}");
        assert!((lim.order.unwrap() - 2.0).abs() < 1e-9);
        // Oscillating: the finest value stands, with the reason.
        let osc = [(2, 1.0), (3, 1.2), (4, 1.1), (5, 1.15)];
        let lim = level_limit(&osc).unwrap();
        assert_eq!(lim.value, 1.15);
        assert!(
            lim.order.is_none() && lim.basis.contains("finest"),
            "{lim:?}"
        );
        assert!(level_limit(&[(2, f64::NAN)]).is_err());
    }

    #[test]
    fn the_cheapest_point_meets_every_target() {
        let p = |level, seconds, a, b| Point {
            level,
            dt: 0.1,
            seconds,
            values: vec![a, b],
        };
        let pts = [
            p(2, 0.1, 1.05, 2.0),
            p(3, 0.5, 1.005, 2.03),
            p(4, 2.0, 1.001, 2.001),
            p(5, 9.0, 1.0, 2.0),
        ];
        assert_eq!(cheapest(&pts, &[0], &[1.0], 0.01).unwrap().level, 3);
        assert_eq!(cheapest(&pts, &[0, 1], &[1.0, 2.0], 0.01).unwrap().level, 4);
        assert!(cheapest(&pts, &[0], &[1.0], 1e-6).unwrap().level == 5);
        assert!(cheapest(&pts[..2], &[0], &[1.0], 1e-6).is_none());
    }

    fn synthetic(statuses: &[&str]) -> Sweep {
        let knob = Knob::parse("time_step=0.4,0.2,0.1").unwrap();
        let rows = statuses
            .iter()
            .enumerate()
            .map(|(i, st)| Row {
                choice: vec![i],
                dir: format!("runs/{i:03}"),
                status: (*st).to_owned(),
                diagnosis: if *st == "unstable" {
                    "blow_up: node 3 moved 2.0 in one step".into()
                } else {
                    String::new()
                },
                exit_code: Some(if *st == "unstable" { 3 } else { 0 }),
                wall_seconds: 0.1 * (i + 1) as f64,
                run_seconds: None,
                predicted_seconds: None,
                peak_rss_bytes: None,
                effect_seconds: Vec::new(),
                values: vec![0.03 + 0.001 * i as f64],
                errors: vec![f64::NAN],
                rel_errors: vec![f64::NAN],
            })
            .collect();
        Sweep {
            scene: "s".into(),
            set: Vec::new(),
            knobs: vec![knob],
            observables: vec![Observable::parse("rate:x").unwrap()],
            rows,
            bases: vec![ErrorBasis {
                key: "rate:x".into(),
                basis: String::new(),
                ladder: None,
                groups: Vec::new(),
            }],
            jobs: 1,
            target: None,
        }
    }

    #[test]
    fn a_failed_member_is_a_typed_error_naming_it() {
        let ok = synthetic(&["done", "done", "converged"]);
        assert!(require_usable(STUDY, &ok, Path::new("/o")).is_ok());
        assert_eq!(points(&ok, 3).len(), 3);
        assert_eq!(points(&ok, 3)[2].dt, 0.1);
        let bad = synthetic(&["done", "unstable", "done"]);
        match require_usable(STUDY, &bad, Path::new("/o")) {
            Err(RunError::Study { study, message }) => {
                assert_eq!(study, STUDY);
                assert!(message.contains("runs/001"), "{message}");
                assert!(message.contains("time_step=0.2"), "{message}");
                assert!(message.contains("`unstable`: blow_up"), "{message}");
                assert!(message.contains("hint:"), "{message}");
            }
            other => panic!("expected a study error, got {other:?}"),
        }
        // The unusable member is not a point.
        assert_eq!(points(&bad, 3).len(), 2);
    }
}
