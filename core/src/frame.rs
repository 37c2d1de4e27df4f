//! The triangle frame: per-triangle quantities that several triangle laws read, computed
//! once per chunk of the pass that runs them (a triangle pass, or the hinge pass whose first
//! hinges carry the triangles) instead of once per law.
//!
//! For triangle ABC with centroid T the frame holds
//!
//! ```text
//! n = (B − A) × (C − A)              double-area vector (outward for outward meshes)
//! S = |n| / 2                        area                         [FrameNeeds::area]
//! m_X = T − X,  X ∈ {A, B, C}        corner-to-centroid offsets   [FrameNeeds::offsets]
//! t_X = |m_X|                        their lengths                [FrameNeeds::lengths]
//! 1 / (t_A² + t_B² + t_C²)           the inverse spread           [FrameNeeds::spread]
//! ```
//!
//! A law of a triangle pass declares what it reads ([`crate::Modulus::triangle_frame`]); when
//! two or more laws of a pass do, the pass computes the union of the declarations, once per
//! chunk, from the chunk's corner positions ([`fill_frames`]), and hands the frames to every
//! law in [`crate::LaneChunk::frames`]; a single such law computes its own in registers
//! ([`FrameX4::get`]). The double-area vector is always there; a field that no law
//! of the pass declared holds unspecified values (NaN in debug builds, so a law that reads
//! what it did not declare fails its tests).
//!
//! NOTE: [`FrameX4::compute`] is lane-wise and in the order of the scalar
//! [`TriangleFrame::new`], so a law computed from the frame gives the bits of a scalar
//! reference computed from [`TriangleFrame`].

use crate::Vec3;
use crate::lanes::{self, F4, LANES, V4, group_len};
use crate::parallel::load_group;

/// ⅓, so that a centroid costs a multiplication rather than a division.
const THIRD: f64 = 1.0 / 3.0;

/// Which frame quantities a triangle law reads.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FrameNeeds {
    /// The double-area vector n (computed whenever a frame is).
    pub normal: bool,
    /// The area S (one square root).
    pub area: bool,
    /// The corner-to-centroid offsets m_X.
    pub offsets: bool,
    /// The offsets' lengths t_X (three square roots; implies `offsets`).
    pub lengths: bool,
    /// 1 / Σ t_X² (one division; implies `offsets`).
    pub spread: bool,
}

impl FrameNeeds {
    /// No frame at all.
    pub const NONE: FrameNeeds = FrameNeeds {
        normal: false,
        area: false,
        offsets: false,
        lengths: false,
        spread: false,
    };
    /// Only the double-area vector.
    pub const NORMAL: FrameNeeds = FrameNeeds {
        normal: true,
        area: false,
        offsets: false,
        lengths: false,
        spread: false,
    };

    /// Both sets, with what they imply (the offsets for lengths and spread; the normal for
    /// anything).
    pub fn union(self, o: FrameNeeds) -> FrameNeeds {
        let lengths = self.lengths || o.lengths;
        let spread = self.spread || o.spread;
        let area = self.area || o.area;
        let offsets = self.offsets || o.offsets || lengths || spread;
        FrameNeeds {
            normal: self.normal || o.normal || area || offsets,
            area,
            offsets,
            lengths,
            spread,
        }
    }

    /// Whether a frame is needed at all.
    pub fn any(self) -> bool {
        self.union(FrameNeeds::NONE).normal
    }
}

/// `f64`s per lane group of frames: 17 lane vectors (n: 3, S: 1, m: 9, t: 3, 1/Σt²: 1).
pub const FRAME_LEN: usize = 17 * LANES;

const N: usize = 0;
const S: usize = 3;
const M: usize = 4;
const T: usize = 13;
const SPREAD: usize = 16;

/// The frame of one triangle, the scalar reference of [`FrameX4`] (every field computed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleFrame {
    /// Double-area vector (B − A) × (C − A).
    pub n: Vec3,
    /// Area S = |n| / 2.
    pub s: f64,
    /// Offsets T − A, T − B, T − C from the corners to the centroid T.
    pub m: [Vec3; 3],
    /// Lengths |m_X|.
    pub t: [f64; 3],
    /// 1 / (t_A² + t_B² + t_C²).
    pub inv_spread: f64,
}

impl TriangleFrame {
    /// The frame of triangle `a b c`.
    pub fn new(a: &Vec3, b: &Vec3, c: &Vec3) -> TriangleFrame {
        use crate::geometry::{cross, norm, norm_squared};
        let n = cross(&(b - a), &(c - a));
        let centroid = (a + b + c) * THIRD;
        let m = [centroid - a, centroid - b, centroid - c];
        TriangleFrame {
            n,
            s: norm(&n) * 0.5,
            m,
            t: [norm(&m[0]), norm(&m[1]), norm(&m[2])],
            inv_spread: 1.0 / (norm_squared(&m[0]) + norm_squared(&m[1]) + norm_squared(&m[2])),
        }
    }
}

/// The frames of a lane group of four triangles (see [`TriangleFrame`]).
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
/// holds in the lane layout ([`crate::parallel::gather_corners`]) of elements with
/// `group_corners` corners, the triangle's being the first three (3 for triangles; 4 for the
/// hinges that carry them, [`crate::Mesh::triangles_lead_hinges`]).
pub fn fill_frames(corners: &[f64], group_corners: usize, needs: FrameNeeds, out: &mut [f64]) {
    let needs = needs.union(FrameNeeds::NONE);
    assert!(group_corners >= 3 && out.len().is_multiple_of(FRAME_LEN));
    assert!(out.len() / FRAME_LEN * group_len(group_corners) <= corners.len());
    fill_frames_chunk(corners, group_len(group_corners), needs, out);
}

crate::parallel::dispatch!(fill_frames_chunk / fill_frames_body<>(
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
        crate::parallel::gather_corners::<3>(&table, &p, 0, &mut xs);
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
