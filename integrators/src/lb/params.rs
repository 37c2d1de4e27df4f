//! The fluid's parameters in physical units ([`FluidParams`], [`Boundary`]) and their
//! validation into lattice quantities.
//!
//! The conversion (see [`units`](super::units)): $\tau^+ = 3\nu\tau/a^2 + \tfrac12$ must exceed
//! $\tfrac12$; the density becomes mass per cell $\rho a^3$, the body force density force per
//! cell $f\,\tau^2 a^2$, a wall velocity $u\,\tau/a$. A grid needs at least one node per
//! direction, fewer than $2^{32} - 1$ nodes, at most 254 boundaries and at least one fluid
//! node.
//!
//! ```
//! use oif_integrators::lb::{FluidParams, LbError};
//! // agrid 0.5, tau 0.1, nu 1/6: nu_lb = nu tau / a^2 = 1/15, tau+ = 3 nu_lb + 1/2 = 0.7
//! let report = FluidParams::new([8, 8, 8], 0.5, 0.1, 1.0, 1.0 / 6.0).check().unwrap();
//! assert!((report.tau_plus - 0.7).abs() < 1e-12);
//! // a zero viscosity gives tau+ = 1/2, which is refused
//! let bad = FluidParams::new([8, 8, 8], 0.5, 0.1, 1.0, 0.0).check();
//! assert!(matches!(bad, Err(LbError::TauTooSmall { .. })));
//! ```

use oif_core::Vec3;

use super::boundary::{self, FLUID};
use super::collision::{Collision, Rates};
use super::lattice::Q;
use super::report::LbReport;
use super::shapes::Shape;
use super::stream::Dims;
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
pub(super) struct Setup {
    pub(super) units: LbUnits,
    pub(super) dims: Dims,
    pub(super) rates: Rates,
    pub(super) rho0: f64,
    pub(super) body: [f64; 3],
    pub(super) wall_velocity: Vec<[f64; 3]>,
    pub(super) flags: Vec<u8>,
}

impl Setup {
    pub(super) fn new(p: &FluidParams) -> Result<Self, LbError> {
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
}
