//! What a sweep writes: `sweep.csv` (one row per member), `sweep.json` (the same and the
//! orders, for scripts), `sweep.md` (the table, how the
//! errors were taken, the observed orders, the cheapest setting meeting `--target-error`) and,
//! for each observable with errors, `error-KEY.png` and `.svg`: log₁₀ of the relative error
//! against log₁₀ of the member's wall seconds, every usable member a marker, the Pareto front
//! (no other member cheaper and more accurate) a line through its members.

use super::{Sweep, estimate, usable};
use crate::names::csv_field;
use crate::outdir::write_atomic;
use crate::plot::{Curve, Figure};
use crate::run_error::RunError;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

fn num(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        format!("{x:e}")
    }
}

fn mib(b: Option<u64>) -> String {
    b.map_or(String::new(), |b| format!("{:.1}", b as f64 / 1048576.0))
}

/// The names of every effect any member timed, in the order first met.
fn effects(s: &Sweep) -> Vec<String> {
    let mut e: Vec<String> = Vec::new();
    for r in &s.rows {
        for (n, _) in &r.effect_seconds {
            if !e.contains(n) {
                e.push(n.clone());
            }
        }
    }
    e
}

/// The `sweep.csv` text.
pub fn csv(s: &Sweep) -> String {
    let effects = effects(s);
    let mut head: Vec<String> = vec!["run".into()];
    head.extend(s.knobs.iter().map(|k| k.name.clone()));
    head.extend(
        [
            "status",
            "exit_code",
            "wall_seconds",
            "run_seconds",
            "predicted_seconds",
            "peak_rss_mib",
        ]
        .map(String::from),
    );
    for o in &s.observables {
        head.push(o.key.clone());
        head.push(format!("{} error", o.key));
        head.push(format!("{} rel_error", o.key));
    }
    head.extend(effects.iter().map(|e| format!("seconds:{e}")));
    head.push("diagnosis".into());
    let mut t = head
        .iter()
        .map(|h| csv_field(h).into_owned())
        .collect::<Vec<_>>()
        .join(",");
    t.push('\n');
    for r in &s.rows {
        let mut f: Vec<String> = vec![r.dir.clone()];
        f.extend(
            s.knobs
                .iter()
                .zip(&r.choice)
                .map(|(k, &j)| k.values[j].clone()),
        );
        f.push(r.status.clone());
        f.push(r.exit_code.map_or(String::new(), |c| c.to_string()));
        f.push(num(r.wall_seconds));
        f.push(r.run_seconds.map_or(String::new(), num));
        f.push(r.predicted_seconds.map_or(String::new(), num));
        f.push(mib(r.peak_rss_bytes));
        for o in 0..s.observables.len() {
            f.push(num(r.values[o]));
            f.push(num(r.errors[o]));
            f.push(num(r.rel_errors[o]));
        }
        for e in &effects {
            let v = r.effect_seconds.iter().find(|(n, _)| n == e).map(|x| x.1);
            f.push(v.map_or(String::new(), num));
        }
        f.push(r.diagnosis.clone());
        t.push_str(
            &f.iter()
                .map(|x| csv_field(x).into_owned())
                .collect::<Vec<_>>()
                .join(","),
        );
        t.push('\n');
    }
    t
}

fn sig(x: f64) -> String {
    if x.is_nan() {
        "–".into()
    } else {
        format!("{x:.4e}")
    }
}

/// The run timing line: serial or parallel.
pub fn timing_note(jobs: usize) -> String {
    if jobs == 1 {
        "members run one at a time (--jobs 1): the timings are not disturbed by each other".into()
    } else {
        format!(
            "{jobs} members run at once (--jobs {jobs}): they share the cores and memory bandwidth, so the timings are not clean"
        )
    }
}

/// The cheapest setting meeting the target, as a sentence.
pub fn target_line(s: &Sweep) -> Option<String> {
    let (e, best) = s.target?;
    Some(match best {
        Some(i) => {
            let r = &s.rows[i];
            format!(
                "target relative error {e:e}: cheapest measured setting {} ({}): {:.3} s wall, peak {} MiB, relative errors {}",
                super::describe(&s.knobs, &r.choice),
                r.dir,
                r.wall_seconds,
                mib(r.peak_rss_bytes),
                r.rel_errors
                    .iter()
                    .zip(&s.observables)
                    .filter(|(x, _)| !x.is_nan())
                    .map(|(x, o)| format!("{o} {x:.3e}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
        None => format!("target relative error {e:e}: no measured setting meets it"),
    })
}

/// The `sweep.md` text.
pub fn markdown(s: &Sweep) -> String {
    let mut t = String::new();
    let _ = writeln!(t, "# Sweep of `{}`\n", s.scene);
    if !s.set.is_empty() {
        let sets: Vec<String> = s.set.iter().map(|a| format!("`--set {a}`")).collect();
        let _ = writeln!(t, "Every member with {}.\n", sets.join(", "));
    }
    let _ = writeln!(
        t,
        "{}; wall seconds from the member's start to its exit (building the scene and writing its files included); run s is the run's own `wall_seconds` (the step loop and the outputs), predicted s what `oif check` predicts for it (the steps, run checks and outputs, from a probe of its first steps; the set-up not included); peak memory is the member process's resident high-water mark (VmHWM).\n",
        timing_note(s.jobs)
    );
    let mut head: Vec<String> = s.knobs.iter().map(|k| format!("`{}`", k.name)).collect();
    head.extend(["status", "wall s", "run s", "predicted s", "peak MiB"].map(String::from));
    for o in &s.observables {
        head.push(format!("`{o}`"));
        head.push("rel. error".into());
    }
    let _ = writeln!(t, "| {} |", head.join(" | "));
    let _ = writeln!(t, "|{}", "---|".repeat(head.len()));
    for r in &s.rows {
        let mut f: Vec<String> = s
            .knobs
            .iter()
            .zip(&r.choice)
            .map(|(k, &j)| k.values[j].clone())
            .collect();
        f.push(r.status.clone());
        f.push(format!("{:.3}", r.wall_seconds));
        let opt = |x: Option<f64>| x.map_or("–".to_string(), |x| format!("{x:.3}"));
        f.push(opt(r.run_seconds));
        f.push(opt(r.predicted_seconds));
        f.push(mib(r.peak_rss_bytes));
        for o in 0..s.observables.len() {
            f.push(sig(r.values[o]));
            f.push(sig(r.rel_errors[o]));
        }
        let _ = writeln!(t, "| {} |", f.join(" | "));
    }
    let _ = writeln!(t);
    for b in &s.bases {
        let _ = writeln!(t, "- `{}`: errors against {}", b.key, b.basis);
        for g in &b.groups {
            let _ = writeln!(t, "  - {}", g.describe(b.ladder.as_deref().unwrap_or("")));
        }
    }
    let failed: Vec<_> = s.rows.iter().filter(|r| !usable(r)).collect();
    if !failed.is_empty() {
        let _ = writeln!(t, "\nMembers without usable results:\n");
        for r in failed {
            let _ = writeln!(
                t,
                "- {} ({}): {} — {}",
                super::describe(&s.knobs, &r.choice),
                r.dir,
                r.status,
                r.diagnosis.lines().next().unwrap_or("")
            );
        }
    }
    if let Some(line) = target_line(s) {
        let _ = writeln!(t, "\n{line}");
    }
    t
}

/// A key as a file name part.
fn stem(key: &str) -> String {
    key.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect()
}

/// A number for JSON (NaN and infinities as null).
fn jnum(x: f64) -> serde_json::Value {
    if x.is_finite() {
        json!(x)
    } else {
        serde_json::Value::Null
    }
}

/// The `sweep.json` document: the knobs, how each observable's errors were taken with the
/// orders found, the rows' status and errors, and the target's answer (for scripts and tests).
pub fn json(s: &Sweep) -> serde_json::Value {
    let observables: Vec<_> = s
        .bases
        .iter()
        .map(|b| {
            let groups: Vec<_> = b
                .groups
                .iter()
                .map(|g| {
                    let (rich, why) = match &g.richardson {
                        Ok(r) => (
                            json!({
                                "order": jnum(r.order),
                                "extrapolated": jnum(r.extrapolated),
                                "ratio": jnum(r.ratio),
                                "orders": r.orders.iter().map(|&x| jnum(x)).collect::<Vec<_>>(),
                            }),
                            serde_json::Value::Null,
                        ),
                        Err(w) => (serde_json::Value::Null, json!(w)),
                    };
                    json!({
                        "label": g.label,
                        "richardson": rich,
                        "no_estimate": why,
                        "pair_orders": g.pair_orders.iter().map(|&x| jnum(x)).collect::<Vec<_>>(),
                    })
                })
                .collect();
            json!({"key": b.key, "basis": b.basis, "ladder": b.ladder, "groups": groups})
        })
        .collect();
    let rows: Vec<_> = s
        .rows
        .iter()
        .map(|r| {
            json!({
                "dir": r.dir,
                "values": s.knobs.iter().zip(&r.choice).map(|(k, &j)| k.values[j].clone()).collect::<Vec<_>>(),
                "status": r.status,
                "exit_code": r.exit_code,
                "wall_seconds": jnum(r.wall_seconds),
                "run_seconds": r.run_seconds.map(jnum),
                "predicted_seconds": r.predicted_seconds.map(jnum),
                "peak_rss_bytes": r.peak_rss_bytes,
                "observed": r.values.iter().map(|&x| jnum(x)).collect::<Vec<_>>(),
                "errors": r.errors.iter().map(|&x| jnum(x)).collect::<Vec<_>>(),
                "rel_errors": r.rel_errors.iter().map(|&x| jnum(x)).collect::<Vec<_>>(),
                "diagnosis": r.diagnosis,
            })
        })
        .collect();
    json!({
        "scene": s.scene,
        "set": s.set,
        "jobs": s.jobs,
        "knobs": s.knobs.iter().map(|k| json!({"name": k.name, "values": k.values})).collect::<Vec<_>>(),
        "observables": observables,
        "rows": rows,
        "target": s.target.map(|(e, best)| json!({"error": e, "run": best.map(|i| s.rows[i].dir.clone())})),
    })
}

/// Writes `sweep.csv`, `sweep.md`, `sweep.json` and the plots into `dir`.
pub fn write(s: &Sweep, dir: &Path) -> Result<(), RunError> {
    write_atomic(&dir.join("sweep.csv"), csv(s).as_bytes())?;
    let text = serde_json::to_string_pretty(&json(s)).unwrap_or_default();
    write_atomic(&dir.join("sweep.json"), text.as_bytes())?;
    write_atomic(&dir.join("sweep.md"), markdown(s).as_bytes())?;
    for (o, obs) in s.observables.iter().enumerate() {
        let pts: Vec<(f64, f64)> = s
            .rows
            .iter()
            .filter(|r| usable(r))
            .map(|r| (r.wall_seconds, r.rel_errors[o]))
            .filter(|(c, e)| *c > 0.0 && *e > 0.0 && e.is_finite())
            .collect();
        if pts.is_empty() {
            continue;
        }
        let front: Vec<(f64, f64)> = estimate::pareto(&pts)
            .into_iter()
            .map(|i| (pts[i].0.log10(), pts[i].1.log10()))
            .collect();
        let title = format!("{}: relative error of {obs} against cost", s.scene);
        let y = format!("log10 relative error of {obs}");
        let fig = Figure {
            title: &title,
            x_label: "log10 wall seconds per run",
            y_label: &y,
            curves: vec![
                Curve {
                    label: "runs".into(),
                    points: pts.iter().map(|(c, e)| (c.log10(), e.log10())).collect(),
                    markers: true,
                },
                Curve {
                    label: "Pareto front".into(),
                    points: front.clone(),
                    markers: false,
                },
                Curve {
                    label: "on the front".into(),
                    points: front,
                    markers: true,
                },
            ],
        };
        crate::plot::write(&dir.join(format!("error-{}", stem(&obs.key))), &fig)?;
    }
    Ok(())
}
