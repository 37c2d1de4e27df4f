//! The scene as text and as RON types: the spec, the scene source and its `--set` overrides,
//! names, units, the reader of registered names, and the errors a scene can have. The lowest
//! layer: it names no other.

pub mod error;
pub mod moduli;
pub mod names;
pub mod overrides;
pub mod scene;
pub mod spec;
pub mod units;
