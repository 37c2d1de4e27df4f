//! Scalar measures of a configuration: the object-wide totals that several laws read (the
//! total area and the signed volume), and the shape measures that observers and validations
//! read (the enclosed volume's moments, the equivalent ellipsoid, the Taylor deformation of a
//! capsule in shear, `docs/CAPSULE.md`). All are pure functions summed in a fixed order.

use crate::Vec3;
use crate::error::MeasureError;
use crate::geometry;
use crate::mesh::{Mesh, Surface};
use crate::parallel;
use nalgebra::{Matrix3, SVector};

/// The total area S_g = Σ S_T and the signed volume V = Σ A · (B × C) / 6 of the triangles of
/// `mesh` at `positions` (each 0 when not asked for), in the fixed order of
/// [`parallel::sum_pair`]. The engine's four-wide sums over its lane tables give the same bits
/// (`ForceSet::quantities`), and the rest shape uses these, so an object at rest has exactly
/// its rest area and volume.
pub fn area_and_volume(mesh: &Mesh, positions: &[Vec3], area: bool, volume: bool) -> (f64, f64) {
    let tris = mesh.triangles();
    let (s, v) = parallel::sum_pair(tris.len(), |i| {
        let [a, b, c] = tris[i].0;
        let (a, b, c) = (&positions[a], &positions[b], &positions[c]);
        area_volume_terms(a, b, c, area, volume)
    });
    (s, v / 6.0)
}

/// The area S_T = |(B − A) × (C − A)| / 2 and the volume term A · (B × C) of a triangle (each
/// +0 when not asked for).
#[inline(always)]
pub fn area_volume_terms(a: &Vec3, b: &Vec3, c: &Vec3, area: bool, volume: bool) -> (f64, f64) {
    use crate::geometry::{cross, dot, norm};
    let s = if area {
        norm(&cross(&(b - a), &(c - a))) * 0.5
    } else {
        0.0
    };
    let v = if volume { dot(a, &cross(b, c)) } else { 0.0 };
    (s, v)
}

/// A coordinate axis, naming the normal of a plane of measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// The x axis: the plane (y, z).
    X,
    /// The y axis: the plane (z, x).
    Y,
    /// The z axis: the plane (x, y).
    Z,
}

impl Axis {
    /// The coordinates (i, j) of the plane normal to this axis, in cyclic order, so that an
    /// angle from i towards j turns counter-clockwise about the axis.
    pub fn plane(self) -> (usize, usize) {
        match self {
            Axis::X => (1, 2),
            Axis::Y => (2, 0),
            Axis::Z => (0, 1),
        }
    }
}

/// The volume, centroid and second moments of the solid a closed surface encloses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumeMoments {
    /// The enclosed volume V (positive for an outward-oriented mesh).
    pub volume: f64,
    /// The centroid of the enclosed volume, (1/V) ∫ x dV (not the node centroid).
    pub centroid: Vec3,
    /// The covariance (1/V) ∫ (x − c)(x − c)ᵀ dV about the centroid c. A solid ellipsoid of
    /// semi-axes a, b, c has the eigenvalues a²/5, b²/5, c²/5 along its axes.
    pub covariance: Matrix3<f64>,
}

impl VolumeMoments {
    /// The semi-axes √(5 λ) of the equivalent ellipsoid (the solid ellipsoid with the same
    /// covariance), longest first.
    pub fn semi_axes(&self) -> [f64; 3] {
        let eig = self.covariance.symmetric_eigen().eigenvalues;
        let mut axes = [eig[0], eig[1], eig[2]].map(|l| (5.0 * l.max(0.0)).sqrt());
        axes.sort_by(|a, b| b.total_cmp(a));
        axes
    }
}

/// The moments of the volume enclosed by the closed `mesh` at `positions`, exact for the
/// polyhedron: each triangle (A, B, C) spans a tetrahedron with the node centroid O, and with
/// a, b, c the corners relative to O, d = a · (b × c) (six times its signed volume) and
/// s = a + b + c,
///
/// ```text
/// V = Σ d / 6,   ∫ x dV = Σ d s / 24,   ∫ x xᵀ dV = Σ d (a aᵀ + b bᵀ + c cᵀ + s sᵀ) / 120
/// ```
///
/// (the divergence theorem over the triangles; the tetrahedron's second moment is
/// V/20 · (Σ pₖ pₖᵀ + (Σ pₖ)(Σ pₖ)ᵀ) over its four vertices). Summing about the node centroid
/// instead of the origin keeps the result exact for an object far from the origin.
/// The sums run in fixed chunks, so the bits do not depend on the thread count.
pub fn volume_moments(mesh: &Mesh, positions: &[Vec3]) -> Result<VolumeMoments, MeasureError> {
    const MEASURE: &str = "volume moments";
    if mesh.surface() != Surface::Closed {
        return Err(MeasureError::OpenSurface { measure: MEASURE });
    }
    if positions.len() != mesh.nodes() {
        return Err(MeasureError::PositionCount {
            positions: positions.len(),
            nodes: mesh.nodes(),
        });
    }
    let origin = parallel::sum_vec3(positions.len(), |i| positions[i]) / positions.len() as f64;
    let tris = mesh.triangles();
    let term = |t: usize| {
        let [a, b, c] = tris[t].0;
        let (a, b, c) = (
            positions[a] - origin,
            positions[b] - origin,
            positions[c] - origin,
        );
        let d = geometry::dot(&a, &geometry::cross(&b, &c));
        let s = a + b + c;
        let q = |i: usize, j: usize| a[i] * a[j] + b[i] * b[j] + c[i] * c[j] + s[i] * s[j];
        SVector::<f64, 10>::from([
            d,
            d * s.x,
            d * s.y,
            d * s.z,
            d * q(0, 0),
            d * q(0, 1),
            d * q(0, 2),
            d * q(1, 1),
            d * q(1, 2),
            d * q(2, 2),
        ])
    };
    let n = tris.len();
    let partial = parallel::per_chunk(n, |c| {
        let (start, end) = (c * parallel::CHUNK, ((c + 1) * parallel::CHUNK).min(n));
        parallel::four_sums(start, end, SVector::<f64, 10>::zeros(), &term)
    });
    let m = partial
        .iter()
        .fold(SVector::<f64, 10>::zeros(), |acc, p| acc + p);
    let volume = m[0] / 6.0;
    if !(volume > 0.0 && volume.is_finite()) {
        return Err(MeasureError::NonPositiveVolume {
            measure: MEASURE,
            volume,
        });
    }
    let c = Vec3::new(m[1], m[2], m[3]) / (24.0 * volume);
    let second = |k: usize| m[k] / (120.0 * volume);
    let (xx, xy, xz, yy, yz, zz) = (
        second(4),
        second(5),
        second(6),
        second(7),
        second(8),
        second(9),
    );
    let raw = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
    Ok(VolumeMoments {
        volume,
        centroid: origin + c,
        covariance: raw - c * c.transpose(),
    })
}

/// The Taylor deformation of a closed object in one plane: the equivalent ellipsoid's semi-axes
/// in that plane and D = (L − B)/(L + B).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaylorDeformation {
    /// The long in-plane semi-axis L = √(5 λ₁).
    pub long: f64,
    /// The short in-plane semi-axis B = √(5 λ₂).
    pub short: f64,
    /// D = (L − B)/(L + B), 0 for a sphere.
    pub deformation: f64,
    /// The angle of the long axis from the plane's first axis towards its second
    /// ([`Axis::plane`]), in (−π/2, π/2] (radians). In a shear flow u = γ̇ y x̂ measured with
    /// normal [`Axis::Z`], this is the inclination to the flow direction (π/4 at small Ca).
    pub angle: f64,
}

/// The Taylor deformation of the closed `mesh` at `positions` in the plane normal to `normal`:
/// the eigenvalues λ₁ ≥ λ₂ of the in-plane 2 × 2 block of the enclosed volume's covariance
/// ([`volume_moments`]) give the semi-axes L = √(5 λ₁), B = √(5 λ₂) of the ellipsoid with the
/// same second moments, and D = (L − B)/(L + B), computed as 10 h/(L + B)² with
/// h = (λ₁ − λ₂)/2 so that a nearly spherical shape keeps its digits. For an ellipsoid with an
/// axis along `normal` the in-plane block is exactly its in-plane part; this is the measure of
/// Ramanujan & Pozrikidis (1998) and Krüger et al. (2011). (`docs/CAPSULE.md`.)
///
/// ```
/// use oif_core::{shapes, Mesh, Surface, Vec3};
/// use oif_core::measure::{taylor_deformation, Axis};
/// let (p, t) = shapes::icosphere(4);
/// let (mesh, _) = Mesh::new(&p, &t, Surface::Closed).unwrap();
/// let x: Vec<Vec3> = p.iter().map(|p| Vec3::new(1.2 * p.x, 0.8 * p.y, p.z)).collect();
/// let d = taylor_deformation(&mesh, &x, Axis::Z).unwrap();
/// assert!((d.deformation - 0.2).abs() < 1e-3); // (1.2 − 0.8)/(1.2 + 0.8)
/// assert!(d.angle.abs() < 1e-12);
/// ```
pub fn taylor_deformation(
    mesh: &Mesh,
    positions: &[Vec3],
    normal: Axis,
) -> Result<TaylorDeformation, MeasureError> {
    let m = volume_moments(mesh, positions)?;
    let (i, j) = normal.plane();
    let (p, q, r) = (
        m.covariance[(i, i)],
        m.covariance[(j, j)],
        m.covariance[(i, j)],
    );
    let mean = 0.5 * (p + q);
    let h = (0.5 * (p - q)).hypot(r);
    let long = (5.0 * (mean + h)).sqrt();
    let short = (5.0 * (mean - h).max(0.0)).sqrt();
    let mut angle = 0.5 * (2.0 * r).atan2(p - q);
    if angle <= -std::f64::consts::FRAC_PI_2 {
        angle += std::f64::consts::PI;
    }
    Ok(TaylorDeformation {
        long,
        short,
        deformation: 10.0 * h / ((long + short) * (long + short)),
        angle,
    })
}

/// The winding number of the closed, outward-oriented surface `mesh` at `positions` about the
/// point `p`: Σ Ω_T / 4π over its triangles, with Ω_T the signed solid angle of triangle T seen
/// from `p` (Van Oosterom & Strackee, IEEE Trans. Biomed. Eng. 30 (1983) 125). It is 1 for a
/// point inside, 0 outside, and about ½ on the surface; a self-intersecting or folded surface
/// gives other integers where it wraps twice. Summed in triangle order.
///
/// ```
/// use oif_core::{shapes, Mesh, Surface, Vec3};
/// use oif_core::measure::winding_number;
/// let (p, t) = shapes::icosphere(2);
/// let (mesh, _) = Mesh::new(&p, &t, Surface::Closed).unwrap();
/// assert!((winding_number(&mesh, &p, &Vec3::new(0.2, -0.1, 0.3)) - 1.0).abs() < 1e-12);
/// assert!(winding_number(&mesh, &p, &Vec3::new(1.5, 0.0, 0.0)).abs() < 1e-12);
/// ```
pub fn winding_number(mesh: &Mesh, positions: &[Vec3], p: &Vec3) -> f64 {
    let mut omega = 0.0;
    for t in mesh.triangles() {
        let [i, j, k] = t.0;
        let (a, b, c) = (positions[i] - p, positions[j] - p, positions[k] - p);
        let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
        let num = a.dot(&b.cross(&c));
        let den = la * lb * lc + a.dot(&b) * lc + a.dot(&c) * lb + b.dot(&c) * la;
        omega += 2.0 * num.atan2(den);
    }
    omega / (4.0 * std::f64::consts::PI)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;
    use std::f64::consts::PI;

    /// `p` scaled by `axes`, turned by `angle` about z and moved by `shift`.
    fn placed(p: &[Vec3], axes: [f64; 3], angle: f64, shift: Vec3) -> Vec<Vec3> {
        let (s, c) = angle.sin_cos();
        p.iter()
            .map(|p| {
                let q = Vec3::new(axes[0] * p.x, axes[1] * p.y, axes[2] * p.z);
                Vec3::new(c * q.x - s * q.y, s * q.x + c * q.y, q.z) + shift
            })
            .collect()
    }

    /// The cube [−1, 1]³ as 12 outward triangles.
    fn cube() -> shapes::Shape {
        let p: Vec<Vec3> = (0..8)
            .map(|i| {
                let s = |bit: usize| if i & bit != 0 { 1.0 } else { -1.0 };
                Vec3::new(s(1), s(2), s(4))
            })
            .collect();
        let faces = [
            [0, 1, 3, 2],
            [4, 6, 7, 5],
            [0, 4, 5, 1],
            [2, 3, 7, 6],
            [0, 2, 6, 4],
            [1, 5, 7, 3],
        ];
        let mut t = Vec::new();
        for [a, b, c, d] in faces {
            // Orient each face outward: its normal must point away from the centre.
            let centre = (p[a] + p[b] + p[c] + p[d]) / 4.0;
            let n = (p[b] - p[a]).cross(&(p[c] - p[a]));
            if n.dot(&centre) > 0.0 {
                t.extend([[a, b, c], [a, c, d]]);
            } else {
                t.extend([[a, c, b], [a, d, c]]);
            }
        }
        (p, t)
    }

    fn mesh(shape: &shapes::Shape) -> Mesh {
        let (mesh, notices) = Mesh::new(&shape.0, &shape.1, Surface::Closed).unwrap();
        assert!(notices.is_empty());
        mesh
    }

    #[test]
    fn a_turned_box_far_from_the_origin_has_its_exact_moments() {
        // A box of half-sides (a, b, c) has covariance diag(a², b², c²)/3 exactly.
        let shape = cube();
        let m = mesh(&shape);
        let (axes, angle) = ([2.0, 0.5, 1.5], 0.3);
        let shift = Vec3::new(1e3, -2e3, 5e2);
        let x = placed(&shape.0, axes, angle, shift);
        let v = volume_moments(&m, &x).unwrap();
        assert!((v.volume - 8.0 * 2.0 * 0.5 * 1.5).abs() < 1e-9);
        assert!((v.centroid - shift).norm() < 1e-10);
        let cov = v.covariance;
        let (s, c) = angle.sin_cos();
        let (l1, l2) = (axes[0] * axes[0] / 3.0, axes[1] * axes[1] / 3.0);
        assert!((cov[(0, 0)] - (c * c * l1 + s * s * l2)).abs() < 1e-9);
        assert!((cov[(0, 1)] - s * c * (l1 - l2)).abs() < 1e-9);
        assert!((cov[(2, 2)] - axes[2] * axes[2] / 3.0).abs() < 1e-9);
        assert!(cov[(0, 2)].abs() < 1e-9 && cov[(1, 2)].abs() < 1e-9);
        let d = taylor_deformation(&m, &x, Axis::Z).unwrap();
        let k = (5.0f64 / 3.0).sqrt();
        assert!((d.long - k * 2.0).abs() < 1e-9 && (d.short - k * 0.5).abs() < 1e-9);
        assert!((d.deformation - 0.6).abs() < 1e-10, "{d:?}");
        assert!((d.angle - angle).abs() < 1e-10, "{d:?}");
        // The plane (z, x): var z = c²/3 along the first axis, var x = c²l₁ + s²l₂ along the
        // second, no covariance between them.
        let dy = taylor_deformation(&m, &x, Axis::Y).unwrap();
        let var_x = c * c * l1 + s * s * l2;
        assert!((dy.long - (5.0 * var_x).sqrt()).abs() < 1e-9, "{dy:?}");
        assert!((dy.short - k * axes[2]).abs() < 1e-9, "{dy:?}");
        assert!((dy.angle - PI / 2.0).abs() < 1e-9, "{dy:?}");
    }

    /// A unit icosphere of `level` whose nodes moved along the sphere by up to `jitter` of
    /// the edge length (a fixed pseudo-random pattern), so that no symmetry is left.
    fn jittered_sphere(level: u32, jitter: f64) -> shapes::Shape {
        let (p, t) = shapes::icosphere(level);
        let h = jitter * 1.1 / 2f64.powi(level as i32);
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let p = p
            .iter()
            .map(|x| (x + Vec3::new(next(), next(), next()) * (2.0 * h)).normalize())
            .collect();
        (p, t)
    }

    /// (largest error of L and B relative to the exact semi-axes, error of D, error of the
    /// angle) of the sphere mesh `shape` scaled to `axes` and turned by `angle` about z.
    fn ellipsoid_errors(shape: &shapes::Shape, axes: [f64; 3], angle: f64) -> (f64, f64, f64) {
        let x = placed(&shape.0, axes, angle, Vec3::new(3.0, -1.0, 7.0));
        let d = taylor_deformation(&mesh(shape), &x, Axis::Z).unwrap();
        let exact = (axes[0] - axes[1]) / (axes[0] + axes[1]);
        let rel = ((d.long / axes[0] - 1.0).abs()).max((d.short / axes[1] - 1.0).abs());
        (rel, (d.deformation - exact).abs(), (d.angle - angle).abs())
    }

    #[test]
    fn an_ellipsoid_mesh_gives_its_axes_to_mesh_accuracy() {
        let (axes, angle) = ([1.3, 0.8, 0.9], 0.4);
        let icospheres: Vec<(f64, f64, f64)> = (2..=5)
            .map(|level| ellipsoid_errors(&shapes::icosphere(level), axes, angle))
            .collect();
        // The inscribed polyhedron is smaller than the ellipsoid by O(h²): each level halves h
        // and divides the error of the axes by about 4 (measured: 1.1e-2, 2.9e-3, 7.2e-4,
        // 1.8e-4 for levels 2 to 5).
        for w in icospheres.windows(2) {
            let ratio = w[0].0 / w[1].0;
            assert!((3.8..4.2).contains(&ratio), "{icospheres:?}");
        }
        assert!(icospheres[2].0 < 1e-3, "{icospheres:?}");
        // NOTE: a scaled icosphere's covariance is the scaling of an isotropic one (the
        // icosahedral symmetry), so its D and angle are exact to round-off; only a mesh
        // without that symmetry shows their discretisation error.
        for &(_, d, a) in &icospheres {
            assert!(d < 1e-14 && a < 1e-14, "{icospheres:?}");
        }
        let jittered: Vec<(f64, f64, f64)> = (3..=5)
            .map(|level| ellipsoid_errors(&jittered_sphere(level, 0.3), axes, angle))
            .collect();
        // Measured (D = 0.238): errors of D 1.2e-4, 8.0e-6, 1.1e-6 and of the angle 5.6e-5,
        // 8.1e-6, 6.6e-7 rad for levels 3, 4, 5.
        let (axis4, d4, angle4) = jittered[1];
        assert!(axis4 < 2e-3 && d4 < 5e-5 && angle4 < 5e-5, "{jittered:?}");
        assert!(jittered[2].1 < d4 && jittered[2].2 < angle4, "{jittered:?}");
        // An in-plane angle of −60°, and one past 90° (the axis is a line: 120° is −60°).
        for turn in [-PI / 3.0, 2.0 * PI / 3.0] {
            let shape = shapes::icosphere(4);
            let x = placed(&shape.0, axes, turn, Vec3::zeros());
            let d = taylor_deformation(&mesh(&shape), &x, Axis::Z).unwrap();
            assert!((d.angle + PI / 3.0).abs() < 1e-12, "{d:?}");
        }
    }

    #[test]
    fn a_sphere_has_no_deformation() {
        for level in [1, 3, 5] {
            let shape = shapes::icosphere(level);
            let m = mesh(&shape);
            let x = placed(&shape.0, [2.0; 3], 0.7, Vec3::new(-5.0, 4.0, 1.0));
            for axis in [Axis::X, Axis::Y, Axis::Z] {
                let d = taylor_deformation(&m, &x, axis).unwrap();
                // The icosahedral symmetry makes the covariance isotropic: D is round-off.
                assert!(d.deformation < 1e-14, "level {level}: {d:?}");
            }
            let a = volume_moments(&m, &x).unwrap().semi_axes();
            assert!((a[0] - a[2]).abs() < 1e-13);
        }
    }

    #[test]
    fn the_bits_do_not_depend_on_the_thread_count() {
        let shape = shapes::icosphere(5); // 20,480 triangles: the parallel path
        let m = mesh(&shape);
        let x = placed(&shape.0, [1.3, 0.8, 0.9], 0.4, Vec3::new(1.0, 2.0, 3.0));
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| volume_moments(&m, &x).unwrap())
        };
        assert_eq!(run(1), run(2));
    }

    #[test]
    fn open_inverted_and_miscounted_meshes_are_refused() {
        let (p, t) = shapes::unit_triangle();
        let (open, _) = Mesh::new(&p, &t, Surface::Open).unwrap();
        assert!(matches!(
            taylor_deformation(&open, &p, Axis::Z),
            Err(MeasureError::OpenSurface { .. })
        ));
        let shape = shapes::icosphere(1);
        let m = mesh(&shape);
        let mirrored: Vec<Vec3> = shape.0.iter().map(|p| Vec3::new(-p.x, p.y, p.z)).collect();
        let err = taylor_deformation(&m, &mirrored, Axis::Z).unwrap_err();
        assert!(
            matches!(err, MeasureError::NonPositiveVolume { volume, .. } if volume < 0.0),
            "{err}"
        );
        assert!(matches!(
            volume_moments(&m, &shape.0[1..]),
            Err(MeasureError::PositionCount { .. })
        ));
    }
}
