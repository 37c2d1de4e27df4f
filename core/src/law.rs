//! The element laws: a law of the edges, the hinges or the triangles of a membrane, written as
//! a scalar function of one element's corner positions that returns the forces on its
//! corners.
//!
//! A law of an element kind implements [`EdgeLaw`] (two corners `a, b`), [`HingeLaw`] (four,
//! `a, b, c, d`, see [`crate::Hinge`]) or [`TriangleLaw`] (three, with the triangle's
//! [`TriangleFrame`]). Its `forces` is the law itself, the production code and the reference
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
use std::fmt::Debug;

/// A law of the edges: forces on the two ends of edge `i` ([`crate::Mesh::edges`]).
pub trait EdgeLaw: Send + Sync + Debug {
    /// The registered name, e.g. `"stretching"`.
    fn name(&self) -> &'static str;
    /// Object-wide quantities this law reads.
    fn needs(&self) -> Needs {
        Needs::NONE
    }
    /// The forces on ends `a, b` of edge `i`, whose positions are `x`.
    fn forces(&self, i: usize, x: [Vec3; 2], ctx: &ForceContext<'_>) -> [Vec3; 2];
    /// The energy edge `i` stores at `x` (`MODEL.md` §2); 0 by default.
    fn element_energy(&self, _i: usize, _x: [Vec3; 2], _ctx: &ForceContext<'_>) -> f64 {
        0.0
    }
    /// The energy of the object: by default Σ [`EdgeLaw::element_energy`] over the edges, in
    /// the fixed order of [`parallel::sum`].
    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        let (edges, x) = (ctx.mesh.edges(), ctx.positions);
        parallel::sum(edges.len(), |i| {
            let e = edges[i];
            self.element_energy(i, [x[e.a], x[e.b]], ctx)
        })
    }
    /// An estimate of the largest stiffness (force per length) this law puts on one node, for
    /// the stable time-step estimate. Zero for a law that stores no energy.
    fn node_stiffness(&self, _ctx: &BuildContext<'_>) -> f64 {
        0.0
    }
}

/// A law of the hinges: forces on the four corners `a, b, c, d` of hinge `i`
/// ([`crate::Mesh::hinges`]).
pub trait HingeLaw: Send + Sync + Debug {
    /// The registered name.
    fn name(&self) -> &'static str;
    /// Object-wide quantities this law reads.
    fn needs(&self) -> Needs {
        Needs::NONE
    }
    /// The forces on corners `a, b, c, d` of hinge `i`, whose positions are `x`.
    fn forces(&self, i: usize, x: [Vec3; 4], ctx: &ForceContext<'_>) -> [Vec3; 4];
    /// The energy hinge `i` stores at `x`; 0 by default.
    fn element_energy(&self, _i: usize, _x: [Vec3; 4], _ctx: &ForceContext<'_>) -> f64 {
        0.0
    }
    /// The energy of the object: by default Σ [`HingeLaw::element_energy`] over the hinges.
    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        let (hinges, x) = (ctx.mesh.hinges(), ctx.positions);
        parallel::sum(hinges.len(), |i| {
            let h = hinges[i];
            self.element_energy(i, [x[h.a], x[h.b], x[h.c], x[h.d]], ctx)
        })
    }
    /// See [`EdgeLaw::node_stiffness`].
    fn node_stiffness(&self, _ctx: &BuildContext<'_>) -> f64 {
        0.0
    }
}

/// A law of the triangles: forces on the three corners of triangle `i`
/// ([`crate::Mesh::triangles`]), from their positions and the triangle's frame.
pub trait TriangleLaw: Send + Sync + Debug {
    /// The registered name.
    fn name(&self) -> &'static str;
    /// Object-wide quantities this law reads.
    fn needs(&self) -> Needs {
        Needs::NONE
    }
    /// The frame quantities [`TriangleLaw::forces`] reads; the others may hold any value.
    /// Declared, they are computed once per triangle for all the triangle laws of an object.
    fn frame(&self) -> FrameNeeds {
        FrameNeeds::NONE
    }
    /// The forces on corners `a, b, c` of triangle `i`, whose positions are `x` and whose
    /// frame is `frame` (the quantities declared in [`TriangleLaw::frame`]).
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
    /// The energy of the object: by default Σ [`TriangleLaw::element_energy`] over the
    /// triangles. (The global area and volume laws override it: their energy is a function of
    /// the object's totals.)
    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        let (tris, x) = (ctx.mesh.triangles(), ctx.positions);
        parallel::sum(tris.len(), |i| {
            let [a, b, c] = tris[i].0;
            self.element_energy(i, [x[a], x[b], x[c]], ctx)
        })
    }
    /// See [`EdgeLaw::node_stiffness`].
    fn node_stiffness(&self, _ctx: &BuildContext<'_>) -> f64 {
        0.0
    }
}

macro_rules! boxed {
    ($law:ident) => {
        /// A boxed law is the law.
        impl<L: $law + ?Sized> $law for Box<L> {
            fn name(&self) -> &'static str {
                (**self).name()
            }
            fn needs(&self) -> Needs {
                (**self).needs()
            }
            fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
                (**self).energy(ctx)
            }
            fn node_stiffness(&self, ctx: &BuildContext<'_>) -> f64 {
                (**self).node_stiffness(ctx)
            }
            boxed!(@forces $law);
        }
    };
    (@forces EdgeLaw) => {
        fn forces(&self, i: usize, x: [Vec3; 2], ctx: &ForceContext<'_>) -> [Vec3; 2] {
            (**self).forces(i, x, ctx)
        }
        fn element_energy(&self, i: usize, x: [Vec3; 2], ctx: &ForceContext<'_>) -> f64 {
            (**self).element_energy(i, x, ctx)
        }
    };
    (@forces HingeLaw) => {
        fn forces(&self, i: usize, x: [Vec3; 4], ctx: &ForceContext<'_>) -> [Vec3; 4] {
            (**self).forces(i, x, ctx)
        }
        fn element_energy(&self, i: usize, x: [Vec3; 4], ctx: &ForceContext<'_>) -> f64 {
            (**self).element_energy(i, x, ctx)
        }
    };
    (@forces TriangleLaw) => {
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
    };
}
boxed!(EdgeLaw);
boxed!(HingeLaw);
boxed!(TriangleLaw);
