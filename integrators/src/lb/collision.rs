//! Collision operators and their relaxation rates.
//!
//! All three operators relax towards the second-order equilibrium
//! $f^{eq}_q = w_q\rho\,(1 + 3c_q\cdot u + \tfrac92(c_q\cdot u)^2 - \tfrac32u^2)$ and add the
//! Guo source (see [`forcing`](super::forcing)); they differ in how many rates they use.
//!
//! - **TRT** (default, [`trt`](super::trt)): the symmetric part $f^+_q = (f_q + f_{\bar q})/2$
//!   relaxes with $\omega^+ = 1/\tau^+$, the antisymmetric part with $\omega^- = 1/\tau^-$, where
//!   $\tau^+ = 3\nu_{lb} + \tfrac12$ sets the viscosity and the *magic parameter*
//!   $\Lambda = (\tau^+ - \tfrac12)(\tau^- - \tfrac12)$ fixes $\tau^-$. $\Lambda = 3/16$ puts the
//!   halfway bounce-back wall exactly mid-link for Poiseuille flow, independent of $\nu$.
//! - **BGK**: one rate, $\omega^- = \omega^+$; the same kernel as TRT with
//!   $\Lambda = (\tau^+ - \tfrac12)^2$. The wall position then depends on $\nu$.
//! - **MRT** ([`mrt`](super::mrt)): d'Humières' orthogonal moments; shear moments relax with
//!   $\omega^+$, the energy moment with $\omega_e$ from the bulk viscosity
//!   $\nu_b = \tfrac29(1/\omega_e - \tfrac12)$ (lattice units; default $\nu_b = \tfrac23\nu$, i.e.
//!   $\omega_e = \omega^+$), the other even ghosts with $\omega^+$, all odd moments with $\omega^-$
//!   from $\Lambda$. With the default rates it is TRT (ESPResSo's MRT with equal shear, bulk and
//!   even rates), a fact the tests check.

use super::units::LbError;

/// Which collision operator the fluid uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Collision {
    /// Single relaxation time.
    Bgk,
    /// Two relaxation times with magic parameter `magic` ($\Lambda$; 3/16 by default).
    Trt {
        /// $\Lambda = (\tau^+ - \tfrac12)(\tau^- - \tfrac12)$.
        magic: f64,
    },
    /// Multiple relaxation times.
    Mrt {
        /// $\Lambda$ for the odd (kinetic) moments.
        magic: f64,
        /// Bulk viscosity in physical units; `None` for the BGK value $\tfrac23\nu$.
        bulk_viscosity: Option<f64>,
    },
}

impl Default for Collision {
    fn default() -> Self {
        Collision::Trt { magic: 3.0 / 16.0 }
    }
}

impl Collision {
    /// Name used in reports.
    pub fn name(&self) -> &'static str {
        match self {
            Collision::Bgk => "bgk",
            Collision::Trt { .. } => "trt",
            Collision::Mrt { .. } => "mrt",
        }
    }
}

/// Relaxation times and rates in lattice units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rates {
    /// $\tau^+ = 3\nu_{lb} + \tfrac12$.
    pub tau_plus: f64,
    /// $\tau^-$ (equal to $\tau^+$ for BGK).
    pub tau_minus: f64,
    /// Relaxation rate of the energy (bulk) moment; $1/\tau^+$ except for MRT with a bulk
    /// viscosity.
    pub omega_bulk: f64,
}

impl Rates {
    /// Rates for `collision` given $\tau^+$ and the lattice bulk viscosity (MRT only).
    pub fn new(
        collision: &Collision,
        tau_plus: f64,
        bulk_nu_lb: Option<f64>,
    ) -> Result<Self, LbError> {
        let magic_minus = |magic: f64| -> Result<f64, LbError> {
            if !(magic > 0.0 && magic.is_finite()) {
                return Err(LbError::InvalidParameter {
                    name: "magic",
                    value: magic,
                    expected: "a positive magic parameter (3/16 is the usual choice)",
                });
            }
            Ok(magic / (tau_plus - 0.5) + 0.5)
        };
        let (tau_minus, omega_bulk) = match *collision {
            Collision::Bgk => (tau_plus, 1.0 / tau_plus),
            Collision::Trt { magic } => (magic_minus(magic)?, 1.0 / tau_plus),
            Collision::Mrt { magic, .. } => {
                let omega_bulk = match bulk_nu_lb {
                    None => 1.0 / tau_plus,
                    Some(nb) => {
                        if !(nb > 0.0 && nb.is_finite()) {
                            return Err(LbError::InvalidParameter {
                                name: "bulk_viscosity",
                                value: nb,
                                expected: "a positive bulk viscosity",
                            });
                        }
                        1.0 / (4.5 * nb + 0.5)
                    }
                };
                (magic_minus(magic)?, omega_bulk)
            }
        };
        Ok(Self {
            tau_plus,
            tau_minus,
            omega_bulk,
        })
    }

    /// $\omega^+ = 1/\tau^+$.
    pub fn omega_plus(&self) -> f64 {
        1.0 / self.tau_plus
    }

    /// $\omega^- = 1/\tau^-$.
    pub fn omega_minus(&self) -> f64 {
        1.0 / self.tau_minus
    }

    /// $\Lambda = (\tau^+ - \tfrac12)(\tau^- - \tfrac12)$.
    pub fn magic(&self) -> f64 {
        (self.tau_plus - 0.5) * (self.tau_minus - 0.5)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trt_reproduces_the_magic_parameter() {
        let r = Rates::new(&Collision::default(), 0.8, None).unwrap();
        assert!((r.magic() - 3.0 / 16.0).abs() < 1e-15);
        let b = Rates::new(&Collision::Bgk, 0.8, None).unwrap();
        assert_eq!(b.tau_minus, 0.8);
        assert!(Rates::new(&Collision::Trt { magic: 0.0 }, 0.8, None).is_err());
    }

    #[test]
    fn mrt_bulk_rate_follows_the_bulk_viscosity() {
        // default bulk viscosity 2/3 nu gives omega_e = omega_plus
        let tau = 0.9;
        let nu = (tau - 0.5) / 3.0;
        let r = Rates::new(
            &Collision::Mrt {
                magic: 0.1875,
                bulk_viscosity: None,
            },
            tau,
            Some(2.0 / 3.0 * nu),
        )
        .unwrap();
        assert!((r.omega_bulk - 1.0 / tau).abs() < 1e-15);
    }
}
