//! The triangle frames of a chunk of a pass ([`crate::frame`]), four triangles at a time,
//! computed once per chunk of the pass that runs the triangle laws (a triangle pass, or the
//! hinge pass whose first hinges carry the triangles) instead of once per law.
//!
//! When two or more laws of a pass declare frame quantities ([`crate::Triangle::frame`]),
//! the pass computes the union of the declarations, once per chunk, from the chunk's corner
//! positions ([`fill_frames`]), and hands the frames to every law in
//! [`super::LaneChunk::frames`]; a single such law computes its own in registers
//! ([`FrameX4::get`]). The double-area vector is always there; a field that no law of the
//! pass declared holds unspecified values (NaN in debug builds, so a law that reads what it
//! did not declare fails its tests).
//!
//! NOTE: [`FrameX4::compute`] is lane-wise and in the order of the scalar
//! [`crate::frame::TriangleFrame::new`], so a law computed from the frame gives the bits of its scalar law
//! computed from [`crate::frame::TriangleFrame`].

use super::kernels::load_group;
use super::lanes::{self, F4, LANES, V4, group_len};
use crate::frame::{FrameNeeds, THIRD};
#[cfg(test)]
use crate::{Vec3, frame::TriangleFrame};

/// `f64`s per lane group of frames: 17 lane vectors (n: 3, S: 1, m: 9, t: 3, 1/Σt²: 1).
pub const FRAME_LEN: usize = 17 * LANES;

const N: usize = 0;
const S: usize = 3;
const M: usize = 4;
const T: usize = 13;
const SPREAD: usize = 16;

/// The frames of a lane group of four triangles (see [`crate::frame::TriangleFrame`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameX4 {
    /// Double-area vectors.
    pub n: V4,
    /// Areas.
    pub s: F4,
    /// Corner-to-centroid offsets.
    pub m: [V4; 3],
    /// Their lengths.
    pub t: [F4; 3],
    /// Inverse spreads.
    pub inv_spread: F4,
}

impl FrameX4 {
    /// The quantities `needs` asks for (others are left NaN) of the triangles with corners
    /// `x`.
    #[inline(always)]
    pub fn compute(x: &[V4; 3], needs: FrameNeeds) -> FrameX4 {
        let [a, b, c] = *x;
        let nan = F4::splat(f64::NAN);
        let nan3 = V4 {
            x: nan,
            y: nan,
            z: nan,
        };
        let n = (b - a).cross(&(c - a));
        let mut f = FrameX4 {
            n,
            s: nan,
            m: [nan3; 3],
            t: [nan; 3],
            inv_spread: nan,
        };
        if needs.area {
            f.s = n.norm() * 0.5;
        }
        if needs.offsets || needs.lengths || needs.spread {
            let centroid = (a + b + c) * F4::splat(THIRD);
            f.m = [centroid - a, centroid - b, centroid - c];
        }
        if needs.lengths {
            f.t = [f.m[0].norm(), f.m[1].norm(), f.m[2].norm()];
        }
        if needs.spread {
            let sum = f.m[0].norm_squared() + f.m[1].norm_squared() + f.m[2].norm_squared();
            f.inv_spread = 1.0 / sum;
        }
        f
    }

    /// The frames of lane group `g` for a law of a pass: from the chunk's frame buffer when
    /// the pass filled one (`frames` not empty, group `g` at `g − first`), else computed
    /// here from the corners `x` with what `needs` asks for (a pass with a single framed law
    /// keeps its frames in registers). The same values either way.
    #[inline(always)]
    pub fn get(frames: &[f64], first: usize, g: usize, x: &[V4; 3], needs: FrameNeeds) -> FrameX4 {
        if frames.is_empty() {
            FrameX4::compute(x, needs)
        } else {
            FrameX4::load(frames, g - first)
        }
    }

    /// The frames of lane group `g` of a frame buffer ([`fill_frames`]).
    #[inline(always)]
    pub fn load(frames: &[f64], g: usize) -> FrameX4 {
        let f = &frames[g * FRAME_LEN..(g + 1) * FRAME_LEN];
        let v = |i: usize| V4 {
            x: lanes::load(f, i),
            y: lanes::load(f, i + 1),
            z: lanes::load(f, i + 2),
        };
        FrameX4 {
            n: v(N),
            s: lanes::load(f, S),
            m: [v(M), v(M + 3), v(M + 6)],
            t: [
                lanes::load(f, T),
                lanes::load(f, T + 1),
                lanes::load(f, T + 2),
            ],
            inv_spread: lanes::load(f, SPREAD),
        }
    }

    #[inline(always)]
    fn store(&self, out: &mut [f64], needs: FrameNeeds) {
        #[inline(always)]
        fn put(out: &mut [f64], i: usize, v: F4) {
            out[i * LANES..(i + 1) * LANES].copy_from_slice(&v.0);
        }
        #[inline(always)]
        fn put3(out: &mut [f64], i: usize, v: &V4) {
            put(out, i, v.x);
            put(out, i + 1, v.y);
            put(out, i + 2, v.z);
        }
        let out = &mut out[..FRAME_LEN];
        put3(out, N, &self.n);
        let debug = cfg!(debug_assertions);
        if needs.area || debug {
            put(out, S, self.s);
        }
        if needs.offsets || debug {
            for (k, m) in self.m.iter().enumerate() {
                put3(out, M + 3 * k, m);
            }
        }
        if needs.lengths || debug {
            for (k, t) in self.t.iter().enumerate() {
                put(out, T + k, *t);
            }
        }
        if needs.spread || debug {
            put(out, SPREAD, self.inv_spread);
        }
    }
}

/// Length of the frame buffer of `groups` lane groups.
pub const fn frames_len(groups: usize) -> usize {
    groups * FRAME_LEN
}

/// Writes into `out` the frames (what `needs` asks for) of the first
/// `out.len() / `[`FRAME_LEN`] lane groups of triangles whose corner positions `corners`
/// holds in the lane layout ([`super::kernels::gather_corners`]) of elements with
/// `group_corners` corners, the triangle's being the first three (3 for triangles; 4 for the
/// hinges that carry them, [`crate::Mesh::triangles_lead_hinges`]).
pub fn fill_frames(corners: &[f64], group_corners: usize, needs: FrameNeeds, out: &mut [f64]) {
    let needs = needs.union(FrameNeeds::NONE);
    assert!(group_corners >= 3 && out.len().is_multiple_of(FRAME_LEN));
    assert!(out.len() / FRAME_LEN * group_len(group_corners) <= corners.len());
    fill_frames_chunk(corners, group_len(group_corners), needs, out);
}

super::simd::dispatch!(fill_frames_chunk / fill_frames_body<>(
    corners: &[f64],
    stride: usize,
    needs: FrameNeeds,
    out: &mut [f64]
) {
    for (x, f) in corners
        .chunks_exact(stride)
        .zip(out.chunks_exact_mut(FRAME_LEN))
    {
        FrameX4::compute(&load_group::<3>(x), needs).store(f, needs);
    }
});

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_frames_give_the_scalar_bits_and_nan_where_not_asked() {
        let p = [
            Vec3::new(0.1, -0.2, 0.3),
            Vec3::new(1.7, 0.4, -0.9),
            Vec3::new(-3.1, 2.2, 0.01),
            Vec3::new(1e-3, 5.0, -7.5),
            Vec3::new(0.5, 0.5, 0.5),
        ];
        // Four triangles, one of them collapsed (two equal corners).
        let tris = [[0, 1, 2], [1, 3, 4], [2, 4, 0], [3, 3, 1]];
        let corners: Vec<[usize; 3]> = tris.to_vec();
        let table = lanes::index_table(&corners);
        let mut xs = vec![0.0; group_len(3)];
        super::super::kernels::gather_corners::<3>(&table, &p, 0, &mut xs);
        let all = FrameNeeds {
            normal: true,
            area: true,
            offsets: true,
            lengths: true,
            spread: true,
        };
        let mut frames = vec![0.0; FRAME_LEN];
        fill_frames(&xs, 3, all, &mut frames);
        let f = FrameX4::load(&frames, 0);
        for (l, t) in tris.iter().enumerate() {
            let r = TriangleFrame::new(&p[t[0]], &p[t[1]], &p[t[2]]);
            let bits = |v: f64| v.to_bits();
            assert_eq!(f.n.lane(l), r.n);
            assert_eq!(bits(f.s.0[l]), bits(r.s));
            for k in 0..3 {
                assert_eq!(f.m[k].lane(l), r.m[k]);
                assert_eq!(bits(f.t[k].0[l]), bits(r.t[k]));
            }
            assert_eq!(bits(f.inv_spread.0[l]), bits(r.inv_spread));
        }
        // Only the normal: the rest is NaN in a debug build (left alone in a release build).
        fill_frames(&xs, 3, FrameNeeds::NORMAL, &mut frames);
        let f = FrameX4::load(&frames, 0);
        assert_eq!(f.n.lane(0), TriangleFrame::new(&p[0], &p[1], &p[2]).n);
        if cfg!(debug_assertions) {
            assert!(f.s.0[0].is_nan() && f.t[2].0[3].is_nan() && f.m[1].y.0[2].is_nan());
        }
        // Lengths and spread imply the offsets.
        let u = FrameNeeds::NONE.union(FrameNeeds {
            lengths: true,
            ..FrameNeeds::NONE
        });
        assert!(u.offsets && u.normal && !u.area && !u.spread && u.any());
        assert!(!FrameNeeds::NONE.any() && FrameNeeds::NORMAL.any());
    }
}
