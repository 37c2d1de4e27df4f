//! A boundary shape as a periodic box repeats it, for the membrane nodes' walls and the
//! blow-up guard.
//!
//! The fluid sees a shape only at its nodes, all inside the box $[0, L_a)$ of every periodic
//! axis $a$, and the box repeats. Membrane nodes, though, move on: a cell carried along a
//! periodic channel has coordinates beyond $L_a$ after its first pass. A node's distance to a
//! boundary is therefore taken at its position modulo the box,
//!
//! ```text
//! w_a = x_a − L_a ⌊x_a / L_a⌋                      (periodic axes; open axes keep x_a)
//! d(x) = min over the shifts s of  d_shape(w − s)
//! ```
//!
//! where the shifts are 0 and, along each periodic axis along which the shape is bounded and
//! comes within `margin` of a face of the box, ±L_a: the copies one period away, which a node
//! near the opposite face can touch. A shape that is unbounded along an axis (a wall whose
//! plane contains it, a complement) or that reaches beyond the box there (a block written to
//! span the whole box) is not copied along it: it was written for the box as it is, and the
//! fluid sees it so. The minimum of 1-Lipschitz distances is 1-Lipschitz, so the walls' cache
//! of clearances stays valid, and inside the box with no copy the distance is the shape's own,
//! to the bit.
//!
//! ```
//! use oif_core::{SignedDistance, Vec3};
//! use oif_integrators::lb::{PeriodicShape, Shape};
//! let block = Shape::Cuboid { lower: Vec3::new(30.0, 0.0, 0.0), upper: Vec3::new(40.0, 5.0, 5.0) };
//! let periodic = PeriodicShape::new(block.clone(), [Some(70.0), None, None], 0.5);
//! // A node one period on, 1 before the block's copy, is 1 from the block.
//! let x = Vec3::new(99.0, 2.0, 2.0);
//! assert_eq!(periodic.distance(&x), 1.0);
//! assert_eq!(block.distance(&x), 59.0);
//! // Inside the box, the shape's own distance.
//! assert_eq!(periodic.distance(&Vec3::new(28.0, 2.0, 2.0)), 2.0);
//! ```

use super::shapes::Shape;
use oif_core::{SignedDistance, Vec3};

/// A shape seen through a periodic box (module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicShape {
    shape: Shape,
    periods: [Option<f64>; 3],
    /// The copies evaluated besides the shape itself: `d_shape(w − s)` for each `s`.
    shifts: Vec<Vec3>,
    /// For a half-space (a wall, which has no copies), its normal, the normal's length and
    /// unit normal, and its offset: [`Shape`]'s own formula without the square root and the
    /// division of the normal per call (the same values, so the same bits).
    plane: Option<Plane>,
}

/// A half-space's terms of [`Shape::distance_and_normal`], computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Plane {
    normal: Vec3,
    length: f64,
    unit: Vec3,
    offset: f64,
}

impl PeriodicShape {
    /// `shape` in a box with `periods[a]` the period of a periodic axis (`None`: open), its
    /// copies one period away included along the axes where it comes within `margin` of a
    /// face (the largest range at which anything asks for the distance).
    pub fn new(shape: Shape, periods: [Option<f64>; 3], margin: f64) -> Self {
        let mut shifts = vec![Vec3::zeros()];
        for (axis, period) in periods.iter().enumerate() {
            let (Some(l), Some((lo, hi))) = (*period, extent(&shape, axis)) else {
                continue;
            };
            if lo < 0.0 || hi > l {
                continue;
            }
            // NOTE: a shape near the lower face has its copy S + L beyond the upper face,
            // whose distance at w is d_shape(w − L): the shift +L; and the other way round.
            let mut along = Vec::new();
            if lo < margin {
                along.push(l);
            }
            if hi > l - margin {
                along.push(-l);
            }
            let before = shifts.clone();
            for s in along {
                for b in &before {
                    let mut t = *b;
                    t[axis] += s;
                    shifts.push(t);
                }
            }
        }
        let plane = match &shape {
            Shape::HalfSpace { normal, offset } => {
                let length = normal.norm();
                // NOTE: a degenerate normal keeps the shape's own answer (the empty set)
                (length > 0.0).then(|| Plane {
                    normal: *normal,
                    length,
                    unit: normal / length,
                    offset: *offset,
                })
            }
            _ => None,
        };
        PeriodicShape {
            shape,
            periods,
            shifts,
            plane,
        }
    }

    /// The shape itself.
    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// How many copies of the shape a distance evaluates (1: the shape alone).
    pub fn copies(&self) -> usize {
        self.shifts.len()
    }

    /// `x` modulo the box on the periodic axes.
    #[inline]
    pub fn wrap(&self, x: &Vec3) -> Vec3 {
        // NOTE: a position already in the box is its own wrap, found with six comparisons and
        // no `floor` (a library call on baseline x86-64): the guard asks every node of a
        // carried object against every boundary each step, and most have not left the box.
        if (0..3).all(|a| self.periods[a].is_none_or(|l| (0.0..l).contains(&x[a]))) {
            return *x;
        }
        let mut w = *x;
        for (axis, period) in self.periods.iter().enumerate() {
            if let Some(l) = *period
                && !(0.0..l).contains(&w[axis])
            {
                w[axis] -= l * (w[axis] / l).floor();
            }
        }
        w
    }
}

impl PeriodicShape {
    /// [`SignedDistance::distance_and_normal`] at `w`, a position already wrapped by
    /// [`PeriodicShape::wrap`] (of this shape or of any shape of the same box): for callers
    /// that ask one position against many shapes and wrap it once.
    #[inline]
    pub fn distance_and_normal_wrapped(&self, w: &Vec3) -> (f64, Vec3) {
        if let Some(p) = &self.plane
            && self.shifts.len() == 1
        {
            return (p.normal.dot(w) / p.length - p.offset, p.unit);
        }
        let mut best = self.shape.distance_and_normal(w);
        for s in &self.shifts[1..] {
            let c = self.shape.distance_and_normal(&(w - s));
            if c.0 < best.0 {
                best = c;
            }
        }
        best
    }

    /// Whether `other` wraps positions into the same box.
    pub fn same_box(&self, other: &PeriodicShape) -> bool {
        self.periods == other.periods
    }
}

impl SignedDistance for PeriodicShape {
    #[inline]
    fn distance_and_normal(&self, x: &Vec3) -> (f64, Vec3) {
        self.distance_and_normal_wrapped(&self.wrap(x))
    }
}

/// The interval the solid of `shape` occupies along `axis`, `None` when it is unbounded there
/// (a half-space not parallel to the axis... or parallel to it, a complement, or a union with
/// such a part).
fn extent(shape: &Shape, axis: usize) -> Option<(f64, f64)> {
    match shape {
        Shape::HalfSpace { .. } | Shape::Complement(_) => None,
        Shape::Cuboid { lower, upper } => Some((lower[axis], upper[axis])),
        Shape::Sphere { center, radius } => Some((center[axis] - radius, center[axis] + radius)),
        Shape::Cylinder {
            center,
            axis: along,
            radius,
            length,
        } => {
            let n = along.norm();
            if !(n > 0.0 && length.is_finite()) {
                return None;
            }
            let c = (along[axis] / n).abs();
            let half = 0.5 * length * c + radius * (1.0 - c * c).max(0.0).sqrt();
            Some((center[axis] - half, center[axis] + half))
        }
        Shape::Union(parts) => parts
            .iter()
            .try_fold((f64::INFINITY, f64::NEG_INFINITY), |acc, p| {
                extent(p, axis).map(|(lo, hi)| (acc.0.min(lo), acc.1.max(hi)))
            }),
        Shape::Difference(a, _) => extent(a, axis),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wall_answers_with_the_bits_of_its_shape() {
        let periods = [Some(40.0), None, Some(16.0)];
        for (normal, offset) in [
            (Vec3::new(0.0, 1.0, 0.0), 1.0),
            (Vec3::new(0.3, -2.0, 0.7), -25.0),
            (Vec3::zeros(), 0.0),
        ] {
            let shape = Shape::HalfSpace { normal, offset };
            let wall = PeriodicShape::new(shape.clone(), periods, 1.0);
            for k in 0..200 {
                let q = k as f64;
                let x = Vec3::new(
                    (q * 0.618).fract() * 40.0,
                    q * 0.13 - 3.0,
                    (q * 0.414).fract() * 16.0,
                );
                let (d, n) = wall.distance_and_normal(&x);
                let (e, m) = shape.distance_and_normal(&x);
                assert_eq!(d.to_bits(), e.to_bits(), "{normal:?} at {x:?}");
                assert_eq!(n.map(f64::to_bits), m.map(f64::to_bits));
            }
        }
    }

    fn block() -> Shape {
        Shape::Cuboid {
            lower: Vec3::new(30.0, 0.0, 0.0),
            upper: Vec3::new(40.0, 5.0, 5.0),
        }
    }

    #[test]
    fn inside_the_box_the_distance_is_the_shapes_own_to_the_bit() {
        let wall = Shape::HalfSpace {
            normal: Vec3::new(0.0, 1.0, 0.0),
            offset: 1.0,
        };
        let p = PeriodicShape::new(wall.clone(), [Some(48.0), Some(26.0), Some(16.0)], 0.6);
        assert_eq!(p.copies(), 1, "a wall is not copied");
        for x in [
            Vec3::new(0.3, 1.7, 3.1),
            Vec3::new(47.9, 24.4, 0.0),
            Vec3::new(12.0, 1.2, 15.99),
        ] {
            assert_eq!(p.distance_and_normal(&x), wall.distance_and_normal(&x));
        }
        // And beyond the box along the wall's plane, the same distance as at the wrapped point.
        let far = Vec3::new(48.0 * 3.0 + 0.3, 1.7, -16.0 + 3.1);
        assert!((p.distance(&far) - wall.distance(&far)).abs() < 1e-12);
    }

    #[test]
    fn a_node_a_period_away_feels_the_block() {
        let p = PeriodicShape::new(block(), [Some(70.0), None, None], 0.5);
        assert_eq!(p.copies(), 1, "the block is far from the faces");
        for k in [-2.0, -1.0, 1.0, 3.0] {
            let x = Vec3::new(29.5 + 70.0 * k, 2.0, 2.0);
            let (d, n) = p.distance_and_normal(&x);
            assert!((d - 0.5).abs() < 1e-12, "{k}: {d}");
            assert_eq!(n, Vec3::new(-1.0, 0.0, 0.0));
        }
    }

    #[test]
    fn a_shape_at_a_face_is_felt_across_it() {
        // A ball touching the face x = 0 of a 20-long box: a node near x = 20 is near its copy.
        let ball = Shape::Sphere {
            center: Vec3::new(1.0, 5.0, 5.0),
            radius: 1.0,
        };
        let p = PeriodicShape::new(ball.clone(), [Some(20.0), Some(10.0), None], 0.5);
        assert_eq!(p.copies(), 2, "one copy, one period on along x");
        let x = Vec3::new(19.8, 5.0, 5.0);
        assert!((p.distance(&x) - 0.2).abs() < 1e-12, "{}", p.distance(&x));
        assert!(ball.distance(&x) > 17.0);
        // A block written to span the box along an axis (beyond its faces) is not copied.
        let across = Shape::Cuboid {
            lower: Vec3::new(-1.0, 0.0, 0.0),
            upper: Vec3::new(21.0, 2.0, 2.0),
        };
        assert_eq!(
            PeriodicShape::new(across, [Some(20.0), None, None], 0.5).copies(),
            1
        );
        // Nor is a complement (the walls of a duct written as the outside of a box).
        let duct = Shape::Complement(Box::new(block()));
        assert_eq!(PeriodicShape::new(duct, [Some(70.0); 3], 0.5).copies(), 1);
    }

    #[test]
    fn without_periods_nothing_changes_and_a_nan_stays_a_nan() {
        let p = PeriodicShape::new(block(), [None; 3], 0.5);
        let x = Vec3::new(100.0, 2.0, 2.0);
        assert_eq!(p.distance_and_normal(&x), block().distance_and_normal(&x));
        let q = PeriodicShape::new(block(), [Some(70.0), None, None], 0.5);
        assert!(q.distance(&Vec3::new(f64::NAN, 0.0, 0.0)).is_nan());
    }
}
