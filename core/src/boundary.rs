//! The vocabulary of walls: a solid region seen from the fluid through its signed distance.
//!
//! A boundary (a wall, a box, a pipe, any combination of them) tells, for a point $x$, its
//! signed distance $d(x)$ to the solid's surface and the unit normal $\hat n(x)$ there:
//!
//! - $d > 0$ in the fluid, $d < 0$ inside the solid, $d = 0$ on the surface;
//! - $\hat n = \nabla d$ where $d$ is differentiable: it points away from the solid, into the
//!   fluid, so that a repulsion of strength $f$ pushes a node with the force $f\,\hat n$.
//!
//! This is what a wall interaction (`oif_forces::repulsion`) needs and all it needs: it
//! evaluates the distance of each membrane node against `&dyn SignedDistance` and never learns
//! which shape, lattice or solver the boundary belongs to. The lattice-Boltzmann shapes of
//! `oif-integrators` implement it.
//!
//! ```
//! use oif_core::{SignedDistance, Vec3};
//! /// The floor z < 0.
//! struct Floor;
//! impl SignedDistance for Floor {
//!     fn distance_and_normal(&self, x: &Vec3) -> (f64, Vec3) {
//!         (x.z, Vec3::z())
//!     }
//! }
//! let walls: [&dyn SignedDistance; 1] = [&Floor];
//! assert_eq!(walls[0].distance(&Vec3::new(3.0, 4.0, 0.5)), 0.5);
//! ```

use crate::Vec3;

/// A solid region that can tell how far a point is from its surface.
///
/// The distance must be 1-Lipschitz, |d(x) − d(y)| ≤ |x − y| (exact distances are, and so are
/// their minima, maxima and negations): a wall interaction relies on it to skip a node that has
/// not moved far enough since its last evaluation to come within range.
///
/// Implementations document where their distance is exact and where it is only a bound (a
/// composition of shapes by minimum and maximum is exact on one side of the surface and a lower
/// bound of $|d|$ on the other). An empty solid answers $d = +\infty$ with a zero normal.
pub trait SignedDistance: Send + Sync {
    /// The signed distance of `x` to the surface (positive in the fluid, negative in the solid)
    /// and the unit normal pointing into the fluid (the gradient of the distance).
    fn distance_and_normal(&self, x: &Vec3) -> (f64, Vec3);

    /// The signed distance alone.
    fn distance(&self, x: &Vec3) -> f64 {
        self.distance_and_normal(x).0
    }
}

/// A reference to a boundary is a boundary, so a slice of `&dyn SignedDistance` and a slice of
/// concrete shapes read alike.
impl<T: SignedDistance + ?Sized> SignedDistance for &T {
    fn distance_and_normal(&self, x: &Vec3) -> (f64, Vec3) {
        (**self).distance_and_normal(x)
    }
}
