//! Invariants of the LB fluid: mass and momentum conservation, thread-count determinism,
//! operator equivalences, the coupling interface (interpolation and spreading), instability
//! detection and the set-up report.

use oif_core::Vec3;
use oif_core::fluid::Fluid;
use oif_integrators::lb::{Boundary, Collision, FluidParams, LbError, LbFluid, Shape};

/// The fluid velocity at one point.
fn velocity_at(fluid: &dyn Fluid, x: &Vec3) -> Vec3 {
    let mut u = [Vec3::zeros()];
    fluid.interpolate(std::slice::from_ref(x), &mut u);
    u[0]
}

/// A small closed-and-periodic box with a moving wall, a sphere, a body force and a swirl.
fn busy_box(collision: Collision) -> LbFluid<f64> {
    let params = FluidParams::new([10, 10, 8], 1.0, 1.0, 1.0, 0.05)
        .with_collision(collision)
        .with_body_force_density(Vec3::new(1e-5, 2e-6, 0.0))
        .with_boundary(Boundary::fixed(Shape::HalfSpace {
            normal: Vec3::new(0.0, 1.0, 0.0),
            offset: 1.0,
        }))
        .with_boundary(Boundary::moving(
            Shape::HalfSpace {
                normal: Vec3::new(0.0, -1.0, 0.0),
                offset: -9.0,
            },
            Vec3::new(0.02, 0.0, 0.0),
        ))
        .with_boundary(Boundary::fixed(Shape::Sphere {
            center: Vec3::new(5.0, 5.0, 4.0),
            radius: 1.8,
        }));
    let mut fluid = LbFluid::new(params).unwrap();
    fluid.initialize_with(|x| {
        (
            1.0 + 0.01 * (0.7 * x[0]).sin(),
            Vec3::new(
                0.01 * (0.6 * x[2]).cos(),
                0.01 * (0.9 * x[0]).sin(),
                0.005 * (0.5 * x[1]).cos(),
            ),
        )
    });
    fluid
}

#[test]
fn mass_is_conserved_over_ten_thousand_steps() {
    let mut fluid = busy_box(Collision::default());
    let m0 = fluid.total_mass();
    for _ in 0..100 {
        fluid.spread(&[Vec3::new(3.3, 6.1, 2.2)], &[Vec3::new(1e-4, -2e-4, 5e-5)]);
        fluid.run(100).unwrap();
    }
    let m1 = fluid.total_mass();
    assert!(
        ((m1 - m0) / m0).abs() < 1e-12,
        "relative mass change {:e}",
        (m1 - m0) / m0
    );
}

#[test]
fn momentum_balance_body_force_equals_wall_drag_at_steady_state() {
    // a slab channel with a block narrowing it: the body force input must all go into the walls
    let params = FluidParams::new([24, 12, 1], 1.0, 1.0, 1.0, 0.2)
        .with_body_force_density(Vec3::new(2e-6, 0.0, 0.0))
        .with_boundary(Boundary::fixed(Shape::slab(1, 1.0, 11.0)))
        .with_boundary(Boundary::fixed(Shape::Cuboid {
            lower: Vec3::new(10.0, 6.0, -1.0),
            upper: Vec3::new(14.0, 12.0, 2.0),
        }));
    let mut fluid = LbFluid::<f64>::new(params).unwrap();
    fluid.run(20_000).unwrap();
    let p0 = fluid.total_momentum();
    fluid.run(1).unwrap();
    let p1 = fluid.total_momentum();
    let input = fluid.applied_force();
    let drag = fluid.boundary_force(0) + fluid.boundary_force(1);
    // exact identity in every step: dP = input - drag
    let identity = (p1 - p0) - (input - drag);
    // (round-off of summing ~10^2 nodes' momenta: the budget holds to 1e-9 of the input)
    assert!(
        identity.norm() < 1e-9 * input.norm(),
        "momentum budget off by {identity:?}"
    );
    // steady state: the walls take all of it (both walls share it)
    let rel = (input - drag).norm() / input.norm();
    assert!(rel < 1e-8, "input {input:?} vs drag {drag:?}: rel {rel:e}");
    assert!(
        fluid.boundary_force(1)[0] > 0.0,
        "the narrowing is pushed downstream"
    );
}

fn all_bits(fluid: &LbFluid<f64>) -> Vec<u64> {
    let [nx, ny, nz] = fluid.grid();
    (0..nx * ny * nz)
        .flat_map(|idx| fluid.populations(idx).map(f64::to_bits))
        .collect()
}

fn run_in_pool(threads: usize, collision: Collision) -> Vec<u64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        // a box large enough to split into many runs, and with more fluid nodes than the
        // stream kernel's serial threshold (16,384), so that two threads take the parallel path
        let params = FluidParams::new([37, 14, 48], 1.0, 1.0, 1.0, 0.05)
            .with_collision(collision)
            .with_body_force_density(Vec3::new(1e-5, 0.0, 0.0))
            .with_boundary(Boundary::fixed(Shape::slab(1, 1.0, 13.0)))
            .with_boundary(Boundary::fixed(Shape::Cylinder {
                center: Vec3::new(18.0, 7.0, 6.0),
                axis: Vec3::new(0.0, 0.0, 1.0),
                radius: 2.5,
                length: f64::INFINITY,
            }));
        let mut fluid = LbFluid::new(params).unwrap();
        assert!(fluid.fluid_nodes() >= 16_384, "{}", fluid.fluid_nodes());
        for s in 0..41 {
            fluid.spread(
                &[Vec3::new(5.0 + 0.3 * s as f64, 6.2, 3.3)],
                &[Vec3::new(1e-4, 3e-5, -2e-5)],
            );
            fluid.step().unwrap();
        }
        let mut bits = all_bits(&fluid);
        bits.push(fluid.total_mass().to_bits());
        bits.push(fluid.max_velocity().to_bits());
        bits
    })
}

#[test]
fn one_and_two_threads_give_identical_bits() {
    for c in [
        Collision::default(),
        Collision::Mrt {
            magic: 0.25,
            bulk_viscosity: Some(0.1),
        },
    ] {
        assert!(
            run_in_pool(1, c) == run_in_pool(2, c),
            "{} differs between 1 and 2 threads",
            c.name()
        );
    }
}

fn max_velocity_difference(a: &LbFluid<f64>, b: &LbFluid<f64>) -> f64 {
    a.velocity_field()
        .iter()
        .zip(b.velocity_field())
        .map(|(u, v)| (0..3).map(|k| (u[k] - v[k]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max)
}

#[test]
fn mrt_with_equal_rates_is_trt_and_bgk_is_trt_with_its_magic() {
    let mut trt = busy_box(Collision::default());
    let mut mrt = busy_box(Collision::Mrt {
        magic: 3.0 / 16.0,
        bulk_viscosity: None,
    });
    trt.run(30).unwrap();
    mrt.run(30).unwrap();
    let d = max_velocity_difference(&trt, &mrt);
    assert!(d < 1e-14, "MRT vs TRT: {d:e}");
    // BGK is TRT with Lambda = (tau - 1/2)^2
    let tau = busy_box(Collision::Bgk).rates().tau_plus;
    let mut bgk = busy_box(Collision::Bgk);
    let mut trt_b = busy_box(Collision::Trt {
        magic: (tau - 0.5).powi(2),
    });
    bgk.run(30).unwrap();
    trt_b.run(30).unwrap();
    let d = max_velocity_difference(&bgk, &trt_b);
    assert!(d < 1e-15, "BGK vs TRT: {d:e}");
    // and a different bulk viscosity really changes the MRT result
    let mut mrt_b = busy_box(Collision::Mrt {
        magic: 3.0 / 16.0,
        bulk_viscosity: Some(0.5),
    });
    mrt_b.run(30).unwrap();
    assert!(max_velocity_difference(&mrt, &mrt_b) > 1e-9);
}

#[test]
fn spreading_then_summing_returns_the_applied_force() {
    let params = FluidParams::new([6, 5, 4], 0.5, 0.2, 1.0, 0.1);
    let units = params.units().unwrap();
    let mut fluid = LbFluid::<f64>::new(params).unwrap();
    let mut worst = 0.0f64;
    for s in 0..200 {
        let t = s as f64;
        // positions everywhere in the box, also across the periodic edges
        let x = Vec3::new(
            (0.37 * t).fract() * 3.0,
            (0.61 * t).fract() * 2.5,
            (0.83 * t).fract() * 2.0 - 0.01,
        );
        let f = Vec3::new(1.0 + 0.1 * t, -0.3 * t, 2e-3);
        let mut fresh = fluid.clone();
        fresh.spread(&[x], &[f]);
        let mut sum = [0.0f64; 3];
        for v in fresh.pending_force_field() {
            for a in 0..3 {
                sum[a] += v[a];
            }
        }
        for a in 0..3 {
            let back = units.force_from_lattice(sum[a]);
            let lattice = units.force_to_lattice(f[a]);
            // in lattice units the parts add up exactly, or within one rounding of the sum
            assert!(
                (sum[a] - lattice).abs() <= 2.0 * f64::EPSILON * lattice.abs(),
                "{s}/{a}: {} vs {lattice}",
                sum[a]
            );
            worst = worst.max((back - f[a]).abs() / f[a].abs().max(1e-300));
        }
    }
    assert!(worst < 1e-15, "relative {worst:e}");
    // and the fluid momentum gains exactly the spread force in one step (periodic box)
    let p0 = fluid.total_momentum();
    fluid.spread(&[Vec3::new(1.1, 0.7, 1.9)], &[Vec3::new(3e-3, -1e-3, 2e-3)]);
    fluid.step().unwrap();
    let dp = fluid.total_momentum() - p0;
    // momentum per step: force * tau
    let expect = Vec3::new(3e-3, -1e-3, 2e-3) * 0.2;
    assert!((dp - expect).norm() < 1e-14, "{dp:?} vs {expect:?}");
}

#[test]
fn trilinear_interpolation_reproduces_a_linear_field() {
    let params = FluidParams::new([8, 8, 8], 0.5, 0.1, 1.0, 0.2);
    let mut fluid = LbFluid::<f64>::new(params).unwrap();
    let field = |x: &Vec3| Vec3::new(0.01 * x[1], -0.02 * x[2] + 0.003 * x[0], 0.005);
    fluid.initialize_with(|x| (1.0, field(x)));
    for s in 0..50 {
        let t = s as f64;
        // stay between node centres 0.25 and 3.75 so that no periodic wrap is involved
        let x = Vec3::new(
            0.25 + 3.5 * (0.37 * t).fract(),
            0.25 + 3.5 * (0.71 * t).fract(),
            0.25 + 3.5 * (0.13 * t).fract(),
        );
        let u = velocity_at(&fluid, &x);
        assert!(
            (u - field(&x)).norm() < 1e-15,
            "{x:?}: {u:?} vs {:?}",
            field(&x)
        );
    }
}

#[test]
fn is_solid_follows_the_shapes() {
    let params = FluidParams::new([8, 8, 8], 1.0, 1.0, 1.0, 0.2).with_boundary(Boundary::fixed(
        Shape::Sphere {
            center: Vec3::new(4.0, 4.0, 4.0),
            radius: 2.0,
        },
    ));
    let fluid = LbFluid::<f64>::new(params).unwrap();
    assert!(fluid.is_solid(&Vec3::new(4.0, 5.9, 4.0)));
    assert!(!fluid.is_solid(&Vec3::new(4.0, 6.1, 4.0)));
    // boundary nodes report the wall velocity (zero) to the interpolation
    assert_eq!(
        velocity_at(&fluid, &Vec3::new(4.5, 4.5, 4.5)),
        Vec3::zeros()
    );
}

#[test]
fn a_negative_density_stops_the_step_naming_node_and_step() {
    let params = FluidParams::new([9, 5, 4], 1.0, 1.0, 1.0, 0.2);
    let mut fluid = LbFluid::<f64>::new(params).unwrap();
    fluid.run(3).unwrap();
    let idx = fluid.node_index([6, 2, 3]);
    let mut f = fluid.populations(idx);
    f[0] = -2.0;
    fluid.set_populations(idx, &f);
    let err = fluid.step().unwrap_err();
    assert_eq!(err.step, 4);
    assert_eq!(err.node, [6, 2, 3]);
    assert!(err.what.contains("density"), "{}", err.what);
    // and a NaN
    let mut fluid = LbFluid::<f32>::new(FluidParams::new([9, 5, 4], 1.0, 1.0, 1.0, 0.2)).unwrap();
    let idx = fluid.node_index([0, 4, 1]);
    let mut f = fluid.populations(idx);
    f[7] = f64::NAN;
    fluid.set_populations(idx, &f);
    let err = fluid.step().unwrap_err();
    assert_eq!((err.step, err.node), (1, [0, 4, 1]));
    assert!(err.to_string().contains("NaN"), "{err}");
}

#[test]
fn an_unstable_flow_is_detected() {
    // a strong vortex in a nearly inviscid BGK fluid blows up within a few thousand steps
    let n = 16;
    let params = FluidParams::new([n, n, 1], 1.0, 1.0, 1.0, 1e-5).with_collision(Collision::Bgk);
    let mut fluid = LbFluid::<f64>::new(params).unwrap();
    let k = 2.0 * std::f64::consts::PI / n as f64;
    fluid.initialize_with(|x| {
        (
            1.0,
            Vec3::new(
                -(k * x[0]).cos() * (k * x[1]).sin(),
                (k * x[0]).sin() * (k * x[1]).cos(),
                0.0,
            ) * 0.45,
        )
    });
    let err = fluid.run(20_000).unwrap_err();
    eprintln!("{err}");
    assert!(err.step < 20_000 && err.node[2] == 0);
    assert!(err.to_string().contains("hint"));
}

#[test]
fn check_refuses_tau_at_one_half_and_warns_about_fast_flow() {
    let bad = FluidParams::new([4, 4, 4], 1.0, 1.0, 1.0, 0.0);
    match bad.check() {
        Err(LbError::TauTooSmall { tau_plus, .. }) => assert_eq!(tau_plus, 0.5),
        other => panic!("expected TauTooSmall, got {other:?}"),
    }
    assert!(LbFluid::<f64>::new(bad).is_err());
    // a wall at 0.2 lattice units per step
    let fast = FluidParams::new([4, 6, 1], 1.0, 1.0, 1.0, 0.1).with_boundary(Boundary::moving(
        Shape::slab(1, 1.0, 5.0),
        Vec3::new(0.2, 0.0, 0.0),
    ));
    let report = fast.check().unwrap();
    assert!(
        report.warnings.iter().any(|w| w.contains("exceeds 0.1")),
        "{report}"
    );
    // a slab driven by a force: the estimate is f H^2 / (8 rho nu) in lattice units
    let slow = FluidParams::new([4, 12, 1], 0.5, 0.1, 1.0, 0.5)
        .with_body_force_density(Vec3::new(0.01, 0.0, 0.0))
        .with_boundary(Boundary::fixed(Shape::slab(1, 0.5, 5.5)));
    let r = slow.check().unwrap();
    let (f, h, rho, nu) = (r.body_force_density_lb[0], 10.0, r.density_lb, r.nu_lb);
    let expect = f * h * h / (8.0 * rho * nu);
    assert!((r.velocity_estimate_lb.unwrap() - expect).abs() < 1e-15);
    assert!((r.mach_estimate.unwrap() - expect * 3f64.sqrt()).abs() < 1e-15);
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    assert!((r.tau_plus - (3.0 * 0.5 * 0.1 / 0.25 + 0.5)).abs() < 1e-15);
    let text = r.to_string();
    assert!(
        text.contains("tau+ = 1.100000")
            && text.contains("wall y = 0.5")
            && text.contains("wall y = 5.5"),
        "{text}"
    );
}

#[test]
fn channel_with_a_seven_high_narrowing_is_flagged() {
    // 70 x 16 x 16 um channel (walls at y, z = 1 and 17 in a 70 x 18 x 18 box, agrid 1 um)
    // with a block leaving 7 um open above the bottom wall between x = 30 and 40
    let walls = Shape::Complement(Box::new(Shape::Cuboid {
        lower: Vec3::new(-1.0, 1.0, 1.0),
        upper: Vec3::new(71.0, 17.0, 17.0),
    }));
    let block = Shape::Cuboid {
        lower: Vec3::new(30.0, 8.0, 0.0),
        upper: Vec3::new(40.0, 18.0, 18.0),
    };
    let params = FluidParams::new([70, 18, 18], 1.0, 0.05, 1.0, 1.5)
        .with_body_force_density(Vec3::new(1e-3, 0.0, 0.0))
        .with_boundary(Boundary::fixed(walls))
        .with_boundary(Boundary::fixed(block));
    let r = params.check().unwrap();
    let fluid = LbFluid::<f64>::new(params).unwrap();
    let open_at = |x: usize| {
        (0..18)
            .flat_map(|k| (0..18).map(move |j| (j, k)))
            .filter(|&(j, k)| fluid.is_fluid_node(fluid.node_index([x, j, k])))
            .count()
    };
    assert_eq!(open_at(10), 16 * 16);
    assert_eq!(open_at(35), 7 * 16);
    let has = |axis: usize, pos: f64| r.walls.iter().any(|w| w.axis == axis && w.position == pos);
    assert!(
        has(1, 1.0)
            && has(1, 17.0)
            && has(2, 1.0)
            && has(2, 17.0)
            && has(1, 8.0)
            && has(0, 30.0)
            && has(0, 40.0),
        "{r}"
    );
    assert!(r.velocity_estimate_lb.is_some());
}
