//! The run checks: detectors that stop a run that went physically wrong although no value blew
//! up, with exit status 3 and a diagnosis ([`UnstableKind`]) that says whether the time step is
//! too large or the laws are unstable here.
//!
//! Each check is configured by the scene's `checks` section ([`ChecksSpec`], docs/SCENES.md)
//! and on by default. They run at *check steps*: every `every` steps (default the series
//! interval) and at every step that writes an output, before it is written, so that no output
//! holds a state that failed a check. Only the oscillation detector looks at single steps,
//! during the `window` steps before each check step (one O(N) pass per watched step). A check
//! step that passes marks its state ([`Simulation::mark`]: a copy of the particles, the lattice
//! replayed from the simulation's one copy; the runner marks the start); after a failing one
//! the runner puts the marked state back ([`Simulation::restore_mark`]) and writes the last
//! state that passed (docs/STABILITY.md "Run checks").
//!
//! - `oscillation`: the correlation of two successive node displacements of an object,
//!   Σ Δxₖ·Δxₖ₋₁ / (|Δxₖ| |Δxₖ₋₁|), below −0.5 at every step of the window and the
//!   displacement not decaying: the stiffest mode oscillates at the step's frequency, the
//!   signature of a time step above the integrator's limit ("dt too large").
//! - `energy_growth`: under a damping integrator (overdamped, damped Verlet, Langevin at
//!   kT = 0) with nothing driving the object (no coupling, no noise), the energy (stored
//!   elastic energy, the walls' soft-sphere potential against the boundaries, which do not
//!   move, and kinetic energy with inertia) can only fall for conservative laws. A rise at `window` checks in a row to `factor` × its lowest value (and by more than 1 % of the
//!   larger of the starting and the lowest energy's magnitudes) is either a time
//!   step too large (dt near or above `Simulation::stable_dt`) or, at a dt well below it, laws
//!   that are dynamically unstable here: the laws whose `Law::conservative` is false (the
//!   area laws and `volume_proportional`) are not gradients of an energy, their stiffness is
//!   not symmetric, and a damped system can diverge or flutter, which no smaller dt cures.
//! - `min_quality`, `folds`, `self_intersection`, `volume`: the mesh degenerated. The
//!   self-intersection test bins the triangles into a uniform grid of cells about one mean edge
//!   long and tests each edge against the triangles of the cells its bounding box meets: O(N).
//! - `mach`: the fluid's largest speed over c_s = 1/√3 in lattice units.
//! - Always, with a fluid: a non-positive or non-finite density fails the check step, before
//!   an output is written (the lattice finds those one LB step late, `crate::simulation`).

use crate::build::Record;
use crate::error::{BuildError, Near, Unstable, UnstableKind};
use crate::simulation::Simulation;
use crate::spec::{ChecksSpec, SceneSpec};
use crate::stability::preflight::RunAnalysis;
use oif_core::{Mesh, Vec3};

/// A threshold that decays more slowly than this per window is not an oscillation that dies.
const REVERSAL: f64 = -0.5;

/// The run checks of one scene, with what they remember between check steps.
#[derive(Debug)]
pub struct Checks {
    every: u64,
    series_every: u64,
    vtk_every: Option<u64>,
    spec: ChecksSpec,
    /// Whether the energy check applies (a damping integrator, nothing driving), per object.
    energy_applies: Vec<bool>,
    /// Whether the objects have inertia (their kinetic energy counts).
    inertia: bool,
    objects: Vec<ObjectTrack>,
    /// Warnings for the outcome (each once).
    warnings: Vec<String>,
    warned_mach: bool,
    /// `--checkpoint-every`: its multiples are check steps too ([`Checks::check_checkpoints`]).
    checkpoint_every: Option<u64>,
    /// The step the checks last ran at and passed.
    checked_at: Option<u64>,
    /// The stability analysis made before the run, which refines a failure's diagnosis
    /// ([`Checks::set_analysis`]).
    analysis: Option<RunAnalysis>,
}

/// What the checks remember of one object.
#[derive(Debug, Default)]
struct ObjectTrack {
    /// Positions at the previous watched step.
    previous: Vec<Vec3>,
    /// Displacement of the previous watched step.
    delta: Vec<Vec3>,
    /// Watched steps in a row so far (0: none, 1: `previous` set, 2+: `delta` set).
    watched: u64,
    /// Reversals in a row.
    reversals: u64,
    /// |Δx| at the first reversal of the current run of reversals.
    first_amplitude: f64,
    /// |Δx| of the last watched step.
    last_amplitude: f64,
    /// Energy at the start, its lowest value and the value at the last check, and rises in
    /// a row.
    energy_start: f64,
    energy_min: f64,
    energy_last: f64,
    rises: u64,
    /// A floor below which energy changes are round-off (energy unit).
    energy_floor: f64,
    /// min Q_T at the start.
    quality_start: f64,
    /// cos of the largest angle between the normals of each hinge allowed: the limit or the
    /// rest angle, whichever is larger.
    fold_cos: Vec<f64>,
    /// Whether the object has a volume law.
    has_volume_law: bool,
}

impl Checks {
    /// The checks of `spec.checks` for the built simulation `sim` and its `record`.
    pub fn new(spec: &SceneSpec, sim: &Simulation, record: &Record) -> Result<Self, BuildError> {
        let c = spec.checks.clone();
        let bad = |what: String| BuildError::invalid(Near::text("checks:"), what);
        if c.every == Some(0) {
            return Err(bad(
                "checks: `every` must be ≥ 1; hint: leave it out to check at every series row"
                    .into(),
            ));
        }
        if let Some(o) = c.oscillation.on()
            && !(o.window >= 3 && o.keep.is_finite() && o.keep >= 0.0)
        {
            return Err(bad(format!(
                "checks: oscillation needs window ≥ 3 and keep ≥ 0, found window {} and keep {}",
                o.window, o.keep
            )));
        }
        if let Some(e) = c.energy_growth.on()
            && !(e.window >= 1 && e.factor.is_finite() && e.factor > 1.0)
        {
            return Err(bad(format!(
                "checks: energy_growth needs window ≥ 1 and factor > 1, found window {} and factor {}",
                e.window, e.factor
            )));
        }
        if let Some(q) = c.min_quality.on()
            && !((0.0..=1.0).contains(&q.below) && (0.0..=1.0).contains(&q.fall))
        {
            return Err(bad(format!(
                "checks: min_quality needs below and fall in [0, 1], found {} and {}",
                q.below, q.fall
            )));
        }
        if let Some(f) = c.folds.on()
            && !(f.degrees > 0.0 && f.degrees <= 180.0)
        {
            return Err(bad(format!(
                "checks: folds needs 0 < degrees ≤ 180, found {}",
                f.degrees
            )));
        }
        if let Some(v) = c.volume.on()
            && !(0.0..1.0).contains(&v.below)
        {
            return Err(bad(format!(
                "checks: volume needs 0 ≤ below < 1, found {}",
                v.below
            )));
        }
        if let Some(m) = c.mach.on()
            && !(m.warn > 0.0 && m.fail >= m.warn && m.fail.is_finite())
        {
            return Err(bad(format!(
                "checks: mach needs 0 < warn ≤ fail, found warn {} and fail {}",
                m.warn, m.fail
            )));
        }
        let (damped, inertia) = match &spec.integrator {
            Some(_) => (sim.integrator().dissipates(), sim.integrator().inertial()),
            None => (false, false),
        };
        // NOTE: walls count: their soft-sphere potential against the scene's fixed boundaries
        // is part of the energy followed ([`tracked_energy`]). A coupling exchanges energy
        // with the fluid, which the object's energy cannot follow.
        let coupled = sim.coupling().is_some();
        let energy_applies = vec![damped && !coupled; sim.objects().len()];
        let fold_limit = c.folds.on().map_or(-1.0, |f| f.degrees.to_radians().cos());
        let objects = (0..sim.objects().len())
            .map(|o| {
                let obj = &sim.objects()[o];
                let st = sim.object_state(o);
                let energy = tracked_energy(sim, o, &st.energies, inertia).unwrap_or(f64::NAN);
                let scale = obj.node_stiffness() * obj.rest.area;
                ObjectTrack {
                    energy_start: energy,
                    energy_min: energy,
                    energy_last: energy,
                    energy_floor: 1e-6 * energy.abs() + 1e-12 * scale.abs(),
                    quality_start: st.min_quality,
                    fold_cos: if c.folds.on().is_some() {
                        hinge_cosines(&obj.mesh, &obj.rest.positions)
                            .into_iter()
                            .map(|rest| rest.min(fold_limit))
                            .collect()
                    } else {
                        Vec::new()
                    },
                    has_volume_law: obj
                        .forces
                        .moduli()
                        .iter()
                        .any(|m| m.name().starts_with("volume")),
                    ..ObjectTrack::default()
                }
            })
            .collect();
        Ok(Checks {
            every: c.every.unwrap_or(record.series_every),
            series_every: record.series_every,
            vtk_every: record.vtk_every.filter(|_| record.vtk),
            spec: c,
            energy_applies,
            inertia,
            objects,
            warnings: Vec::new(),
            warned_mach: false,
            checkpoint_every: None,
            checked_at: None,
            analysis: None,
        })
    }

    /// Makes every multiple of `every` (the run's `--checkpoint-every`) a check step, so that a
    /// periodic checkpoint, written after the step's checks, holds a state they accepted.
    pub fn check_checkpoints(&mut self, every: u64) {
        self.checkpoint_every = Some(every.max(1));
    }

    /// Runs the checks on the current state unless they already ran at this step (a check
    /// step): before a checkpoint that falls off the check steps (the run's end, an
    /// interruption). On failure the caller puts the last state that passed back with
    /// [`Simulation::restore_mark`].
    pub fn check_now(&mut self, sim: &mut Simulation) -> Result<(), Unstable> {
        if self.checked_at == Some(sim.step_count()) {
            return Ok(());
        }
        self.check(sim)?;
        sim.mark();
        self.checked_at = Some(sim.step_count());
        Ok(())
    }

    /// Keeps the stability analysis made before the run (`oif run`): the energy-growth
    /// diagnosis compares dt with its prediction instead of the cheap bound, and
    /// [`Checks::diagnose`] refines every failure with it.
    pub fn set_analysis(&mut self, analysis: RunAnalysis) {
        self.analysis = Some(analysis);
    }

    /// `u`, a failure of the blow-up guard or of these checks, with the diagnosis of the
    /// analysis given to [`Checks::set_analysis`] (unchanged without one).
    pub fn diagnose(&self, u: Unstable, sim: &Simulation) -> Unstable {
        match &self.analysis {
            Some(a) => a.diagnose(u, sim.dt()),
            None => u,
        }
    }

    /// Whether step `step` is a check step: a multiple of `every` or a step that writes an
    /// output.
    pub fn is_check_step(&self, step: u64) -> bool {
        step.is_multiple_of(self.every)
            || step.is_multiple_of(self.series_every)
            || self
                .checkpoint_every
                .is_some_and(|k| step.is_multiple_of(k))
            || self.vtk_every.is_some_and(|k| step.is_multiple_of(k))
    }

    /// Warnings found so far (the Mach number above its warning limit).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Watches the step just taken: runs the checks at a check step and marks a state that
    /// passes ([`Simulation::mark`]; the error says why the run must stop, and the caller puts
    /// the last state that passed back with [`Simulation::restore_mark`]), and the oscillation
    /// detector's bookkeeping during the window before one.
    pub fn after_step(&mut self, sim: &mut Simulation) -> Result<(), Unstable> {
        let step = sim.step_count();
        if let Some(o) = self.spec.oscillation.on() {
            // Watch the `window` + 1 steps that end at the next check step.
            let to_next = (step..=step + o.window + 1)
                .position(|s| self.is_check_step(s))
                .map(|d| d as u64);
            if to_next.is_some_and(|d| d <= o.window + 1) {
                self.watch(sim);
            } else {
                for t in &mut self.objects {
                    t.watched = 0;
                    t.reversals = 0;
                }
            }
        }
        if !self.is_check_step(step) {
            return Ok(());
        }
        self.check(sim)?;
        sim.mark();
        self.checked_at = Some(step);
        Ok(())
    }

    /// One watched step of the oscillation detector.
    fn watch(&mut self, sim: &Simulation) {
        let p = sim.particles();
        for (o, t) in self.objects.iter_mut().enumerate() {
            let x = &p.positions[sim.objects()[o].range.clone()];
            if t.watched == 0 {
                t.previous.clear();
                t.previous.extend_from_slice(x);
                t.watched = 1;
                continue;
            }
            if t.watched == 1 {
                t.delta.clear();
                t.delta.resize(x.len(), Vec3::zeros());
            }
            let (mut along, mut now2, mut before2) = (0.0, 0.0, 0.0);
            for (i, xi) in x.iter().enumerate() {
                let d = xi - t.previous[i];
                along += dot(&d, &t.delta[i]);
                before2 += norm2(&t.delta[i]);
                now2 += norm2(&d);
                t.delta[i] = d;
                t.previous[i] = *xi;
            }
            let amplitude = now2.sqrt();
            if t.watched >= 2 && before2 > 0.0 && now2 > 0.0 {
                let corr = along / (before2.sqrt() * amplitude);
                if corr < REVERSAL {
                    if t.reversals == 0 {
                        t.first_amplitude = t.last_amplitude;
                    }
                    t.reversals += 1;
                } else {
                    t.reversals = 0;
                }
            }
            t.last_amplitude = amplitude;
            t.watched += 1;
        }
    }

    /// Runs every check on the current state.
    /// Runs the checks of a check step on the current state, without marking it (what the
    /// run-time prediction times, [`crate::predict`]).
    pub fn check_once(&mut self, sim: &Simulation) -> Result<(), Unstable> {
        self.check(sim)
    }

    fn check(&mut self, sim: &Simulation) -> Result<(), Unstable> {
        let step = sim.step_count();
        let fail = |object: &str, kind: UnstableKind, detail: String, hint: String| Unstable {
            step,
            object: object.to_owned(),
            fluid: false,
            detail,
            hint,
            kind,
        };
        let dt = sim.dt();
        let stable = sim.stable_dt();
        // NOTE: what each object's checks read, computed for all objects first (in parallel
        // when there are several and enough nodes): its state and its self-crossings, the
        // costly parts; the checks then run object after object, so the failure reported is
        // the first object's, as before
        let objects = sim.objects();
        let crossings_on = self.spec.self_intersection.on().is_some();
        let measure = |o: usize| {
            let obj = &objects[o];
            let crossings = crossings_on
                .then(|| self_crossings(&obj.mesh, &sim.particles().positions[obj.range.clone()]));
            (sim.object_state(o), crossings)
        };
        let measured: Vec<_> =
            if objects.len() > 1 && oif_core::parallel::worth_parallel(sim.particles().len()) {
                use rayon::prelude::*;
                (0..objects.len()).into_par_iter().map(measure).collect()
            } else {
                (0..objects.len()).map(measure).collect()
            };
        for (o, (st, crossings)) in measured.into_iter().enumerate() {
            let obj = &sim.objects()[o];
            let name = obj.name.as_str();
            if let Some(osc) = self.spec.oscillation.on() {
                let t = &self.objects[o];
                let size = obj.rest.area.sqrt();
                if t.reversals + 1 >= osc.window
                    && t.last_amplitude >= osc.keep * t.first_amplitude
                    && t.last_amplitude > 1e-12 * size
                {
                    let estimate = stable.map_or(String::new(), |s| {
                        format!(
                            " (dt = {dt:e}, the estimated stable dt is {s:e}, dt/estimate = {:.2})",
                            dt / s
                        )
                    });
                    return Err(fail(
                        name,
                        UnstableKind::DtTooLarge,
                        format!(
                            "dt too large: the nodes reversed their motion at each of the last {} steps without the displacement decaying (|Δx| {:.3e} → {:.3e}), an oscillation at the step's frequency{estimate}",
                            t.reversals + 1,
                            t.first_amplitude,
                            t.last_amplitude
                        ),
                        format!(
                            "lower dt{}; or `checks: (oscillation: off)` if this is intended",
                            stable.map_or(String::new(), |s| format!(
                                " below the estimate {s:e} (`oif check`)"
                            ))
                        ),
                    ));
                }
            }
            if let Some(g) = self.spec.energy_growth.on()
                && self.energy_applies[o]
                && let Some(energy) = tracked_energy(sim, o, &st.energies, self.inertia)
            {
                let t = &mut self.objects[o];
                if energy > t.energy_last + t.energy_floor {
                    t.rises += 1;
                } else {
                    t.rises = 0;
                }
                t.energy_last = energy;
                // NOTE: near rest the energy is small and Verlet's discretisation alone moves it
                // by more than a factor; a rise counts only beyond 1 % of the energy's scale, the
                // larger of the starting and the lowest energy's magnitudes (an external load's
                // potential takes the energy below zero, where no factor of the lowest applies)
                let scale = t.energy_start.abs().max(t.energy_min.abs());
                let grown = energy - t.energy_min > (g.factor - 1.0) * t.energy_min.max(0.0)
                    && energy - t.energy_min > t.energy_floor + 1e-2 * scale;
                if t.rises >= g.window && grown {
                    return Err(self.energy_failure(sim, o, energy, &st.energies));
                }
                let t = &mut self.objects[o];
                t.energy_min = t.energy_min.min(energy);
            }
            if let Some(q) = self.spec.min_quality.on() {
                let start = self.objects[o].quality_start;
                let limit = q.below.min(q.fall * start);
                if st.min_quality < limit {
                    return Err(fail(
                        name,
                        UnstableKind::MeshDegenerate,
                        format!(
                            "the mesh degenerated: min Q_T = {:.3e} is below {limit:.3e} (it was {start:.3e} at the start)",
                            st.min_quality
                        ),
                        degenerate_hint(dt, stable),
                    ));
                }
            }
            let x = &sim.particles().positions[obj.range.clone()];
            if self.spec.folds.on().is_some()
                && let Some((h, angle)) = folded(&obj.mesh, x, &self.objects[o].fold_cos)
            {
                let hg = obj.mesh.hinges()[h];
                return Err(fail(
                    name,
                    UnstableKind::MeshDegenerate,
                    format!(
                        "the mesh folded: hinge {h} (edge {}–{}) has its triangles' normals {angle:.1}° apart",
                        hg.a, hg.b
                    ),
                    degenerate_hint(dt, stable),
                ));
            }
            if let (Some(s), Some((n, first))) = (self.spec.self_intersection.on(), crossings)
                && n > s.max_crossings
            {
                let (e, tri) = first.unwrap_or_default();
                let edge = obj.mesh.edges()[e];
                return Err(fail(
                    name,
                    UnstableKind::MeshDegenerate,
                    format!(
                        "the surface crosses itself: {n} edge–triangle crossings (the first: edge {}–{} through triangle {tri})",
                        edge.a, edge.b
                    ),
                    degenerate_hint(dt, stable),
                ));
            }
            if let (Some(v), Some(v0)) = (self.spec.volume.on(), obj.rest.volume) {
                let has_law = self.objects[o].has_volume_law;
                if st.volume <= 0.0 || (has_law && st.volume < v.below * v0) {
                    return Err(fail(
                        name,
                        UnstableKind::MeshDegenerate,
                        if st.volume <= 0.0 {
                            format!(
                                "the volume is {:.4e} ≤ 0: the object turned inside out (rest volume {v0:.4e})",
                                st.volume
                            )
                        } else {
                            format!(
                                "the volume vanished: {:.4e} is {:.0} % of the rest volume {v0:.4e}, below {:.0} %",
                                st.volume,
                                100.0 * st.volume / v0,
                                100.0 * v.below
                            )
                        },
                        degenerate_hint(dt, stable),
                    ));
                }
            }
        }
        if let Some(f) = sim.fluid() {
            let fluid_fail = |kind: UnstableKind, detail: String, hint: &str| Unstable {
                step,
                object: "fluid".into(),
                fluid: true,
                detail,
                hint: hint.into(),
                kind,
            };
            const HINT: &str = "lower the body force, the wall speeds or the initial velocity, or raise tau (the lattice speed is |u|·tau/agrid)";
            let density = f.lattice.density_field();
            if let Some((i, rho)) = density
                .iter()
                .enumerate()
                .find(|(_, r)| !(r.is_finite() && **r > 0.0))
            {
                let [nx, ny, _] = f.lattice.grid();
                return Err(fluid_fail(
                    UnstableKind::BlowUp,
                    format!(
                        "node ({}, {}, {}) has density {rho:e}, found by the run checks before writing this step's outputs",
                        i % nx,
                        (i / nx) % ny,
                        i / (nx * ny)
                    ),
                    HINT,
                ));
            }
            let Some(m) = self.spec.mach.on() else {
                return Ok(());
            };
            let p = f.lattice.params();
            let u_lb = f.lattice.max_velocity() * p.tau / p.agrid;
            let mach = u_lb * 3f64.sqrt();
            if mach.is_nan() || mach > m.fail {
                return Err(fluid_fail(
                    UnstableKind::FlowTooFast,
                    format!(
                        "the flow is too fast: the largest speed is {u_lb:.3} lattice units, Mach {mach:.3} (c_s = 1/√3), above the limit {}",
                        m.fail
                    ),
                    HINT,
                ));
            }
            if mach > m.warn && !self.warned_mach {
                self.warned_mach = true;
                self.warnings.push(format!(
                    "step {step}: the fluid reached Mach {mach:.3} ({u_lb:.3} lattice units), above {}: compressibility errors grow as Mach²",
                    m.warn
                ));
            }
        }
        Ok(())
    }

    /// The diagnosis of a rising energy of object `o`.
    fn energy_failure(
        &self,
        sim: &Simulation,
        o: usize,
        energy: f64,
        energies: &[(&'static str, f64)],
    ) -> Unstable {
        let t = &self.objects[o];
        let dt = sim.dt();
        // The analysis's prediction when `oif run` made one, else the cheap bound.
        let stable = self
            .analysis
            .as_ref()
            .and_then(|a| a.object(&sim.objects()[o].name))
            .and_then(|v| v.dt)
            .or_else(|| sim.stable_dt());
        let names: Vec<&str> = energies.iter().map(|(n, _)| *n).collect();
        // The laws that do not claim to be conservative (`Law::conservative`: neither a
        // gradient of their energy nor purely dissipative; MODEL.md §2).
        let odd: Vec<&str> = sim.objects()[o]
            .forces
            .moduli()
            .iter()
            .filter(|m| !m.conservative())
            .map(|m| m.name())
            .collect();
        let grew = format!(
            "the energy rose from {:.3e} (lowest {:.3e}) to {energy:.3e} under damping with nothing driving the object",
            t.energy_start, t.energy_min
        );
        let well_below = stable.is_none_or(|s| dt < 0.5 * s);
        // NOTE: a damped set of conservative laws cannot gain energy by itself: its rise is
        // the time step's (a state along the run stiffer than the estimate saw), never the
        // laws' instability.
        let (kind, detail, hint) = if well_below && !odd.is_empty() {
            let why = format!(
                "the non-conservative laws {} are not gradients of an energy: their stiffness is not symmetric and a damped system can diverge or flutter",
                odd.join(", ")
            );
            (
                UnstableKind::LawsUnstable,
                format!(
                    "these laws are unstable here: {grew}, at dt = {dt:e}{}; lowering dt will not help; {why} (moduli present: {})",
                    stable.map_or(String::new(), |s| format!(
                        ", well below the estimated stable dt {s:e}"
                    )),
                    names.join(", ")
                ),
                "replace a non-conservative law by an energy-based one where there is one (volume_uniform instead of volume_proportional), or drop a global area law (docs/STABILITY.md)".to_owned(),
            )
        } else {
            (
                UnstableKind::EnergyGrowth,
                format!(
                    "{grew}, at dt = {dt:e}, {} the estimated stable dt {:e} (moduli present: {}{})",
                    if well_below { "below" } else { "near or above" },
                    stable.unwrap_or(f64::NAN),
                    names.join(", "),
                    if odd.is_empty() {
                        "; all conservative, so the laws cannot feed the energy: a state along the run is stiffer than the estimate"
                    } else {
                        ""
                    }
                ),
                "lower dt first; if the energy still grows well below the estimate, the laws are unstable here".to_owned(),
            )
        };
        Unstable {
            step: sim.step_count(),
            object: sim.objects()[o].name.clone(),
            fluid: false,
            detail,
            hint,
            kind,
        }
    }
}

// NOTE: plain products, not `oif_core::geometry`'s fused multiply-adds: the checks need no
// lane-for-lane bits, and without the FMA target feature `mul_add` is a library call.
fn dot(u: &Vec3, v: &Vec3) -> f64 {
    u.x * v.x + u.y * v.y + u.z * v.z
}

fn norm2(u: &Vec3) -> f64 {
    dot(u, u)
}

fn norm(u: &Vec3) -> f64 {
    norm2(u).sqrt()
}

fn cross(u: &Vec3, v: &Vec3) -> Vec3 {
    Vec3::new(
        u.y * v.z - u.z * v.y,
        u.z * v.x - u.x * v.z,
        u.x * v.y - u.y * v.x,
    )
}

fn double_area(a: &Vec3, b: &Vec3, c: &Vec3) -> Vec3 {
    cross(&(b - a), &(c - a))
}

/// The hint of a degenerate mesh.
fn degenerate_hint(dt: f64, stable: Option<f64>) -> String {
    let dt_part = match stable {
        Some(s) if dt > s => {
            format!("dt = {dt:e} is above the estimated stable dt {s:e}: lower it first; ")
        }
        _ => String::new(),
    };
    format!(
        "{dt_part}the deformation is too large for this mesh and these moduli: start closer to the rest shape, stiffen the area and volume laws or refine the mesh; or turn the check off in `checks`"
    )
}

/// The energy the energy check follows for object `o`: its laws' `energies`, its walls'
/// (the soft-sphere potential of its nodes against the scene's boundaries, which do not move)
/// and, with `inertia`, the kinetic energy. `None` when the walls' energy is not finite (a node
/// at or behind a wall's singularity, which the blow-up guard reports).
fn tracked_energy(
    sim: &Simulation,
    o: usize,
    energies: &[(&'static str, f64)],
    inertia: bool,
) -> Option<f64> {
    let obj = &sim.objects()[o];
    let walls = match &obj.walls {
        Some(w) => w
            .energy(
                &sim.particles().positions[obj.range.clone()],
                sim.boundaries(),
            )
            .ok()
            .filter(|e| e.is_finite())?,
        None => 0.0,
    };
    Some(
        energies.iter().map(|(_, e)| e).sum::<f64>()
            + walls
            + if inertia { kinetic(sim, o) } else { 0.0 },
    )
}

/// ½ m Σ |v|² of object `o`.
fn kinetic(sim: &Simulation, o: usize) -> f64 {
    let obj = &sim.objects()[o];
    let v = &sim.particles().velocities[obj.range.clone()];
    0.5 * obj.mass * v.iter().map(norm2).sum::<f64>()
}

/// The cosine of the angle between the normals of each hinge's triangles.
fn hinge_cosines(mesh: &Mesh, x: &[Vec3]) -> Vec<f64> {
    mesh.hinges()
        .iter()
        .map(|h| hinge_cosine(&x[h.a], &x[h.b], &x[h.c], &x[h.d]))
        .collect()
}

fn hinge_cosine(a: &Vec3, b: &Vec3, c: &Vec3, d: &Vec3) -> f64 {
    let n1 = double_area(a, b, c);
    let n2 = double_area(b, a, d);
    let l = norm(&n1) * norm(&n2);
    if l > 0.0 { dot(&n1, &n2) / l } else { 1.0 }
}

/// The first hinge whose normals' angle exceeds its limit (`limits` as cosines), with the
/// angle in degrees.
fn folded(mesh: &Mesh, x: &[Vec3], limits: &[f64]) -> Option<(usize, f64)> {
    mesh.hinges()
        .iter()
        .zip(limits)
        .enumerate()
        .find_map(|(j, (h, lim))| {
            let c = hinge_cosine(&x[h.a], &x[h.b], &x[h.c], &x[h.d]);
            // NOTE: a small margin keeps a hinge at its rest angle from failing by round-off.
            (c < lim - 1e-9).then(|| (j, c.clamp(-1.0, 1.0).acos().to_degrees()))
        })
}

/// How many edges of the mesh cross one of its triangles (pairs sharing a node excluded),
/// and the first crossing as (edge, triangle). Triangles are binned into a uniform grid of
/// cells about one mean edge long; each edge meets the triangles of the cells its bounding
/// box overlaps.
pub fn self_crossings(mesh: &Mesh, x: &[Vec3]) -> (u64, Option<(usize, usize)>) {
    let tris = mesh.triangles();
    let edges = mesh.edges();
    if tris.is_empty() || edges.is_empty() {
        return (0, None);
    }
    let (lo, hi) = x.iter().fold(
        (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    let mean_edge =
        edges.iter().map(|e| (x[e.b] - x[e.a]).norm()).sum::<f64>() / edges.len() as f64;
    let extent = hi - lo;
    // NOTE: at most about 8 cells per triangle, whatever the shape's aspect.
    let mut h = mean_edge.max(1e-300);
    let cells_for = |h: f64| {
        let n = extent.map(|e| (e / h).floor() as usize + 1);
        (n, n.x.saturating_mul(n.y).saturating_mul(n.z))
    };
    while cells_for(h).1 > 8 * tris.len() + 64 {
        h *= 1.5;
    }
    let (n, total) = cells_for(h);
    let cell = |p: &Vec3| -> [usize; 3] {
        let c = (p - lo) / h;
        [
            (c.x as usize).min(n.x - 1),
            (c.y as usize).min(n.y - 1),
            (c.z as usize).min(n.z - 1),
        ]
    };
    let boxes = |pts: &[&Vec3]| {
        let (mut a, mut b) = (cell(pts[0]), cell(pts[0]));
        for p in &pts[1..] {
            let c = cell(p);
            for k in 0..3 {
                a[k] = a[k].min(c[k]);
                b[k] = b[k].max(c[k]);
            }
        }
        (a, b)
    };
    let each_cell = |(a, b): ([usize; 3], [usize; 3]), f: &mut dyn FnMut(usize)| {
        for k in a[2]..=b[2] {
            for j in a[1]..=b[1] {
                for i in a[0]..=b[0] {
                    f(i + n.x * (j + n.y * k));
                }
            }
        }
    };
    // Compressed rows: the triangles of each cell, in triangle order.
    let mut start = vec![0usize; total + 1];
    for t in tris {
        let [a, b, c] = t.0;
        each_cell(boxes(&[&x[a], &x[b], &x[c]]), &mut |id| start[id + 1] += 1);
    }
    for i in 0..total {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut members = vec![0usize; start[total]];
    for (ti, t) in tris.iter().enumerate() {
        let [a, b, c] = t.0;
        each_cell(boxes(&[&x[a], &x[b], &x[c]]), &mut |id| {
            members[fill[id]] = ti;
            fill[id] += 1;
        });
    }
    let mut seen = vec![usize::MAX; tris.len()];
    let mut count = 0;
    let mut first = None;
    for (ei, e) in edges.iter().enumerate() {
        let (p, q) = (&x[e.a], &x[e.b]);
        each_cell(boxes(&[p, q]), &mut |id| {
            for &ti in &members[start[id]..start[id + 1]] {
                if seen[ti] == ei {
                    continue;
                }
                seen[ti] = ei;
                let [a, b, c] = tris[ti].0;
                if [a, b, c].contains(&e.a) || [a, b, c].contains(&e.b) {
                    continue;
                }
                if segment_crosses(p, q, &x[a], &x[b], &x[c]) {
                    count += 1;
                    first.get_or_insert((ei, ti));
                }
            }
        });
    }
    (count, first)
}

/// Whether the segment p–q passes through the interior of triangle a b c.
fn segment_crosses(p: &Vec3, q: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> bool {
    let n = double_area(a, b, c);
    let dp = dot(&n, &(p - a));
    let dq = dot(&n, &(q - a));
    if dp * dq >= 0.0 {
        return false;
    }
    let s = dp / (dp - dq);
    let y = p + (q - p) * s;
    let side = |u: &Vec3, v: &Vec3| dot(&n, &cross(&(v - u), &(y - u)));
    side(a, b) > 0.0 && side(b, c) > 0.0 && side(c, a) > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segment_through_a_triangle_crosses_and_one_beside_it_does_not() {
        let (a, b, c) = (
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        );
        let through = (Vec3::new(0.2, 0.2, -1.0), Vec3::new(0.2, 0.2, 1.0));
        let beside = (Vec3::new(0.8, 0.8, -1.0), Vec3::new(0.8, 0.8, 1.0));
        let above = (Vec3::new(0.2, 0.2, 0.5), Vec3::new(0.2, 0.2, 1.0));
        assert!(segment_crosses(&through.0, &through.1, &a, &b, &c));
        assert!(!segment_crosses(&beside.0, &beside.1, &a, &b, &c));
        assert!(!segment_crosses(&above.0, &above.1, &a, &b, &c));
    }

    #[test]
    fn a_sphere_does_not_cross_itself_and_a_flattened_one_pushed_through_does() {
        let (p, t) = oif_core::shapes::icosphere(2);
        let (mesh, _) = Mesh::new(&p, &t, oif_core::Surface::Closed).unwrap();
        assert_eq!(self_crossings(&mesh, &p).0, 0);
        // Push the top cap through the bottom one.
        let pushed: Vec<Vec3> = p
            .iter()
            .map(|v| {
                if v.z > 0.3 {
                    Vec3::new(v.x, v.y, -v.z - 0.5)
                } else {
                    *v
                }
            })
            .collect();
        assert!(self_crossings(&mesh, &pushed).0 > 0);
    }
}
