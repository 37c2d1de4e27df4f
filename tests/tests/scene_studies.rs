//! The study machinery on small members of each family: the files a study writes, and the
//! physics they must show (not today's numbers).

use oif_scenarios::LoadOptions;
use oif_scenarios::studies;

fn rows(csv: &str) -> Vec<Vec<f64>> {
    csv.lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|w| w.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect()
}

#[test]
fn triangle_sweep_writes_its_table_and_plots_and_proportional_keeps_the_shape() {
    let dir = tempfile::tempdir().unwrap();
    studies::triangle_sweep(dir.path(), &LoadOptions::default(), 45.0).unwrap();
    let csv = std::fs::read_to_string(dir.path().join("triangle-sweep.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "phi_deg,initial_area,q_initial,q_uniform,q_proportional"
    );
    let r = rows(&csv);
    assert_eq!(r.len(), 9);
    let s0 = 3f64.sqrt() / 4.0;
    for row in &r {
        let (phi, area, q0, qu, qp) = (row[0], row[1], row[2], row[3], row[4]);
        let expected_area = 0.5 * (3f64.sqrt() / 2.0 + 0.5 * phi.to_radians().sin());
        assert!((area - expected_area).abs() < 1e-12, "φ = {phi}");
        // The proportional law relaxes through similar triangles: Q_T is kept.
        assert!((qp - q0).abs() < 1e-6, "φ = {phi}: {qp} vs {q0}");
        if (area - s0).abs() < 1e-12 {
            // Already at rest area: nothing moves.
            assert!((qu - q0).abs() < 1e-12);
        }
    }
    for ext in ["png", "svg"] {
        let p = dir.path().join(format!("triangle-sweep.{ext}"));
        assert!(
            std::fs::metadata(&p).unwrap().len() > 1000,
            "{}",
            p.display()
        );
    }
    let svg = std::fs::read_to_string(dir.path().join("triangle-sweep.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
}

#[test]
fn sphere_relaxation_of_a_uniform_inflation_returns_near_the_sphere() {
    let dir = tempfile::tempdir().unwrap();
    let md = studies::sphere_relaxation(dir.path(), &LoadOptions::default(), 1, &[[1.2, 1.2, 1.2]])
        .unwrap();
    assert!(md.starts_with("| deformation | law |"));
    let csv = std::fs::read_to_string(dir.path().join("sphere-relaxation.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "deformation,law,mean_quality,mean_sphere_distance,steps"
    );
    assert_eq!(lines.len(), 3);
    for l in &lines[1..] {
        let w: Vec<&str> = l.split(',').collect();
        assert_eq!(w[0], "1.2x1.2x1.2");
        let distance: f64 = w[3].parse().unwrap();
        // Started 0.2 from the unit sphere.
        assert!(distance < 0.02, "{l}");
    }
    assert!(dir.path().join("sphere-relaxation.md").exists());
}

#[test]
fn sphere_relaxation_in_a_stationary_fluid_returns_near_the_sphere_and_stops_moving() {
    let dir = tempfile::tempdir().unwrap();
    studies::sphere_relaxation_in_fluid(dir.path(), &LoadOptions::default(), 1, &[[1.2, 1.2, 1.2]])
        .unwrap();
    let csv = std::fs::read_to_string(dir.path().join("sphere-relaxation-fluid.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3, "{csv}");
    for l in &lines[1..] {
        let w: Vec<&str> = l.split(',').collect();
        let distance: f64 = w[3].parse().unwrap();
        let steps: u64 = w[4].parse().unwrap();
        // Started 0.2 from the unit sphere; the fluid passed the membrane as it shrank back, and
        // every node came to rest (max |v| < 1e-5) before the step cap.
        assert!(distance < 0.02, "{l}");
        assert!(steps < 20_000, "{l}");
    }
}

#[test]
fn strain_softening_matches_the_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    let report = studies::strain_softening(dir.path(), &LoadOptions::default(), 10).unwrap();
    let csv = std::fs::read_to_string(dir.path().join("strain-softening.csv")).unwrap();
    assert_eq!(csv.lines().next().unwrap(), "tau,force,closed_form");
    let r = rows(&csv);
    assert_eq!(r.len(), 11);
    assert_eq!(r[0][1], 0.0);
    for row in &r {
        assert!(
            (row[1] - row[2]).abs() <= 1e-12 * row[2].max(1.0),
            "{row:?}"
        );
    }
    assert!(report.contains("largest"));
}

#[test]
fn the_exponential_fit_recovers_a_known_relaxation() {
    let t: Vec<f64> = (0..20).map(|k| 28.0 + 8.0 * k as f64).collect();
    let y: Vec<f64> = t.iter().map(|&t| 3.0 * (-0.013 * t).exp() + 24.0).collect();
    let (rate, a, d) = studies::fit_exponential(&t, &y);
    assert!((rate - 0.013).abs() < 1e-6, "{rate}");
    assert!((d - 24.0).abs() < 1e-6 && (a - 3.0).abs() < 1e-4, "{a} {d}");
}

#[test]
fn diameter_is_the_largest_node_distance() {
    use oif_core::Vec3;
    let x = [
        Vec3::zeros(),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 3.0, 4.0),
    ];
    assert_eq!(studies::diameter(&x), 26f64.sqrt());
}

#[test]
fn every_builtin_scene_loads() {
    for name in oif_scenarios::scene::builtin_names() {
        let src = oif_scenarios::SceneSource::find(name).unwrap();
        oif_scenarios::load(&src, &LoadOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn paper_tetrahedron_uniform_drifts_and_proportional_stays() {
    let drift = |name: &str| {
        let src = oif_scenarios::SceneSource::find(name).unwrap();
        let mut s = oif_scenarios::load(&src, &LoadOptions::default()).unwrap();
        let o = oif_scenarios::runner::run(&mut s, None, &mut |_, _| {}).unwrap();
        assert!(o.converged, "{name} did not converge");
        (s.sim.object_state(0).centroid - s.sim.objects()[0].initial_centroid).norm()
    };
    let uniform = drift("paper/tetrahedron-uniform");
    let proportional = drift("paper/tetrahedron-proportional");
    assert!(uniform > 1e-2, "uniform moved the centroid by {uniform}");
    assert!(
        proportional < 1e-12,
        "proportional moved it by {proportional}"
    );
}

#[test]
fn scenes_md_lists_every_builtin_scene_with_a_link_to_its_file() {
    let docs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs");
    let doc = std::fs::read_to_string(docs.join("SCENES.md")).unwrap();
    let table = &doc[doc
        .find("## Built-in scenes")
        .expect("a built-in scenes section")..];
    for (name, text) in oif_scenarios::scene::BUILTIN {
        let row = table
            .lines()
            .find(|l| l.starts_with(&format!("| `{name}` |")))
            .unwrap_or_else(|| panic!("SCENES.md lists no `{name}`"));
        let link = format!("](../scenarios/scenes/{name}.ron)");
        assert!(
            row.contains(&link),
            "{name}: the row links no {link}: {row}"
        );
        // The linked file is the one compiled in.
        let file = std::fs::read_to_string(docs.join(format!("../scenarios/scenes/{name}.ron")))
            .unwrap_or_else(|e| panic!("{name}: the linked file does not read: {e}"));
        assert_eq!(
            &file, text,
            "{name}: the linked file is not the built-in scene"
        );
    }
    let rows = table.lines().filter(|l| l.starts_with("| `")).count();
    assert_eq!(
        rows,
        oif_scenarios::scene::BUILTIN.len(),
        "one row per built-in scene"
    );
}

/// The capsule-in-shear study on a small capsule (a = 4, icosphere level 3, an 8a gap) at one
/// capillary number: the files it writes, a steady D, the long axis tilted into the extensional
/// quadrant (0°, 45°], and D within [0.9, 1.25] of the small-deformation line (25/12) Ca.
/// The band (docs/COUPLING.md, "Capsule in shear"): at Ca = 0.025 the theory's own O(Ca²)
/// error, the bending stabiliser and the icosphere's ~1 % stiffer springs each lower D by a
/// few per cent, so a D below 0.9 of the line is a wrong force or viscosity; the immersed
/// boundary's kernel widens the capsule by a fraction of a lattice unit δ (D ∝ a_eff/a, so
/// +δ/a: +25 % for δ = 1 at a = 4) and the walls at 4a from the centre add a few per cent,
/// so above 1.25 the coupling or the moduli are off. Measured: 1.079 (a = 4), 1.014 (a = 6).
#[test]
fn capsule_shear_small_capsule_is_steady_tilted_and_near_the_small_deformation_line() {
    use oif_scenarios::studies::{ShearSetup, capsule_shear, small_deformation};
    let setup = ShearSetup {
        radius: 4.0,
        level: 3,
        length: 24,
        gap: 32,
        window: 2.0,
        max_strain: 8.0,
        ..ShearSetup::COARSE
    };
    let ca = 0.025;
    let dir = tempfile::tempdir().unwrap();
    let md = capsule_shear(dir.path(), &LoadOptions::default(), &setup, &[ca]).unwrap();
    assert!(md.contains("| Ca | G_s | D |"), "{md}");
    let csv = std::fs::read_to_string(dir.path().join("capsule-shear.csv")).unwrap();
    assert!(
        csv.starts_with("ca,gs,deformation,small_deformation,ratio,oscillation,angle_deg,steady,")
    );
    let line = csv.lines().nth(1).unwrap();
    let w: Vec<&str> = line.split(',').collect();
    let (d, theory, angle, steady) = (
        w[2].parse::<f64>().unwrap(),
        w[3].parse::<f64>().unwrap(),
        w[6].parse::<f64>().unwrap(),
        w[7],
    );
    println!("capsule in shear, a = 4, Ca = {ca}: {line}");
    assert!((theory - small_deformation(ca)).abs() < 1e-6, "{line}");
    assert_eq!(steady, "true", "{line}");
    assert!(angle > 0.0 && angle <= 45.0, "angle {angle}°: {line}");
    assert!(
        (0.9..=1.25).contains(&(d / theory)),
        "D = {d} against (25/12) Ca = {theory}: {line}"
    );
    let hist = std::fs::read_to_string(dir.path().join("capsule-shear-history.csv")).unwrap();
    let first: Vec<f64> = rows(&hist)[0].clone();
    assert!(
        first[2].abs() < 1e-12,
        "the capsule starts as a sphere: {first:?}"
    );
    for stem in ["capsule-shear", "capsule-shear-history"] {
        for ext in ["png", "svg"] {
            let p = dir.path().join(format!("{stem}.{ext}"));
            assert!(
                std::fs::metadata(&p).unwrap().len() > 1000,
                "{}",
                p.display()
            );
        }
    }
}

/// The built-in `paper/capsule-shear` is the study's Ca = 0.1 member: every `key: number` of
/// the generated scene appears in the file.
#[test]
fn builtin_capsule_shear_is_the_studys_ca_0_1_member() {
    use oif_scenarios::studies::{ShearSetup, capsule_shear_scene};
    let generated = capsule_shear_scene(&ShearSetup::COARSE, 0.1);
    let (_, builtin) = oif_scenarios::scene::BUILTIN
        .iter()
        .find(|(n, _)| *n == "paper/capsule-shear")
        .unwrap();
    let mut checked = 0;
    for piece in generated.split([',', ')', '[', ']']) {
        if let Some((head, value)) = piece.trim().rsplit_once(": ")
            && value.trim_start_matches('(').parse::<f64>().is_ok()
        {
            let key = head
                .rsplit(|c: char| !(c.is_alphanumeric() || c == '_'))
                .next()
                .unwrap();
            let needle = format!("{key}: {value}");
            assert!(builtin.contains(&needle), "`{needle}` missing");
            checked += 1;
        }
    }
    assert!(checked >= 18, "only {checked} numbers compared");
    oif_scenarios::load(
        &oif_scenarios::SceneSource::from_text("paper/capsule-shear", generated),
        &LoadOptions::default(),
    )
    .unwrap();
}

#[test]
fn stokes_drag_of_a_small_capsule_gives_a_hydrodynamic_radius_near_its_radius() {
    use oif_integrators::coupling::kernels::KernelChoice;
    // Hasimoto's factor in its a/L form (1 − 2.837 a/L + 4.19 (a/L)³ − 27.4 (a/L)⁶)⁻¹.
    let x: f64 = 1.0 / 8.0;
    let k = studies::hasimoto_factor(studies::volume_fraction(1.0, 8.0));
    assert!((1.0 / k - (1.0 - 2.8373 * x + 4.1888 * x.powi(3) - 27.36 * x.powi(6))).abs() < 1e-4);
    // The self-consistent radius inverts the drag law.
    let r = studies::hydrodynamic_radius(
        6.0 * std::f64::consts::PI
            * 0.5
            * 3.3
            * 1e-3
            * studies::hasimoto_factor(studies::volume_fraction(3.3, 20.0)),
        0.5,
        1e-3,
        20.0,
    );
    assert!((r - 3.3).abs() < 1e-9, "{r}");
    // The smallest member of the study's family in a smaller box (L/a = 6), every kernel:
    // the full study (`oif study coupling/stokes-drag`) is too slow for a test.
    let mut radii = Vec::new();
    for kernel in KernelChoice::ALL {
        let case = studies::DragCase {
            kernel,
            radius: 3.0,
            box_nodes: 18,
            level: 2,
        };
        let r = studies::drag_run(&case, &LoadOptions::default()).unwrap();
        println!(
            "{kernel}: a = 3, L = 18: U = {:.4e}, halves {:.4e} {:.4e}, a_h/a = {:.4} (nominal K: {:.4}), shape {:.1e}",
            r.velocity,
            r.velocity_halves[0],
            r.velocity_halves[1],
            r.radius_hydrodynamic / case.radius,
            r.radius_nominal_k / case.radius,
            r.sphere_distance
        );
        // The capsule kept its shape, reached its terminal speed (the two halves of the
        // window agree to 1 %), and the fluid as a whole stays at rest (zero total force).
        assert!(r.sphere_distance < 1e-3, "{r:?}");
        let drift = (r.velocity_halves[1] - r.velocity_halves[0]).abs() / r.velocity;
        assert!(drift < 0.01, "{r:?}");
        assert!(r.mean_fluid_velocity.abs() < 1e-6 * r.velocity, "{r:?}");
        // The kernel spreads the membrane over ±w (its half-width: 1, 1.5, 2 lattice units), so
        // the sphere the fluid sees is larger than a and smaller than a + w.
        let w = match kernel {
            KernelChoice::Trilinear => 1.0,
            KernelChoice::Roma3 => 1.5,
            KernelChoice::Peskin4 => 2.0,
        };
        assert!(
            r.radius_hydrodynamic > case.radius && r.radius_hydrodynamic < case.radius + w,
            "{kernel}: a_h = {}: {r:?}",
            r.radius_hydrodynamic
        );
        radii.push(r.radius_hydrodynamic);
    }
    // A wider kernel, a larger hydrodynamic radius (MODEL §5, Krüger, Varnik & Raabe 2011).
    assert!(radii[0] < radii[1] && radii[1] < radii[2], "{radii:?}");
}

#[test]
fn the_stretch_study_pulls_the_cell_longer_and_thinner_beside_the_experiment() {
    // The CI form of `oif study validation/stretch`: two of its thirteen forces.
    let dir = tempfile::tempdir().unwrap();
    let report = studies::stretch(dir.path(), &LoadOptions::default(), &[0.0, 38.0]).unwrap();
    assert!(report.contains("2 forces"), "{report}");
    let csv = std::fs::read_to_string(dir.path().join("stretch.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.starts_with("force_pN,axial_um,transverse_um,"),
        "{header}"
    );
    let r = rows(&csv);
    assert_eq!(r.len(), 2);
    // At rest: the cell's diameter, 2 R0 = 7.82 µm, both ways.
    assert!(
        (r[0][1] - 7.82).abs() < 1e-9 && (r[0][2] - 7.82).abs() < 1e-9,
        "{csv}"
    );
    // Pulled: longer along the pull, thinner across, converged.
    assert!(r[1][1] > 8.0 && r[1][2] < 7.6, "{csv}");
    assert!(csv.lines().nth(2).unwrap().contains(",true,"), "{csv}");
    // The experiment's columns at 38 pN, its bounds around its centre line.
    assert_eq!(&r[1][6..12], &[11.14, 10.08, 12.29, 5.44, 4.82, 5.99]);
    for m in studies::MILLS_2004 {
        assert!(
            m[2] <= m[1] && m[1] <= m[3] && m[5] <= m[4] && m[4] <= m[6],
            "{m:?}"
        );
    }
    for ext in ["png", "svg"] {
        assert!(dir.path().join(format!("stretch.{ext}")).is_file());
    }
}
