//! The layers of the scenarios crate (`docs/ARCHITECTURE.md`, "Layers of scenarios"): each
//! layer is a folder of `scenarios/src/` (with its module file beside it), lowest first in
//! [`LAYERS`], and a module names (`crate::…`) only modules of its own layer or of layers
//! below it. `lib.rs` re-exports every module under its own name (`pub use run::{runner, …}`),
//! which tells this test which layer a `crate::runner` path names. No import points up, and
//! the modules import each other without a circle, inside a layer too.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, lowest first: the folders of `scenarios/src/`.
const LAYERS: &[&str] = &["schema", "build", "sim", "analysis", "run", "study"];

/// The crate root's re-exported items and the module each comes from.
const ROOT_ITEMS: &[(&str, &str)] = &[
    ("LoadOptions", "build"),
    ("Scene", "loaded"),
    ("load", "loaded"),
    ("RunError", "run_error"),
    ("SceneError", "error"),
    ("Unstable", "error"),
    ("SceneSource", "scene"),
];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/src")
}

fn layer_index(layer: &str) -> Option<usize> {
    LAYERS.iter().position(|l| *l == layer)
}

/// The layer of each module `lib.rs` re-exports (`pub use LAYER::{a, b};`), and each layer
/// itself.
fn module_layers() -> BTreeMap<String, usize> {
    let lib = std::fs::read_to_string(src().join("lib.rs")).unwrap();
    let code = code(&lib);
    let mut map: BTreeMap<String, usize> = LAYERS
        .iter()
        .enumerate()
        .map(|(i, l)| ((*l).to_owned(), i))
        .collect();
    for (at, _) in code.match_indices("pub use ") {
        let rest = &code[at + "pub use ".len()..];
        let end = rest.find(';').unwrap();
        let stmt: String = rest[..end].split_whitespace().collect();
        let Some((layer, group)) = stmt.split_once("::{") else {
            continue;
        };
        let Some(i) = layer_index(layer) else {
            continue;
        };
        // Items of the root (`pub use build::{LoadOptions, Scene, load}`) are no modules.
        for m in group
            .trim_end_matches('}')
            .split(',')
            .filter(|m| !m.is_empty() && !ROOT_ITEMS.iter().any(|(i, _)| i == m))
        {
            map.insert(m.to_owned(), i);
        }
    }
    map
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
fn named_modules(code: &str, layers: &BTreeMap<String, usize>) -> BTreeSet<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut named = BTreeSet::new();
    let mut name = |word: String| {
        if layers.contains_key(&word) {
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
    let layers = module_layers();
    // Every entry of `src/` is the root, the binary, a layer's module file or its folder.
    for entry in std::fs::read_dir(src()).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        let stem = name.trim_end_matches(".rs");
        assert!(
            name == "lib.rs" || name == "bin" || layer_index(stem).is_some(),
            "scenarios/src/{name} is in no layer; hint: move it into the layer folder it belongs to, re-export it in lib.rs, and add it to docs/ARCHITECTURE.md"
        );
    }
    // Every re-exported module lives in the folder of its layer.
    for (m, &i) in &layers {
        if LAYERS.contains(&m.as_str()) {
            continue;
        }
        let dir = src().join(LAYERS[i]);
        assert!(
            dir.join(format!("{m}.rs")).is_file() || dir.join(m).join("mod.rs").is_file(),
            "lib.rs re-exports `{m}` from `{}`, which has no {m}.rs or {m}/mod.rs",
            LAYERS[i]
        );
    }
    assert!(
        layers.len() > 30,
        "lib.rs re-exports the modules: {layers:?}"
    );

    let mut files = Vec::new();
    sources(&src(), &mut files);
    let mut upward = BTreeSet::new();
    for (path, text) in &files {
        if path == "lib.rs" {
            continue; // the layers and the re-exports
        }
        let top = path.split('/').next().unwrap().trim_end_matches(".rs");
        let own = layer_index(top).unwrap_or_else(|| panic!("{path}: `{top}` is no layer"));
        for m in named_modules(&code(text), &layers) {
            if layers[&m] > own {
                upward.insert((path.clone(), m));
            }
        }
    }
    let layer_of_file = |f: &str| {
        LAYERS[layer_index(f.split('/').next().unwrap().trim_end_matches(".rs")).unwrap()]
    };
    let lines: Vec<String> = upward
        .iter()
        .map(|(f, m)| {
            format!(
                "scenarios/src/{f} ({}) names crate::{m} ({})",
                layer_of_file(f),
                LAYERS[layers[m]]
            )
        })
        .collect();
    assert!(
        lines.is_empty(),
        "imports that point up a layer:\n  {}\nhint: move the type down to the layer that owns it, or the caller up",
        lines.join("\n  ")
    );
}

/// The module a file belongs to: `run/checkpoint.rs` and `analysis/stability/bisect.rs` to
/// `checkpoint` and `stability`, a layer's own file (`build.rs`) to the layer.
fn module_of(path: &str) -> String {
    let mut parts = path.split('/');
    let first = parts.next().unwrap();
    match parts.next() {
        Some(second) => second.trim_end_matches(".rs").to_owned(),
        None => first.trim_end_matches(".rs").to_owned(),
    }
}

#[test]
fn the_modules_import_each_other_without_a_circle() {
    let layers = module_layers();
    let mut files = Vec::new();
    sources(&src(), &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (path, text) in &files {
        if path == "lib.rs" {
            continue;
        }
        let module = module_of(path);
        let mut uses = named_modules(&code(text), &layers);
        uses.remove(&module);
        graph.entry(module).or_default().extend(uses);
    }
    assert!(graph.contains_key("runner") && graph.contains_key("spec"));
    if let Some(circle) = oif_tests::import_circle(&graph) {
        panic!(
            "scenarios' modules import each other in a circle: {}",
            circle.join(" → ")
        );
    }
}

#[test]
fn the_import_scanner_sees_paths_groups_and_root_items() {
    let layers = module_layers();
    let named = named_modules(
        &code(
            "use crate::spec::Axis;\nuse crate::{LoadOptions, units::Units};\n// crate::sweep\nfn f() { crate::runner::run(); crate::run::vtk::x(); }\n#[cfg(test)]\nmod tests { use crate::studies; }",
        ),
        &layers,
    );
    let expected: BTreeSet<String> = ["spec", "build", "units", "runner", "run"]
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
    assert_eq!(named, expected);
    assert_eq!(layers["runner"], layer_index("run").unwrap());
    assert_eq!(layers["spec"], 0);
}
