//! # A modulus from outside oif: `tether`
//!
//! A harmonic tether of every node to its rest position,
//!
//! ```text
//! F_i = −k (x_i − x_i0),     E = ½ k Σ_i |x_i − x_i0|²
//! ```
//!
//! with `k` in force per length. It is not force-free (it pins the object in space), which is
//! what one wants for, say, holding a cell in place while the fluid develops.
//!
//! This crate exists to prove that a modulus can live in its own crate: it depends on
//! `oif-core` only, registers itself with `inventory::submit!`, and no file of `core/` or
//! `forces/` names it. A binary makes it available by linking it: `use oif_custom_modulus as _;`.
//! `docs/CUSTOM-MODULUS.md` walks through this file.
//!
//! ```
//! use oif_core::{registry, shapes, BuildContext, ForceContext, Mesh, Needs, ObjectQuantities, RestShape, Surface, Vec3};
//! use oif_custom_modulus::Tether;
//! use oif_core::ModulusSpec;
//! let (p0, t) = shapes::tetrahedron();
//! let (mesh, _) = Mesh::new(&p0, &t, Surface::Closed).unwrap();
//! let rest = RestShape::new(&mesh, &p0).unwrap();
//! let mut m = Tether { k: 2.0 }.build(&BuildContext { object: "t", mesh: &mesh, rest: &rest }).unwrap();
//! let mut p = p0.clone();
//! p[3].z += 0.5;
//! let v = vec![Vec3::zeros(); 4];
//! let q = ObjectQuantities::compute(&mesh, &p, Needs::NONE);
//! let ctx = ForceContext { mesh: &mesh, rest: &rest, positions: &p, velocities: &v, object: &q };
//! let mut f = vec![Vec3::zeros(); 4];
//! m.add_forces(&ctx, &mut f).unwrap();
//! assert_eq!(f[3], Vec3::new(0.0, 0.0, -1.0));
//! assert_eq!(m.energy(&ctx), 0.25);
//! ```

use oif_core::modulus::non_negative;
use oif_core::registry::{ModulusFactory, parse_spec};
use oif_core::{BuildContext, ForceContext, Modulus, ModulusError, ModulusSpec, Vec3};
use serde::Deserialize;

/// Parameters of `tether`, as written in a scene: `tether(k: 0.5)`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tether {
    /// Spring constant k (force / length).
    pub k: f64,
}

/// The registered name.
pub const NAME: &str = "tether";

inventory::submit! {
    ModulusFactory {
        name: NAME,
        summary: "harmonic tether of each node to its rest position: F = −k (x − x0); parameter k (example crate)",
        parse: parse_spec::<Tether>,
    }
}

impl ModulusSpec for Tether {
    fn name(&self) -> &'static str {
        NAME
    }

    fn build(&self, _ctx: &BuildContext<'_>) -> Result<Box<dyn Modulus>, ModulusError> {
        let k = non_negative(NAME, "k", self.k)?;
        Ok(Box::new(TetherModulus { k }))
    }
}

/// The built `tether` law of one object.
#[derive(Debug)]
pub struct TetherModulus {
    k: f64,
}

impl Modulus for TetherModulus {
    fn name(&self) -> &'static str {
        NAME
    }

    fn add_forces(
        &mut self,
        ctx: &ForceContext<'_>,
        forces: &mut [Vec3],
    ) -> Result<(), ModulusError> {
        // Per node, so each force is written once: no gather, trivially deterministic.
        for ((f, x), x0) in forces
            .iter_mut()
            .zip(ctx.positions)
            .zip(&ctx.rest.positions)
        {
            *f -= (x - x0) * self.k;
        }
        Ok(())
    }

    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        let sum: f64 = ctx
            .positions
            .iter()
            .zip(&ctx.rest.positions)
            .map(|(x, x0)| (x - x0).norm_squared())
            .sum();
        0.5 * self.k * sum
    }

    fn node_stiffness(&self, _ctx: &BuildContext<'_>) -> f64 {
        self.k
    }
}
