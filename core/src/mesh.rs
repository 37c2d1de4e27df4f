//! Membrane topology, built once and checked: triangles, unique edges, hinges, and the
//! node → element incidence that lets forces be gathered in a fixed order.

use crate::Vec3;
use crate::error::MeshError;
use crate::geometry;
use crate::topology::{Edge, ElementKind, Hinge, Tri};
use std::collections::HashMap;

/// Whether a mesh must be closed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    /// A closed surface enclosing a volume: every edge borders exactly two triangles.
    Closed,
    /// A surface that may have a boundary (a single triangle, a patch); volume laws refuse it.
    Open,
}

/// Something the mesh builder did that the user should know about.
#[derive(Debug, Clone, PartialEq)]
pub enum MeshNotice {
    /// Every triangle pointed inward (negative signed volume), so all were flipped.
    Flipped {
        /// The signed volume before flipping.
        volume: f64,
    },
}

impl std::fmt::Display for MeshNotice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MeshNotice::Flipped { volume } => write!(
                f,
                "the mesh's triangles pointed inward (signed volume {volume:e}); all were flipped so normals point outward"
            ),
        }
    }
}

/// Node → element-slot incidence in compressed rows: the slots of node `i` are
/// `slots[offsets[i]..offsets[i + 1]]`, each `element * K + corner`, in increasing order.
///
/// NOTE: gathering per-element contributions through this table in its fixed order is what
/// makes forces independent of the thread count.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Incidence {
    offsets: Vec<u32>,
    slots: Vec<u32>,
}

impl Incidence {
    fn build<const K: usize>(nodes: usize, elements: impl Iterator<Item = [usize; K]>) -> Self {
        let elements: Vec<[usize; K]> = elements.collect();
        let mut counts = vec![0u32; nodes + 1];
        for e in &elements {
            for &v in e {
                counts[v + 1] += 1;
            }
        }
        for i in 0..nodes {
            counts[i + 1] += counts[i];
        }
        let offsets = counts.clone();
        let mut fill = counts;
        let mut slots = vec![0u32; elements.len() * K];
        for (ei, e) in elements.iter().enumerate() {
            for (k, &v) in e.iter().enumerate() {
                slots[fill[v] as usize] = (ei * K + k) as u32;
                fill[v] += 1;
            }
        }
        Self { offsets, slots }
    }

    /// The element slots of node `node`.
    #[inline]
    pub fn of(&self, node: usize) -> &[u32] {
        &self.slots[self.offsets[node] as usize..self.offsets[node + 1] as usize]
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.offsets.len() - 1
    }

    /// The compressed rows: `(offsets, slots)`, `offsets.len() == nodes + 1`.
    #[inline]
    pub fn raw(&self) -> (&[u32], &[u32]) {
        (&self.offsets, &self.slots)
    }
}

/// A validated triangulated membrane: closed (unless built as [`Surface::Open`]), manifold,
/// consistently oriented with outward normals, with no zero-area or duplicate triangle.
#[derive(Debug, Clone)]
pub struct Mesh {
    nodes: usize,
    surface: Surface,
    triangles: Vec<Tri>,
    edges: Vec<Edge>,
    hinges: Vec<Hinge>,
    edge_incidence: Incidence,
    triangle_incidence: Incidence,
    hinge_incidence: Incidence,
    triangles_lead_hinges: bool,
}

/// Relative area below which a triangle counts as degenerate: S < ε · h_max².
const ZERO_AREA: f64 = 1e-12;

impl Mesh {
    /// Builds and validates a mesh of `positions.len()` nodes from `triangles`.
    ///
    /// A closed mesh whose signed volume is negative is flipped (reported as a
    /// [`MeshNotice::Flipped`]); inconsistent neighbours, holes (for [`Surface::Closed`]),
    /// non-manifold edges or vertices, unused nodes, disconnected parts, duplicate or
    /// zero-area triangles and non-finite coordinates are typed errors.
    pub fn new(
        positions: &[Vec3],
        triangles: &[[usize; 3]],
        surface: Surface,
    ) -> Result<(Mesh, Vec<MeshNotice>), MeshError> {
        let nodes = positions.len();
        if nodes == 0 || triangles.is_empty() {
            return Err(MeshError::Empty {
                nodes,
                triangles: triangles.len(),
            });
        }
        for (node, p) in positions.iter().enumerate() {
            if !p.iter().all(|x| x.is_finite()) {
                return Err(MeshError::NonFinite {
                    node,
                    value: [p.x, p.y, p.z],
                });
            }
        }
        let mut seen: HashMap<[usize; 3], usize> = HashMap::with_capacity(triangles.len());
        let mut used = vec![false; nodes];
        for (t, tri) in triangles.iter().enumerate() {
            for &v in tri {
                if v >= nodes {
                    return Err(MeshError::IndexOutOfRange {
                        triangle: t,
                        index: v,
                        nodes,
                    });
                }
            }
            let [a, b, c] = *tri;
            if a == b || a == c {
                return Err(MeshError::RepeatedVertex {
                    triangle: t,
                    node: a,
                });
            }
            if b == c {
                return Err(MeshError::RepeatedVertex {
                    triangle: t,
                    node: b,
                });
            }
            let (pa, pb, pc) = (&positions[a], &positions[b], &positions[c]);
            let s = geometry::area(pa, pb, pc);
            let h2 = (pb - pa)
                .norm_squared()
                .max((pc - pb).norm_squared())
                .max((pa - pc).norm_squared());
            if s <= ZERO_AREA * h2 {
                return Err(MeshError::ZeroArea {
                    triangle: t,
                    nodes: *tri,
                    area: s,
                });
            }
            let mut key = *tri;
            key.sort_unstable();
            if let Some(&first) = seen.get(&key) {
                return Err(MeshError::DuplicateTriangle { triangle: t, first });
            }
            seen.insert(key, t);
            for &v in tri {
                used[v] = true;
            }
        }
        if let Some(node) = used.iter().position(|u| !u) {
            return Err(MeshError::UnusedNode { node });
        }

        // Directed edge (from, to) -> triangle that runs through it.
        let mut directed: HashMap<(usize, usize), usize> =
            HashMap::with_capacity(3 * triangles.len());
        let mut undirected: HashMap<(usize, usize), Vec<usize>> =
            HashMap::with_capacity(3 * triangles.len() / 2 + 1);
        for (t, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (u, v) = (tri[k], tri[(k + 1) % 3]);
                let key = (u.min(v), u.max(v));
                let owners = undirected.entry(key).or_default();
                owners.push(t);
                if owners.len() > 2 {
                    return Err(MeshError::NonManifoldEdge {
                        a: key.0,
                        b: key.1,
                        count: owners.len(),
                        triangle: owners[0],
                    });
                }
                if let Some(&other) = directed.get(&(u, v)) {
                    return Err(MeshError::InconsistentOrientation {
                        triangle: t,
                        neighbour: other,
                        a: u,
                        b: v,
                    });
                }
                directed.insert((u, v), t);
            }
        }

        let mut edges: Vec<Edge> = undirected.keys().map(|&(a, b)| Edge { a, b }).collect();
        edges.sort_unstable_by_key(|e| (e.a, e.b));
        let mut hinges = Vec::with_capacity(edges.len());
        for e in &edges {
            let owners = &undirected[&(e.a, e.b)];
            if owners.len() == 1 {
                if surface == Surface::Closed {
                    return Err(MeshError::OpenEdge {
                        a: e.a,
                        b: e.b,
                        triangle: owners[0],
                    });
                }
                continue;
            }
            // The triangle running a→b has wing c; the one running b→a has wing d.
            let (t1, t2) = if directed.get(&(e.a, e.b)) == Some(&owners[0]) {
                (owners[0], owners[1])
            } else {
                (owners[1], owners[0])
            };
            let wing = |t: usize| {
                triangles[t]
                    .iter()
                    .copied()
                    .find(|&v| v != e.a && v != e.b)
                    .expect("triangle has a third vertex")
            };
            hinges.push(Hinge {
                a: e.a,
                b: e.b,
                c: wing(t1),
                d: wing(t2),
            });
        }

        check_vertex_fans(nodes, triangles, surface)?;
        check_connected(nodes, &edges)?;

        let mut tris: Vec<Tri> = triangles.iter().map(|&t| Tri(t)).collect();
        let mut notices = Vec::new();
        if surface == Surface::Closed {
            let volume: f64 = tris
                .iter()
                .map(|t| {
                    geometry::signed_volume_term(
                        &positions[t.0[0]],
                        &positions[t.0[1]],
                        &positions[t.0[2]],
                    )
                })
                .sum();
            let extent = bounding_extent(positions);
            if volume.abs() <= 1e-12 * extent.powi(3) {
                return Err(MeshError::ZeroVolume { volume });
            }
            if volume < 0.0 {
                for t in &mut tris {
                    t.0.swap(1, 2);
                }
                for h in &mut hinges {
                    std::mem::swap(&mut h.c, &mut h.d);
                }
                notices.push(MeshNotice::Flipped { volume });
            }
        }

        // NOTE: on a closed mesh, hinge (and edge) `j < T` is laid out to carry triangle `j`:
        // the triangle is rotated to start at the edge where it runs from the lower node to
        // the higher, whose hinge has it as wing `c`, and that edge is moved to place `j`. The
        // element passes then run the triangle laws on the first three corners of the first
        // `T` hinges ([`Mesh::triangles_lead_hinges`]), without a gather and a scatter of
        // their own. The other edges follow, sorted.
        let triangles_lead_hinges = surface == Surface::Closed && hinges.len() == edges.len();
        if triangles_lead_hinges {
            let mut order = Vec::with_capacity(edges.len());
            let mut taken = vec![false; edges.len()];
            for t in &mut tris {
                let k = (0..3)
                    .find(|&k| t.0[k] < t.0[(k + 1) % 3])
                    .expect("a triangle's corners are distinct");
                t.0.rotate_left(k);
                // `edges` are still sorted by `(a, b)` here, so the edge is a binary search
                // away.
                let i = edges
                    .binary_search_by_key(&(t.0[0], t.0[1]), |e| (e.a, e.b))
                    .expect("every directed triangle side is an edge");
                debug_assert!(hinges[i].c == t.0[2] && !taken[i]);
                taken[i] = true;
                order.push(i);
            }
            order.extend((0..edges.len()).filter(|&i| !taken[i]));
            edges = order.iter().map(|&i| edges[i]).collect();
            hinges = order.iter().map(|&i| hinges[i]).collect();
        }

        let edge_incidence = Incidence::build(nodes, edges.iter().map(|e| [e.a, e.b]));
        let triangle_incidence = Incidence::build(nodes, tris.iter().map(|t| t.0));
        let hinge_incidence = Incidence::build(nodes, hinges.iter().map(|h| [h.a, h.b, h.c, h.d]));
        Ok((
            Mesh {
                nodes,
                surface,
                triangles: tris,
                edges,
                hinges,
                edge_incidence,
                triangle_incidence,
                hinge_incidence,
                triangles_lead_hinges,
            },
            notices,
        ))
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.nodes
    }
    /// Whether the mesh is closed.
    pub fn surface(&self) -> Surface {
        self.surface
    }
    /// Triangles, oriented outward.
    pub fn triangles(&self) -> &[Tri] {
        &self.triangles
    }
    /// Unique edges, with `a < b`: sorted, except on a closed mesh, where edge `j` is that of
    /// hinge `j` and the first ones carry the triangles ([`Mesh::triangles_lead_hinges`]).
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// Whether hinge `j` has triangle `j` as its wing `c`, with the triangle's corners
    /// `(a, b, c)` of the hinge in order, for every triangle `j` (and edge `j` is hinge `j`'s
    /// edge for every edge): true on a closed mesh. The element passes then run the laws of
    /// all three kinds in one pass over the hinges.
    pub fn triangles_lead_hinges(&self) -> bool {
        self.triangles_lead_hinges
    }
    /// Hinges (one per interior edge), in the order of [`Mesh::edges`].
    pub fn hinges(&self) -> &[Hinge] {
        &self.hinges
    }
    /// Node → edge-end incidence (slots `edge * 2 + end`).
    pub fn edge_incidence(&self) -> &Incidence {
        &self.edge_incidence
    }
    /// Node → triangle-corner incidence (slots `triangle * 3 + corner`).
    pub fn triangle_incidence(&self) -> &Incidence {
        &self.triangle_incidence
    }
    /// Node → hinge-corner incidence (slots `hinge * 4 + corner`, corners `a, b, c, d`).
    pub fn hinge_incidence(&self) -> &Incidence {
        &self.hinge_incidence
    }
    /// The corners of bond `i` of `N` corners: edge `i`'s ends `a, b` (`N = 2`) or hinge `i`'s
    /// corners `a, b, c, d` (`N = 4`), in the order its law receives them.
    pub fn bond<const N: usize>(&self, i: usize) -> [usize; N] {
        match const { ElementKind::of_bond::<N>() } {
            ElementKind::Edge => {
                let e = self.edges[i];
                std::array::from_fn(|k| [e.a, e.b][k])
            }
            _ => {
                let h = self.hinges[i];
                std::array::from_fn(|k| [h.a, h.b, h.c, h.d][k])
            }
        }
    }

    /// The number of elements of `kind`.
    pub fn count(&self, kind: ElementKind) -> usize {
        match kind {
            ElementKind::Edge => self.edges.len(),
            ElementKind::Triangle => self.triangles.len(),
            ElementKind::Hinge => self.hinges.len(),
        }
    }
}

fn bounding_extent(positions: &[Vec3]) -> f64 {
    let mut lo = positions[0];
    let mut hi = positions[0];
    for p in positions {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (hi - lo).max()
}

/// Each node's triangles must form one fan: a cycle for a closed mesh, a cycle or a path for
/// an open one.
fn check_vertex_fans(
    nodes: usize,
    triangles: &[[usize; 3]],
    surface: Surface,
) -> Result<(), MeshError> {
    // For node v in oriented triangle (v, x, y) the fan has the link edge x → y.
    let mut links: Vec<Vec<(usize, usize)>> = vec![Vec::new(); nodes];
    for tri in triangles {
        for k in 0..3 {
            links[tri[k]].push((tri[(k + 1) % 3], tri[(k + 2) % 3]));
        }
    }
    for (node, link) in links.iter().enumerate() {
        let next: HashMap<usize, usize> = link.iter().copied().collect();
        let has_pred: std::collections::HashSet<usize> = link.iter().map(|&(_, y)| y).collect();
        // Start at the beginning of a path if there is one (open boundary), else anywhere.
        let start = link.iter().map(|&(x, _)| x).find(|x| !has_pred.contains(x));
        if start.is_some() && surface == Surface::Closed {
            // Cannot happen after the open-edge check, but keep the invariant local.
            return Err(MeshError::NonManifoldVertex { node });
        }
        let start = start.unwrap_or(link[0].0);
        let mut count = 0;
        let mut at = start;
        while let Some(&to) = next.get(&at) {
            count += 1;
            at = to;
            if at == start || count > link.len() {
                break;
            }
        }
        if count != link.len() {
            return Err(MeshError::NonManifoldVertex { node });
        }
    }
    Ok(())
}

fn check_connected(nodes: usize, edges: &[Edge]) -> Result<(), MeshError> {
    let mut parent: Vec<usize> = (0..nodes).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    for e in edges {
        let (ra, rb) = (find(&mut parent, e.a), find(&mut parent, e.b));
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
    }
    let roots: Vec<usize> = (0..nodes).map(|i| find(&mut parent, i)).collect();
    let mut distinct = roots.clone();
    distinct.sort_unstable();
    distinct.dedup();
    if distinct.len() > 1 {
        let node = roots.iter().position(|&r| r != roots[0]).unwrap_or(0);
        return Err(MeshError::Disconnected {
            parts: distinct.len(),
            node,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    #[test]
    fn tetrahedron_has_six_edges_and_six_hinges_and_outward_normals() {
        let (p, t) = shapes::tetrahedron();
        let (mesh, notices) = Mesh::new(&p, &t, Surface::Closed).unwrap();
        assert!(notices.is_empty());
        assert_eq!(mesh.edges().len(), 6);
        assert_eq!(mesh.hinges().len(), 6);
        for h in mesh.hinges() {
            let theta = geometry::dihedral_angle(&p[h.a], &p[h.b], &p[h.c], &p[h.d]);
            assert!(
                theta < std::f64::consts::PI,
                "a tetrahedron is convex: θ = {theta}"
            );
        }
    }

    #[test]
    fn inward_mesh_is_flipped_with_a_notice() {
        let (p, mut t) = shapes::tetrahedron();
        for tri in &mut t {
            tri.swap(1, 2);
        }
        let (mesh, notices) = Mesh::new(&p, &t, Surface::Closed).unwrap();
        assert!(matches!(notices[..], [MeshNotice::Flipped { volume }] if volume < 0.0));
        let v: f64 = mesh
            .triangles()
            .iter()
            .map(|t| geometry::signed_volume_term(&p[t.0[0]], &p[t.0[1]], &p[t.0[2]]))
            .sum();
        assert!(v > 0.0);
    }

    #[test]
    fn incidence_lists_every_corner_once() {
        let (p, t) = shapes::icosphere(2);
        let (mesh, _) = Mesh::new(&p, &t, Surface::Closed).unwrap();
        let inc = mesh.hinge_incidence();
        let mut all: Vec<u32> = (0..mesh.nodes()).flat_map(|i| inc.of(i).to_vec()).collect();
        all.sort_unstable();
        assert_eq!(
            all,
            (0..(mesh.hinges().len() * 4) as u32).collect::<Vec<_>>()
        );
    }
}
