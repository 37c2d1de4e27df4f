//! The layers of the scenarios crate (`docs/ARCHITECTURE.md`, "Layers of scenarios"): every
//! module of `scenarios/src/` belongs to one layer, and a module names (`crate::…`) only
//! modules of its own layer or of layers below it. The imports that still point up are listed
//! in [`KNOWN_UPWARD`], each with what removes it; the test fails on any other, and on a listed
//! one that is gone (so that the list shrinks as the code moves and never hides a new one).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The layers, lowest first, and the top-level modules of `oif_scenarios` in each.
const LAYERS: &[(&str, &[&str])] = &[
    // The scene as text and RON types; the errors a scene can have.
    (
        "schema",
        &[
            "spec",
            "scene",
            "overrides",
            "names",
            "units",
            "moduli",
            "error",
        ],
    ),
    // Validation into runtime types: meshes, seeding, the fluid's set-up, memory.
    (
        "build",
        &[
            "build", "seeding", "meshes", "memory", "tritri", "fluid", "analytic",
        ],
    ),
    // The simulation: the one owner of the state, its objects and its plan.
    ("sim", &["simulation", "plan"]),
    // What is known of a state before and while it runs: stability, run checks.
    ("analysis", &["stability", "checks"]),
    // Running a scene and writing what it gives.
    (
        "run",
        &[
            "runner",
            "run_error",
            "output",
            "outlines",
            "checkpoint",
            "predict",
            "suspension",
            "vtk",
            "outdir",
            "plot",
        ],
    ),
    // Many runs: studies, sweeps, accuracy, benches.
    (
        "study",
        &[
            "studies",
            "sweep",
            "accuracy",
            "suspension_bench",
            "vtk_bench",
        ],
    ),
];

/// The crate root's re-exports and the module each comes from.
const ROOT_ITEMS: &[(&str, &str)] = &[
    ("LoadOptions", "build"),
    ("Scene", "build"),
    ("load", "build"),
    ("RunError", "run_error"),
    ("SceneError", "error"),
    ("Unstable", "error"),
    ("SceneSource", "scene"),
];

/// Imports that still point up: (file under `scenarios/src/`, module it names, what removes it).
const KNOWN_UPWARD: &[(&str, &str, &str)] = &[
    (
        "build.rs",
        "simulation",
        "the built scene holds the Simulation it constructs: the simulation is to be made from the built parts one layer up",
    ),
    (
        "build.rs",
        "checks",
        "the built scene holds the run checks (run-time state): they are to leave `Scene`",
    ),
    (
        "build.rs",
        "outlines",
        "the built scene holds the outline recorder (run-time state): it is to leave `Scene`",
    ),
];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/src")
}

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|(_, ms)| ms.contains(&module))
}

/// Every `.rs` file under `dir` but `bin/`, relative to `scenarios/src`, with its text.
fn sources(dir: &Path, out: &mut Vec<(String, String)>) {
    for entry in std::fs::read_dir(dir).expect("scenarios/src is readable") {
        let path = entry.unwrap().path();
        let rel = path
            .strip_prefix(src())
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        if path.is_dir() {
            if rel != "bin" {
                sources(&path, out);
            }
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push((rel, std::fs::read_to_string(&path).unwrap()));
        }
    }
}

/// The code of a file without comments and without its unit tests (a test may use any layer).
fn code(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => &text[..i],
        None => text,
    };
    text.lines()
        .map(|l| l.find("//").map_or(l, |i| &l[..i]))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The top-level modules a piece of code names: `crate::m`, and the root's re-exports as
/// `crate::Item` or inside `crate::{…}`.
fn named_modules(code: &str) -> BTreeSet<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut named = BTreeSet::new();
    let mut name = |word: String| {
        if layer_of(&word).is_some() {
            named.insert(word);
        } else if let Some((_, m)) = ROOT_ITEMS.iter().find(|(i, _)| *i == word) {
            named.insert((*m).to_owned());
        }
    };
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for part in group[..end].split(',') {
                name(ident(part.trim()));
            }
        } else {
            name(ident(rest));
        }
    }
    named
}

#[test]
fn every_module_has_a_layer_and_imports_point_only_down() {
    let lib = std::fs::read_to_string(src().join("lib.rs")).unwrap();
    let declared: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|l| l.trim_end_matches(';'))
        .collect();
    assert!(declared.len() > 20, "lib.rs declares its modules");
    for m in &declared {
        assert!(
            layer_of(m).is_some(),
            "scenarios/src: module `{m}` has no layer; add it to LAYERS here and to docs/ARCHITECTURE.md"
        );
    }

    let mut files = Vec::new();
    sources(&src(), &mut files);
    let mut upward = BTreeSet::new();
    for (path, text) in &files {
        let top = path.split('/').next().unwrap().trim_end_matches(".rs");
        if top == "lib" {
            continue; // the module list and the re-exports
        }
        let own = layer_of(top).unwrap_or_else(|| panic!("{path}: `{top}` has no layer"));
        for m in named_modules(&code(text)) {
            let theirs = layer_of(&m).unwrap();
            if theirs > own {
                upward.insert((path.clone(), m));
            }
        }
    }
    let known: BTreeSet<(String, String)> = KNOWN_UPWARD
        .iter()
        .map(|(f, m, _)| ((*f).to_owned(), (*m).to_owned()))
        .collect();
    let new: Vec<String> = upward
        .difference(&known)
        .map(|(f, m)| {
            format!(
                "scenarios/src/{f} ({}) names crate::{m} ({})",
                LAYERS[layer_of(f.split('/').next().unwrap().trim_end_matches(".rs")).unwrap()].0,
                LAYERS[layer_of(m).unwrap()].0
            )
        })
        .collect();
    assert!(
        new.is_empty(),
        "imports that point up a layer:\n  {}\nhint: move the type down to the layer that owns it, or the caller up",
        new.join("\n  ")
    );
    let gone: Vec<String> = known
        .difference(&upward)
        .map(|(f, m)| format!("{f} → {m}"))
        .collect();
    assert!(
        gone.is_empty(),
        "KNOWN_UPWARD lists imports that are gone (remove them from the list): {}",
        gone.join(", ")
    );
}

#[test]
fn the_import_scanner_sees_paths_groups_and_root_items() {
    let named = named_modules(&code(
        "use crate::spec::Axis;\nuse crate::{LoadOptions, units::Units};\n// crate::sweep\nfn f() { crate::runner::run(); }\n#[cfg(test)]\nmod tests { use crate::studies; }",
    ));
    let expected: BTreeSet<String> = ["spec", "build", "units", "runner"]
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
    assert_eq!(named, expected);
}
