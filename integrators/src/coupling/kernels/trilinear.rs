//! The trilinear kernel: 8 nodes, weights linear in each direction.
//!
//! With $s_a = x_a / a - \tfrac12$ (position in node units, nodes at cell centres),
//! $i_a = \lfloor s_a \rfloor$ and $t_a = s_a - i_a \in [0, 1)$, the point touches nodes
//! $i_a$ and $i_a + 1$ (wrapped periodically) along each axis with weights $1 - t_a$ and $t_a$:
//! $$ v(x) = \sum_{\text{8 nodes}} (1-t_x|t_x)(1-t_y|t_y)(1-t_z|t_z)\, v_n . $$
//! Interpolation multiplies the three weights; a weight of exactly zero skips its node.
//! Spreading splits the force axis by axis, $z$ then $y$ then $x$, each split
//! $v \to (v - b, b)$ or $(a, v - a)$ with the larger part the rounded product (Sterbenz's
//! lemma makes the remainder exact), so the 8 parts of each component sum to the force exactly.
//! Units: positions and `spacing` in the same length unit; values and forces in any unit.
//!
//! ```
//! use oif_integrators::coupling::kernels::{Kernel, Trilinear};
//! use oif_core::Vec3;
//! // a point a quarter of the way from node (1,1,1) to node (2,1,1), spacing 1
//! let st = Trilinear::stencil(&Vec3::new(1.75, 1.5, 1.5), 1.0, [4, 4, 4]);
//! // the field v = (i, 0, 0) interpolates to 1.25
//! let v = Trilinear::interpolate(&st, |i, _, _| [i as f64, 0.0, 0.0]);
//! assert_eq!(v[0], 1.25);
//! // a unit force goes 3/4 to node 1 and 1/4 to node 2
//! let mut parts = Vec::new();
//! Trilinear::spread(&st, [1.0, 0.0, 0.0], |i, _, _, f| parts.push((i, f[0])));
//! assert_eq!(parts, vec![(1, 0.75), (2, 0.25)]);
//! ```

use oif_core::Vec3;

use super::Kernel;
use super::separable::{self, Kernel1d};

/// The trilinear (cloud-in-cell) kernel.
#[derive(Debug, Clone, Copy, Default)]
pub struct Trilinear;

/// $\varphi_2(r) = \max(0, 1 - |r|)$: the 1-D factor of the weights, for tests that check
/// the 1-D conditions of every kernel alike (the stencil above does not call it).
impl Kernel1d for Trilinear {
    const WIDTH: usize = 2;

    #[inline]
    fn phi(r: f64) -> f64 {
        (1.0 - r.abs()).max(0.0)
    }
}

/// Per axis, the two nodes and their weights, each as `(node, weight, other weight)`: the
/// lower node with $(1 - t, t)$, the upper with $(t, 1 - t)$.
pub type Stencil = [[(usize, f64, f64); 2]; 3];

impl Kernel for Trilinear {
    type Stencil = Stencil;
    const WIDTH: usize = 2;
    const TRILINEAR: bool = true;

    #[inline]
    fn stencil(x: &Vec3, spacing: f64, grid: [usize; 3]) -> Stencil {
        std::array::from_fn(|a| {
            let (i0, i1, t) = axis(x[a], spacing, grid[a]);
            [(i0, 1.0 - t, t), (i1, t, 1.0 - t)]
        })
    }

    #[inline]
    fn interpolate(st: &Stencil, value: impl FnMut(usize, usize, usize) -> [f64; 3]) -> [f64; 3] {
        // The product sum of the separable kernels, on the lower and upper node of each axis
        // with their weights (1 − t, t): the same operations in the same order.
        let product = separable::Stencil {
            nodes: [0, 1, 2].map(|a| st[a].map(|n| n.0)),
            weights: [0, 1, 2].map(|a| st[a].map(|n| n.1)),
        };
        separable::interpolate(&product, value)
    }

    #[inline]
    fn spread(st: &Stencil, f: [f64; 3], mut add: impl FnMut(usize, usize, usize, [f64; 3])) {
        spread_corners([st[0][1].1, st[1][1].1, st[2][1].1], f, |c, fc| {
            add(st[0][c & 1].0, st[1][(c >> 1) & 1].0, st[2][c >> 2].0, fc)
        });
    }
}

/// [`Trilinear::interpolate`] over the 8 corners of a stencil of fractions `t` (x, y, z),
/// corner `c = i + 2j + 4k` with `i, j, k` 0 for the lower and 1 for the upper node of its
/// axis: the same weights, sum and order, the same bits, with `value(c)` the corner's value.
/// For callers that keep their own per-corner tables (the friction exchange's slots).
#[inline(always)]
pub(crate) fn interpolate_corners(
    t: [f64; 3],
    mut value: impl FnMut(usize) -> [f64; 3],
) -> [f64; 3] {
    let w = |a: usize, upper: usize| if upper == 0 { 1.0 - t[a] } else { t[a] };
    let mut u = [0.0; 3];
    for c in 0..8 {
        let w = w(0, c & 1) * w(1, (c >> 1) & 1) * w(2, c >> 2);
        if w == 0.0 {
            continue;
        }
        let v = value(c);
        for a in 0..3 {
            u[a] += w * v[a];
        }
    }
    u
}

/// [`Trilinear::spread`] over the 8 corners (numbered as in [`interpolate_corners`]) of a
/// stencil of fractions `t`: `add(c, part)` for each corner whose part is not zero, in
/// [`Trilinear::spread`]'s order, with its parts.
#[inline(always)]
pub(crate) fn spread_corners(t: [f64; 3], f: [f64; 3], mut add: impl FnMut(usize, [f64; 3])) {
    // NOTE: one call per node with the three components, each split exactly as alone
    // (component by component the additions into a node are the same, in the same order, so
    // the field has the bits of one call per node and component, for a third of the calls);
    // a node whose three parts are all zero is skipped.
    let (z0, z1) = split3(f, t[2]);
    for (k, fz) in [(0, z0), (4, z1)] {
        let (y0, y1) = split3(fz, t[1]);
        for (j, fy) in [(0, y0), (2, y1)] {
            let (x0, x1) = split3(fy, t[0]);
            for (i, fx) in [(0, x0), (1, x1)] {
                // NOTE: component by component: the array comparison was a loop
                if fx[0] != 0.0 || fx[1] != 0.0 || fx[2] != 0.0 {
                    add(i + j + k, fx);
                }
            }
        }
    }
}

/// Along one axis of `n` nodes spaced `spacing` apart, the lower and upper node a point at `x`
/// touches (wrapped) and its fraction `t` of the way from the lower to the upper: the lower
/// node's weight is `1 - t`, the upper's `t`. [`Trilinear::stencil`] is this per axis.
#[inline(always)]
pub(crate) fn axis(x: f64, spacing: f64, n: usize) -> (usize, usize, f64) {
    let (_, i0, i1, t) = axis_scaled(scaled(x, spacing), n);
    (i0, i1, t)
}

/// The coordinate `x` in node spacings from the first node's centre, `s = x / spacing - 1/2`:
/// what [`axis_scaled`] takes.
#[inline(always)]
pub(crate) fn scaled(x: f64, spacing: f64) -> f64 {
    x / spacing - 0.5
}

/// [`axis`] of the [`scaled`] coordinate `s`, with the floor of `s` it wraps: a point whose
/// `s` is strictly between that floor and the next integer has the same nodes and the
/// fraction `s - floor` (the friction exchange's slots test this).
#[inline(always)]
pub(crate) fn axis_scaled(s: f64, n: usize) -> (f64, usize, usize, f64) {
    let fl = floor(s);
    let t = s - fl;
    let i0 = wrap(fl as i64, n);
    let i1 = if i0 + 1 == n { 0 } else { i0 + 1 };
    (fl, i0, i1, t)
}

/// `s.floor()` without the library call that baseline x86-64 (no SSE4.1 rounding) makes:
/// truncation, one down for a negative non-integer; `f64::floor` itself beyond 2⁵², where
/// every value is an integer, and for NaN and infinities. The same value for every input.
#[inline]
pub(crate) fn floor(s: f64) -> f64 {
    if s.abs() < 4_503_599_627_370_496.0 {
        let t = (s as i64) as f64;
        if t > s {
            t - 1.0
        } else if s == 0.0 {
            s // keeps the sign of −0
        } else {
            t
        }
    } else {
        s.floor()
    }
}

/// `v.rem_euclid(n)`, without the division when `v` is already in `0..n` or one period below.
#[inline]
pub(crate) fn wrap(v: i64, n: usize) -> usize {
    let n = n as i64;
    if (0..n).contains(&v) {
        v as usize
    } else if (-n..0).contains(&v) {
        (v + n) as usize
    } else {
        v.rem_euclid(n) as usize
    }
}

/// Splits each component of `v` into parts with weights (1 - t, t) whose sum is exactly that
/// component: the larger part is the rounded product, the smaller the exact remainder
/// (Sterbenz's lemma). [`split`] of each component, with one test of `t` for the three.
#[inline]
fn split3(v: [f64; 3], t: f64) -> ([f64; 3], [f64; 3]) {
    if t <= 0.5 {
        let a = v.map(|v| v * (1.0 - t));
        (a, [v[0] - a[0], v[1] - a[1], v[2] - a[2]])
    } else {
        let b = v.map(|v| v * t);
        ([v[0] - b[0], v[1] - b[1], v[2] - b[2]], b)
    }
}

/// [`split3`] of one value: the reference the tests hold the spread to.
#[cfg(test)]
fn split(v: f64, t: f64) -> (f64, f64) {
    if t <= 0.5 {
        let a = v * (1.0 - t);
        (a, v - a)
    } else {
        let b = v * t;
        (v - b, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_call_per_node_gives_the_bits_of_one_call_per_node_and_component() {
        use std::collections::BTreeMap;
        // The former spreading, component after component, as the reference.
        let per_component = |st: &Stencil, f: [f64; 3], field: &mut BTreeMap<_, [f64; 3]>| {
            let (tx, ty, tz) = (st[0][1].1, st[1][1].1, st[2][1].1);
            for (a, &fa) in f.iter().enumerate() {
                let (z0, z1) = split(fa, tz);
                for (k, fz) in [(st[2][0].0, z0), (st[2][1].0, z1)] {
                    let (y0, y1) = split(fz, ty);
                    for (j, fy) in [(st[1][0].0, y0), (st[1][1].0, y1)] {
                        let (x0, x1) = split(fy, tx);
                        for (i, fx) in [(st[0][0].0, x0), (st[0][1].0, x1)] {
                            if fx != 0.0 {
                                field.entry((i, j, k)).or_insert([0.0; 3])[a] += fx;
                            }
                        }
                    }
                }
            }
        };
        let (mut old, mut new) = (BTreeMap::new(), BTreeMap::new());
        for p in 0..500 {
            let q = p as f64;
            let x = Vec3::new((q * 0.618).fract() * 6.0, (q * 0.414).fract() * 6.0, 2.5);
            // some forces along one axis only, and some exactly on a node (t = 0)
            let f = match p % 3 {
                0 => [1.0 + q * 1e-3, -0.3, 0.7 * q.sin()],
                1 => [0.0, 2.0 - q * 1e-3, 0.0],
                _ => [q.cos(), 1e-300, -q * 1e-5],
            };
            let x = if p % 7 == 0 {
                Vec3::new(1.5, 2.5, 3.5)
            } else {
                x
            };
            let st = Trilinear::stencil(&x, 1.0, [6, 6, 6]);
            per_component(&st, f, &mut old);
            Trilinear::spread(&st, f, |i, j, k, v| {
                let e = new.entry((i, j, k)).or_insert([0.0; 3]);
                for a in 0..3 {
                    e[a] += v[a];
                }
            });
        }
        assert_eq!(old.len(), new.len());
        for (n, v) in &old {
            let w = new[n];
            for a in 0..3 {
                assert_eq!(v[a].to_bits(), w[a].to_bits(), "node {n:?}");
            }
        }
    }

    #[test]
    fn floor_and_wrap_are_the_library_ones() {
        for x in coordinates() {
            assert_eq!(floor(x).to_bits(), x.floor().to_bits(), "{x:e}");
        }
        for n in [1usize, 2, 7, 22] {
            for v in -100i64..100 {
                assert_eq!(wrap(v, n), v.rem_euclid(n as i64) as usize, "{v} {n}");
            }
            assert_eq!(wrap(i64::MIN, n), i64::MIN.rem_euclid(n as i64) as usize);
        }
    }

    #[test]
    fn split_parts_sum_exactly() {
        for k in 0..1000 {
            let t = (k as f64 * 0.618034).fract();
            let v = 1.0 + k as f64 * 0.37;
            let (a, b) = split(v, t);
            assert_eq!(a + b, v);
        }
    }

    /// Coordinates of many kinds: inside cells, on nodes, ±0, tiny, near and beyond 2⁵² (where
    /// every value is an integer), huge, and not finite.
    fn coordinates() -> Vec<f64> {
        let mut xs = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            -1e-300,
            1e-300,
            3.0 - 1e-15,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            -4_503_599_627_370_497.0,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
        ];
        xs.extend((0..2000).map(|k| (k as f64 - 1000.0) * 0.0137 + (k as f64 * 0.618).fract()));
        xs
    }

    #[test]
    fn interpolate_corners_is_the_kernels_interpolation() {
        // corner c = i + 2j + 4k reads the value of node (i, j, k) of the stencil
        let value = |i: usize, j: usize, k: usize| {
            let q = (i + 7 * j + 49 * k) as f64;
            [q.sin(), 1.0 + q * 1e-3, -q.cos() * 1e-7]
        };
        let xs = coordinates();
        for (p, &x) in xs.iter().enumerate() {
            let x = Vec3::new(x, xs[(p * 7 + 3) % xs.len()], xs[(p * 13 + 5) % xs.len()]);
            let st = Trilinear::stencil(&x, 0.7, [5, 6, 1]);
            let t = [st[0][1].1, st[1][1].1, st[2][1].1];
            let corners = interpolate_corners(t, |c| {
                value(st[0][c & 1].0, st[1][(c >> 1) & 1].0, st[2][c >> 2].0)
            });
            let kernel = Trilinear::interpolate(&st, value);
            assert_eq!(corners.map(f64::to_bits), kernel.map(f64::to_bits), "{x:?}");
        }
    }

    #[test]
    fn a_coordinate_strictly_inside_its_floors_cell_has_the_fraction_s_minus_floor() {
        // the friction exchange keeps a point's slots while its scaled coordinate is strictly
        // between the floor of an earlier call and the next integer, and takes `s - floor` as
        // its fraction: that is `axis_scaled`'s own fraction and nodes
        let xs = coordinates();
        for &earlier in &xs {
            let (fl, i0, i1, _) = axis_scaled(earlier, 7);
            for &s in &xs {
                if s > fl && s < fl + 1.0 {
                    let (f, j0, j1, t) = axis_scaled(s, 7);
                    assert_eq!((j0, j1), (i0, i1), "{earlier:e} then {s:e}");
                    assert_eq!(f, fl);
                    assert_eq!(t.to_bits(), (s - fl).to_bits(), "{earlier:e} then {s:e}");
                }
            }
        }
        assert_eq!(axis(2.3, 0.5, 7), {
            let (_, i0, i1, t) = axis_scaled(scaled(2.3, 0.5), 7);
            (i0, i1, t)
        });
    }

    #[test]
    fn the_weights_sum_to_one_and_wrap_periodically() {
        let st = Trilinear::stencil(&Vec3::new(-0.2, 3.9, 2.0), 1.0, [4, 4, 4]);
        assert_eq!(st[0][0].0, 3);
        assert_eq!(st[0][1].0, 0);
        assert_eq!(st[1][0].0, 3);
        assert_eq!(st[1][1].0, 0);
        let one = Trilinear::interpolate(&st, |_, _, _| [1.0; 3]);
        for v in one {
            assert!((v - 1.0).abs() < 1e-15);
        }
    }
}
