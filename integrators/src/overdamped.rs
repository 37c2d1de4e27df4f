//! `overdamped`: explicit Euler for first-order dynamics x' = F/γ (`MODEL.md` §3).
//!
//! ```text
//! x(t + dt) = x(t) + dt · F(x(t)) / γ,    v := F/γ (reported, not integrated)
//! ```
//!
//! The simplest relaxation dynamics: no inertia, γ (mass / time) the friction of each node.
//! Stable for dt < 2γ/k on a spring of stiffness k.
//!
//! ```
//! use oif_core::{Particles, Vec3};
//! use oif_integrators::{Integrator, Overdamped};
//! let mut p = Particles::new();
//! p.extend(&[Vec3::new(1.0, 0.0, 0.0)], 1.0);
//! p.forces[0] = Vec3::new(-2.0, 0.0, 0.0);
//! let mut od = Overdamped::new(4.0);
//! od.drift(&mut p, 0.5);
//! assert_eq!(p.positions[0].x, 1.0 - 0.5 * 2.0 / 4.0);
//! ```

use crate::integrator::{
    Integrator, IntegratorError, IntegratorFactory, IntegratorSpec, check_param,
};
use oif_core::{Particles, Vec3};

/// The parameters of `overdamped`.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OverdampedSpec {
    /// Friction γ (mass / time), default 1.
    #[serde(default = "one")]
    pub gamma: f64,
}

fn one() -> f64 {
    1.0
}

impl IntegratorSpec for OverdampedSpec {
    fn name(&self) -> &'static str {
        "overdamped"
    }
    fn build(&self) -> Result<Box<dyn Integrator>, IntegratorError> {
        Ok(Box::new(Overdamped::new(check_param(
            "overdamped",
            "gamma",
            self.gamma,
            true,
        )?)))
    }
}

inventory::submit! {
    IntegratorFactory {
        name: "overdamped",
        summary: "explicit Euler on x' = F/gamma, no inertia; parameter gamma (default 1)",
        parse: IntegratorFactory::parse_spec::<OverdampedSpec>,
    }
}

/// Overdamped (first-order) dynamics with friction coefficient γ.
#[derive(Debug, Clone)]
pub struct Overdamped {
    gamma: f64,
}

impl Overdamped {
    /// Overdamped dynamics with friction `gamma` (> 0, mass / time).
    pub fn new(gamma: f64) -> Self {
        Self { gamma }
    }

    /// The friction coefficient γ.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }
}

impl Integrator for Overdamped {
    fn name(&self) -> &'static str {
        "overdamped"
    }

    fn drift(&mut self, p: &mut Particles, dt: f64) {
        let inv = 1.0 / self.gamma;
        for i in 0..p.len() {
            if p.pinned[i] {
                p.velocities[i] = Vec3::zeros();
                continue;
            }
            let v = p.forces[i] * inv;
            p.velocities[i] = v;
            p.positions[i] += v * dt;
        }
    }

    fn kick(&mut self, _p: &mut Particles, _dt: f64) {}

    fn dissipates(&self) -> bool {
        true
    }

    fn inertial(&self) -> bool {
        false
    }

    fn scheme(&self) -> Option<crate::integrator::Scheme> {
        Some(crate::integrator::Scheme::Overdamped { gamma: self.gamma })
    }

    fn stable_dt(&self, stiffness: f64, _mass: f64) -> f64 {
        // Explicit Euler on x' = −(k/γ) x is stable for dt < 2γ/k; keep half of it.
        if stiffness <= 0.0 {
            f64::INFINITY
        } else {
            self.gamma / stiffness
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overdamped_and_verlet_have_no_dynamic_state() {
        assert!(Overdamped::new(1.0).state().is_empty());
        assert!(crate::Verlet::new(0.5).state().is_empty());
    }

    /// A node on a spring of stiffness k to the origin: x_n = x_0 (1 − k dt/γ)^n exactly for
    /// explicit Euler, and → x_0 e^{−k t/γ} as dt → 0 with first-order error.
    #[test]
    fn spring_relaxes_exponentially_with_first_order_error() {
        let (k, gamma, x0, t_end) = (2.0, 3.0, 1.0, 1.5);
        let mut errors = Vec::new();
        for n in [100usize, 200, 400] {
            let dt = t_end / n as f64;
            let mut p = Particles::new();
            p.extend(&[Vec3::new(x0, 0.0, 0.0)], 1.0);
            let mut od = Overdamped::new(gamma);
            for _ in 0..n {
                p.forces[0] = -k * p.positions[0];
                od.drift(&mut p, dt);
                od.kick(&mut p, dt);
            }
            let discrete = x0 * (1.0 - k * dt / gamma).powi(n as i32);
            assert!((p.positions[0].x - discrete).abs() < 1e-12);
            errors.push((p.positions[0].x - x0 * (-k * t_end / gamma).exp()).abs());
        }
        for w in errors.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(
                (order - 1.0).abs() < 0.05,
                "order {order}, errors {errors:?}"
            );
        }
    }

    #[test]
    fn pinned_nodes_never_move() {
        let mut p = Particles::new();
        p.extend(&[Vec3::new(1.0, 2.0, 3.0), Vec3::zeros()], 1.0);
        p.pinned[0] = true;
        p.forces.fill(Vec3::new(1.0, 1.0, 1.0));
        let mut od = Overdamped::new(1.0);
        od.drift(&mut p, 0.1);
        assert_eq!(p.positions[0], Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(p.velocities[0], Vec3::zeros());
        assert!(p.positions[1].x > 0.0);
    }
}
