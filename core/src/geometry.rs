//! Geometry kernels of `MODEL.md` §1, shared by meshes, moduli and observers.
//!
//! Conventions: triangle `(a, b, c)` has the outward normal `(b − a) × (c − a)`; the dihedral
//! angle θ of a hinge is π for a flat pair, below π on convex edges, above π on concave ones,
//! θ ∈ [0, 2π).

use crate::Vec3;
use std::f64::consts::{PI, TAU};

/// `u · v` as the lane kernels compute it (`oif_core::engine::lanes::V4::dot`): `x x' + (y y' + z z')` with two
/// fused multiply-adds, so that scalar references and rest shapes have the kernels' bits.
#[inline]
pub fn dot(u: &Vec3, v: &Vec3) -> f64 {
    u.x.mul_add(v.x, u.y.mul_add(v.y, u.z * v.z))
}

/// `|u|²` as the lane kernels compute it ([`dot`]).
#[inline]
pub fn norm_squared(u: &Vec3) -> f64 {
    dot(u, u)
}

/// `|u|` as the lane kernels compute it ([`dot`]).
#[inline]
pub fn norm(u: &Vec3) -> f64 {
    norm_squared(u).sqrt()
}

/// `u × v` as the lane kernels compute it (`V4::cross`): each component one fused
/// multiply-subtract, `y z' − (z y')`, ….
#[inline]
pub fn cross(u: &Vec3, v: &Vec3) -> Vec3 {
    Vec3::new(
        u.y.mul_add(v.z, -(u.z * v.y)),
        u.z.mul_add(v.x, -(u.x * v.z)),
        u.x.mul_add(v.y, -(u.y * v.x)),
    )
}

/// Twice the vector area of triangle `abc`: `(b − a) × (c − a)` (outward for an outward
/// triangle; its length is twice the area).
#[inline]
pub fn double_area_vector(a: &Vec3, b: &Vec3, c: &Vec3) -> Vec3 {
    cross(&(b - a), &(c - a))
}

/// Area S = ½ |(b − a) × (c − a)|.
#[inline]
pub fn area(a: &Vec3, b: &Vec3, c: &Vec3) -> f64 {
    norm(&double_area_vector(a, b, c)) * 0.5
}

/// Unit outward normal of triangle `abc` (NaN components for a zero-area triangle).
#[inline]
pub fn unit_normal(a: &Vec3, b: &Vec3, c: &Vec3) -> Vec3 {
    let n = double_area_vector(a, b, c);
    n / norm(&n)
}

/// Centroid T = (a + b + c) / 3.
#[inline]
pub fn centroid(a: &Vec3, b: &Vec3, c: &Vec3) -> Vec3 {
    (a + b + c) / 3.0
}

/// Contribution of triangle `abc` to the signed volume: a · (b × c) / 6.
#[inline]
pub fn signed_volume_term(a: &Vec3, b: &Vec3, c: &Vec3) -> f64 {
    dot(a, &cross(b, c)) / 6.0
}

/// Shape quality Q_T = 2√3 ρ / h_max, with ρ = 2S / perimeter the inradius and h_max the
/// longest edge: 1 for an equilateral triangle, 0 for a degenerate one.
pub fn quality(a: &Vec3, b: &Vec3, c: &Vec3) -> f64 {
    let (l0, l1, l2) = ((b - a).norm(), (c - b).norm(), (a - c).norm());
    let perimeter = l0 + l1 + l2;
    let h_max = l0.max(l1).max(l2);
    if perimeter == 0.0 || h_max == 0.0 {
        return 0.0;
    }
    let inradius = 2.0 * area(a, b, c) / perimeter;
    2.0 * 3f64.sqrt() * inradius / h_max
}

/// Wraps an angle difference into (−π, π].
///
/// NOTE: bending compares θ with a rest angle θ0 that may sit on the other side of the 0/2π
/// cut (a concave rest angle near 2π, say); wrapping keeps θ − θ0 the short way round. The
/// common case, a difference of two angles in [0, 2π), needs no division.
#[inline]
pub fn wrap_angle(delta: f64) -> f64 {
    let d = if delta.abs() < TAU {
        delta
    } else {
        delta % TAU
    };
    if d > PI {
        d - TAU
    } else if d <= -PI {
        d + TAU
    } else {
        d
    }
}

pub(crate) const ATAN_P: [f64; 5] = [
    -8.750_608_600_031_904e-1,
    -1.615_753_718_733_365e1,
    -7.500_855_792_314_705e1,
    -1.228_866_684_490_136_2e2,
    -6.485_021_904_942_025e1,
];
pub(crate) const ATAN_Q: [f64; 5] = [
    2.485_846_490_142_306_3e1,
    1.650_270_098_316_988_6e2,
    4.328_810_604_912_903e2,
    4.853_903_996_359_137e2,
    1.945_506_571_482_614e2,
];
pub(crate) const T3P8: f64 = 2.414_213_562_373_095; // tan(3π/8)
pub(crate) const MOREBITS: f64 = 6.123_233_995_736_766e-17;

/// atan2(y, x) ∈ (−π, π], Cephes' rational approximation of atan (relative error ≈ 1e-16),
/// inlined; agrees with `f64::atan2` to a few ulp.
///
/// NOTE: libm's `atan2` was a fifth of the whole membrane step in profiles. Here the reduced
/// argument of atan(|y/x|) comes from |y| and |x| in one division (|y|/|x|, (|y| − |x|) /
/// (|y| + |x|) or −|x|/|y|), and the rational function takes one more: two divisions, the
/// slowest instructions of the hinge kernel.
#[inline]
pub fn fast_atan2(y: f64, x: f64) -> f64 {
    let (p, q) = (ATAN_P, ATAN_Q);
    let (ay, ax) = (y.abs(), x.abs());
    let (num, den, base, extra) = if ay > T3P8 * ax {
        (-ax, ay, PI / 2.0, MOREBITS)
    } else if ay <= 0.66 * ax {
        (ay, ax, 0.0, 0.0)
    } else {
        (ay - ax, ay + ax, PI / 4.0, 0.5 * MOREBITS)
    };
    let t = num / den;
    let z = t * t;
    let pz = z
        .mul_add(p[0], p[1])
        .mul_add(z, p[2])
        .mul_add(z, p[3])
        .mul_add(z, p[4]);
    let qz = (z + q[0])
        .mul_add(z, q[1])
        .mul_add(z, q[2])
        .mul_add(z, q[3])
        .mul_add(z, q[4]);
    let r = base + (t.mul_add(z * pz / qz, t) + extra); // atan(|y| / |x|)
    if x > 0.0 {
        if y >= 0.0 { r } else { -r }
    } else if x < 0.0 {
        if y >= 0.0 { PI - r } else { r - PI }
    } else if y > 0.0 {
        PI / 2.0
    } else if y < 0.0 {
        -PI / 2.0
    } else if x.is_nan() || y.is_nan() {
        f64::NAN
    } else {
        0.0
    }
}

/// Dihedral angle θ ∈ [0, 2π) of the hinge with edge `a b`, triangle `(a, b, c)` and
/// triangle `(b, a, d)`, in the ESPResSo convention (π flat, < π convex, > π concave).
#[inline]
pub fn dihedral_angle(a: &Vec3, b: &Vec3, c: &Vec3, d: &Vec3) -> f64 {
    let n1 = double_area_vector(a, b, c);
    let n2 = double_area_vector(b, a, d);
    let e = b - a;
    angle_from_normals(&n1, &n2, &e, norm(&e))
}

#[inline]
fn angle_from_normals(n1: &Vec3, n2: &Vec3, e: &Vec3, len: f64) -> f64 {
    // Signed bend ψ of n2 from n1 about the edge; positive when the hinge folds outward
    // (convex). atan2 takes |n1||n2| sin ψ and |n1||n2| cos ψ both scaled by |e|, which
    // spares a division.
    let sin_term = dot(&cross(n1, n2), e);
    let cos_term = dot(n1, n2) * len;
    let theta = PI - fast_atan2(sin_term, cos_term); // in [0, 2π]
    if theta >= TAU { theta - TAU } else { theta }
}

/// Gradient of the dihedral angle θ of [`dihedral_angle`] with respect to `a, b, c, d`.
///
/// Wings move along their triangle's unit normal, `∇_c θ = n̂₁ |ab| / (2 S₁)`,
/// `∇_d θ = n̂₂ |ab| / (2 S₂)`; the edge ends take the balancing share by the projection of
/// each wing on the edge, which makes the four gradients sum to zero and carry no torque.
#[inline]
pub fn dihedral_gradient(a: &Vec3, b: &Vec3, c: &Vec3, d: &Vec3) -> [Vec3; 4] {
    dihedral_angle_and_gradient(a, b, c, d).1
}

/// [`dihedral_angle`] and [`dihedral_gradient`] together, sharing the normals.
#[inline]
pub fn dihedral_angle_and_gradient(a: &Vec3, b: &Vec3, c: &Vec3, d: &Vec3) -> (f64, [Vec3; 4]) {
    let e = b - a;
    let e2 = norm_squared(&e);
    let len = e2.sqrt();
    let n1 = double_area_vector(a, b, c); // |n1| = 2 S1
    let n2 = double_area_vector(b, a, d);
    let theta = angle_from_normals(&n1, &n2, &e, len);
    // n̂ |e| / (2S) = n |e| / (2S)²; the three reciprocals (2S₁)⁻², (2S₂)⁻², |e|⁻² come from
    // one division.
    let (s1, s2) = (norm_squared(&n1), norm_squared(&n2));
    let r = 1.0 / (s1 * s2 * e2);
    let gc = n1 * (len * s2 * e2 * r);
    let gd = n2 * (len * s1 * e2 * r);
    let inv_e2 = s1 * s2 * r;
    let sc = dot(&(c - a), &e) * inv_e2;
    let sd = dot(&(d - a), &e) * inv_e2;
    let ga = -gc * (1.0 - sc) - gd * (1.0 - sd);
    let gb = -gc * sc - gd * sd;
    (theta, [ga, gb, gc, gd])
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn equilateral_quality_is_one_and_degenerate_is_zero() {
        let a = Vec3::new(0.0, 0.0, 0.0);
        let b = Vec3::new(1.0, 0.0, 0.0);
        let c = Vec3::new(0.5, 3f64.sqrt() / 2.0, 0.0);
        assert_relative_eq!(quality(&a, &b, &c), 1.0, epsilon = 1e-14);
        assert_eq!(quality(&a, &b, &Vec3::new(2.0, 0.0, 0.0)), 0.0);
        assert_eq!(quality(&a, &a, &a), 0.0);
    }

    #[test]
    fn flat_hinge_is_pi_and_convexity_sets_the_side() {
        let a = Vec3::new(0.0, 0.0, 0.0);
        let b = Vec3::new(1.0, 0.0, 0.0);
        let c = Vec3::new(0.5, 1.0, 0.0);
        // (a,b,c) has normal +z; (b,a,d) is the other side of the edge.
        let d_flat = Vec3::new(0.5, -1.0, 0.0);
        assert_relative_eq!(dihedral_angle(&a, &b, &c, &d_flat), PI, epsilon = 1e-14);
        // Fold d down (away from the +z outside): a ridge, convex.
        let d_convex = Vec3::new(0.5, -1.0, -0.5);
        assert!(dihedral_angle(&a, &b, &c, &d_convex) < PI);
        let d_concave = Vec3::new(0.5, -1.0, 0.5);
        assert!(dihedral_angle(&a, &b, &c, &d_concave) > PI);
        // A right-angle ridge.
        let d_right = Vec3::new(0.5, 0.0, -1.0);
        assert_relative_eq!(
            dihedral_angle(&a, &b, &c, &d_right),
            PI / 2.0,
            epsilon = 1e-14
        );
    }

    #[test]
    fn wrap_angle_stays_in_half_open_interval() {
        for k in -20..=20 {
            let x = k as f64 * 0.37;
            let w = wrap_angle(x);
            assert!(w > -PI && w <= PI, "{x} -> {w}");
            assert_relative_eq!(((x - w) / TAU).round() * TAU, x - w, epsilon = 1e-12);
        }
        assert_relative_eq!(wrap_angle(1.9 * PI), -0.1 * PI, epsilon = 1e-12);
        assert_relative_eq!(wrap_angle(-PI), PI, epsilon = 1e-12);
    }

    #[test]
    fn fast_atan2_agrees_with_libm() {
        let mut worst: f64 = 0.0;
        let mut seed = 1u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..200_000 {
            let (y, x) = (
                next() * 10f64.powf(3.0 * next()),
                next() * 10f64.powf(3.0 * next()),
            );
            let (fast, libm) = (fast_atan2(y, x), y.atan2(x));
            worst = worst.max((fast - libm).abs() / libm.abs().max(1e-300));
        }
        assert!(worst < 1e-15, "worst relative error {worst:e}");
        for (y, x) in [
            (0.0, 1.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (0.0, -1.0),
            (1e-300, -1.0),
            (-1e-300, -1.0),
            (1.0, 1.0),
        ] {
            assert!(
                (fast_atan2(y, x) - f64::atan2(y, x)).abs() <= 4.0 * f64::EPSILON,
                "atan2({y}, {x})"
            );
        }
        assert!(fast_atan2(f64::NAN, 1.0).is_nan());
    }

    #[test]
    fn fused_angle_and_gradient_agree_with_the_separate_ones() {
        let p = [
            Vec3::new(0.1, -0.2, 0.05),
            Vec3::new(1.2, 0.1, -0.1),
            Vec3::new(0.4, 1.1, 0.3),
            Vec3::new(0.6, -0.9, -0.4),
        ];
        let (theta, g) = dihedral_angle_and_gradient(&p[0], &p[1], &p[2], &p[3]);
        assert_eq!(theta, dihedral_angle(&p[0], &p[1], &p[2], &p[3]));
        assert_eq!(g, dihedral_gradient(&p[0], &p[1], &p[2], &p[3]));
    }

    #[test]
    fn dihedral_gradient_matches_finite_differences() {
        let p = [
            Vec3::new(0.1, -0.2, 0.05),
            Vec3::new(1.2, 0.1, -0.1),
            Vec3::new(0.4, 1.1, 0.3),
            Vec3::new(0.6, -0.9, -0.4),
        ];
        let g = dihedral_gradient(&p[0], &p[1], &p[2], &p[3]);
        let h = 1e-6;
        for v in 0..4 {
            for k in 0..3 {
                let mut plus = p;
                let mut minus = p;
                plus[v][k] += h;
                minus[v][k] -= h;
                let fd = (dihedral_angle(&plus[0], &plus[1], &plus[2], &plus[3])
                    - dihedral_angle(&minus[0], &minus[1], &minus[2], &minus[3]))
                    / (2.0 * h);
                assert_relative_eq!(g[v][k], fd, epsilon = 1e-7, max_relative = 1e-6);
            }
        }
    }
}
