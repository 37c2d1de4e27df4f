//! The knobs of a sweep: `--vary PATH=V1,V2,…`, each value turned into the `--set` overrides
//! ([`crate::overrides`]) that one member applies to the scene's text.
//!
//! A PATH is any field path of `--set` (`dt`, `fluid.collision`, `objects[0].mesh.level`,
//! `integrator`), or one of two derived knobs that are not plain fields:
//!
//! - `fluid.resolution=R`: the lattice refined by the factor R with the box fixed in physical
//!   units: `fluid.grid` × R (each side must stay a whole number), `fluid.agrid` / R and, in
//!   diffusive scaling, `fluid.tau` / R² and (when the scene sets it) `dt` / R², so that the
//!   lattice viscosity ν·tau/agrid² and the relaxation times stay those of the scene and only
//!   the grid changes. Counts in steps follow the time step: `stop: steps(N)` and a
//!   convergence rule's `max_steps` become N·R², `record.series_every` and `record.vtk_every`
//!   are multiplied by R² (rounded), so that the same physical times are run and recorded.
//!   Boundaries, objects and the initial flow are in physical units and stay.
//! - `time_step=DT`: `dt` = DT with the run's physical times kept: the counts in steps follow
//!   as for `fluid.resolution`, scaled by dt/DT with dt the scene's own (`stop: steps(N)`, a
//!   convergence rule's `max_steps`, `record.series_every` and `vtk_every`), so that the same
//!   times are run and the series rows fall at the same times (a fitted rate compares like with
//!   like). The scene must set `dt`.
//! - `mesh.level=L`: the subdivision level of every object whose mesh has one (`icosphere`,
//!   `ellipsoid`, `rbc`). The moduli are left as written (per element, as the scene states
//!   them); a study that wants the same continuum at every level must choose moduli that are.
//!
//! Each knob has a sense, the mesh spacing h its value stands for, which the error estimate
//! ([`super::estimate`]) needs: h = 1/R for `fluid.resolution` (and a path ending in
//! `resolution`), h = 2^−L for a path ending in `level` (an icosphere level halves the edge),
//! and h = the value itself otherwise (`dt`, `fluid.agrid`, `fluid.tau`).

use crate::overrides::{self, FieldPath, Kind, Node, Override, Segment};
use crate::scene::SceneSource;
use std::fmt;

/// The derived knobs, with what each does (for messages).
pub const DERIVED: [(&str, &str); 3] = [
    (
        "fluid.resolution",
        "refine the lattice by R with the box fixed (grid×R, agrid/R, tau/R², dt/R²)",
    ),
    (
        "time_step",
        "dt with the physical times kept (step counts of stop and record × dt/DT)",
    ),
    (
        "mesh.level",
        "the subdivision level of every object's icosphere/ellipsoid/rbc mesh",
    ),
];

/// How a knob's value maps to a spacing h (smaller h: finer).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sense {
    /// h = value (a time step, a grid spacing).
    Value,
    /// h = 1/value (a resolution).
    Inverse,
    /// h = 2^−value (a subdivision level).
    Level,
}

impl Sense {
    /// The spacing that `value` stands for.
    pub fn spacing(self, value: f64) -> f64 {
        match self {
            Sense::Value => value,
            Sense::Inverse => 1.0 / value,
            Sense::Level => (-value).exp2(),
        }
    }
}

/// What a knob sets.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// A field of the scene.
    Field(FieldPath),
    /// `fluid.resolution`.
    Resolution,
    /// `mesh.level`.
    MeshLevel,
    /// `time_step`.
    TimeStep,
}

/// One `--vary PATH=V1,V2,…`.
#[derive(Debug, Clone, PartialEq)]
pub struct Knob {
    /// The path as written.
    pub name: String,
    /// What it sets.
    pub target: Target,
    /// The values, RON text, in the order given.
    pub values: Vec<String>,
    /// The spacing each value stands for.
    pub sense: Sense,
}

/// Why a `--vary` cannot be used (exit status 2).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KnobError(pub String);

impl fmt::Display for KnobError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl Knob {
    /// Parses `PATH=V1,V2,…` (commas inside `( )`, `[ ]` or quotes do not split).
    pub fn parse(arg: &str) -> Result<Self, KnobError> {
        let bad = |m: &str| KnobError(format!("--vary {arg}: {m}"));
        let (path, list) = arg
            .split_once('=')
            .ok_or_else(|| bad("expected PATH=V1,V2,…, e.g. `dt=0.01,0.005`"))?;
        let path = path.trim();
        let values: Vec<String> = split_top_level(list)
            .into_iter()
            .map(|v| v.trim().to_owned())
            .collect();
        if values.iter().any(String::is_empty) {
            return Err(bad("a value in the list is empty"));
        }
        for v in &values {
            overrides::check_single_value(v)
                .map_err(|m| bad(&format!("`{v}` is not one RON value: {m}")))?;
        }
        let (target, sense) = match path {
            "fluid.resolution" => (Target::Resolution, Sense::Inverse),
            "mesh.level" => (Target::MeshLevel, Sense::Level),
            "time_step" => (Target::TimeStep, Sense::Value),
            _ => {
                let p = FieldPath::parse(path).map_err(|m| bad(&m))?;
                let sense = match p.0.last() {
                    Some(Segment::Field(n)) if n == "level" => Sense::Level,
                    Some(Segment::Field(n)) if n == "resolution" => Sense::Inverse,
                    _ => Sense::Value,
                };
                (Target::Field(p), sense)
            }
        };
        if matches!(
            target,
            Target::Resolution | Target::MeshLevel | Target::TimeStep
        ) {
            for v in &values {
                let ok = v.parse::<f64>().is_ok_and(|x| x.is_finite() && x > 0.0);
                if !ok {
                    return Err(bad(&format!("`{v}` is not a positive number")));
                }
            }
        }
        Ok(Self {
            name: path.to_owned(),
            target,
            values,
            sense,
        })
    }

    /// The value `k` as a number, if it is one.
    pub fn number(&self, k: usize) -> Option<f64> {
        self.values[k].parse::<f64>().ok().filter(|x| x.is_finite())
    }

    /// The overrides that set value `k` of this knob in `src`.
    pub fn overrides(&self, src: &SceneSource, k: usize) -> Result<Vec<Override>, KnobError> {
        let value = &self.values[k];
        let arg = format!("{}={value}", self.name);
        let err = |m: String| KnobError(format!("--vary {arg}: {m}"));
        match &self.target {
            Target::Field(path) => Ok(vec![Override {
                path: path.clone(),
                value: value.clone(),
            }]),
            Target::Resolution => {
                let r: f64 = value.parse().map_err(|_| err("not a number".into()))?;
                resolution(&src.text, r).map_err(err)
            }
            Target::MeshLevel => {
                let l: u32 = value
                    .parse()
                    .map_err(|_| err("a mesh level is a whole number ≥ 0".into()))?;
                mesh_level(&src.text, l).map_err(err)
            }
            Target::TimeStep => {
                let dt: f64 = value.parse().map_err(|_| err("not a number".into()))?;
                time_step(&src.text, dt).map_err(err)
            }
        }
    }
}

/// Splits at commas outside brackets and quotes.
fn split_top_level(s: &str) -> Vec<&str> {
    let (mut depth, mut quoted, mut start) = (0i32, false, 0);
    let mut out = Vec::new();
    for (i, c) in s.char_indices() {
        match c {
            '"' => quoted = !quoted,
            '(' | '[' | '{' if !quoted => depth += 1,
            ')' | ']' | '}' if !quoted => depth -= 1,
            ',' if !quoted && depth == 0 => {
                out.push(&s[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&s[start..]);
    out
}

fn field<'a>(node: &'a Node, name: &str) -> Option<&'a Node> {
    match &node.kind {
        Kind::Struct { fields, .. } => fields.iter().find(|(n, _)| n == name).map(|(_, v)| v),
        _ => None,
    }
}

fn number(text: &str, node: &Node) -> Option<f64> {
    text[node.span.clone()].trim().parse().ok()
}

/// A float as RON text that reads back to the same bits.
fn ron_float(x: f64) -> String {
    let s = format!("{x:?}");
    if s.contains(['.', 'e', 'E']) {
        s
    } else {
        format!("{s}.0")
    }
}

fn ov(path: &str, value: String) -> Result<Override, String> {
    Ok(Override {
        path: FieldPath::parse(path)?,
        value,
    })
}

/// A count in steps scaled by `s`, at least 1.
fn scaled_steps(n: f64, s: f64) -> String {
    format!("{}", ((n * s).round() as u64).max(1))
}

/// The overrides of `fluid.resolution=r` (module docs).
fn resolution(text: &str, r: f64) -> Result<Vec<Override>, String> {
    let root = overrides::parse_tree(text).map_err(|m| format!("cannot read the scene: {m}"))?;
    let fluid = field(&root, "fluid").ok_or("the scene has no `fluid` to refine")?;
    // `fluid: Some((…))` is a newtype around the struct.
    let fluid = match &fluid.kind {
        Kind::Tuple { items, .. } if items.len() == 1 => &items[0],
        _ => fluid,
    };
    let need = |name: &str| {
        field(fluid, name)
            .and_then(|n| number(text, n).map(|x| (n, x)))
            .ok_or(format!("the scene's fluid has no numeric `{name}`"))
    };
    let grid = field(fluid, "grid").ok_or("the scene's fluid has no `grid`")?;
    let Kind::Tuple { items, .. } = &grid.kind else {
        return Err("the fluid's `grid` is not a tuple (nx, ny, nz)".into());
    };
    let mut sides = Vec::new();
    for it in items {
        let n = number(text, it).ok_or("the fluid's `grid` holds a non-number")?;
        let m = n * r;
        if (m - m.round()).abs() > 1e-9 || m.round() < 1.0 {
            return Err(format!(
                "grid side {n} × {r} = {m} is not a whole number of nodes; valid factors make every side of `fluid.grid` whole"
            ));
        }
        sides.push(format!("{}", m.round() as u64));
    }
    let (_, agrid) = need("agrid")?;
    let (_, tau) = need("tau")?;
    let s = r * r;
    let mut out = vec![
        ov("fluid.grid", format!("({})", sides.join(", ")))?,
        ov("fluid.agrid", ron_float(agrid / r))?,
        ov("fluid.tau", ron_float(tau / s))?,
    ];
    if let Some(dt) = field(&root, "dt").and_then(|n| number(text, n)) {
        out.push(ov("dt", ron_float(dt / s))?);
    }
    out.extend(step_counts(text, &root, s)?);
    Ok(out)
}

/// The overrides that multiply the scene's counts in steps by `s` (module docs): `stop:
/// steps(N)`, a convergence rule's `max_steps`, `record.series_every` and `vtk_every`.
fn step_counts(text: &str, root: &Node, s: f64) -> Result<Vec<Override>, String> {
    let mut out = Vec::new();
    if let Some(stop) = field(root, "stop") {
        match &stop.kind {
            Kind::Tuple { tag, items, .. }
                if tag.as_deref() == Some("steps") && items.len() == 1 =>
            {
                if let Some(n) = number(text, &items[0]) {
                    out.push(ov("stop.0", scaled_steps(n, s))?);
                }
            }
            Kind::Struct { .. } => {
                if let Some(n) = field(stop, "max_steps").and_then(|n| number(text, n)) {
                    out.push(ov("stop.max_steps", scaled_steps(n, s))?);
                }
            }
            _ => {}
        }
    }
    if let Some(record) = field(root, "record") {
        for name in ["series_every", "vtk_every"] {
            if let Some(n) = field(record, name).and_then(|n| number(text, n)) {
                out.push(ov(&format!("record.{name}"), scaled_steps(n, s))?);
            }
        }
    }
    Ok(out)
}

/// The overrides of `time_step=dt` (module docs).
fn time_step(text: &str, dt: f64) -> Result<Vec<Override>, String> {
    let root = overrides::parse_tree(text).map_err(|m| format!("cannot read the scene: {m}"))?;
    let own = field(&root, "dt")
        .and_then(|n| number(text, n))
        .filter(|d| *d > 0.0)
        .ok_or("the scene sets no numeric `dt` to scale the step counts from; vary `dt` instead")?;
    let mut out = vec![ov("dt", ron_float(dt))?];
    out.extend(step_counts(text, &root, own / dt)?);
    Ok(out)
}

/// The overrides of `mesh.level=l` (module docs).
fn mesh_level(text: &str, l: u32) -> Result<Vec<Override>, String> {
    let root = overrides::parse_tree(text).map_err(|m| format!("cannot read the scene: {m}"))?;
    let mut out = Vec::new();
    if let Some(Node {
        kind: Kind::List(objects),
        ..
    }) = field(&root, "objects")
    {
        for (i, o) in objects.iter().enumerate() {
            if field(o, "mesh").and_then(|m| field(m, "level")).is_some() {
                out.push(ov(&format!("objects[{i}].mesh.level"), l.to_string())?);
            }
        }
    }
    if out.is_empty() {
        return Err(
            "no object of the scene has a mesh with a `level` (icosphere, ellipsoid, rbc)".into(),
        );
    }
    Ok(out)
}

/// The `--vary` entry of the `time_step` knob over `dts`, each written in full (Rust's `{:?}`
/// of an f64, which parses back to the same value): `time_step=0.4,0.2,0.1`.
pub fn vary_time_step(dts: &[f64]) -> String {
    let values: Vec<String> = dts.iter().map(|d| format!("{d:?}")).collect();
    format!("time_step={}", values.join(","))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SLAB: &str = "(name: \"s\", fluid: (grid: (4, 11, 4), agrid: 1.0, tau: 0.1, density: 1.0, kinematic_viscosity: 1.0), stop: steps(450), record: (series_every: 10))";

    #[test]
    fn values_split_at_top_level_commas_only() {
        let k = Knob::parse("fluid.collision=bgk,trt(magic: 0.25),(1, 2)").unwrap();
        assert_eq!(k.values, ["bgk", "trt(magic: 0.25)", "(1, 2)"]);
        assert_eq!(k.sense, Sense::Value);
        assert_eq!(
            Knob::parse("objects[0].mesh.level=2,3").unwrap().sense,
            Sense::Level
        );
    }

    #[test]
    fn resolution_refines_the_grid_with_the_box_and_the_lattice_viscosity_fixed() {
        let src = SceneSource::from_text("s", SLAB.into());
        let k = Knob::parse("fluid.resolution=1,2").unwrap();
        let o: Vec<String> = k
            .overrides(&src, 1)
            .unwrap()
            .iter()
            .map(ToString::to_string)
            .collect();
        assert_eq!(
            o,
            [
                "fluid.grid=(8, 22, 8)",
                "fluid.agrid=0.5",
                "fluid.tau=0.025",
                "stop[0]=1800",
                "record.series_every=40"
            ]
        );
        let bad = Knob::parse("fluid.resolution=1.3").unwrap();
        let e = bad.overrides(&src, 0).unwrap_err();
        assert!(e.0.contains("not a whole number"), "{e}");
    }

    #[test]
    fn time_step_keeps_the_physical_times() {
        let text = "(dt: 0.4, stop: steps(450), record: (series_every: 10, vtk_every: 45))";
        let src = SceneSource::from_text("s", text.into());
        let k = Knob::parse("time_step=0.4,0.1").unwrap();
        assert_eq!(k.sense, Sense::Value);
        let o: Vec<String> = k
            .overrides(&src, 1)
            .unwrap()
            .iter()
            .map(ToString::to_string)
            .collect();
        assert_eq!(
            o,
            [
                "dt=0.1",
                "stop[0]=1800",
                "record.series_every=40",
                "record.vtk_every=180"
            ]
        );
        let conv = "(dt: 0.05, stop: converged(max_force: 1e-6, max_steps: 40000))";
        let src = SceneSource::from_text("s", conv.into());
        let o = k.overrides(&src, 1).unwrap();
        assert_eq!(o[1].to_string(), "stop.max_steps=20000");
        let none = SceneSource::from_text("s", SLAB.into());
        let e = k.overrides(&none, 0).unwrap_err();
        assert!(e.0.contains("sets no numeric `dt`"), "{e}");
    }

    #[test]
    fn mesh_level_needs_an_object_with_a_level() {
        let src = SceneSource::from_text("s", SLAB.into());
        let e = Knob::parse("mesh.level=2")
            .unwrap()
            .overrides(&src, 0)
            .unwrap_err();
        assert!(e.0.contains("no object"), "{e}");
        let cell = "(objects: [(name: \"a\", mesh: icosphere(level: 3)), (name: \"b\", mesh: tetrahedron)])";
        let src = SceneSource::from_text("s", cell.into());
        let o = Knob::parse("mesh.level=2")
            .unwrap()
            .overrides(&src, 0)
            .unwrap();
        assert_eq!(o.len(), 1);
        assert_eq!(o[0].to_string(), "objects[0].mesh.level=2");
    }
}
