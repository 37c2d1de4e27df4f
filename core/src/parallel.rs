//! Deterministic parallel building blocks.
//!
//! NOTE: work is cut into chunks of a fixed size ([`CHUNK`]) that does not depend on the
//! number of threads, partial results are combined in chunk order, and per-element force
//! contributions are gathered per node through the mesh's incidence in a fixed order. The
//! bits of every result therefore depend on the input alone: 1 thread and 2 threads agree.

use crate::Vec3;
use crate::mesh::Incidence;
use rayon::prelude::*;

/// Elements per parallel work item.
pub const CHUNK: usize = 1024;

/// Fills `out[i * K .. (i + 1) * K]` with `element(i)` for every element `i`, in parallel.
#[inline]
pub fn fill_elements<const K: usize, F>(out: &mut [Vec3], element: F)
where
    F: Fn(usize) -> [Vec3; K] + Sync,
{
    debug_assert_eq!(out.len() % K, 0);
    out.par_chunks_mut(K * CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| {
            for (j, slot) in chunk.chunks_exact_mut(K).enumerate() {
                slot.copy_from_slice(&element(c * CHUNK + j));
            }
        });
}

/// Adds to `forces[i]` the per-element contributions of node `i`, read from `contrib`
/// (laid out `element * K + corner`) through `incidence`, in incidence order. Returns whether
/// every resulting force is finite.
#[inline]
pub fn gather(incidence: &Incidence, contrib: &[Vec3], forces: &mut [Vec3]) -> bool {
    debug_assert_eq!(incidence.nodes(), forces.len());
    forces
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut finite = true;
            for (j, f) in chunk.iter_mut().enumerate() {
                let mut sum = Vec3::zeros();
                for &s in incidence.of(c * CHUNK + j) {
                    sum += contrib[s as usize];
                }
                *f += sum;
                finite &= f.x.is_finite() && f.y.is_finite() && f.z.is_finite();
            }
            finite
        })
        .reduce(|| true, |a, b| a && b)
}

/// The first element whose `K` contributions are not all finite.
pub fn first_non_finite<const K: usize>(contrib: &[Vec3]) -> Option<usize> {
    contrib
        .chunks_exact(K)
        .position(|c| c.iter().any(|v| !v.iter().all(|x| x.is_finite())))
}

/// Σ_{i < n} term(i), summed in fixed chunks combined in order.
pub fn sum<F>(n: usize, term: F) -> f64
where
    F: Fn(usize) -> f64 + Sync,
{
    let partial: Vec<f64> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            (c * CHUNK..((c + 1) * CHUNK).min(n))
                .map(&term)
                .sum::<f64>()
        })
        .collect();
    partial.iter().sum()
}

/// Σ_{i < n} term(i) for vectors, summed in fixed chunks combined in order.
pub fn sum_vec3<F>(n: usize, term: F) -> Vec3
where
    F: Fn(usize) -> Vec3 + Sync,
{
    let partial: Vec<Vec3> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            (c * CHUNK..((c + 1) * CHUNK).min(n))
                .map(&term)
                .sum::<Vec3>()
        })
        .collect();
    partial.iter().sum()
}
