//! The one-pass exchange of a drag coupling (`LbFluid::interpolate_and_spread`: each point's
//! trilinear stencil computed once for the interpolation of u and the spread of the force)
//! gives the bits of the two passes it replaced (`interpolate_velocity_with` then `spread_with`
//! of the forces computed from the interpolated velocities): the forces handed back, the
//! pending field, its list of touched nodes (which snapshots save) and the populations after
//! the step, for both node velocities, both precisions, a small batch (the one-pass loop) and
//! a large one (the two passes, parallel), on one and two threads, with points whose force is
//! zero in some or all components (left unwritten: the forces handed to the law start at zero),
//! two exchanges into one pending field, and points that jump, drift or settle from call to call
//! (the slots kept for the points that stay in their cell, and the order of the first parts
//! kept while no stencil moves and every corner gets a part). And `Friction::exchange`, which uses it,
//! gives the bits of the former exchange written out here.

use oif_core::Vec3;
use oif_core::fluid::{Fluid, FluidSnapshot};
use oif_integrators::coupling::kernels::{Kernel, Trilinear};
use oif_integrators::coupling::{Coupling, Friction, Nodes};
use oif_integrators::lb::exchange::worth_parallel;
use oif_integrators::lb::{Boundary, FluidParams, LbFluid, NodeVelocity, Real, Shape};

/// Points over a channel (walls at y < 1 and y > 12), across the periodic faces, some on node
/// centres and on cell faces (zero weights), some inside the walls' solid nodes' support.
fn points(n: usize, grid: [usize; 3], seed: u64) -> Vec<Vec3> {
    let mut s = seed;
    let mut next = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|p| {
            let mut x = Vec3::new(
                next() * grid[0] as f64 - 0.7,
                0.6 + next() * (grid[1] as f64 - 1.2),
                next() * grid[2] as f64,
            );
            match p % 7 {
                0 => x = x.map(|c| c.floor() + 0.5),
                1 => x.x = x.x.floor(),
                2 => x.z = grid[2] as f64 - 1e-12,
                _ => {}
            }
            x
        })
        .collect()
}

/// A sheared, forced channel with a last-step force field, so that both node velocities
/// differ.
fn fluid<T: Real>(grid: [usize; 3]) -> LbFluid<T> {
    let params = FluidParams::new(grid, 1.0, 1.0, 1.0, 0.05)
        .with_body_force_density(Vec3::new(1e-5, 0.0, 2e-6))
        .with_boundary(Boundary::moving(
            Shape::slab(1, 1.0, grid[1] as f64 - 1.0),
            Vec3::new(2e-3, 0.0, -1e-3),
        ));
    let mut f = LbFluid::<T>::new(params).unwrap();
    f.initialize_with(|x| {
        (
            1.0 + 0.01 * (0.7 * x[2]).sin(),
            Vec3::new(0.01 * (0.5 * x[1]).cos(), 0.004 * (0.3 * x[0]).sin(), 0.0),
        )
    });
    let x = points(60, grid, 99);
    let f0: Vec<Vec3> = (0..x.len())
        .map(|p| Vec3::new(1e-4, -2e-5 * p as f64, 3e-5))
        .collect();
    f.spread(&x, &f0);
    f.step().unwrap();
    f
}

/// The force a node's drag returns for the fluid in call `call`, from its interpolated
/// velocity: with `zeros`, zero for every 11th point, other ones in each call (its parts are
/// all skipped, so the nodes it alone reaches are not touched), and along x only for every
/// 13th (parts zero in two components); without, the drag of every point.
fn react(p: usize, u: Vec3, call: usize, zeros: bool) -> Vec3 {
    let v = Vec3::new(1e-3 * (p % 5) as f64, -2e-3, 5e-4 * (p % 3) as f64);
    let f = -(u - v) * 1.5 * 0.5;
    match ((p + call) % 11, p % 13) {
        _ if !zeros => f,
        (0, _) => Vec3::zeros(),
        (_, 0) => Vec3::new(f.x, 0.0, 0.0),
        _ => f,
    }
}

fn bits(v: &[Vec3]) -> Vec<[u64; 3]> {
    v.iter()
        .map(|u| [u.x.to_bits(), u.y.to_bits(), u.z.to_bits()])
        .collect()
}

/// What a run leaves: the forces returned per call, the snapshots (pending field and its
/// touched nodes) after each exchange, and the populations after each step.
#[derive(Debug, PartialEq)]
struct Outcome {
    forces: Vec<Vec<[u64; 3]>>,
    pending: Vec<(Vec<[u64; 3]>, Vec<u32>)>,
    populations: Vec<Vec<u64>>,
}

/// How the points move from call to call.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Motion {
    /// New points every call: every stencil changes.
    Jump,
    /// The same points drifting a little (a third of them not at all), some across the
    /// periodic faces: most stencils stay in their cell, some move one cell on; and one call
    /// with 7 points fewer. The one-pass exchange keeps each point's slots while its stencil
    /// stays in its cell.
    Drift,
    /// Calls 0 to 2 at the same points (none on a node centre or a cell face), then a quarter
    /// of them one cell on for calls 3 and 4; zero forces (as in [`react`]) only in call 1,
    /// the first of its step. The one-pass exchange keeps the order of the first parts from a
    /// call that gave every corner a part to the next one that moves no stencil and does too
    /// (call 4), and lists it again with zero parts (1), after a call with zero parts (2) and
    /// after a move (3).
    Settle,
}

impl Motion {
    /// Whether call `call` has zero forces.
    fn zeros(self, call: usize) -> bool {
        self != Motion::Settle || call == 1
    }
}

/// The points of call `call` (counted over the run) in motion `motion`.
fn moved(motion: Motion, n: usize, grid: [usize; 3], call: u64) -> Vec<Vec3> {
    match motion {
        Motion::Jump => points(n, grid, 7 + call),
        Motion::Drift => {
            let m = if call == 2 { n - 7 } else { n };
            points(m, grid, 7)
                .into_iter()
                .enumerate()
                .map(|(p, x)| {
                    let q = p as f64;
                    let d = match p % 3 {
                        0 => Vec3::zeros(),
                        1 => Vec3::new(0.31 * q.sin(), 0.02 * q.cos(), 0.43 * (1.3 * q).cos()),
                        _ => Vec3::new(-0.07, 0.0, 0.9 * (0.7 * q).sin()),
                    };
                    x + d * call as f64
                })
                .collect()
        }
        // off the node centres and cell faces of `points`, where some parts are zero
        Motion::Settle => points(n, grid, 7)
            .into_iter()
            .enumerate()
            .map(|(p, x)| {
                let x = x + Vec3::new(0.013, 0.017, 0.021);
                match (call, p % 4) {
                    (3.., 1) => x + Vec3::new(1.0, -1.0, 1.0),
                    _ => x,
                }
            })
            .collect(),
    }
}

fn run<T: Real>(
    threads: usize,
    n: usize,
    which: NodeVelocity,
    motion: Motion,
    one_pass: bool,
) -> (Outcome, bool) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let grid = [22, 13, 15];
        let mut fl = fluid::<T>(grid);
        let mut out = Outcome {
            forces: Vec::new(),
            pending: Vec::new(),
            populations: Vec::new(),
        };
        let mut snap = FluidSnapshot::default();
        let mut calls = 0;
        for step in 0..4 {
            // the third step exchanges twice before the fluid steps (as with `lb_every: 2`),
            // so that the second exchange adds into a field the first one filled
            for _ in 0..if step == 2 { 2 } else { 1 } {
                let call = calls as usize;
                let x = moved(motion, n, grid, calls);
                calls += 1;
                let n = x.len();
                let mut u = vec![Vec3::zeros(); n];
                let mut returned = vec![Vec3::zeros(); n];
                if one_pass {
                    // the forces start at zero: the law leaves the zero ones unwritten
                    fl.interpolate_and_spread(which, &x, |u, f| {
                        for (p, (f, r)) in f.iter_mut().zip(&mut returned).enumerate() {
                            *r = react(p, u[p], call, motion.zeros(call));
                            if *r != Vec3::zeros() {
                                *f = *r;
                            }
                        }
                    });
                } else {
                    fl.interpolate_velocity_with(Trilinear, which, &x, &mut u);
                    for (p, r) in returned.iter_mut().enumerate() {
                        *r = react(p, u[p], call, motion.zeros(call));
                    }
                    fl.spread_with(Trilinear, &x, &returned);
                }
                out.forces.push(bits(&returned));
                fl.save_state(&mut snap);
                out.pending.push((
                    snap.pending_forces
                        .iter()
                        .map(|f| f.map(f64::to_bits))
                        .collect(),
                    snap.pending_nodes.clone(),
                ));
            }
            fl.step().unwrap();
            let [nx, ny, nz] = fl.grid();
            out.populations.push(
                (0..nx * ny * nz)
                    .flat_map(|i| fl.populations(i).map(f64::to_bits))
                    .collect(),
            );
        }
        (out, worth_parallel(n, Trilinear::NODES))
    })
}

fn one_pass_is_the_two_passes<T: Real>() {
    for which in [NodeVelocity::Populations, NodeVelocity::HalfForce] {
        // 300 points: the one-pass loop; 1500: the parallel two passes on two threads
        for n in [300, 1500] {
            for motion in [Motion::Jump, Motion::Drift, Motion::Settle] {
                let (reference, _) = run::<T>(1, n, which, motion, false);
                assert!(reference.pending.iter().all(|(_, nodes)| !nodes.is_empty()));
                for threads in [1, 2] {
                    let (one, parallel) = run::<T>(threads, n, which, motion, true);
                    assert_eq!(parallel, n == 1500 && threads == 2);
                    assert!(
                        one == reference,
                        "{} {which:?}, {motion:?}, {n} points, {threads} threads",
                        T::NAME
                    );
                }
            }
        }
    }
}

#[test]
fn the_one_pass_exchange_gives_the_bits_of_interpolate_then_spread() {
    one_pass_is_the_two_passes::<f64>();
    one_pass_is_the_two_passes::<f32>();
}

/// The former `Friction::exchange`: interpolate every node's u, then spread −F · share.
fn former_friction(
    fl: &mut LbFluid<f64>,
    gamma: f64,
    x: &[Vec3],
    v: &[Vec3],
    f: &mut [Vec3],
    share: f64,
) {
    let mut u = vec![Vec3::zeros(); x.len()];
    fl.interpolate_velocity_with(Trilinear, NodeVelocity::Populations, x, &mut u);
    let mut reaction = Vec::new();
    for ((f, u), v) in f.iter_mut().zip(&u).zip(v) {
        let drag = (u - v) * gamma;
        *f += drag;
        reaction.push(-drag * share);
    }
    fl.spread_with(Trilinear, x, &reaction);
}

#[test]
fn friction_gives_the_bits_of_its_former_two_pass_exchange() {
    let grid = [22, 13, 15];
    let (mut a, mut b) = (fluid::<f64>(grid), fluid::<f64>(grid));
    let mut friction = Friction::new(1.5);
    for step in 0..4 {
        let x = points(748, grid, 3 + step);
        let v: Vec<Vec3> = (0..x.len())
            .map(|p| Vec3::new(1e-3, -5e-4 * (p % 4) as f64, 2e-4))
            .collect();
        let start: Vec<Vec3> = (0..x.len())
            .map(|p| Vec3::new(-1e-4 * p as f64, 0.0, 3e-3))
            .collect();
        let (mut fa, mut fb) = (start.clone(), start);
        let pinned = vec![false; x.len()];
        friction.exchange(
            &mut a,
            Nodes {
                positions: &x,
                velocities: &v,
                forces: &mut fa,
                pinned: &pinned,
            },
            0.5,
        );
        former_friction(&mut b, 1.5, &x, &v, &mut fb, 0.5);
        assert_eq!(bits(&fa), bits(&fb), "step {step}");
        let bits_of = |f: &LbFluid<f64>| -> Vec<[u64; 3]> {
            f.pending_force_field()
                .iter()
                .map(|q| q.map(f64::to_bits))
                .collect()
        };
        assert_eq!(bits_of(&a), bits_of(&b), "step {step}");
        a.step().unwrap();
        b.step().unwrap();
        assert_eq!(
            bits(&[a.applied_force()]),
            bits(&[b.applied_force()]),
            "step {step}"
        );
    }
}

#[test]
#[should_panic(expected = "friction exchange: 5 positions, 4 velocities, 5 forces")]
fn friction_refuses_nodes_of_different_lengths_instead_of_truncating() {
    let grid = [8, 6, 7];
    let mut fl = fluid::<f64>(grid);
    let x = points(5, grid, 1);
    let v = vec![Vec3::zeros(); 4];
    let mut f = vec![Vec3::zeros(); 5];
    Friction::new(1.5).exchange(
        &mut fl,
        Nodes {
            positions: &x,
            velocities: &v,
            forces: &mut f,
            pinned: &[false; 5],
        },
        1.0,
    );
}
