//! The outline picture of a run, `record: (outlines: (normal: z, at: [T1, T2, ..]))`: each
//! object cut by the plane normal to `normal` through the object's initial centroid, at every
//! time of `at` and at the end of the run, drawn in the plane's two other axes (x–y for `z`)
//! over the fluid's solid nodes in those planes. One panel per time, every object in it, so
//! two objects in like channels compare at a glance; written as `outlines.png`, `outlines.svg`
//! and the segments themselves as `outlines.csv`.
//!
//! The cut of a triangle is the segment between the points where its edges cross the plane
//! (linear interpolation of the signed distances; a corner exactly on the plane counts as
//! above it, so a triangle is cut by exactly zero or two of its edges). The solid nodes are
//! drawn as squares of side `agrid` about the node: with halfway bounce-back, the fluid's wall
//! lies on their edges.
//!
//! The recorder is built and validated when the scene is loaded ([`crate::loaded::load`]),
//! from the simulation and the units alone; the runner takes it out of the scene for a run and
//! puts it back.

use crate::error::{BuildError, Near};
use crate::outdir::write_atomic;
use crate::plot::{self, OutlineFigure, OutlinePanel, Segment};
use crate::run_error::RunError;
use crate::simulation::Simulation;
use crate::spec::{Axis, OutlinesSpec, UnitsSpec};
use oif_core::Vec3;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The outlines of every object at one step.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Step of the frame.
    pub step: u64,
    /// Time of the frame.
    pub time: f64,
    /// Per object, the segments (u, v) of its cut, in triangle order.
    pub segments: Vec<Vec<Segment>>,
}

/// The outline recorder of a run.
#[derive(Debug, Clone)]
pub struct Outlines {
    normal: Axis,
    /// The in-plane axes (horizontal, vertical) of the picture.
    axes: [usize; 2],
    /// Per object, the plane's position along `normal`.
    planes: Vec<f64>,
    names: Vec<String>,
    at: Vec<f64>,
    next: usize,
    frames: Vec<Frame>,
    /// The solid nodes' centres (u, v) in any object's plane, and the node spacing.
    solid: Vec<(f64, f64)>,
    agrid: f64,
    /// The fluid box along (u, v), if there is a fluid.
    bounds: Option<[(f64, f64); 2]>,
    units: (String, String),
}

/// The in-plane axes for a plane normal to `normal`: x–y for z, x–z for y, y–z for x.
fn in_plane(normal: Axis) -> [usize; 2] {
    match normal {
        Axis::X => [1, 2],
        Axis::Y => [0, 2],
        Axis::Z => [0, 1],
    }
}

/// The cut of the triangle `p` by the plane `x[axis] = c`, projected on `uv`.
pub fn cut(p: [&Vec3; 3], axis: usize, c: f64, uv: [usize; 2]) -> Option<Segment> {
    let d = p.map(|x| x[axis] - c);
    let mut ends = [(0.0, 0.0); 2];
    let mut n = 0;
    for (i, j) in [(0, 1), (1, 2), (2, 0)] {
        if (d[i] >= 0.0) != (d[j] >= 0.0) {
            let s = d[i] / (d[i] - d[j]);
            let x = p[i] + (p[j] - p[i]) * s;
            ends[n] = (x[uv[0]], x[uv[1]]);
            n += 1;
        }
    }
    (n == 2).then_some(ends)
}

impl Outlines {
    /// A recorder for the simulation `sim` of a scene in `units`: the times must be finite,
    /// ≥ 0 and ascending, and the scene must have objects.
    pub fn new(
        spec: &OutlinesSpec,
        sim: &Simulation,
        units: &UnitsSpec,
    ) -> Result<Self, BuildError> {
        let near = || Near::text("outlines");
        if sim.objects().is_empty() {
            return Err(BuildError::invalid(
                near(),
                "`outlines` draws the objects' cuts, and the scene has no objects".into(),
            ));
        }
        if let Some(t) = spec.at.iter().find(|t| !(t.is_finite() && **t >= 0.0)) {
            return Err(BuildError::invalid(
                near(),
                format!("`outlines.at`: times must be finite and ≥ 0, found {t}"),
            ));
        }
        if let Some(w) = spec.at.windows(2).find(|w| w[0] >= w[1]) {
            return Err(BuildError::invalid(
                near(),
                format!(
                    "`outlines.at`: times must be ascending, found {} before {}",
                    w[0], w[1]
                ),
            ));
        }
        let axis = spec.normal.index();
        let axes = in_plane(spec.normal);
        let planes: Vec<f64> = sim
            .objects()
            .iter()
            .map(|o| o.initial_centroid[axis])
            .collect();
        let (mut solid, mut agrid, mut bounds) = (Vec::new(), 1.0, None);
        if let Some(f) = sim.fluid() {
            let l = &f.lattice;
            let grid = l.grid();
            let (origin, a) = l.image_geometry();
            agrid = a;
            let lo = |k: usize| origin[k] - 0.5 * a;
            bounds = Some(axes.map(|k| (lo(k), lo(k) + grid[k] as f64 * a)));
            // The node layer nearest to each plane (clamped into the box).
            let mut layers: Vec<usize> = planes
                .iter()
                .map(|c| {
                    let k = ((c - origin[axis]) / a).round().max(0.0) as usize;
                    k.min(grid[axis] - 1)
                })
                .collect();
            layers.sort_unstable();
            layers.dedup();
            let flags = l.flags();
            let index = |n: [usize; 3]| n[0] + grid[0] * (n[1] + grid[1] * n[2]);
            for j in 0..grid[axes[1]] {
                for i in 0..grid[axes[0]] {
                    let is_solid = layers.iter().any(|&k| {
                        let mut n = [0; 3];
                        n[axis] = k;
                        n[axes[0]] = i;
                        n[axes[1]] = j;
                        flags[index(n)] != 0
                    });
                    if is_solid {
                        solid.push((
                            origin[axes[0]] + i as f64 * a,
                            origin[axes[1]] + j as f64 * a,
                        ));
                    }
                }
            }
        }
        Ok(Self {
            normal: spec.normal,
            axes,
            planes,
            names: sim.objects().iter().map(|o| o.name.clone()).collect(),
            at: spec.at.clone(),
            next: 0,
            frames: Vec::new(),
            solid,
            agrid,
            bounds,
            units: (units.length.clone(), units.time.clone()),
        })
    }

    /// The frames recorded so far.
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// How far the recording got: the number of `at` times taken and the frames (what a
    /// checkpoint saves).
    pub fn progress(&self) -> (usize, &[Frame]) {
        (self.next, &self.frames)
    }

    /// Continues a recording from a checkpoint's [`Outlines::progress`].
    pub fn resume_from(&mut self, next: usize, frames: Vec<Frame>) {
        self.next = next.min(self.at.len());
        self.frames = frames;
    }

    /// The times of `at` not reached (yet).
    pub fn pending(&self) -> &[f64] {
        &self.at[self.next..]
    }

    fn take(&mut self, sim: &Simulation) {
        if self
            .frames
            .last()
            .is_some_and(|f| f.step == sim.step_count())
        {
            return;
        }
        let x = &sim.particles().positions;
        let axis = self.normal.index();
        let segments = sim
            .objects()
            .iter()
            .zip(&self.planes)
            .map(|(o, &c)| {
                let x = &x[o.range.clone()];
                o.mesh
                    .triangles()
                    .iter()
                    .filter_map(|t| {
                        let [a, b, d] = t.0;
                        cut([&x[a], &x[b], &x[d]], axis, c, self.axes)
                    })
                    .collect()
            })
            .collect();
        self.frames.push(Frame {
            step: sim.step_count(),
            time: sim.time(),
            segments,
        });
    }

    /// Takes the frames whose time has come (the first step within half a step of it).
    pub fn observe(&mut self, sim: &Simulation) {
        while self
            .at
            .get(self.next)
            .is_some_and(|&t| sim.time() + 0.5 * sim.dt() >= t)
        {
            self.take(sim);
            self.next += 1;
        }
    }

    /// Takes the frame of the run's end.
    pub fn finish(&mut self, sim: &Simulation) {
        self.take(sim);
    }

    /// The `outlines.csv` text: `step,time,object,u0,v0,u1,v1` with the plane's axes named.
    pub fn csv(&self) -> String {
        let [u, v] = self.axes.map(|k| ["x", "y", "z"][k]);
        let mut t = format!("step,time,object,{u}0,{v}0,{u}1,{v}1\n");
        for f in &self.frames {
            for (name, segs) in self.names.iter().zip(&f.segments) {
                for [(a, b), (c, d)] in segs {
                    let name = crate::names::csv_field(name);
                    writeln!(t, "{},{:e},{name},{a:e},{b:e},{c:e},{d:e}", f.step, f.time).ok();
                }
            }
        }
        t
    }

    /// Writes `outlines.csv`, `outlines.png` and `outlines.svg` into `dir`; returns the paths
    /// of the two pictures.
    pub fn write(&self, dir: &Path) -> Result<[PathBuf; 2], RunError> {
        write_atomic(&dir.join("outlines.csv"), self.csv().as_bytes())?;
        let names = ["x", "y", "z"];
        let (len, time) = &self.units;
        let planes: Vec<String> = self
            .names
            .iter()
            .zip(&self.planes)
            .map(|(n, c)| {
                format!(
                    "{n} at {} = {}",
                    self.normal.name(),
                    (c * 1e6).round() / 1e6
                )
            })
            .collect();
        let fig = OutlineFigure {
            title: format!("outlines in the planes {}", planes.join(", ")),
            axis_labels: self.axes.map(|k| format!("{} ({len})", names[k])),
            labels: self.names.clone(),
            solid: self.solid.clone(),
            cell: self.agrid,
            bounds: self.bounds,
            panels: self
                .frames
                .iter()
                .map(|f| OutlinePanel {
                    // NOTE: the time is a sum of steps; rounded, 200 does not print as 199.99999999999.
                    title: format!(
                        "t = {} {time} (step {})",
                        (f.time * 1e6).round() / 1e6,
                        f.step
                    ),
                    segments: f.segments.clone(),
                })
                .collect(),
        };
        let stem = dir.join("outlines");
        plot::write_outlines(&stem, &fig)?;
        Ok([stem.with_extension("png"), stem.with_extension("svg")])
    }
}
