//! The signed distance of the LB boundary shapes (`oif_core::SignedDistance`): analytic values
//! and normals of each primitive, the normal as the gradient of the distance, a sign that agrees
//! with `Shape::contains` everywhere off the surface, and compositions that never place the
//! surface farther than it is.

use oif_core::{SignedDistance, Vec3};
use oif_integrators::lb::shapes::Shape;

/// A small deterministic generator (xorshift64*), so that the samples are the same every run.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn point(&mut self, lo: f64, hi: f64) -> Vec3 {
        Vec3::new(
            lo + (hi - lo) * self.uniform(),
            lo + (hi - lo) * self.uniform(),
            lo + (hi - lo) * self.uniform(),
        )
    }
}

fn ball(center: [f64; 3], radius: f64) -> Shape {
    Shape::Sphere {
        center: Vec3::from(center),
        radius,
    }
}

/// Every kind of shape and composition, placed inside the sample cube [−2, 18]³.
fn shapes() -> Vec<(&'static str, Shape)> {
    let cuboid = Shape::Cuboid {
        lower: Vec3::new(2.0, 3.0, 4.0),
        upper: Vec3::new(9.0, 7.0, 12.0),
    };
    let finite = Shape::Cylinder {
        center: Vec3::new(8.0, 8.0, 8.0),
        axis: Vec3::new(1.0, 1.0, 0.0),
        radius: 3.0,
        length: 8.0,
    };
    let infinite = Shape::Cylinder {
        center: Vec3::new(0.0, 8.0, 8.0),
        axis: Vec3::new(2.0, 0.0, 0.0),
        radius: 6.0,
        length: f64::INFINITY,
    };
    vec![
        (
            "wall",
            Shape::HalfSpace {
                normal: Vec3::new(1.0, 2.0, -0.5),
                offset: 3.0,
            },
        ),
        ("box", cuboid.clone()),
        ("finite cylinder", finite.clone()),
        ("infinite cylinder", infinite.clone()),
        ("sphere", ball([8.0, 8.0, 8.0], 4.0)),
        ("slab", Shape::slab(1, 2.0, 14.0)),
        ("pipe", Shape::Complement(Box::new(infinite))),
        (
            "shell",
            Shape::Difference(
                Box::new(ball([8.0, 8.0, 8.0], 7.0)),
                Box::new(ball([8.0, 8.0, 8.0], 4.0)),
            ),
        ),
        (
            "channel with a block",
            Shape::Union(vec![
                Shape::HalfSpace {
                    normal: Vec3::new(0.0, 1.0, 0.0),
                    offset: 0.0,
                },
                Shape::HalfSpace {
                    normal: Vec3::new(0.0, -1.0, 0.0),
                    offset: -16.0,
                },
                Shape::Cuboid {
                    lower: Vec3::new(6.0, 7.0, -1.0),
                    upper: Vec3::new(10.0, 17.0, 17.0),
                },
            ]),
        ),
        (
            "box and ball minus a cylinder",
            Shape::Difference(
                Box::new(Shape::Union(vec![
                    cuboid.clone(),
                    ball([10.0, 6.0, 9.0], 4.0),
                ])),
                Box::new(finite.clone()),
            ),
        ),
        (
            "complement of a box minus a ball",
            Shape::Complement(Box::new(Shape::Difference(
                Box::new(cuboid),
                Box::new(ball([5.0, 5.0, 8.0], 2.5)),
            ))),
        ),
    ]
}

fn close(found: (f64, Vec3), d: f64, n: Vec3) {
    assert!(
        (found.0 - d).abs() < 1e-13 && (found.1 - n).norm() < 1e-13,
        "expected d = {d}, n = {n:?}; found d = {}, n = {:?}",
        found.0,
        found.1
    );
}

#[test]
fn half_space_distance_is_along_the_normalised_normal() {
    let w = Shape::HalfSpace {
        normal: Vec3::new(0.0, 0.0, 2.0),
        offset: 1.0,
    };
    close(
        w.distance_and_normal(&Vec3::new(5.0, -3.0, 4.0)),
        3.0,
        Vec3::z(),
    );
    close(
        w.distance_and_normal(&Vec3::new(5.0, -3.0, 0.5)),
        -0.5,
        Vec3::z(),
    );
    let s = 2f64.sqrt();
    let tilted = Shape::HalfSpace {
        normal: Vec3::new(1.0, 1.0, 0.0),
        offset: s,
    };
    let n = Vec3::new(1.0, 1.0, 0.0) / s;
    close(
        tilted.distance_and_normal(&Vec3::new(3.0, 3.0, 7.0)),
        2.0 * s,
        n,
    );
}

#[test]
fn cuboid_distance_to_faces_edges_and_corners() {
    let b = Shape::Cuboid {
        lower: Vec3::new(0.0, 0.0, 0.0),
        upper: Vec3::new(1.0, 2.0, 3.0),
    };
    // above a face, beyond an edge, beyond a corner
    close(
        b.distance_and_normal(&Vec3::new(0.5, 1.0, 5.0)),
        2.0,
        Vec3::z(),
    );
    let e = Vec3::new(-1.0, -1.0, 0.0);
    close(
        b.distance_and_normal(&Vec3::new(-1.0, -1.0, 1.5)),
        e.norm(),
        e.normalize(),
    );
    let c = Vec3::new(1.0, 1.0, 1.0);
    close(
        b.distance_and_normal(&Vec3::new(2.0, 3.0, 4.0)),
        c.norm(),
        c.normalize(),
    );
    // inside: minus the distance to the nearest face, through that face
    close(
        b.distance_and_normal(&Vec3::new(0.5, 1.8, 1.5)),
        -0.2,
        Vec3::y(),
    );
    close(
        b.distance_and_normal(&Vec3::new(0.1, 1.0, 1.5)),
        -0.1,
        -Vec3::x(),
    );
}

#[test]
fn a_point_a_hair_off_a_face_has_a_distance_and_a_unit_normal() {
    let b = Shape::Cuboid {
        lower: Vec3::zeros(),
        upper: Vec3::new(1.0, 1.0, 1.0),
    };
    for x in [
        Vec3::new(-1e-170, 0.5, 0.5),
        Vec3::new(-1e-300, -1e-300, 0.5),
    ] {
        let (d, n) = b.distance_and_normal(&x);
        assert!(
            d > 0.0 && d < 1e-169 && (n.norm() - 1.0).abs() < 1e-15,
            "{d} {n:?}"
        );
        assert!(!b.contains(&x));
    }
    let (d, n) = b.distance_and_normal(&Vec3::new(1e200, 1e200, 0.5));
    assert!(d.is_finite() && (d / (2f64.sqrt() * 1e200) - 1.0).abs() < 1e-15);
    assert!((n - Vec3::new(1.0, 1.0, 0.0).normalize()).norm() < 1e-15);
}

#[test]
fn cylinder_distance_to_the_side_the_caps_and_the_rims() {
    let c = Shape::Cylinder {
        center: Vec3::new(0.0, 5.0, 5.0),
        axis: Vec3::new(3.0, 0.0, 0.0),
        radius: 4.0,
        length: 10.0,
    };
    close(
        c.distance_and_normal(&Vec3::new(0.0, 5.0, 12.0)),
        3.0,
        Vec3::z(),
    );
    close(
        c.distance_and_normal(&Vec3::new(8.0, 5.0, 7.0)),
        3.0,
        Vec3::x(),
    );
    close(
        c.distance_and_normal(&Vec3::new(-8.0, 5.0, 7.0)),
        3.0,
        -Vec3::x(),
    );
    let rim = Vec3::new(3.0, 0.0, 2.0);
    close(
        c.distance_and_normal(&Vec3::new(8.0, 5.0, 11.0)),
        rim.norm(),
        rim.normalize(),
    );
    close(
        c.distance_and_normal(&Vec3::new(1.0, 5.0, 8.5)),
        -0.5,
        Vec3::z(),
    );
    close(
        c.distance_and_normal(&Vec3::new(4.5, 5.0, 5.0)),
        -0.5,
        Vec3::x(),
    );
    let infinite = Shape::Cylinder {
        center: Vec3::new(0.0, 5.0, 5.0),
        axis: Vec3::new(3.0, 0.0, 0.0),
        radius: 4.0,
        length: f64::INFINITY,
    };
    close(
        infinite.distance_and_normal(&Vec3::new(1e3, 5.0, 10.0)),
        1.0,
        Vec3::z(),
    );
    close(
        infinite.distance_and_normal(&Vec3::new(-1e3, 2.0, 5.0)),
        -1.0,
        -Vec3::y(),
    );
    // on the axis the normal is still a unit vector across the axis
    let (d, n) = infinite.distance_and_normal(&Vec3::new(7.0, 5.0, 5.0));
    assert!((d + 4.0).abs() < 1e-15 && (n.norm() - 1.0).abs() < 1e-15 && n.x.abs() < 1e-15);
}

#[test]
fn sphere_distance_is_radial() {
    let s = ball([1.0, 2.0, 3.0], 2.0);
    close(
        s.distance_and_normal(&Vec3::new(1.0, 2.0, 8.0)),
        3.0,
        Vec3::z(),
    );
    close(
        s.distance_and_normal(&Vec3::new(1.0, 2.0, 3.5)),
        -1.5,
        Vec3::z(),
    );
    let (d, n) = s.distance_and_normal(&Vec3::new(1.0, 2.0, 3.0));
    assert!(d == -2.0 && (n.norm() - 1.0).abs() < 1e-15);
}

#[test]
fn compositions_take_min_max_and_negation() {
    let slab = Shape::slab(1, 1.0, 3.0);
    close(
        slab.distance_and_normal(&Vec3::new(0.0, 1.5, 0.0)),
        0.5,
        Vec3::y(),
    );
    close(
        slab.distance_and_normal(&Vec3::new(0.0, 2.8, 0.0)),
        0.2,
        -Vec3::y(),
    );
    close(
        slab.distance_and_normal(&Vec3::new(0.0, 3.5, 0.0)),
        -0.5,
        -Vec3::y(),
    );
    let shell = Shape::Difference(
        Box::new(ball([0.0, 0.0, 0.0], 2.0)),
        Box::new(ball([0.0, 0.0, 0.0], 1.0)),
    );
    // in the solid nearer the cavity, in the cavity, outside
    close(
        shell.distance_and_normal(&Vec3::new(0.0, 1.2, 0.0)),
        -0.2,
        -Vec3::y(),
    );
    close(
        shell.distance_and_normal(&Vec3::new(0.0, 0.5, 0.0)),
        0.5,
        -Vec3::y(),
    );
    close(
        shell.distance_and_normal(&Vec3::new(0.0, 2.5, 0.0)),
        0.5,
        Vec3::y(),
    );
    let pipe = Shape::Complement(Box::new(Shape::Cylinder {
        center: Vec3::new(0.0, 5.0, 5.0),
        axis: Vec3::new(1.0, 0.0, 0.0),
        radius: 4.0,
        length: f64::INFINITY,
    }));
    close(
        pipe.distance_and_normal(&Vec3::new(9.0, 5.0, 8.0)),
        1.0,
        -Vec3::z(),
    );
    close(
        pipe.distance_and_normal(&Vec3::new(9.0, 5.0, 10.0)),
        -1.0,
        -Vec3::z(),
    );
}

#[test]
fn a_shape_that_holds_nothing_is_infinitely_far() {
    for empty in [
        Shape::Union(vec![]),
        Shape::HalfSpace {
            normal: Vec3::zeros(),
            offset: 1.0,
        },
        Shape::Cylinder {
            center: Vec3::zeros(),
            axis: Vec3::zeros(),
            radius: 1.0,
            length: 1.0,
        },
    ] {
        let x = Vec3::new(0.1, 0.2, 0.3);
        assert!(!empty.contains(&x));
        assert_eq!(
            empty.distance_and_normal(&x),
            (f64::INFINITY, Vec3::zeros())
        );
        let everything = Shape::Complement(Box::new(empty));
        assert!(everything.contains(&x));
        assert_eq!(everything.distance(&x), f64::NEG_INFINITY);
    }
}

/// Off the surface the sign of `d` is the answer of `contains`, on the lattice centres a scene
/// uses, on the integer points where the faces of these shapes lie, and at random points.
#[test]
fn sign_agrees_with_contains_on_a_dense_sample() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut points = Vec::new();
    for i in -4..=36 {
        for j in -4..=36 {
            for k in -4..=36 {
                points.push(Vec3::new(i as f64, j as f64, k as f64) * 0.5);
            }
        }
    }
    for _ in 0..50_000 {
        points.push(rng.point(-2.0, 18.0));
    }
    for (name, shape) in shapes() {
        let (mut solid, mut fluid) = (0, 0);
        for x in &points {
            let (d, n) = shape.distance_and_normal(x);
            assert!(
                d.is_finite() && n.iter().all(|c| c.is_finite()),
                "{name} at {x:?}"
            );
            if d < 0.0 {
                assert!(
                    shape.contains(x),
                    "{name}: d = {d} at {x:?} but not contained"
                );
                solid += 1;
            } else if d > 0.0 {
                assert!(!shape.contains(x), "{name}: d = {d} at {x:?} but contained");
                fluid += 1;
            }
        }
        assert!(
            solid > 1000 && fluid > 1000,
            "{name}: the sample meets both sides ({solid} solid, {fluid} fluid)"
        );
    }
}

/// Where the normal does not jump within the stencil, it is the central-difference gradient of
/// the distance, and it is a unit vector everywhere.
#[test]
fn normal_is_the_gradient_of_the_distance() {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let h = 1e-5;
    for (name, shape) in shapes() {
        let mut checked = 0;
        let samples = 4000;
        for _ in 0..samples {
            let x = rng.point(-2.0, 18.0);
            let (_, n) = shape.distance_and_normal(&x);
            assert!(
                (n.norm() - 1.0).abs() < 1e-12,
                "{name}: |n| = {} at {x:?}",
                n.norm()
            );
            let mut grad = Vec3::zeros();
            let mut smooth = true;
            for a in 0..3 {
                let mut e = Vec3::zeros();
                e[a] = h;
                let (dp, np) = shape.distance_and_normal(&(x + e));
                let (dm, nm) = shape.distance_and_normal(&(x - e));
                smooth &= (np - n).norm() < 1e-3 && (nm - n).norm() < 1e-3;
                grad[a] = (dp - dm) / (2.0 * h);
            }
            if smooth {
                checked += 1;
                assert!(
                    (grad - n).norm() < 1e-7,
                    "{name} at {x:?}: normal {n:?}, gradient {grad:?}"
                );
            }
        }
        assert!(
            checked > samples * 9 / 10,
            "{name}: only {checked} of {samples} points away from edges"
        );
    }
}

/// |d| never exceeds the true distance: the open ball of radius |d| around a point lies on the
/// point's side of the surface (exact for the primitives, a bound for the compositions).
#[test]
fn no_point_within_the_distance_is_on_the_other_side() {
    let mut rng = Rng(0xd1b5_4a32_d192_ed03);
    for (name, shape) in shapes() {
        for _ in 0..2000 {
            let x = rng.point(-2.0, 18.0);
            let d = shape.distance(&x);
            if d == 0.0 {
                continue;
            }
            let inside = shape.contains(&x);
            for _ in 0..20 {
                // a direction and a length up to just short of |d|
                let u = (rng.point(-1.0, 1.0)).normalize();
                let y = x + u * (d.abs() * (1.0 - 1e-9) * rng.uniform().cbrt());
                assert_eq!(
                    shape.contains(&y),
                    inside,
                    "{name}: {y:?} is within |d| = {} of {x:?} but on the other side",
                    d.abs()
                );
            }
        }
    }
}

/// The bound is attained for the primitives: the point at distance d along −n̂ lies on the
/// surface (its own distance is 0 to rounding).
#[test]
fn stepping_back_along_the_normal_reaches_the_surface() {
    let mut rng = Rng(0x0123_4567_89ab_cdef);
    for (name, shape) in shapes().into_iter().take(5) {
        for _ in 0..2000 {
            let x = rng.point(-2.0, 18.0);
            let (d, n) = shape.distance_and_normal(&x);
            let foot = x - n * d;
            assert!(
                shape.distance(&foot).abs() < 1e-12,
                "{name}: from {x:?} (d = {d}) the foot {foot:?} is at {}",
                shape.distance(&foot)
            );
        }
    }
}

/// The wall interaction skips nodes by the bound |d(x) − d(y)| ≤ |x − y| (the contract of
/// `SignedDistance`): every primitive and composition keeps it, on random pairs of points.
#[test]
fn distances_are_one_lipschitz() {
    let mut rng = Rng(0x5eed_1234_abcd_ef01);
    let shapes = [
        ball([1.0, 2.0, 3.0], 2.5),
        Shape::HalfSpace {
            normal: Vec3::new(1.0, -2.0, 0.5),
            offset: 0.3,
        },
        Shape::Cuboid {
            lower: Vec3::new(-1.0, -2.0, 0.0),
            upper: Vec3::new(2.0, 1.0, 3.0),
        },
        Shape::Cylinder {
            center: Vec3::new(0.0, 1.0, 0.0),
            axis: Vec3::new(0.3, 1.0, -0.2),
            radius: 1.5,
            length: 4.0,
        },
        Shape::Complement(Box::new(Shape::Cylinder {
            center: Vec3::zeros(),
            axis: Vec3::x(),
            radius: 3.0,
            length: f64::INFINITY,
        })),
        Shape::Union(vec![ball([0.0, 0.0, 0.0], 1.0), ball([1.5, 0.0, 0.0], 1.0)]),
        Shape::Difference(
            Box::new(ball([0.0, 0.0, 0.0], 2.0)),
            Box::new(ball([0.5, 0.0, 0.0], 1.0)),
        ),
    ];
    for (k, s) in shapes.iter().enumerate() {
        for _ in 0..4000 {
            let x = rng.point(-6.0, 6.0);
            // Pairs near each other and far apart.
            let scale = if rng.uniform() < 0.5 { 0.05 } else { 5.0 };
            let y = x + (rng.point(-1.0, 1.0)) * scale;
            let (dx, dy) = (s.distance(&x), s.distance(&y));
            let gap = (x - y).norm();
            assert!(
                (dx - dy).abs() <= gap * (1.0 + 1e-12) + 1e-12,
                "shape {k}: |d(x) − d(y)| = {} > |x − y| = {gap} at {x:?}, {y:?}",
                (dx - dy).abs()
            );
        }
    }
}
