//! The elements a law is written in: edges, hinges and triangles, as fixed tuples of
//! particle indices local to one object, and their kinds.

/// The element kinds of a mesh, each with its own law trait ([`crate::law`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ElementKind {
    /// Unique edges, corners `a, b` ([`Edge`]).
    Edge,
    /// Triangles, corners `a, b, c` ([`Tri`]).
    Triangle,
    /// Hinges, corners `a, b, c, d` ([`Hinge`]).
    Hinge,
}

impl ElementKind {
    /// The kind of a bond of `N` corners: 2 an edge, 4 a hinge; any other `N` fails to compile
    /// where it is evaluated in a `const` block (as the law traits do).
    pub const fn of_bond<const N: usize>() -> ElementKind {
        match N {
            2 => ElementKind::Edge,
            4 => ElementKind::Hinge,
            _ => panic!("a bond has 2 corners (an edge) or 4 (a hinge)"),
        }
    }

    /// The element's name in messages ("edge", "triangle", "hinge").
    pub const fn name(self) -> &'static str {
        match self {
            ElementKind::Edge => "edge",
            ElementKind::Triangle => "triangle",
            ElementKind::Hinge => "hinge",
        }
    }
    /// The plural, for effect names ("edges", "triangles", "hinges").
    pub const fn plural(self) -> &'static str {
        match self {
            ElementKind::Edge => "edges",
            ElementKind::Triangle => "triangles",
            ElementKind::Hinge => "hinges",
        }
    }
}

/// A unique mesh edge between particles `a < b`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Edge {
    /// First end (the smaller index).
    pub a: usize,
    /// Second end (the larger index).
    pub b: usize,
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

/// A mesh triangle `(a, b, c)`, oriented outward.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Tri(pub [usize; 3]);
