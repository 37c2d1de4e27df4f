//! # oif-scenarios
//!
//! Scenes in RON, mesh sources, observers, outputs and the `oif` command. The only crate that
//! does I/O.
