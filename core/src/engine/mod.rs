//! The engine: how the laws of an object are run fast, with bits that depend on the input
//! alone. It depends on the vocabulary (the rest of this crate); nothing of the vocabulary
//! depends on it, except the adapter [`crate::spec`] (a spec builds a [`Law`]) and the crate
//! root's re-exports.
//!
//! - [`ForceSet`] (in [`pass`]): the laws of one object, grouped into one shared pass per
//!   element kind (on a closed mesh, one pass over the hinges for all three kinds). Per chunk
//!   of [`layout::PASS_CHUNK`] elements a pass gathers the corner positions once, lets each law
//!   of the pass add its contributions into one per-corner buffer (one dynamic call per law per
//!   chunk, [`Law`]), and adds that buffer into the node forces. Chunks of one color
//!   ([`layout::ChunkColors`]) share no node and run in parallel; colors run in order, so a
//!   node receives its contributions in an order fixed by the mesh.
//! - [`layout`]: the object's elements in lane order and its chunks in colors ([`Layout`]),
//!   built from its [`crate::Mesh`] once, owned by its [`ForceSet`].
//! - [`law`]: the lane versions of the element laws of [`crate::law`] and their default, the
//!   scalar law run lane by lane.
//! - [`lanes`]: four elements at a time (`F4`, `V4`), lane-wise with the scalar operations'
//!   bits; [`geometry`]: the `_x4` twins of [`crate::geometry`]; [`frame`]: four triangles'
//!   frames, shared by the triangle laws of a pass.
//! - [`kernels`]: the corner gather, the loop that runs a lane kernel over a chunk, and the
//!   four-wide sums over a lane table (object area and volume: the bits of
//!   [`crate::measure::area_and_volume`]).
//! - [`simd`]: the CPU's SIMD level, detected once, and the dispatch of a loop to the variant
//!   compiled for it.
//!
//! NOTE (determinism): every loop here cuts its work into chunks whose size does not depend on
//! the thread count, adds per-node contributions color by color, and keeps the order of every
//! floating-point operation of the scalar laws (lane kernels are lane-wise; the CPU variants
//! run the same IEEE operations). The bits differ from running the same laws one by one
//! (another summation order per node), never between thread counts or CPUs.

pub mod frame;
pub mod geometry;
pub mod kernels;
pub mod lanes;
pub mod law;
pub mod layout;
pub mod pass;
pub mod simd;

pub use law::{BondLanes, Law, TriangleLanes};
pub use layout::Layout;
pub use pass::{ForceSet, ForceStep, LaneChunk};
