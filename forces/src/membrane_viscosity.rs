//! `membrane_viscosity`: dissipation along each edge.
//!
//! ```text
//! F_A = k_visc ((v_B − v_A) · e) e,   F_B = −F_A,   e = (A − B)/|A − B|
//! ```
//!
//! The force damps the relative velocity of the two ends along their edge; it stores no
//! energy (reported as 0), is force-free and torque-free. Parameter `kvisc`: force per
//! velocity (mass / time). Source: ESPResSo's `oif_local_forces` (`kvisc`).
//!
//! ```
//! use oif_core::{shapes, Mesh, RestShape, Surface, Vec3, ObjectQuantities, Needs, ForceContext, BuildContext, ModulusSpec};
//! use oif_forces::membrane_viscosity::MembraneViscosity;
//! let (p, t) = shapes::tetrahedron();
//! let (mesh, _) = Mesh::new(&p, &t, Surface::Closed).unwrap();
//! let rest = RestShape::new(&mesh, &p).unwrap();
//! let mut m = MembraneViscosity { kvisc: 3.0 }.build(&BuildContext { object: "t", mesh: &mesh, rest: &rest }).unwrap();
//! let mut v = vec![Vec3::zeros(); 4];
//! v[1] = Vec3::new(1.0, 0.0, 0.0); // node 1 moves away from node 0 along their edge
//! let q = ObjectQuantities::compute(&mesh, &p, Needs::NONE);
//! let ctx = ForceContext { mesh: &mesh, rest: &rest, positions: &p, velocities: &v, object: &q };
//! let mut f = vec![Vec3::zeros(); 4];
//! m.add_forces(&ctx, &mut f).unwrap();
//! assert!((f[0].x - 3.0).abs() < 1e-12); // node 0 is dragged along at k_visc · 1
//! ```

use crate::common::{apply, non_negative};
use oif_core::registry::{ModulusFactory, parse_spec};
use oif_core::{BuildContext, ForceContext, Modulus, ModulusError, ModulusSpec, Needs, Vec3};
use serde::Deserialize;

/// Parameters of `membrane_viscosity`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MembraneViscosity {
    /// Edge viscosity k_visc (force per velocity).
    pub kvisc: f64,
}

const NAME: &str = "membrane_viscosity";

inventory::submit! {
    ModulusFactory {
        name: NAME,
        summary: "edge dashpots: F_A = kvisc ((v_B − v_A)·e) e; stores no energy; parameter kvisc",
        parse: parse_spec::<MembraneViscosity>,
    }
}

impl ModulusSpec for MembraneViscosity {
    fn name(&self) -> &'static str {
        NAME
    }
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Modulus>, ModulusError> {
        Ok(Box::new(MembraneViscosityModulus {
            kvisc: non_negative(NAME, "kvisc", self.kvisc)?,
            contrib: vec![Vec3::zeros(); 2 * ctx.mesh.edges().len()],
        }))
    }
}

/// The built `membrane_viscosity` law of one object.
#[derive(Debug)]
pub struct MembraneViscosityModulus {
    kvisc: f64,
    contrib: Vec<Vec3>,
}

impl Modulus for MembraneViscosityModulus {
    fn name(&self) -> &'static str {
        NAME
    }
    fn needs(&self) -> Needs {
        Needs {
            velocities: true,
            ..Needs::NONE
        }
    }
    fn add_forces(
        &mut self,
        ctx: &ForceContext<'_>,
        forces: &mut [Vec3],
    ) -> Result<(), ModulusError> {
        let edges = ctx.mesh.edges();
        let (x, v) = (ctx.positions, ctx.velocities);
        let k = self.kvisc;
        apply::<2, _>(
            NAME,
            "edge",
            ctx.mesh.edge_incidence(),
            &mut self.contrib,
            forces,
            |i| {
                let e = edges[i];
                let d = x[e.a] - x[e.b];
                // ((v_B − v_A)·e) e = ((v_B − v_A)·d) d / |d|²
                let f = d * (k * (v[e.b] - v[e.a]).dot(&d) / d.norm_squared());
                [f, -f]
            },
        )
    }
    fn energy(&self, _ctx: &ForceContext<'_>) -> f64 {
        0.0
    }
}
