//! The borrowed contexts every law works in, the object-wide quantities, and the [`Modulus`]
//! trait of the laws that act on a whole object at once (element laws: [`crate::law`]).
//! Object-wide quantities (total area, volume, centroid) are
//! computed once per step by the caller, and only those some modulus declared in
//! [`Modulus::needs`].

use crate::Vec3;
use crate::error::ModulusError;
use crate::mesh::Mesh;
use crate::parallel;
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

impl ObjectQuantities {
    /// Computes exactly the quantities `needs` asks for (deterministic reductions; the
    /// engine's `ForceSet::quantities` gives the same bits faster).
    pub fn compute(mesh: &Mesh, positions: &[Vec3], needs: Needs) -> ObjectQuantities {
        ObjectQuantities::with_area_and_volume(positions, needs, |area, volume| {
            crate::measure::area_and_volume(mesh, positions, area, volume)
        })
    }

    /// The quantities `needs` asks for, the area and volume from `area_and_volume(area,
    /// volume)` (called only when one of them is needed; it returns S_g and V), the centroid
    /// summed here.
    pub fn with_area_and_volume(
        positions: &[Vec3],
        needs: Needs,
        area_and_volume: impl FnOnce(bool, bool) -> (f64, f64),
    ) -> ObjectQuantities {
        // NOTE: area and volume, when both are needed, come from one sweep over the triangles.
        let (area, volume) = if needs.area || needs.volume {
            let (s, v) = area_and_volume(needs.area, needs.volume);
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

/// A law acting on a whole object at once (rather than element by element, [`crate::law`]),
/// such as `volume_proportional`, whose force on a node depends on every node.
pub trait Modulus: Send + Sync + Debug {
    /// The registered name, e.g. `"volume_proportional"`.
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

    /// See [`crate::Bond::conservative`]: `false` unless the law states it.
    fn conservative(&self) -> bool {
        false
    }
    /// An estimate of the largest stiffness (force per length) this law puts on one node, for
    /// the stable time-step estimate. Zero for a law that stores no energy.
    fn node_stiffness(&self, _ctx: &BuildContext<'_>) -> f64 {
        0.0
    }

    /// Sets the parameter `name` to `value` between steps (a scene's `protocol` ramping a
    /// load): `Ok(true)` when the law has such a parameter and took the value, `Ok(false)` when
    /// it has none of that name (the default: a law's parameters are fixed once built), an
    /// error for a value outside its domain.
    fn set_parameter(&mut self, _name: &str, _value: &[f64]) -> Result<bool, ModulusError> {
        Ok(false)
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
