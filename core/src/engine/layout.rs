//! The engine's layout of one object's mesh: its elements in lane order and its chunks in
//! colors, built once per mesh from the [`Mesh`] (whose topology it never changes) and shared by
//! the objects of one mesh (the copies of a template, `ForceSet::with_layout`).

use super::lanes::{self, LANES};
use crate::mesh::Mesh;
use crate::topology::ElementKind;

/// Elements per chunk of a pass: the chunk's corner and contribution buffers and triangle
/// frames stay in the level-1 cache while every law of the pass reads and adds to them, and a
/// color holds enough chunks to keep two threads busy (`docs/perf-log/forces.md` has the
/// measurements behind the choice).
pub const PASS_CHUNK: usize = 128;

/// The lane tables ([`lanes::index_table`]) and chunk colors of every element kind of a mesh.
#[derive(Debug, Clone)]
pub struct Layout {
    nodes: usize,
    edge_lanes: Vec<[[u32; LANES]; 2]>,
    triangle_lanes: Vec<[[u32; LANES]; 3]>,
    hinge_lanes: Vec<[[u32; LANES]; 4]>,
    edge_colors: ChunkColors,
    triangle_colors: ChunkColors,
    hinge_colors: ChunkColors,
}

impl Layout {
    /// The layout of `mesh`.
    pub fn new(mesh: &Mesh) -> Layout {
        let nodes = mesh.nodes();
        let edge_lanes =
            lanes::index_table(&mesh.edges().iter().map(|e| [e.a, e.b]).collect::<Vec<_>>());
        let triangle_lanes =
            lanes::index_table(&mesh.triangles().iter().map(|t| t.0).collect::<Vec<_>>());
        let hinge_lanes = lanes::index_table(
            &mesh
                .hinges()
                .iter()
                .map(|h| [h.a, h.b, h.c, h.d])
                .collect::<Vec<_>>(),
        );
        Layout {
            nodes,
            edge_colors: ChunkColors::new(&edge_lanes, nodes),
            triangle_colors: ChunkColors::new(&triangle_lanes, nodes),
            hinge_colors: ChunkColors::new(&hinge_lanes, nodes),
            edge_lanes,
            triangle_lanes,
            hinge_lanes,
        }
    }
    /// The number of nodes of the mesh it was built for.
    pub fn nodes(&self) -> usize {
        self.nodes
    }
    /// Edge ends `a, b` in lane order, for lane kernels.
    pub fn edge_lanes(&self) -> &[[[u32; LANES]; 2]] {
        &self.edge_lanes
    }
    /// Triangle corners in lane order, for lane kernels.
    pub fn triangle_lanes(&self) -> &[[[u32; LANES]; 3]] {
        &self.triangle_lanes
    }
    /// Hinge corners `a, b, c, d` in lane order, for lane kernels.
    pub fn hinge_lanes(&self) -> &[[[u32; LANES]; 4]] {
        &self.hinge_lanes
    }
    /// The chunks of an element pass over `kind`, grouped in colors.
    pub fn colors(&self, kind: ElementKind) -> &ChunkColors {
        match kind {
            ElementKind::Edge => &self.edge_colors,
            ElementKind::Triangle => &self.triangle_colors,
            ElementKind::Hinge => &self.hinge_colors,
        }
    }
}

/// The chunks of [`PASS_CHUNK`] elements of one kind, grouped in colors so that no two chunks
/// of one color share a node. A pass runs the colors one after the other and the chunks of a
/// color in parallel, each adding its contributions straight into the node forces.
///
/// NOTE: a node thus receives its contributions color by color, and within a chunk in
/// element and corner order: an order fixed by the mesh alone, so the forces have the same
/// bits for any number of threads. Colors are assigned greedily in chunk order; element
/// orders with spatial locality (such as subdivided meshes) need a handful.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ChunkColors {
    colors: Vec<Vec<u32>>,
}

impl ChunkColors {
    /// Colors the chunks of the lane table `table` of a mesh with `nodes` nodes.
    pub fn new<const K: usize>(table: &[[[u32; LANES]; K]], nodes: usize) -> ChunkColors {
        let per_chunk = PASS_CHUNK / LANES;
        let mut used = vec![0u64; nodes];
        let mut colors: Vec<Vec<u32>> = Vec::new();
        for (c, groups) in table.chunks(per_chunk).enumerate() {
            let corners = || groups.iter().flatten().flatten().map(|&v| v as usize);
            let forbidden = corners().fold(0u64, |m, v| m | used[v]);
            let color = if forbidden == u64::MAX {
                // More than 64 colors (an element order without locality): a color of its own.
                colors.len().max(64)
            } else {
                let color = forbidden.trailing_ones() as usize;
                for v in corners() {
                    used[v] |= 1 << color;
                }
                color
            };
            if color >= colors.len() {
                colors.resize(color + 1, Vec::new());
            }
            colors[color].push(c as u32);
        }
        colors.retain(|c| !c.is_empty());
        ChunkColors { colors }
    }

    /// The chunk indices of each color, in the order the pass runs them.
    pub fn colors(&self) -> &[Vec<u32>] {
        &self.colors
    }
}
