//! The soft-sphere wall interaction (`oif_forces::repulsion::SoftSphere`) against the LB boundary
//! shapes of a scene: force = −∇E by finite differences, the analytic law in a pipe, nothing
//! beyond the cutoff, and a typed error (never a NaN or infinite force) for a node that reached
//! a wall.

use oif_core::{SignedDistance, Vec3};
use oif_forces::repulsion::{RepulsionError, SoftSphere};
use oif_integrators::lb::shapes::Shape;

/// A deterministic generator (xorshift64*).
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A pipe of radius 6 along x about (·, 8, 8).
fn pipe() -> Shape {
    Shape::Complement(Box::new(Shape::Cylinder {
        center: Vec3::new(0.0, 8.0, 8.0),
        axis: Vec3::new(1.0, 0.0, 0.0),
        radius: 6.0,
        length: f64::INFINITY,
    }))
}

/// The boundaries of a small scene: the pipe, a ball in it, an end wall at x = 0, and a block
/// on the pipe's floor whose corners and edges the nodes meet too.
fn scene() -> Vec<Shape> {
    vec![
        pipe(),
        Shape::Sphere {
            center: Vec3::new(10.0, 8.0, 8.0),
            radius: 2.0,
        },
        Shape::HalfSpace {
            normal: Vec3::new(1.0, 0.0, 0.0),
            offset: 0.0,
        },
        Shape::Union(vec![Shape::Cuboid {
            lower: Vec3::new(15.0, 1.0, 1.0),
            upper: Vec3::new(18.0, 5.0, 15.0),
        }]),
    ]
}

fn walls(shapes: &[Shape]) -> Vec<&dyn SignedDistance> {
    shapes.iter().map(|s| s as &dyn SignedDistance).collect()
}

#[test]
fn force_is_minus_the_gradient_of_the_energy() {
    let law = SoftSphere::new(0.3, 1.2, 1.5, 0.1).unwrap();
    let shapes = scene();
    let b = walls(&shapes);
    let reach = law.cutoff() + law.offset();
    let h = 1e-6;
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut nodes = Vec::new();
    while nodes.len() < 400 {
        let x = Vec3::new(
            20.0 * rng.uniform(),
            2.0 + 12.0 * rng.uniform(),
            2.0 + 12.0 * rng.uniform(),
        );
        // in the fluid, clear of the singularity, of the cutoff's jump and of edges and ties
        let ok = shapes.iter().all(|s| {
            let (d, n) = s.distance_and_normal(&x);
            let steady = (0..3).all(|a| {
                let mut e = Vec3::zeros();
                e[a] = 10.0 * h;
                (s.distance_and_normal(&(x + e)).1 - n).norm() < 1e-3
                    && (s.distance_and_normal(&(x - e)).1 - n).norm() < 1e-3
            });
            d > law.offset() + 0.05 && (d - reach).abs() > 10.0 * h && steady
        });
        if ok {
            nodes.push(x);
        }
    }
    let mut f = vec![Vec3::zeros(); nodes.len()];
    law.add_forces(&nodes, &b, &mut f).unwrap();
    let mut pushed = 0;
    for (i, x) in nodes.iter().enumerate() {
        let mut grad = Vec3::zeros();
        for a in 0..3 {
            let mut e = Vec3::zeros();
            e[a] = h;
            let ep = law.energy(&[x + e], &b).unwrap();
            let em = law.energy(&[x - e], &b).unwrap();
            grad[a] = (ep - em) / (2.0 * h);
        }
        let scale = f[i].norm().max(1.0);
        assert!(
            (f[i] + grad).norm() < 1e-6 * scale,
            "node {i} at {x:?}: force {:?}, −∇E {:?}",
            f[i],
            -grad
        );
        if f[i] != Vec3::zeros() {
            pushed += 1;
        }
    }
    assert!(
        pushed > 100,
        "only {pushed} of 400 nodes within reach of a wall"
    );
}

#[test]
fn in_a_pipe_the_force_is_the_power_law_toward_the_axis() {
    let (a, n) = (0.3, 1.2);
    let law = SoftSphere::new(a, n, 1.5, 0.0).unwrap();
    let p = pipe();
    for (rho, angle) in [(5.0, 0.3), (5.5, 2.0), (4.75, -1.0)] {
        let radial = Vec3::new(0.0, f64::cos(angle), f64::sin(angle));
        let x = Vec3::new(3.0, 8.0, 8.0) + radial * rho;
        let r: f64 = 6.0 - rho;
        let mut f = [Vec3::zeros()];
        law.add_forces(&[x], &[&p], &mut f).unwrap();
        let expected = -radial * (n * a * r.powf(-n - 1.0));
        assert!((f[0] - expected).norm() < 1e-12 * expected.norm(), "{f:?}");
        let e = law.energy(&[x], &[&p]).unwrap();
        assert!((e - a * r.powf(-n)).abs() < 1e-12 * e);
    }
}

#[test]
fn nothing_acts_beyond_the_cutoff() {
    let law = SoftSphere::new(2.0, 3.0, 0.75, 0.25).unwrap();
    let floor = Shape::HalfSpace {
        normal: Vec3::z(),
        offset: 3.0,
    };
    let p = pipe();
    let b: [&dyn SignedDistance; 2] = [&floor, &p];
    // at exactly cutoff + offset from the floor (excluded, as in ESPResSo), beyond it, and far
    // from the pipe's wall
    let x = [
        Vec3::new(4.0, 8.0, 4.0),
        Vec3::new(4.0, 8.5, 4.0 + 1e-12),
        Vec3::new(-3.0, 7.0, 9.0),
    ];
    let mut f = vec![Vec3::zeros(); 3];
    law.add_forces(&x, &b, &mut f).unwrap();
    assert_eq!(f, vec![Vec3::zeros(); 3]);
    assert_eq!(law.energy(&x, &b).unwrap(), 0.0);
    // just inside, the full (unshifted) law: V = a cutoff^(−n)
    let inside = [Vec3::new(4.0, 8.0, 4.0 - 1e-12)];
    law.add_forces(&inside, &b, &mut f[..1]).unwrap();
    assert!((f[0].z - 3.0 * 2.0 * 0.75f64.powf(-4.0)).abs() < 1e-9);
    assert!((law.energy(&inside, &b).unwrap() - 2.0 * 0.75f64.powf(-3.0)).abs() < 1e-9);
}

#[test]
fn a_node_inside_a_wall_is_an_error_naming_it() {
    let law = SoftSphere::new(0.3, 1.2, 1.5, 0.0).unwrap();
    let shapes = scene();
    let b = walls(&shapes);
    // node 2 is inside the ball (boundary 1)
    let x = [
        Vec3::new(5.0, 8.0, 8.0),
        Vec3::new(6.0, 8.0, 3.0),
        Vec3::new(10.5, 8.0, 8.0),
        Vec3::new(7.0, 8.0, 8.0),
    ];
    assert!(shapes[1].contains(&x[2]));
    let mut f = vec![Vec3::zeros(); x.len()];
    let err = law.add_forces(&x, &b, &mut f).unwrap_err();
    match &err {
        RepulsionError::Penetrated {
            node,
            boundary,
            distance,
            ..
        } => {
            assert_eq!((*node, *boundary), (2, 1));
            assert!((distance + 1.5).abs() < 1e-12);
        }
        other => panic!("expected Penetrated, found {other:?}"),
    }
    assert!(err.to_string().contains("node 2"), "{err}");
    assert!(f.iter().all(|v| v.iter().all(|c| c.is_finite())));
    assert_eq!(law.energy(&x, &b).unwrap_err(), err);
}

#[test]
fn a_node_on_the_surface_or_within_the_offset_is_an_error() {
    let floor = Shape::HalfSpace {
        normal: Vec3::z(),
        offset: 0.0,
    };
    let on = [Vec3::new(1.0, 2.0, 0.0)];
    let plain = SoftSphere::new(1.0, 2.0, 1.0, 0.0).unwrap();
    let mut f = [Vec3::zeros()];
    assert!(matches!(
        plain.add_forces(&on, &[&floor], &mut f),
        Err(RepulsionError::Penetrated { node: 0, distance, .. }) if distance == 0.0
    ));
    let offset = SoftSphere::new(1.0, 2.0, 1.0, 0.5).unwrap();
    let within = [Vec3::new(1.0, 2.0, 0.5)];
    assert!(matches!(
        offset.energy(&within, &[&floor]),
        Err(RepulsionError::Penetrated { node: 0, .. })
    ));
    assert_eq!(f, [Vec3::zeros()]);
}

#[test]
fn a_force_too_large_for_a_float_is_an_error_not_an_infinity() {
    let law = SoftSphere::new(1.0, 12.0, 1.0, 0.0).unwrap();
    let floor = Shape::HalfSpace {
        normal: Vec3::z(),
        offset: 0.0,
    };
    let x = [Vec3::new(0.0, 0.0, 0.5), Vec3::new(0.0, 0.0, 1e-30)];
    let mut f = [Vec3::zeros(); 2];
    assert!(matches!(
        law.add_forces(&x, &[&floor], &mut f),
        Err(RepulsionError::Overflow { node: 1, .. })
    ));
    assert!(f.iter().all(|v| v.iter().all(|c| c.is_finite())));
    let nan = [Vec3::new(f64::NAN, 0.0, 0.5)];
    assert!(matches!(
        law.energy(&nan, &[&floor]),
        Err(RepulsionError::NotFinite { node: 0, .. })
    ));
}

/// A union of walls is one boundary: a node feels only its nearest member (the min of the
/// signed distances). Given as separate boundaries, each wall pushes.
#[test]
fn a_union_acts_through_its_nearest_member() {
    let law = SoftSphere::new(1.0, 1.0, 2.5, 0.0).unwrap();
    let slab = Shape::slab(2, 0.0, 3.0);
    let Shape::Union(members) = &slab else {
        unreachable!("a slab is a union of two half spaces")
    };
    let x = [Vec3::new(0.0, 0.0, 1.0)];
    let mut one = [Vec3::zeros()];
    law.add_forces(&x, &[&slab], &mut one).unwrap();
    assert!((one[0] - Vec3::new(0.0, 0.0, 1.0)).norm() < 1e-15);
    let mut two = [Vec3::zeros()];
    law.add_forces(&x, &walls(members), &mut two).unwrap();
    assert!((two[0] - Vec3::new(0.0, 0.0, 1.0 - 0.25)).norm() < 1e-15);
}
