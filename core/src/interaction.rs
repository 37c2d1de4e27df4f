//! Interactions between objects: forces between the nodes of different membranes (contact),
//! evaluated once per step over all nodes of all objects, and their registry.
//!
//! An interaction sees every node of the scene at once, with the object each belongs to
//! ([`InteractionNodes`]), because what it computes (which nodes of *other* objects are near)
//! cannot be split by object without losing the O(N) neighbour search. Like the moduli, each
//! interaction announces itself with `inventory::submit! { InteractionFactory { .. } }` from the
//! crate that defines it (`oif-forces` registers `soft_sphere`), and a scene's `interactions`
//! section finds it by name (the registry is declared with [`crate::registry!`]).
//!
//! ```
//! use oif_core::interaction::{InteractionBuild, InteractionNodes};
//! use oif_core::Vec3;
//! let x = [Vec3::zeros(), Vec3::x()];
//! let nodes = InteractionNodes { positions: &x, owner: &[0, 1] };
//! assert_eq!(nodes.positions.len(), nodes.owner.len());
//! let open = InteractionBuild { periods: [None; 3], objects: &[] };
//! assert!(open.periods.iter().all(Option::is_none));
//! ```

use crate::Vec3;
use crate::mesh::Mesh;

/// Every node of the scene, in the particle store's order.
#[derive(Debug, Clone, Copy)]
pub struct InteractionNodes<'a> {
    /// Positions.
    pub positions: &'a [Vec3],
    /// The index of the object each node belongs to.
    pub owner: &'a [u32],
}

/// What an interaction is built for.
#[derive(Debug, Clone, Copy)]
pub struct InteractionBuild<'a> {
    /// The period of each periodic axis of the scene (the fluid's box), `None` for an open one.
    pub periods: [Option<f64>; 3],
    /// The scene's objects in the particle store's order (object `k` is the owner `k` of
    /// [`InteractionNodes`]), for interactions that read the membranes' triangles; empty for
    /// one built without a scene.
    pub objects: &'a [InteractionObject<'a>],
}

/// One object as an interaction sees it at set-up: where its nodes are and its topology.
#[derive(Debug, Clone, Copy)]
pub struct InteractionObject<'a> {
    /// Its first node in the particle store; its nodes are `first..first + mesh.nodes()`.
    pub first: usize,
    /// Its mesh (topology; the positions come with each evaluation).
    pub mesh: &'a Mesh,
}

/// Why an interaction was refused or could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("interaction `{interaction}`: {what}")]
pub struct InteractionError {
    /// The registered name.
    pub interaction: &'static str,
    /// The node (in the particle store) the failure is about, if one.
    pub node: Option<usize>,
    /// What is wrong, with a hint.
    pub what: String,
}

/// Forces between nodes of different objects.
pub trait Interaction: Send + Sync + std::fmt::Debug {
    /// The registered name.
    fn name(&self) -> &'static str;
    /// Adds the interaction's force on every node to `forces` (one entry per node). On an error
    /// no force has been added.
    fn add_forces(
        &mut self,
        nodes: InteractionNodes<'_>,
        forces: &mut [Vec3],
    ) -> Result<(), InteractionError>;
    /// The interaction's energy at `nodes` (not on the hot path: observers call it when they
    /// record, so it may allocate).
    fn energy(&self, nodes: InteractionNodes<'_>) -> Result<f64, InteractionError>;
    /// Whether the forces are minus the gradient of a potential of the positions (a symmetric
    /// stiffness), so that the interaction cannot feed energy into the objects; `false` unless
    /// stated (`tests/tests/forces_conservative.rs` holds every registered claim against the
    /// finite-difference stiffness).
    fn conservative(&self) -> bool {
        false
    }
}

/// An interaction's parsed, typed parameters.
pub trait InteractionSpec: Send + Sync + std::fmt::Debug {
    /// The registered name.
    fn name(&self) -> &'static str;
    /// Validates the parameters against the scene and builds the interaction.
    fn build(&self, ctx: &InteractionBuild<'_>) -> Result<Box<dyn Interaction>, InteractionError>;
}

crate::registry! {
    /// A registered interaction: its name, a one-line summary and its parameter parser.
    pub struct InteractionFactory for dyn InteractionSpec {
        what: "interaction",
        example: "`soft_sphere(a: 0.001, n: 1.2, cutoff: 0.3)`",
    }
}
