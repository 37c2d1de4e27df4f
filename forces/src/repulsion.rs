//! `soft_sphere`: the repulsion of membrane nodes from walls, ESPResSo's soft-sphere
//! interaction evaluated against a boundary's signed distance.
//!
//! ```text
//! V(r) = a (r − δ)^(−n)                    for r < r_c + δ,   0 beyond
//! F    = −dV/dr · n̂ = n a (r − δ)^(−n−1) · n̂
//! ```
//!
//! with r the signed distance of the node from the boundary's surface and n̂ the boundary's unit
//! normal there, pointing into the fluid (`oif_core::SignedDistance`), so the force pushes the
//! node away from the wall. Each node interacts with each boundary it is given, and the energies
//! and forces add up. As in ESPResSo the potential is not shifted: V jumps from a r_c^(−n) to 0
//! at r = r_c + δ, and the force from n a r_c^(−n−1) to 0.
//!
//! Parameters (scene units): `a` > 0, energy · length^n (the strength: V = a at r − δ = 1);
//! `n` > 0, dimensionless (the stiffness exponent; ESPResSo's object-in-fluid examples use
//! n = 1.2); `cutoff` r_c > 0, length (the range beyond the offset); `offset` δ ≥ 0, length
//! (moves the singularity from the surface to r = δ; 0 is the usual choice).
//!
//! A node at or behind the singularity (r ≤ δ, in particular any node inside the solid, r < 0)
//! has no finite repulsion: it is the typed error [`RepulsionError::Penetrated`] naming the node
//! and the boundary, never an infinite or NaN force; so is a node so close that the force
//! overflows ([`RepulsionError::Overflow`]). ESPResSo likewise stops with "constraint violated"
//! when a particle reaches a non-penetrable constraint.
//!
//! Source: ESPResSo's `SoftSphereInteraction` (`src/core/nonbonded_interactions/soft_sphere.hpp`:
//! the same V, F, cutoff and offset) applied to shape-based constraints, as in its
//! object-in-fluid module (Cimrák, Gusenbauer & Jančigová, Comput. Phys. Commun. 185 (2014) 900).
//!
//! Not yet a registered modulus nor part of a scene: the scene syntax will name it
//! (`walls: soft_sphere(a: …, n: …, cutoff: …)`) and hand it the scene's boundaries.
//!
//! ```
//! use oif_core::{SignedDistance, Vec3};
//! use oif_forces::repulsion::SoftSphere;
//! /// The floor z < 0.
//! struct Floor;
//! impl SignedDistance for Floor {
//!     fn distance_and_normal(&self, x: &Vec3) -> (f64, Vec3) {
//!         (x.z, Vec3::z())
//!     }
//! }
//! let walls = SoftSphere::new(1.0, 2.0, 1.0, 0.0).unwrap();
//! let x = [Vec3::new(3.0, 1.0, 0.5), Vec3::new(0.0, 0.0, 2.0)]; // the second beyond the cutoff
//! let mut f = vec![Vec3::zeros(); 2];
//! walls.add_forces(&x, &[&Floor], &mut f).unwrap();
//! assert_eq!(f[0], Vec3::new(0.0, 0.0, 16.0)); // n a r^(−n−1) = 2 · 0.5^(−3)
//! assert_eq!(f[1], Vec3::zeros());
//! assert_eq!(walls.energy(&x, &[&Floor]).unwrap(), 4.0); // a r^(−n) = 0.5^(−2)
//! ```

use oif_core::{SignedDistance, Vec3};

/// Why a soft-sphere wall interaction was refused or could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RepulsionError {
    /// A parameter is out of its domain.
    #[error("soft_sphere: parameter `{parameter}` = {value}, expected {expected}")]
    Parameter {
        /// Parameter name (`a`, `n`, `cutoff`, `offset`).
        parameter: &'static str,
        /// Value given.
        value: f64,
        /// What was expected, with a hint.
        expected: &'static str,
    },
    /// The positions and the force buffer have different lengths.
    #[error(
        "soft_sphere: {positions} positions but {forces} forces; hint: pass the force slice of the same nodes"
    )]
    LengthMismatch {
        /// Number of positions.
        positions: usize,
        /// Length of the force buffer.
        forces: usize,
    },
    /// A node is at or behind the repulsion's singularity (distance ≤ offset): inside the
    /// solid, on its surface, or within the offset of it.
    #[error(
        "soft_sphere: node {node} at {position:?} is at distance {distance} from boundary {boundary}, not beyond the offset {offset}: it has reached or crossed the wall; hint: a larger `a` or `cutoff`, or a smaller time step, keeps nodes off the wall"
    )]
    Penetrated {
        /// Node index.
        node: usize,
        /// Index of the boundary in the slice given.
        boundary: usize,
        /// The node's position.
        position: [f64; 3],
        /// Its signed distance (negative inside the solid).
        distance: f64,
        /// The offset δ.
        offset: f64,
    },
    /// A node is so close to the singularity that its force or energy is not a finite number.
    #[error(
        "soft_sphere: node {node} at {position:?}, {distance} from boundary {boundary}, is too close to the wall for a finite force; hint: a smaller time step, or a smaller exponent `n`"
    )]
    Overflow {
        /// Node index.
        node: usize,
        /// Index of the boundary in the slice given.
        boundary: usize,
        /// The node's position.
        position: [f64; 3],
        /// Its signed distance.
        distance: f64,
    },
    /// A node's position or its distance to a boundary is NaN or infinite where it must not be.
    #[error(
        "soft_sphere: node {node} at {position:?} has no defined distance to boundary {boundary} (found {distance}); hint: the run has probably become unstable before this step"
    )]
    NotFinite {
        /// Node index.
        node: usize,
        /// Index of the boundary in the slice given.
        boundary: usize,
        /// The node's position.
        position: [f64; 3],
        /// The distance found.
        distance: f64,
    },
}

/// ESPResSo's soft-sphere repulsion of nodes from walls (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftSphere {
    a: f64,
    n: f64,
    cutoff: f64,
    offset: f64,
}

/// The soft-sphere law at one distance.
pub(crate) enum Evaluation {
    /// At or beyond `cutoff + offset`: no interaction.
    Beyond,
    /// At or behind the singularity (distance ≤ offset).
    Penetrated,
    /// So close that V or |F| is not finite.
    Overflow,
    /// V(r) and |F| = −dV/dr.
    Value {
        /// V(r).
        energy: f64,
        /// −dV/dr.
        force: f64,
    },
}

/// What [`SoftSphere::add_forces_cached`] remembers of each node: where it was last evaluated
/// and how far beyond the interaction's range its nearest boundary was there.
#[derive(Debug, Clone, Default)]
pub struct WallsCache {
    anchor: Vec<Vec3>,
    clearance: Vec<f64>,
    evaluated: usize,
}

impl WallsCache {
    /// How many nodes the last call evaluated (the others were skipped).
    pub fn evaluated(&self) -> usize {
        self.evaluated
    }
}

/// What one node feels from one boundary.
struct Contact {
    /// V(r).
    energy: f64,
    /// |F| = −dV/dr.
    force: f64,
    /// The unit normal into the fluid.
    normal: Vec3,
}

fn positive(parameter: &'static str, value: f64) -> Result<f64, RepulsionError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(RepulsionError::Parameter {
            parameter,
            value,
            expected: "a finite number > 0",
        })
    }
}

impl SoftSphere {
    /// The interaction V(r) = a (r − δ)^(−n) for r < cutoff + δ, with `offset` δ: `a`, `n`
    /// and `cutoff` must be finite and > 0, `offset` finite and ≥ 0.
    pub fn new(a: f64, n: f64, cutoff: f64, offset: f64) -> Result<Self, RepulsionError> {
        if !(offset.is_finite() && offset >= 0.0) {
            return Err(RepulsionError::Parameter {
                parameter: "offset",
                value: offset,
                expected: "a finite number ≥ 0 (0 puts the singularity on the surface)",
            });
        }
        Ok(SoftSphere {
            a: positive("a", a)?,
            n: positive("n", n)?,
            cutoff: positive("cutoff", cutoff)?,
            offset,
        })
    }

    /// The strength `a` (energy · length^n).
    pub fn a(&self) -> f64 {
        self.a
    }

    /// The exponent `n`.
    pub fn n(&self) -> f64 {
        self.n
    }

    /// The range `cutoff` beyond the offset (length).
    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }

    /// The offset δ (length).
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// V and −dV/dr at the (non-NaN) distance `distance` from the surface or the other node.
    pub(crate) fn evaluate(&self, distance: f64) -> Evaluation {
        // ESPResSo's test: the interaction reaches to `cutoff + offset`, excluded.
        if distance >= self.cutoff + self.offset {
            return Evaluation::Beyond;
        }
        let r = distance - self.offset;
        if r <= 0.0 {
            return Evaluation::Penetrated;
        }
        let energy = self.a * r.powf(-self.n);
        let force = self.n * self.a * r.powf(-self.n - 1.0);
        if !(energy.is_finite() && force.is_finite()) {
            return Evaluation::Overflow;
        }
        Evaluation::Value { energy, force }
    }

    /// The contact of node `node` at `x` with boundary `boundary`, `None` beyond the cutoff.
    fn contact(
        &self,
        node: usize,
        x: &Vec3,
        boundary: usize,
        wall: &dyn SignedDistance,
    ) -> Result<Option<Contact>, RepulsionError> {
        let (distance, normal) = wall.distance_and_normal(x);
        self.contact_at(node, x, boundary, distance, normal)
    }

    /// [`contact`](Self::contact) with the boundary's distance and normal at `x` given.
    fn contact_at(
        &self,
        node: usize,
        x: &Vec3,
        boundary: usize,
        distance: f64,
        normal: Vec3,
    ) -> Result<Option<Contact>, RepulsionError> {
        let position = [x.x, x.y, x.z];
        if distance.is_nan() || !(x.x.is_finite() && x.y.is_finite() && x.z.is_finite()) {
            return Err(RepulsionError::NotFinite {
                node,
                boundary,
                position,
                distance,
            });
        }
        let (energy, force) = match self.evaluate(distance) {
            Evaluation::Beyond => return Ok(None),
            Evaluation::Penetrated => {
                return Err(RepulsionError::Penetrated {
                    node,
                    boundary,
                    position,
                    distance,
                    offset: self.offset,
                });
            }
            Evaluation::Overflow => {
                return Err(RepulsionError::Overflow {
                    node,
                    boundary,
                    position,
                    distance,
                });
            }
            Evaluation::Value { energy, force } => (energy, force),
        };
        Ok(Some(Contact {
            energy,
            force,
            normal,
        }))
    }

    /// Adds to `forces[i]` the repulsion of node `i` (at `positions[i]`) from every boundary, in
    /// the order given (so the sums are the same every run).
    ///
    /// On an error the forces of the nodes before the one named have been added; nothing
    /// non-finite ever is. A run treats the error as the end of the step.
    pub fn add_forces<W: SignedDistance>(
        &self,
        positions: &[Vec3],
        boundaries: &[W],
        forces: &mut [Vec3],
    ) -> Result<(), RepulsionError> {
        if positions.len() != forces.len() {
            return Err(RepulsionError::LengthMismatch {
                positions: positions.len(),
                forces: forces.len(),
            });
        }
        for (node, (x, f)) in positions.iter().zip(forces.iter_mut()).enumerate() {
            for (boundary, wall) in boundaries.iter().enumerate() {
                if let Some(c) = self.contact(node, x, boundary, wall)? {
                    *f += c.normal * c.force;
                }
            }
        }
        Ok(())
    }

    /// [`add_forces`](Self::add_forces) with the same result, to the bit, for nodes that stay
    /// far from every boundary at a fraction of the cost: `cache` remembers for each node where
    /// it was last evaluated and how far beyond the interaction's range (`cutoff + offset`) the
    /// nearest boundary was then. A node that has moved less than that since has no boundary in
    /// range (the distance is 1-Lipschitz, [`SignedDistance`]), so it gets no force and is not
    /// evaluated. The cache is valid for any positions of the same nodes against the same
    /// boundaries (it states a fact about the remembered point, not about a time), so a restored
    /// earlier state may keep it.
    pub fn add_forces_cached<W: SignedDistance>(
        &self,
        positions: &[Vec3],
        boundaries: &[W],
        forces: &mut [Vec3],
        cache: &mut WallsCache,
    ) -> Result<(), RepulsionError> {
        if positions.len() != forces.len() {
            return Err(RepulsionError::LengthMismatch {
                positions: positions.len(),
                forces: forces.len(),
            });
        }
        if cache.anchor.len() != positions.len() {
            cache.anchor.clear();
            cache.anchor.resize(positions.len(), Vec3::zeros());
            cache.clearance.clear();
            cache.clearance.resize(positions.len(), 0.0);
        }
        let range = self.cutoff + self.offset;
        cache.evaluated = 0;
        for (node, (x, f)) in positions.iter().zip(forces.iter_mut()).enumerate() {
            let c = cache.clearance[node];
            // NOTE: a NaN position fails this test and is evaluated, which reports it.
            if c > 0.0 && (x - cache.anchor[node]).norm_squared() < c * c {
                continue;
            }
            cache.evaluated += 1;
            let mut nearest = f64::INFINITY;
            for (boundary, wall) in boundaries.iter().enumerate() {
                let (distance, normal) = wall.distance_and_normal(x);
                nearest = nearest.min(distance);
                if let Some(c) = self.contact_at(node, x, boundary, distance, normal)? {
                    *f += c.normal * c.force;
                }
            }
            cache.anchor[node] = *x;
            cache.clearance[node] = nearest - range;
        }
        Ok(())
    }

    /// The total energy Σ_nodes Σ_boundaries V(r), summed in node order, then boundary order.
    pub fn energy<W: SignedDistance>(
        &self,
        positions: &[Vec3],
        boundaries: &[W],
    ) -> Result<f64, RepulsionError> {
        let mut e = 0.0;
        for (node, x) in positions.iter().enumerate() {
            for (boundary, wall) in boundaries.iter().enumerate() {
                if let Some(c) = self.contact(node, x, boundary, wall)? {
                    e += c.energy;
                }
            }
        }
        Ok(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The floor z < 0.
    struct Floor;
    impl SignedDistance for Floor {
        fn distance_and_normal(&self, x: &Vec3) -> (f64, Vec3) {
            (x.z, Vec3::z())
        }
    }

    /// The solid outside a ball of radius 3 about the origin (a spherical container).
    struct Container;
    impl SignedDistance for Container {
        fn distance_and_normal(&self, x: &Vec3) -> (f64, Vec3) {
            let r = x.norm();
            (3.0 - r, -x / r)
        }
    }

    #[test]
    fn parameters_out_of_their_domain_are_named() {
        for (a, n, cutoff, offset, name) in [
            (0.0, 1.0, 1.0, 0.0, "a"),
            (-1.0, 1.0, 1.0, 0.0, "a"),
            (1.0, 0.0, 1.0, 0.0, "n"),
            (1.0, f64::NAN, 1.0, 0.0, "n"),
            (1.0, 1.0, 0.0, 0.0, "cutoff"),
            (1.0, 1.0, f64::INFINITY, 0.0, "cutoff"),
            (1.0, 1.0, 1.0, -0.1, "offset"),
        ] {
            match SoftSphere::new(a, n, cutoff, offset) {
                Err(RepulsionError::Parameter { parameter, .. }) => assert_eq!(parameter, name),
                other => panic!("expected a parameter error for `{name}`, found {other:?}"),
            }
        }
        let s = SoftSphere::new(2.0, 1.2, 0.5, 0.1).unwrap();
        assert_eq!((s.a(), s.n(), s.cutoff(), s.offset()), (2.0, 1.2, 0.5, 0.1));
    }

    #[test]
    fn force_follows_the_power_law_and_adds_over_boundaries() {
        let s = SoftSphere::new(0.7, 1.2, 1.5, 0.25).unwrap();
        // 0.5 above the floor (r − δ = 0.25) and 3 − √4.25 ≈ 0.94 from the container's wall
        let x = [Vec3::new(0.0, 2.0, 0.5)];
        let rc = 3.0 - x[0].norm() - 0.25;
        let mut f = vec![Vec3::new(1.0, 0.0, 0.0)];
        s.add_forces(&x, &[&Floor as &dyn SignedDistance, &Container], &mut f)
            .unwrap();
        let law = |r: f64| 1.2 * 0.7 * r.powf(-2.2);
        let expected = Vec3::new(1.0, 0.0, law(0.25)) - x[0].normalize() * law(rc);
        assert!((f[0] - expected).norm() < 1e-14 * expected.norm(), "{f:?}");
        let e = s
            .energy(&x, &[&Floor as &dyn SignedDistance, &Container])
            .unwrap();
        let v = |r: f64| 0.7 * r.powf(-1.2);
        assert!((e - v(0.25) - v(rc)).abs() < 1e-14 * e);
    }

    #[test]
    fn the_cache_skips_far_nodes_and_keeps_the_bits() {
        let s = SoftSphere::new(0.7, 1.2, 0.4, 0.05).unwrap();
        let walls = [&Floor as &dyn SignedDistance, &Container];
        // 200 nodes on a random walk inside the container, above the floor.
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = move || {
            seed ^= seed >> 12;
            seed ^= seed << 25;
            seed ^= seed >> 27;
            (seed.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut x: Vec<Vec3> = (0..200)
            .map(|_| Vec3::new(uniform() - 0.5, uniform() - 0.5, 0.2 + 1.5 * uniform()))
            .collect();
        let mut cache = WallsCache::default();
        let mut skipped = 0;
        for step in 0..300 {
            let mut plain = vec![Vec3::new(0.0, 1.0, 0.0); x.len()];
            let mut cached = plain.clone();
            s.add_forces(&x, &walls, &mut plain).unwrap();
            s.add_forces_cached(&x, &walls, &mut cached, &mut cache)
                .unwrap();
            assert_eq!(plain, cached, "step {step}");
            skipped += x.len() - cache.evaluated();
            for p in &mut x {
                // Steps of up to 0.01, kept off the floor's and the container's singularities.
                let q = *p + Vec3::new(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5) * 0.02;
                if q.z > 0.06 && q.norm() < 2.9 {
                    *p = q;
                }
            }
        }
        assert!(
            skipped > 200 * 300 / 4,
            "skipped only {skipped} evaluations"
        );
        // A node that becomes NaN is evaluated and reported, whatever the cache says.
        x[7] = Vec3::new(f64::NAN, 0.0, 1.0);
        let mut f = vec![Vec3::zeros(); x.len()];
        let err = s
            .add_forces_cached(&x, &walls, &mut f, &mut cache)
            .unwrap_err();
        assert!(
            matches!(err, RepulsionError::NotFinite { node: 7, .. }),
            "{err:?}"
        );
    }

    #[test]
    fn lengths_must_match() {
        let s = SoftSphere::new(1.0, 1.0, 1.0, 0.0).unwrap();
        let err = s.add_forces(&[Vec3::z()], &[&Floor], &mut []).unwrap_err();
        assert_eq!(
            err,
            RepulsionError::LengthMismatch {
                positions: 1,
                forces: 0
            }
        );
    }
}
