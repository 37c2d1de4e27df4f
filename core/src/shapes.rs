//! Mesh generators that only compute (no I/O): the shapes of `MODEL.md` §6 and §7 that tests,
//! benchmarks and scenes share.

use crate::Vec3;
use std::collections::HashMap;

/// Node positions and outward-oriented triangles.
pub type Shape = (Vec<Vec3>, Vec<[usize; 3]>);

/// The tetrahedron of `MODEL.md` §6.2: vertices (0,0,0), (1,0,0), (0,1,0), (0,0,1), triangles
/// oriented outward.
pub fn tetrahedron() -> Shape {
    let p = vec![
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
    ];
    let t = vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    (p, t)
}

/// The equilateral unit triangle of `MODEL.md` §6.1: (0,0,0), (1,0,0), (½, √3/2, 0), normal +z.
pub fn unit_triangle() -> Shape {
    let p = vec![
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.5, 3f64.sqrt() / 2.0, 0.0),
    ];
    (p, vec![[0, 1, 2]])
}

/// A unit sphere meshed by subdividing the icosahedron `level` times and projecting onto the
/// sphere: 10·4^level + 2 nodes (level 3: 642 nodes, 1280 triangles; level 5: 10,242 nodes).
pub fn icosphere(level: u32) -> Shape {
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let mut p: Vec<Vec3> = [
        (-1.0, g, 0.0),
        (1.0, g, 0.0),
        (-1.0, -g, 0.0),
        (1.0, -g, 0.0),
        (0.0, -1.0, g),
        (0.0, 1.0, g),
        (0.0, -1.0, -g),
        (0.0, 1.0, -g),
        (g, 0.0, -1.0),
        (g, 0.0, 1.0),
        (-g, 0.0, -1.0),
        (-g, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut t: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let mut mid: HashMap<(usize, usize), usize> = HashMap::new();
        let mut midpoint = |a: usize, b: usize, p: &mut Vec<Vec3>| -> usize {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                p.push(((p[a] + p[b]) * 0.5).normalize());
                p.len() - 1
            })
        };
        let mut next = Vec::with_capacity(t.len() * 4);
        for &[a, b, c] in &t {
            let ab = midpoint(a, b, &mut p);
            let bc = midpoint(b, c, &mut p);
            let ca = midpoint(c, a, &mut p);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        t = next;
    }
    (p, t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Mesh, Surface, geometry};

    #[test]
    fn icosphere_counts_and_orientation() {
        for (level, nodes) in [(0, 12), (1, 42), (3, 642), (5, 10242)] {
            let (p, t) = icosphere(level);
            assert_eq!(p.len(), nodes);
            assert_eq!(t.len(), 2 * nodes - 4);
            let (_, notices) = Mesh::new(&p, &t, Surface::Closed).unwrap();
            assert!(notices.is_empty(), "level {level} is generated outward");
        }
    }

    #[test]
    fn icosphere_level3_mean_quality_matches_the_paper() {
        let (p, t) = icosphere(3);
        let q: f64 = t
            .iter()
            .map(|t| geometry::quality(&p[t[0]], &p[t[1]], &p[t[2]]))
            .sum::<f64>()
            / t.len() as f64;
        // MODEL §6.3: mean initial Q_T ≈ 0.93.
        assert!((q - 0.93).abs() < 0.03, "mean Q_T = {q}");
    }
}
