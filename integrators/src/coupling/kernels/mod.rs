//! Interpolation and spreading stencils: how a value at a point is read from, and a force at
//! a point is distributed onto, the nodes of a periodic lattice with cell-centred nodes.
//!
//! A [`Kernel`] turns a position into a stencil (the nodes it touches and their weights) once,
//! then interpolates a node field over it or spreads a force onto it. Interpolation and
//! spreading use the same weights, so the power exchanged by a coupling balances.
//!
//! | file | what |
//! |---|---|
//! | [`trilinear`] | the 8-node trilinear kernel (the LB fluid's `interpolate` / `spread`) |

use oif_core::Vec3;

pub mod trilinear;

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
    /// Distributes `force` over the stencil's nodes: calls `add(i, j, k, part)` once for each
    /// node and component that receives a non-zero part; the parts sum to `force`.
    fn spread(
        stencil: &Self::Stencil,
        force: [f64; 3],
        add: impl FnMut(usize, usize, usize, [f64; 3]),
    );
}
