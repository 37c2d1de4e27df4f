//! The D3Q19 lattice-Boltzmann fluid [`LbFluid`]: set-up, the step, and core's [`Fluid`] trait
//! (batched interpolation and spreading, state snapshots).
//!
//! One step is, in lattice units: the collision of every fluid node with the force density
//! $F(x) = f_{body} + F_{field}(x)$ ([`trt`](super::trt) or [`mrt`](super::mrt) with
//! [`forcing`](super::forcing)), streaming fused with it ([`stream`]), then
//! bounce-back on every wall link ([`boundary`]). The field $F_{field}$ is what
//! [`Fluid::spread`] accumulated since the previous step ([`force_field`](super::force_field));
//! it is cleared by the step and kept for the velocity output, $u = (\sum_q f_q c_q + F/2)/\rho$.
//! Interpolation and spreading use the [`Trilinear`] kernel over node velocities and the force
//! field; [`LbFluid::interpolate_with`] and [`LbFluid::spread_with`] take any other
//! [`Kernel`](crate::coupling::kernels::Kernel) (see [`crate::coupling::kernels`]), in
//! parallel for a large batch and with the serial loop's bits ([`exchange`](super::exchange)).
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
//! fluid.spread(&[Vec3::new(4.0, 4.0, 4.0)], &[Vec3::new(1e-3, 0.0, 0.0)]);
//! fluid.step().unwrap();
//! assert!((fluid.total_mass() - mass).abs() < 1e-12 * mass);
//! // the spread force went into the fluid's momentum
//! assert!((fluid.total_momentum()[0] - 1e-3).abs() < 1e-15);
//! ```

use oif_core::Vec3;
use oif_core::fluid::{Fluid, FluidError, FluidSnapshot, SnapshotError};

use super::boundary::{self, FLUID, Link};
use super::collision::{Collision, Rates};
use super::exchange::{Exchange, NodeVelocity};
use super::force_field::ForceField;
use super::lattice::{Q, W, equilibrium};
use super::mrt::MrtOperator;
use super::params::{FluidParams, Setup};
use super::real::Real;
use super::report::LbReport;
use super::stream::{self, Dims, ForceInput, Op, Run};
use super::trt::TrtRates;
use super::units::{LbError, LbUnits};
use crate::coupling::kernels::Trilinear;

/// Nodes [`LbFluid::row_velocities`] computes at once.
const ROW_LANES: usize = 4;

/// A D3Q19 lattice-Boltzmann fluid whose populations are stored as `T` (`f64` or `f32`).
#[derive(Debug, Clone)]
pub struct LbFluid<T: Real = f64> {
    pub(super) params: FluidParams,
    pub(super) units: LbUnits,
    pub(super) dims: Dims,
    pub(super) rates: Rates,
    pub(super) mrt: Option<MrtOperator>,
    pub(super) rho0: f64,
    pub(super) body: [f64; 3],
    pub(super) pops: Vec<T>,
    pub(super) flags: Vec<u8>,
    pub(super) runs: Vec<Run>,
    pub(super) links: Vec<Link>,
    pub(super) wall_velocity: Vec<[f64; 3]>,
    pub(super) pending: ForceField,
    pub(super) last: ForceField,
    pub(super) boundary_momentum: Vec<[f64; 3]>,
    pub(super) steps: u64,
    pub(super) fluid_nodes: usize,
    pub(super) exchange: Exchange,
    /// Fluid nodes from which a step streams in parallel ([`LbFluid::set_parallel_from`]).
    pub(super) parallel_from: usize,
    /// `stream::pull_offsets` of the grid for an even and an odd step: where a node's
    /// populations are, as offsets from it ([`LbFluid::populations_at`]).
    pub(super) pull: [[isize; Q]; 2],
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
            exchange: Exchange::default(),
            parallel_from: stream::PARALLEL_MIN_NODES,
            pull: [false, true].map(|odd| stream::pull_offsets(&dims, odd)),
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

    /// Streams and collides in parallel from `nodes` fluid nodes instead of
    /// `stream::PARALLEL_MIN_NODES` (16,384): for a caller whose steps keep the pool's workers
    /// busy around the fluid's, so that a small grid's parallel region does not wait for a
    /// worker to wake up (the simulation, when its coupling runs alongside the membranes). The
    /// bits are the same either way.
    pub fn set_parallel_from(&mut self, nodes: usize) {
        self.parallel_from = nodes;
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

    pub(super) fn odd(&self) -> bool {
        self.steps % 2 == 1
    }

    /// The populations $f_q$ of node `idx` (lattice units), wherever the AA layout keeps them.
    pub fn populations(&self, idx: usize) -> [f64; Q] {
        let at = stream::locations(&self.dims, idx, self.odd());
        std::array::from_fn(|q| self.pops[at[q]].to_f64())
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

    /// The stored populations' velocity $\sum f c/\rho$ of node `idx` in lattice units (no
    /// half force: the last step's velocity plus half its force, ESPResSo's stored velocity);
    /// boundary nodes report their wall velocity.
    pub fn node_population_velocity_lb(&self, idx: usize) -> [f64; 3] {
        self.node_population_velocity_at(idx, self.dims.coords(idx))
    }

    /// [`LbFluid::node_population_velocity_lb`] of node `idx` at `ijk` (its coordinates,
    /// which the exchange's stencils know: no division to find them).
    #[inline(always)]
    pub(super) fn node_population_velocity_at(&self, idx: usize, ijk: [usize; 3]) -> [f64; 3] {
        if self.flags[idx] != FLUID {
            return self.wall_velocity[(self.flags[idx] - 1) as usize];
        }
        self.fluid_velocity(
            idx,
            &self.populations_at(idx, ijk),
            NodeVelocity::Populations,
        )
        .1
    }

    /// Density and velocity `which` (lattice units) of fluid node `idx` whose populations are
    /// `f`: the one formula of [`LbFluid::node_state_at`] and of
    /// [`LbFluid::node_population_velocity_at`].
    // NOTE: `always` here and on the node functions the friction exchange's node pass calls:
    // as calls, the exchange took about 10 % longer (`cargo bench --bench friction`)
    #[inline(always)]
    pub(super) fn fluid_velocity(
        &self,
        idx: usize,
        f: &[f64; Q],
        which: NodeVelocity,
    ) -> (f64, [f64; 3]) {
        let (rho, j) = super::lattice::moments(f);
        match which {
            NodeVelocity::HalfForce => {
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
            NodeVelocity::Populations => (rho, [j[0] / rho, j[1] / rho, j[2] / rho]),
        }
    }

    /// The populations of node `idx` at `ijk`, as [`LbFluid::populations`]: at the fixed
    /// offsets [`LbFluid::pull`] from the node when its neighbours need no wrap (every node in
    /// an even step, a node off the grid's faces in an odd one), else where
    /// `stream::locations_at` finds them.
    #[inline(always)]
    pub(super) fn populations_at(&self, idx: usize, [i, j, k]: [usize; 3]) -> [f64; Q] {
        let odd = self.odd();
        let d = &self.dims;
        let mut f = [0.0; Q];
        if !odd || (i > 0 && i + 1 < d.nx && j > 0 && j + 1 < d.ny && k > 0 && k + 1 < d.nz) {
            for (fq, &o) in f.iter_mut().zip(&self.pull[usize::from(odd)]) {
                *fq = self.pops[idx.wrapping_add_signed(o)].to_f64();
            }
        } else {
            let at = stream::locations_at(d, [i, j, k], odd);
            for (fq, &l) in f.iter_mut().zip(&at) {
                *fq = self.pops[l].to_f64();
            }
        }
        f
    }

    /// The velocity `which` (lattice units) of the nodes of row `row` (`j + ny k`) whose bits
    /// are set in `needed` (bit `i % 64` of word `i / 64` for node `i`) into `out[i]` (`out`
    /// the row's nodes; the others are left as they are, or written): the bits of
    /// [`LbFluid::node_state_at`] / [`LbFluid::node_population_velocity_at`] of each node.
    /// The populations of a row lie one after another in each of the 19 arrays, so the nodes
    /// whose populations are at fixed offsets (every node after an even step, the ones off
    /// the grid's faces after an odd one) are read [`ROW_LANES`] at a time, as vectors.
    pub(super) fn row_velocities(
        &self,
        which: NodeVelocity,
        row: usize,
        needed: &[u64],
        out: &mut [[f64; 3]],
    ) {
        let d = &self.dims;
        let (j, k) = (row % d.ny, row / d.ny);
        let odd = self.odd();
        let base = d.nx * row;
        let one = |i: usize| {
            let idx = base + i;
            match which {
                NodeVelocity::HalfForce => self.node_state_at(idx, [i, j, k]).1,
                NodeVelocity::Populations => self.node_population_velocity_at(idx, [i, j, k]),
            }
        };
        // the nodes at fixed offsets: [a, b)
        let (a, b) = if !odd {
            (0, d.nx)
        } else if j > 0 && j + 1 < d.ny && k > 0 && k + 1 < d.nz {
            (1, d.nx - 1)
        } else {
            (0, 0)
        };
        let pull = &self.pull[usize::from(odd)];
        let forced = self.last.active();
        // NOTE: 64 is a multiple of ROW_LANES, so a chunk's bits lie in one word
        for i in (0..d.nx).step_by(ROW_LANES) {
            let mask = (needed[i / 64] >> (i % 64)) & ((1 << ROW_LANES) - 1);
            if mask == 0 {
                continue;
            }
            if i < a || i + ROW_LANES > b {
                for l in 0..ROW_LANES.min(d.nx - i) {
                    if mask & (1 << l) != 0 {
                        out[i + l] = one(i + l);
                    }
                }
                continue;
            }
            let idx = base + i;
            let f: [[f64; ROW_LANES]; Q] = std::array::from_fn(|q| {
                let at = idx.wrapping_add_signed(pull[q]);
                let p = &self.pops[at..at + ROW_LANES];
                std::array::from_fn(|l| p[l].to_f64())
            });
            let (rho, m) = super::lattice::moments_lanes(&f);
            for l in 0..ROW_LANES {
                let node = idx + l;
                out[i + l] = if self.flags[node] != FLUID {
                    self.wall_velocity[(self.flags[node] - 1) as usize]
                } else {
                    match which {
                        NodeVelocity::HalfForce => {
                            let field = if forced {
                                self.last.data[node]
                            } else {
                                [0.0; 3]
                            };
                            let force: [f64; 3] = std::array::from_fn(|a| self.body[a] + field[a]);
                            std::array::from_fn(|a| (m[a][l] + 0.5 * force[a]) / rho[l])
                        }
                        NodeVelocity::Populations => std::array::from_fn(|a| m[a][l] / rho[l]),
                    }
                };
            }
        }
    }

    /// Density and velocity of node `idx` in lattice units, $u = (\sum f c + F/2)/\rho$.
    /// Boundary nodes report the reference density and their wall velocity.
    pub fn node_state_lb(&self, idx: usize) -> (f64, [f64; 3]) {
        self.node_state_at(idx, self.dims.coords(idx))
    }

    /// [`LbFluid::node_state_lb`] of node `idx` at `ijk`.
    #[inline(always)]
    pub(super) fn node_state_at(&self, idx: usize, ijk: [usize; 3]) -> (f64, [f64; 3]) {
        if self.flags[idx] != FLUID {
            return (
                self.rho0,
                self.wall_velocity[(self.flags[idx] - 1) as usize],
            );
        }
        self.fluid_velocity(idx, &self.populations_at(idx, ijk), NodeVelocity::HalfForce)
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
        let failed = stream::stream_collide(
            &mut self.pops,
            &self.dims,
            &self.runs,
            odd,
            &op,
            &force,
            self.parallel_from,
        );
        boundary::bounce_back(
            &mut self.pops,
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
}

impl<T: Real> Fluid for LbFluid<T> {
    fn step(&mut self) -> Result<(), FluidError> {
        self.advance()
    }

    fn interpolate(&self, points: &[Vec3], out: &mut [Vec3]) {
        self.interpolate_with(Trilinear, points, out)
    }

    fn spread(&mut self, points: &[Vec3], forces: &[Vec3]) {
        self.spread_with(Trilinear, points, forces)
    }

    fn is_solid(&self, x: &Vec3) -> bool {
        self.params.boundaries.iter().any(|b| b.shape.contains(x))
    }

    fn save_state(&self, into: &mut FluidSnapshot) {
        self.save_snapshot(into)
    }

    fn restore_state(&mut self, from: &FluidSnapshot) -> Result<(), SnapshotError> {
        self.restore_snapshot(from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lb::{Boundary, Shape};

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
    fn all_locations_at_once_are_the_locations_one_by_one() {
        for grid in [[1, 2, 3], [4, 5, 6]] {
            let d = Dims {
                nx: grid[0],
                ny: grid[1],
                nz: grid[2],
            };
            for idx in 0..d.n() {
                for odd in [false, true] {
                    let one: [usize; Q] =
                        std::array::from_fn(|q| stream::location(&d, idx, q, odd));
                    assert_eq!(stream::locations(&d, idx, odd), one, "{grid:?} {idx} {odd}");
                }
            }
        }
    }

    #[test]
    fn row_velocities_are_the_node_velocities_for_both_layouts() {
        use crate::lb::exchange::NodeVelocity;
        // a grid whose rows are longer than a word of the needed-bits, a wall, a force field,
        // every row (the faces too) after an even and after an odd step
        let p = FluidParams::new([70, 5, 4], 1.0, 1.0, 1.0, 0.1)
            .with_boundary(Boundary::fixed(Shape::slab(1, 1.0, 4.0)));
        let mut fl = LbFluid::<f64>::new(p).unwrap();
        let n = fl.dims.n();
        for idx in 0..n {
            if fl.flags[idx] == FLUID {
                let f: [f64; Q] = std::array::from_fn(|q| {
                    W[q] * (1.0 + 0.1 * ((idx * Q + q) as f64 * 0.618).fract())
                });
                fl.set_populations(idx, &f);
            }
        }
        for parity in 0..2 {
            let points: Vec<Vec3> = (0..40)
                .map(|m| Vec3::new(m as f64 * 1.7 + 0.3, 1.5 + (m % 3) as f64, 0.7 * m as f64))
                .collect();
            let forces = vec![Vec3::new(1e-3, -2e-3, 5e-4); points.len()];
            fl.spread(&points, &forces);
            fl.advance().unwrap();
            assert_eq!(fl.odd(), parity == 0);
            let d = fl.dims;
            let words = d.nx.div_ceil(64);
            for which in [NodeVelocity::HalfForce, NodeVelocity::Populations] {
                for row in 0..d.ny * d.nz {
                    // every node needed, and every other one
                    for pattern in [u64::MAX, 0x5555_5555_5555_5555] {
                        let needed = vec![pattern; words];
                        let mut out = vec![[f64::NAN; 3]; d.nx];
                        fl.row_velocities(which, row, &needed, &mut out);
                        for (i, u) in out.iter().enumerate() {
                            let idx = i + d.nx * row;
                            let ijk = d.coords(idx);
                            let want = match which {
                                NodeVelocity::HalfForce => fl.node_state_at(idx, ijk).1,
                                NodeVelocity::Populations => {
                                    fl.node_population_velocity_at(idx, ijk)
                                }
                            };
                            // a node not needed is left, or written with its velocity
                            let needed = pattern >> (i % 64) & 1 == 1;
                            if needed || !u[0].is_nan() {
                                assert_eq!(u.map(f64::to_bits), want.map(f64::to_bits), "{idx}");
                            }
                        }
                    }
                }
            }
        }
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
