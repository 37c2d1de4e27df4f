//! The scene's lattice-Boltzmann fluid: its `fluid` and `boundaries` sections validated into
//! [`FluidParams`], and the running lattice in either storage precision, held as a
//! `Box<dyn LatticeFluid>` (a coupling borrows it as `&mut dyn Fluid`).
//!
//! The fluid advances once every `every` scene steps (`tau = every · dt`). When a step finds a
//! NaN or a non-positive density, the simulation puts the whole state, the fluid's included,
//! back to its last good snapshot ([`FluidState::save_state`], [`FluidState::restore_state`]),
//! which the runner then writes out (exit status 3).

use crate::error::{Unstable, UnstableKind};
use crate::spec::{CollisionSpec, FluidSpec, InitialSpec, PrecisionSpec, ShapeSpec};
use oif_core::Vec3;
use oif_core::fluid::FluidSnapshot;
use oif_integrators::lb::{
    Boundary, Collision, FluidParams, LatticeFluid, LbError, LbReport, Precision, Shape, new_fluid,
};

/// The fluid of a running scene.
#[derive(Debug)]
pub struct FluidState {
    /// The lattice, in its storage precision.
    pub lattice: Box<dyn LatticeFluid>,
    /// Scene steps per LB step (`tau / dt`).
    pub every: u64,
    /// The report of the set-up (what `oif check` prints), with the scene layer's warnings.
    pub report: LbReport,
    /// Mass at the start of the run.
    pub initial_mass: f64,
    /// The flow's analytic field, when the set-up has one ([`crate::analytic::detect`]).
    pub analytic: Option<crate::analytic::Flow>,
}

/// A saved copy of the fluid's dynamic state (the lattice's [`FluidSnapshot`]: populations,
/// spread forces, LB step counter), written by [`FluidState::save_state`] and put back by
/// [`FluidState::restore_state`]. Empty until the first save. The simulation's one snapshot
/// holds one ([`crate::simulation::Snapshot`]).
#[derive(Debug, Default)]
pub struct SavedFluid {
    snapshot: Option<FluidSnapshot>,
}

impl SavedFluid {
    /// The LB steps the saved state had taken, or `None` before the first save.
    pub fn lb_steps(&self) -> Option<u64> {
        self.snapshot.as_ref().map(|s| s.steps)
    }

    /// The saved lattice state, if any (what a checkpoint writes).
    pub fn snapshot(&self) -> Option<&FluidSnapshot> {
        self.snapshot.as_ref()
    }

    /// A saved state holding `snapshot` (what a checkpoint reads back).
    pub fn from_snapshot(snapshot: FluidSnapshot) -> Self {
        Self {
            snapshot: Some(snapshot),
        }
    }
}

impl FluidState {
    /// Wraps a built lattice.
    pub fn new(lattice: Box<dyn LatticeFluid>, every: u64, report: LbReport) -> Self {
        Self {
            initial_mass: lattice.total_mass(),
            analytic: None,
            lattice,
            every,
            report,
        }
    }

    /// Copies the dynamic state into `into`, reusing its buffers after the first time.
    pub fn save_state(&self, into: &mut SavedFluid) {
        self.lattice
            .save_state(into.snapshot.get_or_insert_with(FluidSnapshot::default));
    }

    /// Puts back the state `from` holds (nothing if it is empty).
    pub fn restore_state(&mut self, from: &SavedFluid) {
        if let Some(s) = &from.snapshot {
            self.lattice
                .restore_state(s)
                .expect("the snapshot was saved from this lattice");
        }
    }

    /// LB steps taken.
    pub fn lb_steps(&self) -> u64 {
        self.lattice.steps()
    }

    /// One LB step; on failure the error names scene step `step`, the node and what was
    /// found (the lattice is then left as the failing step made it: the simulation restores
    /// its last good snapshot).
    pub fn advance(&mut self, step: u64) -> Result<(), Unstable> {
        self.lattice.step().map_err(|e| {
            let x = self.lattice.node_position(e.node);
            let [i, j, k] = e.node;
            Unstable {
                step,
                object: "fluid".into(),
                fluid: true,
                detail: format!(
                    "node ({i}, {j}, {k}) at ({:.4}, {:.4}, {:.4}): {} (LB step {})",
                    x.x, x.y, x.z, e.what, e.step
                ),
                hint: "the flow is too fast for the lattice or tau+ is too close to 1/2: \
                       lower the body force, the wall speeds or the initial velocity, or \
                       refine agrid with a larger tau+ (see `oif check` for the Mach estimate)"
                    .into(),
                kind: UnstableKind::BlowUp,
            }
        })
    }
}

/// What went wrong with a fluid section and the field it concerns (to point the message at).
#[derive(Debug)]
pub struct FluidSpecError {
    /// The field (or keyword) in the scene text closest to the problem.
    pub near: &'static str,
    /// Which boundary (0-based), if the problem is in one.
    pub boundary: Option<usize>,
    /// The message, with a hint.
    pub what: String,
}

fn err(near: &'static str, what: String) -> FluidSpecError {
    FluidSpecError {
        near,
        boundary: None,
        what,
    }
}

fn vec3(t: [f64; 3]) -> Vec3 {
    Vec3::new(t[0], t[1], t[2])
}

fn finite(t: &[f64]) -> bool {
    t.iter().all(|x| x.is_finite())
}

pub(crate) fn shape(s: &ShapeSpec) -> Result<Shape, String> {
    Ok(match s {
        ShapeSpec::Wall { normal, offset } => {
            let n = vec3(*normal);
            if !(finite(normal) && n.norm() > 0.0 && offset.is_finite()) {
                return Err(format!(
                    "wall: the normal must be finite and non-zero and the offset finite, found normal {normal:?}, offset {offset}"
                ));
            }
            Shape::HalfSpace {
                normal: n,
                offset: *offset,
            }
        }
        ShapeSpec::Box { lower, upper } => {
            if !(finite(lower) && finite(upper) && (0..3).all(|a| lower[a] <= upper[a])) {
                return Err(format!(
                    "box: expected finite corners with lower ≤ upper in every component, found lower {lower:?}, upper {upper:?}"
                ));
            }
            Shape::Cuboid {
                lower: vec3(*lower),
                upper: vec3(*upper),
            }
        }
        ShapeSpec::Cylinder {
            center,
            axis,
            radius,
            length,
        } => {
            let length = length.unwrap_or(f64::INFINITY);
            if !(finite(center) && finite(axis) && vec3(*axis).norm() > 0.0) {
                return Err(format!(
                    "cylinder: the centre and axis must be finite and the axis non-zero, found center {center:?}, axis {axis:?}"
                ));
            }
            if !(radius.is_finite() && *radius > 0.0 && length > 0.0) {
                return Err(format!(
                    "cylinder: radius and length must be > 0, found radius {radius}, length {length}"
                ));
            }
            Shape::Cylinder {
                center: vec3(*center),
                axis: vec3(*axis),
                radius: *radius,
                length,
            }
        }
        ShapeSpec::Sphere { center, radius } => {
            if !(finite(center) && radius.is_finite() && *radius > 0.0) {
                return Err(format!(
                    "sphere: expected a finite centre and a radius > 0, found center {center:?}, radius {radius}"
                ));
            }
            Shape::Sphere {
                center: vec3(*center),
                radius: *radius,
            }
        }
        ShapeSpec::Union(v) => {
            if v.is_empty() {
                return Err("union: needs at least one shape".into());
            }
            Shape::Union(v.iter().map(shape).collect::<Result<_, _>>()?)
        }
        ShapeSpec::Difference(a, b) => Shape::Difference(Box::new(shape(a)?), Box::new(shape(b)?)),
        ShapeSpec::Complement(a) => Shape::Complement(Box::new(shape(a)?)),
    })
}

/// Validates the `fluid` and `boundaries` sections into the lattice and its report. `dt` is
/// the scene's time step (`None`: the LB step); returns the fluid and the scene time step.
pub fn build(
    spec: &FluidSpec,
    boundaries: &[crate::spec::BoundarySpec],
    dt: Option<f64>,
) -> Result<(FluidState, f64), FluidSpecError> {
    let collision = match spec.collision {
        CollisionSpec::Trt { magic } => Collision::Trt { magic },
        CollisionSpec::Bgk => Collision::Bgk,
        CollisionSpec::Mrt {
            magic,
            bulk_viscosity,
        } => Collision::Mrt {
            magic,
            bulk_viscosity,
        },
    };
    let mut params = FluidParams::new(
        spec.grid,
        spec.agrid,
        spec.tau,
        spec.density,
        spec.kinematic_viscosity,
    )
    .with_body_force_density(vec3(spec.body_force_density))
    .with_collision(collision);
    let mut listed = Vec::with_capacity(boundaries.len());
    for (b, bs) in boundaries.iter().enumerate() {
        let at = |what: String| FluidSpecError {
            near: "shape:",
            boundary: Some(b),
            what: format!("boundary {b}: {what}"),
        };
        let s = shape(&bs.shape).map_err(at)?;
        if !finite(&bs.velocity) {
            return Err(at(format!(
                "the velocity must be finite, found {:?}",
                bs.velocity
            )));
        }
        listed.push((s.clone(), bs.velocity));
        params = params.with_boundary(if bs.velocity == [0.0; 3] {
            Boundary::fixed(s)
        } else {
            Boundary::moving(s, vec3(bs.velocity))
        });
    }
    let precision = match spec.precision {
        PrecisionSpec::F64 => Precision::F64,
        PrecisionSpec::F32 => Precision::F32,
    };
    let overlap_warnings = overlaps(spec.grid, spec.agrid, &listed)?;
    let mut lattice = new_fluid(params, precision).map_err(lb_error)?;
    let mut report = lattice.report();
    report.warnings.extend(overlap_warnings);
    let every = match dt {
        None => 1,
        Some(dt) => steps_per_lb_step(spec.tau, dt).ok_or_else(|| {
            err(
                "dt:",
                format!(
                    "the LB step tau = {} must be a whole multiple of dt = {dt} (tau/dt = {}); hint: leave `dt` out to use tau, or pick dt = tau/n",
                    spec.tau,
                    spec.tau / dt
                ),
            )
        })?,
    };
    let rho = spec.density;
    let u_lb_scale = spec.tau / spec.agrid;
    match spec.initial {
        InitialSpec::Rest => {}
        InitialSpec::Uniform { velocity } => {
            if !finite(&velocity) {
                return Err(err(
                    "uniform",
                    format!("the initial velocity must be finite, found {velocity:?}"),
                ));
            }
            let u = vec3(velocity);
            if u.norm() * u_lb_scale > 0.1 {
                report.warnings.push(format!(
                    "the initial velocity is {:.3} in lattice units, above 0.1; hint: lower it or tau",
                    u.norm() * u_lb_scale
                ));
            }
            lattice.initialize_with(&|_| (rho, u));
        }
        InitialSpec::TaylorGreen { u0 } => {
            let [nx, ny, _] = spec.grid;
            if nx != ny {
                return Err(err(
                    "taylor_green",
                    format!(
                        "taylor_green needs a square x–y box, found grid {:?}; hint: make grid x and y equal",
                        spec.grid
                    ),
                ));
            }
            if !u0.is_finite() {
                return Err(err(
                    "taylor_green",
                    format!("`u0` must be finite, found {u0}"),
                ));
            }
            if u0.abs() * u_lb_scale > 0.1 {
                report.warnings.push(format!(
                    "the Taylor–Green amplitude is {:.3} in lattice units, above 0.1; hint: lower u0 or tau",
                    u0.abs() * u_lb_scale
                ));
            }
            let k = 2.0 * std::f64::consts::PI / (nx as f64 * spec.agrid);
            // NOTE: the vortex's own pressure, p = p0 − ρ u0²/4 (cos 2kx + cos 2ky), set as
            // the density ρ0 + δp/c_s² (c_s² = agrid²/(3 tau²)): a uniform density instead
            // releases sound waves whose velocity error is of order u0·Ma, first order in the
            // grid under diffusive scaling (Ma ∝ agrid), which at 128 nodes across was as large
            // as the second-order error (docs/ACCURACY.md, the fluid study).
            let depth = 0.75 * (u0 * spec.tau / spec.agrid).powi(2);
            lattice.initialize_with(&|x| {
                (
                    rho * (1.0 - depth * ((2.0 * k * x[0]).cos() + (2.0 * k * x[1]).cos())),
                    Vec3::new(
                        -u0 * (k * x[0]).cos() * (k * x[1]).sin(),
                        u0 * (k * x[0]).sin() * (k * x[1]).cos(),
                        0.0,
                    ),
                )
            });
        }
        InitialSpec::Shear { rate, y0 } => {
            if !(rate.is_finite() && y0.is_finite()) {
                return Err(err(
                    "shear",
                    format!("`rate` and `y0` must be finite, found {rate} and {y0}"),
                ));
            }
            let top = shear_peak(spec, rate, y0);
            if top * u_lb_scale > 0.1 {
                report.warnings.push(format!(
                    "the initial shear reaches {:.3} in lattice units, above 0.1; hint: lower the rate or tau",
                    top * u_lb_scale
                ));
            }
            lattice.initialize_with(&|x| (rho, Vec3::new(rate * (x[1] - y0), 0.0, 0.0)));
        }
    }
    // The initial flow counts towards the peak speed estimate.
    let initial_lb = u_lb_scale
        * match spec.initial {
            InitialSpec::Rest => 0.0,
            InitialSpec::Uniform { velocity } => vec3(velocity).norm(),
            InitialSpec::TaylorGreen { u0 } => u0.abs(),
            InitialSpec::Shear { rate, y0 } => shear_peak(spec, rate, y0),
        };
    if let Some(u) = report.velocity_estimate_lb.filter(|u| *u < initial_lb) {
        debug_assert!(u < initial_lb);
        report.velocity_estimate_lb = Some(initial_lb);
        report.mach_estimate = Some(initial_lb * 3f64.sqrt());
    }
    let dt = dt.unwrap_or(spec.tau);
    let moving = boundaries.iter().any(|b| b.velocity != [0.0; 3]);
    let analytic = crate::analytic::detect(spec, moving, &*lattice);
    let mut state = FluidState::new(lattice, every, report);
    state.analytic = analytic;
    Ok((state, dt))
}

/// Where boundaries of different velocities overlap. A node inside several boundaries belongs
/// to the first one listed (`oif_integrators::lb::boundary`), so the others' velocity is lost
/// there: two moving boundaries of different velocities overlapping are refused (which one
/// moves the fluid there would be an accident of the order), a moving and a fixed one give a
/// warning naming both and the nodes. Boundaries of equal velocity overlap freely.
/// `listed` holds each boundary's shape and velocity; the grid is scanned only if velocities
/// differ.
fn overlaps(
    grid: [usize; 3],
    agrid: f64,
    listed: &[(Shape, [f64; 3])],
) -> Result<Vec<String>, FluidSpecError> {
    if listed.iter().all(|(_, v)| *v == listed[0].1) {
        return Ok(Vec::new());
    }
    // counts[a][b]: nodes whose first boundary is a and that lie inside b too (a < b).
    let k = listed.len();
    let mut counts = vec![0u64; k * k];
    let [nx, ny, nz] = grid;
    let mut inside = Vec::with_capacity(k);
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let p = Vec3::new(
                    (x as f64 + 0.5) * agrid,
                    (y as f64 + 0.5) * agrid,
                    (z as f64 + 0.5) * agrid,
                );
                inside.clear();
                inside.extend((0..k).filter(|&b| listed[b].0.contains(&p)));
                if let [first, rest @ ..] = inside.as_slice() {
                    for &b in rest {
                        counts[first * k + b] += 1;
                    }
                }
            }
        }
    }
    let mut warnings = Vec::new();
    for a in 0..k {
        for b in a + 1..k {
            let n = counts[a * k + b];
            let (va, vb) = (listed[a].1, listed[b].1);
            if n == 0 || va == vb {
                continue;
            }
            if va != [0.0; 3] && vb != [0.0; 3] {
                return Err(FluidSpecError {
                    near: "shape:",
                    boundary: Some(b),
                    what: format!(
                        "boundaries {a} (velocity {va:?}) and {b} (velocity {vb:?}) overlap at {n} node(s) and move at different velocities; a node belongs to the first boundary listed, so boundary {b} would not move the fluid there; hint: make the shapes disjoint (e.g. `difference(..)`), or give them the same velocity"
                    ),
                });
            }
            let (moving, v) = if va != [0.0; 3] { (a, va) } else { (b, vb) };
            warnings.push(format!(
                "boundaries {a} and {b} overlap at {n} node(s); a node belongs to the first boundary listed, boundary {a}, so {}; hint: make the shapes disjoint, or list the boundary whose velocity should win first",
                if moving == a {
                    format!("the fixed boundary {b} moves at boundary {a}'s velocity {v:?} at those nodes")
                } else {
                    format!("boundary {b}'s velocity {v:?} vanishes at those nodes (boundary {a} is fixed)")
                }
            ));
        }
    }
    Ok(warnings)
}

/// Points an [`LbError`] at the scene field it comes from.
fn lb_error(e: LbError) -> FluidSpecError {
    let near = match &e {
        LbError::TauTooSmall { .. } => "kinematic_viscosity:",
        LbError::InvalidParameter { name, .. } => match *name {
            "agrid" => "agrid:",
            "tau" => "tau:",
            "density" => "density:",
            "body_force_density" => "body_force_density:",
            "bulk_viscosity" => "bulk_viscosity:",
            "magic" => "magic:",
            _ => "collision:",
        },
        LbError::InvalidGrid { .. } => "grid:",
        LbError::NoFluid { .. } => "boundaries:",
        _ => "fluid:",
    };
    let hint = match &e {
        LbError::InvalidGrid { .. } => "; hint: `grid: (nx, ny, nz)` counts nodes, each ≥ 1",
        LbError::InvalidParameter { .. } => "; hint: see the `fluid` section in docs/SCENES.md",
        _ => "",
    };
    err(near, format!("fluid: {e}{hint}"))
}

/// The largest |rate (y − y0)| over the box's node centres.
fn shear_peak(spec: &FluidSpec, rate: f64, y0: f64) -> f64 {
    let lo = 0.5 * spec.agrid;
    let hi = (spec.grid[1] as f64 - 0.5) * spec.agrid;
    (rate * (lo - y0)).abs().max((rate * (hi - y0)).abs())
}

/// The scene steps per LB step, `tau / dt`, when that is a whole number ≥ 1 (to a relative
/// 1e-9, the rounding of `tau / n`); `None` otherwise. The one statement of the rule "the
/// scene step divides the LB step".
pub fn steps_per_lb_step(tau: f64, dt: f64) -> Option<u64> {
    let k = tau / dt;
    let every = k.round();
    (dt.is_finite() && dt > 0.0 && every >= 1.0 && (k - every).abs() <= 1e-9 * k)
        .then_some(every as u64)
}

/// The largest scene step at or below `dt_max` that divides the LB step `tau` (`tau` itself
/// when `dt_max` is larger): `tau / n` with `n = ceil(tau / dt_max)`, at least 1, which
/// [`steps_per_lb_step`] accepts.
pub fn largest_dividing_step(tau: f64, dt_max: f64) -> f64 {
    tau / (tau / dt_max).ceil().max(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scene_step_divides_the_lb_step() {
        assert_eq!(steps_per_lb_step(0.2, 0.05), Some(4));
        assert_eq!(steps_per_lb_step(0.2, 0.2), Some(1));
        assert_eq!(steps_per_lb_step(0.2, 0.03), None);
        assert_eq!(steps_per_lb_step(0.2, 0.4), None);
        assert_eq!(steps_per_lb_step(0.2, 0.0), None);
        assert_eq!(steps_per_lb_step(0.2, f64::NAN), None);
        for (tau, dt_max) in [
            (0.2, 0.03),
            (0.05, 0.05),
            (1.0, 0.3333),
            (0.2, 7.0),
            (0.7, 1e-3),
        ] {
            let dt = largest_dividing_step(tau, dt_max);
            assert!(
                dt <= dt_max.max(tau) * (1.0 + 1e-12),
                "{tau} {dt_max} -> {dt}"
            );
            assert!(
                steps_per_lb_step(tau, dt).is_some(),
                "{tau} {dt_max} -> {dt}"
            );
        }
    }
}
