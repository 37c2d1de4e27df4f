//! Pieces every law shares: parameter checks, the scatter-free force application, and the
//! numerically careful functions of the energies.

use oif_core::mesh::Incidence;
use oif_core::{ModulusError, Vec3, parallel};

/// A modulus parameter must be finite and non-negative.
pub(crate) fn non_negative(
    modulus: &'static str,
    parameter: &'static str,
    value: f64,
) -> Result<f64, ModulusError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(ModulusError::Parameter {
            modulus,
            parameter,
            value,
            expected: "must be finite and ≥ 0; hint: moduli are stiffnesses in scene units",
        })
    }
}

/// Fills the per-element buffer with `element`, gathers it into `forces` in the fixed
/// incidence order, and names the first degenerate element if a force came out non-finite.
#[inline]
pub(crate) fn apply<const K: usize, F>(
    modulus: &'static str,
    element: &'static str,
    incidence: &Incidence,
    contrib: &mut [Vec3],
    forces: &mut [Vec3],
    per_element: F,
) -> Result<(), ModulusError>
where
    F: Fn(usize) -> [Vec3; K] + Sync,
{
    parallel::fill_elements::<K, _>(contrib, per_element);
    if parallel::gather(incidence, contrib, forces) {
        return Ok(());
    }
    let index = parallel::first_non_finite::<K>(contrib).unwrap_or(0);
    Err(ModulusError::Degenerate {
        modulus,
        element,
        index,
    })
}

/// u − ln(1 + u), accurate also for small |u| (where the difference cancels).
pub(crate) fn x_minus_ln1p(u: f64) -> f64 {
    if u.abs() < 0.05 {
        // Σ_{n≥2} (−1)^n uⁿ / n, to below 1e-17 relative for |u| < 0.05.
        let mut term = u * u;
        let mut sum = 0.0;
        for n in 2..=14 {
            sum += term / n as f64;
            term *= -u;
        }
        sum
    } else {
        u - u.ln_1p()
    }
}

/// φ(τ) = τ + τ²/2 − ln(1 + τ), the shape of the local area energies (`MODEL.md` §2).
pub(crate) fn phi(tau: f64) -> f64 {
    0.5 * tau * tau + x_minus_ln1p(tau)
}

/// Corners of triangle `t` of `tris` at `positions`.
#[inline(always)]
pub(crate) fn corners(tri: &oif_core::Tri, positions: &[Vec3]) -> [Vec3; 3] {
    let [a, b, c] = tri.0;
    [positions[a], positions[b], positions[c]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn x_minus_ln1p_is_continuous_across_the_series_switch() {
        for u in [
            0.049_999_999f64,
            0.05,
            0.050_000_001,
            -0.049_999_999,
            -0.05,
            1e-8,
            -1e-8,
        ] {
            let exact: f64 = u - u.ln_1p();
            assert_relative_eq!(x_minus_ln1p(u), exact, max_relative = 1e-7);
        }
        // Against the series itself where the direct form loses digits.
        let u: f64 = 1e-5;
        assert_relative_eq!(
            x_minus_ln1p(u),
            u * u / 2.0 - u.powi(3) / 3.0 + u.powi(4) / 4.0,
            max_relative = 1e-15
        );
    }

    #[test]
    fn phi_matches_its_definition() {
        for tau in [-0.5, -0.1, 0.1, 0.5, 1.0, 3.0] {
            let direct: f64 = tau + tau * tau / 2.0 - (1.0f64 + tau).ln();
            assert_relative_eq!(phi(tau), direct, max_relative = 1e-12);
        }
    }
}
