//! `load`: a constant external force on a chosen set of an object's nodes, the total split
//! equally over the set.
//!
//! ```text
//! F_i = F / |S|                               for every node i in S, 0 elsewhere
//! E   = −(F / |S|) · Σ_{i∈S} (x_i − x_i,rest) (so F_i = −∂E/∂x_i exactly)
//! ```
//!
//! `F = (Fx, Fy, Fz)` is the total force on the set (mass · length / time², scene units: pN
//! for a scene in µm, µs and pg is 10⁻³). It is the load of an optical-tweezers experiment
//! (Mills et al., Mech. Chem. Biosyst. 1 (2004) 169: a bead glued to each end of a red cell),
//! as HemoCell's and Mirheo's stretching set-ups apply it, on the 5 % of nodes with the largest
//! and the smallest coordinate along the pulling axis. The scene's `loads` section chooses the
//! set ([`select`]); the law itself takes any set of node indices. Not registered by name: it
//! needs its nodes, which only the scene's `loads` section chooses.
//!
//! ```
//! use oif_core::{shapes, Mesh, RestShape, Surface, Vec3, ObjectQuantities, ForceContext, Modulus, Needs};
//! use oif_forces::load::{Load, select};
//! let (p0, t) = shapes::icosphere(2);
//! let (mesh, _) = Mesh::new(&p0, &t, Surface::Closed).unwrap();
//! let rest = RestShape::new(&mesh, &p0).unwrap();
//! // 5 % of 162 nodes, rounded: 8 nodes with the largest x
//! let nodes = select(&rest.positions, 0, 0.05, true).unwrap();
//! assert_eq!(nodes.len(), 8);
//! let mut law = Load::new(nodes, Vec3::new(4.0, 0.0, 0.0)).unwrap();
//! let v = vec![Vec3::zeros(); p0.len()];
//! let q = ObjectQuantities::compute(&mesh, &p0, Needs::NONE);
//! let ctx = ForceContext { mesh: &mesh, rest: &rest, positions: &p0, velocities: &v, object: &q };
//! let mut f = vec![Vec3::zeros(); p0.len()];
//! law.add_forces(&ctx, &mut f).unwrap();
//! let total: Vec3 = f.iter().sum();
//! assert!((total - Vec3::new(4.0, 0.0, 0.0)).norm() < 1e-12);
//! ```

use oif_core::{ForceContext, Modulus, ModulusError, Vec3};

const NAME: &str = "load";

/// The indices of the `fraction` of `positions` (at least one node) with the largest (`largest`)
/// or the smallest coordinate `axis` (0, 1, 2), in ascending index order; ties at the boundary
/// are broken by the lower index. `round(fraction · N)` nodes, at least 1. An error for a
/// fraction outside (0, 0.5] or a non-finite coordinate.
pub fn select(
    positions: &[Vec3],
    axis: usize,
    fraction: f64,
    largest: bool,
) -> Result<Vec<usize>, String> {
    if !(fraction > 0.0 && fraction <= 0.5) {
        return Err(format!(
            "the fraction of nodes must be in (0, 0.5], found {fraction}; hint: 0.05 takes the 5 % of nodes nearest one end"
        ));
    }
    if let Some(i) = positions.iter().position(|p| !p[axis].is_finite()) {
        return Err(format!("node {i} has a non-finite coordinate"));
    }
    let n = ((fraction * positions.len() as f64).round() as usize).clamp(1, positions.len());
    let mut order: Vec<usize> = (0..positions.len()).collect();
    order.sort_by(|&a, &b| {
        let (x, y) = (positions[a][axis], positions[b][axis]);
        let by = if largest {
            y.total_cmp(&x)
        } else {
            x.total_cmp(&y)
        };
        by.then(a.cmp(&b))
    });
    let mut nodes = order[..n].to_vec();
    nodes.sort_unstable();
    Ok(nodes)
}

/// The built `load` of one object: `total` split over `nodes`.
#[derive(Debug, Clone, PartialEq)]
pub struct Load {
    nodes: Vec<usize>,
    per_node: Vec3,
}

impl Load {
    /// The load of `total` on `nodes` (not empty, ascending, no repeats; finite total).
    pub fn new(nodes: Vec<usize>, total: Vec3) -> Result<Load, ModulusError> {
        if nodes.is_empty() {
            return Err(ModulusError::Parameter {
                modulus: NAME,
                parameter: "nodes",
                value: 0.0,
                expected: "at least one node; hint: a larger fraction",
            });
        }
        for (parameter, value) in [
            ("total.0 (Fx)", total.x),
            ("total.1 (Fy)", total.y),
            ("total.2 (Fz)", total.z),
        ] {
            if !value.is_finite() {
                return Err(ModulusError::Parameter {
                    modulus: NAME,
                    parameter,
                    value,
                    expected: "must be finite; hint: the total force on the set, scene units",
                });
            }
        }
        debug_assert!(
            nodes.windows(2).all(|w| w[0] < w[1]),
            "ascending, no repeats"
        );
        let per_node = total / nodes.len() as f64;
        Ok(Load { nodes, per_node })
    }

    /// The nodes it acts on.
    pub fn nodes(&self) -> &[usize] {
        &self.nodes
    }

    /// The force on each of them.
    pub fn per_node(&self) -> Vec3 {
        self.per_node
    }
}

impl Modulus for Load {
    /// A constant force: minus the gradient of its energy, no stiffness.
    fn conservative(&self) -> bool {
        true
    }

    fn name(&self) -> &'static str {
        NAME
    }

    fn add_forces(
        &mut self,
        ctx: &ForceContext<'_>,
        forces: &mut [Vec3],
    ) -> Result<(), ModulusError> {
        // NOTE: the nodes were chosen among the object's own (`select` on its rest shape)
        debug_assert!(self.nodes.last().is_none_or(|&i| i < ctx.positions.len()));
        for &i in &self.nodes {
            forces[i] += self.per_node;
        }
        Ok(())
    }

    fn energy(&self, ctx: &ForceContext<'_>) -> f64 {
        let (x, x0) = (ctx.positions, &ctx.rest.positions);
        -self
            .nodes
            .iter()
            .map(|&i| self.per_node.dot(&(x[i] - x0[i])))
            .sum::<f64>()
    }

    /// `total` (3 values: Fx, Fy, Fz), split over the nodes as when built.
    fn set_parameter(&mut self, name: &str, value: &[f64]) -> Result<bool, ModulusError> {
        if name != "total" {
            return Ok(false);
        }
        match *value {
            [x, y, z] => {
                // NOTE: validated on a copy, so that a refused value leaves the law as it was
                *self = Load::new(self.nodes.clone(), Vec3::new(x, y, z))?;
                Ok(true)
            }
            _ => Err(ModulusError::Parameter {
                modulus: NAME,
                parameter: "total",
                value: value.len() as f64,
                expected: "three components (Fx, Fy, Fz)",
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::{test_body, with_context};

    #[test]
    fn the_selection_takes_the_extreme_nodes_and_refuses_bad_fractions() {
        let x: Vec<Vec3> = (0..20).map(|i| Vec3::new(i as f64, 0.0, 0.0)).collect();
        assert_eq!(select(&x, 0, 0.1, true).unwrap(), vec![18, 19]);
        assert_eq!(select(&x, 0, 0.1, false).unwrap(), vec![0, 1]);
        // at least one node; ties by index
        assert_eq!(select(&x, 1, 0.01, true).unwrap(), vec![0]);
        assert_eq!(select(&x, 0, 0.5, true).unwrap().len(), 10);
        for bad in [0.0, -0.1, 0.51, f64::NAN] {
            assert!(select(&x, 0, bad, true).is_err(), "{bad}");
        }
        let mut y = x.clone();
        y[3].x = f64::NAN;
        assert!(select(&y, 0, 0.1, true).unwrap_err().contains("node 3"));
    }

    #[test]
    fn forces_sum_to_the_total_on_the_set_and_are_minus_the_energy_gradient() {
        let (mesh, rest, x, v) = test_body();
        let nodes = select(&rest.positions, 2, 0.05, true).unwrap();
        let total = Vec3::new(0.5, -1.0, 3.0);
        let mut law = Load::new(nodes.clone(), total).unwrap();
        let mut f = vec![Vec3::zeros(); x.len()];
        with_context(&mesh, &rest, &x, &v, |ctx| {
            law.add_forces(ctx, &mut f).unwrap()
        });
        let sum: Vec3 = f.iter().sum();
        assert!((sum - total).norm() < 1e-12);
        for (i, g) in f.iter().enumerate() {
            assert_eq!(*g != Vec3::zeros(), nodes.contains(&i), "node {i}");
        }
        let h = 1e-4;
        let energy = |y: &[Vec3]| with_context(&mesh, &rest, y, &v, |ctx| law.energy(ctx));
        for &i in [nodes[0], 0, x.len() - 1].iter() {
            for c in 0..3 {
                let (mut up, mut down) = (x.clone(), x.clone());
                up[i][c] += h;
                down[i][c] -= h;
                let g = -(energy(&up) - energy(&down)) / (2.0 * h);
                assert!((g - f[i][c]).abs() < 1e-8, "node {i} component {c}");
            }
        }
        assert!(Load::new(Vec::new(), total).is_err());
        assert!(Load::new(vec![0], Vec3::new(f64::NAN, 0.0, 0.0)).is_err());
    }
}
