//! Interpolation and spreading stencils: how a value at a point is read from, and a force at
//! a point is distributed onto, the nodes of a periodic lattice with cell-centred nodes.
//!
//! A [`Kernel`] turns a position into a stencil (the nodes it touches and their weights) once,
//! then interpolates a node field over it or spreads a force onto it. Interpolation and
//! spreading use the same weights, so the power exchanged by a coupling balances.
//!
//! | file | what |
//! |---|---|
//! | [`separable`] | [`Kernel1d`] (a 1-D weight function and its width) and the product stencil the wider kernels share |
//! | [`trilinear`] | the 8-node trilinear kernel (the LB fluid's `interpolate` / `spread`) |
//! | [`roma3`] | the 27-node 3-point kernel of Roma, Peskin & Berger (1999) |
//! | [`peskin4`] | the 64-node 4-point kernel of Peskin (2002) |
//!
//! A new kernel is one new file: a unit struct, its [`Kernel1d`] (formula and width) and a
//! [`Kernel`] impl forwarding to [`separable`] (see [`roma3`]), plus its line here.

use oif_core::Vec3;

pub mod peskin4;
pub mod roma3;
pub mod separable;
pub mod trilinear;

pub use peskin4::Peskin4;
pub use roma3::Roma3;
pub use separable::Kernel1d;
pub use trilinear::Trilinear;

/// A stencil kernel on a periodic grid of `grid` nodes spaced `spacing` apart, node
/// $(i, j, k)$ at $((i+\tfrac12)a, (j+\tfrac12)a, (k+\tfrac12)a)$.
pub trait Kernel {
    /// The nodes a point touches and their weights.
    type Stencil;
    /// The stencil of `x` (physical units).
    fn stencil(x: &Vec3, spacing: f64, grid: [usize; 3]) -> Self::Stencil;
    /// $\sum_n w_n v_n$ over the stencil's nodes, where `value(i, j, k)` is the node value.
    fn interpolate(
        stencil: &Self::Stencil,
        value: impl FnMut(usize, usize, usize) -> [f64; 3],
    ) -> [f64; 3];
    /// Distributes `force` over the stencil's nodes: calls `add(i, j, k, part)` for the nodes
    /// that receive a non-zero part (the trilinear kernel once per node and component, the
    /// [`separable`] ones once per node); the parts sum to `force` (exactly for the trilinear
    /// kernel, to rounding for the others).
    fn spread(
        stencil: &Self::Stencil,
        force: [f64; 3],
        add: impl FnMut(usize, usize, usize, [f64; 3]),
    );
}
