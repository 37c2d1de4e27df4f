//! The fluid's batched exchange with points (`Fluid::interpolate`, `Fluid::spread`) and its
//! state snapshots (`Fluid::save_state`, `Fluid::restore_state`).
//!
//! The batched calls are checked bit for bit against the per-point trilinear code they
//! replaced (`velocity_at`, `spread_force`, kept here as the reference), and a snapshot against
//! an uninterrupted run, for both storage precisions.

use oif_core::Vec3;
use oif_core::fluid::{Fluid, FluidSnapshot, Populations};
use oif_integrators::lb::{Boundary, FluidParams, LbFluid, Real, Shape};

/// The per-point trilinear stencil as `LbFluid` computed it before the batched interface.
fn reference_stencil(x: &Vec3, agrid: f64, n: [usize; 3]) -> [[(usize, f64, f64); 2]; 3] {
    let mut out = [[(0usize, 0.0f64, 0.0f64); 2]; 3];
    for a in 0..3 {
        let s = x[a] / agrid - 0.5;
        let fl = s.floor();
        let t = s - fl;
        let i0 = (fl as i64).rem_euclid(n[a] as i64) as usize;
        let i1 = (i0 + 1) % n[a];
        out[a] = [(i0, 1.0 - t, t), (i1, t, 1.0 - t)];
    }
    out
}

/// The former `Fluid::velocity_at`.
fn reference_velocity_at<T: Real>(fl: &LbFluid<T>, x: &Vec3) -> Vec3 {
    let st = reference_stencil(x, fl.units().agrid, fl.grid());
    let mut u = [0.0; 3];
    for &(k, wz, _) in &st[2] {
        for &(j, wy, _) in &st[1] {
            for &(i, wx, _) in &st[0] {
                let w = wx * wy * wz;
                if w == 0.0 {
                    continue;
                }
                let (_, v) = fl.node_state_lb(fl.node_index([i, j, k]));
                for a in 0..3 {
                    u[a] += w * v[a];
                }
            }
        }
    }
    let un = fl.units();
    Vec3::new(
        un.velocity_from_lattice(u[0]),
        un.velocity_from_lattice(u[1]),
        un.velocity_from_lattice(u[2]),
    )
}

fn reference_split(v: f64, t: f64) -> (f64, f64) {
    if t <= 0.5 {
        let a = v * (1.0 - t);
        (a, v - a)
    } else {
        let b = v * t;
        (v - b, b)
    }
}

/// The former `Fluid::spread_force`, into a dense field of its own.
fn reference_spread_force<T: Real>(
    fl: &LbFluid<T>,
    field: &mut [[f64; 3]],
    x: &Vec3,
    force: &Vec3,
) {
    let un = fl.units();
    let st = reference_stencil(x, un.agrid, fl.grid());
    let f = [
        un.force_to_lattice(force[0]),
        un.force_to_lattice(force[1]),
        un.force_to_lattice(force[2]),
    ];
    let (tz, ty, tx) = (st[2][1].1, st[1][1].1, st[0][1].1);
    for a in 0..3 {
        let (z0, z1) = reference_split(f[a], tz);
        for (k, fz) in [(st[2][0].0, z0), (st[2][1].0, z1)] {
            let (y0, y1) = reference_split(fz, ty);
            for (j, fy) in [(st[1][0].0, y0), (st[1][1].0, y1)] {
                let (x0, x1) = reference_split(fy, tx);
                for (i, fx) in [(st[0][0].0, x0), (st[0][1].0, x1)] {
                    if fx != 0.0 {
                        let mut v = [0.0; 3];
                        v[a] = fx;
                        let idx = fl.node_index([i, j, k]);
                        for b in 0..3 {
                            field[idx][b] += v[b];
                        }
                    }
                }
            }
        }
    }
}

/// A sheared, forced fluid in a box with a wall and a sphere (agrid 0.5, tau 0.2).
fn flowing<T: Real>() -> LbFluid<T> {
    let params = FluidParams::new([9, 7, 6], 0.5, 0.2, 1.0, 0.1)
        .with_body_force_density(Vec3::new(1e-3, 0.0, 2e-4))
        .with_boundary(Boundary::fixed(Shape::HalfSpace {
            normal: Vec3::new(0.0, 1.0, 0.0),
            offset: 0.5,
        }))
        .with_boundary(Boundary::moving(
            Shape::Sphere {
                center: Vec3::new(2.5, 2.0, 1.5),
                radius: 0.6,
            },
            Vec3::new(0.0, 0.0, 0.01),
        ));
    let mut fluid = LbFluid::<T>::new(params).unwrap();
    fluid.initialize_with(|x| {
        (
            1.0 + 0.01 * (1.3 * x[2]).sin(),
            Vec3::new(0.02 * (0.9 * x[1]).cos(), 0.01 * (1.7 * x[0]).sin(), 0.0),
        )
    });
    fluid
}

/// Points all over the box, across the periodic edges and on node centres.
fn points(n: usize, seed: f64) -> Vec<Vec3> {
    (0..n)
        .map(|s| {
            let t = s as f64 + seed;
            Vec3::new(
                (0.37 * t).fract() * 5.0 - 0.3,
                (0.61 * t).fract() * 3.5,
                if s % 5 == 0 {
                    0.25 + 0.5 * (s % 6) as f64
                } else {
                    (0.83 * t).fract() * 3.0 + 0.1
                },
            )
        })
        .collect()
}

fn forces(n: usize) -> Vec<Vec3> {
    (0..n)
        .map(|s| {
            let t = s as f64;
            Vec3::new(1e-3 * (1.0 + 0.1 * t), -3e-4 * t, 2e-5 * (0.3 * t).sin())
        })
        .collect()
}

fn bits(v: &[Vec3]) -> Vec<[u64; 3]> {
    v.iter()
        .map(|u| [u.x.to_bits(), u.y.to_bits(), u.z.to_bits()])
        .collect()
}

fn field_bits(v: &[[f64; 3]]) -> Vec<[u64; 3]> {
    v.iter().map(|u| u.map(f64::to_bits)).collect()
}

fn interpolation_matches_the_per_point_reference<T: Real>() {
    let mut fluid = flowing::<T>();
    // a spread force and a few steps, so that the velocity includes the half force
    let x = points(40, 0.5);
    fluid.spread(&x, &forces(40));
    fluid.run(3).unwrap();
    fluid.spread(&x[..7], &forces(7));
    fluid.step().unwrap();
    let x = points(300, 0.0);
    let mut batched = vec![Vec3::zeros(); x.len()];
    fluid.interpolate(&x, &mut batched);
    let reference: Vec<Vec3> = x.iter().map(|p| reference_velocity_at(&fluid, p)).collect();
    assert_eq!(bits(&batched), bits(&reference), "{}", T::NAME);
    // and one point at a time through the same interface
    for (p, u) in x.iter().zip(&batched) {
        let mut one = [Vec3::zeros()];
        fluid.interpolate(std::slice::from_ref(p), &mut one);
        assert_eq!(bits(&one), bits(std::slice::from_ref(u)));
    }
}

#[test]
fn batched_interpolation_equals_the_per_point_interpolation_bit_for_bit() {
    interpolation_matches_the_per_point_reference::<f64>();
    interpolation_matches_the_per_point_reference::<f32>();
}

fn spreading_matches_the_per_point_reference<T: Real>() {
    let x = points(250, 0.25);
    let f = forces(250);
    let mut batched = flowing::<T>();
    batched.spread(&x[..100], &f[..100]);
    batched.spread(&x[100..], &f[100..]);
    let [nx, ny, nz] = batched.grid();
    let mut reference = vec![[0.0; 3]; nx * ny * nz];
    for (p, q) in x.iter().zip(&f) {
        reference_spread_force(&batched, &mut reference, p, q);
    }
    assert_eq!(
        field_bits(batched.pending_force_field()),
        field_bits(&reference),
        "{}",
        T::NAME
    );
    // one point per call gives the same field
    let mut single = flowing::<T>();
    for (p, q) in x.iter().zip(&f) {
        single.spread(std::slice::from_ref(p), std::slice::from_ref(q));
    }
    assert_eq!(
        field_bits(single.pending_force_field()),
        field_bits(batched.pending_force_field())
    );
    // and the stepped populations agree
    batched.step().unwrap();
    single.step().unwrap();
    for idx in 0..nx * ny * nz {
        assert_eq!(
            batched.populations(idx).map(f64::to_bits),
            single.populations(idx).map(f64::to_bits)
        );
    }
}

#[test]
fn batched_spreading_equals_the_per_point_spreading_bit_for_bit() {
    spreading_matches_the_per_point_reference::<f64>();
    spreading_matches_the_per_point_reference::<f32>();
}

#[test]
fn spreading_a_batch_conserves_the_total_force() {
    let mut fluid = flowing::<f64>();
    let units = fluid.units();
    let x = points(500, 0.75);
    let f = forces(500);
    fluid.spread(&x, &f);
    let mut spread = [0.0f64; 3];
    for v in fluid.pending_force_field() {
        for a in 0..3 {
            spread[a] += v[a];
        }
    }
    for a in 0..3 {
        let applied: f64 = f.iter().map(|q| units.force_to_lattice(q[a])).sum();
        let scale: f64 = f.iter().map(|q| units.force_to_lattice(q[a]).abs()).sum();
        // every point's parts sum to its force exactly; only the two sums round differently
        assert!(
            (spread[a] - applied).abs() <= 1e3 * f64::EPSILON * scale,
            "component {a}: spread {} vs applied {applied}",
            spread[a]
        );
    }
    // one point: the parts sum to the force exactly
    let mut one = flowing::<f64>();
    let q = Vec3::new(3e-3, -1e-3, 7e-4);
    one.spread(&[Vec3::new(1.3, 2.9, 0.1)], &[q]);
    let mut parts = [Vec::new(), Vec::new(), Vec::new()];
    for v in one.pending_force_field() {
        for a in 0..3 {
            if v[a] != 0.0 {
                parts[a].push(v[a]);
            }
        }
    }
    for a in 0..3 {
        assert_eq!(parts[a].len(), 8, "component {a}");
        let lattice = units.force_to_lattice(q[a]);
        let sum: f64 = parts[a].iter().sum();
        assert!(
            (sum - lattice).abs() <= 4.0 * f64::EPSILON * lattice.abs(),
            "component {a}: {sum} vs {lattice}"
        );
    }
}

/// Every population's bits, the velocity field and the boundary forces.
fn state_bits<T: Real>(fl: &LbFluid<T>) -> (Vec<u64>, Vec<[u64; 3]>, Vec<[u64; 3]>) {
    let [nx, ny, nz] = fl.grid();
    let pops = (0..nx * ny * nz)
        .flat_map(|idx| fl.populations(idx).map(f64::to_bits))
        .collect();
    let velocity = fl
        .velocity_field()
        .iter()
        .map(|u| u.map(f64::to_bits))
        .collect();
    let walls = (0..2)
        .map(|b| {
            let f = fl.boundary_force(b);
            [f.x.to_bits(), f.y.to_bits(), f.z.to_bits()]
        })
        .collect();
    (pops, velocity, walls)
}

fn restore_continues_bit_for_bit<T: Real>() {
    let mut fluid = flowing::<T>();
    let x = points(30, 0.1);
    let f = forces(30);
    // an odd step count, a last-step force field and a pending one
    fluid.spread(&x, &f);
    fluid.run(3).unwrap();
    fluid.spread(&x[..11], &f[..11]);
    fluid.step().unwrap();
    fluid.spread(&x[3..], &f[3..]);
    let mut snap = FluidSnapshot::default();
    fluid.save_state(&mut snap);
    assert_eq!(snap.steps, 4);
    assert!(!snap.pending_nodes.is_empty() && !snap.last_nodes.is_empty());
    let at_save = state_bits(&fluid);
    // the uninterrupted run
    fluid.step().unwrap();
    fluid.spread(&x, &f);
    fluid.run(2).unwrap();
    let expected = state_bits(&fluid);
    let steps = fluid.steps();
    // rewind the same fluid, then a fresh one built from the same parameters
    fluid.restore_state(&snap).unwrap();
    assert_eq!(state_bits(&fluid), at_save, "{}", T::NAME);
    let mut fresh = LbFluid::<T>::new(fluid.params().clone()).unwrap();
    fresh.restore_state(&snap).unwrap();
    assert_eq!(state_bits(&fresh), at_save, "{}", T::NAME);
    for fl in [&mut fluid, &mut fresh] {
        fl.step().unwrap();
        fl.spread(&x, &f);
        fl.run(2).unwrap();
        assert_eq!(fl.steps(), steps);
        assert_eq!(state_bits(fl), expected, "{}", T::NAME);
    }
}

#[test]
fn save_step_restore_step_gives_the_same_bits() {
    restore_continues_bit_for_bit::<f64>();
    restore_continues_bit_for_bit::<f32>();
}

#[test]
fn a_snapshot_listing_only_its_forced_nodes_restores_the_same_state() {
    // Earlier saves listed the touched nodes one by one (some twice), not whole rows: such a
    // list, in any order, restores the same field and the same continuation.
    let mut fluid = flowing::<f64>();
    let x = points(30, 0.3);
    let f = forces(30);
    fluid.spread(&x, &f);
    fluid.step().unwrap();
    fluid.spread(&x[5..], &f[5..]);
    let mut snap = FluidSnapshot::default();
    fluid.save_state(&mut snap);
    let mut old = snap.clone();
    for (nodes, forces) in [
        (&mut old.pending_nodes, &snap.pending_forces),
        (&mut old.last_nodes, &snap.last_forces),
    ] {
        let mut forced: Vec<u32> = nodes
            .iter()
            .copied()
            .filter(|&i| forces[i as usize] != [0.0; 3])
            .collect();
        assert!(forced.len() < nodes.len(), "whole rows are listed");
        forced.reverse();
        forced.push(forced[0]);
        *nodes = forced;
    }
    let mut a = LbFluid::<f64>::new(fluid.params().clone()).unwrap();
    let mut b = LbFluid::<f64>::new(fluid.params().clone()).unwrap();
    a.restore_state(&snap).unwrap();
    b.restore_state(&old).unwrap();
    assert_eq!(state_bits(&a), state_bits(&b));
    for fl in [&mut a, &mut b] {
        fl.step().unwrap();
        fl.spread(&x, &f);
        fl.run(2).unwrap();
    }
    assert_eq!(state_bits(&a), state_bits(&b));
    // and the two save the same list again
    let (mut sa, mut sb) = (FluidSnapshot::default(), FluidSnapshot::default());
    a.save_state(&mut sa);
    b.save_state(&mut sb);
    assert_eq!(sa.pending_nodes, sb.pending_nodes);
}

#[test]
fn a_snapshot_without_forces_restores_an_unforced_fluid() {
    let mut fluid = flowing::<f64>();
    fluid.run(2).unwrap();
    let mut snap = FluidSnapshot::default();
    fluid.save_state(&mut snap);
    assert!(snap.pending_forces.is_empty() && snap.pending_nodes.is_empty());
    fluid.step().unwrap();
    let expected = state_bits(&fluid);
    // a force spread after the save is gone after the restore
    fluid.spread(&points(5, 0.0), &forces(5));
    fluid.restore_state(&snap).unwrap();
    assert!(fluid.pending_force_field().iter().all(|v| *v == [0.0; 3]));
    fluid.step().unwrap();
    assert_eq!(state_bits(&fluid), expected);
}

#[test]
fn saving_again_reuses_the_snapshot_buffers() {
    let mut fluid = flowing::<f32>();
    fluid.spread(&points(9, 0.0), &forces(9));
    let mut snap = FluidSnapshot::default();
    fluid.save_state(&mut snap);
    let pointer = |s: &FluidSnapshot| match &s.populations {
        Populations::F32(v) => (v.as_ptr() as usize, s.pending_forces.as_ptr() as usize),
        Populations::F64(_) => panic!("an f32 fluid saves f32 populations"),
    };
    let before = pointer(&snap);
    fluid.step().unwrap();
    fluid.spread(&points(9, 0.5), &forces(9));
    fluid.save_state(&mut snap);
    assert_eq!(pointer(&snap), before);
    assert_eq!(snap.steps, 1);
}

#[test]
fn a_snapshot_of_another_grid_precision_or_boundary_set_is_refused() {
    let mut snap = FluidSnapshot::default();
    flowing::<f64>().save_state(&mut snap);
    // another precision
    let mut single = flowing::<f32>();
    let before = state_bits(&single);
    let err = single.restore_state(&snap).unwrap_err();
    assert!(
        err.what.contains("f64") && err.what.contains("f32"),
        "{err}"
    );
    assert_eq!(
        state_bits(&single),
        before,
        "a refused restore changes nothing"
    );
    // another grid
    let mut other = LbFluid::<f64>::new(FluidParams::new([4, 4, 4], 0.5, 0.2, 1.0, 0.1)).unwrap();
    let err = other.restore_state(&snap).unwrap_err();
    assert!(err.to_string().contains("populations"), "{err}");
    // another set of boundaries on the same grid
    let mut walls = flowing::<f64>();
    let mut p = walls.params().clone();
    p.boundaries.pop();
    let mut fewer = LbFluid::<f64>::new(p).unwrap();
    let err = fewer.restore_state(&snap).unwrap_err();
    assert!(err.what.contains("boundaries"), "{err}");
    // a damaged force field
    snap.pending_nodes.push(u32::MAX);
    snap.pending_forces = vec![[0.0; 3]; 9 * 7 * 6];
    let err = walls.restore_state(&snap).unwrap_err();
    assert!(err.what.contains("outside the grid"), "{err}");
}
