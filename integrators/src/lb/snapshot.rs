//! State snapshots of [`LbFluid`]: its dynamic state as the plain data of core's
//! [`FluidSnapshot`], for `Fluid::save_state` and `Fluid::restore_state`.
//!
//! What a run changes and a step reads: the step count (it selects the AA parity, so it and the
//! populations travel together), the populations in the storage precision and memory order,
//! the pending force field (input of the next step), the last step's force field (it enters
//! the velocity $u = (\sum_q f_q c_q + F/2)/\rho$ that outputs and interpolation read), the
//! boundary momenta of the last step and the body force density. Everything else is fixed by
//! the parameters, so a snapshot restores only into a fluid of the same grid, precision and
//! boundaries; a mismatch is refused before anything is changed.

use oif_core::Vec3;
use oif_core::fluid::{FluidSnapshot, SnapshotError};

use super::force_field::ForceField;
use super::lattice::Q;
use super::real::Real;
use super::solver::LbFluid;

impl<T: Real> LbFluid<T> {
    /// [`Fluid::save_state`](oif_core::fluid::Fluid::save_state).
    pub(super) fn save_snapshot(&self, into: &mut FluidSnapshot) {
        into.steps = self.steps;
        T::snapshot_buffer(&mut into.populations).clone_from(&self.pops);
        self.pending
            .save(&mut into.pending_forces, &mut into.pending_nodes);
        self.last.save(&mut into.last_forces, &mut into.last_nodes);
        into.boundary_momentum.clone_from(&self.boundary_momentum);
        let b = self.params.body_force_density;
        into.body_force_density = [b[0], b[1], b[2]];
    }

    /// [`Fluid::restore_state`](oif_core::fluid::Fluid::restore_state).
    pub(super) fn restore_snapshot(&mut self, from: &FluidSnapshot) -> Result<(), SnapshotError> {
        self.check_snapshot(from)?;
        let pops = T::snapshot_slice(&from.populations).expect("checked above");
        self.pops.copy_from_slice(pops);
        self.steps = from.steps;
        self.pending
            .restore(&self.dims, &from.pending_forces, &from.pending_nodes);
        self.last
            .restore(&self.dims, &from.last_forces, &from.last_nodes);
        self.boundary_momentum
            .copy_from_slice(&from.boundary_momentum);
        let b = from.body_force_density;
        self.set_body_force_density(Vec3::new(b[0], b[1], b[2]));
        Ok(())
    }

    /// Checks that `from` was saved from a fluid of this grid, precision and boundaries.
    fn check_snapshot(&self, from: &FluidSnapshot) -> Result<(), SnapshotError> {
        let n = self.dims.n();
        let mismatch = |what: String| Err(SnapshotError { what });
        match T::snapshot_slice(&from.populations) {
            None => {
                return mismatch(format!(
                    "populations stored as {}, this fluid stores {}",
                    from.populations.precision(),
                    T::NAME
                ));
            }
            Some(p) if p.len() != self.pops.len() => {
                return mismatch(format!(
                    "{} populations, this grid has {} ({} nodes x {Q})",
                    p.len(),
                    self.pops.len(),
                    n
                ));
            }
            Some(_) => {}
        }
        if from.boundary_momentum.len() != self.boundary_momentum.len() {
            return mismatch(format!(
                "{} boundaries, this fluid has {}",
                from.boundary_momentum.len(),
                self.boundary_momentum.len()
            ));
        }
        for (name, forces, nodes) in [
            ("pending", &from.pending_forces, &from.pending_nodes),
            ("last", &from.last_forces, &from.last_nodes),
        ] {
            ForceField::check(forces, nodes, n)
                .or_else(|why| mismatch(format!("{name} forces: {why}")))?;
        }
        if !from.body_force_density.iter().all(|f| f.is_finite()) {
            return mismatch(format!(
                "the body force density {:?} is not finite",
                from.body_force_density
            ));
        }
        Ok(())
    }
}
