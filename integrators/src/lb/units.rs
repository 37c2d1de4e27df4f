//! Physical ↔ lattice units (MODEL §4).
//!
//! A scene is in physical units (e.g. µm, µs, pg). The fluid runs in lattice units with the
//! node spacing $a$ (`agrid`) and the LB time step $\tau$ (`tau`) as units of length and time;
//! the mass unit is kept. Hence
//!
//! | quantity | to lattice |
//! |---|---|
//! | length $x$ | $x_{lb} = x / a$ |
//! | time $t$ | $t_{lb} = t / \tau$ |
//! | velocity $u$ | $u_{lb} = u\,\tau / a$ |
//! | kinematic viscosity $\nu$ | $\nu_{lb} = \nu\,\tau / a^2$ |
//! | density $\rho$ | $\rho_{lb} = \rho\, a^3$ (mass per cell) |
//! | force $F$ | $F_{lb} = F\,\tau^2 / a$ |
//! | force density $f$ | $f_{lb} = f\,\tau^2 a^2$ (force per cell) |
//! | mass $m$ | $m_{lb} = m$ |
//!
//! The symmetric relaxation time follows from the viscosity, $\tau^+ = 3\nu_{lb} + \tfrac12$;
//! $\tau^+ \le \tfrac12$ (zero or negative viscosity) is refused with [`LbError::TauTooSmall`].
//!
//! ```
//! use oif_integrators::lb::units::LbUnits;
//! let u = LbUnits::new(0.5, 0.1).unwrap(); // agrid 0.5 µm, tau 0.1 µs
//! assert!((u.viscosity_to_lattice(1.5) - 0.6).abs() < 1e-15);
//! assert!((u.tau_plus(1.5).unwrap() - 2.3).abs() < 1e-14);
//! ```

use oif_core::number::significant;
use thiserror::Error;

/// Errors of the lattice-Boltzmann layer (configuration and set-up).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LbError {
    /// The relaxation time is not larger than ½: the viscosity would be zero or negative.
    #[error(
        "LB relaxation time tau+ = {} (nu_lb = {}) must exceed 1/2; hint: {hint}",
        significant(*.tau_plus, 6),
        significant(*.nu_lb, 6)
    )]
    TauTooSmall {
        /// The symmetric relaxation time $3\nu_{lb} + \tfrac12$.
        tau_plus: f64,
        /// The lattice viscosity $\nu\tau/a^2$.
        nu_lb: f64,
        /// What to change.
        hint: String,
    },
    /// A parameter is out of its range.
    #[error("LB parameter `{name}` = {value} is invalid: expected {expected}")]
    InvalidParameter {
        /// Parameter name as in the scene.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// The grid is empty or too large.
    #[error("LB grid {grid:?} is invalid: {why}")]
    InvalidGrid {
        /// Nodes along x, y, z.
        grid: [usize; 3],
        /// Why.
        why: String,
    },
    /// Every node is inside a boundary.
    #[error(
        "the LB grid {grid:?} has no fluid node; hint: check that the boundary shapes do not cover the whole box"
    )]
    NoFluid {
        /// Nodes along x, y, z.
        grid: [usize; 3],
    },
    /// The fluid became unstable (benchmark runs).
    #[error(transparent)]
    Unstable(#[from] oif_core::fluid::FluidError),
    /// A rayon pool could not be built (benchmark).
    #[error("could not build a thread pool: {0}")]
    ThreadPool(String),
}

/// The unit system: node spacing and time step, in physical units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LbUnits {
    /// Node spacing $a$ (physical length).
    pub agrid: f64,
    /// LB time step $\tau$ (physical time).
    pub tau: f64,
}

impl LbUnits {
    /// Checks that both are positive and finite.
    pub fn new(agrid: f64, tau: f64) -> Result<Self, LbError> {
        if !(agrid > 0.0 && agrid.is_finite()) {
            return Err(LbError::InvalidParameter {
                name: "agrid",
                value: agrid,
                expected: "a positive finite length",
            });
        }
        if !(tau > 0.0 && tau.is_finite()) {
            return Err(LbError::InvalidParameter {
                name: "tau",
                value: tau,
                expected: "a positive finite time step",
            });
        }
        Ok(Self { agrid, tau })
    }

    /// $x_{lb} = x/a$.
    pub fn length_to_lattice(&self, x: f64) -> f64 {
        x / self.agrid
    }
    /// $x = x_{lb}\,a$.
    pub fn length_from_lattice(&self, x: f64) -> f64 {
        x * self.agrid
    }
    /// $t_{lb} = t/\tau$.
    pub fn time_to_lattice(&self, t: f64) -> f64 {
        t / self.tau
    }
    /// $t = t_{lb}\,\tau$.
    pub fn time_from_lattice(&self, t: f64) -> f64 {
        t * self.tau
    }
    /// $u_{lb} = u\tau/a$.
    pub fn velocity_to_lattice(&self, u: f64) -> f64 {
        u * self.tau / self.agrid
    }
    /// $u = u_{lb}\,a/\tau$.
    pub fn velocity_from_lattice(&self, u: f64) -> f64 {
        u * self.agrid / self.tau
    }
    /// $\nu_{lb} = \nu\tau/a^2$.
    pub fn viscosity_to_lattice(&self, nu: f64) -> f64 {
        nu * self.tau / (self.agrid * self.agrid)
    }
    /// $\nu = \nu_{lb}\,a^2/\tau$.
    pub fn viscosity_from_lattice(&self, nu: f64) -> f64 {
        nu * self.agrid * self.agrid / self.tau
    }
    /// $\rho_{lb} = \rho a^3$.
    pub fn density_to_lattice(&self, rho: f64) -> f64 {
        rho * self.agrid.powi(3)
    }
    /// $\rho = \rho_{lb}/a^3$.
    pub fn density_from_lattice(&self, rho: f64) -> f64 {
        rho / self.agrid.powi(3)
    }
    /// $F_{lb} = F\tau^2/a$.
    pub fn force_to_lattice(&self, f: f64) -> f64 {
        f * self.tau * self.tau / self.agrid
    }
    /// $F = F_{lb}\,a/\tau^2$.
    pub fn force_from_lattice(&self, f: f64) -> f64 {
        f * self.agrid / (self.tau * self.tau)
    }
    /// $f_{lb} = f\tau^2 a^2$.
    pub fn force_density_to_lattice(&self, f: f64) -> f64 {
        f * self.tau * self.tau * self.agrid * self.agrid
    }
    /// $f = f_{lb}/(\tau^2 a^2)$.
    pub fn force_density_from_lattice(&self, f: f64) -> f64 {
        f / (self.tau * self.tau * self.agrid * self.agrid)
    }

    /// $\tau^+ = 3\nu_{lb} + \tfrac12$ for the physical kinematic viscosity `nu`; refuses
    /// $\tau^+ \le \tfrac12$.
    pub fn tau_plus(&self, nu: f64) -> Result<f64, LbError> {
        let nu_lb = self.viscosity_to_lattice(nu);
        let tau_plus = 3.0 * nu_lb + 0.5;
        if tau_plus > 0.5 && tau_plus.is_finite() {
            Ok(tau_plus)
        } else {
            let hint = if nu <= 0.0 || nu.is_nan() {
                "the kinematic viscosity must be positive".to_string()
            } else {
                // tau_plus rounds to 1/2: the viscosity is too small for this agrid and tau.
                format!(
                    "increase tau or decrease agrid so that nu*tau/agrid^2 is well above 0 \
                     (tau+ near 1 is most accurate; now nu*tau/agrid^2 = {})",
                    significant(nu_lb, 6)
                )
            };
            Err(LbError::TauTooSmall {
                tau_plus,
                nu_lb,
                hint,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn units() -> LbUnits {
        LbUnits::new(0.25, 0.05).unwrap()
    }

    #[test]
    fn conversions_round_trip() {
        let u = units();
        let x = 1.7;
        for (to, from) in [
            (
                u.length_to_lattice(x),
                u.length_from_lattice(u.length_to_lattice(x)),
            ),
            (
                u.velocity_to_lattice(x),
                u.velocity_from_lattice(u.velocity_to_lattice(x)),
            ),
            (
                u.viscosity_to_lattice(x),
                u.viscosity_from_lattice(u.viscosity_to_lattice(x)),
            ),
            (
                u.density_to_lattice(x),
                u.density_from_lattice(u.density_to_lattice(x)),
            ),
            (
                u.force_to_lattice(x),
                u.force_from_lattice(u.force_to_lattice(x)),
            ),
            (
                u.force_density_to_lattice(x),
                u.force_density_from_lattice(u.force_density_to_lattice(x)),
            ),
            (
                u.time_to_lattice(x),
                u.time_from_lattice(u.time_to_lattice(x)),
            ),
        ] {
            assert!(to.is_finite());
            assert!((from - x).abs() < 1e-14, "{from} != {x}");
        }
    }

    #[test]
    fn conversions_match_the_dimensional_formulas() {
        let u = units();
        // a = 0.25, tau = 0.05
        assert!((u.length_to_lattice(1.0) - 4.0).abs() < 1e-15);
        assert!((u.velocity_to_lattice(1.0) - 0.2).abs() < 1e-15);
        assert!((u.viscosity_to_lattice(1.0) - 0.8).abs() < 1e-15);
        assert!((u.density_to_lattice(1.0) - 0.015625).abs() < 1e-15);
        assert!((u.force_to_lattice(1.0) - 0.01).abs() < 1e-15);
        assert!((u.force_density_to_lattice(1.0) - 0.05 * 0.05 * 0.0625).abs() < 1e-18);
        // consistency: a force density over one cell volume is the force on that cell
        let f = 3.0;
        let cell = u.agrid.powi(3);
        assert!((u.force_density_to_lattice(f) - u.force_to_lattice(f * cell)).abs() < 1e-15);
        // a density over one cell is the mass in that cell (mass unit kept)
        assert!((u.density_to_lattice(f) - f * cell).abs() < 1e-15);
    }

    #[test]
    fn tau_plus_below_half_is_refused_with_a_hint() {
        let u = units();
        assert!(matches!(
            u.tau_plus(0.0),
            Err(LbError::TauTooSmall { tau_plus, .. }) if tau_plus == 0.5
        ));
        let err = u.tau_plus(-1.0).unwrap_err();
        assert!(
            err.to_string()
                .contains("hint: the kinematic viscosity must be positive")
        );
        let tiny = u.tau_plus(1e-300).unwrap_err();
        assert!(tiny.to_string().contains("increase tau"), "{tiny}");
        assert!((u.tau_plus(1.0 / 1.6).unwrap() - 2.0).abs() < 1e-15);
    }

    #[test]
    fn non_positive_agrid_or_tau_is_refused() {
        assert!(LbUnits::new(0.0, 1.0).is_err());
        assert!(LbUnits::new(1.0, f64::NAN).is_err());
    }
}
