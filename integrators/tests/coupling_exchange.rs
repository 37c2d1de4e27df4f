//! The LB fluid's exchange with points through any kernel (`LbFluid::interpolate_with`,
//! `LbFluid::spread_with`): the trilinear kernel gives the bits of `Fluid::interpolate` /
//! `Fluid::spread`, every kernel conserves the spread momentum and interpolates a linear
//! flow exactly, solid nodes in the support are kept (their wall velocity read, their part of
//! a force lost to the fluid), and the bits do not depend on the number of rayon threads.

use oif_core::Vec3;
use oif_core::fluid::Fluid;
use oif_integrators::coupling::kernels::{Kernel, KernelChoice, Peskin4, Roma3, Trilinear};
use oif_integrators::lb::{Boundary, FluidParams, LbFluid, Precision, Real, Shape, new_fluid};

/// Fixed-seed points and forces (an LCG is enough here).
fn points_and_forces(n: usize, box_len: [f64; 3], seed: u64) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut s = seed;
    let mut next = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut points = Vec::new();
    let mut forces = Vec::new();
    for _ in 0..n {
        points.push(Vec3::new(
            next() * box_len[0],
            next() * box_len[1],
            next() * box_len[2],
        ));
        forces.push(Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5) * 1e-4);
    }
    (points, forces)
}

fn bits(v: &[Vec3]) -> Vec<u64> {
    v.iter()
        .flat_map(|x| [x[0], x[1], x[2]].map(f64::to_bits))
        .collect()
}

fn trilinear_is_the_fluid_default<T: Real>() {
    let params = FluidParams::new([9, 7, 8], 0.8, 1.1, 1.3, 0.07).with_boundary(Boundary::moving(
        Shape::slab(1, 1.0, 4.8),
        Vec3::new(1e-3, 0.0, 0.0),
    ));
    let mut a = LbFluid::<T>::new(params.clone()).unwrap();
    let mut b = LbFluid::<T>::new(params).unwrap();
    let (points, forces) = points_and_forces(300, [7.2, 5.6, 6.4], 1);
    for _ in 0..3 {
        a.spread(&points, &forces);
        b.spread_with(Trilinear, &points, &forces);
        let pa: Vec<u64> = a
            .pending_force_field()
            .iter()
            .flatten()
            .map(|v| v.to_bits())
            .collect();
        let pb: Vec<u64> = b
            .pending_force_field()
            .iter()
            .flatten()
            .map(|v| v.to_bits())
            .collect();
        assert_eq!(pa, pb);
        a.step().unwrap();
        b.step().unwrap();
        let mut ua = vec![Vec3::zeros(); points.len()];
        let mut ub = ua.clone();
        a.interpolate(&points, &mut ua);
        b.interpolate_with(Trilinear, &points, &mut ub);
        assert_eq!(bits(&ua), bits(&ub));
    }
}

#[test]
fn the_trilinear_kernel_gives_the_bits_of_interpolate_and_spread() {
    trilinear_is_the_fluid_default::<f64>();
    trilinear_is_the_fluid_default::<f32>();
}

fn momentum_is_conserved<K: Kernel + Copy>(kernel: K, name: &str) {
    let params = FluidParams::new([10, 11, 12], 0.5, 1.0, 1.0, 0.05);
    let mut fluid = LbFluid::<f64>::new(params).unwrap();
    let (points, forces) = points_and_forces(200, [5.0, 5.5, 6.0], 2);
    let total: Vec3 = forces.iter().sum();
    let p0 = fluid.total_momentum();
    fluid.spread_with(kernel, &points, &forces);
    fluid.step().unwrap();
    let dp = fluid.total_momentum() - p0;
    let applied = fluid.applied_force();
    for a in 0..3 {
        assert!(
            (applied[a] - total[a]).abs() < 1e-14 * total.norm(),
            "{name}: applied {applied:?} vs spread {total:?}"
        );
        // one step of forcing adds F·tau of momentum (tau = 1)
        assert!(
            (dp[a] - total[a]).abs() < 1e-12 * total.norm(),
            "{name}: momentum change {dp:?} vs {total:?}"
        );
    }
}

#[test]
fn every_kernel_puts_the_spread_force_into_the_fluid_momentum() {
    momentum_is_conserved(Trilinear, "trilinear");
    momentum_is_conserved(Roma3, "roma3");
    momentum_is_conserved(Peskin4, "peskin4");
}

fn linear_flow_is_exact<K: Kernel + Copy>(kernel: K, name: &str) {
    let params = FluidParams::new([16, 16, 16], 1.0, 1.0, 1.0, 1.0 / 6.0);
    let mut fluid = LbFluid::<f64>::new(params).unwrap();
    let u = |x: &Vec3| Vec3::new(1e-4 * x[1] - 2e-5 * x[2], 3e-5 * x[0], 1e-4 + 4e-5 * x[2]);
    fluid.initialize_with(|x| (1.0, u(x)));
    // points whose support stays inside the box (the field is not periodic)
    let (points, _) = points_and_forces(200, [6.0, 6.0, 6.0], 3);
    let points: Vec<Vec3> = points
        .iter()
        .map(|p| p + Vec3::new(5.0, 5.0, 5.0))
        .collect();
    let mut out = vec![Vec3::zeros(); points.len()];
    fluid.interpolate_with(kernel, &points, &mut out);
    for (x, v) in points.iter().zip(&out) {
        let err = (v - u(x)).norm();
        assert!(err < 1e-15, "{name}: error {err:e} at {x:?}");
    }
}

#[test]
fn every_kernel_interpolates_a_linear_flow_exactly() {
    linear_flow_is_exact(Trilinear, "trilinear");
    linear_flow_is_exact(Roma3, "roma3");
    linear_flow_is_exact(Peskin4, "peskin4");
}

/// The weight the stencil of `x` puts on fluid nodes.
fn fluid_weight<K: Kernel>(fluid: &LbFluid<f64>, x: &Vec3) -> f64 {
    let st = K::stencil(x, fluid.units().agrid, fluid.grid());
    let w = K::interpolate(&st, |i, j, k| {
        let fluid_node = fluid.is_fluid_node(fluid.node_index([i, j, k]));
        [if fluid_node { 1.0 } else { 0.0 }, 0.0, 0.0]
    });
    w[0]
}

fn solid_nodes_are_kept<K: Kernel + Copy>(kernel: K, name: &str) {
    // walls below y = 1 and above y = 13: node row 0 and 13 are solid
    let params = FluidParams::new([8, 14, 8], 1.0, 1.0, 1.0, 1.0 / 6.0)
        .with_boundary(Boundary::fixed(Shape::slab(1, 1.0, 13.0)));
    let mut fluid = LbFluid::<f64>::new(params).unwrap();
    let u0 = Vec3::new(1e-3, -2e-4, 5e-4);
    fluid.initialize_with(|_| (1.0, u0));
    let x = Vec3::new(3.3, 1.7, 4.1);
    let w = fluid_weight::<K>(&fluid, &x);
    // the 3- and 4-point supports reach the wall row from y = 1.7; the trilinear one does not
    if name == "trilinear" {
        assert_eq!(w, 1.0);
    } else {
        assert!(w < 0.99, "{name}: the support misses the wall ({w})");
    }
    let mut v = [Vec3::zeros()];
    fluid.interpolate_with(kernel, &[x], &mut v);
    // the wall nodes weigh in with their velocity, zero: no renormalization
    assert!(
        (v[0] - u0 * w).norm() < 1e-12 * u0.norm(),
        "{name}: {:?} vs {:?}",
        v[0],
        u0 * w
    );
    // the part of a force on the wall nodes is kept in the field but does not act on the fluid
    let f = Vec3::new(1e-3, 2e-3, -1e-3);
    fluid.spread_with(kernel, &[x], &[f]);
    let pending: Vec3 = fluid
        .pending_force_field()
        .iter()
        .map(|p| Vec3::new(p[0], p[1], p[2]))
        .sum();
    assert!(
        (pending - f).norm() < 1e-14 * f.norm(),
        "{name}: {pending:?}"
    );
    fluid.step().unwrap();
    let applied = fluid.applied_force();
    assert!(
        (applied - f * w).norm() < 1e-14 * f.norm(),
        "{name}: applied {applied:?} vs {:?}",
        f * w
    );
}

#[test]
fn solid_nodes_in_the_support_are_kept_not_renormalized() {
    solid_nodes_are_kept(Trilinear, "trilinear");
    solid_nodes_are_kept(Roma3, "roma3");
    solid_nodes_are_kept(Peskin4, "peskin4");
}

fn run_in_pool<K: Kernel + Copy + Send + Sync>(threads: usize, kernel: K) -> Vec<u64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let params = FluidParams::new([23, 14, 12], 1.0, 1.0, 1.0, 0.05)
            .with_boundary(Boundary::fixed(Shape::slab(1, 1.0, 13.0)));
        let mut fluid = LbFluid::<f64>::new(params).unwrap();
        let (points, forces) = points_and_forces(500, [23.0, 14.0, 12.0], 4);
        let mut out = vec![Vec3::zeros(); points.len()];
        let mut all = Vec::new();
        for _ in 0..5 {
            fluid.spread_with(kernel, &points, &forces);
            fluid.step().unwrap();
            fluid.interpolate_with(kernel, &points, &mut out);
            all.extend(bits(&out));
        }
        all.extend((0..23 * 14 * 12).flat_map(|i| fluid.populations(i).map(f64::to_bits)));
        all
    })
}

#[test]
fn the_exchange_gives_the_same_bits_on_one_and_two_threads() {
    assert_eq!(run_in_pool(1, Roma3), run_in_pool(2, Roma3));
    assert_eq!(run_in_pool(1, Peskin4), run_in_pool(2, Peskin4));
    assert_eq!(run_in_pool(1, Trilinear), run_in_pool(2, Trilinear));
}

fn by_choice_is_with_kernel<T: Real, K: Kernel + Copy>(kernel: K, choice: KernelChoice) {
    let params = FluidParams::new([9, 8, 7], 1.0, 1.0, 1.0, 0.1)
        .with_boundary(Boundary::fixed(Shape::slab(2, 1.0, 6.0)));
    // one side through the concrete LbFluid, the other behind dyn LatticeFluid
    let mut typed = LbFluid::<T>::new(params.clone()).unwrap();
    let mut by = new_fluid(params, T::PRECISION).unwrap();
    let (points, forces) = points_and_forces(100, [9.0, 8.0, 7.0], 5);
    let mut out_typed = vec![Vec3::zeros(); points.len()];
    let mut out_by = out_typed.clone();
    for _ in 0..2 {
        typed.spread_with(kernel, &points, &forces);
        typed.step().unwrap();
        typed.interpolate_with(kernel, &points, &mut out_typed);
        by.spread_by(choice, &points, &forces);
        by.step().unwrap();
        by.interpolate_by(choice, &points, &mut out_by);
        assert_eq!(bits(&out_typed), bits(&out_by), "{choice} {}", T::PRECISION);
    }
}

#[test]
fn a_kernel_chosen_by_name_behind_dyn_gives_the_bits_of_the_typed_call() {
    for precision in [Precision::F64, Precision::F32] {
        let run = |choice: KernelChoice| match precision {
            Precision::F64 => match choice {
                KernelChoice::Trilinear => by_choice_is_with_kernel::<f64, _>(Trilinear, choice),
                KernelChoice::Roma3 => by_choice_is_with_kernel::<f64, _>(Roma3, choice),
                KernelChoice::Peskin4 => by_choice_is_with_kernel::<f64, _>(Peskin4, choice),
            },
            Precision::F32 => match choice {
                KernelChoice::Trilinear => by_choice_is_with_kernel::<f32, _>(Trilinear, choice),
                KernelChoice::Roma3 => by_choice_is_with_kernel::<f32, _>(Roma3, choice),
                KernelChoice::Peskin4 => by_choice_is_with_kernel::<f32, _>(Peskin4, choice),
            },
        };
        for choice in KernelChoice::ALL {
            assert_eq!(choice.name().parse::<KernelChoice>().unwrap(), choice);
            run(choice);
        }
    }
}
