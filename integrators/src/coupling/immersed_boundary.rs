//! `immersed_boundary(kernel: trilinear | roma3 | peskin4)`: Peskin's immersed-boundary
//! coupling (MODEL §5). The membrane nodes are massless and move with the fluid:
//!
//! ```text
//! exchange:  spread  F_i · share   at X_i with φ        (the membrane force on the fluid)
//! carry:     U_i = Σ_x u(x) φ(x − X_i),   X_i += U_i · dt
//! ```
//!
//! with the same kernel φ both ways, so the power the membrane gives the fluid equals the power
//! the interpolated velocities take from the membrane. The step order is Krüger's: membrane
//! forces F(t) → spread → LB collide and stream with Guo forcing → interpolate the half-force
//! velocity u(X, t + 1) → move. The membrane carries no momentum, so the total momentum is the
//! fluid's; internal membrane forces sum to zero and so do their spread parts (to rounding for
//! roma3 and peskin4, exactly for trilinear).
//!
//! Pinned nodes spread their membrane force and do not move (velocity zero). Near walls the
//! kernel's support may reach solid nodes: interpolation counts their wall velocity with its
//! weight and spreading puts parts on them that do not act on the fluid
//! (`LbFluid::interpolate_with` / `spread_with`), so a wider kernel loses more of a force
//! applied next to a wall.
//!
//! ```
//! use oif_integrators::coupling::CouplingFactory;
//! use oif_integrators::lb::{FluidParams, Precision, new_fluid};
//! use oif_integrators::coupling::Nodes;
//! use oif_core::Vec3;
//! let spec = (CouplingFactory::find("immersed_boundary").unwrap().parse)(
//!     &mut <dyn erased_serde::Deserializer>::erase(
//!         serde::de::value::MapDeserializer::<_, serde::de::value::Error>::new(
//!             [("kernel", "roma3")].into_iter(),
//!         ),
//!     ),
//! )
//! .unwrap();
//! let mut ib = spec.build().unwrap();
//! assert_eq!(ib.label(), "immersed_boundary(kernel: roma3)");
//! // a fluid in uniform motion carries a node along
//! let mut fluid = new_fluid(FluidParams::new([8, 8, 8], 1.0, 1.0, 1.0, 0.1), Precision::F64).unwrap();
//! fluid.initialize_with(&|_| (1.0, Vec3::new(0.01, 0.0, 0.0)));
//! let (mut x, mut v) = (vec![Vec3::new(2.3, 4.1, 5.7)], vec![Vec3::zeros()]);
//! ib.carry(fluid.as_ref(), &mut x, &mut v, &[false], 1.0);
//! assert!((v[0].x - 0.01).abs() < 1e-15 && (x[0].x - 2.31).abs() < 1e-14);
//! ```

use super::kernels::KernelChoice;
use super::registry::{CouplingError, CouplingFactory, CouplingSpec};
use super::scheme::{Coupling, Nodes};
use crate::lb::LatticeFluid;
use oif_core::Vec3;

/// The parameters.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImmersedBoundarySpec {
    /// The interpolation and spreading kernel, default trilinear.
    #[serde(default)]
    pub kernel: KernelChoice,
}

impl CouplingSpec for ImmersedBoundarySpec {
    fn name(&self) -> &'static str {
        "immersed_boundary"
    }

    fn build(&self) -> Result<Box<dyn Coupling>, CouplingError> {
        Ok(Box::new(ImmersedBoundary::new(self.kernel)))
    }
}

inventory::submit! {
    CouplingFactory {
        name: "immersed_boundary",
        summary: "massless nodes move with the fluid velocity interpolated with `kernel` (trilinear | roma3 | peskin4); their forces are spread with the same kernel",
        parse: CouplingFactory::parse_spec::<ImmersedBoundarySpec>,
    }
}

/// The scheme, with its reusable buffers.
#[derive(Debug, Clone)]
pub struct ImmersedBoundary {
    kernel: KernelChoice,
    spread: Vec<Vec3>,
    velocities: Vec<Vec3>,
}

impl ImmersedBoundary {
    /// The scheme with `kernel`.
    pub fn new(kernel: KernelChoice) -> Self {
        Self {
            kernel,
            spread: Vec::new(),
            velocities: Vec::new(),
        }
    }

    /// The kernel.
    pub fn kernel(&self) -> KernelChoice {
        self.kernel
    }
}

impl Coupling for ImmersedBoundary {
    fn name(&self) -> &'static str {
        "immersed_boundary"
    }

    fn label(&self) -> String {
        format!("immersed_boundary(kernel: {})", self.kernel)
    }

    fn carries_nodes(&self) -> bool {
        true
    }

    fn exchange(&mut self, fluid: &mut dyn LatticeFluid, nodes: Nodes<'_>, share: f64) {
        self.spread.clear();
        self.spread.extend(nodes.forces.iter().map(|f| f * share));
        fluid.spread_by(self.kernel, nodes.positions, &self.spread);
    }

    fn carry(
        &mut self,
        fluid: &dyn LatticeFluid,
        positions: &mut [Vec3],
        velocities: &mut [Vec3],
        pinned: &[bool],
        dt: f64,
    ) {
        self.velocities.resize(positions.len(), Vec3::zeros());
        fluid.interpolate_by(self.kernel, positions, &mut self.velocities);
        for (((x, v), u), &p) in positions
            .iter_mut()
            .zip(velocities.iter_mut())
            .zip(&self.velocities)
            .zip(pinned)
        {
            if p {
                *v = Vec3::zeros();
            } else {
                *v = *u;
                *x += u * dt;
            }
        }
    }
}
