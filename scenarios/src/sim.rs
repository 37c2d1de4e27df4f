//! The simulation, the one owner of the state (particles, objects, fluid), and its plan of
//! effects. Above the build, which gives it its parts.

pub mod plan;
pub mod simulation;
