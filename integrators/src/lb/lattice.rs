//! The D3Q19 velocity set.
//!
//! Nineteen lattice velocities $c_q$ with weights $w_0 = 1/3$ (rest), $w_q = 1/18$ for the six
//! axis neighbours and $w_q = 1/36$ for the twelve face diagonals; speed of sound
//! $c_s^2 = 1/3$ (lattice units: one node spacing per time step).
//!
//! Directions are numbered so that the opposite of $q \ge 1$ is its partner in the pair
//! $(2k-1, 2k)$: `OPP[q] = q + 1` for odd $q$, `q - 1` for even $q \ge 2$. The collision kernels
//! rely on this pairing.
//!
//! ```
//! use oif_integrators::lb::lattice::{C, W, OPP, Q};
//! let wsum: f64 = W.iter().sum();
//! assert!((wsum - 1.0).abs() < 1e-15);
//! // second moment is isotropic: sum_q w_q c_qx^2 = c_s^2 = 1/3
//! let cxx: f64 = (0..Q).map(|q| W[q] * (C[q][0] * C[q][0]) as f64).sum();
//! assert!((cxx - 1.0 / 3.0).abs() < 1e-15);
//! assert_eq!(OPP[7], 8);
//! ```

/// Number of velocities.
pub const Q: usize = 19;

/// Lattice velocities $c_q$.
pub const C: [[i32; 3]; Q] = [
    [0, 0, 0],
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
    [1, 1, 0],
    [-1, -1, 0],
    [1, -1, 0],
    [-1, 1, 0],
    [1, 0, 1],
    [-1, 0, -1],
    [1, 0, -1],
    [-1, 0, 1],
    [0, 1, 1],
    [0, -1, -1],
    [0, 1, -1],
    [0, -1, 1],
];

const W0: f64 = 1.0 / 3.0;
const W1: f64 = 1.0 / 18.0;
const W2: f64 = 1.0 / 36.0;

/// Weights $w_q$.
pub const W: [f64; Q] = [
    W0, W1, W1, W1, W1, W1, W1, W2, W2, W2, W2, W2, W2, W2, W2, W2, W2, W2, W2,
];

/// Index of the opposite velocity, $c_{\bar q} = -c_q$.
pub const OPP: [usize; Q] = [
    0, 2, 1, 4, 3, 6, 5, 8, 7, 10, 9, 12, 11, 14, 13, 16, 15, 18, 17,
];

/// Squared lattice speed of sound $c_s^2$.
pub const CS2: f64 = 1.0 / 3.0;

/// Second-order equilibrium
/// $f^{eq}_q = w_q \rho \left(1 + 3\,c_q\cdot u + \tfrac92 (c_q\cdot u)^2 - \tfrac32 u^2\right)$
/// (lattice units).
pub fn equilibrium(rho: f64, u: [f64; 3]) -> [f64; Q] {
    let uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    let mut f = [0.0; Q];
    for q in 0..Q {
        let cu = C[q][0] as f64 * u[0] + C[q][1] as f64 * u[1] + C[q][2] as f64 * u[2];
        f[q] = W[q] * rho * (1.0 + 3.0 * cu + 4.5 * cu * cu - 1.5 * uu);
    }
    f
}

/// Density $\rho = \sum_q f_q$ and momentum $j = \sum_q f_q c_q$ (lattice units).
#[inline]
pub fn moments(f: &[f64; Q]) -> (f64, [f64; 3]) {
    // NOTE: the sums written out from `C`, each over q in order, without the terms whose
    // c_qa is zero: the bits of the sum of every product f_q c_qa (a zero product cannot
    // change a sum that starts at +0, and f_q · (±1) is exact), which the compiler may not
    // drop itself (a product by zero is NaN for a NaN population), for half the instructions.
    // `moments_have_the_bits_of_every_product_formed` holds the lines to the table.
    let mut rho = 0.0;
    for fq in f {
        rho += fq;
    }
    let jx = 0.0 + f[1] - f[2] + f[7] - f[8] + f[9] - f[10] + f[11] - f[12] + f[13] - f[14];
    let jy = 0.0 + f[3] - f[4] + f[7] - f[8] - f[9] + f[10] + f[15] - f[16] + f[17] - f[18];
    let jz = 0.0 + f[5] - f[6] + f[11] - f[12] - f[13] + f[14] + f[15] - f[16] - f[17] + f[18];
    (rho, [jx, jy, jz])
}

/// [`moments`] of `L` nodes at once, lane `l` of each population row the node `l`'s: the same
/// operations in the same order lane by lane (so the bits of [`moments`] of each node), in a
/// form the compiler turns into vector instructions.
#[inline(always)]
pub(crate) fn moments_lanes<const L: usize>(f: &[[f64; L]; Q]) -> ([f64; L], [[f64; L]; 3]) {
    let mut rho = [0.0; L];
    for fq in f {
        for l in 0..L {
            rho[l] += fq[l];
        }
    }
    // the signed terms of `moments`, in its order
    const X: [(usize, bool); 10] = [
        (1, true),
        (2, false),
        (7, true),
        (8, false),
        (9, true),
        (10, false),
        (11, true),
        (12, false),
        (13, true),
        (14, false),
    ];
    const Y: [(usize, bool); 10] = [
        (3, true),
        (4, false),
        (7, true),
        (8, false),
        (9, false),
        (10, true),
        (15, true),
        (16, false),
        (17, true),
        (18, false),
    ];
    const Z: [(usize, bool); 10] = [
        (5, true),
        (6, false),
        (11, true),
        (12, false),
        (13, false),
        (14, true),
        (15, true),
        (16, false),
        (17, false),
        (18, true),
    ];
    let sum = |terms: &[(usize, bool); 10]| {
        let mut s = [0.0; L];
        for &(q, plus) in terms {
            for l in 0..L {
                s[l] = if plus { s[l] + f[q][l] } else { s[l] - f[q][l] };
            }
        }
        s
    };
    (rho, [sum(&X), sum(&Y), sum(&Z)])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_of_lanes_are_the_moments_of_each_node() {
        let nodes: Vec<[f64; Q]> = (0..8)
            .map(|n| std::array::from_fn(|q| ((n * 19 + q) as f64 * 0.618).fract() * 0.1 - 0.02))
            .collect();
        let lanes: [[f64; 8]; Q] = std::array::from_fn(|q| std::array::from_fn(|l| nodes[l][q]));
        let (rho, j) = moments_lanes(&lanes);
        for (l, f) in nodes.iter().enumerate() {
            let (r, m) = moments(f);
            assert_eq!(rho[l].to_bits(), r.to_bits());
            for a in 0..3 {
                assert_eq!(j[a][l].to_bits(), m[a].to_bits(), "lane {l} axis {a}");
            }
        }
    }

    #[test]
    fn opposites_are_negated_velocities() {
        for q in 0..Q {
            for a in 0..3 {
                assert_eq!(C[OPP[q]][a], -C[q][a]);
            }
        }
    }

    #[test]
    fn moments_have_the_bits_of_every_product_formed() {
        let by_products = |f: &[f64; Q]| {
            let mut rho = 0.0;
            let mut j = [0.0; 3];
            for q in 0..Q {
                rho += f[q];
                for (a, ja) in j.iter_mut().enumerate() {
                    *ja += f[q] * C[q][a] as f64;
                }
            }
            (rho, j)
        };
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed as f64 / u64::MAX as f64
        };
        for case in 0..2000 {
            let f: [f64; Q] = std::array::from_fn(|q| match (case + q) % 7 {
                // exact cancellations, signed zeros and tiny values among the usual ones
                0 => 0.0,
                1 => -0.0,
                2 => W[q],
                3 => -next() * 1e-3,
                4 => f64::MIN_POSITIVE * q as f64,
                _ => W[q] * (1.0 + (next() - 0.5) * 0.2),
            });
            let (r0, j0) = by_products(&f);
            let (r1, j1) = moments(&f);
            assert_eq!(r0.to_bits(), r1.to_bits(), "{f:?}");
            for a in 0..3 {
                assert_eq!(j0[a].to_bits(), j1[a].to_bits(), "component {a} of {f:?}");
            }
        }
    }

    #[test]
    fn equilibrium_has_the_prescribed_moments() {
        let u = [0.03, -0.02, 0.01];
        let (rho, j) = moments(&equilibrium(1.3, u));
        assert!((rho - 1.3).abs() < 1e-14);
        for a in 0..3 {
            assert!((j[a] - 1.3 * u[a]).abs() < 1e-15);
        }
    }
}
