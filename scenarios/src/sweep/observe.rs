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

use serde_json::Value;
use std::fmt;

/// Where an observable is read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// A `summary.json` number.
    Summary(Vec<String>),
    /// A `series.csv` column at the last row.
    Series(String),
    /// The fitted rate of a `series.csv` column.
    Rate(String),
}

/// One `--observe KEY`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Observable {
    /// The key as written.
    pub key: String,
    /// Where it is read.
    pub source: Source,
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
        let key = key.trim();
        let source = if let Some(c) = key.strip_prefix("series:") {
            Source::Series(c.to_owned())
        } else if let Some(c) = key.strip_prefix("rate:") {
            Source::Rate(c.to_owned())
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
            Source::Series(c) | Source::Rate(c) => c.is_empty(),
            Source::Summary(s) => s.iter().any(String::is_empty),
        };
        if empty {
            return Err(format!(
                "--observe {key}: expected a summary.json path (`fluid.max_velocity`), `series:COLUMN` or `rate:COLUMN`"
            ));
        }
        Ok(Self {
            key: key.to_owned(),
            source,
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
                v.as_f64().ok_or_else(|| Missing::NoKey(summary_keys(s)))
            }
            Source::Series(c) | Source::Rate(c) => {
                let (header, rows) = files.series.as_ref().ok_or(Missing::NoFile("series.csv"))?;
                let col = header
                    .iter()
                    .position(|h| h == c)
                    .ok_or_else(|| Missing::NoKey(header.clone()))?;
                match &self.source {
                    Source::Series(_) => rows
                        .last()
                        .and_then(|r| r.get(col).copied())
                        .ok_or(Missing::Empty),
                    _ => {
                        let t = header
                            .iter()
                            .position(|h| h == "time")
                            .ok_or(Missing::Empty)?;
                        let pts: Vec<(f64, f64)> = rows
                            .iter()
                            .filter_map(|r| Some((*r.get(t)?, *r.get(col)?)))
                            .collect();
                        fit_rate(&pts).ok_or(Missing::Empty)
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
}

impl fmt::Display for Missing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Missing::NoFile(n) => write!(f, "the run wrote no {n}"),
            Missing::NoKey(_) => write!(f, "no such key"),
            Missing::Empty => write!(f, "too few rows"),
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
            Value::Number(_) => out.push(at.to_owned()),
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
}
