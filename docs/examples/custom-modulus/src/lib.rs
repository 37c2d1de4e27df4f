//! # A law from outside oif: `harmonic_spring`
//!
//! A linear spring along every edge of the membrane, pulling the edge back to its rest length
//! L₀:
//!
//! ```text
//! F_A = −k (L − L₀) (A − B) / L,   F_B = −F_A,   E = ½ k Σ_edges (L − L₀)²
//! ```
//!
//! with `k` in force per length.
//!
//! This crate exists to prove that a law can live in its own crate: it depends on `oif-core`
//! only, registers itself with `inventory::submit!`, and no file of `core/` or `forces/` names
//! it. It is written as a scalar function of one edge's two end positions, and it still runs in
//! the one shared pass over the object's elements, with the built-in laws. A binary makes it
//! available by linking it: `use oif_custom_modulus as _;`. `docs/CUSTOM-MODULUS.md` walks
//! through this file.
//!
//! ```
//! use oif_core::{shapes, BuildContext, ForceContext, Mesh, ModulusSpec, Needs, ObjectQuantities, RestShape, Surface, Vec3};
//! use oif_custom_modulus::HarmonicSpring;
//! let (p0, t) = shapes::tetrahedron();
//! let (mesh, _) = Mesh::new(&p0, &t, Surface::Closed).unwrap();
//! let rest = RestShape::new(&mesh, &p0).unwrap();
//! let mut law = HarmonicSpring { k: 2.0 }.build(&BuildContext { object: "t", mesh: &mesh, rest: &rest }).unwrap();
//! let p: Vec<Vec3> = p0.iter().map(|x| x * 1.5).collect(); // every edge 1.5 L₀
//! let v = vec![Vec3::zeros(); 4];
//! let q = ObjectQuantities::compute(&mesh, &p, Needs::NONE);
//! let ctx = ForceContext { mesh: &mesh, rest: &rest, positions: &p, velocities: &v, object: &q };
//! let mut f = vec![Vec3::zeros(); 4];
//! law.add_forces(&ctx, &mut f).unwrap();
//! // Stretched uniformly, every node is pulled towards the centroid.
//! let c = p.iter().sum::<Vec3>() / 4.0;
//! assert!(f.iter().zip(&p).all(|(f, x)| f.dot(&(c - x)) > 0.0));
//! // E = ½ k Σ (L/2)², L the rest lengths.
//! let want: f64 = rest.edge_lengths.iter().map(|l| 0.5 * 2.0 * (0.5 * l).powi(2)).sum();
//! assert!((law.energy(&ctx) - want).abs() < 1e-12 * want);
//! ```

use oif_core::ModulusFactory;
use oif_core::modulus::non_negative;
use oif_core::{Bond, BuildContext, ForceContext, Law, ModulusError, ModulusSpec, Vec3};
use serde::Deserialize;

/// Parameters of `harmonic_spring`, as written in a scene: `harmonic_spring(k: 0.5)`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HarmonicSpring {
    /// Spring constant k (force / length).
    pub k: f64,
}

/// The registered name.
pub const NAME: &str = "harmonic_spring";

inventory::submit! {
    ModulusFactory {
        name: NAME,
        summary: "linear edge springs to the rest length: F = −k (L − L0) e; parameter k (example crate)",
        parse: ModulusFactory::parse_spec::<HarmonicSpring>,
    }
}

impl ModulusSpec for HarmonicSpring {
    fn name(&self) -> &'static str {
        NAME
    }

    fn build(&self, _ctx: &BuildContext<'_>) -> Result<Law, ModulusError> {
        let k = non_negative(NAME, "k", self.k)?;
        Ok(Law::edge(Spring { k }))
    }
}

/// The built `harmonic_spring` law of one object.
#[derive(Debug, Clone, Copy)]
pub struct Spring {
    /// Spring constant k (force / length).
    pub k: f64,
}

impl Bond<2> for Spring {
    /// A central force of the edge length alone: minus the gradient of `element_energy`.
    fn conservative(&self) -> bool {
        true
    }

    fn name(&self) -> &'static str {
        NAME
    }

    fn forces(&self, i: usize, [a, b]: [Vec3; 2], ctx: &ForceContext<'_>) -> [Vec3; 2] {
        let d = a - b;
        let len = d.norm();
        let f = d * (-self.k * (len - ctx.rest.edge_lengths[i]) / len);
        [f, -f]
    }

    fn element_energy(&self, i: usize, [a, b]: [Vec3; 2], ctx: &ForceContext<'_>) -> f64 {
        let stretch = (a - b).norm() - ctx.rest.edge_lengths[i];
        0.5 * self.k * stretch * stretch
    }

    fn node_stiffness(&self, ctx: &BuildContext<'_>) -> f64 {
        let edges = ctx.mesh.edge_incidence();
        let degree = (0..edges.nodes()).map(|i| edges.of(i).len()).max();
        self.k * degree.unwrap_or(0) as f64
    }
}
