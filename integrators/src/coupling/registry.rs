//! The coupling registry: each scheme announces itself with
//! `inventory::submit! { CouplingFactory { .. } }` from whichever crate defines it, and a
//! scene's `coupling` section finds it by name, as the moduli are found in
//! `oif_core::registry` (one generic registry: [`oif_core::registry!`] declares this one).
//!
//! A binary must link the crate that registers a scheme (this one registers
//! `immersed_boundary` and `friction`).
//!
//! ```
//! use oif_integrators::coupling::CouplingFactory;
//! assert_eq!(CouplingFactory::names(), ["friction", "immersed_boundary"]);
//! assert!(CouplingFactory::find("friction").is_ok());
//! let glue = CouplingFactory::find("glue").unwrap_err().to_string();
//! assert_eq!(glue, "unknown coupling `glue`; registered: friction, immersed_boundary");
//! assert!(CouplingFactory::check().is_ok());
//! ```

use super::scheme::Coupling;

/// Why a coupling's parameters do not make a scheme.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("coupling `{scheme}`: {what}")]
pub struct CouplingError {
    /// The registered name.
    pub scheme: &'static str,
    /// What is wrong, with a hint.
    pub what: String,
}

/// A scheme's parsed, typed parameters.
pub trait CouplingSpec: Send + Sync + std::fmt::Debug {
    /// The registered name.
    fn name(&self) -> &'static str;
    /// Validates the parameters and builds the scheme.
    fn build(&self) -> Result<Box<dyn Coupling>, CouplingError>;
}

oif_core::registry! {
    /// A registered coupling scheme: its name, a one-line summary and its parameter parser.
    pub struct CouplingFactory for dyn CouplingSpec {
        what: "coupling",
        example: "`immersed_boundary(kernel: roma3)`",
    }
}
