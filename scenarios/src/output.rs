//! The output contract (DESIGN.md): `summary.json`, `series.csv`, `vtk/*.vtp` + `.pvd`.
//! Every file is written to a temporary name and renamed, so no half-written file is left.

use crate::build::Scene;
use crate::error::RunError;
use crate::fluid::FluidState;
use crate::simulation::Simulation;
use crate::spec::ProfileSpec;
use serde_json::{Map, Value, json};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Writes `contents` to `path` atomically (temporary file, then rename).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), RunError> {
    let err = |source| RunError::Write {
        path: path.to_owned(),
        source,
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(err)?;
    }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, contents).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(err)
}

/// The `summary.json` document of the current state.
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
    json!({
        "scene": scene.name,
        "steps": sim.step_count(),
        "time": sim.time(),
        "wall_seconds": wall_seconds,
        "converged": converged,
        "effects": names,
        "effect_seconds": effect_seconds,
        "objects": objects,
        "fluid": sim.fluid().map(fluid_summary),
        "interactions": sim
            .interaction_energies()
            .into_iter()
            .map(|(name, e)| json!({"name": name, "energy": e}))
            .collect::<Vec<_>>(),
    })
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
}

impl Series {
    /// A series with its header row.
    pub fn new(sim: &Simulation) -> Self {
        let mut h = String::from("step,time,max_force,max_velocity");
        if sim.fluid().is_some() {
            h.push_str(",fluid.mass,fluid.max_velocity");
        }
        for o in sim.objects() {
            let n = &o.name;
            // NOTE: a name may hold a comma or a quote: each column is quoted as RFC 4180 says.
            let mut col = |c: String| {
                write!(h, ",{}", crate::names::csv_field(&c)).ok();
            };
            for q in [
                "area",
                "volume",
                "centroid_x",
                "centroid_y",
                "centroid_z",
                "mean_quality",
                "min_quality",
                "velocity_x",
                "velocity_y",
                "velocity_z",
                "extent_x",
                "extent_y",
                "extent_z",
                "area_error",
                "volume_error",
            ] {
                col(format!("{n}.{q}"));
            }
            for m in crate::names::apart(o.forces.moduli().iter().map(|m| m.name())) {
                col(format!("{n}.energy.{m}"));
            }
        }
        for i in sim.interactions() {
            write!(h, ",interactions.energy.{}", i.name()).ok();
        }
        h.push('\n');
        Self { text: h }
    }

    /// A series that continues `text` (the header and rows of a checkpoint).
    pub fn resumed(text: String) -> Self {
        Self { text }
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
        for o in 0..sim.objects().len() {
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
        t.push('\n');
    }

    /// The CSV text.
    pub fn text(&self) -> &str {
        &self.text
    }
}

/// The files of one `.pvd` collection: the (time, file name) of each, in the order written.
pub type Collection = Vec<(f64, String)>;

/// Writes VTK PolyData files per object and keeps the `.pvd` collections up to date.
#[derive(Debug)]
pub struct VtkWriter {
    dir: PathBuf,
    /// Per object: (time, file name) of every file written.
    written: Vec<Vec<(f64, String)>>,
    /// The fluid's files.
    fluid: Vec<(f64, String)>,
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
    /// A writer into `dir` (created on first write).
    pub fn new(dir: PathBuf, objects: usize) -> Self {
        Self {
            dir,
            written: vec![Vec::new(); objects],
            fluid: Vec::new(),
        }
    }

    /// A writer into `dir` that continues the collections of a checkpoint: per object, then
    /// for the fluid, the (time, file name) of every file written so far.
    pub fn resumed(
        dir: PathBuf,
        written: Vec<Vec<(f64, String)>>,
        fluid: Vec<(f64, String)>,
    ) -> Self {
        Self {
            dir,
            written,
            fluid,
        }
    }

    /// The (time, file name) of every file written so far: per object, then the fluid's.
    pub fn written(&self) -> (&[Collection], &Collection) {
        (&self.written, &self.fluid)
    }

    /// The `.pvd` collections written so far: one per object, then the fluid's.
    pub fn collections(&self) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = self
            .written
            .iter()
            .filter_map(|w| w.first())
            .map(|(_, f)| {
                let stem = f.rsplit_once('_').map_or(f.as_str(), |(s, _)| s);
                self.dir.join(format!("{stem}.pvd"))
            })
            .collect();
        if !self.fluid.is_empty() {
            v.push(self.dir.join("fluid.pvd"));
        }
        v
    }

    /// Writes every object (and the fluid) at the current step, then the `.pvd` collections.
    pub fn write(&mut self, sim: &Simulation) -> Result<(), RunError> {
        for (o, obj) in sim.objects().iter().enumerate() {
            if self.written[o]
                .last()
                .is_some_and(|(t, _)| *t == sim.time())
            {
                continue;
            }
            let file = format!("{}_{:08}.vtp", safe(&obj.name), sim.step_count());
            write_atomic(&self.dir.join(&file), polydata(sim, o).as_bytes())?;
            self.written[o].push((sim.time(), file));
            write_atomic(
                &self.dir.join(format!("{}.pvd", safe(&obj.name))),
                collection(&self.written[o]).as_bytes(),
            )?;
        }
        if let Some(f) = sim.fluid()
            && self.fluid.last().is_none_or(|(t, _)| *t != sim.time())
        {
            let file = format!("fluid_{:08}.vti", sim.step_count());
            write_atomic(&self.dir.join(&file), image_data(f).as_bytes())?;
            self.fluid.push((sim.time(), file));
            write_atomic(
                &self.dir.join("fluid.pvd"),
                collection(&self.fluid).as_bytes(),
            )?;
        }
        Ok(())
    }
}

/// The `.vti` XML ImageData (ASCII) of the fluid: one point per node (origin at the centre of
/// node (0,0,0), spacing agrid), with point data `velocity` (3 components), `density` and
/// `boundary` (0 fluid, 1 + b inside boundary b), x fastest.
pub fn image_data(f: &FluidState) -> String {
    let l = &f.lattice;
    let [nx, ny, nz] = l.grid();
    let (o, a) = l.image_geometry();
    let n = nx * ny * nz;
    let mut s = String::with_capacity(80 * n + 1024);
    writeln!(
        s,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <ImageData WholeExtent=\"0 {} 0 {} 0 {}\" Origin=\"{:e} {:e} {:e}\" Spacing=\"{a:e} {a:e} {a:e}\">\n    <Piece Extent=\"0 {} 0 {} 0 {}\">\n      <PointData Scalars=\"density\" Vectors=\"velocity\">",
        nx - 1,
        ny - 1,
        nz - 1,
        o.x,
        o.y,
        o.z,
        nx - 1,
        ny - 1,
        nz - 1,
    )
    .ok();
    s.push_str("        <DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for u in l.velocity_field() {
        writeln!(s, "          {:e} {:e} {:e}", u[0], u[1], u[2]).ok();
    }
    s.push_str("        </DataArray>\n        <DataArray type=\"Float64\" Name=\"density\" format=\"ascii\">\n");
    for r in l.density_field() {
        writeln!(s, "          {r:e}").ok();
    }
    s.push_str("        </DataArray>\n        <DataArray type=\"UInt8\" Name=\"boundary\" format=\"ascii\">\n");
    for row in l.flags().chunks(nx.max(1)) {
        s.push_str("         ");
        for b in row {
            write!(s, " {b}").ok();
        }
        s.push('\n');
    }
    s.push_str("        </DataArray>\n      </PointData>\n      <CellData>\n      </CellData>\n    </Piece>\n  </ImageData>\n</VTKFile>\n");
    s
}

/// The `.vtp` XML PolyData (ASCII) of object `o`: points, triangles, per-vertex force and
/// velocity, per-triangle quality Q_T and area.
pub fn polydata(sim: &Simulation, o: usize) -> String {
    let obj = &sim.objects()[o];
    let x = &sim.particles().positions[obj.range.clone()];
    let f = &sim.particles().forces[obj.range.clone()];
    let v = &sim.particles().velocities[obj.range.clone()];
    let tris = obj.mesh.triangles();
    let mut s = String::with_capacity(200 * x.len());
    writeln!(
        s,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <PolyData>\n    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\">",
        x.len(),
        tris.len()
    )
    .ok();
    let vectors = |s: &mut String, name: &str, data: &[oif_core::Vec3]| {
        writeln!(
            s,
            "        <DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
        )
        .ok();
        for p in data {
            writeln!(s, "          {:e} {:e} {:e}", p.x, p.y, p.z).ok();
        }
        s.push_str("        </DataArray>\n");
    };
    s.push_str("      <PointData Vectors=\"force\">\n");
    vectors(&mut s, "force", f);
    vectors(&mut s, "velocity", v);
    s.push_str("      </PointData>\n      <CellData Scalars=\"quality\">\n");
    for (name, value) in [("quality", 0usize), ("area", 1usize)] {
        writeln!(
            s,
            "        <DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">"
        )
        .ok();
        for t in tris {
            let [a, b, c] = t.0;
            let q = if value == 0 {
                oif_core::geometry::quality(&x[a], &x[b], &x[c])
            } else {
                oif_core::geometry::area(&x[a], &x[b], &x[c])
            };
            writeln!(s, "          {q:e}").ok();
        }
        s.push_str("        </DataArray>\n");
    }
    s.push_str("      </CellData>\n      <Points>\n");
    vectors(&mut s, "points", x);
    s.push_str("      </Points>\n      <Polys>\n");
    s.push_str("        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for t in tris {
        writeln!(s, "          {} {} {}", t.0[0], t.0[1], t.0[2]).ok();
    }
    s.push_str("        </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for (i, _) in tris.iter().enumerate() {
        writeln!(s, "          {}", 3 * (i + 1)).ok();
    }
    s.push_str("        </DataArray>\n      </Polys>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    s
}
