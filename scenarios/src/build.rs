//! Validates a parsed [`SceneSpec`] into runtime types: meshes, rest shapes, built moduli, the
//! integrator, the stop rule, and the [`Simulation`] with its plan.

use crate::error::{SceneError, Unstable, locate_nth, locate_word, snippet};
use crate::meshes::{self, Paths};
use crate::scene::SceneSource;
use crate::simulation::{Object, Simulation};
use crate::spec::{IntegratorSpec, ProfileSpec, SceneSpec, StopSpec, UnitsSpec};
use oif_core::{BuildContext, ForceSet, Mesh, ObjectQuantities, Particles, RestShape, Vec3};
use oif_integrators::{Integrator, Langevin, Overdamped, Verlet};
use std::path::PathBuf;

/// When a run ends, in runtime form.
#[derive(Debug, Clone, PartialEq)]
pub struct Stop {
    /// Step cap (the run's length for `steps` and `time`).
    pub max_steps: u64,
    /// Converged when max |F| is below this.
    pub max_force: Option<f64>,
    /// Converged when max |v| is below this.
    pub max_velocity: Option<f64>,
}

impl Stop {
    /// Whether the rule is a convergence criterion.
    pub fn is_convergence(&self) -> bool {
        self.max_force.is_some() || self.max_velocity.is_some()
    }

    /// Whether `(max |F|, max |v|)` meets every tolerance given.
    pub fn converged(&self, force: f64, velocity: f64) -> bool {
        self.is_convergence()
            && self.max_force.is_none_or(|t| force < t)
            && self.max_velocity.is_none_or(|t| velocity < t)
    }
}

/// What a run records.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// `series.csv` cadence in steps.
    pub series_every: u64,
    /// Whether VTK is written.
    pub vtk: bool,
    /// VTK cadence in steps (first and last always).
    pub vtk_every: Option<u64>,
    /// The fluid velocity profile written to `profile.csv`.
    pub profile: Option<ProfileSpec>,
}

/// A validated scene, ready to run.
#[derive(Debug)]
pub struct Scene {
    /// Name for outputs.
    pub name: String,
    /// Where it came from (file path or `builtin:NAME`).
    pub file: String,
    /// Free text.
    pub description: String,
    /// Units as stated.
    pub units: UnitsSpec,
    /// Stop rule.
    pub stop: Stop,
    /// Recording.
    pub record: Record,
    /// State and plan.
    pub sim: Simulation,
    /// Things the user should know (flipped meshes).
    pub notices: Vec<String>,
}

/// Options of loading.
#[derive(Debug, Clone)]
pub struct LoadOptions {
    /// The folder `@meshes/` resolves against.
    pub mesh_dir: PathBuf,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self {
            mesh_dir: Paths::default_mesh_dir(),
        }
    }
}

/// Parses and builds a scene.
pub fn load(src: &SceneSource, opts: &LoadOptions) -> Result<Scene, SceneError> {
    let spec = src.parse()?;
    build(src, spec, opts)
}

fn invalid(src: &SceneSource, near: &str, what: String) -> SceneError {
    invalid_nth(src, near, 0, what)
}

fn invalid_nth(src: &SceneSource, near: &str, nth: usize, what: String) -> SceneError {
    let (line, col) = locate_nth(&src.text, near, nth);
    SceneError::Invalid {
        file: src.file.clone(),
        line,
        col,
        what,
        snippet: snippet(&src.text, line, col),
    }
}

fn positive(src: &SceneSource, near: &str, what: &str, x: f64) -> Result<f64, SceneError> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(invalid(
            src,
            near,
            format!("{what} must be finite and > 0, found {x}"),
        ))
    }
}

/// Validates `spec` into a [`Scene`].
pub fn build(src: &SceneSource, spec: SceneSpec, opts: &LoadOptions) -> Result<Scene, SceneError> {
    let paths = Paths {
        scene_dir: src.dir.clone(),
        mesh_dir: opts.mesh_dir.clone(),
    };
    if spec.objects.is_empty() && spec.fluid.is_none() {
        return Err(invalid(
            src,
            "objects:",
            "the scene has no objects and no fluid; hint: add a membrane to `objects` or a `fluid` section".into(),
        ));
    }
    if let Some(dt) = spec.dt {
        positive(src, "dt:", "`dt`", dt)?;
    }
    if !spec.boundaries.is_empty() && spec.fluid.is_none() {
        return Err(invalid(
            src,
            "boundaries:",
            "`boundaries` act on the fluid, and the scene has no `fluid` section; hint: add one (membrane–wall contact is not available yet)".into(),
        ));
    }
    let mut notices = Vec::new();
    let (fluid, dt) = match &spec.fluid {
        Some(f) => {
            let (fluid, dt) = crate::fluid::build(f, &spec.boundaries, spec.dt).map_err(|e| {
                let (line, col) = match e.boundary {
                    Some(b) => locate_nth(&src.text, e.near, b),
                    None => locate_word(&src.text, &[e.near, "fluid:"]),
                };
                SceneError::Invalid {
                    file: src.file.clone(),
                    line,
                    col,
                    what: e.what,
                    snippet: snippet(&src.text, line, col),
                }
            })?;
            if let Some(o) = spec.objects.iter().find(|o| o.name == "fluid") {
                return Err(invalid(
                    src,
                    &format!("\"{}\"", o.name),
                    "an object is named `fluid`, the name of the fluid's outputs; hint: rename the object".into(),
                ));
            }
            if !spec.objects.is_empty() {
                notices.push(
                    "the objects and the fluid run side by side without coupling (fluid–membrane coupling is not available yet)".into(),
                );
            }
            (Some(fluid), dt)
        }
        None => match spec.dt {
            Some(dt) => (None, dt),
            None => {
                return Err(invalid(
                    src,
                    "stop:",
                    "missing field named `dt`; hint: a scene without a fluid needs a time step, e.g. `dt: 0.01`".into(),
                ));
            }
        },
    };
    if !spec.objects.is_empty() && spec.integrator.is_none() {
        return Err(invalid(
            src,
            "objects:",
            "missing field named `integrator`; hint: objects need one, e.g. `integrator: overdamped(gamma: 1.0)`".into(),
        ));
    }
    if spec.objects.is_empty() && matches!(spec.stop, StopSpec::Converged { .. }) {
        return Err(invalid(
            src,
            "converged",
            "`converged` watches membrane forces and velocities, and the scene has no objects; hint: use `steps(N)` or `time(T)`".into(),
        ));
    }
    let mut particles = Particles::new();
    let mut objects = Vec::new();
    for (k, o) in spec.objects.iter().enumerate() {
        let near = format!("\"{}\"", o.name);
        let earlier = spec.objects[..k]
            .iter()
            .filter(|p| p.name == o.name)
            .count();
        if earlier > 0 {
            return Err(invalid_nth(
                src,
                &near,
                earlier,
                format!(
                    "two objects are named `{}`; hint: object names must be unique",
                    o.name
                ),
            ));
        }
        let mass = positive(src, &near, &format!("object `{}`: `mass`", o.name), o.mass)?;
        let raw = meshes::load(&o.mesh, &paths)?;
        let mut positions = raw.positions;
        meshes::place(&mut positions, &o.place)
            .map_err(|e| invalid(src, &near, format!("object `{}`: {e}", o.name)))?;
        let mesh_err = |source: oif_core::MeshError| {
            invalid(src, &near, format!("object `{}`: {source}", o.name))
        };
        let (mesh, mesh_notices) =
            Mesh::new(&positions, &raw.triangles, raw.surface).map_err(mesh_err)?;
        for n in mesh_notices {
            notices.push(format!("object `{}`: {n}", o.name));
        }
        let rest = RestShape::new(&mesh, &positions).map_err(mesh_err)?;
        let mut pinned = Vec::new();
        for d in &o.deform {
            meshes::deform(&mut positions, &mut pinned, d).map_err(|e| {
                let keyword = match d {
                    crate::spec::DeformSpec::Scale { .. } => "scale",
                    crate::spec::DeformSpec::MoveVertex { .. } => "move_vertex",
                    crate::spec::DeformSpec::Pin { .. } => "pin",
                };
                // Point at the deformation of this object: the first one after its name.
                let (line, _) = locate_nth(&src.text, &near, earlier);
                let nth = src
                    .text
                    .lines()
                    .take(line - 1)
                    .map(|l| l.split("//").next().unwrap_or("").matches(keyword).count())
                    .sum();
                invalid_nth(src, keyword, nth, format!("object `{}`: {e}", o.name))
            })?;
        }
        if let Some(node) = positions
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(invalid(
                src,
                &near,
                format!(
                    "object `{}`: node {node} is not finite after the deformations",
                    o.name
                ),
            ));
        }
        let ctx = BuildContext {
            object: &o.name,
            mesh: &mesh,
            rest: &rest,
        };
        let mut moduli = Vec::new();
        for entry in &o.moduli {
            let m = entry
                .0
                .build(&ctx)
                .map_err(|source| invalid(src, &near, format!("object `{}`: {source}", o.name)))?;
            moduli.push(m);
        }
        let forces = ForceSet::new(moduli, &mesh);
        let range = particles.extend(&positions, mass);
        for i in pinned {
            particles.pinned[range.start + i] = true;
        }
        let min_edge = rest
            .edge_lengths
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let rest_radius = sphere_radius(&rest.positions, rest.centroid);
        let initial_centroid = positions.iter().sum::<Vec3>() / positions.len() as f64;
        objects.push(Object {
            name: o.name.clone(),
            mesh,
            rest,
            range,
            forces,
            quantities: ObjectQuantities::default(),
            initial_centroid,
            rest_radius,
            max_step_move: match o.max_step_move {
                Some(m) => positive(src, "max_step_move", "`max_step_move`", m)?,
                None => 0.5 * min_edge,
            },
            mass,
        });
    }
    // NOTE: a scene without objects has no integrator; the placeholder never enters the plan.
    let integrator_spec = spec
        .integrator
        .clone()
        .unwrap_or(IntegratorSpec::Overdamped { gamma: 1.0 });
    let integrator: Box<dyn Integrator> = match integrator_spec {
        IntegratorSpec::Overdamped { gamma } => Box::new(Overdamped::new(positive(
            src,
            "overdamped",
            "`gamma`",
            gamma,
        )?)),
        IntegratorSpec::Verlet { damping } => {
            if !(damping.is_finite() && damping >= 0.0) {
                return Err(invalid(
                    src,
                    "damping",
                    format!("`damping` must be finite and ≥ 0, found {damping}"),
                ));
            }
            Box::new(Verlet::new(damping))
        }
        IntegratorSpec::Langevin { gamma, kt, seed } => {
            let gamma = positive(src, "langevin", "`gamma`", gamma)?;
            if !(kt.is_finite() && kt >= 0.0) {
                return Err(invalid(
                    src,
                    "kT",
                    format!("`kT` must be finite and ≥ 0, found {kt}"),
                ));
            }
            Box::new(Langevin::new(gamma, kt, seed))
        }
    };
    let stop = match spec.stop {
        StopSpec::Steps(n) => Stop {
            max_steps: n,
            max_force: None,
            max_velocity: None,
        },
        StopSpec::Time(t) => {
            if !(t.is_finite() && t >= 0.0) {
                return Err(invalid(
                    src,
                    "time(",
                    format!("the stop time must be finite and ≥ 0, found {t}"),
                ));
            }
            Stop {
                max_steps: (t / dt - 1e-9).ceil().max(0.0) as u64,
                max_force: None,
                max_velocity: None,
            }
        }
        StopSpec::Converged {
            max_force,
            max_velocity,
            max_steps,
        } => {
            if max_force.is_none() && max_velocity.is_none() {
                return Err(invalid(
                    src,
                    "converged",
                    "`converged` needs `max_force` or `max_velocity` (or both); hint: `converged(max_force: 1e-8, max_steps: 100000)`".into(),
                ));
            }
            for (what, tol) in [("max_force", max_force), ("max_velocity", max_velocity)] {
                if let Some(t) = tol {
                    positive(src, what, &format!("`{what}`"), t)?;
                }
            }
            Stop {
                max_steps,
                max_force,
                max_velocity,
            }
        }
    };
    if spec.record.series_every == 0 || spec.record.vtk_every == Some(0) {
        return Err(invalid(
            src,
            "record",
            "recording cadences must be ≥ 1 step".into(),
        ));
    }
    let record = Record {
        series_every: spec.record.series_every,
        vtk: spec.record.vtk,
        vtk_every: spec.record.vtk_every,
        profile: None,
    };
    if spec.record.profile.is_some() && fluid.is_none() {
        return Err(invalid(
            src,
            "profile",
            "`profile` records a fluid velocity profile, and the scene has no `fluid`".into(),
        ));
    }
    let record = Record {
        profile: spec.record.profile,
        ..record
    };
    let sim =
        Simulation::new(particles, objects, integrator, dt, fluid).map_err(|u: Unstable| {
            invalid(
                src,
                &format!("\"{}\"", u.object),
                format!(
                    "the initial configuration already has undefined forces: {}",
                    u.detail
                ),
            )
        })?;
    Ok(Scene {
        name: spec.name.unwrap_or_else(|| src.name.clone()),
        file: src.file.clone(),
        description: spec.description,
        units: spec.units,
        stop,
        record,
        sim,
        notices,
    })
}

/// The radius of `positions` about `centroid` if every node lies on one sphere.
fn sphere_radius(positions: &[Vec3], centroid: Vec3) -> Option<f64> {
    let r: Vec<f64> = positions.iter().map(|p| (p - centroid).norm()).collect();
    let mean = r.iter().sum::<f64>() / r.len() as f64;
    (positions.len() >= 4 && mean > 0.0 && r.iter().all(|x| (x - mean).abs() <= 1e-4 * mean))
        .then_some(mean)
}
