//! The observables of a sweep, `--observe KEY`, read from a member's run folder.
//!
//! - `PATH` (or `summary:PATH`): a number of `summary.json`, by a dotted path; a number
//!   segment indexes a list (`objects.0.volume`, also `objects[0].volume`), a word on a list
//!   selects the entry of that `name` (`objects.cell.volume`): `fluid.max_velocity`,
//!   `objects.0.centroid_displacement.0`, `effect_seconds.fluid/lb`.
//! - `series:COL`: column COL of `series.csv` at its last row (the end of the run).
//! - `rate:COL`: the fitted exponential rate λ of COL's approach to its last value,
//!   c(t) − c_end ∝ e^(−λt): the least-squares slope of ln|c − c_end| against `time` over the
//!   rows before the last whose |c − c_end| exceeds 10⁻³ of the largest (so that the last row
//!   stands in for the asymptote, the run must go well past that; a relaxation time 1/λ,
//!   ESPResSo's sphere393 λ).
//! - `rate:COL@T`: the same fit over the rows at time ≥ T only, so that an early transient
//!   (an overshoot through the end value, whose rows near the crossing weigh in as huge
//!   negative logarithms) is not taken for the approach.
//! - `cross:COL=V`: the `time` at which column COL first reaches V (linearly interpolated
//!   between the two rows that bracket it, from either side: the first row at which COL − V
//!   changes sign or vanishes); no value when it never does. A cell's arrival at a place,
//!   `cross:cell.centroid_x=30`.
//! - `at:COL@KEY=V`: column COL at the moment column KEY first reaches V (the same crossing,
//!   COL interpolated with the same weights); a cell's length in the middle of an opening,
//!   `at:cell.extent_x@cell.centroid_x=35`.

use serde_json::Value;
use std::fmt;

/// Where an observable is read.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// A `summary.json` number.
    Summary(Vec<String>),
    /// A `series.csv` column at the last row.
    Series(String),
    /// The fitted rate of a `series.csv` column.
    Rate(String),
    /// The time a `series.csv` column first reaches a value.
    Cross(String, f64),
    /// A `series.csv` column (the first) when another (the second) first reaches a value.
    At(String, String, f64),
}

/// One `--observe KEY`.
#[derive(Debug, Clone, PartialEq)]
pub struct Observable {
    /// The key as written.
    pub key: String,
    /// Where it is read.
    pub source: Source,
    /// `rate:COL@T`: the fit starts at time T.
    pub since: Option<f64>,
}

impl fmt::Display for Observable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.key)
    }
}

/// The text of a member's `series.csv` and its `summary.json`.
#[derive(Debug, Clone, Default)]
pub struct RunFiles {
    /// `summary.json`, parsed.
    pub summary: Option<Value>,
    /// `series.csv`: the header and the rows.
    pub series: Option<(Vec<String>, Vec<Vec<f64>>)>,
}

impl RunFiles {
    /// Reads what exists in `dir`.
    pub fn read(dir: &std::path::Path) -> Self {
        let summary = std::fs::read_to_string(dir.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        let series = std::fs::read_to_string(dir.join("series.csv"))
            .ok()
            .map(|t| parse_csv(&t));
        Self { summary, series }
    }
}

/// Header and numeric rows of a CSV text (a field that is not a number reads as NaN).
pub fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines
        .next()
        .map(|h| {
            h.split(',')
                .map(|c| c.trim_matches('"').to_owned())
                .collect()
        })
        .unwrap_or_default();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|f| f.trim().parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, rows)
}

impl Observable {
    /// Parses a key (module docs).
    pub fn parse(key: &str) -> Result<Self, String> {
        let written = key.trim();
        let (key, since) = split_since(written)?;
        let source = if let Some(c) = key.strip_prefix("series:") {
            Source::Series(c.to_owned())
        } else if let Some(c) = key.strip_prefix("rate:") {
            Source::Rate(c.to_owned())
        } else if let Some(c) = key.strip_prefix("cross:") {
            let (col, v) = threshold(key, c)?;
            Source::Cross(col, v)
        } else if let Some(c) = key.strip_prefix("at:") {
            let (col, rest) = c.split_once('@').ok_or_else(|| {
                format!("--observe {key}: expected `at:COLUMN@KEY=VALUE`, e.g. `at:cell.extent_x@cell.centroid_x=35`")
            })?;
            let (by, v) = threshold(key, rest)?;
            Source::At(col.to_owned(), by, v)
        } else {
            let path = key.strip_prefix("summary:").unwrap_or(key);
            let segs: Vec<String> = path
                .replace('[', ".")
                .replace(']', "")
                .split('.')
                .map(str::to_owned)
                .collect();
            Source::Summary(segs)
        };
        let empty = match &source {
            Source::Series(c) | Source::Rate(c) | Source::Cross(c, _) => c.is_empty(),
            Source::At(c, by, _) => c.is_empty() || by.is_empty(),
            Source::Summary(s) => s.iter().any(String::is_empty),
        };
        if empty {
            return Err(format!(
                "--observe {key}: expected a summary.json path (`fluid.max_velocity`), `series:COLUMN` or `rate:COLUMN`"
            ));
        }
        Ok(Self {
            key: written.to_owned(),
            source,
            since,
        })
    }

    /// The value in `files`, or why there is none (with the valid choices when the key does
    /// not exist).
    pub fn read(&self, files: &RunFiles) -> Result<f64, Missing> {
        match &self.source {
            Source::Summary(segs) => {
                let s = files
                    .summary
                    .as_ref()
                    .ok_or(Missing::NoFile("summary.json"))?;
                let mut v = s;
                for seg in segs {
                    let next = match v {
                        Value::Object(m) => m.get(seg),
                        Value::Array(a) => match seg.parse::<usize>() {
                            Ok(i) => a.get(i),
                            Err(_) => a.iter().find(|e| e["name"] == seg.as_str()),
                        },
                        _ => None,
                    };
                    v = next.ok_or_else(|| Missing::NoKey(summary_keys(s)))?;
                }
                match v {
                    Value::Null => Err(Missing::Null),
                    v => v.as_f64().ok_or_else(|| Missing::NoKey(summary_keys(s))),
                }
            }
            Source::Series(c) | Source::Rate(c) | Source::Cross(c, _) | Source::At(c, _, _) => {
                let (header, rows) = files.series.as_ref().ok_or(Missing::NoFile("series.csv"))?;
                let column = |c: &str| {
                    header
                        .iter()
                        .position(|h| h == c)
                        .ok_or_else(|| Missing::NoKey(header.clone()))
                };
                let col = column(c)?;
                let pairs = |a: usize, b: usize| -> Vec<(f64, f64)> {
                    rows.iter()
                        .filter_map(|r| Some((*r.get(a)?, *r.get(b)?)))
                        .collect()
                };
                match &self.source {
                    Source::Summary(_) | Source::Series(_) => rows
                        .last()
                        .and_then(|r| r.get(col).copied())
                        .ok_or(Missing::Empty),
                    Source::Rate(_) => {
                        let t = column("time").map_err(|_| Missing::Empty)?;
                        let mut pts = pairs(t, col);
                        pts.retain(|(t, _)| self.since.is_none_or(|s| *t >= s));
                        fit_rate(&pts).ok_or(Missing::Empty)
                    }
                    Source::Cross(_, v) => {
                        let t = column("time").map_err(|_| Missing::Empty)?;
                        crossing(&pairs(col, t), *v).ok_or(Missing::Empty)
                    }
                    Source::At(_, by, v) => {
                        let by = column(by)?;
                        crossing(&pairs(by, col), *v).ok_or(Missing::Empty)
                    }
                }
            }
        }
    }

    /// The valid keys of this kind, prefixed as `--observe` takes them.
    pub fn valid_keys(&self, keys: &[String]) -> Vec<String> {
        match &self.source {
            Source::Summary(_) => keys.to_vec(),
            Source::Series(_) => keys.iter().map(|k| format!("series:{k}")).collect(),
            Source::Rate(_) => keys.iter().map(|k| format!("rate:{k}")).collect(),
            Source::Cross(_, v) => keys.iter().map(|k| format!("cross:{k}={v}")).collect(),
            Source::At(c, by, v) => {
                if keys.contains(c) {
                    keys.iter().map(|k| format!("at:{c}@{k}={v}")).collect()
                } else {
                    keys.iter().map(|k| format!("at:{k}@{by}={v}")).collect()
                }
            }
        }
    }
}

/// `rate:COL@T` as (`rate:COL`, Some(T)); any other key as it is.
fn split_since(key: &str) -> Result<(&str, Option<f64>), String> {
    match key.strip_prefix("rate:").and_then(|c| c.rsplit_once('@')) {
        None => Ok((key, None)),
        Some((col, t)) => {
            let t: f64 = t.trim().parse().ok().filter(|t: &f64| t.is_finite()).ok_or_else(|| {
                format!("--observe {key}: `{t}` after `@` is not a time; expected `rate:COLUMN@T`, e.g. `rate:cell.extent_x@40`")
            })?;
            Ok((&key[..5 + col.len()], Some(t)))
        }
    }
}

/// Why an observable has no value.
#[derive(Debug, Clone, PartialEq)]
pub enum Missing {
    /// The run wrote no such file.
    NoFile(&'static str),
    /// The key does not exist; the ones that do.
    NoKey(Vec<String>),
    /// The file has no rows (or a rate has too few points to fit).
    Empty,
    /// The key exists and is `null` in this run's `summary.json` (a value the run had none
    /// of, as an average over no rows).
    Null,
}

impl fmt::Display for Missing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Missing::NoFile(n) => write!(f, "the run wrote no {n}"),
            Missing::NoKey(_) => write!(f, "no such key"),
            Missing::Empty => write!(f, "too few rows"),
            Missing::Null => write!(f, "null in summary.json: the run has no value for it"),
        }
    }
}

/// Every numeric leaf of a `summary.json`, as dotted paths (lists by index).
pub fn summary_keys(v: &Value) -> Vec<String> {
    fn walk(v: &Value, at: &str, out: &mut Vec<String>) {
        let join = |k: &str| {
            if at.is_empty() {
                k.to_owned()
            } else {
                format!("{at}.{k}")
            }
        };
        match v {
            Value::Number(_) | Value::Null => out.push(at.to_owned()),
            Value::Object(m) => {
                // The units' descriptions are text, not observables.
                for (k, x) in m {
                    if at.is_empty() && (k == "units" || k == "quantity_units") {
                        continue;
                    }
                    walk(x, &join(k), out);
                }
            }
            Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    walk(x, &join(&i.to_string()), out);
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk(v, "", &mut out);
    out
}

/// `COL=V` of a `cross:` or `at:` key: the column and the value.
fn threshold(key: &str, s: &str) -> Result<(String, f64), String> {
    let (c, v) = s
        .rsplit_once('=')
        .ok_or_else(|| format!("--observe {key}: expected COLUMN=VALUE after the prefix"))?;
    let v: f64 = v
        .trim()
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .ok_or_else(|| format!("--observe {key}: `{}` is not a number", v.trim()))?;
    Ok((c.trim().to_owned(), v))
}

/// The second coordinate, interpolated linearly, where the first of `pts` (k, y) first
/// reaches `v`: at the first row with k = v, or between the first two consecutive rows whose
/// k − v differ in sign. None when k never reaches v (or a row in between is not finite).
pub fn crossing(pts: &[(f64, f64)], v: f64) -> Option<f64> {
    if let Some(&(k, y)) = pts.first()
        && k == v
    {
        return Some(y);
    }
    pts.windows(2).find_map(|w| {
        let ((k0, y0), (k1, y1)) = (w[0], w[1]);
        let (d0, d1) = (k0 - v, k1 - v);
        if !(d0.is_finite() && d1.is_finite()) {
            return None;
        }
        if d1 == 0.0 {
            Some(y1)
        } else if d0.signum() != d1.signum() {
            Some(y0 + (y1 - y0) * d0 / (d0 - d1))
        } else {
            None
        }
    })
}

/// λ of c(t) − c_end ∝ e^(−λt) (module docs), None with fewer than two usable points.
pub fn fit_rate(pts: &[(f64, f64)]) -> Option<f64> {
    let (&(_, end), rest) = pts.split_last()?;
    let big = rest
        .iter()
        .map(|(_, c)| (c - end).abs())
        .fold(0.0, f64::max);
    let used: Vec<(f64, f64)> = rest
        .iter()
        .filter(|(t, c)| t.is_finite() && (c - end).abs() > 1e-3 * big)
        .map(|&(t, c)| (t, (c - end).abs().ln()))
        .collect();
    if used.len() < 2 {
        return None;
    }
    let n = used.len() as f64;
    let (mt, my) = used
        .iter()
        .fold((0.0, 0.0), |(a, b), (t, y)| (a + t / n, b + y / n));
    let (sty, stt) = used.iter().fold((0.0, 0.0), |(a, b), (t, y)| {
        (a + (t - mt) * (y - my), b + (t - mt) * (t - mt))
    });
    (stt > 0.0).then(|| -sty / stt)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_paths_index_lists_by_number_and_by_name() {
        let s: Value = serde_json::json!({
            "units": {"length": "µm"},
            "objects": [{"name": "cell", "volume": 2.5, "extent": [1.0, 2.0, 3.0]}],
            "fluid": {"max_velocity": 0.1}
        });
        let files = RunFiles {
            summary: Some(s),
            series: None,
        };
        let read = |k: &str| Observable::parse(k).unwrap().read(&files);
        assert_eq!(read("objects.0.volume"), Ok(2.5));
        assert_eq!(read("objects[cell].extent[2]"), Ok(3.0));
        assert_eq!(read("summary:fluid.max_velocity"), Ok(0.1));
        let Err(Missing::NoKey(valid)) = read("fluid.max_speed") else {
            panic!("a missing key is NoKey")
        };
        assert!(
            valid.contains(&"fluid.max_velocity".to_owned()),
            "{valid:?}"
        );
        assert!(
            valid.contains(&"objects.0.extent.1".to_owned()),
            "{valid:?}"
        );
        assert!(!valid.iter().any(|k| k.starts_with("units")), "{valid:?}");
    }

    #[test]
    fn the_fitted_rate_of_an_exponential_approach_is_its_exponent() {
        let pts: Vec<(f64, f64)> = (0..=40)
            .map(|i| {
                let t = i as f64 * 0.5;
                (t, 3.0 + 2.0 * (-0.7 * t).exp())
            })
            .collect();
        // The last point stands in for the asymptote, so the fit sees e^(−λt) − e^(−λT).
        let l = fit_rate(&pts).unwrap();
        assert!((l - 0.7).abs() < 0.01, "{l}");
        assert_eq!(fit_rate(&pts[..1]), None);
    }

    #[test]
    fn a_rate_from_a_time_on_leaves_the_transient_out() {
        // An overshoot through the end value first (the row at t = 0.5 lands near the
        // crossing), then the approach e^(−0.7t) from below.
        let rows: Vec<Vec<f64>> = (0..=40)
            .map(|i| {
                let t = i as f64 * 0.5;
                let c = match i {
                    0 => 7.0,
                    1 => 3.01,
                    _ => 3.0 - 2.0 * (-0.7 * t).exp(),
                };
                vec![t, c]
            })
            .collect();
        let files = RunFiles {
            summary: None,
            series: Some((vec!["time".into(), "c".into()], rows)),
        };
        let all = Observable::parse("rate:c").unwrap().read(&files).unwrap();
        let late = Observable::parse("rate:c@1").unwrap();
        assert_eq!(late.key, "rate:c@1");
        assert_eq!(late.since, Some(1.0));
        let late = late.read(&files).unwrap();
        assert!((late - 0.7).abs() < 0.01, "{late}");
        assert!(
            (all - 0.7).abs() > 0.05,
            "the transient should spoil the plain fit: {all}"
        );
        let e = Observable::parse("rate:c@soon").unwrap_err();
        assert!(e.contains("not a time"), "{e}");
    }

    /// A cell moving at 2 µm per time unit from x = 24, its length growing: the time it
    /// reaches x = 30 and its length there, interpolated between rows; a place it never
    /// reaches has no value, a bad key names the columns.
    #[test]
    fn crossings_are_interpolated_between_rows_and_missing_when_never_reached() {
        let mut text = String::from("step,time,cell.centroid_x,cell.extent_x\n");
        for i in 0..=10 {
            let t = i as f64;
            text.push_str(&format!("{i},{t},{},{}\n", 24.0 + 2.0 * t, 8.0 + 0.1 * t));
        }
        let files = RunFiles {
            summary: None,
            series: Some(parse_csv(&text)),
        };
        let read = |k: &str| Observable::parse(k).unwrap().read(&files);
        assert_eq!(read("cross:cell.centroid_x=30"), Ok(3.0));
        let t = read("cross:cell.centroid_x=31").unwrap();
        assert!((t - 3.5).abs() < 1e-12, "{t}");
        let l = read("at:cell.extent_x@cell.centroid_x=31").unwrap();
        assert!((l - 8.35).abs() < 1e-12, "{l}");
        // The start value itself is reached at the start; from above works as from below.
        assert_eq!(read("cross:cell.centroid_x=24"), Ok(0.0));
        assert_eq!(crossing(&[(5.0, 0.0), (3.0, 1.0)], 4.0), Some(0.5));
        assert_eq!(read("cross:cell.centroid_x=50"), Err(Missing::Empty));
        let Err(Missing::NoKey(cols)) = read("cross:cell.centroid_y=30") else {
            panic!("a missing column is NoKey")
        };
        let o = Observable::parse("at:cell.extent_x@cell.centroid_y=30").unwrap();
        assert!(matches!(o.read(&files), Err(Missing::NoKey(_))));
        assert!(
            o.valid_keys(&cols)
                .contains(&"at:cell.extent_x@cell.centroid_x=30".to_owned())
        );
        for bad in [
            "cross:cell.centroid_x",
            "cross:x=abc",
            "at:cell.extent_x",
            "at:@x=1",
            "cross:=3",
        ] {
            assert!(Observable::parse(bad).is_err(), "{bad}");
        }
    }
}
