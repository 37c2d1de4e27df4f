//! Element passes: the moduli of one object that work element by element share one pass per
//! element kind.
//!
//! A law of the edges, triangles or hinges computes, for each element, one force per corner.
//! Run law by law, every law gathers the corner positions of every element and then sums its
//! per-corner forces per node: for the nine built-in laws that is 54 incidence slots per
//! node and six triangle-corner gathers per triangle. A [`ForceSet`] instead runs one pass per
//! element kind (on a closed mesh one pass over the hinges for all three kinds, see
//! [`ForceSet::new`]): per chunk of elements it gathers the corner positions once
//! ([`kernels::gather_corners`]), lets each law of the pass add its contributions into one
//! per-corner buffer ([`Law`]'s lane version, one dynamic call per law per chunk), and
//! adds that buffer into the node forces. The buffers belong to the worker thread and stay
//! in the level-1 cache.
//!
//! NOTE: chunks run in parallel only when they share no node ([`super::layout::ChunkColors`]), so a node
//! receives its contributions in an order fixed by the mesh: color by color, then in element
//! and corner order, each slot holding the laws' contributions added in the pass's law order
//! ([`ForceStep::Pass`]). Neither depends on the thread count, so forces stay bit-identical for any number of
//! threads. The bits differ from running the same laws one by one (another summation order).

use super::frame;
use super::kernels;
use super::lanes::{LANES, buffer_len, group_len};
use super::law::Law;
#[cfg(test)]
use super::layout::ChunkColors;
use super::layout::{Layout, PASS_CHUNK};
use crate::error::ModulusError;
use crate::frame::FrameNeeds;
use crate::mesh::Mesh;
use crate::modulus::{ForceContext, Needs, ObjectQuantities};
use crate::topology::ElementKind;
use crate::{Vec3, parallel};
use rayon::prelude::*;
use std::sync::Arc;

/// One chunk of an element pass, as a law sees it.
#[derive(Debug, Clone, Copy)]
pub struct LaneChunk<'a> {
    /// Index of the chunk's first lane group (elements `LANES · first_group ..`).
    pub first_group: usize,
    /// The corner positions of the chunk's lane groups, in the lane layout of
    /// [`super::lanes::lane_offset`]; read a group with [`kernels::load_group`].
    pub corners: &'a [f64],
    /// Whether the contribution buffer holds nothing yet (the first law of the pass): then
    /// [`kernels::add_lane_chunk`] writes instead of adding, which spares zeroing it.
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
    /// In a pass where two or more triangle laws declared [`crate::Triangle::frame`], the
    /// frames of the chunk's lane groups that hold triangles ([`super::frame`]; group `g` of
    /// the mesh at `g − first_group`), holding the union of the declarations; empty
    /// otherwise (a law then computes its own, [`super::frame::FrameX4::get`]).
    pub frames: &'a [f64],
    /// The object's layout (its lane tables: an edge law reading per-node data other than
    /// the positions, such as velocities, gathers it through [`Layout::edge_lanes`]; in a
    /// hinge pass, lane group `g` of the hinges is lane group `g` of the edges).
    pub layout: &'a Layout,
}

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
    /// A whole-object law that adds its forces on its own ([`crate::Modulus::add_forces`]).
    Alone(usize),
}

/// The moduli of one object, grouped into element passes (see the module documentation).
#[derive(Debug)]
pub struct ForceSet {
    moduli: Vec<Law>,
    // NOTE: shared between the copies of one template (`ForceSet::with_layout`): the lane
    // tables and chunk colors depend on the topology alone.
    layout: Arc<Layout>,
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
    pub fn new(moduli: Vec<Law>, mesh: &Mesh) -> ForceSet {
        ForceSet::with_layout(moduli, mesh, Arc::new(Layout::new(mesh)))
    }

    /// [`ForceSet::new`] with the layout of `mesh` built before ([`Layout::new`]), which the
    /// copies of one mesh share. `layout` must be the layout of `mesh` (the node count is
    /// checked).
    pub fn with_layout(moduli: Vec<Law>, mesh: &Mesh, layout: Arc<Layout>) -> ForceSet {
        assert_eq!(layout.nodes(), mesh.nodes(), "the layout of another mesh");
        let has = |kind| moduli.iter().any(|m| m.kind() == Some(kind));
        let edges_in_hinges = mesh.hinges().len() == mesh.edges().len()
            && has(ElementKind::Edge)
            && has(ElementKind::Hinge);
        let triangles_in_hinges =
            mesh.triangles_lead_hinges() && has(ElementKind::Triangle) && has(ElementKind::Hinge);
        let mut steps: Vec<ForceStep> = Vec::new();
        for (i, m) in moduli.iter().enumerate() {
            match m.kind() {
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
                list.sort_by_key(|&m| match moduli[m].kind() {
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
            layout,
        }
    }

    /// The object-wide quantities `needs` asks for at `positions` (an object of this set's
    /// mesh): the bits of [`ObjectQuantities::compute`], the area and volume summed four
    /// triangles at a time over this set's layout.
    pub fn quantities(&self, mesh: &Mesh, positions: &[Vec3], needs: Needs) -> ObjectQuantities {
        assert_eq!(
            positions.len(),
            self.nodes,
            "positions of another object's size"
        );
        ObjectQuantities::with_area_and_volume(positions, needs, |area, volume| {
            area_and_volume(&self.layout, mesh, positions, area, volume)
        })
    }

    /// The engine's layout of the object's mesh.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The layout as shared: copies of one template hold the same one.
    pub fn shared_layout(&self) -> &Arc<Layout> {
        &self.layout
    }

    /// The laws, in the object's order.
    pub fn moduli(&self) -> &[Law] {
        &self.moduli
    }

    /// The laws, in the object's order, to run one by one ([`Law::add_forces`]: a
    /// stability analysis leaving one out).
    pub fn moduli_mut(&mut self) -> &mut [Law] {
        &mut self.moduli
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
                    if moduli.iter().any(|&m| self.moduli[m].kind() == Some(k)) {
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
            ForceStep::Pass { kind, moduli } => run_pass(
                *kind,
                &self.layout,
                moduli.iter().map(|&m| &self.moduli[m]),
                ctx,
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

/// The total area and the signed volume of the object at `positions`, four triangles at a
/// time over `layout` ([`kernels::sum_lanes_pair`]): the bits of
/// [`crate::measure::area_and_volume`].
pub fn area_and_volume(
    layout: &Layout,
    mesh: &Mesh,
    positions: &[Vec3],
    area: bool,
    volume: bool,
) -> (f64, f64) {
    let terms = AreaVolume { area, volume };
    let (s, v) = kernels::sum_lanes_pair(
        layout.triangle_lanes(),
        positions,
        mesh.triangles().len(),
        &terms,
    );
    (s, v / 6.0)
}

/// The area S_T = |(B − A) × (C − A)| / 2 and the volume term A · (B × C) of four triangles,
/// lane by lane as [`crate::measure::area_volume_terms`].
struct AreaVolume {
    area: bool,
    volume: bool,
}

impl kernels::LaneSum<3> for AreaVolume {
    #[inline(always)]
    fn terms(&self, x: &[super::lanes::V4; 3]) -> (super::lanes::F4, super::lanes::F4) {
        let [a, b, c] = x;
        let zero = super::lanes::F4::splat(0.0);
        let s = if self.area {
            (*b - *a).cross(&(*c - *a)).norm() * 0.5
        } else {
            zero
        };
        let v = if self.volume {
            a.dot(&b.cross(c))
        } else {
            zero
        };
        (s, v)
    }
}

/// Runs the pass of `kind` over `layout` for `laws` (element laws), adding into `forces`.
pub(crate) fn run_pass<'m>(
    kind: ElementKind,
    layout: &Layout,
    laws: impl Iterator<Item = &'m Law> + Clone + Send + Sync,
    ctx: &ForceContext<'_>,
    forces: &mut [Vec3],
) -> Result<(), ModulusError> {
    let colors = layout.colors(kind);
    match kind {
        ElementKind::Edge => {
            pass::<2>(kind, layout, layout.edge_lanes(), colors, laws, ctx, forces)
        }
        ElementKind::Triangle => pass::<3>(
            kind,
            layout,
            layout.triangle_lanes(),
            colors,
            laws,
            ctx,
            forces,
        ),
        ElementKind::Hinge => pass::<4>(
            kind,
            layout,
            layout.hinge_lanes(),
            colors,
            laws,
            ctx,
            forces,
        ),
    }
}

fn pass<'m, const K: usize>(
    kind: ElementKind,
    layout: &Layout,
    table: &[[[u32; LANES]; K]],
    colors: &super::layout::ChunkColors,
    laws: impl Iterator<Item = &'m Law> + Clone + Send + Sync,
    ctx: &ForceContext<'_>,
    forces: &mut [Vec3],
) -> Result<(), ModulusError> {
    let n = ctx.mesh.count(kind);
    if n == 0 {
        return Ok(());
    }
    assert_eq!(forces.len(), ctx.mesh.nodes());
    // NOTE: frames are shared through memory only when two laws or more read them; a single
    // one computes its own ([`frame::FrameX4::get`]).
    let framed = laws
        .clone()
        .filter(|law| law.kind() == Some(ElementKind::Triangle))
        .filter(|law| law.frame().any());
    let frame_needs = if framed.clone().count() >= 2 {
        framed.fold(FrameNeeds::NONE, |f, law| f.union(law.frame()))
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
            kernels::gather_corners::<K>(table, ctx.positions, first_group, xs);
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
                layout,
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
    for chunks in colors.colors() {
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
    kernels::gather_corners::<K>(table, ctx.positions, 0, &mut corners);
    let mut frames = Vec::new();
    if frame_needs.any() {
        frames = vec![0.0; frame::frames_len(triangle_groups)];
        frame::fill_frames(&corners, K, frame_needs, &mut frames);
    }
    let whole = LaneChunk {
        first_group: 0,
        corners: &corners,
        overwrite: true,
        frames: &frames,
        triangles,
        group_corners: K,
        layout,
    };
    Err(diagnose::<K>(kind, laws, ctx, &whole, n))
}

/// Names the first law of a failed pass whose own contributions are not finite, and its
/// first such element (the error path: recomputes law by law, over `whole`, one chunk
/// holding every element of the pass).
fn diagnose<'m, const K: usize>(
    kind: ElementKind,
    laws: impl Iterator<Item = &'m Law> + Clone,
    ctx: &ForceContext<'_>,
    whole: &LaneChunk<'_>,
    n: usize,
) -> ModulusError {
    let mut sum = vec![0.0; whole.corners.len()];
    let mut first_name = "";
    for law in laws {
        if first_name.is_empty() {
            first_name = law.name();
        }
        let mut own = vec![0.0; whole.corners.len()];
        law.add_lane_chunk(ctx, whole, &mut own);
        for (s, o) in sum.iter_mut().zip(&own) {
            *s += o;
        }
        if let Some(index) = kernels::first_non_finite_lanes::<K>(&own, n) {
            // NOTE: an edge law in a hinge pass: hinge `index` is edge `index`.
            return ModulusError::Degenerate {
                modulus: law.name(),
                element: law.kind().unwrap_or(kind).name(),
                index,
            };
        }
    }
    ModulusError::Degenerate {
        modulus: first_name,
        element: kind.name(),
        index: kernels::first_non_finite_lanes::<K>(&sum, n).unwrap_or(0),
    }
}

thread_local! {
    /// The corner positions, the contributions and the triangle frames of the chunk a
    /// worker thread is on.
    static SCRATCH: std::cell::RefCell<(Vec<f64>, Vec<f64>, Vec<f64>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new(), Vec::new())) };
}

/// The node forces of an object, written by the chunks of one color at once.
struct SharedForces {
    ptr: *mut Vec3,
    len: usize,
}

// SAFETY: `SharedForces` is only used by `pass`, where the chunks running at the same time
// belong to one color and so write disjoint sets of nodes ([`super::layout::ChunkColors`]); `scatter`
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
    if super::simd::level() >= super::simd::Level::Avx2Fma {
        // SAFETY: the CPU has AVX2 (its detected level, just above); the other conditions are
        // those of this function.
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
    use super::super::layout::Layout;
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
        let layout = Layout::new(&mesh);
        let table = layout.hinge_lanes();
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
        let layout = Layout::new(&mesh);
        let n = mesh.nodes();
        check(layout.edge_lanes(), layout.colors(ElementKind::Edge), n);
        check(
            layout.triangle_lanes(),
            layout.colors(ElementKind::Triangle),
            n,
        );
        check(layout.hinge_lanes(), layout.colors(ElementKind::Hinge), n);
        for kind in [ElementKind::Edge, ElementKind::Triangle, ElementKind::Hinge] {
            let sizes: Vec<usize> = layout.colors(kind).colors().iter().map(Vec::len).collect();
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
        let layout = Layout::new(&mesh);
        check(
            layout.triangle_lanes(),
            layout.colors(ElementKind::Triangle),
            n,
        );
    }
}
