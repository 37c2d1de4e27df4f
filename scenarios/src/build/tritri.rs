//! Triangle–triangle intersection and distance, the exact overlap test of the seeding
//! (`crate::seeding`).
//!
//! - [`intersect`]: whether two closed triangles share a point (Möller 1997, "A fast
//!   triangle–triangle intersection test": each triangle's vertices against the other's
//!   plane, then the two intervals the triangles cut from the planes' common line), with the
//!   coplanar case, and degenerate (zero-area) triangles treated as their longest edge.
//! - [`distance`]: the smallest distance between two triangles: 0 when they intersect, else
//!   the smallest of the 6 vertex–triangle and the 9 edge–edge distances. For two disjoint
//!   triangles that is exact: among the closest pairs of points there is one with a corner at
//!   one end or an edge point at both (when one point lies inside its triangle, the segment
//!   joining the pair is normal to that triangle, and the pair can slide along it, parallel
//!   to the other triangle's edge or face the other point lies on, at the same distance, until
//!   one point reaches a corner or both an edge).
//!
//! NOTE: the epsilon policy. Every decision is taken on lengths relative to the first vertex
//! of `a` (so a translation of the pair by whole binary numbers changes no decision), and
//! lengths within `tol` = [`REL_TOL`] × (the largest coordinate offset of the six vertices
//! from that vertex) count as zero: a vertex within `tol` of the other triangle's plane lies
//! on it, two intervals on the common line that miss by at most `tol` overlap, a triangle
//! whose height is at most `tol` is its longest edge (every point of it lies within its
//! height of that edge, since the foot of the height falls on the longest edge). Each of these
//! moves the answer towards "intersect": the test never misses a pair that shares a point,
//! and may call a pair that is at most a few `tol` apart intersecting. For the seeding that
//! means refusing a candidate that touches another cell to within 10⁻¹⁰ of the cells' size,
//! which is what a `gap` of 0 should do anyway. Touching pairs (a common vertex, a vertex on
//! an edge or a face, a common edge, coplanar overlap) intersect.
//! `tests/tests/seeding_overlap.rs` checks [`intersect`] against an exact integer
//! segment–triangle reference on random triangles of small integer coordinates (which make
//! the touching, coplanar and degenerate cases frequent and exact).

use oif_core::Vec3;

/// Lengths up to this fraction of a pair's extent count as zero ([module docs](self)).
pub const REL_TOL: f64 = 1e-10;

/// A triangle by its three corners.
pub type Tri = [Vec3; 3];

/// What a triangle is once its tolerance is known: a triangle, or (its height within the
/// tolerance) the segment of its longest edge (a point when all three corners coincide).
enum Shape {
    Tri(Tri, Vec3),
    Seg(Vec3, Vec3),
}

fn shape(t: &Tri, tol: f64) -> Shape {
    let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
    let edges = [(0, 1), (1, 2), (2, 0)];
    let (i, j) = edges
        .into_iter()
        .max_by(|a, b| {
            let la = (t[a.0] - t[a.1]).norm_squared();
            let lb = (t[b.0] - t[b.1]).norm_squared();
            la.total_cmp(&lb)
        })
        .unwrap_or((0, 1));
    let longest = (t[i] - t[j]).norm();
    // |n| = longest edge × height.
    let norm = n.norm();
    if norm <= tol * longest || norm == 0.0 {
        Shape::Seg(t[i], t[j])
    } else {
        Shape::Tri(*t, n / norm)
    }
}

/// The pair moved to the first vertex of `a`, and its tolerance.
fn local(a: &Tri, b: &Tri) -> (Tri, Tri, f64) {
    let o = a[0];
    let a = a.map(|p| p - o);
    let b = b.map(|p| p - o);
    let ext = a
        .iter()
        .chain(b.iter())
        .map(|p| p.amax())
        .fold(0.0, f64::max);
    (a, b, REL_TOL * ext)
}

/// Whether the closed triangles `a` and `b` share a point, within the tolerance of the
/// [module docs](self).
pub fn intersect(a: &Tri, b: &Tri) -> bool {
    let (a, b, tol) = local(a, b);
    if tol == 0.0 {
        return true; // all six corners coincide
    }
    match (shape(&a, tol), shape(&b, tol)) {
        (Shape::Tri(a, na), Shape::Tri(b, nb)) => tri_tri(&a, &na, &b, &nb, tol),
        (Shape::Seg(p, q), Shape::Tri(t, n)) | (Shape::Tri(t, n), Shape::Seg(p, q)) => {
            seg_tri(&p, &q, &t, &n, tol)
        }
        (Shape::Seg(p, q), Shape::Seg(r, s)) => segment_distance(&p, &q, &r, &s) <= tol,
    }
}

/// The signed distances of `t`'s corners from the plane through `o` with unit normal `n`,
/// those within `tol` set to zero; `None` when all are on one side (no intersection).
fn sides(t: &Tri, o: &Vec3, n: &Vec3, tol: f64) -> Option<[f64; 3]> {
    let d = t.map(|p| {
        let d = n.dot(&(p - o));
        if d.abs() <= tol { 0.0 } else { d }
    });
    let all = |f: fn(f64) -> bool| d.iter().all(|&x| f(x));
    if all(|x| x > 0.0) || all(|x| x < 0.0) {
        None
    } else {
        Some(d)
    }
}

/// The points of `t` on the other plane (corners on it, crossings of edges through it).
fn on_plane(t: &Tri, d: &[f64; 3]) -> impl Iterator<Item = Vec3> {
    let mut out = [None; 6];
    for i in 0..3 {
        let j = (i + 1) % 3;
        if d[i] == 0.0 {
            out[i] = Some(t[i]);
        }
        if d[i] * d[j] < 0.0 {
            out[3 + i] = Some(t[i] + (t[j] - t[i]) * (d[i] / (d[i] - d[j])));
        }
    }
    out.into_iter().flatten()
}

fn tri_tri(a: &Tri, na: &Vec3, b: &Tri, nb: &Vec3, tol: f64) -> bool {
    let Some(da) = sides(a, &b[0], nb, tol) else {
        return false;
    };
    let Some(db) = sides(b, &a[0], na, tol) else {
        return false;
    };
    let line = na.cross(nb);
    let coplanar = da.iter().all(|&x| x == 0.0) || db.iter().all(|&x| x == 0.0);
    // NOTE: planes closer than 1e-12 rad to parallel that still straddle by more than `tol`
    // cannot be (the corners' distances from the other plane would vary by less than `tol`
    // over the pair), so this is round-off; the coplanar test is the safe side.
    if coplanar || line.norm() < 1e-12 {
        return coplanar_tri_tri(a, b, 2.0 * tol);
    }
    let line = line.normalize();
    let interval = |t: &Tri, d: &[f64; 3]| {
        on_plane(t, d)
            .map(|p| line.dot(&p))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                (lo.min(s), hi.max(s))
            })
    };
    let (a0, a1) = interval(a, &da);
    let (b0, b1) = interval(b, &db);
    a0.max(b0) <= a1.min(b1) + tol
}

/// Coplanar triangles share a point iff an edge of one meets an edge of the other or a corner
/// of one lies in the other; `within` is the distance that counts as meeting.
fn coplanar_tri_tri(a: &Tri, b: &Tri, within: f64) -> bool {
    for i in 0..3 {
        for j in 0..3 {
            if segment_distance(&a[i], &a[(i + 1) % 3], &b[j], &b[(j + 1) % 3]) <= within {
                return true;
            }
        }
    }
    point_triangle_distance(&a[0], b) <= within || point_triangle_distance(&b[0], a) <= within
}

fn seg_tri(p: &Vec3, q: &Vec3, t: &Tri, n: &Vec3, tol: f64) -> bool {
    let side = |x: &Vec3| {
        let d = n.dot(&(x - t[0]));
        if d.abs() <= tol { 0.0 } else { d }
    };
    let (dp, dq) = (side(p), side(q));
    if dp * dq > 0.0 {
        return false;
    }
    if dp == 0.0 && dq == 0.0 {
        let within = 2.0 * tol;
        return (0..3).any(|i| segment_distance(p, q, &t[i], &t[(i + 1) % 3]) <= within)
            || point_triangle_distance(p, t) <= within;
    }
    let x = if dp == 0.0 {
        *p
    } else if dq == 0.0 {
        *q
    } else {
        p + (q - p) * (dp / (dp - dq))
    };
    point_triangle_distance(&x, t) <= tol
}

/// The smallest distance between the closed triangles `a` and `b` (0 when [`intersect`]).
pub fn distance(a: &Tri, b: &Tri) -> f64 {
    if intersect(a, b) {
        return 0.0;
    }
    let mut d = f64::INFINITY;
    for i in 0..3 {
        d = d
            .min(point_triangle_distance(&a[i], b))
            .min(point_triangle_distance(&b[i], a));
        for j in 0..3 {
            d = d.min(segment_distance(
                &a[i],
                &a[(i + 1) % 3],
                &b[j],
                &b[(j + 1) % 3],
            ));
        }
    }
    d
}

/// The distance from `p` to the closed triangle `t` (Ericson, "Real-Time Collision
/// Detection" §5.1.5, by the Voronoi regions of the corners and edges); a zero-area triangle
/// is the union of its edges.
pub fn point_triangle_distance(p: &Vec3, t: &Tri) -> f64 {
    let [a, b, c] = t;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let n2 = ab.cross(&ac).norm_squared();
    if n2 <= f64::EPSILON * ab.norm_squared() * ac.norm_squared() {
        return (0..3)
            .map(|i| segment_distance(p, p, &t[i], &t[(i + 1) % 3]))
            .fold(f64::INFINITY, f64::min);
    }
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return ap.norm();
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return bp.norm();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (p - (a + ab * v)).norm();
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return cp.norm();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (p - (a + ac * w)).norm();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (p - (b + (c - b) * w)).norm();
    }
    let den = 1.0 / (va + vb + vc);
    let (v, w) = (vb * den, vc * den);
    (p - (a + ab * v + ac * w)).norm()
}

/// The distance between the closed segments `p1 q1` and `p2 q2` (Ericson §5.1.9; a segment
/// may be a point).
pub fn segment_distance(p1: &Vec3, q1: &Vec3, p2: &Vec3, q2: &Vec3) -> f64 {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.norm_squared(), d2.norm_squared(), d2.dot(&r));
    let (s, t) = if a == 0.0 && e == 0.0 {
        (0.0, 0.0)
    } else if a == 0.0 {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e == 0.0 {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let den = a * e - b * b;
            let mut s = if den > 0.0 {
                ((b * f - c * e) / den).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p1 + d1 * s) - (p2 + d2 * t)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, z: f64) -> Vec3 {
        Vec3::new(x, y, z)
    }

    fn base() -> Tri {
        [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)]
    }

    #[test]
    fn crossing_touching_and_apart() {
        let a = base();
        // Pierces a's interior.
        assert!(intersect(
            &a,
            &[v(0.2, 0.2, -1.0), v(0.3, 0.2, 1.0), v(0.2, 0.3, 1.0)]
        ));
        // A common corner only.
        assert!(intersect(
            &a,
            &[v(1.0, 0.0, 0.0), v(2.0, 0.0, 1.0), v(2.0, 1.0, 1.0)]
        ));
        // A corner on a's edge, from above.
        assert!(intersect(
            &a,
            &[v(0.5, 0.5, 0.0), v(1.0, 1.0, 1.0), v(1.5, 0.5, 1.0)]
        ));
        // The same lifted by 1e-6: apart, and the distance says by how much.
        let b = [v(0.5, 0.5, 1e-6), v(1.0, 1.0, 1.0), v(1.5, 0.5, 1.0)];
        assert!(!intersect(&a, &b));
        assert!((distance(&a, &b) - 1e-6).abs() < 1e-12);
        // A common edge, the other triangle folded up.
        assert!(intersect(
            &a,
            &[v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0), v(1.0, 1.0, 1.0)]
        ));
        // Coplanar: overlapping, one inside the other, apart.
        assert!(intersect(
            &a,
            &[v(0.5, -0.5, 0.0), v(1.0, 0.5, 0.0), v(0.5, 0.5, 0.0)]
        ));
        assert!(intersect(
            &a,
            &[v(0.1, 0.1, 0.0), v(0.2, 0.1, 0.0), v(0.1, 0.2, 0.0)]
        ));
        let far = [v(1.0, 1.0, 0.0), v(2.0, 1.0, 0.0), v(1.0, 2.0, 0.0)];
        assert!(!intersect(&a, &far));
        assert!((distance(&a, &far) - 0.5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn crossing_edges_of_disjoint_triangles_give_the_edge_edge_distance() {
        // Two ridges crossing: every corner is ≥ 1 from the other triangle, the edges 0.1.
        let a = [v(-1.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 0.0, -1.0)];
        let b = [v(0.0, -1.0, 0.1), v(0.0, 1.0, 0.1), v(0.0, 0.0, 1.1)];
        assert!(!intersect(&a, &b));
        assert!((distance(&a, &b) - 0.1).abs() < 1e-12);
        let corners = (0..3)
            .map(|i| point_triangle_distance(&a[i], &b).min(point_triangle_distance(&b[i], &a)))
            .fold(f64::INFINITY, f64::min);
        assert!(corners > 0.9, "{corners}");
    }

    #[test]
    fn degenerate_triangles_are_their_longest_edge() {
        let a = base();
        // A needle through a's interior, and a point on a's face.
        let needle = [v(0.2, 0.2, -1.0), v(0.2, 0.2, 1.0), v(0.2, 0.2, 0.5)];
        assert!(intersect(&a, &needle) && intersect(&needle, &a));
        let point = [v(0.3, 0.3, 0.0); 3];
        assert!(intersect(&a, &point));
        assert!(!intersect(&a, &[v(0.3, 0.3, 1e-6); 3]));
        // Two needles crossing, and two parallel ones apart.
        let across = [v(-1.0, 0.2, 0.0), v(1.0, 0.2, 0.0), v(0.0, 0.2, 0.0)];
        assert!(intersect(&needle, &across));
        assert!(!intersect(&needle, &needle.map(|p| p + v(1e-6, 0.0, 0.0))));
    }

    #[test]
    fn the_answer_does_not_change_under_a_whole_binary_translation() {
        let a = base();
        let b = [v(0.5, 0.5, 0.0), v(1.0, 1.0, 1.0), v(1.5, 0.5, 1.0)];
        let s = v(1024.0, -512.0, 2048.0);
        assert!(intersect(&a.map(|p| p + s), &b.map(|p| p + s)));
        let b = b.map(|p| p + v(0.0, 0.0, 1e-6));
        assert!(!intersect(&a.map(|p| p + s), &b.map(|p| p + s)));
    }
}
