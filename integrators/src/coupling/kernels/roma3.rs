//! The 3-point kernel of Roma, Peskin & Berger (1999): 27 nodes, support $|r| \le 3/2$.
//!
//! With $r$ the offset of a node from the point in node spacings, per axis
//! $$ \varphi_3(r) = \begin{cases}
//!   \tfrac13\left(1 + \sqrt{1 - 3r^2}\right) & |r| \le \tfrac12 \\
//!   \tfrac16\left(5 - 3|r| - \sqrt{1 - 3(1 - |r|)^2}\right) & \tfrac12 \le |r| \le \tfrac32 \\
//!   0 & \text{beyond,}
//! \end{cases} $$
//! and the 3-D weight is $\varphi_3(r_x)\varphi_3(r_y)\varphi_3(r_z)$ (see [`separable`](super::separable)
//! for the stencil, the wrap and the order of the sums). For every offset the weights satisfy
//! $\sum_j \varphi_3(r - j) = 1$, $\sum_j (r - j)\varphi_3(r - j) = 0$ and
//! $\sum_j \varphi_3(r - j)^2 = \tfrac12$ (tested in `integrators/tests/coupling_kernels.rs`).
//! Units: $r$ is dimensionless; positions and `spacing` in one length unit, values and forces
//! in any unit.
//!
//! Source: A. M. Roma, C. S. Peskin, M. J. Berger, "An adaptive version of the immersed
//! boundary method", J. Comput. Phys. 153 (1999) 509–534, eq. (4.14).
//!
//! ```
//! use oif_integrators::coupling::kernels::{Kernel, Kernel1d, Roma3};
//! use oif_core::Vec3;
//! assert_eq!(Roma3::phi(0.5), 0.5);
//! assert_eq!(Roma3::phi(1.5), 0.0);
//! // on a node the point reads 2/3 of it and 1/6 of each neighbour per axis
//! let st = Roma3::stencil(&Vec3::new(2.5, 2.5, 2.5), 1.0, [8, 8, 8]);
//! let v = Roma3::interpolate(&st, |i, _, _| [i as f64, 1.0, 0.0]);
//! assert!((v[0] - 2.0).abs() < 1e-15 && (v[1] - 1.0).abs() < 1e-15);
//! ```

use super::separable::{self, Kernel1d};

/// The Roma–Peskin–Berger 3-point kernel.
#[derive(Debug, Clone, Copy, Default)]
pub struct Roma3;

impl Kernel1d for Roma3 {
    const WIDTH: usize = 3;

    #[inline]
    fn phi(r: f64) -> f64 {
        let r = r.abs();
        if r <= 0.5 {
            (1.0 + (1.0 - 3.0 * r * r).sqrt()) / 3.0
        } else if r <= 1.5 {
            let s = 1.0 - r;
            (5.0 - 3.0 * r - (1.0 - 3.0 * s * s).sqrt()) / 6.0
        } else {
            0.0
        }
    }
}

separable::separable_kernel!(Roma3, 3);
