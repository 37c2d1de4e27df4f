//! Contact between objects along the membranes' normals: each node is pushed away from the
//! nearest point of every other object's surface, and the push's reaction is shared by the
//! three corners of the triangle that point lies on.
//!
//! ```text
//! d_iB  = min over the triangles T of B of |x_i − p_T(x_i)|     (p_T: the point of T nearest x_i)
//! V     = Σ_i Σ_{B ≠ object of i} a (d_iB − δ)^(−n)            for d_iB < r_c + δ,  0 beyond
//! F_i   = n a (d_iB − δ)^(−n−1) · u,        u = (x_i − p) / d_iB
//! F_k   = −w_k F_i                           for the corners k of the nearest triangle,
//!                                            p = Σ_k w_k x_k (barycentric weights, Σ w_k = 1)
//! ```
//!
//! for every node i and every object B other than i's own. When the nearest point lies inside
//! a triangle, u is that triangle's outward normal; on an edge or a corner it is the direction
//! from the point to the node, which turns continuously from one face's normal to the next.
//! The parameters are those of `soft_sphere` ([`crate::repulsion::SoftSphere`]: `a` energy ·
//! length^n, `n` dimensionless, `cutoff` r_c and `offset` δ lengths), with the node–surface
//! distance in place of the node–node distance. The potential is not shifted at the cutoff
//! (as in ESPResSo), which changes the energy reported, not the forces.
//!
//! **Invariants.** The reactions sum to −F_i (Σ w_k = 1), so the total force vanishes to the
//! round-off of the sums; the push acts through the line of x_i and p, and its reaction as a
//! whole at p (the weights put it there), so the total torque vanishes too. The forces are
//! −∇V: d_iB is the distance to a closed set, differentiable wherever the nearest point is
//! unique, and by the envelope theorem its gradient with respect to a corner of the nearest
//! triangle is −w_k u (the law is [`conservative`](Interaction::conservative)).
//!
//! **How it differs from `soft_sphere`.** Node–node contact sees only the other membrane's
//! *nodes*: between the nodes of a coarse neighbour (edges longer than about twice the cutoff)
//! a node of a fine membrane can slide through the coarse triangle's interior without ever
//! coming within the cutoff of a node. Here the distance is to the triangles, so the push
//! starts at the cutoff from the surface wherever the node meets it. One push per node and
//! per other object (the nearest point), not one per pair of nodes: facing fine meshes at the
//! same parameters feel a push per node about as strong as one neighbour's.
//!
//! **Inside.** For a closed mesh, a node within range whose nearest point has the node behind
//! its triangle (u · n_T < 0, n_T the outward normal) is inside the other membrane:
//! [`NormalError::Inside`], as is a node at or within the offset of the surface
//! ([`NormalError::Penetrated`]), never a pull or a NaN. The test reads the nearest triangle's
//! normal, which is right wherever the membrane's dihedral angles turn by less than 90°
//! between neighbouring triangles. An open mesh has no inside: its nodes are pushed off
//! either side. Of several failing nodes the lowest index is reported, whatever the threads.
//!
//! **Cost.** The broad phase of [`crate::contact`] (`broad.rs`: runs of one object's nodes,
//! the pairs of objects whose boxes widened by r_c + δ meet) keeps the nodes within r_c + δ of
//! another object's box, and the triangles whose centroid is within r_c + δ + R_T of it
//! (R_T: the triangle's largest centroid–corner distance); one [`CellList`] over both, with
//! cutoff r_c + δ + max R_T, gives each node the triangles that can reach it. O(N) in the
//! nodes, no allocation once the buffers have grown; the candidate nodes are evaluated in fixed
//! chunks, in parallel when there are enough of them, each chunk listing its pushes, and the
//! pushes are added to the forces in chunk order afterwards: the same bits for any number of
//! threads. The objects must hold their nodes as contiguous blocks in object order, as a
//! simulation does ([`NormalError::Layout`] otherwise).
//!
//! ```
//! use oif_core::interaction::InteractionObject;
//! use oif_core::{Mesh, Surface, Vec3};
//! use oif_forces::membrane_normal::NormalContact;
//! use oif_forces::repulsion::SoftSphere;
//! // Object 0: a triangle with one corner 0.5 above the middle of object 1, a big triangle in
//! // the plane z = 0 whose corners are all more than 10 away: node–node contact with a
//! // cutoff of 0.6 would see nothing.
//! let x = [
//!     Vec3::new(0.0, 0.0, 0.5), Vec3::new(1.0, 0.0, 3.0), Vec3::new(0.0, 1.0, 3.0),
//!     Vec3::new(-10.0, -10.0, 0.0), Vec3::new(10.0, -10.0, 0.0), Vec3::new(0.0, 10.0, 0.0),
//! ];
//! let (top, _) = Mesh::new(&x[..3], &[[0, 1, 2]], Surface::Open).unwrap();
//! let (floor, _) = Mesh::new(&x[3..], &[[0, 1, 2]], Surface::Open).unwrap();
//! let objects = [
//!     InteractionObject { first: 0, mesh: &top },
//!     InteractionObject { first: 3, mesh: &floor },
//! ];
//! let law = SoftSphere::new(1.0, 2.0, 0.6, 0.0).unwrap();
//! let mut contact = NormalContact::new(law, [None; 3], &objects).unwrap();
//! let owner = [0, 0, 0, 1, 1, 1];
//! let mut f = vec![Vec3::zeros(); 6];
//! contact.add_forces(&x, &owner, &mut f).unwrap();
//! // n a d^(−n−1) = 2 · 0.5^(−3) = 16 along the floor's normal, shared by its corners with
//! // the weights of (0, 0): 1/4, 1/4, 1/2.
//! assert!((f[0] - Vec3::new(0.0, 0.0, 16.0)).norm() < 1e-12);
//! assert!((f[3] + Vec3::new(0.0, 0.0, 4.0)).norm() < 1e-12);
//! assert!((f[5] + Vec3::new(0.0, 0.0, 8.0)).norm() < 1e-12);
//! assert!((contact.energy(&x, &owner).unwrap() - 4.0).abs() < 1e-12); // a d^(−n)
//! ```

use crate::broad::Broad;
use crate::repulsion::{Evaluation, SoftSphere};
use oif_core::Vec3;
use oif_core::interaction::{
    Interaction, InteractionBuild, InteractionError, InteractionFactory, InteractionNodes,
    InteractionObject, InteractionSpec,
};
use oif_core::mesh::Surface;
use oif_core::neighbors::{CellList, NeighborError};
use oif_core::parallel::{CHUNK, worth_parallel};
use rayon::prelude::*;
use serde::Deserialize;

const NAME: &str = "membrane_normal";

inventory::submit! {
    InteractionFactory {
        name: NAME,
        summary: "repulsion of each node from the nearest point of every other object's surface, along that surface's normal, its reaction on the nearest triangle's corners: V = a (d − offset)^(−n) for d < cutoff + offset; parameters a, n, cutoff, offset (default 0)",
        parse: InteractionFactory::parse_spec::<MembraneNormalContact>,
    }
}

/// Parameters of the `membrane_normal` interaction (scene units; see the module
/// documentation).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MembraneNormalContact {
    /// Strength a > 0 (energy · length^n).
    pub a: f64,
    /// Exponent n > 0.
    pub n: f64,
    /// Range r_c > 0 beyond the offset (length).
    pub cutoff: f64,
    /// Offset δ ≥ 0 (length), 0 by default.
    #[serde(default)]
    pub offset: f64,
}

impl InteractionSpec for MembraneNormalContact {
    fn name(&self) -> &'static str {
        NAME
    }
    fn build(&self, ctx: &InteractionBuild<'_>) -> Result<Box<dyn Interaction>, InteractionError> {
        let fail = |what: String| InteractionError {
            interaction: NAME,
            node: None,
            what,
        };
        let law = SoftSphere::new(self.a, self.n, self.cutoff, self.offset)
            .map_err(|e| fail(e.to_string()))?;
        Ok(Box::new(
            NormalContact::new(law, ctx.periods, ctx.objects).map_err(|e| fail(e.to_string()))?,
        ))
    }
}

impl Interaction for NormalContact {
    fn name(&self) -> &'static str {
        NAME
    }
    fn add_forces(
        &mut self,
        nodes: InteractionNodes<'_>,
        forces: &mut [Vec3],
    ) -> Result<(), InteractionError> {
        NormalContact::add_forces(self, nodes.positions, nodes.owner, forces).map_err(typed)
    }
    fn energy(&self, nodes: InteractionNodes<'_>) -> Result<f64, InteractionError> {
        NormalContact::energy(self, nodes.positions, nodes.owner).map_err(typed)
    }
    /// The forces are −∇V (module documentation).
    fn conservative(&self) -> bool {
        true
    }
}

fn typed(e: NormalError) -> InteractionError {
    let node = match &e {
        NormalError::Inside { node, .. }
        | NormalError::Penetrated { node, .. }
        | NormalError::Overflow { node, .. } => Some(*node),
        NormalError::Neighbors(NeighborError::NotFinite { point, .. }) => Some(*point),
        _ => None,
    };
    InteractionError {
        interaction: NAME,
        node,
        what: e.to_string(),
    }
}

/// Why a `membrane_normal` evaluation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NormalError {
    /// The cell list could not be built (a non-finite node, a box too small for the reach).
    #[error(transparent)]
    Neighbors(#[from] NeighborError),
    /// The slices do not have one entry per node of the objects.
    #[error(
        "membrane contact: {positions} positions, {owners} owners and {forces} forces for objects of {nodes} nodes; hint: pass one entry per node of the objects it was built with"
    )]
    LengthMismatch {
        /// Number of positions.
        positions: usize,
        /// Number of owner entries.
        owners: usize,
        /// Length of the force buffer (the number of positions for `energy`).
        forces: usize,
        /// The nodes of the objects it was built with.
        nodes: usize,
    },
    /// The owners do not put each object's nodes in its block.
    #[error(
        "membrane contact: nodes {start}..{end} belong to object {owner}, which is not object {expected}'s block of its mesh's nodes; hint: the owners must list the objects it was built with, in order, each as one contiguous block"
    )]
    Layout {
        /// First node of the offending run.
        start: usize,
        /// One past its last node.
        end: usize,
        /// The owner the run claims.
        owner: u32,
        /// The object expected there.
        expected: usize,
    },
    /// A node is behind the nearest triangle of another closed membrane: inside it.
    #[error(
        "membrane contact: node {node} is inside object {object}, {depth} behind its triangle {triangle}: the membranes have crossed; hint: a larger `a` or `cutoff`, or a smaller time step, keeps them apart"
    )]
    Inside {
        /// The node (global index over all objects).
        node: usize,
        /// The other object.
        object: usize,
        /// The nearest triangle (index in that object's mesh).
        triangle: usize,
        /// The distance to that triangle.
        depth: f64,
    },
    /// A node is at or within the offset of another object's surface.
    #[error(
        "membrane contact: node {node} is {distance} from triangle {triangle} of object {object}, not beyond the offset {offset}: the membranes have met; hint: a larger `a` or `cutoff`, or a smaller time step, keeps them apart"
    )]
    Penetrated {
        /// The node.
        node: usize,
        /// The other object.
        object: usize,
        /// The nearest triangle (index in that object's mesh).
        triangle: usize,
        /// The distance.
        distance: f64,
        /// The offset δ.
        offset: f64,
    },
    /// A node is so close to another surface that the force or energy is not finite.
    #[error(
        "membrane contact: node {node} is {distance} from triangle {triangle} of object {object}, too close for a finite force; hint: a smaller time step, or a smaller exponent `n`"
    )]
    Overflow {
        /// The node.
        node: usize,
        /// The other object.
        object: usize,
        /// The nearest triangle (index in that object's mesh).
        triangle: usize,
        /// The distance.
        distance: f64,
    },
}

impl NormalError {
    /// The node an error is about, to report the lowest one of a parallel evaluation.
    fn node(&self) -> usize {
        match self {
            NormalError::Inside { node, .. }
            | NormalError::Penetrated { node, .. }
            | NormalError::Overflow { node, .. } => *node,
            _ => 0,
        }
    }
}

/// One object: its block of nodes and its topology (an index into the shared topologies).
#[derive(Debug, Clone, Copy)]
struct Object {
    first: usize,
    nodes: usize,
    topology: usize,
}

/// The triangles of one mesh (local node indices), shared by the objects made from it.
#[derive(Debug, Clone)]
struct Topology {
    triangles: Vec<[u32; 3]>,
    closed: bool,
}

/// One push: node `node` by the triangle with corners `corners` of object `object`, whose
/// corners take `−w_k force`.
#[derive(Debug, Clone, Copy)]
struct Hit {
    node: u32,
    corners: [u32; 3],
    w: [f64; 3],
    force: Vec3,
    energy: f64,
}

/// The nearest point of one object's triangles to a node, relative to the node.
#[derive(Debug, Clone, Copy)]
struct Nearest {
    /// Its squared distance.
    d2: f64,
    /// Its triangle (index in the object's mesh).
    triangle: usize,
    /// Its barycentric weights on the triangle's corners.
    w: [f64; 3],
    /// The node less the nearest point.
    u: Vec3,
    /// The triangle's corners relative to the node (minimum images).
    corners: [Vec3; 3],
}

/// The `membrane_normal` contact (see the module documentation).
#[derive(Debug, Clone)]
pub struct NormalContact {
    law: SoftSphere,
    objects: Vec<Object>,
    topologies: Vec<Topology>,
    broad: Broad,
    /// The cell list over the candidate nodes and the candidate triangles' centroids.
    cells: CellList,
    /// The candidate nodes (global indices, ascending): points `0..nodes.len()`.
    nodes: Vec<u32>,
    /// The candidate triangles (object, local index): points `nodes.len()..`.
    triangles: Vec<(u32, u32)>,
    /// The points of the cell list and the object of each.
    points: Vec<Vec3>,
    owner: Vec<u32>,
    /// The pushes found by each chunk of candidate nodes, in node order.
    hits: Vec<Vec<Hit>>,
}

impl NormalContact {
    /// The contact of `law` between `objects` (in the particle store's order), with
    /// `periods[axis]` the period of a periodic axis (`None` open).
    pub fn new(
        law: SoftSphere,
        periods: [Option<f64>; 3],
        objects: &[InteractionObject<'_>],
    ) -> Result<Self, NormalError> {
        let reach = law.cutoff() + law.offset();
        let mut meshes: Vec<&oif_core::Mesh> = Vec::new();
        let mut topologies = Vec::new();
        let mut list = Vec::with_capacity(objects.len());
        for o in objects {
            // Copies of one template share one mesh: one topology for them all.
            let topology = match meshes.iter().position(|m| std::ptr::eq(*m, o.mesh)) {
                Some(t) => t,
                None => {
                    meshes.push(o.mesh);
                    topologies.push(Topology {
                        triangles: o
                            .mesh
                            .triangles()
                            .iter()
                            .map(|t| t.0.map(|i| i as u32))
                            .collect(),
                        closed: o.mesh.surface() == Surface::Closed,
                    });
                    topologies.len() - 1
                }
            };
            list.push(Object {
                first: o.first,
                nodes: o.mesh.nodes(),
                topology,
            });
        }
        Ok(NormalContact {
            law,
            objects: list,
            topologies,
            broad: Broad::new(reach, periods)?,
            cells: CellList::new(reach, periods)?,
            nodes: Vec::new(),
            triangles: Vec::new(),
            points: Vec::new(),
            owner: Vec::new(),
            hits: Vec::new(),
        })
    }

    /// The law.
    pub fn law(&self) -> &SoftSphere {
        &self.law
    }

    /// The nodes of the last evaluation that the broad phase kept (those within the reach of
    /// another object's bounding box), ascending.
    pub fn candidates(&self) -> &[u32] {
        &self.nodes
    }

    /// The number of triangles the broad phase kept in the last evaluation.
    pub fn candidate_triangles(&self) -> usize {
        self.triangles.len()
    }

    fn check(&self, positions: usize, owners: usize, forces: usize) -> Result<(), NormalError> {
        let nodes = self
            .objects
            .iter()
            .map(|o| o.first + o.nodes)
            .max()
            .unwrap_or(0);
        if positions == owners && positions == forces && positions == nodes {
            Ok(())
        } else {
            Err(NormalError::LengthMismatch {
                positions,
                owners,
                forces,
                nodes,
            })
        }
    }

    /// The broad phase, the candidate nodes and triangles, and the cell list over them.
    fn prepare(&mut self, positions: &[Vec3], owner: &[u32]) -> Result<(), NormalError> {
        let reach = self.law.cutoff() + self.law.offset();
        self.broad.find(positions, owner, reach)?;
        let broad = &self.broad;
        let runs = broad.runs();
        // NOTE: the triangles of run p are object p's, so each run must be its object's block.
        for (p, run) in runs.iter().enumerate() {
            let fits = self.objects.get(p).is_some_and(|o| {
                run.owner as usize == p && run.start == o.first && run.end == o.first + o.nodes
            });
            if !fits {
                return Err(NormalError::Layout {
                    start: run.start,
                    end: run.end,
                    owner: run.owner,
                    expected: p,
                });
            }
        }
        let margin = broad.margin(reach);
        self.nodes.clear();
        self.triangles.clear();
        self.points.clear();
        self.owner.clear();
        for (p, run) in runs.iter().enumerate() {
            if broad.partners(p).is_empty() {
                continue;
            }
            for (k, x) in positions[run.start..run.end].iter().enumerate() {
                if broad.near(x, p, margin) {
                    self.nodes.push((run.start + k) as u32);
                    self.points.push(*x);
                    self.owner.push(p as u32);
                }
            }
        }
        let mut radius = 0.0f64;
        for (p, run) in runs.iter().enumerate() {
            if broad.partners(p).is_empty() {
                continue;
            }
            let first = self.objects[p].first;
            let topology = &self.topologies[self.objects[p].topology];
            for (t, c) in topology.triangles.iter().enumerate() {
                let a = positions[first + c[0] as usize];
                let (ab, ac) = (
                    broad.displacement(&positions[first + c[1] as usize], &a),
                    broad.displacement(&positions[first + c[2] as usize], &a),
                );
                let centre = (ab + ac) / 3.0;
                let r = centre
                    .norm()
                    .max((ab - centre).norm())
                    .max((ac - centre).norm());
                let centre = a + centre;
                if broad.near(&centre, p, margin + r) {
                    self.triangles.push((p as u32, t as u32));
                    self.points.push(centre);
                    self.owner.push(p as u32);
                    radius = radius.max(r);
                }
            }
            debug_assert!(run.end - run.start == self.objects[p].nodes);
        }
        if self.nodes.is_empty() || self.triangles.is_empty() {
            return Ok(());
        }
        self.cells.set_cutoff((margin + radius) * (1.0 + 1e-9))?;
        self.cells.rebuild(&self.points)?;
        Ok(())
    }

    /// The pushes on candidate node `k`, one per other object within reach, appended to `hits`
    /// in ascending order of the objects.
    fn node_hits(
        &self,
        positions: &[Vec3],
        k: usize,
        hits: &mut Vec<Hit>,
    ) -> Result<(), NormalError> {
        let own = self.owner[k];
        let nn = self.nodes.len();
        let node = self.nodes[k] as usize;
        let xi = positions[node];
        // The objects near the node are visited in ascending order, one sweep of the
        // neighbours each: the first sweep finds the lowest, each later one the nearest point
        // of its object and the next object up.
        let mut target = u32::MAX;
        self.cells.for_each_neighbor(&self.points, k, |j, _, _| {
            if j >= nn && self.owner[j] != own {
                target = target.min(self.owner[j]);
            }
        });
        while target != u32::MAX {
            let mut next = u32::MAX;
            let mut best: Option<Nearest> = None;
            self.cells.for_each_neighbor(&self.points, k, |j, _, _| {
                if j < nn {
                    return;
                }
                let o = self.owner[j];
                if o == own || o < target {
                    return;
                }
                if o > target {
                    next = next.min(o);
                    return;
                }
                let t = self.triangles[j - nn].1 as usize;
                let object = &self.objects[o as usize];
                let c = self.topologies[object.topology].triangles[t];
                // NOTE: the first corner's minimum image, and the others' from it, so that a
                // triangle across a periodic boundary stays whole.
                let corner = |m: usize| positions[object.first + c[m] as usize];
                let a = self.broad.displacement(&corner(0), &xi);
                let b = a + self.broad.displacement(&corner(1), &corner(0));
                let cc = a + self.broad.displacement(&corner(2), &corner(0));
                let w = nearest_weights(&a, &b, &cc);
                let q = a * w[0] + b * w[1] + cc * w[2];
                let d2 = q.norm_squared();
                if best.as_ref().is_none_or(|b| d2 < b.d2) {
                    best = Some(Nearest {
                        d2,
                        triangle: t,
                        w,
                        u: -q,
                        corners: [a, b, cc],
                    });
                }
            });
            if let Some(Nearest {
                d2,
                triangle: t,
                w,
                u,
                corners: [a, b, c],
            }) = best
            {
                let object = &self.objects[target as usize];
                let topology = &self.topologies[object.topology];
                let d = d2.sqrt();
                match self.law.evaluate(d) {
                    Evaluation::Beyond => {}
                    _ if topology.closed && u.dot(&(b - a).cross(&(c - a))) < 0.0 => {
                        return Err(NormalError::Inside {
                            node,
                            object: target as usize,
                            triangle: t,
                            depth: d,
                        });
                    }
                    Evaluation::Penetrated => {
                        return Err(NormalError::Penetrated {
                            node,
                            object: target as usize,
                            triangle: t,
                            distance: d,
                            offset: self.law.offset(),
                        });
                    }
                    Evaluation::Overflow => {
                        return Err(NormalError::Overflow {
                            node,
                            object: target as usize,
                            triangle: t,
                            distance: d,
                        });
                    }
                    Evaluation::Value { energy, force } => {
                        let corners =
                            topology.triangles[t].map(|i| (object.first + i as usize) as u32);
                        hits.push(Hit {
                            node: node as u32,
                            corners,
                            w,
                            force: u * (force / d),
                            energy,
                        });
                    }
                }
            }
            target = next;
        }
        Ok(())
    }

    /// Fills `hits[c]` with the pushes of the candidates' chunk `c`; the lowest failing node's
    /// error, if any. Returns the number of chunks.
    fn fill(&self, positions: &[Vec3], hits: &mut Vec<Vec<Hit>>) -> (usize, Option<NormalError>) {
        let n = if self.triangles.is_empty() {
            0
        } else {
            self.nodes.len()
        };
        let chunks = n.div_ceil(CHUNK);
        if hits.len() < chunks {
            hits.resize_with(chunks, Vec::new);
        }
        let run = |(c, h): (usize, &mut Vec<Hit>)| -> Option<NormalError> {
            h.clear();
            for k in c * CHUNK..((c + 1) * CHUNK).min(n) {
                if let Err(e) = self.node_hits(positions, k, h) {
                    return Some(e);
                }
            }
            None
        };
        let error = if worth_parallel(n) {
            hits[..chunks]
                .par_iter_mut()
                .enumerate()
                .filter_map(run)
                .min_by_key(NormalError::node)
        } else {
            hits[..chunks]
                .iter_mut()
                .enumerate()
                .filter_map(run)
                .min_by_key(NormalError::node)
        };
        (chunks, error)
    }

    /// Adds to `forces` the pushes on the nodes (at `positions`, of object `owner[i]`) by
    /// the other objects' surfaces and their reactions on those surfaces' corners. On an error
    /// no force has been added.
    pub fn add_forces(
        &mut self,
        positions: &[Vec3],
        owner: &[u32],
        forces: &mut [Vec3],
    ) -> Result<(), NormalError> {
        self.check(positions.len(), owner.len(), forces.len())?;
        self.prepare(positions, owner)?;
        let mut hits = std::mem::take(&mut self.hits);
        let (chunks, error) = self.fill(positions, &mut hits);
        if error.is_none() {
            // NOTE: added serially in chunk order, so that a corner pushed by nodes of several
            // chunks receives its reactions in one fixed order.
            for h in hits[..chunks].iter().flatten() {
                forces[h.node as usize] += h.force;
                for (c, w) in h.corners.iter().zip(h.w) {
                    forces[*c as usize] -= h.force * w;
                }
            }
        }
        self.hits = hits;
        match error {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The total energy Σ_i Σ_B V(d_iB), summed in node order. It works on buffers of its own
    /// (an allocation: observers call it, not the step).
    pub fn energy(&self, positions: &[Vec3], owner: &[u32]) -> Result<f64, NormalError> {
        self.check(positions.len(), owner.len(), positions.len())?;
        let mut this = self.clone();
        this.prepare(positions, owner)?;
        let mut hits = Vec::new();
        let (chunks, error) = this.fill(positions, &mut hits);
        if let Some(e) = error {
            return Err(e);
        }
        Ok(hits[..chunks].iter().flatten().map(|h| h.energy).sum())
    }
}

/// The barycentric weights of the point of triangle (a, b, c) nearest the origin (Ericson,
/// *Real-Time Collision Detection*, 2005, §5.1.5: the Voronoi regions of the corners, the
/// edges and the face, in turn).
fn nearest_weights(a: &Vec3, b: &Vec3, c: &Vec3) -> [f64; 3] {
    let (ab, ac) = (b - a, c - a);
    let (d1, d2) = (-ab.dot(a), -ac.dot(a));
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let (d3, d4) = (-ab.dot(b), -ac.dot(b));
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let (d5, d6) = (-ab.dot(c), -ac.dot(c));
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    [1.0 - v - w, v, w]
}

#[cfg(test)]
mod tests {
    use super::*;
    use oif_core::Mesh;
    use oif_core::shapes::icosphere;

    /// Unit icospheres of the given levels, radii and centres, as one store.
    fn spheres(list: &[(u32, f64, Vec3)]) -> (Vec<Vec3>, Vec<u32>, Vec<Mesh>) {
        let (mut x, mut owner, mut meshes) = (Vec::new(), Vec::new(), Vec::new());
        for (o, &(level, radius, centre)) in list.iter().enumerate() {
            let (p, t) = icosphere(level);
            let (mesh, _) = Mesh::new(&p, &t, Surface::Closed).unwrap();
            meshes.push(mesh);
            for q in &p {
                x.push(centre + q * radius);
                owner.push(o as u32);
            }
        }
        (x, owner, meshes)
    }

    fn objects(meshes: &[Mesh]) -> Vec<InteractionObject<'_>> {
        let mut first = 0;
        meshes
            .iter()
            .map(|m| {
                let o = InteractionObject { first, mesh: m };
                first += m.nodes();
                o
            })
            .collect()
    }

    /// A fixed linear congruential sequence in [a, b).
    struct Lcg(u64);
    impl Lcg {
        fn uniform(&mut self, a: f64, b: f64) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            a + (b - a) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
        }
        fn vec(&mut self, s: f64) -> Vec3 {
            Vec3::new(
                self.uniform(-s, s),
                self.uniform(-s, s),
                self.uniform(-s, s),
            )
        }
    }

    #[test]
    fn nearest_point_is_nearer_than_any_sampled_point_of_the_triangle() {
        let mut rng = Lcg(3);
        for _ in 0..2000 {
            let (a, b, c) = (rng.vec(2.0), rng.vec(2.0), rng.vec(2.0));
            let w = nearest_weights(&a, &b, &c);
            assert!(
                w.iter().all(|w| (-1e-12..=1.0 + 1e-12).contains(w)),
                "{w:?}"
            );
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            let d = (a * w[0] + b * w[1] + c * w[2]).norm();
            for i in 0..=20 {
                for j in 0..=20 - i {
                    let (u, v) = (i as f64 / 20.0, j as f64 / 20.0);
                    let s = (a * (1.0 - u - v) + b * u + c * v).norm();
                    assert!(d <= s + 1e-12, "{d} > {s}");
                }
            }
        }
    }

    /// The force on every node by brute force over every triangle of every other object.
    fn brute(
        law: &SoftSphere,
        periods: [Option<f64>; 3],
        x: &[Vec3],
        meshes: &[Mesh],
    ) -> Vec<Vec3> {
        let image = CellList::new(law.cutoff() + law.offset(), periods).unwrap();
        let objs = objects(meshes);
        let mut f = vec![Vec3::zeros(); x.len()];
        for (a, oa) in objs.iter().enumerate() {
            for i in oa.first..oa.first + oa.mesh.nodes() {
                for (b, ob) in objs.iter().enumerate() {
                    if a == b {
                        continue;
                    }
                    let mut best: Option<(f64, [usize; 3], [f64; 3], Vec3)> = None;
                    for t in ob.mesh.triangles() {
                        let c = t.0.map(|k| ob.first + k);
                        let p = image.displacement(&x[c[0]], &x[i]);
                        let q = p + image.displacement(&x[c[1]], &x[c[0]]);
                        let r = p + image.displacement(&x[c[2]], &x[c[0]]);
                        let w = nearest_weights(&p, &q, &r);
                        let near = p * w[0] + q * w[1] + r * w[2];
                        if best.is_none_or(|b| near.norm() < b.0) {
                            best = Some((near.norm(), c, w, -near));
                        }
                    }
                    let (d, c, w, u) = best.unwrap();
                    if let Evaluation::Value { force, .. } = law.evaluate(d) {
                        let push = u * (force / d);
                        f[i] += push;
                        for k in 0..3 {
                            f[c[k]] -= push * w[k];
                        }
                    }
                }
            }
        }
        f
    }

    #[test]
    fn broad_phase_keeps_every_push_of_the_brute_force() {
        let law = SoftSphere::new(0.01, 1.2, 0.25, 0.05).unwrap();
        let mut rng = Lcg(17);
        for (case, periods) in [[None; 3], [Some(7.0), None, Some(9.0)], [Some(6.0); 3]]
            .into_iter()
            .enumerate()
        {
            // 36 spheres of levels 0 to 2 (coarse and fine side by side), more than the broad
            // phase's all-pairs limit in the first two cases.
            let count = if case == 2 { 10 } else { 36 };
            let mut list: Vec<(u32, f64, Vec3)> = Vec::new();
            while list.len() < count {
                let c = Vec3::new(
                    rng.uniform(-2.0, 8.0),
                    rng.uniform(-1.0, 4.0),
                    rng.uniform(0.0, 9.0),
                );
                let r = rng.uniform(0.3, 0.6);
                let image = CellList::new(1.0, periods).unwrap();
                // Apart by more than the offset, not by the cutoff: many touch.
                if list
                    .iter()
                    .all(|(_, s, d)| image.displacement(&c, d).norm() > r + s + 0.07)
                {
                    list.push(((list.len() % 3) as u32, r, c));
                }
            }
            let (x, owner, meshes) = spheres(&list);
            let expect = brute(&law, periods, &x, &meshes);
            let mut c = NormalContact::new(law, periods, &objects(&meshes)).unwrap();
            let mut f = vec![Vec3::zeros(); x.len()];
            c.add_forces(&x, &owner, &mut f).unwrap();
            let touched = expect.iter().filter(|f| f.norm() > 0.0).count();
            assert!(touched > 0, "case {case}: no push");
            assert!(
                c.candidates().len() < x.len(),
                "case {case}: every node kept"
            );
            let scale = expect.iter().map(|f| f.norm()).fold(0.0, f64::max);
            for i in 0..x.len() {
                assert!(
                    (f[i] - expect[i]).norm() <= 1e-12 * scale,
                    "case {case} node {i}: {:?} vs {:?}",
                    f[i],
                    expect[i]
                );
            }
        }
    }

    #[test]
    fn forces_are_minus_the_energy_gradient() {
        // A coarse sphere (level 1) against a fine one (level 2), 0.1 apart.
        let law = SoftSphere::new(0.01, 1.2, 0.3, 0.02).unwrap();
        let (x, owner, meshes) = spheres(&[
            (1, 1.0, Vec3::zeros()),
            (2, 1.0, Vec3::new(2.1, 0.05, -0.03)),
        ]);
        let mut c = NormalContact::new(law, [None; 3], &objects(&meshes)).unwrap();
        let mut f = vec![Vec3::zeros(); x.len()];
        c.add_forces(&x, &owner, &mut f).unwrap();
        let touched: Vec<usize> = (0..x.len()).filter(|&i| f[i].norm() > 0.0).collect();
        assert!(
            touched.iter().any(|&i| owner[i] == 0) && touched.iter().any(|&i| owner[i] == 1),
            "{touched:?}"
        );
        let h = 1e-6;
        for &i in &touched {
            for a in 0..3 {
                let mut xp = x.clone();
                xp[i][a] += h;
                let mut xm = x.clone();
                xm[i][a] -= h;
                let fd =
                    -(c.energy(&xp, &owner).unwrap() - c.energy(&xm, &owner).unwrap()) / (2.0 * h);
                assert!(
                    (fd - f[i][a]).abs() < 1e-6 * f[i].norm().max(1e-3),
                    "node {i} axis {a}: {fd} vs {}",
                    f[i][a]
                );
            }
        }
    }

    #[test]
    fn total_force_and_torque_vanish_and_threads_agree() {
        let law = SoftSphere::new(0.01, 1.2, 0.6, 0.0).unwrap();
        // 24 spheres in a row, two fine (level 3) then a coarse one (level 1), a little
        // jittered, 0.05 apart: enough candidates for the parallel path.
        let mut rng = Lcg(5);
        let list: Vec<(u32, f64, Vec3)> = (0..24)
            .map(|o| {
                let level = if o % 3 == 2 { 1 } else { 3 };
                (
                    level,
                    1.0,
                    Vec3::new(2.05 * o as f64, 0.0, 0.0) + rng.vec(0.02),
                )
            })
            .collect();
        let (x, owner, meshes) = spheres(&list);
        let objs = objects(&meshes);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut c = NormalContact::new(law, [None; 3], &objs).unwrap();
                let mut f = vec![Vec3::zeros(); x.len()];
                c.add_forces(&x, &owner, &mut f).unwrap();
                assert!(
                    c.candidates().len() >= oif_core::parallel::PARALLEL_MIN_ITEMS,
                    "{} candidates",
                    c.candidates().len()
                );
                f
            })
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one, two, "1 and 2 threads differ");
        let total: Vec3 = one.iter().sum();
        let torque: Vec3 = one.iter().zip(&x).map(|(f, x)| x.cross(f)).sum();
        let scale: f64 = one.iter().map(|f| f.norm()).sum();
        let arm: f64 = one.iter().zip(&x).map(|(f, x)| x.cross(f).norm()).sum();
        assert!(scale > 0.0 && arm > 0.0);
        assert!(
            total.norm() < 1e-12 * scale,
            "net force {total:?} against {scale}"
        );
        assert!(
            torque.norm() < 1e-12 * arm,
            "net torque {torque:?} against {arm}"
        );
    }

    /// A fine sphere's node against the middle of a coarse sphere's face: node–node contact
    /// at the same cutoff sees no node of the other sphere, this law pushes the node off.
    #[test]
    fn a_node_facing_a_coarse_triangle_is_pushed_where_node_contact_sees_nothing() {
        let law = SoftSphere::new(0.01, 1.2, 0.2, 0.0).unwrap();
        let (p, t) = icosphere(0);
        let (coarse, _) = Mesh::new(&p, &t, Surface::Closed).unwrap();
        // The face centre of triangle 0 and its outward normal.
        let c = t[0].map(|k| p[k]);
        let centre = (c[0] + c[1] + c[2]) / 3.0;
        let normal = (c[1] - c[0]).cross(&(c[2] - c[0])).normalize();
        let (q, u) = icosphere(3);
        let (fine, _) = Mesh::new(&q, &u, Surface::Closed).unwrap();
        // The fine sphere (radius 0.5) touches the face centre from outside, 0.1 away.
        let tip = centre + normal * 0.1;
        let mut x: Vec<Vec3> = p.clone();
        let mut owner = vec![0u32; p.len()];
        let r = 0.5;
        x.extend(q.iter().map(|v| tip + normal * r + v * r));
        owner.extend(std::iter::repeat_n(1u32, q.len()));
        let meshes = [coarse, fine];
        let mut normal_contact = NormalContact::new(law, [None; 3], &objects(&meshes)).unwrap();
        let mut f = vec![Vec3::zeros(); x.len()];
        normal_contact.add_forces(&x, &owner, &mut f).unwrap();
        let push: Vec3 = f[p.len()..].iter().sum();
        assert!(push.dot(&normal) > 0.0, "{push:?}");
        let mut node = crate::contact::NodeContact::new(law, [None; 3]).unwrap();
        let mut g = vec![Vec3::zeros(); x.len()];
        node.add_forces(&x, &owner, &mut g).unwrap();
        assert!(g.iter().all(|g| *g == Vec3::zeros()), "node contact pushed");
    }

    #[test]
    fn a_node_inside_another_membrane_is_an_error_and_adds_nothing() {
        let law = SoftSphere::new(0.01, 1.2, 0.3, 0.0).unwrap();
        // Two coarse spheres overlapping by 0.1.
        let (x, owner, meshes) =
            spheres(&[(1, 1.0, Vec3::zeros()), (1, 1.0, Vec3::new(1.9, 0.0, 0.0))]);
        let mut c = NormalContact::new(law, [None; 3], &objects(&meshes)).unwrap();
        let mut f = vec![Vec3::zeros(); x.len()];
        let err = c.add_forces(&x, &owner, &mut f).unwrap_err();
        // The lowest node inside: one of the left sphere's, inside the right one.
        let NormalError::Inside { node, object, .. } = err else {
            panic!("{err:?}")
        };
        let inside = oif_core::measure::winding_number(&meshes[1], &x[42..], &x[node]);
        assert!(
            node < 42 && object == 1 && inside > 0.5,
            "{err:?}, winding {inside}"
        );
        assert!(f.iter().all(|f| *f == Vec3::zeros()));
        // Owners that do not match the objects' blocks, and lengths that do not match.
        let mut swapped = owner.clone();
        swapped.reverse();
        let err = c.add_forces(&x, &swapped, &mut f).unwrap_err();
        assert!(matches!(err, NormalError::Layout { .. }), "{err:?}");
        let err = c.add_forces(&x[1..], &owner[1..], &mut f[1..]).unwrap_err();
        assert!(matches!(err, NormalError::LengthMismatch { .. }), "{err:?}");
    }
}
