//! # oif-forces
//!
//! Every elastic modulus of `MODEL.md` §2, one law per file, each registering itself with the
//! core registry through `inventory`. Depends on `oif-core` only.
//!
//! | registered name | file |
//! |---|---|
//! | `stretching` | [`stretching`] |
//! | `bending` | [`bending`] |
//! | `local_area_uniform`, `local_area_proportional` | [`local_area`] |
//! | `global_area_uniform`, `global_area_proportional` | [`global_area`] |
//! | `volume_uniform`, `volume_proportional` | [`volume`] |
//! | `membrane_viscosity` | [`membrane_viscosity`] |
//! | `node_force` | [`node_force`] |
//!
//! and the interactions between objects (`oif_core::interaction`, a scene's `interactions`):
//!
//! | registered name | file |
//! |---|---|
//! | `soft_sphere` | [`contact`] (node–node) |
//! | `membrane_normal` | [`membrane_normal`] (node–surface, along the other membrane's normal) |
//!
//! Each law of the edges, triangles or hinges is its scalar law (`oif_core::Bond<2>`,
//! `Triangle`, `Bond<4>`: the forces on one element's corners, the production code and the
//! reference) plus a four-wide lane kernel for the engine's shared pass, tested to give the
//! scalar law's bits; `volume_proportional` acts on the whole object (`oif_core::Modulus`), and
//! so does `node_force`, the constant external force on every node that drags a capsule.
//!
//! Apart from the moduli, [`repulsion`] holds the wall interaction `soft_sphere` (ESPResSo's
//! soft-sphere potential of a node against a boundary's signed distance); it is a plain struct,
//! not registered and not yet part of any scene.
//!
//! A binary that wants these moduli in its registry must link this crate:
//! `use oif_forces as _;`.

mod broad;
mod common;

pub mod bench;
pub mod bending;
pub mod contact;
pub mod global_area;
pub mod load;
pub mod local_area;
pub mod membrane_normal;
pub mod membrane_viscosity;
pub mod node_force;
pub mod repulsion;
pub mod stretching;
pub mod volume;

/// The names this crate registers, sorted: those of the benchmark's parameter sets
/// ([`bench::specs`], one per law of this crate; `tests/tests/forces_registry.rs` checks them
/// against the registry).
pub fn registered() -> Vec<&'static str> {
    let mut names: Vec<&'static str> = bench::specs().iter().map(|s| s.name()).collect();
    names.sort_unstable();
    names
}
