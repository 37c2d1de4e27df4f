//! Fused stream–collide in the AA pattern (Bailey et al., ICPP 2009): one population array,
//! updated in place, with no write-allocate traffic.
//!
//! Slot $q$ of node $x$ is `pops[q * n + x]` (structure of arrays, x fastest). Two kinds of
//! step alternate:
//!
//! - **even** step: node $x$ reads $f_q$ from its own slot $q$, collides, and writes the
//!   post-collision $f^*_q$ into its own slot $\bar q$;
//! - **odd** step: node $x$ reads $f_q(x) = f^*_q(x - c_q)$ from slot $\bar q$ of node
//!   $x - c_q$ (where the even step left it), collides, and writes $f^*_q$ into slot $q$ of
//!   node $x + c_q$, which is where the next even step reads it.
//!
//! After an odd step the array is in the natural layout again. Every memory location is read and
//! written by exactly one node per step (location $(q, y)$ belongs to node $y$ in an even step
//! and to node $y - c_q$ in an odd one), which makes the in-place update race free in parallel
//! and the result independent of the thread count. Boundary nodes are never collided; their
//! slots are scratch space through which the bounce-back pass
//! ([`boundary`](super::boundary)) returns populations to their fluid node.
//!
//! Units: lattice. Traffic: each fluid node update reads and writes its 19 populations once,
//! $2\cdot19\cdot$ `size_of::<T>()` bytes. Precision: populations are loaded into and collided
//! in `T::Compute` ([`Real`]), i.e. f64 storage computes in `f64` and f32 storage computes in
//! `f32` (the TRT kernel; MRT widens each node to `f64` and rounds back).

// NOTE: this is the one module of the crate that uses `unsafe`: threads write disjoint
// populations of one shared array, which the borrow checker cannot express for the odd step
// (node x writes into the rows of its neighbours). The argument is at `Shared`.
#![allow(unsafe_code)]

use oif_core::engine::simd::{self, Level};
use rayon::prelude::*;

use super::lattice::{C, OPP, Q};
use super::mrt::MrtOperator;
use super::real::{Real, Scalar};
use super::trt::{self, TrtRates};

/// Grid dimensions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Dims {
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
}

impl Dims {
    pub(crate) fn n(&self) -> usize {
        self.nx * self.ny * self.nz
    }

    /// Linear index of node (i, j, k).
    #[inline]
    pub(crate) fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.nx * (j + self.ny * k)
    }

    /// (i, j, k) of a linear index.
    #[inline]
    pub(crate) fn coords(&self, idx: usize) -> [usize; 3] {
        [
            idx % self.nx,
            (idx / self.nx) % self.ny,
            idx / (self.nx * self.ny),
        ]
    }

    /// The index of the neighbour of `idx` along `c`, periodically wrapped.
    #[inline]
    pub(crate) fn neighbour(&self, idx: usize, c: [i32; 3]) -> usize {
        let [i, j, k] = self.coords(idx);
        let w = |v: usize, d: i32, n: usize| (v as i64 + d as i64).rem_euclid(n as i64) as usize;
        self.index(
            w(i, c[0], self.nx),
            w(j, c[1], self.ny),
            w(k, c[2], self.nz),
        )
    }
}

/// A contiguous run of fluid nodes `x0..x1` in the x-row `row = j + ny * k`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Run {
    pub row: usize,
    pub x0: usize,
    pub x1: usize,
}

/// Which collision the kernel applies.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Op<'a> {
    Trt(TrtRates),
    Mrt(&'a MrtOperator),
}

/// The force density (lattice units) on every fluid node: `body` plus, in the rows flagged in
/// `rows`, the per-node `field`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ForceInput<'a> {
    pub body: [f64; 3],
    pub field: Option<(&'a [[f64; 3]], &'a [bool])>,
}

impl ForceInput<'_> {
    fn forced(&self) -> bool {
        self.body != [0.0; 3] || self.field.is_some()
    }
}

/// A raw view of the population array shared by the worker threads.
///
/// SAFETY: a `Shared` is created from a `&mut [T]` that stays mutably borrowed for the whole
/// parallel step, so no other code touches the array meanwhile. Within the step every location
/// is accessed by a single node (see the module documentation: the AA pattern maps
/// (node, direction) one-to-one onto locations, for reads and for writes, also across the
/// periodic wrap), each node is processed by exactly one task (the runs are disjoint), and a
/// node reads all of its populations before writing any. Hence no two threads access one
/// location with at least one of them writing, and there is no data race. Every index is
/// bounds-checked (a real `assert!`, once per block and direction) before the raw access.
#[derive(Clone, Copy)]
struct Shared<T> {
    ptr: *mut T,
    len: usize,
}

// SAFETY: see the type's documentation; `T: Real` is plain data.
unsafe impl<T: Real> Send for Shared<T> {}
// SAFETY: as above.
unsafe impl<T: Real> Sync for Shared<T> {}

impl<T: Real> Shared<T> {
    fn new(s: &mut [T]) -> Self {
        Self {
            ptr: s.as_mut_ptr(),
            len: s.len(),
        }
    }

    /// Loads `B` consecutive populations starting at `start`, in the compute type.
    #[inline(always)]
    fn load<const B: usize>(self, start: usize) -> [T::Compute; B] {
        assert!(start + B <= self.len, "population index out of range");
        // SAFETY: in bounds by the assert; race freedom by the type's argument.
        std::array::from_fn(|l| unsafe { self.ptr.add(start + l).read() }.to_compute())
    }

    /// `load` without the bounds check, for blocks inside a range checked by `check_range`.
    #[inline(always)]
    fn load_checked_before<const B: usize>(self, start: usize) -> [T::Compute; B] {
        debug_assert!(start + B <= self.len);
        // SAFETY: the caller checked `start + B <= len` for the whole run (`check_range`);
        // race freedom by the type's argument. `[T; B]` has the layout of B consecutive `T`s.
        let raw: [T; B] = unsafe { self.ptr.add(start).cast::<[T; B]>().read_unaligned() };
        // NOTE: an explicit loop; `array::map` is not inlined and costs a call and a copy.
        let mut out = [T::Compute::ZERO; B];
        for l in 0..B {
            out[l] = raw[l].to_compute();
        }
        out
    }

    /// `store` without the bounds check, for blocks inside a range checked by `check_range`.
    #[inline(always)]
    fn store_checked_before<const B: usize>(self, start: usize, v: &[T::Compute; B]) {
        debug_assert!(start + B <= self.len);
        let mut raw = [T::default(); B];
        for l in 0..B {
            raw[l] = T::from_compute(v[l]);
        }
        // SAFETY: as in `load_checked_before`.
        unsafe { self.ptr.add(start).cast::<[T; B]>().write_unaligned(raw) };
    }

    /// Asserts that `base + x` is in bounds for every `x` in `x0..x1`.
    #[inline(always)]
    fn check_range(self, base: usize, x0: usize, x1: usize) {
        assert!(
            x0 <= x1 && base + x1 <= self.len,
            "population index out of range"
        );
    }

    /// Stores `B` consecutive populations starting at `start`, rounded to `T`.
    #[inline(always)]
    fn store<const B: usize>(self, start: usize, v: &[T::Compute; B]) {
        assert!(start + B <= self.len, "population index out of range");
        for (l, x) in v.iter().enumerate() {
            // SAFETY: in bounds by the assert; race freedom by the type's argument.
            unsafe { self.ptr.add(start + l).write(T::from_compute(*x)) };
        }
    }
}

#[inline(always)]
fn wrap(v: isize, n: usize) -> usize {
    let n = n as isize;
    (if v < 0 {
        v + n
    } else if v >= n {
        v - n
    } else {
        v
    }) as usize
}

/// Per-run precomputed row bases for reading and writing each direction; `rdi`/`wri` already
/// include the x-shift $\mp c_{qx}$ valid away from the row ends.
#[derive(Debug, PartialEq)]
struct RowBases {
    rd: [usize; Q],
    wr: [usize; Q],
    rdi: [usize; Q],
    wri: [usize; Q],
}

impl RowBases {
    #[inline]
    fn new<const ODD: bool>(d: &Dims, row: usize) -> Self {
        let (y, z) = (row % d.ny, row / d.ny);
        if !(ODD && y >= 1 && y + 1 < d.ny && z >= 1 && z + 1 < d.nz) {
            return Self::wrapped::<ODD>(d, row);
        }
        // an inner row of an odd step: its neighbour rows need no wrap, row ∓ (c_y + ny c_z)
        // (the same bases as `wrapped`, for a fifth of the instructions)
        let n = d.n();
        let base = (row * d.nx) as isize;
        let shift =
            |q: usize| (C[q][1] as isize + d.ny as isize * C[q][2] as isize) * d.nx as isize;
        let rd: [usize; Q] = std::array::from_fn(|q| OPP[q] * n + (base - shift(q)) as usize);
        let wr: [usize; Q] = std::array::from_fn(|q| q * n + (base + shift(q)) as usize);
        let rdi = std::array::from_fn(|q| (rd[q] as isize - C[q][0] as isize) as usize);
        let wri = std::array::from_fn(|q| (wr[q] as isize + C[q][0] as isize) as usize);
        Self { rd, wr, rdi, wri }
    }

    /// The bases of any row, wrapping its neighbour rows periodically.
    fn wrapped<const ODD: bool>(d: &Dims, row: usize) -> Self {
        let n = d.n();
        let mut rd = [0; Q];
        let mut wr = [0; Q];
        let y = (row % d.ny) as isize;
        let z = (row / d.ny) as isize;
        // the rows y - 1, y, y + 1 and planes z - 1, z, z + 1, wrapped, indexed by 1 + c
        // (the nine neighbour rows once, not two wraps per direction)
        let ys = [-1, 0, 1].map(|c| wrap(y + c, d.ny));
        let zs = [-1, 0, 1].map(|c| d.ny * wrap(z + c, d.nz));
        for q in 0..Q {
            if ODD {
                let cy = C[q][1];
                let cz = C[q][2];
                let rrow = ys[(1 - cy) as usize] + zs[(1 - cz) as usize];
                let wrow = ys[(1 + cy) as usize] + zs[(1 + cz) as usize];
                rd[q] = OPP[q] * n + rrow * d.nx;
                wr[q] = q * n + wrow * d.nx;
            } else {
                rd[q] = q * n + row * d.nx;
                wr[q] = OPP[q] * n + row * d.nx;
            }
        }
        let mut rdi = rd;
        let mut wri = wr;
        if ODD {
            for q in 0..Q {
                // only used for 1 <= x <= nx - 2, where x - c and x + c stay in the row
                rdi[q] = (rd[q] as isize - C[q][0] as isize) as usize;
                wri[q] = (wr[q] as isize + C[q][0] as isize) as usize;
            }
        }
        Self { rd, wr, rdi, wri }
    }
}

/// A node whose density was not positive and finite: (lane or x, density).
type Bad = Option<(usize, f64)>;

/// Streams and collides `B` consecutive nodes starting at `x` of one row; returns the first
/// lane whose density was not positive and finite.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn block<T: Real, const B: usize, const ODD: bool, const FORCED: bool, const FAST: bool>(
    p: Shared<T>,
    nx: usize,
    bases: &RowBases,
    x: usize,
    field_row: Option<&[[f64; 3]]>,
    body: [f64; 3],
    op: &Op<'_>,
) -> Bad {
    // NOTE: arrays are built with `from_fn`, not zero-filled and overwritten: the fill would
    // be a memset call per block.
    let mut f: [[T::Compute; B]; Q] = std::array::from_fn(|q| {
        if FAST {
            p.load_checked_before::<B>(bases.rdi[q] + x)
        } else if ODD {
            p.load::<B>(bases.rd[q] + wrap(x as isize - C[q][0] as isize, nx))
        } else {
            p.load::<B>(bases.rd[q] + x)
        }
    });
    let force: [[f64; B]; 3] = std::array::from_fn(|a| {
        std::array::from_fn(|l| match field_row {
            Some(row) if FORCED => body[a] + row[x + l][a],
            _ => body[a],
        })
    });
    let mut rho = [T::Compute::from_f64(1.0); B];
    let good = match op {
        Op::Trt(rates) => {
            // the force is summed in f64 and rounded once to the compute type
            let force: [[T::Compute; B]; 3] =
                std::array::from_fn(|a| std::array::from_fn(|l| T::Compute::from_f64(force[a][l])));
            trt::collide::<T::Compute, B, FORCED>(&mut f, &force, *rates, &mut rho)
        }
        Op::Mrt(mrt) => {
            for l in 0..B {
                let mut node = [0.0; Q];
                for q in 0..Q {
                    node[q] = f[q][l].to_f64();
                }
                let r = mrt.collide(&mut node, [force[0][l], force[1][l], force[2][l]]);
                rho[l] = T::Compute::from_f64(r);
                for q in 0..Q {
                    f[q][l] = T::Compute::from_f64(node[q]);
                }
            }
            rho.iter()
                .filter(|r| **r > T::Compute::ZERO && **r < T::Compute::INFINITY)
                .count()
        }
    };
    for q in 0..Q {
        if FAST {
            p.store_checked_before::<B>(bases.wri[q] + x, &f[q]);
        } else if ODD {
            p.store::<B>(bases.wr[q] + wrap(x as isize + C[q][0] as isize, nx), &f[q]);
        } else {
            p.store::<B>(bases.wr[q] + x, &f[q]);
        }
    }
    if good == B {
        None
    } else {
        rho.iter()
            .position(|r| !(*r > T::Compute::ZERO && *r < T::Compute::INFINITY))
            .map(|l| (l, rho[l].to_f64()))
    }
}

/// Processes one run; returns the first node (x, density) whose density was not positive and
/// finite.
#[inline(always)]
fn run_one<T: Real, const ODD: bool, const FORCED: bool>(
    p: Shared<T>,
    d: &Dims,
    run: Run,
    op: &Op<'_>,
    force: &ForceInput<'_>,
) -> Bad {
    let nx = d.nx;
    let bases = RowBases::new::<ODD>(d, run.row);
    let field_row = match force.field {
        Some((data, rows)) if rows[run.row] => Some(&data[run.row * nx..(run.row + 1) * nx]),
        _ => None,
    };
    let mut bad: Bad = None;
    let mut note = |x: usize, b: Bad| {
        if bad.is_none() {
            bad = b.map(|(l, rho)| (x + l, rho));
        }
    };
    // the part of the run whose neighbours along x need no periodic wrap
    let (xs, xe) = if ODD {
        (
            run.x0.max(1),
            run.x1.min(nx.saturating_sub(1)).max(run.x0.max(1)),
        )
    } else {
        (run.x0, run.x1)
    };
    // bounds of every block in xs..xe, checked once for the run
    for q in 0..Q {
        p.check_range(bases.rdi[q], xs, xe);
        p.check_range(bases.wri[q], xs, xe);
    }
    let mut x = run.x0;
    while x < xs {
        note(
            x,
            block::<T, 1, ODD, FORCED, false>(p, nx, &bases, x, field_row, force.body, op),
        );
        x += 1;
    }
    while x + 32 <= xe {
        note(
            x,
            block::<T, 32, ODD, FORCED, true>(p, nx, &bases, x, field_row, force.body, op),
        );
        x += 32;
    }
    if x + 16 <= xe {
        note(
            x,
            block::<T, 16, ODD, FORCED, true>(p, nx, &bases, x, field_row, force.body, op),
        );
        x += 16;
    }
    if x + 8 <= xe {
        note(
            x,
            block::<T, 8, ODD, FORCED, true>(p, nx, &bases, x, field_row, force.body, op),
        );
        x += 8;
    }
    if x + 4 <= xe {
        note(
            x,
            block::<T, 4, ODD, FORCED, true>(p, nx, &bases, x, field_row, force.body, op),
        );
        x += 4;
    }
    while x < xe {
        note(
            x,
            block::<T, 1, ODD, FORCED, true>(p, nx, &bases, x, field_row, force.body, op),
        );
        x += 1;
    }
    while x < run.x1 {
        note(
            x,
            block::<T, 1, ODD, FORCED, false>(p, nx, &bases, x, field_row, force.body, op),
        );
        x += 1;
    }
    bad
}

/// `run_one` compiled for AVX2 (the same IEEE operations, wider registers; no FMA contraction,
/// so the bits equal those of the baseline path).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_one_avx2<T: Real, const ODD: bool, const FORCED: bool>(
    p: Shared<T>,
    d: &Dims,
    run: Run,
    op: &Op<'_>,
    force: &ForceInput<'_>,
) -> Bad {
    run_one::<T, ODD, FORCED>(p, d, run, op, force)
}

/// `run_one` compiled for AVX-512 (as for AVX2: same operations, same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
fn run_one_avx512<T: Real, const ODD: bool, const FORCED: bool>(
    p: Shared<T>,
    d: &Dims,
    run: Run,
    op: &Op<'_>,
    force: &ForceInput<'_>,
) -> Bad {
    run_one::<T, ODD, FORCED>(p, d, run, op, force)
}

fn dispatch<T: Real, const ODD: bool, const FORCED: bool>(
    p: Shared<T>,
    d: &Dims,
    runs: &[Run],
    op: &Op<'_>,
    force: &ForceInput<'_>,
    parallel_from: usize,
) -> Option<Failure> {
    // NOTE: the CPU's features are read in one place for the whole workspace, the engine's
    // dispatch; AVX-512F there implies AVX2 and FMA.
    let level = simd::level();
    let one = |(i, run): (usize, &Run)| {
        let bad = match level {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `simd::level` found AVX-512F on this CPU.
            Level::Avx512F => unsafe { run_one_avx512::<T, ODD, FORCED>(p, d, *run, op, force) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `simd::level` found AVX2 (and FMA) on this CPU.
            Level::Avx2Fma => unsafe { run_one_avx2::<T, ODD, FORCED>(p, d, *run, op, force) },
            _ => run_one::<T, ODD, FORCED>(p, d, *run, op, force),
        };
        bad.map(|(x, rho)| Failure {
            run: i,
            node: run.row * d.nx + x,
            rho,
        })
    };
    let nodes: usize = runs.iter().map(|r| r.x1 - r.x0).sum();
    if nodes < parallel_from || rayon::current_num_threads() == 1 {
        // the first failure in run order, as the parallel reduction below picks it
        return runs.iter().enumerate().filter_map(one).reduce(|a, _| a);
    }
    runs.par_iter()
        .enumerate()
        .with_min_len(8)
        .filter_map(one)
        .reduce_with(|a, b| if a.run <= b.run { a } else { b })
}

/// Fluid nodes below which a step streams and collides on the calling thread: a parallel
/// region costs a hand-over to the pool and back, and on a loaded host a wait for a worker
/// to be scheduled, against a few µs of work per thousand nodes.
///
/// NOTE: the ESPResSo motivation scene (3,100 fluid nodes) ran its LB steps at 0.56 ms with a
/// parallel region each on a loaded host, against the 0.1 ms of its instructions; the serial
/// path gives the same bits (every node's update is independent of the order).
pub const PARALLEL_MIN_NODES: usize = 1 << 14;

/// The first node (in memory order) whose density was not positive and finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Failure {
    /// Index of the run.
    pub run: usize,
    /// Linear node index.
    pub node: usize,
    /// Its density before the collision (lattice units).
    pub rho: f64,
}

/// One fused stream–collide over all fluid runs, on the current rayon pool from
/// `parallel_from` fluid nodes (usually [`PARALLEL_MIN_NODES`]), else on the calling thread.
/// `odd` selects the kind of AA step. Returns the first node whose density was non-positive or
/// not finite.
#[allow(clippy::too_many_arguments)]
pub(crate) fn stream_collide<T: Real>(
    pops: &mut [T],
    d: &Dims,
    runs: &[Run],
    odd: bool,
    op: &Op<'_>,
    force: &ForceInput<'_>,
    parallel_from: usize,
) -> Option<Failure> {
    assert_eq!(
        pops.len(),
        Q * d.n(),
        "population array does not match the grid"
    );
    let p = Shared::new(pops);
    match (odd, force.forced()) {
        (false, false) => dispatch::<T, false, false>(p, d, runs, op, force, parallel_from),
        (false, true) => dispatch::<T, false, true>(p, d, runs, op, force, parallel_from),
        (true, false) => dispatch::<T, true, false>(p, d, runs, op, force, parallel_from),
        (true, true) => dispatch::<T, true, true>(p, d, runs, op, force, parallel_from),
    }
}

/// Where population $f_q$ of node `idx` is stored between steps: after an even number of
/// steps in slot $q$ of the node itself, after an odd number in slot $\bar q$ of node
/// $x - c_q$.
#[inline]
pub(crate) fn location(d: &Dims, idx: usize, q: usize, odd: bool) -> usize {
    if odd {
        let c = C[q];
        OPP[q] * d.n() + d.neighbour(idx, [-c[0], -c[1], -c[2]])
    } else {
        q * d.n() + idx
    }
}

/// [`location`] of every $q$ of node `idx` at once: the node's coordinates and their wrapped
/// neighbours along each axis are worked out once instead of once per $q$ (the same slots).
#[inline]
pub(crate) fn locations(d: &Dims, idx: usize, odd: bool) -> [usize; Q] {
    if !odd {
        let n = d.n();
        return std::array::from_fn(|q| q * n + idx);
    }
    locations_at(d, d.coords(idx), odd)
}

/// Per $q$, the offset from a node's index to the slot its population $f_q$ is in
/// ([`locations`]), for a node whose neighbours need no periodic wrap (any node in an even
/// step; in an odd one, a node off the grid's faces).
pub(crate) fn pull_offsets(d: &Dims, odd: bool) -> [isize; Q] {
    let n = d.n() as isize;
    let (sx, sy) = (d.nx as isize, (d.nx * d.ny) as isize);
    std::array::from_fn(|q| {
        if odd {
            let c = C[q].map(|c| c as isize);
            OPP[q] as isize * n - (c[0] + sx * c[1] + sy * c[2])
        } else {
            q as isize * n
        }
    })
}

/// [`locations`] of node `(i, j, k)`, for callers that know its coordinates (the exchange's
/// stencils): no division at all.
#[inline]
pub(crate) fn locations_at(d: &Dims, [i, j, k]: [usize; 3], odd: bool) -> [usize; Q] {
    let n = d.n();
    if !odd {
        let idx = d.index(i, j, k);
        return std::array::from_fn(|q| q * n + idx);
    }
    // [v - 1, v, v + 1] wrapped, indexed by 1 - c for the node x - c
    // NOTE: compares, not `%`: an integer division per neighbour cost more than the moments.
    let around = |v: usize, len: usize| {
        [
            if v == 0 { len - 1 } else { v - 1 },
            v,
            if v + 1 == len { 0 } else { v + 1 },
        ]
    };
    let (xs, ys, zs) = (around(i, d.nx), around(j, d.ny), around(k, d.nz));
    std::array::from_fn(|q| {
        let c = C[q];
        let at = |s: &[usize; 3], ca: i32| s[(1 - ca) as usize];
        OPP[q] * n + d.index(at(&xs, c[0]), at(&ys, c[1]), at(&zs, c[2]))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pull_offsets_are_the_locations_of_nodes_off_the_faces() {
        for (nx, ny, nz) in [(5, 4, 6), (3, 3, 3), (22, 14, 15), (4, 1, 5)] {
            let d = Dims { nx, ny, nz };
            for odd in [false, true] {
                let pull = pull_offsets(&d, odd);
                for idx in 0..d.n() {
                    let [i, j, k] = d.coords(idx);
                    let inner = i > 0 && i + 1 < nx && j > 0 && j + 1 < ny && k > 0 && k + 1 < nz;
                    if odd && !inner {
                        continue;
                    }
                    let at = locations(&d, idx, odd);
                    for q in 0..Q {
                        assert_eq!(idx.wrapping_add_signed(pull[q]), at[q], "{d:?} {idx} {q}");
                    }
                }
            }
        }
    }

    #[test]
    fn inner_row_bases_are_the_wrapped_ones() {
        for (nx, ny, nz) in [(5, 4, 6), (3, 3, 3), (22, 14, 15), (1, 2, 1), (4, 1, 5)] {
            let d = Dims { nx, ny, nz };
            for row in 0..ny * nz {
                assert_eq!(
                    RowBases::new::<true>(&d, row),
                    RowBases::wrapped::<true>(&d, row),
                    "{d:?} row {row}"
                );
                assert_eq!(
                    RowBases::new::<false>(&d, row),
                    RowBases::wrapped::<false>(&d, row)
                );
            }
        }
    }
}
