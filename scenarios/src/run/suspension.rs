//! The observables of a suspension in a channel (`record: (suspension: (across: y, flow: x))`):
//! the mean flow rate along `flow`, the cells' volume-fraction profile across the channel
//! (one value per layer of lattice nodes normal to `across`), the cells' overall volume
//! fraction and the cell-free layer next to each wall.
//!
//! - **Flow rate** Q: the volume of fluid crossing a section normal to `flow` per unit time,
//!   averaged along `flow`: Σ over fluid nodes of u_flow · agrid³ / L_flow (L_flow the box's
//!   length along `flow`; node velocities with the half force, as `profile.csv`).
//! - **Volume-fraction profile** φ_j: the cells' volume inside layer j (the slab
//!   j·agrid ≤ x_across < (j + 1)·agrid) over the layer's fluid volume (its fluid nodes ×
//!   agrid³). A closed mesh's volume below a plane x_across = c is exact on the triangulated
//!   surface by the divergence theorem with the field (0, min(x_across, c), 0) (along
//!   `across`): V(c) = Σ_T S_T · mean_T(min(x_across, c)), S_T the triangle's outward area
//!   component along `across`; the mean of min(y, c) over a flat triangle depends only on its
//!   three vertex values ([`mean_min`]). The layer's cell volume is V(top) − V(bottom), so the
//!   layers' volumes add up to the cells' volumes (up to what lies outside every fluid layer).
//! - **Volume fraction** Φ: Σ_j φ_j n_j / Σ_j n_j = the cells' volume in the fluid layers over
//!   the fluid volume.
//! - **Cell-free layers**: the distance from each wall (the lower face of the first layer
//!   holding fluid, the upper face of the last; halfway bounce-back puts the walls there) to
//!   the nearest node of any closed object; `NaN` (`null` in `summary.json`) without cells.
//!
//! Each `series.csv` row gets the columns `suspension.flow_rate`,
//! `suspension.volume_fraction`, `suspension.cell_free_lower`, `suspension.cell_free_upper`
//! and `suspension.phi[AXIS=POS]` per fluid layer; `summary.json` gets `suspension` with the
//! final values and the profile and flow rate averaged over the rows at or after
//! `average_from` (read back from `series.csv`'s text, so a resumed run averages its whole
//! series), and `cells`, the closed objects' shapes at the end ([`cells`]).

use crate::simulation::Simulation;
use crate::spec::SuspensionSpec;
use crate::units::Units;
use serde_json::{Value, json};

/// One layer of the profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layer {
    /// The layer's centre along `across`.
    pub position: f64,
    /// Fluid nodes in the layer.
    pub fluid_nodes: usize,
    /// The cells' volume inside the layer.
    pub cell_volume: f64,
    /// `cell_volume` over the layer's fluid volume.
    pub phi: f64,
}

/// The suspension observables of one state.
#[derive(Debug, Clone, PartialEq)]
pub struct Observed {
    /// Mean volumetric flow rate along `flow`.
    pub flow_rate: f64,
    /// Per fluid layer across the channel.
    pub layers: Vec<Layer>,
    /// The cells' volume in the fluid layers over the fluid volume.
    pub volume_fraction: f64,
    /// Distance from the lower wall to the nearest cell node (`NaN` without cells).
    pub cell_free_lower: f64,
    /// Distance from the upper wall to the nearest cell node (`NaN` without cells).
    pub cell_free_upper: f64,
}

/// The mean of min(y, c) over a flat triangle whose vertices have the values `y` (y varies
/// linearly over it): the density of y over a triangle is the tent between the smallest and
/// the largest value, peaked at the middle one.
pub fn mean_min(y: [f64; 3], c: f64) -> f64 {
    let mut s = y;
    s.sort_by(f64::total_cmp);
    mean_min_sorted(s, c)
}

/// [`mean_min`] of values already sorted ascending.
#[inline]
fn mean_min_sorted([y0, y1, y2]: [f64; 3], c: f64) -> f64 {
    let mean = (y0 + y1 + y2) / 3.0;
    if c >= y2 {
        mean
    } else if c <= y0 {
        c
    } else if c >= y1 {
        // E[min(y, c)] = E[y] − E[(y − c)⁺], E[(y − c)⁺] = (y2 − c)³ / (3 (y2 − y0)(y2 − y1))
        mean - (y2 - c).powi(3) / (3.0 * (y2 - y0) * (y2 - y1))
    } else {
        // E[min(y, c)] = c − E[(c − y)⁺], E[(c − y)⁺] = (c − y0)³ / (3 (y1 − y0)(y2 − y0))
        c - (c - y0).powi(3) / (3.0 * (y1 - y0) * (y2 - y0))
    }
}

/// The volume of the closed surface (`positions`, outward `triangles`) below the plane
/// x_axis = `c`.
pub fn volume_below(
    positions: &[oif_core::Vec3],
    triangles: &[[usize; 3]],
    axis: usize,
    c: f64,
) -> f64 {
    let mut v = [0.0];
    volumes_below(positions, triangles, axis, &[c], &mut v);
    v[0]
}

/// [`volume_below`] of each plane x_axis = `planes[p]` into `out[p]`, with the same sums (each
/// plane's over the triangles in order) and so the same bits, for the work of one triangle's
/// area and sorted values per triangle instead of one per triangle and plane.
pub fn volumes_below(
    positions: &[oif_core::Vec3],
    triangles: &[[usize; 3]],
    axis: usize,
    planes: &[f64],
    out: &mut [f64],
) {
    out.fill(0.0);
    for &[a, b, d] in triangles {
        let (pa, pb, pd) = (&positions[a], &positions[b], &positions[d]);
        let s = 0.5 * (pb - pa).cross(&(pd - pa))[axis];
        let mut y = [pa[axis], pb[axis], pd[axis]];
        y.sort_by(f64::total_cmp);
        for (v, &c) in out.iter_mut().zip(planes) {
            *v += s * mean_min_sorted(y, c);
        }
    }
}

/// The observables of `sim`'s current state; `None` without a fluid.
pub fn observe(sim: &Simulation, spec: &SuspensionSpec) -> Option<Observed> {
    let fluid = sim.fluid()?;
    let lattice = &fluid.lattice;
    let (a, f) = (spec.across.index(), spec.flow.index());
    let agrid = lattice.units().agrid;
    let grid = lattice.grid();
    let profile = lattice.velocity_profile(a, f);
    let cell = agrid.powi(3);
    let flow_rate = profile
        .iter()
        .map(|p| p.value * p.nodes as f64 * cell)
        .sum::<f64>()
        / (grid[f] as f64 * agrid);
    let positions = &sim.particles().positions;
    let closed: Vec<_> = sim
        .objects()
        .iter()
        .filter(|o| o.rest.volume.is_some())
        .map(|o| {
            let tris: Vec<[usize; 3]> = o.mesh.triangles().iter().map(|t| t.0).collect();
            (&positions[o.range.clone()], tris)
        })
        .collect();
    // each layer's lower and upper plane, and each cell's volume below each plane
    let planes: Vec<f64> = profile
        .iter()
        .flat_map(|p| [p.position - 0.5 * agrid, p.position + 0.5 * agrid])
        .collect();
    let per_cell: Vec<Vec<f64>> = closed
        .iter()
        .map(|(x, t)| {
            let mut v = vec![0.0; planes.len()];
            volumes_below(x, t, a, &planes, &mut v);
            v
        })
        .collect();
    let below = |plane: usize| per_cell.iter().map(|v| v[plane]).sum::<f64>();
    let layers: Vec<Layer> = profile
        .iter()
        .enumerate()
        .map(|(l, p)| {
            let cell_volume = below(2 * l + 1) - below(2 * l);
            Layer {
                position: p.position,
                fluid_nodes: p.nodes,
                cell_volume,
                phi: cell_volume / (p.nodes as f64 * cell),
            }
        })
        .collect();
    let fluid_volume = layers.iter().map(|l| l.fluid_nodes as f64).sum::<f64>() * cell;
    let volume_fraction = layers.iter().map(|l| l.cell_volume).sum::<f64>() / fluid_volume;
    let (wall_lo, wall_hi) = match (profile.first(), profile.last()) {
        (Some(lo), Some(hi)) => (lo.position - 0.5 * agrid, hi.position + 0.5 * agrid),
        _ => (f64::NAN, f64::NAN),
    };
    let (mut lower, mut upper) = (f64::INFINITY, f64::INFINITY);
    for (x, _) in &closed {
        for p in x.iter() {
            lower = lower.min(p[a] - wall_lo);
            upper = upper.min(wall_hi - p[a]);
        }
    }
    let finite = |d: f64| if d.is_finite() { d } else { f64::NAN };
    Some(Observed {
        flow_rate,
        layers,
        volume_fraction,
        cell_free_lower: finite(lower),
        cell_free_upper: finite(upper),
    })
}

/// The column name of layer `position`'s φ.
fn phi_column(spec: &SuspensionSpec, position: f64) -> String {
    format!("suspension.phi[{}={position}]", spec.across.name())
}

/// The `series.csv` columns (name, unit) the observables add, in row order.
pub fn columns(sim: &Simulation, spec: &SuspensionSpec, u: &Units) -> Vec<(String, String)> {
    let Some(o) = observe(sim, spec) else {
        return Vec::new();
    };
    let one = "1".to_owned();
    let mut c = vec![
        (
            "suspension.flow_rate".to_owned(),
            format!("{}/{}", u.volume(), u.time()),
        ),
        ("suspension.volume_fraction".to_owned(), one.clone()),
        ("suspension.cell_free_lower".to_owned(), u.length()),
        ("suspension.cell_free_upper".to_owned(), u.length()),
    ];
    for l in &o.layers {
        c.push((phi_column(spec, l.position), one.clone()));
    }
    c
}

/// The values of [`columns`] for `sim`'s state, each preceded by a comma.
pub fn row(sim: &Simulation, spec: &SuspensionSpec) -> String {
    use std::fmt::Write as _;
    let mut t = String::new();
    if let Some(o) = observe(sim, spec) {
        write!(
            t,
            ",{:e},{:e},{:e},{:e}",
            o.flow_rate, o.volume_fraction, o.cell_free_lower, o.cell_free_upper
        )
        .ok();
        for l in &o.layers {
            write!(t, ",{:e}", l.phi).ok();
        }
    }
    t
}

/// A finite number as JSON, else `null`.
fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// The `summary.json` entry: the final observables, and the means over the `series.csv` rows
/// (`series`, its text) at or after `spec.average_from`.
pub fn summary(sim: &Simulation, spec: &SuspensionSpec, series: Option<&str>) -> Value {
    let Some(o) = observe(sim, spec) else {
        return Value::Null;
    };
    let profile: Vec<Value> = o
        .layers
        .iter()
        .map(|l| json!({"position": l.position, "fluid_nodes": l.fluid_nodes, "phi": num(l.phi)}))
        .collect();
    let mut doc = json!({
        "across": spec.across.name(),
        "flow": spec.flow.name(),
        "flow_rate": num(o.flow_rate),
        "volume_fraction": num(o.volume_fraction),
        "cell_free_lower": num(o.cell_free_lower),
        "cell_free_upper": num(o.cell_free_upper),
        "profile": profile,
    });
    doc["cells"] = cells(sim, spec);
    if let Some(text) = series {
        doc["average"] = average(text, spec, &o);
    }
    doc
}

/// The closed objects' shapes in `sim`'s state: their number; the mean and largest Taylor
/// deformation D in the plane of `flow` and `across` (`oif_core::measure::taylor_deformation`
/// about the third axis; a red cell's rest shape has D > 0 in most orientations, so D is a
/// measure to compare runs by, not a deformation from rest); the largest relative area and
/// volume errors |A − A₀|/A₀ and |V − V₀|/V₀. `null` entries without closed objects.
pub fn cells(sim: &Simulation, spec: &SuspensionSpec) -> Value {
    use oif_core::measure::{Axis, taylor_deformation};
    let (a, f) = (spec.across.index(), spec.flow.index());
    let normal = match 3 - a - f {
        0 => Axis::X,
        1 => Axis::Y,
        _ => Axis::Z,
    };
    let positions = &sim.particles().positions;
    let (mut n, mut d_sum) = (0usize, 0.0);
    let (mut d_max, mut area_max, mut volume_max) = (f64::NAN, f64::NAN, f64::NAN);
    let max = |m: f64, x: f64| if m.is_nan() || x > m { x } else { m };
    for o in sim.objects() {
        let Some(v0) = o.rest.volume else { continue };
        let x = &positions[o.range.clone()];
        let (mut area, mut volume) = (0.0, 0.0);
        for t in o.mesh.triangles() {
            let [i, j, k] = t.0;
            area += oif_core::geometry::area(&x[i], &x[j], &x[k]);
            volume += oif_core::geometry::signed_volume_term(&x[i], &x[j], &x[k]);
        }
        area_max = max(area_max, ((area - o.rest.area) / o.rest.area).abs());
        volume_max = max(volume_max, ((volume - v0) / v0).abs());
        // NOTE: a cell whose moments fail (a degenerate mesh) counts for the errors, not D
        let d = taylor_deformation(&o.mesh, x, normal).map_or(f64::NAN, |t| t.deformation);
        d_sum += d;
        d_max = max(d_max, d);
        n += 1;
    }
    json!({
        "count": n,
        "deformation_mean": num(if n > 0 { d_sum / n as f64 } else { f64::NAN }),
        "deformation_max": num(d_max),
        "area_error_max": num(area_max),
        "volume_error_max": num(volume_max),
    })
}

/// The means of the suspension columns over the rows of `text` with time ≥ `average_from`.
fn average(text: &str, spec: &SuspensionSpec, o: &Observed) -> Value {
    let mut lines = text.lines();
    let Some(header) = lines.next() else {
        return Value::Null;
    };
    let names: Vec<String> = header
        .split(',')
        .map(|s| s.trim_matches('"').to_owned())
        .collect();
    let find = |n: &str| names.iter().position(|c| c == n);
    let (Some(time), Some(q), Some(lo), Some(hi)) = (
        find("time"),
        find("suspension.flow_rate"),
        find("suspension.cell_free_lower"),
        find("suspension.cell_free_upper"),
    ) else {
        return Value::Null;
    };
    // NOTE: a quoted object name may hold a comma; the suspension columns come last, so they
    // are counted from the row's end.
    let width = names.len();
    let phis: Vec<Option<usize>> = o
        .layers
        .iter()
        .map(|l| find(&phi_column(spec, l.position)))
        .collect();
    let from_end = |k: usize| width - k;
    let mut rows = 0usize;
    let mut sums = vec![0.0; 3 + phis.len()];
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let get = |k: usize| -> f64 {
            let back = from_end(k);
            cells
                .len()
                .checked_sub(back)
                .and_then(|i| cells.get(i))
                .and_then(|s| s.parse().ok())
                .unwrap_or(f64::NAN)
        };
        let t: f64 = cells
            .get(time)
            .and_then(|s| s.parse().ok())
            .unwrap_or(f64::NAN);
        if t.is_nan() || t < spec.average_from {
            continue;
        }
        rows += 1;
        sums[0] += get(q);
        sums[1] += get(lo);
        sums[2] += get(hi);
        for (s, k) in sums[3..].iter_mut().zip(&phis) {
            *s += k.map_or(f64::NAN, get);
        }
    }
    if rows == 0 {
        return json!({
            "from": spec.average_from,
            "rows": 0,
            "flow_rate": null,
            "cell_free_lower": null,
            "cell_free_upper": null,
            "profile": null,
        });
    }
    let n = rows as f64;
    let profile: Vec<Value> = o
        .layers
        .iter()
        .zip(&sums[3..])
        .map(|(l, s)| json!({"position": l.position, "phi": num(s / n)}))
        .collect();
    json!({
        "from": spec.average_from,
        "rows": rows,
        "flow_rate": num(sums[0] / n),
        "cell_free_lower": num(sums[1] / n),
        "cell_free_upper": num(sums[2] / n),
        "profile": profile,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn volumes_below_many_planes_are_the_bits_of_one_plane_at_a_time() {
        // an icosphere of radius 3 (its vertices on the unit sphere, scaled), moved off zero
        let (unit, triangles) = oif_core::shapes::icosphere(2);
        let positions: Vec<oif_core::Vec3> = unit
            .iter()
            .map(|p| p * 3.0 + oif_core::Vec3::new(1.0, 5.2, -0.3))
            .collect();
        let planes: Vec<f64> = (0..40).map(|k| 1.0 + 0.25 * k as f64).collect();
        let mut many = vec![f64::NAN; planes.len()];
        volumes_below(&positions, &triangles, 1, &planes, &mut many);
        for (c, v) in planes.iter().zip(&many) {
            let one = volume_below(&positions, &triangles, 1, *c);
            assert_eq!(v.to_bits(), one.to_bits(), "plane {c}");
        }
        // below the cell nothing, above it the whole cell: the polyhedron's volume
        let whole: f64 = triangles
            .iter()
            .map(|&[i, j, k]| positions[i].dot(&positions[j].cross(&positions[k])) / 6.0)
            .sum();
        assert!(many[0].abs() < 1e-12);
        assert!(
            (many[39] - whole).abs() < 1e-9 * whole,
            "{} vs {whole}",
            many[39]
        );
    }

    #[test]
    fn mean_min_matches_sampling() {
        // Sample a triangle with values 0, 1, 3 on a fine barycentric grid.
        let y = [0.0, 3.0, 1.0];
        for c in [-1.0, 0.0, 0.4, 1.0, 2.2, 3.0, 5.0] {
            let n = 600;
            let (mut s, mut k) = (0.0, 0usize);
            for i in 0..n {
                for j in 0..n - i {
                    let (u, v) = (
                        (i as f64 + 1.0 / 3.0) / n as f64,
                        (j as f64 + 1.0 / 3.0) / n as f64,
                    );
                    let val = y[0] * (1.0 - u - v) + y[1] * u + y[2] * v;
                    s += val.min(c);
                    k += 1;
                }
            }
            let sampled = s / k as f64;
            assert!(
                (mean_min(y, c) - sampled).abs() < 2e-3,
                "c {c}: {} vs {sampled}",
                mean_min(y, c)
            );
        }
    }
}
