//! The RON schema of a scene: plain data types, deserialized with `deny_unknown_fields` and
//! externally tagged enums, and validated into runtime types by [`crate::build`].
//!
//! These types are the file format; nothing at run time holds them. `docs/SCENES.md`
//! documents every field with examples.

use crate::moduli::{CouplingEntry, IntegratorEntry, InteractionEntry, ModulusEntry};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A point or vector `(x, y, z)`.
pub type Triple = [f64; 3];

/// A whole scene file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    /// A name for outputs and messages (default: the file stem or built-in name).
    #[serde(default)]
    pub name: Option<String>,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The units the numbers of this scene are in (printed; the fluid converts them to
    /// lattice units, membranes use them as they are).
    #[serde(default)]
    pub units: UnitsSpec,
    /// Cell types by name, each defined once (mesh, moduli, mass, walls), which objects and
    /// `seeding` place copies of; the copies share the mesh's topology and the engine's layout
    /// (`crate::seeding`, docs/SCENES.md "Templates and seeding").
    #[serde(default)]
    pub templates: BTreeMap<String, TemplateSpec>,
    /// The membranes (may be empty when the scene has a fluid).
    #[serde(default)]
    pub objects: Vec<ObjectSpec>,
    /// Changes of the run at given times (`crate::protocol`): the fluid's body force or a
    /// load's total set or ramped, an interaction switched off or on.
    #[serde(default)]
    pub protocol: Vec<ProtocolEntry>,
    /// A file of placed copies of templates, as a run writes them to `placements.ron`
    /// ([`Placement`]): appended to `objects`, before `seeding`. A relative path is read
    /// from the scene file's folder (built-in scenes and `--set`: the current folder).
    #[serde(default)]
    pub placements: Option<String>,
    /// Copies of templates placed at random without overlaps, after `objects`
    /// (`crate::seeding`).
    #[serde(default)]
    pub seeding: Vec<SeedSpec>,
    /// How particles move (required when there are objects).
    #[serde(default)]
    pub integrator: Option<IntegratorEntry>,
    /// Time step (time unit); with a fluid it defaults to the LB step `tau`, of which it
    /// must be a whole fraction.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Multi-rate stepping: the objects' forces (their moduli and walls) and the interactions
    /// between objects are evaluated at every `forces_every`-th scene step (steps 0, k, 2k, ..
    /// of the run, counted from its start) and held in between, while the fluid, the coupling
    /// and the integrator run every step (HemoCell's `stepMaterialEvery`). Default 1: every
    /// step. An accuracy-for-time trade: docs/ACCURACY.md "Multi-rate stepping".
    #[serde(default)]
    pub forces_every: Option<u64>,
    /// When the run ends.
    pub stop: StopSpec,
    /// What is recorded and how often.
    #[serde(default)]
    pub record: RecordSpec,
    /// The lattice-Boltzmann fluid.
    #[serde(default)]
    pub fluid: Option<FluidSpec>,
    /// How the objects exchange momentum with the fluid: a registered coupling such as
    /// `immersed_boundary(kernel: roma3)` or `friction(gamma: 1.5)` (needs a fluid and objects).
    #[serde(default)]
    pub coupling: Option<CouplingEntry>,
    /// Forces between the nodes of different objects (contact), each a registered interaction
    /// such as `soft_sphere(a: 0.001, n: 1.2, cutoff: 0.3)`, over all objects at once.
    #[serde(default)]
    pub interactions: Vec<InteractionEntry>,
    /// Solid boundaries of the fluid (walls, obstacles), in scene coordinates.
    #[serde(default)]
    pub boundaries: Vec<BoundarySpec>,
    /// The run checks that stop a physically bad run with exit status 3 (`crate::checks`),
    /// each on by default.
    #[serde(default)]
    pub checks: ChecksSpec,
    /// Constant external forces on chosen sets of an object's nodes (an optical-tweezers
    /// stretch), each added to its object's laws as `load` (`oif_forces::load`).
    #[serde(default)]
    pub loads: Vec<LoadSpec>,
}

/// One `loads` entry: the total force `total` split equally over the nodes `nodes` of object
/// `object`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadSpec {
    /// The object's name.
    pub object: String,
    /// Which of its nodes, chosen on its rest shape.
    pub nodes: NodeSetSpec,
    /// The total force on the set, (Fx, Fy, Fz) in scene units.
    pub total: Triple,
}

/// A set of an object's nodes, chosen on its rest shape (`oif_forces::load::select`).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum NodeSetSpec {
    /// The `fraction` (in (0, 0.5]) of the nodes with the largest coordinate along `axis`.
    #[serde(rename = "largest")]
    Largest {
        /// The axis.
        axis: Axis,
        /// The share of the object's nodes, round(fraction · N), at least one.
        fraction: f64,
    },
    /// The `fraction` of the nodes with the smallest coordinate along `axis`.
    #[serde(rename = "smallest")]
    Smallest {
        /// The axis.
        axis: Axis,
        /// The share of the object's nodes.
        fraction: f64,
    },
}

impl SceneSpec {
    /// The scene's periodic box: with a fluid every axis is periodic with the lattice's
    /// length (grid × agrid; the fluid's box wraps); without one every axis is open. The one
    /// owner of that rule: the seeding's overlap tests, the boundaries' wrap and the
    /// interactions' minimum image read it.
    pub fn periods(&self) -> [Option<f64>; 3] {
        match &self.fluid {
            Some(f) => [0, 1, 2].map(|a| Some(f.grid[a] as f64 * f.agrid)),
            None => [None; 3],
        }
    }
}

/// The unit system a scene is written in.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitsSpec {
    /// Length unit, e.g. `"µm"`.
    #[serde(default = "unit")]
    pub length: String,
    /// Time unit, e.g. `"µs"`.
    #[serde(default = "unit")]
    pub time: String,
    /// Mass unit, e.g. `"pg"`.
    #[serde(default = "unit")]
    pub mass: String,
}

fn unit() -> String {
    "1".to_owned()
}

impl Default for UnitsSpec {
    fn default() -> Self {
        Self {
            length: unit(),
            time: unit(),
            mass: unit(),
        }
    }
}

/// One membrane: written out (`mesh` and `moduli`), or a copy of a template (`template`,
/// which gives the mesh, moduli, mass, walls and `max_step_move`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Unique name, used in outputs.
    pub name: String,
    /// Where its triangulation comes from (required without a template; with one, taken from
    /// it when the scene is built).
    #[serde(default)]
    pub mesh: Option<MeshSpec>,
    /// Placement applied before the rest shape is taken.
    #[serde(default)]
    pub place: PlaceSpec,
    /// Deformations applied after the rest shape is taken, in order.
    #[serde(default)]
    pub deform: Vec<DeformSpec>,
    /// Elastic laws by registered name, e.g. `local_area_proportional(kal: 1.0)` (required
    /// without a template, the template's with one).
    #[serde(default)]
    pub moduli: Vec<ModulusEntry>,
    /// Mass of every node (mass unit), default 1 (a copy takes its template's).
    #[serde(default)]
    pub mass: Option<f64>,
    /// The blow-up guard: the farthest a node may move in one step before the run stops as
    /// unstable (length unit; default half the shortest rest edge).
    #[serde(default)]
    pub max_step_move: Option<f64>,
    /// The repulsion of its nodes from every boundary of the scene, e.g.
    /// `soft_sphere(a: 1e-4, n: 1.2, cutoff: 0.1)`.
    #[serde(default)]
    pub walls: Option<WallsSpec>,
    /// The template it is a copy of (a key of the scene's `templates`).
    #[serde(default)]
    pub template: Option<String>,
}

/// A cell type: what every copy of it shares. A copy is placed by its object's `place`
/// (scale, rotation, translation) and may be deformed by its `deform`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TemplateSpec {
    /// Where its triangulation comes from.
    pub mesh: MeshSpec,
    /// Elastic laws by registered name, built for each copy from the copy's rest shape.
    pub moduli: Vec<ModulusEntry>,
    /// Mass of every node (mass unit).
    #[serde(default = "one")]
    pub mass: f64,
    /// The blow-up guard of each copy (length unit; default half the shortest rest edge).
    #[serde(default)]
    pub max_step_move: Option<f64>,
    /// The repulsion of each copy's nodes from the scene's boundaries.
    #[serde(default)]
    pub walls: Option<WallsSpec>,
}

/// Copies of a template placed at random in a region: uniform positions, uniformly random
/// orientations, no two cells (seeded or written out) closer than `gap`, from `seed`
/// (`crate::seeding`). Exactly one of `count` and `volume_fraction`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeedSpec {
    /// The template placed.
    pub template: String,
    /// Names are `PREFIX_0001`, `PREFIX_0002`, ... (default: the template's name).
    #[serde(default)]
    pub prefix: Option<String>,
    /// How many cells.
    #[serde(default)]
    pub count: Option<u64>,
    /// Or the fraction of the region's volume the cells' rest volume fills.
    #[serde(default)]
    pub volume_fraction: Option<f64>,
    /// Where the cells go.
    pub region: RegionSpec,
    /// The smallest distance between the surfaces of two cells (triangle to triangle) and
    /// between a node and the region's surface (length unit), default 0 (cells may not
    /// touch).
    #[serde(default)]
    pub gap: f64,
    /// The scale of every copy (per axis), default (1, 1, 1).
    #[serde(default = "ones")]
    pub scale: Triple,
    /// The seed of the random placement.
    #[serde(default)]
    pub seed: u64,
    /// Placement attempts per cell before giving up (default 1000).
    #[serde(default = "thousand")]
    pub attempts: u64,
}

fn thousand() -> u64 {
    1000
}

/// Where seeded cells go.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum RegionSpec {
    /// An axis-aligned box, lower ≤ x ≤ upper.
    Box {
        /// Lower corner.
        lower: Triple,
        /// Upper corner.
        upper: Triple,
    },
    /// The fluid's domain: inside the lattice's box and outside every boundary.
    Fluid,
}

/// How an object's nodes are kept out of the scene's boundaries.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum WallsSpec {
    /// ESPResSo's soft-sphere repulsion V(d) = a (d − offset)^(−n) for d < cutoff + offset, d
    /// the node's distance to a boundary's surface (`oif_forces::repulsion`).
    SoftSphere {
        /// Strength a (energy · length^n).
        a: f64,
        /// Exponent n.
        n: f64,
        /// Range r_c beyond the offset (length).
        cutoff: f64,
        /// Offset δ of the singularity from the surface (length), default 0.
        #[serde(default)]
        offset: f64,
    },
}

fn one() -> f64 {
    1.0
}

/// A mesh source: a generator or a file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum MeshSpec {
    /// A single triangle by its corners (an open surface).
    Triangle {
        /// First corner.
        a: Triple,
        /// Second corner.
        b: Triple,
        /// Third corner; the normal is (b − a) × (c − a).
        c: Triple,
    },
    /// The tetrahedron (0,0,0), (1,0,0), (0,1,0), (0,0,1).
    Tetrahedron,
    /// A sphere: the icosahedron subdivided `level` times (10·4^level + 2 nodes).
    Icosphere {
        /// Subdivision level.
        level: u32,
        /// Radius (default 1).
        #[serde(default = "one")]
        radius: f64,
    },
    /// An icosphere scaled by `axes` (semi-axes).
    Ellipsoid {
        /// Subdivision level.
        level: u32,
        /// Semi-axes.
        axes: Triple,
    },
    /// The Evans–Fung biconcave red blood cell mapped from an icosphere.
    Rbc {
        /// Subdivision level of the icosphere it is mapped from.
        level: u32,
        /// Cell radius R0 (default 3.91, in µm).
        #[serde(default = "rbc_radius")]
        radius: f64,
    },
    /// ESPResSo's `nodes.dat` + `triangles.dat` (0-based).
    Espresso {
        /// Nodes file; `@meshes/` resolves against the reference mesh folder.
        nodes: String,
        /// Triangles file.
        triangles: String,
    },
    /// An OFF file.
    Off {
        /// Path (relative to the scene file).
        path: String,
    },
    /// A Wavefront OBJ file (triangles only).
    Obj {
        /// Path (relative to the scene file).
        path: String,
    },
}

fn rbc_radius() -> f64 {
    3.91
}

/// One change of a scene's `protocol` (times in the scene's time unit, values in its units).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum ProtocolEntry {
    /// From time `at` on, `path` (`fluid.body_force_density`, `loads[K].total`) has `value`.
    Set {
        /// When.
        at: f64,
        /// What.
        path: String,
        /// The value (x, y, z).
        value: Triple,
    },
    /// From `from` to `to`, `path` goes linearly from the value it has at `from` to `value`,
    /// and keeps `value` after.
    Ramp {
        /// The ramp's start.
        from: f64,
        /// Its end (after `from`).
        to: f64,
        /// What.
        path: String,
        /// The value reached at `to`.
        value: Triple,
    },
    /// From time `at` on, the effect (an interaction: `interactions/NAME`) does not run.
    Off {
        /// When.
        at: f64,
        /// The effect's name in the plan (`oif plan`).
        effect: String,
    },
    /// From time `at` on, the effect runs again.
    On {
        /// When.
        at: f64,
        /// The effect's name in the plan.
        effect: String,
    },
}

/// One copy of a template as a `placements.ron` file lists it (`placements:`): what a
/// seeding (or an earlier placements file) put where, so that a packed suspension can be
/// reused and shared.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Placement {
    /// The copy's name.
    pub name: String,
    /// The template (a key of the scene's `templates`).
    pub template: String,
    /// Where it goes.
    pub place: PlaceSpec,
}

/// Placement: scale, then rotate, then translate.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PlaceSpec {
    /// Per-axis scale about the origin of the mesh's coordinates.
    #[serde(default = "ones")]
    pub scale: Triple,
    /// Rotation about an axis through the origin.
    #[serde(default)]
    pub rotate: Option<RotateSpec>,
    /// Translation.
    #[serde(default)]
    pub translate: Triple,
}

fn ones() -> Triple {
    [1.0; 3]
}

impl Default for PlaceSpec {
    fn default() -> Self {
        Self {
            scale: ones(),
            rotate: None,
            translate: [0.0; 3],
        }
    }
}

/// A rotation.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RotateSpec {
    /// The axis (any length but zero).
    pub axis: Triple,
    /// The angle in degrees, right-handed.
    pub degrees: f64,
}

/// A deformation applied after the rest shape is taken.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum DeformSpec {
    /// Scale each axis.
    Scale {
        /// Factors per axis.
        factors: Triple,
        /// About the object's node centroid (default) or the origin.
        #[serde(default)]
        about: About,
    },
    /// Move one node to a position.
    MoveVertex {
        /// Node index (0-based).
        node: usize,
        /// New position.
        to: Triple,
    },
    /// Hold nodes in place for the whole run.
    Pin {
        /// Node indices (0-based).
        nodes: Vec<usize>,
    },
}

/// The fixed point of a scaling.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum About {
    /// The object's node centroid.
    #[default]
    Centroid,
    /// The coordinate origin.
    Origin,
}

/// When a run ends.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum StopSpec {
    /// After this many steps.
    Steps(u64),
    /// When the time reaches this value.
    Time(f64),
    /// When the largest node force and/or speed falls below a tolerance, or after `max_steps`.
    Converged {
        /// Tolerance on max |F| (force unit).
        #[serde(default)]
        max_force: Option<f64>,
        /// Tolerance on max |v| (length / time).
        #[serde(default)]
        max_velocity: Option<f64>,
        /// Step cap.
        max_steps: u64,
    },
}

/// What a run records.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordSpec {
    /// A `series.csv` row every this many steps (and at the first and last step).
    #[serde(default = "hundred")]
    pub series_every: u64,
    /// Write VTK files (first and last step, and every `vtk_every` steps if given).
    #[serde(default = "yes")]
    pub vtk: bool,
    /// VTK cadence in steps.
    #[serde(default)]
    pub vtk_every: Option<u64>,
    /// How the VTK files store their arrays: `binary` (appended raw, zlib-compressed; the
    /// default) or `ascii` (readable text, 11–15 times the bytes; docs/PERFORMANCE.md).
    #[serde(default)]
    pub vtk_format: VtkFormat,
    /// A fluid velocity profile written to `profile.csv` at the end of the run.
    #[serde(default)]
    pub profile: Option<ProfileSpec>,
    /// The objects' outlines in a plane, drawn at chosen times into `outlines.png`/`.svg`.
    #[serde(default)]
    pub outlines: Option<OutlinesSpec>,
    /// A suspension's observables in `series.csv` and `summary.json`: flow rate,
    /// volume-fraction profile, cell-free layers (`crate::suspension`).
    #[serde(default)]
    pub suspension: Option<SuspensionSpec>,
    /// Where the per-object quantities go: `columns` (each object's columns in `series.csv`,
    /// one `.pvd` per object), `table` (one row per cell per record in `cells.csv`, one `.pvd`
    /// per population) or `auto` (the default: `table` when the scene has copies of templates,
    /// `columns` otherwise).
    #[serde(default)]
    pub cells: CellsLayout,
}

/// Where a run writes its objects' quantities and frames (`record.cells`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CellsLayout {
    /// `table` when any object is a copy of a template (seeded or written with `template:`),
    /// `columns` otherwise.
    #[default]
    Auto,
    /// Each object's columns in `series.csv` (`NAME.area`, ...), one `.pvd` per object.
    Columns,
    /// One row per object per record in `cells.csv`; one `.pvd` per population (the copies of
    /// a template together, each written-out object alone).
    Table,
}

/// What `record.suspension` asks for.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuspensionSpec {
    /// The axis across the channel (the walls' normal): the profile's direction.
    pub across: Axis,
    /// The flow direction: the flow rate's component.
    pub flow: Axis,
    /// Rows at or after this time (scene units) enter the averages of `summary.json`.
    #[serde(default)]
    pub average_from: f64,
}

/// How the `.vtp` and `.vti` files store their arrays.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VtkFormat {
    /// Appended raw data, zlib-compressed (`vtkZLibDataCompressor`, UInt64 headers).
    #[default]
    Binary,
    /// Numbers as text inside each `DataArray`.
    Ascii,
}

/// The outline picture: each object cut by the plane normal to `normal` through the object's
/// initial centroid, at every time of `at` and at the end of the run, drawn with the fluid's
/// boundaries in that plane (`outlines.png`, `outlines.svg`, `outlines.csv`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutlinesSpec {
    /// The normal of the cutting planes (default `z`: the picture shows the x–y plane).
    #[serde(default = "z_axis")]
    pub normal: Axis,
    /// The times (scene time unit, ascending, ≥ 0) of the panels besides the run's end.
    #[serde(default)]
    pub at: Vec<f64>,
}

fn z_axis() -> Axis {
    Axis::Z
}

/// A velocity profile across the fluid: one row per layer of nodes normal to `axis`, the
/// velocity `component` averaged over the fluid nodes of the layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileSpec {
    /// The direction the profile runs along (the first column, in scene length units).
    pub axis: Axis,
    /// The velocity component averaged (the second column).
    pub component: Axis,
}

/// A coordinate axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// x.
    X,
    /// y.
    Y,
    /// z.
    Z,
}

impl Axis {
    /// 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// `"x"`, `"y"` or `"z"`.
    pub fn name(self) -> &'static str {
        ["x", "y", "z"][self.index()]
    }
}

fn hundred() -> u64 {
    100
}

fn yes() -> bool {
    true
}

impl Default for RecordSpec {
    fn default() -> Self {
        Self {
            series_every: hundred(),
            vtk: true,
            vtk_every: None,
            vtk_format: VtkFormat::default(),
            profile: None,
            outlines: None,
            suspension: None,
            cells: CellsLayout::default(),
        }
    }
}

/// The lattice-Boltzmann fluid (MODEL §4), in the scene's physical units.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidSpec {
    /// Nodes along x, y and z; node (i, j, k) sits at ((i + ½)·agrid, (j + ½)·agrid, (k + ½)·agrid).
    pub grid: [usize; 3],
    /// Node spacing (length unit).
    pub agrid: f64,
    /// LB time step (time unit).
    pub tau: f64,
    /// Mass density (mass / length³).
    pub density: f64,
    /// Kinematic viscosity (length² / time).
    pub kinematic_viscosity: f64,
    /// Uniform body force density (force / length³), default zero.
    #[serde(default)]
    pub body_force_density: Triple,
    /// Collision operator, default `trt(magic: 0.1875)`.
    #[serde(default)]
    pub collision: CollisionSpec,
    /// Storage precision of the populations, default `f64`.
    #[serde(default)]
    pub precision: PrecisionSpec,
    /// Initial flow, default `rest`.
    #[serde(default)]
    pub initial: InitialSpec,
}

fn magic() -> f64 {
    3.0 / 16.0
}

/// The collision operator.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum CollisionSpec {
    /// Two relaxation times; `magic` Λ = (τ⁺ − ½)(τ⁻ − ½), default 3/16.
    Trt {
        /// The magic parameter.
        #[serde(default = "magic")]
        magic: f64,
    },
    /// One relaxation time.
    Bgk,
    /// Multiple relaxation times (d'Humières).
    Mrt {
        /// Magic parameter of the odd moments, default 3/16.
        #[serde(default = "magic")]
        magic: f64,
        /// Bulk viscosity (length² / time); default ⅔ of the kinematic viscosity.
        #[serde(default)]
        bulk_viscosity: Option<f64>,
    },
}

impl Default for CollisionSpec {
    fn default() -> Self {
        CollisionSpec::Trt { magic: magic() }
    }
}

/// Storage precision of the populations (the collision is computed in f64 either way).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PrecisionSpec {
    /// 8 bytes per population.
    #[default]
    F64,
    /// 4 bytes per population.
    F32,
}

/// The flow the fluid starts from (equilibrium populations of this velocity and the
/// scene's density).
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum InitialSpec {
    /// At rest.
    #[default]
    Rest,
    /// The same velocity everywhere (velocity unit).
    Uniform {
        /// The velocity.
        velocity: Triple,
    },
    /// The Taylor–Green vortex in the x–y plane of a square periodic box of side L:
    /// u = u0 (−cos(kx) sin(ky), sin(kx) cos(ky), 0), k = 2π/L.
    TaylorGreen {
        /// Amplitude (velocity unit).
        u0: f64,
    },
    /// A simple shear along x with its gradient along y, u = (rate (y − y0), 0, 0): the
    /// steady Couette profile between walls moving at ±rate·H/2, so a run starts developed.
    Shear {
        /// The shear rate γ̇ (1 / time).
        rate: f64,
        /// The height y0 (length) where the flow is at rest.
        y0: f64,
    },
}

/// One solid boundary of the fluid.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundarySpec {
    /// The region it occupies (nodes whose centre lies inside are boundary nodes).
    pub shape: ShapeSpec,
    /// Velocity of its surface (velocity unit), default at rest.
    #[serde(default)]
    pub velocity: Triple,
}

/// A solid region in scene coordinates.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum ShapeSpec {
    /// A half-space: solid where n̂·x < offset (the normal points into the fluid).
    Wall {
        /// Normal, pointing into the fluid (any length but zero).
        normal: Triple,
        /// Signed distance of the plane from the origin along n̂.
        offset: f64,
    },
    /// An axis-aligned box, lower ≤ x ≤ upper.
    Box {
        /// Lower corner.
        lower: Triple,
        /// Upper corner.
        upper: Triple,
    },
    /// A circular cylinder; infinitely long unless `length` is given.
    Cylinder {
        /// A point on the axis (the centre when finite).
        center: Triple,
        /// Axis direction (any length but zero).
        axis: Triple,
        /// Radius.
        radius: f64,
        /// Length along the axis; default infinite.
        #[serde(default)]
        length: Option<f64>,
    },
    /// A ball.
    Sphere {
        /// Centre.
        center: Triple,
        /// Radius.
        radius: f64,
    },
    /// Inside any of the shapes.
    Union(Vec<ShapeSpec>),
    /// Inside the first shape and outside the second.
    Difference(Box<ShapeSpec>, Box<ShapeSpec>),
    /// Outside the shape (a pipe is the complement of a cylinder).
    Complement(Box<ShapeSpec>),
}

/// The run checks (`crate::checks`, docs/SCENES.md "checks"): each is on by default with the
/// threshold its type documents, `off` turns one off, `on(..)` changes its thresholds.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChecksSpec {
    /// Steps between two checks (default: the `series_every` of `record`); the checks also run
    /// at every step that writes an output, before writing it.
    #[serde(default)]
    pub every: Option<u64>,
    /// Nodes reversing their motion every step: an oscillation at the step's frequency.
    #[serde(default)]
    pub oscillation: Toggle<OscillationSpec>,
    /// Stored energy growing under damping with nothing driving the object.
    #[serde(default)]
    pub energy_growth: Toggle<EnergyGrowthSpec>,
    /// The smallest triangle quality Q_T collapsing.
    #[serde(default)]
    pub min_quality: Toggle<MinQualitySpec>,
    /// Hinges folded beyond an angle between their triangles' normals.
    #[serde(default)]
    pub folds: Toggle<FoldsSpec>,
    /// An object's surface crossing itself (edge–triangle crossings).
    #[serde(default)]
    pub self_intersection: Toggle<SelfIntersectionSpec>,
    /// The enclosed volume turning inside out or vanishing.
    #[serde(default)]
    pub volume: Toggle<VolumeSpec>,
    /// The fluid's measured Mach number.
    #[serde(default)]
    pub mach: Toggle<MachSpec>,
}

/// A run check, on (with its thresholds) or off.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Toggle<T> {
    /// Not checked.
    Off,
    /// Checked with these thresholds.
    On(T),
}

impl<T: Default> Default for Toggle<T> {
    fn default() -> Self {
        Toggle::On(T::default())
    }
}

impl<T: Copy> Toggle<T> {
    /// The thresholds when on.
    pub fn on(&self) -> Option<T> {
        match self {
            Toggle::Off => None,
            Toggle::On(t) => Some(*t),
        }
    }
}

/// `oscillation`: fails when over `window` consecutive steps the objects' node displacements
/// reverse every step (the correlation of two successive displacements below −0.5) without
/// decaying (the last displacement at least `keep` times the first).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OscillationSpec {
    /// Steps watched before each check (default 16, at least 3).
    pub window: u64,
    /// Smallest ratio of the last to the first displacement of the window (default 0.5).
    pub keep: f64,
}

impl Default for OscillationSpec {
    fn default() -> Self {
        Self {
            window: 16,
            keep: 0.5,
        }
    }
}

/// `energy_growth`: fails when an object's energy (stored elastic energy plus, with inertia,
/// kinetic energy) rose at each of the last `window` checks and is above `factor` times its
/// lowest value of the run (and above it by more than 1 % of the starting energy), under a damping integrator with nothing driving the object (no
/// fluid coupling, no thermal noise, no walls).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnergyGrowthSpec {
    /// Checks in a row with a rise (default 3).
    pub window: u64,
    /// The factor over the lowest energy (default 2).
    pub factor: f64,
}

impl Default for EnergyGrowthSpec {
    fn default() -> Self {
        Self {
            window: 3,
            factor: 2.0,
        }
    }
}

/// `min_quality`: fails when an object's smallest triangle quality Q_T is below `below` and
/// below `fall` times its value at the start.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MinQualitySpec {
    /// Absolute limit (default 0.02; an equilateral triangle has Q_T = 1).
    pub below: f64,
    /// Limit relative to the start (default 0.1).
    pub fall: f64,
}

impl Default for MinQualitySpec {
    fn default() -> Self {
        Self {
            below: 0.02,
            fall: 0.1,
        }
    }
}

/// `folds`: fails when the normals of a hinge's two triangles make an angle above `degrees`
/// and above the hinge's rest angle.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FoldsSpec {
    /// The limit in degrees (default 150; 0 is flat, 180 folded flat onto itself).
    pub degrees: f64,
}

impl Default for FoldsSpec {
    fn default() -> Self {
        Self { degrees: 150.0 }
    }
}

/// `self_intersection`: fails when more than `max_crossings` edges of an object cross one of
/// its triangles (edges and triangles sharing a node do not count).
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SelfIntersectionSpec {
    /// Crossings tolerated (default 0).
    pub max_crossings: u64,
}

/// `volume`: fails when a closed object's signed volume is ≤ 0 (inside out), or, for an
/// object with a volume law, below `below` times its rest volume.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VolumeSpec {
    /// Fraction of the rest volume (default 0.5).
    pub below: f64,
}

impl Default for VolumeSpec {
    fn default() -> Self {
        Self { below: 0.5 }
    }
}

/// `mach`: the fluid's largest speed in lattice units over the speed of sound c_s = 1/√3;
/// warns above `warn` (once, in the outcome and `summary.json`), fails above `fail`. (A
/// non-positive or non-finite density fails every check step, whether `mach` is on or off.)
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MachSpec {
    /// Warning limit (default 0.2, |u| ≈ 0.115 lattice units).
    pub warn: f64,
    /// Failure limit (default 0.5, |u| ≈ 0.29 lattice units).
    pub fail: f64,
}

impl Default for MachSpec {
    fn default() -> Self {
        Self {
            warn: 0.2,
            fail: 0.5,
        }
    }
}
