//! Parallel over objects: the per-object effects of a step (reductions, force steps, walls)
//! of many objects run as one parallel region, one rayon task per object.
//!
//! The plan lists every object's effects one object after another (`OBJECT/quantities`, its
//! force steps, `OBJECT/walls[..]`), and a step runs them in that order. An object's effects
//! read its own positions and velocities and write only its own forces, reductions and walls
//! cache, so objects can run at the same time: the work is split in halves of the object list
//! (`rayon::join`, down to one object per task, no allocation), each object runs its effects
//! in plan order exactly as the serial step does, and every force gets the same additions in
//! the same order. The bits are therefore those of the serial step, for any number of threads
//! (tested on a multi-object scene with 1 and 2 threads, and against the serial step).
//!
//! A big object still uses both cores inside its element passes (core's fixed-chunk passes,
//! from [`oif_core::parallel::PARALLEL_MIN_ITEMS`] elements): the region over objects and the
//! chunks inside an object nest in the same pool.
//!
//! The choice ([`ObjectBlock::plan`]): a scene runs its objects in parallel when it has two or
//! more, together at least [`PARALLEL_MIN_OBJECT_NODES`] nodes, and more than one thread.
//!
//! **The coupling alongside.** When the stage right after the objects' effects is a coupling's
//! exchange that does not read the node forces ([`Coupling::reads_forces`]: friction), the
//! exchange runs at the same time as the objects' effects (`rayon::join`, the exchange on the
//! calling thread, where the fluid was just stepped): it adds its drag into a buffer of −0
//! instead of into the forces, and the buffer is added to the forces afterwards, node by node,
//! which is the one addition the exchange made in place (−0 + x = x for every x, so the buffer
//! holds the drag's bits). The exchange reads positions, velocities and the fluid, and writes
//! the buffer and the fluid's pending forces; the objects read positions and velocities and
//! write the forces: nothing one writes is read by the other. From
//! [`ALONGSIDE_MIN_NODES`] nodes over all objects, with more than one thread.
//!
//! [`Coupling::reads_forces`]: oif_integrators::coupling::Coupling::reads_forces

use super::{Object, WALLS_HINT};
use crate::error::{MEMBRANE_HINT, Unstable, UnstableKind};
use crate::plan::{CouplingHalf, EffectKind, Plan, Stage};
use oif_core::{ForceContext, Vec3};
use oif_integrators::coupling::Coupling;
use oif_integrators::lb::PeriodicShape;
use std::ops::Range;
use std::time::Instant;

/// Membrane nodes (over all objects) from which the objects of a step run in parallel.
///
/// NOTE: a region over objects costs a few microseconds (one `rayon::join` per object) against
/// ≈ 60 µs of force work per 642-node cell (docs/perf-log/forces.md), so two
/// such cells qualify. This is an estimate, not a measured crossover: on the saturated host of
/// its sitting `oif bench suspension --cells 2` against `--serial-objects` showed only noise
/// (docs/perf-log/suspensions.md); measure it again on a quiet host.
pub const PARALLEL_MIN_OBJECT_NODES: usize = 1024;

/// Membrane nodes (over all objects) from which a coupling that does not read the forces runs
/// alongside the objects' effects. Measured on a quiet host (docs/perf-log/coupled-scenes.md, § The
/// coupling alongside the membranes): `espresso/motivation` (374 nodes) and
/// `espresso/motivation-4.2` (748) both gain; scenes below it were not measured.
pub const ALONGSIDE_MIN_NODES: usize = 256;

/// Fluid nodes from which the LB streams in parallel when the coupling runs alongside the
/// membranes (the LB's own threshold is `lb::stream::PARALLEL_MIN_NODES` = 16,384): the
/// worker that ran the membranes is still awake when the fluid's step starts. Measured on a
/// quiet host (docs/perf-log/coupled-scenes.md, § The coupling alongside the membranes): the LB of
/// `espresso/motivation-4.2` (3,016 fluid nodes) gains, that of `espresso/motivation` (928)
/// does not; this lies between them.
pub const ALONGSIDE_LB_MIN_NODES: usize = 2048;

/// The stages of a step that run as one region over objects, and which effects belong to
/// which object.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ObjectBlock {
    /// Stages `stages` of the plan's step are exactly the objects' effects, in plan order.
    pub(super) stages: Range<usize>,
    /// The effects of object `o`, `effects[o]`: contiguous, ascending, one object after
    /// another.
    pub(super) effects: Vec<Range<usize>>,
    /// Whether the objects run in parallel over objects; otherwise one after another.
    pub(super) parallel: bool,
    /// Whether the next stage, `stages.end`, is a coupling exchange that runs alongside the
    /// objects (module docs).
    pub(super) alongside: bool,
}

impl ObjectBlock {
    /// The block of `plan`'s step over `objects`, if the scene is worth running in parallel
    /// over objects ([`PARALLEL_MIN_OBJECT_NODES`]) or with its coupling alongside
    /// ([`ALONGSIDE_MIN_NODES`]), and its plan has the shape this module relies on (the
    /// object effects one run of consecutive stages, grouped by object in object order, and
    /// the objects' particle ranges ascending); `None` otherwise, and the step runs its stages
    /// one by one.
    pub(super) fn plan(
        plan: &Plan,
        objects: &[Object],
        coupling: Option<&dyn Coupling>,
    ) -> Option<ObjectBlock> {
        if rayon::current_num_threads() < 2 {
            return None;
        }
        let nodes: usize = objects.iter().map(|o| o.range.len()).sum();
        let parallel = objects.len() >= 2 && nodes >= PARALLEL_MIN_OBJECT_NODES;
        let mut block = Self::of(plan, objects)?;
        block.parallel = parallel;
        block.alongside =
            nodes >= ALONGSIDE_MIN_NODES && Self::coupling_next(plan, &block, coupling);
        (block.parallel || block.alongside).then_some(block)
    }

    /// [`ObjectBlock::of`] with the coupling alongside whenever the plan allows it, whatever
    /// the work size and the number of threads (for tests and benchmarks).
    pub(super) fn forced(
        plan: &Plan,
        objects: &[Object],
        coupling: Option<&dyn Coupling>,
    ) -> Option<ObjectBlock> {
        let mut block = Self::of(plan, objects)?;
        block.alongside = Self::coupling_next(plan, &block, coupling);
        Some(block)
    }

    /// Whether the stage after `block` is the exchange of a coupling that does not read the
    /// forces.
    fn coupling_next(plan: &Plan, block: &ObjectBlock, coupling: Option<&dyn Coupling>) -> bool {
        let exchange = match plan.stages().get(block.stages.end) {
            Some(&Stage::Run(e)) => matches!(
                plan.effects()[e].kind,
                EffectKind::Coupling {
                    half: CouplingHalf::Exchange
                }
            ),
            _ => false,
        };
        exchange && coupling.is_some_and(|c| !c.reads_forces())
    }

    /// The block of `plan`'s step whatever the work size, its objects in parallel, without the
    /// coupling alongside (see [`ObjectBlock::plan`]).
    fn of(plan: &Plan, objects: &[Object]) -> Option<ObjectBlock> {
        let object_of = |s: &Stage| match *s {
            Stage::Run(e) => match plan.effects()[e].kind {
                EffectKind::Quantities { object, .. }
                | EffectKind::Forces { object, .. }
                | EffectKind::Walls { object } => Some((e, object)),
                _ => None,
            },
            _ => None,
        };
        let stages = plan.stages();
        let start = stages.iter().position(|s| object_of(s).is_some())?;
        let end = start
            + stages[start..]
                .iter()
                .take_while(|s| object_of(s).is_some())
                .count();
        // Nothing of an object may run outside the block.
        if stages[end..].iter().any(|s| object_of(s).is_some()) {
            return None;
        }
        let mut effects: Vec<Range<usize>> = vec![0..0; objects.len()];
        let mut last: Option<(usize, usize)> = None;
        for (e, o) in stages[start..end].iter().filter_map(object_of) {
            match last {
                None => effects[o] = e..e + 1,
                Some((pe, po)) if pe + 1 == e && po == o => effects[o].end = e + 1,
                Some((pe, po)) if pe + 1 == e && po < o && effects[o].start == effects[o].end => {
                    effects[o] = e..e + 1
                }
                _ => return None,
            }
            last = Some((e, o));
        }
        // Empty ranges (objects without effects) sit where their object would start, so that
        // the effect ranges split the timing slots like the particle ranges split the forces.
        let mut next = effects.iter().find(|r| r.start < r.end)?.start;
        for r in &mut effects {
            if r.start == r.end {
                *r = next..next;
            }
            next = r.end;
        }
        let ascending = objects
            .windows(2)
            .all(|w| w[0].range.end <= w[1].range.start)
            && effects.windows(2).all(|w| w[0].end == w[1].start);
        ascending.then_some(ObjectBlock {
            stages: start..end,
            effects,
            parallel: true,
            alongside: false,
        })
    }
}

/// What every object's task reads.
pub(super) struct Shared<'a> {
    pub(super) plan: &'a Plan,
    pub(super) positions: &'a [Vec3],
    pub(super) velocities: &'a [Vec3],
    pub(super) boundaries: &'a [PeriodicShape],
    pub(super) effects: &'a [Range<usize>],
    /// The step being taken (for the errors).
    pub(super) step: u64,
}

/// Runs the effects of `objects` (objects `first..` of the scene) in parallel: `forces`
/// starts at particle `forces_at`, `seconds` and `runs` at effect `effects_at`. Of several
/// failing objects, the first in object order is reported (what the serial step reports).
#[allow(clippy::too_many_arguments)]
pub(super) fn run(
    shared: &Shared<'_>,
    objects: &mut [Object],
    first: usize,
    forces: &mut [Vec3],
    forces_at: usize,
    seconds: &mut [f64],
    runs: &mut [u64],
    effects_at: usize,
) -> Result<(), Unstable> {
    match objects.len() {
        0 => Ok(()),
        1 => run_at(
            shared,
            &mut objects[0],
            first,
            forces,
            forces_at,
            seconds,
            runs,
            effects_at,
        ),
        n => {
            let mid = n / 2;
            let (lo, hi) = objects.split_at_mut(mid);
            let f_split = hi[0].range.start;
            let (f_lo, f_hi) = forces.split_at_mut(f_split - forces_at);
            let e_split = shared.effects[first + mid].start;
            let (s_lo, s_hi) = seconds.split_at_mut(e_split - effects_at);
            let (r_lo, r_hi) = runs.split_at_mut(e_split - effects_at);
            let (a, b) = rayon::join(
                || run(shared, lo, first, f_lo, forces_at, s_lo, r_lo, effects_at),
                || run(shared, hi, first + mid, f_hi, f_split, s_hi, r_hi, e_split),
            );
            a.and(b)
        }
    }
}

/// [`run`] of all the scene's objects one after another, on the calling thread (the same
/// bits).
#[allow(clippy::too_many_arguments)]
pub(super) fn run_serial(
    shared: &Shared<'_>,
    objects: &mut [Object],
    forces: &mut [Vec3],
    forces_at: usize,
    seconds: &mut [f64],
    runs: &mut [u64],
    effects_at: usize,
) -> Result<(), Unstable> {
    for (o, obj) in objects.iter_mut().enumerate() {
        run_at(shared, obj, o, forces, forces_at, seconds, runs, effects_at)?;
    }
    Ok(())
}

/// [`run_one`] of object `obj`, the scene's object `o`, on its parts of `forces` (which start
/// at particle `forces_at`) and of `seconds` and `runs` (which start at effect `effects_at`).
#[allow(clippy::too_many_arguments)]
fn run_at(
    shared: &Shared<'_>,
    obj: &mut Object,
    o: usize,
    forces: &mut [Vec3],
    forces_at: usize,
    seconds: &mut [f64],
    runs: &mut [u64],
    effects_at: usize,
) -> Result<(), Unstable> {
    let r = obj.range.clone();
    let e = shared.effects[o].clone();
    let at = e.start - effects_at..e.end - effects_at;
    run_one(
        shared,
        obj,
        &mut forces[r.start - forces_at..r.end - forces_at],
        &mut seconds[at.clone()],
        &mut runs[at],
        e.start,
    )
}

/// Runs object `obj`'s effects (`effects_at..`, their timing slots `seconds` and `runs`) in
/// plan order, as the serial step's arms do, adding into its own `forces`.
fn run_one(
    shared: &Shared<'_>,
    obj: &mut Object,
    forces: &mut [Vec3],
    seconds: &mut [f64],
    runs: &mut [u64],
    effects_at: usize,
) -> Result<(), Unstable> {
    let r = obj.range.clone();
    let positions = &shared.positions[r.clone()];
    let velocities = &shared.velocities[r];
    let fail = |name: &str, detail: String, hint: &str| Unstable {
        step: shared.step,
        object: name.into(),
        fluid: false,
        detail,
        hint: hint.into(),
        kind: UnstableKind::BlowUp,
    };
    for (k, (s, n)) in seconds.iter_mut().zip(runs.iter_mut()).enumerate() {
        let e = effects_at + k;
        let _span =
            tracing::debug_span!(target: "oif", "effect", name = %shared.plan.effects()[e].name)
                .entered();
        let t0 = Instant::now();
        let result = match shared.plan.effects()[e].kind {
            EffectKind::Quantities { needs, .. } => {
                obj.quantities = obj.forces.quantities(&obj.mesh, positions, needs);
                Ok(())
            }
            EffectKind::Forces { step, .. } => {
                let ctx = ForceContext {
                    mesh: &obj.mesh,
                    rest: &obj.rest,
                    positions,
                    velocities,
                    object: &obj.quantities,
                };
                obj.forces
                    .run_step(step, &ctx, forces)
                    .map_err(|err| fail(&obj.name, err.to_string(), MEMBRANE_HINT))
            }
            EffectKind::Walls { .. } => {
                let walls = obj
                    .walls
                    .as_ref()
                    .expect("the plan has walls for this object");
                walls
                    .add_forces_cached(positions, shared.boundaries, forces, &mut obj.walls_cache)
                    .map_err(|err| fail(&obj.name, err.to_string(), WALLS_HINT))
            }
            _ => unreachable!("an object block holds only object effects"),
        };
        *s += t0.elapsed().as_secs_f64();
        *n += 1;
        result?;
    }
    Ok(())
}
