//! Boundary shapes: which points are inside a solid.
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

use oif_core::Vec3;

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
