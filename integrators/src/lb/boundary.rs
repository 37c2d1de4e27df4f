//! Boundary nodes and link-wise halfway bounce-back with the moving-wall term (Ladd 1994).
//!
//! A node is a boundary node of boundary $b$ when its centre lies inside $b$'s shape (the first
//! such boundary wins). For every link from a fluid node $x$ along $c_q$ into a boundary node,
//! the population that left $x$ returns to it reversed,
//! $$f_{\bar q}(x, t+1) = f^*_q(x, t) - 6\,w_q\,\rho_0\,(c_q\cdot u_w),$$
//! so the wall sits halfway along the link. $u_w$ is the boundary's velocity and $\rho_0$ the
//! fluid's reference density (lattice units). The momentum the fluid gives the wall through
//! that link in one step is $(f^*_q + f_{\bar q}(t+1))\,c_q = (2f^*_q - 6w_q\rho_0\,c_q\cdot u_w)\,c_q$,
//! summed per boundary in link order (a fixed order: the result does not depend on threads).

use super::lattice::{C, OPP, W};
use super::real::Real;
use super::shapes::Shape;
use super::stream::{Dims, Run};
use oif_core::Vec3;

/// Flag of a fluid node.
pub const FLUID: u8 = 0;

/// One wall link: fluid node, direction into the boundary, boundary node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Link {
    pub fluid: usize,
    pub solid: usize,
    pub q: usize,
    pub boundary: usize,
    /// $6 w_q \rho_0 (c_q\cdot u_w)$.
    pub term: f64,
    /// Slot $\bar q$ of the fluid node, `OPP[q] * n + fluid`: where an even step leaves
    /// $f^*_q$ and where an odd step's bounce-back writes.
    pub own: usize,
    /// Slot $q$ of the boundary node, `q * n + solid`: where an odd step leaves $f^*_q$ and
    /// where an even step's bounce-back writes.
    pub across: usize,
    /// $c_q$ as floats, for the momentum.
    pub c: [f64; 3],
}

/// Flags of every node: [`FLUID`] or `1 + b` for boundary `b`.
pub(crate) fn flags(d: &Dims, agrid: f64, shapes: &[&Shape]) -> Vec<u8> {
    let mut flags = vec![FLUID; d.n()];
    for (idx, flag) in flags.iter_mut().enumerate() {
        let [i, j, k] = d.coords(idx);
        let x = Vec3::new(
            (i as f64 + 0.5) * agrid,
            (j as f64 + 0.5) * agrid,
            (k as f64 + 0.5) * agrid,
        );
        if let Some(b) = shapes.iter().position(|s| s.contains(&x)) {
            *flag = (b + 1) as u8;
        }
    }
    flags
}

/// Maximal runs of fluid nodes along x, in memory order.
pub(crate) fn runs(d: &Dims, flags: &[u8]) -> Vec<Run> {
    let mut runs = Vec::new();
    for row in 0..d.ny * d.nz {
        let base = row * d.nx;
        let mut x = 0;
        while x < d.nx {
            if flags[base + x] == FLUID {
                let x0 = x;
                while x < d.nx && flags[base + x] == FLUID {
                    x += 1;
                }
                runs.push(Run { row, x0, x1: x });
            } else {
                x += 1;
            }
        }
    }
    runs
}

/// Every link from a fluid node into a boundary node, in (node, direction) order.
/// `wall_velocity[b]` and `rho0` in lattice units.
pub(crate) fn links(d: &Dims, flags: &[u8], wall_velocity: &[[f64; 3]], rho0: f64) -> Vec<Link> {
    let mut links = Vec::new();
    for (idx, &flag) in flags.iter().enumerate() {
        if flag != FLUID {
            continue;
        }
        for (q, c) in C.iter().enumerate().skip(1) {
            let nb = d.neighbour(idx, *c);
            if flags[nb] != FLUID {
                let b = (flags[nb] - 1) as usize;
                let uw = wall_velocity[b];
                let cu = c[0] as f64 * uw[0] + c[1] as f64 * uw[1] + c[2] as f64 * uw[2];
                links.push(Link {
                    fluid: idx,
                    solid: nb,
                    q,
                    boundary: b,
                    term: 6.0 * W[q] * rho0 * cu,
                    own: OPP[q] * d.n() + idx,
                    across: q * d.n() + nb,
                    c: c.map(f64::from),
                });
            }
        }
    }
    links
}

/// Applies bounce-back after a stream–collide of parity `odd` and returns the momentum given
/// to each boundary (lattice units).
///
/// After an even step $f^*_q(x)$ sits in slot $\bar q$ of $x$ and must be found by the next
/// (odd) step in slot $q$ of the boundary node $x + c_q$; after an odd step it sits in slot $q$
/// of $x + c_q$ and must be found in slot $\bar q$ of $x$.
pub(crate) fn bounce_back<T: Real>(
    pops: &mut [T],
    links: &[Link],
    odd: bool,
    momentum: &mut [[f64; 3]],
) {
    for m in momentum.iter_mut() {
        *m = [0.0; 3];
    }
    // NOTE: the slots are worked out once, at set-up (`Link::own`, `Link::across`), and the
    // parity is a branch outside the loop: the index arithmetic per link cost more than the
    // bounce-back itself.
    let each = |pops: &mut [T], momentum: &mut [[f64; 3]], src: usize, dst: usize, l: &Link| {
        let post = pops[src].to_f64();
        pops[dst] = T::from_f64(post - l.term);
        let dm = 2.0 * post - l.term;
        let m = &mut momentum[l.boundary];
        for a in 0..3 {
            m[a] += dm * l.c[a];
        }
    };
    if odd {
        for l in links {
            each(pops, momentum, l.across, l.own, l);
        }
    } else {
        for l in links {
            each(pops, momentum, l.own, l.across, l);
        }
    }
}

/// A plane on which halfway walls sit, found from the axis-aligned wall links.
#[derive(Debug, Clone, PartialEq)]
pub struct WallPlane {
    /// Axis normal to the plane (0 = x, 1 = y, 2 = z).
    pub axis: usize,
    /// Position along the axis, physical units.
    pub position: f64,
    /// +1 when the solid is on the positive side of the plane, −1 otherwise.
    pub solid_side: i32,
    /// Number of wall links through the plane.
    pub links: usize,
}

/// Halfway wall planes: one per (axis, position, side), most links first.
pub(crate) fn wall_planes(d: &Dims, flags: &[u8], agrid: f64) -> Vec<WallPlane> {
    let mut planes: Vec<WallPlane> = Vec::new();
    for (idx, &flag) in flags.iter().enumerate() {
        if flag != FLUID {
            continue;
        }
        let ijk = d.coords(idx);
        for c in C.iter().take(7).skip(1) {
            let nb = d.neighbour(idx, *c);
            if flags[nb] == FLUID {
                continue;
            }
            let axis = (0..3).find(|&a| c[a] != 0).unwrap_or(0);
            let side = c[axis];
            let position = (ijk[axis] as f64 + 0.5 + 0.5 * side as f64) * agrid;
            match planes
                .iter_mut()
                .find(|p| p.axis == axis && p.solid_side == side && p.position == position)
            {
                Some(p) => p.links += 1,
                None => planes.push(WallPlane {
                    axis,
                    position,
                    solid_side: side,
                    links: 1,
                }),
            }
        }
    }
    planes.sort_by(|a, b| {
        b.links
            .cmp(&a.links)
            .then(a.axis.cmp(&b.axis))
            .then(a.position.total_cmp(&b.position))
    });
    planes
}
