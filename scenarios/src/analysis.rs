//! What is known of a state before and while it runs: the stability analysis (`oif
//! stability`, the preflight) and the run checks. Above the simulation it analyses.

pub mod checks;
pub mod stability;
