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
//!
//! A binary that wants these moduli in its registry must link this crate:
//! `use oif_forces as _;`.

mod common;

pub mod bench;
pub mod bending;
pub mod global_area;
pub mod local_area;
pub mod membrane_viscosity;
pub mod stretching;
pub mod volume;

/// The names this crate registers, sorted.
pub const REGISTERED: [&str; 9] = [
    "bending",
    "global_area_proportional",
    "global_area_uniform",
    "local_area_proportional",
    "local_area_uniform",
    "membrane_viscosity",
    "stretching",
    "volume_proportional",
    "volume_uniform",
];
