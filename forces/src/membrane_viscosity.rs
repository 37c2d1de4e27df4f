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

use crate::common::non_negative;
use oif_core::ModulusFactory;
use oif_core::engine::kernels::{self, LaneKernel};
#[cfg(test)]
use oif_core::engine::lanes;
use oif_core::engine::lanes::{LANES, V4};
use oif_core::engine::{BondLanes, LaneChunk, Law};
use oif_core::{Bond, BuildContext, ForceContext, ModulusError, ModulusSpec, Needs, Vec3};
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
        parse: ModulusFactory::parse_spec::<MembraneViscosity>,
    }
}

impl ModulusSpec for MembraneViscosity {
    fn name(&self) -> &'static str {
        NAME
    }
    fn build(&self, _ctx: &BuildContext<'_>) -> Result<Law, ModulusError> {
        Ok(Law::edge_lanes(MembraneViscosityModulus {
            kvisc: non_negative(NAME, "kvisc", self.kvisc)?,
        }))
    }
}

/// The built `membrane_viscosity` law of one object.
#[derive(Debug)]
pub struct MembraneViscosityModulus {
    kvisc: f64,
}

/// One step's inputs of the edge force F_A = k_visc ((v_B − v_A) · e) e.
struct Kernel<'a> {
    ends: &'a [[[u32; LANES]; 2]],
    v: &'a [Vec3],
    k: f64,
}

impl LaneKernel<2> for Kernel<'_> {
    #[inline(always)]
    fn compute(&self, g: usize, x: &[V4; 2]) -> [V4; 2] {
        let [a, b] = *x;
        let t = &self.ends[g];
        let (va, vb) = (V4::gather_u32(self.v, t[0]), V4::gather_u32(self.v, t[1]));
        let d = a - b;
        let f = d * ((vb - va).dot(&d) * self.k / d.norm_squared());
        [f, -f]
    }
}

impl Bond<2> for MembraneViscosityModulus {
    /// A dashpot: no stiffness at rest velocities, and its power −kvisc Σ ((v_B − v_A)·e)² is
    /// never positive.
    fn conservative(&self) -> bool {
        true
    }

    fn name(&self) -> &'static str {
        NAME
    }
    fn needs(&self) -> Needs {
        Needs {
            velocities: true,
            ..Needs::NONE
        }
    }
    fn forces(&self, i: usize, [a, b]: [Vec3; 2], ctx: &ForceContext<'_>) -> [Vec3; 2] {
        let e = ctx.mesh.edges()[i];
        let v = ctx.velocities;
        let d = a - b;
        // ((v_B − v_A)·e) e = ((v_B − v_A)·d) d / |d|²
        use oif_core::geometry::{dot, norm_squared};
        let f = d * (dot(&(v[e.b] - v[e.a]), &d) * self.kvisc / norm_squared(&d));
        [f, -f]
    }
}

impl BondLanes<2> for MembraneViscosityModulus {
    fn add_lane_chunk(&self, ctx: &ForceContext<'_>, chunk: &LaneChunk<'_>, acc: &mut [f64]) {
        let kernel = Kernel {
            ends: chunk.layout.edge_lanes(),
            v: ctx.velocities,
            k: self.kvisc,
        };
        kernels::add_lane_chunk(chunk, acc, &kernel);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::{assert_lanes_match, test_body, with_context};

    #[test]
    fn lane_kernel_gives_the_scalar_bits() {
        let (mesh, rest, x, v) = test_body();
        let n = mesh.edges().len() - 1; // a partial last lane group
        let edges = &mesh.edges()[..n];
        let ends = lanes::index_table(&edges.iter().map(|e| [e.a, e.b]).collect::<Vec<_>>());
        let kernel = Kernel {
            ends: &ends,
            v: &v,
            k: 0.8,
        };
        let law = MembraneViscosityModulus { kvisc: 0.8 };
        with_context(&mesh, &rest, &x, &v, |ctx| {
            assert_lanes_match(n, &ends, &x, &kernel, |i| {
                let e = edges[i];
                law.forces(i, [x[e.a], x[e.b]], ctx)
            });
        });
    }
}
