//! The force field that spreading fills between two steps (lattice units: force per cell).
//!
//! Stored densely, one $[F_x, F_y, F_z]$ per node, allocated at the first spread; a per-row
//! flag tells the stream kernel which rows carry a force, and the list of touched nodes lets
//! the step clear the field sparsely. The field is "active" as soon as one node was touched,
//! even if its forces cancelled to zero, and the step then takes the forced path.

use super::stream::Dims;

/// Forces spread onto the lattice between two steps (lattice units), stored densely but
/// cleared sparsely.
#[derive(Debug, Clone, Default)]
pub(super) struct ForceField {
    pub(super) data: Vec<[f64; 3]>,
    pub(super) rows: Vec<bool>,
    pub(super) touched: Vec<usize>,
}

impl ForceField {
    pub(super) fn add(&mut self, d: &Dims, idx: usize, f: [f64; 3]) {
        if self.data.is_empty() {
            self.data = vec![[0.0; 3]; d.n()];
            self.rows = vec![false; d.ny * d.nz];
        }
        for a in 0..3 {
            self.data[idx][a] += f[a];
        }
        self.rows[idx / d.nx] = true;
        self.touched.push(idx);
    }

    pub(super) fn clear(&mut self, d: &Dims) {
        for &idx in &self.touched {
            self.data[idx] = [0.0; 3];
            self.rows[idx / d.nx] = false;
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

    /// Copies the field into snapshot buffers: the dense forces and the touched nodes, both
    /// empty when the field is inactive.
    pub(super) fn save(&self, forces: &mut Vec<[f64; 3]>, nodes: &mut Vec<u32>) {
        forces.clear();
        nodes.clear();
        if self.active() {
            forces.extend_from_slice(&self.data);
            // NOTE: node indices fit in u32 (the set-up refuses larger grids).
            nodes.extend(self.touched.iter().map(|&i| i as u32));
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
    /// forces are read: the others are zero in a saved field.
    pub(super) fn restore(&mut self, d: &Dims, forces: &[[f64; 3]], nodes: &[u32]) {
        if !self.data.is_empty() {
            self.clear(d);
        }
        if nodes.is_empty() {
            return;
        }
        if self.data.is_empty() {
            self.data = vec![[0.0; 3]; d.n()];
            self.rows = vec![false; d.ny * d.nz];
        }
        for &i in nodes {
            let idx = i as usize;
            self.data[idx] = forces[idx];
            self.rows[idx / d.nx] = true;
            self.touched.push(idx);
        }
    }
}
