//! The triangle frame: the per-triangle quantities that several triangle laws read, and the
//! declaration of which of them a law reads ([`FrameNeeds`]).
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
//! A triangle law ([`crate::law::Triangle`]) receives the [`TriangleFrame`] of its triangle
//! and declares what it reads of it; the engine computes each declared quantity once per
//! triangle for all the laws of a pass (`crate::engine::frame`).

use crate::Vec3;

/// ⅓, so that a centroid costs a multiplication rather than a division.
pub(crate) const THIRD: f64 = 1.0 / 3.0;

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

/// The frame of one triangle, every field computed (the scalar reference of the engine's four-wide frames).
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
