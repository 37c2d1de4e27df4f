//! Peskin's 4-point kernel (2002): 64 nodes, support $|r| \le 2$.
//!
//! With $r$ the offset of a node from the point in node spacings, per axis
//! $$ \varphi_4(r) = \begin{cases}
//!   \tfrac18\left(3 - 2|r| + \sqrt{1 + 4|r| - 4r^2}\right) & |r| \le 1 \\
//!   \tfrac18\left(5 - 2|r| - \sqrt{-7 + 12|r| - 4r^2}\right) & 1 \le |r| \le 2 \\
//!   0 & \text{beyond,}
//! \end{cases} $$
//! and the 3-D weight is $\varphi_4(r_x)\varphi_4(r_y)\varphi_4(r_z)$ (see [`separable`](super::separable)
//! for the stencil, the wrap and the order of the sums). For every offset the weights satisfy
//! $\sum_j \varphi_4(r - j) = 1$, $\sum_j (r - j)\varphi_4(r - j) = 0$,
//! $\sum_{j\ \text{even}} \varphi_4(r - j) = \sum_{j\ \text{odd}} \varphi_4(r - j) = \tfrac12$
//! and $\sum_j \varphi_4(r - j)^2 = \tfrac38$ (tested in `integrators/tests/coupling_kernels.rs`).
//! This is not the cosine kernel $(1 + \cos(\pi r/2))/4$, whose first moment does not vanish.
//! Units: $r$ is dimensionless; positions and `spacing` in one length unit, values and forces
//! in any unit.
//!
//! Source: C. S. Peskin, "The immersed boundary method", Acta Numerica 11 (2002) 479–517,
//! eq. (6.27).
//!
//! ```
//! use oif_integrators::coupling::kernels::{Kernel, Kernel1d, Peskin4};
//! use oif_core::Vec3;
//! assert_eq!(Peskin4::phi(1.0), 0.25);
//! assert_eq!(Peskin4::phi(2.0), 0.0);
//! // half-way between nodes 1 and 2 the point reads (1 + 2) / 2 of the field v = i
//! let st = Peskin4::stencil(&Vec3::new(2.0, 4.5, 4.5), 1.0, [8, 8, 8]);
//! let v = Peskin4::interpolate(&st, |i, _, _| [i as f64, 0.0, 0.0]);
//! assert!((v[0] - 1.5).abs() < 1e-15);
//! ```

use super::separable::{self, Kernel1d};

/// Peskin's 4-point kernel.
#[derive(Debug, Clone, Copy, Default)]
pub struct Peskin4;

impl Kernel1d for Peskin4 {
    const WIDTH: usize = 4;

    #[inline]
    fn phi(r: f64) -> f64 {
        let r = r.abs();
        if r <= 1.0 {
            (3.0 - 2.0 * r + (1.0 + 4.0 * r - 4.0 * r * r).sqrt()) / 8.0
        } else if r <= 2.0 {
            (5.0 - 2.0 * r - (-7.0 + 12.0 * r - 4.0 * r * r).sqrt()) / 8.0
        } else {
            0.0
        }
    }
}

separable::separable_kernel!(Peskin4, 4);
