//! Multi-rate stepping (`forces_every: k`, `scenarios/src/sim/plan.rs`): the objects' forces
//! and the interactions are evaluated at steps 0, k, 2k, .. and held in between while the
//! fluid, the coupling and the integrator run every step; the held steps apply exactly the
//! forces of the last evaluation; the bits do not depend on the thread count or on whether
//! the objects run in parallel; a restore of the mark replays held steps to the same bits;
//! and the difference from k = 1 vanishes at k = 1 and grows with k (∝ k − 1 far from the
//! stability limit).

use oif_core::Vec3;
use oif_scenarios::{LoadOptions, Scene, SceneSource, load};

fn scene(text: &str) -> Scene {
    load(
        &SceneSource::from_text("multirate", text.to_string()),
        &LoadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// Four cells carried by a body-force flow between two walls (immersed boundary), each with
/// its walls, in contact through the soft-sphere interaction, evaluated every `k` steps.
fn coupled(k: u64) -> String {
    let cell = |i: usize, x: f64, y: f64| {
        format!(
            "(name: \"c{i}\", mesh: icosphere(level: 2, radius: 2.4), place: (translate: ({x}, {y}, 6.0)),
              deform: [scale(factors: (1.1, 1.0, 0.90909))],
              moduli: [stretching(ks: 0.1), bending(kb: 0.01), local_area_proportional(kal: 0.1),
                       global_area_uniform(kag: 0.1), volume_uniform(kv: 0.5)],
              walls: soft_sphere(a: 1e-3, n: 1.2, cutoff: 1.0))"
        )
    };
    format!(
        "(fluid: (grid: (20, 12, 12), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1666666,
                  body_force_density: (1e-3, 0.0, 0.0)),
          coupling: immersed_boundary(kernel: trilinear),
          boundaries: [(shape: wall(normal: (0.0, 0.0, 1.0), offset: 1.0)),
                       (shape: wall(normal: (0.0, 0.0, -1.0), offset: -11.0))],
          objects: [{}, {}, {}, {}],
          interactions: [soft_sphere(a: 1e-3, n: 1.2, cutoff: 0.4)],
          forces_every: {k},
          stop: steps(100), record: (vtk: false))",
        cell(0, 3.0, 3.0),
        cell(1, 8.4, 3.0),
        cell(2, 3.0, 8.6),
        cell(3, 8.4, 8.6)
    )
}

/// Two cells dragged by the friction coupling (whose drag is added to the held forces at every
/// step) under Verlet, the fluid stepping every second step.
fn friction(k: u64) -> String {
    let cell = |i: usize, y: f64| {
        format!(
            "(name: \"c{i}\", mesh: icosphere(level: 2, radius: 2.4), place: (translate: (5.0, {y}, 6.0)),
              deform: [scale(factors: (1.1, 1.0, 0.90909))],
              moduli: [stretching(ks: 0.1), bending(kb: 0.01), local_area_proportional(kal: 0.1),
                       global_area_uniform(kag: 0.5), volume_uniform(kv: 2.5)],
              mass: 1.0, walls: soft_sphere(a: 1e-3, n: 1.2, cutoff: 1.0))"
        )
    };
    format!(
        "(fluid: (grid: (20, 14, 12), agrid: 1.0, tau: 0.1, density: 1.0, kinematic_viscosity: 1.5,
                  body_force_density: (2e-2, 0.0, 0.0)),
          coupling: friction(gamma: 1.5),
          boundaries: [(shape: wall(normal: (0.0, 0.0, 1.0), offset: 1.0)),
                       (shape: wall(normal: (0.0, 0.0, -1.0), offset: -11.0))],
          objects: [{}, {}],
          interactions: [soft_sphere(a: 1e-3, n: 1.2, cutoff: 0.4)],
          integrator: verlet(), dt: 0.05, forces_every: {k},
          stop: steps(100), record: (vtk: false))",
        cell(0, 3.5),
        cell(1, 9.5)
    )
}

fn bits(v: &[Vec3]) -> Vec<u64> {
    v.iter()
        .flat_map(|x| x.iter().map(|c| c.to_bits()))
        .collect()
}

/// Positions, velocities, forces and the fluid's velocity field, as bits.
fn state_bits(s: &Scene) -> Vec<u64> {
    let p = s.sim.particles();
    let mut v = bits(&p.positions);
    v.extend(bits(&p.velocities));
    v.extend(bits(&p.forces));
    if let Some(f) = s.sim.fluid() {
        v.extend(
            f.lattice
                .velocity_field()
                .iter()
                .flatten()
                .map(|c| c.to_bits()),
        );
    }
    v
}

fn step(s: &mut Scene, n: usize) {
    for _ in 0..n {
        s.sim.step().unwrap_or_else(|u| panic!("{u}"));
    }
}

fn effect_runs(s: &Scene, prefix: &str) -> Vec<u64> {
    let plan = s.sim.plan();
    plan.effects()
        .iter()
        .zip(s.sim.effect_runs())
        .filter(|(e, _)| e.name.starts_with(prefix))
        .map(|(_, &r)| r)
        .collect()
}

#[test]
fn held_steps_apply_the_last_evaluated_forces_and_run_no_object_effect() {
    let mut s = scene(&coupled(3));
    assert_eq!(s.sim.plan().forces_every(), 3);
    step(&mut s, 1);
    // The immersed boundary spreads the forces without changing them: after a held step the
    // node forces are the evaluated ones, bit for bit, though the nodes moved.
    let evaluated = bits(&s.sim.particles().forces);
    let moved = s.sim.particles().positions.clone();
    for held in 2..=3 {
        step(&mut s, 1);
        assert_eq!(
            bits(&s.sim.particles().forces),
            evaluated,
            "step {held} holds the forces of step 1"
        );
    }
    assert!(
        s.sim
            .particles()
            .positions
            .iter()
            .zip(&moved)
            .any(|(a, b)| (a - b).norm() > 1e-6),
        "the nodes move in the held steps"
    );
    step(&mut s, 1);
    assert_ne!(
        bits(&s.sim.particles().forces),
        evaluated,
        "step 4 evaluates the forces at the moved nodes"
    );
    step(&mut s, 6);
    // 10 steps: evaluations at steps 0, 3, 6, 9, and the set-up's (the initial forces).
    for (prefix, runs) in [
        ("c0/", 5),
        ("c3/", 5),
        ("interactions/", 5),
        ("coupling/", 10),
        ("fluid/", 10),
    ] {
        let r = effect_runs(&s, prefix);
        assert!(!r.is_empty(), "{prefix}");
        assert!(r.iter().all(|&x| x == runs), "{prefix}: runs {r:?}");
    }
    let plan = oif_scenarios::describe::plan(&s, false);
    assert!(
        plan.contains("forces_every: 3") && plan.contains("(every 3 steps, held between)"),
        "{plan}"
    );
}

/// The state after `steps` steps of `text` on `threads` threads, the objects in parallel or
/// not.
fn run(text: &str, steps: usize, threads: usize, parallel: bool) -> Vec<u64> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| {
            let mut s = scene(text);
            s.sim.set_parallel_objects(parallel);
            step(&mut s, steps);
            state_bits(&s)
        })
}

#[test]
fn held_forces_give_the_same_bits_for_any_threads_and_order() {
    for text in [coupled(4), friction(3)] {
        let serial = run(&text, 40, 1, false);
        assert_eq!(serial, run(&text, 40, 2, true), "1 and 2 threads differ");
        assert_eq!(serial, run(&text, 40, 2, false), "serial on 2 threads");
    }
}

#[test]
fn a_restored_mark_replays_held_steps_to_the_same_bits() {
    for text in [coupled(3), friction(4)] {
        let mut s = scene(&text);
        step(&mut s, 5);
        s.sim.mark();
        step(&mut s, 7);
        let first = state_bits(&s);
        assert!(s.sim.restore_mark());
        assert_eq!(s.sim.step_count(), 5);
        step(&mut s, 7);
        assert_eq!(state_bits(&s), first, "replayed from the mark at step 5");
    }
}

/// The largest node distance between the runs of `text(k)` and `text(1)` after `steps`.
fn distance_from_every_step(text: fn(u64) -> String, k: u64, steps: usize) -> f64 {
    let mut a = scene(&text(1));
    let mut b = scene(&text(k));
    step(&mut a, steps);
    step(&mut b, steps);
    a.sim
        .particles()
        .positions
        .iter()
        .zip(&b.sim.particles().positions)
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max)
}

#[test]
fn the_difference_from_every_step_is_zero_at_one_and_grows_with_k() {
    for (text, ks) in [
        (coupled as fn(u64) -> String, [2, 3, 4]),
        (friction, [2, 5, 10]),
    ] {
        assert_eq!(distance_from_every_step(text, 1, 60), 0.0);
        let d: Vec<f64> = ks
            .iter()
            .map(|&k| distance_from_every_step(text, k, 60))
            .collect();
        assert!(d[0] > 0.0, "{d:?}");
        assert!(d[0] < d[1] && d[1] < d[2], "{d:?}");
        if ks[2] == 10 {
            // Friction-coupled Verlet, far from its stability limit: first order in the lag,
            // the difference ∝ k − 1 (measured 4.06 and 9.4 against 4 and 9).
            for (i, want) in [(1, 4.0), (2, 9.0)] {
                let ratio = d[i] / d[0];
                assert!(
                    (ratio / want - 1.0).abs() < 0.25,
                    "{d:?}: d({})/d(2) = {ratio}, expected ≈ {want}",
                    ks[i]
                );
            }
        }
    }
}
