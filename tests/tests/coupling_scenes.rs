//! The coupling in scenes: the plan each scheme gets (and none without a fluid or objects),
//! momentum conservation of both schemes in a periodic box, the same bits for 1 and 2 threads,
//! and cells against walls: held off by `walls`, and a diagnosis with the last good state when a
//! node enters a boundary.

use oif_core::{SignedDistance, Vec3};
use oif_scenarios::plan::{EffectKind, Stage};
use oif_scenarios::{LoadOptions, RunError, Scene, SceneSource, load, runner};

fn scene(name: &str, text: &str) -> Scene {
    load(
        &SceneSource::from_text(name, text.to_string()),
        &LoadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A deformed capsule in a periodic box at rest: internal membrane forces only.
fn capsule(coupling: &str, integrator: &str, steps: u64) -> String {
    format!(
        "(fluid: (grid: (12, 12, 12), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1666666),
          coupling: {coupling}, {integrator}
          objects: [(name: \"capsule\", mesh: icosphere(level: 2, radius: 3.0),
            place: (translate: (6.3, 5.8, 6.1)), deform: [scale(factors: (1.3, 1.0, 0.8))],
            moduli: [stretching(ks: 0.05), bending(kb: 0.005), local_area_proportional(kal: 0.05), volume_uniform(kv: 0.5)])],
          stop: steps({steps}), record: (vtk: false))"
    )
}

const IBM: &str = "immersed_boundary(kernel: roma3)";
const FRICTION: &str = "friction(gamma: 0.2)";
const VERLET: &str = "integrator: verlet(damping: 0.0),";

fn kinds(s: &Scene) -> Vec<(String, Stage)> {
    let e = s.sim.plan().effects();
    s.sim
        .plan()
        .stages()
        .iter()
        .map(|st| match *st {
            Stage::Run(i) | Stage::Drift(i) | Stage::Kick(i) => (e[i].name.clone(), *st),
            other => (format!("{other:?}"), other),
        })
        .collect()
}

#[test]
fn each_scheme_gets_its_step_order_and_no_scene_without_fluid_or_objects_gets_a_coupling() {
    let ibm = scene("ibm", &capsule(IBM, "", 1));
    let names: Vec<String> = kinds(&ibm).into_iter().map(|(n, _)| n).collect();
    assert_eq!(
        names,
        [
            "ZeroForces",
            "capsule/quantities",
            "capsule/edges+triangles+hinges[bending+stretching+local_area_proportional+volume_uniform]",
            "coupling/immersed_boundary/spread",
            "fluid/lb",
            "coupling/immersed_boundary/carry",
            "CheckMoves"
        ]
    );
    assert!(ibm.sim.plan().writes_into_fluid());
    let fr = scene("friction", &capsule(FRICTION, VERLET, 1));
    let names: Vec<String> = kinds(&fr).into_iter().map(|(n, _)| n).collect();
    assert_eq!(
        names,
        [
            "integrate/verlet",
            "CheckMoves",
            "ZeroForces",
            "capsule/quantities",
            "capsule/edges+triangles+hinges[bending+stretching+local_area_proportional+volume_uniform]",
            "coupling/friction",
            "integrate/verlet",
            "fluid/lb"
        ]
    );
    // A fluid with a coupling and no objects: the fluid alone, and a notice says so.
    let alone = scene(
        "alone",
        "(fluid: (grid: (4, 4, 4), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1),
          coupling: friction(gamma: 1.0), stop: steps(1))",
    );
    assert_eq!(alone.sim.plan().names(), ["fluid/lb"]);
    assert!(!alone.sim.plan().writes_into_fluid());
    assert!(
        alone
            .notices
            .iter()
            .any(|n| n.contains("no objects to couple")),
        "{:?}",
        alone.notices
    );
    // Objects and a fluid without a coupling: no coupling effect, a notice.
    let apart = scene(
        "apart",
        &capsule(FRICTION, VERLET, 1).replace("coupling: friction(gamma: 0.2),", ""),
    );
    assert!(
        apart
            .sim
            .plan()
            .effects()
            .iter()
            .all(|e| !matches!(e.kind, EffectKind::Coupling { .. }))
    );
    assert!(apart.notices.iter().any(|n| n.contains("without coupling")));
    // Without a fluid a coupling is refused (tests/bad-scenes/coupling-without-fluid.ron);
    // IBM with an integrator and friction without verlet are refused with a hint.
    for (text, expect) in [
        (capsule(IBM, VERLET, 1), "must not have an `integrator`"),
        (
            capsule(FRICTION, "integrator: overdamped(gamma: 1.0),", 1),
            "use `integrator: verlet(damping: 0.0)`",
        ),
        (capsule("friction(gamma: 5.0)", VERLET, 1), "at or above 2"),
    ] {
        let e = load(
            &SceneSource::from_text("bad", text),
            &LoadOptions::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains(expect), "{e}");
    }
}

/// Membrane momentum Σ m v (zero for massless IBM nodes) + the fluid's population momentum +
/// dt/2 · Σ F over the nodes. The last term is what velocity Verlet still owes: its kick gives
/// the nodes half of the step's forces now and half at the next step, while the fluid took the
/// whole reaction of this step's drag; with it the sum is exactly what a step conserves.
fn momentum(s: &Scene) -> Vec3 {
    let p = s.sim.particles();
    let fluid = s.sim.fluid().unwrap().lattice.total_momentum();
    let mut m = fluid;
    if !s.sim.coupling().unwrap().carries_nodes() {
        for i in 0..p.len() {
            m += p.velocities[i] * p.masses[i] + p.forces[i] * (0.5 * s.sim.dt());
        }
    }
    m
}

#[test]
fn both_schemes_conserve_fluid_plus_membrane_momentum_to_round_off_over_1000_steps() {
    for (c, i) in [(IBM, ""), (FRICTION, VERLET)] {
        let mut s = scene(c, &capsule(c, i, 1000));
        let p0 = momentum(&s);
        // The scale: the impulse the membrane forces exchange, Σ_steps Σ_nodes |F| dt.
        let mut impulse = 0.0;
        let mut moved = 0.0_f64;
        let x0 = s.sim.particles().positions.clone();
        for _ in 0..1000 {
            s.sim.step().unwrap();
            impulse += s
                .sim
                .particles()
                .forces
                .iter()
                .map(|f| f.norm())
                .sum::<f64>()
                * s.sim.dt();
        }
        for (a, b) in x0.iter().zip(&s.sim.particles().positions) {
            moved = moved.max((a - b).norm());
        }
        let drift = (momentum(&s) - p0).norm();
        println!(
            "{c}: |ΔP| = {drift:.3e}, impulse scale {impulse:.3e}, largest node move {moved:.3}"
        );
        assert!(
            moved > 0.05,
            "{c}: the capsule must relax visibly, moved {moved}"
        );
        assert!(
            drift <= 1e-12 * impulse,
            "{c}: momentum changed by {drift:e}, impulse scale {impulse:e}"
        );
    }
}

#[test]
fn a_coupled_step_gives_the_same_bits_on_one_and_two_threads() {
    for (c, i) in [
        (IBM, ""),
        ("immersed_boundary(kernel: peskin4)", ""),
        (FRICTION, VERLET),
    ] {
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let mut s = scene(c, &capsule(c, i, 50));
                    for _ in 0..50 {
                        s.sim.step().unwrap();
                    }
                    (
                        s.sim.particles().positions.clone(),
                        s.sim.fluid().unwrap().lattice.velocity_field(),
                    )
                })
        };
        assert!(run(1) == run(2), "{c}: 1 and 2 threads differ");
    }
}

/// A cell carried by a body-force flow against a plate with a hole smaller than the cell.
fn plate(walls: &str) -> String {
    format!(
        "(fluid: (grid: (12, 12, 24), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1666666,
                  body_force_density: (0.0, 0.0, 1e-3)),
          coupling: immersed_boundary(kernel: trilinear),
          boundaries: [(shape: difference(box(lower: (-1.0, -1.0, 12.0), upper: (13.0, 13.0, 14.0)),
                                          cylinder(center: (6.0, 6.0, 13.0), axis: (0.0, 0.0, 1.0), radius: 2.0)))],
          objects: [(name: \"cell\", mesh: icosphere(level: 2, radius: 3.0), place: (translate: (6.0, 6.0, 7.0)),
            moduli: [stretching(ks: 0.1), bending(kb: 0.01), local_area_proportional(kal: 0.1), volume_uniform(kv: 2.5)],
            {walls})],
          stop: steps(2500), record: (vtk: false))"
    )
}

#[test]
fn a_cell_driven_against_a_plate_is_held_off_it_by_its_walls() {
    let cutoff = 1.0;
    let mut s = scene(
        "plate",
        &plate("walls: soft_sphere(a: 1e-3, n: 1.2, cutoff: 1.0)"),
    );
    let o = runner::run(&mut s, None, &mut |_, _| {}).unwrap();
    assert_eq!(o.steps, 2500);
    let plate = &s.sim.boundaries()[0];
    let closest = s
        .sim
        .particles()
        .positions
        .iter()
        .map(|x| plate.distance(x))
        .fold(f64::INFINITY, f64::min);
    let front = s
        .sim
        .particles()
        .positions
        .iter()
        .map(|x| x.z)
        .fold(f64::NEG_INFINITY, f64::max);
    println!("closest node {closest:.4} from the plate, front at z = {front:.3}");
    // In contact (within the repulsion's range), never through.
    assert!(closest > 0.0 && closest < cutoff, "closest {closest}");
    assert!(front < 14.0, "the cell passed the plate: front at {front}");
}

#[test]
fn a_node_entering_a_boundary_stops_the_run_with_a_diagnosis_and_the_last_good_state() {
    let mut s = scene("plate-no-walls", &plate(""));
    let dir = tempfile::tempdir().unwrap();
    let err = runner::run(&mut s, Some(dir.path()), &mut |_, _| {}).unwrap_err();
    assert_eq!(err.exit_code(), 3);
    let RunError::Unstable(u) = &err else {
        panic!("expected Unstable, got {err}")
    };
    assert_eq!(u.object, "cell");
    assert!(u.detail.contains("entered boundary 0"), "{}", u.detail);
    assert!(u.detail.starts_with("node "), "{}", u.detail);
    assert!(err.to_string().contains("walls: soft_sphere"), "{err}");
    // The state kept is the last good step: every node still outside the plate.
    assert_eq!(s.sim.step_count(), u.step - 1);
    let plate = &s.sim.boundaries()[0];
    assert!(
        s.sim
            .particles()
            .positions
            .iter()
            .all(|x| plate.distance(x) >= 0.0)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["steps"], u.step - 1);
}

#[test]
fn a_snapshot_between_two_lb_steps_holds_the_spread_forces_and_restores_to_the_same_bits() {
    // Two membrane steps per LB step: a snapshot after an odd step holds the half-spread
    // force field of the next LB step.
    for (c, i) in [(IBM, ""), (FRICTION, VERLET)] {
        let text = capsule(c, i, 100)
            .replace("tau: 1.0,", "tau: 2.0,")
            .replace("stop: steps(100)", "dt: 1.0, stop: steps(100)");
        let mut s = scene(c, &text);
        assert_eq!(s.sim.fluid().unwrap().every, 2);
        for _ in 0..21 {
            s.sim.step().unwrap();
        }
        let snap = s.sim.snapshot();
        let state = |s: &Scene| {
            (
                s.sim.particles().positions.clone(),
                s.sim.particles().velocities.clone(),
                s.sim.fluid().unwrap().lattice.velocity_field(),
            )
        };
        for _ in 0..30 {
            s.sim.step().unwrap();
        }
        let a = state(&s);
        s.sim.restore(&snap);
        assert_eq!(s.sim.step_count(), 21);
        for _ in 0..30 {
            s.sim.step().unwrap();
        }
        assert!(a == state(&s), "{c}: the restored run differs");
    }
}

#[test]
fn a_marked_coupled_state_is_replayed_from_the_one_lattice_copy_to_the_same_bits() {
    // The coupling writes into the fluid, so putting the mark back replays whole steps from
    // the simulation's lattice copy (refreshed at a later mark than the start).
    for (c, i) in [(IBM, ""), (FRICTION, VERLET)] {
        let text = capsule(c, i, 200)
            .replace("tau: 1.0,", "tau: 2.0,")
            .replace("stop: steps(200)", "dt: 1.0, stop: steps(200)");
        let state = |s: &Scene| {
            (
                s.sim.step_count(),
                s.sim.particles().positions.clone(),
                s.sim.particles().velocities.clone(),
                s.sim.particles().forces.clone(),
                s.sim.fluid().unwrap().lattice.velocity_field(),
            )
        };
        let mut s = scene(c, &text);
        for step in 1..=100 {
            s.sim.step().unwrap();
            if step % 10 == 0 && step <= 90 {
                s.sim.mark();
            }
        }
        assert_eq!(s.sim.marked_step(), Some(90));
        let anchor = s.sim.anchor_step().unwrap();
        assert!(
            anchor > 0 && anchor < 90,
            "{c}: the copy is at step {anchor}"
        );
        assert!(s.sim.restore_mark());
        let mut fresh = scene(c, &text);
        for _ in 0..90 {
            fresh.sim.step().unwrap();
        }
        assert!(
            state(&s) == state(&fresh),
            "{c}: the replayed state differs"
        );
        // And the runs go on alike.
        for _ in 0..11 {
            s.sim.step().unwrap();
            fresh.sim.step().unwrap();
        }
        assert!(state(&s) == state(&fresh), "{c}: the runs after it differ");
    }
}

#[test]
fn a_coupled_node_that_starts_inside_a_boundary_is_refused_at_load() {
    // The plate scene with the cell moved into the plate.
    let text = plate("walls: soft_sphere(a: 1e-3, n: 1.2, cutoff: 1.0)")
        .replace("translate: (6.0, 6.0, 7.0)", "translate: (6.0, 2.0, 12.5)");
    let e = load(
        &SceneSource::from_text("inside", text),
        &LoadOptions::default(),
    )
    .unwrap_err();
    let m = e.to_string();
    assert!(
        m.contains("starts inside boundary 0") && m.contains("node "),
        "{m}"
    );
}

/// A cell carried a period or two along the periodic box meets the boundaries as the fluid
/// does: its walls push it off the block's copy with the force they give next to the block
/// itself (before, a node past the box's end saw the block where it was written, far away).
#[test]
fn walls_repel_a_cell_a_period_away_as_next_to_the_block() {
    let mut s = scene(
        "block",
        "(fluid: (grid: (20, 12, 12), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1666666),
          coupling: immersed_boundary(kernel: trilinear),
          boundaries: [(shape: box(lower: (8.0, -1.0, -1.0), upper: (12.0, 4.0, 13.0)))],
          objects: [(name: \"cell\", mesh: icosphere(level: 1, radius: 1.5), place: (translate: (6.0, 5.0, 6.0)),
            moduli: [stretching(ks: 0.1)], walls: soft_sphere(a: 1e-3, n: 1.2, cutoff: 1.0))],
          stop: steps(1), record: (vtk: false))",
    );
    assert_eq!(s.sim.boundaries()[0].copies(), 1);
    let x0 = s.sim.particles().positions.clone();
    let v = vec![Vec3::zeros(); x0.len()];
    let walls_only = [false];
    let mut walls = |shift: f64| {
        let x: Vec<Vec3> = x0.iter().map(|p| p + Vec3::new(shift, 0.0, 0.0)).collect();
        let mut f = vec![Vec3::zeros(); x.len()];
        s.sim
            .object_forces(0, &x, &v, Some(&walls_only), &mut f)
            .unwrap();
        f
    };
    let here = walls(0.0);
    let push: f64 = here.iter().map(|f| f.norm()).sum();
    assert!(push > 0.0, "the cell is within reach of the block");
    assert!(
        here.iter().all(|f| f.x <= 0.0),
        "pushed away from the block"
    );
    for shift in [20.0, 60.0, -40.0] {
        let there = walls(shift);
        for (a, b) in here.iter().zip(&there) {
            assert!(
                (a - b).norm() <= 1e-9 * push,
                "shifted by {shift}: {a:?} against {b:?}"
            );
        }
    }
}
