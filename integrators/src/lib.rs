//! # oif-integrators
//!
//! Particle integrators, the lattice-Boltzmann fluid and the fluid couplings. Depends on
//! `oif-core` only, never on `oif-forces`.
