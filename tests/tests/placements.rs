//! Seeded configurations as data (`scenarios/src/build/seeding.rs`, `placements:`): a run of a
//! scene that seeds writes its copies to `placements.ron`, and the scene run again from that
//! file instead of its seeding writes the same bytes; a placements file that cannot be read,
//! does not parse, lists nothing, names an unknown template or repeats a name is refused with
//! the file and what is wrong.

use oif_scenarios::runner;
use oif_scenarios::{LoadOptions, SceneSource, load};
use std::path::Path;

/// The seeding of [`scene`]: three red cells.
const SEEDING: &str = "[(template: \"rbc\", count: 3, region: box(lower: (0.0, 1.0, 0.0), upper: (12.0, 9.0, 8.0)), gap: 0.3, seed: 5)]";

/// Red cells seeded by `seeding` and one written-out copy, carried by a flow between two
/// walls; `extra` appended to the scene's fields.
fn scene(seeding: &str, extra: &str) -> String {
    format!(
        "(templates: {{ \"rbc\": (mesh: rbc(level: 1, radius: 2.0),
          moduli: [stretching(ks: 0.01), bending(kb: 0.01), local_area_proportional(kal: 0.01), volume_uniform(kv: 0.5)],
          walls: soft_sphere(a: 1e-3, n: 1.2, cutoff: 0.5)) }},
        objects: [(name: \"first\", template: \"rbc\", place: (translate: (18.0, 5.0, 4.0)))],
        seeding: {seeding},
        interactions: [soft_sphere(a: 1e-3, n: 1.2, cutoff: 0.5)],
        fluid: (grid: (24, 10, 8), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1666666,
          body_force_density: (0.001, 0.0, 0.0)),
        coupling: immersed_boundary(kernel: trilinear),
        boundaries: [(shape: wall(normal: (0.0, 1.0, 0.0), offset: 1.0)), (shape: wall(normal: (0.0, -1.0, 0.0), offset: -9.0))],
        stop: steps(6),
        record: (series_every: 3, vtk_every: 3){extra})"
    )
}

fn run(text: &str, out: &Path) {
    let src = SceneSource::from_text("placed", text.to_owned());
    let mut s = load(&src, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    runner::run(&mut s, Some(out), &mut |_, _| {}).unwrap_or_else(|e| panic!("{e}"));
}

fn refused(text: &str) -> String {
    let src = SceneSource::from_text("placed", text.to_owned());
    load(&src, &LoadOptions::default())
        .map(|_| ())
        .expect_err("the scene is refused")
        .to_string()
}

#[test]
fn a_seeded_run_writes_its_placements_and_a_run_from_them_has_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("seeded"), dir.path().join("placed"));
    run(&scene(SEEDING, ""), &a);
    let file = a.join("placements.ron");
    let text = std::fs::read_to_string(&file).unwrap();
    // The seeded copies only: the written-out copy `first` stays in the scene.
    assert!(
        text.starts_with("// The copies of templates that scene `placed` placed"),
        "{text}"
    );
    assert_eq!(text.matches("(name: ").count(), 3, "{text}");
    assert!(!text.contains("\"first\""), "{text}");
    run(
        &scene("[]", &format!(", placements: {:?}", file.to_str().unwrap())),
        &b,
    );
    oif_tests::assert_same_files(
        &a,
        &b,
        &[
            "placements.ron",
            "cells.csv",
            "series.csv",
            "vtk/rbc_00000006.vtp",
            "vtk/fluid_00000006.vti",
        ],
    );
}

#[test]
fn a_bad_placements_file_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let with = |name: &str, body: Option<&str>| {
        let path = dir.path().join(name);
        if let Some(b) = body {
            std::fs::write(&path, b).unwrap();
        }
        scene(
            SEEDING,
            &format!(", placements: {:?}", path.to_str().unwrap()),
        )
    };
    let entry = |name: &str, template: &str| {
        format!(
            "(name: \"{name}\", template: \"{template}\", place: (translate: (18.0, 5.0, 4.0)))"
        )
    };
    for (file, body, want) in [
        (
            "missing.ron",
            None,
            "cannot read the placements file".to_owned(),
        ),
        (
            "broken.ron",
            Some("[(name: \"a\", template: \"rbc\", place: (translate: (1.0, 2.0)))]".to_owned()),
            "broken.ron:1:".to_owned(),
        ),
        (
            "empty.ron",
            Some("[]".to_owned()),
            "lists no copy".to_owned(),
        ),
        (
            "unknown.ron",
            Some(format!("[{}]", entry("x", "platelet"))),
            "copy `x` names template `platelet`, which the scene does not define".to_owned(),
        ),
        (
            "twice.ron",
            Some(format!("[{}]", entry("first", "rbc"))),
            "two objects are named `first`".to_owned(),
        ),
    ] {
        let msg = refused(&with(file, body.as_deref()));
        assert!(msg.contains(&want), "{file}: {msg}");
        assert!(
            msg.contains(file),
            "{file}: the message names the file: {msg}"
        );
    }
}
