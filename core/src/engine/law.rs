//! A built law as the engine holds it ([`Law`]), and the optional lane versions of the element
//! laws ([`BondLanes`], [`TriangleLanes`]).
//!
//! An element law ([`crate::law`]) joins its object's shared pass through its lane version:
//! one call per chunk of [`super::layout::PASS_CHUNK`] elements that adds the law's
//! contributions for the chunk's lane groups into the pass's buffer. The default lane version
//! runs the scalar law lane by lane ([`Law::edge`], [`Law::hinge`], [`Law::triangle`] wrap a
//! scalar-only law in it); a law with a four-wide kernel overrides it
//! ([`Law::edge_lanes`], ...), and its tests prove that the kernel gives its scalar law's bits.

use super::kernels::{self, LaneKernel};
use super::lanes::{LANES, V4};
use super::layout::Layout;
use super::pass::{LaneChunk, run_pass};
use crate::error::ModulusError;
use crate::frame::{FrameNeeds, TriangleFrame};
use crate::law::{Bond, Triangle};
use crate::modulus::{BuildContext, ForceContext, Modulus, Needs};
use crate::topology::ElementKind;
use crate::{Vec3, frame};

/// The lane version of a [`Bond`] law (`BondLanes<2>` for the edges, `BondLanes<4>` for the
/// hinges).
pub trait BondLanes<const N: usize>: Bond<N> {
    /// Adds this law's forces for the lane groups of `chunk` into `acc` (the layout of
    /// `chunk.corners`), with [`kernels::add_lane_chunk`]; called concurrently for different
    /// chunks, from inside the engine's parallel loop (no rayon inside). The default runs
    /// [`Bond::forces`] lane by lane.
    fn add_lane_chunk(&self, ctx: &ForceContext<'_>, chunk: &LaneChunk<'_>, acc: &mut [f64]) {
        kernels::add_lane_chunk(chunk, acc, &ScalarBond { law: self, ctx });
    }
}

/// The lane version of a [`Triangle`] law (see [`BondLanes`]). It reads the triangles' frames
/// with [`super::frame::FrameX4::get`] (`chunk.frames` when the pass shares them).
pub trait TriangleLanes: Triangle {
    /// See [`BondLanes::add_lane_chunk`]; the default runs [`Triangle::forces`] lane by
    /// lane, each triangle with its whole [`TriangleFrame`].
    fn add_lane_chunk(&self, ctx: &ForceContext<'_>, chunk: &LaneChunk<'_>, acc: &mut [f64]) {
        kernels::add_lane_chunk(chunk, acc, &ScalarTriangle { law: self, ctx });
    }
}

/// The scalar element `LANES g + l` of lane group `g`, clamped to the `n` elements (the lanes
/// past the last element are discarded by the pass).
#[inline(always)]
fn element(g: usize, l: usize, n: usize) -> usize {
    (LANES * g + l).min(n.saturating_sub(1))
}

struct ScalarBond<'a, L: ?Sized> {
    law: &'a L,
    ctx: &'a ForceContext<'a>,
}

impl<const N: usize, L: Bond<N> + ?Sized> LaneKernel<N> for ScalarBond<'_, L> {
    #[inline(always)]
    fn compute(&self, g: usize, x: &[V4; N]) -> [V4; N] {
        let n = self.ctx.mesh.count(const { ElementKind::of_bond::<N>() });
        let mut r = [V4::ZERO; N];
        for l in 0..LANES {
            let corners = std::array::from_fn(|k| x[k].lane(l));
            let f = self.law.forces(element(g, l, n), corners, self.ctx);
            for (r, f) in r.iter_mut().zip(f) {
                r.set_lane(l, f);
            }
        }
        r
    }
}

struct ScalarTriangle<'a, L: ?Sized> {
    law: &'a L,
    ctx: &'a ForceContext<'a>,
}

impl<L: Triangle + ?Sized> LaneKernel<3> for ScalarTriangle<'_, L> {
    #[inline(always)]
    fn compute(&self, g: usize, x: &[V4; 3]) -> [V4; 3] {
        let n = self.ctx.mesh.triangles().len();
        let mut r = [V4::ZERO; 3];
        for l in 0..LANES {
            let [a, b, c] = [x[0].lane(l), x[1].lane(l), x[2].lane(l)];
            let frame = TriangleFrame::new(&a, &b, &c);
            let f = self
                .law
                .forces(element(g, l, n), [a, b, c], &frame, self.ctx);
            for (r, f) in r.iter_mut().zip(f) {
                r.set_lane(l, f);
            }
        }
        r
    }
}

/// A scalar-only element law, run in the pass by the default lane versions.
#[derive(Debug)]
struct Scalar<L>(L);

impl<const N: usize, L: Bond<N>> Bond<N> for Scalar<L> {
    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn needs(&self) -> Needs {
        self.0.needs()
    }
    fn forces(&self, i: usize, x: [Vec3; N], ctx: &ForceContext<'_>) -> [Vec3; N] {
        self.0.forces(i, x, ctx)
    }
    fn element_energy(&self, i: usize, x: [Vec3; N], ctx: &ForceContext<'_>) -> f64 {
        self.0.element_energy(i, x, ctx)
    }
    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        self.0.energy(ctx)
    }
    fn node_stiffness(&self, ctx: &BuildContext<'_>) -> f64 {
        self.0.node_stiffness(ctx)
    }
    fn conservative(&self) -> bool {
        self.0.conservative()
    }
}
impl<const N: usize, L: Bond<N>> BondLanes<N> for Scalar<L> {}

impl<L: Triangle> Triangle for Scalar<L> {
    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn needs(&self) -> Needs {
        self.0.needs()
    }
    fn frame(&self) -> FrameNeeds {
        self.0.frame()
    }
    fn forces(
        &self,
        i: usize,
        x: [Vec3; 3],
        frame: &TriangleFrame,
        ctx: &ForceContext<'_>,
    ) -> [Vec3; 3] {
        self.0.forces(i, x, frame, ctx)
    }
    fn element_energy(&self, i: usize, x: [Vec3; 3], ctx: &ForceContext<'_>) -> f64 {
        self.0.element_energy(i, x, ctx)
    }
    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        self.0.energy(ctx)
    }
    fn node_stiffness(&self, ctx: &BuildContext<'_>) -> f64 {
        self.0.node_stiffness(ctx)
    }
    fn conservative(&self) -> bool {
        self.0.conservative()
    }
}
impl<L: Triangle> TriangleLanes for Scalar<L> {}

/// A law built for one object ([`crate::ModulusSpec::build`]): an element law, which joins the
/// object's shared pass over its kind, or a whole-object [`Modulus`].
#[derive(Debug)]
pub enum Law {
    /// A law of the edges.
    Edge(Box<dyn BondLanes<2>>),
    /// A law of the triangles.
    Triangle(Box<dyn TriangleLanes>),
    /// A law of the hinges.
    Hinge(Box<dyn BondLanes<4>>),
    /// A law of the whole object.
    Object(Box<dyn Modulus>),
}

impl Law {
    /// A scalar edge law (run in the pass lane by lane).
    pub fn edge(law: impl Bond<2> + 'static) -> Law {
        Law::Edge(Box::new(Scalar(law)))
    }
    /// A scalar hinge law (run in the pass lane by lane).
    pub fn hinge(law: impl Bond<4> + 'static) -> Law {
        Law::Hinge(Box::new(Scalar(law)))
    }
    /// A scalar triangle law (run in the pass lane by lane).
    pub fn triangle(law: impl Triangle + 'static) -> Law {
        Law::Triangle(Box::new(Scalar(law)))
    }
    /// An edge law with its own lane version.
    pub fn edge_lanes(law: impl BondLanes<2> + 'static) -> Law {
        Law::Edge(Box::new(law))
    }
    /// A hinge law with its own lane version.
    pub fn hinge_lanes(law: impl BondLanes<4> + 'static) -> Law {
        Law::Hinge(Box::new(law))
    }
    /// A triangle law with its own lane version.
    pub fn triangle_lanes(law: impl TriangleLanes + 'static) -> Law {
        Law::Triangle(Box::new(law))
    }
    /// A whole-object law.
    pub fn object(law: impl Modulus + 'static) -> Law {
        Law::Object(Box::new(law))
    }

    /// This law with its lane version replaced by the default one, which runs its scalar law
    /// lane by lane: the reference a lane version must equal, bit for bit, in the pass.
    pub fn into_scalar(self) -> Law {
        match self {
            Law::Edge(l) => Law::edge(l),
            Law::Triangle(l) => Law::triangle(l),
            Law::Hinge(l) => Law::hinge(l),
            law => law,
        }
    }

    /// The element kind of an element law; `None` for a whole-object one.
    pub fn kind(&self) -> Option<ElementKind> {
        match self {
            Law::Edge(_) => Some(ElementKind::Edge),
            Law::Triangle(_) => Some(ElementKind::Triangle),
            Law::Hinge(_) => Some(ElementKind::Hinge),
            Law::Object(_) => None,
        }
    }
    /// The registered name.
    pub fn name(&self) -> &'static str {
        match self {
            Law::Edge(l) => l.name(),
            Law::Triangle(l) => l.name(),
            Law::Hinge(l) => l.name(),
            Law::Object(l) => l.name(),
        }
    }
    /// Object-wide quantities this law reads.
    pub fn needs(&self) -> Needs {
        match self {
            Law::Edge(l) => l.needs(),
            Law::Triangle(l) => l.needs(),
            Law::Hinge(l) => l.needs(),
            Law::Object(l) => l.needs(),
        }
    }
    /// The triangle frame quantities a triangle law reads ([`Triangle::frame`]).
    pub fn frame(&self) -> FrameNeeds {
        match self {
            Law::Triangle(l) => l.frame(),
            _ => frame::FrameNeeds::NONE,
        }
    }
    /// The energy of the current configuration.
    pub fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        match self {
            Law::Edge(l) => l.energy(ctx),
            Law::Triangle(l) => l.energy(ctx),
            Law::Hinge(l) => l.energy(ctx),
            Law::Object(l) => l.energy(ctx),
        }
    }
    /// Whether this law cannot feed energy into the object ([`crate::Bond::conservative`]).
    pub fn conservative(&self) -> bool {
        match self {
            Law::Edge(l) => l.conservative(),
            Law::Triangle(l) => l.conservative(),
            Law::Hinge(l) => l.conservative(),
            Law::Object(l) => l.conservative(),
        }
    }
    /// The largest stiffness this law puts on one node ([`Modulus::node_stiffness`]).
    pub fn node_stiffness(&self, ctx: &BuildContext<'_>) -> f64 {
        match self {
            Law::Edge(l) => l.node_stiffness(ctx),
            Law::Triangle(l) => l.node_stiffness(ctx),
            Law::Hinge(l) => l.node_stiffness(ctx),
            Law::Object(l) => l.node_stiffness(ctx),
        }
    }

    /// Adds this law's forces, on its own, into `forces` (indexed like `ctx.positions`): an
    /// element law runs the pass of its kind alone, over a layout built for this call (the
    /// engine's [`super::ForceSet`] keeps one per object and runs all the laws of a kind in one
    /// pass). Fails, naming the law and the element, if a force came out non-finite.
    pub fn add_forces(
        &mut self,
        ctx: &ForceContext<'_>,
        forces: &mut [Vec3],
    ) -> Result<(), ModulusError> {
        match self {
            Law::Object(l) => l.add_forces(ctx, forces),
            law => {
                let kind = law.kind().expect("an element law");
                let layout = Layout::new(ctx.mesh);
                run_pass(kind, &layout, std::iter::once(&*law), ctx, forces)
            }
        }
    }

    /// The lane version of an element law, for one chunk of its pass.
    #[inline]
    pub(crate) fn add_lane_chunk(
        &self,
        ctx: &ForceContext<'_>,
        chunk: &LaneChunk<'_>,
        acc: &mut [f64],
    ) {
        match self {
            Law::Edge(l) => l.add_lane_chunk(ctx, chunk, acc),
            Law::Triangle(l) => l.add_lane_chunk(ctx, chunk, acc),
            Law::Hinge(l) => l.add_lane_chunk(ctx, chunk, acc),
            Law::Object(_) => unreachable!("a whole-object law in an element pass"),
        }
    }
}
