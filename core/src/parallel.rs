//! Deterministic parallel building blocks: fixed-chunk sums and the element-layout
//! fill-and-gather pair.
//!
//! NOTE: work is cut into chunks of a fixed size ([`CHUNK`]) that does not depend on the
//! number of threads, partial results are combined in chunk order, and per-element force
//! contributions reach each node in a fixed order (the mesh's incidence, [`gather`]). The bits
//! of every result therefore depend on the input alone: 1 thread and 2 threads agree.

use crate::Vec3;
use crate::mesh::Incidence;
use rayon::prelude::*;

/// Running sums per chunk of [`sum`], [`sum_vec3`] and [`sum_pair`]: a fixed count that the
/// compiler keeps in one vector register.
const SUMS: usize = 4;

/// Elements per parallel work item.
pub const CHUNK: usize = 1024;

/// Items of work (elements, nodes, terms) below which a loop runs on the calling thread.
pub const PARALLEL_MIN_ITEMS: usize = 4096;

/// Whether `items` of work are worth a parallel region: enough of them, and more than one
/// thread. A region costs more than a few thousand cheap items, and much more when the caller
/// is not a rayon worker (the work is then handed to the pool and back). Every loop of this
/// crate cuts its work into fixed chunks either way, so the answer never changes a bit.
#[inline]
pub fn worth_parallel(items: usize) -> bool {
    items >= PARALLEL_MIN_ITEMS && rayon::current_num_threads() > 1
}

/// Fills `out[i * K .. (i + 1) * K]` with `element(i)` for every element `i`, in parallel.
#[inline]
pub fn fill_elements<const K: usize, F>(out: &mut [Vec3], element: F)
where
    F: Fn(usize) -> [Vec3; K] + Sync,
{
    debug_assert_eq!(out.len() % K, 0);
    let fill = |(c, chunk): (usize, &mut [Vec3])| {
        for (j, slot) in chunk.chunks_exact_mut(K).enumerate() {
            slot.copy_from_slice(&element(c * CHUNK + j));
        }
    };
    if worth_parallel(out.len() / K) {
        out.par_chunks_mut(K * CHUNK).enumerate().for_each(fill);
    } else {
        out.chunks_mut(K * CHUNK).enumerate().for_each(fill);
    }
}

/// Adds to `forces[i]` the per-element contributions of node `i`, read from `contrib`
/// (laid out `element * K + corner`) through `incidence`, in incidence order. Returns whether
/// every resulting force is finite.
#[inline]
pub fn gather(incidence: &Incidence, contrib: &[Vec3], forces: &mut [Vec3]) -> bool {
    debug_assert_eq!(incidence.nodes(), forces.len());
    let (offsets, slots) = incidence.raw();
    let gather_chunk = |(c, chunk): (usize, &mut [Vec3])| {
        // NOTE: 0 · x is ±0 for every finite x and NaN otherwise, so one running sum of
        // those products tells whether any force of the chunk is non-finite, without a
        // branch per node.
        let mut probe = Vec3::zeros();
        let rows = offsets[c * CHUNK..=c * CHUNK + chunk.len()].windows(2);
        for (f, row) in chunk.iter_mut().zip(rows) {
            let mut sum = Vec3::zeros();
            for &s in &slots[row[0] as usize..row[1] as usize] {
                sum += contrib[s as usize];
            }
            *f += sum;
            probe += *f * 0.0;
        }
        probe == Vec3::zeros()
    };
    if worth_parallel(forces.len()) {
        forces
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(gather_chunk)
            .reduce(|| true, |a, b| a && b)
    } else {
        // Every chunk must be gathered, so no short-circuit here.
        forces
            .chunks_mut(CHUNK)
            .enumerate()
            .map(gather_chunk)
            .fold(true, |a, b| a & b)
    }
}

/// The first element whose `K` contributions are not all finite.
pub fn first_non_finite<const K: usize>(contrib: &[Vec3]) -> Option<usize> {
    contrib
        .chunks_exact(K)
        .position(|c| c.iter().any(|v| !v.iter().all(|x| x.is_finite())))
}

/// Σ_{i < n} term(i), summed in fixed chunks (four running sums each) combined in order.
pub fn sum<F>(n: usize, term: F) -> f64
where
    F: Fn(usize) -> f64 + Sync,
{
    let partial = per_chunk(n, |c| {
        four_sums(c * CHUNK, ((c + 1) * CHUNK).min(n), -0.0, &term)
    });
    partial.iter().sum()
}

/// Σ_{start ≤ i < end} term(i) in four running sums (item i into sum i mod 4 of its run),
/// added in lane order at the end: a fixed order that the compiler can keep in one vector
/// register, where a single running sum is a chain of dependent additions.
#[inline(always)]
pub(crate) fn four_sums<T, F>(start: usize, end: usize, zero: T, term: &F) -> T
where
    T: Copy + std::ops::AddAssign + std::ops::Add<Output = T>,
    F: Fn(usize) -> T,
{
    let mut acc = [zero; SUMS];
    let mut i = start;
    while i + SUMS <= end {
        for (l, a) in acc.iter_mut().enumerate() {
            *a += term(i + l);
        }
        i += SUMS;
    }
    for (a, j) in acc.iter_mut().zip(i..end) {
        *a += term(j);
    }
    ((acc[0] + acc[1]) + acc[2]) + acc[3]
}

/// `f(c)` for every chunk `c` of `n` items, in chunk order, in parallel when
/// [`worth_parallel`]. The results do not depend on which.
pub(crate) fn per_chunk<T: Send, F: Fn(usize) -> T + Sync + Send>(n: usize, f: F) -> Vec<T> {
    let chunks = n.div_ceil(CHUNK);
    if !worth_parallel(n) {
        (0..chunks).map(f).collect()
    } else {
        (0..chunks).into_par_iter().map(f).collect()
    }
}

/// `f(c, chunk)` for every [`CHUNK`]-sized chunk `c` of `data`, in parallel when
/// [`worth_parallel`].
pub fn for_each_chunk_mut<T: Send, F: Fn(usize, &mut [T]) + Sync>(data: &mut [T], f: F) {
    if !worth_parallel(data.len()) {
        data.chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, d)| f(c, d));
    } else {
        data.par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, d)| f(c, d));
    }
}

/// Σ_{i < n} term(i) for vectors, summed in fixed chunks combined in order.
pub fn sum_vec3<F>(n: usize, term: F) -> Vec3
where
    F: Fn(usize) -> Vec3 + Sync,
{
    let partial = per_chunk(n, |c| {
        four_sums(c * CHUNK, ((c + 1) * CHUNK).min(n), Vec3::zeros(), &term)
    });
    partial.iter().sum()
}

/// (Σ terms.0, Σ terms.1) over `n` items, per [`CHUNK`] items four running sums (item `i` into
/// sum `i mod 4` of its chunk) added in order, the chunks added in chunk order from −0: the
/// order of the engine's four-wide sums over a lane table (`engine::kernels::sum_lanes_pair`),
/// so both give the same bits when their terms do.
pub fn sum_pair<F>(n: usize, term: F) -> (f64, f64)
where
    F: Fn(usize) -> (f64, f64) + Sync,
{
    let partial = per_chunk(n, |c| {
        let (start, end) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
        let mut acc = [(-0.0, -0.0); SUMS];
        let mut i = start;
        while i + SUMS <= end {
            for (l, a) in acc.iter_mut().enumerate() {
                let (s, v) = term(i + l);
                a.0 += s;
                a.1 += v;
            }
            i += SUMS;
        }
        for (a, j) in acc.iter_mut().zip(i..end) {
            let (s, v) = term(j);
            a.0 += s;
            a.1 += v;
        }
        (
            ((acc[0].0 + acc[1].0) + acc[2].0) + acc[3].0,
            ((acc[0].1 + acc[1].1) + acc[2].1) + acc[3].1,
        )
    });
    partial
        .iter()
        .fold((-0.0, -0.0), |(s, v), (a, b)| (s + a, v + b))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::{Mesh, Surface, geometry, shapes};

    /// A level-3 icosphere with its nodes moved radially by up to 10 %: the fixture of the
    /// reduction tests here and of the engine's lane-sum tests.
    pub(crate) fn sphere() -> (Mesh, Vec<Vec3>) {
        let (p, t) = shapes::icosphere(3);
        let (mesh, _) = Mesh::new(&p, &t, Surface::Closed).unwrap();
        let x = p
            .iter()
            .enumerate()
            .map(|(i, p)| p * (1.0 + 0.1 * ((i * 31) % 17) as f64 / 17.0))
            .collect();
        (mesh, x)
    }

    /// The element-layout pair that `docs/CUSTOM-MODULUS.md` recommends to modules outside oif
    /// gives what a plain serial scatter in element order gives, and names a bad element.
    #[test]
    fn element_layout_fill_and_gather_equal_a_serial_scatter() {
        let (mesh, x) = sphere();
        let tris = mesh.triangles();
        let element = |t: usize| {
            let [a, b, c] = tris[t].0;
            let n = geometry::double_area_vector(&x[a], &x[b], &x[c]);
            [n * 0.5, n * -0.25, x[c] - x[a]]
        };
        let mut contrib = vec![Vec3::zeros(); 3 * tris.len()];
        fill_elements::<3, _>(&mut contrib, element);
        let mut gathered = vec![Vec3::zeros(); mesh.nodes()];
        assert!(gather(mesh.triangle_incidence(), &contrib, &mut gathered));
        let mut scattered = vec![Vec3::zeros(); mesh.nodes()];
        for (t, tri) in tris.iter().enumerate() {
            for (k, &v) in tri.0.iter().enumerate() {
                scattered[v] += element(t)[k];
            }
        }
        assert_eq!(gathered, scattered);
        assert_eq!(first_non_finite::<3>(&contrib), None);
        contrib[3 * 17 + 2].y = f64::NAN;
        assert_eq!(first_non_finite::<3>(&contrib), Some(17));
        assert!(!gather(mesh.triangle_incidence(), &contrib, &mut gathered));
    }
}
