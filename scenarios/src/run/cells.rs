//! `cells.csv`: the per-cell table of the `table` layout of `record.cells` (docs/SCENES.md,
//! "Outputs"). One row per object per record, in scene order, with the columns [`COLUMNS`];
//! `series.csv` keeps the scene-level columns. Rows are written at the cadence of the series.
//!
//! The shape columns come from the equivalent ellipsoid of the enclosed volume
//! ([`oif_core::measure::volume_moments`]): its semi-axes a ≥ b ≥ c and the deformation
//! (a − c)/(a + c), 0 for a sphere (about 0.6 for a red cell at rest: a measure to compare
//! cells and runs by, not a deformation from rest). They are NaN for an open surface, or a
//! mesh whose enclosed volume is not positive (a folded one), and `volume_error` is NaN for an
//! open surface: the columns stay the same for every row.

use crate::build::Population;
use crate::names::csv_field;
use crate::simulation::Simulation;
use crate::units::{ONE, Units};
use rayon::prelude::*;
use serde_json::{Map, Value, json};
use std::fmt::Write as _;

/// The columns of `cells.csv`, in order.
pub const COLUMNS: [&str; 24] = [
    "step",
    "time",
    "cell",
    "template",
    "centroid_x",
    "centroid_y",
    "centroid_z",
    "velocity_x",
    "velocity_y",
    "velocity_z",
    "extent_x",
    "extent_y",
    "extent_z",
    "area",
    "volume",
    "area_error",
    "volume_error",
    "mean_quality",
    "min_quality",
    "axis_long",
    "axis_mid",
    "axis_short",
    "deformation",
    "energy",
];

/// The unit of column `c` of [`COLUMNS`]; `cell` and `template` are text, with the unit `""`.
fn unit(c: &str, u: &Units) -> String {
    match c {
        "time" => u.time(),
        "cell" | "template" => String::new(),
        "area" => u.area(),
        "volume" => u.volume(),
        "energy" => u.energy(),
        c if c.starts_with("centroid") || c.starts_with("extent") || c.starts_with("axis") => {
            u.length()
        }
        c if c.starts_with("velocity") => u.velocity(),
        _ => ONE.to_owned(),
    }
}

/// The `cells.units.json` document: every column of `cells.csv` mapped to its unit.
pub fn units(u: &Units) -> Value {
    let mut m = Map::new();
    for c in COLUMNS {
        m.insert(c.to_owned(), json!(unit(c, u)));
    }
    Value::Object(m)
}

/// Accumulates `cells.csv` rows.
#[derive(Debug)]
pub struct CellTable {
    text: String,
    /// Per object: its `cell,template` fields, CSV-quoted.
    labels: Vec<String>,
}

impl CellTable {
    /// A table with its header row, of the objects of `populations` (every object of the
    /// scene).
    pub fn new(populations: &[Population], sim: &Simulation) -> Self {
        let mut text = COLUMNS.join(",");
        text.push('\n');
        Self::resumed(text, populations, sim)
    }

    /// A table that continues `text` (the header and rows of a checkpoint).
    pub fn resumed(text: String, populations: &[Population], sim: &Simulation) -> Self {
        let objects = sim.objects();
        let mut labels = vec![String::new(); objects.len()];
        for p in populations {
            let template = if p.template { p.name.as_str() } else { "" };
            for &o in &p.members {
                labels[o] = format!("{},{}", csv_field(&objects[o].name), csv_field(template));
            }
        }
        Self { text, labels }
    }

    /// Appends the rows of the current step, one per object (computed in parallel, appended in
    /// scene order: the same text for any thread count).
    pub fn record(&mut self, sim: &Simulation) {
        let head = format!("{},{:e}", sim.step_count(), sim.time());
        let rows: Vec<String> = (0..sim.objects().len())
            .into_par_iter()
            .map(|o| row(sim, o, &head, &self.labels[o]))
            .collect();
        for r in rows {
            self.text.push_str(&r);
        }
    }

    /// The CSV text.
    pub fn text(&self) -> &str {
        &self.text
    }
}

/// The row of object `o` now, after `head` (`step,time`) and `label` (`cell,template`).
fn row(sim: &Simulation, o: usize, head: &str, label: &str) -> String {
    let s = sim.object_state(o);
    let obj = &sim.objects()[o];
    let x = &sim.particles().positions[obj.range.clone()];
    let axes =
        oif_core::measure::volume_moments(&obj.mesh, x).map_or([f64::NAN; 3], |m| m.semi_axes());
    let deformation = (axes[0] - axes[2]) / (axes[0] + axes[2]);
    let energy: f64 = s.energies.iter().map(|(_, e)| e).sum();
    let mut t = String::with_capacity(400);
    let (c, v, e) = (s.centroid, s.velocity, s.extent);
    write!(
        t,
        "{head},{label},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
        c.x, c.y, c.z, v.x, v.y, v.z, e.x, e.y, e.z
    )
    .ok();
    writeln!(
        t,
        ",{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
        s.area,
        s.volume,
        s.area_error,
        s.volume_error.unwrap_or(f64::NAN),
        s.mean_quality,
        s.min_quality,
        axes[0],
        axes[1],
        axes[2],
        deformation,
        energy
    )
    .ok();
    t
}
