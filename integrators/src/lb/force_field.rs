//! The force field that spreading fills between two steps (lattice units: force per cell).
//!
//! Stored densely, one $[F_x, F_y, F_z]$ per node, allocated at the first spread; a per-row
//! flag tells the stream kernel which rows carry a force, and the list of those rows (each
//! once) lets the step clear the field row by row: the nodes outside them are zero. Touching
//! a node costs the test of its row's flag, a byte among a few hundred that stays in the
//! first-level cache (a flag per node, tried first, cost a fifth of the spread of
//! `suspension/channel`). The field is "active" as soon as one node was touched, even if its
//! forces cancelled to zero, and the step then takes the forced path.
//!
//! Spreading adds through `Slab`s, disjoint ranges of whole rows, so that the slabs of one
//! field can be filled in parallel (`exchange`).

use rayon::prelude::*;

use super::stream::Dims;

/// Forces spread onto the lattice between two steps (lattice units), stored densely but
/// cleared sparsely.
#[derive(Debug, Clone, Default)]
pub(super) struct ForceField {
    pub(super) data: Vec<[f64; 3]>,
    pub(super) rows: Vec<bool>,
    /// The rows whose flag is set, each once.
    pub(super) touched: Vec<usize>,
    /// Nodes per row.
    nx: usize,
}

/// The part of a [`ForceField`] that covers the rows `first_row..` (whole rows, so the nodes
/// `first_row * nx..`): what one worker of a parallel spread adds into.
pub(super) struct Slab<'a> {
    data: &'a mut [[f64; 3]],
    rows: &'a mut [bool],
    first_node: usize,
    first_row: usize,
}

impl Slab<'_> {
    /// Adds `f` to node `node` of row `row` (both global indices, inside the slab); returns
    /// whether the row was touched for the first time since the field was cleared, in which
    /// case the caller lists it.
    #[inline]
    pub(super) fn add(&mut self, node: usize, row: usize, f: [f64; 3]) -> bool {
        let local = node - self.first_node;
        let d = &mut self.data[local];
        for a in 0..3 {
            d[a] += f[a];
        }
        self.mark(row)
    }

    /// Sets node `node` of row `row` (global indices, inside the slab) to `f`, a sum of its
    /// value and parts added elsewhere; returns, as [`Slab::add`] does, whether the row was
    /// touched for the first time since the field was cleared.
    #[inline]
    pub(super) fn set(&mut self, node: usize, row: usize, f: [f64; 3]) -> bool {
        let local = node - self.first_node;
        self.data[local] = f;
        self.mark(row)
    }

    /// Flags row `row` (global) touched; returns whether it was not yet.
    #[inline(always)]
    fn mark(&mut self, row: usize) -> bool {
        let r = &mut self.rows[row - self.first_row];
        !std::mem::replace(r, true)
    }
}

impl ForceField {
    /// Allocates the dense field for the grid `d` if it is not yet.
    pub(super) fn ensure(&mut self, d: &Dims) {
        if self.data.is_empty() {
            self.data = vec![[0.0; 3]; d.n()];
            self.rows = vec![false; d.ny * d.nz];
            self.nx = d.nx;
        }
    }

    /// The whole field as one slab (allocated by [`ForceField::ensure`]).
    pub(super) fn whole(&mut self) -> Slab<'_> {
        Slab {
            data: &mut self.data,
            rows: &mut self.rows,
            first_node: 0,
            first_row: 0,
        }
    }

    /// The field cut into slabs of `rows_per_slab` rows of `nx` nodes (the last one shorter),
    /// in order, for parallel filling; and the list of touched rows, which the caller extends.
    pub(super) fn slabs(
        &mut self,
        nx: usize,
        rows_per_slab: usize,
    ) -> (
        impl IndexedParallelIterator<Item = Slab<'_>>,
        &mut Vec<usize>,
    ) {
        let nodes = rows_per_slab * nx;
        let slabs = self
            .data
            .par_chunks_mut(nodes)
            .zip(self.rows.par_chunks_mut(rows_per_slab))
            .enumerate()
            .map(move |(b, (data, rows))| Slab {
                data,
                rows,
                first_node: b * nodes,
                first_row: b * rows_per_slab,
            });
        (slabs, &mut self.touched)
    }

    pub(super) fn clear(&mut self, d: &Dims) {
        for &row in &self.touched {
            self.data[row * d.nx..(row + 1) * d.nx].fill([0.0; 3]);
            self.rows[row] = false;
        }
        self.touched.clear();
    }

    pub(super) fn active(&self) -> bool {
        !self.touched.is_empty()
    }

    pub(super) fn at(&self, idx: usize) -> [f64; 3] {
        if self.active() {
            self.data[idx]
        } else {
            [0.0; 3]
        }
    }

    /// Copies the field into snapshot buffers: the dense forces and the nodes of the touched
    /// rows in ascending order (the others are zero), both empty when the field is inactive.
    pub(super) fn save(&self, forces: &mut Vec<[f64; 3]>, nodes: &mut Vec<u32>) {
        forces.clear();
        nodes.clear();
        if self.active() {
            forces.extend_from_slice(&self.data);
            let mut rows = self.touched.clone();
            rows.sort_unstable();
            let nx = self.nx;
            // NOTE: node indices fit in u32 (the set-up refuses larger grids).
            nodes.extend(
                rows.iter()
                    .flat_map(|&r| (r * nx..(r + 1) * nx).map(|i| i as u32)),
            );
        }
    }

    /// Whether `forces` and `nodes` describe a field of `n` nodes.
    pub(super) fn check(forces: &[[f64; 3]], nodes: &[u32], n: usize) -> Result<(), String> {
        if forces.is_empty() != nodes.is_empty() || !(forces.is_empty() || forces.len() == n) {
            return Err(format!(
                "{} entries for {} nodes; expected none or {n} entries with at least one node",
                forces.len(),
                nodes.len()
            ));
        }
        match nodes.iter().find(|&&i| i as usize >= n) {
            Some(i) => Err(format!("node {i} outside the grid of {n} nodes")),
            None => Ok(()),
        }
    }

    /// Makes the field the one `save` described (checked by `check`). Only the listed nodes'
    /// forces are read: the others are zero in a saved field (which lists the nodes of its
    /// touched rows; earlier saves listed the touched nodes, and read the same).
    pub(super) fn restore(&mut self, d: &Dims, forces: &[[f64; 3]], nodes: &[u32]) {
        if !self.data.is_empty() {
            self.clear(d);
        }
        if nodes.is_empty() {
            return;
        }
        self.ensure(d);
        for &i in nodes {
            let idx = i as usize;
            self.data[idx] = forces[idx];
            // NOTE: a row is listed once however many of its nodes are (older saves listed a
            // node once per part)
            let row = idx / d.nx;
            if !std::mem::replace(&mut self.rows[row], true) {
                self.touched.push(row);
            }
        }
    }
}
