//! Typed errors of the core crate. Every message says where, what was expected, and a hint.

use thiserror::Error;

/// Why a triangulation was refused when a [`Mesh`](crate::Mesh) was built.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum MeshError {
    /// No node or no triangle at all.
    #[error(
        "the mesh is empty ({nodes} nodes, {triangles} triangles); hint: check the mesh source"
    )]
    Empty {
        /// Number of nodes given.
        nodes: usize,
        /// Number of triangles given.
        triangles: usize,
    },
    /// A triangle names a node that does not exist.
    #[error(
        "triangle {triangle} names node {index}, but the mesh has {nodes} nodes (0-based); hint: are the indices 1-based?"
    )]
    IndexOutOfRange {
        /// Triangle index.
        triangle: usize,
        /// The offending node index.
        index: usize,
        /// Number of nodes.
        nodes: usize,
    },
    /// A triangle uses the same node twice.
    #[error(
        "triangle {triangle} uses node {node} twice; hint: a triangle needs three distinct nodes"
    )]
    RepeatedVertex {
        /// Triangle index.
        triangle: usize,
        /// The repeated node.
        node: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error(
        "node {node} has a non-finite coordinate {value:?}; hint: check the mesh file or the placement transform"
    )]
    NonFinite {
        /// Node index.
        node: usize,
        /// The position found.
        value: [f64; 3],
    },
    /// A triangle has (numerically) zero area: coincident or collinear vertices.
    #[error(
        "triangle {triangle} (nodes {nodes:?}) has zero area ({area:e}): its vertices are coincident or collinear; hint: remove or re-mesh it"
    )]
    ZeroArea {
        /// Triangle index.
        triangle: usize,
        /// Its nodes.
        nodes: [usize; 3],
        /// The area found.
        area: f64,
    },
    /// The same three nodes appear in two triangles.
    #[error(
        "triangle {triangle} repeats triangle {first} (same three nodes); hint: remove the duplicate"
    )]
    DuplicateTriangle {
        /// The later triangle.
        triangle: usize,
        /// The earlier one.
        first: usize,
    },
    /// An edge is shared by more than two triangles.
    #[error(
        "edge {a}-{b} is shared by {count} triangles (first: {triangle}); a membrane is a manifold where each edge has at most two; hint: split the surfaces into separate objects"
    )]
    NonManifoldEdge {
        /// Smaller end.
        a: usize,
        /// Larger end.
        b: usize,
        /// How many triangles share it.
        count: usize,
        /// One of them.
        triangle: usize,
    },
    /// Two neighbouring triangles run through their shared edge in the same direction.
    #[error(
        "triangle {triangle} is oriented against its neighbour {neighbour} across edge {a}-{b}; hint: the triangles of a mesh must all be listed counter-clockwise (or all clockwise) seen from outside"
    )]
    InconsistentOrientation {
        /// The triangle reported.
        triangle: usize,
        /// Its neighbour across the edge.
        neighbour: usize,
        /// Edge end.
        a: usize,
        /// Edge end.
        b: usize,
    },
    /// A closed mesh was required but an edge borders only one triangle.
    #[error(
        "edge {a}-{b} borders only triangle {triangle}: the mesh has a hole; hint: a cell membrane must be closed (open surfaces are allowed only where the scene says so)"
    )]
    OpenEdge {
        /// Edge end.
        a: usize,
        /// Edge end.
        b: usize,
        /// The one triangle.
        triangle: usize,
    },
    /// The triangles around a node do not form one fan.
    #[error(
        "the triangles around node {node} do not form a single fan (two surfaces touch at this node); hint: duplicate the node or re-mesh"
    )]
    NonManifoldVertex {
        /// The node.
        node: usize,
    },
    /// A node belongs to no triangle.
    #[error("node {node} belongs to no triangle; hint: remove unused nodes from the mesh")]
    UnusedNode {
        /// The node.
        node: usize,
    },
    /// The triangles fall into several disconnected surfaces.
    #[error(
        "the mesh has {parts} disconnected parts (node {node} is not connected to node 0); hint: make each part an object of its own"
    )]
    Disconnected {
        /// Number of parts.
        parts: usize,
        /// A node of a part other than node 0's.
        node: usize,
    },
    /// A closed mesh encloses no volume.
    #[error(
        "the closed mesh encloses a zero volume ({volume:e}); hint: the surface is flat or folded onto itself"
    )]
    ZeroVolume {
        /// The volume found.
        volume: f64,
    },
    /// Positions and mesh disagree on the number of nodes.
    #[error("{positions} positions given for a mesh of {nodes} nodes")]
    PositionCount {
        /// Positions given.
        positions: usize,
        /// Mesh nodes.
        nodes: usize,
    },
}

/// Why a modulus could not be built or evaluated.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ModulusError {
    /// A parameter is out of its domain.
    #[error("modulus `{modulus}`: parameter `{parameter}` = {value} {expected}")]
    Parameter {
        /// Registered modulus name.
        modulus: &'static str,
        /// Parameter name.
        parameter: &'static str,
        /// Value given.
        value: f64,
        /// What was expected, with a hint.
        expected: &'static str,
    },
    /// The modulus needs a closed surface (it uses the enclosed volume, or hinges everywhere).
    #[error(
        "modulus `{modulus}` needs a closed mesh ({why}); hint: use a closed surface or drop this modulus"
    )]
    NeedsClosedMesh {
        /// Registered modulus name.
        modulus: &'static str,
        /// Why.
        why: &'static str,
    },
    /// An element became degenerate during the run, so its force is undefined.
    #[error(
        "modulus `{modulus}`: {element} {index} is degenerate (its force is not finite); hint: the time step is likely too large, or the mesh collapsed"
    )]
    Degenerate {
        /// Registered modulus name.
        modulus: &'static str,
        /// Element kind: "edge", "hinge", "triangle" or "node".
        element: &'static str,
        /// Element index within its object.
        index: usize,
    },
}

/// Why a registry lookup failed.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum RegistryError {
    /// Nothing is registered under that name.
    #[error("unknown {what} `{name}`; registered: {}", known.join(", "))]
    Unknown {
        /// What was looked up: `"modulus"`, `"coupling"`, ...
        what: &'static str,
        /// The name asked for.
        name: String,
        /// The registered names, sorted.
        known: Vec<&'static str>,
    },
    /// Two crates registered the same name.
    #[error(
        "{what} name `{name}` is registered twice ({first} and {second}); hint: rename one of them"
    )]
    Duplicate {
        /// What kind of entry: `"modulus"`, `"coupling"`, ...
        what: &'static str,
        /// The name.
        name: &'static str,
        /// Summary of the first.
        first: &'static str,
        /// Summary of the second.
        second: &'static str,
    },
}

/// Why a shape measure of [`measure`](crate::measure) could not be taken.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum MeasureError {
    /// The measure integrates over the enclosed volume, which an open surface does not have.
    #[error(
        "the {measure} needs a closed mesh (it integrates over the enclosed volume); hint: measure a closed object"
    )]
    OpenSurface {
        /// The measure asked for.
        measure: &'static str,
    },
    /// Positions and mesh disagree on the number of nodes.
    #[error("{positions} positions given for a mesh of {nodes} nodes")]
    PositionCount {
        /// Positions given.
        positions: usize,
        /// Mesh nodes.
        nodes: usize,
    },
    /// The configuration encloses no positive volume (collapsed, inverted or not finite).
    #[error(
        "the {measure} needs a positive enclosed volume, but the configuration encloses {volume:e}; hint: the object collapsed or turned inside out"
    )]
    NonPositiveVolume {
        /// The measure asked for.
        measure: &'static str,
        /// The signed volume found.
        volume: f64,
    },
}
