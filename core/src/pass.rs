//! Element passes: the moduli of one object that work element by element share one pass per
//! element kind.
//!
//! A law of the edges, triangles or hinges computes, for each element, one force per corner.
//! Run law by law, every law gathers the corner positions of every element and then sums its
//! per-corner forces per node: for the nine laws of this crate that is 54 incidence slots per
//! node and six triangle-corner gathers per triangle. A [`ForceSet`] instead runs one pass per
//! element kind: per chunk of elements it gathers the corner positions once
//! ([`parallel::gather_corners`]), lets each law of that kind add its contributions into one
//! per-corner buffer ([`Modulus::add_lane_chunk`], one dynamic call per law per chunk), and
//! finally sums that buffer per node once ([`parallel::gather_lanes`]).
//!
//! NOTE: per node, the pass adds the kind's corner slots in incidence order, and each slot
//! holds the laws' contributions added in the object's modulus order. Neither depends on the
//! chunking or the thread count, so forces stay bit-identical for any number of threads.
//! The bits differ from running the same laws one by one (another summation order).

use crate::error::ModulusError;
use crate::lanes::{LANES, buffer_len, group_len};
use crate::mesh::{Incidence, Mesh};
use crate::modulus::{ForceContext, Modulus, Needs};
use crate::{Vec3, parallel};
use rayon::prelude::*;

/// The element kinds a pass runs over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ElementKind {
    /// Unique edges, corners `a, b` ([`Mesh::edge_lanes`]).
    Edge,
    /// Triangles, corners `a, b, c` ([`Mesh::triangle_lanes`]).
    Triangle,
    /// Hinges, corners `a, b, c, d` ([`Mesh::hinge_lanes`]).
    Hinge,
}

impl ElementKind {
    /// Corners per element.
    pub const fn corners(self) -> usize {
        match self {
            ElementKind::Edge => 2,
            ElementKind::Triangle => 3,
            ElementKind::Hinge => 4,
        }
    }
    /// The element's name in messages ("edge", "triangle", "hinge").
    pub const fn name(self) -> &'static str {
        match self {
            ElementKind::Edge => "edge",
            ElementKind::Triangle => "triangle",
            ElementKind::Hinge => "hinge",
        }
    }
    /// The plural, for effect names ("edges", "triangles", "hinges").
    pub const fn plural(self) -> &'static str {
        match self {
            ElementKind::Edge => "edges",
            ElementKind::Triangle => "triangles",
            ElementKind::Hinge => "hinges",
        }
    }
    fn count(self, mesh: &Mesh) -> usize {
        match self {
            ElementKind::Edge => mesh.edges().len(),
            ElementKind::Triangle => mesh.triangles().len(),
            ElementKind::Hinge => mesh.hinges().len(),
        }
    }
    fn incidence(self, mesh: &Mesh) -> &Incidence {
        match self {
            ElementKind::Edge => mesh.edge_incidence(),
            ElementKind::Triangle => mesh.triangle_incidence(),
            ElementKind::Hinge => mesh.hinge_incidence(),
        }
    }
}

/// One chunk of an element pass, as a law sees it.
#[derive(Debug, Clone, Copy)]
pub struct LaneChunk<'a> {
    /// Index of the chunk's first lane group (elements `LANES · first_group ..`).
    pub first_group: usize,
    /// The corner positions of the chunk's lane groups, in the lane layout of
    /// [`crate::lanes::lane_offset`]; read a group with [`parallel::load_group`].
    pub corners: &'a [f64],
    /// Whether the contribution buffer holds nothing yet (the first law of the pass): then
    /// [`parallel::add_lane_chunk`] writes instead of adding, which spares zeroing it.
    pub overwrite: bool,
}

impl LaneChunk<'_> {
    /// Number of lane groups in the chunk, for `K`-corner elements.
    pub fn groups<const K: usize>(&self) -> usize {
        self.corners.len() / group_len(K)
    }
}

/// Elements per chunk of a pass: the chunk's corner and contribution buffers (≤ 24 KiB
/// each, for hinges) stay in the level-1/level-2 cache while every law of the pass reads
/// and adds to them.
pub const PASS_CHUNK: usize = 256;

/// One step of an object's force evaluation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ForceStep {
    /// A shared pass over one element kind, for these moduli (indices in the object's
    /// modulus order).
    Pass {
        /// The element kind.
        kind: ElementKind,
        /// The moduli of that kind, in the object's order.
        moduli: Vec<usize>,
    },
    /// A modulus that adds its forces on its own ([`Modulus::add_forces`]).
    Alone(usize),
}

/// Per-kind scratch of a pass: the summed contributions (lane layout), and the corner
/// positions of the whole mesh, filled only on the error path.
#[derive(Debug, Default)]
struct Scratch {
    corners: Vec<f64>,
    acc: Vec<f64>,
}

/// The moduli of one object, grouped into element passes (see the module documentation).
#[derive(Debug)]
pub struct ForceSet {
    moduli: Vec<Box<dyn Modulus>>,
    steps: Vec<ForceStep>,
    scratch: Vec<Scratch>,
    needs: Needs,
}

impl ForceSet {
    /// Groups `moduli` of an object with topology `mesh`: one [`ForceStep::Pass`] per
    /// element kind, at the place of the first modulus of that kind, and every other
    /// modulus alone in its place.
    pub fn new(moduli: Vec<Box<dyn Modulus>>, mesh: &Mesh) -> ForceSet {
        let mut steps: Vec<ForceStep> = Vec::new();
        for (i, m) in moduli.iter().enumerate() {
            match m.element_pass() {
                Some(kind) => {
                    let existing = steps.iter_mut().find_map(|s| match s {
                        ForceStep::Pass { kind: k, moduli } if *k == kind => Some(moduli),
                        _ => None,
                    });
                    match existing {
                        Some(list) => list.push(i),
                        None => steps.push(ForceStep::Pass {
                            kind,
                            moduli: vec![i],
                        }),
                    }
                }
                None => steps.push(ForceStep::Alone(i)),
            }
        }
        let scratch = steps
            .iter()
            .map(|s| match s {
                ForceStep::Pass { kind, .. } => {
                    let len = pass_len(*kind, mesh);
                    Scratch {
                        corners: Vec::new(),
                        acc: vec![0.0; len],
                    }
                }
                ForceStep::Alone(_) => Scratch::default(),
            })
            .collect();
        let needs = moduli.iter().fold(Needs::NONE, |n, m| n.union(m.needs()));
        ForceSet {
            moduli,
            steps,
            scratch,
            needs,
        }
    }

    /// The moduli, in the object's order.
    pub fn moduli(&self) -> &[Box<dyn Modulus>] {
        &self.moduli
    }

    /// The union of the moduli's needs.
    pub fn needs(&self) -> Needs {
        self.needs
    }

    /// The steps of one force evaluation, in order.
    pub fn steps(&self) -> &[ForceStep] {
        &self.steps
    }

    /// A name for step `i`: `triangles[local_area_uniform+volume_uniform]` for a pass, the
    /// modulus name for a modulus alone.
    pub fn step_name(&self, i: usize) -> String {
        match &self.steps[i] {
            ForceStep::Pass { kind, moduli } => {
                let names: Vec<&str> = moduli.iter().map(|&m| self.moduli[m].name()).collect();
                format!("{}[{}]", kind.plural(), names.join("+"))
            }
            ForceStep::Alone(m) => self.moduli[*m].name().to_string(),
        }
    }

    /// Adds the forces of step `i` into `forces` (indexed like `ctx.positions`). Fails,
    /// naming the modulus and the element, if a force came out non-finite.
    pub fn run_step(
        &mut self,
        i: usize,
        ctx: &ForceContext<'_>,
        forces: &mut [Vec3],
    ) -> Result<(), ModulusError> {
        match &self.steps[i] {
            ForceStep::Alone(m) => self.moduli[*m].add_forces(ctx, forces),
            ForceStep::Pass { kind, moduli } => run_pass(
                *kind,
                moduli.iter().map(|&m| &*self.moduli[m]),
                ctx,
                &mut self.scratch[i],
                forces,
            ),
        }
    }

    /// Adds the forces of every step into `forces`.
    pub fn add_forces(
        &mut self,
        ctx: &ForceContext<'_>,
        forces: &mut [Vec3],
    ) -> Result<(), ModulusError> {
        for i in 0..self.steps.len() {
            self.run_step(i, ctx, forces)?;
        }
        Ok(())
    }
}

fn pass_len(kind: ElementKind, mesh: &Mesh) -> usize {
    let n = kind.count(mesh);
    match kind {
        ElementKind::Edge => buffer_len::<2>(n),
        ElementKind::Triangle => buffer_len::<3>(n),
        ElementKind::Hinge => buffer_len::<4>(n),
    }
}

/// Scratch for [`add_alone`]: what one law needs to run its pass by itself.
#[derive(Debug, Default)]
pub struct AloneScratch(Scratch);

/// [`Modulus::add_forces`] for a law that joins element passes: runs the pass of its kind
/// with this law alone. `scratch` is resized on first use (allocation-free afterwards).
pub fn add_alone(
    law: &dyn Modulus,
    ctx: &ForceContext<'_>,
    scratch: &mut AloneScratch,
    forces: &mut [Vec3],
) -> Result<(), ModulusError> {
    let kind = law
        .element_pass()
        .expect("add_alone is for laws that declare an element pass");
    let len = pass_len(kind, ctx.mesh);
    let s = &mut scratch.0;
    if s.acc.len() != len {
        s.acc = vec![0.0; len];
    }
    run_pass(kind, std::iter::once(law), ctx, s, forces)
}

fn run_pass<'m>(
    kind: ElementKind,
    laws: impl Iterator<Item = &'m dyn Modulus> + Clone + Send + Sync,
    ctx: &ForceContext<'_>,
    scratch: &mut Scratch,
    forces: &mut [Vec3],
) -> Result<(), ModulusError> {
    match kind {
        ElementKind::Edge => pass::<2>(kind, ctx.mesh.edge_lanes(), laws, ctx, scratch, forces),
        ElementKind::Triangle => {
            pass::<3>(kind, ctx.mesh.triangle_lanes(), laws, ctx, scratch, forces)
        }
        ElementKind::Hinge => pass::<4>(kind, ctx.mesh.hinge_lanes(), laws, ctx, scratch, forces),
    }
}

fn pass<'m, const K: usize>(
    kind: ElementKind,
    table: &[[[u32; LANES]; K]],
    laws: impl Iterator<Item = &'m dyn Modulus> + Clone + Send + Sync,
    ctx: &ForceContext<'_>,
    scratch: &mut Scratch,
    forces: &mut [Vec3],
) -> Result<(), ModulusError> {
    let n = kind.count(ctx.mesh);
    if n == 0 {
        return Ok(());
    }
    let Scratch { corners, acc } = scratch;
    debug_assert_eq!(acc.len(), buffer_len::<K>(n));
    let step = group_len(K) * PASS_CHUNK / LANES;
    acc.par_chunks_mut(step).enumerate().for_each(|(c, acc)| {
        let first_group = c * PASS_CHUNK / LANES;
        CORNERS.with_borrow_mut(|xs| {
            // NOTE: one buffer per worker thread, reused chunk after chunk, so the corner
            // positions stay in the cache and are never written back to memory.
            if xs.len() < step {
                xs.resize(step, 0.0);
            }
            let xs = &mut xs[..acc.len()];
            parallel::gather_corners::<K>(table, ctx.positions, first_group, xs);
            let mut chunk = LaneChunk {
                first_group,
                corners: xs,
                overwrite: true,
            };
            for law in laws.clone() {
                law.add_lane_chunk(ctx, &chunk, acc);
                chunk.overwrite = false;
            }
        });
    });
    if parallel::gather_lanes(kind.incidence(ctx.mesh), acc, forces) {
        return Ok(());
    }
    corners.resize(acc.len(), 0.0);
    parallel::gather_corners::<K>(table, ctx.positions, 0, corners);
    Err(diagnose::<K>(kind, laws, ctx, corners, acc, n))
}

thread_local! {
    /// The corner positions of the chunk a worker thread is on ([`pass`]).
    static CORNERS: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Names the first law of a failed pass whose own contributions are not finite, and its
/// first such element (the error path: recomputes law by law).
fn diagnose<'m, const K: usize>(
    kind: ElementKind,
    laws: impl Iterator<Item = &'m dyn Modulus> + Clone,
    ctx: &ForceContext<'_>,
    corners: &[f64],
    acc: &[f64],
    n: usize,
) -> ModulusError {
    let mut first_name = "";
    for law in laws {
        if first_name.is_empty() {
            first_name = law.name();
        }
        let mut own = vec![0.0; acc.len()];
        let chunk = LaneChunk {
            first_group: 0,
            corners,
            overwrite: true,
        };
        law.add_lane_chunk(ctx, &chunk, &mut own);
        if let Some(index) = parallel::first_non_finite_lanes::<K>(&own, n) {
            return ModulusError::Degenerate {
                modulus: law.name(),
                element: kind.name(),
                index,
            };
        }
    }
    ModulusError::Degenerate {
        modulus: first_name,
        element: kind.name(),
        index: parallel::first_non_finite_lanes::<K>(acc, n).unwrap_or(0),
    }
}
