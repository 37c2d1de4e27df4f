//! The one owner of the state: a snapshot of the whole simulation (particles, the Langevin
//! random stream, the fluid, step and time), restored, continues with the same bits as the run
//! that was never interrupted; and the blow-up guard's restore, which replays LB steps from an
//! older copy of the lattice, gives exactly the last good step.

use oif_scenarios::{LoadOptions, RunError, Scene, SceneSource, load, runner};

/// A thermal membrane next to a fluid that steps every other scene step.
const SCENE: &str = "(objects: [(name: \"cell\", mesh: icosphere(level: 1), \
     deform: [scale(factors: (1.2, 1.0, 0.9))], \
     moduli: [stretching(ks: 1.0), local_area_proportional(kal: 1.0), volume_uniform(kv: 1.0)])], \
     integrator: langevin(gamma: 1.0, kT: 0.01, seed: 7), dt: 0.01, stop: steps(100), \
     fluid: (grid: (6, 6, 4), agrid: 1.0, tau: 0.02, density: 1.0, kinematic_viscosity: 5.0, \
     initial: taylor_green(u0: 2.0)))";

fn scene(text: &str) -> Scene {
    load(
        &SceneSource::from_text("snapshot", text.into()),
        &LoadOptions::default(),
    )
    .unwrap()
}

fn bits(v: &[oif_core::Vec3]) -> Vec<[u64; 3]> {
    v.iter()
        .map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
        .collect()
}

/// Step, time, particle positions, velocities and forces, fluid density and velocity fields
/// and LB step count, as bits.
type Fingerprint = (u64, u64, Vec<Vec<[u64; 3]>>, Vec<u64>, u64);

/// Everything a run's future depends on, as bits.
fn fingerprint(s: &Scene) -> Fingerprint {
    let p = s.sim.particles();
    let fluid = s.sim.fluid().unwrap();
    let mut field: Vec<u64> = fluid
        .lattice
        .density_field()
        .iter()
        .map(|x| x.to_bits())
        .collect();
    field.extend(
        fluid
            .lattice
            .velocity_field()
            .iter()
            .flatten()
            .map(|x| x.to_bits()),
    );
    (
        s.sim.step_count(),
        s.sim.time().to_bits(),
        vec![bits(&p.positions), bits(&p.velocities), bits(&p.forces)],
        field,
        fluid.lattice.steps(),
    )
}

#[test]
fn a_run_interrupted_by_a_restore_gives_the_bits_of_an_uninterrupted_one() {
    let mut straight = scene(SCENE);
    for _ in 0..90 {
        straight.sim.step().unwrap();
    }
    let mut s = scene(SCENE);
    for _ in 0..37 {
        s.sim.step().unwrap();
    }
    let snap = s.sim.snapshot();
    assert_eq!((snap.step(), snap.time()), (37, s.sim.time()));
    // A future that is then abandoned: it draws noise and advances the fluid.
    for _ in 0..45 {
        s.sim.step().unwrap();
    }
    assert_ne!(fingerprint(&s).2, fingerprint(&straight).2);
    s.sim.restore(&snap);
    for _ in 37..90 {
        s.sim.step().unwrap();
    }
    assert_eq!(fingerprint(&s), fingerprint(&straight));
    // A snapshot reused through `save` serves again.
    let mut again = s.sim.snapshot();
    s.sim.step().unwrap();
    s.sim.save(&mut again);
    straight.sim.step().unwrap();
    s.sim.step().unwrap();
    s.sim.restore(&again);
    assert_eq!(fingerprint(&s), fingerprint(&straight));
}

#[test]
fn the_noise_is_part_of_the_state() {
    // Without the random stream in the snapshot, the restored run would draw new noise.
    let mut s = scene(SCENE);
    s.sim.step().unwrap();
    let snap = s.sim.snapshot();
    s.sim.step().unwrap();
    let once = fingerprint(&s);
    s.sim.restore(&snap);
    s.sim.step().unwrap();
    assert_eq!(fingerprint(&s), once);
}

#[test]
fn the_guard_restores_the_fluid_of_the_last_good_step_bit_for_bit() {
    // As in `lb_scenes`: a vortex in a nearly inviscid fluid blows up after many LB steps, so
    // the guard's lattice copy is older than its snapshot and the restore replays.
    let text = "(fluid: (grid: (16, 16, 1), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 1e-5, \
                collision: bgk, initial: taylor_green(u0: 0.5)), stop: steps(20000), record: (vtk: false))";
    let mut s = scene(text);
    let err = runner::run(&mut s, None, &mut |_, _| {}).unwrap_err();
    let RunError::Unstable(u) = err else {
        panic!("expected Unstable, got {err}")
    };
    // The state kept is the one before the LB step that made the bad density, two steps
    // before the failing one (`Simulation::before_fluid`).
    let good = u.step - 2;
    assert_eq!(s.sim.step_count(), good);
    assert!(
        good % 32 != 0,
        "the test must exercise a replay (step {good})"
    );
    let mut t = scene(text);
    for _ in 0..good {
        t.sim.step().unwrap();
    }
    let field = |s: &Scene| {
        let l = &s.sim.fluid().unwrap().lattice;
        let mut b: Vec<u64> = l.density_field().iter().map(|x| x.to_bits()).collect();
        b.extend(l.velocity_field().iter().flatten().map(|x| x.to_bits()));
        (s.sim.step_count(), l.steps(), b)
    };
    assert_eq!(field(&s), field(&t));
}
