//! Storage precision of the populations, and the precision the collision is computed in.
//!
//! The populations are stored as `f32` or `f64`, and each storage type computes its collision
//! in its own precision ([`Real::Compute`]): f64 storage computes in `f64`, **f32 storage
//! computes in `f32`** (8 lanes per AVX2 register instead of 4). Quantities that are not
//! populations (rates, forces, densities reported back) are formed in `f64` and rounded once to
//! the compute type. The storage type sets the memory traffic per node update,
//! $2 \cdot 19 \cdot$ `size_of::<T>()` bytes, 304 B in `f64` and 152 B in `f32`.

use oif_core::fluid::Populations;
use std::ops::{Add, AddAssign, Div, Mul, Sub};

/// A floating-point type the collision kernel computes in (`f32` or `f64`): IEEE arithmetic
/// and conversions from and to `f64`.
pub trait Scalar:
    Copy
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + AddAssign
    + Send
    + Sync
    + std::fmt::Debug
    + 'static
{
    /// Zero.
    const ZERO: Self;
    /// Positive infinity.
    const INFINITY: Self;
    /// Rounds an `f64` to this type (exact for `f64`).
    fn from_f64(x: f64) -> Self;
    /// Widens to `f64` (exact).
    fn to_f64(self) -> f64;
}

impl Scalar for f64 {
    const ZERO: Self = 0.0;
    const INFINITY: Self = f64::INFINITY;
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
}

impl Scalar for f32 {
    const ZERO: Self = 0.0;
    const INFINITY: Self = f32::INFINITY;
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
}

/// A floating-point type the populations can be stored in.
pub trait Real: Copy + Default + PartialEq + Send + Sync + std::fmt::Debug + 'static {
    /// Name used in reports ("f32", "f64").
    const NAME: &'static str;
    /// The run-time tag of this precision.
    const PRECISION: Precision;
    /// The type the collision of populations stored as `Self` is computed in (`Self` for both
    /// `f32` and `f64`).
    type Compute: Scalar;
    /// Rounds an `f64` to this type.
    fn from_f64(x: f64) -> Self;
    /// Widens to `f64` (exact).
    fn to_f64(self) -> f64;
    /// Converts a stored population to the compute type (exact).
    fn to_compute(self) -> Self::Compute;
    /// Rounds a computed population to the storage type.
    fn from_compute(x: Self::Compute) -> Self;
    /// The buffer of this precision in a snapshot's populations, switching them to this
    /// precision (empty) if they hold the other.
    fn snapshot_buffer(p: &mut Populations) -> &mut Vec<Self>;
    /// A snapshot's populations if they are of this precision.
    fn snapshot_slice(p: &Populations) -> Option<&[Self]>;
}

impl Real for f64 {
    const NAME: &'static str = "f64";
    const PRECISION: Precision = Precision::F64;
    type Compute = f64;
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn to_compute(self) -> f64 {
        self
    }
    #[inline(always)]
    fn from_compute(x: f64) -> Self {
        x
    }
    fn snapshot_buffer(p: &mut Populations) -> &mut Vec<Self> {
        if !matches!(p, Populations::F64(_)) {
            *p = Populations::F64(Vec::new());
        }
        match p {
            Populations::F64(v) => v,
            _ => unreachable!("switched above"),
        }
    }
    fn snapshot_slice(p: &Populations) -> Option<&[Self]> {
        match p {
            Populations::F64(v) => Some(v),
            _ => None,
        }
    }
}

impl Real for f32 {
    const NAME: &'static str = "f32";
    const PRECISION: Precision = Precision::F32;
    type Compute = f32;
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline(always)]
    fn to_compute(self) -> f32 {
        self
    }
    #[inline(always)]
    fn from_compute(x: f32) -> Self {
        x
    }
    fn snapshot_buffer(p: &mut Populations) -> &mut Vec<Self> {
        if !matches!(p, Populations::F32(_)) {
            *p = Populations::F32(Vec::new());
        }
        match p {
            Populations::F32(v) => v,
            _ => unreachable!("switched above"),
        }
    }
    fn snapshot_slice(p: &Populations) -> Option<&[Self]> {
        match p {
            Populations::F32(v) => Some(v),
            _ => None,
        }
    }
}

/// Storage precision chosen at run time (for the benchmark and the scenes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    /// Single precision storage.
    F32,
    /// Double precision storage.
    F64,
}

impl Precision {
    /// Bytes per stored population.
    pub fn bytes(self) -> usize {
        match self {
            Precision::F32 => 4,
            Precision::F64 => 8,
        }
    }
}

impl std::fmt::Display for Precision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        })
    }
}

impl std::str::FromStr for Precision {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "f32" | "float32" => Ok(Precision::F32),
            "f64" | "float64" => Ok(Precision::F64),
            other => Err(format!("unknown precision `{other}`; expected f32 or f64")),
        }
    }
}
