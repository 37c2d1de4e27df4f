//! # oif-core
//!
//! The vocabulary every other oif crate speaks: the particle store, membrane meshes and their
//! rest shapes, the geometry kernels of `MODEL.md` §1, the [`Modulus`] trait
//! that every elastic law implements, and the [`registry`] through which moduli announce
//! themselves with `inventory`.
//!
//! Invariants of this crate:
//! - it knows nothing about RON, files, the lattice-Boltzmann fluid or any concrete modulus;
//! - it does no I/O (the mesh generators in [`shapes`] only compute);
//! - everything it computes in parallel is reduced in a fixed order, so results depend on the
//!   input only, never on the number of threads.

pub mod error;
pub mod fluid;
pub mod frame;
pub mod geometry;
pub mod lanes;
pub mod mesh;
pub mod modulus;
pub mod parallel;
pub mod particles;
pub mod pass;
pub mod registry;
pub mod rest;
pub mod shapes;
pub mod topology;

/// A 3-vector of `f64`: positions, velocities and forces.
pub type Vec3 = nalgebra::Vector3<f64>;

pub use error::{MeshError, ModulusError, RegistryError};
pub use mesh::{Mesh, MeshNotice, Surface};
pub use modulus::{BuildContext, ForceContext, Modulus, ModulusSpec, Needs, ObjectQuantities};
pub use particles::{Particle, Particles};
pub use pass::{ElementKind, ForceSet, ForceStep, LaneChunk};
pub use registry::ModulusFactory;
pub use rest::RestShape;
pub use topology::{Bond, Edge, Hinge, Tri, Triangle};
