//! MRT collision in d'Humières' orthogonal D3Q19 moment basis (d'Humières et al., Phil. Trans.
//! R. Soc. A 360, 437, 2002), with Guo forcing in moment space.
//!
//! With $M$ the $19\times19$ matrix whose rows are the polynomials below evaluated at the
//! $c_q$, $P_k = M_k^{\mathsf T} M_k / |M_k|^2$ the projector on moment $k$ and $S$ the Guo
//! source,
//! $$f \leftarrow f - \sum_k s_k P_k (f - f^{eq}) + \sum_k (1 - \tfrac{s_k}{2}) P_k S.$$
//! Rows: $\rho$; $e = 19c^2 - 30$; $\varepsilon = (21c^4 - 53c^2 + 24)/2$; $j_a = c_a$;
//! $q_a = (5c^2 - 9)c_a$; $3p_{xx} = 3c_x^2 - c^2$; $3\pi_{xx} = (3c^2-5)(3c_x^2-c^2)$;
//! $p_{ww} = c_y^2 - c_z^2$; $\pi_{ww} = (3c^2-5)(c_y^2-c_z^2)$; $p_{xy}, p_{yz}, p_{xz}$;
//! $m_x = (c_y^2 - c_z^2)c_x$, $m_y = (c_z^2 - c_x^2)c_y$, $m_z = (c_x^2 - c_y^2)c_z$.
//! Rates: conserved moments $s = 0$ (so momentum receives the full force), $e$ gets
//! $\omega_e$ (bulk viscosity), the five stresses $\omega^+$, $\varepsilon$ and the $\pi$s
//! $\omega^+$, the odd $q$ and $m$ moments $\omega^-$. Lattice units.

use super::collision::Rates;
use super::forcing::guo_source;
use super::lattice::{C, Q, equilibrium};

/// The moment basis and the relaxation rate of each moment.
#[derive(Debug, Clone)]
pub(crate) struct MrtOperator {
    m: [[f64; Q]; Q],
    inv_norm2: [f64; Q],
    s: [f64; Q],
}

/// Rows of the basis as polynomials of one velocity.
fn basis_row(k: usize, c: [f64; 3]) -> f64 {
    let [x, y, z] = c;
    let c2 = x * x + y * y + z * z;
    match k {
        0 => 1.0,
        1 => 19.0 * c2 - 30.0,
        2 => (21.0 * c2 * c2 - 53.0 * c2 + 24.0) / 2.0,
        3 => x,
        4 => (5.0 * c2 - 9.0) * x,
        5 => y,
        6 => (5.0 * c2 - 9.0) * y,
        7 => z,
        8 => (5.0 * c2 - 9.0) * z,
        9 => 3.0 * x * x - c2,
        10 => (3.0 * c2 - 5.0) * (3.0 * x * x - c2),
        11 => y * y - z * z,
        12 => (3.0 * c2 - 5.0) * (y * y - z * z),
        13 => x * y,
        14 => y * z,
        15 => x * z,
        16 => (y * y - z * z) * x,
        17 => (z * z - x * x) * y,
        18 => (x * x - y * y) * z,
        _ => unreachable!("D3Q19 has 19 moments"),
    }
}

impl MrtOperator {
    pub(crate) fn new(rates: &Rates) -> Self {
        let mut m = [[0.0; Q]; Q];
        let mut inv_norm2 = [0.0; Q];
        for k in 0..Q {
            for q in 0..Q {
                m[k][q] = basis_row(k, [C[q][0] as f64, C[q][1] as f64, C[q][2] as f64]);
            }
            inv_norm2[k] = 1.0 / m[k].iter().map(|v| v * v).sum::<f64>();
        }
        let wp = rates.omega_plus();
        let wm = rates.omega_minus();
        let we = rates.omega_bulk;
        let s = [
            0.0, we, wp, 0.0, wm, 0.0, wm, 0.0, wm, wp, wp, wp, wp, wp, wp, wp, wm, wm, wm,
        ];
        Self { m, inv_norm2, s }
    }

    /// Collides one node in place; returns its density.
    #[inline]
    pub(crate) fn collide(&self, f: &mut [f64; Q], force: [f64; 3]) -> f64 {
        let mut rho = 0.0;
        let mut j = [0.0; 3];
        for q in 0..Q {
            rho += f[q];
            for a in 0..3 {
                j[a] += f[q] * C[q][a] as f64;
            }
        }
        let u = [
            (j[0] + 0.5 * force[0]) / rho,
            (j[1] + 0.5 * force[1]) / rho,
            (j[2] + 0.5 * force[2]) / rho,
        ];
        let feq = equilibrium(rho, u);
        let src = guo_source(u, force);
        let mut coef = [0.0; Q];
        for k in 0..Q {
            let mut md = 0.0;
            let mut ms = 0.0;
            for q in 0..Q {
                md += self.m[k][q] * (f[q] - feq[q]);
                ms += self.m[k][q] * src[q];
            }
            coef[k] = (-self.s[k] * md + (1.0 - 0.5 * self.s[k]) * ms) * self.inv_norm2[k];
        }
        for q in 0..Q {
            let mut d = 0.0;
            for k in 0..Q {
                d += self.m[k][q] * coef[k];
            }
            f[q] += d;
        }
        rho
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_rows_are_orthogonal() {
        let op = MrtOperator::new(&Rates {
            tau_plus: 1.0,
            tau_minus: 1.0,
            omega_bulk: 1.0,
        });
        for a in 0..Q {
            for b in 0..Q {
                let dot: f64 = (0..Q).map(|q| op.m[a][q] * op.m[b][q]).sum();
                if a != b {
                    assert!(dot.abs() < 1e-12, "rows {a} and {b}: {dot}");
                } else {
                    assert!(dot > 0.0);
                }
            }
        }
    }
}
