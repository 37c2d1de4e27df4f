//! `langevin`: velocity Verlet with Langevin friction γ and noise at temperature kT
//! (`MODEL.md` §3), as ESPResSo applies it.
//!
//! ```text
//! v(t + dt/2) = v(t) + dt/2 · F(t)/m;   x(t + dt) = x(t) + dt · v(t + dt/2)
//! F(t + dt)   = F_moduli(x(t + dt)) − γ v(t + dt/2) + √(24 kT γ / dt) · U,   U ∈ [−½, ½)³
//! v(t + dt)   = v(t + dt/2) + dt/2 · F(t + dt)/m
//! ```
//!
//! The uniform noise has variance 2 kT γ / dt per component. The friction uses the half-step
//! velocity, which keeps the scheme explicit. kT = 0 gives pure friction. The random stream is
//! a xoshiro256++ generator seeded from the scene's seed and drawn in particle order, so a run
//! is reproducible bit for bit.

use crate::integrator::{
    Integrator, IntegratorError, IntegratorFactory, IntegratorSpec, IntegratorState, check_param,
    verlet_stable_dt,
};
use crate::verlet::{half_kick, half_kick_and_drift};
use oif_core::{Particles, Vec3};

/// The parameters of `langevin`.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LangevinSpec {
    /// Friction γ (mass / time).
    pub gamma: f64,
    /// Temperature kT (energy), default 0.
    #[serde(default, rename = "kT")]
    pub kt: f64,
    /// Seed of the noise, default 0.
    #[serde(default)]
    pub seed: u64,
}

impl IntegratorSpec for LangevinSpec {
    fn name(&self) -> &'static str {
        "langevin"
    }
    fn build(&self) -> Result<Box<dyn Integrator>, IntegratorError> {
        let gamma = check_param("langevin", "gamma", self.gamma, true)?;
        let kt = check_param("langevin", "kT", self.kt, false)?;
        Ok(Box::new(Langevin::new(gamma, kt, self.seed)))
    }
}

inventory::submit! {
    IntegratorFactory {
        name: "langevin",
        summary: "velocity Verlet with friction gamma and uniform noise at temperature kT, seeded; parameters gamma, kT (default 0), seed (default 0)",
        parse: IntegratorFactory::parse_spec::<LangevinSpec>,
    }
}

/// Langevin dynamics: velocity Verlet with friction and thermal noise.
#[derive(Debug, Clone)]
pub struct Langevin {
    gamma: f64,
    kt: f64,
    rng: Xoshiro256,
}

impl Langevin {
    /// Friction `gamma` (mass / time), temperature `kt` (energy, ≥ 0) and the noise `seed`.
    pub fn new(gamma: f64, kt: f64, seed: u64) -> Self {
        Self {
            gamma,
            kt,
            rng: Xoshiro256::seeded(seed),
        }
    }
}

impl Integrator for Langevin {
    fn name(&self) -> &'static str {
        "langevin"
    }

    fn drift(&mut self, p: &mut Particles, dt: f64) {
        half_kick_and_drift(p, dt);
    }

    fn kick(&mut self, p: &mut Particles, dt: f64) {
        let amplitude = (24.0 * self.kt * self.gamma / dt).sqrt();
        for i in 0..p.len() {
            if p.pinned[i] {
                continue;
            }
            let mut f = -self.gamma * p.velocities[i];
            if self.kt > 0.0 {
                f += amplitude
                    * Vec3::new(
                        self.rng.uniform() - 0.5,
                        self.rng.uniform() - 0.5,
                        self.rng.uniform() - 0.5,
                    );
            }
            p.forces[i] += f;
        }
        half_kick(p, dt);
    }

    fn dissipates(&self) -> bool {
        self.gamma > 0.0 && self.kt == 0.0
    }

    fn inertial(&self) -> bool {
        true
    }

    fn scheme(&self) -> Option<crate::integrator::Scheme> {
        Some(crate::integrator::Scheme::Verlet {
            friction: self.gamma,
        })
    }

    fn stable_dt(&self, stiffness: f64, mass: f64) -> f64 {
        // The spring bound of Verlet, and γ dt/m < 1 for a drag that does not oscillate.
        verlet_stable_dt(stiffness, mass).min(if self.gamma > 0.0 {
            mass / self.gamma
        } else {
            f64::INFINITY
        })
    }

    fn save_state(&self, state: &mut IntegratorState) {
        state.set_words(&self.rng.s);
    }

    fn restore_state(&mut self, state: &IntegratorState) {
        // A state of another integrator (or none) has not the four words: keep the stream.
        if let Ok(s) = <[u64; 4]>::try_from(state.words()) {
            self.rng.s = s;
        }
    }
}

/// xoshiro256++ (Blackman & Vigna), seeded through SplitMix64.
#[derive(Debug, Clone)]
struct Xoshiro256 {
    s: [u64; 4],
}

impl Xoshiro256 {
    fn seeded(seed: u64) -> Self {
        let mut z = seed;
        let mut next = || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        Self {
            s: [next(), next(), next(), next()],
        }
    }

    fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1) with 53 random bits.
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn free_ensemble(n: usize, mass: f64) -> Particles {
        let mut p = Particles::new();
        p.extend(&vec![Vec3::zeros(); n], mass);
        p
    }

    fn run(p: &mut Particles, l: &mut Langevin, dt: f64, steps: usize) -> f64 {
        // Returns ⟨m v²⟩/3 averaged over the second half of the run.
        let mut acc = 0.0;
        let mut samples = 0;
        for s in 0..steps {
            l.drift(p, dt);
            p.zero_forces();
            l.kick(p, dt);
            if s >= steps / 2 {
                acc += p
                    .velocities
                    .iter()
                    .zip(&p.masses)
                    .map(|(v, m)| m * v.norm_squared())
                    .sum::<f64>()
                    / (3.0 * p.len() as f64);
                samples += 1;
            }
        }
        acc / samples as f64
    }

    #[test]
    fn free_particles_reach_equipartition() {
        let (kt, gamma, mass, dt) = (0.7, 2.0, 1.5, 0.005);
        let mut p = free_ensemble(2000, mass);
        let mut l = Langevin::new(gamma, kt, 7);
        // Relaxation time m/γ = 0.75; run 2000 steps = 10 time units.
        let t = run(&mut p, &mut l, dt, 2000);
        assert!((t / kt - 1.0).abs() < 0.03, "⟨m v²⟩/3 = {t}, kT = {kt}");
    }

    #[test]
    fn zero_temperature_is_pure_friction() {
        let mut p = free_ensemble(1, 1.0);
        p.velocities[0] = Vec3::new(1.0, 0.0, 0.0);
        let mut l = Langevin::new(1.0, 0.0, 1);
        let dt = 0.01;
        for _ in 0..100 {
            l.drift(&mut p, dt);
            p.zero_forces();
            l.kick(&mut p, dt);
        }
        // v' = −γ v: v(1) = e^{−1}, to O(dt).
        assert!((p.velocities[0].x - (-1.0f64).exp()).abs() < 1e-2);
        assert_eq!(p.velocities[0].y, 0.0);
    }

    #[test]
    fn same_seed_same_bits_other_seed_other_bits() {
        let go = |seed| {
            let mut p = free_ensemble(10, 1.0);
            let mut l = Langevin::new(1.0, 1.0, seed);
            run(&mut p, &mut l, 0.01, 20);
            p.positions
        };
        assert_eq!(go(3), go(3));
        assert_ne!(go(3), go(4));
    }

    #[test]
    fn a_restored_state_replays_the_same_noise() {
        let mut p = free_ensemble(10, 1.0);
        let mut l = Langevin::new(1.0, 1.0, 11);
        run(&mut p, &mut l, 0.01, 5);
        let (saved, state) = (p.clone(), l.state());
        assert_eq!(state.words().len(), 4);
        run(&mut p, &mut l, 0.01, 7);
        let once = p.positions.clone();
        p = saved;
        // Another seed's stream, then the saved one put back.
        let mut m = Langevin::new(1.0, 1.0, 99);
        m.restore_state(&state);
        run(&mut p, &mut m, 0.01, 7);
        assert_eq!(p.positions, once);
    }

    #[test]
    fn pinned_nodes_never_move() {
        let mut p = free_ensemble(2, 1.0);
        p.pinned[0] = true;
        let mut l = Langevin::new(1.0, 1.0, 5);
        run(&mut p, &mut l, 0.01, 50);
        assert_eq!(p.positions[0], Vec3::zeros());
        assert_ne!(p.positions[1], Vec3::zeros());
    }

    #[test]
    fn uniform_draws_cover_the_unit_interval() {
        let mut r = Xoshiro256::seeded(0);
        let xs: Vec<f64> = (0..10000).map(|_| r.uniform()).collect();
        assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x)));
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!((mean - 0.5).abs() < 0.01 && (var - 1.0 / 12.0).abs() < 0.003);
    }
}
