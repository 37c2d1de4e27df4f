//! The TRT collision with Guo forcing, on a block of `B` nodes at once (BGK is the case
//! $\omega^- = \omega^+$).
//!
//! For each pair of opposite directions $(q, \bar q)$, with $f^\pm = (f_q \pm f_{\bar q})/2$,
//! $$f^{eq,+}_q = w_q\rho\left(1 + \tfrac92(c_q\cdot u)^2 - \tfrac32u^2\right),\qquad
//!   f^{eq,-}_q = 3w_q\rho\,c_q\cdot u,$$
//! $$\Delta^\pm = \omega^\pm\,(f^{eq,\pm}_q - f^\pm) + (1 - \tfrac{\omega^\pm}{2})\,S^\pm_q,$$
//! $$f_q \leftarrow f_q + \Delta^+ + \Delta^-,\qquad f_{\bar q} \leftarrow f_{\bar q} + \Delta^+ - \Delta^-,$$
//! and the rest population relaxes with $\omega^+$ alone. $S^\pm$ is the Guo source split into
//! its symmetric and antisymmetric parts ([`forcing`](super::forcing)); $u$ includes $F/2$.
//! All lattice units.
//!
//! The block layout `f[q][lane]` makes every statement a loop over lanes, which the compiler
//! turns into SIMD code; `B = 1` is the scalar path used at row ends. The kernel is generic over
//! the compute type `S` ([`Scalar`]): `f64` for f64 storage, `f32` for f32 storage. The rates
//! and the combinations of them are formed in `f64` and rounded once to `S`; with `S = f64`
//! every operation is the one of the f64-only kernel, in the same order (the same bits).

use super::lattice::W;
use super::real::Scalar;

/// Relaxation rates and the uniform part of the force, as the kernel uses them.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TrtRates {
    pub omega_plus: f64,
    pub omega_minus: f64,
}

/// Collides `B` nodes in place. `force[a][lane]` is the force density on each node (ignored
/// unless `FORCED`). Writes each node's density into `rho_out` and returns how many of them
/// are positive and finite (the instability check).
#[inline(always)]
pub(crate) fn collide<S: Scalar, const B: usize, const FORCED: bool>(
    f: &mut [[S; B]; 19],
    force: &[[S; B]; 3],
    rates: TrtRates,
    rho_out: &mut [S; B],
) -> usize {
    let k = S::from_f64;
    let (wp64, wm64) = (rates.omega_plus, rates.omega_minus);
    let wp = k(wp64);
    let wm = k(wm64);
    let cp = k(1.0 - 0.5 * wp64);
    let cm = k(1.0 - 0.5 * wm64);
    let w0 = k(W[0]);
    let w1 = k(W[1]);
    let w2 = k(W[7]);
    let hp = k(0.5 * wp64);
    let hm = k(0.5 * wm64);
    let (half, one, three, c1_5, c4_5, nine) = (k(0.5), k(1.0), k(3.0), k(1.5), k(4.5), k(9.0));
    let zero = S::ZERO;
    let mut good = 0usize;
    for l in 0..B {
        let rho = f[0][l]
            + f[1][l]
            + f[2][l]
            + f[3][l]
            + f[4][l]
            + f[5][l]
            + f[6][l]
            + f[7][l]
            + f[8][l]
            + f[9][l]
            + f[10][l]
            + f[11][l]
            + f[12][l]
            + f[13][l]
            + f[14][l]
            + f[15][l]
            + f[16][l]
            + f[17][l]
            + f[18][l];
        let jx = (f[1][l] - f[2][l])
            + (f[7][l] - f[8][l])
            + (f[9][l] - f[10][l])
            + (f[11][l] - f[12][l])
            + (f[13][l] - f[14][l]);
        let jy = (f[3][l] - f[4][l]) + (f[7][l] - f[8][l]) - (f[9][l] - f[10][l])
            + (f[15][l] - f[16][l])
            + (f[17][l] - f[18][l]);
        let jz = (f[5][l] - f[6][l]) + (f[11][l] - f[12][l]) - (f[13][l] - f[14][l])
            + (f[15][l] - f[16][l])
            - (f[17][l] - f[18][l]);
        let (fx, fy, fz) = if FORCED {
            (force[0][l], force[1][l], force[2][l])
        } else {
            (zero, zero, zero)
        };
        let inv = one / rho;
        let (ux, uy, uz) = if FORCED {
            (
                (jx + half * fx) * inv,
                (jy + half * fy) * inv,
                (jz + half * fz) * inv,
            )
        } else {
            (jx * inv, jy * inv, jz * inv)
        };
        let uu = ux * ux + uy * uy + uz * uz;
        let uf = if FORCED {
            ux * fx + uy * fy + uz * fz
        } else {
            zero
        };
        // rho (1 - 3/2 u^2), shared by every symmetric equilibrium
        let rb = rho * (one - c1_5 * uu);
        let f0 = f[0][l];
        let mut d0 = wp * (w0 * rb - f0);
        if FORCED {
            d0 += cp * w0 * (k(-3.0) * uf);
        }
        f[0][l] = f0 + d0;

        // NOTE: the rates are folded into per-node constants, so that each pair costs
        // ~15 flops: omega+ f^{eq,+} = a_w + b_w (c.u)^2, omega- f^{eq,-} = e_w (c.u).
        let (a1, a2) = (wp * w1 * rb, wp * w2 * rb);
        let (b1, b2) = (wp * c4_5 * w1 * rho, wp * c4_5 * w2 * rho);
        let (e1, e2) = (wm * three * w1 * rho, wm * three * w2 * rho);
        macro_rules! pair {
            ($i:expr, $j:expr, $w:expr, $a:expr, $b:expr, $e:expr, $cu:expr, $cf:expr) => {{
                let fi = f[$i][l];
                let fj = f[$j][l];
                let cu = $cu;
                let mut dp = ($a + $b * (cu * cu)) - hp * (fi + fj);
                let mut dm = $e * cu - hm * (fi - fj);
                if FORCED {
                    let cf = $cf;
                    dp += cp * $w * (nine * cu * cf - three * uf);
                    dm += cm * three * $w * cf;
                }
                f[$i][l] = fi + dp + dm;
                f[$j][l] = fj + dp - dm;
            }};
        }
        pair!(1, 2, w1, a1, b1, e1, ux, fx);
        pair!(3, 4, w1, a1, b1, e1, uy, fy);
        pair!(5, 6, w1, a1, b1, e1, uz, fz);
        pair!(7, 8, w2, a2, b2, e2, ux + uy, fx + fy);
        pair!(9, 10, w2, a2, b2, e2, ux - uy, fx - fy);
        pair!(11, 12, w2, a2, b2, e2, ux + uz, fx + fz);
        pair!(13, 14, w2, a2, b2, e2, ux - uz, fx - fz);
        pair!(15, 16, w2, a2, b2, e2, uy + uz, fy + fz);
        pair!(17, 18, w2, a2, b2, e2, uy - uz, fy - fz);
        rho_out[l] = rho;
        good += (rho > zero && rho < S::INFINITY) as usize;
    }
    good
}
