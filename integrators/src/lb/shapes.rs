//! Boundary shapes: which points are inside a solid, and how far a point is from its surface.
//!
//! A lattice node is a boundary node when its centre $x = (i + \tfrac12)\,a$ lies inside a shape
//! ([`Shape::contains`]); the halfway bounce-back wall then sits midway between a fluid node and
//! its boundary neighbour. Coordinates are physical (scene units).
//!
//! - [`Shape::HalfSpace`]: the solid side of a plane, $\hat n\cdot x < d$ (the normal points
//!   into the fluid, as ESPResSo's `Wall`).
//! - [`Shape::Cuboid`]: $\text{lower} \le x \le \text{upper}$ componentwise.
//! - [`Shape::Cylinder`]: distance from the axis $< r$ and $|(x - c)\cdot\hat e| \le L/2$
//!   (`length = f64::INFINITY` for an infinite cylinder).
//! - [`Shape::Sphere`]: $|x - c| < r$.
//! - [`Shape::Union`], [`Shape::Difference`] (inside the first, outside the second),
//!   [`Shape::Complement`] (everything outside), so a pipe is the complement of a cylinder.
//!
//! ## Signed distance
//!
//! Every shape is also a [`SignedDistance`]: $d(x)$ is positive in the fluid, negative inside the
//! solid, and $\hat n = \nabla d$ is the unit normal pointing into the fluid. The sign agrees
//! with [`Shape::contains`] exactly: $d < 0$ implies `contains`, $d > 0$ implies not (the two
//! use the same arithmetic; at $d = 0$, on the surface, `contains` decides by whether the
//! shape is open or closed there). Per shape:
//!
//! - half space: $d = \hat n\cdot x - d_0$, normal $\hat n$; exact.
//! - cuboid: outside, the distance to the nearest point of the box, normal from that point to
//!   $x$; inside, minus the distance to the nearest face, normal that face's outward normal;
//!   exact.
//! - cylinder: with $q_r = \rho - r$ ($\rho$ the distance from the axis) and
//!   $q_a = |(x - c)\cdot\hat e| - L/2$: $d = \max(q_r, q_a)$ when both are $\le 0$, else
//!   $|(\max(q_r, 0), \max(q_a, 0))|$; exact (the lateral surface, the caps and their rims).
//! - sphere: $d = |x - c| - r$, normal $(x - c)/|x - c|$; exact.
//! - union: $d = \min_i d_i$ — exact in the fluid, inside the solid only a lower bound of the
//!   depth; difference $A \setminus B$: $d = \max(d_A, -d_B)$ — exact inside the solid, in the
//!   fluid a lower bound of the distance; complement: $d = -d_A$, $\hat n = -\hat n_A$. A
//!   composition thus never places the surface farther than it is ($|d| \le$ the true
//!   distance) and takes the normal of the member that decides.
//!
//! Where the gradient does not exist (the centre of a sphere, the axis of a cylinder when the
//! lateral surface is nearest, ties between faces or members) the normal is one of the one-sided
//! gradients, chosen deterministically. A shape that contains nothing (a zero normal or axis,
//! an empty union) answers $d = +\infty$ with a zero normal.
//!
//! ```
//! use oif_integrators::lb::shapes::Shape;
//! use oif_core::Vec3;
//! // a channel 70 x 16 x 16 with walls at y = 0 and y = 16 and a block that leaves 7 open
//! let channel = Shape::Union(vec![
//!     Shape::HalfSpace { normal: Vec3::new(0.0, 1.0, 0.0), offset: 0.0 },
//!     Shape::HalfSpace { normal: Vec3::new(0.0, -1.0, 0.0), offset: -16.0 },
//!     Shape::Cuboid { lower: Vec3::new(30.0, 7.0, -1.0), upper: Vec3::new(40.0, 17.0, 17.0) },
//! ]);
//! assert!(channel.contains(&Vec3::new(35.0, 8.0, 3.0)));
//! assert!(!channel.contains(&Vec3::new(35.0, 6.5, 3.0)));
//! assert!(!channel.contains(&Vec3::new(10.0, 8.0, 3.0)));
//! ```

use oif_core::{SignedDistance, Vec3};

/// A solid region in physical coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Points with $\hat n\cdot x < d$; `normal` need not be normalised (it is, internally).
    HalfSpace {
        /// Direction into the fluid.
        normal: Vec3,
        /// Signed distance $d$ of the plane from the origin along $\hat n$.
        offset: f64,
    },
    /// An axis-aligned box, closed.
    Cuboid {
        /// Lower corner.
        lower: Vec3,
        /// Upper corner.
        upper: Vec3,
    },
    /// A finite (or infinite) circular cylinder.
    Cylinder {
        /// Centre of the axis segment.
        center: Vec3,
        /// Axis direction (normalised internally).
        axis: Vec3,
        /// Radius.
        radius: f64,
        /// Length along the axis (`f64::INFINITY` for no end caps).
        length: f64,
    },
    /// A ball.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius.
        radius: f64,
    },
    /// Inside any of the shapes.
    Union(Vec<Shape>),
    /// Inside the first and not inside the second.
    Difference(Box<Shape>, Box<Shape>),
    /// Outside the shape.
    Complement(Box<Shape>),
}

impl Shape {
    /// Whether `x` lies inside the solid.
    pub fn contains(&self, x: &Vec3) -> bool {
        match self {
            Shape::HalfSpace { normal, offset } => {
                let n = normal.norm();
                n > 0.0 && normal.dot(x) / n < *offset
            }
            Shape::Cuboid { lower, upper } => (0..3).all(|a| x[a] >= lower[a] && x[a] <= upper[a]),
            Shape::Cylinder {
                center,
                axis,
                radius,
                length,
            } => {
                let n = axis.norm();
                if n <= 0.0 {
                    return false;
                }
                let e = axis / n;
                let d = x - center;
                let along = d.dot(&e);
                let radial = (d - e * along).norm();
                radial < *radius && along.abs() <= 0.5 * length
            }
            Shape::Sphere { center, radius } => (x - center).norm() < *radius,
            Shape::Union(shapes) => shapes.iter().any(|s| s.contains(x)),
            Shape::Difference(a, b) => a.contains(x) && !b.contains(x),
            Shape::Complement(a) => !a.contains(x),
        }
    }

    /// A wall on each side of a slab: solid where `x[axis] < low` or `x[axis] > high`.
    pub fn slab(axis: usize, low: f64, high: f64) -> Shape {
        let mut n = Vec3::zeros();
        n[axis] = 1.0;
        Shape::Union(vec![
            Shape::HalfSpace {
                normal: n,
                offset: low,
            },
            Shape::HalfSpace {
                normal: -n,
                offset: -high,
            },
        ])
    }
}

/// The shape seen from the fluid: no solid at all.
const EMPTY: (f64, Vec3) = (f64::INFINITY, Vec3::new(0.0, 0.0, 0.0));

/// A unit vector perpendicular to the unit vector `e` (the normal on a cylinder's axis).
fn perpendicular(e: &Vec3) -> Vec3 {
    // Cross with the coordinate axis least aligned with `e`, so the product is well conditioned.
    let a = e.abs();
    let k = if a.x <= a.y && a.x <= a.z {
        Vec3::x()
    } else if a.y <= a.z {
        Vec3::y()
    } else {
        Vec3::z()
    };
    e.cross(&k).normalize()
}

/// The length of a non-zero `v` and its direction, scaled first so that neither the squares
/// underflow (a point within 1e-160 of a face) nor overflow.
fn length_and_direction(v: Vec3) -> (f64, Vec3) {
    let m = v.amax();
    let w = v / m;
    let l = w.norm();
    (m * l, w / l)
}

impl SignedDistance for Shape {
    // NOTE: each primitive computes its distance from the very expressions `contains` compares
    // (`normal.dot(x) / n` against `offset`, `lower - x`, `radial - radius`, ...), and a
    // difference of two floats is negative exactly when the first is smaller: so the sign of
    // `d` never disagrees with `contains`, not even by rounding.
    fn distance_and_normal(&self, x: &Vec3) -> (f64, Vec3) {
        match self {
            Shape::HalfSpace { normal, offset } => {
                let n = normal.norm();
                if n.is_nan() || n <= 0.0 {
                    return EMPTY;
                }
                (normal.dot(x) / n - offset, normal / n)
            }
            Shape::Cuboid { lower, upper } => {
                // Per axis the larger of the overshoots below and above (negative inside).
                let mut q = [0.0; 3];
                let mut side = [0.0; 3];
                for a in 0..3 {
                    let below = lower[a] - x[a];
                    let above = x[a] - upper[a];
                    (q[a], side[a]) = if below >= above {
                        (below, -1.0)
                    } else {
                        (above, 1.0)
                    };
                }
                if q.iter().any(|&qa| qa > 0.0) {
                    let v = Vec3::new(
                        q[0].max(0.0) * side[0],
                        q[1].max(0.0) * side[1],
                        q[2].max(0.0) * side[2],
                    );
                    length_and_direction(v)
                } else {
                    let mut a = 0;
                    for b in 1..3 {
                        if q[b] > q[a] {
                            a = b;
                        }
                    }
                    let mut n = Vec3::zeros();
                    n[a] = side[a];
                    (q[a], n)
                }
            }
            Shape::Cylinder {
                center,
                axis,
                radius,
                length,
            } => {
                let n = axis.norm();
                if n.is_nan() || n <= 0.0 {
                    return EMPTY;
                }
                let e = axis / n;
                let d = x - center;
                let along = d.dot(&e);
                let off_axis = d - e * along;
                let radial = off_axis.norm();
                let u = if radial > 0.0 {
                    off_axis / radial
                } else {
                    perpendicular(&e)
                };
                let cap = if along >= 0.0 { e } else { -e };
                let q_r = radial - radius;
                let q_a = along.abs() - 0.5 * length;
                if q_r > 0.0 || q_a > 0.0 {
                    let v = u * q_r.max(0.0) + cap * q_a.max(0.0);
                    length_and_direction(v)
                } else if q_r >= q_a {
                    (q_r, u)
                } else {
                    (q_a, cap)
                }
            }
            Shape::Sphere { center, radius } => {
                let d = x - center;
                let r = d.norm();
                let n = if r > 0.0 { d / r } else { Vec3::x() };
                (r - radius, n)
            }
            Shape::Union(shapes) => {
                let mut best = EMPTY;
                for s in shapes {
                    let (d, n) = s.distance_and_normal(x);
                    if d.is_nan() {
                        return (d, n);
                    }
                    if d < best.0 {
                        best = (d, n);
                    }
                }
                best
            }
            Shape::Difference(a, b) => {
                let (da, na) = a.distance_and_normal(x);
                let (db, nb) = b.distance_and_normal(x);
                if da.is_nan() || da >= -db {
                    (da, na)
                } else {
                    (-db, -nb)
                }
            }
            Shape::Complement(a) => {
                let (d, n) = a.distance_and_normal(x);
                (-d, -n)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_space_solid_side_is_against_the_normal() {
        let w = Shape::HalfSpace {
            normal: Vec3::new(0.0, 0.0, 2.0),
            offset: 1.0,
        };
        assert!(w.contains(&Vec3::new(5.0, -3.0, 0.99)));
        assert!(!w.contains(&Vec3::new(5.0, -3.0, 1.01)));
    }

    #[test]
    fn pipe_is_the_complement_of_a_cylinder() {
        let pipe = Shape::Complement(Box::new(Shape::Cylinder {
            center: Vec3::new(0.0, 5.0, 5.0),
            axis: Vec3::new(1.0, 0.0, 0.0),
            radius: 4.0,
            length: f64::INFINITY,
        }));
        assert!(!pipe.contains(&Vec3::new(100.0, 5.0, 8.9)));
        assert!(pipe.contains(&Vec3::new(-100.0, 5.0, 9.1)));
        let finite = Shape::Cylinder {
            center: Vec3::zeros(),
            axis: Vec3::new(0.0, 0.0, 1.0),
            radius: 1.0,
            length: 2.0,
        };
        assert!(finite.contains(&Vec3::new(0.5, 0.0, 0.9)));
        assert!(!finite.contains(&Vec3::new(0.5, 0.0, 1.1)));
    }

    #[test]
    fn difference_and_union_compose() {
        let shell = Shape::Difference(
            Box::new(Shape::Sphere {
                center: Vec3::zeros(),
                radius: 2.0,
            }),
            Box::new(Shape::Sphere {
                center: Vec3::zeros(),
                radius: 1.0,
            }),
        );
        assert!(!shell.contains(&Vec3::new(0.5, 0.0, 0.0)));
        assert!(shell.contains(&Vec3::new(1.5, 0.0, 0.0)));
        assert!(!shell.contains(&Vec3::new(2.5, 0.0, 0.0)));
        let s = Shape::slab(1, 1.0, 3.0);
        assert!(s.contains(&Vec3::new(0.0, 0.5, 0.0)));
        assert!(!s.contains(&Vec3::new(0.0, 2.0, 0.0)));
        assert!(s.contains(&Vec3::new(0.0, 3.5, 0.0)));
        let cube = Shape::Cuboid {
            lower: Vec3::new(0.0, 0.0, 0.0),
            upper: Vec3::new(1.0, 2.0, 3.0),
        };
        assert!(cube.contains(&Vec3::new(1.0, 2.0, 3.0)));
        assert!(!cube.contains(&Vec3::new(1.0, 2.1, 3.0)));
    }
}
