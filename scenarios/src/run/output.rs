//! The output contract (DESIGN.md): `summary.json`, `series.csv`, `vtk/*.vtp` + `.pvd`.
//! Every file is written to a temporary name and renamed, so no half-written file is left.

use crate::fluid::FluidState;
use crate::loaded::Scene;
use crate::run_error::RunError;
use crate::simulation::Simulation;
use crate::spec::{ProfileSpec, VtkFormat};
use crate::units::{ONE, Units};
use crate::vtk::{Document, Values};
use serde_json::{Map, Value, json};
use std::fmt::Write as _;
use std::path::PathBuf;

use crate::outdir::write_atomic;

/// The `summary.json` document of the current state. `converged` is whether a convergence stop
/// rule was met; for a rule with a fixed end (`steps`, `time`) it is written as `null`, since
/// such a run has nothing to converge to.
pub fn summary(scene: &Scene, wall_seconds: f64, converged: bool) -> Value {
    let sim = &scene.sim;
    let names = sim.plan().names();
    let mut effect_seconds = Map::new();
    for (n, s) in names.iter().zip(sim.effect_seconds()) {
        effect_seconds.insert(n.clone(), json!(s));
    }
    let objects: Vec<Value> = sim
        .objects()
        .iter()
        .enumerate()
        .map(|(o, obj)| {
            let st = sim.object_state(o);
            let d = st.centroid - obj.initial_centroid;
            let mut energies = Map::new();
            // A modulus listed twice has two energies: named apart (`NAME#2`).
            let names = crate::names::apart(st.energies.iter().map(|(n, _)| *n));
            for (name, (_, e)) in names.into_iter().zip(&st.energies) {
                energies.insert(name, json!(e));
            }
            json!({
                "name": obj.name,
                "nodes": obj.mesh.nodes(),
                "triangles": obj.mesh.triangles().len(),
                "centroid": [st.centroid.x, st.centroid.y, st.centroid.z],
                "centroid_displacement": [d.x, d.y, d.z],
                "velocity": [st.velocity.x, st.velocity.y, st.velocity.z],
                "extent": [st.extent.x, st.extent.y, st.extent.z],
                "area": st.area,
                "volume": st.volume,
                "area_error": st.area_error,
                "volume_error": st.volume_error,
                "mean_quality": st.mean_quality,
                "min_quality": st.min_quality,
                "mean_sphere_distance": st.mean_sphere_distance,
                "energies": energies,
            })
        })
        .collect();
    let units = Units::new(&scene.units);
    // Objects coupled to the fluid change its flow: no analytic field to compare with.
    let coupled = names.iter().any(|n| n.starts_with("coupling/"));
    let fluid = sim.fluid().map(|f| {
        let mut v = fluid_summary(f);
        if !coupled && let Some(a) = analytic_summary(f) {
            v["analytic"] = a;
        }
        v
    });
    json!({
        "scene": scene.name,
        "units": units.json(),
        "quantity_units": quantity_units(&units),
        "steps": sim.step_count(),
        "time": sim.time(),
        "wall_seconds": wall_seconds,
        "converged": if scene.stop.is_convergence() { json!(converged) } else { Value::Null },
        "effects": names,
        "effect_seconds": effect_seconds,
        "objects": objects,
        "fluid": fluid,
        "interactions": sim
            .interaction_energies()
            .into_iter()
            .map(|(name, e)| json!({"name": name, "energy": e}))
            .collect::<Vec<_>>(),
    })
}

/// The `quantity_units` object of `summary.json`: the unit of every number it reports, keyed
/// by its path (`objects.area` is the `area` of every entry of `objects`).
fn quantity_units(u: &Units) -> Value {
    let one = ONE.to_owned();
    let pairs = [
        ("time", u.time()),
        ("wall_seconds", "s".to_owned()),
        ("effect_seconds", "s".to_owned()),
        ("objects.centroid", u.length()),
        ("objects.centroid_displacement", u.length()),
        ("objects.velocity", u.velocity()),
        ("objects.extent", u.length()),
        ("objects.area", u.area()),
        ("objects.volume", u.volume()),
        ("objects.area_error", one.clone()),
        ("objects.volume_error", one.clone()),
        ("objects.mean_quality", one.clone()),
        ("objects.min_quality", one.clone()),
        ("objects.mean_sphere_distance", u.length()),
        ("objects.energies", u.energy()),
        ("fluid.agrid", u.length()),
        ("fluid.tau", u.time()),
        ("fluid.density", u.density()),
        ("fluid.kinematic_viscosity", u.kinematic_viscosity()),
        ("fluid.body_force_density", u.force_density()),
        ("fluid.tau_plus", one.clone()),
        ("fluid.tau_minus", one.clone()),
        ("fluid.mass", u.mass()),
        ("fluid.initial_mass", u.mass()),
        ("fluid.max_velocity", u.velocity()),
        ("fluid.mach_estimate", one.clone()),
        ("fluid.analytic.time", u.time()),
        ("fluid.analytic.peak", u.velocity()),
        ("fluid.analytic.l2_error", one.clone()),
        ("fluid.analytic.max_error", one),
    ];
    let mut m = Map::new();
    for (k, v) in pairs {
        m.insert(k.to_owned(), json!(v));
    }
    Value::Object(m)
}

/// The `fluid` object of `summary.json` (scene units).
fn fluid_summary(f: &FluidState) -> Value {
    let l = &f.lattice;
    let p = l.params();
    let r = &f.report;
    let b = p.body_force_density;
    json!({
        "grid": l.grid(),
        "agrid": p.agrid,
        "tau": p.tau,
        "density": p.density,
        "kinematic_viscosity": p.kinematic_viscosity,
        "body_force_density": [b.x, b.y, b.z],
        "collision": r.collision,
        "precision": l.precision().to_string(),
        "tau_plus": r.tau_plus,
        "tau_minus": r.tau_minus,
        "fluid_nodes": r.fluid_nodes,
        "boundary_nodes": r.boundary_nodes,
        "lb_steps": l.steps(),
        "mass": l.total_mass(),
        "initial_mass": f.initial_mass,
        "max_velocity": l.max_velocity(),
        "mach_estimate": r.mach_estimate,
    })
}

/// The `fluid.analytic` object of `summary.json` ([`crate::analytic`]): the flow recognised,
/// the time, the analytic peak speed and the relative L2 and max errors of the lattice's
/// velocity field against it. `None` when the set-up has no analytic field.
fn analytic_summary(f: &FluidState) -> Option<Value> {
    let flow = f.analytic.as_ref()?;
    let c = crate::analytic::compare(&*f.lattice, flow)?;
    Some(json!({
        "flow": flow.name(),
        "time": c.time,
        "peak": c.peak,
        "l2_error": c.l2_error,
        "max_error": c.max_error,
    }))
}

/// The `profile.csv` text: a header `AXIS,uCOMPONENT` (e.g. `y,ux`), then one row per layer of
/// nodes with fluid: the layer's position and the mean velocity component over its fluid
/// nodes (scene units).
pub fn profile_csv(f: &FluidState, p: &ProfileSpec) -> String {
    let mut t = format!("{},u{}\n", p.axis.name(), p.component.name());
    for pt in f
        .lattice
        .velocity_profile(p.axis.index(), p.component.index())
    {
        writeln!(t, "{:e},{:e}", pt.position, pt.value).ok();
    }
    t
}

/// Accumulates `series.csv` rows.
#[derive(Debug, Default)]
pub struct Series {
    text: String,
    /// Every column's name and unit, in column order.
    columns: Vec<(String, String)>,
    /// The suspension observables appended to each row (`crate::suspension`).
    suspension: Option<crate::spec::SuspensionSpec>,
    /// Whether each object has its columns (the `columns` layout of `record.cells`; in the
    /// `table` layout they are rows of `cells.csv`, [`crate::cells`]).
    per_object: bool,
    /// The protocol whose values in effect end each row (`crate::protocol`).
    protocol: Option<crate::protocol::Protocol>,
}

/// The `series.csv` columns of `sim` with their units; the objects' own only with
/// `per_object`.
fn series_columns(sim: &Simulation, u: &Units, per_object: bool) -> Vec<(String, String)> {
    let mut c = vec![
        ("step".to_owned(), ONE.to_owned()),
        ("time".to_owned(), u.time()),
        ("max_force".to_owned(), u.force()),
        ("max_velocity".to_owned(), u.velocity()),
    ];
    if sim.fluid().is_some() {
        c.push(("fluid.mass".to_owned(), u.mass()));
        c.push(("fluid.max_velocity".to_owned(), u.velocity()));
    }
    for o in sim.objects().iter().filter(|_| per_object) {
        let n = &o.name;
        let (l, v) = (u.length(), u.velocity());
        let per_object = [
            ("area", u.area()),
            ("volume", u.volume()),
            ("centroid_x", l.clone()),
            ("centroid_y", l.clone()),
            ("centroid_z", l.clone()),
            ("mean_quality", ONE.to_owned()),
            ("min_quality", ONE.to_owned()),
            ("velocity_x", v.clone()),
            ("velocity_y", v.clone()),
            ("velocity_z", v),
            ("extent_x", l.clone()),
            ("extent_y", l.clone()),
            ("extent_z", l),
            ("area_error", ONE.to_owned()),
            ("volume_error", ONE.to_owned()),
        ];
        for (q, unit) in per_object {
            c.push((format!("{n}.{q}"), unit));
        }
        for m in crate::names::apart(o.forces.moduli().iter().map(|m| m.name())) {
            c.push((format!("{n}.energy.{m}"), u.energy()));
        }
    }
    for i in sim.interactions() {
        c.push((format!("interactions.energy.{}", i.name()), u.energy()));
    }
    c
}

impl Series {
    /// A series with its header row; `units` gives the unit of each column, `per_object`
    /// whether the objects have their own columns ([`Series::per_object`]).
    pub fn new(sim: &Simulation, units: &Units, per_object: bool) -> Self {
        let columns = series_columns(sim, units, per_object);
        let mut h = columns
            .iter()
            // NOTE: a name may hold a comma or a quote: each column is quoted as RFC 4180 says.
            .map(|(c, _)| crate::names::csv_field(c))
            .collect::<Vec<_>>()
            .join(",");
        h.push('\n');
        Self {
            text: h,
            columns,
            suspension: None,
            per_object,
            protocol: None,
        }
    }

    /// Adds the columns of `protocol` (after every other column), as
    /// [`Series::with_suspension`] adds its own.
    pub fn with_protocol(mut self, protocol: crate::protocol::Protocol, units: &Units) -> Self {
        let header_only = self.text.matches('\n').count() == 1 && self.text.ends_with('\n');
        if header_only {
            self.text.pop();
            self.text.push_str(&protocol.header(units));
            self.text.push('\n');
        }
        self.columns.extend(protocol.columns(units));
        self.protocol = Some(protocol);
        self
    }

    /// The series of `scene`, in its layout of `record.cells`, with its suspension and
    /// protocol columns: new, or continuing `resumed` (a checkpoint's text).
    pub fn of_scene(scene: &crate::loaded::Scene, units: &Units, resumed: Option<String>) -> Self {
        let per_object = Self::per_object(&scene.record);
        let mut s = match resumed {
            Some(text) => Self::resumed(text, &scene.sim, units, per_object),
            None => Self::new(&scene.sim, units, per_object),
        };
        if let Some(spec) = scene.record.suspension {
            s = s.with_suspension(&scene.sim, spec, units);
        }
        if let Some(p) = &scene.protocol {
            s = s.with_protocol(p.clone(), units);
        }
        s
    }

    /// Whether the objects of a scene recorded with `record` have their own columns: in the
    /// `columns` layout of `record.cells`.
    pub fn per_object(record: &crate::build::Record) -> bool {
        record.populations.is_none()
    }

    /// Adds the suspension columns of `spec` (after every other column). On a series that
    /// holds only its header the header is rewritten; a resumed series' text has them.
    pub fn with_suspension(
        mut self,
        sim: &Simulation,
        spec: crate::spec::SuspensionSpec,
        units: &Units,
    ) -> Self {
        let extra = crate::suspension::columns(sim, &spec, units);
        let header_only = self.text.matches('\n').count() == 1 && self.text.ends_with('\n');
        if header_only {
            self.text.pop();
            for (c, _) in &extra {
                self.text.push(',');
                self.text.push_str(&crate::names::csv_field(c));
            }
            self.text.push('\n');
        }
        self.columns.extend(extra);
        self.suspension = Some(spec);
        self
    }

    /// The `series.units.json` document: an object mapping every column to its unit.
    pub fn units(&self) -> Value {
        let mut m = Map::new();
        for (c, u) in &self.columns {
            m.insert(c.clone(), json!(u));
        }
        Value::Object(m)
    }

    /// A series that continues `text` (the header and rows of a checkpoint) of `sim`, whose
    /// columns have `units`.
    pub fn resumed(text: String, sim: &Simulation, units: &Units, per_object: bool) -> Self {
        Self {
            text,
            columns: series_columns(sim, units, per_object),
            suspension: None,
            per_object,
            protocol: None,
        }
    }

    /// Appends the row of the current step.
    pub fn record(&mut self, sim: &Simulation) {
        let (f, v) = sim.max_force_and_velocity();
        let t = &mut self.text;
        write!(t, "{},{:e},{:e},{:e}", sim.step_count(), sim.time(), f, v).ok();
        if let Some(fl) = sim.fluid() {
            write!(
                t,
                ",{:e},{:e}",
                fl.lattice.total_mass(),
                fl.lattice.max_velocity()
            )
            .ok();
        }
        for o in (0..sim.objects().len()).filter(|_| self.per_object) {
            let s = sim.object_state(o);
            write!(
                t,
                ",{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
                s.area,
                s.volume,
                s.centroid.x,
                s.centroid.y,
                s.centroid.z,
                s.mean_quality,
                s.min_quality
            )
            .ok();
            let (u, e) = (s.velocity, s.extent);
            write!(
                t,
                ",{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
                u.x,
                u.y,
                u.z,
                e.x,
                e.y,
                e.z,
                s.area_error,
                // NOTE: an open surface has no rest volume; NaN keeps the column count fixed.
                s.volume_error.unwrap_or(f64::NAN)
            )
            .ok();
            for (_, e) in &s.energies {
                write!(t, ",{e:e}").ok();
            }
        }
        for (_, e) in sim.interaction_energies() {
            write!(t, ",{e:e}").ok();
        }
        if let Some(spec) = &self.suspension {
            t.push_str(&crate::suspension::row(sim, spec));
        }
        if let Some(p) = &self.protocol {
            t.push_str(&p.row(sim));
        }
        t.push('\n');
    }

    /// The CSV text.
    pub fn text(&self) -> &str {
        &self.text
    }
}

/// The files of one `.pvd` collection: the (time, file name) of each, in the order written.
pub type Collection = Vec<(f64, String)>;

/// One ParaView collection of objects: `vtk/STEM.pvd` listing the files `STEM_STEP.vtp`.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// The file stem ([`crate::names::file_stem`] of the object's or population's name).
    pub stem: String,
    /// Its objects, in scene order.
    pub members: Vec<usize>,
    /// Whether its files hold the `cell` arrays of the `table` layout (even for one member).
    pub table: bool,
}

/// The collections of `sim` recorded with `record`: one per object in the `columns` layout of
/// `record.cells`, one per population ([`crate::build::Population`]) in the `table` layout.
pub fn groups(sim: &Simulation, record: &crate::build::Record) -> Vec<Group> {
    match &record.populations {
        None => sim
            .objects()
            .iter()
            .enumerate()
            .map(|(o, obj)| Group {
                stem: safe(&obj.name),
                members: vec![o],
                table: false,
            })
            .collect(),
        Some(pops) => pops
            .iter()
            .map(|p| Group {
                stem: safe(&p.name),
                members: p.members.clone(),
                table: true,
            })
            .collect(),
    }
}

/// Writes VTK PolyData files per collection of objects ([`Group`]) and ImageData files of the
/// fluid, and keeps the `.pvd` collections up to date.
///
/// A frame's arrays are copied out of the simulation on the caller's thread; a writer thread
/// encodes and writes them (each file temp + rename, the frame's files before the collections
/// that list them) while the run goes on. One frame is in flight at most: the next `write`, and
/// [`VtkWriter::finish`], wait for it and return its error, if any.
#[derive(Debug)]
pub struct VtkWriter {
    dir: PathBuf,
    format: VtkFormat,
    units: Units,
    /// The collections of objects.
    groups: Vec<Group>,
    /// Per group: (time, file name) of every file written.
    written: Vec<Vec<(f64, String)>>,
    /// The fluid's files.
    fluid: Vec<(f64, String)>,
    /// The frame being written.
    pending: Option<std::thread::JoinHandle<Result<(), RunError>>>,
}

/// One file of a frame, to be encoded and written by the writer thread.
#[derive(Debug)]
enum FileJob {
    Cell(CellFrame),
    Fluid(FluidFrame),
    Text(String),
}

/// Which object each point and triangle of a frame of several objects belongs to.
#[derive(Debug, Clone)]
pub struct CellIds {
    /// Per point: the index of its object in `names`.
    pub point: Vec<i64>,
    /// Per triangle: the index of its object in `names`.
    pub triangle: Vec<i64>,
    /// The objects' names, in the order of their ids.
    pub names: Vec<String>,
}

/// The arrays of one object, or of the objects of one population, at one step, copied out of
/// the simulation.
#[derive(Debug, Clone)]
pub struct CellFrame {
    /// Node positions.
    pub positions: Vec<oif_core::Vec3>,
    /// Node forces.
    pub forces: Vec<oif_core::Vec3>,
    /// Node velocities.
    pub velocities: Vec<oif_core::Vec3>,
    /// Triangles (node indices into `positions`).
    pub triangles: Vec<[usize; 3]>,
    /// The objects of the points and triangles (a population's frame).
    pub cells: Option<CellIds>,
}

impl CellFrame {
    /// Object `o` of `sim` now.
    pub fn of(sim: &Simulation, o: usize) -> Self {
        let obj = &sim.objects()[o];
        let p = sim.particles();
        Self {
            positions: p.positions[obj.range.clone()].to_vec(),
            forces: p.forces[obj.range.clone()].to_vec(),
            velocities: p.velocities[obj.range.clone()].to_vec(),
            triangles: obj.mesh.triangles().iter().map(|t| t.0).collect(),
            cells: None,
        }
    }

    /// The objects `members` of `sim` now, in one frame: their points one after another,
    /// their triangles renumbered, and the `cell` id (the index in `members`) of every point
    /// and triangle.
    pub fn population(sim: &Simulation, members: &[usize]) -> Self {
        let p = sim.particles();
        let objects = sim.objects();
        let nodes: usize = members.iter().map(|&o| objects[o].range.len()).sum();
        let tris: usize = members
            .iter()
            .map(|&o| objects[o].mesh.triangles().len())
            .sum();
        let mut f = Self {
            positions: Vec::with_capacity(nodes),
            forces: Vec::with_capacity(nodes),
            velocities: Vec::with_capacity(nodes),
            triangles: Vec::with_capacity(tris),
            cells: None,
        };
        let mut ids = CellIds {
            point: Vec::with_capacity(nodes),
            triangle: Vec::with_capacity(tris),
            names: Vec::with_capacity(members.len()),
        };
        for (id, &o) in members.iter().enumerate() {
            let obj = &objects[o];
            let first = f.positions.len();
            f.positions
                .extend_from_slice(&p.positions[obj.range.clone()]);
            f.forces.extend_from_slice(&p.forces[obj.range.clone()]);
            f.velocities
                .extend_from_slice(&p.velocities[obj.range.clone()]);
            f.triangles
                .extend(obj.mesh.triangles().iter().map(|t| t.0.map(|i| i + first)));
            ids.point.resize(f.positions.len(), id as i64);
            ids.triangle.resize(f.triangles.len(), id as i64);
            ids.names.push(obj.name.clone());
        }
        f.cells = Some(ids);
        f
    }
}

/// The arrays of the fluid at one step, copied out of the lattice.
#[derive(Debug, Clone)]
pub struct FluidFrame {
    /// Nodes along x, y, z.
    pub grid: [usize; 3],
    /// Centre of node (0, 0, 0).
    pub origin: oif_core::Vec3,
    /// Node spacing.
    pub spacing: f64,
    /// Velocity of every node, x fastest.
    pub velocity: Vec<[f64; 3]>,
    /// Density of every node, x fastest.
    pub density: Vec<f64>,
    /// Boundary flag of every node (0 fluid, 1 + b boundary b), x fastest.
    pub flags: Vec<u8>,
}

impl FluidFrame {
    /// The fluid now.
    pub fn of(f: &FluidState) -> Self {
        let l = &f.lattice;
        let (origin, spacing) = l.image_geometry();
        Self {
            grid: l.grid(),
            origin,
            spacing,
            velocity: l.velocity_field(),
            density: l.density_field(),
            flags: l.flags().to_vec(),
        }
    }
}

/// The `.pvd` collection of `files` (time, file name).
fn collection(files: &[(f64, String)]) -> String {
    let mut pvd = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, f) in files {
        writeln!(
            pvd,
            "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{f}\"/>"
        )
        .ok();
    }
    pvd.push_str("  </Collection>\n</VTKFile>\n");
    pvd
}

/// A file-system-safe version of an object name ([`crate::names::file_stem`]; the builder
/// refuses names that collide in it).
fn safe(name: &str) -> String {
    crate::names::file_stem(name)
}

impl VtkWriter {
    /// A writer into `dir` (created on first write) of the collections `groups` and the
    /// fluid's, in `format`, whose arrays are labelled with `units`.
    pub fn new(dir: PathBuf, groups: Vec<Group>, format: VtkFormat, units: Units) -> Self {
        Self {
            dir,
            format,
            units,
            written: vec![Vec::new(); groups.len()],
            groups,
            fluid: Vec::new(),
            pending: None,
        }
    }

    /// Waits for the frame in flight and returns its error, if any.
    pub fn finish(&mut self) -> Result<(), RunError> {
        match self.pending.take() {
            None => Ok(()),
            Some(h) => h.join().unwrap_or_else(|_| {
                Err(RunError::Write {
                    path: self.dir.clone(),
                    source: std::io::Error::other("the VTK writer thread panicked"),
                })
            }),
        }
    }

    /// A writer into `dir` that continues the collections of a checkpoint: per group of
    /// `groups`, then for the fluid, the (time, file name) of every file written so far.
    /// `None` when the checkpoint lists another number of collections than `groups`.
    pub fn resumed(
        dir: PathBuf,
        groups: Vec<Group>,
        written: Vec<Vec<(f64, String)>>,
        fluid: Vec<(f64, String)>,
        format: VtkFormat,
        units: Units,
    ) -> Option<Self> {
        (written.len() == groups.len()).then(|| Self {
            dir,
            format,
            units,
            groups,
            written,
            fluid,
            pending: None,
        })
    }

    /// The (time, file name) of every file written so far: per group, then the fluid's.
    pub fn written(&self) -> (&[Collection], &Collection) {
        (&self.written, &self.fluid)
    }

    /// The `.pvd` collections written so far: one per group, then the fluid's.
    pub fn collections(&self) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = self
            .groups
            .iter()
            .zip(&self.written)
            .filter(|(_, w)| !w.is_empty())
            .map(|(g, _)| self.dir.join(format!("{}.pvd", g.stem)))
            .collect();
        if !self.fluid.is_empty() {
            v.push(self.dir.join("fluid.pvd"));
        }
        v
    }

    /// Writes every group of objects (and the fluid) at the current step, then the `.pvd`
    /// collections: copies the arrays now, waits for the previous frame (returning its error)
    /// and hands this one to the writer thread.
    pub fn write(&mut self, sim: &Simulation) -> Result<(), RunError> {
        let mut jobs: Vec<(PathBuf, FileJob)> = Vec::new();
        for (g, group) in self.groups.iter().enumerate() {
            if self.written[g]
                .last()
                .is_some_and(|(t, _)| *t == sim.time())
            {
                continue;
            }
            let file = format!("{}_{:08}.vtp", group.stem, sim.step_count());
            let frame = if group.table {
                CellFrame::population(sim, &group.members)
            } else {
                CellFrame::of(sim, group.members[0])
            };
            jobs.push((self.dir.join(&file), FileJob::Cell(frame)));
            self.written[g].push((sim.time(), file));
            jobs.push((
                self.dir.join(format!("{}.pvd", group.stem)),
                FileJob::Text(collection(&self.written[g])),
            ));
        }
        if let Some(f) = sim.fluid()
            && self.fluid.last().is_none_or(|(t, _)| *t != sim.time())
        {
            let file = format!("fluid_{:08}.vti", sim.step_count());
            jobs.push((self.dir.join(&file), FileJob::Fluid(FluidFrame::of(f))));
            self.fluid.push((sim.time(), file));
            jobs.push((
                self.dir.join("fluid.pvd"),
                FileJob::Text(collection(&self.fluid)),
            ));
        }
        self.finish()?;
        if jobs.is_empty() {
            return Ok(());
        }
        let (format, units) = (self.format, self.units.clone());
        let work = move || -> Result<(), RunError> {
            for (path, job) in jobs {
                let bytes = match job {
                    FileJob::Cell(c) => polydata(&c, format, &units),
                    FileJob::Fluid(f) => image_data(&f, format, &units),
                    FileJob::Text(t) => t.into_bytes(),
                };
                write_atomic(&path, &bytes)?;
            }
            Ok(())
        };
        let handle = std::thread::Builder::new()
            .name("oif-vtk".into())
            .spawn(work)
            .map_err(|source| RunError::Write {
                path: self.dir.clone(),
                source,
            })?;
        self.pending = Some(handle);
        Ok(())
    }
}

impl Drop for VtkWriter {
    /// A run that stopped on an error still leaves its last frame whole.
    fn drop(&mut self) {
        self.finish().ok();
    }
}

/// The `.vti` XML ImageData of a fluid frame in `format`: one point per node (origin at the centre
/// of node (0,0,0), spacing agrid), with point data `velocity` (3 components), `density` and
/// `boundary` (0 fluid, 1 + b inside boundary b), x fastest; the field data `units` maps each
/// array (and `points`, the coordinates) to its unit as `NAME=UNIT`.
pub fn image_data(f: &FluidFrame, format: VtkFormat, units: &Units) -> Vec<u8> {
    let [nx, ny, nz] = f.grid;
    let (o, a) = (f.origin, f.spacing);
    let extent = format!("0 {} 0 {} 0 {}", nx - 1, ny - 1, nz - 1);
    let mut d = Document::new("ImageData", format);
    d.line(&format!(
        "  <ImageData WholeExtent=\"{extent}\" Origin=\"{:e} {:e} {:e}\" Spacing=\"{a:e} {a:e} {a:e}\">",
        o.x, o.y, o.z
    ));
    d.line("    <FieldData>");
    d.string_array(
        "      ",
        "units",
        &[
            format!("points={}", units.length()),
            format!("velocity={}", units.velocity()),
            format!("density={}", units.density()),
            format!("boundary={ONE}"),
        ],
    );
    d.line("    </FieldData>");
    d.line(&format!("    <Piece Extent=\"{extent}\">"));
    d.line("      <PointData Scalars=\"density\" Vectors=\"velocity\">");
    let indent = "        ";
    d.array(
        indent,
        "velocity",
        3,
        Values::F64(f.velocity.as_flattened()),
    );
    d.array(indent, "density", 1, Values::F64(&f.density));
    d.array(indent, "boundary", 1, Values::U8(&f.flags));
    d.line("      </PointData>");
    d.line("      <CellData>");
    d.line("      </CellData>");
    d.line("    </Piece>");
    d.line("  </ImageData>");
    d.finish()
}

/// The `.vtp` XML PolyData of a cell's frame in `format`: points, triangles, per-vertex force and
/// velocity, per-triangle quality Q_T and area; the field data `units` maps each array (and
/// `points`) to its unit as `NAME=UNIT`. A population's frame ([`CellFrame::population`]) also
/// has the point and cell array `cell` (the object's index) and the field data `cells` (the
/// objects' names, by index).
pub fn polydata(cell: &CellFrame, format: VtkFormat, units: &Units) -> Vec<u8> {
    let (x, f, v) = (&cell.positions, &cell.forces, &cell.velocities);
    let tris = &cell.triangles;
    let flat = |data: &[oif_core::Vec3]| -> Vec<f64> {
        data.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
    };
    let mut d = Document::new("PolyData", format);
    d.line("  <PolyData>");
    d.line("    <FieldData>");
    let mut unit_list = vec![
        format!("points={}", units.length()),
        format!("force={}", units.force()),
        format!("velocity={}", units.velocity()),
        format!("quality={ONE}"),
        format!("area={}", units.area()),
    ];
    if cell.cells.is_some() {
        unit_list.push(format!("cell={ONE}"));
    }
    d.string_array("      ", "units", &unit_list);
    if let Some(ids) = &cell.cells {
        d.string_array("      ", "cells", &ids.names);
    }
    d.line("    </FieldData>");
    d.line(&format!(
        "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\">",
        x.len(),
        tris.len()
    ));
    let indent = "        ";
    d.line("      <PointData Vectors=\"force\">");
    d.array(indent, "force", 3, Values::F64(&flat(f)));
    d.array(indent, "velocity", 3, Values::F64(&flat(v)));
    if let Some(ids) = &cell.cells {
        d.array(indent, "cell", 1, Values::I64(&ids.point));
    }
    d.line("      </PointData>");
    d.line("      <CellData Scalars=\"quality\">");
    let per_triangle = |g: fn(&oif_core::Vec3, &oif_core::Vec3, &oif_core::Vec3) -> f64| {
        tris.iter()
            .map(|t| {
                let [a, b, c] = *t;
                g(&x[a], &x[b], &x[c])
            })
            .collect::<Vec<f64>>()
    };
    d.array(
        indent,
        "quality",
        1,
        Values::F64(&per_triangle(oif_core::geometry::quality)),
    );
    d.array(
        indent,
        "area",
        1,
        Values::F64(&per_triangle(oif_core::geometry::area)),
    );
    if let Some(ids) = &cell.cells {
        d.array(indent, "cell", 1, Values::I64(&ids.triangle));
    }
    d.line("      </CellData>");
    d.line("      <Points>");
    d.array(indent, "points", 3, Values::F64(&flat(x)));
    d.line("      </Points>");
    d.line("      <Polys>");
    let connectivity: Vec<i64> = tris.iter().flat_map(|t| t.map(|i| i as i64)).collect();
    let offsets: Vec<i64> = (1..=tris.len() as i64).map(|i| 3 * i).collect();
    d.array(indent, "connectivity", 1, Values::I64(&connectivity));
    d.array(indent, "offsets", 1, Values::I64(&offsets));
    d.line("      </Polys>");
    d.line("    </Piece>");
    d.line("  </PolyData>");
    d.finish()
}
