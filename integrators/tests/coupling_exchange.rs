//! The LB fluid's exchange with points through any kernel (`LbFluid::interpolate_with`,
//! `LbFluid::spread_with`): the trilinear kernel gives the bits of `Fluid::interpolate` /
//! `Fluid::spread`, every kernel conserves the spread momentum and interpolates a linear
//! flow exactly, solid nodes in the support are kept (their wall velocity read, their part of
//! a force lost to the fluid), and the bits do not depend on the number of rayon threads: a
//! batch large enough for the parallel path gives the bits of the per-point serial loop (the
//! reference below) on one and two threads.

use oif_core::Vec3;
use oif_core::fluid::{Fluid, FluidSnapshot};
use oif_integrators::coupling::kernels::{Kernel, KernelChoice, Peskin4, Roma3, Trilinear};
use oif_integrators::lb::exchange::{PARALLEL_MIN_NODES, worth_parallel};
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

/// Points all over a box of `n` nodes (spacing `a`), a third of them within half a spacing of
/// a periodic face or beyond it, with forces.
fn edge_points(count: usize, n: [usize; 3], a: f64, seed: u64) -> (Vec<Vec3>, Vec<Vec3>) {
    let len = n.map(|n| n as f64 * a);
    let (mut points, forces) = points_and_forces(count, len, seed);
    for (m, p) in points.iter_mut().enumerate().filter(|(m, _)| m % 3 == 0) {
        // on a face, axis m % 9 / 3, just inside, just outside or a box length away
        let axis = m % 9 / 3;
        let near = [
            0.01,
            -0.3,
            0.49,
            len[axis] - 0.2,
            len[axis] + 0.3,
            -len[axis],
        ][m % 6];
        p[axis] = near * if m % 2 == 0 { 1.0 } else { a.min(1.0) };
    }
    (points, forces)
}

/// The per-point serial interpolation: every stencil node's velocity from its populations.
fn reference_interpolate<T: Real, K: Kernel>(fl: &LbFluid<T>, points: &[Vec3]) -> Vec<Vec3> {
    let u = fl.units();
    points
        .iter()
        .map(|x| {
            let st = K::stencil(x, u.agrid, fl.grid());
            let v = K::interpolate(&st, |i, j, k| fl.node_state_lb(fl.node_index([i, j, k])).1);
            Vec3::new(
                u.velocity_from_lattice(v[0]),
                u.velocity_from_lattice(v[1]),
                u.velocity_from_lattice(v[2]),
            )
        })
        .collect()
}

/// The per-point serial spreading: each part added into a dense field in point order.
fn reference_spread<T: Real, K: Kernel>(
    fl: &LbFluid<T>,
    points: &[Vec3],
    forces: &[Vec3],
    field: &mut [[f64; 3]],
) {
    let u = fl.units();
    for (x, f) in points.iter().zip(forces) {
        let st = K::stencil(x, u.agrid, fl.grid());
        let f = [0, 1, 2].map(|a| u.force_to_lattice(f[a]));
        K::spread(&st, f, |i, j, k, part| {
            let idx = fl.node_index([i, j, k]);
            for a in 0..3 {
                field[idx][a] += part[a];
            }
        });
    }
}

fn field_bits(field: &[[f64; 3]]) -> Vec<u64> {
    field.iter().flatten().map(|v| v.to_bits()).collect()
}

/// What a run of the exchange on `threads` threads produced: interpolated velocities, the
/// pending fields, the touched nodes the snapshots list and the final populations.
struct Outcome {
    velocities: Vec<u64>,
    fields: Vec<u64>,
    touched: Vec<Vec<u32>>,
    populations: Vec<u64>,
}

/// Several steps of spread, step, interpolate of a batch large enough for the parallel path,
/// in a sheared channel (walls at y < 1 and y > 13), each call checked against the reference.
fn large_batch<T: Real, K: Kernel + Copy + Send + Sync>(kernel: K, threads: usize) -> Outcome {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let n = [21, 14, 11];
        let params = FluidParams::new(n, 1.0, 1.0, 1.0, 0.05).with_boundary(Boundary::moving(
            Shape::slab(1, 1.0, 13.0),
            Vec3::new(2e-3, 0.0, -1e-3),
        ));
        let mut fluid = LbFluid::<T>::new(params).unwrap();
        let (points, forces) = edge_points(3000, n, 1.0, 7);
        assert!(points.len() * K::NODES >= PARALLEL_MIN_NODES);
        assert_eq!(worth_parallel(points.len(), K::NODES), threads > 1);
        let mut out = vec![Vec3::zeros(); points.len()];
        let mut reference = vec![[0.0; 3]; fluid.grid().iter().product()];
        let mut snapshot = FluidSnapshot::default();
        let mut outcome = Outcome {
            velocities: Vec::new(),
            fields: Vec::new(),
            touched: Vec::new(),
            populations: Vec::new(),
        };
        for step in 0..3 {
            // two batches before a step: the second adds onto the first's field
            let half = points.len() / 2 + step;
            reference.iter_mut().for_each(|r| *r = [0.0; 3]);
            for range in [0..half, half..points.len()] {
                fluid.spread_with(kernel, &points[range.clone()], &forces[range.clone()]);
                reference_spread::<T, K>(
                    &fluid,
                    &points[range.clone()],
                    &forces[range],
                    &mut reference,
                );
            }
            assert!(
                field_bits(fluid.pending_force_field()) == field_bits(&reference),
                "{threads} threads, step {step}: the field is not the serial loop's"
            );
            fluid.save_state(&mut snapshot);
            let listed = &snapshot.pending_nodes;
            let mut once = listed.clone();
            once.sort_unstable();
            once.dedup();
            assert_eq!(once.len(), listed.len(), "a touched node is listed once");
            let touched =
                (0..reference.len() as u32).filter(|&i| reference[i as usize] != [0.0; 3]);
            assert!(touched.into_iter().all(|i| once.binary_search(&i).is_ok()));
            outcome
                .fields
                .extend(field_bits(fluid.pending_force_field()));
            outcome.touched.push(listed.clone());
            // what acts on the fluid is the field on its fluid nodes
            let on_fluid = (0..reference.len())
                .filter(|&i| fluid.is_fluid_node(i))
                .fold([0.0; 3], |s, i| [0, 1, 2].map(|a| s[a] + reference[i][a]));
            fluid.step().unwrap();
            let applied = fluid.applied_force();
            for a in 0..3 {
                let err = (applied[a] - on_fluid[a]).abs();
                assert!(
                    err <= 1e-15 * on_fluid[a].abs().max(1e-9),
                    "applied {applied:?}"
                );
            }
            fluid.interpolate_with(kernel, &points, &mut out);
            assert!(
                bits(&out) == bits(&reference_interpolate::<T, K>(&fluid, &points)),
                "{threads} threads, step {step}: the velocities are not the serial loop's"
            );
            outcome.velocities.extend(bits(&out));
        }
        let nodes: usize = fluid.grid().iter().product();
        outcome.populations = (0..nodes)
            .flat_map(|i| fluid.populations(i).map(f64::to_bits))
            .collect();
        outcome
    })
}

#[test]
fn a_large_batch_gives_the_serial_loops_bits_on_one_and_two_threads() {
    fn both<T: Real, K: Kernel + Copy + Send + Sync>(kernel: K) {
        let (one, two) = (
            large_batch::<T, K>(kernel, 1),
            large_batch::<T, K>(kernel, 2),
        );
        let name = std::any::type_name::<K>();
        assert!(
            one.velocities == two.velocities,
            "{name}: velocities differ"
        );
        assert!(one.fields == two.fields, "{name}: pending fields differ");
        assert!(one.touched == two.touched, "{name}: touched lists differ");
        assert!(
            one.populations == two.populations,
            "{name}: populations differ"
        );
    }
    both::<f64, _>(Trilinear);
    both::<f64, _>(Roma3);
    both::<f64, _>(Peskin4);
    both::<f32, _>(Peskin4);
}

/// Spreads a large batch on `threads` threads and returns the sum of the pending field.
fn spread_sum<K: Kernel + Copy + Send + Sync>(
    kernel: K,
    threads: usize,
    points: &[Vec3],
    forces: &[Vec3],
) -> Vec3 {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        // spacing 0.5, tau 0.25: the lattice force is F tau^2 / a = F / 8
        let params = FluidParams::new([12, 10, 9], 0.5, 0.25, 1.0, 0.1);
        let mut fluid = LbFluid::<f64>::new(params).unwrap();
        fluid.spread_with(kernel, points, forces);
        let s = fluid
            .pending_force_field()
            .iter()
            .fold([0.0; 3], |s, p| [0, 1, 2].map(|a| s[a] + p[a]));
        Vec3::new(s[0], s[1], s[2]) * 8.0
    })
}

#[test]
fn the_parts_of_a_large_batch_sum_to_the_spread_force() {
    let (points, forces) = edge_points(4000, [12, 10, 9], 0.5, 8);
    let total: Vec3 = forces.iter().sum();
    let scale: f64 = forces.iter().map(|f| f.norm()).sum();
    for (name, threads) in [("1 thread", 1), ("2 threads", 2)] {
        for (kernel, sum) in [
            (
                "trilinear",
                spread_sum(Trilinear, threads, &points, &forces),
            ),
            ("roma3", spread_sum(Roma3, threads, &points, &forces)),
            ("peskin4", spread_sum(Peskin4, threads, &points, &forces)),
        ] {
            // every part is F w_n to rounding; the sums round once per part
            let err = (sum - total).norm();
            assert!(
                err < 1e-14 * scale,
                "{kernel}, {name}: {err:e} of {scale:e}"
            );
        }
    }
}

fn odd_positions_read_what_the_per_point_loop_reads<K: Kernel + Copy>(kernel: K, name: &str) {
    let mut fl = LbFluid::<f64>::new(FluidParams::new([9, 8, 7], 1.0, 1.0, 1.0, 0.1)).unwrap();
    fl.initialize_with(|x| (1.0, Vec3::new(1e-3 * x.y, -2e-3 * x.z, 5e-4 * x.x)));
    // non-finite, huge, negative and far-outside coordinates: the nodes the interpolation
    // computes are the ones the stencils read (debug builds assert it), and the values are
    // the per-point loop's
    let odd = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e300,
        -1e300,
        4_503_599_627_370_497.0,
        -3.7,
        -1e-300,
        8.999_999_999_999_998,
        123.4,
    ];
    let points: Vec<Vec3> = (0..odd.len() * 3)
        .map(|m| {
            let mut p = Vec3::new(2.5, 3.25, 1.75);
            p[m % 3] = odd[m / 3];
            p
        })
        .collect();
    let mut out = vec![Vec3::zeros(); points.len()];
    fl.interpolate_with(kernel, &points, &mut out);
    let want = reference_interpolate::<f64, K>(&fl, &points);
    for ((p, o), w) in points.iter().zip(&out).zip(&want) {
        for a in 0..3 {
            let same = o[a].to_bits() == w[a].to_bits() || (o[a].is_nan() && w[a].is_nan());
            assert!(same, "{name} at {p:?}: {o:?} vs {w:?}");
        }
    }
}

#[test]
fn non_finite_and_huge_positions_interpolate_as_the_per_point_loop() {
    odd_positions_read_what_the_per_point_loop_reads(Trilinear, "trilinear");
    odd_positions_read_what_the_per_point_loop_reads(Roma3, "roma3");
    odd_positions_read_what_the_per_point_loop_reads(Peskin4, "peskin4");
}
