//! Observables of the fluid, in physical units, and the arrays a `.vti` writer needs.
//!
//! - total mass $M = \sum_{x\,\in\,\text{fluid}} \sum_q f_q(x)$ (the mass unit is not scaled);
//! - population momentum $P = \sum_x \sum_q f_q c_q$ times $a/\tau$ (without the half force,
//!   so that $P(t+1) - P(t)$ is the applied force minus the wall drag, exactly);
//! - node velocity $u = (\sum_q f_q c_q + F/2)/\rho$ times $a/\tau$, and its maximum;
//! - the profile of one velocity component along one axis, averaged over the other two
//!   directions on fluid nodes only.
//!
//! Every sum runs over nodes in memory order (rows reduced in parallel into a vector, then
//! summed serially), so the result does not depend on the thread count.

use oif_core::Vec3;
use rayon::prelude::*;

use super::boundary::FLUID;
use super::lattice::{C, Q};
use super::real::Real;
use super::solver::LbFluid;

/// One layer of a velocity profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfilePoint {
    /// Position of the layer of nodes along the profile axis (physical).
    pub position: f64,
    /// Mean of the velocity component over the fluid nodes of the layer (physical).
    pub value: f64,
    /// Number of fluid nodes in the layer.
    pub nodes: usize,
}

impl<T: Real> LbFluid<T> {
    /// Per-row partial sums of `g(node)` over fluid nodes, reduced in row order.
    fn fluid_sum<const K: usize>(&self, g: impl Fn(usize) -> [f64; K] + Sync) -> [f64; K] {
        let [nx, ny, nz] = self.grid();
        let flags = self.flags();
        let rows: Vec<[f64; K]> = (0..ny * nz)
            .into_par_iter()
            .map(|row| {
                let mut s = [0.0; K];
                for idx in row * nx..(row + 1) * nx {
                    if flags[idx] == FLUID {
                        let v = g(idx);
                        for k in 0..K {
                            s[k] += v[k];
                        }
                    }
                }
                s
            })
            .collect();
        let mut total = [0.0; K];
        for r in rows {
            for k in 0..K {
                total[k] += r[k];
            }
        }
        total
    }

    /// Total fluid mass (physical mass units).
    pub fn total_mass(&self) -> f64 {
        self.fluid_sum(|idx| [self.populations(idx).iter().sum::<f64>()])[0]
    }

    /// Population momentum $\sum f_q c_q$ over fluid nodes (physical units), without the half
    /// force.
    pub fn total_momentum(&self) -> Vec3 {
        let p = self.fluid_sum(|idx| {
            let f = self.populations(idx);
            let mut j = [0.0; 3];
            for q in 0..Q {
                for a in 0..3 {
                    j[a] += f[q] * C[q][a] as f64;
                }
            }
            j
        });
        let s = self.units().velocity_from_lattice(1.0);
        Vec3::new(p[0] * s, p[1] * s, p[2] * s)
    }

    /// Density of node `idx` (physical).
    pub fn node_density(&self, idx: usize) -> f64 {
        self.units().density_from_lattice(self.node_state_lb(idx).0)
    }

    /// Velocity of node `idx` (physical), including the half force; boundary nodes report
    /// their wall velocity.
    pub fn node_velocity(&self, idx: usize) -> Vec3 {
        let u = self.node_state_lb(idx).1;
        let un = self.units();
        Vec3::new(
            un.velocity_from_lattice(u[0]),
            un.velocity_from_lattice(u[1]),
            un.velocity_from_lattice(u[2]),
        )
    }

    /// Largest speed $|u|$ over fluid nodes, lattice units.
    pub fn max_velocity_lb(&self) -> f64 {
        let [nx, ny, nz] = self.grid();
        let flags = self.flags();
        (0..ny * nz)
            .into_par_iter()
            .map(|row| {
                let mut m = 0.0f64;
                for idx in row * nx..(row + 1) * nx {
                    if flags[idx] == FLUID {
                        let u = self.node_state_lb(idx).1;
                        m = m.max((u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt());
                    }
                }
                m
            })
            .reduce(|| 0.0, f64::max)
    }

    /// Largest speed $|u|$ over fluid nodes (physical).
    pub fn max_velocity(&self) -> f64 {
        self.units().velocity_from_lattice(self.max_velocity_lb())
    }

    /// Velocity component `component` averaged over the fluid nodes of each layer normal to
    /// `axis` (0 = x, 1 = y, 2 = z); layers without fluid are left out. For a slab channel
    /// with walls normal to y, `velocity_profile(1, 0)` is the $u_x(y)$ profile.
    pub fn velocity_profile(&self, axis: usize, component: usize) -> Vec<ProfilePoint> {
        let g = self.grid();
        let mut sum = vec![0.0; g[axis]];
        let mut count = vec![0usize; g[axis]];
        for idx in 0..g[0] * g[1] * g[2] {
            if self.flags()[idx] != FLUID {
                continue;
            }
            let ijk = [idx % g[0], (idx / g[0]) % g[1], idx / (g[0] * g[1])];
            sum[ijk[axis]] += self.node_state_lb(idx).1[component];
            count[ijk[axis]] += 1;
        }
        let un = self.units();
        (0..g[axis])
            .filter(|s| count[*s] > 0)
            .map(|s| ProfilePoint {
                position: (s as f64 + 0.5) * un.agrid,
                value: un.velocity_from_lattice(sum[s] / count[s] as f64),
                nodes: count[s],
            })
            .collect()
    }

    /// Density of every node, x fastest (physical; boundary nodes report the reference
    /// density), for image-data output.
    pub fn density_field(&self) -> Vec<f64> {
        let [nx, ny, nz] = self.grid();
        (0..nx * ny * nz)
            .into_par_iter()
            .map(|idx| self.node_density(idx))
            .collect()
    }

    /// Velocity of every node, x fastest (physical), for image-data output.
    pub fn velocity_field(&self) -> Vec<[f64; 3]> {
        let [nx, ny, nz] = self.grid();
        (0..nx * ny * nz)
            .into_par_iter()
            .map(|idx| {
                let u = self.node_velocity(idx);
                [u[0], u[1], u[2]]
            })
            .collect()
    }

    /// Origin (centre of node (0,0,0)) and spacing of the image data, physical.
    pub fn image_geometry(&self) -> (Vec3, f64) {
        let a = self.units().agrid;
        (Vec3::new(0.5 * a, 0.5 * a, 0.5 * a), a)
    }
}
