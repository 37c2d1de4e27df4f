//! The particle store: structure of arrays, one entry per membrane node.

use crate::Vec3;

/// All particles of a simulation, stored as structure of arrays so that hot loops stream
/// through contiguous slices.
#[derive(Debug, Clone, Default)]
pub struct Particles {
    /// Positions (scene length unit).
    pub positions: Vec<Vec3>,
    /// Velocities (length / time).
    pub velocities: Vec<Vec3>,
    /// Forces accumulated during the current step (mass · length / time²).
    pub forces: Vec<Vec3>,
    /// Masses (scene mass unit).
    pub masses: Vec<f64>,
    /// Pinned particles never move.
    pub pinned: Vec<bool>,
}

impl Particles {
    /// An empty store.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the store holds no particle.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Appends particles at `positions`, at rest, with the given mass; returns the index range
    /// they occupy.
    pub fn extend(&mut self, positions: &[Vec3], mass: f64) -> std::ops::Range<usize> {
        let start = self.len();
        self.positions.extend_from_slice(positions);
        self.velocities
            .resize(start + positions.len(), Vec3::zeros());
        self.forces.resize(start + positions.len(), Vec3::zeros());
        self.masses.resize(start + positions.len(), mass);
        self.pinned.resize(start + positions.len(), false);
        start..self.len()
    }

    /// Sets every force to zero (step 1 of the step).
    pub fn zero_forces(&mut self) {
        self.forces.fill(Vec3::zeros());
    }
}
