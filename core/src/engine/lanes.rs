//! Four elements at a time: lane-wise `f64` arithmetic that LLVM turns into SIMD.
//!
//! A force kernel loads the corners of [`LANES`] elements into structure-of-arrays vectors
//! ([`F4`], [`V4`]), computes all four in lock-step and stores them back per element. Every
//! operation is lane-wise and in the same order as the scalar `Vec3` code it replaces; `dot`
//! and `cross` use fused multiply-adds, as their scalar twins [`crate::geometry::dot`] and
//! [`crate::geometry::cross`] do, so a lane kernel gives the same bits as the scalar formula.
//! Branches become [`F4::select`].
//!
//! NOTE: there is no cross-lane operation, so which lane an element lands in (and hence the
//! thread count or chunking) cannot change its result.

use crate::Vec3;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// `[f(0), f(1), f(2), f(3)]`.
///
/// NOTE: written out rather than `std::array::from_fn` or `map`, whose generic helpers are
/// not always inlined into the AVX2 variant of a kernel (then they run as calls, per lane).
#[inline(always)]
pub fn each<T, F: FnMut(usize) -> T>(mut f: F) -> [T; LANES] {
    [f(0), f(1), f(2), f(3)]
}

/// Elements per lane group.
pub const LANES: usize = 4;

/// `f64`s one lane group of `K`-corner elements fills in a lane-layout buffer: per corner, the
/// x, y and z components of the [`LANES`] elements.
pub const fn group_len(k: usize) -> usize {
    3 * LANES * k
}

/// Length of the lane-layout buffer of `n` elements of `K` corners (whole groups).
pub const fn buffer_len<const K: usize>(n: usize) -> usize {
    n.div_ceil(LANES) * group_len(K)
}

/// Offset of the x component of slot `element * K + corner` in a lane-layout buffer; y and
/// z follow at `+ LANES` and `+ 2 LANES`.
pub const fn lane_offset<const K: usize>(slot: usize) -> usize {
    let (element, corner) = (slot / K, slot % K);
    (element / LANES) * group_len(K) + corner * 3 * LANES + element % LANES
}

/// Lane-ordered element corners: entry `g` holds, for each corner `k`, the nodes of elements
/// `LANES g .. LANES g + LANES`, one per lane; the last group repeats the last element in its
/// unused lanes.
pub fn index_table<const K: usize>(elements: &[[usize; K]]) -> Vec<[[u32; LANES]; K]> {
    let n = elements.len();
    (0..n.div_ceil(LANES))
        .map(|g| {
            let mut entry = [[0u32; LANES]; K];
            for (k, corner) in entry.iter_mut().enumerate() {
                for (l, node) in corner.iter_mut().enumerate() {
                    *node = elements[(LANES * g + l).min(n - 1)][k] as u32;
                }
            }
            entry
        })
        .collect()
}

/// `values[LANES g + l]` in lane `l`; past the end of `values`, its last value.
#[inline(always)]
pub fn load(values: &[f64], g: usize) -> F4 {
    match values.get(LANES * g..LANES * g + LANES) {
        Some(&[a, b, c, d]) => F4([a, b, c, d]),
        _ => load_tail(values, g),
    }
}

/// [`load`] of the last, partial lane group.
///
/// NOTE: out of line and cold, so that the common case stays one vector load: inlined, LLVM
/// merges both cases into four clamped scalar loads.
#[cold]
#[inline(never)]
fn load_tail(values: &[f64], g: usize) -> F4 {
    F4(each(|l| values[(LANES * g + l).min(values.len() - 1)]))
}

/// Four `f64`, one per element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct F4(pub [f64; LANES]);

/// A lane mask: all bits set where a comparison held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct M4(pub [u64; LANES]);

/// Four 3-vectors in structure-of-arrays form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V4 {
    /// x components.
    pub x: F4,
    /// y components.
    pub y: F4,
    /// z components.
    pub z: F4,
}

macro_rules! lanewise {
    ($trait:ident, $f:ident, $op:tt) => {
        impl $trait for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4(each(|l| self.0[l] $op o.0[l]))
            }
        }
        impl $trait<f64> for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: f64) -> F4 {
                F4(each(|l| self.0[l] $op o))
            }
        }
        impl $trait<F4> for f64 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4(each(|l| self $op o.0[l]))
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        F4(each(|l| -self.0[l]))
    }
}

#[inline(always)]
fn mask(b: bool) -> u64 {
    0u64.wrapping_sub(b as u64)
}

impl F4 {
    /// The same value in every lane.
    #[inline(always)]
    pub fn splat(v: f64) -> F4 {
        F4([v; LANES])
    }
    /// `self · a + b` per lane, rounded once.
    #[inline(always)]
    pub fn mul_add(self, a: F4, b: F4) -> F4 {
        F4(each(|l| self.0[l].mul_add(a.0[l], b.0[l])))
    }
    /// Lane-wise √.
    #[inline(always)]
    pub fn sqrt(self) -> F4 {
        F4(each(|l| self.0[l].sqrt()))
    }
    /// Lane-wise |·|.
    #[inline(always)]
    pub fn abs(self) -> F4 {
        F4(each(|l| self.0[l].abs()))
    }
    /// `self < o` per lane.
    #[inline(always)]
    pub fn lt(self, o: F4) -> M4 {
        M4(each(|l| mask(self.0[l] < o.0[l])))
    }
    /// `self <= o` per lane.
    #[inline(always)]
    pub fn le(self, o: F4) -> M4 {
        M4(each(|l| mask(self.0[l] <= o.0[l])))
    }
    /// `self > o` per lane.
    #[inline(always)]
    pub fn gt(self, o: F4) -> M4 {
        o.lt(self)
    }
    /// `self >= o` per lane.
    #[inline(always)]
    pub fn ge(self, o: F4) -> M4 {
        o.le(self)
    }
    /// `self == o` per lane.
    #[inline(always)]
    pub fn eq(self, o: F4) -> M4 {
        M4(each(|l| mask(self.0[l] == o.0[l])))
    }
    /// `if m { a } else { b }` per lane.
    #[inline(always)]
    pub fn select(m: M4, a: F4, b: F4) -> F4 {
        F4(each(|l| {
            f64::from_bits((m.0[l] & a.0[l].to_bits()) | (!m.0[l] & b.0[l].to_bits()))
        }))
    }
    /// `values[idx[l]]` per lane.
    #[inline(always)]
    pub fn gather(values: &[f64], idx: [usize; LANES]) -> F4 {
        F4(each(|l| values[idx[l]]))
    }
}

impl M4 {
    /// Lanes where both hold.
    #[inline(always)]
    pub fn and(self, o: M4) -> M4 {
        M4(each(|l| self.0[l] & o.0[l]))
    }
    /// Lanes where either holds.
    #[inline(always)]
    pub fn or(self, o: M4) -> M4 {
        M4(each(|l| self.0[l] | o.0[l]))
    }
    /// Whether every lane holds.
    #[inline(always)]
    pub fn all(self) -> bool {
        self.0.iter().fold(!0u64, |a, &m| a & m) == !0u64
    }
}

impl V4 {
    /// Zero in every lane.
    pub const ZERO: V4 = V4 {
        x: F4([0.0; LANES]),
        y: F4([0.0; LANES]),
        z: F4([0.0; LANES]),
    };
    /// `positions[idx[l]]` per lane.
    #[inline(always)]
    pub fn gather(positions: &[Vec3], idx: [usize; LANES]) -> V4 {
        let p: [Vec3; LANES] = each(|l| positions[idx[l]]);
        V4 {
            x: F4(each(|l| p[l].x)),
            y: F4(each(|l| p[l].y)),
            z: F4(each(|l| p[l].z)),
        }
    }
    /// `positions[idx[l]]` per lane, from a lane index table ([`index_table`]).
    #[inline(always)]
    pub fn gather_u32(positions: &[Vec3], idx: [u32; LANES]) -> V4 {
        V4::gather(positions, each(|l| idx[l] as usize))
    }
    /// Sets lane `l` to `v`.
    #[inline(always)]
    pub fn set_lane(&mut self, l: usize, v: Vec3) {
        self.x.0[l] = v.x;
        self.y.0[l] = v.y;
        self.z.0[l] = v.z;
    }
    /// Lane `l` as a `Vec3`.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> Vec3 {
        Vec3::new(self.x.0[l], self.y.0[l], self.z.0[l])
    }
    /// `(x x' + y y') + z z'`, as nalgebra's `dot`.
    #[inline(always)]
    pub fn dot(&self, o: &V4) -> F4 {
        self.x.mul_add(o.x, self.y.mul_add(o.y, self.z * o.z))
    }
    /// `|v|²`, as nalgebra's `norm_squared`.
    #[inline(always)]
    pub fn norm_squared(&self) -> F4 {
        self.dot(self)
    }
    /// `|v|`.
    #[inline(always)]
    pub fn norm(&self) -> F4 {
        self.norm_squared().sqrt()
    }
    /// The cross product, as nalgebra's `cross`.
    #[inline(always)]
    pub fn cross(&self, o: &V4) -> V4 {
        V4 {
            x: self.y.mul_add(o.z, -(self.z * o.y)),
            y: self.z.mul_add(o.x, -(self.x * o.z)),
            z: self.x.mul_add(o.y, -(self.y * o.x)),
        }
    }
}

impl std::ops::Not for M4 {
    type Output = M4;
    /// Lanes where `self` does not hold.
    #[inline(always)]
    fn not(self) -> M4 {
        M4(each(|l| !self.0[l]))
    }
}

impl Add for V4 {
    type Output = V4;
    #[inline(always)]
    fn add(self, o: V4) -> V4 {
        V4 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

impl Sub for V4 {
    type Output = V4;
    #[inline(always)]
    fn sub(self, o: V4) -> V4 {
        V4 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}

impl Neg for V4 {
    type Output = V4;
    #[inline(always)]
    fn neg(self) -> V4 {
        V4 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

impl Mul<F4> for V4 {
    type Output = V4;
    #[inline(always)]
    fn mul(self, s: F4) -> V4 {
        V4 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
}

impl Div<F4> for V4 {
    type Output = V4;
    #[inline(always)]
    fn div(self, s: F4) -> V4 {
        V4 {
            x: self.x / s,
            y: self.y / s,
            z: self.z / s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_ops_match_their_scalar_twins_bit_for_bit() {
        let p = [
            Vec3::new(0.1, -0.2, 0.3),
            Vec3::new(1.7, 0.4, -0.9),
            Vec3::new(-3.1, 2.2, 0.01),
            Vec3::new(1e-3, 5.0, -7.5),
        ];
        let q = [p[3], p[0], p[2] * 1.3, p[1]];
        let (a, b) = (V4::gather(&p, [0, 1, 2, 3]), V4::gather(&q, [0, 1, 2, 3]));
        use crate::geometry::{cross, dot, norm};
        for l in 0..LANES {
            assert_eq!(a.cross(&b).lane(l), cross(&p[l], &q[l]));
            assert_eq!(a.dot(&b).0[l], dot(&p[l], &q[l]));
            assert_eq!(a.norm().0[l], norm(&p[l]));
            // The fused forms agree with nalgebra's to round-off.
            assert!((a.dot(&b).0[l] - p[l].dot(&q[l])).abs() <= 1e-15 * p[l].norm() * q[l].norm());
        }
        let m = a.x.lt(b.x);
        let s = F4::select(m, a.x, b.x);
        for l in 0..LANES {
            assert_eq!(s.0[l], p[l].x.min(q[l].x));
        }
        assert!(a.x.eq(a.x).all() && !m.all());
    }
}
