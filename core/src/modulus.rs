//! The [`Modulus`] trait every elastic law implements, and the borrowed contexts it works in.
//!
//! A modulus is dispatched once per object per step; its inner loops run over the concrete
//! element slices of the [`Mesh`]. Object-wide quantities (total area, volume, centroid) are
//! computed once per step by the caller, and only those some modulus declared in
//! [`Modulus::needs`].

use crate::Vec3;
use crate::error::ModulusError;
use crate::frame::FrameNeeds;
use crate::lanes::{F4, V4};
use crate::mesh::Mesh;
use crate::parallel;
use crate::pass::{ElementKind, LaneChunk};
use crate::rest::RestShape;
use std::fmt::Debug;

/// Object-wide quantities a modulus needs, so they are computed once per step and only when
/// needed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Needs {
    /// The current total area S_g.
    pub area: bool,
    /// The current signed volume V.
    pub volume: bool,
    /// The current node centroid W.
    pub centroid: bool,
    /// Node velocities (a dissipative law).
    pub velocities: bool,
}

impl Needs {
    /// Nothing beyond positions.
    pub const NONE: Needs = Needs {
        area: false,
        volume: false,
        centroid: false,
        velocities: false,
    };

    /// The union of two sets of needs.
    pub fn union(self, other: Needs) -> Needs {
        Needs {
            area: self.area || other.area,
            volume: self.volume || other.volume,
            centroid: self.centroid || other.centroid,
            velocities: self.velocities || other.velocities,
        }
    }
}

/// Object-wide quantities of the current configuration; each is present only when it was
/// asked for.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ObjectQuantities {
    area: Option<f64>,
    volume: Option<f64>,
    centroid: Option<Vec3>,
}

/// The total area S_g = Σ S_T and the signed volume V = Σ A · (B × C) / 6 of the triangles of
/// `mesh` at `positions` (each 0 when not asked for), in a fixed order: four triangles at a
/// time, per chunk one partial sum per lane ([`parallel::sum_lanes_pair`]). The rest shape
/// uses the same sums, so an object at rest has exactly its rest area and volume.
pub fn area_and_volume(mesh: &Mesh, positions: &[Vec3], area: bool, volume: bool) -> (f64, f64) {
    let terms = AreaVolume { area, volume };
    let (s, v) = parallel::sum_lanes_pair(
        mesh.triangle_lanes(),
        positions,
        mesh.triangles().len(),
        &terms,
    );
    (s, v / 6.0)
}

/// The area S_T = |(B − A) × (C − A)| / 2 and the volume term A · (B × C) of a triangle.
struct AreaVolume {
    area: bool,
    volume: bool,
}

impl parallel::LaneSum<3> for AreaVolume {
    #[inline(always)]
    fn terms(&self, x: &[V4; 3]) -> (F4, F4) {
        let [a, b, c] = x;
        let zero = F4::splat(0.0);
        let s = if self.area {
            (*b - *a).cross(&(*c - *a)).norm() * 0.5
        } else {
            zero
        };
        let v = if self.volume {
            a.dot(&b.cross(c))
        } else {
            zero
        };
        (s, v)
    }
}

impl ObjectQuantities {
    /// Computes exactly the quantities `needs` asks for (deterministic reductions).
    pub fn compute(mesh: &Mesh, positions: &[Vec3], needs: Needs) -> ObjectQuantities {
        // NOTE: area and volume, when both are needed, come from one sweep over the triangles
        // (one corner gather each), four triangles at a time.
        let (area, volume) = if needs.area || needs.volume {
            let (s, v) = area_and_volume(mesh, positions, needs.area, needs.volume);
            (needs.area.then_some(s), needs.volume.then_some(v))
        } else {
            (None, None)
        };
        ObjectQuantities {
            area,
            volume,
            centroid: needs.centroid.then(|| {
                parallel::sum_vec3(positions.len(), |i| positions[i]) / positions.len() as f64
            }),
        }
    }

    /// Which quantities are present.
    pub fn present(&self) -> Needs {
        Needs {
            area: self.area.is_some(),
            volume: self.volume.is_some(),
            centroid: self.centroid.is_some(),
            velocities: false,
        }
    }

    /// Total area S_g. Panics if no modulus declared `Needs::area` (a bug in that modulus).
    pub fn area(&self) -> f64 {
        self.area
            .expect("object area used but not declared in Modulus::needs")
    }
    /// Signed volume V. Panics if not declared in `Needs::volume`.
    pub fn volume(&self) -> f64 {
        self.volume
            .expect("object volume used but not declared in Modulus::needs")
    }
    /// Node centroid W. Panics if not declared in `Needs::centroid`.
    pub fn centroid(&self) -> Vec3 {
        self.centroid
            .expect("object centroid used but not declared in Modulus::needs")
    }
}

/// Everything a modulus reads to compute forces for one object.
#[derive(Debug, Clone, Copy)]
pub struct ForceContext<'a> {
    /// The object's topology.
    pub mesh: &'a Mesh,
    /// Its rest shape.
    pub rest: &'a RestShape,
    /// Current node positions (local to the object).
    pub positions: &'a [Vec3],
    /// Current node velocities (local to the object).
    pub velocities: &'a [Vec3],
    /// Object-wide quantities, as declared in [`Modulus::needs`].
    pub object: &'a ObjectQuantities,
}

/// What a modulus may look at when it is built for an object.
#[derive(Debug, Clone, Copy)]
pub struct BuildContext<'a> {
    /// Name of the object, for messages.
    pub object: &'a str,
    /// Its topology.
    pub mesh: &'a Mesh,
    /// Its rest shape.
    pub rest: &'a RestShape,
}

/// An elastic (or dissipative) law acting on one object.
pub trait Modulus: Send + Sync + Debug {
    /// The registered name, e.g. `"stretching"`.
    fn name(&self) -> &'static str;

    /// Object-wide quantities this modulus reads.
    fn needs(&self) -> Needs {
        Needs::NONE
    }

    /// Adds this law's forces on every node of the object into `forces` (indexed like
    /// `ctx.positions`). Fails, naming the element, if some element is so degenerate that its
    /// force is not finite; `forces` then holds no meaningful values.
    fn add_forces(
        &mut self,
        ctx: &ForceContext<'_>,
        forces: &mut [Vec3],
    ) -> Result<(), ModulusError>;

    /// The elastic energy of the current configuration (`MODEL.md` §2; for the
    /// non-conservative area and volume laws, the work along the homothety).
    fn energy(&self, ctx: &ForceContext<'_>) -> f64;

    /// An estimate of the largest stiffness (force per length) this law puts on one node, for
    /// the stable time-step estimate. Zero for a law that stores no energy.
    fn node_stiffness(&self, _ctx: &BuildContext<'_>) -> f64 {
        0.0
    }

    /// The element kind whose shared pass ([`crate::pass`]) this law joins, if it computes
    /// its forces element by element through [`Modulus::add_lane_chunk`]. The engine then
    /// gathers the corner positions and the per-node sums once for all the object's laws of
    /// that kind, instead of once per law; [`Modulus::add_forces`] must still give the same
    /// forces on its own.
    fn element_pass(&self) -> Option<ElementKind> {
        None
    }

    /// Adds this law's contributions for the lane groups of `chunk` into `acc` (the same
    /// layout as `chunk.corners`, see [`crate::pass`]). Called only when
    /// [`Modulus::element_pass`] is `Some`, concurrently for different chunks, from inside
    /// the engine's parallel loop: it must run serially (no rayon inside).
    fn add_lane_chunk(&self, _ctx: &ForceContext<'_>, _chunk: &LaneChunk<'_>, _acc: &mut [f64]) {}

    /// For a law of the triangle pass ([`ElementKind::Triangle`]): the per-triangle
    /// quantities it reads from [`LaneChunk::frames`] ([`crate::frame`]), computed once per
    /// chunk for all the laws of the pass. Reading a quantity not declared here gives
    /// unspecified values.
    fn triangle_frame(&self) -> FrameNeeds {
        FrameNeeds::NONE
    }
}

/// Checks that the parameter `parameter` of modulus `modulus` is finite and non-negative, the
/// domain of every stiffness; the error names both and carries a hint.
pub fn non_negative(
    modulus: &'static str,
    parameter: &'static str,
    value: f64,
) -> Result<f64, ModulusError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(ModulusError::Parameter {
            modulus,
            parameter,
            value,
            expected: "must be finite and ≥ 0; hint: moduli are stiffnesses in scene units",
        })
    }
}

/// A modulus's parsed, typed parameters, ready to be built for an object.
pub trait ModulusSpec: Send + Sync + Debug {
    /// The registered name.
    fn name(&self) -> &'static str;
    /// Validates the parameters against the object and builds the modulus.
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Modulus>, ModulusError>;
}
