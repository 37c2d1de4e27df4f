//! Families of scenes that regenerate the paper's tables and figures (`MODEL.md` §6) with one
//! command each: `oif study NAME --out DIR`.
//!
//! Every member scene is written as RON text and goes through the same loader as a scene
//! file, so a study exercises exactly the format users write.

use crate::build::LoadOptions;
use crate::loaded::{Scene, load};
use crate::outdir::write_atomic;
use crate::plot::{self, Curve, Figure};
use crate::run_error::RunError;
use crate::runner;
use crate::scene::SceneSource;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// The studies, with one line each.
pub const STUDIES: [(&str, &str); 9] = [
    (
        "paper/triangle-sweep",
        "MODEL §6.1: relaxed Q_T of one triangle, both laws, φ = 0°…360°",
    ),
    (
        "paper/sphere-relaxation",
        "MODEL §6.3: 642-node sphere, five deformations × two laws, overdamped",
    ),
    (
        "paper/sphere-relaxation-fluid",
        "MODEL §6.3 in a stationary LB fluid: the same ten runs damped through the friction coupling",
    ),
    (
        "paper/strain-softening",
        "MODEL §6.4: force–scale curve of the proportional law vs the closed form",
    ),
    (
        "espresso/sphere393",
        "MODEL §6.7: ESPResSo's sphere393 relaxation, exponential fit for kslin = 1 and ks = 1",
    ),
    (
        "paper/capsule-shear",
        "capsule (K_A = 3 G_s) in Couette shear, IBM, Ca = 0.0125…0.2: steady D vs (25/12) Ca (a = 6)",
    ),
    (
        "paper/capsule-shear-fine",
        "the capsule-in-shear study at a = 9 (icosphere level 4): slower",
    ),
    (
        "validation/stretch",
        "Mills et al. 2004's optical-tweezers stretch: axial and transverse diameters of rbc(level: 3) at F = 0…193 pN beside the experiment's bounds",
    ),
    (
        "coupling/stokes-drag",
        "MODEL §5: a capsule dragged through a periodic box, drag vs 6πηaU·K(φ) (Hasimoto), hydrodynamic radius per kernel and radius",
    ),
];

/// Runs study `name`, writing into `out`; returns a short report.
pub fn run(name: &str, out: &Path, opts: &LoadOptions) -> Result<String, RunError> {
    let t0 = Instant::now();
    let report = match name {
        "paper/triangle-sweep" => triangle_sweep(out, opts, 5.0)?,
        "paper/sphere-relaxation" => sphere_relaxation(out, opts, 3, &DEFORMATIONS)?,
        "paper/sphere-relaxation-fluid" => sphere_relaxation_in_fluid(out, opts, 3, &DEFORMATIONS)?,
        "paper/strain-softening" => strain_softening(out, opts, 20)?,
        "espresso/sphere393" => sphere393(out, opts)?,
        "paper/capsule-shear" => capsule_shear(out, opts, &ShearSetup::COARSE, &CAPILLARY_NUMBERS)?,
        "paper/capsule-shear-fine" => {
            capsule_shear(out, opts, &ShearSetup::FINE, &CAPILLARY_NUMBERS)?
        }
        "coupling/stokes-drag" => stokes_drag(out, opts, &DragCase::study())?,
        "validation/stretch" => stretch(out, opts, &stretch_forces())?,
        _ => {
            return Err(RunError::Usage(format!(
                "no study `{name}`; studies: {}",
                STUDIES.map(|s| s.0).join(", ")
            )));
        }
    };
    Ok(format!(
        "{report}\nstudy {name} took {:.1} s; outputs in {}",
        t0.elapsed().as_secs_f64(),
        out.display()
    ))
}

fn run_text(name: &str, text: String, opts: &LoadOptions) -> Result<Scene, RunError> {
    let mut scene = load(&SceneSource::from_text(name, text), opts)?;
    runner::run(&mut scene, None, &mut |_, _| {})?;
    Ok(scene)
}

fn law_modulus(law: &str) -> String {
    format!("local_area_{law}(kal: 1.0)")
}

/// The scene of one member of the triangle sweep.
pub fn triangle_scene(phi_deg: f64, law: &str) -> String {
    let h = 3f64.sqrt() / 2.0;
    let (s, c) = phi_deg.to_radians().sin_cos();
    let (cx, cy) = (0.5 + 0.5 * c, h + 0.5 * s);
    format!(
        "(objects: [(name: \"triangle\", mesh: triangle(a: (0.0, 0.0, 0.0), b: (1.0, 0.0, 0.0), c: (0.5, {h:?}, 0.0)), \
         deform: [move_vertex(node: 2, to: ({cx:?}, {cy:?}, 0.0))], moduli: [{}])], \
         integrator: overdamped(gamma: 1.0), dt: 0.05, stop: converged(max_force: 1e-12, max_steps: 200000))",
        law_modulus(law)
    )
}

/// MODEL §6.1. Writes `triangle-sweep.csv` and the plot `triangle-sweep.{png,svg}`.
pub fn triangle_sweep(out: &Path, opts: &LoadOptions, step_deg: f64) -> Result<String, RunError> {
    let mut csv = String::from("phi_deg,initial_area,q_initial,q_uniform,q_proportional\n");
    let mut diff = Vec::new();
    let mut not_converged = Vec::new();
    let n = (360.0 / step_deg).round() as usize;
    let (mut prop_wins, mut unif_wins) = (0, 0);
    for k in 0..=n {
        let phi = k as f64 * step_deg;
        let mut q = [0.0; 2];
        let mut q0 = 0.0;
        let mut area0 = 0.0;
        for (i, law) in ["uniform", "proportional"].iter().enumerate() {
            let scene = load(
                &SceneSource::from_text("paper/triangle-sweep", triangle_scene(phi, law)),
                opts,
            )?;
            q0 = scene.sim.object_state(0).mean_quality;
            area0 = scene.sim.object_state(0).area;
            let mut scene = scene;
            let o = runner::run(&mut scene, None, &mut |_, _| {})?;
            if !o.converged {
                not_converged.push(format!("{phi}° {law}"));
            }
            q[i] = scene.sim.object_state(0).mean_quality;
        }
        writeln!(
            csv,
            "{phi},{area0:.12e},{q0:.12e},{:.12e},{:.12e}",
            q[0], q[1]
        )
        .ok();
        let d = q[1] - q[0];
        if d > 1e-9 {
            prop_wins += 1;
        } else if d < -1e-9 {
            unif_wins += 1;
        }
        diff.push((phi, d));
    }
    write_atomic(&out.join("triangle-sweep.csv"), csv.as_bytes())?;
    plot::write(
        &out.join("triangle-sweep"),
        &Figure {
            title: "Relaxed triangle quality: proportional − uniform",
            x_label: "φ (degrees)",
            y_label: "Q_T(proportional) − Q_T(uniform)",
            curves: vec![Curve {
                label: "q_proportional − q_uniform".into(),
                points: diff,
                markers: false,
            }],
        },
    )?;
    Ok(format!(
        "triangle sweep: {} angles; proportional better at {prop_wins}, uniform better at {unif_wins}, tie elsewhere; not converged: {}",
        n + 1,
        if not_converged.is_empty() {
            "none".to_owned()
        } else {
            not_converged.join(", ")
        }
    ))
}

/// The deformations of MODEL §6.3.
pub const DEFORMATIONS: [[f64; 3]; 5] = [
    [3.0, 2.0, 1.0],
    [2.0, 1.5, 1.0],
    [2.0, 1.0, 0.5],
    [1.1, 1.0, 0.9],
    [1.5, 1.5, 1.5],
];

/// The scene of one member of the sphere relaxation.
pub fn sphere_scene(level: u32, f: [f64; 3], law: &str) -> String {
    format!(
        "(objects: [(name: \"sphere\", mesh: icosphere(level: {level}), deform: [scale(factors: ({:?}, {:?}, {:?}))], moduli: [{}])], \
         integrator: overdamped(gamma: 1.0), dt: 0.05, stop: converged(max_force: 1e-6, max_steps: 40000))",
        f[0],
        f[1],
        f[2],
        law_modulus(law)
    )
}

/// One row of the sphere-relaxation table.
#[derive(Debug, Clone, PartialEq)]
pub struct SphereRow {
    /// e.g. `3x2x1`.
    pub deformation: String,
    /// `uniform` or `proportional`.
    pub law: &'static str,
    /// Mean Q_T after relaxation.
    pub mean_quality: f64,
    /// Mean |distance to the unit sphere about the centroid|.
    pub mean_sphere_distance: f64,
    /// Steps taken.
    pub steps: u64,
    /// Whether the force tolerance was met.
    pub converged: bool,
}

fn fmt_factor(x: f64) -> String {
    format!("{x}")
}

/// The scene of one member of the sphere relaxation in a stationary fluid: the unit sphere at
/// the centre of a periodic 8 × 6 × 5 box of fluid at rest (ρ = 1, ν = 0.521, grid spacing
/// 0.25, tau = dt = 0.02, so τ⁺ = 1), coupled by ESPResSo's friction (γ = 0.15, node mass 0.01:
/// γ·dt/m = 0.3 on the node side, ≈ 0.6 on the fluid side at level 3), velocity Verlet without
/// damping (the fluid is the damping), until every node is slower than 1e-5 or 20 000 steps
/// (t = 400). (Not max|F|: a node creeping with the fluid carries a membrane force balanced by
/// its drag, so the total node force vanishes long before the motion does.)
///
/// NOTE: friction, not the immersed boundary: IBM nodes move with the fluid, so the fluid inside
/// the capsule stays inside and its volume is kept (to the method's leakage); a 3×2×1 ellipsoid
/// holds six times the sphere's volume and could not return to the sphere. The friction
/// coupling lets fluid pass the membrane, as in the ESPResSo runs of the paper.
pub fn sphere_fluid_scene(level: u32, f: [f64; 3], law: &str) -> String {
    format!(
        "(fluid: (grid: (32, 24, 20), agrid: 0.25, tau: 0.02, density: 1.0, kinematic_viscosity: {nu:?}), \
         coupling: friction(gamma: 0.15), \
         objects: [(name: \"sphere\", mesh: icosphere(level: {level}), place: (translate: (4.0, 3.0, 2.5)), \
         deform: [scale(factors: ({:?}, {:?}, {:?}))], moduli: [{}], mass: 0.01)], \
         integrator: verlet(damping: 0.0), dt: 0.02, \
         stop: converged(max_velocity: 1e-5, max_steps: 20000), record: (vtk: false))",
        f[0],
        f[1],
        f[2],
        law_modulus(law),
        // τ⁺ = 1: ν = (τ⁺ − ½)/3 · a² / tau.
        nu = (1.0 / 6.0) * 0.25 * 0.25 / 0.02,
    )
}

/// MODEL §6.3. Writes `sphere-relaxation.csv` and `sphere-relaxation.md`.
pub fn sphere_relaxation(
    out: &Path,
    opts: &LoadOptions,
    level: u32,
    deformations: &[[f64; 3]],
) -> Result<String, RunError> {
    sphere_table(out, opts, "sphere-relaxation", deformations, |f, law| {
        sphere_scene(level, f, law)
    })
}

/// MODEL §6.3 in a stationary fluid ([`sphere_fluid_scene`]). Writes
/// `sphere-relaxation-fluid.csv` and `sphere-relaxation-fluid.md`.
pub fn sphere_relaxation_in_fluid(
    out: &Path,
    opts: &LoadOptions,
    level: u32,
    deformations: &[[f64; 3]],
) -> Result<String, RunError> {
    sphere_table(
        out,
        opts,
        "sphere-relaxation-fluid",
        deformations,
        |f, law| sphere_fluid_scene(level, f, law),
    )
}

/// Runs `scene(deformation, law)` for every deformation and both laws, writes `STEM.csv` and
/// `STEM.md`, returns the table.
fn sphere_table(
    out: &Path,
    opts: &LoadOptions,
    stem: &str,
    deformations: &[[f64; 3]],
    scene: impl Fn([f64; 3], &str) -> String,
) -> Result<String, RunError> {
    let mut rows = Vec::new();
    for f in deformations {
        for law in ["uniform", "proportional"] {
            let scene = run_text(&format!("paper/{stem}"), scene(*f, law), opts)?;
            let st = scene.sim.object_state(0);
            let (fmax, vmax) = scene.sim.max_force_and_velocity();
            rows.push(SphereRow {
                deformation: f.map(fmt_factor).join("x"),
                law,
                mean_quality: st.mean_quality,
                mean_sphere_distance: st.mean_sphere_distance.unwrap_or(f64::NAN),
                steps: scene.sim.step_count(),
                converged: scene.stop.converged(fmax, vmax),
            });
        }
    }
    let mut csv = String::from("deformation,law,mean_quality,mean_sphere_distance,steps\n");
    let mut md = String::from(
        "| deformation | law | mean Q_T | mean sphere distance | steps | converged |\n|---|---|---|---|---|---|\n",
    );
    for r in &rows {
        writeln!(
            csv,
            "{},{},{:.6},{:.6e},{}",
            r.deformation, r.law, r.mean_quality, r.mean_sphere_distance, r.steps
        )
        .ok();
        writeln!(
            md,
            "| {} | {} | {:.4} | {:.4e} | {} | {} |",
            r.deformation,
            r.law,
            r.mean_quality,
            r.mean_sphere_distance,
            r.steps,
            if r.converged { "yes" } else { "no (step cap)" }
        )
        .ok();
    }
    write_atomic(&out.join(format!("{stem}.csv")), csv.as_bytes())?;
    write_atomic(&out.join(format!("{stem}.md")), md.as_bytes())?;
    Ok(md)
}

/// MODEL §6.4. Writes `strain-softening.csv` and the plot.
pub fn strain_softening(out: &Path, opts: &LoadOptions, points: usize) -> Result<String, RunError> {
    let s0 = 3f64.sqrt() / 4.0;
    let t0 = 1.0 / 3f64.sqrt();
    let mut csv = String::from("tau,force,closed_form\n");
    let (mut num, mut exact, mut linear) = (Vec::new(), Vec::new(), Vec::new());
    let mut worst: f64 = 0.0;
    for k in 0..=points {
        let tau = k as f64 / points as f64;
        let s = 1.0 + tau;
        let text = format!(
            "(objects: [(name: \"triangle\", mesh: triangle(a: (0.0, 0.0, 0.0), b: (1.0, 0.0, 0.0), c: (0.5, {:?}, 0.0)), \
             deform: [scale(factors: ({s:?}, {s:?}, {s:?}))], moduli: [local_area_proportional(kal: 1.0)])], \
             integrator: overdamped(gamma: 1.0), dt: 0.01, stop: steps(0))",
            3f64.sqrt() / 2.0
        );
        let scene = load(
            &SceneSource::from_text("paper/strain-softening", text),
            opts,
        )?;
        let force = scene.sim.particles().forces[0].norm();
        let closed = s0 / t0 * (2.0 + tau) * tau / (1.0 + tau) / 3.0;
        worst = worst.max((force - closed).abs());
        writeln!(csv, "{tau},{force:.15e},{closed:.15e}").ok();
        num.push((tau, force));
        exact.push((tau, closed));
        linear.push((tau, s0 / t0 * 2.0 * tau / 3.0));
    }
    write_atomic(&out.join("strain-softening.csv"), csv.as_bytes())?;
    plot::write(
        &out.join("strain-softening"),
        &Figure {
            title: "Strain softening of the proportional local area force",
            x_label: "τ (triangle scaled by 1 + τ)",
            y_label: "|F| per vertex (kal = 1, unit edge)",
            curves: vec![
                Curve {
                    label: "implementation".into(),
                    points: num,
                    markers: true,
                },
                Curve {
                    label: "closed form ⅓ kal (S0/t0)(2+τ)τ/(1+τ)".into(),
                    points: exact,
                    markers: false,
                },
                Curve {
                    label: "linearised ⅓ kal (S0/t0)·2τ".into(),
                    points: linear,
                    markers: false,
                },
            ],
        },
    )?;
    Ok(format!(
        "strain softening: {} points, largest |implementation − closed form| = {worst:.3e}",
        points + 1
    ))
}

/// Largest node–node distance.
pub fn diameter(x: &[oif_core::Vec3]) -> f64 {
    let mut d2: f64 = 0.0;
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            d2 = d2.max((x[i] - x[j]).norm_squared());
        }
    }
    d2.sqrt()
}

/// Least-squares fit of y = A e^{−λ t} + d: for each λ the best (A, d) is linear; λ is found
/// by a coarse logarithmic scan refined by golden-section search. Returns (λ, A, d).
pub fn fit_exponential(t: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let solve = |lambda: f64| {
        let (mut see, mut se, mut s1, mut sey, mut sy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (&ti, &yi) in t.iter().zip(y) {
            let e = (-lambda * (ti - t[0])).exp();
            see += e * e;
            se += e;
            s1 += 1.0;
            sey += e * yi;
            sy += yi;
        }
        let det = see * s1 - se * se;
        let (a, d) = if det.abs() < 1e-300 {
            (0.0, sy / s1)
        } else {
            ((sey * s1 - se * sy) / det, (see * sy - se * sey) / det)
        };
        let sse: f64 = t
            .iter()
            .zip(y)
            .map(|(&ti, &yi)| (a * (-lambda * (ti - t[0])).exp() + d - yi).powi(2))
            .sum();
        (sse, a, d)
    };
    let span = (t[t.len() - 1] - t[0]).max(1e-300);
    let mut best = (f64::INFINITY, 1.0 / span);
    let mut lambda = 1e-3 / span;
    while lambda < 1e3 / span {
        let (sse, _, _) = solve(lambda);
        if sse < best.0 {
            best = (sse, lambda);
        }
        lambda *= 1.05;
    }
    let (mut lo, mut hi) = (best.1 / 1.05, best.1 * 1.05);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..100 {
        let (m1, m2) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if solve(m1).0 < solve(m2).0 {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    let lambda = 0.5 * (lo + hi);
    let (_, a, d) = solve(lambda);
    (lambda, a * (lambda * t[0]).exp(), d)
}

/// MODEL §6.7. Writes `study.json`, `sphere393.csv` and the plot.
pub fn sphere393(out: &Path, opts: &LoadOptions) -> Result<String, RunError> {
    let mut doc = serde_json::Map::new();
    let mut csv = String::from("variant,step,time,diameter\n");
    let mut curves = Vec::new();
    let mut report = String::new();
    for variant in ["kslin", "ks"] {
        let mut scene = load(
            &SceneSource::find(&format!("espresso/sphere393-{variant}"))?,
            opts,
        )?;
        let d_rest = diameter(&scene.sim.objects()[0].rest.positions);
        let d_start = diameter(&scene.sim.particles().positions);
        let (mut t, mut y) = (Vec::new(), Vec::new());
        for _ in 0..50 {
            scene.sim.step()?;
        }
        for _ in 0..20 {
            for _ in 0..20 {
                scene.sim.step()?;
            }
            let d = diameter(&scene.sim.particles().positions);
            t.push(scene.sim.time());
            y.push(d);
            writeln!(
                csv,
                "{variant},{},{},{d:.9}",
                scene.sim.step_count(),
                scene.sim.time()
            )
            .ok();
        }
        let (rate, amplitude, final_diameter) = fit_exponential(&t, &y);
        doc.insert(
            variant.to_owned(),
            json!({
                "rate": rate,
                "final_diameter": final_diameter,
                "amplitude": amplitude,
                "rest_diameter": d_rest,
                "initial_diameter": d_start,
                "last_sample": y[y.len() - 1],
            }),
        );
        writeln!(
            report,
            "sphere393 {variant} = 1: rest diameter {d_rest:.4}, start {d_start:.4}, fit λ = {rate:.5} per time unit, d = {final_diameter:.4}, last sample {:.4}",
            y[y.len() - 1]
        )
        .ok();
        curves.push(Curve {
            label: format!("{variant} = 1 (samples)"),
            points: t.iter().copied().zip(y.iter().copied()).collect(),
            markers: true,
        });
        curves.push(Curve {
            label: format!("{variant} = 1 fit"),
            points: t
                .iter()
                .map(|&ti| (ti, amplitude * (-rate * ti).exp() + final_diameter))
                .collect(),
            markers: false,
        });
    }
    let text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    write_atomic(&out.join("study.json"), text.as_bytes())?;
    write_atomic(&out.join("sphere393.csv"), csv.as_bytes())?;
    plot::write(
        &out.join("sphere393"),
        &Figure {
            title: "sphere393: diameter relaxation (Langevin γ = 0.7, dt = 0.4)",
            x_label: "time",
            y_label: "diameter (largest node distance)",
            curves,
        },
    )?;
    Ok(report)
}

/// One resolution of the capsule-in-shear study (`docs/COUPLING.md`, "Capsule in shear"), in
/// lattice units (agrid = tau = 1, density 1).
#[derive(Debug, Clone, PartialEq)]
pub struct ShearSetup {
    /// Capsule radius a.
    pub radius: f64,
    /// Icosphere subdivision level of the capsule mesh.
    pub level: u32,
    /// Fluid nodes along x (flow) and z (vorticity); periodic.
    pub length: usize,
    /// Distance H between the two walls (shear gradient direction y); the grid has H + 2 nodes
    /// along y, the outer two solid.
    pub gap: usize,
    /// Kinematic viscosity ν (τ⁺ = 3ν + ½).
    pub viscosity: f64,
    /// Reynolds number Re = γ̇ a²/ν, which fixes the shear rate.
    pub reynolds: f64,
    /// The immersed-boundary kernel (`trilinear`, `roma3`, `peskin4`).
    pub kernel: &'static str,
    /// Membrane steps per LB step: dt = tau / `lb_every` (1: the scene sets no `dt`).
    pub lb_every: u32,
    /// Bending stiffness as a fraction of G_s a² (kb = bending · G_s a²).
    pub bending: f64,
    /// D is sampled every `sample` strain units (γ̇ t).
    pub sample: f64,
    /// The steady criterion compares the mean D of the last `window` strain units with the
    /// mean of the window before it.
    pub window: f64,
    /// Steady when |mean(last) − mean(previous)| ≤ `tolerance` · mean(last).
    pub tolerance: f64,
    /// The run stops at this strain if it is not steady before.
    pub max_strain: f64,
}

impl ShearSetup {
    /// The default: a = 6 (icosphere level 3, mean edge 0.90 lattice units), a box of
    /// 32 × 48 × 32 fluid nodes (5.3 a × 8 a × 5.3 a), Re = 0.1, trilinear kernel.
    pub const COARSE: ShearSetup = ShearSetup {
        radius: 6.0,
        level: 3,
        length: 32,
        gap: 48,
        viscosity: 1.0 / 6.0,
        reynolds: 0.1,
        kernel: "trilinear",
        lb_every: 1,
        bending: 0.005,
        sample: 0.05,
        window: 3.0,
        tolerance: 0.01,
        max_strain: 12.0,
    };

    /// The finer resolution: a = 9 (level 4, mean edge 0.68), the same box in units of a.
    pub const FINE: ShearSetup = ShearSetup {
        radius: 9.0,
        level: 4,
        length: 48,
        gap: 72,
        ..ShearSetup::COARSE
    };

    /// The shear rate γ̇ = Re ν / a².
    pub fn shear_rate(&self) -> f64 {
        self.reynolds * self.viscosity / (self.radius * self.radius)
    }

    /// The shear modulus G_s = μ γ̇ a / Ca (μ = ρν, ρ = 1).
    pub fn shear_modulus(&self, ca: f64) -> f64 {
        self.viscosity * self.shear_rate() * self.radius / ca
    }
}

/// The capillary numbers of the study.
pub const CAPILLARY_NUMBERS: [f64; 5] = [0.0125, 0.025, 0.05, 0.1, 0.2];

/// The leading-order small-deformation Taylor deformation of a capsule whose membrane has the
/// 2-D moduli G_s and K_A = `area_over_shear` · G_s, at Ca = μ γ̇ a / G_s:
/// D = (5/8) (3 + G_s/K_A) Ca (derived in `docs/COUPLING.md`, "Capsule in shear": the traction
/// 5 μ E·n on a freely rotating sphere balanced by the linear membrane; Barthès-Biesel &
/// Rallison 1981 at leading order). For K_A = 3 G_s (neo-Hookean, Skalak C = 1) it is
/// (25/12) Ca, the (25/4) Ca of papers that scale Ca with E_s = 3 G_s.
pub fn small_deformation_moduli(ca: f64, area_over_shear: f64) -> f64 {
    0.625 * (3.0 + 1.0 / area_over_shear) * ca
}

/// [`small_deformation_moduli`] for K_A = 3 G_s: D = (25/12) Ca.
pub fn small_deformation(ca: f64) -> f64 {
    small_deformation_moduli(ca, 3.0)
}

/// The scene of one member of the capsule-in-shear study: a capsule of radius a at the centre
/// of a Couette flow between walls at y = 1 and y = 1 + H moving at ∓γ̇H/2 along x, with the
/// moduli of `docs/CAPSULE.md` §3 (K_A = 3 G_s: ks = 4 G_s/√3, kal = 2 G_s) for
/// Ca = μ γ̇ a / G_s, a small bending stiffness and a volume guard; the fluid starts as the
/// developed shear.
pub fn capsule_shear_scene(setup: &ShearSetup, ca: f64) -> String {
    let rate = setup.shear_rate();
    let gs = setup.shear_modulus(ca);
    let ks = 4.0 * gs / 3f64.sqrt();
    let kal = 2.0 * gs;
    let kb = setup.bending * gs * setup.radius * setup.radius;
    let kv = gs;
    let (l, h) = (setup.length, setup.gap);
    let centre = [0.5 * l as f64, 1.0 + 0.5 * h as f64, 0.5 * l as f64];
    let top = 1.0 + h as f64;
    let u = 0.5 * rate * h as f64;
    format!(
        "(name: \"paper/capsule-shear\", \
         description: \"spherical capsule (K_A = 3 G_s) in Couette shear, Ca = {ca}\", \
         objects: [(name: \"capsule\", mesh: icosphere(level: {level}, radius: {a:?}), \
         place: (translate: ({cx:?}, {cy:?}, {cz:?})), \
         moduli: [stretching(ks: {ks:?}), local_area_proportional(kal: {kal:?}), bending(kb: {kb:?}), volume_uniform(kv: {kv:?})])], \
         fluid: (grid: ({l}, {ny}, {l}), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: {nu:?}, \
         initial: shear(rate: {rate:?}, y0: {cy:?})), \
         coupling: immersed_boundary(kernel: {kernel}), \
         boundaries: [(shape: wall(normal: (0.0, 1.0, 0.0), offset: 1.0), velocity: ({mu:?}, 0.0, 0.0)), \
         (shape: wall(normal: (0.0, -1.0, 0.0), offset: {mtop:?}), velocity: ({u:?}, 0.0, 0.0))], \
         {dt}stop: time({t:?}))",
        level = setup.level,
        a = setup.radius,
        cx = centre[0],
        cy = centre[1],
        cz = centre[2],
        ny = h + 2,
        nu = setup.viscosity,
        kernel = setup.kernel,
        mu = -u,
        mtop = -top,
        dt = if setup.lb_every > 1 {
            format!("dt: {:?}, ", 1.0 / f64::from(setup.lb_every))
        } else {
            String::new()
        },
        t = (setup.max_strain / rate).ceil(),
    )
}

/// One row of the capsule-in-shear table.
#[derive(Debug, Clone, PartialEq)]
pub struct ShearRow {
    /// Capillary number μ γ̇ a / G_s.
    pub ca: f64,
    /// The steady Taylor deformation in the shear plane: the mean over the last window.
    pub deformation: f64,
    /// Half the spread (max − min)/2 of D over the last window.
    pub oscillation: f64,
    /// The inclination of the long axis to the flow, degrees (mean over the last window).
    pub angle_deg: f64,
    /// Whether the steady criterion was met before `max_strain`.
    pub steady: bool,
    /// The strain γ̇ t reached.
    pub strain: f64,
    /// LB steps taken.
    pub steps: u64,
    /// Relative volume change V/V₀ − 1 at the end.
    pub volume_change: f64,
    /// The history (strain, D, angle in degrees) at every sample.
    pub history: Vec<(f64, f64, f64)>,
}

/// Runs one capillary number of the capsule-in-shear study to steady state.
pub fn capsule_shear_member(
    setup: &ShearSetup,
    ca: f64,
    opts: &LoadOptions,
) -> Result<ShearRow, RunError> {
    use oif_core::measure::{Axis, taylor_deformation};
    let study_err = |message: String| RunError::Study {
        study: "paper/capsule-shear".into(),
        message: format!("Ca = {ca}: {message}"),
    };
    let mut scene = load(
        &SceneSource::from_text("paper/capsule-shear", capsule_shear_scene(setup, ca)),
        opts,
    )?;
    let rate = setup.shear_rate();
    let every = (setup.sample / (rate * scene.sim.dt())).round().max(1.0) as u64;
    let per_window = (setup.window / setup.sample).round() as usize;
    let v0 = scene.sim.objects()[0]
        .rest
        .volume
        .ok_or_else(|| study_err("the capsule has no rest volume".into()))?;
    let measure = |scene: &Scene| -> Result<(f64, f64, f64), RunError> {
        let o = &scene.sim.objects()[0];
        let x = &scene.sim.particles().positions[o.range.clone()];
        let t = taylor_deformation(&o.mesh, x, Axis::Z).map_err(|e| study_err(e.to_string()))?;
        Ok((scene.sim.time() * rate, t.deformation, t.angle.to_degrees()))
    };
    let mut history = vec![measure(&scene)?];
    let mut steady = false;
    while history.last().is_some_and(|h| h.0 < setup.max_strain) {
        for _ in 0..every {
            scene.sim.step()?;
        }
        history.push(measure(&scene)?);
        let n = history.len();
        if n > 2 * per_window {
            let mean = |w: &[(f64, f64, f64)]| w.iter().map(|h| h.1).sum::<f64>() / w.len() as f64;
            let last = mean(&history[n - per_window..]);
            let before = mean(&history[n - 2 * per_window..n - per_window]);
            // NOTE: the mesh tank-treading through the shape makes D oscillate (period ≈ 2.7
            // strain units at Ca = 0.2, ±1.5 %), so the criterion compares window means over
            // about one period rather than point values or a drift.
            if (last - before).abs() <= setup.tolerance * last.abs() {
                steady = true;
                break;
            }
        }
    }
    let n = history.len();
    let window = &history[n.saturating_sub(per_window)..];
    let mean = |f: &dyn Fn(&(f64, f64, f64)) -> f64| {
        window.iter().map(f).sum::<f64>() / window.len() as f64
    };
    let (lo, hi) = window
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), h| {
            (lo.min(h.1), hi.max(h.1))
        });
    let o = &scene.sim.objects()[0];
    let (_, volume) = oif_core::measure::area_and_volume(
        &o.mesh,
        &scene.sim.particles().positions[o.range.clone()],
        false,
        true,
    );
    Ok(ShearRow {
        ca,
        deformation: mean(&|h| h.1),
        oscillation: 0.5 * (hi - lo),
        angle_deg: mean(&|h| h.2),
        steady,
        strain: history[n - 1].0,
        steps: scene.sim.step_count(),
        volume_change: volume / v0 - 1.0,
        history,
    })
}

/// The capsule-in-shear study: runs `cas` at `setup`, writes `capsule-shear.{csv,md}`,
/// `capsule-shear-history.csv` and the figures `capsule-shear.{png,svg}` (D vs Ca with the
/// small-deformation line) and `capsule-shear-history.{png,svg}` (D against strain).
pub fn capsule_shear(
    out: &Path,
    opts: &LoadOptions,
    setup: &ShearSetup,
    cas: &[f64],
) -> Result<String, RunError> {
    let mut rows = Vec::new();
    for &ca in cas {
        rows.push(capsule_shear_member(setup, ca, opts)?);
    }
    let rate = setup.shear_rate();
    let mut csv = String::from(
        "ca,gs,deformation,small_deformation,ratio,oscillation,angle_deg,steady,strain,steps,volume_change\n",
    );
    let mut md = format!(
        "a = {} (icosphere level {}), box {} × {} × {} fluid nodes (x, y between the walls, z), \
         ν = {:.6}, Re = γ̇a²/ν = {}, γ̇ = {rate:.6e}, kernel {}, kb = {} G_s a²\n\n\
         | Ca | G_s | D | (25/12) Ca | D / (25/12 Ca) | ± | angle (°) | steady | γ̇t | steps | ΔV/V₀ |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n",
        setup.radius,
        setup.level,
        setup.length,
        setup.gap,
        setup.length,
        setup.viscosity,
        setup.reynolds,
        setup.kernel,
        setup.bending
    );
    let mut hist = String::from("ca,strain,deformation,angle_deg\n");
    let (mut measured, mut theory, mut curves_t) = (Vec::new(), Vec::new(), Vec::new());
    for r in &rows {
        let th = small_deformation(r.ca);
        let gs = setup.shear_modulus(r.ca);
        writeln!(
            csv,
            "{},{gs:.6e},{:.6},{th:.6},{:.4},{:.2e},{:.3},{},{:.3},{},{:.3e}",
            r.ca,
            r.deformation,
            r.deformation / th,
            r.oscillation,
            r.angle_deg,
            r.steady,
            r.strain,
            r.steps,
            r.volume_change
        )
        .ok();
        writeln!(
            md,
            "| {} | {gs:.3e} | {:.4} | {th:.4} | {:.3} | {:.1e} | {:.1} | {} | {:.2} | {} | {:.1e} |",
            r.ca,
            r.deformation,
            r.deformation / th,
            r.oscillation,
            r.angle_deg,
            if r.steady { "yes" } else { "no (strain cap)" },
            r.strain,
            r.steps,
            r.volume_change
        )
        .ok();
        for h in &r.history {
            writeln!(hist, "{},{:.4},{:.6},{:.3}", r.ca, h.0, h.1, h.2).ok();
        }
        measured.push((r.ca, r.deformation));
        curves_t.push(Curve {
            label: format!("Ca = {}", r.ca),
            points: r.history.iter().map(|h| (h.0, h.1)).collect(),
            markers: false,
        });
    }
    let top = cas.iter().copied().fold(0.0, f64::max);
    theory.push((0.0, 0.0));
    theory.push((top, small_deformation(top)));
    write_atomic(&out.join("capsule-shear.csv"), csv.as_bytes())?;
    write_atomic(&out.join("capsule-shear.md"), md.as_bytes())?;
    write_atomic(&out.join("capsule-shear-history.csv"), hist.as_bytes())?;
    plot::write(
        &out.join("capsule-shear"),
        &Figure {
            title: "Capsule in shear (K_A = 3 G_s): steady Taylor deformation",
            x_label: "Ca = μ γ̇ a / G_s",
            y_label: "D = (L − B)/(L + B)",
            curves: vec![
                Curve {
                    label: format!("oif, IBM–LB, a = {}, level {}", setup.radius, setup.level),
                    points: measured,
                    markers: true,
                },
                Curve {
                    label: "small deformation (25/12) Ca".into(),
                    points: theory,
                    markers: false,
                },
            ],
        },
    )?;
    plot::write(
        &out.join("capsule-shear-history"),
        &Figure {
            title: "Capsule in shear: D against strain",
            x_label: "γ̇ t",
            y_label: "D",
            curves: curves_t,
        },
    )?;
    Ok(md)
}

/// Hasimoto's drag factor of a simple cubic array of spheres at volume fraction φ,
/// K(φ) = 1 / (1 − 1.7601 φ^⅓ + φ − 1.5593 φ²): the force on each sphere moving at U relative
/// to the mean velocity of the whole cell is 6πηaU·K (H. Hasimoto, J. Fluid Mech. 5, 317
/// (1959); the coefficients as tabulated by A. A. Zick & G. M. Homsy, J. Fluid Mech. 115, 13
/// (1982) and A. S. Sangani & A. Acrivos, Int. J. Multiphase Flow 8, 343 (1982)). In terms of
/// a/L, with φ = (4π/3)(a/L)³: 1 − 2.8373 a/L + 4.1888 (a/L)³ − 27.36 (a/L)⁶, the form the
/// lattice-Boltzmann literature quotes (1 − 2.837 a/L + 4.19 (a/L)³ − 27.4 (a/L)⁶).
pub fn hasimoto_factor(phi: f64) -> f64 {
    1.0 / (1.0 - 1.7601 * phi.cbrt() + phi - 1.5593 * phi * phi)
}

/// The volume fraction of a sphere of radius `a` in a cubic cell of side `l`.
pub fn volume_fraction(a: f64, l: f64) -> f64 {
    4.0 * std::f64::consts::PI / 3.0 * (a / l).powi(3)
}

/// The radius r of the sphere that, in a simple cubic array of period `l`, has the drag
/// `force` at `velocity` in a fluid of dynamic viscosity `eta`: the root of
/// 6πη r U K(φ(r)) = F, found by bisection on (0, 0.35 l), where r·K(φ(r)) increases.
pub fn hydrodynamic_radius(force: f64, eta: f64, velocity: f64, l: f64) -> f64 {
    let target = force / (6.0 * std::f64::consts::PI * eta * velocity);
    let g = |r: f64| r * hasimoto_factor(volume_fraction(r, l)) - target;
    let (mut lo, mut hi) = (0.0, 0.35 * l);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// One member of the Stokes-drag study: a spherical capsule of `radius` (lattice units: agrid
/// = tau = ρ = 1, ν = 1/6, τ⁺ = 1) in a periodic cubic box of `box_nodes` nodes a side,
/// coupled with `kernel`, pulled along x by `node_force` on each node of an icosphere of
/// `level`, with the opposite uniform body force on the fluid so that the total force is zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DragCase {
    /// The IBM kernel.
    pub kernel: oif_integrators::coupling::kernels::KernelChoice,
    /// Capsule radius (lattice units).
    pub radius: f64,
    /// Box side in nodes.
    pub box_nodes: usize,
    /// Icosphere subdivision level.
    pub level: u32,
}

/// The kinematic viscosity of the drag scenes (lattice units: τ⁺ = 3ν + ½ = 1).
pub const DRAG_NU: f64 = 1.0 / 6.0;
/// The capsule speed the applied force aims at, were a_h = a (lattice units): Re = U·a/ν ≤
/// 0.02 for a ≤ 6, so that inertia (Oseen's 3/8 Re in an unbounded fluid) stays below 1 %.
pub const DRAG_TARGET_SPEED: f64 = 5e-4;

impl DragCase {
    /// The study's members: radii 3, 4.5 and 6 in boxes of 24, 36 and 48 (L/a = 8, φ =
    /// 0.0082), icosphere levels 2, 3, 3 (mean edge 0.79, 0.59, 0.79 lattice units), every
    /// kernel.
    pub fn study() -> Vec<DragCase> {
        let mut cases = Vec::new();
        for kernel in oif_integrators::coupling::kernels::KernelChoice::ALL {
            for (radius, box_nodes, level) in [(3.0, 24, 2), (4.5, 36, 3), (6.0, 48, 3)] {
                cases.push(DragCase {
                    kernel,
                    radius,
                    box_nodes,
                    level,
                });
            }
        }
        cases
    }

    /// Nodes of the icosphere.
    pub fn nodes(&self) -> usize {
        10 * 4usize.pow(self.level) + 2
    }

    /// The force on each node: 6πη a K(φ) U_target / N.
    pub fn node_force(&self) -> f64 {
        let l = self.box_nodes as f64;
        let k = hasimoto_factor(volume_fraction(self.radius, l));
        6.0 * std::f64::consts::PI * DRAG_NU * self.radius * k * DRAG_TARGET_SPEED
            / self.nodes() as f64
    }

    /// The slowest decay time of the box's shear modes, L²/(4π²ν), in steps.
    pub fn decay_steps(&self) -> f64 {
        let l = self.box_nodes as f64;
        l * l / (4.0 * std::f64::consts::PI * std::f64::consts::PI * DRAG_NU)
    }

    /// The scene: a stiff capsule (stretching, bending and volume with rates far below the
    /// explicit limit, see `docs/COUPLING.md`) at the box centre, shifted off the lattice's
    /// symmetry points.
    pub fn scene(&self) -> String {
        let l = self.box_nodes as f64;
        let f = self.node_force();
        let body = -f * self.nodes() as f64 / (l * l * l);
        let c = 0.5 * l + 0.13;
        format!(
            "(name: \"coupling/stokes-drag\", \
             objects: [(name: \"capsule\", mesh: icosphere(level: {}, radius: {:?}), place: (translate: ({c:?}, {:?}, {:?})), \
             moduli: [stretching(ks: 0.2), bending(kb: 0.1), volume_uniform(kv: 0.2), node_force(f: ({f:?}, 0.0, 0.0))])], \
             fluid: (grid: ({n}, {n}, {n}), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: {DRAG_NU:?}, body_force_density: ({body:?}, 0.0, 0.0)), \
             coupling: immersed_boundary(kernel: {}), stop: steps(1))",
            self.level,
            self.radius,
            c + 0.21,
            c - 0.17,
            self.kernel,
            n = self.box_nodes,
        )
    }
}

/// What one drag run measured (lattice units).
#[derive(Debug, Clone, PartialEq)]
pub struct DragResult {
    /// The member.
    pub case: DragCase,
    /// Total applied force N f.
    pub force: f64,
    /// Capsule speed relative to the box's mean velocity, over the measurement window.
    pub velocity: f64,
    /// The same over the window's first and second halves (their difference shows what is
    /// left of the start-up transient and of the lattice-position dependence).
    pub velocity_halves: [f64; 2],
    /// Mean fluid velocity along x (total momentum / total mass).
    pub mean_fluid_velocity: f64,
    /// Hasimoto's K at the nominal radius.
    pub factor: f64,
    /// F / (6πηUK(φ(a))): the hydrodynamic radius with the nominal radius's correction.
    pub radius_nominal_k: f64,
    /// The self-consistent hydrodynamic radius ([`hydrodynamic_radius`]).
    pub radius_hydrodynamic: f64,
    /// Mean |distance to the sphere of the rest radius about the centroid| at the end, over a.
    pub sphere_distance: f64,
    /// Reynolds number U a / ν.
    pub reynolds: f64,
    /// Steps run.
    pub steps: u64,
}

/// Runs one member: 8 decay times to reach the terminal state, then 8 more to measure.
pub fn drag_run(case: &DragCase, opts: &LoadOptions) -> Result<DragResult, RunError> {
    let mut scene = load(
        &SceneSource::from_text("coupling/stokes-drag", case.scene()),
        opts,
    )?;
    let warm = (8.0 * case.decay_steps()).ceil() as usize;
    let half = (4.0 * case.decay_steps()).ceil() as usize;
    let sample = |scene: &Scene| {
        let fluid = &scene
            .sim
            .fluid()
            .expect("the drag scene has a fluid")
            .lattice;
        let ubar = fluid.total_momentum().x / fluid.total_mass();
        (scene.sim.object_state(0).centroid.x, ubar, scene.sim.time())
    };
    for _ in 0..warm {
        scene.sim.step()?;
    }
    let mut marks = vec![sample(&scene)];
    for _ in 0..2 {
        for _ in 0..half {
            scene.sim.step()?;
        }
        marks.push(sample(&scene));
    }
    let speed =
        |a: (f64, f64, f64), b: (f64, f64, f64)| (b.0 - a.0) / (b.2 - a.2) - 0.5 * (a.1 + b.1);
    let velocity = speed(marks[0], marks[2]);
    let l = case.box_nodes as f64;
    let force = case.node_force() * case.nodes() as f64;
    let eta = DRAG_NU; // density 1
    let factor = hasimoto_factor(volume_fraction(case.radius, l));
    let state = scene.sim.object_state(0);
    Ok(DragResult {
        case: *case,
        force,
        velocity,
        velocity_halves: [speed(marks[0], marks[1]), speed(marks[1], marks[2])],
        mean_fluid_velocity: marks[2].1,
        factor,
        radius_nominal_k: force / (6.0 * std::f64::consts::PI * eta * velocity * factor),
        radius_hydrodynamic: hydrodynamic_radius(force, eta, velocity, l),
        sphere_distance: state.mean_sphere_distance.unwrap_or(f64::NAN) / case.radius,
        reynolds: velocity * case.radius / DRAG_NU,
        steps: scene.sim.step_count(),
    })
}

/// MODEL §5, the coupling's Stokes drag. Writes `stokes-drag.csv` and `stokes-drag.md` (the
/// table `docs/COUPLING.md` quotes) and returns the table.
pub fn stokes_drag(out: &Path, opts: &LoadOptions, cases: &[DragCase]) -> Result<String, RunError> {
    let mut csv = String::from(
        "kernel,radius,box,nodes,force,velocity,velocity_first_half,velocity_second_half,mean_fluid_velocity,hasimoto_k,a_h_nominal_k,a_h,sphere_distance,reynolds,steps\n",
    );
    let mut md = String::from(
        "| kernel | a | L | N | F = N f | U | U halves (rel. diff.) | K(φ) | F/(6πηUK(φ(a)))/a | a_h/a (self-consistent) | a_h − a | shape dev./a | Re |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for case in cases {
        let r = drag_run(case, opts)?;
        writeln!(
            csv,
            "{},{},{},{},{:e},{:e},{:e},{:e},{:e},{},{},{},{:e},{:e},{}",
            case.kernel,
            case.radius,
            case.box_nodes,
            case.nodes(),
            r.force,
            r.velocity,
            r.velocity_halves[0],
            r.velocity_halves[1],
            r.mean_fluid_velocity,
            r.factor,
            r.radius_nominal_k,
            r.radius_hydrodynamic,
            r.sphere_distance,
            r.reynolds,
            r.steps
        )
        .ok();
        writeln!(
            md,
            "| {} | {} | {} | {} | {:.4e} | {:.4e} | {:.1e} | {:.4} | {:.4} | {:.4} | {:.3} | {:.1e} | {:.3} |",
            case.kernel,
            case.radius,
            case.box_nodes,
            case.nodes(),
            r.force,
            r.velocity,
            (r.velocity_halves[1] - r.velocity_halves[0]) / r.velocity,
            r.factor,
            r.radius_nominal_k / case.radius,
            r.radius_hydrodynamic / case.radius,
            r.radius_hydrodynamic - case.radius,
            r.sphere_distance,
            r.reynolds,
        )
        .ok();
    }
    write_atomic(&out.join("stokes-drag.csv"), csv.as_bytes())?;
    write_atomic(&out.join("stokes-drag.md"), md.as_bytes())?;
    Ok(md)
}

/// Mills, Qie, Dao, Lim & Suresh, Mech. Chem. Biosyst. 1 (2004) 169, the optical-tweezers
/// stretch of red cells: per force F (pN, on each end), the axial diameter's mean, lower and
/// upper bound, then the transverse diameter's (µm). Read off the paper's figure as
/// HemoCell digitised it (`examples/stretchCell/validation/reference-bounds.dat` of
/// UvaCsl/HemoCell, the experiment's scatter bounds and its centre line), forces rounded to
/// the pN; at F = 0 both diameters are the resting cell's (7.18–8.58 µm, centre 7.92).
// NOTE: 6.28 µm is a measured diameter, not τ
#[allow(clippy::approx_constant)]
pub const MILLS_2004: [[f64; 7]; 13] = [
    [0.0, 7.92, 7.18, 8.58, 7.92, 7.18, 8.58],
    [16.0, 9.26, 8.35, 10.10, 6.20, 5.58, 6.81],
    [19.0, 9.58, 8.70, 10.45, 6.28, 5.64, 6.92],
    [30.0, 10.53, 9.62, 11.39, 5.72, 5.13, 6.32],
    [38.0, 11.14, 10.08, 12.29, 5.44, 4.82, 5.99],
    [47.0, 11.86, 10.82, 12.97, 5.07, 4.29, 5.83],
    [67.0, 12.87, 11.88, 13.87, 4.64, 3.94, 5.36],
    [88.0, 13.77, 12.58, 14.98, 4.64, 4.00, 5.27],
    [109.0, 14.35, 12.87, 15.82, 4.60, 3.98, 5.23],
    [130.0, 15.19, 13.89, 16.62, 4.53, 3.88, 5.19],
    [151.0, 15.60, 14.43, 16.87, 4.35, 3.78, 4.99],
    [173.0, 16.07, 14.26, 17.88, 4.60, 4.08, 5.05],
    [193.0, 16.30, 14.49, 18.02, 4.39, 3.75, 4.94],
];

/// One force of the stretch study.
#[derive(Debug, Clone, PartialEq)]
pub struct StretchRow {
    /// The force on each end (pN).
    pub force_pn: f64,
    /// The cell's extent along x at the end (µm).
    pub axial: f64,
    /// Its extent along y (µm).
    pub transverse: f64,
    /// Steps taken.
    pub steps: u64,
    /// Whether every node came below the scene's velocity tolerance.
    pub converged: bool,
    /// Wall seconds of the run.
    pub seconds: f64,
}

/// The built-in `validation/stretch` pulled by `force_pn` on each end, run to equilibrium.
pub fn stretch_member(force_pn: f64, opts: &LoadOptions) -> Result<StretchRow, RunError> {
    use crate::overrides::Override;
    let f = force_pn * 1e-3;
    let set = [
        format!("loads[0].total=({f:?}, 0.0, 0.0)"),
        format!("loads[1].total=({:?}, 0.0, 0.0)", -f),
        "record.vtk=false".to_owned(),
    ];
    let overrides = set
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()
        .map_err(crate::SceneError::from)?;
    let src = SceneSource::find("validation/stretch")?.with_overrides(&overrides)?;
    let mut scene = load(&src, opts)?;
    let o = runner::run(&mut scene, None, &mut |_, _| {})?;
    let e = scene.sim.object_state(0).extent;
    Ok(StretchRow {
        force_pn,
        axial: e.x,
        transverse: e.y,
        steps: o.steps,
        converged: o.converged,
        seconds: o.wall_seconds,
    })
}

/// `validation/stretch`: the cell at every force of `forces_pn` (pN on each end) beside
/// [`MILLS_2004`] at the same force. Writes `stretch.csv` (`force_pN,axial_um,transverse_um`,
/// then the run's steps, convergence and seconds and the experiment's mean and bounds where it
/// has the force) and the plot `stretch.{png,svg}`.
pub fn stretch(out: &Path, opts: &LoadOptions, forces_pn: &[f64]) -> Result<String, RunError> {
    let mut csv = String::from(
        "force_pN,axial_um,transverse_um,steps,converged,seconds,mills_axial_um,mills_axial_lo_um,mills_axial_hi_um,mills_transverse_um,mills_transverse_lo_um,mills_transverse_hi_um\n",
    );
    let mut rows = Vec::new();
    let (mut within, mut compared) = (0usize, 0usize);
    for &f in forces_pn {
        let r = stretch_member(f, opts)?;
        let m = MILLS_2004.iter().find(|m| (m[0] - f).abs() < 0.5);
        write!(
            csv,
            "{f},{:.6},{:.6},{},{},{:.3}",
            r.axial, r.transverse, r.steps, r.converged, r.seconds
        )
        .ok();
        match m {
            Some(m) => {
                writeln!(
                    csv,
                    ",{},{},{},{},{},{}",
                    m[1], m[2], m[3], m[4], m[5], m[6]
                )
                .ok();
                if f > 0.0 {
                    compared += 2;
                    within += usize::from((m[2]..=m[3]).contains(&r.axial))
                        + usize::from((m[5]..=m[6]).contains(&r.transverse));
                }
            }
            None => {
                csv.push_str(",,,,,,\n");
            }
        }
        rows.push(r);
    }
    write_atomic(&out.join("stretch.csv"), csv.as_bytes())?;
    let ours = |pick: fn(&StretchRow) -> f64| rows.iter().map(|r| (r.force_pn, pick(r))).collect();
    let mills = |k: usize| MILLS_2004.iter().map(|m| (m[0], m[k])).collect();
    let curve = |label: &str, points: Vec<(f64, f64)>, markers: bool| Curve {
        label: label.into(),
        points,
        markers,
    };
    plot::write(
        &out.join("stretch"),
        &Figure {
            title: "Optical-tweezers stretch: rbc(level: 3) beside Mills et al. 2004",
            x_label: "force on each end (pN)",
            y_label: "diameter (µm)",
            curves: vec![
                curve("oif axial", ours(|r| r.axial), true),
                curve("oif transverse", ours(|r| r.transverse), true),
                curve("Mills 2004 axial, upper bound", mills(3), false),
                curve("Mills 2004 axial, centre", mills(1), false),
                curve("Mills 2004 axial, lower bound", mills(2), false),
                curve("Mills 2004 transverse, upper bound", mills(6), false),
                curve("Mills 2004 transverse, centre", mills(4), false),
                curve("Mills 2004 transverse, lower bound", mills(5), false),
            ],
        },
    )?;
    let unconverged = rows.iter().filter(|r| !r.converged).count();
    let seconds: f64 = rows.iter().map(|r| r.seconds).sum();
    Ok(format!(
        "stretch: {} forces, {within} of {compared} diameters inside the experiment's bounds, {unconverged} not converged, {seconds:.1} s of runs",
        rows.len()
    ))
}

/// The forces of the `validation/stretch` study (pN on each end): every force of
/// [`MILLS_2004`].
pub fn stretch_forces() -> Vec<f64> {
    MILLS_2004.iter().map(|m| m[0]).collect()
}
