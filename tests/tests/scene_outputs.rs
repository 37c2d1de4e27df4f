//! The output contract of DESIGN.md: `summary.json` keys, `series.csv`, `vtk/` with `.vtp`
//! per object per output step and a `.pvd` series, all well-formed; no temporary file left.
//! These scenes ask for ASCII VTK, which the checks here read as text; the default binary
//! files are read back by VTK itself in `scenarios/tests/python_readers.rs`.

use oif_scenarios::{LoadOptions, SceneSource, load, runner};
use serde_json::Value;
use std::path::Path;

const SCENE: &str = "(name: \"outputs\", objects: [\
    (name: \"a\", mesh: icosphere(level: 1), deform: [scale(factors: (1.3, 1.0, 0.8))], moduli: [local_area_proportional(kal: 1.0), volume_uniform(kv: 1.0)]), \
    (name: \"b\", mesh: tetrahedron, place: (translate: (3.0, 0.0, 0.0)), moduli: [stretching(ks: 1.0)])], \
    integrator: verlet(damping: 1.0), dt: 0.01, stop: steps(25), record: (series_every: 10, vtk_every: 10, vtk_format: ascii))";

/// A minimal XML well-formedness check: balanced tags, quoted attributes, one root.
fn check_xml(text: &str) -> Result<String, String> {
    let mut stack: Vec<String> = Vec::new();
    let mut root = None;
    let mut rest = text;
    while let Some(open) = rest.find('<') {
        let close = rest[open..].find('>').ok_or("unclosed `<`")? + open;
        let tag = &rest[open + 1..close];
        rest = &rest[close + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if !tag.matches('"').count().is_multiple_of(2) {
            return Err(format!("unbalanced quotes in <{tag}>"));
        }
        if let Some(name) = tag.strip_prefix('/') {
            let top = stack.pop().ok_or(format!("stray </{name}>"))?;
            if top != name.trim() {
                return Err(format!("</{name}> closes <{top}>"));
            }
        } else {
            let name = tag
                .split_whitespace()
                .next()
                .unwrap_or("")
                .trim_end_matches('/');
            if stack.is_empty() {
                if root.is_some() {
                    return Err("two root elements".into());
                }
                root = Some(name.to_owned());
            }
            if !tag.ends_with('/') {
                stack.push(name.to_owned());
            }
        }
    }
    if !stack.is_empty() {
        return Err(format!("unclosed {stack:?}"));
    }
    root.ok_or_else(|| "no element".into())
}

/// The whitespace-separated numbers of the `DataArray` called `name`.
fn data_array(text: &str, name: &str) -> Vec<f64> {
    let key = format!("Name=\"{name}\"");
    let at = text
        .find(&key)
        .unwrap_or_else(|| panic!("no DataArray {name}"));
    let start = text[at..].find('>').unwrap() + at + 1;
    let end = text[start..].find('<').unwrap() + start;
    text[start..end]
        .split_whitespace()
        .map(|w| w.parse().unwrap())
        .collect()
}

#[test]
fn a_run_writes_the_output_contract() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut scene = load(
        &SceneSource::from_text("outputs", SCENE.into()),
        &LoadOptions::default(),
    )
    .unwrap();
    let outcome = runner::run(&mut scene, Some(&out), &mut |_, _| {}).unwrap();
    assert_eq!(outcome.steps, 25);

    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "scene",
        "steps",
        "time",
        "wall_seconds",
        "converged",
        "effects",
        "effect_seconds",
        "objects",
    ] {
        assert!(summary.get(key).is_some(), "summary lacks `{key}`");
    }
    assert_eq!(summary["scene"], "outputs");
    assert_eq!(summary["steps"], 25);
    assert!((summary["time"].as_f64().unwrap() - 0.25).abs() < 1e-12);
    // A fixed end (`steps(25)`) has nothing to converge to: `null`, not `false`.
    assert_eq!(summary["converged"], Value::Null);
    assert_eq!(summary["status"], "done");
    let effects: Vec<&str> = summary["effects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(
        effects,
        [
            "a/quantities",
            "a/triangles[local_area_proportional+volume_uniform]",
            "b/edges[stretching]",
            "integrate/verlet"
        ]
    );
    for e in &effects {
        assert!(summary["effect_seconds"][e].as_f64().unwrap() >= 0.0);
    }
    let objects = summary["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 2);
    for key in [
        "name",
        "nodes",
        "triangles",
        "centroid",
        "centroid_displacement",
        "velocity",
        "extent",
        "area",
        "volume",
        "area_error",
        "volume_error",
        "mean_quality",
        "min_quality",
        "mean_sphere_distance",
        "energies",
    ] {
        assert!(objects[0].get(key).is_some(), "object lacks `{key}`");
    }
    assert_eq!(objects[0]["nodes"], 42);
    assert_eq!(objects[0]["triangles"], 80);
    assert_eq!(objects[1]["nodes"], 4);
    // The icosphere's rest shape is a sphere, the tetrahedron's is not.
    assert!(objects[0]["mean_sphere_distance"].as_f64().unwrap() > 0.0);
    assert!(objects[1]["mean_sphere_distance"].is_null());
    assert!(objects[0]["energies"]["volume_uniform"].as_f64().unwrap() >= 0.0);
    // Proportional local area and volume are force-free: the centroid stays put.
    for d in objects[0]["centroid_displacement"].as_array().unwrap() {
        assert!(d.as_f64().unwrap().abs() < 1e-12);
    }

    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let lines: Vec<&str> = series.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(&header[..4], ["step", "time", "max_force", "max_velocity"]);
    assert!(header.contains(&"a.energy.local_area_proportional"));
    let per_object = [
        "area",
        "volume",
        "centroid_x",
        "centroid_y",
        "centroid_z",
        "mean_quality",
        "min_quality",
        "velocity_x",
        "velocity_y",
        "velocity_z",
        "extent_x",
        "extent_y",
        "extent_z",
        "area_error",
        "volume_error",
    ];
    for o in ["a", "b"] {
        let at = header
            .iter()
            .position(|h| *h == format!("{o}.area"))
            .unwrap();
        let names: Vec<String> = per_object.iter().map(|c| format!("{o}.{c}")).collect();
        assert_eq!(header[at..at + per_object.len()], names, "{o}");
    }
    // The deformed icosphere starts 1.3 × 1.0 × 0.8 its diameter 2, at rest.
    let row0: Vec<f64> = lines[1].split(',').map(|v| v.parse().unwrap()).collect();
    let col = |name: &str| row0[header.iter().position(|h| *h == name).unwrap()];
    for (axis, f) in [("x", 1.3), ("y", 1.0), ("z", 0.8)] {
        let e = col(&format!("a.extent_{axis}"));
        assert!((e - 2.0 * f).abs() < 1e-12, "{axis}: {e}");
        assert_eq!(col(&format!("a.velocity_{axis}")), 0.0);
    }
    // The rest shape is the sphere: scaling by 1.3 × 1.0 × 0.8 scales the volume by 1.04 and
    // grows the area.
    assert!((col("a.volume_error") - 0.04).abs() < 1e-12);
    assert!(col("a.area_error") > 0.0);
    assert!(col("b.area_error").abs() < 1e-15);
    // Steps 0, 10, 20 and the last, 25.
    let steps: Vec<&str> = lines[1..]
        .iter()
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(steps, ["0", "10", "20", "25"]);
    for l in &lines[1..] {
        assert_eq!(l.split(',').count(), header.len());
    }

    let vtk = out.join("vtk");
    for (object, triangles, nodes) in [("a", 80, 42), ("b", 4, 4)] {
        let pvd = std::fs::read_to_string(vtk.join(format!("{object}.pvd"))).unwrap();
        assert_eq!(check_xml(&pvd).unwrap(), "VTKFile");
        let files: Vec<&str> = pvd
            .split("file=\"")
            .skip(1)
            .map(|s| s.split('"').next().unwrap())
            .collect();
        assert_eq!(files.len(), 4, "steps 0, 10, 20, 25");
        for f in files {
            let text = std::fs::read_to_string(vtk.join(f)).unwrap();
            assert_eq!(check_xml(&text).unwrap(), "VTKFile");
            assert!(text.contains("type=\"PolyData\""));
            assert_eq!(data_array(&text, "points").len(), 3 * nodes);
            assert_eq!(data_array(&text, "force").len(), 3 * nodes);
            let q = data_array(&text, "quality");
            assert_eq!(q.len(), triangles);
            assert!(q.iter().all(|&q| q > 0.0 && q <= 1.0 + 1e-12));
            assert_eq!(data_array(&text, "connectivity").len(), 3 * triangles);
            assert_eq!(
                data_array(&text, "offsets").last().copied(),
                Some(3.0 * triangles as f64)
            );
        }
    }
    assert_no_temporaries(&out);
}

fn assert_no_temporaries(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            assert_no_temporaries(&p);
        } else {
            assert!(
                !p.to_string_lossy().ends_with(".tmp"),
                "left {}",
                p.display()
            );
        }
    }
}

#[test]
fn the_xml_check_can_fail() {
    assert!(check_xml("<a><b></a></b>").is_err());
    assert!(check_xml("<a x=\"1></a>").is_err());
    assert!(check_xml("<a/><b/>").is_err());
    assert_eq!(check_xml("<?xml?><a><b/></a>").unwrap(), "a");
}

/// The value of attribute `name` of the first element that has it.
fn attribute<'a>(text: &'a str, name: &str) -> &'a str {
    let key = format!(" {name}=\"");
    let at = text.find(&key).unwrap_or_else(|| panic!("no {name}")) + key.len();
    &text[at..at + text[at..].find('"').unwrap()]
}

#[test]
fn a_fluid_run_writes_image_data_and_the_fluid_summary() {
    // A Couette cell with a sphere obstacle: 5 x 7 x 3 nodes, agrid 0.5.
    let text = "(name: \"fluid-outputs\", \
        fluid: (grid: (5, 7, 3), agrid: 0.5, tau: 0.05, density: 2.0, kinematic_viscosity: 1.0, body_force_density: (0.0, 0.0, 0.01), precision: f32), \
        boundaries: [(shape: wall(normal: (0.0, 1.0, 0.0), offset: 0.5)), \
                     (shape: wall(normal: (0.0, -1.0, 0.0), offset: -3.0), velocity: (0.2, 0.0, 0.0)), \
                     (shape: sphere(center: (1.25, 1.75, 0.75), radius: 0.3))], \
        stop: steps(30), record: (series_every: 10, vtk_every: 20, vtk_format: ascii))";
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut scene = load(
        &SceneSource::from_text("fluid-outputs", text.into()),
        &LoadOptions::default(),
    )
    .unwrap();
    let report = scene.sim.fluid().unwrap().report.clone();
    runner::run(&mut scene, Some(&out), &mut |_, _| {}).unwrap();

    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["effects"], serde_json::json!(["fluid/lb"]));
    assert!(summary["effect_seconds"]["fluid/lb"].as_f64().unwrap() >= 0.0);
    assert_eq!(summary["objects"], serde_json::json!([]));
    let f = &summary["fluid"];
    for key in [
        "grid",
        "agrid",
        "tau",
        "density",
        "kinematic_viscosity",
        "body_force_density",
        "mass",
        "max_velocity",
    ] {
        assert!(f.get(key).is_some(), "fluid lacks `{key}`");
    }
    assert_eq!(f["grid"], serde_json::json!([5, 7, 3]));
    assert_eq!(f["agrid"], 0.5);
    assert_eq!(f["tau"], 0.05);
    assert_eq!(f["body_force_density"], serde_json::json!([0.0, 0.0, 0.01]));
    assert_eq!(f["precision"], "f32");
    assert_eq!(f["lb_steps"], 30);
    // Mass: density × fluid volume, conserved to f32 rounding.
    let mass = f["mass"].as_f64().unwrap();
    let expected = 2.0 * report.fluid_nodes as f64 * 0.125;
    assert!(
        (mass - expected).abs() < 1e-5 * expected,
        "{mass} vs {expected}"
    );
    // The moving wall drags the fluid: some speed, below the wall's.
    let umax = f["max_velocity"].as_f64().unwrap();
    assert!(umax > 1e-3 && umax < 0.2, "{umax}");

    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let header: Vec<&str> = series.lines().next().unwrap().split(',').collect();
    assert!(header.contains(&"fluid.mass") && header.contains(&"fluid.max_velocity"));

    let vtk = out.join("vtk");
    let pvd = std::fs::read_to_string(vtk.join("fluid.pvd")).unwrap();
    assert_eq!(check_xml(&pvd).unwrap(), "VTKFile");
    let files: Vec<&str> = pvd
        .split("file=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap())
        .collect();
    assert_eq!(
        files,
        [
            "fluid_00000000.vti",
            "fluid_00000020.vti",
            "fluid_00000030.vti"
        ]
    );
    let n = 5 * 7 * 3;
    for file in files {
        let text = std::fs::read_to_string(vtk.join(file)).unwrap();
        assert_eq!(check_xml(&text).unwrap(), "VTKFile");
        assert!(text.contains("type=\"ImageData\""));
        assert_eq!(attribute(&text, "WholeExtent"), "0 4 0 6 0 2");
        assert_eq!(attribute(&text, "Spacing"), "5e-1 5e-1 5e-1");
        assert_eq!(attribute(&text, "Origin"), "2.5e-1 2.5e-1 2.5e-1");
        assert_eq!(data_array(&text, "velocity").len(), 3 * n);
        let rho = data_array(&text, "density");
        assert_eq!(rho.len(), n);
        assert!(rho.iter().all(|r| (r - 2.0).abs() < 1e-2), "{rho:?}");
        let flags = data_array(&text, "boundary");
        assert_eq!(flags.len(), n);
        assert_eq!(
            flags.iter().filter(|b| **b != 0.0).count(),
            report.boundary_nodes
        );
        // The sphere (boundary 3) holds the node at (2, 3, 1), x fastest.
        assert_eq!(flags[2 + 5 * (3 + 7)], 3.0);
        // Boundary nodes report their wall velocity: the moving wall's 0.2 along x.
        let u = data_array(&text, "velocity");
        let top = 3 * (5 * 6);
        assert_eq!(flags[5 * 6], 2.0);
        assert!((u[top] - 0.2).abs() < 1e-12 && u[top + 1] == 0.0 && u[top + 2] == 0.0);
    }
    assert!(!out.join("profile.csv").exists());
    assert_no_temporaries(&out);
}

#[test]
fn a_membrane_run_has_a_null_fluid() {
    let mut scene = load(
        &SceneSource::from_text("outputs", SCENE.into()),
        &LoadOptions::default(),
    )
    .unwrap();
    let s = oif_scenarios::output::summary(&scene, 0.0, false);
    assert!(s["fluid"].is_null());
    runner::run(&mut scene, None, &mut |_, _| {}).unwrap();
}

#[test]
fn a_vtk_write_error_on_the_writer_thread_is_the_runs_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    std::fs::create_dir_all(&out).unwrap();
    // A file where the `vtk/` folder should go: every frame's write fails.
    std::fs::write(out.join("vtk"), "not a folder").unwrap();
    let mut scene = load(
        &SceneSource::from_text("outputs", SCENE.into()),
        &LoadOptions::default(),
    )
    .unwrap();
    let e = runner::run(&mut scene, Some(&out), &mut |_, _| {}).unwrap_err();
    assert!(
        matches!(&e, oif_scenarios::RunError::Write { path, .. } if path.starts_with(out.join("vtk"))),
        "{e}"
    );
    assert_eq!(e.exit_code(), 1);
}
