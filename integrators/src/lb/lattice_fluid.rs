//! [`LatticeFluid`]: an LB fluid of either storage precision behind one object-safe trait, so
//! that a scene holds a `Box<dyn LatticeFluid>` and a coupling borrows it as `&mut dyn Fluid`
//! (trait upcasting), without naming the precision.
//!
//! Each method forwards to [`LbFluid`]'s inherent method of the same name (physical units;
//! `interpolate_by` / `spread_by` to `interpolate_with` / `spread_with` with the kernel a
//! [`KernelChoice`] names); dispatch is once per call, and every call is a whole-lattice or
//! whole-batch operation.
//!
//! ```
//! use oif_integrators::lb::{FluidParams, LatticeFluid, Precision, new_fluid};
//! use oif_core::fluid::Fluid;
//! use oif_core::Vec3;
//! let mut l = new_fluid(FluidParams::new([4, 4, 4], 1.0, 1.0, 1.0, 0.1), Precision::F32).unwrap();
//! assert_eq!(l.precision(), Precision::F32);
//! let fluid: &mut dyn Fluid = l.as_mut();
//! fluid.spread(&[Vec3::new(2.0, 2.0, 2.0)], &[Vec3::new(1e-3, 0.0, 0.0)]);
//! fluid.step().unwrap();
//! assert_eq!(l.steps(), 1);
//! assert!((l.total_mass() - 64.0).abs() < 1e-4);
//! ```

use oif_core::Vec3;
use oif_core::fluid::Fluid;

use super::collision::Rates;
use super::exchange::NodeVelocity;
use super::observables::ProfilePoint;
use super::params::FluidParams;
use super::real::{Precision, Real};
use super::report::LbReport;
use super::solver::LbFluid;
use super::units::{LbError, LbUnits};
use crate::coupling::kernels::{Kernel, KernelChoice, KernelVisitor};

/// The observables and set-up of an LB fluid, independent of its storage precision.
pub trait LatticeFluid: Fluid + std::fmt::Debug {
    /// The storage precision of the populations.
    fn precision(&self) -> Precision;
    /// The parameters the fluid was built from.
    fn params(&self) -> &FluidParams;
    /// Nodes along x, y, z.
    fn grid(&self) -> [usize; 3];
    /// The unit system.
    fn units(&self) -> LbUnits;
    /// Relaxation times.
    fn rates(&self) -> Rates;
    /// LB steps done.
    fn steps(&self) -> u64;
    /// Physical time elapsed, steps × tau.
    fn time(&self) -> f64;
    /// The conversion and stability report.
    fn report(&self) -> LbReport;
    /// Number of fluid nodes.
    fn fluid_nodes(&self) -> usize;
    /// Total fluid mass.
    fn total_mass(&self) -> f64;
    /// Population momentum over fluid nodes, without the half force.
    fn total_momentum(&self) -> Vec3;
    /// Largest fluid speed.
    fn max_velocity(&self) -> f64;
    /// Layer-averaged velocity profile of `component` along `axis`.
    fn velocity_profile(&self, axis: usize, component: usize) -> Vec<ProfilePoint>;
    /// Density of every node, x fastest.
    fn density_field(&self) -> Vec<f64>;
    /// Velocity of every node, x fastest.
    fn velocity_field(&self) -> Vec<[f64; 3]>;
    /// Boundary flag of every node (0 fluid, 1 + b boundary b), x fastest.
    fn flags(&self) -> &[u8];
    /// Origin (centre of node (0,0,0)) and spacing of the image data.
    fn image_geometry(&self) -> (Vec3, f64);
    /// Centre of node (i, j, k).
    fn node_position(&self, ijk: [usize; 3]) -> Vec3;
    /// Force on boundary `b` in the last step.
    fn boundary_force(&self, b: usize) -> Vec3;
    /// Total force applied to the fluid nodes in the last step.
    fn applied_force(&self) -> Vec3;
    /// Changes the uniform body force density.
    fn set_body_force_density(&mut self, f: Vec3);
    /// [`LbFluid::set_parallel_from`].
    fn set_parallel_from(&mut self, nodes: usize);
    /// Fluid nodes from which a step streams in parallel.
    fn parallel_from(&self) -> usize;
    /// Sets every fluid node to the equilibrium of `init(x) = (density, velocity)`.
    fn initialize_with(&mut self, init: &dyn Fn(&Vec3) -> (f64, Vec3));
    /// [`LbFluid::interpolate_with`] the kernel `kernel` names.
    fn interpolate_by(&self, kernel: KernelChoice, points: &[Vec3], out: &mut [Vec3]);
    /// [`LbFluid::spread_with`] the kernel `kernel` names.
    fn spread_by(&mut self, kernel: KernelChoice, points: &[Vec3], forces: &[Vec3]);
    /// [`LbFluid::interpolate_velocity_with`] the kernel `kernel` names, of node velocity `which`.
    fn interpolate_velocity_by(
        &self,
        kernel: KernelChoice,
        which: NodeVelocity,
        points: &[Vec3],
        out: &mut [Vec3],
    );
    /// [`LbFluid::interpolate_and_spread`]: trilinear interpolation of node velocity `which`
    /// at each point and the spread of the forces `react(u, f)` writes into `f` from the
    /// velocities `u` of all points, one stencil per point and one call of `react`.
    fn interpolate_and_spread(
        &mut self,
        which: NodeVelocity,
        points: &[Vec3],
        react: &mut dyn FnMut(&[Vec3], &mut [Vec3]),
    );
}

struct Interpolate<'a, T: Real> {
    fluid: &'a LbFluid<T>,
    which: NodeVelocity,
    points: &'a [Vec3],
    out: &'a mut [Vec3],
}

impl<T: Real> KernelVisitor for Interpolate<'_, T> {
    type Output = ();
    fn visit<K: Kernel + Copy + Send + Sync>(self, kernel: K) {
        self.fluid
            .interpolate_velocity_with(kernel, self.which, self.points, self.out)
    }
}

struct Spread<'a, T: Real> {
    fluid: &'a mut LbFluid<T>,
    points: &'a [Vec3],
    forces: &'a [Vec3],
}

impl<T: Real> KernelVisitor for Spread<'_, T> {
    type Output = ();
    fn visit<K: Kernel + Copy + Send + Sync>(self, kernel: K) {
        self.fluid.spread_with(kernel, self.points, self.forces)
    }
}

/// Builds the fluid at rest in the given storage precision.
pub fn new_fluid(
    params: FluidParams,
    precision: Precision,
) -> Result<Box<dyn LatticeFluid>, LbError> {
    Ok(match precision {
        Precision::F64 => Box::new(LbFluid::<f64>::new(params)?),
        Precision::F32 => Box::new(LbFluid::<f32>::new(params)?),
    })
}

impl<T: Real> LatticeFluid for LbFluid<T> {
    fn precision(&self) -> Precision {
        T::PRECISION
    }
    fn params(&self) -> &FluidParams {
        LbFluid::params(self)
    }
    fn grid(&self) -> [usize; 3] {
        LbFluid::grid(self)
    }
    fn units(&self) -> LbUnits {
        LbFluid::units(self)
    }
    fn rates(&self) -> Rates {
        LbFluid::rates(self)
    }
    fn steps(&self) -> u64 {
        LbFluid::steps(self)
    }
    fn time(&self) -> f64 {
        LbFluid::time(self)
    }
    fn report(&self) -> LbReport {
        LbFluid::report(self)
    }
    fn fluid_nodes(&self) -> usize {
        LbFluid::fluid_nodes(self)
    }
    fn total_mass(&self) -> f64 {
        LbFluid::total_mass(self)
    }
    fn total_momentum(&self) -> Vec3 {
        LbFluid::total_momentum(self)
    }
    fn max_velocity(&self) -> f64 {
        LbFluid::max_velocity(self)
    }
    fn velocity_profile(&self, axis: usize, component: usize) -> Vec<ProfilePoint> {
        LbFluid::velocity_profile(self, axis, component)
    }
    fn density_field(&self) -> Vec<f64> {
        LbFluid::density_field(self)
    }
    fn velocity_field(&self) -> Vec<[f64; 3]> {
        LbFluid::velocity_field(self)
    }
    fn flags(&self) -> &[u8] {
        LbFluid::flags(self)
    }
    fn image_geometry(&self) -> (Vec3, f64) {
        LbFluid::image_geometry(self)
    }
    fn node_position(&self, ijk: [usize; 3]) -> Vec3 {
        LbFluid::node_position(self, ijk)
    }
    fn boundary_force(&self, b: usize) -> Vec3 {
        LbFluid::boundary_force(self, b)
    }
    fn applied_force(&self) -> Vec3 {
        LbFluid::applied_force(self)
    }
    fn set_body_force_density(&mut self, f: Vec3) {
        LbFluid::set_body_force_density(self, f)
    }
    fn set_parallel_from(&mut self, nodes: usize) {
        LbFluid::set_parallel_from(self, nodes)
    }
    fn parallel_from(&self) -> usize {
        self.parallel_from
    }
    fn initialize_with(&mut self, init: &dyn Fn(&Vec3) -> (f64, Vec3)) {
        LbFluid::initialize_with(self, init)
    }
    fn interpolate_by(&self, kernel: KernelChoice, points: &[Vec3], out: &mut [Vec3]) {
        self.interpolate_velocity_by(kernel, NodeVelocity::HalfForce, points, out)
    }
    fn interpolate_velocity_by(
        &self,
        kernel: KernelChoice,
        which: NodeVelocity,
        points: &[Vec3],
        out: &mut [Vec3],
    ) {
        kernel.visit(Interpolate {
            fluid: self,
            which,
            points,
            out,
        })
    }
    fn interpolate_and_spread(
        &mut self,
        which: NodeVelocity,
        points: &[Vec3],
        react: &mut dyn FnMut(&[Vec3], &mut [Vec3]),
    ) {
        LbFluid::interpolate_and_spread(self, which, points, react)
    }
    fn spread_by(&mut self, kernel: KernelChoice, points: &[Vec3], forces: &[Vec3]) {
        kernel.visit(Spread {
            fluid: self,
            points,
            forces,
        })
    }
}
