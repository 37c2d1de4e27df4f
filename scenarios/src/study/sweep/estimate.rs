//! Errors of a sweep's observables, the observed order of convergence and the Pareto front of
//! error against cost.
//!
//! With an exact value (`--exact KEY=V`) the error of a run is |f − V|, and the observed order
//! between two levels of spacing h₁ < h₂ is p = ln(e₂/e₁) / ln(h₂/h₁).
//!
//! Without one, three or more levels of one knob whose spacings are in a geometric ratio
//! q = h₂/h₁ = h₃/h₂ (e.g. dt = 0.04, 0.02, 0.01) give Richardson's estimate. With f₁ the
//! finest run's value, f₂ and f₃ the next two:
//!
//! ```text
//! p = ln(|f₃ − f₂| / |f₂ − f₁|) / ln q,    f* = f₁ + (f₁ − f₂) / (q^p − 1),
//! ```
//!
//! and the error of each run is |f − f*|. This assumes f(h) = f* + C·h^p + o(h^p), i.e. the
//! three levels are in the asymptotic range and converge monotonically; when f₃ − f₂ and
//! f₂ − f₁ differ in sign (oscillating convergence) or vanish, there is no estimate.

/// The geometric ratio q > 1 of spacings sorted finest first, if every ratio is the same
/// (to 10⁻⁶).
pub fn geometric_ratio(h: &[f64]) -> Option<f64> {
    if h.len() < 3 || h.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
        return None;
    }
    let q = h[1] / h[0];
    let same = h.windows(2).all(|w| (w[1] / w[0] / q - 1.0).abs() < 1e-6);
    (same && q > 1.0 + 1e-9).then_some(q)
}

/// Richardson's estimate from levels (h, f).
#[derive(Debug, Clone, PartialEq)]
pub struct Richardson {
    /// The ratio of the spacings.
    pub ratio: f64,
    /// The observed order p of the three finest levels.
    pub order: f64,
    /// The extrapolated value f*.
    pub extrapolated: f64,
    /// The order of each consecutive triple, finest first.
    pub orders: Vec<f64>,
}

/// The order p of the triple f₁ (finest), f₂, f₃ with ratio q, if the convergence is
/// monotone.
fn triple_order(f: [f64; 3], q: f64) -> Option<f64> {
    let (d1, d2) = (f[1] - f[0], f[2] - f[1]);
    (d1 != 0.0 && d2 != 0.0 && d1.signum() == d2.signum())
        .then(|| (d2 / d1).abs().ln() / q.ln())
        .filter(|p| p.is_finite())
}

/// Richardson's estimate (module docs) from levels (h, f) in any order; an error says why
/// there is none.
pub fn richardson(levels: &[(f64, f64)]) -> Result<Richardson, String> {
    let mut l = levels.to_vec();
    l.sort_by(|a, b| a.0.total_cmp(&b.0));
    let h: Vec<f64> = l.iter().map(|x| x.0).collect();
    let f: Vec<f64> = l.iter().map(|x| x.1).collect();
    if f.iter().any(|x| !x.is_finite()) {
        return Err("a level has no finite value".into());
    }
    let q = geometric_ratio(&h)
        .ok_or("the spacings are not ≥ 3 levels in one geometric ratio".to_string())?;
    let orders: Vec<f64> = f
        .windows(3)
        .map(|w| triple_order([w[0], w[1], w[2]], q).unwrap_or(f64::NAN))
        .collect();
    let order = orders[0];
    if !order.is_finite() {
        return Err(format!(
            "the three finest levels ({}, {}, {}) do not converge monotonically",
            f[0], f[1], f[2]
        ));
    }
    // NOTE: differences that grow towards the finest level (p ≤ 0) are monotone but do not
    // converge; extrapolating them would put f* on the wrong side of the finest value.
    if order <= 0.0 {
        return Err(format!(
            "the differences of the three finest levels ({}, {}, {}) grow towards the finest \
             (order {order:.2} ≤ 0): not in the asymptotic range",
            f[0], f[1], f[2]
        ));
    }
    let extrapolated = f[0] + (f[0] - f[1]) / (q.powf(order) - 1.0);
    Ok(Richardson {
        ratio: q,
        order,
        extrapolated,
        orders,
    })
}

/// Whether an observed order is one a limit can be built on (the schemes here are first or
/// second order; an order near 0 extrapolates far outside the values, and one far above 4
/// says the levels are not yet in the asymptotic range).
pub fn credible(order: f64) -> bool {
    (0.5..=4.0).contains(&order)
}

/// The observed orders between consecutive levels (h, error), finest first:
/// ln(e₂/e₁) / ln(h₂/h₁).
pub fn pair_orders(levels: &[(f64, f64)]) -> Vec<f64> {
    let mut l = levels.to_vec();
    l.sort_by(|a, b| a.0.total_cmp(&b.0));
    l.windows(2)
        .map(|w| (w[1].1 / w[0].1).ln() / (w[1].0 / w[0].0).ln())
        .collect()
}

/// The indices of the Pareto front of (cost, error): the points that no other point beats in
/// both (cheaper or as cheap, and smaller error), ordered by cost.
pub fn pareto(points: &[(f64, f64)]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1.is_finite())
        .collect();
    idx.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut best = f64::INFINITY;
    idx.into_iter()
        .filter(|&i| {
            let keep = points[i].1 < best;
            best = best.min(points[i].1);
            keep
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn richardson_recovers_the_order_and_the_limit_of_a_second_order_sequence() {
        // f(h) = 1 + 3h² + h³: order 2 plus a higher-order term.
        let f = |h: f64| 1.0 + 3.0 * h * h + h * h * h;
        let levels: Vec<(f64, f64)> = [0.4, 0.2, 0.1, 0.05].iter().map(|&h| (h, f(h))).collect();
        let r = richardson(&levels).unwrap();
        assert!((r.order - 2.0).abs() < 0.2, "{r:?}");
        assert!((r.ratio - 2.0).abs() < 1e-12);
        assert!((r.extrapolated - 1.0).abs() < 1e-3, "{r:?}");
        // The coarser triple sees more of the h³ term.
        assert!(r.orders[1] < r.orders[0] + 0.2, "{r:?}");
        // An exactly second-order sequence gives 2 and its limit to round-off.
        let exact: Vec<(f64, f64)> = [1.0, 0.5, 0.25]
            .iter()
            .map(|&h| (h, 7.0 - 2.0 * h * h))
            .collect();
        let r = richardson(&exact).unwrap();
        assert!((r.order - 2.0).abs() < 1e-9 && (r.extrapolated - 7.0).abs() < 1e-12);
    }

    #[test]
    fn richardson_refuses_what_it_cannot_estimate() {
        assert!(richardson(&[(0.1, 1.0), (0.2, 2.0)]).is_err());
        assert!(richardson(&[(0.1, 1.0), (0.2, 2.0), (0.5, 3.0)]).is_err());
        // Oscillating convergence.
        assert!(richardson(&[(0.1, 1.0), (0.2, 1.1), (0.4, 0.9)]).is_err());
        // Monotone but diverging: the finest step is the largest (the capsule's D over a at
        // Ca = 0.1, 0.19043, 0.18878, 0.18610 for a = 4, 4√2, 8, measured).
        let h = 0.125;
        let e = richardson(&[(h, 0.18610), (h * 2f64.sqrt(), 0.18878), (2.0 * h, 0.19043)]);
        assert!(e.as_ref().is_err_and(|m| m.contains("grow")), "{e:?}");
    }

    #[test]
    fn pair_orders_of_a_first_order_error_are_one() {
        let o = pair_orders(&[(0.01, 0.03), (0.02, 0.06), (0.04, 0.12)]);
        assert!(o.iter().all(|p| (p - 1.0).abs() < 1e-12), "{o:?}");
    }

    #[test]
    fn the_pareto_front_keeps_only_points_nothing_beats() {
        let pts = [
            (1.0, 0.5),
            (2.0, 0.6),
            (3.0, 0.1),
            (0.5, 0.9),
            (4.0, 0.1),
            (5.0, f64::NAN),
        ];
        assert_eq!(pareto(&pts), [3, 0, 2]);
    }
}
