//! The conversion and stability report of a fluid set-up ([`LbReport`], what `oif check`
//! prints).
//!
//! The peak speed estimate (lattice units) is the fastest wall, or, when a body force $f$
//! drives the flow, the slab Poiseuille peak $u = f H^2 / (8\rho\nu)$ over the narrowest
//! width $H$ that walls confine across the force; the Mach number is $u / c_s$ with
//! $c_s = 1/\sqrt3$. Above $u = 0.1$ the report warns.
//!
//! ```
//! use oif_integrators::lb::{Boundary, FluidParams, Shape};
//! use oif_core::Vec3;
//! // walls at y = 1 and y = 9 leave H = 8 fluid layers; f = 1e-5, rho = 1, nu = 0.1:
//! // u = f H^2 / (8 rho nu) = 8e-4
//! let r = FluidParams::new([4, 10, 1], 1.0, 1.0, 1.0, 0.1)
//!     .with_body_force_density(Vec3::new(1e-5, 0.0, 0.0))
//!     .with_boundary(Boundary::fixed(Shape::slab(1, 1.0, 9.0)))
//!     .check()
//!     .unwrap();
//! assert!((r.velocity_estimate_lb.unwrap() - 8e-4).abs() < 1e-15);
//! assert!(r.warnings.is_empty());
//! ```

use super::boundary::{self, FLUID, WallPlane};
use super::params::{FluidParams, Setup};

impl Setup {
    /// Largest fluid gap along `axis` that walls close on both sides, or `None` when some line
    /// along that axis is fluid all the way round (periodic, unbounded).
    fn bounded_width(&self, axis: usize) -> Option<usize> {
        let d = self.dims;
        let len = [d.nx, d.ny, d.nz][axis];
        let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
        let (n1, n2) = ([d.nx, d.ny, d.nz][a1], [d.nx, d.ny, d.nz][a2]);
        let mut widest = 0;
        for u in 0..n1 {
            for v in 0..n2 {
                let at = |s: usize| {
                    let mut ijk = [0; 3];
                    ijk[axis] = s;
                    ijk[a1] = u;
                    ijk[a2] = v;
                    self.flags[d.index(ijk[0], ijk[1], ijk[2])] == FLUID
                };
                let fluid = (0..len).filter(|s| at(*s)).count();
                if fluid == len {
                    return None;
                }
                // longest run, cyclically
                let mut best = 0;
                let mut cur = 0;
                for s in 0..2 * len {
                    if at(s % len) {
                        cur += 1;
                        best = best.max(cur);
                    } else {
                        cur = 0;
                    }
                }
                widest = widest.max(best.min(len));
            }
        }
        Some(widest)
    }

    pub(super) fn report(&self, p: &FluidParams) -> LbReport {
        let nu_lb = self.units.viscosity_to_lattice(p.kinematic_viscosity);
        let mut warnings = Vec::new();
        let wall_speed = self
            .wall_velocity
            .iter()
            .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
            .fold(0.0, f64::max);
        let mut estimate = Some(wall_speed);
        let fnorm = (self.body[0].powi(2) + self.body[1].powi(2) + self.body[2].powi(2)).sqrt();
        if fnorm > 0.0 {
            // the force drives flow along its direction; walls across it confine the flow.
            let main = (0..3)
                .max_by(|a, b| self.body[*a].abs().total_cmp(&self.body[*b].abs()))
                .unwrap_or(0);
            let h = (0..3)
                .filter(|a| *a != main)
                .filter_map(|a| self.bounded_width(a))
                .min();
            match h {
                Some(h) => {
                    let h = h as f64;
                    let u = fnorm * h * h / (8.0 * self.rho0 * nu_lb);
                    estimate = estimate.map(|e| e.max(u));
                }
                None => {
                    warnings.push(
                        "the body force drives flow that no wall confines, so it accelerates \
                         without bound; the Mach number cannot be estimated"
                            .to_string(),
                    );
                    estimate = None;
                }
            }
        }
        let mach = estimate.map(|u| u / super::lattice::CS2.sqrt());
        if let Some(u) = estimate.filter(|u| *u > 0.1) {
            warnings.push(format!(
                "estimated peak velocity {u:.3} in lattice units exceeds 0.1 (Mach {:.3}); \
                 hint: lower tau, the driving force or the wall velocity",
                u / super::lattice::CS2.sqrt()
            ));
        }
        let fluid_nodes = self.flags.iter().filter(|f| **f == FLUID).count();
        LbReport {
            grid: p.grid,
            agrid: p.agrid,
            tau: p.tau,
            collision: p.collision.name(),
            tau_plus: self.rates.tau_plus,
            tau_minus: self.rates.tau_minus,
            magic: self.rates.magic(),
            nu_lb,
            density_lb: self.rho0,
            body_force_density_lb: self.body,
            fluid_nodes,
            boundary_nodes: self.flags.len() - fluid_nodes,
            velocity_estimate_lb: estimate,
            mach_estimate: mach,
            walls: boundary::wall_planes(&self.dims, &self.flags, p.agrid),
            warnings,
        }
    }
}

/// The unit conversion and stability figures of a fluid set-up (what `oif check` prints).
#[derive(Debug, Clone, PartialEq)]
pub struct LbReport {
    /// Nodes along x, y, z.
    pub grid: [usize; 3],
    /// Node spacing (physical).
    pub agrid: f64,
    /// LB time step (physical).
    pub tau: f64,
    /// Collision operator name.
    pub collision: &'static str,
    /// $\tau^+ = 3\nu_{lb} + \tfrac12$.
    pub tau_plus: f64,
    /// $\tau^-$.
    pub tau_minus: f64,
    /// $\Lambda = (\tau^+-\tfrac12)(\tau^--\tfrac12)$.
    pub magic: f64,
    /// Lattice kinematic viscosity.
    pub nu_lb: f64,
    /// Lattice density (mass per cell).
    pub density_lb: f64,
    /// Lattice body force density (force per cell).
    pub body_force_density_lb: [f64; 3],
    /// Number of fluid nodes.
    pub fluid_nodes: usize,
    /// Number of boundary nodes.
    pub boundary_nodes: usize,
    /// Estimated peak speed in lattice units: the fastest wall, or the slab Poiseuille peak
    /// $f H^2 / (8\rho\nu)$ over the narrowest confining width $H$; `None` if unbounded.
    pub velocity_estimate_lb: Option<f64>,
    /// The estimate divided by $c_s = 1/\sqrt3$.
    pub mach_estimate: Option<f64>,
    /// Halfway wall planes found from the axis-aligned links.
    pub walls: Vec<WallPlane>,
    /// Warnings (speed above 0.1, unconfined driving).
    pub warnings: Vec<String>,
}

impl std::fmt::Display for LbReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [nx, ny, nz] = self.grid;
        writeln!(
            f,
            "fluid: D3Q19 {}, grid {nx} x {ny} x {nz} ({} fluid, {} boundary nodes)",
            self.collision, self.fluid_nodes, self.boundary_nodes
        )?;
        writeln!(f, "  agrid = {}, tau = {}", self.agrid, self.tau)?;
        writeln!(
            f,
            "  lattice: nu = {:.6}, rho = {:.6}, body force density = [{:.3e}, {:.3e}, {:.3e}]",
            self.nu_lb,
            self.density_lb,
            self.body_force_density_lb[0],
            self.body_force_density_lb[1],
            self.body_force_density_lb[2]
        )?;
        writeln!(
            f,
            "  tau+ = {:.6}, tau- = {:.6}, magic = {:.6}",
            self.tau_plus, self.tau_minus, self.magic
        )?;
        match (self.velocity_estimate_lb, self.mach_estimate) {
            (Some(u), Some(m)) => writeln!(
                f,
                "  peak velocity estimate {u:.4e} (lattice), Mach {m:.4e}"
            )?,
            _ => writeln!(f, "  peak velocity estimate: unbounded")?,
        }
        for w in self.walls.iter().take(12) {
            writeln!(
                f,
                "  wall {} = {} (solid on the {} side, {} links)",
                ["x", "y", "z"][w.axis],
                w.position,
                if w.solid_side > 0 { "+" } else { "-" },
                w.links
            )?;
        }
        if self.walls.len() > 12 {
            writeln!(f, "  ... {} more wall planes", self.walls.len() - 12)?;
        }
        for w in &self.warnings {
            writeln!(f, "  warning: {w}")?;
        }
        Ok(())
    }
}
