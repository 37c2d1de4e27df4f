//! Pieces every law shares: parameter checks, the lane-kernel test helpers, and the
//! numerically careful functions of the energies.

use oif_core::Vec3;
#[cfg(test)]
use oif_core::engine::kernels::{self, LaneKernel};
#[cfg(test)]
use oif_core::engine::lanes::{self, LANES};

pub(crate) use oif_core::modulus::non_negative;

/// A perturbed level-3 icosphere (642 nodes) with a few nearly degenerate spots, for the
/// lane-kernel tests.
#[cfg(test)]
pub(crate) fn test_body() -> (oif_core::Mesh, oif_core::RestShape, Vec<Vec3>, Vec<Vec3>) {
    use oif_core::{Mesh, RestShape, Surface, shapes};
    let (p0, t) = shapes::icosphere(3);
    let (mesh, _) = Mesh::new(&p0, &t, Surface::Closed).unwrap();
    let rest = RestShape::new(&mesh, &p0).unwrap();
    let mut x: Vec<Vec3> = p0
        .iter()
        .enumerate()
        .map(|(i, p)| p * (1.0 + 0.05 * ((i * 7919) % 13) as f64 / 13.0))
        .collect();
    x[5] *= 0.2; // folds its hinges far from rest
    x[17] = x[18]; // coincident nodes: zero-area triangles, zero-length edge
    let v = (0..x.len())
        .map(|i| Vec3::new((i % 7) as f64 - 3.0, (i % 5) as f64 - 2.0, (i % 3) as f64))
        .collect();
    (mesh, rest, x, v)
}

/// Checks that a lane kernel gives, for every element of a slice of `n`, exactly the bits of
/// its scalar reference.
#[cfg(test)]
pub(crate) fn assert_lanes_match<const K: usize, L: LaneKernel<K>>(
    n: usize,
    table: &[[[u32; LANES]; K]],
    x: &[Vec3],
    kernel: &L,
    scalar: impl Fn(usize) -> [Vec3; K],
) {
    let mut out = vec![0.0; lanes::buffer_len::<K>(n)];
    kernels::fill_lanes::<K, L>(&mut out, n, table, x, kernel);
    for i in 0..n {
        let want = scalar(i);
        for (k, w) in want.iter().enumerate() {
            let o = lanes::lane_offset::<K>(i * K + k);
            let g = Vec3::new(out[o], out[o + lanes::LANES], out[o + 2 * lanes::LANES]);
            assert!(
                (0..3).all(|c| g[c].to_bits() == w[c].to_bits()),
                "element {i} corner {k}: lanes {g:?} vs scalar {w:?}"
            );
        }
    }
}

/// The context of a body at `x` with velocities `v` and every object quantity, for the
/// scalar laws in the lane-kernel tests.
#[cfg(test)]
pub(crate) fn with_context<T>(
    mesh: &oif_core::Mesh,
    rest: &oif_core::RestShape,
    x: &[Vec3],
    v: &[Vec3],
    f: impl FnOnce(&oif_core::ForceContext<'_>) -> T,
) -> T {
    let all = oif_core::Needs {
        area: true,
        volume: true,
        centroid: true,
        velocities: true,
    };
    let q = oif_core::ObjectQuantities::compute(mesh, x, all);
    f(&oif_core::ForceContext {
        mesh,
        rest,
        positions: x,
        velocities: v,
        object: &q,
    })
}

/// The triangle frames ([`oif_core::engine::frame`]) of every lane group of `table`, for a lane
/// kernel run over the whole table (its `first` group 0).
#[cfg(test)]
pub(crate) fn test_frames(
    table: &[[[u32; LANES]; 3]],
    x: &[Vec3],
    needs: oif_core::FrameNeeds,
) -> Vec<f64> {
    let mut corners = vec![0.0; table.len() * lanes::group_len(3)];
    kernels::gather_corners::<3>(table, x, 0, &mut corners);
    let mut frames = vec![0.0; oif_core::engine::frame::frames_len(table.len())];
    oif_core::engine::frame::fill_frames(&corners, 3, needs, &mut frames);
    frames
}

/// The frame quantities of both proportional area laws: the area and the inverse spread.
pub(crate) const PROPORTIONAL_FRAME: oif_core::FrameNeeds = oif_core::FrameNeeds {
    area: true,
    spread: true,
    ..oif_core::FrameNeeds::NORMAL
};

/// u − ln(1 + u), accurate also for small |u| (where the difference cancels).
pub(crate) fn x_minus_ln1p(u: f64) -> f64 {
    if u.abs() < 0.05 {
        // Σ_{n≥2} (−1)^n uⁿ / n, to below 1e-17 relative for |u| < 0.05.
        let mut term = u * u;
        let mut sum = 0.0;
        for n in 2..=14 {
            sum += term / n as f64;
            term *= -u;
        }
        sum
    } else {
        u - u.ln_1p()
    }
}

/// φ(τ) = τ + τ²/2 − ln(1 + τ), the shape of the local area energies (`MODEL.md` §2).
pub(crate) fn phi(tau: f64) -> f64 {
    0.5 * tau * tau + x_minus_ln1p(tau)
}

/// Corners of triangle `t` of `tris` at `positions`.
#[inline(always)]
pub(crate) fn corners(tri: &oif_core::Tri, positions: &[Vec3]) -> [Vec3; 3] {
    let [a, b, c] = tri.0;
    [positions[a], positions[b], positions[c]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn x_minus_ln1p_is_continuous_across_the_series_switch() {
        for u in [
            0.049_999_999f64,
            0.05,
            0.050_000_001,
            -0.049_999_999,
            -0.05,
            1e-8,
            -1e-8,
        ] {
            let exact: f64 = u - u.ln_1p();
            assert_relative_eq!(x_minus_ln1p(u), exact, max_relative = 1e-7);
        }
        // Against the series itself where the direct form loses digits.
        let u: f64 = 1e-5;
        assert_relative_eq!(
            x_minus_ln1p(u),
            u * u / 2.0 - u.powi(3) / 3.0 + u.powi(4) / 4.0,
            max_relative = 1e-15
        );
    }

    #[test]
    fn phi_matches_its_definition() {
        for tau in [-0.5, -0.1, 0.1, 0.5, 1.0, 3.0] {
            let direct: f64 = tau + tau * tau / 2.0 - (1.0f64 + tau).ln();
            assert_relative_eq!(phi(tau), direct, max_relative = 1e-12);
        }
    }
}
