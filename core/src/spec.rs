//! What a scene's modulus entry becomes: its typed parameters ([`ModulusSpec`], parsed through
//! the [`crate::registry`]) build a [`Law`] for one object.
//!
//! NOTE: this module is the adapter between the vocabulary and the engine: a built law is an
//! element law wrapped for the engine's shared pass, or a whole-object modulus
//! ([`crate::engine::Law`]). No other module outside `engine/` names the engine, and the
//! engine never names this module or the registry.

use crate::engine::Law;
use crate::error::ModulusError;
use crate::modulus::BuildContext;
use std::fmt::Debug;

/// A modulus's parsed, typed parameters, ready to be built for an object.
pub trait ModulusSpec: Send + Sync + Debug {
    /// The registered name.
    fn name(&self) -> &'static str;
    /// Validates the parameters against the object and builds the law ([`Law::edge`],
    /// [`Law::hinge`], [`Law::triangle`] for an element law, [`Law::object`] for a
    /// whole-object one).
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Law, ModulusError>;
}
