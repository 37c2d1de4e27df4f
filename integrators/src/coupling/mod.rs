//! Fluid coupling: how particles exchange momentum with a fluid.
//!
//! | file | what |
//! |---|---|
//! | [`kernels`] | interpolation and spreading stencils between points and lattice nodes |

pub mod kernels;
