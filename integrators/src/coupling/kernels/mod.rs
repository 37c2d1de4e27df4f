//! Interpolation and spreading stencils: how a value at a point is read from, and a force at
//! a point is distributed onto, the nodes of a periodic lattice with cell-centred nodes.
//!
//! A [`Kernel`] turns a position into a stencil (the nodes it touches and their weights) once,
//! then interpolates a node field over it or spreads a force onto it. Interpolation and
//! spreading use the same weights, so the power exchanged by a coupling balances.
//!
//! | file | what |
//! |---|---|
//! | [`separable`] | [`Kernel1d`] (a 1-D weight function and its width) and the product stencil the wider kernels share |
//! | [`trilinear`] | the 8-node trilinear kernel (the LB fluid's `interpolate` / `spread`) |
//! | [`roma3`] | the 27-node 3-point kernel of Roma, Peskin & Berger (1999) |
//! | [`peskin4`] | the 64-node 4-point kernel of Peskin (2002) |
//!
//! A new kernel is one new file: a unit struct, its [`Kernel1d`] (formula and width) and a
//! [`Kernel`] impl forwarding to [`separable`] (see [`roma3`]), plus its lines here (the
//! module, and its [`KernelChoice`] variant, name and arm of [`KernelChoice::visit`]).
//!
//! [`KernelChoice`] names a kernel at run time (a CLI flag, a scene field) and hands the
//! concrete kernel to generic code through a [`KernelVisitor`], so the loops stay
//! monomorphized; `LatticeFluid::interpolate_by` / `spread_by` use it behind `dyn`.
//!
//! ```
//! use oif_integrators::coupling::kernels::{Kernel, KernelChoice, KernelVisitor};
//! use oif_core::Vec3;
//! struct NodesTouched;
//! impl KernelVisitor for NodesTouched {
//!     type Output = usize;
//!     fn visit<K: Kernel + Copy + Send + Sync>(self, _: K) -> usize {
//!         let st = K::stencil(&Vec3::new(3.3, 3.3, 3.3), 1.0, [8, 8, 8]);
//!         let mut n = 0;
//!         K::spread(&st, [1.0, 1.0, 1.0], |_, _, _, _| n += 1);
//!         n
//!     }
//! }
//! let k: KernelChoice = "roma3".parse().unwrap();
//! assert_eq!(k.visit(NodesTouched), 27);
//! assert_eq!(KernelChoice::Peskin4.visit(NodesTouched), 64);
//! assert!("gauss".parse::<KernelChoice>().is_err());
//! ```

use oif_core::Vec3;

pub mod peskin4;
pub mod roma3;
pub mod separable;
pub mod trilinear;

pub use peskin4::Peskin4;
pub use roma3::Roma3;
pub use separable::Kernel1d;
pub use trilinear::Trilinear;

/// A stencil kernel on a periodic grid of `grid` nodes spaced `spacing` apart, node
/// $(i, j, k)$ at $((i+\tfrac12)a, (j+\tfrac12)a, (k+\tfrac12)a)$.
pub trait Kernel {
    /// The nodes a point touches and their weights.
    type Stencil;
    /// Nodes per axis (2, 3, 4): along each axis a point at $s = x/a - \tfrac12$ touches the
    /// nodes $\lfloor s - W/2 + 1\rfloor, \dots$, `WIDTH` of them (wrapped).
    const WIDTH: usize;
    /// Nodes in a stencil, `WIDTH`³ (8, 27, 64): the work of one point, by which the fluid
    /// sizes its parallel regions.
    const NODES: usize = Self::WIDTH * Self::WIDTH * Self::WIDTH;
    /// Whether this is the [`Trilinear`] kernel, whose 8 corners the fluid's exchange reads
    /// through its own loops (`trilinear::interpolate_corners`, the same bits).
    const TRILINEAR: bool = false;
    /// The stencil of `x` (physical units).
    fn stencil(x: &Vec3, spacing: f64, grid: [usize; 3]) -> Self::Stencil;
    /// $\sum_n w_n v_n$ over the stencil's nodes, where `value(i, j, k)` is the node value.
    fn interpolate(
        stencil: &Self::Stencil,
        value: impl FnMut(usize, usize, usize) -> [f64; 3],
    ) -> [f64; 3];
    /// Distributes `force` over the stencil's nodes: calls `add(i, j, k, part)` for the nodes
    /// that receive a non-zero part, once per node; the parts sum to `force` (exactly for the
    /// trilinear kernel, to rounding for the others).
    fn spread(
        stencil: &Self::Stencil,
        force: [f64; 3],
        add: impl FnMut(usize, usize, usize, [f64; 3]),
    );
}

/// A kernel chosen at run time (in a scene: `kernel: roma3`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KernelChoice {
    /// [`Trilinear`], the default of `Fluid::interpolate` / `Fluid::spread`.
    #[default]
    Trilinear,
    /// [`Roma3`].
    Roma3,
    /// [`Peskin4`].
    Peskin4,
}

/// Generic code run on the concrete kernel a [`KernelChoice`] names.
pub trait KernelVisitor {
    /// What the visit returns.
    type Output;
    /// Runs with the kernel.
    fn visit<K: Kernel + Copy + Send + Sync>(self, kernel: K) -> Self::Output;
}

impl KernelChoice {
    /// Every kernel.
    pub const ALL: [KernelChoice; 3] = [Self::Trilinear, Self::Roma3, Self::Peskin4];

    /// The kernel's name: `trilinear`, `roma3` or `peskin4`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Trilinear => "trilinear",
            Self::Roma3 => "roma3",
            Self::Peskin4 => "peskin4",
        }
    }

    /// Calls `visitor` with the concrete kernel.
    pub fn visit<V: KernelVisitor>(self, visitor: V) -> V::Output {
        match self {
            Self::Trilinear => visitor.visit(Trilinear),
            Self::Roma3 => visitor.visit(Roma3),
            Self::Peskin4 => visitor.visit(Peskin4),
        }
    }
}

impl std::fmt::Display for KernelChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A kernel name that is none of [`KernelChoice::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown kernel `{0}`: expected trilinear, roma3 or peskin4")]
pub struct UnknownKernel(pub String);

impl std::str::FromStr for KernelChoice {
    type Err = UnknownKernel;

    fn from_str(s: &str) -> Result<Self, UnknownKernel> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownKernel(s.to_string()))
    }
}
