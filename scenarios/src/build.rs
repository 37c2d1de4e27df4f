//! Validates a parsed [`SceneSpec`] into runtime types: meshes, rest shapes, built moduli, the
//! integrator, the stop rule: a [`Built`] scene, whose [`Parts`] the simulation layer
//! assembles (`crate::simulation::simulate`) and the run layer loads with its run checks and
//! outlines (`crate::loaded::load`).
//!
//! [`build`] runs one function per scene section (which sections there are, the fluid and
//! time step, the objects, the integrator, the stop rule, the record). Each returns a typed
//! [`BuildError`] that carries the lower layer's error as its `source` and says where to point
//! with a [`Near`]; `build` places it in the text once ([`BuildError::into_scene_error`]).
//!
//! The build layer: this module and its children (meshes, seeding, the fluid's set-up, the
//! memory estimate, the exact distances of seeding, the analytic flows) turn the schema into
//! runtime types from the schema below them, and name no layer above.

pub mod analytic;
pub mod fluid;
pub mod memory;
pub mod meshes;
pub mod parts;
pub mod seeding;
pub mod tritri;

use crate::error::{BuildError, Near, SceneError};
use crate::fluid::FluidState;
use crate::meshes::Paths;
use crate::scene::SceneSource;
use crate::spec::{
    CellsLayout, DeformSpec, NodeSetSpec, ObjectSpec, ProfileSpec, SceneSpec, StopSpec,
    TemplateSpec, UnitsSpec, VtkFormat, WallsSpec,
};
use oif_core::engine::Layout;
use oif_core::interaction::{Interaction, InteractionBuild, InteractionObject};
use oif_core::{BuildContext, ForceSet, Mesh, ObjectQuantities, Particles, RestShape, Vec3};
use oif_forces::repulsion::SoftSphere;
use oif_integrators::coupling::Coupling;
use oif_integrators::lb::{PeriodicShape, Shape};
use oif_integrators::{Integrator, Overdamped};
use parts::{Object, Parts};
use std::sync::Arc;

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
    /// Binary (compressed, appended) or ASCII VTK files.
    pub vtk_format: VtkFormat,
    /// The fluid velocity profile written to `profile.csv`.
    pub profile: Option<ProfileSpec>,
    /// The suspension observables (`crate::suspension`).
    pub suspension: Option<crate::spec::SuspensionSpec>,
    /// The populations of the `table` layout of `record.cells` (`cells.csv`, one `.pvd` per
    /// population); `None` for the `columns` layout.
    pub populations: Option<Vec<Population>>,
}

/// The objects written into one ParaView collection in the `table` layout: the copies of one
/// template, or one written-out object.
#[derive(Debug, Clone, PartialEq)]
pub struct Population {
    /// The template's name, or the written-out object's: the collection's file stem.
    pub name: String,
    /// Whether it holds the copies of a template (`name` is the template's).
    pub template: bool,
    /// Its objects' indices, in scene order.
    pub members: Vec<usize>,
}

/// The populations of `spec`'s objects (after seeding), in order of first appearance; refuses
/// populations whose collections would share a file (a written-out object named like a
/// template, or names that differ only in characters a file name cannot hold).
fn populations(spec: &SceneSpec) -> Result<Vec<Population>, BuildError> {
    let mut out: Vec<Population> = Vec::new();
    let mut index: std::collections::HashMap<(bool, &str), usize> =
        std::collections::HashMap::new();
    for (o, obj) in spec.objects.iter().enumerate() {
        let key = match &obj.template {
            Some(t) => (true, t.as_str()),
            None => (false, obj.name.as_str()),
        };
        let p = *index.entry(key).or_insert_with(|| {
            out.push(Population {
                name: key.1.to_owned(),
                template: key.0,
                members: Vec::new(),
            });
            out.len() - 1
        });
        out[p].members.push(o);
    }
    let mut names: Vec<&str> = out.iter().map(|p| p.name.as_str()).collect();
    if spec.fluid.is_some() {
        names.push("fluid");
    }
    let clash = crate::names::check_unique(&names).or_else(|| {
        // NOTE: a template and a written-out object of one name are two populations
        (1..out.len()).find_map(|j| (0..j).find(|&i| out[i].name == out[j].name).map(|i| (i, j)))
    });
    if let Some((i, j)) = clash {
        let what = |k: usize| match out.get(k) {
            Some(p) if p.template => format!("template `{}`", p.name),
            Some(p) => format!("object `{}`", p.name),
            None => "the fluid".to_owned(),
        };
        let stem = crate::names::file_stem(names[i]);
        return Err(invalid(
            Near::text("cells"),
            format!(
                "in the `table` layout of `record.cells` {} and {} would write the same collection `vtk/{stem}.pvd` (one per template, one per written-out object; file names keep ASCII letters, digits, `-` and `_`, and case is ignored); hint: rename one, or set `record: (cells: columns)`",
                what(i),
                what(j)
            ),
        ));
    }
    Ok(out)
}

/// A validated scene: its sections built into runtime types, not yet assembled into a
/// simulation.
#[derive(Debug)]
pub struct Built {
    /// Name for outputs (the scene's `name`, else the source's), not yet checked as a file
    /// name ([`scene_name`]).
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
    /// What the simulation is assembled from.
    pub parts: Parts,
    /// Things the user should know (flipped meshes).
    pub notices: Vec<String>,
    /// The memory the scene was estimated to take before it was built.
    pub memory: crate::memory::Estimate,
    /// The index of the first object the `placements` file or a seeding placed
    /// ([`crate::seeding::Expanded`]).
    pub placed_from: usize,
    /// The spec after seeding, for the sections the layers above build from it (the run
    /// checks, the outlines).
    pub spec: SceneSpec,
}

/// Options of loading.
#[derive(Debug, Clone)]
pub struct LoadOptions {
    /// The folder `@meshes/` resolves against, decided at run time
    /// ([`crate::meshes::MeshDir::locate`]); a `PathBuf` converts with `.into()`.
    pub mesh_dir: crate::meshes::MeshDir,
    /// The memory a scene may take ([`crate::memory`]); a scene estimated above it is refused
    /// before anything is allocated.
    pub max_memory: crate::memory::Limit,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self {
            mesh_dir: Paths::default_mesh_dir(),
            max_memory: crate::memory::Limit::Available,
        }
    }
}

fn invalid(near: Near, what: String) -> BuildError {
    BuildError::invalid(near, what)
}

fn positive(near: &str, what: &str, x: f64) -> Result<f64, BuildError> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(invalid(
            Near::text(near),
            format!("{what} must be finite and > 0, found {x}"),
        ))
    }
}

/// Validates `spec` into a [`Built`] scene, one section after the other (the order decides
/// which problem a scene with several is refused for): which sections there are, the fluid and
/// the time step, what objects require, the objects, the integrator, the stop rule, the record,
/// the interactions. The forces of the initial configuration are the simulation's
/// (`crate::simulation::simulate`).
pub fn build(src: &SceneSource, spec: SceneSpec, opts: &LoadOptions) -> Result<Built, SceneError> {
    let paths = Paths {
        scene_dir: src.dir.clone(),
        mesh_dir: opts.mesh_dir.clone(),
    };
    let placed = |e: BuildError| e.into_scene_error(&src.file, &src.text);
    let mut spec = spec;
    let expanded = crate::seeding::expand(&mut spec, &paths).map_err(placed)?;
    sections(&spec).map_err(placed)?;
    let memory = memory(&spec, &paths, opts.max_memory).map_err(placed)?;
    let (fluid, dt, mut notices) = fluid_and_dt(&spec).map_err(placed)?;
    notices.extend(expanded.notices);
    let coupling = coupling(&spec).map_err(placed)?;
    object_requirements(&spec, coupling.as_deref()).map_err(placed)?;
    let (particles, objects, object_notices) = objects(&spec, &paths).map_err(placed)?;
    notices.extend(object_notices);
    let integrator = integrator(&spec).map_err(placed)?;
    if let (Some(c), Some(f)) = (&coupling, &fluid) {
        notices.extend(coupling_rates(&spec, &**c, &objects, dt, f).map_err(placed)?);
    }
    let boundaries = boundaries(&spec, fluid.as_ref(), &objects).map_err(placed)?;
    let stop = stop(&spec.stop, dt).map_err(placed)?;
    let record = record(&spec, fluid.is_some()).map_err(placed)?;
    let interactions = interactions(&spec, &objects).map_err(placed)?;
    Ok(Built {
        name: spec.name.clone().unwrap_or_else(|| src.name.clone()),
        file: src.file.clone(),
        description: spec.description.clone(),
        units: spec.units.clone(),
        stop,
        record,
        parts: Parts {
            particles,
            objects,
            integrator,
            dt,
            fluid,
            coupling,
            interactions,
            boundaries,
            forces_every: spec.forces_every.unwrap_or(1),
        },
        notices,
        memory,
        placed_from: expanded.placed_from,
        spec,
    })
}

/// Which sections a scene has: something to simulate, a positive `dt` if one is given, and
/// a fluid for the boundaries to act on.
fn sections(spec: &SceneSpec) -> Result<(), BuildError> {
    if spec.objects.is_empty() && spec.fluid.is_none() {
        return Err(invalid(
            Near::text("objects:"),
            "the scene has no objects and no fluid; hint: add a membrane to `objects` or a `fluid` section".into(),
        ));
    }
    if let Some(dt) = spec.dt {
        positive("dt:", "`dt`", dt)?;
    }
    match spec.forces_every {
        Some(0) => {
            return Err(invalid(
                Near::text("forces_every:"),
                "`forces_every` is the number of steps between evaluations of the objects' forces and must be at least 1, found 0; hint: `forces_every: 1` (the default) evaluates them at every step".into(),
            ));
        }
        Some(k) if k > 1 && spec.objects.is_empty() => {
            return Err(invalid(
                Near::text("forces_every:"),
                format!(
                    "`forces_every: {k}` holds the objects' forces between evaluations, and the scene has no objects; hint: remove `forces_every`"
                ),
            ));
        }
        _ => {}
    }
    let walls = spec.objects.iter().any(|o| o.walls.is_some());
    if !spec.boundaries.is_empty() && spec.fluid.is_none() && !walls {
        return Err(invalid(
            Near::text("boundaries:"),
            "`boundaries` act on the fluid and on objects with `walls`, and the scene has neither; hint: add a `fluid` section, or `walls: soft_sphere(a: .., n: .., cutoff: ..)` to an object".into(),
        ));
    }
    if let Some(o) = spec.objects.iter().find(|o| o.walls.is_some())
        && spec.boundaries.is_empty()
    {
        return Err(invalid(
            Near::text("walls:"),
            format!(
                "object `{}` has `walls`, and the scene has no `boundaries` to repel from; hint: add the boundaries, or remove `walls`",
                o.name
            ),
        ));
    }
    if spec.coupling.is_some() && spec.fluid.is_none() {
        return Err(invalid(
            Near::text("coupling:"),
            "`coupling` couples the objects to a fluid, and the scene has no `fluid` section; hint: add one, or remove `coupling`".into(),
        ));
    }
    Ok(())
}

/// The scene's name, which `oif run` uses as the output folder `out/NAME`: relative
/// components separated by `/` (as the built-in `paper/rbc`), none empty, `.` or `..`, so that
/// the folder stays inside `out/`.
pub fn scene_name(name: &str) -> Result<(), BuildError> {
    let bad = name.is_empty()
        || name.contains(['\\', '\0'])
        || name
            .split('/')
            .any(|c| c.is_empty() || c == "." || c == "..");
    if bad {
        return Err(invalid(
            Near::Word(vec!["name:"]),
            format!(
                "the scene name {name:?} is the output folder `out/NAME` and must stay inside `out/`: relative parts separated by `/`, none empty, `.` or `..`, no `\\`; hint: give `name: \"my-scene\"`"
            ),
        ));
    }
    Ok(())
}

/// The memory the scene will take, refused above `limit` before anything is allocated; the
/// mesh generators are bounded first ([`meshes::check_generator`]), whose message says more.
fn memory(
    spec: &SceneSpec,
    paths: &Paths,
    limit: crate::memory::Limit,
) -> Result<crate::memory::Estimate, BuildError> {
    for o in &spec.objects {
        // NOTE: `seeding::expand` gave every object its mesh (or refused the scene).
        let Some(mesh) = &o.mesh else { continue };
        meshes::check_generator(mesh).map_err(|e| {
            invalid(
                Near::text(format!("\"{}\"", o.name)),
                format!("object `{}`: {e}", o.name),
            )
        })?;
    }
    // NOTE: a path that does not resolve counts as empty; loading the mesh reports it.
    let estimate = crate::memory::estimate(spec, &|p| {
        paths.resolve(p).map_or(0, |path| meshes::file_len(&path))
    });
    crate::memory::check(&estimate, limit).map_err(|what| {
        let near = if spec.fluid.is_some() {
            Near::Word(vec!["grid:", "fluid:"])
        } else {
            Near::text("objects:")
        };
        invalid(near, what)
    })?;
    Ok(estimate)
}

/// The `coupling` section: the registered scheme, built.
fn coupling(spec: &SceneSpec) -> Result<Option<Box<dyn Coupling>>, BuildError> {
    let Some(entry) = &spec.coupling else {
        return Ok(None);
    };
    entry
        .0
        .build()
        .map(Some)
        .map_err(|e| BuildError::caused(Near::text("coupling:"), e.to_string(), e))
}

/// The `interactions` section, built for the scene's periodic box ([`SceneSpec::periods`])
/// and its objects (where each one's nodes are and its mesh).
fn interactions(
    spec: &SceneSpec,
    objects: &[Object],
) -> Result<Vec<Box<dyn Interaction>>, BuildError> {
    let periods = spec.periods();
    let surfaces: Vec<InteractionObject<'_>> = objects
        .iter()
        .map(|o| InteractionObject {
            first: o.range.start,
            mesh: &o.mesh,
        })
        .collect();
    let ctx = InteractionBuild {
        periods,
        objects: &surfaces,
    };
    for (k, entry) in spec.interactions.iter().enumerate() {
        if let Some(first) = spec.interactions[..k]
            .iter()
            .position(|e| e.0.name() == entry.0.name())
        {
            return Err(invalid(
                Near::text("interactions:"),
                format!(
                    "interaction `{}` is listed twice (entries {first} and {k}); its forces would add up and its energies share one name; hint: keep one entry with the combined parameters",
                    entry.0.name()
                ),
            ));
        }
    }
    spec.interactions
        .iter()
        .enumerate()
        .map(|(k, entry)| {
            entry.0.build(&ctx).map_err(|e| {
                BuildError::caused(
                    Near::text("interactions:"),
                    format!("interaction {k}: {e}"),
                    e,
                )
            })
        })
        .collect()
}

/// What the coupling implies for each object. A drag relaxes a node of mass m towards the
/// fluid at the rate γ·dt/m per step, and the fluid of a lattice cell that the membrane
/// crosses towards the nodes at about γ·tau·σ/(ρ·a) per LB step (σ the object's nodes per rest
/// area, so that a cell of side a holds σa² of them, each dragging its mass ρa³). The explicit
/// exchange is unstable when their sum reaches about 2 (a 642-node capsule in a 16³ box at
/// a = τ = ρ = m = dt = 1 ran at a sum of 1.76 and blew up at 1.97): a node rate of 2 or more
/// is an error, a sum of 1.5 or more a warning notice, and every object gets a notice with the
/// values.
/// `fluid` gives tau, a and ρ; `every` is the number of scene steps per LB step.
fn coupling_rates(
    spec: &SceneSpec,
    c: &dyn Coupling,
    objects: &[Object],
    dt: f64,
    fluid: &FluidState,
) -> Result<Vec<String>, BuildError> {
    let mut notices = Vec::new();
    if spec.objects.is_empty() {
        notices.push(format!(
            "`coupling: {}` has no objects to couple; the fluid runs alone",
            c.label()
        ));
        return Ok(notices);
    }
    let Some(gamma) = c.friction() else {
        return Ok(notices);
    };
    let p = fluid.lattice.params();
    for o in objects {
        let node = gamma * dt / o.mass;
        let sigma = o.mesh.nodes() as f64 / o.rest.area;
        let cell = gamma * p.tau * sigma / (p.density * p.agrid);
        if node >= 2.0 {
            return Err(invalid(
                Near::text("coupling:"),
                format!(
                    "object `{}`: the friction relaxes a node of mass {} at γ·dt/m = {node:.3} per step, at or above 2, where the explicit drag is unstable; hint: lower `gamma` or `dt`, or raise the mass (γ·dt/m < 1 keeps the drag non-oscillatory)",
                    o.name, o.mass
                ),
            ));
        }
        let mut n = format!(
            "object `{}`: friction γ·dt/m = {node:.3} per step (node side), γ·tau·σ/(ρ·a) ≈ {cell:.3} per LB step (fluid side, σ = {sigma:.3} nodes per area), {} membrane step(s) per LB step",
            o.name, fluid.every
        );
        if node + cell >= 1.5 {
            n.push_str(&format!(
                "; warning: their sum {:.2} is close to or above about 2, where the explicit exchange goes unstable: expect a blow-up; hint: lower `gamma` (or dt and tau), or raise the mass",
                node + cell
            ));
        } else if node >= 1.0 {
            n.push_str("; at or above 1 on the node side the node velocity overshoots the fluid's each step: lower `gamma` or `dt` for a non-oscillatory drag");
        }
        notices.push(n);
    }
    Ok(notices)
}

/// The `boundaries` section as shapes in scene coordinates (for the walls and the guard): the
/// fluid's, validated with it, or, in a scene without a fluid, from the section; seen through
/// the periodic box, so that a node carried a period on meets them as the fluid does
/// (`oif_integrators::lb::periodic`), with the copies a node can reach across a face within
/// the objects' widest wall range (and a lattice spacing more).
fn boundaries(
    spec: &SceneSpec,
    fluid: Option<&FluidState>,
    objects: &[Object],
) -> Result<Vec<PeriodicShape>, BuildError> {
    let shapes: Vec<Shape> = match fluid {
        Some(f) => f
            .lattice
            .params()
            .boundaries
            .iter()
            .map(|b| b.shape.clone())
            .collect(),
        None => spec
            .boundaries
            .iter()
            .enumerate()
            .map(|(b, bs)| {
                crate::fluid::shape(&bs.shape).map_err(|what| {
                    invalid(
                        Near::Nth("shape:".into(), b),
                        format!("boundary {b}: {what}"),
                    )
                })
            })
            .collect::<Result<_, _>>()?,
    };
    let reach = objects
        .iter()
        .filter_map(|o| o.walls.as_ref())
        .map(|w| w.cutoff() + w.offset())
        .fold(0.0, f64::max);
    let margin = reach + fluid.map_or(0.0, |f| f.lattice.params().agrid);
    let periods = spec.periods();
    Ok(shapes
        .into_iter()
        .map(|s| PeriodicShape::new(s, periods, margin))
        .collect())
}

/// The `fluid` and `boundaries` sections, and the scene's time step (the LB step when a fluid
/// scene leaves `dt` out); with the notices the user should see.
fn fluid_and_dt(spec: &SceneSpec) -> Result<(Option<FluidState>, f64, Vec<String>), BuildError> {
    let mut notices = Vec::new();
    let Some(f) = &spec.fluid else {
        return match spec.dt {
            Some(dt) => Ok((None, dt, notices)),
            None => Err(invalid(
                Near::text("stop:"),
                "missing field named `dt`; hint: a scene without a fluid needs a time step, e.g. `dt: 0.01`".into(),
            )),
        };
    };
    let (fluid, dt) = crate::fluid::build(f, &spec.boundaries, spec.dt).map_err(|e| {
        let near = match e.boundary {
            Some(b) => Near::Nth(e.near.into(), b),
            None => Near::Word(vec![e.near, "fluid:"]),
        };
        invalid(near, e.what)
    })?;
    if let Some(o) = spec.objects.iter().find(|o| o.name == "fluid") {
        return Err(invalid(
            Near::text(format!("\"{}\"", o.name)),
            "an object is named `fluid`, the name of the fluid's outputs; hint: rename the object"
                .into(),
        ));
    }
    if !spec.objects.is_empty() && spec.coupling.is_none() {
        notices.push(
            "the objects and the fluid run side by side without coupling; hint: add e.g. `coupling: immersed_boundary(kernel: trilinear)` to couple them".into(),
        );
    }
    Ok((Some(fluid), dt, notices))
}

/// What objects require of the other sections (an integrator, unless the coupling carries the
/// nodes; the one the coupling needs), and what requires objects (a `converged` stop rule).
fn object_requirements(
    spec: &SceneSpec,
    coupling: Option<&dyn Coupling>,
) -> Result<(), BuildError> {
    if let Some(c) = coupling.filter(|_| !spec.objects.is_empty()) {
        if c.carries_nodes() && spec.integrator.is_some() {
            return Err(invalid(
                Near::text("integrator:"),
                format!(
                    "`{}` moves the massless nodes with the fluid, so the scene must not have an `integrator`; hint: remove it, or couple with `friction(gamma: ..)` to move massive nodes with an integrator",
                    c.label()
                ),
            ));
        }
        if c.friction().is_some() && spec.integrator.as_ref().map(|i| i.0.name()) != Some("verlet")
        {
            return Err(invalid(
                Near::text(if spec.integrator.is_some() {
                    "integrator:"
                } else {
                    "coupling:"
                }),
                format!(
                    "`{}` drags massive nodes moved by velocity Verlet, as in ESPResSo; hint: use `integrator: verlet(damping: 0.0)` (the fluid is the damping)",
                    c.label()
                ),
            ));
        }
        if c.carries_nodes() {
            return Ok(());
        }
    }
    if !spec.objects.is_empty() && spec.integrator.is_none() {
        return Err(invalid(
            Near::text("objects:"),
            "missing field named `integrator`; hint: objects need one, e.g. `integrator: overdamped(gamma: 1.0)`".into(),
        ));
    }
    if spec.objects.is_empty() && matches!(spec.stop, StopSpec::Converged { .. }) {
        return Err(invalid(
            Near::text("converged"),
            "`converged` watches membrane forces and velocities, and the scene has no objects; hint: use `steps(N)` or `time(T)`".into(),
        ));
    }
    Ok(())
}

/// The `objects` section: every object's mesh, rest shape, deformations and moduli, its
/// nodes in one particle store; with the notices of the meshes.
fn objects(
    spec: &SceneSpec,
    paths: &Paths,
) -> Result<(Particles, Vec<Object>, Vec<String>), BuildError> {
    let mut particles = Particles::new();
    let mut objects = Vec::new();
    let mut notices = Vec::new();
    file_names(spec)?;
    if let Some(l) = spec
        .loads
        .iter()
        .find(|l| !spec.objects.iter().any(|o| o.name == l.object))
    {
        let names: Vec<String> = spec
            .objects
            .iter()
            .map(|o| format!("`{}`", o.name))
            .collect();
        return Err(invalid(
            Near::text(format!("\"{}\"", l.object)),
            format!(
                "`loads`: no object is named `{}`; hint: the objects are {}",
                l.object,
                names.join(", ")
            ),
        ));
    }
    let mut shared = Shared::default();
    let mut seen: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    for o in &spec.objects {
        let earlier = seen.entry(o.name.as_str()).or_default();
        objects.push(object(
            o,
            *earlier,
            spec,
            &mut shared,
            paths,
            &mut particles,
            &mut notices,
        )?);
        *earlier += 1;
    }
    Ok((particles, objects, notices))
}

/// Object names that would write the same output files ([`crate::names`]): `"a,b"` and
/// `"a_b"` are both `vtk/a_b.pvd`; with a fluid, `"Fluid"` is the fluid's `vtk/fluid.pvd` on a
/// case-insensitive file system.
fn file_names(spec: &SceneSpec) -> Result<(), BuildError> {
    let mut names: Vec<&str> = spec.objects.iter().map(|o| o.name.as_str()).collect();
    if spec.fluid.is_some() {
        names.push("fluid");
    }
    if let Some((i, j)) = crate::names::check_unique(&names) {
        let stem = crate::names::file_stem(names[i]);
        let (a, b) = (names[i], names[j]);
        let point = if j < spec.objects.len() { b } else { a };
        return Err(invalid(
            Near::text(format!("\"{point}\"")),
            format!(
                "the names `{a}` and `{b}` would write the same output files (`vtk/{stem}.pvd`: a name keeps ASCII letters, digits, `-` and `_` in file names, every other character becomes `_`, and case is ignored); hint: rename one of them"
            ),
        ));
    }
    Ok(())
}

/// What the copies of one template at one scale share: the mesh as loaded (before placement),
/// its topology and the engine's layout of it. Placements that differ in rotation and
/// translation only keep the topology valid and the orientation outward, so one `Mesh` serves
/// them all; a different scale (which may mirror) gets its own.
#[derive(Default)]
struct Shared {
    meshes: std::collections::HashMap<(String, [u64; 3]), SharedMesh>,
}

struct SharedMesh {
    raw: meshes::RawMesh,
    mesh: Arc<Mesh>,
    layout: Arc<Layout>,
}

/// One object of `scene`, after `earlier` objects of the same name (an error unless 0); a copy
/// of a template takes its mesh and moduli from it and shares the topology and layout in
/// `shared` with the other copies at the same scale; the scene's `loads` on it become `load`
/// laws after its moduli.
fn object(
    o: &ObjectSpec,
    earlier: usize,
    scene: &SceneSpec,
    shared: &mut Shared,
    paths: &Paths,
    particles: &mut Particles,
    notices: &mut Vec<String>,
) -> Result<Object, BuildError> {
    let template: Option<(&str, &TemplateSpec)> = o.template.as_ref().and_then(|t| {
        scene
            .templates
            .get_key_value(t)
            .map(|(name, t)| (name.as_str(), t))
    });
    let loads = scene
        .loads
        .iter()
        .enumerate()
        .filter(|(_, l)| l.object == o.name);
    let near = format!("\"{}\"", o.name);
    if earlier > 0 {
        return Err(invalid(
            Near::Nth(near, earlier),
            format!(
                "two objects are named `{}`; hint: object names must be unique",
                o.name
            ),
        ));
    }
    let at = || Near::text(&near);
    let mass = positive(
        &near,
        &format!("object `{}`: `mass`", o.name),
        o.mass.unwrap_or(1.0),
    )?;
    let Some(mesh_spec) = &o.mesh else {
        return Err(invalid(
            at(),
            format!(
                "object `{}` has no `mesh`; hint: give `mesh` and `moduli`, or `template`",
                o.name
            ),
        ));
    };
    let mesh_err = |source: oif_core::MeshError| {
        BuildError::caused(at(), format!("object `{}`: {source}", o.name), source)
    };
    let key = template.map(|(t, _)| (t.to_owned(), o.place.scale.map(f64::to_bits)));
    let (mut positions, mesh, layout) = match key.as_ref().and_then(|k| shared.meshes.get(k)) {
        Some(s) => {
            let mut positions = s.raw.positions.clone();
            meshes::place(&mut positions, &o.place)
                .map_err(|e| invalid(at(), format!("object `{}`: {e}", o.name)))?;
            if let Some(node) = positions
                .iter()
                .position(|p| !p.iter().all(|c| c.is_finite()))
            {
                return Err(invalid(
                    at(),
                    format!(
                        "object `{}`: node {node} is not finite after its placement",
                        o.name
                    ),
                ));
            }
            (positions, s.mesh.clone(), Some(s.layout.clone()))
        }
        None => {
            // The generators were bounded before the memory estimate (`memory`).
            let raw = meshes::load(mesh_spec, paths)?;
            meshes::bounded(raw.positions.len() as u64, "the mesh")
                .map_err(|e| invalid(at(), format!("object `{}`: {e}", o.name)))?;
            let mut positions = raw.positions.clone();
            meshes::place(&mut positions, &o.place)
                .map_err(|e| invalid(at(), format!("object `{}`: {e}", o.name)))?;
            let (mesh, mesh_notices) =
                Mesh::new(&positions, &raw.triangles, raw.surface).map_err(mesh_err)?;
            for n in mesh_notices {
                notices.push(format!("object `{}`: {n}", o.name));
            }
            let mesh = Arc::new(mesh);
            match key {
                Some(k) => {
                    let layout = Arc::new(Layout::new(&mesh));
                    shared.meshes.insert(
                        k,
                        SharedMesh {
                            raw,
                            mesh: mesh.clone(),
                            layout: layout.clone(),
                        },
                    );
                    (positions, mesh, Some(layout))
                }
                None => (positions, mesh, None),
            }
        }
    };
    let rest = RestShape::new(&mesh, &positions).map_err(mesh_err)?;
    let mut pinned = Vec::new();
    for d in &o.deform {
        meshes::deform(&mut positions, &mut pinned, d).map_err(|e| {
            let keyword = match d {
                DeformSpec::Scale { .. } => "scale",
                DeformSpec::MoveVertex { .. } => "move_vertex",
                DeformSpec::Pin { .. } => "pin",
            };
            // Point at the deformation of this object: the first one after its name.
            let near = Near::After {
                anchor: near.clone(),
                anchor_nth: earlier,
                keyword,
            };
            invalid(near, format!("object `{}`: {e}", o.name))
        })?;
    }
    if let Some(node) = positions
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite()))
    {
        return Err(invalid(
            at(),
            format!(
                "object `{}`: node {node} is not finite after the deformations",
                o.name
            ),
        ));
    }
    if let Some(v0) = rest.volume {
        let v = ObjectQuantities::compute(
            &mesh,
            &positions,
            oif_core::Needs {
                volume: true,
                ..Default::default()
            },
        )
        .volume();
        if v.is_nan() || v <= 0.0 {
            let near = Near::After {
                anchor: near.clone(),
                anchor_nth: earlier,
                keyword: "deform",
            };
            return Err(invalid(
                near,
                format!(
                    "object `{}`: the deformations turn the mesh inside out (signed volume {v:.4e}, rest volume {v0:.4e}); hint: a scale with an odd number of negative factors mirrors the object and inverts its orientation; mirror it in `place` instead (the rest shape is then taken mirrored and oriented outward), or use positive factors",
                    o.name
                ),
            ));
        }
    }
    let ctx = BuildContext {
        object: &o.name,
        mesh: &mesh,
        rest: &rest,
    };
    let mut moduli = Vec::new();
    let entries = template.map_or(&o.moduli[..], |(_, t)| &t.moduli[..]);
    for entry in entries {
        let m = entry.0.build(&ctx).map_err(|source| {
            BuildError::caused(at(), format!("object `{}`: {source}", o.name), source)
        })?;
        moduli.push(m);
    }
    let mut load_laws = Vec::new();
    for (k, l) in loads {
        let (axis, fraction, largest) = match l.nodes {
            NodeSetSpec::Largest { axis, fraction } => (axis, fraction, true),
            NodeSetSpec::Smallest { axis, fraction } => (axis, fraction, false),
        };
        let here = || Near::Nth("loads:".to_owned(), 0);
        let nodes = oif_forces::load::select(&rest.positions, axis.index(), fraction, largest)
            .map_err(|e| invalid(here(), format!("loads[{k}] (object `{}`): {e}", o.name)))?;
        let law = oif_forces::load::Load::new(nodes, Vec3::from(l.total)).map_err(|source| {
            BuildError::caused(
                here(),
                format!("loads[{k}] (object `{}`): {source}", o.name),
                source,
            )
        })?;
        load_laws.push((k, moduli.len()));
        moduli.push(oif_core::engine::Law::object(law));
    }
    let forces = match layout {
        Some(layout) => ForceSet::with_layout(moduli, &mesh, layout),
        None => ForceSet::new(moduli, &mesh),
    };
    let walls = match o.walls {
        None => None,
        Some(WallsSpec::SoftSphere {
            a,
            n,
            cutoff,
            offset,
        }) => Some(SoftSphere::new(a, n, cutoff, offset).map_err(|source| {
            BuildError::caused(
                Near::After {
                    anchor: near.clone(),
                    anchor_nth: earlier,
                    keyword: "soft_sphere",
                },
                format!("object `{}`: walls: {source}", o.name),
                source,
            )
        })?),
    };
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
    Ok(Object {
        name: o.name.clone(),
        template: o.template.clone(),
        mesh,
        rest,
        range,
        forces,
        quantities: ObjectQuantities::default(),
        initial_centroid,
        rest_radius,
        max_step_move: match o.max_step_move {
            Some(m) => positive("max_step_move", "`max_step_move`", m)?,
            None => 0.5 * min_edge,
        },
        mass,
        walls,
        walls_cache: Default::default(),
        loads: load_laws,
    })
}

/// The `integrator` section: the registered integrator, built.
fn integrator(spec: &SceneSpec) -> Result<Box<dyn Integrator>, BuildError> {
    // NOTE: a scene without objects has no integrator; the placeholder never enters the plan.
    let Some(entry) = &spec.integrator else {
        return Ok(Box::new(Overdamped::new(1.0)));
    };
    entry
        .0
        .build()
        .map_err(|e| BuildError::caused(Near::text("integrator:"), e.to_string(), e))
}

/// The `stop` section, with the scene's time step `dt`.
fn stop(spec: &StopSpec, dt: f64) -> Result<Stop, BuildError> {
    Ok(match *spec {
        StopSpec::Steps(n) => Stop {
            max_steps: n,
            max_force: None,
            max_velocity: None,
        },
        StopSpec::Time(t) => {
            if !(t.is_finite() && t >= 0.0) {
                return Err(invalid(
                    Near::text("time("),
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
                    Near::text("converged"),
                    "`converged` needs `max_force` or `max_velocity` (or both); hint: `converged(max_force: 1e-8, max_steps: 100000)`".into(),
                ));
            }
            for (what, tol) in [("max_force", max_force), ("max_velocity", max_velocity)] {
                if let Some(t) = tol {
                    positive(what, &format!("`{what}`"), t)?;
                }
            }
            Stop {
                max_steps,
                max_force,
                max_velocity,
            }
        }
    })
}

/// The `record` section (a profile needs a fluid).
fn record(spec: &SceneSpec, has_fluid: bool) -> Result<Record, BuildError> {
    if spec.record.series_every == 0 || spec.record.vtk_every == Some(0) {
        return Err(invalid(
            Near::text("record"),
            "recording cadences must be ≥ 1 step".into(),
        ));
    }
    if spec.record.profile.is_some() && !has_fluid {
        return Err(invalid(
            Near::text("profile"),
            "`profile` records a fluid velocity profile, and the scene has no `fluid`".into(),
        ));
    }
    if let Some(s) = &spec.record.suspension {
        if !has_fluid {
            return Err(invalid(
                Near::text("suspension"),
                "`suspension` records the flow rate and the cells' profile in a fluid, and the scene has no `fluid`; hint: add a `fluid` (and walls across the channel), or remove `record.suspension`".into(),
            ));
        }
        if s.across == s.flow || !s.average_from.is_finite() {
            return Err(invalid(
                Near::text("suspension"),
                format!(
                    "`suspension` needs `across` and `flow` to differ and a finite `average_from`, found across: {}, flow: {}, average_from: {}; hint: `across` is the walls' normal and `flow` the driven direction, e.g. `(across: y, flow: x)`",
                    s.across.name(),
                    s.flow.name(),
                    s.average_from
                ),
            ));
        }
    }
    Ok(Record {
        series_every: spec.record.series_every,
        vtk: spec.record.vtk,
        vtk_every: spec.record.vtk_every,
        vtk_format: spec.record.vtk_format,
        profile: spec.record.profile,
        suspension: spec.record.suspension,
        populations: match spec.record.cells {
            CellsLayout::Columns => None,
            CellsLayout::Table => Some(populations(spec)?),
            CellsLayout::Auto if spec.objects.iter().any(|o| o.template.is_some()) => {
                Some(populations(spec)?)
            }
            CellsLayout::Auto => None,
        },
    })
}

/// The radius of `positions` about `centroid` if every node lies on one sphere.
fn sphere_radius(positions: &[Vec3], centroid: Vec3) -> Option<f64> {
    let r: Vec<f64> = positions.iter().map(|p| (p - centroid).norm()).collect();
    let mean = r.iter().sum::<f64>() / r.len() as f64;
    (positions.len() >= 4 && mean > 0.0 && r.iter().all(|x| (x - mean).abs() <= 1e-4 * mean))
        .then_some(mean)
}
