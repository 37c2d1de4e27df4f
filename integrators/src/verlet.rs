//! `verlet`: velocity Verlet with a mass per node and optional linear damping −c·v
//! (`MODEL.md` §3).
//!
//! ```text
//! v(t + dt/2) = v(t) + dt/2 · F(t)/m
//! x(t + dt)   = x(t) + dt · v(t + dt/2)
//! F(t + dt)   = F_moduli(x(t + dt)) − c · v(t + dt/2)
//! v(t + dt)   = v(t + dt/2) + dt/2 · F(t + dt)/m
//! ```
//!
//! The damping uses the half-step velocity, as ESPResSo does for its thermostats, so the
//! scheme stays explicit. Without damping it is symplectic: the energy error stays bounded and
//! shrinks as dt². `c` is a friction coefficient (mass / time).

use crate::integrator::{
    Integrator, IntegratorError, IntegratorFactory, IntegratorSpec, check_param, verlet_stable_dt,
};
use oif_core::{Particles, Vec3};

/// The parameters of `verlet`.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerletSpec {
    /// Damping c (mass / time), default 0.
    #[serde(default)]
    pub damping: f64,
}

impl IntegratorSpec for VerletSpec {
    fn name(&self) -> &'static str {
        "verlet"
    }
    fn build(&self) -> Result<Box<dyn Integrator>, IntegratorError> {
        Ok(Box::new(Verlet::new(check_param(
            "verlet",
            "damping",
            self.damping,
            false,
        )?)))
    }
}

inventory::submit! {
    IntegratorFactory {
        name: "verlet",
        summary: "velocity Verlet with a mass per node and damping −c·v of the half-step velocity; parameter damping (default 0)",
        parse: IntegratorFactory::parse_spec::<VerletSpec>,
    }
}

/// Velocity Verlet with optional linear damping.
#[derive(Debug, Clone)]
pub struct Verlet {
    damping: f64,
}

impl Verlet {
    /// Velocity Verlet with damping coefficient `damping` ≥ 0 (0: conservative).
    pub fn new(damping: f64) -> Self {
        Self { damping }
    }
}

/// The half kick and drift shared by Verlet and Langevin.
pub(crate) fn half_kick_and_drift(p: &mut Particles, dt: f64) {
    for i in 0..p.len() {
        if p.pinned[i] {
            p.velocities[i] = Vec3::zeros();
            continue;
        }
        let v = p.velocities[i] + p.forces[i] * (0.5 * dt / p.masses[i]);
        p.velocities[i] = v;
        p.positions[i] += v * dt;
    }
}

/// The closing half kick shared by Verlet and Langevin.
pub(crate) fn half_kick(p: &mut Particles, dt: f64) {
    for i in 0..p.len() {
        if p.pinned[i] {
            p.velocities[i] = Vec3::zeros();
            continue;
        }
        p.velocities[i] += p.forces[i] * (0.5 * dt / p.masses[i]);
    }
}

impl Integrator for Verlet {
    fn name(&self) -> &'static str {
        "verlet"
    }

    fn drift(&mut self, p: &mut Particles, dt: f64) {
        half_kick_and_drift(p, dt);
    }

    fn kick(&mut self, p: &mut Particles, dt: f64) {
        if self.damping != 0.0 {
            for i in 0..p.len() {
                p.forces[i] -= self.damping * p.velocities[i];
            }
        }
        half_kick(p, dt);
    }

    fn dissipates(&self) -> bool {
        self.damping > 0.0
    }

    fn inertial(&self) -> bool {
        true
    }

    fn scheme(&self) -> Option<crate::integrator::Scheme> {
        Some(crate::integrator::Scheme::Verlet {
            friction: self.damping,
        })
    }

    fn stable_dt(&self, stiffness: f64, mass: f64) -> f64 {
        verlet_stable_dt(stiffness, mass)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn oscillate(dt: f64, steps: usize, damping: f64) -> (f64, f64) {
        let (k, m) = (4.0, 0.5);
        let mut p = Particles::new();
        p.extend(&[Vec3::new(1.0, 0.0, 0.0)], m);
        p.forces[0] = -k * p.positions[0];
        let mut vv = Verlet::new(damping);
        let energy = |p: &Particles| {
            0.5 * m * p.velocities[0].norm_squared() + 0.5 * k * p.positions[0].norm_squared()
        };
        let e0 = energy(&p);
        let mut max_err: f64 = 0.0;
        for _ in 0..steps {
            vv.drift(&mut p, dt);
            p.forces[0] = -k * p.positions[0];
            vv.kick(&mut p, dt);
            max_err = max_err.max((energy(&p) - e0).abs());
        }
        (max_err / e0, energy(&p) / e0)
    }

    #[test]
    fn energy_error_is_bounded_and_second_order() {
        // ω = √(k/m) = 2√2; run ~10 periods at two step sizes.
        let (e1, _) = oscillate(0.02, 1100, 0.0);
        let (e2, _) = oscillate(0.01, 2200, 0.0);
        assert!(e1 < 1e-2, "relative energy error {e1}");
        let order = (e1 / e2).log2();
        assert!((order - 2.0).abs() < 0.1, "order {order}");
    }

    #[test]
    fn damping_dissipates_energy() {
        let (_, ratio) = oscillate(0.01, 2000, 0.5);
        // Energy decays like e^{−c t/m} = e^{−20}.
        assert!(ratio < 1e-6, "energy ratio {ratio}");
    }

    #[test]
    fn pinned_nodes_never_move() {
        let mut p = Particles::new();
        p.extend(&[Vec3::new(1.0, 2.0, 3.0)], 1.0);
        p.pinned[0] = true;
        p.velocities[0] = Vec3::new(1.0, 0.0, 0.0);
        p.forces[0] = Vec3::new(1.0, 1.0, 1.0);
        let mut vv = Verlet::new(0.1);
        vv.drift(&mut p, 0.1);
        vv.kick(&mut p, 0.1);
        assert_eq!(p.positions[0], Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(p.velocities[0], Vec3::zeros());
    }
}
