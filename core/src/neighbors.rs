//! Cell lists: every pair of points closer than a cutoff, in O(N).
//!
//! The points are binned into cells whose sides are at least the cutoff, so a point's
//! neighbours lie in its own cell and the 26 around it. Rebuilding is a counting sort (no
//! allocation once the buffers have grown to the largest point set seen), and a query visits
//! the stencil's cells in a fixed order and each cell's points in ascending index: what a
//! caller sums over the neighbours of one point has the same bits whatever the number of
//! threads that run the queries of different points.
//!
//! Each axis is either open (the cells cover the points' bounding box) or periodic with a
//! period L (the cells tile [0, L), points are wrapped into it and displacements take the
//! minimum image). A period must be at least twice the cutoff, so that a pair interacts
//! through one image only. The number of cells is capped at [`CELLS_PER_POINT`] times the number
//! of points (sparse points far apart get larger cells, which only costs distance tests), so
//! memory stays O(N) whatever the spread.
//!
//! ```
//! use oif_core::Vec3;
//! use oif_core::neighbors::CellList;
//! let x = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.5, 0.0, 0.0), Vec3::new(3.0, 0.0, 0.0)];
//! let mut cells = CellList::new(1.0, [None; 3]).unwrap();
//! cells.rebuild(&x).unwrap();
//! let mut found = Vec::new();
//! cells.for_each_neighbor(&x, 0, |j, d, r2| found.push((j, d.x, r2)));
//! assert_eq!(found, vec![(1, -0.5, 0.25)]); // d = x[0] − x[1]; point 2 is beyond the cutoff
//! ```

use crate::Vec3;

/// Why a cell list cannot be built or filled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NeighborError {
    /// The cutoff is not a finite number > 0.
    #[error("neighbour search: cutoff {0} is not a finite number > 0")]
    Cutoff(f64),
    /// A period is not finite, not positive, or shorter than twice the cutoff.
    #[error(
        "neighbour search: the period {period} along axis {axis} is not a finite number ≥ 2 × cutoff = {}; hint: a pair would interact through more than one periodic image: use a larger box or a shorter cutoff",
        2.0 * cutoff
    )]
    Period {
        /// The axis (0 = x).
        axis: usize,
        /// The period given.
        period: f64,
        /// The cutoff.
        cutoff: f64,
    },
    /// A point is not finite.
    #[error(
        "neighbour search: point {point} at {position:?} is not finite; hint: the run has probably become unstable before this step"
    )]
    NotFinite {
        /// The point's index.
        point: usize,
        /// Its position.
        position: [f64; 3],
    },
    /// More points than a cell list indexes (u32).
    #[error("neighbour search: {0} points, more than the 2^32 − 1 a cell list indexes")]
    TooMany(usize),
}

/// The most cells per point a rebuild makes: 8 bytes of tables each.
///
/// NOTE: membrane nodes lie on surfaces, so a suspension's nodes fill a small part of its box:
/// at 11.4 % volume fraction of 642-node cells of radius 3.91 (`oif bench suspension`) there
/// are 0.29 nodes per µm³, and a cap of 2 cells per point coarsened a 0.5 cutoff to cells of
/// side 2, whose 27-cell stencils hold ≈ 150 nodes to test, where cells of side 0.79 (8 per
/// point, the sides grown by 2^(1/3) at a time) hold ≈ 25: at 10 cells the contact fell from
/// 85 % to 63 % of the step (docs/perf-log/suspensions.md).
pub const CELLS_PER_POINT: usize = 8;

/// Points binned into cells of side ≥ the cutoff (see the module documentation).
#[derive(Debug, Clone)]
pub struct CellList {
    cutoff: f64,
    periods: [Option<f64>; 3],
    origin: [f64; 3],
    side: [f64; 3],
    dims: [usize; 3],
    /// `starts[c]..starts[c + 1]` indexes `order` for the points of cell `c`.
    starts: Vec<u32>,
    /// Point indices sorted by cell, ascending within a cell.
    order: Vec<u32>,
    /// The cell of each point.
    cell_of: Vec<u32>,
    /// Scratch of the rebuild: the next free slot of each cell.
    next: Vec<u32>,
}

impl CellList {
    /// An empty cell list for pairs closer than `cutoff`, with `periods[axis]` the period of a
    /// periodic axis (`None` for an open one).
    pub fn new(cutoff: f64, periods: [Option<f64>; 3]) -> Result<Self, NeighborError> {
        if !(cutoff.is_finite() && cutoff > 0.0) {
            return Err(NeighborError::Cutoff(cutoff));
        }
        for (axis, p) in periods.iter().enumerate() {
            if let Some(period) = *p
                && !(period.is_finite() && period >= 2.0 * cutoff)
            {
                return Err(NeighborError::Period {
                    axis,
                    period,
                    cutoff,
                });
            }
        }
        Ok(CellList {
            cutoff,
            periods,
            origin: [0.0; 3],
            side: [cutoff; 3],
            dims: [1; 3],
            starts: Vec::new(),
            order: Vec::new(),
            cell_of: Vec::new(),
            next: Vec::new(),
        })
    }

    /// The cutoff.
    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }

    /// The period of each axis (`None` open).
    pub fn periods(&self) -> [Option<f64>; 3] {
        self.periods
    }

    /// Changes the cutoff, keeping the buffers (the next [`rebuild`](Self::rebuild) bins with
    /// it). The same checks as [`new`](Self::new); on an error the cell list is unchanged.
    pub fn set_cutoff(&mut self, cutoff: f64) -> Result<(), NeighborError> {
        let checked = CellList::new(cutoff, self.periods)?;
        self.cutoff = checked.cutoff;
        Ok(())
    }

    /// The number of cells along each axis of the last rebuild.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Bins `points` (the set later queries must be given).
    pub fn rebuild(&mut self, points: &[Vec3]) -> Result<(), NeighborError> {
        if points.len() >= u32::MAX as usize {
            return Err(NeighborError::TooMany(points.len()));
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for (point, x) in points.iter().enumerate() {
            if !(x.x.is_finite() && x.y.is_finite() && x.z.is_finite()) {
                return Err(NeighborError::NotFinite {
                    point,
                    position: [x.x, x.y, x.z],
                });
            }
            for a in 0..3 {
                lo[a] = lo[a].min(x[a]);
                hi[a] = hi[a].max(x[a]);
            }
        }
        // Cells per axis at the finest allowed side, then coarsened until the count is O(N).
        let cap = (CELLS_PER_POINT * points.len()).max(27);
        let mut side = [self.cutoff; 3];
        loop {
            for a in 0..3 {
                match self.periods[a] {
                    Some(period) => {
                        let d = ((period / side[a]).floor() as usize).max(1);
                        self.dims[a] = d;
                        self.origin[a] = 0.0;
                        self.side[a] = period / d as f64;
                    }
                    None => {
                        let span = if points.is_empty() {
                            0.0
                        } else {
                            hi[a] - lo[a]
                        };
                        // NOTE: the span over the side can exceed usize for a wild point set;
                        // the float comparison below coarsens before any cast overflows.
                        let d = (span / side[a]).floor() + 1.0;
                        self.dims[a] = if d < cap as f64 { d as usize } else { cap + 1 };
                        self.origin[a] = if points.is_empty() { 0.0 } else { lo[a] };
                        self.side[a] = side[a];
                    }
                }
            }
            let count = self.dims[0]
                .saturating_mul(self.dims[1])
                .saturating_mul(self.dims[2]);
            if count <= cap {
                break;
            }
            // Twice the volume per cell at a time, not eight times: the cells stay close to
            // the finest the cap allows.
            for s in &mut side {
                *s *= 2f64.cbrt();
            }
        }
        let cells = self.dims[0] * self.dims[1] * self.dims[2];
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.clear();
        cell_of.extend(
            points
                .iter()
                .map(|x| self.cell_index(self.cell_coords(x)) as u32),
        );
        self.cell_of = cell_of;
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        for &c in &self.cell_of {
            self.starts[c as usize + 1] += 1;
        }
        for c in 0..cells {
            self.starts[c + 1] += self.starts[c];
        }
        self.order.clear();
        self.order.resize(points.len(), 0);
        // Stable placement in ascending point order: `next[c]` is the next free slot of cell c.
        self.next.clear();
        self.next.extend_from_slice(&self.starts[..cells]);
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut self.next[c as usize];
            self.order[*slot as usize] = i as u32;
            *slot += 1;
        }
        Ok(())
    }

    /// The integer cell coordinates of `x`, wrapped on periodic axes and clamped on open ones.
    fn cell_coords(&self, x: &Vec3) -> [usize; 3] {
        let mut c = [0usize; 3];
        for a in 0..3 {
            let d = self.dims[a];
            let u = match self.periods[a] {
                Some(period) => x[a].rem_euclid(period),
                None => x[a] - self.origin[a],
            };
            let k = (u / self.side[a]).floor();
            c[a] = if k <= 0.0 { 0 } else { (k as usize).min(d - 1) };
        }
        c
    }

    fn cell_index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// The distinct neighbouring cell coordinates along `axis` of cell coordinate `c`, in
    /// ascending offset order (−1, 0, +1), each once.
    fn axis_neighbours(&self, axis: usize, c: usize) -> ([usize; 3], usize) {
        let d = self.dims[axis];
        let mut out = [0usize; 3];
        let mut n = 0;
        for o in [-1isize, 0, 1] {
            let k = c as isize + o;
            let k = match self.periods[axis] {
                Some(_) => k.rem_euclid(d as isize) as usize,
                None if k < 0 || k >= d as isize => continue,
                None => k as usize,
            };
            if !out[..n].contains(&k) {
                out[n] = k;
                n += 1;
            }
        }
        (out, n)
    }

    /// The displacement `a − b`, as the minimum image on periodic axes.
    #[inline]
    pub fn displacement(&self, a: &Vec3, b: &Vec3) -> Vec3 {
        let mut d = a - b;
        for axis in 0..3 {
            if let Some(period) = self.periods[axis] {
                d[axis] -= period * nearest_integer(d[axis] / period);
            }
        }
        d
    }

    /// Calls `f(j, d, r²)` for every point `j ≠ i` with `|d|² < cutoff²`, where
    /// `d = points[i] − points[j]` (minimum image), in a fixed order: the neighbouring cells
    /// by z, then y, then x coordinate, each cell's points in ascending index. `points` must be
    /// the set of the last [`rebuild`](Self::rebuild).
    #[inline]
    pub fn for_each_neighbor<F: FnMut(usize, Vec3, f64)>(
        &self,
        points: &[Vec3],
        i: usize,
        mut f: F,
    ) {
        debug_assert_eq!(points.len(), self.cell_of.len());
        let xi = &points[i];
        let c = self.cell_coords(xi);
        let rc2 = self.cutoff * self.cutoff;
        let (zs, nz) = self.axis_neighbours(2, c[2]);
        let (ys, ny) = self.axis_neighbours(1, c[1]);
        let (xs, nx) = self.axis_neighbours(0, c[0]);
        // NOTE: a cell's neighbour set is sorted by cell index so that the visiting order is
        // the same whichever cell the query starts from (wrapped periodic stencils otherwise
        // visit cell 0 after cell d − 1 from one side and before it from the other).
        let mut cells = [0usize; 27];
        let mut n = 0;
        for &z in &zs[..nz] {
            for &y in &ys[..ny] {
                for &x in &xs[..nx] {
                    cells[n] = self.cell_index([x, y, z]);
                    n += 1;
                }
            }
        }
        cells[..n].sort_unstable();
        for &cell in &cells[..n] {
            let (s, e) = (self.starts[cell] as usize, self.starts[cell + 1] as usize);
            for &j in &self.order[s..e] {
                let j = j as usize;
                if j == i {
                    continue;
                }
                let d = self.displacement(xi, &points[j]);
                let r2 = d.norm_squared();
                if r2 < rc2 {
                    f(j, d, r2);
                }
            }
        }
    }
}

/// `x` rounded to the nearest integer, ties to even.
///
/// NOTE: without SSE4.1 (the build targets baseline x86-64) `f64::round` is a library call of
/// some forty instructions, and the minimum image takes three per candidate pair: in
/// `oif bench suspension` they were a quarter of the contact's instructions (callgrind). Adding
/// and subtracting 1.5 · 2^52 rounds in two additions for |x| < 2^51. It differs from `round`
/// only at exact ties (x = k + ½), which the minimum image meets only at half a period, beyond
/// the cutoff (a period is at least twice it): the displacement of every pair within the cutoff
/// keeps its bits.
#[inline(always)]
fn nearest_integer(x: f64) -> f64 {
    const SHIFT: f64 = 6_755_399_441_055_744.0; // 1.5 · 2^52
    if x.abs() < 2_251_799_813_685_248.0 {
        // 2^51
        (x + SHIFT) - SHIFT
    } else {
        x.round()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn nearest_integer_is_round_except_at_ties() {
        for &x in &[
            0.0,
            -0.0,
            0.3,
            -0.3,
            0.7,
            -0.7,
            1.49,
            -1.51,
            2.5e9 + 0.2,
            -7.9,
            1e300,
            -3e17,
        ] {
            assert_eq!(nearest_integer(x), x.round(), "{x}");
        }
        // Ties go to even where `round` goes away from zero.
        assert_eq!(nearest_integer(0.5), 0.0);
        assert_eq!(nearest_integer(1.5), 2.0);
        assert_eq!(nearest_integer(-2.5), -2.0);
    }

    fn brute(points: &[Vec3], cells: &CellList, i: usize) -> Vec<usize> {
        let rc2 = cells.cutoff() * cells.cutoff();
        let mut v: Vec<usize> = (0..points.len())
            .filter(|&j| j != i && cells.displacement(&points[i], &points[j]).norm_squared() < rc2)
            .collect();
        v.sort_unstable();
        v
    }

    fn found(points: &[Vec3], cells: &CellList, i: usize) -> Vec<usize> {
        let mut v = Vec::new();
        cells.for_each_neighbor(points, i, |j, _, _| v.push(j));
        let mut sorted = v.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(
            sorted.len(),
            v.len(),
            "a neighbour was visited twice: {v:?}"
        );
        sorted
    }

    fn points_strategy() -> impl Strategy<Value = Vec<Vec3>> {
        prop::collection::vec(
            (0.0f64..6.0, 0.0f64..6.0, 0.0f64..6.0).prop_map(|(x, y, z)| Vec3::new(x, y, z)),
            0..120,
        )
    }

    proptest! {
        #[test]
        fn open_cells_find_exactly_the_brute_force_pairs(points in points_strategy(), cutoff in 0.2f64..3.0) {
            let mut cells = CellList::new(cutoff, [None; 3]).unwrap();
            cells.rebuild(&points).unwrap();
            for i in 0..points.len() {
                prop_assert_eq!(found(&points, &cells, i), brute(&points, &cells, i));
            }
        }

        #[test]
        fn periodic_cells_find_exactly_the_minimum_image_pairs(
            points in points_strategy(), cutoff in 0.2f64..3.0, shift in -20.0f64..20.0
        ) {
            // Period 6 on x and z (points shifted by whole and fractional periods), open y.
            let periods = [Some(6.0), None, Some(6.0)];
            let moved: Vec<Vec3> = points.iter().map(|p| p + Vec3::new(shift, 0.0, -shift)).collect();
            let mut cells = CellList::new(cutoff, periods).unwrap();
            cells.rebuild(&moved).unwrap();
            for i in 0..moved.len() {
                prop_assert_eq!(found(&moved, &cells, i), brute(&moved, &cells, i));
            }
        }
    }

    #[test]
    fn degenerate_sets_coincident_points_and_far_outliers() {
        let mut cells = CellList::new(1.0, [None; 3]).unwrap();
        cells.rebuild(&[]).unwrap();
        let one = [Vec3::new(1.0, 2.0, 3.0)];
        cells.rebuild(&one).unwrap();
        assert!(found(&one, &cells, 0).is_empty());
        // Coincident points are neighbours at distance 0.
        let same = vec![Vec3::new(1.0, 1.0, 1.0); 5];
        cells.rebuild(&same).unwrap();
        assert_eq!(found(&same, &cells, 2), vec![0, 1, 3, 4]);
        // Two points 1e12 apart with a tiny cutoff: the cell count stays O(N).
        let mut tiny = CellList::new(1e-6, [None; 3]).unwrap();
        let far = [
            Vec3::zeros(),
            Vec3::new(1e12, -1e12, 1e12),
            Vec3::new(1e-7, 0.0, 0.0),
        ];
        tiny.rebuild(&far).unwrap();
        let [a, b, c] = tiny.dims();
        assert!(a * b * c <= 27, "{:?}", tiny.dims());
        assert_eq!(found(&far, &tiny, 0), vec![2]);
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        assert_eq!(
            CellList::new(0.0, [None; 3]).unwrap_err(),
            NeighborError::Cutoff(0.0)
        );
        assert!(matches!(
            CellList::new(1.0, [None, Some(1.5), None]),
            Err(NeighborError::Period { axis: 1, .. })
        ));
        let mut cells = CellList::new(1.0, [None; 3]).unwrap();
        let bad = [Vec3::zeros(), Vec3::new(f64::NAN, 0.0, 0.0)];
        assert!(matches!(
            cells.rebuild(&bad),
            Err(NeighborError::NotFinite { point: 1, .. })
        ));
    }

    #[test]
    fn visiting_order_is_by_cell_then_index() {
        // Periodic x with 3 cells: from cell 0 the stencil wraps to cell 2 (offset −1) before
        // cell 0; the visit is still in ascending cell index.
        let x = [
            Vec3::new(0.1, 0.0, 0.0),
            Vec3::new(2.9, 0.0, 0.0),
            Vec3::new(0.05, 0.0, 0.0),
        ];
        let mut cells = CellList::new(1.0, [Some(3.0), None, None]).unwrap();
        cells.rebuild(&x).unwrap();
        let mut v = Vec::new();
        cells.for_each_neighbor(&x, 2, |j, _, _| v.push(j));
        assert_eq!(v, vec![0, 1]);
    }
}
