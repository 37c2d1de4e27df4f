//! Objects advance in parallel over objects with the bits of the serial step: scenes of
//! several cells (with walls, contact and the immersed-boundary coupling; with an integrator
//! and contact, no fluid) give the same positions, velocities, forces and fluid for 1 and 2
//! rayon threads, and the same as when their objects run one after another.

use oif_core::Vec3;
use oif_scenarios::{LoadOptions, Scene, SceneSource, load};

fn scene(text: &str) -> Scene {
    load(
        &SceneSource::from_text("parallel-objects", text.to_string()),
        &LoadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// Four cells (162 nodes each, together below the threshold: the test asks for the parallel
/// region) carried by a body-force flow between two walls, each with its
/// walls, touching each other through the contact interaction.
fn coupled() -> String {
    let cell = |i: usize, x: f64, y: f64| {
        format!(
            "(name: \"c{i}\", mesh: icosphere(level: 2, radius: 2.4), place: (translate: ({x}, {y}, 6.0)),
              moduli: [stretching(ks: 0.1), bending(kb: 0.01), local_area_proportional(kal: 0.1),
                       global_area_uniform(kag: 0.5), volume_uniform(kv: 2.5)],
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
          stop: steps(100), record: (vtk: false))",
        cell(0, 3.0, 3.0),
        cell(1, 8.4, 3.0),
        cell(2, 3.0, 8.6),
        cell(3, 8.4, 8.6)
    )
}

/// Four cells (642 nodes each) pushed into each other in pairs under damped Verlet.
fn pressed() -> String {
    let cell = |i: usize, x: f64, y: f64, f: f64| {
        format!(
            "(name: \"c{i}\", mesh: icosphere(level: 3), place: (translate: ({x}, {y}, 0.0)),
              moduli: [stretching(ks: 1.0), bending(kb: 0.05), local_area_uniform(kal: 1.0),
                       volume_uniform(kv: 1.0), node_force(f: ({f}, 0.0, 0.0))])"
        )
    };
    format!(
        "(objects: [{}, {}, {}, {}], interactions: [soft_sphere(a: 0.0001, n: 1.2, cutoff: 0.15)],
          integrator: verlet(damping: 1.0), dt: 0.01, stop: steps(100))",
        cell(0, -1.15, 0.0, 0.05),
        cell(1, 1.15, 0.0, -0.05),
        cell(2, -1.15, 3.0, 0.05),
        cell(3, 1.15, 3.0, -0.05)
    )
}

type State = (Vec<Vec3>, Vec<Vec3>, Vec<Vec3>, Option<Vec<[f64; 3]>>);

/// The state after `steps` steps on `threads` threads, the objects in parallel or not.
fn run(text: &str, steps: usize, threads: usize, parallel: bool) -> State {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| {
            let mut s = scene(text);
            s.sim.set_parallel_objects(parallel);
            assert_eq!(s.sim.parallel_objects(), parallel);
            for _ in 0..steps {
                s.sim.step().unwrap_or_else(|u| panic!("{u}"));
            }
            let p = s.sim.particles();
            (
                p.positions.clone(),
                p.velocities.clone(),
                p.forces.clone(),
                s.sim.fluid().map(|f| f.lattice.velocity_field()),
            )
        })
}

fn same_bits(a: &State, b: &State) -> bool {
    let bits = |v: &[Vec3]| {
        v.iter()
            .flat_map(|x| x.iter().map(|c| c.to_bits()))
            .collect::<Vec<_>>()
    };
    bits(&a.0) == bits(&b.0)
        && bits(&a.1) == bits(&b.1)
        && bits(&a.2) == bits(&b.2)
        && a.3
            .as_ref()
            .map(|f| f.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>())
            == b.3
                .as_ref()
                .map(|f| f.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>())
}

#[test]
fn coupled_cells_with_walls_and_contact_give_the_same_bits_for_any_threads_and_order() {
    let text = coupled();
    let serial = run(&text, 60, 1, false);
    let one = run(&text, 60, 1, true);
    let two = run(&text, 60, 2, true);
    let two_serial = run(&text, 60, 2, false);
    // The cells moved (the comparison is not of a state at rest).
    let start = scene(&text).sim.particles().positions.clone();
    assert!(
        serial
            .0
            .iter()
            .zip(&start)
            .any(|(a, b)| (a - b).norm() > 1e-3)
    );
    assert!(
        same_bits(&serial, &one),
        "serial and parallel over objects differ on 1 thread"
    );
    assert!(same_bits(&one, &two), "1 and 2 threads differ");
    assert!(
        same_bits(&two, &two_serial),
        "2 threads: serial and parallel differ"
    );
}

#[test]
fn pressed_cells_give_the_same_bits_for_any_threads_and_order() {
    let text = pressed();
    assert!(
        scene(&text).sim.parallel_objects(),
        "four 642-node cells run in parallel over objects by default"
    );
    let serial = run(&text, 150, 1, false);
    let two = run(&text, 150, 2, true);
    let one = run(&text, 150, 1, true);
    assert!(
        same_bits(&serial, &two),
        "serial on 1 thread and parallel on 2 differ"
    );
    assert!(same_bits(&one, &two), "1 and 2 threads differ");
}

#[test]
fn one_object_or_little_work_stays_serial() {
    let one = scene(
        "(objects: [(name: \"a\", mesh: icosphere(level: 3), moduli: [stretching(ks: 1.0)])],
          integrator: overdamped(), dt: 0.01, stop: steps(1))",
    );
    assert!(!one.sim.parallel_objects());
    // Two 42-node cells: 84 nodes, below the threshold.
    let small = scene(
        "(objects: [(name: \"a\", mesh: icosphere(level: 1), moduli: [stretching(ks: 1.0)]),
                    (name: \"b\", mesh: icosphere(level: 1), place: (translate: (3.0, 0.0, 0.0)),
                     moduli: [stretching(ks: 1.0)])],
          integrator: overdamped(), dt: 0.01, stop: steps(1))",
    );
    assert!(
        small
            .sim
            .objects()
            .iter()
            .map(|o| o.range.len())
            .sum::<usize>()
            < oif_scenarios::simulation::PARALLEL_MIN_OBJECT_NODES
    );
    assert!(!small.sim.parallel_objects());
}

/// Two 162-node cells (324 nodes, above `ALONGSIDE_MIN_NODES`, below the objects' threshold)
/// dragged by ESPResSo's friction coupling through a body-force flow between two walls, with
/// their walls: the exchange may run alongside the membranes.
fn friction() -> String {
    let cell = |i: usize, y: f64| {
        format!(
            "(name: \"c{i}\", mesh: icosphere(level: 2, radius: 2.4), place: (translate: (5.0, {y}, 6.0)),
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
          integrator: verlet(), dt: 0.1,
          stop: steps(100), record: (vtk: false))",
        cell(0, 3.5),
        cell(1, 9.5)
    )
}

#[test]
fn friction_alongside_the_membranes_gives_the_bits_of_the_serial_step() {
    let text = friction();
    let s = scene(&text);
    let nodes: usize = s.sim.objects().iter().map(|o| o.range.len()).sum();
    assert!(nodes >= oif_scenarios::simulation::ALONGSIDE_MIN_NODES);
    let two_threads = |f: &(dyn Fn() -> bool + Sync)| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(f)
    };
    assert!(
        two_threads(&|| scene(&text).sim.coupling_alongside()),
        "on 2 threads, friction runs alongside two cells of 162 nodes by default"
    );
    assert!(
        !two_threads(&|| scene(&text).sim.parallel_objects()),
        "324 nodes are below the objects' own threshold"
    );
    let forced = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut s = scene(&text);
                s.sim.set_parallel_objects(true);
                s.sim.coupling_alongside()
            })
    };
    assert!(forced(1) && forced(2));
    // and the lattice (2,800 fluid nodes) then streams in parallel, which the bits below cover
    let mut s = scene(&text);
    s.sim.set_parallel_objects(true);
    assert_eq!(
        s.sim.fluid().unwrap().lattice.parallel_from(),
        oif_scenarios::simulation::ALONGSIDE_LB_MIN_NODES
    );
    s.sim.set_parallel_objects(false);
    assert_eq!(
        s.sim.fluid().unwrap().lattice.parallel_from(),
        oif_integrators::lb::stream::PARALLEL_MIN_NODES
    );
    let serial = run(&text, 80, 1, false);
    let one = run(&text, 80, 1, true);
    let two = run(&text, 80, 2, true);
    let start = scene(&text).sim.particles().positions.clone();
    assert!(
        serial
            .0
            .iter()
            .zip(&start)
            .any(|(a, b)| (a - b).norm() > 1e-3),
        "the cells moved"
    );
    assert!(
        same_bits(&serial, &one),
        "the exchange alongside differs from the serial step on 1 thread"
    );
    assert!(same_bits(&one, &two), "1 and 2 threads differ");
}

#[test]
fn the_immersed_boundary_never_runs_alongside() {
    // its exchange spreads the membrane forces: it needs them first
    let mut s = scene(&coupled());
    s.sim.set_parallel_objects(true);
    assert!(s.sim.parallel_objects());
    assert!(!s.sim.coupling_alongside());
}
