//! The D3Q19 lattice-Boltzmann fluid: set-up, the step, and core's [`Fluid`] trait.
//!
//! One step is, in lattice units: the collision of every fluid node with the force density
//! $F(x) = f_{body} + F_{field}(x)$ ([`trt`](super::trt) or [`mrt`](super::mrt) with
//! [`forcing`](super::forcing)), streaming fused with it ([`stream`](super::stream)), then
//! bounce-back on every wall link ([`boundary`](super::boundary)). The field $F_{field}$ is what
//! [`Fluid::spread_force`] accumulated since the previous step; it is cleared by the step and
//! kept for the velocity output, $u = (\sum_q f_q c_q + F/2)/\rho$.
//!
//! Nodes sit at cell centres, node $(i, j, k)$ at $((i+\tfrac12)a, (j+\tfrac12)a, (k+\tfrac12)a)$;
//! the box $[0, n_x a) \times [0, n_y a) \times [0, n_z a)$ is periodic where no boundary closes
//! it. Everything public is in physical (scene) units; see [`units`](super::units).
//!
//! ```
//! use oif_integrators::lb::{FluidParams, LbFluid};
//! use oif_core::fluid::Fluid;
//! use oif_core::Vec3;
//! let params = FluidParams::new([8, 8, 8], 1.0, 1.0, 1.0, 1.0 / 6.0);
//! let mut fluid = LbFluid::<f64>::new(params).unwrap();
//! let mass = fluid.total_mass();
//! fluid.spread_force(&Vec3::new(4.0, 4.0, 4.0), &Vec3::new(1e-3, 0.0, 0.0));
//! fluid.step().unwrap();
//! assert!((fluid.total_mass() - mass).abs() < 1e-12 * mass);
//! // the spread force went into the fluid's momentum
//! assert!((fluid.total_momentum()[0] - 1e-3).abs() < 1e-15);
//! ```

use oif_core::Vec3;
use oif_core::fluid::{Fluid, FluidError};

use super::boundary::{self, FLUID, Link, WallPlane};
use super::collision::{Collision, Rates};
use super::lattice::{Q, W, equilibrium};
use super::mrt::MrtOperator;
use super::real::Real;
use super::shapes::Shape;
use super::stream::{self, Dims, ForceInput, Op, Run};
use super::trt::TrtRates;
use super::units::{LbError, LbUnits};

/// A solid boundary: a shape and the velocity of its surface (physical units).
#[derive(Debug, Clone, PartialEq)]
pub struct Boundary {
    /// The region the boundary occupies.
    pub shape: Shape,
    /// Velocity of the wall (enters the moving-wall term of the bounce-back).
    pub velocity: Vec3,
}

impl Boundary {
    /// A boundary at rest.
    pub fn fixed(shape: Shape) -> Self {
        Self {
            shape,
            velocity: Vec3::zeros(),
        }
    }

    /// A boundary moving with `velocity`.
    pub fn moving(shape: Shape, velocity: Vec3) -> Self {
        Self { shape, velocity }
    }
}

/// Everything the fluid needs, in physical units.
#[derive(Debug, Clone, PartialEq)]
pub struct FluidParams {
    /// Nodes along x, y and z.
    pub grid: [usize; 3],
    /// Node spacing $a$.
    pub agrid: f64,
    /// LB time step $\tau$.
    pub tau: f64,
    /// Mass density $\rho$.
    pub density: f64,
    /// Kinematic viscosity $\nu$.
    pub kinematic_viscosity: f64,
    /// Uniform body force density $f$ (force per volume).
    pub body_force_density: Vec3,
    /// Collision operator.
    pub collision: Collision,
    /// Solid boundaries (at most 254); nodes inside none of them are fluid.
    pub boundaries: Vec<Boundary>,
}

impl FluidParams {
    /// A periodic box with the default collision (TRT, $\Lambda = 3/16$), no force, no walls.
    pub fn new(
        grid: [usize; 3],
        agrid: f64,
        tau: f64,
        density: f64,
        kinematic_viscosity: f64,
    ) -> Self {
        Self {
            grid,
            agrid,
            tau,
            density,
            kinematic_viscosity,
            body_force_density: Vec3::zeros(),
            collision: Collision::default(),
            boundaries: Vec::new(),
        }
    }

    /// Sets the body force density.
    pub fn with_body_force_density(mut self, f: Vec3) -> Self {
        self.body_force_density = f;
        self
    }

    /// Sets the collision operator.
    pub fn with_collision(mut self, c: Collision) -> Self {
        self.collision = c;
        self
    }

    /// Adds a boundary.
    pub fn with_boundary(mut self, b: Boundary) -> Self {
        self.boundaries.push(b);
        self
    }

    /// The unit system.
    pub fn units(&self) -> Result<LbUnits, LbError> {
        LbUnits::new(self.agrid, self.tau)
    }

    /// Validates the parameters and reports the conversion (what `oif check` prints). Builds
    /// the boundary flags, so it costs one pass over the grid.
    pub fn check(&self) -> Result<LbReport, LbError> {
        let setup = Setup::new(self)?;
        Ok(setup.report(self))
    }
}

/// Validated lattice quantities shared by `check` and `LbFluid::new`.
struct Setup {
    units: LbUnits,
    dims: Dims,
    rates: Rates,
    rho0: f64,
    body: [f64; 3],
    wall_velocity: Vec<[f64; 3]>,
    flags: Vec<u8>,
}

impl Setup {
    fn new(p: &FluidParams) -> Result<Self, LbError> {
        let units = p.units()?;
        let [nx, ny, nz] = p.grid;
        if nx == 0 || ny == 0 || nz == 0 {
            return Err(LbError::InvalidGrid {
                grid: p.grid,
                why: "every direction needs at least one node".into(),
            });
        }
        let n = nx
            .checked_mul(ny)
            .and_then(|v| v.checked_mul(nz))
            .filter(|v| v.checked_mul(Q * 8).is_some() && *v < u32::MAX as usize)
            .ok_or_else(|| LbError::InvalidGrid {
                grid: p.grid,
                why: "too many nodes".into(),
            })?;
        if p.boundaries.len() > 254 {
            return Err(LbError::InvalidGrid {
                grid: p.grid,
                why: format!(
                    "{} boundaries; at most 254 are supported",
                    p.boundaries.len()
                ),
            });
        }
        if !(p.density > 0.0 && p.density.is_finite()) {
            return Err(LbError::InvalidParameter {
                name: "density",
                value: p.density,
                expected: "a positive mass density",
            });
        }
        for a in 0..3 {
            if !p.body_force_density[a].is_finite() {
                return Err(LbError::InvalidParameter {
                    name: "body_force_density",
                    value: p.body_force_density[a],
                    expected: "finite components",
                });
            }
        }
        let tau_plus = units.tau_plus(p.kinematic_viscosity)?;
        let bulk = match p.collision {
            Collision::Mrt {
                bulk_viscosity: Some(nb),
                ..
            } => Some(units.viscosity_to_lattice(nb)),
            _ => None,
        };
        let rates = Rates::new(&p.collision, tau_plus, bulk)?;
        let dims = Dims { nx, ny, nz };
        let shapes: Vec<&Shape> = p.boundaries.iter().map(|b| &b.shape).collect();
        let flags = boundary::flags(&dims, p.agrid, &shapes);
        if flags.iter().all(|f| *f != FLUID) {
            return Err(LbError::NoFluid { grid: p.grid });
        }
        debug_assert_eq!(flags.len(), n);
        let wall_velocity = p
            .boundaries
            .iter()
            .map(|b| {
                [
                    units.velocity_to_lattice(b.velocity[0]),
                    units.velocity_to_lattice(b.velocity[1]),
                    units.velocity_to_lattice(b.velocity[2]),
                ]
            })
            .collect();
        let f = p.body_force_density;
        Ok(Self {
            units,
            dims,
            rates,
            rho0: units.density_to_lattice(p.density),
            body: [
                units.force_density_to_lattice(f[0]),
                units.force_density_to_lattice(f[1]),
                units.force_density_to_lattice(f[2]),
            ],
            wall_velocity,
            flags,
        })
    }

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

    fn report(&self, p: &FluidParams) -> LbReport {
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

/// Forces spread onto the lattice between two steps (lattice units), stored densely but
/// cleared sparsely.
#[derive(Debug, Clone, Default)]
struct ForceField {
    data: Vec<[f64; 3]>,
    rows: Vec<bool>,
    touched: Vec<usize>,
}

impl ForceField {
    fn add(&mut self, d: &Dims, idx: usize, f: [f64; 3]) {
        if self.data.is_empty() {
            self.data = vec![[0.0; 3]; d.n()];
            self.rows = vec![false; d.ny * d.nz];
        }
        for a in 0..3 {
            self.data[idx][a] += f[a];
        }
        self.rows[idx / d.nx] = true;
        self.touched.push(idx);
    }

    fn clear(&mut self, d: &Dims) {
        for &idx in &self.touched {
            self.data[idx] = [0.0; 3];
            self.rows[idx / d.nx] = false;
        }
        self.touched.clear();
    }

    fn active(&self) -> bool {
        !self.touched.is_empty()
    }

    fn at(&self, idx: usize) -> [f64; 3] {
        if self.active() {
            self.data[idx]
        } else {
            [0.0; 3]
        }
    }
}

/// A D3Q19 lattice-Boltzmann fluid whose populations are stored as `T` (`f64` or `f32`).
#[derive(Debug, Clone)]
pub struct LbFluid<T: Real = f64> {
    params: FluidParams,
    units: LbUnits,
    dims: Dims,
    rates: Rates,
    mrt: Option<MrtOperator>,
    rho0: f64,
    body: [f64; 3],
    pops: Vec<T>,
    flags: Vec<u8>,
    runs: Vec<Run>,
    links: Vec<Link>,
    wall_velocity: Vec<[f64; 3]>,
    pending: ForceField,
    last: ForceField,
    boundary_momentum: Vec<[f64; 3]>,
    steps: u64,
    fluid_nodes: usize,
}

impl<T: Real> LbFluid<T> {
    /// Builds the fluid at rest with the given density.
    pub fn new(params: FluidParams) -> Result<Self, LbError> {
        let setup = Setup::new(&params)?;
        let dims = setup.dims;
        let n = dims.n();
        let mut pops = vec![T::default(); Q * n];
        for q in 0..Q {
            let v = T::from_f64(W[q] * setup.rho0);
            pops[q * n..(q + 1) * n].fill(v);
        }
        let runs = boundary::runs(&dims, &setup.flags);
        let links = boundary::links(&dims, &setup.flags, &setup.wall_velocity, setup.rho0);
        let mrt = match params.collision {
            Collision::Mrt { .. } => Some(MrtOperator::new(&setup.rates)),
            _ => None,
        };
        let fluid_nodes = setup.flags.iter().filter(|f| **f == FLUID).count();
        Ok(Self {
            boundary_momentum: vec![[0.0; 3]; params.boundaries.len()],
            params,
            units: setup.units,
            dims,
            rates: setup.rates,
            mrt,
            rho0: setup.rho0,
            body: setup.body,
            pops,
            flags: setup.flags,
            runs,
            links,
            wall_velocity: setup.wall_velocity,
            pending: ForceField::default(),
            last: ForceField::default(),
            steps: 0,
            fluid_nodes,
        })
    }

    /// The conversion and stability report of this fluid.
    pub fn report(&self) -> LbReport {
        let setup = Setup {
            units: self.units,
            dims: self.dims,
            rates: self.rates,
            rho0: self.rho0,
            body: self.body,
            wall_velocity: self.wall_velocity.clone(),
            flags: self.flags.clone(),
        };
        setup.report(&self.params)
    }

    /// Makes `self` a copy of `other`'s evolving state (populations, step count, force fields,
    /// boundary momenta) without reallocating when both were built from the same parameters,
    /// so a caller can keep the last good state of a run at the cost of one copy per step.
    pub fn copy_state_from(&mut self, other: &Self) {
        if self.params != other.params || self.pops.len() != other.pops.len() {
            *self = other.clone();
            return;
        }
        self.pops.copy_from_slice(&other.pops);
        self.steps = other.steps;
        self.boundary_momentum.clone_from(&other.boundary_momentum);
        self.pending.clone_from(&other.pending);
        self.last.clone_from(&other.last);
    }

    /// The parameters the fluid was built from.
    pub fn params(&self) -> &FluidParams {
        &self.params
    }

    /// Nodes along x, y, z.
    pub fn grid(&self) -> [usize; 3] {
        [self.dims.nx, self.dims.ny, self.dims.nz]
    }

    /// The unit system.
    pub fn units(&self) -> LbUnits {
        self.units
    }

    /// Relaxation times.
    pub fn rates(&self) -> Rates {
        self.rates
    }

    /// Number of steps done.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Physical time elapsed, steps × tau.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.units.tau
    }

    /// Number of fluid nodes.
    pub fn fluid_nodes(&self) -> usize {
        self.fluid_nodes
    }

    /// Reference density in lattice units (mass per cell).
    pub fn density_lb(&self) -> f64 {
        self.rho0
    }

    /// Uniform body force density in lattice units (force per cell).
    pub fn body_force_density_lb(&self) -> [f64; 3] {
        self.body
    }

    /// Changes the uniform body force density (physical units).
    pub fn set_body_force_density(&mut self, f: Vec3) {
        self.params.body_force_density = f;
        for a in 0..3 {
            self.body[a] = self.units.force_density_to_lattice(f[a]);
        }
    }

    /// Centre of node (i, j, k), physical units.
    pub fn node_position(&self, ijk: [usize; 3]) -> Vec3 {
        let a = self.units.agrid;
        Vec3::new(
            (ijk[0] as f64 + 0.5) * a,
            (ijk[1] as f64 + 0.5) * a,
            (ijk[2] as f64 + 0.5) * a,
        )
    }

    /// Linear node index of (i, j, k) (x fastest).
    pub fn node_index(&self, ijk: [usize; 3]) -> usize {
        self.dims.index(ijk[0], ijk[1], ijk[2])
    }

    /// Boundary flag of every node, x fastest: 0 for fluid, `1 + b` for boundary `b`.
    pub fn flags(&self) -> &[u8] {
        &self.flags
    }

    /// Whether node `idx` is a fluid node.
    pub fn is_fluid_node(&self, idx: usize) -> bool {
        self.flags[idx] == FLUID
    }

    fn odd(&self) -> bool {
        self.steps % 2 == 1
    }

    /// The populations $f_q$ of node `idx` (lattice units), wherever the AA layout keeps them.
    pub fn populations(&self, idx: usize) -> [f64; Q] {
        let odd = self.odd();
        let mut f = [0.0; Q];
        for (q, fq) in f.iter_mut().enumerate() {
            *fq = self.pops[stream::location(&self.dims, idx, q, odd)].to_f64();
        }
        f
    }

    /// Overwrites the populations of fluid node `idx` (lattice units).
    pub fn set_populations(&mut self, idx: usize, f: &[f64; Q]) {
        let odd = self.odd();
        for (q, fq) in f.iter().enumerate() {
            let loc = stream::location(&self.dims, idx, q, odd);
            self.pops[loc] = T::from_f64(*fq);
        }
    }

    /// The force density on node `idx` in the last step (lattice units): body plus field.
    pub fn node_force_lb(&self, idx: usize) -> [f64; 3] {
        let f = self.last.at(idx);
        [
            self.body[0] + f[0],
            self.body[1] + f[1],
            self.body[2] + f[2],
        ]
    }

    /// Density and velocity of node `idx` in lattice units, $u = (\sum f c + F/2)/\rho$.
    /// Boundary nodes report the reference density and their wall velocity.
    pub fn node_state_lb(&self, idx: usize) -> (f64, [f64; 3]) {
        if self.flags[idx] != FLUID {
            return (
                self.rho0,
                self.wall_velocity[(self.flags[idx] - 1) as usize],
            );
        }
        let f = self.populations(idx);
        let (rho, j) = super::lattice::moments(&f);
        let force = self.node_force_lb(idx);
        (
            rho,
            [
                (j[0] + 0.5 * force[0]) / rho,
                (j[1] + 0.5 * force[1]) / rho,
                (j[2] + 0.5 * force[2]) / rho,
            ],
        )
    }

    /// Sets every fluid node to the equilibrium of the density and velocity that `init`
    /// returns for the node's centre (all physical units).
    pub fn initialize_with(&mut self, init: impl Fn(&Vec3) -> (f64, Vec3)) {
        for idx in 0..self.dims.n() {
            if self.flags[idx] != FLUID {
                continue;
            }
            let x = self.node_position(self.dims.coords(idx));
            let (rho, u) = init(&x);
            let rho = self.units.density_to_lattice(rho);
            let u = [
                self.units.velocity_to_lattice(u[0]),
                self.units.velocity_to_lattice(u[1]),
                self.units.velocity_to_lattice(u[2]),
            ];
            self.set_populations(idx, &equilibrium(rho, u));
        }
    }

    /// Runs `n` steps, stopping at the first failure.
    pub fn run(&mut self, n: usize) -> Result<(), FluidError> {
        for _ in 0..n {
            self.advance()?;
        }
        Ok(())
    }

    /// One step (the [`Fluid::step`] of this fluid).
    pub fn advance(&mut self) -> Result<(), FluidError> {
        let _span = tracing::trace_span!("lb_step").entered();
        self.last.clear(&self.dims);
        std::mem::swap(&mut self.last, &mut self.pending);
        let odd = self.odd();
        let op = match &self.mrt {
            Some(m) => Op::Mrt(m),
            None => Op::Trt(TrtRates {
                omega_plus: self.rates.omega_plus(),
                omega_minus: self.rates.omega_minus(),
            }),
        };
        let force = ForceInput {
            body: self.body,
            field: if self.last.active() {
                Some((&self.last.data, &self.last.rows))
            } else {
                None
            },
        };
        let failed =
            stream::stream_collide(&mut self.pops, &self.dims, &self.runs, odd, &op, &force);
        boundary::bounce_back(
            &mut self.pops,
            self.dims.n(),
            &self.links,
            odd,
            &mut self.boundary_momentum,
        );
        self.steps += 1;
        match failed {
            None => Ok(()),
            Some(f) => Err(FluidError {
                step: self.steps,
                node: self.dims.coords(f.node),
                what: if f.rho.is_nan() {
                    "a population is NaN".to_string()
                } else {
                    format!("the density is {:e} (lattice units)", f.rho)
                },
            }),
        }
    }

    /// Momentum the fluid gave boundary `b` during the last step divided by the step, i.e. the
    /// force on the boundary (physical units).
    pub fn boundary_force(&self, b: usize) -> Vec3 {
        let m = self.boundary_momentum[b];
        Vec3::new(
            self.units.force_from_lattice(m[0]),
            self.units.force_from_lattice(m[1]),
            self.units.force_from_lattice(m[2]),
        )
    }

    /// Total force applied to the fluid nodes in the last step (body force on every fluid node
    /// plus the spread field on fluid nodes), physical units.
    pub fn applied_force(&self) -> Vec3 {
        let mut s = [0.0; 3];
        for a in 0..3 {
            s[a] = self.body[a] * self.fluid_nodes as f64;
        }
        if self.last.active() {
            for idx in 0..self.dims.n() {
                if self.flags[idx] == FLUID {
                    for a in 0..3 {
                        s[a] += self.last.data[idx][a];
                    }
                }
            }
        }
        Vec3::new(
            self.units.force_from_lattice(s[0]),
            self.units.force_from_lattice(s[1]),
            self.units.force_from_lattice(s[2]),
        )
    }

    /// The forces spread since the last step, per node (lattice units; empty if none).
    pub fn pending_force_field(&self) -> &[[f64; 3]] {
        &self.pending.data
    }

    /// Trilinear stencil of `x` (physical): the 8 node indices and their weights. The weights
    /// are split so that they sum to one and every split of a value is exact (Sterbenz).
    fn stencil(&self, x: &Vec3) -> [[(usize, f64, f64); 2]; 3] {
        let n = [self.dims.nx, self.dims.ny, self.dims.nz];
        let mut out = [[(0usize, 0.0f64, 0.0f64); 2]; 3];
        for a in 0..3 {
            let s = x[a] / self.units.agrid - 0.5;
            let fl = s.floor();
            let t = s - fl;
            let i0 = (fl as i64).rem_euclid(n[a] as i64) as usize;
            let i1 = (i0 + 1) % n[a];
            out[a] = [(i0, 1.0 - t, t), (i1, t, 1.0 - t)];
        }
        out
    }
}

/// Splits `v` into parts with weights (1 - t, t) whose sum is exactly `v`: the larger part is
/// the rounded product, the smaller the exact remainder (Sterbenz's lemma).
#[inline]
fn split(v: f64, t: f64) -> (f64, f64) {
    if t <= 0.5 {
        let a = v * (1.0 - t);
        (a, v - a)
    } else {
        let b = v * t;
        (v - b, b)
    }
}

impl<T: Real> Fluid for LbFluid<T> {
    fn step(&mut self) -> Result<(), FluidError> {
        self.advance()
    }

    fn velocity_at(&self, x: &Vec3) -> Vec3 {
        let st = self.stencil(x);
        let mut u = [0.0; 3];
        for &(k, wz, _) in &st[2] {
            for &(j, wy, _) in &st[1] {
                for &(i, wx, _) in &st[0] {
                    let w = wx * wy * wz;
                    if w == 0.0 {
                        continue;
                    }
                    let (_, v) = self.node_state_lb(self.dims.index(i, j, k));
                    for a in 0..3 {
                        u[a] += w * v[a];
                    }
                }
            }
        }
        Vec3::new(
            self.units.velocity_from_lattice(u[0]),
            self.units.velocity_from_lattice(u[1]),
            self.units.velocity_from_lattice(u[2]),
        )
    }

    fn spread_force(&mut self, x: &Vec3, force: &Vec3) {
        let st = self.stencil(x);
        let f = [
            self.units.force_to_lattice(force[0]),
            self.units.force_to_lattice(force[1]),
            self.units.force_to_lattice(force[2]),
        ];
        let tz = st[2][1].1;
        let ty = st[1][1].1;
        let tx = st[0][1].1;
        for a in 0..3 {
            let (z0, z1) = split(f[a], tz);
            for (k, fz) in [(st[2][0].0, z0), (st[2][1].0, z1)] {
                let (y0, y1) = split(fz, ty);
                for (j, fy) in [(st[1][0].0, y0), (st[1][1].0, y1)] {
                    let (x0, x1) = split(fy, tx);
                    for (i, fx) in [(st[0][0].0, x0), (st[0][1].0, x1)] {
                        if fx != 0.0 {
                            let mut v = [0.0; 3];
                            v[a] = fx;
                            let idx = self.dims.index(i, j, k);
                            self.pending.add(&self.dims, idx, v);
                        }
                    }
                }
            }
        }
    }

    fn is_solid(&self, x: &Vec3) -> bool {
        self.params.boundaries.iter().any(|b| b.shape.contains(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_parts_sum_exactly() {
        for k in 0..1000 {
            let t = (k as f64 * 0.618034).fract();
            let v = 1.0 + k as f64 * 0.37;
            let (a, b) = split(v, t);
            assert_eq!(a + b, v);
        }
    }

    #[test]
    fn odd_parity_locations_round_trip() {
        let params = FluidParams::new([3, 4, 5], 1.0, 1.0, 1.0, 0.1);
        let mut fl = LbFluid::<f64>::new(params).unwrap();
        fl.steps = 1;
        let f: [f64; Q] = std::array::from_fn(|q| q as f64 + 0.5);
        fl.set_populations(17, &f);
        assert_eq!(fl.populations(17), f);
    }

    #[test]
    fn c_and_flags_agree() {
        // a node one cell inside a half-space wall is a boundary node
        let p = FluidParams::new([2, 4, 1], 1.0, 1.0, 1.0, 0.1).with_boundary(Boundary::fixed(
            Shape::HalfSpace {
                normal: Vec3::new(0.0, 1.0, 0.0),
                offset: 1.0,
            },
        ));
        let fl = LbFluid::<f64>::new(p).unwrap();
        assert_eq!(fl.flags()[0], 1);
        assert_eq!(fl.flags()[2], 0);
        assert_eq!(super::super::lattice::C[0], [0, 0, 0]);
    }
}
