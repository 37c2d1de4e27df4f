//! The exact overlap test of the seeding (`oif_scenarios::tritri`, `oif_scenarios::seeding`):
//! the triangle–triangle test agrees with an exact integer segment–triangle reference on
//! random triangles of small integer coordinates (touching, coplanar and zero-area triangles
//! are frequent there, and every predicate of the reference is exact); the triangle
//! distance is the smallest distance of the triangles' points; red cells seed at 15 % in a
//! test-sized box, and an independent check of the result finds no node of one cell inside
//! another and no edge of one crossing a triangle of another.

use oif_core::Vec3;
use oif_core::measure::winding_number;
use oif_scenarios::tritri::{Tri, distance, intersect};
use oif_scenarios::{LoadOptions, Scene, SceneSource, load};

type P = [i64; 3];

fn sub(a: P, b: P) -> P {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: P, b: P) -> P {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: P, b: P) -> i64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The sign of the volume of the tetrahedron (a, b, c, d), exact.
fn orient3(a: P, b: P, c: P, d: P) -> i64 {
    dot(cross(sub(b, a), sub(c, a)), sub(d, a)).signum()
}

type Q = [i64; 2];

fn orient2(a: Q, b: Q, c: Q) -> i64 {
    ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).signum()
}

fn on_segment2(a: Q, b: Q, p: Q) -> bool {
    (0..2).all(|k| a[k].min(b[k]) <= p[k] && p[k] <= a[k].max(b[k]))
}

/// Closed 2-D segments ab and cd meet (exact; a segment may be a point).
fn segments2(a: Q, b: Q, c: Q, d: Q) -> bool {
    let (d1, d2) = (orient2(c, d, a), orient2(c, d, b));
    let (d3, d4) = (orient2(a, b, c), orient2(a, b, d));
    if d1 * d2 < 0 && d3 * d4 < 0 {
        return true;
    }
    (d1 == 0 && on_segment2(c, d, a))
        || (d2 == 0 && on_segment2(c, d, b))
        || (d3 == 0 && on_segment2(a, b, c))
        || (d4 == 0 && on_segment2(a, b, d))
}

fn drop_axis(p: P, k: usize) -> Q {
    let [i, j] = [(k + 1) % 3, (k + 2) % 3];
    [p[i], p[j]]
}

/// Closed 3-D segments meet: coplanar, and meeting in every axis projection (one projection
/// is one-to-one on a plane holding both).
fn segments3(a: P, b: P, c: P, d: P) -> bool {
    orient3(a, b, c, d) == 0
        && (0..3).all(|k| {
            segments2(
                drop_axis(a, k),
                drop_axis(b, k),
                drop_axis(c, k),
                drop_axis(d, k),
            )
        })
}

/// The closed segment pq meets the closed triangle t (exact).
fn segment_triangle(p: P, q: P, t: [P; 3]) -> bool {
    let n = cross(sub(t[1], t[0]), sub(t[2], t[0]));
    if n == [0, 0, 0] {
        // A zero-area triangle is the union of its edges.
        return (0..3).any(|i| segments3(p, q, t[i], t[(i + 1) % 3]));
    }
    let (op, oq) = (orient3(t[0], t[1], t[2], p), orient3(t[0], t[1], t[2], q));
    if op * oq > 0 {
        return false;
    }
    if op == 0 && oq == 0 {
        // In the plane: project along the normal's largest component.
        let k = (0..3).max_by_key(|&k| n[k].abs()).unwrap();
        let (p2, q2, t2) = (drop_axis(p, k), drop_axis(q, k), t.map(|x| drop_axis(x, k)));
        let inside = |x: Q| {
            let s = [0, 1, 2].map(|i| orient2(t2[i], t2[(i + 1) % 3], x));
            s.iter().all(|&v| v >= 0) || s.iter().all(|&v| v <= 0)
        };
        return inside(p2)
            || inside(q2)
            || (0..3).any(|i| segments2(p2, q2, t2[i], t2[(i + 1) % 3]));
    }
    // The line pq crosses the plane (pq is not a point here): through the triangle iff the
    // three edge orientations agree.
    let s = [0, 1, 2].map(|i| orient3(p, q, t[i], t[(i + 1) % 3]));
    s.iter().all(|&v| v >= 0) || s.iter().all(|&v| v <= 0)
}

/// Two triangles meet iff an edge of one meets the other.
fn reference(a: [P; 3], b: [P; 3]) -> bool {
    (0..3).any(|i| segment_triangle(a[i], a[(i + 1) % 3], b))
        || (0..3).any(|i| segment_triangle(b[i], b[(i + 1) % 3], a))
}

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: i64) -> i64 {
        (self.next() % n as u64) as i64
    }
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn to_f(t: [P; 3], scale: f64, shift: Vec3) -> Tri {
    t.map(|p| Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64) * scale + shift)
}

/// Agreement with the reference over `n` random pairs on the grid 0..side, and how many met.
fn agree(seed: u64, side: i64, n: usize, scale: f64, shift: Vec3) -> usize {
    let mut rng = Rng(seed);
    let mut met = 0;
    for case in 0..n {
        let mut tri = || [(); 3].map(|_| [(); 3].map(|_| rng.below(side)));
        let (a, b) = (tri(), tri());
        let want = reference(a, b);
        met += usize::from(want);
        let (fa, fb) = (to_f(a, scale, shift), to_f(b, scale, shift));
        assert_eq!(
            intersect(&fa, &fb),
            want,
            "case {case}: {a:?} {b:?} (reference {want})"
        );
        assert_eq!(
            intersect(&fb, &fa),
            want,
            "case {case} swapped: {a:?} {b:?}"
        );
    }
    met
}

#[test]
fn the_triangle_test_agrees_with_the_exact_reference_on_small_integer_triangles() {
    // Coordinates 0..3: many shared corners and edges, coplanar pairs, zero-area triangles.
    let met = agree(1, 3, 40_000, 1.0, Vec3::zeros());
    assert!((8_000..32_000).contains(&met), "{met} of 40000 met");
    // Coordinates 0..6 and 0..40: fewer coincidences, more general position.
    let met = agree(2, 6, 40_000, 1.0, Vec3::zeros());
    assert!((4_000..36_000).contains(&met), "{met} of 40000 met");
    agree(3, 40, 20_000, 1.0, Vec3::zeros());
}

#[test]
fn the_answers_survive_a_binary_scale_and_translation() {
    // Scaling by 2⁻⁵ and moving by whole binary numbers keeps every coordinate exact.
    agree(4, 4, 20_000, 1.0 / 32.0, Vec3::new(1024.0, -512.0, 64.0));
}

#[test]
fn zero_area_and_touching_pairs_are_checked_one_by_one() {
    let p = |x: i64, y: i64, z: i64| [x, y, z];
    let t = [p(0, 0, 0), p(4, 0, 0), p(0, 4, 0)];
    let cases: [([P; 3], bool); 8] = [
        ([p(1, 1, 0); 3], true),                         // a point on the face
        ([p(1, 1, 1); 3], false),                        // a point above it
        ([p(1, 1, -2), p(1, 1, 2), p(1, 1, 0)], true),   // a needle through it
        ([p(5, 0, 0), p(6, 0, 0), p(7, 0, 0)], false),   // a needle on the edge's line, apart
        ([p(4, 0, 0), p(6, 0, 0), p(5, 0, 0)], true),    // ... touching the corner
        ([p(2, 2, 0), p(3, 3, 5), p(4, 1, 5)], true),    // a corner on the hypotenuse
        ([p(0, 0, 0), p(-1, -1, 0), p(-1, 0, 0)], true), // coplanar, one common corner
        ([p(2, 3, 0), p(3, 2, 0), p(4, 4, 0)], false),   // coplanar, beyond the hypotenuse
    ];
    for (b, want) in cases {
        assert_eq!(reference(t, b), want, "reference {b:?}");
        assert_eq!(
            intersect(&to_f(t, 1.0, Vec3::zeros()), &to_f(b, 1.0, Vec3::zeros())),
            want,
            "{b:?}"
        );
    }
}

#[test]
fn the_triangle_distance_is_the_smallest_distance_of_their_points() {
    // Sampled points of each triangle can only be farther apart than the exact distance, and
    // the densest sampling comes within its spacing of it.
    let mut rng = Rng(9);
    let n = 24;
    let sample = |t: &Tri| {
        let mut out = Vec::new();
        for i in 0..=n {
            for j in 0..=n - i {
                let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                out.push(t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v);
            }
        }
        out
    };
    for case in 0..60 {
        let mut tri = |off: f64| {
            [(); 3].map(|_| {
                Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 + Vec3::repeat(off)
            })
        };
        let a = tri(0.0);
        let b = tri(if case % 2 == 0 { 1.0 } else { 2.5 });
        let d = distance(&a, &b);
        let (sa, sb) = (sample(&a), sample(&b));
        let sampled = sa
            .iter()
            .flat_map(|p| sb.iter().map(move |q| (p - q).norm()))
            .fold(f64::INFINITY, f64::min);
        // Each triangle's points lie within (longest edge)/n·√3/3·… of a sample; 2·(edge)/n bounds it.
        let edge = |t: &Tri| {
            (0..3)
                .map(|i| (t[i] - t[(i + 1) % 3]).norm())
                .fold(0.0, f64::max)
        };
        let slack = (edge(&a) + edge(&b)) / n as f64;
        assert!(d <= sampled + 1e-12, "case {case}: {d} > sampled {sampled}");
        assert!(
            sampled - d <= slack,
            "case {case}: {d} vs sampled {sampled}"
        );
        assert_eq!(d == 0.0, intersect(&a, &b), "case {case}");
    }
}

fn scene(text: &str) -> Scene {
    load(
        &SceneSource::from_text("seeding", text.to_string()),
        &LoadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// A red-cell template (the channel's mesh one level coarser) seeded at `phi` in `region`.
fn red_cells(phi: f64, region: &str, gap: f64, extra: &str) -> String {
    format!(
        "(templates: {{ \"rbc\": (mesh: rbc(level: 2), moduli: [stretching(ks: 0.0045), volume_uniform(kv: 1.25)]) }},
          seeding: [(template: \"rbc\", volume_fraction: {phi}, region: {region}, gap: {gap}, seed: 11, attempts: 4000)],
          {extra}
          integrator: overdamped(gamma: 1.0), dt: 0.01, stop: steps(1), record: (vtk: false))"
    )
}

/// Whether the closed segment pq crosses the closed triangle t (Möller–Trumbore, written
/// here apart from the library's test).
fn edge_crosses(p: &Vec3, q: &Vec3, t: &Tri) -> bool {
    let (e1, e2, d) = (t[1] - t[0], t[2] - t[0], q - p);
    let h = d.cross(&e2);
    let det = e1.dot(&h);
    if det.abs() < 1e-14 {
        return false; // parallel: the other cell's edges decide
    }
    let s = p - t[0];
    let u = s.dot(&h) / det;
    let qv = s.cross(&e1);
    let v = d.dot(&qv) / det;
    let w = e2.dot(&qv) / det;
    (-1e-12..=1.0 + 1e-12).contains(&u)
        && v >= -1e-12
        && u + v <= 1.0 + 1e-12
        && (-1e-12..=1.0 + 1e-12).contains(&w)
}

/// Independent of the seeding: pairs of cells, every node of one outside the other, no edge
/// of one crossing a triangle of the other, and the smallest node–node distance.
fn check_apart(s: &Scene) -> f64 {
    let x = &s.sim.particles().positions;
    let objs = s.sim.objects();
    let mut min = f64::INFINITY;
    for (ia, a) in objs.iter().enumerate() {
        for b in &objs[ia + 1..] {
            let (xa, xb) = (&x[a.range.clone()], &x[b.range.clone()]);
            let reach =
                |xs: &[Vec3], c: &Vec3| xs.iter().map(|p| (p - c).norm()).fold(0.0, f64::max);
            let (ca, cb) = (a.initial_centroid, b.initial_centroid);
            if (ca - cb).norm() > reach(xa, &ca) + reach(xb, &cb) + 1.0 {
                continue;
            }
            for p in xa {
                assert!(
                    winding_number(&b.mesh, xb, p).abs() < 0.5,
                    "{} inside {}",
                    a.name,
                    b.name
                );
                for q in xb {
                    min = min.min((p - q).norm());
                }
            }
            for p in xb {
                assert!(
                    winding_number(&a.mesh, xa, p).abs() < 0.5,
                    "{} inside {}",
                    b.name,
                    a.name
                );
            }
            for (m1, x1, m2, x2) in [(&a.mesh, xa, &b.mesh, xb), (&b.mesh, xb, &a.mesh, xa)] {
                for e in m1.edges() {
                    let (p, q) = (x1[e.a], x1[e.b]);
                    for t in m2.triangles() {
                        let tri = t.0.map(|i| x2[i]);
                        assert!(
                            !edge_crosses(&p, &q, &tri),
                            "an edge of one crosses the other"
                        );
                    }
                }
            }
        }
    }
    min
}

#[test]
fn red_cells_seed_at_fifteen_percent_apart_and_uncrossed() {
    // 0.15 × 30 × 24 × 16 µm³ over the level-2 cell's 86 µm³: 20 cells of 162 nodes.
    let s = scene(&red_cells(
        0.15,
        "box(lower: (0.0, 0.0, 0.0), upper: (30.0, 24.0, 16.0))",
        0.2,
        "",
    ));
    let cells = s.sim.objects().len();
    let volume: f64 = (0..cells).map(|o| s.sim.object_state(o).volume).sum();
    let phi = volume / (30.0 * 24.0 * 16.0);
    assert!((0.14..0.16).contains(&phi), "{cells} cells, φ = {phi}");
    let min = check_apart(&s);
    assert!(min >= 0.2, "two nodes of different cells {min} apart");
}

#[test]
fn seeding_without_a_gap_still_keeps_the_cells_apart_and_across_a_periodic_box() {
    // Periodic along x and z between walls: the test sees minimum images.
    let fluid = "fluid: (grid: (20, 14, 16), agrid: 1.0, tau: 0.01, density: 1.0, kinematic_viscosity: 1.0),
                 boundaries: [(shape: wall(normal: (0.0, 1.0, 0.0), offset: 1.0)),
                              (shape: wall(normal: (0.0, -1.0, 0.0), offset: -13.0))],";
    let s = scene(&red_cells(0.15, "fluid", 0.0, fluid));
    let cells = s.sim.objects().len();
    // 0.15 of 20 × 12 × 16 µm³ of fluid over the cell's volume.
    assert!(cells >= 6, "{cells} cells");
    // Every pair at each of the nine images in x and z.
    let x = &s.sim.particles().positions;
    let objs = s.sim.objects();
    for (ia, a) in objs.iter().enumerate() {
        for b in &objs[ia + 1..] {
            for (sx, sz) in [-1.0, 0.0, 1.0]
                .iter()
                .flat_map(|&i| [-1.0, 0.0, 1.0].map(|k| (i, k)))
            {
                let shift = Vec3::new(20.0 * sx, 0.0, 16.0 * sz);
                // Two red cells (radius 3.91) more than 9 µm apart cannot meet.
                if (a.initial_centroid - b.initial_centroid - shift).norm() > 9.0 {
                    continue;
                }
                let xb: Vec<Vec3> = x[b.range.clone()].iter().map(|p| p + shift).collect();
                let xa = &x[a.range.clone()];
                for p in xa {
                    let w = winding_number(&b.mesh, &xb, p);
                    assert!(
                        w.abs() < 0.5,
                        "{} node {p:?} inside {} shifted by {shift:?} (winding {w})",
                        a.name,
                        b.name
                    );
                }
                for e in a.mesh.edges() {
                    let (p, q) = (xa[e.a], xa[e.b]);
                    for t in b.mesh.triangles() {
                        assert!(!edge_crosses(&p, &q, &t.0.map(|i| xb[i])));
                    }
                }
            }
        }
    }
}
