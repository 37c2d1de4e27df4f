//! The relaxed geometry a membrane returns to: per-element rest values and object totals.

use crate::Vec3;
use crate::error::MeshError;
use crate::geometry;
use crate::mesh::{Mesh, Surface};

/// Rest lengths, areas, angles and totals of one object, taken once from its rest positions.
#[derive(Debug, Clone)]
pub struct RestShape {
    /// Rest positions of the nodes.
    pub positions: Vec<Vec3>,
    /// L0 per edge, in [`Mesh::edges`] order.
    pub edge_lengths: Vec<f64>,
    /// S0 per triangle.
    pub triangle_areas: Vec<f64>,
    /// θ0 per hinge, in [0, 2π).
    pub hinge_angles: Vec<f64>,
    /// S_g0, the total rest area.
    pub area: f64,
    /// V0, the signed rest volume (positive, since normals point outward); `None` for an open
    /// surface.
    pub volume: Option<f64>,
    /// The node centroid W0.
    pub centroid: Vec3,
}

impl RestShape {
    /// Takes the rest shape of `mesh` at `positions`.
    pub fn new(mesh: &Mesh, positions: &[Vec3]) -> Result<RestShape, MeshError> {
        if positions.len() != mesh.nodes() {
            return Err(MeshError::PositionCount {
                positions: positions.len(),
                nodes: mesh.nodes(),
            });
        }
        let edge_lengths = mesh
            .edges()
            .iter()
            .map(|e| geometry::norm(&(positions[e.a] - positions[e.b])))
            .collect();
        let triangle_areas: Vec<f64> = mesh
            .triangles()
            .iter()
            .map(|t| geometry::area(&positions[t.0[0]], &positions[t.0[1]], &positions[t.0[2]]))
            .collect();
        let hinge_angles = mesh
            .hinges()
            .iter()
            .map(|h| {
                geometry::dihedral_angle(
                    &positions[h.a],
                    &positions[h.b],
                    &positions[h.c],
                    &positions[h.d],
                )
            })
            .collect();
        let closed = mesh.surface() == Surface::Closed;
        let (area, volume) = crate::measure::area_and_volume(mesh, positions, true, closed);
        let volume = closed.then_some(volume);
        let centroid = positions.iter().sum::<Vec3>() / positions.len() as f64;
        Ok(RestShape {
            positions: positions.to_vec(),
            edge_lengths,
            triangle_areas,
            hinge_angles,
            area,
            volume,
            centroid,
        })
    }
}
