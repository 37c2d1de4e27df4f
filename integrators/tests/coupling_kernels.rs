//! The interpolation and spreading kernels (`oif_integrators::coupling::kernels`): the 1-D
//! conditions each kernel is built to satisfy, and the 3-D properties a coupling relies on
//! (partition of unity, vanishing first moments, exact linear interpolation, conservation of
//! force and torque by spreading, adjointness of interpolation and spreading), for every
//! kernel at points drawn from fixed seeds.

use oif_core::Vec3;
use oif_integrators::coupling::kernels::{Kernel, Kernel1d, Peskin4, Roma3, Trilinear, separable};

/// SplitMix64: a fixed-seed source of uniform numbers in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// Offsets r in [0, 1) to test the 1-D kernels at: random ones and the breakpoints.
fn offsets(seed: u64) -> Vec<f64> {
    let mut rng = Rng(seed);
    let mut r: Vec<f64> = (0..2000).map(|_| rng.next()).collect();
    r.extend([0.0, 0.5, 0.25, 0.75, 1.0 - f64::EPSILON, 1e-300]);
    r
}

/// $\sum_j g(r - j)$ over every node that can be in the support.
fn sum_over_nodes(r: f64, g: impl Fn(f64) -> f64) -> f64 {
    (-4..=4).map(|j| g(r - j as f64)).sum()
}

fn check_1d<K: Kernel1d>(name: &str) {
    let half = K::WIDTH as f64 / 2.0;
    for r in offsets(1) {
        let sum = sum_over_nodes(r, K::phi);
        assert!(
            (sum - 1.0).abs() < 1e-15,
            "{name}: Σφ(r−j) = {sum} at r = {r}"
        );
        let m1 = sum_over_nodes(r, |d| d * K::phi(d));
        assert!(m1.abs() < 1e-15, "{name}: Σ(r−j)φ(r−j) = {m1} at r = {r}");
        assert_eq!(K::phi(r), K::phi(-r), "{name}: φ is even at r = {r}");
        assert_eq!(K::phi(half + r + 1e-12), 0.0, "{name}: support");
        assert!(K::phi(r) >= 0.0);
    }
}

#[test]
fn every_1d_kernel_is_even_a_partition_of_unity_with_zero_first_moment() {
    check_1d::<Trilinear>("trilinear");
    check_1d::<Roma3>("roma3");
    check_1d::<Peskin4>("peskin4");
}

#[test]
fn roma3_sum_of_squares_is_one_half_and_its_pieces_join() {
    for r in offsets(2) {
        let sq = sum_over_nodes(r, |d| Roma3::phi(d).powi(2));
        assert!((sq - 0.5).abs() < 1e-15, "Σφ² = {sq} at r = {r}");
    }
    // continuity at the breakpoints 1/2 and 3/2
    for b in [0.5, 1.5] {
        let jump = Roma3::phi(b - 1e-12) - Roma3::phi(b + 1e-12);
        assert!(jump.abs() < 1e-9, "roma3 jumps by {jump} at {b}");
    }
}

#[test]
fn peskin4_sum_of_squares_is_three_eighths_and_even_and_odd_nodes_share_the_weight() {
    for r in offsets(3) {
        let sq = sum_over_nodes(r, |d| Peskin4::phi(d).powi(2));
        assert!((sq - 0.375).abs() < 1e-15, "Σφ² = {sq} at r = {r}");
        let even: f64 = (-2..=2).map(|j| Peskin4::phi(r - (2 * j) as f64)).sum();
        let odd: f64 = (-2..=2).map(|j| Peskin4::phi(r - (2 * j + 1) as f64)).sum();
        assert!((even - 0.5).abs() < 1e-15, "Σ_even φ = {even} at r = {r}");
        assert!((odd - 0.5).abs() < 1e-15, "Σ_odd φ = {odd} at r = {r}");
    }
    for b in [1.0, 2.0] {
        let jump = Peskin4::phi(b - 1e-12) - Peskin4::phi(b + 1e-12);
        assert!(jump.abs() < 1e-9, "peskin4 jumps by {jump} at {b}");
    }
}

/// The node-centred lattice the 3-D tests use.
struct Grid {
    n: [usize; 3],
    a: f64,
}

impl Grid {
    fn len(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }
    fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n[0] * (j + self.n[1] * k)
    }
    /// The offset of node (i, j, k) from `x`, minimal image.
    fn offset(&self, x: &Vec3, ijk: [usize; 3]) -> [f64; 3] {
        std::array::from_fn(|a| {
            let l = self.n[a] as f64 * self.a;
            let d = (ijk[a] as f64 + 0.5) * self.a - x[a];
            d - l * (d / l).round()
        })
    }
    fn random_point(&self, rng: &mut Rng, margin: f64) -> Vec3 {
        let c = |a: usize, rng: &mut Rng| {
            let l = self.n[a] as f64 * self.a;
            rng.range(margin * self.a, l - margin * self.a)
        };
        Vec3::new(c(0, rng), c(1, rng), c(2, rng))
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn partition_and_first_moment<K: Kernel>(name: &str) {
    let mut rng = Rng(10);
    // a grid narrower than the 4-point support along x and y: wrapped nodes repeat
    for g in [
        Grid {
            n: [8, 8, 8],
            a: 0.7,
        },
        Grid {
            n: [2, 3, 9],
            a: 1.0,
        },
    ] {
        for _ in 0..300 {
            // anywhere, including outside the box (wrapped)
            let x = Vec3::new(
                rng.range(-10.0, 10.0),
                rng.range(-10.0, 10.0),
                rng.range(-10.0, 10.0),
            );
            let st = K::stencil(&x, g.a, g.n);
            let one = K::interpolate(&st, |_, _, _| [1.0; 3]);
            for v in one {
                assert!((v - 1.0).abs() < 1e-14, "{name}: Σw = {v} at {x:?}");
            }
            if g.n.iter().all(|&n| n >= 4) {
                let m1 = K::interpolate(&st, |i, j, k| g.offset(&x, [i, j, k]));
                for v in m1 {
                    assert!(v.abs() < 1e-14 * g.a, "{name}: Σ(x−X)w = {v} at {x:?}");
                }
            }
        }
    }
}

#[test]
fn weights_sum_to_one_and_their_first_moments_vanish() {
    partition_and_first_moment::<Trilinear>("trilinear");
    partition_and_first_moment::<Roma3>("roma3");
    partition_and_first_moment::<Peskin4>("peskin4");
}

fn linear_field_is_exact<K: Kernel>(name: &str) {
    let g = Grid {
        n: [16, 16, 16],
        a: 0.5,
    };
    let grad = [[0.3, -1.2, 0.7], [2.0, 0.1, -0.4], [-0.9, 0.5, 1.1]];
    let base = [0.2, -0.1, 0.05];
    let field = |p: [f64; 3]| -> [f64; 3] {
        std::array::from_fn(|c| base[c] + (0..3).map(|a| grad[c][a] * p[a]).sum::<f64>())
    };
    let mut rng = Rng(11);
    for _ in 0..300 {
        // far enough from the box's faces that the support does not wrap
        let x = g.random_point(&mut rng, 3.0);
        let st = K::stencil(&x, g.a, g.n);
        let u = K::interpolate(&st, |i, j, k| {
            field([
                (i as f64 + 0.5) * g.a,
                (j as f64 + 0.5) * g.a,
                (k as f64 + 0.5) * g.a,
            ])
        });
        let exact = field([x[0], x[1], x[2]]);
        for c in 0..3 {
            assert!(
                (u[c] - exact[c]).abs() < 1e-13,
                "{name}: u{c} = {} instead of {} at {x:?}",
                u[c],
                exact[c]
            );
        }
    }
}

#[test]
fn interpolation_of_a_linear_field_is_exact() {
    linear_field_is_exact::<Trilinear>("trilinear");
    linear_field_is_exact::<Roma3>("roma3");
    linear_field_is_exact::<Peskin4>("peskin4");
}

fn spreading_conserves_force_and_torque<K: Kernel>(name: &str) {
    let g = Grid {
        n: [6, 7, 8],
        a: 1.3,
    };
    let mut rng = Rng(12);
    for _ in 0..300 {
        let x = g.random_point(&mut rng, 0.0);
        let f = [
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        ];
        let st = K::stencil(&x, g.a, g.n);
        let mut total = [0.0; 3];
        let mut torque = [0.0; 3];
        K::spread(&st, f, |i, j, k, part| {
            let t = cross(g.offset(&x, [i, j, k]), part);
            for a in 0..3 {
                total[a] += part[a];
                torque[a] += t[a];
            }
        });
        for a in 0..3 {
            assert!(
                (total[a] - f[a]).abs() < 4.0 * f64::EPSILON,
                "{name}: ΣF{a} = {} instead of {} at {x:?}",
                total[a],
                f[a]
            );
            // the torque about the point vanishes, so the total torque is X × F
            assert!(
                torque[a].abs() < 1e-14 * g.a,
                "{name}: torque{a} about the point = {} at {x:?}",
                torque[a]
            );
        }
    }
}

#[test]
fn spreading_conserves_total_force_and_torque_on_a_periodic_box() {
    spreading_conserves_force_and_torque::<Trilinear>("trilinear");
    spreading_conserves_force_and_torque::<Roma3>("roma3");
    spreading_conserves_force_and_torque::<Peskin4>("peskin4");
}

fn adjoint<K: Kernel>(name: &str) {
    let g = Grid {
        n: [5, 6, 7],
        a: 0.9,
    };
    let mut rng = Rng(13);
    let u: Vec<[f64; 3]> = (0..g.len())
        .map(|_| std::array::from_fn(|_| rng.range(-1.0, 1.0)))
        .collect();
    let points: Vec<Vec3> = (0..100).map(|_| g.random_point(&mut rng, -1.0)).collect();
    let forces: Vec<[f64; 3]> = (0..100)
        .map(|_| std::array::from_fn(|_| rng.range(-1.0, 1.0)))
        .collect();
    // ⟨I u, F⟩
    let mut lhs = 0.0;
    let mut field = vec![[0.0; 3]; g.len()];
    for (x, f) in points.iter().zip(&forces) {
        let st = K::stencil(x, g.a, g.n);
        let ui = K::interpolate(&st, |i, j, k| u[g.index(i, j, k)]);
        lhs += (0..3).map(|a| ui[a] * f[a]).sum::<f64>();
        K::spread(&st, *f, |i, j, k, part| {
            let n = g.index(i, j, k);
            for a in 0..3 {
                field[n][a] += part[a];
            }
        });
    }
    // ⟨u, S F⟩: the spread field is a force per node (density × cell volume), so no a³
    let rhs: f64 = u
        .iter()
        .zip(&field)
        .map(|(un, sn)| (0..3).map(|a| un[a] * sn[a]).sum::<f64>())
        .sum();
    assert!(
        (lhs - rhs).abs() < 1e-12 * lhs.abs().max(1.0),
        "{name}: ⟨Iu,F⟩ = {lhs}, ⟨u,SF⟩ = {rhs}"
    );
}

#[test]
fn interpolation_and_spreading_are_adjoint() {
    adjoint::<Trilinear>("trilinear");
    adjoint::<Roma3>("roma3");
    adjoint::<Peskin4>("peskin4");
}

#[test]
fn the_product_stencil_of_the_trilinear_phi_gives_the_trilinear_weights() {
    // checks the shared stencil's node choice and offsets against the hand-written trilinear one
    let g = Grid {
        n: [5, 5, 5],
        a: 0.8,
    };
    let mut rng = Rng(14);
    for _ in 0..300 {
        let x = g.random_point(&mut rng, -2.0);
        let tri = Trilinear::stencil(&x, g.a, g.n);
        let prod = separable::stencil::<2>(&x, g.a, g.n, Trilinear::phi);
        for (a, axis) in tri.iter().enumerate() {
            for (m, &(node, weight, _)) in axis.iter().enumerate() {
                assert_eq!(prod.nodes[a][m], node);
                assert!((prod.weights[a][m] - weight).abs() < 1e-15);
            }
        }
    }
}

#[test]
fn the_wider_stencils_hold_every_node_of_non_zero_weight() {
    // the nodes outside the stencil have zero weight: the stencil misses nothing
    for r in offsets(4) {
        for (w, phi) in [(3usize, Roma3::phi as fn(f64) -> f64), (4, Peskin4::phi)] {
            let s = 5.0 + r - 0.5;
            let first = (s - (w as f64 / 2.0 - 1.0)).floor();
            assert_eq!(
                phi(s - (first - 1.0)),
                0.0,
                "node below the stencil, r = {r}"
            );
            assert_eq!(
                phi(s - (first + w as f64)),
                0.0,
                "node above the stencil, r = {r}"
            );
        }
    }
}
