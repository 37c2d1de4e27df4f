//! Every file in `tests/bad-scenes/` is a scene that must be refused; its `// expect: TEXT`
//! lines are fragments the error message must contain (file:line:column, what was expected,
//! the registered names, the caret of the snippet).

use oif_scenarios::{LoadOptions, SceneSource, load};
use std::path::Path;

#[test]
fn every_bad_scene_is_refused_with_its_expected_message() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("bad-scenes");
    let files = oif_tests::ron_files(&dir);
    assert!(files.len() >= 10, "only {} bad scenes", files.len());
    // A fixed memory limit: whether a huge grid is refused must not depend on the host.
    let opts = LoadOptions {
        mesh_dir: dir.clone().into(),
        max_memory: oif_scenarios::memory::Limit::Bytes(8 << 30),
    };
    let mut failures = Vec::new();
    for path in &files {
        let file = path.file_name().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(path).unwrap();
        let expects: Vec<&str> = text
            .lines()
            .filter_map(|l| l.trim().strip_prefix("// expect:"))
            .map(str::trim)
            .collect();
        assert!(!expects.is_empty(), "{file} has no `// expect:` line");
        let src = SceneSource {
            name: file.clone(),
            file: file.clone(),
            text: text.clone(),
            dir: dir.clone(),
        };
        match load(&src, &opts) {
            Ok(_) => failures.push(format!("{file}: was accepted")),
            Err(e) => {
                let msg = e.to_string();
                for x in &expects {
                    if !msg.contains(x) {
                        failures.push(format!("{file}: message lacks `{x}`:\n{msg}"));
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn a_good_scene_next_to_them_is_accepted() {
    // Guards the test above against a loader that refuses everything.
    let text = "(objects: [(name: \"cell\", mesh: tetrahedron, moduli: [local_area_proportional(kal: 1.0)])], \
                integrator: overdamped(gamma: 1.0), dt: 0.01, stop: steps(10))";
    load(
        &SceneSource::from_text("good", text.into()),
        &LoadOptions::default(),
    )
    .unwrap();
}

#[test]
fn a_refusal_from_a_lower_layer_carries_its_error_as_the_source() {
    // The modulus refuses the open mesh; the scene error points at the object and keeps the
    // modulus's own error in its chain.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("bad-scenes");
    let file = "open-surface-volume.ron";
    let src = SceneSource {
        name: file.into(),
        file: file.into(),
        text: std::fs::read_to_string(dir.join(file)).unwrap(),
        dir: dir.clone(),
    };
    let err = load(
        &src,
        &LoadOptions {
            mesh_dir: dir.into(),
            ..LoadOptions::default()
        },
    )
    .unwrap_err();
    let source = std::error::Error::source(&err).expect("a source");
    assert!(
        err.to_string().contains(&source.to_string()),
        "{err} / {source}"
    );
    // A value out of its domain has no lower layer.
    let text = "(objects: [(name: \"cell\", mesh: tetrahedron, moduli: [local_area_proportional(kal: 1.0)])], \
                integrator: overdamped(gamma: 1.0), dt: -1.0, stop: steps(10))";
    let err = load(
        &SceneSource::from_text("bad-dt", text.into()),
        &LoadOptions::default(),
    )
    .unwrap_err();
    assert!(std::error::Error::source(&err).is_none(), "{err}");
}
