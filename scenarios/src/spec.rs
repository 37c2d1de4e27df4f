//! The RON schema of a scene: plain data types, deserialized with `deny_unknown_fields` and
//! externally tagged enums, and validated into runtime types by [`crate::build`].
//!
//! These types are the file format; nothing at run time holds them. `docs/SCENES.md`
//! documents every field with examples.

use crate::moduli::ModulusEntry;
use serde::Deserialize;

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
    /// The units the numbers of this scene are in (printed, never converted for membranes).
    #[serde(default)]
    pub units: UnitsSpec,
    /// The membranes.
    pub objects: Vec<ObjectSpec>,
    /// How particles move.
    pub integrator: IntegratorSpec,
    /// Time step (time unit).
    pub dt: f64,
    /// When the run ends.
    pub stop: StopSpec,
    /// What is recorded and how often.
    #[serde(default)]
    pub record: RecordSpec,
    /// Reserved for the lattice-Boltzmann fluid (not available yet).
    #[serde(default)]
    pub fluid: Option<Reserved>,
    /// Reserved for the fluid–membrane coupling (not available yet).
    #[serde(default)]
    pub coupling: Option<Reserved>,
    /// Reserved for walls and obstacles (not available yet).
    #[serde(default)]
    pub boundaries: Option<Reserved>,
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

/// One membrane.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Unique name, used in outputs.
    pub name: String,
    /// Where its triangulation comes from.
    pub mesh: MeshSpec,
    /// Placement applied before the rest shape is taken.
    #[serde(default)]
    pub place: PlaceSpec,
    /// Deformations applied after the rest shape is taken, in order.
    #[serde(default)]
    pub deform: Vec<DeformSpec>,
    /// Elastic laws by registered name, e.g. `local_area_proportional(kal: 1.0)`.
    pub moduli: Vec<ModulusEntry>,
    /// Mass of every node (mass unit).
    #[serde(default = "one")]
    pub mass: f64,
    /// The blow-up guard: the farthest a node may move in one step before the run stops as
    /// unstable (length unit; default half the shortest rest edge).
    #[serde(default)]
    pub max_step_move: Option<f64>,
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

/// Placement: scale, then rotate, then translate.
#[derive(Debug, Clone, Deserialize)]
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
#[derive(Debug, Clone, Deserialize)]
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

/// The particle integrator (`MODEL.md` §3).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum IntegratorSpec {
    /// x' = F/γ.
    Overdamped {
        /// Friction γ (mass / time), default 1.
        #[serde(default = "one")]
        gamma: f64,
    },
    /// Velocity Verlet with optional damping −c·v.
    Verlet {
        /// Damping c (mass / time), default 0.
        #[serde(default)]
        damping: f64,
    },
    /// Velocity Verlet with Langevin friction and noise.
    Langevin {
        /// Friction γ (mass / time).
        gamma: f64,
        /// Temperature kT (energy), default 0.
        #[serde(default, rename = "kT")]
        kt: f64,
        /// Seed of the noise, default 0.
        #[serde(default)]
        seed: u64,
    },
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
        }
    }
}

/// A section the format reserves for a later release; any content is refused with a message.
#[derive(Debug, Clone)]
pub struct Reserved;

impl<'de> Deserialize<'de> for Reserved {
    fn deserialize<D: serde::Deserializer<'de>>(_: D) -> Result<Self, D::Error> {
        Err(serde::de::Error::custom(
            "this section is reserved for the lattice-Boltzmann fluid, its coupling and boundaries, which this build does not run yet; hint: remove it (membrane-only scenes need none)",
        ))
    }
}
