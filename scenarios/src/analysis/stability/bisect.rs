//! The largest stable time step of a scene, found by running it: the measurement the
//! analysis's prediction is compared with (`oif stability SCENE --bisect`).
//!
//! A trial runs the scene at one dt for a fixed number of steps. It is **stable** when no step
//! fails (no blow-up guard: exit 3 in `oif run`) and the force does not grow: the largest
//! node force over the last tenth of the steps is at most 1.5 times the smallest of the
//! earlier tenths' largest forces and at most 1.5 times the initial largest force, or below
//! 10⁻³ of the initial one (a run that relaxed by three orders of magnitude: what still grows
//! there is a slow instability of the laws, the analysis's (b), not one of the step). A run whose time step is too large either blows up or lets the
//! unstable mode grow from the initial deformation, which the window test sees.

use crate::build::{LoadOptions, build};
use crate::error::SceneError;
use crate::scene::SceneSource;
use crate::simulation::simulate;
use std::time::Instant;

/// One run at one dt.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The time step.
    pub dt: f64,
    /// Whether it passed.
    pub stable: bool,
    /// What was seen: the step that failed, or the force windows.
    pub detail: String,
}

/// Runs `src` at `dt` for `steps` steps.
pub fn trial(
    src: &SceneSource,
    opts: &LoadOptions,
    dt: f64,
    steps: u64,
) -> Result<Trial, SceneError> {
    let mut spec = src.parse()?;
    spec.dt = Some(dt);
    let mut sim = simulate(build(src, spec, opts)?.parts, src)?;
    let windows = 10u64;
    let per = (steps / windows).max(1);
    let mut maxima = vec![0.0_f64; windows as usize];
    let initial = sim.max_force_and_velocity().0;
    for s in 0..per * windows {
        if let Err(e) = sim.step() {
            return Ok(Trial {
                dt,
                stable: false,
                detail: format!("failed at step {}: {}", e.step, e.detail),
            });
        }
        let (f, _) = sim.max_force_and_velocity();
        if !f.is_finite() {
            return Ok(Trial {
                dt,
                stable: false,
                detail: format!("non-finite force at step {}", s + 1),
            });
        }
        let w = (s / per) as usize;
        maxima[w] = maxima[w].max(f);
    }
    let last = maxima[windows as usize - 1];
    let earlier = maxima[..windows as usize - 1]
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let stable = (last <= 1.5 * earlier && last <= 1.5 * initial) || last <= 1e-3 * initial;
    Ok(Trial {
        dt,
        stable,
        detail: format!(
            "max |F|: initial {initial:.3e}; per tenth of the run: first {:.3e}, smallest earlier {earlier:.3e}, last {last:.3e}",
            maxima[0]
        ),
    })
}

/// The bisection's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Bisection {
    /// The largest dt found stable.
    pub stable: Option<f64>,
    /// The smallest dt found unstable above it.
    pub unstable: Option<f64>,
    /// Every trial, in the order run.
    pub trials: Vec<Trial>,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// Brackets the largest stable dt starting from `start` (up by ×1.25 while stable, down by
/// ×0.8 while not, at most 40 trials each way) and bisects the bracket geometrically until
/// its ends are within `rel_tol` of each other.
pub fn bisect(
    src: &SceneSource,
    opts: &LoadOptions,
    start: f64,
    steps: u64,
    rel_tol: f64,
) -> Result<Bisection, SceneError> {
    let t0 = Instant::now();
    let mut trials = Vec::new();
    let run = |dt: f64, trials: &mut Vec<Trial>| -> Result<bool, SceneError> {
        let t = trial(src, opts, dt, steps)?;
        let ok = t.stable;
        trials.push(t);
        Ok(ok)
    };
    let (mut lo, mut hi) = (None, None);
    if run(start, &mut trials)? {
        lo = Some(start);
        let mut dt = start;
        for _ in 0..40 {
            dt *= 1.25;
            if run(dt, &mut trials)? {
                lo = Some(dt);
            } else {
                hi = Some(dt);
                break;
            }
        }
    } else {
        hi = Some(start);
        let mut dt = start;
        for _ in 0..40 {
            dt *= 0.8;
            if run(dt, &mut trials)? {
                lo = Some(dt);
                break;
            }
            hi = Some(dt);
        }
    }
    if let (Some(mut l), Some(mut h)) = (lo, hi) {
        while h / l - 1.0 > rel_tol {
            let mid = (l * h).sqrt();
            if run(mid, &mut trials)? {
                l = mid;
            } else {
                h = mid;
            }
        }
        lo = Some(l);
        hi = Some(h);
    }
    Ok(Bisection {
        stable: lo,
        unstable: hi,
        trials,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
