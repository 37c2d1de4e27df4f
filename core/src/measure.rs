//! The object-wide totals of a configuration that several laws read: the total area and the
//! signed volume, summed in a fixed order.

use crate::Vec3;
use crate::mesh::Mesh;
use crate::parallel;

/// The total area S_g = Σ S_T and the signed volume V = Σ A · (B × C) / 6 of the triangles of
/// `mesh` at `positions` (each 0 when not asked for), in the fixed order of
/// [`parallel::sum_pair`]. The engine's four-wide sums over its lane tables give the same bits
/// (`ForceSet::quantities`), and the rest shape uses these, so an object at rest has exactly
/// its rest area and volume.
pub fn area_and_volume(mesh: &Mesh, positions: &[Vec3], area: bool, volume: bool) -> (f64, f64) {
    let tris = mesh.triangles();
    let (s, v) = parallel::sum_pair(tris.len(), |i| {
        let [a, b, c] = tris[i].0;
        let (a, b, c) = (&positions[a], &positions[b], &positions[c]);
        area_volume_terms(a, b, c, area, volume)
    });
    (s, v / 6.0)
}

/// The area S_T = |(B − A) × (C − A)| / 2 and the volume term A · (B × C) of a triangle (each
/// +0 when not asked for).
#[inline(always)]
pub fn area_volume_terms(a: &Vec3, b: &Vec3, c: &Vec3, area: bool, volume: bool) -> (f64, f64) {
    use crate::geometry::{cross, dot, norm};
    let s = if area {
        norm(&cross(&(b - a), &(c - a))) * 0.5
    } else {
        0.0
    };
    let v = if volume { dot(a, &cross(b, c)) } else { 0.0 };
    (s, v)
}
