//! The exchange of [`LbFluid`] with points through any [`Kernel`]: batched interpolation of
//! the node velocities ([`LbFluid::interpolate_with`]) and spreading of forces into the
//! pending force field ([`LbFluid::spread_with`]), parallel over the points of a large batch,
//! with the bits of the serial loop for any number of threads.
//!
//! **Interpolation** computes each node velocity $u = (\sum_q f_q c_q + F/2)/\rho$ it needs
//! once per call, row by row: (1) the stencils note, per x-row of the grid, which of its nodes
//! they read (a bit per node, words cleared for the rows this call stamps); (2) each noted row
//! computes those nodes' velocities into a per-node array the fluid keeps
//! ([`LbFluid::row_velocities`]: a row's populations lie one after another in each of the 19
//! arrays, so the loads stream and four nodes are computed at once as vectors); (3) each point
//! sums its stencil over that array. A node's velocity is a function of the fluid state
//! alone, computed by the same operations as [`LbFluid::node_state_lb`], and every point's sum
//! runs in the kernel's order, so the result is the bits of the per-point loop that
//! recomputed each stencil node's velocity, whatever the thread count (rows and points are
//! parallel for a large batch). The trilinear kernel sums its 8 corners with its own loop
//! (`trilinear::interpolate_corners`, the same bits) over stencils the exchange keeps
//! ([`Stencils`]): the spread of a step makes them and the carry after it, at the same
//! positions, finds them made.
//!
//! **Spreading** keeps the serial order of the additions: every node receives its parts in
//! the order of the points, then of the kernel's loop, exactly as the serial loop adds them,
//! so the pending field has the same bits as that loop's for any thread count. In parallel the
//! grid is cut into a few *slabs* of whole z-planes (at least twice the kernel's width thick);
//! (A) a serial pass lists, per slab, the points whose support reaches it, in slice order;
//! (B) each slab, in parallel, spreads its points in that order and keeps only the parts that
//! land on its own planes. A point near a slab face is computed by both slabs (each keeps its
//! own parts), which is the price of not storing parts: a buffer of every part (node and
//! force, 32 bytes each) was tried first, and writing it out (5 MB for 2562 points with the
//! 4-point kernel) cost more than the whole serial spread. A row touched for the first time
//! is listed per slab and the slab lists are appended in slab order (the field clears its
//! touched rows; snapshots list their nodes in ascending order, the same for any thread
//! count). A grid too thin for two slabs spreads serially.
//!
//! **Both in one call** ([`LbFluid::interpolate_and_spread`], trilinear): a drag coupling
//! (friction) interpolates u at a point and spreads a force computed from it at the same point;
//! each point's stencil is computed once for both halves, and each distinct node the stencils
//! touch gets a *slot* in small per-call arrays: its velocity, computed once, and its pending
//! force, read from the field, added to in point order and written back. The interpolations and
//! the spreads run the kernel's own loops over the 8 corners (`trilinear::interpolate_corners`,
//! `trilinear::spread_corners`) on those arrays, a few kilobytes instead of the grid's fields,
//! with the bits of the two passes (the interpolation never reads the pending field the spread
//! fills, and every node receives the same additions in the same order from the same value).
//! The slots are kept from call to call: a point that stays in its cell (most of them, from one
//! step to the next) keeps its 8 slots and only computes its fractions; one that moved on
//! looks its new nodes up. The slots that received a part are written back in slot order (the
//! field keeps touched rows, so the order changes no bit of it). The coupling's law is called
//! once per call, over all points.
//!
//! Buffers are kept in the fluid (`Exchange`) and reused: after the first calls at a batch
//! size, neither call allocates. Both run on the calling thread when the batch is small
//! ([`worth_parallel`]).

use std::sync::{Mutex, PoisonError};

use oif_core::Vec3;
use rayon::prelude::*;

use super::real::Real;
use super::solver::LbFluid;
use super::stream::Dims;
use super::units::LbUnits;
use crate::coupling::kernels::trilinear::{interpolate_corners, spread_corners};
use crate::coupling::kernels::{Kernel, Trilinear, trilinear};

/// Stencil nodes (points × [`Kernel::NODES`]) below which interpolation and spreading run on
/// the calling thread, where a parallel region would cost more than it saves: twice core's
/// `PARALLEL_MIN_ITEMS`, 20–160 µs of serial work at the one-thread costs of
/// `oif bench coupling`. Provisional: the host was too loaded to measure the crossover
/// (`docs/perf-log/coupling.md`).
pub const PARALLEL_MIN_NODES: usize = 8192;

/// Slabs a spread cuts the grid into, at most (fewer when they would be thinner than twice
/// the kernel's width): enough that two workers balance.
const SLABS: usize = 8;

/// Points interpolated per work item.
const POINTS_PER_ITEM: usize = 128;

/// Rows whose velocities are computed per work item of a parallel interpolation (most of
/// them not needed by a small batch, and skipped).
const ROWS_PER_ITEM: usize = 16;

/// Whether a batch of `points` points with a kernel of `nodes` stencil nodes is worth a
/// parallel region: at least [`PARALLEL_MIN_NODES`] stencil nodes and more than one thread.
/// The answer never changes a bit, only where the work runs.
#[inline]
pub fn worth_parallel(points: usize, nodes: usize) -> bool {
    points * nodes >= PARALLEL_MIN_NODES && rayon::current_num_threads() > 1
}

/// Which velocity of a node interpolation reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeVelocity {
    /// $u = (\sum_q f_q c_q + F/2)/\rho$ with the force $F$ of the last step: the fluid
    /// velocity at the new time (Guo), which the immersed boundary reads (Krüger's order).
    HalfForce,
    /// $\sum_q f_q c_q / \rho$ of the stored populations: the velocity of the last step plus
    /// half of its force, what ESPResSo's LB stores and its friction coupling reads (MODEL §5).
    Populations,
}

/// The exchange's reusable buffers. Not state: a clone starts empty, snapshots ignore them.
#[derive(Debug, Default)]
pub(super) struct Exchange {
    /// Behind a lock because interpolation borrows the fluid shared; uncontended in practice.
    interpolation: Mutex<Interpolation>,
    spreading: Spreading,
    /// The velocities and forces [`LbFluid::interpolate_and_spread`] hands its `react`.
    shared: SharedBuffers,
    /// The serial [`LbFluid::interpolate_and_spread`]'s stencils and node slots.
    gather: Gather,
}

/// The serial [`LbFluid::interpolate_and_spread`]'s buffers. Each distinct node the stencils
/// touch has a *slot*, its place in the compact per-call arrays, so that the interpolations
/// read and the spreads add into a few kilobytes instead of the whole grid's fields.
///
/// The slots are kept from call to call: a point still strictly inside the cell of its last
/// call's stencil keeps its 8 slots, and only a point that moved into another cell looks its
/// nodes up (and gives back the slots no stencil names any more). A slot's number changes no
/// value: each node's velocity and its sum of parts (from the field's value, in point order)
/// are those of the node, whatever its slot.
#[derive(Debug, Default)]
struct Gather {
    /// Per grid node, its slot, or [`NONE`].
    slot_of: Vec<u32>,
    /// Per point, the floors of its scaled coordinates ([`trilinear::axis_scaled`]) in the
    /// last call (NaN before the first): its stencil's cell, unwrapped.
    floor: Vec<[f64; 3]>,
    /// Per point, the slots of its 8 stencil nodes (index `i + 2j + 4k`, 0 the lower and 1
    /// the upper node of each axis) and its fractions t along x, y, z.
    stencils: Vec<([u32; 8], [f64; 3])>,
    /// Per slot, the node (i, j, k), [`NONE`]s for a free slot.
    nodes: Vec<[u32; 3]>,
    /// Per slot, how many stencil corners name it; and the free slots.
    refs: Vec<u32>,
    free: Vec<u32>,
    /// Per slot, the node's velocity (lattice units).
    velocity: Vec<[f64; 3]>,
    /// Per slot, the pending force of the node: the field's, then with this call's parts.
    force: Vec<[f64; 3]>,
    /// Per slot, whether it received a part in this call (scratch, all false between calls).
    added: Vec<bool>,
    /// Per point, its interpolated velocity, then the force to spread (lattice units).
    values: Vec<[f64; 3]>,
}

/// No slot, no node.
const NONE: u32 = u32::MAX;

impl Gather {
    /// Starts a call of `points` points on a grid of `n` nodes: the slots of the last call
    /// are kept if both are the same, otherwise none is given.
    fn begin(&mut self, n: usize, points: usize) {
        if self.slot_of.len() != n || self.floor.len() != points {
            self.slot_of.clear();
            self.slot_of.resize(n, NONE);
            self.floor.clear();
            self.floor.resize(points, [f64::NAN; 3]);
            self.stencils.clear();
            self.stencils.resize(points, ([NONE; 8], [0.0; 3]));
            self.nodes.clear();
            self.refs.clear();
            self.free.clear();
        }
    }

    /// The slot of node `idx` at (i, j, k), given now if it has none, with one more corner
    /// naming it.
    #[inline]
    fn claim(&mut self, idx: usize, node: [usize; 3]) -> u32 {
        let mut s = self.slot_of[idx];
        if s == NONE {
            // NOTE: slots and node coordinates fit in u32 (the set-up refuses larger grids)
            let node = node.map(|c| c as u32);
            s = match self.free.pop() {
                Some(s) => {
                    self.nodes[s as usize] = node;
                    s
                }
                None => {
                    self.nodes.push(node);
                    self.refs.push(0);
                    (self.nodes.len() - 1) as u32
                }
            };
            self.slot_of[idx] = s;
        }
        self.refs[s as usize] += 1;
        s
    }

    /// One corner fewer naming slot `s`; the slot is freed when none does.
    #[inline]
    fn release(&mut self, s: u32, dims: &Dims) {
        let r = &mut self.refs[s as usize];
        *r -= 1;
        if *r == 0 {
            let [i, j, k] = self.nodes[s as usize].map(|c| c as usize);
            self.slot_of[dims.index(i, j, k)] = NONE;
            self.nodes[s as usize] = [NONE; 3];
            self.free.push(s);
        }
    }
}

/// Per point, the interpolated velocity and the force to spread (physical units).
#[derive(Debug, Default)]
struct SharedBuffers {
    velocity: Vec<Vec3>,
    force: Vec<Vec3>,
}

impl Clone for Exchange {
    fn clone(&self) -> Self {
        Self::default()
    }
}

#[derive(Debug, Default)]
struct Interpolation {
    /// The generation of this call; `stamp[row] == generation` once some of row `row`'s
    /// nodes are needed, then computed into `velocity`: those whose bits are set in the row's
    /// `words` words of `needed` (bit `i % 64` of word `i / 64` for node `i`).
    generation: u32,
    stamp: Vec<u32>,
    words: usize,
    needed: Vec<u64>,
    /// Per node, a velocity (lattice units), valid where needed in the stamped rows.
    velocity: Vec<[f64; 3]>,
    /// The trilinear stencils of the last call's points (interpolation or spread).
    stencils: Stencils,
}

impl Interpolation {
    /// Starts a call on the grid `dims`: a new generation, no node needed.
    fn begin(&mut self, dims: &Dims) {
        let rows = dims.ny * dims.nz;
        if self.velocity.len() != dims.n() || self.stamp.len() != rows {
            self.stamp = vec![0; rows];
            self.words = dims.nx.div_ceil(64);
            self.needed = vec![0; rows * self.words];
            self.velocity = vec![[0.0; 3]; dims.n()];
            self.generation = 0;
        }
        if self.generation == u32::MAX {
            self.stamp.fill(0);
            self.generation = 0;
        }
        self.generation += 1;
    }

    /// The words of row `row`'s needed nodes, cleared if this call had not stamped it yet.
    #[inline]
    fn row(&mut self, row: usize) -> &mut [u64] {
        let w = self.words;
        let words = &mut self.needed[row * w..(row + 1) * w];
        if self.stamp[row] != self.generation {
            self.stamp[row] = self.generation;
            words.fill(0);
        }
        words
    }

    /// Notes that nodes `i` and `i + 1` (wrapped in a row of `nx`) of row `row` are needed.
    #[inline]
    fn need_pair(&mut self, row: usize, i: usize, nx: usize) {
        let words = self.row(row);
        let j = if i + 1 == nx { 0 } else { i + 1 };
        words[i / 64] |= 1 << (i % 64);
        words[j / 64] |= 1 << (j % 64);
    }

    /// Notes that the `width` nodes from `first` on (wrapped in a row of `nx`) of row `row`
    /// are needed.
    #[inline]
    fn need_run(&mut self, row: usize, first: usize, width: usize, nx: usize) {
        let words = self.row(row);
        let mut i = first;
        for _ in 0..width {
            words[i / 64] |= 1 << (i % 64);
            i = if i + 1 == nx { 0 } else { i + 1 };
        }
    }

    /// The velocity of node `i` of row `row` (index `idx`) computed for this call.
    ///
    /// NOTE: no test whether the node was noted: the notes take each axis's nodes by the
    /// separable kernels' own rule (`separable::stencil`: the floor of `s - (W/2 - 1)`, as an
    /// `i64`, wrapped by a Euclidean remainder, the same value for every input, NaN and
    /// infinities included), so every node a stencil reads is noted; debug builds check it.
    #[inline]
    fn velocity(&self, idx: usize, i: usize, row: usize) -> [f64; 3] {
        debug_assert!(
            self.stamp[row] == self.generation
                && self.needed[row * self.words + i / 64] & (1 << (i % 64)) != 0,
            "node {i} of row {row} read but not noted"
        );
        self.velocity[idx]
    }
}

/// A point's trilinear stencil as the exchange keeps it: its nodes, by row and along x, and
/// its fractions `t` (the bits of [`Trilinear::stencil`]).
#[derive(Debug, Clone, Copy)]
struct Corners {
    /// The rows `j + ny k` of its four (j, k): (j0, k0), (j1, k0), (j0, k1), (j1, k1), so
    /// that corner `c = i + 2j + 4k` is in row `rows[c >> 1]`.
    rows: [u32; 4],
    /// The lower and upper node along x, and along z.
    i: [u32; 2],
    k: [u32; 2],
    t: [f64; 3],
}

impl Corners {
    /// The stencil of `x` on the grid `dims` of nodes `spacing` apart.
    #[inline]
    fn of(x: &Vec3, spacing: f64, dims: &Dims) -> Self {
        let grid = [dims.nx, dims.ny, dims.nz];
        let [(_, i0, i1, tx), (_, j0, j1, ty), (_, k0, k1, tz)] = std::array::from_fn(|a| {
            trilinear::axis_scaled(trilinear::scaled(x[a], spacing), grid[a])
        });
        let ny = dims.ny;
        // NOTE: node indices fit in u32 (the set-up refuses larger grids)
        Corners {
            rows: [j0 + ny * k0, j1 + ny * k0, j0 + ny * k1, j1 + ny * k1].map(|r| r as u32),
            i: [i0 as u32, i1 as u32],
            k: [k0 as u32, k1 as u32],
            t: [tx, ty, tz],
        }
    }

    /// The row and node index of corner `c` in a grid `nx` nodes wide.
    #[inline(always)]
    fn node(&self, c: usize, nx: usize) -> (usize, usize) {
        let row = self.rows[c >> 1] as usize;
        (row, self.i[c & 1] as usize + nx * row)
    }
}

/// The trilinear stencils of a batch of points, and the positions they are of: a call at the
/// same positions (the carry after the spread of one step) finds them made.
#[derive(Debug, Default)]
struct Stencils {
    at: Vec<Vec3>,
    corners: Vec<Corners>,
    /// The grid they are on.
    dims: Option<Dims>,
}

impl Stencils {
    /// Makes the stencils those of `points`: a point at the bits of the position its stencil
    /// was made for keeps it (the same function of the same bits), the others are made.
    fn update(&mut self, points: &[Vec3], spacing: f64, dims: &Dims, parallel: bool) {
        if self.dims != Some(*dims) || self.at.len() != points.len() {
            self.dims = Some(*dims);
            self.at.clear();
            self.at
                .extend(points.iter().map(|_| Vec3::repeat(f64::NAN)));
            self.corners.clear();
            self.corners
                .resize(points.len(), Corners::of(&Vec3::zeros(), spacing, dims));
        }
        let same = |a: &Vec3, b: &Vec3| (0..3).all(|i| a[i].to_bits() == b[i].to_bits());
        let one = |((x, at), st): ((&Vec3, &mut Vec3), &mut Corners)| {
            if !same(x, at) {
                *st = Corners::of(x, spacing, dims);
                *at = *x;
            }
        };
        if parallel {
            points
                .par_iter()
                .zip(self.at.par_iter_mut())
                .zip(self.corners.par_iter_mut())
                .with_min_len(POINTS_PER_ITEM)
                .for_each(one);
        } else {
            points
                .iter()
                .zip(self.at.iter_mut())
                .zip(self.corners.iter_mut())
                .for_each(one);
        }
    }
}

#[derive(Debug, Default)]
struct Spreading {
    /// Per slab, the points whose support reaches it, in slice order.
    points: Vec<Vec<u32>>,
    /// Per slab, the rows this call touched first, in serial order.
    touched: Vec<Vec<u32>>,
}

/// How a grid is cut into slabs of whole z-planes, `planes` each (the last one thinner).
#[derive(Debug, Clone, Copy)]
struct Slabs {
    planes: usize,
    count: usize,
}

impl Slabs {
    /// At most [`SLABS`] slabs, each but the last at least twice the kernel's `width` thick,
    /// so that the points two slabs share (whose stencils both compute) are at most about half
    /// of a slab's.
    fn of(nz: usize, width: usize) -> Self {
        let planes = (2 * width).max(nz.div_ceil(SLABS)).min(nz);
        Slabs {
            planes,
            count: nz.div_ceil(planes),
        }
    }
}

impl<T: Real> LbFluid<T> {
    /// [`Fluid::interpolate`](oif_core::fluid::Fluid::interpolate) with any [`Kernel`]: the
    /// velocity (physical units) at each of `points`, $u(X) = \sum_n w_n(X)\, u_n$ over the
    /// kernel's nodes, wrapped periodically, $u_n$ the half-force velocity of node $n$.
    /// Boundary (solid) nodes in the support are kept with their weight and contribute their
    /// wall velocity, as in the trilinear interpolation: no renormalization, so the weights
    /// still sum to one and interpolation stays the adjoint of [`LbFluid::spread_with`].
    /// `Fluid::interpolate` is this with [`Trilinear`](crate::coupling::kernels::Trilinear).
    ///
    /// Each node's velocity is computed once per call (into a cache the fluid keeps), then the
    /// points are interpolated in parallel when the batch is large ([`worth_parallel`]); the
    /// bits are those of the per-point serial loop for any number of threads (module docs).
    pub fn interpolate_with<K: Kernel>(&self, kernel: K, points: &[Vec3], out: &mut [Vec3]) {
        self.interpolate_velocity_with(kernel, NodeVelocity::HalfForce, points, out)
    }

    /// [`LbFluid::interpolate_with`] of the node velocity `which`: the half-force velocity, or
    /// the populations' own $\sum_q f_q c_q / \rho$ (ESPResSo's, read by the friction coupling).
    pub fn interpolate_velocity_with<K: Kernel>(
        &self,
        _kernel: K,
        which: NodeVelocity,
        points: &[Vec3],
        out: &mut [Vec3],
    ) {
        assert_eq!(points.len(), out.len(), "one output per point");
        let _span = tracing::trace_span!("lb_interpolate", points = points.len()).entered();
        let (grid, spacing, dims) = (self.grid(), self.units.agrid, self.dims);
        let parallel = worth_parallel(points.len(), K::NODES);
        // NOTE: a poisoned lock only means a panic in an earlier call; every call starts a new
        // generation, so nothing stale is read.
        let mut guard = self
            .exchange
            .interpolation
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        let (nx, ny) = (dims.nx, dims.ny);
        guard.begin(&dims);
        // (1) the rows the stencils reach, and in each the run of nodes along x: for the
        // trilinear kernel its stencil itself (kept for (3)), for the others the kernel's
        // nodes floor(s - (W/2 - 1)) and the W - 1 after it along each axis, wrapped
        if K::TRILINEAR {
            let mut stencils = std::mem::take(&mut guard.stencils);
            stencils.update(points, spacing, &dims, parallel);
            for c in &stencils.corners {
                for &r in &c.rows {
                    guard.need_pair(r as usize, c.i[0] as usize, nx);
                }
            }
            guard.stencils = stencils;
        } else {
            let shift = K::WIDTH as f64 / 2.0 - 1.0;
            for x in points {
                let first: [usize; 3] = std::array::from_fn(|a| {
                    let f = trilinear::floor(x[a] / spacing - 0.5 - shift);
                    trilinear::wrap(f as i64, grid[a])
                });
                let mut k = first[2];
                for _ in 0..K::WIDTH {
                    let mut j = first[1];
                    for _ in 0..K::WIDTH {
                        guard.need_run(j + ny * k, first[0], K::WIDTH, nx);
                        j = if j + 1 == ny { 0 } else { j + 1 };
                    }
                    k = if k + 1 == dims.nz { 0 } else { k + 1 };
                }
            }
        }
        // (2) the velocity of every needed node, row after row: the populations of a row
        // lie one after another, so the loads stream instead of jumping node to node
        let generation = guard.generation;
        let Interpolation {
            stamp,
            words,
            needed,
            velocity,
            ..
        } = &mut *guard;
        let (stamp, needed, w) = (&*stamp, &*needed, *words);
        let row = |(row, out): (usize, &mut [[f64; 3]])| {
            if stamp[row] == generation {
                self.row_velocities(which, row, &needed[row * w..(row + 1) * w], out);
            }
        };
        if parallel {
            velocity
                .par_chunks_mut(nx)
                .enumerate()
                .with_min_len(ROWS_PER_ITEM)
                .for_each(row);
        } else {
            velocity.chunks_mut(nx).enumerate().for_each(row);
        }
        // (3) each point's sum over its stencil, from those velocities
        let cache = &*guard;
        let units = self.units;
        let physical = |u: [f64; 3]| {
            Vec3::new(
                units.velocity_from_lattice(u[0]),
                units.velocity_from_lattice(u[1]),
                units.velocity_from_lattice(u[2]),
            )
        };
        if K::TRILINEAR {
            // the kernel's own sum over the corners (the bits of `Trilinear::interpolate`)
            let one = |(st, o): (&Corners, &mut Vec3)| {
                let v = &cache.velocity;
                *o = physical(interpolate_corners(st.t, |c| v[st.node(c, nx).1]));
            };
            let corners = &cache.stencils.corners;
            if parallel {
                corners
                    .par_iter()
                    .zip(out.par_iter_mut())
                    .with_min_len(POINTS_PER_ITEM)
                    .for_each(one);
            } else {
                corners.iter().zip(out.iter_mut()).for_each(one);
            }
        } else {
            let one = |(x, o): (&Vec3, &mut Vec3)| {
                let st = K::stencil(x, spacing, grid);
                let u = K::interpolate(&st, |i, j, k| {
                    let row = j + ny * k;
                    cache.velocity(i + nx * row, i, row)
                });
                *o = physical(u);
            };
            if parallel {
                points
                    .par_iter()
                    .zip(out.par_iter_mut())
                    .with_min_len(POINTS_PER_ITEM)
                    .for_each(one);
            } else {
                points.iter().zip(out.iter_mut()).for_each(one);
            }
        }
    }

    /// [`Fluid::spread`](oif_core::fluid::Fluid::spread) with any [`Kernel`]: adds each force
    /// (physical units) to the force field of the next step with the kernel's weights. Every
    /// node receives its parts in the order of the serial loop (point after point in slice
    /// order, each in the kernel's order), also when the batch is spread in parallel
    /// ([`worth_parallel`]), so the field has the serial loop's bits for any number of threads
    /// (module docs). Parts that land on boundary (solid) nodes are kept in the field but do
    /// not act on the fluid (the collision skips those nodes; [`LbFluid::applied_force`] does
    /// not count them), as in the trilinear spreading: no renormalization (a wider kernel loses
    /// more of a force applied near a wall). `Fluid::spread` is this with
    /// [`Trilinear`](crate::coupling::kernels::Trilinear).
    pub fn spread_with<K: Kernel>(&mut self, _kernel: K, points: &[Vec3], forces: &[Vec3]) {
        assert_eq!(points.len(), forces.len(), "one force per point");
        if points.is_empty() {
            return;
        }
        let _span = tracing::trace_span!("lb_spread", points = points.len()).entered();
        let (grid, spacing, dims, units) = (self.grid(), self.units.agrid, self.dims, self.units);
        let slabs = Slabs::of(dims.nz, K::WIDTH);
        let s = &mut self.exchange.spreading;
        s.touched.resize_with(slabs.count, Vec::new);
        s.points.resize_with(slabs.count, Vec::new);
        let field = &mut self.pending;
        field.ensure(&dims);
        let (nx, ny, nz) = (dims.nx, dims.ny, dims.nz);
        let parallel = slabs.count > 1 && worth_parallel(points.len(), K::NODES);
        if K::TRILINEAR {
            // the kept stencils (the carry of this step reads them again), the kernel's own
            // loop over the corners: the bits of `Trilinear::spread`
            let interpolation = self
                .exchange
                .interpolation
                .get_mut()
                .unwrap_or_else(PoisonError::into_inner);
            let stencils = &mut interpolation.stencils;
            stencils.update(points, spacing, &dims, parallel);
            let corners = &stencils.corners;
            if parallel {
                // (A) the slabs of each point's two z-nodes
                s.points.iter_mut().for_each(Vec::clear);
                for (p, c) in corners.iter().enumerate() {
                    // NOTE: point indices fit in u32 (a batch of 4 billion points would not
                    // fit in memory with its forces and velocities)
                    let p = p as u32;
                    let (b0, b1) = (
                        c.k[0] as usize / slabs.planes,
                        c.k[1] as usize / slabs.planes,
                    );
                    s.points[b0].push(p);
                    if b1 != b0 {
                        s.points[b1].push(p);
                    }
                }
            }
            let parts = CornerParts {
                corners,
                forces,
                units,
                nx,
            };
            spread_points(field, s, slabs, nx, ny, parallel, &parts);
            return;
        }
        if parallel {
            // (A) which slabs each point's support reaches: its z-nodes as the kernels place
            // them, floor(x/a - 1/2 - (W/2 - 1)) and the W - 1 after it, wrapped
            let shift = K::WIDTH as f64 / 2.0 - 1.0;
            s.points.iter_mut().for_each(Vec::clear);
            for (p, x) in points.iter().enumerate() {
                let first = (x[2] / spacing - 0.5 - shift).floor();
                let mut k = (first as i64).rem_euclid(nz as i64) as usize;
                let p = p as u32;
                for _ in 0..K::WIDTH {
                    let list = &mut s.points[k / slabs.planes];
                    if list.last() != Some(&p) {
                        list.push(p);
                    }
                    k = if k + 1 == nz { 0 } else { k + 1 };
                }
            }
        }
        let parts = KernelParts::<K> {
            points,
            forces,
            units,
            spacing,
            grid,
            kernel: std::marker::PhantomData,
        };
        spread_points(field, s, slabs, nx, ny, parallel, &parts);
    }
}

/// The parts a batch spreads, point by point: [`spread_points`]'s input.
trait PointParts: Sync {
    /// Points in the batch.
    fn count(&self) -> usize;
    /// Calls `add(k, row, node, part)` for each part of point `p`, in the kernel's order.
    fn parts(&self, p: usize, nx: usize, ny: usize, add: impl FnMut(usize, usize, usize, [f64; 3]));
}

/// Forces (physical units) in lattice units.
#[inline(always)]
fn lattice_force(units: &LbUnits, f: &Vec3) -> [f64; 3] {
    [0, 1, 2].map(|a| units.force_to_lattice(f[a]))
}

/// The trilinear parts over kept stencils ([`Corners`]): `trilinear::spread_corners`, the
/// bits of [`Trilinear::spread`].
struct CornerParts<'a> {
    corners: &'a [Corners],
    forces: &'a [Vec3],
    units: LbUnits,
    nx: usize,
}

impl PointParts for CornerParts<'_> {
    fn count(&self) -> usize {
        self.corners.len()
    }

    #[inline(always)]
    fn parts(
        &self,
        p: usize,
        _: usize,
        _: usize,
        mut add: impl FnMut(usize, usize, usize, [f64; 3]),
    ) {
        let st = &self.corners[p];
        spread_corners(st.t, lattice_force(&self.units, &self.forces[p]), |c, v| {
            let (row, node) = st.node(c, self.nx);
            add(st.k[c >> 2] as usize, row, node, v);
        });
    }
}

/// Any kernel's parts, its stencil made per point.
struct KernelParts<'a, K> {
    points: &'a [Vec3],
    forces: &'a [Vec3],
    units: LbUnits,
    spacing: f64,
    grid: [usize; 3],
    kernel: std::marker::PhantomData<fn() -> K>,
}

impl<K: Kernel> PointParts for KernelParts<'_, K> {
    fn count(&self) -> usize {
        self.points.len()
    }

    #[inline(always)]
    fn parts(
        &self,
        p: usize,
        nx: usize,
        ny: usize,
        mut add: impl FnMut(usize, usize, usize, [f64; 3]),
    ) {
        let st = K::stencil(&self.points[p], self.spacing, self.grid);
        K::spread(
            &st,
            lattice_force(&self.units, &self.forces[p]),
            |i, j, k, v| {
                let row = j + ny * k;
                add(k, row, i + nx * row, v);
            },
        );
    }
}

/// Spreads the points of `parts` into `field`: serially in point order, or with `parallel`
/// (B) each slab of `slabs`, in parallel, spreading the points `s.points` lists for it, in
/// order, and keeping the parts on its planes. Either way every node receives its parts in
/// point order and the touched rows are listed slab after slab, each slab's in the order of
/// their first part.
///
/// NOTE: generic over the parts, not a `dyn` call per part: that was tried, and made the
/// spread of `suspension/channel` 1.5× slower and peskin4's in `oif bench coupling` 2.8×.
fn spread_points<P: PointParts>(
    field: &mut super::force_field::ForceField,
    s: &mut Spreading,
    slabs: Slabs,
    nx: usize,
    ny: usize,
    parallel: bool,
    parts: &P,
) {
    if parallel {
        let (slab_fields, touched) = field.slabs(nx, slabs.planes * ny);
        slab_fields
            .zip(s.touched.par_iter_mut())
            .zip(s.points.par_iter())
            .with_max_len(1)
            .enumerate()
            .for_each(|(b, ((mut slab, first), mine))| {
                first.clear();
                let planes = b * slabs.planes..(b + 1) * slabs.planes;
                for &p in mine {
                    parts.parts(p as usize, nx, ny, |k, row, node, v| {
                        // NOTE: row indices fit in u32 (the set-up refuses larger grids)
                        if planes.contains(&k) && slab.add(node, row, v) {
                            first.push(row as u32);
                        }
                    });
                }
            });
        touched.extend(s.touched.iter().flatten().map(|&i| i as usize));
    } else {
        s.touched.iter_mut().for_each(Vec::clear);
        let first = &mut s.touched;
        let mut whole = field.whole();
        for p in 0..parts.count() {
            parts.parts(p, nx, ny, |k, row, node, v| {
                if whole.add(node, row, v) {
                    first[k / slabs.planes].push(row as u32);
                }
            });
        }
        field
            .touched
            .extend(first.iter().flatten().map(|&i| i as usize));
    }
}

impl<T: Real> LbFluid<T> {
    /// Trilinear interpolation of the node velocity `which` at each point, and with the same
    /// stencil the spread of the forces `react(u, f)` writes (both physical units): `react` is
    /// called once, with `u` the interpolated velocity of every point, to write into `f` (zero
    /// when called) the force to spread at each point. A drag coupling's whole exchange in one
    /// call, each point's stencil computed once instead of once per half, and the coupling's
    /// own law called once per exchange rather than once per point.
    ///
    /// The bits are those of [`LbFluid::interpolate_velocity_with`] followed by
    /// [`LbFluid::spread_with`] (trilinear) of the forces, for any number of threads: the
    /// interpolation reads the populations and the last step's force field, never the pending
    /// field the spread fills; each point's sum runs in the kernel's order and each node
    /// receives its parts in point order, as in the two passes; the touched rows are listed
    /// per slab in the serial spread's order. A batch large enough for the parallel paths
    /// ([`worth_parallel`]) runs the two passes (buffers kept in the fluid).
    pub fn interpolate_and_spread(
        &mut self,
        which: NodeVelocity,
        points: &[Vec3],
        react: impl FnOnce(&[Vec3], &mut [Vec3]),
    ) {
        if points.is_empty() {
            return;
        }
        let mut b = std::mem::take(&mut self.exchange.shared);
        b.velocity.resize(points.len(), Vec3::zeros());
        b.force.clear();
        b.force.resize(points.len(), Vec3::zeros());
        if worth_parallel(points.len(), Trilinear::NODES) {
            self.interpolate_velocity_with(Trilinear, which, points, &mut b.velocity);
            react(&b.velocity, &mut b.force);
            self.spread_with(Trilinear, points, &b.force);
        } else {
            self.interpolate_and_spread_serial(which, points, &mut b, react);
        }
        self.exchange.shared = b;
    }

    /// [`LbFluid::interpolate_and_spread`] on the calling thread, with the slots of the
    /// module docs; `b` holds the velocities and forces handed to `react`.
    fn interpolate_and_spread_serial(
        &mut self,
        which: NodeVelocity,
        points: &[Vec3],
        b: &mut SharedBuffers,
        react: impl FnOnce(&[Vec3], &mut [Vec3]),
    ) {
        let _span =
            tracing::trace_span!("lb_interpolate_and_spread", points = points.len()).entered();
        let (grid, spacing, dims, units) = (self.grid(), self.units.agrid, self.dims, self.units);
        let slabs = Slabs::of(dims.nz, Trilinear::WIDTH);
        // NOTE: the pending field and the exchange's buffers leave the fluid for the loops, so
        // that they fill them while the node velocities are read from the rest of the fluid
        // (which never reads the pending field); they go back, reused, at the end.
        let mut field = std::mem::take(&mut self.pending);
        let mut first = std::mem::take(&mut self.exchange.spreading.touched);
        let mut g = std::mem::take(&mut self.exchange.gather);
        field.ensure(&dims);
        g.begin(dims.n(), points.len());
        first.resize_with(slabs.count, Vec::new);
        first.iter_mut().for_each(Vec::clear);
        let (nx, ny) = (dims.nx, dims.ny);
        // (1) every point's stencil. A point whose scaled coordinates are strictly inside the
        // cell of the last call keeps its slots, with the fractions `s - floor` (the bits of
        // `trilinear::axis`); one in another cell claims the slots of its new nodes, then
        // releases its old ones (so a node both name keeps its slot).
        for (p, x) in points.iter().enumerate() {
            let s: [f64; 3] = std::array::from_fn(|a| trilinear::scaled(x[a], spacing));
            let fl = g.floor[p];
            // NOTE: false for NaN, and never true beyond 2⁵² where every value is an integer
            if (0..3).all(|a| s[a] > fl[a] && s[a] < fl[a] + 1.0) {
                g.stencils[p].1 = [0, 1, 2].map(|a| s[a] - fl[a]);
                continue;
            }
            // Trilinear::stencil, axis by axis
            let [(f0, i0, i1, tx), (f1, j0, j1, ty), (f2, k0, k1, tz)] =
                std::array::from_fn(|a| trilinear::axis_scaled(s[a], grid[a]));
            let rows = [j0 + ny * k0, j1 + ny * k0, j0 + ny * k1, j1 + ny * k1].map(|r| nx * r);
            let old = g.stencils[p].0;
            let mut slots = [0; 8];
            for (c, slot) in slots.iter_mut().enumerate() {
                let idx = rows[c >> 1] + if c & 1 == 0 { i0 } else { i1 };
                let node = [[i0, i1][c & 1], [j0, j1][(c >> 1) & 1], [k0, k1][c >> 2]];
                *slot = g.claim(idx, node);
            }
            if old[0] != NONE {
                for s in old {
                    g.release(s, &dims);
                }
            }
            g.stencils[p] = (slots, [tx, ty, tz]);
            g.floor[p] = [f0, f1, f2];
        }
        // (2) the velocity and the pending force of each of those nodes, once
        let n = g.nodes.len();
        g.velocity.resize(n, [0.0; 3]);
        g.force.resize(n, [0.0; 3]);
        for ((&[i, j, k], v), f) in g.nodes.iter().zip(&mut g.velocity).zip(&mut g.force) {
            if i == NONE {
                continue;
            }
            let (i, j, k) = (i as usize, j as usize, k as usize);
            let idx = dims.index(i, j, k);
            *v = match which {
                NodeVelocity::HalfForce => self.node_state_at(idx, [i, j, k]).1,
                NodeVelocity::Populations => self.node_population_velocity_at(idx, [i, j, k]),
            };
            *f = field.data[idx];
        }
        // (3) each point's interpolation (lattice units), the kernel's own sum over the slots
        g.values.resize(points.len(), [0.0; 3]);
        for (&(slots, t), u) in g.stencils.iter().zip(&mut g.values) {
            *u = interpolate_corners(t, |c| g.velocity[slots[c] as usize]);
        }
        // (4) the reactions, in physical units, then back in lattice units
        for (v, u) in b.velocity.iter_mut().zip(&g.values) {
            *v = Vec3::from(u.map(|u| units.velocity_from_lattice(u)));
        }
        react(&b.velocity, &mut b.force);
        for (u, f) in g.values.iter_mut().zip(&b.force) {
            *u = [0, 1, 2].map(|a| units.force_to_lattice(f[a]));
        }
        // (5) the spread into the slots, in point order: each node receives its parts in the
        // order the field would, starting from the field's value, so the same bits
        g.added.resize(n, false);
        for (&(slots, t), &f) in g.stencils.iter().zip(&g.values) {
            spread_corners(t, f, |c, v| {
                let s = slots[c] as usize;
                let d = &mut g.force[s];
                for a in 0..3 {
                    d[a] += v[a];
                }
                g.added[s] = true;
            });
        }
        // (6) the forces of the slots that received a part back into the field (in slot order:
        // the field keeps touched rows, which snapshots list in ascending order, so the order
        // of the write-back changes nothing)
        let mut whole = field.whole();
        for (s, added) in g.added.iter_mut().enumerate() {
            if !std::mem::take(added) {
                continue;
            }
            let [i, j, k] = g.nodes[s].map(|c| c as usize);
            let row = j + ny * k;
            let node = i + nx * row;
            if whole.set(node, row, g.force[s]) {
                // NOTE: row indices fit in u32 (the set-up refuses larger grids).
                first[k / slabs.planes].push(row as u32);
            }
        }
        field
            .touched
            .extend(first.iter().flatten().map(|&i| i as usize));
        self.pending = field;
        self.exchange.spreading.touched = first;
        self.exchange.gather = g;
    }
}
