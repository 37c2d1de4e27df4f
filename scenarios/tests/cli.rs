//! The `oif` binary end to end: the README's main command (`oif run`, the built-in default
//! scene, shortened with `--steps`), `check`, `plan`, `list`, and the exit statuses 2
//! (invalid input) and 3 (unstable).

use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::{oif, text};

#[test]
fn readme_main_command_runs_the_default_scene_and_prints_where_its_files_are() {
    // The README's command without `--steps` runs 5000 steps (about half a minute in
    // release); a shortened run checks the same outputs in a debug build.
    let dir = tempfile::tempdir().unwrap();
    let o = oif(&["run", "--out", "default-out", "--steps", "3"], dir.path());
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let out = dir.path().join("default-out");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["scene"], "default");
    assert_eq!(summary["steps"], 3);
    let objects = summary["objects"].as_array().unwrap();
    let names: Vec<&str> = objects
        .iter()
        .map(|o| o["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["uniform", "proportional"]);
    for o in objects {
        assert_eq!(o["nodes"], 670);
    }
    let effects: Vec<&str> = summary["effects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap())
        .collect();
    for e in [
        "uniform/walls[soft_sphere]",
        "proportional/walls[soft_sphere]",
        "coupling/immersed_boundary/spread",
        "fluid/lb",
        "coupling/immersed_boundary/carry",
    ] {
        assert!(effects.contains(&e), "{e} not in {effects:?}");
    }
    // The run prints where the ParaView collections and the picture are, and they are there.
    for f in [
        "vtk/uniform.pvd",
        "vtk/proportional.pvd",
        "vtk/fluid.pvd",
        "outlines.png",
        "outlines.svg",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
        let printed = Path::new("default-out").join(f);
        assert!(
            t.contains(&printed.display().to_string()),
            "{f} not printed:\n{t}"
        );
    }
    assert!(out.join("outlines.csv").exists());
    assert!(t.contains("the run ended before t = [200.0, 600.0]"), "{t}");
}

#[test]
fn the_former_default_scene_relaxes_both_spheres() {
    let dir = tempfile::tempdir().unwrap();
    let o = oif(&["run", "paper/sphere-3x2x1", "--out", "s"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let out = dir.path().join("s");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["scene"], "paper/sphere-3x2x1");
    let objects = summary["objects"].as_array().unwrap();
    for o in objects {
        assert_eq!(o["nodes"], 642);
        // Relaxation from 3×2×1 moves nodes back toward the sphere: started at a mean distance
        // well above 0.3.
        let d = o["mean_sphere_distance"].as_f64().unwrap();
        assert!(d > 0.0 && d < 0.3, "{d}");
    }
    assert_eq!(
        summary["effects"],
        serde_json::json!([
            "uniform/triangles[local_area_uniform]",
            "proportional/triangles[local_area_proportional]",
            "integrate/overdamped"
        ])
    );
    assert!(out.join("series.csv").exists());
    assert!(out.join("vtk").join("uniform.pvd").exists());
    assert!(out.join("vtk").join("proportional.pvd").exists());
    // No `outlines` in its record: no picture.
    assert!(!out.join("outlines.png").exists());
}

#[test]
fn check_plan_and_list_describe_scenes() {
    let dir = tempfile::tempdir().unwrap();
    let o = oif(&["check", "espresso/sphere393-ks"], dir.path());
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("estimated stable dt"), "{t}");
    // The cheap per-node bound (≈ 0.18) would warn about dt = 0.4; the stability analysis
    // predicts ≈ 0.51 (docs/STABILITY.md: bisected 0.49) and replaces that warning.
    assert!(t.contains("stability analysis"), "{t}");
    assert!(t.contains("scene: predicted stable dt"), "{t}");
    assert!(!t.contains("warning: dt = 0.4 is above"), "{t}");
    assert!(t.contains("sphere393/quantities") && t.contains("reductions: area, volume"));

    let o = oif(&["plan", "paper/tetrahedron-uniform"], dir.path());
    let t = text(&o);
    assert!(
        t.contains("tetrahedron/triangles[local_area_uniform]  forces")
            && t.contains("integrate/overdamped")
    );
    assert!(!t.contains("quantities"), "{t}");

    let o = oif(&["list", "moduli"], dir.path());
    let t = text(&o);
    for name in oif_forces::registered() {
        assert!(t.contains(name), "{name} missing from\n{t}");
    }
    let o = oif(&["list", "scenes"], dir.path());
    let t = text(&o);
    for name in oif_scenarios::scene::builtin_names() {
        assert!(t.contains(name));
    }
    let o = oif(&["list", "couplings"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    let names: Vec<&str> = t
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert_eq!(names, ["friction", "immersed_boundary"], "{t}");
}

#[test]
fn scenes_md_shows_the_plan_that_oif_plan_prints() {
    let dir = tempfile::tempdir().unwrap();
    let o = oif(&["plan", "espresso/sphere393-ks"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let printed = String::from_utf8_lossy(&o.stdout);
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/SCENES.md"))
            .unwrap();
    assert!(
        doc.contains(&format!("```text\n{printed}```")),
        "docs/SCENES.md shows another plan than `oif plan espresso/sphere393-ks`:\n{printed}"
    );
}

#[test]
fn invalid_input_exits_2_with_location_and_unstable_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.ron"),
        "(objects: [(name: \"c\", mesh: tetrahedron, moduli: [bendin(kb: 1.0)])],\n integrator: overdamped(), dt: 0.1, stop: steps(1))\n",
    )
    .unwrap();
    let o = oif(&["run", "bad.ron"], dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("bad.ron:1:") && t.contains("`bendin`") && t.contains("bending"),
        "{t}"
    );

    let o = oif(&["run", "no-such-scene"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("paper/tetrahedron-uniform"));

    std::fs::write(
        dir.path().join("unstable.ron"),
        "(objects: [(name: \"cell\", mesh: icosphere(level: 2), deform: [scale(factors: (1.3, 1.0, 0.8))], \
         moduli: [stretching(ks: 1.0)])], integrator: verlet(), dt: 20.0, stop: steps(100))\n",
    )
    .unwrap();
    let o = oif(&["run", "unstable.ron", "--out", "u"], dir.path());
    let t = text(&o);
    assert_eq!(o.status.code(), Some(3), "{t}");
    assert!(
        t.contains("numerically unstable at step") && t.contains("`cell`"),
        "{t}"
    );
    assert!(dir.path().join("u").join("summary.json").exists());
}

#[test]
fn check_prints_the_fluid_conversion_tau_mach_and_walls() {
    let dir = tempfile::tempdir().unwrap();
    let o = oif(&["check", "lb/channel-constriction"], dir.path());
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    for want in [
        "fluid/lb",
        "lattice units: length agrid = 1 µm, time tau = 0.05 µs",
        "u_lb = u × 5.000000e-2",
        "tau+ = 0.725000",
        "Mach",
        "wall y = 8 (solid on the + side",
        "wall x = 30",
    ] {
        assert!(t.contains(want), "`{want}` missing from\n{t}");
    }
    // No membranes: no stability estimate for them.
    assert!(!t.contains("estimated stable dt"), "{t}");

    std::fs::write(
        dir.path().join("slow.ron"),
        "(fluid: (grid: (4, 4, 4), agrid: 1.0, tau: 1.0, density: 1.0,\n kinematic_viscosity: -1.0), stop: steps(1))\n",
    )
    .unwrap();
    let o = oif(&["check", "slow.ron"], dir.path());
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("slow.ron:2:2") && t.contains("must exceed 1/2"),
        "{t}"
    );
}

#[test]
fn bench_lb_prints_mlups_and_bytes_per_cell() {
    let dir = tempfile::tempdir().unwrap();
    let o = oif(
        &[
            "bench",
            "lb",
            "--size",
            "8",
            "--precision",
            "f32",
            "--threads",
            "1",
            "--steps",
            "4",
        ],
        dir.path(),
    );
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("f32 N=8") && t.contains("MLUPS") && t.contains("77 B/cell held"),
        "{t}"
    );
    let o = oif(&["bench", "lb", "--precision", "f16"], dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("expected f64 or f32"));
}

/// What a crash looks like: Rust's panic message, or the status of a panic or an abort.
fn assert_no_crash(o: &Output) {
    let t = text(o);
    assert!(!t.contains("panicked"), "{t}");
    assert!(
        matches!(o.status.code(), Some(0..=3)),
        "status {:?}: {t}",
        o.status
    );
}

#[test]
fn a_grid_larger_than_the_memory_limit_is_refused_with_the_estimate() {
    // `grid: (1000, 1000, 1000)` aborted `oif check` on a 152 GB allocation.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("huge.ron"),
        "(fluid: (grid: (1000, 1000, 1000), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1), stop: steps(1))\n",
    )
    .unwrap();
    for cmd in ["check", "run"] {
        let o = oif(&[cmd, "huge.ron", "--max-memory", "4G"], dir.path());
        let t = text(&o);
        assert_no_crash(&o);
        assert_eq!(o.status.code(), Some(2), "{t}");
        assert!(
            t.contains("the scene needs ≈ 377.2 GiB")
                && t.contains("1000000000 nodes × 19 × 8 B")
                && t.contains("more than the limit set by --max-memory or OIF_MAX_MEMORY, 4.0 GiB"),
            "{t}"
        );
    }
    // The environment variable sets the same limit; a bad size is a usage error.
    let env = |v: &str| {
        Command::new(env!("CARGO_BIN_EXE_oif"))
            .args(["check", "huge.ron"])
            .env("OIF_MAX_MEMORY", v)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let o = env("1G");
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("1.0 GiB"), "{}", text(&o));
    let o = env("lots");
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("OIF_MAX_MEMORY=`lots`"), "{}", text(&o));
    // `oif check` prints the estimate of a scene that fits.
    let o = oif(&["check", "lb/couette"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("memory: ≈ 113.9 KiB (fluid populations: 288 nodes × 19 × 8 B (f64)"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_fine_icosphere_and_a_lying_off_header_are_refused_without_allocating() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("ico.ron"),
        "(objects: [(name: \"c\", mesh: icosphere(level: 12), moduli: [])], integrator: overdamped(gamma: 1.0), dt: 0.01, stop: steps(1))\n",
    )
    .unwrap();
    // With the memory check out of the way, the generator's own bound refuses it.
    let o = oif(&["check", "ico.ron", "--max-memory", "1P"], dir.path());
    assert_no_crash(&o);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains(
            "the generated mesh of level 12 has 167772162 nodes, more than the limit of 3000000"
        ),
        "{}",
        text(&o)
    );
    std::fs::write(
        dir.path().join("big.off"),
        "OFF\n99999999999 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("off.ron"),
        "(objects: [(name: \"c\", mesh: off(path: \"big.off\"), moduli: [])], integrator: overdamped(gamma: 1.0), dt: 0.01, stop: steps(1))\n",
    )
    .unwrap();
    let o = oif(&["check", "off.ron"], dir.path());
    assert_no_crash(&o);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("big.off:2: the header announces 99999999999 vertices"),
        "{}",
        text(&o)
    );
}

#[test]
fn an_unwritable_chrome_trace_is_an_output_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let o = oif(
        &["--trace-chrome", "/nonexistent/t.json", "list", "scenes"],
        dir.path(),
    );
    assert_no_crash(&o);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("cannot write /nonexistent/t.json"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_closed_stdout_ends_quietly_with_status_1() {
    // `oif list scenes | head -c 0` panicked on the broken pipe. The reader is closed before
    // the child writes (it is dropped right after the spawn; the child has yet to start).
    for args in [&["list", "scenes"][..], &["check", "lb/couette"][..]] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_oif"))
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{err}");
        assert!(!err.contains("error:"), "{err}");
        // 1 if it wrote after the reader was gone; 0 only if the pipe took it all first.
        assert!(
            matches!(o.status.code(), Some(0 | 1)),
            "{:?}: {err}",
            o.status
        );
    }
}

#[test]
fn a_reused_out_folder_keeps_nothing_stale() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    std::fs::create_dir_all(out.join("vtk")).unwrap();
    for f in [
        "vtk/gone_00000000.vtp",
        "vtk/gone.pvd",
        "outlines.png",
        "profile.csv",
    ] {
        std::fs::write(out.join(f), "stale").unwrap();
    }
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = oif(
        &[
            "run",
            "paper/tetrahedron-uniform",
            "--out",
            "o",
            "--steps",
            "2",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    for f in [
        "vtk/gone_00000000.vtp",
        "vtk/gone.pvd",
        "outlines.png",
        "profile.csv",
    ] {
        assert!(!out.join(f).exists(), "{f} survived");
    }
    assert!(out.join("notes.txt").exists());
    assert!(out.join("summary.json").exists() && out.join("vtk").exists());
}

#[test]
fn a_moving_wall_losing_nodes_to_a_fixed_one_is_a_warning_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("ov.ron"),
        "(fluid: (grid: (4, 10, 4), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1),
          boundaries: [
            (shape: wall(normal: (0.0, 1.0, 0.0), offset: 2.0)),
            (shape: wall(normal: (0.0, 1.0, 0.0), offset: 1.0), velocity: (0.1, 0.0, 0.0)),
          ],
          stop: steps(1))\n",
    )
    .unwrap();
    let o = oif(&["check", "ov.ron"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("boundaries 0 and 1 overlap at 16 node(s)")
            && text(&o).contains("boundary 1's velocity [0.1, 0.0, 0.0] vanishes at those nodes"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_modulus_listed_twice_has_both_energies_named_apart() {
    // Its energies overwrote each other in `summary.json` and shared a `series.csv` column.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("twice.ron"),
        "(objects: [(name: \"a,b\", mesh: tetrahedron, deform: [scale(factors: (1.2, 1.0, 1.0))], \
         moduli: [stretching(ks: 1.0), bending(kb: 1.0), stretching(ks: 3.0)])], \
         integrator: overdamped(gamma: 1.0), dt: 0.01, stop: steps(2), record: (vtk: false))\n",
    )
    .unwrap();
    let o = oif(&["run", "twice.ron", "--out", "o"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("o/summary.json")).unwrap())
            .unwrap();
    let e = &summary["objects"][0]["energies"];
    let (one, three) = (
        e["stretching"].as_f64().unwrap(),
        e["stretching#2"].as_f64().unwrap(),
    );
    assert!(one > 0.0 && (three / one - 3.0).abs() < 1e-9, "{e}");
    // The name's comma is quoted: the header has as many fields as a row.
    let series = std::fs::read_to_string(dir.path().join("o/series.csv")).unwrap();
    let header = series.lines().next().unwrap();
    assert!(
        header.contains(
            "\"a,b.energy.stretching\",\"a,b.energy.bending\",\"a,b.energy.stretching#2\""
        ),
        "{header}"
    );
    let fields = |l: &str| l.split(',').count();
    let row = series.lines().nth(1).unwrap();
    // Unquoted, every `"a,b.` field splits in two at its comma.
    assert_eq!(
        fields(header) - header.matches("\"a,b.").count(),
        fields(row)
    );
}

#[test]
fn resume_set_continues_with_the_change_and_refuses_a_fixed_field() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("still.ron"),
        "(fluid: (grid: (8, 8, 8), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1666666),
          coupling: immersed_boundary(kernel: roma3),
          objects: [(name: \"capsule\", mesh: icosphere(level: 1, radius: 2.0), place: (translate: (4.0, 4.0, 4.0)),
            moduli: [stretching(ks: 0.05), volume_uniform(kv: 0.5)])],
          stop: steps(8), record: (series_every: 2))",
    )
    .unwrap();
    let o = oif(
        &["run", "still.ron", "--out", "r", "--checkpoint-every", "4"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = oif(
        &[
            "resume",
            "r",
            "--steps",
            "4",
            "--set",
            "fluid.body_force_density=(0.001, 0.0, 0.0)",
        ],
        dir.path(),
    );
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("with fluid.body_force_density=(0.001, 0.0, 0.0)"),
        "{t}"
    );
    let log = std::fs::read_to_string(dir.path().join("r/changes.csv")).unwrap();
    assert!(log.starts_with("step,time,set\n8,"), "{log}");
    let o = oif(
        &["resume", "r", "--steps", "2", "--set", "fluid.tau=0.5"],
        dir.path(),
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("`fluid.tau` cannot change in a running state"),
        "{t}"
    );
    let o = oif(&["resume", "r", "--set", "fluid.tau"], dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}
