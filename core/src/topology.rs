//! The elements a modulus is written in: edges, hinges and triangles, as fixed tuples of
//! particle indices local to one object.

/// A bond: a fixed tuple of `N` particle indices (local to its object).
///
/// An [`Edge`] is a 2-particle bond, a [`Hinge`] a 4-particle one.
pub trait Bond<const N: usize> {
    /// The particle indices, in the order the bond's law expects them.
    fn particles(&self) -> [usize; N];
}

/// A triangle of a mesh: three particle indices, oriented so that
/// `(b − a) × (c − a)` points out of the object.
pub trait Triangle {
    /// The three vertex indices, counter-clockwise seen from outside.
    fn vertices(&self) -> [usize; 3];
}

/// A unique mesh edge between particles `a < b`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Edge {
    /// First end (the smaller index).
    pub a: usize,
    /// Second end (the larger index).
    pub b: usize,
}

impl Bond<2> for Edge {
    fn particles(&self) -> [usize; 2] {
        [self.a, self.b]
    }
}

/// Two triangles sharing the edge `a b`: triangle `(a, b, c)` and triangle `(b, a, d)`, both
/// oriented outward. `c` and `d` are the wings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Hinge {
    /// First end of the shared edge.
    pub a: usize,
    /// Second end of the shared edge.
    pub b: usize,
    /// Wing of the triangle `(a, b, c)`.
    pub c: usize,
    /// Wing of the triangle `(b, a, d)`.
    pub d: usize,
}

impl Bond<4> for Hinge {
    fn particles(&self) -> [usize; 4] {
        [self.a, self.b, self.c, self.d]
    }
}

/// A mesh triangle `(a, b, c)`, oriented outward.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Tri(pub [usize; 3]);

impl Triangle for Tri {
    fn vertices(&self) -> [usize; 3] {
        self.0
    }
}
