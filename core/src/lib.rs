//! # oif-core
//!
//! The vocabulary every other oif crate speaks: the particle store, membrane meshes and their
//! rest shapes, the geometry of `MODEL.md` §1, the laws (element laws of [`law`], whole-object
//! [`Modulus`]), the [`registry`] through which laws announce themselves with `inventory`, and
//! the extension traits ([`fluid`], and [`boundary`]'s signed distance of a wall); and, apart, the [`engine`] that runs an object's laws in
//! shared SIMD passes.
//!
//! Invariants of this crate:
//! - it knows nothing about RON, files, the lattice-Boltzmann fluid or any concrete law;
//! - it does no I/O (the mesh generators in [`shapes`] only compute);
//! - the vocabulary knows nothing about the engine: no module outside `engine/` names it,
//!   except the adapter [`spec`] and the re-exports below (`tests/tests/architecture.rs`);
//! - everything it computes in parallel is reduced in a fixed order, so results depend on the
//!   input only, never on the number of threads.

pub mod boundary;
pub mod engine;
pub mod error;
pub mod fluid;
pub mod frame;
pub mod geometry;
pub mod interaction;
pub mod law;
pub mod measure;
pub mod mesh;
pub mod modulus;
pub mod neighbors;
pub mod number;
pub mod parallel;
pub mod particles;
pub mod registry;
pub mod rest;
pub mod shapes;
pub mod spec;
pub mod topology;

/// A 3-vector of `f64`: positions, velocities and forces.
pub type Vec3 = nalgebra::Vector3<f64>;

pub use boundary::SignedDistance;
pub use engine::{ForceSet, ForceStep, Law};
pub use error::{MeasureError, MeshError, ModulusError, RegistryError};
pub use frame::{FrameNeeds, TriangleFrame};
pub use law::{Bond, Triangle};
pub use mesh::{Mesh, MeshNotice, Surface};
pub use modulus::{BuildContext, ForceContext, Modulus, Needs, ObjectQuantities};
pub use particles::Particles;
pub use registry::ModulusFactory;
pub use rest::RestShape;
pub use spec::ModulusSpec;
pub use topology::{Edge, ElementKind, Hinge, Tri};
