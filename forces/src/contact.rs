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
//! The pairs closer than r_c + δ come from a [`CellList`] rebuilt at every evaluation, so the
//! cost is O(N) in the number of nodes, with no allocation once the buffers have grown. Each
//! node sums the pushes of its own neighbours in the cell list's fixed order; nodes are
//! processed in fixed chunks, in parallel when there are enough of them: the forces have the same
//! bits for any number of threads. Each pair is evaluated from both ends with the displacement
//! negated, so F_ij = −F_ji exactly and the total force vanishes to the round-off of the sums.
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

use crate::repulsion::{Evaluation, SoftSphere};
use oif_core::Vec3;
use oif_core::interaction::{
    Interaction, InteractionBuild, InteractionError, InteractionFactory, InteractionNodes,
    InteractionSpec, parse_spec,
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
        parse: parse_spec::<SoftSphereContact>,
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
    fn build(&self, ctx: &InteractionBuild) -> Result<Box<dyn Interaction>, InteractionError> {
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

/// The soft-sphere contact between nodes of different objects (see the module documentation).
#[derive(Debug, Clone)]
pub struct NodeContact {
    law: SoftSphere,
    cells: CellList,
}

impl NodeContact {
    /// The contact of `law` with `periods[axis]` the period of a periodic axis (`None` open).
    pub fn new(law: SoftSphere, periods: [Option<f64>; 3]) -> Result<Self, ContactError> {
        Ok(NodeContact {
            law,
            cells: CellList::new(law.cutoff() + law.offset(), periods)?,
        })
    }

    /// The law.
    pub fn law(&self) -> &SoftSphere {
        &self.law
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

    /// The force on node `i` and, with `upper`, the energy of its pairs with higher-indexed
    /// nodes (so that each pair's energy counts once).
    fn node(
        &self,
        positions: &[Vec3],
        owner: &[u32],
        i: usize,
    ) -> Result<(Vec3, f64), ContactError> {
        let mut f = Vec3::zeros();
        let mut e = 0.0;
        let mut err = None;
        self.cells.for_each_neighbor(positions, i, |j, d, r2| {
            if owner[j] == owner[i] || err.is_some() {
                return;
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
                    err = Some(ContactError::Penetrated {
                        node: i,
                        other: j,
                        distance: r,
                        offset: self.law.offset(),
                    })
                }
                Evaluation::Overflow => {
                    err = Some(ContactError::Overflow {
                        node: i,
                        other: j,
                        distance: r,
                    })
                }
            }
        });
        match err {
            Some(e) => Err(e),
            None => Ok((f, e)),
        }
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
        self.cells.rebuild(positions)?;
        // Two passes keep "no force on an error": the first finds the lowest failing node.
        let this = &*self;
        let first_error = |(c, chunk): (usize, &mut [Vec3])| -> Option<ContactError> {
            for k in 0..chunk.len() {
                if let Err(e) = this.node(positions, owner, c * CHUNK + k) {
                    return Some(e);
                }
            }
            None
        };
        let add = |(c, chunk): (usize, &mut [Vec3])| {
            for (k, f) in chunk.iter_mut().enumerate() {
                if let Ok((df, _)) = this.node(positions, owner, c * CHUNK + k) {
                    *f += df;
                }
            }
        };
        let error = if worth_parallel(positions.len()) {
            let err = forces
                .par_chunks_mut(CHUNK)
                .enumerate()
                .filter_map(first_error)
                .min_by_key(ContactError::node);
            if err.is_none() {
                forces.par_chunks_mut(CHUNK).enumerate().for_each(add);
            }
            err
        } else {
            let err = forces
                .chunks_mut(CHUNK)
                .enumerate()
                .filter_map(first_error)
                .min_by_key(ContactError::node);
            if err.is_none() {
                forces.chunks_mut(CHUNK).enumerate().for_each(add);
            }
            err
        };
        match error {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The total energy Σ_pairs V(r) over pairs of nodes of different objects, summed in node
    /// order. It bins the nodes into a cell list of its own (an allocation: observers call it,
    /// not the step).
    pub fn energy(&self, positions: &[Vec3], owner: &[u32]) -> Result<f64, ContactError> {
        Self::check(positions.len(), owner.len(), positions.len())?;
        let mut this = self.clone();
        this.cells.rebuild(positions)?;
        let mut e = 0.0;
        for i in 0..positions.len() {
            e += this.node(positions, owner, i)?.1;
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
        let law = SoftSphere::new(0.01, 1.2, 0.3, 0.0).unwrap();
        // 16 spheres in a row, 10272 nodes: enough for the parallel path.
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
