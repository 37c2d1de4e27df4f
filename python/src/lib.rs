//! The native part of the Python package `oif` (`python/oif/__init__.py` documents it for
//! Python users): a [`Session`] of `oif_scenarios` behind a Python class. The step loop, the
//! run checks and the protocol are the library's; this file converts arguments and results
//! (numpy arrays of the positions, velocities and the fluid's velocity field) and turns every
//! error into `oif.OifError` with oif's message.

use numpy::{PyArray1, PyArrayMethods};
use oif_scenarios::LoadOptions;
use oif_scenarios::session::Session;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

create_exception!(
    _oif,
    OifError,
    PyException,
    "An error of oif: an invalid scene or change, an unstable step, an output that cannot be written. Its message is oif's (file, line, object, step and a hint)."
);

fn oif_err(e: impl std::fmt::Display) -> PyErr {
    OifError::new_err(e.to_string())
}

/// A Python value as RON text: a `str` as it is (RON text: `"steps(100)"`; a RON string is
/// `'"file.ron"'`), a bool, an int or a float as their RON literals, a tuple as a RON tuple
/// `(..)`, a list as a RON list `[..]`.
#[pyfunction]
fn ron(value: &Bound<'_, PyAny>) -> PyResult<String> {
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(s.to_str()?.to_owned());
    }
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(if b.is_true() { "true" } else { "false" }.to_owned());
    }
    if value.is_instance_of::<PyInt>() {
        return Ok(value.extract::<i128>()?.to_string());
    }
    if value.is_instance_of::<PyFloat>() {
        let x: f64 = value.extract()?;
        if !x.is_finite() {
            return Err(OifError::new_err(format!(
                "{x} has no RON form; hint: a finite number"
            )));
        }
        return Ok(format!("{x:?}"));
    }
    let items = |seq: Vec<Bound<'_, PyAny>>| -> PyResult<Vec<String>> {
        seq.iter().map(|v| ron(v)).collect()
    };
    if let Ok(t) = value.cast::<PyTuple>() {
        return Ok(format!("({})", items(t.iter().collect())?.join(", ")));
    }
    if let Ok(l) = value.cast::<PyList>() {
        return Ok(format!("[{}]", items(l.iter().collect())?.join(", ")));
    }
    Err(OifError::new_err(format!(
        "{} has no RON form; hint: a str of RON text, a number, a bool, a tuple or a list",
        value.repr()?
    )))
}

/// A loaded scene: step it, read its state, change it between steps.
#[pyclass(unsendable, module = "oif")]
struct Simulation {
    session: Session,
}

impl Simulation {
    fn object(&self, name: &str) -> PyResult<usize> {
        let objects = self.session.scene().sim.objects();
        objects.iter().position(|o| o.name == name).ok_or_else(|| {
            let names: Vec<&str> = objects.iter().map(|o| o.name.as_str()).collect();
            OifError::new_err(format!(
                "no object `{name}`; the scene's objects: {}",
                if names.is_empty() {
                    "none".to_owned()
                } else {
                    names.join(", ")
                }
            ))
        })
    }

    /// `(nodes, 3)` of the nodes of object `name` in `of` (positions or velocities).
    fn nodes<'py>(
        &self,
        py: Python<'py>,
        name: &str,
        of: fn(&oif_scenarios::simulation::Simulation) -> &[oif_core::Vec3],
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let o = self.object(name)?;
        let sim = &self.session.scene().sim;
        let range = sim.objects()[o].range.clone();
        let n = range.len();
        let flat: Vec<f64> = of(sim)[range]
            .iter()
            .flat_map(|p| [p.x, p.y, p.z])
            .collect();
        PyArray1::from_vec(py, flat).reshape([n, 3])
    }
}

#[pymethods]
impl Simulation {
    /// Takes `n` steps (the run checks after each, the protocol's values before each). An
    /// unstable step raises `OifError` with the diagnosis; the state is then the last one
    /// that passed the checks.
    fn step(&mut self, n: u64) -> PyResult<()> {
        self.session.step(n).map_err(oif_err)
    }

    /// The simulated time (the scene's time unit).
    #[getter]
    fn time(&self) -> f64 {
        self.session.scene().sim.time()
    }

    /// The steps taken.
    #[getter]
    fn steps(&self) -> u64 {
        self.session.scene().sim.step_count()
    }

    /// The scene's name.
    #[getter]
    fn name(&self) -> String {
        self.session.scene().name.clone()
    }

    /// The scene's RON text with every change so far.
    #[getter]
    fn text(&self) -> String {
        self.session.text().to_owned()
    }

    /// The scene's units: `{"length": .., "time": .., "mass": ..}`.
    #[getter]
    fn units<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let u = &self.session.scene().units;
        let d = PyDict::new(py);
        d.set_item("length", &u.length)?;
        d.set_item("time", &u.time)?;
        d.set_item("mass", &u.mass)?;
        Ok(d)
    }

    /// The objects' names, in scene order.
    fn object_names(&self) -> Vec<String> {
        self.session
            .scene()
            .sim
            .objects()
            .iter()
            .map(|o| o.name.clone())
            .collect()
    }

    /// The positions of object `name`'s nodes: a `(nodes, 3)` float64 array (a copy), length
    /// unit.
    fn positions<'py>(
        &self,
        py: Python<'py>,
        name: &str,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        self.nodes(py, name, |s| &s.particles().positions)
    }

    /// The velocities of object `name`'s nodes: a `(nodes, 3)` float64 array, velocity unit.
    fn velocities<'py>(
        &self,
        py: Python<'py>,
        name: &str,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        self.nodes(py, name, |s| &s.particles().velocities)
    }

    /// The triangles of object `name`: an `(m, 3)` int64 array of node indices.
    fn triangles<'py>(
        &self,
        py: Python<'py>,
        name: &str,
    ) -> PyResult<Bound<'py, numpy::PyArray2<i64>>> {
        let o = self.object(name)?;
        let tris = self.session.scene().sim.objects()[o].mesh.triangles();
        let flat: Vec<i64> = tris.iter().flat_map(|t| t.0.map(|i| i as i64)).collect();
        PyArray1::from_vec(py, flat).reshape([tris.len(), 3])
    }

    /// The fluid's velocity at every node: an `(nx, ny, nz, 3)` float64 array (node (i, j, k)
    /// at ((i + ½)·agrid, ..)), velocity unit; 0 at boundary nodes. `OifError` without a fluid.
    fn fluid_velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray4<f64>>> {
        let f = self
            .session
            .scene()
            .sim
            .fluid()
            .ok_or_else(|| OifError::new_err("the scene has no fluid"))?;
        let [nx, ny, nz] = f.lattice.grid();
        let field = f.lattice.velocity_field();
        // NOTE: the lattice stores x fastest; numpy's C order puts the last index fastest
        let mut flat = Vec::with_capacity(field.len() * 3);
        for i in 0..nx {
            for j in 0..ny {
                for k in 0..nz {
                    flat.extend_from_slice(&field[i + nx * (j + ny * k)]);
                }
            }
        }
        PyArray1::from_vec(py, flat).reshape([nx, ny, nz, 3])
    }

    /// Changes one field between steps, as `oif resume --set PATH=VALUE` (`value` as
    /// `oif.ron` converts it): the change applies whole from the next step; a field a running
    /// state cannot take (a mesh, the grid, the time step) raises `OifError` with the reason,
    /// and nothing changes.
    fn set(&mut self, path: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let change = format!("{path}={}", ron(value)?);
        self.session.set(&change).map_err(oif_err)
    }

    /// Writes a checkpoint of the current state into `dir/checkpoint/`; `oif resume DIR`
    /// continues it with the scene as changed so far.
    fn checkpoint(&self, dir: &str) -> PyResult<()> {
        self.session
            .checkpoint(std::path::Path::new(dir))
            .map_err(oif_err)
    }

    fn __repr__(&self) -> String {
        let s = self.session.scene();
        format!(
            "<oif.Simulation `{}`: {} objects, step {}, t = {}>",
            s.name,
            s.sim.objects().len(),
            s.sim.step_count(),
            s.sim.time()
        )
    }
}

/// Loads `scene` (a built-in scene's name, as `oif list scenes` prints them, or a `.ron`
/// file) with the overrides `set` (`{"PATH": VALUE}`, what `oif run --set PATH=VALUE` takes;
/// VALUE as `oif.ron` converts it). `@meshes/` paths name the built-in meshes, or the folder
/// of `$OIF_MESHES`.
#[pyfunction]
#[pyo3(signature = (scene, set = None))]
fn load(scene: &str, set: Option<&Bound<'_, PyDict>>) -> PyResult<Simulation> {
    let mut changes = Vec::new();
    if let Some(d) = set {
        for (k, v) in d.iter() {
            changes.push(format!("{}={}", k.extract::<String>()?, ron(&v)?));
        }
    }
    let session = Session::load(scene, &changes, LoadOptions::default()).map_err(oif_err)?;
    Ok(Simulation { session })
}

/// The module `oif._oif`.
#[pymodule]
fn _oif(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(ron, m)?)?;
    m.add_class::<Simulation>()?;
    m.add("OifError", m.py().get_type::<OifError>())?;
    Ok(())
}
