//! The analytic velocity field of a scene's fluid, when its set-up is one of the flows that
//! have one, and the error of the lattice against it: `summary.json`'s `fluid.analytic`
//! (`docs/SCENES.md`), the observable of the fluid accuracy study (`docs/ACCURACY.md`).
//!
//! The flow is recognised from the set-up alone ([`detect`]), so a scene declares nothing:
//!
//! - **Taylor–Green**: `initial: taylor_green(u0)`, no boundary node, no body force. The field
//!   u0 e^(−2νk²t) (−cos kx sin ky, sin kx cos ky, 0), k = 2π/(nx·agrid), at the lattice's
//!   time t (the decaying solution of the incompressible Navier–Stokes equations).
//! - **Duct**: a uniform body force f along one axis, fixed boundaries whose fluid nodes are
//!   exactly the nodes of a rectangle of the two other axes (every layer along the force the
//!   same), with walls halfway between the last fluid and the first solid node on both sides
//!   of both axes. The steady series solution, with Y and Z from the centre and half-widths A
//!   and B, α = nπ/(2A):
//!
//!   ```text
//!   u = f/μ · [ (A² − Y²)/2 − (16A²/π³) Σ_{n odd} (−1)^((n−1)/2) cos(αY) cosh(αZ) / (cosh(αB) n³) ]
//!   ```
//!
//!   (the parabola of the slab between the walls normal to Y, less what the walls normal to Z
//!   take; the terms fall as e^(−α(B−|Z|)), summed until they are below 10⁻¹⁷ of the parabola).
//! - **Slab**: the same with walls on one of the two axes only (the other periodic): the
//!   parabola f/(2μ) (y − y₀)(y₁ − y).
//!
//! μ = ρν. The duct and slab fields are steady states: the error is meaningful once the run
//! has reached steady state (the built-in `lb/poiseuille-duct` runs 15 decay times). A scene
//! whose fluid is coupled to objects is not compared ([`crate::output`] leaves
//! `fluid.analytic` out), since the objects' forces change the flow.

use crate::spec::{FluidSpec, InitialSpec};
use oif_core::Vec3;
use oif_integrators::lb::LatticeFluid;
use std::f64::consts::PI;

/// A flow with an analytic velocity field.
#[derive(Debug, Clone, PartialEq)]
pub enum Flow {
    /// The decaying Taylor–Green vortex.
    TaylorGreen {
        /// Initial amplitude.
        u0: f64,
        /// Wave number 2π/L.
        k: f64,
        /// Kinematic viscosity.
        nu: f64,
    },
    /// Steady Poiseuille flow in a rectangular duct (`across[1]` walled too) or a slab
    /// (`across[1]` periodic: `walls[1]` is `None`).
    Channel {
        /// The axis the body force drives along.
        axis: usize,
        /// The two other axes.
        across: [usize; 2],
        /// The wall positions (lower, upper) along each axis of `across`; `None`: periodic.
        walls: [Option<(f64, f64)>; 2],
        /// The body force density along `axis`.
        force: f64,
        /// The dynamic viscosity ρν.
        mu: f64,
    },
}

impl Flow {
    /// `taylor_green`, `duct` or `slab`.
    pub fn name(&self) -> &'static str {
        match self {
            Flow::TaylorGreen { .. } => "taylor_green",
            Flow::Channel {
                walls: [_, None], ..
            } => "slab",
            Flow::Channel { .. } => "duct",
        }
    }

    /// The analytic velocity at `x` and time `t`.
    pub fn velocity(&self, x: &Vec3, t: f64) -> Vec3 {
        match *self {
            Flow::TaylorGreen { u0, k, nu } => {
                let a = u0 * (-2.0 * nu * k * k * t).exp();
                Vec3::new(
                    -a * (k * x[0]).cos() * (k * x[1]).sin(),
                    a * (k * x[0]).sin() * (k * x[1]).cos(),
                    0.0,
                )
            }
            Flow::Channel {
                axis,
                across,
                walls,
                force,
                mu,
            } => {
                let mut u = Vec3::zeros();
                u[axis] = match walls {
                    [Some(y), None] => slab_velocity(x[across[0]], y, force, mu),
                    [Some(y), Some(z)] => {
                        duct_velocity(x[across[0]], x[across[1]], y, z, force, mu)
                    }
                    _ => 0.0,
                };
                u
            }
        }
    }
}

/// The slab parabola between walls `y = (y0, y1)`.
pub fn slab_velocity(y: f64, (y0, y1): (f64, f64), f: f64, mu: f64) -> f64 {
    f / (2.0 * mu) * (y - y0) * (y1 - y)
}

/// The series solution of the duct between walls `wy` and `wz` (module docs) at (y, z).
pub fn duct_velocity(y: f64, z: f64, wy: (f64, f64), wz: (f64, f64), f: f64, mu: f64) -> f64 {
    let a = 0.5 * (wy.1 - wy.0);
    let b = 0.5 * (wz.1 - wz.0);
    let yy = y - 0.5 * (wy.0 + wy.1);
    let zz = (z - 0.5 * (wz.0 + wz.1)).abs();
    let parabola = 0.5 * (a * a - yy * yy);
    if zz >= b {
        return 0.0;
    }
    let c = 16.0 * a * a / PI.powi(3);
    let mut sum = 0.0;
    let mut n = 1u32;
    loop {
        let nf = f64::from(n);
        let alpha = nf * PI / (2.0 * a);
        // cosh(αZ)/cosh(αB) without overflow.
        let ratio = (alpha * (zz - b)).exp() * (1.0 + (-2.0 * alpha * zz).exp())
            / (1.0 + (-2.0 * alpha * b).exp());
        let sign = if (n / 2).is_multiple_of(2) { 1.0 } else { -1.0 };
        let term = c * sign * (alpha * yy).cos() * ratio / (nf * nf * nf);
        sum += term;
        // The terms that follow are bounded by this one's envelope.
        if c * ratio * 2.0 / (nf * nf * nf) < 1e-17 * (0.5 * a * a) || n > 200_001 {
            break;
        }
        n += 2;
    }
    f / mu * (parabola - sum)
}

/// The flow the set-up is (module docs), if any. `spec` is the scene's fluid section,
/// `moving` whether any boundary moves, `lattice` the fluid as built.
pub fn detect(spec: &FluidSpec, moving: bool, lattice: &dyn LatticeFluid) -> Option<Flow> {
    let f = spec.body_force_density;
    let flags = lattice.flags();
    let all_fluid = flags.iter().all(|&b| b == 0);
    if let InitialSpec::TaylorGreen { u0 } = spec.initial {
        let [nx, ny, _] = spec.grid;
        return (all_fluid && f == [0.0; 3] && nx == ny && u0 != 0.0).then(|| Flow::TaylorGreen {
            u0,
            k: 2.0 * PI / (nx as f64 * spec.agrid),
            nu: spec.kinematic_viscosity,
        });
    }
    if moving {
        return None;
    }
    let driven: Vec<usize> = (0..3).filter(|&a| f[a] != 0.0).collect();
    let &[axis] = driven.as_slice() else {
        return None;
    };
    let across = [(axis + 1) % 3, (axis + 2) % 3];
    let grid = lattice.grid();
    let index = |ijk: [usize; 3]| ijk[0] + grid[0] * (ijk[1] + grid[1] * ijk[2]);
    // The indices along each transverse axis that hold fluid somewhere.
    let mut holds = [vec![false; grid[across[0]]], vec![false; grid[across[1]]]];
    for k in 0..grid[2] {
        for j in 0..grid[1] {
            for i in 0..grid[0] {
                let ijk = [i, j, k];
                if flags[index(ijk)] == 0 {
                    holds[0][ijk[across[0]]] = true;
                    holds[1][ijk[across[1]]] = true;
                }
            }
        }
    }
    // The fluid must be exactly the product of the two ranges (a rectangle, every layer
    // along the force alike).
    for k in 0..grid[2] {
        for j in 0..grid[1] {
            for i in 0..grid[0] {
                let ijk = [i, j, k];
                let inside = holds[0][ijk[across[0]]] && holds[1][ijk[across[1]]];
                if inside != (flags[index(ijk)] == 0) {
                    return None;
                }
            }
        }
    }
    let agrid = spec.agrid;
    let mut walls = [None, None];
    for (w, h) in holds.iter().enumerate() {
        let first = h.iter().position(|&x| x)?;
        let last = h.iter().rposition(|&x| x)?;
        if h[first..=last].iter().any(|&x| !x) {
            return None;
        }
        if first == 0 && last + 1 == h.len() {
            continue;
        }
        let mut at = [0; 3];
        at[across[w]] = first;
        let lo = lattice.node_position(at)[across[w]] - 0.5 * agrid;
        at[across[w]] = last;
        let hi = lattice.node_position(at)[across[w]] + 0.5 * agrid;
        walls[w] = Some((lo, hi));
    }
    let (across, walls) = match walls {
        [Some(_), _] => (across, walls),
        [None, Some(z)] => ([across[1], across[0]], [Some(z), None]),
        [None, None] => return None,
    };
    Some(Flow::Channel {
        axis,
        across,
        walls,
        force: f[axis],
        mu: spec.density * spec.kinematic_viscosity,
    })
}

/// The lattice against its analytic field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    /// √(Σ|u − u*|² / Σ|u*|²) over the fluid nodes.
    pub l2_error: f64,
    /// max |u − u*| / max |u*| over the fluid nodes.
    pub max_error: f64,
    /// max |u*| over the fluid nodes.
    pub peak: f64,
    /// The time compared at.
    pub time: f64,
}

/// Compares the lattice's velocity field at its current time with `flow`'s. `None` when the
/// analytic field vanishes at every fluid node (no relative error exists).
pub fn compare(lattice: &dyn LatticeFluid, flow: &Flow) -> Option<Comparison> {
    let t = lattice.time();
    let grid = lattice.grid();
    let flags = lattice.flags();
    let field = lattice.velocity_field();
    let (mut num, mut den, mut worst, mut peak) = (0.0, 0.0, 0.0f64, 0.0f64);
    let mut idx = 0;
    for k in 0..grid[2] {
        for j in 0..grid[1] {
            for i in 0..grid[0] {
                if flags[idx] == 0 {
                    let exact = flow.velocity(&lattice.node_position([i, j, k]), t);
                    let u = Vec3::from(field[idx]);
                    let d = (u - exact).norm();
                    num += d * d;
                    den += exact.norm_squared();
                    worst = worst.max(d);
                    peak = peak.max(exact.norm());
                }
                idx += 1;
            }
        }
    }
    (den > 0.0 && peak > 0.0).then(|| Comparison {
        l2_error: (num / den).sqrt(),
        max_error: worst / peak,
        peak,
        time: t,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain series of `integrators/tests/lb_flows.rs` for the square (0, L)².
    fn square_duct_naive(y: f64, z: f64, l: f64, f: f64, mu: f64) -> f64 {
        let a = 0.5 * l;
        let (yy, zz) = (y - a, z - a);
        let mut s = 0.0;
        let mut n = 1;
        while n < 400 {
            let nf = n as f64;
            let sign = if (n / 2) % 2 == 0 { 1.0 } else { -1.0 };
            let ratio = (nf * PI * zz / (2.0 * a)).cosh() / (nf * PI / 2.0).cosh();
            s += sign * (1.0 - ratio) * (nf * PI * yy / (2.0 * a)).cos() / nf.powi(3);
            n += 2;
        }
        16.0 * a * a * f / (mu * PI.powi(3)) * s
    }

    #[test]
    fn the_duct_series_matches_the_plain_series_and_the_known_peak() {
        let (l, f, mu) = (16.0, 0.01, 1.0);
        for &(y, z) in &[
            (8.0, 8.0),
            (1.5, 8.0),
            (3.25, 14.5),
            (0.5, 0.5),
            (12.0, 15.9),
        ] {
            let u = duct_velocity(y + 1.0, z + 1.0, (1.0, 17.0), (1.0, 17.0), f, mu);
            let v = square_duct_naive(y, z, l, f, mu);
            assert!(
                (u - v).abs() < 1e-6 * v.abs().max(1e-3),
                "({y}, {z}): {u} vs {v}"
            );
        }
        // The centre of a square duct: 0.07367135 f L²/μ.
        let c = duct_velocity(9.0, 9.0, (1.0, 17.0), (1.0, 17.0), f, mu) / (f * l * l / mu);
        assert!((c - 0.073_671_35).abs() < 1e-8, "{c}");
        // Symmetric in y and z, zero on the walls.
        let a = duct_velocity(4.0, 11.0, (1.0, 17.0), (1.0, 17.0), f, mu);
        let b = duct_velocity(11.0, 4.0, (1.0, 17.0), (1.0, 17.0), f, mu);
        assert!((a - b).abs() < 1e-12 * a, "{a} vs {b}");
        assert!(duct_velocity(1.0, 9.0, (1.0, 17.0), (1.0, 17.0), f, mu).abs() < 1e-12);
        assert_eq!(
            duct_velocity(9.0, 17.0, (1.0, 17.0), (1.0, 17.0), f, mu),
            0.0
        );
    }

    #[test]
    fn a_wide_duct_is_the_slab_parabola_in_its_middle() {
        // Walls 2 apart in y, 200 apart in z: at the centre of z, the slab.
        let (f, mu) = (0.3, 0.7);
        for y in [0.1, 0.5, 1.0, 1.7] {
            let u = duct_velocity(y, 100.0, (0.0, 2.0), (0.0, 200.0), f, mu);
            let s = slab_velocity(y, (0.0, 2.0), f, mu);
            assert!((u - s).abs() < 1e-12 * s, "{y}: {u} vs {s}");
        }
    }
}
