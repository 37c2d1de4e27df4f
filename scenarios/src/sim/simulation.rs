//! The simulation: the one owner of the state (particles, objects, integrator, fluid, step,
//! time), and the step loop that runs a [`Plan`].
//!
//! A step runs the plan's stages in order, one arm per [`Stage`] and, for a whole effect, one
//! arm per [`EffectKind`]: the integrator's first half (drift) moves particles with the
//! current forces; the blow-up guard checks the move; forces are zeroed; each object's
//! reductions are computed exactly as its moduli declared; each step of its [`ForceSet`] adds
//! forces (one shared pass per element kind, then the moduli that are not element-wise); the
//! integrator's second half (kick) finishes the step; the fluid collides and streams when due.
//! Each effect runs inside a `tracing` span named after it.
//!
//! The dynamic state is saved and restored as one [`Snapshot`]: the blow-up guard keeps a
//! record of the last good step and restores it when a step fails. With a fluid the simulation
//! holds one copy of the lattice (the anchor, [`SNAPSHOT_EVERY`]) from which the guard's states
//! and the marked state of the run checks ([`Simulation::mark`]) are replayed.

use crate::error::{BuildError, MEMBRANE_HINT, Near, SceneError, Unstable, UnstableKind};
use crate::fluid::{FluidState, SavedFluid};
use crate::plan::{CouplingHalf, EffectKind, Plan, Stage};
use oif_core::interaction::{Interaction, InteractionNodes};
use oif_core::{ForceContext, Needs, ObjectQuantities, Particles, Vec3, geometry};
use oif_integrators::coupling::{Coupling, Nodes};
use oif_integrators::lb::PeriodicShape;
use oif_integrators::{Integrator, IntegratorState};
use std::time::Instant;

mod objects;
pub use crate::build::parts::{Object, Parts};
pub use objects::{ALONGSIDE_LB_MIN_NODES, ALONGSIDE_MIN_NODES, PARALLEL_MIN_OBJECT_NODES};

/// Observable facts about one object at the current step.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectState {
    /// Node centroid.
    pub centroid: Vec3,
    /// Mean node velocity (the centroid's velocity).
    pub velocity: Vec3,
    /// Extent along x, y and z: the largest minus the smallest node coordinate.
    pub extent: Vec3,
    /// Total area.
    pub area: f64,
    /// Signed volume (open surfaces: the signed volume term sum, not meaningful).
    pub volume: f64,
    /// Relative area error (A − A₀)/A₀ against the rest shape.
    pub area_error: f64,
    /// Relative volume error (V − V₀)/V₀ against the rest shape; `None` for an open surface.
    pub volume_error: Option<f64>,
    /// Mean triangle quality Q_T.
    pub mean_quality: f64,
    /// Smallest Q_T.
    pub min_quality: f64,
    /// Mean |distance of nodes to the rest-radius sphere about the centroid|, for spheres.
    pub mean_sphere_distance: Option<f64>,
    /// Energy per modulus, in scene order.
    pub energies: Vec<(&'static str, f64)>,
    /// Largest node force.
    pub max_force: f64,
}

/// The first of `boundaries` that `x` lies inside, with its (negative) signed distance.
fn inside(boundaries: &[PeriodicShape], x: &Vec3) -> Option<(usize, f64)> {
    // NOTE: the scene's boundaries share one box, so `x` is wrapped once for all of them.
    let w = boundaries.first()?.wrap(x);
    boundaries
        .iter()
        .enumerate()
        .map(|(b, s)| {
            debug_assert!(s.same_box(&boundaries[0]));
            (b, s.distance_and_normal_wrapped(&w).0)
        })
        .find(|&(_, d)| d < 0.0)
}

/// What to try when a node reaches or enters a boundary.
const WALLS_HINT: &str = "keep the nodes off the boundaries: give the object `walls: soft_sphere(a: .., n: .., cutoff: ..)` or a stronger one (larger `a` or `cutoff`), lower the time step or the driving force, or start the object farther from the walls";

/// What to try when two objects' nodes meet.
const CONTACT_HINT: &str = "keep the objects apart: a stronger contact interaction (larger `a` or `cutoff`), a lower time step or driving force, or objects placed farther apart at the start";

/// LB steps between two refreshes of the simulation's one copy of the lattice, the *anchor*
/// that every "go back to a good state" of a run replays from.
///
/// NOTE: copying the populations every step costs about a fifth of an LB step (measured with
/// callgrind: +21 % instructions for `oif run lb/taylor-green`, +23 % for `lb/poiseuille-duct`,
/// +22 % for `lb/couette`), and every copy kept is a whole lattice of memory. So a fluid scene
/// holds the array and one copy: the anchor, an exact [`Snapshot`] refreshed at most every
/// `SNAPSHOT_EVERY` LB steps. The three states a run may go back to — the blow-up guard's
/// state before the failing step, its state from before the previous LB step (what a fluid
/// failure restores) and the run checks' last passed state ([`Simulation::mark`]) — are light
/// records (particles, integrator, step, time, LB steps, no lattice); restoring one puts the
/// anchor back and replays the steps from it, which gives exactly that state because a step
/// is deterministic. While no planned effect writes into the fluid ([`Plan::writes_into_fluid`])
/// the replay runs only the LB steps (the fluid's future depends on its own state alone);
/// otherwise it runs the whole steps of the plan. The anchor never moves past the mark, and it
/// is refreshed only at a state whose densities are all positive and finite (the lattice finds
/// a bad density one LB step late, so a state that has not been read by an LB step could hold
/// one; a checked one cannot make the next LB step fail). A snapshot taken with
/// [`Simulation::snapshot`] or [`Simulation::save`] always holds an exact copy.
pub const SNAPSHOT_EVERY: u64 = 32;

/// The whole dynamic state of a simulation at one step: particle positions, velocities and
/// forces, the integrator's state (the Langevin random stream), the fluid's state, the step
/// and the time. [`Simulation::restore`] of a snapshot continues with the same bits as the run
/// that saved it. Derived data (object reductions) is recomputed on restore; what does not
/// change during a run (meshes, masses, pins, the plan) is not saved.
#[derive(Debug, Default)]
pub struct Snapshot {
    // NOTE: crate-visible for `checkpoint`, which writes and reads them as its binary format;
    // only `Simulation::restore` puts them into a simulation.
    pub(crate) step: u64,
    pub(crate) time: f64,
    pub(crate) positions: Vec<Vec3>,
    pub(crate) velocities: Vec<Vec3>,
    pub(crate) forces: Vec<Vec3>,
    /// The held forces of multi-rate stepping (empty when the forces are evaluated at every
    /// step).
    pub(crate) held: Vec<Vec3>,
    pub(crate) integrator: IntegratorState,
    pub(crate) fluid: SavedFluid,
    /// LB steps of the state this snapshot stands for. An exact snapshot's `fluid` holds the
    /// lattice at those steps; a light record of the simulation's own (no `fluid` copy) is
    /// restored from the anchor by replay ([`SNAPSHOT_EVERY`]).
    pub(crate) lb_steps: u64,
}

impl Snapshot {
    /// The step it was taken at.
    pub fn step(&self) -> u64 {
        self.step
    }

    /// The time it was taken at.
    pub fn time(&self) -> f64 {
        self.time
    }
}

/// The dynamic state and what it is made of.
#[derive(Debug)]
struct State {
    particles: Particles,
    objects: Vec<Object>,
    integrator: Box<dyn Integrator>,
    dt: f64,
    step: u64,
    time: f64,
    fluid: Option<FluidState>,
    coupling: Option<Box<dyn Coupling>>,
    /// The interactions between objects, in scene order.
    interactions: Vec<Box<dyn Interaction>>,
    /// Per interaction: whether it runs (a scene's `protocol` switches them off and on).
    interaction_on: Vec<bool>,
    /// The object of each particle, for the interactions.
    owner: Vec<u32>,
    /// The scene's boundaries: what the walls repel from and what no node may enter.
    boundaries: Vec<PeriodicShape>,
    /// With multi-rate stepping, the forces of the last evaluation, one per particle, which
    /// the steps in between apply ([`Stage::Held`]); empty otherwise.
    held: Vec<Vec3>,
}

/// The simulation of a built scene's `parts` from `src`: assembled, with the forces of the
/// initial configuration computed. A configuration that cannot run is the scene error placed
/// at its object's name in `src`.
pub fn simulate(parts: Parts, src: &crate::scene::SceneSource) -> Result<Simulation, SceneError> {
    Simulation::new(parts).map_err(|u: Unstable| {
        BuildError::caused(
            Near::text(format!("\"{}\"", u.object)),
            format!("the initial configuration cannot run: {}", u.detail),
            u,
        )
        .into_scene_error(&src.file, &src.text)
    })
}

/// Seconds and runs per effect, in plan order.
#[derive(Debug)]
struct Timing {
    seconds: Vec<f64>,
    runs: Vec<u64>,
}

/// State plus plan.
#[derive(Debug)]
pub struct Simulation {
    state: State,
    plan: Plan,
    timing: Timing,
    /// The totals set on loads by hand ([`Simulation::set_load_total`]): (load, total).
    loads_set: Vec<(usize, Vec3)>,
    /// The one exact copy of the state with the lattice, while a fluid exists and
    /// `anchor_valid`: what every restore of a light record replays from ([`SNAPSHOT_EVERY`]).
    /// Its step is at or before that of every light record that may be restored.
    anchor: Snapshot,
    /// Whether `anchor` holds a state of this run's history (false after set-up and a change
    /// through [`Simulation::fluid_mut`]: the next step takes one).
    anchor_valid: bool,
    /// The blow-up guard's light record of the state before the step being taken.
    last_good: Snapshot,
    /// The light record from before the last step in which the fluid advanced, while
    /// `before_fluid_valid`: what a fluid failure restores.
    ///
    /// NOTE: the lattice finds a non-positive density or a NaN while it streams the
    /// populations in, so an LB step reports the bad state that the previous LB step made;
    /// the state before the current step already holds it. A fluid failure therefore goes back
    /// to before the previous LB step, which the failing step's read has checked.
    before_fluid: Snapshot,
    /// Whether `before_fluid` holds the state before the last fluid step of this run.
    before_fluid_valid: bool,
    /// Whether `last_good` holds the state before the last step taken (false after set-up, a
    /// restore or a change through [`Simulation::fluid_mut`]).
    last_good_is_previous: bool,
    /// The marked state ([`Simulation::mark`], the run checks' last passed state) as a light
    /// record; the anchor is not refreshed past it.
    mark: Option<Snapshot>,
    /// Whether the mark is to be taken again at the next step (after a change through
    /// [`Simulation::fluid_mut`], which makes the old one unreachable).
    mark_at_next_step: bool,
    /// Whether a replay runs whole steps (the plan writes into the fluid) or the LB steps
    /// alone.
    replay_whole_steps: bool,
    /// Whether a step has enough parallel work to run on a rayon worker ([`Simulation::step`]).
    worth_a_worker: bool,
    /// The stages of a step that run in parallel over objects, when there are enough objects
    /// ([`objects`]).
    objects_block: Option<objects::ObjectBlock>,
    /// Wall seconds spent in the parallel regions over objects (their effects' own seconds
    /// add up the time of every thread).
    objects_wall_seconds: f64,
    /// The coupling's drag when it runs alongside the objects (`objects` module docs); scratch.
    alongside_forces: Vec<Vec3>,
}

impl Simulation {
    /// Assembles a simulation from its parts with the plan of its objects, integrator, fluid,
    /// coupling and interactions ([`Plan::new`]) and computes the forces of the initial
    /// configuration.
    pub fn new(parts: Parts) -> Result<Self, Unstable> {
        let Parts {
            particles,
            objects,
            integrator,
            dt,
            fluid,
            coupling,
            interactions,
            boundaries,
            forces_every,
        } = parts;
        let plan = Plan::new(
            &objects,
            integrator.name(),
            fluid.as_ref(),
            coupling.as_deref(),
            &interactions,
            forces_every,
        );
        let held = if plan.forces_every() > 1 {
            vec![Vec3::zeros(); particles.len()]
        } else {
            Vec::new()
        };
        let mut owner = vec![0u32; particles.len()];
        for (o, obj) in objects.iter().enumerate() {
            owner[obj.range.clone()].fill(o as u32);
        }
        let n = plan.effects().len();
        // Element passes go parallel from `PARALLEL_MIN_ITEMS` elements of a kind (edges are
        // the most numerous); the lattice from a few 10⁴ cells.
        let worth_a_worker = objects
            .iter()
            .any(|o| o.mesh.edges().len() >= oif_core::parallel::PARALLEL_MIN_ITEMS)
            || fluid
                .as_ref()
                .is_some_and(|f| f.lattice.grid().iter().product::<usize>() >= 1 << 15);
        let objects_block = objects::ObjectBlock::plan(&plan, &objects, coupling.as_deref());
        let worth_a_worker = worth_a_worker || objects_block.is_some();
        let replay_whole_steps = plan.writes_into_fluid();
        let mut sim = Simulation {
            state: State {
                particles,
                objects,
                integrator,
                dt,
                step: 0,
                time: 0.0,
                fluid,
                coupling,
                interaction_on: vec![true; interactions.len()],
                interactions,
                owner,
                boundaries,
                held,
            },
            plan,
            timing: Timing {
                seconds: vec![0.0; n],
                runs: vec![0; n],
            },
            loads_set: Vec::new(),
            anchor: Snapshot::default(),
            anchor_valid: false,
            last_good: Snapshot::default(),
            before_fluid: Snapshot::default(),
            before_fluid_valid: false,
            last_good_is_previous: false,
            mark: None,
            mark_at_next_step: false,
            replay_whole_steps,
            worth_a_worker,
            objects_block,
            objects_wall_seconds: 0.0,
            alongside_forces: Vec::new(),
        };
        sim.fluid_parallel_from();
        for obj in &sim.state.objects {
            let boundaries = sim.state.boundaries_of(obj);
            for (local, i) in obj.range.clone().enumerate() {
                let x = sim.state.particles.positions[i];
                if let Some((b, _)) = inside(boundaries, &x) {
                    return Err(Unstable {
                        step: 0,
                        object: obj.name.clone(),
                        fluid: false,
                        detail: format!(
                            "node {local} at ({:.4}, {:.4}, {:.4}) starts inside boundary {b}",
                            x.x, x.y, x.z
                        ),
                        hint: WALLS_HINT.into(),
                        kind: UnstableKind::BlowUp,
                    });
                }
            }
        }
        sim.setup_again()?;
        Ok(sim)
    }

    /// Computes the forces of the initial configuration (again, after a change of parameters
    /// by hand before the first step: a `protocol`'s values at t = 0), so that the first step
    /// starts from the forces the scene has. Only before the first step.
    pub fn setup_again(&mut self) -> Result<(), Unstable> {
        assert_eq!(self.state.step, 0, "the set-up is that of the first step");
        for &stage in self.plan.setup() {
            run_stage(
                stage,
                &self.plan,
                &mut self.state,
                &mut self.timing,
                &self.last_good,
            )?;
        }
        Ok(())
    }

    /// The plan.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Seconds spent in each effect, in plan order.
    pub fn effect_seconds(&self) -> &[f64] {
        &self.timing.seconds
    }

    /// How many times each effect ran, in plan order (the force effects also run once at
    /// set-up, for the initial forces).
    pub fn effect_runs(&self) -> &[u64] {
        &self.timing.runs
    }

    /// All particles.
    pub fn particles(&self) -> &Particles {
        &self.state.particles
    }

    /// All objects.
    pub fn objects(&self) -> &[Object] {
        &self.state.objects
    }

    /// The integrator.
    pub fn integrator(&self) -> &dyn Integrator {
        &*self.state.integrator
    }

    /// The time step.
    pub fn dt(&self) -> f64 {
        self.state.dt
    }

    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.state.step
    }

    /// Time reached.
    pub fn time(&self) -> f64 {
        self.state.time
    }

    /// The lattice-Boltzmann fluid, if the scene has one.
    pub fn fluid(&self) -> Option<&FluidState> {
        self.state.fluid.as_ref()
    }

    /// The coupling between the objects and the fluid, if the scene has one.
    pub fn coupling(&self) -> Option<&dyn Coupling> {
        self.state.coupling.as_deref()
    }

    /// The interactions between objects, in scene order.
    pub fn interactions(&self) -> &[Box<dyn Interaction>] {
        &self.state.interactions
    }

    /// Switches interaction `index` (scene order) on or off from the next step (a scene's
    /// `protocol`); an interaction switched off adds no force and is not timed.
    pub fn set_interaction_on(&mut self, index: usize, on: bool) {
        if self.state.interaction_on[index] != on {
            self.changed_by_hand();
            self.state.interaction_on[index] = on;
        }
    }

    /// Sets the fluid's body force density from the next step (a scene's `protocol`); a value
    /// equal to the current one changes nothing, another is a change of the fluid as through
    /// [`Simulation::fluid_mut`]. `false` without a fluid.
    pub fn set_body_force_density(&mut self, f: Vec3) -> bool {
        match self.state.fluid.as_ref() {
            None => false,
            Some(fl) if fl.lattice.params().body_force_density == f => true,
            Some(_) => {
                if let Some(fl) = self.fluid_mut() {
                    fl.lattice.set_body_force_density(f);
                }
                true
            }
        }
    }

    /// Sets the total force of load `load` (its index in the scene's `loads`) from the next
    /// evaluation of the forces (a scene's `protocol`). An error when no object has that
    /// load, or the law refuses the value.
    pub fn set_load_total(&mut self, load: usize, total: Vec3) -> Result<(), String> {
        if self.loads_set.iter().any(|&(k, t)| k == load && t == total) {
            return Ok(());
        }
        let Some(obj) = self
            .state
            .objects
            .iter_mut()
            .find(|o| o.loads.iter().any(|(k, _)| *k == load))
        else {
            return Err(format!("no object has loads[{load}]"));
        };
        let law = obj.loads.iter().find(|(k, _)| *k == load).map(|&(_, l)| l);
        let Some(oif_core::engine::Law::Object(m)) = law.map(|l| &mut obj.forces.moduli_mut()[l])
        else {
            return Err(format!("loads[{load}] is not a whole-object law"));
        };
        match m.set_parameter("total", &[total.x, total.y, total.z]) {
            Ok(true) => {}
            Ok(false) => return Err(format!("loads[{load}] has no `total`")),
            Err(e) => return Err(format!("loads[{load}] (object `{}`): {e}", obj.name)),
        }
        // NOTE: a replay of whole steps from an older record would apply the new total to
        // steps taken with the old one
        self.changed_by_hand();
        self.loads_set.retain(|&(k, _)| k != load);
        self.loads_set.push((load, total));
        Ok(())
    }

    /// The energy of each interaction at the current positions, in scene order. An interaction
    /// that cannot be evaluated there (the step after it would fail) reports NaN.
    pub fn interaction_energies(&self) -> Vec<(&'static str, f64)> {
        let nodes = InteractionNodes {
            positions: &self.state.particles.positions,
            owner: &self.state.owner,
        };
        self.state
            .interactions
            .iter()
            .map(|i| (i.name(), i.energy(nodes).unwrap_or(f64::NAN)))
            .collect()
    }

    /// The scene's boundaries, seen through the periodic box (their distances at a position
    /// modulo the box, `oif_integrators::lb::periodic`).
    pub fn boundaries(&self) -> &[PeriodicShape] {
        &self.state.boundaries
    }

    /// The fluid, to drive by hand (what a coupling will hold: `&mut *fluid.lattice` is a
    /// `&mut dyn Fluid`). Changes made through it are part of the state from then on: the
    /// anchor is dropped, so that the next step copies the changed lattice instead of replaying
    /// from an older copy that lacks the change, and a mark moves to the changed state.
    pub fn fluid_mut(&mut self) -> Option<&mut FluidState> {
        self.changed_by_hand();
        self.state.fluid.as_mut()
    }

    /// What a change of the state or its parameters by hand requires: the records that
    /// restores replay from predate it, so the anchor is dropped (the next step copies the
    /// changed state) and a mark moves to the changed state at the next step.
    fn changed_by_hand(&mut self) {
        self.anchor_valid = false;
        self.before_fluid_valid = false;
        self.last_good_is_previous = false;
        if self.mark.take().is_some() {
            self.mark_at_next_step = true;
        }
    }

    /// The fluid and the coupling, mutably, for an analysis that drives them by hand
    /// ([`crate::stability::hold`]); as with [`Simulation::fluid_mut`], the saved records are
    /// dropped, and the caller puts the state back with [`Simulation::restore`].
    pub(crate) fn fluid_and_coupling_mut(
        &mut self,
    ) -> Option<(&mut FluidState, &mut dyn Coupling)> {
        self.fluid_mut()?;
        match (
            self.state.fluid.as_mut(),
            self.state.coupling.as_deref_mut(),
        ) {
            (Some(f), Some(c)) => Some((f, c)),
            _ => None,
        }
    }

    /// The current state in a new snapshot.
    pub fn snapshot(&self) -> Snapshot {
        let mut s = Snapshot::default();
        self.save(&mut s);
        s
    }

    /// Saves the current state into `into`, reusing its buffers.
    pub fn save(&self, into: &mut Snapshot) {
        self.state.save(into, true);
    }

    /// Puts the state back to `from` (a snapshot of this simulation), so that the next steps
    /// give the same bits as they did after it was taken. A mark moves to the restored state.
    pub fn restore(&mut self, from: &Snapshot) {
        self.state.restore_exact(from);
        // The anchor may belong to the abandoned future: the restored state is the new one.
        if self.state.fluid.is_some() {
            self.state.save(&mut self.anchor, true);
            self.anchor_valid = true;
        }
        if self.mark.is_some() || self.mark_at_next_step {
            let mut m = self.mark.take().unwrap_or_default();
            self.state.save(&mut m, false);
            self.mark = Some(m);
            self.mark_at_next_step = false;
        }
        self.before_fluid_valid = false;
        self.last_good_is_previous = false;
    }

    /// Marks the current state as the one to go back to with [`Simulation::restore_mark`]
    /// (the run checks mark each state that passed them). The mark costs a copy of the
    /// particles, not of the lattice: the anchor is kept at or before it and the restore
    /// replays ([`SNAPSHOT_EVERY`]).
    pub fn mark(&mut self) {
        let mut m = self.mark.take().unwrap_or_default();
        self.state.save(&mut m, false);
        self.mark = Some(m);
        self.mark_at_next_step = false;
    }

    /// The step of the simulation's one copy of the lattice, which restores replay from
    /// ([`SNAPSHOT_EVERY`]); `None` without a fluid or before the first step.
    pub fn anchor_step(&self) -> Option<u64> {
        (self.state.fluid.is_some() && self.anchor_valid).then_some(self.anchor.step)
    }

    /// The step of the marked state, if one is marked.
    pub fn marked_step(&self) -> Option<u64> {
        self.mark.as_ref().map(|m| m.step)
    }

    /// Puts the state back to the marked one ([`Simulation::mark`]), with the same bits as
    /// when it was marked. Returns whether there was a mark (without one nothing changes).
    pub fn restore_mark(&mut self) -> bool {
        let Some(mark) = self.mark.take() else {
            return false;
        };
        self.restore_light(&mark);
        self.mark = Some(mark);
        self.before_fluid_valid = false;
        self.last_good_is_previous = false;
        true
    }

    /// Puts back the state a light record of this run (`last_good`, `before_fluid`, the mark)
    /// stands for: its particles and integrator, and the lattice from the anchor replayed to
    /// its LB steps (or, when the plan writes into the fluid, the anchor's whole state replayed
    /// step by step to its step).
    fn restore_light(&mut self, to: &Snapshot) {
        if self.state.fluid.is_none() || !self.anchor_valid {
            // No lattice to replay: the record is the whole state. (Without a valid anchor no
            // step was taken since it was dropped, so the lattice is still the record's.)
            self.state.restore_exact(to);
            return;
        }
        debug_assert!(
            self.anchor.step <= to.step && self.anchor.lb_steps <= to.lb_steps,
            "the anchor (step {}) is past the state to restore (step {})",
            self.anchor.step,
            to.step
        );
        if !self.replay_whole_steps {
            self.state.restore_exact(to);
            let fluid = self.state.fluid.as_mut().expect("checked above");
            fluid.restore_state(&self.anchor.fluid);
            // The steps between the anchor and the record succeeded before, on the same state.
            while fluid.lb_steps() < to.lb_steps {
                if fluid.lattice.step().is_err() {
                    break;
                }
            }
            return;
        }
        self.state.restore_exact(&self.anchor);
        // NOTE: the replayed steps succeeded before on the same state; the guard's scan of the
        // moves is skipped (it only reads) and their seconds and runs are not counted.
        let n = self.plan.effects().len();
        let mut scratch = Timing {
            seconds: vec![0.0; n],
            runs: vec![0; n],
        };
        'replay: while self.state.step < to.step {
            for &stage in self.plan.stages_at(self.state.step) {
                if matches!(stage, Stage::CheckMoves) {
                    continue;
                }
                if run_stage(
                    stage,
                    &self.plan,
                    &mut self.state,
                    &mut scratch,
                    &self.anchor,
                )
                .is_err()
                {
                    break 'replay;
                }
            }
            self.state.step += 1;
            self.state.time = self.state.step as f64 * self.state.dt;
        }
        debug_assert!(
            self.state.particles.positions == to.positions,
            "the replay from the anchor did not reach the recorded positions"
        );
        self.state.recompute_quantities();
    }

    /// Refreshes the anchor with the current state when it is due ([`SNAPSHOT_EVERY`] LB steps
    /// old or missing), allowed (not past the mark) and safe (every density positive and
    /// finite, so that no later fluid failure needs a state before it).
    fn refresh_anchor(&mut self) {
        let Some(fluid) = &self.state.fluid else {
            return;
        };
        let now = fluid.lb_steps();
        if self.anchor_valid {
            let due = now.saturating_sub(self.anchor.lb_steps) >= SNAPSHOT_EVERY;
            let allowed = self.mark.as_ref().is_none_or(|m| m.step == self.state.step);
            if !(due && allowed) {
                return;
            }
            let checked = fluid
                .lattice
                .density_field()
                .iter()
                .all(|r| r.is_finite() && *r > 0.0);
            if !checked {
                return;
            }
        }
        self.state.save(&mut self.anchor, true);
        self.anchor_valid = true;
    }

    /// Takes one step. On failure the state is reset to the last good step, which the caller
    /// may then write out.
    pub fn step(&mut self) -> Result<(), Unstable> {
        // NOTE: a step with parallel work runs on a rayon worker thread, so that its parallel
        // regions (an element pass runs one per color) are taken up by the pool directly
        // instead of being handed from this thread to the pool and back, once per region. The
        // hop itself costs about as much as one such hand-over, so a step without parallel
        // work stays here. The caller's tracing dispatcher goes along.
        if self.worth_a_worker
            && rayon::current_thread_index().is_none()
            && rayon::current_num_threads() > 1
        {
            let dispatch = tracing::dispatcher::get_default(|d| d.clone());
            return rayon::scope(|_| {
                tracing::dispatcher::with_default(&dispatch, || self.step_on_this_thread())
            });
        }
        self.step_on_this_thread()
    }

    fn step_on_this_thread(&mut self) -> Result<(), Unstable> {
        let _step = tracing::trace_span!(target: "oif", "step", n = self.state.step + 1).entered();
        // The previous step advanced the fluid: its record is what a fluid failure in the
        // next fluid step restores ([`Simulation::before_fluid`]).
        let previous_advanced_fluid = self.state.step > 0
            && self
                .state
                .fluid
                .as_ref()
                .is_some_and(|f| self.state.step.is_multiple_of(f.every));
        if self.last_good_is_previous && previous_advanced_fluid {
            std::mem::swap(&mut self.last_good, &mut self.before_fluid);
            self.before_fluid_valid = true;
        }
        self.state.save(&mut self.last_good, false);
        if self.mark_at_next_step {
            self.mark();
        }
        self.refresh_anchor();
        let evaluates = self.plan.evaluates_forces(self.state.step);
        let result = match self.objects_block.as_ref().filter(|_| evaluates) {
            Some(block) => run_stages_with_block(
                block,
                &self.plan,
                &mut self.state,
                &mut self.timing,
                &self.last_good,
                &mut self.objects_wall_seconds,
                &mut self.alongside_forces,
            ),
            None => self
                .plan
                .stages_at(self.state.step)
                .iter()
                .try_for_each(|&stage| {
                    run_stage(
                        stage,
                        &self.plan,
                        &mut self.state,
                        &mut self.timing,
                        &self.last_good,
                    )
                }),
        };
        match result {
            Ok(()) => {
                self.state.step += 1;
                self.state.time = self.state.step as f64 * self.state.dt;
                self.last_good_is_previous = true;
                Ok(())
            }
            Err(mut e) => {
                self.last_good_is_previous = false;
                let k = self.plan.forces_every();
                if k > 1 {
                    e.hint = format!(
                        "`forces_every: {k}` held the forces {k} steps: lower it (1 evaluates them at every step; docs/ACCURACY.md \"Multi-rate stepping\"), or {}",
                        e.hint
                    );
                }
                // NOTE: the anchor is refreshed only at a state whose densities passed, which
                // no LB step can fail on reading, so it is at or before `before_fluid` whenever
                // a fluid failure needs it; the test is a guard against a density that the
                // lattice's sum and the check's sum round to different signs.
                let reachable = !self.anchor_valid || self.anchor.step <= self.before_fluid.step;
                if e.fluid && self.before_fluid_valid && reachable {
                    let to = std::mem::take(&mut self.before_fluid);
                    self.restore_light(&to);
                    self.before_fluid = to;
                    self.before_fluid_valid = false;
                    e.detail.push_str(&format!(
                        "; the previous LB step made it, so the state kept is the one before step {}",
                        self.state.step + 1
                    ));
                } else {
                    let to = std::mem::take(&mut self.last_good);
                    self.restore_light(&to);
                    self.last_good = to;
                }
                Err(e)
            }
        }
    }

    /// Largest |F| and |v| over free (unpinned) nodes.
    pub fn max_force_and_velocity(&self) -> (f64, f64) {
        let p = &self.state.particles;
        let mut f: f64 = 0.0;
        let mut v: f64 = 0.0;
        for i in 0..p.len() {
            if !p.pinned[i] {
                f = f.max(p.forces[i].norm());
                v = v.max(p.velocities[i].norm());
            }
        }
        (f, v)
    }

    /// Observables of object `o` at the current step.
    pub fn object_state(&self, o: usize) -> ObjectState {
        let obj = &self.state.objects[o];
        let x = &self.state.particles.positions[obj.range.clone()];
        let v = &self.state.particles.velocities[obj.range.clone()];
        let n = x.len() as f64;
        let centroid = x.iter().sum::<Vec3>() / n;
        let velocity = v.iter().sum::<Vec3>() / n;
        let (lo, hi) = x.iter().fold(
            (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        );
        let mut area = 0.0;
        let mut volume = 0.0;
        let mut qsum = 0.0;
        let mut qmin = f64::INFINITY;
        for t in obj.mesh.triangles() {
            let [a, b, c] = t.0;
            area += geometry::area(&x[a], &x[b], &x[c]);
            volume += geometry::signed_volume_term(&x[a], &x[b], &x[c]);
            let q = geometry::quality(&x[a], &x[b], &x[c]);
            qsum += q;
            qmin = qmin.min(q);
        }
        let mean_sphere_distance = obj.rest_radius.map(|r| {
            x.iter()
                .map(|p| ((p - centroid).norm() - r).abs())
                .sum::<f64>()
                / n
        });
        let q = ObjectQuantities::compute(&obj.mesh, x, obj.needs());
        let ctx = ForceContext {
            mesh: &obj.mesh,
            rest: &obj.rest,
            positions: x,
            velocities: v,
            object: &q,
        };
        let energies = obj
            .forces
            .moduli()
            .iter()
            .map(|m| (m.name(), m.energy(&ctx)))
            .collect();
        let max_force = self.state.particles.forces[obj.range.clone()]
            .iter()
            .map(|f| f.norm())
            .fold(0.0, f64::max);
        ObjectState {
            centroid,
            velocity,
            extent: hi - lo,
            area,
            volume,
            area_error: (area - obj.rest.area) / obj.rest.area,
            volume_error: obj.rest.volume.map(|v0| (volume - v0) / v0),
            mean_quality: qsum / obj.mesh.triangles().len() as f64,
            min_quality: qmin,
            mean_sphere_distance,
            energies,
            max_force,
        }
    }

    /// The estimated stable time step: the smallest over objects of the integrator's bound
    /// for that object's summed node stiffness and node mass. `None` when no integrator moves
    /// the nodes: a scene without objects, or a coupling that carries them with the fluid.
    pub fn stable_dt(&self) -> Option<f64> {
        if self.state.objects.is_empty() || self.coupling().is_some_and(|c| c.carries_nodes()) {
            return None;
        }
        Some(
            self.state
                .objects
                .iter()
                .map(|o| self.state.integrator.stable_dt(o.node_stiffness(), o.mass))
                .fold(f64::INFINITY, f64::min),
        )
    }
}

impl Simulation {
    /// The forces that the plan's force stages of object `o` give at `positions` and
    /// `velocities` (the object's nodes, in its order), written into `forces`, without
    /// stepping or touching the state: its reductions as its laws declared them, then each
    /// step of its [`ForceSet`], then its walls. With `laws = Some(mask)` only the moduli
    /// whose entry is `true` run, one by one ([`oif_core::Law::add_forces`]: the same forces
    /// up to the summation order). For the stability analysis ([`crate::stability`]).
    pub fn object_forces(
        &mut self,
        o: usize,
        positions: &[Vec3],
        velocities: &[Vec3],
        laws: Option<&[bool]>,
        forces: &mut [Vec3],
    ) -> Result<(), String> {
        let obj = &mut self.state.objects[o];
        forces.fill(Vec3::zeros());
        let quantities = obj
            .forces
            .quantities(&obj.mesh, positions, obj.forces.needs());
        let ctx = ForceContext {
            mesh: &obj.mesh,
            rest: &obj.rest,
            positions,
            velocities,
            object: &quantities,
        };
        match laws {
            None => obj
                .forces
                .add_forces(&ctx, forces)
                .map_err(|e| e.to_string())?,
            Some(mask) => {
                // NOTE: a law runs on its own through a layout built per call; that costs a
                // layout per evaluation, acceptable for the per-modulus removal runs.
                for (law, _) in obj
                    .forces
                    .moduli_mut()
                    .iter_mut()
                    .zip(mask)
                    .filter(|(_, on)| **on)
                {
                    {
                        law.add_forces(&ctx, forces).map_err(|e| e.to_string())?;
                    }
                }
            }
        }
        if let Some(walls) = &obj.walls {
            // NOTE: the cached evaluation (the bits of `add_forces`, valid for any positions of
            // the object's nodes): the stability analysis calls this hundreds of times with
            // small perturbations, and without the cache the walls' distances were more than
            // half of `oif run espresso/motivation-4.2`'s preflight
            walls
                .add_forces_cached(
                    positions,
                    &self.state.boundaries,
                    forces,
                    &mut obj.walls_cache,
                )
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}

impl Simulation {
    /// Whether a step runs its objects' effects in parallel over objects ([`objects`]).
    pub fn parallel_objects(&self) -> bool {
        self.objects_block.as_ref().is_some_and(|b| b.parallel)
    }

    /// Whether a step runs its coupling's exchange alongside the objects' effects
    /// ([`objects`], [`ALONGSIDE_MIN_NODES`]).
    pub fn coupling_alongside(&self) -> bool {
        self.objects_block.as_ref().is_some_and(|b| b.alongside)
    }

    /// Wall seconds the steps spent in their parallel regions over objects, 0 while the objects
    /// run one after another. There the objects' effects overlap in time, so the sum of their
    /// [`Simulation::effect_seconds`] is thread time, not wall time.
    pub fn objects_wall_seconds(&self) -> f64 {
        self.objects_wall_seconds
    }

    /// Runs the objects' effects of a step in parallel over objects, with the coupling's
    /// exchange alongside them where the coupling allows it (`true`, when the plan allows it,
    /// whatever the work size), or everything one after another (`false`); the bits are the
    /// same either way. For benchmarks and tests: by default a scene chooses by its work size
    /// ([`PARALLEL_MIN_OBJECT_NODES`], [`ALONGSIDE_MIN_NODES`]).
    pub fn set_parallel_objects(&mut self, on: bool) {
        self.objects_block = if on {
            objects::ObjectBlock::forced(
                &self.plan,
                &self.state.objects,
                self.state.coupling.as_deref(),
            )
        } else {
            None
        };
        if self.objects_block.is_some() {
            self.worth_a_worker = true;
        }
        self.fluid_parallel_from();
    }

    /// With the coupling alongside the membranes the pool's workers are busy just before the
    /// fluid's step, so a small lattice streams in parallel from
    /// [`objects::ALONGSIDE_LB_MIN_NODES`] fluid nodes; otherwise from the LB's own threshold.
    fn fluid_parallel_from(&mut self) {
        let alongside = self.coupling_alongside();
        if let Some(f) = self.state.fluid.as_mut() {
            f.lattice.set_parallel_from(if alongside {
                objects::ALONGSIDE_LB_MIN_NODES
            } else {
                oif_integrators::lb::stream::PARALLEL_MIN_NODES
            });
        }
    }
}

/// Runs the stages of a step, those of `block` as one region in parallel over objects.
fn run_stages_with_block(
    block: &objects::ObjectBlock,
    plan: &Plan,
    state: &mut State,
    timing: &mut Timing,
    last_good: &Snapshot,
    wall_seconds: &mut f64,
    alongside_forces: &mut Vec<Vec3>,
) -> Result<(), Unstable> {
    let stages = plan.stages();
    for &stage in &stages[..block.stages.start] {
        run_stage(stage, plan, state, timing, last_good)?;
    }
    let mut rest = block.stages.end;
    if let (Some(first), Some(last)) = (state.objects.first(), state.objects.last()) {
        let (from, to) = (first.range.start, last.range.end);
        let (e_from, e_to) = (
            block.effects[0].start,
            block.effects[block.effects.len() - 1].end,
        );
        let p = &mut state.particles;
        let shared = objects::Shared {
            plan,
            positions: &p.positions,
            velocities: &p.velocities,
            boundaries: &state.boundaries,
            effects: &block.effects,
            step: state.step + 1,
        };
        let (seconds, runs) = (&mut timing.seconds, &mut timing.runs);
        let mut objects_run = |seconds: &mut [f64], runs: &mut [u64], forces: &mut [Vec3]| {
            let t0 = Instant::now();
            let objects = &mut state.objects;
            let result = if block.parallel {
                objects::run(&shared, objects, 0, forces, from, seconds, runs, e_from)
            } else {
                objects::run_serial(&shared, objects, forces, from, seconds, runs, e_from)
            };
            (result, t0.elapsed().as_secs_f64())
        };
        let result = match (block.alongside, stages.get(rest)) {
            (true, Some(&Stage::Run(c))) => {
                // the coupling's exchange alongside (objects module docs): its drag goes into
                // a buffer of −0, added to the forces once the objects are done
                let (Some(coupling), Some(fluid)) = (state.coupling.as_mut(), state.fluid.as_mut())
                else {
                    unreachable!("the plan couples only with a coupling and a fluid")
                };
                alongside_forces.clear();
                alongside_forces.resize(p.positions.len(), Vec3::repeat(-0.0));
                let share = 1.0 / fluid.every as f64;
                let (positions, velocities, pinned) = (&p.positions, &p.velocities, &p.pinned);
                // NOTE: the effects' slots split: the objects' `e_from..e_to`, the coupling's
                // `c` after them (the plan lists the coupling after every object's effects)
                assert!(c >= e_to, "the coupling's effect follows the objects'");
                let (obj_seconds, c_seconds) = seconds.split_at_mut(e_to);
                let (obj_runs, c_runs) = runs.split_at_mut(e_to);
                let drag = &mut alongside_forces[..];
                let forces = &mut p.forces[from..to];
                let (coupled, (result, wall)) = rayon::join(
                    || {
                        let _e = tracing::debug_span!(target: "oif", "effect", name = %plan.effects()[c].name)
                            .entered();
                        let t0 = Instant::now();
                        coupling.exchange(
                            &mut *fluid.lattice,
                            Nodes {
                                positions,
                                velocities,
                                forces: drag,
                                pinned,
                            },
                            share,
                        );
                        t0.elapsed().as_secs_f64()
                    },
                    || {
                        objects_run(
                            &mut obj_seconds[e_from..e_to],
                            &mut obj_runs[e_from..e_to],
                            forces,
                        )
                    },
                );
                c_seconds[c - e_to] += coupled;
                c_runs[c - e_to] += 1;
                *wall_seconds += wall;
                for (f, d) in p.forces.iter_mut().zip(alongside_forces.iter()) {
                    *f += d;
                }
                rest += 1;
                result
            }
            _ => {
                let (result, wall) = objects_run(
                    &mut seconds[e_from..e_to],
                    &mut runs[e_from..e_to],
                    &mut p.forces[from..to],
                );
                *wall_seconds += wall;
                result
            }
        };
        result?;
    }
    for &stage in &stages[rest..] {
        run_stage(stage, plan, state, timing, last_good)?;
    }
    Ok(())
}

/// Runs one stage of the plan: one arm per stage, one per kind of effect.
fn run_stage(
    stage: Stage,
    plan: &Plan,
    state: &mut State,
    timing: &mut Timing,
    last_good: &Snapshot,
) -> Result<(), Unstable> {
    let dt = state.dt;
    match stage {
        Stage::Drift(e) => timed(plan, timing, e, false, || {
            state.integrator.drift(&mut state.particles, dt)
        }),
        Stage::CheckMoves => state.check_moves(last_good)?,
        Stage::ZeroForces => state.particles.zero_forces(),
        Stage::Hold => state.held.copy_from_slice(&state.particles.forces),
        Stage::Held => state.particles.forces.copy_from_slice(&state.held),
        Stage::Kick(e) => timed(plan, timing, e, true, || {
            state.integrator.kick(&mut state.particles, dt)
        }),
        Stage::Run(e) => match plan.effects()[e].kind {
            EffectKind::Quantities { object, needs } => timed(plan, timing, e, true, || {
                let obj = &mut state.objects[object];
                obj.quantities = obj.forces.quantities(
                    &obj.mesh,
                    &state.particles.positions[obj.range.clone()],
                    needs,
                );
            }),
            EffectKind::Forces { object, step } => {
                let n = state.step + 1;
                let particles = &mut state.particles;
                let obj = &mut state.objects[object];
                timed(plan, timing, e, true, || {
                    let r = obj.range.clone();
                    let ctx = ForceContext {
                        mesh: &obj.mesh,
                        rest: &obj.rest,
                        positions: &particles.positions[r.clone()],
                        velocities: &particles.velocities[r.clone()],
                        object: &obj.quantities,
                    };
                    obj.forces.run_step(step, &ctx, &mut particles.forces[r])
                })
                .map_err(|e| Unstable {
                    step: n,
                    object: obj.name.clone(),
                    fluid: false,
                    detail: e.to_string(),
                    hint: MEMBRANE_HINT.into(),
                    kind: UnstableKind::BlowUp,
                })?;
            }
            EffectKind::Walls { object } => {
                let n = state.step + 1;
                let particles = &mut state.particles;
                let obj = &mut state.objects[object];
                let walls = obj
                    .walls
                    .as_ref()
                    .expect("the plan has walls for this object");
                let boundaries = &state.boundaries;
                let cache = &mut obj.walls_cache;
                let r = obj.range.clone();
                timed(plan, timing, e, true, || {
                    walls.add_forces_cached(
                        &particles.positions[r.clone()],
                        boundaries,
                        &mut particles.forces[r],
                        cache,
                    )
                })
                .map_err(|e| Unstable {
                    step: n,
                    object: obj.name.clone(),
                    fluid: false,
                    detail: e.to_string(),
                    hint: WALLS_HINT.into(),
                    kind: UnstableKind::BlowUp,
                })?;
            }
            EffectKind::Interaction { index } if !state.interaction_on[index] => {}
            EffectKind::Interaction { index } => {
                let n = state.step + 1;
                let p = &mut state.particles;
                let interaction = &mut state.interactions[index];
                let owner = &state.owner;
                timed(plan, timing, e, true, || {
                    interaction.add_forces(
                        InteractionNodes {
                            positions: &p.positions,
                            owner,
                        },
                        &mut p.forces,
                    )
                })
                .map_err(|err| {
                    let obj = err.node.map(|i| &state.objects[owner[i] as usize]);
                    Unstable {
                        step: n,
                        object: obj.map_or_else(|| "interactions".into(), |o| o.name.clone()),
                        fluid: false,
                        detail: match (err.node, obj) {
                            (Some(i), Some(o)) => {
                                format!("node {} (particle {i}): {err}", i - o.range.start)
                            }
                            _ => err.to_string(),
                        },
                        hint: CONTACT_HINT.into(),
                        kind: UnstableKind::ObjectsMet,
                    }
                })?;
            }
            EffectKind::Coupling { half } => {
                let (Some(coupling), Some(fluid)) = (state.coupling.as_mut(), state.fluid.as_mut())
                else {
                    unreachable!("the plan couples only with a coupling and a fluid")
                };
                let p = &mut state.particles;
                match half {
                    CouplingHalf::Exchange => {
                        let share = 1.0 / fluid.every as f64;
                        timed(plan, timing, e, true, || {
                            coupling.exchange(
                                &mut *fluid.lattice,
                                Nodes {
                                    positions: &p.positions,
                                    velocities: &p.velocities,
                                    forces: &mut p.forces,
                                    pinned: &p.pinned,
                                },
                                share,
                            )
                        })
                    }
                    CouplingHalf::Carry => timed(plan, timing, e, true, || {
                        coupling.carry(
                            &*fluid.lattice,
                            &mut p.positions,
                            &mut p.velocities,
                            &p.pinned,
                            dt,
                        )
                    }),
                }
            }
            EffectKind::Integrate => {
                unreachable!("the plan runs the integrator as Drift and Kick")
            }
            EffectKind::Fluid { every } => {
                let next = state.step + 1;
                if let Some(fluid) = state.fluid.as_mut()
                    && next.is_multiple_of(every)
                {
                    timed(plan, timing, e, true, || fluid.advance(next))?;
                }
            }
        },
    }
    Ok(())
}

/// Runs `f` inside effect `e`'s tracing span, adding its seconds to the effect (and one run
/// when `counts`: the integrator's drift does not, its kick completes the run).
fn timed<R>(plan: &Plan, timing: &mut Timing, e: usize, counts: bool, f: impl FnOnce() -> R) -> R {
    let _e =
        tracing::debug_span!(target: "oif", "effect", name = %plan.effects()[e].name).entered();
    let t0 = Instant::now();
    let r = f();
    timing.seconds[e] += t0.elapsed().as_secs_f64();
    if counts {
        timing.runs[e] += 1;
    }
    r
}

impl State {
    /// Saves into `into`: the particles, the integrator, step, time and LB steps, and with
    /// `lattice` an exact copy of the fluid's state; without, `into` is a light record
    /// (restored from the anchor, [`SNAPSHOT_EVERY`]) and holds no lattice.
    fn save(&self, into: &mut Snapshot, lattice: bool) {
        into.step = self.step;
        into.time = self.time;
        let p = &self.particles;
        for (to, from) in [
            (&mut into.positions, &p.positions),
            (&mut into.velocities, &p.velocities),
            (&mut into.forces, &p.forces),
            (&mut into.held, &self.held),
        ] {
            to.clear();
            to.extend_from_slice(from);
        }
        self.integrator.save_state(&mut into.integrator);
        match &self.fluid {
            Some(fluid) => {
                into.lb_steps = fluid.lb_steps();
                if lattice {
                    fluid.save_state(&mut into.fluid);
                } else {
                    into.fluid = SavedFluid::default();
                }
            }
            None => into.lb_steps = 0,
        }
    }

    /// Puts back the state `from` holds (its lattice, if it holds one) and recomputes the
    /// reductions of its positions.
    fn restore_exact(&mut self, from: &Snapshot) {
        self.step = from.step;
        self.time = from.time;
        let p = &mut self.particles;
        p.positions.copy_from_slice(&from.positions);
        p.velocities.copy_from_slice(&from.velocities);
        p.forces.copy_from_slice(&from.forces);
        self.held.copy_from_slice(&from.held);
        self.integrator.restore_state(&from.integrator);
        if let Some(fluid) = &mut self.fluid
            && from.fluid.lb_steps().is_some()
        {
            fluid.restore_state(&from.fluid);
        }
        self.recompute_quantities();
    }

    /// The reductions belong to the current positions again.
    fn recompute_quantities(&mut self) {
        for obj in &mut self.objects {
            obj.quantities = ObjectQuantities::compute(
                &obj.mesh,
                &self.particles.positions[obj.range.clone()],
                Needs {
                    velocities: false,
                    ..obj.needs()
                },
            );
        }
    }

    /// The boundaries object `obj` must stay out of: all of them if it has walls or the scene
    /// couples it to the fluid, none for an object that runs beside the fluid uncoupled.
    fn boundaries_of(&self, obj: &Object) -> &[PeriodicShape] {
        if obj.walls.is_some() || self.coupling.is_some() {
            &self.boundaries
        } else {
            &[]
        }
    }

    /// Non-finite positions, a node moving farther than half its object's shortest rest
    /// edge in one step, or a node inside a boundary it must stay out of.
    fn check_moves(&self, last_good: &Snapshot) -> Result<(), Unstable> {
        // With the integrator moving the nodes, an object's walls run later in the same step on
        // the same positions and refuse a node at or behind their singularity (inside a
        // boundary included), so the scan here would only repeat them; after a coupling's carry
        // nothing follows before the next step, so the scan stays.
        let carried = self.coupling.as_ref().is_some_and(|c| c.carries_nodes());
        let check = |obj: &Object| -> Result<(), Unstable> {
            let boundaries = if obj.walls.is_some() && !carried {
                &[]
            } else {
                self.boundaries_of(obj)
            };
            for (local, i) in obj.range.clone().enumerate() {
                let x = self.particles.positions[i];
                let fail = |detail: String| Unstable {
                    step: self.step + 1,
                    object: obj.name.clone(),
                    fluid: false,
                    detail,
                    hint: MEMBRANE_HINT.into(),
                    kind: UnstableKind::BlowUp,
                };
                if !x.iter().all(|c| c.is_finite()) {
                    return Err(fail(format!("node {local} has a non-finite position")));
                }
                let moved = (x - last_good.positions[i]).norm();
                if moved > obj.max_step_move {
                    return Err(fail(format!(
                        "node {local} moved {moved:.3e} in one step, more than half the shortest rest edge ({:.3e})",
                        obj.max_step_move
                    )));
                }
                if let Some((b, d)) = inside(boundaries, &x) {
                    return Err(Unstable {
                        hint: WALLS_HINT.into(),
                        ..fail(format!(
                            "node {local} at ({:.4}, {:.4}, {:.4}) entered boundary {b} ({:.3e} inside its surface)",
                            x.x, x.y, x.z, -d
                        ))
                    });
                }
            }
            Ok(())
        };
        // NOTE: objects in parallel when there are several and enough nodes; the failure
        // reported is the first object's in order (`find_map_first`), as in the serial loop
        if self.objects.len() > 1
            && oif_core::parallel::worth_parallel(self.particles.positions.len())
        {
            use rayon::prelude::*;
            return match self.objects.par_iter().find_map_first(|o| check(o).err()) {
                Some(e) => Err(e),
                None => Ok(()),
            };
        }
        for obj in &self.objects {
            check(obj)?;
        }
        Ok(())
    }
}
