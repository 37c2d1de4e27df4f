//! A scene's `protocol`: changes of the run at given times (docs/SCENES.md, "Protocols").
//!
//! Each entry changes one *target*: the fluid's body force density
//! (`fluid.body_force_density`), the total force of a load (`loads[K].total`), or whether an
//! interaction runs (`interactions/NAME`, the plan's name). A target's value at time t is a
//! function of t alone, computed from the scene's value and the target's entries in order:
//!
//! ```text
//! set(at: T, value: V)                 v(t) = V                          for t ≥ T
//! ramp(from: T0, to: T1, value: V)     v(t) = v0 + (V − v0)·(t − T0)/(T1 − T0)  on [T0, T1],
//!                                      V after; v0 the value in effect at T0
//! off(at: T) / on(at: T)               runs(t) = false / true            for t ≥ T
//! ```
//!
//! so that a resumed run, which knows only its time, continues with the same values (the
//! protocol holds no state). Before each step the runner sets every target to its value at the
//! step's start time (a value equal to the current one changes nothing: the fluid's replay
//! anchor stays). The entries of one target must follow each other in time without
//! overlapping. The series records every target's value in effect (`protocol.PATH.x`, `.y`,
//! `.z`; `protocol.EFFECT` 1 or 0), and `changes.csv` a row when an entry starts and when a
//! ramp ends.

use crate::error::{BuildError, Near};
use crate::names::csv_field;
use crate::simulation::Simulation;
use crate::spec::{ProtocolEntry, SceneSpec};
use crate::units::{ONE, Units};
use oif_core::Vec3;
use std::fmt::Write as _;

/// What an entry changes.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Target {
    /// The fluid's body force density.
    BodyForce,
    /// The total of load `K` (its index in the scene's `loads`).
    Load(usize),
    /// Whether interaction `K` (scene order) runs.
    Interaction(usize),
}

/// One entry, in the form the evaluation reads.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Change {
    Set { at: f64, value: Vec3 },
    Ramp { from: f64, to: f64, value: Vec3 },
    Switch { at: f64, on: bool },
}

impl Change {
    fn start(&self) -> f64 {
        match *self {
            Change::Set { at, .. } | Change::Switch { at, .. } => at,
            Change::Ramp { from, .. } => from,
        }
    }

    fn end(&self) -> f64 {
        match *self {
            Change::Set { at, .. } | Change::Switch { at, .. } => at,
            Change::Ramp { to, .. } => to,
        }
    }
}

/// One target and its changes, in time order.
#[derive(Debug, Clone, PartialEq)]
struct Track {
    target: Target,
    /// The path or effect as the scene writes it: the series column's and the log's name.
    label: String,
    /// The scene's value (a switch: 1 for on).
    base: Vec3,
    /// (entry index in `protocol`, change), in time order.
    changes: Vec<(usize, Change)>,
}

impl Track {
    /// The value in effect at `t`.
    fn value(&self, t: f64) -> Vec3 {
        let mut v = self.base;
        for (_, c) in &self.changes {
            if t < c.start() {
                break;
            }
            v = match *c {
                Change::Set { value, .. } => value,
                Change::Switch { on, .. } => Vec3::repeat(if on { 1.0 } else { 0.0 }),
                Change::Ramp { from, to, value } if t < to => {
                    v + (value - v) * ((t - from) / (to - from))
                }
                Change::Ramp { value, .. } => value,
            };
        }
        v
    }
}

/// A scene's protocol, validated against its simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Protocol {
    tracks: Vec<Track>,
}

/// `(x, y, z)` as a scene writes it.
fn triple(v: Vec3) -> String {
    format!("({:e}, {:e}, {:e})", v.x, v.y, v.z)
}

impl Protocol {
    /// The protocol of `spec` for `sim` (built from it); `None` without entries. Refuses an
    /// unknown path or effect, a time that is not finite or negative, a ramp that does not
    /// end after it starts, a value that is not finite, and entries of one target that
    /// overlap or go back in time.
    pub fn new(spec: &SceneSpec, sim: &Simulation) -> Result<Option<Protocol>, BuildError> {
        if spec.protocol.is_empty() {
            return Ok(None);
        }
        let bad = |k: usize, what: String| {
            BuildError::invalid(
                Near::Nth("protocol".to_owned(), 0),
                format!("protocol[{k}]: {what}"),
            )
        };
        let mut tracks: Vec<Track> = Vec::new();
        for (k, entry) in spec.protocol.iter().enumerate() {
            let (label, change) = match entry {
                ProtocolEntry::Set { at, path, value } => (
                    path,
                    Change::Set {
                        at: *at,
                        value: Vec3::from(*value),
                    },
                ),
                ProtocolEntry::Ramp {
                    from,
                    to,
                    path,
                    value,
                } => (
                    path,
                    Change::Ramp {
                        from: *from,
                        to: *to,
                        value: Vec3::from(*value),
                    },
                ),
                ProtocolEntry::Off { at, effect } => {
                    (effect, Change::Switch { at: *at, on: false })
                }
                ProtocolEntry::On { at, effect } => (effect, Change::Switch { at: *at, on: true }),
            };
            for (what, t) in [("start", change.start()), ("end", change.end())] {
                if !(t.is_finite() && t >= 0.0) {
                    return Err(bad(
                        k,
                        format!("its {what} time must be finite and ≥ 0, found {t}"),
                    ));
                }
            }
            if let Change::Ramp { from, to, .. } = change
                && to <= from
            {
                return Err(bad(
                    k,
                    format!("a ramp must end after it starts, found from: {from}, to: {to}"),
                ));
            }
            if let Change::Set { value, .. } | Change::Ramp { value, .. } = change
                && !value.iter().all(|x| x.is_finite())
            {
                return Err(bad(
                    k,
                    format!("the value must be finite, found {}", triple(value)),
                ));
            }
            let (target, base) = match change {
                Change::Switch { .. } => {
                    let index = sim
                        .plan()
                        .effects()
                        .iter()
                        .find_map(|e| match e.kind {
                            crate::plan::EffectKind::Interaction { index } if e.name == *label => {
                                Some(index)
                            }
                            _ => None,
                        })
                        .ok_or_else(|| {
                            let names: Vec<String> = sim
                                .plan()
                                .effects()
                                .iter()
                                .filter(|e| matches!(e.kind, crate::plan::EffectKind::Interaction { .. }))
                                .map(|e| format!("`{}`", e.name))
                                .collect();
                            bad(
                                k,
                                format!(
                                    "no interaction `{label}` to switch in the plan; the plan's interactions: {}; hint: `oif plan SCENE` lists the effects (an interaction runs when there are two objects or more)",
                                    if names.is_empty() { "none".to_owned() } else { names.join(", ") }
                                ),
                            )
                        })?;
                    (Target::Interaction(index), Vec3::repeat(1.0))
                }
                _ => target_of(label, spec, sim).map_err(|e| bad(k, e))?,
            };
            let t = match tracks.iter().position(|t| t.target == target) {
                Some(i) => i,
                None => {
                    tracks.push(Track {
                        target,
                        label: label.clone(),
                        base,
                        changes: Vec::new(),
                    });
                    tracks.len() - 1
                }
            };
            if let Some((j, last)) = tracks[t].changes.last()
                && change.start() < last.end()
            {
                return Err(bad(
                    k,
                    format!(
                        "it starts at t = {} before protocol[{j}] on `{label}` ends (t = {}); hint: the entries of one target follow each other in time without overlapping",
                        change.start(),
                        last.end()
                    ),
                ));
            }
            tracks[t].changes.push((k, change));
        }
        Ok(Some(Protocol { tracks }))
    }

    /// Sets every target of `sim` to its value at `sim`'s time.
    pub fn apply(&self, sim: &mut Simulation) -> Result<(), String> {
        let t = sim.time();
        for track in &self.tracks {
            let v = track.value(t);
            match track.target {
                Target::BodyForce => {
                    sim.set_body_force_density(v);
                }
                Target::Load(k) => sim.set_load_total(k, v)?,
                Target::Interaction(k) => sim.set_interaction_on(k, v.x != 0.0),
            }
        }
        Ok(())
    }

    /// The log lines of the changes that start, and the ramps that end, in `(t0, t1]` (from
    /// the start of the run, `t0 = None`: at or before `t1`), as `changes.csv`'s `set` field.
    pub fn events(&self, t0: Option<f64>, t1: f64) -> Vec<String> {
        let within = |t: f64| t <= t1 && t0.is_none_or(|t0| t > t0);
        let mut out = Vec::new();
        for track in &self.tracks {
            for &(k, c) in &track.changes {
                let l = &track.label;
                if within(c.start()) {
                    out.push(match c {
                        Change::Set { value, .. } => {
                            format!("protocol[{k}]: {l}={}", triple(value))
                        }
                        Change::Ramp { from, to, value } => format!(
                            "protocol[{k}]: {l} ramps from {} at t = {from:e} to {} at t = {to:e}",
                            triple(track.value(from)),
                            triple(value)
                        ),
                        Change::Switch { on, .. } => {
                            format!("protocol[{k}]: {l} {}", if on { "on" } else { "off" })
                        }
                    });
                }
                if let Change::Ramp { to, value, .. } = c
                    && within(to)
                {
                    out.push(format!("protocol[{k}]: {l} reached {}", triple(value)));
                }
            }
        }
        out
    }

    /// The series columns of the targets with their units: `protocol.PATH.x`, `.y`, `.z`
    /// for a value, `protocol.EFFECT` (1 on, 0 off) for a switch.
    pub fn columns(&self, u: &Units) -> Vec<(String, String)> {
        let mut c = Vec::new();
        for track in &self.tracks {
            let unit = match track.target {
                Target::BodyForce => u.force_density(),
                Target::Load(_) => u.force(),
                Target::Interaction(_) => {
                    c.push((format!("protocol.{}", track.label), ONE.to_owned()));
                    continue;
                }
            };
            for axis in ["x", "y", "z"] {
                c.push((format!("protocol.{}.{axis}", track.label), unit.clone()));
            }
        }
        c
    }

    /// The series fields of the values in effect at `sim`'s time, each after a comma.
    pub fn row(&self, sim: &Simulation) -> String {
        let t = sim.time();
        let mut s = String::new();
        for track in &self.tracks {
            let v = track.value(t);
            match track.target {
                Target::Interaction(_) => {
                    let _ = write!(s, ",{}", v.x);
                }
                _ => {
                    let _ = write!(s, ",{:e},{:e},{:e}", v.x, v.y, v.z);
                }
            }
        }
        s
    }

    /// The header fields of [`Protocol::columns`], each after a comma.
    pub fn header(&self, u: &Units) -> String {
        self.columns(u)
            .iter()
            .map(|(c, _)| format!(",{}", csv_field(c)))
            .collect()
    }
}

/// The target a `set` or `ramp` names, with the scene's value.
fn target_of(path: &str, spec: &SceneSpec, sim: &Simulation) -> Result<(Target, Vec3), String> {
    const PATHS: &str = "`fluid.body_force_density` or `loads[K].total`";
    if path == "fluid.body_force_density" {
        return sim
            .fluid()
            .map(|f| (Target::BodyForce, f.lattice.params().body_force_density))
            .ok_or_else(|| format!("`{path}` needs a fluid, and the scene has none"));
    }
    let k = path
        .strip_prefix("loads[")
        .and_then(|r| r.strip_suffix("].total"))
        .and_then(|k| k.parse::<usize>().ok())
        .ok_or_else(|| {
            format!("`{path}` is not a value a protocol changes: {PATHS}; hint: a change of another field applies at a resume (`oif resume DIR --set PATH=VALUE`)")
        })?;
    let load = spec.loads.get(k).ok_or_else(|| {
        format!(
            "`{path}`: the scene has {} load(s) (`loads`), numbered from 0",
            spec.loads.len()
        )
    })?;
    Ok((Target::Load(k), Vec3::from(load.total)))
}
