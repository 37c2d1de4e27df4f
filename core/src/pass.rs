//! Element passes: the moduli of one object that work element by element share one pass per
//! element kind.
//!
//! A law of the edges, triangles or hinges computes, for each element, one force per corner.
//! Run law by law, every law gathers the corner positions of every element and then sums its
//! per-corner forces per node: for the nine laws of this crate that is 54 incidence slots per
//! node and six triangle-corner gathers per triangle. A [`ForceSet`] instead runs one pass per
//! element kind (on a closed mesh one pass over the hinges for all three kinds, see
//! [`ForceSet::new`]): per chunk of elements it gathers the corner positions once
//! ([`parallel::gather_corners`]), lets each law of the pass add its contributions into one
//! per-corner buffer ([`Modulus::add_lane_chunk`], one dynamic call per law per chunk), and
//! adds that buffer into the node forces. The buffers belong to the worker thread and stay
//! in the level-1 cache.
//!
//! NOTE: chunks run in parallel only when they share no node ([`ChunkColors`]), so a node
//! receives its contributions in an order fixed by the mesh: color by color, then in element
//! and corner order, each slot holding the laws' contributions added in the pass's law order
//! ([`ForceStep::Pass`]). Neither depends on the thread count, so forces stay bit-identical for any number of
//! threads. The bits differ from running the same laws one by one (another summation order).

use crate::error::ModulusError;
use crate::frame::{self, FrameNeeds};
use crate::lanes::{LANES, buffer_len, group_len};
use crate::mesh::Mesh;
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
    /// How many of the pass's elements are (or carry) triangles: elements `0 .. triangles`.
    /// All of them in a triangle pass; in a hinge pass on a mesh whose triangles lead its
    /// hinges ([`Mesh::triangles_lead_hinges`]), the number of triangles, hinge `j` carrying
    /// triangle `j` as its corners `a, b, c` (a triangle law adds nothing past them); 0
    /// otherwise.
    pub triangles: usize,
    /// Corners per element of the pass, `K` of the lane layout of `corners` and of the
    /// contribution buffer: at least the law's own (an edge law runs in the hinge pass of a
    /// closed mesh, whose hinge `i` has edge `i` as corners `a, b`; the law then reads and adds
    /// to the first two corners only).
    pub group_corners: usize,
    /// In a pass where two or more triangle laws declared [`Modulus::triangle_frame`], the
    /// frames of the chunk's lane groups that hold triangles ([`crate::frame`]; group `g` of
    /// the mesh at `g − first_group`), holding the union of the declarations; empty
    /// otherwise (a law then computes its own, [`crate::frame::FrameX4::get`]).
    pub frames: &'a [f64],
}

/// Elements per chunk of a pass: the chunk's corner and contribution buffers (12 KiB each
/// for hinges) and triangle frames (17 KiB) stay in the level-1 cache while every law of the
/// pass reads and adds to them (64 and 256 were no faster on one thread, measured again after
/// the passes merged), and a color holds enough chunks to keep two threads busy (on 10,242 nodes, 128 gave
/// two threads ≈ 122 ns per vertex where 256 gave ≈ 148, with one thread unchanged).
pub const PASS_CHUNK: usize = 128;

/// One step of an object's force evaluation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ForceStep {
    /// A shared pass over the elements of one kind, for these moduli (indices in the
    /// object's modulus order).
    Pass {
        /// The element kind the pass runs over (hinges, when edge or triangle laws join it).
        kind: ElementKind,
        /// The moduli of the pass, in the order they run: hinge laws, edge laws, triangle
        /// laws, each in the object's order.
        moduli: Vec<usize>,
    },
    /// A modulus that adds its forces on its own ([`Modulus::add_forces`]).
    Alone(usize),
}

/// The moduli of one object, grouped into element passes (see the module documentation).
#[derive(Debug)]
pub struct ForceSet {
    moduli: Vec<Box<dyn Modulus>>,
    steps: Vec<ForceStep>,
    needs: Needs,
    nodes: usize,
}

impl ForceSet {
    /// Groups `moduli` of an object with topology `mesh`: one [`ForceStep::Pass`] per
    /// element kind, at the place of the first modulus of that kind, and every other
    /// modulus alone in its place. On a closed mesh, whose hinge `i` has edge `i` as its
    /// corners `a, b` and whose first hinges carry the triangles
    /// ([`Mesh::triangles_lead_hinges`]), the edge and triangle laws join the hinge pass when
    /// there is one, after its hinge laws: that spares a corner gather and a scatter per edge
    /// and per triangle.
    pub fn new(moduli: Vec<Box<dyn Modulus>>, mesh: &Mesh) -> ForceSet {
        let has = |kind| moduli.iter().any(|m| m.element_pass() == Some(kind));
        let edges_in_hinges = mesh.hinges().len() == mesh.edges().len()
            && has(ElementKind::Edge)
            && has(ElementKind::Hinge);
        let triangles_in_hinges =
            mesh.triangles_lead_hinges() && has(ElementKind::Triangle) && has(ElementKind::Hinge);
        let mut steps: Vec<ForceStep> = Vec::new();
        for (i, m) in moduli.iter().enumerate() {
            match m.element_pass() {
                Some(kind) => {
                    let kind = match kind {
                        ElementKind::Edge if edges_in_hinges => ElementKind::Hinge,
                        ElementKind::Triangle if triangles_in_hinges => ElementKind::Hinge,
                        kind => kind,
                    };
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
        // NOTE: in a shared pass over hinges the hinge laws go first, so that the first law
        // (which writes rather than adds) fills every corner of the contribution buffer; then
        // the edge laws, then the triangle laws.
        for step in &mut steps {
            if let ForceStep::Pass { moduli: list, .. } = step {
                list.sort_by_key(|&m| match moduli[m].element_pass() {
                    Some(ElementKind::Hinge) => 0,
                    Some(ElementKind::Edge) => 1,
                    _ => 2,
                });
            }
        }
        let needs = moduli.iter().fold(Needs::NONE, |n, m| n.union(m.needs()));
        ForceSet {
            moduli,
            steps,
            needs,
            nodes: mesh.nodes(),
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

    /// A name for step `i`: `triangles[local_area_uniform+volume_uniform]` for a pass
    /// (`edges+triangles+hinges[..]` when edge and triangle laws share the hinge pass), the
    /// modulus name for a modulus alone.
    pub fn step_name(&self, i: usize) -> String {
        match &self.steps[i] {
            ForceStep::Pass { moduli, .. } => {
                let names: Vec<&str> = moduli.iter().map(|&m| self.moduli[m].name()).collect();
                let mut kinds: Vec<&str> = Vec::new();
                for k in [ElementKind::Edge, ElementKind::Triangle, ElementKind::Hinge] {
                    if moduli
                        .iter()
                        .any(|&m| self.moduli[m].element_pass() == Some(k))
                    {
                        kinds.push(k.plural());
                    }
                }
                format!("{}[{}]", kinds.join("+"), names.join("+"))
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
        assert_eq!(forces.len(), self.nodes, "forces of another object's size");
        match &self.steps[i] {
            ForceStep::Alone(m) => self.moduli[*m].add_forces(ctx, forces),
            ForceStep::Pass { kind, moduli } => {
                run_pass(*kind, moduli.iter().map(|&m| &*self.moduli[m]), ctx, forces)
            }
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

/// [`Modulus::add_forces`] for a law that joins element passes: runs the pass of its kind
/// with this law alone.
pub fn add_alone(
    law: &dyn Modulus,
    ctx: &ForceContext<'_>,
    forces: &mut [Vec3],
) -> Result<(), ModulusError> {
    let kind = law
        .element_pass()
        .expect("add_alone is for laws that declare an element pass");
    run_pass(kind, std::iter::once(law), ctx, forces)
}

fn run_pass<'m>(
    kind: ElementKind,
    laws: impl Iterator<Item = &'m dyn Modulus> + Clone + Send + Sync,
    ctx: &ForceContext<'_>,
    forces: &mut [Vec3],
) -> Result<(), ModulusError> {
    match kind {
        ElementKind::Edge => pass::<2>(kind, ctx.mesh.edge_lanes(), laws, ctx, forces),
        ElementKind::Triangle => pass::<3>(kind, ctx.mesh.triangle_lanes(), laws, ctx, forces),
        ElementKind::Hinge => pass::<4>(kind, ctx.mesh.hinge_lanes(), laws, ctx, forces),
    }
}

fn pass<'m, const K: usize>(
    kind: ElementKind,
    table: &[[[u32; LANES]; K]],
    laws: impl Iterator<Item = &'m dyn Modulus> + Clone + Send + Sync,
    ctx: &ForceContext<'_>,
    forces: &mut [Vec3],
) -> Result<(), ModulusError> {
    let n = kind.count(ctx.mesh);
    if n == 0 {
        return Ok(());
    }
    assert_eq!(forces.len(), ctx.mesh.nodes());
    // NOTE: frames are shared through memory only when two laws or more read them; a single
    // one computes its own ([`frame::FrameX4::get`]).
    let framed = laws
        .clone()
        .filter(|law| law.element_pass() == Some(ElementKind::Triangle))
        .filter(|law| law.triangle_frame().any());
    let frame_needs = if framed.clone().count() >= 2 {
        framed.fold(FrameNeeds::NONE, |f, law| f.union(law.triangle_frame()))
    } else {
        FrameNeeds::NONE
    };
    let triangles = match kind {
        ElementKind::Triangle => n,
        ElementKind::Hinge if ctx.mesh.triangles_lead_hinges() => ctx.mesh.triangles().len(),
        _ => 0,
    };
    // Lane groups `.. triangle_groups` hold triangles: only these need frames.
    let triangle_groups = triangles.div_ceil(LANES);
    let per_chunk = PASS_CHUNK / LANES;
    let out = SharedForces {
        ptr: forces.as_mut_ptr(),
        len: forces.len(),
    };
    let run = |c: u32| {
        let first_group = c as usize * per_chunk;
        let groups = &table[first_group..(first_group + per_chunk).min(table.len())];
        let len = groups.len() * group_len(K);
        SCRATCH.with_borrow_mut(|(xs, acc, frames)| {
            // NOTE: one set of buffers per worker thread, reused chunk after chunk, so the
            // corner positions, frames and contributions stay in the level-1 cache.
            if xs.len() < len {
                xs.resize(len, 0.0);
                acc.resize(len, 0.0);
            }
            let (xs, acc) = (&mut xs[..len], &mut acc[..len]);
            parallel::gather_corners::<K>(table, ctx.positions, first_group, xs);
            let framed = triangle_groups
                .saturating_sub(first_group)
                .min(groups.len());
            let frames = if frame_needs.any() && framed > 0 {
                let flen = frame::frames_len(framed);
                if frames.len() < flen {
                    frames.resize(flen, 0.0);
                }
                frame::fill_frames(xs, K, frame_needs, &mut frames[..flen]);
                &frames[..flen]
            } else {
                &[][..]
            };
            let mut chunk = LaneChunk {
                first_group,
                corners: xs,
                overwrite: true,
                frames,
                triangles,
                group_corners: K,
            };
            for law in laws.clone() {
                law.add_lane_chunk(ctx, &chunk, acc);
                chunk.overwrite = false;
            }
            scatter(groups, acc, n - first_group * LANES, &out);
        });
    };
    // NOTE: the chunks of a color share no node, so whether they run in parallel or one after
    // the other does not change a bit; a small pass runs on the calling thread
    // ([`parallel::worth_parallel`]).
    let parallel = parallel::worth_parallel(n);
    for chunks in ctx.mesh.pass_colors(kind).colors() {
        if !parallel || chunks.len() < 2 {
            chunks.iter().for_each(|&c| run(c));
            continue;
        }
        chunks.par_iter().for_each(|&c| run(c));
    }
    if forces.iter().all(|f| f.iter().all(|c| c.is_finite())) {
        return Ok(());
    }
    let mut corners = vec![0.0; buffer_len::<K>(n)];
    parallel::gather_corners::<K>(table, ctx.positions, 0, &mut corners);
    let mut frames = Vec::new();
    if frame_needs.any() {
        frames = vec![0.0; frame::frames_len(triangle_groups)];
        frame::fill_frames(&corners, K, frame_needs, &mut frames);
    }
    Err(diagnose::<K>(
        kind, laws, ctx, &corners, &frames, triangles, n,
    ))
}
/// Names the first law of a failed pass whose own contributions are not finite, and its
/// first such element (the error path: recomputes law by law).
fn diagnose<'m, const K: usize>(
    kind: ElementKind,
    laws: impl Iterator<Item = &'m dyn Modulus> + Clone,
    ctx: &ForceContext<'_>,
    corners: &[f64],
    frames: &[f64],
    triangles: usize,
    n: usize,
) -> ModulusError {
    let mut sum = vec![0.0; corners.len()];
    let mut first_name = "";
    for law in laws {
        if first_name.is_empty() {
            first_name = law.name();
        }
        let mut own = vec![0.0; corners.len()];
        let chunk = LaneChunk {
            first_group: 0,
            corners,
            overwrite: true,
            frames,
            triangles,
            group_corners: K,
        };
        law.add_lane_chunk(ctx, &chunk, &mut own);
        for (s, o) in sum.iter_mut().zip(&own) {
            *s += o;
        }
        if let Some(index) = parallel::first_non_finite_lanes::<K>(&own, n) {
            // NOTE: an edge law in a hinge pass: hinge `index` is edge `index`.
            return ModulusError::Degenerate {
                modulus: law.name(),
                element: law.element_pass().unwrap_or(kind).name(),
                index,
            };
        }
    }
    ModulusError::Degenerate {
        modulus: first_name,
        element: kind.name(),
        index: parallel::first_non_finite_lanes::<K>(&sum, n).unwrap_or(0),
    }
}

thread_local! {
    /// The corner positions, the contributions and the triangle frames of the chunk a
    /// worker thread is on.
    static SCRATCH: std::cell::RefCell<(Vec<f64>, Vec<f64>, Vec<f64>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new(), Vec::new())) };
}

/// The chunks of [`PASS_CHUNK`] elements of one kind, grouped in colors so that no two chunks
/// of one color share a node. A pass runs the colors one after the other and the chunks of a
/// color in parallel, each adding its contributions straight into the node forces.
///
/// NOTE: a node thus receives its contributions color by color, and within a chunk in
/// element and corner order: an order fixed by the mesh alone, so the forces have the same
/// bits for any number of threads. Colors are assigned greedily in chunk order; element
/// orders with spatial locality (such as subdivided meshes) need a handful.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ChunkColors {
    colors: Vec<Vec<u32>>,
}

impl ChunkColors {
    /// Colors the chunks of the lane table `table` of a mesh with `nodes` nodes.
    pub fn new<const K: usize>(table: &[[[u32; LANES]; K]], nodes: usize) -> ChunkColors {
        let per_chunk = PASS_CHUNK / LANES;
        let mut used = vec![0u64; nodes];
        let mut colors: Vec<Vec<u32>> = Vec::new();
        for (c, groups) in table.chunks(per_chunk).enumerate() {
            let corners = || groups.iter().flatten().flatten().map(|&v| v as usize);
            let forbidden = corners().fold(0u64, |m, v| m | used[v]);
            let color = if forbidden == u64::MAX {
                // More than 64 colors (an element order without locality): a color of its own.
                colors.len().max(64)
            } else {
                let color = forbidden.trailing_ones() as usize;
                for v in corners() {
                    used[v] |= 1 << color;
                }
                color
            };
            if color >= colors.len() {
                colors.resize(color + 1, Vec::new());
            }
            colors[color].push(c as u32);
        }
        colors.retain(|c| !c.is_empty());
        ChunkColors { colors }
    }

    /// The chunk indices of each color, in the order the pass runs them.
    pub fn colors(&self) -> &[Vec<u32>] {
        &self.colors
    }
}

/// The node forces of an object, written by the chunks of one color at once.
struct SharedForces {
    ptr: *mut Vec3,
    len: usize,
}

// SAFETY: `SharedForces` is only used by `pass`, where the chunks running at the same time
// belong to one color and so write disjoint sets of nodes ([`ChunkColors`]); `scatter`
// checks every index against `len`.
#[allow(unsafe_code)]
unsafe impl Sync for SharedForces {}

/// Adds the contributions of a chunk (`groups` of its lane table, `acc` in the lane layout)
/// to the node forces; `valid` elements from the chunk's first one are real (the last group
/// may be padded).
#[inline]
fn scatter<const K: usize>(
    groups: &[[[u32; LANES]; K]],
    acc: &[f64],
    valid: usize,
    out: &SharedForces,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above); the other conditions are those of
        // this function.
        #[allow(unsafe_code)]
        unsafe {
            scatter_avx2(groups, acc, valid, out)
        };
        return;
    }
    scatter_portable(groups, acc, valid, out);
}

/// [`scatter`] for any CPU.
#[inline]
fn scatter_portable<const K: usize>(
    groups: &[[[u32; LANES]; K]],
    acc: &[f64],
    valid: usize,
    out: &SharedForces,
) {
    for (g, (t, group)) in groups
        .iter()
        .zip(acc.chunks_exact(group_len(K)))
        .enumerate()
    {
        let lanes = valid.saturating_sub(g * LANES).min(LANES);
        for (k, nodes) in t.iter().enumerate() {
            let o = 3 * LANES * k;
            for (l, &node) in nodes.iter().enumerate().take(lanes) {
                let node = node as usize;
                assert!(node < out.len);
                let v = Vec3::new(group[o + l], group[o + LANES + l], group[o + 2 * LANES + l]);
                // SAFETY: `node < len`, and no other thread writes `node` meanwhile: the
                // chunks running concurrently share no node (see `SharedForces`).
                #[allow(unsafe_code)]
                unsafe {
                    *out.ptr.add(node) += v;
                }
            }
        }
    }
}

/// [`scatter`] with AVX2: the x, y and z vectors of a lane group's corner become four
/// (x, y) pairs and four z with a few shuffles, each added to its node with two vector
/// additions. The additions, and their order, are those of [`scatter_portable`]: same bits.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
#[target_feature(enable = "avx2")]
unsafe fn scatter_avx2<const K: usize>(
    groups: &[[[u32; LANES]; K]],
    acc: &[f64],
    valid: usize,
    out: &SharedForces,
) {
    use std::arch::x86_64::*;
    let whole = (valid / LANES).min(groups.len());
    for (t, group) in groups[..whole].iter().zip(acc.chunks_exact(group_len(K))) {
        for (k, nodes) in t.iter().enumerate() {
            let src = &group[3 * LANES * k..3 * LANES * (k + 1)];
            let add = |node: u32, xy: __m128d, z: __m128d| {
                let node = node as usize;
                assert!(node < out.len);
                // SAFETY: `node < len`, and no other thread writes `node` meanwhile (see
                // `SharedForces`); a `Vec3` is three contiguous `f64`: the loads and stores
                // touch elements 0–1 and 2 of it.
                unsafe {
                    let p = (*out.ptr.add(node)).as_mut_ptr();
                    _mm_storeu_pd(p, _mm_add_pd(_mm_loadu_pd(p), xy));
                    _mm_store_sd(p.add(2), _mm_add_sd(_mm_load_sd(p.add(2)), z));
                }
            };
            // SAFETY: AVX2 is enabled; `src` holds 12 `f64`, read as 0–3, 4–7 and 8–11.
            let (xs, ys, zs) = unsafe {
                let s = src.as_ptr();
                (
                    _mm256_loadu_pd(s),
                    _mm256_loadu_pd(s.add(LANES)),
                    _mm256_loadu_pd(s.add(2 * LANES)),
                )
            };
            let lo = _mm256_unpacklo_pd(xs, ys); // x0 y0 x2 y2
            let hi = _mm256_unpackhi_pd(xs, ys); // x1 y1 x3 y3
            let (z01, z23) = (_mm256_castpd256_pd128(zs), _mm256_extractf128_pd(zs, 1));
            add(nodes[0], _mm256_castpd256_pd128(lo), z01);
            add(
                nodes[1],
                _mm256_castpd256_pd128(hi),
                _mm_unpackhi_pd(z01, z01),
            );
            add(nodes[2], _mm256_extractf128_pd(lo, 1), z23);
            add(
                nodes[3],
                _mm256_extractf128_pd(hi, 1),
                _mm_unpackhi_pd(z23, z23),
            );
        }
    }
    if whole < groups.len() {
        let rest = &acc[whole * group_len(K)..];
        scatter_portable(&groups[whole..], rest, valid - whole * LANES, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Surface, shapes};

    fn check<const K: usize>(table: &[[[u32; LANES]; K]], colors: &ChunkColors, nodes: usize) {
        let per_chunk = PASS_CHUNK / LANES;
        let mut seen = vec![false; table.len().div_ceil(per_chunk)];
        for color in colors.colors() {
            let mut owner = vec![u32::MAX; nodes];
            for &c in color {
                assert!(
                    !std::mem::replace(&mut seen[c as usize], true),
                    "chunk {c} twice"
                );
                for &v in table
                    .chunks(per_chunk)
                    .nth(c as usize)
                    .unwrap()
                    .iter()
                    .flatten()
                    .flatten()
                {
                    let o = &mut owner[v as usize];
                    assert!(
                        *o == u32::MAX || *o == c,
                        "chunks {o} and {c} share node {v}"
                    );
                    *o = c;
                }
            }
        }
        assert!(seen.iter().all(|&s| s), "a chunk has no color");
    }

    /// The shuffle scatter (AVX2, when the CPU has it) adds the same bits in the same order
    /// as the portable one, including a partial last group and nodes repeated within it.
    #[test]
    fn every_cpu_variant_of_the_scatter_adds_the_same_bits() {
        let (p, t) = shapes::icosphere(2);
        let (mesh, _) = Mesh::new(&p, &t, Surface::Closed).unwrap();
        let table = mesh.hinge_lanes();
        let groups = &table[..9];
        let valid = 9 * LANES - 3;
        let acc: Vec<f64> = (0..groups.len() * group_len(4))
            .map(|i| ((i * 7919) % 1013) as f64 / 97.0 - 5.0)
            .collect();
        let start: Vec<Vec3> = (0..mesh.nodes())
            .map(|i| Vec3::new(i as f64, 1.0 / (i + 1) as f64, -0.3 * i as f64))
            .collect();
        type Scatter = fn(&[[[u32; LANES]; 4]], &[f64], usize, &SharedForces);
        let run = |f: Scatter| {
            let mut forces = start.clone();
            let out = SharedForces {
                ptr: forces.as_mut_ptr(),
                len: forces.len(),
            };
            f(groups, &acc, valid, &out);
            forces
        };
        let dispatched = run(scatter::<4>);
        let portable = run(scatter_portable::<4>);
        assert!(dispatched.iter().zip(&portable).all(|(a, b)| {
            a.iter()
                .zip(b.iter())
                .all(|(a, b)| a.to_bits() == b.to_bits())
        }));
        assert_ne!(portable, start, "the scatter added nothing");
    }

    #[test]
    fn chunks_of_one_color_share_no_node_and_every_chunk_has_one_color() {
        let (p, t) = shapes::icosphere(5);
        let (mesh, _) = Mesh::new(&p, &t, Surface::Closed).unwrap();
        let n = mesh.nodes();
        check(mesh.edge_lanes(), mesh.pass_colors(ElementKind::Edge), n);
        check(
            mesh.triangle_lanes(),
            mesh.pass_colors(ElementKind::Triangle),
            n,
        );
        check(mesh.hinge_lanes(), mesh.pass_colors(ElementKind::Hinge), n);
        for kind in [ElementKind::Edge, ElementKind::Triangle, ElementKind::Hinge] {
            let sizes: Vec<usize> = mesh
                .pass_colors(kind)
                .colors()
                .iter()
                .map(Vec::len)
                .collect();
            eprintln!(
                "{kind:?}: {} colors, chunks per color {sizes:?}",
                sizes.len()
            );
            // A subdivided sphere's element order has locality: few colors, many chunks each.
            assert!(sizes.len() <= 16, "{kind:?}: {} colors", sizes.len());
        }
        // An element order without locality still gets valid (if many) colors.
        let mut shuffled = t.clone();
        let mut z = 12345u64;
        for i in (1..shuffled.len()).rev() {
            z = z
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            shuffled.swap(i, (z >> 33) as usize % (i + 1));
        }
        let (mesh, _) = Mesh::new(&p, &shuffled, Surface::Closed).unwrap();
        check(
            mesh.triangle_lanes(),
            mesh.pass_colors(ElementKind::Triangle),
            n,
        );
    }
}
