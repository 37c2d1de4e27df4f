//! The `table` layout of `record.cells` (`scenarios/src/run/cells.rs`, `output::groups`):
//! a scene with copies of a template writes one row per object per record to `cells.csv`
//! (the values `summary.json` gives at the end; the equivalent ellipsoid's semi-axes and
//! deformation of a known shape) and one ParaView collection per population, keeps only the
//! scene-level columns in `series.csv`, writes the same bytes for 1 and 2 threads, and the
//! `columns` layout keeps every object's columns and collection.

use oif_scenarios::runner;
use oif_scenarios::{LoadOptions, SceneSource, load};
use std::path::Path;

/// Three seeded copies of template `rbc` and one written-out ellipsoid (semi-axes 1.3, 1.0
/// and 0.7 times the icosphere's radius 2), carried by a flow between two walls.
fn scene(layout: &str) -> String {
    format!(
        "(templates: {{ \"rbc\": (mesh: rbc(level: 1, radius: 2.0),
          moduli: [stretching(ks: 0.01), bending(kb: 0.01), local_area_proportional(kal: 0.01), volume_uniform(kv: 0.5)],
          walls: soft_sphere(a: 1e-3, n: 1.2, cutoff: 0.5)) }},
        objects: [(name: \"ellipsoid\", mesh: icosphere(level: 3, radius: 2.0),
          place: (translate: (18.0, 5.0, 4.0)), deform: [scale(factors: (1.3, 1.0, 0.7))],
          moduli: [stretching(ks: 0.01), volume_uniform(kv: 0.5)])],
        seeding: [(template: \"rbc\", count: 3, region: box(lower: (0.0, 1.0, 0.0), upper: (12.0, 9.0, 8.0)), gap: 0.3, seed: 5)],
        interactions: [soft_sphere(a: 1e-3, n: 1.2, cutoff: 0.5)],
        fluid: (grid: (24, 10, 8), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1666666,
          body_force_density: (0.001, 0.0, 0.0)),
        coupling: immersed_boundary(kernel: trilinear),
        boundaries: [(shape: wall(normal: (0.0, 1.0, 0.0), offset: 1.0)), (shape: wall(normal: (0.0, -1.0, 0.0), offset: -9.0))],
        stop: steps(6),
        record: (series_every: 3, vtk: true, vtk_every: 3{layout}))"
    )
}

/// Runs `text` into `out` on `threads` threads.
fn run(text: &str, out: &Path, threads: usize) {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| {
            let src = SceneSource::from_text("cells", text.to_owned());
            let mut s = load(&src, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
            runner::run(&mut s, Some(out), &mut |_, _| {}).unwrap_or_else(|e| panic!("{e}"));
        });
}

/// `a` and `b` equal but for the last digits (serde_json reads numbers to within an ulp or
/// two).
fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-14 * a.abs().max(b.abs()),
        "{what}: {a} against {b}"
    );
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The `.pvd` stems in `out/vtk`.
fn collections(out: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(out.join("vtk"))
        .unwrap()
        .flatten()
        .filter_map(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            n.strip_suffix(".pvd").map(str::to_owned)
        })
        .collect();
    v.sort();
    v
}

#[test]
fn a_scene_with_template_copies_writes_one_row_per_cell_and_one_collection_per_population() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    run(&scene(""), &out, 2);
    let summary: serde_json::Value =
        serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    let objects = summary["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 4);

    // series.csv: the scene's columns only.
    let series = read(&out.join("series.csv"));
    let header = series.lines().next().unwrap();
    assert!(
        header.starts_with("step,time,max_force,max_velocity,fluid.mass"),
        "{header}"
    );
    assert!(
        !header.contains("rbc_0001.") && !header.contains("ellipsoid."),
        "{header}"
    );

    // cells.csv: 4 objects × 3 records (steps 0, 3, 6), the columns of cells.units.json.
    let cells = read(&out.join("cells.csv"));
    let mut lines = cells.lines();
    let cols: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(cols, oif_scenarios::cells::COLUMNS.to_vec());
    let units: serde_json::Value =
        serde_json::from_str(&read(&out.join("cells.units.json"))).unwrap();
    let mut unit_keys: Vec<&str> = units
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    let mut sorted = cols.clone();
    unit_keys.sort();
    sorted.sort();
    assert_eq!(unit_keys, sorted);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 12);
    let col = |name: &str| cols.iter().position(|c| *c == name).unwrap();
    let steps: Vec<&str> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(steps, [["0"; 4], ["3"; 4], ["6"; 4]].concat());
    // Objects in scene order: written-out first, then the seeded copies.
    let names: Vec<&str> = rows[..4].iter().map(|r| r[col("cell")]).collect();
    let templates: Vec<&str> = rows[..4].iter().map(|r| r[col("template")]).collect();
    let summary_names: Vec<&str> = objects
        .iter()
        .map(|o| o["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, summary_names);
    assert_eq!(templates, ["", "rbc", "rbc", "rbc"]);
    // The last record is the summary's state.
    for (r, o) in rows[8..].iter().zip(objects) {
        let num = |c: &str| r[col(c)].parse::<f64>().unwrap();
        for (c, k, i) in [
            ("centroid_x", "centroid", 0),
            ("centroid_y", "centroid", 1),
            ("velocity_z", "velocity", 2),
            ("extent_x", "extent", 0),
        ] {
            close(
                num(c),
                o[k][i].as_f64().unwrap(),
                &format!("{} {c}", r[col("cell")]),
            );
        }
        for c in [
            "area",
            "volume",
            "area_error",
            "volume_error",
            "mean_quality",
            "min_quality",
        ] {
            close(
                num(c),
                o[c].as_f64().unwrap(),
                &format!("{} {c}", r[col("cell")]),
            );
        }
        let energy: f64 = o["energies"]
            .as_object()
            .unwrap()
            .values()
            .map(|e| e.as_f64().unwrap())
            .sum();
        close(num("energy"), energy, &format!("{} energy", r[col("cell")]));
        let (a, b, c) = (num("axis_long"), num("axis_mid"), num("axis_short"));
        assert!(a >= b && b >= c && c > 0.0, "{a} {b} {c}");
        assert!((num("deformation") - (a - c) / (a + c)).abs() < 1e-15);
    }
    // The ellipsoid at the start: semi-axes 2.6, 2.0, 1.4 (an icosphere of level 3 encloses a
    // little less than its sphere), deformation (2.6 − 1.4)/(2.6 + 1.4) = 0.3.
    let e = &rows[0];
    let num = |c: &str| e[col(c)].parse::<f64>().unwrap();
    for (c, want) in [("axis_long", 2.6), ("axis_mid", 2.0), ("axis_short", 1.4)] {
        assert!((num(c) / want - 1.0).abs() < 0.01, "{c} = {}", num(c));
    }
    assert!(
        (num("deformation") - 0.3).abs() < 1e-3,
        "{}",
        num("deformation")
    );

    // VTK: the template's copies in one collection, the written-out object in its own.
    assert_eq!(collections(&out), ["ellipsoid", "fluid", "rbc"]);
    let vtp = read(&out.join("vtk/rbc.pvd"));
    assert_eq!(vtp.matches("<DataSet").count(), 3, "{vtp}");
    let nodes: u64 = objects[1..]
        .iter()
        .map(|o| o["nodes"].as_u64().unwrap())
        .sum();
    let frame = std::fs::read(out.join("vtk/rbc_00000006.vtp")).unwrap();
    let text = String::from_utf8_lossy(&frame);
    assert!(
        text.contains(&format!("NumberOfPoints=\"{nodes}\"")),
        "{nodes} points"
    );
    assert!(text.contains("Name=\"cell\"") && text.contains("Name=\"cells\""));
}

#[test]
fn the_cell_table_and_collections_have_the_same_bytes_for_1_and_2_threads() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("one"), dir.path().join("two"));
    run(&scene(""), &a, 1);
    run(&scene(""), &b, 2);
    oif_tests::assert_same_files(
        &a,
        &b,
        &[
            "cells.csv",
            "series.csv",
            "vtk/rbc_00000006.vtp",
            "vtk/rbc.pvd",
        ],
    );
}

#[test]
fn the_columns_layout_keeps_every_objects_columns_and_collection() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    run(&scene(", cells: columns"), &out, 2);
    assert!(!out.join("cells.csv").exists());
    let series = read(&out.join("series.csv"));
    let header = series.lines().next().unwrap();
    for o in ["ellipsoid", "rbc_0001", "rbc_0002", "rbc_0003"] {
        assert!(header.contains(&format!(",{o}.area,")), "{o}: {header}");
    }
    assert_eq!(
        collections(&out),
        ["ellipsoid", "fluid", "rbc_0001", "rbc_0002", "rbc_0003"]
    );
}
