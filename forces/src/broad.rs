//! The broad phase shared by the interactions between objects ([`crate::contact`],
//! [`crate::membrane_normal`]): the nodes are split into runs of consecutive nodes of one
//! object (one run per object when an object's nodes are contiguous, as in a simulation) with
//! their bounding boxes, and the pairs of runs of different objects whose boxes, widened by
//! the interaction's reach, meet (per axis, minimum image) are found by testing every pair up
//! to [`ALL_PAIRS_RUNS`] runs and over a cell list of the runs' centres beyond. Each
//! interaction then keeps as candidates what lies within its margin of a partner's box
//! ([`Broad::near`]). No allocation once the buffers have grown.

use oif_core::Vec3;
use oif_core::neighbors::{CellList, NeighborError};

/// Runs of objects up to which every pair of runs is tested; beyond, a cell list over the
/// runs' centres finds the pairs whose boxes may meet.
pub(crate) const ALL_PAIRS_RUNS: usize = 32;

/// A maximal run of consecutive nodes of one object and its bounding box (centre ± half).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Run {
    pub(crate) start: usize,
    pub(crate) end: usize,
    pub(crate) owner: u32,
    pub(crate) centre: Vec3,
    pub(crate) half: Vec3,
}

/// The buffers of the broad phase (kept between evaluations: no allocation once grown).
#[derive(Debug, Clone)]
pub(crate) struct Broad {
    runs: Vec<Run>,
    /// The runs' centres, for the cell list over runs.
    centres: Vec<Vec3>,
    /// A cell list over the runs' centres (its cutoff set at each evaluation).
    run_cells: CellList,
    /// An empty cell list with the same periods, whose minimum image every displacement here
    /// takes.
    image: CellList,
    /// Pairs of runs (p < q) of different objects whose widened boxes meet.
    pairs: Vec<(u32, u32)>,
    /// `partner_start[p]..partner_start[p + 1]` indexes `partners` for run p's partners.
    partner_start: Vec<u32>,
    partners: Vec<u32>,
    /// Scratch of the counting sort: the next free slot of each run's partners.
    slot: Vec<u32>,
    /// The largest coordinate magnitude (and period) of the last evaluation.
    scale: f64,
}

impl Broad {
    /// The broad phase for interactions reaching `reach`, on the axes of `periods`.
    pub(crate) fn new(reach: f64, periods: [Option<f64>; 3]) -> Result<Self, NeighborError> {
        Ok(Broad {
            runs: Vec::new(),
            centres: Vec::new(),
            run_cells: CellList::new(reach, periods)?,
            image: CellList::new(reach, periods)?,
            pairs: Vec::new(),
            partner_start: Vec::new(),
            partners: Vec::new(),
            slot: Vec::new(),
            scale: 0.0,
        })
    }

    /// The displacement `a − b` (minimum image).
    #[inline]
    pub(crate) fn displacement(&self, a: &Vec3, b: &Vec3) -> Vec3 {
        self.image.displacement(a, b)
    }

    /// The runs of the last [`find`](Self::find).
    pub(crate) fn runs(&self) -> &[Run] {
        &self.runs
    }

    /// The runs whose widened boxes meet run `p`'s.
    pub(crate) fn partners(&self, p: usize) -> &[u32] {
        &self.partners[self.partner_start[p] as usize..self.partner_start[p + 1] as usize]
    }

    /// `reach` widened by a relative 10⁻⁹ and the coordinates' round-off, so that keeping a
    /// node within `reach` of a box is never a matter of rounding.
    pub(crate) fn margin(&self, reach: f64) -> f64 {
        reach * (1.0 + 1e-9) + 1e-12 * self.scale
    }

    /// Whether `x` is within `margin` of a partner of run `p` (per axis, minimum image).
    #[inline]
    pub(crate) fn near(&self, x: &Vec3, p: usize, margin: f64) -> bool {
        self.partners(p).iter().any(|&q| {
            let q = &self.runs[q as usize];
            within(&self.image, x, &q.centre, &q.half, margin)
        })
    }

    /// The runs of consecutive nodes of one object and their bounding boxes, and the pairs of
    /// runs of different objects whose boxes widened by `reach` meet. A node within `reach` of
    /// a node of another object is within it of that object's box, so no interacting pair is
    /// lost.
    pub(crate) fn find(
        &mut self,
        positions: &[Vec3],
        owner: &[u32],
        reach: f64,
    ) -> Result<(), NeighborError> {
        let Broad {
            runs,
            centres,
            run_cells,
            image,
            pairs,
            partner_start,
            partners,
            slot,
            scale: scale_out,
        } = self;
        runs.clear();
        let mut scale = 0.0f64;
        let mut i = 0;
        while i < positions.len() {
            let o = owner[i];
            let (mut lo, mut hi) = (positions[i], positions[i]);
            let start = i;
            while i < positions.len() && owner[i] == o {
                let x = positions[i];
                if !(x.x.is_finite() && x.y.is_finite() && x.z.is_finite()) {
                    return Err(NeighborError::NotFinite {
                        point: i,
                        position: [x.x, x.y, x.z],
                    });
                }
                lo = lo.inf(&x);
                hi = hi.sup(&x);
                i += 1;
            }
            scale = scale.max(lo.amax()).max(hi.amax());
            runs.push(Run {
                start,
                end: i,
                owner: o,
                centre: (lo + hi) * 0.5,
                half: (hi - lo) * 0.5,
            });
        }
        for p in image.periods().iter().flatten() {
            scale = scale.max(*p);
        }
        *scale_out = scale;
        let margin = reach * (1.0 + 1e-9) + 1e-12 * scale;
        let image = &*image;
        let meet = |p: &Run, q: &Run| {
            p.owner != q.owner && within(image, &p.centre, &q.centre, &(p.half + q.half), margin)
        };
        pairs.clear();
        let n = runs.len();
        let mut all_pairs = n <= ALL_PAIRS_RUNS;
        if !all_pairs {
            // Two boxes meet only if their centres are within 2 · the largest half side plus
            // the margin on every axis, so within √3 times that.
            let hmax = runs.iter().fold(0.0f64, |m, r| m.max(r.half.amax()));
            let cutoff = 3f64.sqrt() * (2.0 * hmax + margin) * (1.0 + 1e-9);
            // A cutoff the periods cannot take (big objects in a small box): every pair.
            all_pairs = run_cells.set_cutoff(cutoff).is_err();
        }
        if all_pairs {
            for p in 0..n {
                for q in p + 1..n {
                    if meet(&runs[p], &runs[q]) {
                        pairs.push((p as u32, q as u32));
                    }
                }
            }
        } else {
            centres.clear();
            centres.extend(runs.iter().map(|r| r.centre));
            run_cells.rebuild(centres)?;
            for p in 0..n {
                run_cells.for_each_neighbor(centres, p, |q, _, _| {
                    if q > p && meet(&runs[p], &runs[q]) {
                        pairs.push((p as u32, q as u32));
                    }
                });
            }
        }
        // Partners of each run (a counting sort of both ends of the pairs).
        partner_start.clear();
        partner_start.resize(n + 1, 0);
        for &(p, q) in pairs.iter() {
            partner_start[p as usize + 1] += 1;
            partner_start[q as usize + 1] += 1;
        }
        for p in 0..n {
            partner_start[p + 1] += partner_start[p];
        }
        partners.clear();
        partners.resize(partner_start[n] as usize, 0);
        slot.clear();
        slot.extend_from_slice(&partner_start[..n]);
        for &(p, q) in pairs.iter() {
            partners[slot[p as usize] as usize] = q;
            slot[p as usize] += 1;
            partners[slot[q as usize] as usize] = p;
            slot[q as usize] += 1;
        }
        Ok(())
    }
}

/// Whether |x − c| ≤ half + margin on every axis (minimum image of `image`'s periods).
#[inline]
fn within(image: &CellList, x: &Vec3, c: &Vec3, half: &Vec3, margin: f64) -> bool {
    let d = image.displacement(x, c);
    d.x.abs() <= half.x + margin && d.y.abs() <= half.y + margin && d.z.abs() <= half.z + margin
}
