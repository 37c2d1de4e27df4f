//! Lane kernels and the chunk loops that run them: the corner gather of a chunk, the loop that
//! adds a kernel's contributions for a chunk ([`add_lane_chunk`]), and four-wide sums over a
//! lane table ([`sum_lanes_pair`]). Every loop here is compiled per CPU level
//! (`simd::dispatch!`) with the same bits.

use super::lanes::{self, F4, LANES, V4, group_len};
use super::pass::LaneChunk;
use super::simd::dispatch;
use crate::Vec3;
use crate::parallel::{CHUNK, per_chunk};
use rayon::prelude::*;

/// A force law computed [`LANES`] elements at a time (see [`super::lanes`]).
pub trait LaneKernel<const K: usize>: Sync {
    /// The `K` contributions of the elements `LANES g .. LANES g + LANES` (one per lane) of
    /// lane group `g`, whose corner positions are `x` (corner `k` of every lane in `x[k]`).
    /// The lanes past the last element are discarded, whatever they hold.
    ///
    /// Implementations should be `#[inline(always)]`, so that the kernel is compiled into
    /// each instruction-set variant of the loop that calls it.
    fn compute(&self, g: usize, x: &[V4; K]) -> [V4; K];
}

/// The `K` corner vectors of one lane group stored at `group` (length [`group_len`]`(K)`).
#[inline(always)]
pub fn load_group<const K: usize>(group: &[f64]) -> [V4; K] {
    let group = &group[..group_len(K)];
    // NOTE: a loop rather than `std::array::from_fn`, whose generic helpers are not always
    // inlined into the AVX2 variant of a loop.
    let mut r = [V4::ZERO; K];
    for (k, v) in r.iter_mut().enumerate() {
        let o = 3 * k;
        *v = V4 {
            x: lanes::load(group, o),
            y: lanes::load(group, o + 1),
            z: lanes::load(group, o + 2),
        };
    }
    r
}

#[inline(always)]
fn gather_group<const K: usize>(t: &[[u32; LANES]; K], x: &[Vec3]) -> [V4; K] {
    let mut r = [V4::ZERO; K];
    for (v, idx) in r.iter_mut().zip(t) {
        *v = V4::gather_u32(x, *idx);
    }
    r
}

#[inline(always)]
fn store_group<const K: usize>(group: &mut [f64], r: &[V4; K]) {
    for (k, v) in r.iter().enumerate() {
        let o = 3 * LANES * k;
        group[o..o + LANES].copy_from_slice(&v.x.0);
        group[o + LANES..o + 2 * LANES].copy_from_slice(&v.y.0);
        group[o + 2 * LANES..o + 3 * LANES].copy_from_slice(&v.z.0);
    }
}

#[inline(always)]
fn add_group<const K: usize>(group: &mut [f64], r: &[V4; K]) {
    let group = &mut group[..group_len(K)];
    for (k, v) in r.iter().enumerate() {
        let o = 3 * LANES * k;
        for (c, lane) in [v.x, v.y, v.z].iter().enumerate() {
            let dst = &mut group[o + c * LANES..o + (c + 1) * LANES];
            for (d, v) in dst.iter_mut().zip(lane.0) {
                *d += v;
            }
        }
    }
}

/// [`gather_corners`] without AVX2 (a copy: no variant of it would be faster).
fn gather_corners_body<const K: usize>(
    table: &[[[u32; LANES]; K]],
    x: &[Vec3],
    first: usize,
    out: &mut [f64],
) {
    for (g, group) in out.chunks_exact_mut(group_len(K)).enumerate() {
        store_group(group, &gather_group(&table[first + g], x));
    }
}

dispatch!(add_chunk / add_chunk_body<const K: usize; L: LaneKernel<K>>(
    first: usize,
    corners: &[f64],
    acc: &mut [f64],
    overwrite: bool,
    stride: usize,
    limit: usize,
    kernel: &L
) {
    // NOTE: `stride` is the group length of the buffers, which may hold more corners than the
    // kernel's `K` (an edge or triangle law in a pass over hinges, whose first corners are
    // the edge or the triangle): the kernel reads and adds to the first `K`, and overwriting
    // clears the others. Elements from `limit` on are not the law's (the hinges past the
    // triangles): their groups are skipped and, in the group of `limit`, their lanes add 0.
    let count = (acc.len() / stride).min(limit.div_ceil(LANES).saturating_sub(first));
    let groups = acc[..count * stride]
        .chunks_exact_mut(stride)
        .zip(corners.chunks_exact(stride))
        .enumerate();
    for (g, (group, x)) in groups {
        let mut r = kernel.compute(first + g, &load_group::<K>(x));
        if LANES * (first + g + 1) > limit {
            let lane = F4(lanes::each(|l| (LANES * (first + g) + l) as f64));
            let real = lane.lt(F4::splat(limit as f64));
            let zero = F4::splat(0.0);
            for v in &mut r {
                v.x = F4::select(real, v.x, zero);
                v.y = F4::select(real, v.y, zero);
                v.z = F4::select(real, v.z, zero);
            }
        }
        if overwrite {
            store_group(group, &r);
            if stride > group_len(K) {
                group[group_len(K)..].fill(0.0);
            }
        } else {
            add_group(group, &r);
        }
    }
});

dispatch!(fill_chunk / fill_chunk_body<const K: usize; L: LaneKernel<K>>(
    table: &[[[u32; LANES]; K]],
    x: &[Vec3],
    first: usize,
    out: &mut [f64],
    kernel: &L
) {
    for (g, group) in out.chunks_exact_mut(group_len(K)).enumerate() {
        let corners = gather_group(&table[first + g], x);
        store_group(group, &kernel.compute(first + g, &corners));
    }
});

/// Writes the corner positions of lane groups `first ..` (as many as `out` holds, whole
/// groups) into `out`, in the lane layout of [`super::lanes::lane_offset`]: the input of
/// [`add_lane_chunk`].
pub fn gather_corners<const K: usize>(
    table: &[[[u32; LANES]; K]],
    x: &[Vec3],
    first: usize,
    out: &mut [f64],
) {
    debug_assert_eq!(out.len() % group_len(K), 0);
    #[cfg(target_arch = "x86_64")]
    if super::simd::level() >= super::simd::Level::Avx2Fma {
        #[allow(unsafe_code)]
        // SAFETY: the CPU has AVX2 (its detected level, just above).
        unsafe {
            transpose::gather_corners_avx2::<K>(table, x, first, out)
        };
        return;
    }
    gather_corners_body::<K>(table, x, first, out);
}

/// The corner gather and the force scatter of the element passes with AVX2 shuffles: four
/// positions become the x, y and z vectors of a lane group (and back) in a handful of
/// instructions instead of twelve scalar moves. Pure data movement and the same lane-wise
/// additions as the scalar code, so the bits are those of the portable path.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
pub(crate) mod transpose {
    use super::{LANES, Vec3, group_len};
    use std::arch::x86_64::*;

    /// Loads `x[i]` as its (x, y) pair and its z.
    #[inline(always)]
    fn load(x: &[Vec3], i: u32) -> (__m128d, __m128d) {
        let p = x[i as usize].as_ptr();
        // SAFETY: `p` points at the three contiguous `f64` of a `Vec3` (bounds-checked
        // above); the loads read elements 0–1 and 2. SSE2 is part of x86_64.
        unsafe { (_mm_loadu_pd(p), _mm_load_sd(p.add(2))) }
    }

    /// [`super::gather_corners`] with AVX2.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn gather_corners_avx2<const K: usize>(
        table: &[[[u32; LANES]; K]],
        x: &[Vec3],
        first: usize,
        out: &mut [f64],
    ) {
        for (g, group) in out.chunks_exact_mut(group_len(K)).enumerate() {
            for (k, idx) in table[first + g].iter().enumerate() {
                let (xy0, z0) = load(x, idx[0]);
                let (xy1, z1) = load(x, idx[1]);
                let (xy2, z2) = load(x, idx[2]);
                let (xy3, z3) = load(x, idx[3]);
                let dst = &mut group[3 * LANES * k..3 * LANES * (k + 1)];
                // SAFETY: AVX2 is enabled; `dst` holds 12 `f64`, the three stores write
                // 0–3, 4–7 and 8–11.
                unsafe {
                    let xs = _mm256_set_m128d(_mm_unpacklo_pd(xy2, xy3), _mm_unpacklo_pd(xy0, xy1));
                    let ys = _mm256_set_m128d(_mm_unpackhi_pd(xy2, xy3), _mm_unpackhi_pd(xy0, xy1));
                    let zs = _mm256_set_m128d(_mm_unpacklo_pd(z2, z3), _mm_unpacklo_pd(z0, z1));
                    let d = dst.as_mut_ptr();
                    _mm256_storeu_pd(d, xs);
                    _mm256_storeu_pd(d.add(LANES), ys);
                    _mm256_storeu_pd(d.add(2 * LANES), zs);
                }
            }
        }
    }
}

/// Adds the contributions `kernel` computes for the lane groups of `chunk` into `acc`, from
/// the chunk's corner positions ([`gather_corners`]); `acc` holds the same whole groups. The
/// first law of a pass writes instead of adding ([`LaneChunk::overwrite`]). Runs 4-wide on
/// AVX2 when the CPU has it (chosen at run time), SSE2 otherwise, with the same bits.
pub fn add_lane_chunk<const K: usize, L: LaneKernel<K>>(
    chunk: &LaneChunk<'_>,
    acc: &mut [f64],
    kernel: &L,
) {
    debug_assert_eq!(chunk.corners.len(), acc.len());
    assert!(
        chunk.group_corners >= K,
        "a {K}-corner kernel in a pass of {}-corner elements",
        chunk.group_corners
    );
    // A triangle law covers the pass's first `chunk.triangles` elements; the others, all.
    let limit = if K == 3 { chunk.triangles } else { usize::MAX };
    add_chunk::<K, L>(
        chunk.first_group,
        chunk.corners,
        acc,
        chunk.overwrite,
        group_len(chunk.group_corners),
        limit,
        kernel,
    );
}

/// Fills a lane-layout buffer (length [`super::lanes::buffer_len`]) with the contributions
/// of `n` elements whose corners `table` indexes into `x`, in parallel over fixed chunks: the
/// reference the lane kernels are tested against, element by element. (The engine's element
/// passes, [`super::ForceSet`], run the same kernels chunk by chunk for several laws at
/// once and add into the node forces.)
pub fn fill_lanes<const K: usize, L: LaneKernel<K>>(
    out: &mut [f64],
    n: usize,
    table: &[[[u32; LANES]; K]],
    x: &[Vec3],
    kernel: &L,
) {
    assert_eq!(out.len(), super::lanes::buffer_len::<K>(n));
    if n == 0 {
        return;
    }
    out.par_chunks_mut(group_len(K) * CHUNK / LANES)
        .enumerate()
        .for_each(|(c, chunk)| fill_chunk::<K, L>(table, x, c * CHUNK / LANES, chunk, kernel));
}

/// The first of `n` elements whose `K` contributions in a lane-layout buffer are not all
/// finite.
pub fn first_non_finite_lanes<const K: usize>(contrib: &[f64], n: usize) -> Option<usize> {
    (0..n).find(|&e| {
        (0..K).any(|k| {
            let o = super::lanes::lane_offset::<K>(e * K + k);
            [o, o + LANES, o + 2 * LANES]
                .iter()
                .any(|&o| !contrib[o].is_finite())
        })
    })
}

/// Two sums over the elements of a lane table, computed [`LANES`] elements at a time
/// ([`sum_lanes_pair`]).
pub trait LaneSum<const K: usize>: Sync {
    /// The two terms of each lane's element, from its corner positions `x`.
    fn terms(&self, x: &[V4; K]) -> (F4, F4);
}

/// Lane groups gathered at a time by [`sum_lanes_pair`]: their corners (≤ 12 KiB) stay in
/// the level-1 cache.
const SUM_BLOCK: usize = 32;

/// (Σ terms.0, Σ terms.1) over the `n` elements of `table` at positions `x`, four lanes at a
/// time (AVX2 when the CPU has it, with the same bits): per [`CHUNK`] elements one partial sum
/// per lane, the lanes added in lane order, the chunks in chunk order. The padding lanes of
/// the last group add nothing.
pub fn sum_lanes_pair<const K: usize, L: LaneSum<K>>(
    table: &[[[u32; LANES]; K]],
    x: &[Vec3],
    n: usize,
    term: &L,
) -> (f64, f64) {
    assert!(n <= table.len() * LANES);
    let per_chunk_groups = CHUNK / LANES;
    let partial = per_chunk(n, |c| {
        let groups = c * per_chunk_groups..((c + 1) * per_chunk_groups).min(n.div_ceil(LANES));
        let mut corners = [0.0; SUM_BLOCK * group_len(4)];
        let (mut s0, mut s1) = (F4::splat(-0.0), F4::splat(-0.0));
        for first in groups.clone().step_by(SUM_BLOCK) {
            let count = SUM_BLOCK.min(groups.end - first);
            let xs = &mut corners[..count * group_len(K)];
            gather_corners::<K>(table, x, first, xs);
            sum_block::<K, L>(xs, first, n, term, &mut s0, &mut s1);
        }
        let lanes = |s: F4| ((s.0[0] + s.0[1]) + s.0[2]) + s.0[3];
        (lanes(s0), lanes(s1))
    });
    partial
        .iter()
        .fold((-0.0, -0.0), |(s, v), (a, b)| (s + a, v + b))
}

dispatch!(sum_block / sum_block_body<const K: usize; L: LaneSum<K>>(
    corners: &[f64],
    first: usize,
    n: usize,
    term: &L,
    s0: &mut F4,
    s1: &mut F4
) {
    for (j, group) in corners.chunks_exact(group_len(K)).enumerate() {
        let (t0, t1) = term.terms(&load_group::<K>(group));
        let g = first + j;
        if LANES * (g + 1) <= n {
            *s0 = *s0 + t0;
            *s1 = *s1 + t1;
        } else {
            // The last, partial group: only its real lanes count.
            let real = F4(super::lanes::each(|l| (LANES * g + l) as f64)).lt(F4::splat(n as f64));
            let zero = F4::splat(-0.0);
            *s0 = *s0 + F4::select(real, t0, zero);
            *s1 = *s1 + F4::select(real, t1, zero);
        }
    }
});

#[cfg(test)]
mod tests {
    use super::super::lanes::{LANES, V4, buffer_len, lane_offset};
    use super::super::layout::Layout;
    use super::*;
    use crate::geometry;
    use crate::parallel::tests::sphere;

    struct Dihedral;

    impl LaneKernel<4> for Dihedral {
        #[inline(always)]
        fn compute(&self, _g: usize, x: &[V4; 4]) -> [V4; 4] {
            let [a, b, c, d] = x;
            super::super::geometry::dihedral_angle_and_gradient_x4(a, b, c, d).1
        }
    }

    #[test]
    fn every_cpu_variant_of_a_lane_kernel_gives_the_scalar_bits() {
        let (mesh, x) = sphere();
        let n = mesh.hinges().len() - 1;
        let corners: Vec<[usize; 4]> = mesh.hinges()[..n]
            .iter()
            .map(|h| [h.a, h.b, h.c, h.d])
            .collect();
        let table = super::super::lanes::index_table(&corners);
        let layout = Layout::new(&mesh);
        let kernel = Dihedral;
        let mut dispatched = vec![0.0; buffer_len::<4>(n)];
        fill_lanes(&mut dispatched, n, &table, &x, &kernel);
        let mut portable = vec![0.0; buffer_len::<4>(n)];
        for (c, chunk) in portable
            .chunks_mut(group_len(4) * CHUNK / LANES)
            .enumerate()
        {
            fill_chunk_body(&table, &x, c * CHUNK / LANES, chunk, &kernel);
        }
        assert_eq!(dispatched, portable);
        // The element-pass route: corners gathered first, contributions added into zeros,
        // in chunks of another size; dispatched and portable.
        let mut corners = vec![0.0; buffer_len::<4>(n)];
        let mut summed = vec![0.0; buffer_len::<4>(n)];
        let mut summed_portable = vec![0.0; buffer_len::<4>(n)];
        let step = 7 * group_len(4);
        for (c, ((xs, acc), acc_p)) in corners
            .chunks_mut(step)
            .zip(summed.chunks_mut(step))
            .zip(summed_portable.chunks_mut(step))
            .enumerate()
        {
            gather_corners(&table, &x, 7 * c, xs);
            let chunk = LaneChunk {
                first_group: 7 * c,
                corners: xs,
                overwrite: false,
                frames: &[],
                triangles: 0,
                group_corners: 4,
                layout: &layout,
            };
            add_lane_chunk(&chunk, acc, &kernel);
            add_lane_chunk(&chunk, acc, &kernel);
            add_chunk_body(7 * c, xs, acc_p, true, group_len(4), usize::MAX, &kernel);
            add_chunk_body(7 * c, xs, acc_p, false, group_len(4), usize::MAX, &kernel);
        }
        // The shuffle gather (AVX2) moves the same bits as the portable one.
        let mut corners_portable = vec![0.0; buffer_len::<4>(n)];
        gather_corners_body(&table, &x, 0, &mut corners_portable);
        assert_eq!(corners, corners_portable);
        let doubled: Vec<f64> = portable.iter().map(|v| v + v).collect();
        assert_eq!(summed, doubled);
        assert_eq!(summed_portable, doubled);
        for (i, h) in mesh.hinges()[..n].iter().enumerate() {
            let g = geometry::dihedral_gradient(&x[h.a], &x[h.b], &x[h.c], &x[h.d]);
            for (k, g) in g.iter().enumerate() {
                let o = lane_offset::<4>(i * 4 + k);
                let lane = [portable[o], portable[o + LANES], portable[o + 2 * LANES]];
                assert_eq!(lane, [g.x, g.y, g.z], "hinge {i} corner {k}");
            }
        }
    }

    struct AreaAndOne;

    impl LaneSum<3> for AreaAndOne {
        fn terms(&self, x: &[V4; 3]) -> (F4, F4) {
            let [a, b, c] = x;
            ((*b - *a).cross(&(*c - *a)).norm(), F4::splat(1.0))
        }
    }

    /// Lane sums count every element once (not the padding lanes of the last group) and
    /// agree with a serial sum to round-off, across several chunks.
    #[test]
    fn lane_sums_count_each_element_once() {
        let (mesh, x) = sphere();
        let tris = mesh.triangles();
        for n in [tris.len(), tris.len() - 3, 5, 1] {
            let (area, count) =
                sum_lanes_pair(Layout::new(&mesh).triangle_lanes(), &x, n, &AreaAndOne);
            assert_eq!(count, n as f64);
            let serial: f64 = tris[..n]
                .iter()
                .map(|t| 2.0 * geometry::area(&x[t.0[0]], &x[t.0[1]], &x[t.0[2]]))
                .sum();
            assert!(
                (area - serial).abs() <= 1e-13 * serial,
                "{n}: {area} vs {serial}"
            );
        }
        // At rest an object has exactly its rest area and volume: the same sums.
        let rest = crate::RestShape::new(&mesh, &x).unwrap();
        let needs = crate::Needs {
            area: true,
            volume: true,
            ..crate::Needs::NONE
        };
        let q = crate::ObjectQuantities::compute(&mesh, &x, needs);
        assert_eq!((q.area(), q.volume()), (rest.area, rest.volume.unwrap()));
        // The engine's four-wide sums give the vocabulary's bits, here and off rest.
        let layout = Layout::new(&mesh);
        for scale in [1.0, 1.37, 0.61] {
            let y: Vec<Vec3> = x.iter().map(|p| p * scale).collect();
            for (area, volume) in [(true, true), (true, false), (false, true)] {
                let lanes = super::super::pass::area_and_volume(&layout, &mesh, &y, area, volume);
                let scalar = crate::measure::area_and_volume(&mesh, &y, area, volume);
                assert_eq!(lanes.0.to_bits(), scalar.0.to_bits());
                assert_eq!(lanes.1.to_bits(), scalar.1.to_bits());
            }
        }
    }
}
