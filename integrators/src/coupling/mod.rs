//! Fluid coupling: how particles exchange momentum with a fluid.
//!
//! | file | what |
//! |---|---|
//! | [`kernels`] | interpolation and spreading stencils between points and lattice nodes |
//! | [`bench`] | the throughput of a kernel's interpolate + spread on the LB fluid (`oif bench coupling`) |

pub mod bench;
pub mod kernels;
