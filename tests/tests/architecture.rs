//! The structure `docs/ARCHITECTURE.md` promises for `core/`: the vocabulary knows nothing about
//! the engine (no module outside `core/src/engine/` names it, except the adapter `spec.rs` and
//! the crate root's re-exports), the engine never names the adapter or the registry, and the
//! vocabulary's modules import each other without a circle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn core_src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../core/src")
}

/// Every `.rs` file under `dir`, with its path relative to `core/src`.
fn sources(dir: &Path, out: &mut Vec<(String, String)>) {
    for entry in std::fs::read_dir(dir).expect("core/src is readable") {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let rel = path.strip_prefix(core_src()).unwrap();
            let text = std::fs::read_to_string(&path).unwrap();
            out.push((rel.to_string_lossy().replace('\\', "/"), text));
        }
    }
}

/// The code of a file without its comments (line comments and doc comments).
fn code(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The top-level modules of `oif_core` a piece of code names as `crate::<module>`.
fn named_modules(code: &str) -> BTreeSet<String> {
    let mut named = BTreeSet::new();
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_lowercase() || *c == '_')
            .collect();
        // `crate::Vec3` and other items of the root are no module.
        if !name.is_empty() {
            named.insert(name);
        }
    }
    named
}

#[test]
fn the_vocabulary_does_not_name_the_engine() {
    let mut files = Vec::new();
    sources(&core_src(), &mut files);
    assert!(files.len() > 15, "core/src has its modules");
    for (path, text) in &files {
        let code = code(text);
        if path.starts_with("engine/") {
            for forbidden in ["crate::spec", "crate::registry"] {
                assert!(
                    !code.contains(forbidden),
                    "core/src/{path} (the engine) names `{forbidden}`"
                );
            }
            continue;
        }
        if path == "lib.rs" || path == "spec.rs" {
            continue; // the re-exports and the adapter
        }
        for forbidden in ["crate::engine", "engine::", "super::engine"] {
            assert!(
                !code.contains(forbidden),
                "core/src/{path} (the vocabulary) names the engine: `{forbidden}`"
            );
        }
    }
}

#[test]
fn the_vocabulary_modules_import_each_other_without_a_circle() {
    let mut files = Vec::new();
    sources(&core_src(), &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (path, text) in &files {
        if path.starts_with("engine/") || path == "lib.rs" || path.contains('/') {
            continue;
        }
        let module = path.trim_end_matches(".rs").to_owned();
        let mut uses = named_modules(&code(text));
        uses.remove(&module);
        graph.insert(module, uses);
    }
    assert!(graph.contains_key("mesh") && graph.contains_key("modulus"));
    if let Some(circle) = oif_tests::import_circle(&graph) {
        panic!(
            "core's modules import each other in a circle: {}",
            circle.join(" → ")
        );
    }
}
