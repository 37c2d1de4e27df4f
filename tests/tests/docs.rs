//! The documents promise things about the code; check that they still hold.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("reading {rel}: {e}"))
}

/// Fenced code blocks of one language in a Markdown text.
fn blocks(markdown: &str, lang: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut current: Option<String> = None;
    for line in markdown.lines() {
        match &mut current {
            None if line.trim_start() == format!("```{lang}") => current = Some(String::new()),
            Some(text) if line.trim_start() == "```" => {
                out.push(std::mem::take(text));
                current = None;
            }
            Some(text) => {
                text.push_str(line);
                text.push('\n');
            }
            None => {}
        }
    }
    out
}

fn squash(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[test]
fn custom_modulus_guide_quotes_the_example_crate() {
    let guide = read("docs/CUSTOM-MODULUS.md");
    let source = squash(&read("docs/examples/custom-modulus/src/lib.rs"));
    let code = blocks(&guide, "rust");
    assert!(code.len() >= 4, "the guide shows the crate's code");
    for block in code {
        let b = squash(&block);
        if b.starts_with("use oif_custom_modulus as _;") {
            continue; // what a binary writes, not the crate
        }
        assert!(
            source.contains(&b),
            "docs/CUSTOM-MODULUS.md shows code that the crate does not have:\n{block}"
        );
    }
}

#[test]
fn architecture_names_only_folders_that_exist() {
    let arch = read("docs/ARCHITECTURE.md");
    let mut named = 0;
    for word in arch.split(|c: char| c == '`' || c.is_whitespace()) {
        let w = word.trim_matches(|c: char| matches!(c, ',' | '.' | ';' | ':' | ')' | '('));
        if w.ends_with('/') && !w.starts_with("../") && !w.contains("**") && w.len() > 1 {
            named += 1;
            assert!(
                root().join(w).is_dir(),
                "docs/ARCHITECTURE.md names `{w}`, which does not exist"
            );
        }
    }
    assert!(
        named >= 6,
        "the code map names the workspace folders ({named} found)"
    );
}

/// The Markdown files of the project's own documents: `README.md`, `docs/` (with
/// `docs/perf-log/`), and the READMEs beside data.
fn documents() -> Vec<PathBuf> {
    let mut out = vec![root().join("README.md")];
    let mut dirs = vec![
        root().join("docs"),
        root().join("scenarios"),
        root().join("tests"),
    ];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap().flatten() {
            let path = entry.path();
            let name = entry.file_name();
            if path.is_dir() && name != "target" {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "md") {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn every_relative_link_of_the_documents_resolves() {
    let mut broken = Vec::new();
    let docs = documents();
    assert!(docs.len() > 10, "found the documents: {docs:?}");
    for doc in docs {
        let text = std::fs::read_to_string(&doc).unwrap();
        // `](target)` of inline links; the target ends at `)` or at a space (a title).
        for (at, _) in text.match_indices("](") {
            let rest = &text[at + 2..];
            let end = rest.find([')', ' ']).unwrap_or(rest.len());
            let target = &rest[..end];
            if target.is_empty() || target.contains("://") || target.starts_with('#') {
                continue;
            }
            let file = target.split('#').next().unwrap();
            let path = doc.parent().unwrap().join(file);
            if !path.exists() {
                broken.push(format!(
                    "{}: ]({target}) does not exist",
                    doc.strip_prefix(root()).unwrap().display()
                ));
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}
