//! The [`Integrator`] trait every particle integrator implements, and their registry: each
//! integrator announces itself with `inventory::submit! { IntegratorFactory { .. } }` beside
//! its parameter struct (an [`IntegratorSpec`]), and a scene's `integrator` section finds it
//! by name, as the moduli and couplings are found.
//!
//! ```
//! use oif_integrators::IntegratorFactory;
//! assert_eq!(IntegratorFactory::names(), ["langevin", "overdamped", "verlet"]);
//! let e = IntegratorFactory::find("euler").unwrap_err().to_string();
//! assert_eq!(e, "unknown integrator `euler`; registered: langevin, overdamped, verlet");
//! ```

use oif_core::Particles;
use std::fmt::Debug;

/// The deterministic update an integrator applies, as a linear stability analysis needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scheme {
    /// Explicit Euler on γ ẋ = F: the velocity of a step is the force of the previous
    /// positions (computed with the velocities of the step before) over γ.
    Overdamped {
        /// The friction γ.
        gamma: f64,
    },
    /// Velocity Verlet whose kick subtracts `friction · v` with the half-step velocity
    /// (verlet's damping, Langevin's friction without its noise); the forces of a step see
    /// the half-step velocities.
    Verlet {
        /// The friction coefficient (force per velocity).
        friction: f64,
    },
}

/// Moves particles over one time step in two halves around the force calculation.
///
/// A step is `drift` (with the forces of the current configuration, which the caller computed
/// at the end of the previous step), then the caller recomputes forces at the new positions,
/// then `kick`. After a step, `particles.forces` therefore always holds the forces of the
/// current positions. Pinned particles never move and keep zero velocity.
pub trait Integrator: Send + Sync + Debug {
    /// The integrator's name, as written in scenes (`overdamped`, `verlet`, `langevin`).
    fn name(&self) -> &'static str;

    /// First half: moves positions (and velocities) using the current forces.
    fn drift(&mut self, particles: &mut Particles, dt: f64);

    /// Second half: finishes the step with the forces of the new positions (and may add
    /// forces of its own, such as a thermostat's, into `particles.forces`).
    fn kick(&mut self, particles: &mut Particles, dt: f64);

    /// Whether, with nothing driving the objects, the integrator can only take energy out of
    /// them (friction without noise), so that their energy never rises: what the run's energy
    /// check relies on.
    fn dissipates(&self) -> bool;

    /// Whether the nodes carry momentum (their kinetic energy is part of the objects'
    /// energy); `false` for overdamped motion.
    fn inertial(&self) -> bool;

    /// The largest stable time step for a node of mass `mass` held by a spring of stiffness
    /// `stiffness` (force per length), with a safety factor already applied.
    fn stable_dt(&self, stiffness: f64, mass: f64) -> f64;

    /// The integrator's deterministic scheme, for a stability analysis of its linearisation
    /// (`None`: not known to the analysis).
    fn scheme(&self) -> Option<Scheme> {
        None
    }

    /// Writes the integrator's dynamic state (what changes from step to step, such as a
    /// random stream) into `state`, reusing its buffer. Stateless integrators keep the
    /// default, which leaves `state` empty.
    fn save_state(&self, state: &mut IntegratorState) {
        state.words.clear();
    }

    /// Puts back the dynamic state that [`Integrator::save_state`] wrote, so that the next
    /// steps give the same bits as they would have from the moment it was saved.
    fn restore_state(&mut self, state: &IntegratorState) {
        let _ = state;
    }

    /// The dynamic state in a new [`IntegratorState`].
    fn state(&self) -> IntegratorState {
        let mut state = IntegratorState::default();
        self.save_state(&mut state);
        state
    }
}

/// Why an integrator's parameters do not make one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("integrator `{integrator}`: {what}")]
pub struct IntegratorError {
    /// The registered name.
    pub integrator: &'static str,
    /// What is wrong, with a hint.
    pub what: String,
}

/// An integrator's parsed, typed parameters.
pub trait IntegratorSpec: Send + Sync + Debug {
    /// The registered name.
    fn name(&self) -> &'static str;
    /// Validates the parameters and builds the integrator.
    fn build(&self) -> Result<Box<dyn Integrator>, IntegratorError>;
}

oif_core::registry! {
    /// A registered integrator: its name, a one-line summary and its parameter parser.
    pub struct IntegratorFactory for dyn IntegratorSpec {
        what: "integrator",
        example: "`overdamped(gamma: 1.0)`",
    }
}

/// `value` if it is finite and at least `min` (`> 0` when `strict`), else the error naming
/// `param` of `integrator`.
pub(crate) fn check_param(
    integrator: &'static str,
    param: &str,
    value: f64,
    strict: bool,
) -> Result<f64, IntegratorError> {
    let ok = value.is_finite() && if strict { value > 0.0 } else { value >= 0.0 };
    if ok {
        Ok(value)
    } else {
        Err(IntegratorError {
            integrator,
            what: format!(
                "`{param}` must be finite and {} 0, found {value}",
                if strict { ">" } else { "≥" }
            ),
        })
    }
}

/// The dynamic state of an integrator, as opaque 64-bit words (empty for a stateless one;
/// the four xoshiro256++ words of the Langevin noise). Only the integrator that wrote it
/// can read it back.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct IntegratorState {
    words: Vec<u64>,
}

impl IntegratorState {
    /// The words, in the integrator's own order.
    pub fn words(&self) -> &[u64] {
        &self.words
    }

    /// Replaces the words by `words`, reusing the buffer.
    pub fn set_words(&mut self, words: &[u64]) {
        self.words.clear();
        self.words.extend_from_slice(words);
    }

    /// Whether the integrator had no dynamic state.
    pub fn is_empty(&self) -> bool {
        self.words.is_empty()
    }
}

/// Velocity Verlet's stability bound dt < 2/ω with ω = √(k/m), halved for safety.
pub(crate) fn verlet_stable_dt(stiffness: f64, mass: f64) -> f64 {
    if stiffness <= 0.0 {
        return f64::INFINITY;
    }
    (mass / stiffness).sqrt()
}
