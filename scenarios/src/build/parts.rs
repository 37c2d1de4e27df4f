//! What the build gives the simulation: the membranes ([`Object`]) and the other built
//! sections of a scene ([`Parts`]), runtime types that the simulation layer above takes over.

use crate::fluid::FluidState;
use oif_core::interaction::Interaction;
use oif_core::{BuildContext, ForceSet, Mesh, Needs, ObjectQuantities, Particles, RestShape, Vec3};
use oif_forces::repulsion::{SoftSphere, WallsCache};
use oif_integrators::Integrator;
use oif_integrators::coupling::Coupling;
use oif_integrators::lb::PeriodicShape;
use std::ops::Range;
use std::sync::Arc;

/// One membrane: its mesh, rest shape, moduli and particles.
#[derive(Debug)]
pub struct Object {
    /// Unique name.
    pub name: String,
    /// The template it is a copy of (seeded, or written with `template:`).
    pub template: Option<String>,
    /// Topology, shared by the copies of one template (`crate::seeding`).
    pub mesh: Arc<Mesh>,
    /// Rest geometry.
    pub rest: RestShape,
    /// Its particles in the store.
    pub range: Range<usize>,
    /// Its moduli, in scene order ([`ForceSet::moduli`]), grouped into the steps that add
    /// their forces.
    pub forces: ForceSet,
    /// Reductions of the current step (only what `needs` asks for).
    pub quantities: ObjectQuantities,
    /// Node centroid at the start of the run.
    pub initial_centroid: Vec3,
    /// Radius of the rest shape when it is a sphere.
    pub rest_radius: Option<f64>,
    /// Half the shortest rest edge: the largest move one step may make.
    pub max_step_move: f64,
    /// Node mass.
    pub mass: f64,
    /// The repulsion of its nodes from the scene's boundaries.
    pub walls: Option<SoftSphere>,
    /// What the walls remember of each node to skip those far from every boundary.
    pub walls_cache: WallsCache,
    /// Its loads: (index in the scene's `loads`, index of the law in `forces`' moduli).
    pub loads: Vec<(usize, usize)>,
}

impl Object {
    /// The union of its moduli's needs.
    pub fn needs(&self) -> Needs {
        self.forces.needs()
    }

    /// Sum of the moduli's node stiffness estimates (force / length).
    pub fn node_stiffness(&self) -> f64 {
        let ctx = BuildContext {
            object: &self.name,
            mesh: &self.mesh,
            rest: &self.rest,
        };
        self.forces
            .moduli()
            .iter()
            .map(|m| m.node_stiffness(&ctx))
            .sum()
    }
}

/// What a simulation (`crate::simulation::Simulation`) is assembled from: the built sections
/// of a scene.
#[derive(Debug)]
pub struct Parts {
    /// Every node of every object.
    pub particles: Particles,
    /// The membranes, each with its range of `particles`.
    pub objects: Vec<Object>,
    /// How the nodes move (unused when the coupling carries them).
    pub integrator: Box<dyn Integrator>,
    /// The time step.
    pub dt: f64,
    /// The lattice-Boltzmann fluid, if any.
    pub fluid: Option<FluidState>,
    /// The fluid–membrane coupling, if any.
    pub coupling: Option<Box<dyn Coupling>>,
    /// The interactions between objects, in scene order.
    pub interactions: Vec<Box<dyn Interaction>>,
    /// The scene's solid regions (the fluid's boundaries, in scene coordinates): the objects'
    /// walls repel from them, and a node found inside one stops the run.
    pub boundaries: Vec<PeriodicShape>,
    /// Steps between evaluations of the objects' forces and the interactions (≥ 1; held in
    /// between: the scene's `forces_every`).
    pub forces_every: u64,
}
