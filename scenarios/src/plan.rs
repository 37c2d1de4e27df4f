//! The plan: the ordered effects one step of a scene runs, and nothing else.

use oif_core::Needs;

/// One thing a step does, in plan order.
#[derive(Debug, Clone, PartialEq)]
pub enum EffectKind {
    /// Object-wide reductions (area, volume, centroid) of one object, exactly as its moduli
    /// declared in `Modulus::needs`.
    Quantities {
        /// Object index.
        object: usize,
        /// What is computed.
        needs: Needs,
    },
    /// One step of one object's [`oif_core::ForceSet`] adds its forces: the shared pass of
    /// the moduli of one element kind, or one modulus that is not element-wise.
    Forces {
        /// Object index.
        object: usize,
        /// Index into the object's force steps ([`oif_core::ForceSet::steps`]).
        step: usize,
    },
    /// The particle integrator (both halves of the step).
    Integrate,
    /// The lattice-Boltzmann fluid collides and streams, once every `every` steps.
    Fluid {
        /// Scene steps per LB step.
        every: u64,
    },
}

/// A named effect.
#[derive(Debug, Clone, PartialEq)]
pub struct Effect {
    /// Unique name: `OBJECT/quantities`, `OBJECT/KIND[MODULUS+..]` (a shared element pass,
    /// e.g. `cell/triangles[local_area_uniform+volume_uniform]`), `OBJECT/MODULUS` (a modulus
    /// alone, `#2`, `#3`.. appended when it repeats), `integrate/NAME`, `fluid/lb`.
    pub name: String,
    /// What it does.
    pub kind: EffectKind,
}

/// The ordered effects of a scene.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Plan {
    /// In the order they run within a step.
    pub effects: Vec<Effect>,
}

impl Plan {
    /// Effect names in order.
    pub fn names(&self) -> Vec<String> {
        self.effects.iter().map(|e| e.name.clone()).collect()
    }
}

/// The human-readable list of reductions in `needs`.
pub fn describe_needs(needs: Needs) -> String {
    let mut v = Vec::new();
    if needs.area {
        v.push("area");
    }
    if needs.volume {
        v.push("volume");
    }
    if needs.centroid {
        v.push("centroid");
    }
    v.join(", ")
}
