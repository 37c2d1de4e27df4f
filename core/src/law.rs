//! The element laws: a law of the edges, the hinges or the triangles of a membrane, written as
//! a scalar function of one element's corner positions that returns the forces on its
//! corners.
//!
//! A law of an element kind implements [`Bond`] — `Bond<2>` for the edges (two corners
//! `a, b`), `Bond<4>` for the hinges (four, `a, b, c, d`, see [`crate::Hinge`]) — or
//! [`Triangle`] (three corners, with the triangle's [`TriangleFrame`]): the `Bond` and
//! `Triangle` of the design's vocabulary are the laws of those elements, while the elements
//! themselves are plain data ([`crate::Edge`], [`crate::Hinge`], [`crate::Tri`]). Its `forces` is the law itself, the production code and the reference
//! every faster version is tested against. Built for an object ([`crate::ModulusSpec`]), the
//! law joins the one shared pass over the object's elements that runs all its element laws
//! (the engine, `crate::engine`); whatever the engine does, element `i`'s corners receive
//! exactly what `forces(i, ..)` returns, summed per node in an order fixed by the mesh.
//!
//! Everything a law reads besides the corner positions comes from the [`ForceContext`]: the
//! rest shape (`ctx.rest`, per element `i`), the object-wide quantities it declared in
//! `needs` (`ctx.object`), the velocities, the mesh (`ctx.mesh.edges()[i]` for the element's
//! node indices). A law that needs more than one element at a time is a whole-object
//! [`crate::Modulus`] instead.

use crate::Vec3;
use crate::frame::{FrameNeeds, TriangleFrame};
use crate::modulus::{BuildContext, ForceContext, Needs};
use crate::parallel;
use crate::topology::ElementKind;
use std::fmt::Debug;

/// A law of the bonds of `N` corners: the edges (`N = 2`, ends `a, b`, [`crate::Mesh::edges`])
/// or the hinges (`N = 4`, corners `a, b, c, d`, [`crate::Mesh::hinges`]); forces on the
/// corners of bond `i` ([`crate::Mesh::bond`]). Any other `N` does not compile.
pub trait Bond<const N: usize>: Send + Sync + Debug {
    /// The registered name, e.g. `"stretching"`.
    fn name(&self) -> &'static str;
    /// Object-wide quantities this law reads.
    fn needs(&self) -> Needs {
        Needs::NONE
    }
    /// The forces on the corners of bond `i`, whose positions are `x`.
    fn forces(&self, i: usize, x: [Vec3; N], ctx: &ForceContext<'_>) -> [Vec3; N];
    /// The energy bond `i` stores at `x` (`MODEL.md` §2); 0 by default.
    fn element_energy(&self, _i: usize, _x: [Vec3; N], _ctx: &ForceContext<'_>) -> f64 {
        0.0
    }
    /// The energy of the object: by default Σ [`Bond::element_energy`] over the bonds, in the
    /// fixed order of [`parallel::sum`].
    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        let (mesh, x) = (ctx.mesh, ctx.positions);
        let kind = const { ElementKind::of_bond::<N>() };
        parallel::sum(mesh.count(kind), |i| {
            self.element_energy(i, mesh.bond::<N>(i).map(|n| x[n]), ctx)
        })
    }
    /// Whether this law cannot feed energy into the object: its position-dependent force is
    /// minus the gradient of [`Bond::energy`] (its stiffness −∂F/∂x is symmetric), and a
    /// velocity-dependent part only dissipates (power ≤ 0). The run checks' energy-growth
    /// diagnosis and the stability analysis read it (`docs/STABILITY.md`). `false` by default:
    /// a law makes no claim unless it states one; `tests/tests/forces_conservative.rs` holds
    /// every registered law's claim against a finite-difference symmetry test of its stiffness.
    fn conservative(&self) -> bool {
        false
    }
    /// An estimate of the largest stiffness (force per length) this law puts on one node, for
    /// the stable time-step estimate. Zero for a law that stores no energy.
    fn node_stiffness(&self, _ctx: &BuildContext<'_>) -> f64 {
        0.0
    }
}

/// A law of the triangles: forces on the three corners of triangle `i`
/// ([`crate::Mesh::triangles`]), from their positions and the triangle's frame.
pub trait Triangle: Send + Sync + Debug {
    /// The registered name.
    fn name(&self) -> &'static str;
    /// Object-wide quantities this law reads.
    fn needs(&self) -> Needs {
        Needs::NONE
    }
    /// The frame quantities [`Triangle::forces`] reads; the others may hold any value.
    /// Declared, they are computed once per triangle for all the triangle laws of an object.
    fn frame(&self) -> FrameNeeds {
        FrameNeeds::NONE
    }
    /// The forces on corners `a, b, c` of triangle `i`, whose positions are `x` and whose
    /// frame is `frame` (the quantities declared in [`Triangle::frame`]).
    fn forces(
        &self,
        i: usize,
        x: [Vec3; 3],
        frame: &TriangleFrame,
        ctx: &ForceContext<'_>,
    ) -> [Vec3; 3];
    /// The energy triangle `i` stores at `x`; 0 by default.
    fn element_energy(&self, _i: usize, _x: [Vec3; 3], _ctx: &ForceContext<'_>) -> f64 {
        0.0
    }
    /// The energy of the object: by default Σ [`Triangle::element_energy`] over the
    /// triangles. (The global area and volume laws override it: their energy is a function of
    /// the object's totals.)
    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        let (tris, x) = (ctx.mesh.triangles(), ctx.positions);
        parallel::sum(tris.len(), |i| {
            let [a, b, c] = tris[i].0;
            self.element_energy(i, [x[a], x[b], x[c]], ctx)
        })
    }
    /// See [`Bond::conservative`].
    fn conservative(&self) -> bool {
        false
    }
    /// See [`Bond::node_stiffness`].
    fn node_stiffness(&self, _ctx: &BuildContext<'_>) -> f64 {
        0.0
    }
}

/// A boxed law is the law.
impl<const N: usize, L: Bond<N> + ?Sized> Bond<N> for Box<L> {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn needs(&self) -> Needs {
        (**self).needs()
    }
    fn forces(&self, i: usize, x: [Vec3; N], ctx: &ForceContext<'_>) -> [Vec3; N] {
        (**self).forces(i, x, ctx)
    }
    fn element_energy(&self, i: usize, x: [Vec3; N], ctx: &ForceContext<'_>) -> f64 {
        (**self).element_energy(i, x, ctx)
    }
    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        (**self).energy(ctx)
    }
    fn node_stiffness(&self, ctx: &BuildContext<'_>) -> f64 {
        (**self).node_stiffness(ctx)
    }
    fn conservative(&self) -> bool {
        (**self).conservative()
    }
}

/// A boxed law is the law.
impl<L: Triangle + ?Sized> Triangle for Box<L> {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn needs(&self) -> Needs {
        (**self).needs()
    }
    fn frame(&self) -> FrameNeeds {
        (**self).frame()
    }
    fn forces(
        &self,
        i: usize,
        x: [Vec3; 3],
        frame: &TriangleFrame,
        ctx: &ForceContext<'_>,
    ) -> [Vec3; 3] {
        (**self).forces(i, x, frame, ctx)
    }
    fn element_energy(&self, i: usize, x: [Vec3; 3], ctx: &ForceContext<'_>) -> f64 {
        (**self).element_energy(i, x, ctx)
    }
    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        (**self).energy(ctx)
    }
    fn node_stiffness(&self, ctx: &BuildContext<'_>) -> f64 {
        (**self).node_stiffness(ctx)
    }
    fn conservative(&self) -> bool {
        (**self).conservative()
    }
}
