//! `stretching`: neo-Hookean (and optionally linear) edge springs.
//!
//! For an edge AB with rest length L₀: L = |A − B|, λ = L / L₀, ΔL = L − L₀,
//! e = (A − B) / L and
//!
//! ```text
//! κ(λ) = (λ^½ + λ^−5/2) / (λ + λ^−3) = √λ (λ³ + 1) / (λ⁴ + 1)      (κ(1) = 1)
//! F_A = −(k_slin + k_s κ(λ)) ΔL e,   F_B = −F_A
//! E   = k_slin ΔL² / 2 + k_s L₀² ∫₁^λ κ(x)(x − 1) dx
//! ```
//!
//! The integral is evaluated by 8-point Gauss–Legendre on panels of width ≤ 0.05 in ln x,
//! which is exact to round-off for any λ > 0.
//!
//! Parameters: `ks` (neo-Hookean) and `kslin` (linear, default 0), both force per length in
//! scene units. Source: Dupin et al., PRE 75 (2007) 066707; ESPResSo's OIF module.
//!
//! ```
//! use oif_core::{shapes, Mesh, RestShape, Surface, Vec3, ObjectQuantities, Needs, ForceContext, BuildContext, ModulusSpec};
//! use oif_forces::stretching::Stretching;
//! let (mut p, t) = shapes::tetrahedron();
//! let (mesh, _) = Mesh::new(&p, &t, Surface::Closed).unwrap();
//! let rest = RestShape::new(&mesh, &p).unwrap();
//! let mut m = Stretching { ks: 0.0, kslin: 2.0 }
//!     .build(&BuildContext { object: "tet", mesh: &mesh, rest: &rest }).unwrap();
//! p[1].x = 1.5; // edge 0–1 stretched by 0.5
//! let v = vec![Vec3::zeros(); 4];
//! let q = ObjectQuantities::compute(&mesh, &p, Needs::NONE);
//! let ctx = ForceContext { mesh: &mesh, rest: &rest, positions: &p, velocities: &v, object: &q };
//! let mut f = vec![Vec3::zeros(); 4];
//! m.add_forces(&ctx, &mut f).unwrap();
//! // Edge 0–1 pulls node 0 towards node 1 with kslin · ΔL = 1.0 (plus the other edges' shares).
//! assert!(f[0].x > 0.9);
//! // The 0–1 edge alone stores kslin ΔL²/2 = 0.25; the others are stretched too.
//! assert!(m.energy(&ctx) > 0.25);
//! ```

use crate::common::non_negative;
use oif_core::ModulusFactory;
use oif_core::engine::kernels::{self, LaneKernel};
use oif_core::engine::lanes::{self, F4, V4};
use oif_core::engine::{BondLanes, LaneChunk, Law};
use oif_core::{Bond, BuildContext, ForceContext, ModulusError, ModulusSpec, Vec3};
use serde::Deserialize;

/// Parameters of `stretching`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stretching {
    /// Neo-Hookean stiffness k_s (force / length).
    pub ks: f64,
    /// Linear stiffness k_slin (force / length), default 0.
    #[serde(default)]
    pub kslin: f64,
}

const NAME: &str = "stretching";

inventory::submit! {
    ModulusFactory {
        name: NAME,
        summary: "neo-Hookean edge springs: F = −(kslin + ks κ(λ)) ΔL e; parameters ks, kslin",
        parse: ModulusFactory::parse_spec::<Stretching>,
    }
}

impl ModulusSpec for Stretching {
    fn name(&self) -> &'static str {
        NAME
    }
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Law, ModulusError> {
        Ok(Law::edge_lanes(StretchingModulus {
            ks: non_negative(NAME, "ks", self.ks)?,
            kslin: non_negative(NAME, "kslin", self.kslin)?,
            inv_l0: ctx.rest.edge_lengths.iter().map(|l| 1.0 / l).collect(),
        }))
    }
}

/// The built `stretching` law of one object.
#[derive(Debug)]
pub struct StretchingModulus {
    ks: f64,
    kslin: f64,
    /// 1 / L₀ per edge, so that λ costs a multiplication.
    inv_l0: Vec<f64>,
}

/// κ(λ) = √λ (λ³ + 1) / (λ⁴ + 1), the neo-Hookean softening factor.
#[inline]
pub fn kappa(lambda: f64) -> f64 {
    let l2 = lambda * lambda;
    lambda.sqrt() * (l2 * lambda + 1.0) / (l2 * l2 + 1.0)
}

/// ∫₁^λ κ(x)(x − 1) dx, to round-off.
pub fn neo_hookean_integral(lambda: f64) -> f64 {
    const X: [f64; 4] = [
        0.183_434_642_495_649_8,
        0.525_532_409_916_329,
        0.796_666_477_413_626_7,
        0.960_289_856_497_536_3,
    ];
    const W: [f64; 4] = [
        0.362_683_783_378_362,
        0.313_706_645_877_887_3,
        0.222_381_034_453_374_5,
        0.101_228_536_290_376_3,
    ];
    if lambda <= 0.0 || !lambda.is_finite() {
        return f64::NAN;
    }
    // Panels uniform in u = ln x; integrate κ(x)(x − 1) x du.
    let span = lambda.ln();
    let panels = ((span.abs() / 0.05).ceil() as usize).max(1);
    let h = span / panels as f64;
    let mut total = 0.0;
    for p in 0..panels {
        let mid = (p as f64 + 0.5) * h;
        let mut s = 0.0;
        for k in 0..4 {
            for sign in [-1.0, 1.0] {
                let x = (mid + sign * X[k] * 0.5 * h).exp();
                s += W[k] * kappa(x) * (x - 1.0) * x;
            }
        }
        total += s * 0.5 * h;
    }
    total
}

/// One step's inputs of the edge force F_A = −(k_slin + k_s κ(λ)) ΔL e.
struct Kernel<'a> {
    l0: &'a [f64],
    inv_l0: &'a [f64],
    ks: f64,
    kslin: f64,
}

impl LaneKernel<2> for Kernel<'_> {
    #[inline(always)]
    fn compute(&self, g: usize, x: &[V4; 2]) -> [V4; 2] {
        let [a, b] = *x;
        let l0 = lanes::load(self.l0, g);
        let d = a - b;
        let len = d.norm();
        let lambda = len * lanes::load(self.inv_l0, g);
        // NOTE: κ's division and 1/L share one division (see the scalar reference).
        let l2 = lambda * lambda;
        let one = F4::splat(1.0);
        let (p, q) = (l2.mul_add(lambda, one), l2.mul_add(l2, one));
        let k = (lambda.sqrt() * p).mul_add(F4::splat(self.ks), q * self.kslin);
        let f = d * (-k * (len - l0) / (q * len));
        [f, -f]
    }
}

impl Bond<2> for StretchingModulus {
    /// A central force that depends on the edge length alone: the gradient of its energy.
    fn conservative(&self) -> bool {
        true
    }

    fn name(&self) -> &'static str {
        NAME
    }

    fn forces(&self, i: usize, [a, b]: [Vec3; 2], ctx: &ForceContext<'_>) -> [Vec3; 2] {
        let d = a - b;
        let len = oif_core::geometry::norm(&d);
        let lambda = len * self.inv_l0[i];
        // −(kslin + ks κ) ΔL e = −(kslin Q + ks √λ P) (L − L0) / (Q L) · d, with κ = √λ P / Q
        let l2 = lambda * lambda;
        let (p, q) = (l2.mul_add(lambda, 1.0), l2.mul_add(l2, 1.0));
        let k = (lambda.sqrt() * p).mul_add(self.ks, q * self.kslin);
        let f = d * (-k * (len - ctx.rest.edge_lengths[i]) / (q * len));
        [f, -f]
    }

    fn element_energy(&self, i: usize, [a, b]: [Vec3; 2], ctx: &ForceContext<'_>) -> f64 {
        let l0 = &ctx.rest.edge_lengths;
        let len = (a - b).norm();
        let dl = len - l0[i];
        let mut energy = 0.5 * self.kslin * dl * dl;
        if self.ks != 0.0 {
            energy += self.ks * l0[i] * l0[i] * neo_hookean_integral(len / l0[i]);
        }
        energy
    }

    fn node_stiffness(&self, ctx: &BuildContext<'_>) -> f64 {
        max_degree(ctx) as f64 * (self.ks + self.kslin)
    }
}

impl BondLanes<2> for StretchingModulus {
    fn add_lane_chunk(&self, ctx: &ForceContext<'_>, chunk: &LaneChunk<'_>, acc: &mut [f64]) {
        let kernel = Kernel {
            l0: &ctx.rest.edge_lengths,
            inv_l0: &self.inv_l0,
            ks: self.ks,
            kslin: self.kslin,
        };
        kernels::add_lane_chunk(chunk, acc, &kernel);
    }
}

/// The largest number of edges meeting at one node.
pub(crate) fn max_degree(ctx: &BuildContext<'_>) -> usize {
    let inc = ctx.mesh.edge_incidence();
    (0..inc.nodes()).map(|i| inc.of(i).len()).max().unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn kappa_is_one_at_rest_and_matches_its_power_form() {
        assert_eq!(kappa(1.0), 1.0);
        for l in [0.3f64, 0.8, 1.2, 2.5] {
            let direct: f64 = (l.powf(0.5) + l.powf(-2.5)) / (l + l.powi(-3));
            assert_relative_eq!(kappa(l), direct, max_relative = 1e-14);
        }
    }

    #[test]
    fn integral_matches_a_fine_trapezoid_rule() {
        for lambda in [0.5, 0.99, 1.01, 1.7, 3.0] {
            let n = 200_000;
            let h = (lambda - 1.0) / n as f64;
            let g = |x: f64| kappa(x) * (x - 1.0);
            let mut trap = 0.5 * (g(1.0) + g(lambda));
            for i in 1..n {
                trap += g(1.0 + i as f64 * h);
            }
            trap *= h;
            assert_relative_eq!(neo_hookean_integral(lambda), trap, max_relative = 1e-8);
        }
        assert_eq!(neo_hookean_integral(1.0), 0.0);
    }

    #[test]
    fn lane_kernel_gives_the_scalar_bits() {
        let (mesh, rest, x, _) = crate::common::test_body();
        let n = mesh.edges().len() - 2; // a partial last lane group
        let edges = &mesh.edges()[..n];
        let ends = lanes::index_table(&edges.iter().map(|e| [e.a, e.b]).collect::<Vec<_>>());
        for (ks, kslin) in [(1.0, 0.5), (0.0, 2.0)] {
            let inv_l0: Vec<f64> = rest.edge_lengths.iter().map(|l| 1.0 / l).collect();
            let kernel = Kernel {
                l0: &rest.edge_lengths,
                inv_l0: &inv_l0,
                ks,
                kslin,
            };
            let law = StretchingModulus {
                ks,
                kslin,
                inv_l0: inv_l0.clone(),
            };
            crate::common::with_context(&mesh, &rest, &x, &x, |ctx| {
                crate::common::assert_lanes_match(n, &ends, &x, &kernel, |i| {
                    let e = edges[i];
                    law.forces(i, [x[e.a], x[e.b]], ctx)
                })
            });
        }
    }

    #[test]
    fn negative_stiffness_is_refused() {
        let (p, t) = oif_core::shapes::tetrahedron();
        let (mesh, _) = oif_core::Mesh::new(&p, &t, oif_core::Surface::Closed).unwrap();
        let rest = oif_core::RestShape::new(&mesh, &p).unwrap();
        let err = Stretching {
            ks: -1.0,
            kslin: 0.0,
        }
        .build(&BuildContext {
            object: "o",
            mesh: &mesh,
            rest: &rest,
        })
        .unwrap_err();
        assert!(
            matches!(
                err,
                ModulusError::Parameter {
                    parameter: "ks",
                    ..
                }
            ),
            "{err}"
        );
    }
}
