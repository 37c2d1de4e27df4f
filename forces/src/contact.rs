//! Contact between objects: ESPResSo's soft-sphere repulsion between membrane nodes of
//! different objects, found with a cell list.
//!
//! ```text
//! V(r)  = a (r − δ)^(−n)                    for r < r_c + δ,   0 beyond
//! F_i   = n a (r − δ)^(−n−1) · d / r,       d = x_i − x_j,  r = |d|
//! ```
//!
//! for every pair of nodes i, j of *different* objects (nodes of one object never interact
//! here: their membrane laws hold them apart). The law, its parameters and units are those of
//! the wall interaction ([`crate::repulsion::SoftSphere`]: `a` energy · length^n, `n`
//! dimensionless, `cutoff` r_c and `offset` δ lengths), with the node–node distance in place of
//! the distance to a wall. As in ESPResSo the potential is not shifted at the cutoff.
//!
//! Each evaluation first runs a broad phase over objects (`broad.rs`, shared with
//! [`crate::membrane_normal`]): the nodes are split into runs of
//! consecutive nodes of one object (one run per object when an object's nodes are contiguous,
//! as in a simulation) with their bounding boxes; the pairs of runs of different objects whose
//! boxes, widened by r_c + δ, meet (per axis, minimum image) are found by testing every pair
//! up to 32 runs and over a cell list of the runs' centres beyond; and the only candidates are
//! the nodes within r_c + δ of a partner's box. A node within r_c + δ of another object's node
//! is within it of that object's box, so no pair is lost; in a dilute suspension whose cells do
//! not touch there is no candidate at all, and between touching cells only the facing caps.
//! The pairs among the candidates come from a [`CellList`] over them, so the cost is O(N) in
//! the number of nodes (plus O(runs) for similar objects), with no allocation once the buffers
//! have grown.
//!
//! That search runs only now and then: it builds a pair list (a Verlet list) of the pairs
//! closer than r_c + δ + s, the skin s = [`SKIN`] · (r_c + δ) (less where a period is short),
//! and the evaluations that follow reuse it until some node has moved s/2 from where it was
//! at the build, which no pair within r_c + δ can escape. Each listed node sums the pushes of
//! its partners within r_c + δ by ascending node index into a buffer (one pass; the buffer is
//! added to the forces only when no node failed), so the forces are a function of the
//! positions alone, whenever the list was built and whatever the skin; listed nodes are
//! processed in fixed chunks, in parallel when there are enough of them: the forces have the
//! same bits for any number of threads.
//! Each pair is evaluated from both ends with the displacement negated, so F_ij = −F_ji
//! exactly and the total force vanishes to the round-off of the sums.
//!
//! A pair at or inside the offset (r ≤ δ: two nodes on top of each other) has no finite
//! repulsion: it is [`ContactError::Penetrated`] naming both nodes, never an infinite or NaN
//! force. Of several failing nodes the lowest index is reported, whatever the threads.
//!
//! Source: ESPResSo's `SoftSphereInteraction` (`src/core/nonbonded_interactions/soft_sphere.hpp`)
//! between the particle types of different cells, as in its object-in-fluid cell–cell
//! interactions (Cimrák, Gusenbauer & Jančigová, Comput. Phys. Commun. 185 (2014) 900).
//!
//! ```
//! use oif_core::Vec3;
//! use oif_forces::contact::NodeContact;
//! use oif_forces::repulsion::SoftSphere;
//! let law = SoftSphere::new(1.0, 2.0, 0.6, 0.0).unwrap();
//! let mut contact = NodeContact::new(law, [None; 3]).unwrap();
//! // Nodes 0 and 1 belong to objects 0 and 1, half a length apart; node 2, of node 0's own
//! // object and next to it, does not interact with node 0, and is at the cutoff from node 1.
//! let x = [Vec3::zeros(), Vec3::new(0.5, 0.0, 0.0), Vec3::new(-0.1, 0.0, 0.0)];
//! let owner = [0, 1, 0];
//! let mut f = vec![Vec3::zeros(); 3];
//! contact.add_forces(&x, &owner, &mut f).unwrap();
//! assert_eq!(f[0], Vec3::new(-16.0, 0.0, 0.0)); // n a r^(−n−1) = 2 · 0.5^(−3), pushing apart
//! assert_eq!(f[1], Vec3::new(16.0, 0.0, 0.0));
//! assert_eq!(f[2], Vec3::zeros());
//! assert_eq!(contact.energy(&x, &owner).unwrap(), 4.0); // a r^(−n) = 0.5^(−2), once per pair
//! ```

use crate::broad::Broad;
use crate::repulsion::{Evaluation, SoftSphere};
use oif_core::Vec3;
use oif_core::interaction::{
    Interaction, InteractionBuild, InteractionError, InteractionFactory, InteractionNodes,
    InteractionSpec,
};
use oif_core::neighbors::{CellList, NeighborError};
use oif_core::parallel::{CHUNK, worth_parallel};
use rayon::prelude::*;
use serde::Deserialize;

const NAME: &str = "soft_sphere";

inventory::submit! {
    InteractionFactory {
        name: NAME,
        summary: "soft-sphere repulsion between nodes of different objects: V = a (r − offset)^(−n) for r < cutoff + offset; parameters a, n, cutoff, offset (default 0)",
        parse: InteractionFactory::parse_spec::<SoftSphereContact>,
    }
}

/// Parameters of the `soft_sphere` interaction (scene units; see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoftSphereContact {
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

impl InteractionSpec for SoftSphereContact {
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
            NodeContact::new(law, ctx.periods).map_err(|e| fail(e.to_string()))?,
        ))
    }
}

impl Interaction for NodeContact {
    fn name(&self) -> &'static str {
        NAME
    }
    fn add_forces(
        &mut self,
        nodes: InteractionNodes<'_>,
        forces: &mut [Vec3],
    ) -> Result<(), InteractionError> {
        NodeContact::add_forces(self, nodes.positions, nodes.owner, forces).map_err(typed)
    }
    fn energy(&self, nodes: InteractionNodes<'_>) -> Result<f64, InteractionError> {
        NodeContact::energy(self, nodes.positions, nodes.owner).map_err(typed)
    }
    /// Each pair's force is −V′(r) along the pair: the gradient of Σ V (the unshifted jump
    /// at the cutoff changes the energy reported, not the forces).
    fn conservative(&self) -> bool {
        true
    }
}

fn typed(e: ContactError) -> InteractionError {
    let node = match &e {
        ContactError::Penetrated { node, .. } | ContactError::Overflow { node, .. } => Some(*node),
        ContactError::Neighbors(NeighborError::NotFinite { point, .. }) => Some(*point),
        _ => None,
    };
    InteractionError {
        interaction: NAME,
        node,
        what: e.to_string(),
    }
}

/// Why a contact evaluation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ContactError {
    /// The cell list could not be built (a non-finite node, a box too small for the cutoff).
    #[error(transparent)]
    Neighbors(#[from] NeighborError),
    /// The slices do not have one entry per node.
    #[error(
        "contact: {positions} positions, {owners} owners and {forces} forces; hint: pass one entry per node"
    )]
    LengthMismatch {
        /// Number of positions.
        positions: usize,
        /// Number of owner entries.
        owners: usize,
        /// Length of the force buffer (the number of positions for `energy`).
        forces: usize,
    },
    /// Two nodes of different objects are at or within the offset of each other.
    #[error(
        "contact: nodes {node} and {other} of different objects are {distance} apart, not beyond the offset {offset}: the membranes have met; hint: a larger `a` or `cutoff`, or a smaller time step, keeps them apart"
    )]
    Penetrated {
        /// The node (global index over all objects).
        node: usize,
        /// The node of the other object.
        other: usize,
        /// Their distance.
        distance: f64,
        /// The offset δ.
        offset: f64,
    },
    /// Two nodes are so close that the force or energy is not finite.
    #[error(
        "contact: nodes {node} and {other} are {distance} apart, too close for a finite force; hint: a smaller time step, or a smaller exponent `n`"
    )]
    Overflow {
        /// The node.
        node: usize,
        /// The other node.
        other: usize,
        /// Their distance.
        distance: f64,
    },
}

impl ContactError {
    /// The node an error is about, to report the lowest one of a parallel evaluation.
    fn node(&self) -> usize {
        match self {
            ContactError::Penetrated { node, .. } | ContactError::Overflow { node, .. } => *node,
            ContactError::Neighbors(_) | ContactError::LengthMismatch { .. } => 0,
        }
    }
}

/// The broad phase and the candidates' buffers (kept between evaluations: no allocation once
/// grown).
#[derive(Debug, Clone)]
struct Candidates {
    /// The runs of objects and their partners.
    broad: Broad,
    /// The candidate nodes (global indices, ascending), their positions and owners.
    candidates: Vec<u32>,
    x: Vec<Vec3>,
    owner: Vec<u32>,
}

/// The pairs of nodes of different objects closer than `reach + skin` when the list was built
/// (a Verlet list), each node's partners by ascending node index, and what the list was built
/// for.
///
/// NOTE: while no node has moved more than `skin / 2` from where it was at the build, every
/// pair now closer than `reach` was closer than `reach + skin` then, so the list holds it; the
/// pairs beyond `reach` are skipped when evaluated. The forces are therefore those of the
/// pairs within `reach` summed by ascending partner index, a function of the positions alone:
/// the same bits whenever the list was built, for any skin (also after a restore or a resume,
/// which rebuild it or find it stale).
#[derive(Debug, Clone, Default)]
struct PairList {
    /// Whether the list was built (and for `x0` and `owner`).
    built: bool,
    /// Every node's position and owner at the build.
    x0: Vec<Vec3>,
    owner: Vec<u32>,
    /// The nodes with at least one partner, ascending.
    nodes: Vec<u32>,
    /// The partners of `nodes[k]` are `partners[starts[k]..starts[k + 1]]`, ascending.
    starts: Vec<u32>,
    partners: Vec<u32>,
    /// The force on each listed node of the last evaluation.
    force: Vec<Vec3>,
    /// A node's partners while building.
    scratch: Vec<u32>,
    /// How many times the list was built.
    builds: u64,
}

/// The soft-sphere contact between nodes of different objects (see the module documentation).
#[derive(Debug, Clone)]
pub struct NodeContact {
    law: SoftSphere,
    /// The cell list over the candidate nodes, with the cutoff `reach + skin`.
    cells: CellList,
    broad: Candidates,
    /// The range of the law, `cutoff + offset`.
    reach: f64,
    /// How much farther than `reach` the pair list looks (module documentation).
    skin: f64,
    list: PairList,
}

/// The skin of the pair list as a fraction of the law's reach: the list is rebuilt when a
/// node has moved half of it, and each evaluation checks the pairs closer than `reach + skin`
/// at the build. A wider skin means fewer builds and more pairs per evaluation; the forces do
/// not depend on it.
pub const SKIN: f64 = 0.4;

impl NodeContact {
    /// The contact of `law` with `periods[axis]` the period of a periodic axis (`None` open).
    pub fn new(law: SoftSphere, periods: [Option<f64>; 3]) -> Result<Self, ContactError> {
        let reach = law.cutoff() + law.offset();
        // The law's own reach is checked first (its error names the law's cutoff); the skin
        // then shrinks to what the shortest period allows (a pair list needs reach + skin at
        // most half a period, for one minimum image), down to none.
        CellList::new(reach, periods)?;
        let half_period = periods
            .iter()
            .flatten()
            .fold(f64::INFINITY, |m, p| m.min(0.5 * p));
        let skin = (SKIN * reach).min(half_period - reach).max(0.0);
        let listed = reach + skin;
        Ok(NodeContact {
            law,
            cells: CellList::new(listed, periods)?,
            broad: Candidates {
                broad: Broad::new(listed, periods)?,
                candidates: Vec::new(),
                x: Vec::new(),
                owner: Vec::new(),
            },
            reach,
            skin,
            list: PairList::default(),
        })
    }

    /// How much farther than the law's reach the pair list looks.
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// How many times the pair list has been built (the first evaluation builds it; later ones
    /// rebuild it when a node has moved half the skin since).
    pub fn builds(&self) -> u64 {
        self.list.builds
    }

    /// The law.
    pub fn law(&self) -> &SoftSphere {
        &self.law
    }

    /// The nodes the broad phase kept at the last build of the pair list (those within
    /// `reach + skin` of another object's bounding box), ascending.
    pub fn candidates(&self) -> &[u32] {
        &self.broad.candidates
    }

    fn check(positions: usize, owners: usize, forces: usize) -> Result<(), ContactError> {
        if positions == owners && positions == forces {
            Ok(())
        } else {
            Err(ContactError::LengthMismatch {
                positions,
                owners,
                forces,
            })
        }
    }

    /// The broad phase: the runs of consecutive nodes of one object and their bounding boxes,
    /// the pairs of runs of different objects whose boxes widened by the cutoff meet, and the
    /// candidate nodes, those within the cutoff (per axis, minimum image) of a partner's box,
    /// binned into the cell list. A node within the cutoff of a node of another object is
    /// within it of that object's box, so every interacting pair has both nodes among the
    /// candidates; the margin is widened by a relative 10⁻⁹ and the coordinates' round-off,
    /// so that keeping a node is never a matter of rounding.
    fn prepare(&mut self, positions: &[Vec3], owner: &[u32]) -> Result<(), ContactError> {
        let reach = self.cells.cutoff();
        let c = &mut self.broad;
        c.broad.find(positions, owner, reach)?;
        let margin = c.broad.margin(reach);
        c.candidates.clear();
        c.x.clear();
        c.owner.clear();
        for (p, run) in c.broad.runs().iter().enumerate() {
            if c.broad.partners(p).is_empty() {
                continue;
            }
            for (k, x) in positions[run.start..run.end].iter().enumerate() {
                if c.broad.near(x, p, margin) {
                    c.candidates.push((run.start + k) as u32);
                    c.x.push(*x);
                    c.owner.push(run.owner);
                }
            }
        }
        self.cells.rebuild(&self.broad.x)?;
        Ok(())
    }

    /// Whether the pair list holds every pair within reach at `positions`: it was built for
    /// these owners and no node has moved more than half the skin since (a non-finite position
    /// fails the test, so the build reports it).
    fn list_holds(&self, positions: &[Vec3], owner: &[u32]) -> bool {
        let l = &self.list;
        // NOTE: a relative 10⁻⁶ below half the skin, far above the round-off of the
        // distances, so that a pair at the edge is never lost to rounding.
        let limit = 0.5 * self.skin * (1.0 - 1e-6);
        let limit2 = limit * limit;
        l.built
            && l.x0.len() == positions.len()
            && l.owner == owner
            && positions
                .iter()
                .zip(&l.x0)
                .all(|(x, x0)| (x - x0).norm_squared() <= limit2)
    }

    /// Builds the pair list at `positions`: the broad phase and the cell list with the cutoff
    /// `reach + skin`, then each candidate's partners of other objects, ascending.
    fn build(&mut self, positions: &[Vec3], owner: &[u32]) -> Result<(), ContactError> {
        self.list.built = false;
        self.prepare(positions, owner)?;
        let (cells, b, l) = (&self.cells, &self.broad, &mut self.list);
        l.nodes.clear();
        l.partners.clear();
        l.starts.clear();
        l.starts.push(0);
        for k in 0..b.candidates.len() {
            l.scratch.clear();
            cells.for_each_neighbor(&b.x, k, |j, _, _| {
                if b.owner[j] != b.owner[k] {
                    l.scratch.push(b.candidates[j]);
                }
            });
            if !l.scratch.is_empty() {
                l.scratch.sort_unstable();
                l.nodes.push(b.candidates[k]);
                l.partners.extend_from_slice(&l.scratch);
                // NOTE: pair counts fit in u32 (4 billion pairs would not fit in memory).
                l.starts.push(l.partners.len() as u32);
            }
        }
        l.x0.clear();
        l.x0.extend_from_slice(positions);
        l.owner.clear();
        l.owner.extend_from_slice(owner);
        l.built = true;
        l.builds += 1;
        Ok(())
    }

    /// The force on listed node `k` (`list.nodes[k]`) and the energy of its pairs with
    /// higher-indexed nodes (so that each pair's energy counts once), its partners within
    /// reach in ascending order.
    fn node(&self, positions: &[Vec3], k: usize) -> Result<(Vec3, f64), ContactError> {
        let l = &self.list;
        let i = l.nodes[k] as usize;
        let xi = &positions[i];
        let rc2 = self.reach * self.reach;
        let mut f = Vec3::zeros();
        let mut e = 0.0;
        for &j in &l.partners[l.starts[k] as usize..l.starts[k + 1] as usize] {
            let j = j as usize;
            let d = self.cells.displacement(xi, &positions[j]);
            let r2 = d.norm_squared();
            if r2 >= rc2 {
                continue;
            }
            let r = r2.sqrt();
            match self.law.evaluate(r) {
                Evaluation::Beyond => {}
                Evaluation::Value { energy, force } => {
                    f += d * (force / r);
                    if j > i {
                        e += energy;
                    }
                }
                Evaluation::Penetrated => {
                    return Err(ContactError::Penetrated {
                        node: i,
                        other: j,
                        distance: r,
                        offset: self.law.offset(),
                    });
                }
                Evaluation::Overflow => {
                    return Err(ContactError::Overflow {
                        node: i,
                        other: j,
                        distance: r,
                    });
                }
            }
        }
        Ok((f, e))
    }

    /// Adds to `forces[i]` the repulsion of node `i` (at `positions[i]`, of object `owner[i]`)
    /// by the nodes of the other objects. On an error no force has been added.
    pub fn add_forces(
        &mut self,
        positions: &[Vec3],
        owner: &[u32],
        forces: &mut [Vec3],
    ) -> Result<(), ContactError> {
        Self::check(positions.len(), owner.len(), forces.len())?;
        if !self.list_holds(positions, owner) {
            self.build(positions, owner)?;
        }
        // One pass into a buffer of the listed nodes' forces, added when no node failed.
        let mut buffer = std::mem::take(&mut self.list.force);
        buffer.clear();
        buffer.resize(self.list.nodes.len(), Vec3::zeros());
        let this = &*self;
        let fill = |(c, chunk): (usize, &mut [Vec3])| -> Option<ContactError> {
            for (k, f) in chunk.iter_mut().enumerate() {
                match this.node(positions, c * CHUNK + k) {
                    Ok((df, _)) => *f = df,
                    Err(e) => return Some(e),
                }
            }
            None
        };
        let error = if worth_parallel(buffer.len()) {
            buffer
                .par_chunks_mut(CHUNK)
                .enumerate()
                .filter_map(fill)
                .min_by_key(ContactError::node)
        } else {
            buffer
                .chunks_mut(CHUNK)
                .enumerate()
                .filter_map(fill)
                .min_by_key(ContactError::node)
        };
        if error.is_none() {
            for (&i, df) in self.list.nodes.iter().zip(&buffer) {
                forces[i as usize] += *df;
            }
        }
        self.list.force = buffer;
        match error {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The total energy Σ_pairs V(r) over pairs of nodes of different objects, summed in node
    /// order. It works on buffers of its own (an allocation: observers call it, not the step).
    pub fn energy(&self, positions: &[Vec3], owner: &[u32]) -> Result<f64, ContactError> {
        Self::check(positions.len(), owner.len(), positions.len())?;
        let mut this = self.clone();
        this.build(positions, owner)?;
        let mut e = 0.0;
        for k in 0..this.list.nodes.len() {
            e += this.node(positions, k)?.1;
        }
        Ok(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use oif_core::shapes::icosphere;

    /// Two unit icospheres (level 3, 642 nodes each) whose centres are `gap` + 2 apart along x.
    fn two_spheres(gap: f64) -> (Vec<Vec3>, Vec<u32>) {
        let (mut x, mut owner) = (Vec::new(), Vec::new());
        let (points, _) = icosphere(3);
        for (o, cx) in [(0u32, 0.0), (1, 2.0 + gap)] {
            for p in &points {
                x.push(p + Vec3::new(cx, 0.0, 0.0));
                owner.push(o);
            }
        }
        (x, owner)
    }

    #[test]
    fn forces_are_minus_the_energy_gradient() {
        let law = SoftSphere::new(0.01, 1.2, 0.3, 0.02).unwrap();
        let mut c = NodeContact::new(law, [None; 3]).unwrap();
        let (x, owner) = two_spheres(0.1);
        let mut f = vec![Vec3::zeros(); x.len()];
        c.add_forces(&x, &owner, &mut f).unwrap();
        let touched: Vec<usize> = (0..x.len()).filter(|&i| f[i].norm() > 0.0).collect();
        assert!(touched.len() > 10, "{} nodes in contact", touched.len());
        let h = 1e-6;
        for &i in touched.iter().step_by(7) {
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
    fn total_force_vanishes_and_threads_agree() {
        let law = SoftSphere::new(0.01, 1.2, 0.6, 0.0).unwrap();
        // 16 spheres in a row, 10272 nodes, most within the cutoff of a neighbour's box:
        // enough candidates for the parallel path.
        let (points, _) = icosphere(3);
        let (mut x, mut owner) = (Vec::new(), Vec::new());
        for o in 0..16u32 {
            for p in &points {
                x.push(p + Vec3::new(2.05 * o as f64, 0.0, 0.0));
                owner.push(o);
            }
        }
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut c = NodeContact::new(law, [None; 3]).unwrap();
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
        let scale: f64 = one.iter().map(|f| f.norm()).sum();
        assert!(scale > 0.0);
        assert!(
            total.norm() < 1e-14 * scale,
            "net force {total:?} against {scale}"
        );
    }

    /// The force on every node by brute force over all pairs of different objects.
    fn brute(law: &SoftSphere, periods: [Option<f64>; 3], x: &[Vec3], owner: &[u32]) -> Vec<Vec3> {
        let cells = CellList::new(law.cutoff() + law.offset(), periods).unwrap();
        (0..x.len())
            .map(|i| {
                let mut f = Vec3::zeros();
                for j in 0..x.len() {
                    if owner[j] == owner[i] {
                        continue;
                    }
                    let d = cells.displacement(&x[i], &x[j]);
                    let r = d.norm();
                    if let Evaluation::Value { force, .. } = law.evaluate(r) {
                        f += d * (force / r);
                    }
                }
                f
            })
            .collect()
    }

    /// Small spheres (icosphere level 1, 42 nodes) at random places, some overlapping the
    /// others' cutoff, owners in runs that repeat (object 0 twice), open or periodic.
    #[test]
    fn broad_phase_keeps_every_pair_of_the_brute_force() {
        let (points, _) = icosphere(1);
        let law = SoftSphere::new(0.01, 1.2, 0.25, 0.05).unwrap();
        // A fixed linear congruential sequence in [a, b).
        let mut state = 13u64;
        let mut uniform = |a: f64, b: f64| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            a + (b - a) * ((state >> 11) as f64 / (1u64 << 53) as f64)
        };
        for (case, periods) in [[None; 3], [Some(7.0), None, Some(9.0)], [Some(6.0); 3]]
            .into_iter()
            .enumerate()
        {
            // 40 spheres: more runs than ALL_PAIRS_RUNS in the first cases, so the cell list
            // over runs is used; owners 0, 1, ..., with run 5 again object 0.
            let spheres = if case == 2 { 12 } else { 40 };
            let image = CellList::new(1.0, periods).unwrap();
            let (mut x, mut owner): (Vec<Vec3>, Vec<u32>) = (Vec::new(), Vec::new());
            for s in 0..spheres {
                let o = if s == 5 { 0 } else { s as u32 };
                // Redrawn until no node is within the offset of another object's.
                loop {
                    let c = Vec3::new(uniform(-2.0, 8.0), uniform(-1.0, 4.0), uniform(0.0, 9.0));
                    let radius = uniform(0.3, 0.6);
                    let new: Vec<Vec3> = points.iter().map(|p| c + p * radius).collect();
                    let clear = new.iter().all(|a| {
                        x.iter().zip(&owner).all(|(b, &ob)| {
                            ob == o || image.displacement(a, b).norm() > 1.2 * law.offset()
                        })
                    });
                    if clear {
                        x.extend(new);
                        owner.extend(std::iter::repeat_n(o, points.len()));
                        break;
                    }
                }
            }
            let expect = brute(&law, periods, &x, &owner);
            let mut c = NodeContact::new(law, periods).unwrap();
            let mut f = vec![Vec3::zeros(); x.len()];
            c.add_forces(&x, &owner, &mut f).unwrap();
            let touched = expect.iter().filter(|f| f.norm() > 0.0).count();
            assert!(touched > 0, "case {case}: no pair in range");
            assert!(
                c.candidates().len() < x.len(),
                "case {case}: the broad phase kept every node"
            );
            for i in 0..x.len() {
                assert!(
                    (f[i] - expect[i]).norm() <= 1e-12 * expect[i].norm().max(1e-300),
                    "case {case} node {i}: {:?} vs {:?}",
                    f[i],
                    expect[i]
                );
            }
        }
    }

    #[test]
    fn separated_objects_have_no_candidates() {
        let law = SoftSphere::new(0.01, 1.2, 0.3, 0.0).unwrap();
        let mut c = NodeContact::new(law, [Some(13.0 * 2.43), None, None]).unwrap();
        assert!((c.skin() - SKIN * 0.3).abs() < 1e-15);
        // Gap 0.43 between the spheres' surfaces, and 0.43 across the periodic boundary:
        // beyond the list's reach 0.3 + 0.12.
        let (points, _) = icosphere(3);
        let (mut x, mut owner) = (Vec::new(), Vec::new());
        for o in 0..13u32 {
            for p in &points {
                x.push(p + Vec3::new(2.43 * o as f64, 0.0, 0.0));
                owner.push(o);
            }
        }
        let mut f = vec![Vec3::zeros(); x.len()];
        c.add_forces(&x, &owner, &mut f).unwrap();
        assert!(c.candidates().is_empty(), "{}", c.candidates().len());
        assert!(f.iter().all(|f| *f == Vec3::zeros()));
        // Closer by more than half the skin: the list is rebuilt, and the facing caps become
        // candidates, not the far sides.
        for (k, p) in x.iter_mut().enumerate() {
            p.x -= 0.1 * (k / points.len()) as f64;
        }
        c.add_forces(&x, &owner, &mut f).unwrap();
        assert_eq!(c.builds(), 2);
        let kept = c.candidates().len();
        assert!(kept > 0 && kept < x.len() / 4, "{kept} of {}", x.len());
    }

    /// Forces of a contact that keeps its pair list over many small moves, against a contact
    /// built afresh at every configuration and against the brute force summed by ascending
    /// index: the same bits, with the list rebuilt only now and then.
    #[test]
    fn the_pair_list_gives_the_forces_of_the_positions_alone() {
        let law = SoftSphere::new(0.01, 1.2, 0.3, 0.02).unwrap();
        for periods in [[None; 3], [Some(8.0), None, Some(2.9)]] {
            let (mut x, owner) = two_spheres(0.12);
            // A fixed linear congruential sequence in [−1, 1).
            let mut state = 7u64;
            let mut jitter = || {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                2.0 * ((state >> 11) as f64 / (1u64 << 53) as f64) - 1.0
            };
            let mut kept = NodeContact::new(law, periods).unwrap();
            let steps = 60;
            let mut touched = 0;
            for step in 0..steps {
                // The second sphere drifts toward the first and every node jitters.
                for (i, p) in x.iter_mut().enumerate() {
                    let drift = if owner[i] == 1 { -0.0015 } else { 0.0 };
                    *p += Vec3::new(drift + 0.002 * jitter(), 0.002 * jitter(), 0.002 * jitter());
                }
                let mut f = vec![Vec3::zeros(); x.len()];
                kept.add_forces(&x, &owner, &mut f).unwrap();
                let mut fresh = NodeContact::new(law, periods).unwrap();
                let mut g = vec![Vec3::zeros(); x.len()];
                fresh.add_forces(&x, &owner, &mut g).unwrap();
                assert_eq!(f, g, "step {step}: the kept list differs from a fresh one");
                assert_eq!(f, brute(&law, periods, &x, &owner), "step {step}");
                touched = touched.max(f.iter().filter(|f| f.norm() > 0.0).count());
                assert_eq!(
                    kept.energy(&x, &owner).unwrap(),
                    fresh.energy(&x, &owner).unwrap()
                );
            }
            assert!(touched > 20, "{touched} nodes in contact");
            let builds = kept.builds();
            assert!(
                builds > 1 && builds < steps / 3,
                "{builds} builds in {steps} steps"
            );
        }
    }

    #[test]
    fn a_jump_rebuilds_the_list_and_a_non_finite_node_is_an_error() {
        let law = SoftSphere::new(1.0, 1.0, 0.5, 0.0).unwrap();
        let mut c = NodeContact::new(law, [None; 3]).unwrap();
        let mut x = vec![Vec3::zeros(), Vec3::new(3.0, 0.0, 0.0)];
        let mut f = vec![Vec3::zeros(); 2];
        c.add_forces(&x, &[0, 1], &mut f).unwrap();
        assert_eq!(f, vec![Vec3::zeros(); 2]);
        // Node 1 jumps next to node 0 (a restore, a resume): the list must see it.
        x[1] = Vec3::new(0.25, 0.0, 0.0);
        c.add_forces(&x, &[0, 1], &mut f).unwrap();
        assert!(f[0].x < 0.0 && f[1].x > 0.0, "{f:?}");
        assert_eq!(c.builds(), 2);
        // The same positions under other owners: one object, no contact.
        let mut g = vec![Vec3::zeros(); 2];
        c.add_forces(&x, &[0, 0], &mut g).unwrap();
        assert_eq!(g, vec![Vec3::zeros(); 2]);
        x[0].y = f64::NAN;
        let err = c.add_forces(&x, &[0, 1], &mut g).unwrap_err();
        assert!(matches!(err, ContactError::Neighbors(_)), "{err:?}");
        assert_eq!(g, vec![Vec3::zeros(); 2]);
    }

    #[test]
    fn a_short_period_shrinks_the_skin() {
        let law = SoftSphere::new(1.0, 1.0, 0.5, 0.0).unwrap();
        let skin = NodeContact::new(law, [Some(1.1), None, None])
            .unwrap()
            .skin();
        assert!((skin - 0.05).abs() < 1e-15, "{skin}");
        assert_eq!(
            NodeContact::new(law, [Some(1.0), None, None])
                .unwrap()
                .skin(),
            0.0
        );
        assert!(NodeContact::new(law, [Some(0.9), None, None]).is_err());
    }

    #[test]
    fn periodic_images_touch_across_the_box() {
        let law = SoftSphere::new(1.0, 1.0, 0.5, 0.0).unwrap();
        let mut c = NodeContact::new(law, [Some(10.0), None, None]).unwrap();
        let x = [Vec3::new(0.1, 0.0, 0.0), Vec3::new(9.8, 0.0, 0.0)];
        let mut f = vec![Vec3::zeros(); 2];
        c.add_forces(&x, &[0, 1], &mut f).unwrap();
        // 0.3 apart through the boundary: node 0 pushed to +x, node 1 to −x.
        let push = 1.0 / (0.3f64 * 0.3);
        assert!(
            (f[0].x - push).abs() < 1e-9 && (f[1].x + push).abs() < 1e-9,
            "{f:?}"
        );
    }

    #[test]
    fn coincident_nodes_of_two_objects_are_an_error_and_add_nothing() {
        let law = SoftSphere::new(1.0, 1.0, 0.5, 0.0).unwrap();
        let mut c = NodeContact::new(law, [None; 3]).unwrap();
        let x = [
            Vec3::zeros(),
            Vec3::new(0.2, 0.0, 0.0),
            Vec3::new(0.2, 0.0, 0.0),
        ];
        let mut f = vec![Vec3::zeros(); 3];
        let err = c.add_forces(&x, &[0, 1, 2], &mut f).unwrap_err();
        assert!(
            matches!(
                err,
                ContactError::Penetrated {
                    node: 1,
                    other: 2,
                    ..
                }
            ),
            "{err:?}"
        );
        assert!(f.iter().all(|f| *f == Vec3::zeros()));
        // The same nodes in one object do not interact at all.
        c.add_forces(&x[1..], &[3, 3], &mut f[1..]).unwrap();
        assert!(f.iter().all(|f| *f == Vec3::zeros()));
        let bad = c.add_forces(&x, &[0, 1], &mut f).unwrap_err();
        assert!(matches!(bad, ContactError::LengthMismatch { .. }));
    }
}
