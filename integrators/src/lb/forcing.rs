//! Guo forcing (Guo, Zheng & Shi, PRE 65, 046308, 2002), second order in time.
//!
//! With a force density $F$ (lattice units: force per cell) acting on a node, the collision
//! adds the source
//! $$S_q = w_q\left[3\,(c_q - u)\cdot F + 9\,(c_q\cdot u)(c_q\cdot F)\right],$$
//! whose moments are $\sum_q S_q = 0$, $\sum_q S_q c_q = F$ and
//! $\sum_q S_q c_q c_q = uF + Fu$. Each part is weighted by $(1 - \omega/2)$ of the moment it
//! feeds: for TRT, $(1-\omega^+/2)$ for the symmetric part
//! $S^+_q = w_q[9(c_q\cdot u)(c_q\cdot F) - 3u\cdot F]$ and $(1-\omega^-/2)$ for the
//! antisymmetric part $S^-_q = 3w_q\,c_q\cdot F$. The velocity used in the equilibrium and
//! reported to the outside includes half the force,
//! $$u = \frac{\sum_q f_q c_q + F/2}{\rho},$$
//! which makes the scheme second order and is the velocity the coupling reads.
//!
//! ```
//! use oif_integrators::lb::forcing::guo_source;
//! use oif_integrators::lb::lattice::{C, Q};
//! let f = [1e-3, -2e-3, 5e-4];
//! let s = guo_source([0.01, 0.02, -0.03], f);
//! let mass: f64 = s.iter().sum();
//! assert!(mass.abs() < 1e-18);
//! let px: f64 = (0..Q).map(|q| s[q] * C[q][0] as f64).sum();
//! assert!((px - f[0]).abs() < 1e-18);
//! ```

use super::lattice::{C, Q, W};

/// The Guo source $S_q$ for velocity `u` and force density `force` (lattice units), without
/// the $(1-\omega/2)$ prefactor.
pub fn guo_source(u: [f64; 3], force: [f64; 3]) -> [f64; Q] {
    let uf = u[0] * force[0] + u[1] * force[1] + u[2] * force[2];
    let mut s = [0.0; Q];
    for q in 0..Q {
        let c = [C[q][0] as f64, C[q][1] as f64, C[q][2] as f64];
        let cu = c[0] * u[0] + c[1] * u[1] + c[2] * u[2];
        let cf = c[0] * force[0] + c[1] * force[1] + c[2] * force[2];
        s[q] = W[q] * (3.0 * (cf - uf) + 9.0 * cu * cf);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_moment_is_symmetrised_u_f() {
        let u = [0.02, -0.01, 0.03];
        let f = [1e-3, 2e-3, -1e-3];
        let s = guo_source(u, f);
        for a in 0..3 {
            for b in 0..3 {
                let m: f64 = (0..Q).map(|q| s[q] * (C[q][a] * C[q][b]) as f64).sum();
                let expect = u[a] * f[b] + f[a] * u[b];
                assert!((m - expect).abs() < 1e-17, "{a}{b}: {m} vs {expect}");
            }
        }
    }
}
