//! The `_x4` twins of the scalar geometry of [`crate::geometry`]: the same formulas on four
//! elements at once ([`super::lanes`]), lane by lane with the scalar functions' bits.

use super::lanes::{self, F4, V4};
use crate::geometry::{ATAN_P, ATAN_Q, MOREBITS, T3P8, wrap_angle};
use std::f64::consts::{PI, TAU};

/// [`crate::geometry::fast_atan2`] on four lanes, branch-free, with the scalar function's bits in each lane
/// (including its values on the axes, at the origin and for NaN).
#[inline(always)]
pub fn fast_atan2_x4(y: F4, x: F4) -> F4 {
    let (p, q) = (ATAN_P, ATAN_Q);
    let zero = F4::splat(0.0);
    let (ay, ax) = (y.abs(), x.abs());
    let big = ay.gt(ax * T3P8);
    let small = (!big).and(ay.le(ax * 0.66));
    let num = F4::select(big, -ax, F4::select(small, ay, ay - ax));
    let den = F4::select(big, ay, F4::select(small, ax, ay + ax));
    let base = F4::select(
        big,
        F4::splat(PI / 2.0),
        F4::select(small, zero, F4::splat(PI / 4.0)),
    );
    let extra = F4::select(
        big,
        F4::splat(MOREBITS),
        F4::select(small, zero, F4::splat(0.5 * MOREBITS)),
    );
    let t = num / den;
    let z = t * t;
    let c = F4::splat;
    let pz = z
        .mul_add(c(p[0]), c(p[1]))
        .mul_add(z, c(p[2]))
        .mul_add(z, c(p[3]))
        .mul_add(z, c(p[4]));
    let qz = (z + q[0])
        .mul_add(z, c(q[1]))
        .mul_add(z, c(q[2]))
        .mul_add(z, c(q[3]))
        .mul_add(z, c(q[4]));
    let r = base + (t.mul_add(z * pz / qz, t) + extra);
    let up = y.ge(zero);
    let on_axis = F4::select(
        y.gt(zero),
        F4::splat(PI / 2.0),
        F4::select(
            y.lt(zero),
            F4::splat(-PI / 2.0),
            F4::select(x.eq(zero).and(y.eq(zero)), zero, r),
        ),
    );
    let right = F4::select(up, r, -r);
    let left = F4::select(up, PI - r, r - PI);
    F4::select(x.gt(zero), right, F4::select(x.lt(zero), left, on_axis))
}

/// [`wrap_angle`] on four lanes (the rare lane with |δ| ≥ 2π or NaN takes the scalar path).
#[inline(always)]
pub fn wrap_angle_x4(delta: F4) -> F4 {
    let tau = F4::splat(TAU);
    if !delta.abs().lt(tau).all() {
        return F4(lanes::each(|l| wrap_angle(delta.0[l])));
    }
    F4::select(
        delta.gt(F4::splat(PI)),
        delta - tau,
        F4::select(delta.le(F4::splat(-PI)), delta + tau, delta),
    )
}

/// [`crate::geometry::dihedral_angle_and_gradient`] for four hinges at once, lane by lane with the same bits.
#[inline(always)]
pub fn dihedral_angle_and_gradient_x4(a: &V4, b: &V4, c: &V4, d: &V4) -> (F4, [V4; 4]) {
    let e = *b - *a;
    let e2 = e.norm_squared();
    let len = e2.sqrt();
    let ca = *c - *a;
    let n1 = e.cross(&ca);
    let n2 = (*a - *b).cross(&(*d - *b));
    let theta = PI - fast_atan2_x4(n1.cross(&n2).dot(&e), n1.dot(&n2) * len);
    let theta = F4::select(theta.ge(F4::splat(TAU)), theta - TAU, theta);
    let (s1, s2) = (n1.norm_squared(), n2.norm_squared());
    let r = 1.0 / (s1 * s2 * e2);
    let gc = n1 * (len * s2 * e2 * r);
    let gd = n2 * (len * s1 * e2 * r);
    let inv_e2 = s1 * s2 * r;
    let sc = ca.dot(&e) * inv_e2;
    let sd = (*d - *a).dot(&e) * inv_e2;
    let ga = -gc * (1.0 - sc) - gd * (1.0 - sd);
    let gb = -gc * sc - gd * sd;
    (theta, [ga, gb, gc, gd])
}
