//! The simulation: the state (particles and objects) and the step loop that runs a plan.
//!
//! A step: the integrator's first half (drift) moves particles with the current forces; the
//! blow-up guard checks the move; forces are zeroed; each object's reductions are computed
//! exactly as its moduli declared; each step of its [`ForceSet`] adds forces (one shared pass per
//! element kind, then the moduli that are not element-wise); the integrator's second half
//! (kick) finishes the step. Each effect runs inside a `tracing` span named after it.

use crate::error::{MEMBRANE_HINT, Unstable};
use crate::fluid::FluidState;
use crate::plan::{Effect, EffectKind, Plan};
use oif_core::{
    BuildContext, ForceContext, ForceSet, Mesh, Needs, ObjectQuantities, Particles, RestShape,
    Vec3, geometry,
};
use oif_integrators::Integrator;
use std::ops::Range;
use std::time::Instant;

/// One membrane in the simulation.
#[derive(Debug)]
pub struct Object {
    /// Unique name.
    pub name: String,
    /// Topology.
    pub mesh: Mesh,
    /// Rest geometry.
    pub rest: RestShape,
    /// Its particles in the store.
    pub range: Range<usize>,
    /// Its moduli, in scene order ([`ForceSet::moduli`]), grouped into the steps that add
    /// their forces.
    pub forces: ForceSet,
    /// Reductions of the current step (only what `needs` asks for).
    pub quantities: ObjectQuantities,
    /// Node centroid at the start of the run.
    pub initial_centroid: Vec3,
    /// Radius of the rest shape when it is a sphere.
    pub rest_radius: Option<f64>,
    /// Half the shortest rest edge: the largest move one step may make.
    pub max_step_move: f64,
    /// Node mass.
    pub mass: f64,
}

impl Object {
    /// The union of its moduli's needs.
    pub fn needs(&self) -> Needs {
        self.forces.needs()
    }

    /// Sum of the moduli's node stiffness estimates (force / length).
    pub fn node_stiffness(&self) -> f64 {
        let ctx = BuildContext {
            object: &self.name,
            mesh: &self.mesh,
            rest: &self.rest,
        };
        self.forces
            .moduli()
            .iter()
            .map(|m| m.node_stiffness(&ctx))
            .sum()
    }
}

/// Observable facts about one object at the current step.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectState {
    /// Node centroid.
    pub centroid: Vec3,
    /// Total area.
    pub area: f64,
    /// Signed volume (open surfaces: the signed volume term sum, not meaningful).
    pub volume: f64,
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

/// State plus plan.
#[derive(Debug)]
pub struct Simulation {
    /// All particles.
    pub particles: Particles,
    /// All objects.
    pub objects: Vec<Object>,
    /// The integrator.
    pub integrator: Box<dyn Integrator>,
    /// Time step.
    pub dt: f64,
    /// Steps taken.
    pub step: u64,
    /// Time reached.
    pub time: f64,
    /// The lattice-Boltzmann fluid, if the scene has one (not coupled to the objects).
    pub fluid: Option<FluidState>,
    plan: Plan,
    integrate: Option<usize>,
    lb: Option<usize>,
    effect_seconds: Vec<f64>,
    effect_runs: Vec<u64>,
    last_good: Particles,
    /// Whether a step has enough parallel work to run on a rayon worker ([`Simulation::step`]).
    worth_a_worker: bool,
}

impl Simulation {
    /// Assembles a simulation and computes the forces of the initial configuration. The plan
    /// integrates particles only if there are any, and steps the fluid only if there is one.
    pub fn new(
        particles: Particles,
        objects: Vec<Object>,
        integrator: Box<dyn Integrator>,
        dt: f64,
        fluid: Option<FluidState>,
    ) -> Result<Self, Unstable> {
        let mut effects = Vec::new();
        for (o, obj) in objects.iter().enumerate() {
            let reductions = Needs {
                velocities: false,
                ..obj.needs()
            };
            if reductions != Needs::NONE {
                effects.push(Effect {
                    name: format!("{}/quantities", obj.name),
                    kind: EffectKind::Quantities {
                        object: o,
                        needs: reductions,
                    },
                });
            }
            for step in 0..obj.forces.steps().len() {
                let base = format!("{}/{}", obj.name, obj.forces.step_name(step));
                let mut name = base.clone();
                let mut k = 2;
                while effects.iter().any(|e: &Effect| e.name == name) {
                    name = format!("{base}#{k}");
                    k += 1;
                }
                effects.push(Effect {
                    name,
                    kind: EffectKind::Forces { object: o, step },
                });
            }
        }
        let integrate = (!particles.is_empty()).then(|| {
            effects.push(Effect {
                name: format!("integrate/{}", integrator.name()),
                kind: EffectKind::Integrate,
            });
            effects.len() - 1
        });
        let lb = fluid.as_ref().map(|f| {
            effects.push(Effect {
                name: "fluid/lb".into(),
                kind: EffectKind::Fluid { every: f.every },
            });
            effects.len() - 1
        });
        let n = effects.len();
        // Element passes go parallel from `PARALLEL_MIN_ITEMS` elements of a kind (edges are
        // the most numerous); the lattice from a few 10⁴ cells.
        let worth_a_worker = objects
            .iter()
            .any(|o| o.mesh.edges().len() >= oif_core::parallel::PARALLEL_MIN_ITEMS)
            || fluid
                .as_ref()
                .is_some_and(|f| f.lattice.grid().iter().product::<usize>() >= 1 << 15);
        let mut sim = Simulation {
            last_good: particles.clone(),
            particles,
            objects,
            integrator,
            dt,
            step: 0,
            time: 0.0,
            fluid,
            plan: Plan { effects },
            integrate,
            lb,
            effect_seconds: vec![0.0; n],
            effect_runs: vec![0; n],
            worth_a_worker,
        };
        sim.compute_forces()?;
        sim.last_good = sim.particles.clone();
        Ok(sim)
    }

    /// The plan.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Seconds spent in each effect, in plan order.
    pub fn effect_seconds(&self) -> &[f64] {
        &self.effect_seconds
    }

    /// How many times each effect ran, in plan order (the force effects also run once at
    /// set-up, for the initial forces).
    pub fn effect_runs(&self) -> &[u64] {
        &self.effect_runs
    }

    /// Zeroes forces, computes the planned reductions and runs every planned force step.
    fn compute_forces(&mut self) -> Result<(), Unstable> {
        self.particles.zero_forces();
        let n = self.step + 1;
        for (i, effect) in self.plan.effects.iter().enumerate() {
            if matches!(
                effect.kind,
                EffectKind::Integrate | EffectKind::Fluid { .. }
            ) {
                continue;
            }
            let span = tracing::debug_span!(target: "oif", "effect", name = %effect.name);
            let _enter = span.enter();
            let t0 = Instant::now();
            match effect.kind {
                EffectKind::Quantities { object, needs } => {
                    let obj = &mut self.objects[object];
                    obj.quantities = obj.forces.quantities(
                        &obj.mesh,
                        &self.particles.positions[obj.range.clone()],
                        needs,
                    );
                }
                EffectKind::Forces { object, step } => {
                    let obj = &mut self.objects[object];
                    let r = obj.range.clone();
                    let ctx = ForceContext {
                        mesh: &obj.mesh,
                        rest: &obj.rest,
                        positions: &self.particles.positions[r.clone()],
                        velocities: &self.particles.velocities[r.clone()],
                        object: &obj.quantities,
                    };
                    obj.forces
                        .run_step(step, &ctx, &mut self.particles.forces[r])
                        .map_err(|e| Unstable {
                            step: n,
                            object: obj.name.clone(),
                            fluid: false,
                            detail: e.to_string(),
                            hint: MEMBRANE_HINT.into(),
                        })?;
                }
                EffectKind::Integrate | EffectKind::Fluid { .. } => {}
            }
            self.effect_seconds[i] += t0.elapsed().as_secs_f64();
            self.effect_runs[i] += 1;
        }
        Ok(())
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
        let _step = tracing::trace_span!(target: "oif", "step", n = self.step + 1).entered();
        self.last_good
            .positions
            .copy_from_slice(&self.particles.positions);
        self.last_good
            .velocities
            .copy_from_slice(&self.particles.velocities);
        self.last_good
            .forces
            .copy_from_slice(&self.particles.forces);
        let result = self.try_step();
        if result.is_err() {
            self.particles
                .positions
                .copy_from_slice(&self.last_good.positions);
            self.particles
                .velocities
                .copy_from_slice(&self.last_good.velocities);
            self.particles
                .forces
                .copy_from_slice(&self.last_good.forces);
            // The reductions belong to the restored positions again.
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
        result
    }

    fn try_step(&mut self) -> Result<(), Unstable> {
        if let Some(ii) = self.integrate {
            let name = self.plan.effects[ii].name.clone();
            {
                let _e = tracing::debug_span!(target: "oif", "effect", name = %name).entered();
                let t0 = Instant::now();
                self.integrator.drift(&mut self.particles, self.dt);
                self.effect_seconds[ii] += t0.elapsed().as_secs_f64();
            }
            self.guard_moves()?;
            self.compute_forces()?;
            {
                let _e = tracing::debug_span!(target: "oif", "effect", name = %name).entered();
                let t0 = Instant::now();
                self.integrator.kick(&mut self.particles, self.dt);
                self.effect_seconds[ii] += t0.elapsed().as_secs_f64();
                self.effect_runs[ii] += 1;
            }
        }
        let next = self.step + 1;
        if let (Some(li), Some(fluid)) = (self.lb, self.fluid.as_mut())
            && next.is_multiple_of(fluid.every)
        {
            let _e =
                tracing::debug_span!(target: "oif", "effect", name = %self.plan.effects[li].name)
                    .entered();
            let t0 = Instant::now();
            let result = fluid.advance(next);
            self.effect_seconds[li] += t0.elapsed().as_secs_f64();
            self.effect_runs[li] += 1;
            result?;
        }
        self.step = next;
        self.time = self.step as f64 * self.dt;
        Ok(())
    }

    /// Non-finite positions, or a node moving farther than half its object's shortest rest
    /// edge in one step.
    fn guard_moves(&self) -> Result<(), Unstable> {
        for obj in &self.objects {
            for (local, i) in obj.range.clone().enumerate() {
                let x = self.particles.positions[i];
                let fail = |detail: String| Unstable {
                    step: self.step + 1,
                    object: obj.name.clone(),
                    fluid: false,
                    detail,
                    hint: MEMBRANE_HINT.into(),
                };
                if !x.iter().all(|c| c.is_finite()) {
                    return Err(fail(format!("node {local} has a non-finite position")));
                }
                let moved = (x - self.last_good.positions[i]).norm();
                if moved > obj.max_step_move {
                    return Err(fail(format!(
                        "node {local} moved {moved:.3e} in one step, more than half the shortest rest edge ({:.3e})",
                        obj.max_step_move
                    )));
                }
            }
        }
        Ok(())
    }

    /// Largest |F| and |v| over free (unpinned) nodes.
    pub fn max_force_and_velocity(&self) -> (f64, f64) {
        let p = &self.particles;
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
        let obj = &self.objects[o];
        let x = &self.particles.positions[obj.range.clone()];
        let v = &self.particles.velocities[obj.range.clone()];
        let n = x.len() as f64;
        let centroid = x.iter().sum::<Vec3>() / n;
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
        let max_force = self.particles.forces[obj.range.clone()]
            .iter()
            .map(|f| f.norm())
            .fold(0.0, f64::max);
        ObjectState {
            centroid,
            area,
            volume,
            mean_quality: qsum / obj.mesh.triangles().len() as f64,
            min_quality: qmin,
            mean_sphere_distance,
            energies,
            max_force,
        }
    }

    /// The estimated stable time step: the smallest over objects of the integrator's bound
    /// for that object's summed node stiffness and node mass.
    pub fn stable_dt(&self) -> f64 {
        self.objects
            .iter()
            .map(|o| self.integrator.stable_dt(o.node_stiffness(), o.mass))
            .fold(f64::INFINITY, f64::min)
    }
}
