//! `oif sweep SCENE --vary PATH=V1,V2,… --observe KEY --out DIR`: a scene run for every
//! combination of the knobs' values, each run's observables, cost and errors side by side
//! (`docs/ACCURACY.md`, "The sweep tool").
//!
//! - [`knobs`]: `--vary`, the values as `--set` overrides, the derived knobs
//!   `fluid.resolution` and `mesh.level`, and the spacing each value stands for;
//! - [`observe`]: `--observe`, a `summary.json` number, a `series.csv` column's last value or
//!   its fitted rate;
//! - [`member`]: each combination runs as a child process of the same binary, so a failing
//!   run is a row with its status and diagnosis; its wall time, per-effect seconds and peak
//!   memory are recorded;
//! - [`estimate`]: the error against `--exact KEY=V`, or against Richardson's extrapolation
//!   over ≥ 3 levels of one knob in geometric ratio, the observed order, the Pareto front;
//! - [`report`]: `sweep.csv`, `sweep.md` and the plots of error against seconds.
//!
//! Before the members, every value is applied to the scene's text and parsed (a bad path or
//! value is exit status 2 naming the knob), and the first combination that builds runs one
//! step (`preflight/`, removed afterwards) so that an `--observe` key that the run does not
//! write is exit status 2 with the keys it does, before the sweep spends its time.

pub mod estimate;
pub mod knobs;
pub mod member;
pub mod observe;
pub mod report;

use crate::run_error::RunError;
use crate::scene::SceneSource;
use knobs::Knob;
use member::{Finished, Launcher};
use observe::{Missing, Observable, RunFiles};
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What to sweep.
#[derive(Debug, Clone)]
pub struct Options {
    /// Scene file or built-in name.
    pub scene: String,
    /// `--set PATH=VALUE`: changes of the scene every member shares, applied before the knobs
    /// (a knob on the same path wins).
    pub set: Vec<String>,
    /// `--vary PATH=V1,V2,…`.
    pub vary: Vec<String>,
    /// `--observe KEY`.
    pub observe: Vec<String>,
    /// `--exact KEY=V`.
    pub exact: Vec<String>,
    /// Output folder.
    pub out: PathBuf,
    /// `--target-error E` (relative).
    pub target_error: Option<f64>,
    /// Members run at once (1: serial, clean timings).
    pub jobs: usize,
    /// `--steps N` for every member.
    pub steps: Option<u64>,
    /// How members are started.
    pub launcher: Launcher,
}

/// One member: its knob values, how it ended, what it measured.
#[derive(Debug, Clone)]
pub struct Row {
    /// The index of each knob's value.
    pub choice: Vec<usize>,
    /// The member's folder, relative to the sweep's.
    pub dir: String,
    /// `done`, `converged`, `unstable`, `interrupted` (from `summary.json`), `invalid` (exit
    /// status 2 before running) or `failed`.
    pub status: String,
    /// What went wrong, if anything.
    pub diagnosis: String,
    /// The child's exit status.
    pub exit_code: Option<i32>,
    /// Wall seconds, spawn to exit.
    pub wall_seconds: f64,
    /// `summary.json`'s `wall_seconds`: the step loop and the outputs.
    pub run_seconds: Option<f64>,
    /// The run time `oif check` predicts for the member ([`crate::predict::predict_run`]: the
    /// steps, run checks and outputs; the set-up not included), to set beside `run_seconds`.
    pub predicted_seconds: Option<f64>,
    /// Peak resident memory in bytes.
    pub peak_rss_bytes: Option<u64>,
    /// `summary.json`'s `effect_seconds`.
    pub effect_seconds: Vec<(String, f64)>,
    /// Each observable's value (NaN when the run gave none).
    pub values: Vec<f64>,
    /// Each observable's absolute error (NaN when there is no reference).
    pub errors: Vec<f64>,
    /// Each observable's relative error.
    pub rel_errors: Vec<f64>,
}

/// How the errors of one observable were taken.
#[derive(Debug, Clone)]
pub struct ErrorBasis {
    /// The observable.
    pub key: String,
    /// `exact value V`, `Richardson extrapolation over KNOB`, or why there are no errors.
    pub basis: String,
    /// The knob the orders are measured along, if one has ≥ 3 values in geometric ratio.
    pub ladder: Option<String>,
    /// One entry per combination of the other knobs' values.
    pub groups: Vec<Group>,
}

/// The convergence along the ladder knob of the runs that share the other knobs' values.
#[derive(Debug, Clone)]
pub struct Group {
    /// The other knobs' values, `fluid.collision=bgk` (empty with one knob).
    pub label: String,
    /// Richardson's estimate from the values, or why there is none.
    pub richardson: Result<estimate::Richardson, String>,
    /// With an exact value: the observed orders of the errors between successive levels,
    /// finest first.
    pub pair_orders: Vec<f64>,
}

impl Group {
    /// One line: the orders found.
    pub fn describe(&self, ladder: &str) -> String {
        let mut t = match &self.richardson {
            Ok(r) => format!(
                "Richardson over {ladder}: order {:.3}, extrapolated {:.10e}, ratio {} (successive triples, finest first: {})",
                r.order,
                r.extrapolated,
                r.ratio,
                fmt_list(&r.orders)
            ),
            Err(why) => format!("Richardson over {ladder}: no estimate: {why}"),
        };
        if !self.pair_orders.is_empty() {
            t.push_str(&format!(
                "; order of the error against the exact value between successive levels, finest first: {}",
                fmt_list(&self.pair_orders)
            ));
        }
        if self.label.is_empty() {
            t
        } else {
            format!("{}: {t}", self.label)
        }
    }
}

/// What a sweep measured.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The scene's name.
    pub scene: String,
    /// The `--set` changes every member shares.
    pub set: Vec<String>,
    /// The knobs.
    pub knobs: Vec<Knob>,
    /// The observables.
    pub observables: Vec<Observable>,
    /// The members, in the order run.
    pub rows: Vec<Row>,
    /// How each observable's errors were taken.
    pub bases: Vec<ErrorBasis>,
    /// Members run at once.
    pub jobs: usize,
    /// `--target-error` and the cheapest member meeting it.
    pub target: Option<(f64, Option<usize>)>,
}

fn usage(m: impl Into<String>) -> RunError {
    RunError::Usage(m.into())
}

/// Every combination of `sizes`, the last knob fastest.
fn combinations(sizes: &[usize]) -> Vec<Vec<usize>> {
    let mut out = vec![vec![]];
    for &n in sizes {
        out = out
            .into_iter()
            .flat_map(|c| {
                (0..n).map(move |k| {
                    let mut c = c.clone();
                    c.push(k);
                    c
                })
            })
            .collect();
    }
    out
}

/// Runs the sweep and writes its outputs into `opts.out`.
pub fn run(opts: &Options) -> Result<Sweep, RunError> {
    if opts.vary.is_empty() {
        return Err(usage("oif sweep needs at least one --vary PATH=V1,V2,…"));
    }
    if opts.observe.is_empty() {
        return Err(usage("oif sweep needs at least one --observe KEY"));
    }
    if opts.jobs == 0 {
        return Err(usage("--jobs must be ≥ 1"));
    }
    if let Some(e) = opts.target_error
        && !(e > 0.0 && e.is_finite())
    {
        return Err(usage(format!("--target-error must be > 0, found {e}")));
    }
    let knobs = opts
        .vary
        .iter()
        .map(|v| Knob::parse(v).map_err(|e| usage(e.0)))
        .collect::<Result<Vec<_>, _>>()?;
    for (i, k) in knobs.iter().enumerate() {
        if knobs[..i].iter().any(|o| o.name == k.name) {
            return Err(usage(format!("--vary {}: given twice", k.name)));
        }
    }
    let observables = opts
        .observe
        .iter()
        .map(|k| Observable::parse(k).map_err(usage))
        .collect::<Result<Vec<_>, _>>()?;
    let mut exact = vec![None; observables.len()];
    for e in &opts.exact {
        let (k, v) = e
            .split_once('=')
            .ok_or_else(|| usage(format!("--exact {e}: expected KEY=VALUE")))?;
        let i = observables
            .iter()
            .position(|o| o.key == k.trim())
            .ok_or_else(|| {
                usage(format!(
                    "--exact {e}: `{}` is not observed; observed: {}",
                    k.trim(),
                    opts.observe.join(", ")
                ))
            })?;
        let v: f64 = v
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| usage(format!("--exact {e}: `{}` is not a number", v.trim())))?;
        exact[i] = Some(v);
    }
    let base = opts
        .set
        .iter()
        .map(|a| crate::overrides::Override::parse(a))
        .collect::<Result<Vec<_>, _>>()
        .map_err(crate::SceneError::from)?;
    let src = SceneSource::find(&opts.scene)?.with_overrides(&base)?;
    // Every value alone, then every combination, applied and parsed: a bad path or value
    // names its knob before anything runs.
    for k in &knobs {
        for (j, v) in k.values.iter().enumerate() {
            let ov = k.overrides(&src, j).map_err(|e| usage(e.0))?;
            src.with_overrides(&ov)
                .and_then(|s| s.parse().map(drop))
                .map_err(|e| usage(format!("--vary {}={v}: {e}", k.name)))?;
        }
    }
    let combos = combinations(&knobs.iter().map(|k| k.values.len()).collect::<Vec<_>>());
    let mut sets = Vec::with_capacity(combos.len());
    for c in &combos {
        let mut ov = base.clone();
        for (k, &j) in knobs.iter().zip(c) {
            ov.extend(k.overrides(&src, j).map_err(|e| usage(e.0))?);
        }
        let label = describe(&knobs, c);
        src.with_overrides(&ov)
            .and_then(|s| s.parse().map(drop))
            .map_err(|e| usage(format!("--vary {label}: {e}")))?;
        sets.push(ov);
    }
    let write = |path: &std::path::Path, source| RunError::Write {
        path: path.to_owned(),
        source,
    };
    std::fs::create_dir_all(&opts.out).map_err(|e| write(&opts.out, e))?;
    preflight(opts, &sets, &observables)?;
    let runs = opts.out.join("runs");
    if runs.exists() {
        std::fs::remove_dir_all(&runs).map_err(|e| write(&runs, e))?;
    }
    let width = combos.len().to_string().len().max(3);
    let finished: Mutex<Vec<Option<Finished>>> = Mutex::new(vec![None; combos.len()]);
    let next = AtomicUsize::new(0);
    let failure: Mutex<Option<RunError>> = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..opts.jobs.min(combos.len()) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= combos.len() {
                        break;
                    }
                    let dir = runs.join(format!("{i:0width$}"));
                    eprintln!(
                        "sweep {}: run {}/{}: {}",
                        src.name,
                        i + 1,
                        combos.len(),
                        describe(&knobs, &combos[i])
                    );
                    match opts.launcher.run(&opts.scene, &sets[i], &dir, opts.steps) {
                        Ok(f) => finished.lock().unwrap_or_else(|p| p.into_inner())[i] = Some(f),
                        Err(e) => {
                            *failure.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
                            next.store(combos.len(), Ordering::Relaxed);
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = failure.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    let finished = finished.into_inner().unwrap_or_else(|p| p.into_inner());
    let mut rows = Vec::with_capacity(combos.len());
    for (i, (c, f)) in combos.iter().zip(finished).enumerate() {
        let f = f.unwrap_or_default();
        let dir = format!("runs/{i:0width$}");
        let files = RunFiles::read(&opts.out.join(&dir));
        rows.push(row(c.clone(), dir, &f, &files, &observables));
    }
    let bases = errors(&knobs, &observables, &exact, &mut rows);
    let target = opts.target_error.map(|e| (e, cheapest(&rows, e)));
    let sweep = Sweep {
        scene: src.name.clone(),
        set: opts.set.clone(),
        knobs,
        observables,
        rows,
        bases,
        jobs: opts.jobs,
        target,
    };
    report::write(&sweep, &opts.out)?;
    Ok(sweep)
}

/// `dt=0.01, fluid.resolution=2`.
pub fn describe(knobs: &[Knob], choice: &[usize]) -> String {
    knobs
        .iter()
        .zip(choice)
        .map(|(k, &j)| format!("{}={}", k.name, k.values[j]))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Runs the first combination that builds for one step and checks that every observable's
/// key exists in what it wrote (a combination that does not build is tried no further: its
/// member will be an `invalid` row).
fn preflight(
    opts: &Options,
    sets: &[Vec<crate::overrides::Override>],
    observables: &[Observable],
) -> Result<(), RunError> {
    let dir = opts.out.join("preflight");
    let mut bad = None;
    for set in sets {
        let f = opts.launcher.run(&opts.scene, set, &dir, Some(1))?;
        let files = RunFiles::read(&dir);
        std::fs::remove_dir_all(&dir).ok();
        if f.exit_code == Some(2) {
            continue;
        }
        for o in observables {
            if let Err(Missing::NoKey(valid)) = o.read(&files) {
                bad = Some(usage(format!(
                    "--observe {o}: the runs of `{}` do not write it; valid: {}",
                    opts.scene,
                    o.valid_keys(&valid).join(", ")
                )));
                break;
            }
        }
        break;
    }
    bad.map_or(Ok(()), Err)
}

fn row(
    choice: Vec<usize>,
    dir: String,
    f: &Finished,
    files: &RunFiles,
    observables: &[Observable],
) -> Row {
    let s = files.summary.as_ref();
    let status = match (s.and_then(|s| s["status"].as_str()), f.exit_code) {
        (Some(st), _) => st.to_owned(),
        (None, Some(2)) => "invalid".to_owned(),
        _ => "failed".to_owned(),
    };
    let diagnosis = s
        .and_then(|s| {
            let d = &s["diagnosis"];
            d["kind"]
                .as_str()
                .map(|k| format!("{k}: {}", d["detail"].as_str().unwrap_or("")))
        })
        .or_else(|| f.error.clone())
        .unwrap_or_default();
    let effect_seconds = s
        .and_then(|s| s["effect_seconds"].as_object())
        .map(|m| {
            m.iter()
                .filter_map(|(k, v)| Some((k.clone(), v.as_f64()?)))
                .collect()
        })
        .unwrap_or_default();
    let n = observables.len();
    Row {
        choice,
        dir,
        status,
        diagnosis,
        exit_code: f.exit_code,
        wall_seconds: f.wall_seconds,
        run_seconds: s.and_then(|s| s["wall_seconds"].as_f64()),
        predicted_seconds: f.predicted_seconds,
        peak_rss_bytes: f.peak_rss_bytes,
        effect_seconds,
        values: observables
            .iter()
            .map(|o| o.read(files).unwrap_or(f64::NAN))
            .collect(),
        errors: vec![f64::NAN; n],
        rel_errors: vec![f64::NAN; n],
    }
}

/// Whether a row's numbers can be used: the run ended as its stop rule says.
pub fn usable(r: &Row) -> bool {
    matches!(r.status.as_str(), "done" | "converged")
}

/// Fills the rows' errors and says how each observable's were taken (module docs of
/// [`estimate`]).
fn errors(
    knobs: &[Knob],
    observables: &[Observable],
    exact: &[Option<f64>],
    rows: &mut [Row],
) -> Vec<ErrorBasis> {
    // The knob the orders run along: the first with ≥ 3 numeric values in geometric ratio.
    let ladder = knobs.iter().position(|k| {
        let h: Option<Vec<f64>> = (0..k.values.len())
            .map(|j| k.number(j).map(|x| k.sense.spacing(x)))
            .collect();
        h.is_some_and(|mut h| {
            h.sort_by(f64::total_cmp);
            estimate::geometric_ratio(&h).is_some()
        })
    });
    // The groups of rows that differ only in the ladder's value, with their labels.
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    if let Some(l) = ladder {
        let mut keyed: Vec<(Vec<usize>, Vec<usize>)> = Vec::new();
        for (i, r) in rows.iter().enumerate() {
            let mut key = r.choice.clone();
            key.remove(l);
            match keyed.iter_mut().find(|(k, _)| *k == key) {
                Some((_, v)) => v.push(i),
                None => keyed.push((key, vec![i])),
            }
        }
        for (_, idx) in keyed {
            let c = &rows[idx[0]].choice;
            let label = knobs
                .iter()
                .enumerate()
                .filter(|(k, _)| *k != l)
                .map(|(k, knob)| format!("{}={}", knob.name, knob.values[c[k]]))
                .collect::<Vec<_>>()
                .join(", ");
            groups.push((label, idx));
        }
    }
    // (h, f(row)) of the usable rows of a group.
    let levels = |idx: &[usize], rows: &[Row], f: &dyn Fn(&Row) -> f64| -> Vec<(f64, f64)> {
        let Some(l) = ladder else { return Vec::new() };
        let k = &knobs[l];
        idx.iter()
            .filter(|&&i| usable(&rows[i]) && f(&rows[i]).is_finite())
            .filter_map(|&i| {
                let x = k.number(rows[i].choice[l])?;
                Some((k.sense.spacing(x), f(&rows[i])))
            })
            .collect()
    };
    let rel = |e: f64, reference: f64| {
        if reference != 0.0 {
            e / reference.abs()
        } else {
            e
        }
    };
    let mut bases = Vec::new();
    for (o, obs) in observables.iter().enumerate() {
        let mut out = Vec::new();
        for (label, idx) in &groups {
            let richardson = estimate::richardson(&levels(idx, rows, &|r: &Row| r.values[o]));
            let mut pair_orders = Vec::new();
            match (exact[o], &richardson) {
                (Some(v), _) => {
                    for &i in idx {
                        let e = (rows[i].values[o] - v).abs();
                        rows[i].errors[o] = e;
                        rows[i].rel_errors[o] = rel(e, v);
                    }
                    pair_orders = estimate::pair_orders(&levels(idx, rows, &|r: &Row| r.errors[o]));
                }
                (None, Ok(r)) => {
                    for &i in idx {
                        let e = (rows[i].values[o] - r.extrapolated).abs();
                        rows[i].errors[o] = e;
                        rows[i].rel_errors[o] = rel(e, r.extrapolated);
                    }
                }
                (None, Err(_)) => {}
            }
            out.push(Group {
                label: label.clone(),
                richardson,
                pair_orders,
            });
        }
        let basis = match (exact[o], ladder) {
            (Some(v), _) => {
                for r in rows.iter_mut() {
                    let e = (r.values[o] - v).abs();
                    r.errors[o] = e;
                    r.rel_errors[o] = rel(e, v);
                }
                format!("the exact value {v} (--exact)")
            }
            (None, Some(l)) => format!(
                "Richardson's extrapolation over {} (spacing h = {}) from the three finest levels",
                knobs[l].name,
                match knobs[l].sense {
                    knobs::Sense::Value => "the value",
                    knobs::Sense::Inverse => "1/value",
                    knobs::Sense::Level => "2^-value",
                }
            ),
            (None, None) => {
                "nothing: give --exact KEY=V, or vary one knob over ≥ 3 values in geometric ratio"
                    .to_owned()
            }
        };
        bases.push(ErrorBasis {
            key: obs.key.clone(),
            basis,
            ladder: ladder.map(|l| knobs[l].name.clone()),
            groups: out,
        });
    }
    bases
}

fn fmt_list(x: &[f64]) -> String {
    x.iter()
        .map(|p| {
            if p.is_finite() {
                format!("{p:.3}")
            } else {
                "-".to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The cheapest usable row whose relative errors all (of the observables that have one) are
/// at most `e`.
fn cheapest(rows: &[Row], e: f64) -> Option<usize> {
    rows.iter()
        .enumerate()
        .filter(|(_, r)| usable(r))
        .filter(|(_, r)| {
            let errs: Vec<f64> = r
                .rel_errors
                .iter()
                .copied()
                .filter(|x| !x.is_nan())
                .collect();
            !errs.is_empty() && errs.iter().all(|&x| x <= e)
        })
        .min_by(|a, b| a.1.wall_seconds.total_cmp(&b.1.wall_seconds))
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combinations_run_the_last_knob_fastest() {
        assert_eq!(
            combinations(&[2, 3]),
            [[0, 0], [0, 1], [0, 2], [1, 0], [1, 1], [1, 2]]
        );
    }
}
