//! The project stands alone: a copy of the repository in a temporary folder, with no
//! `shared/` beside it or anywhere above it and `$OIF_MESHES` unset, runs the built binary on
//! the default scene and checks every built-in scene that names `@meshes/`. The first run
//! reads clean: no notice of flipped triangles, the time with its unit, and `converged: null`
//! beside `status: done` for a run with a fixed end.

mod common;

use common::{oif_at, text};
use std::path::{Path, PathBuf};

/// Copies the repository's sources (everything but `target/`, `.git/` and `out/`) from `from`
/// to `to`.
fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let name = entry.file_name();
        if ["target", ".git", "out"].iter().any(|n| name == *n) {
            continue;
        }
        let (src, dst) = (entry.path(), to.join(&name));
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&src, &dst);
        } else {
            std::fs::copy(&src, &dst).unwrap();
        }
    }
}

/// Runs the copied binary with `args` in `cwd`, with `$OIF_MESHES` unset.
fn oif_in(exe: &Path, args: &[&str], cwd: &Path) -> std::process::Output {
    oif_at(exe, args, cwd, &[])
}

#[test]
fn a_copy_of_the_repository_with_nothing_beside_it_runs_the_default_scene_cleanly() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let clone = tmp.path().join("oif");
    copy_tree(repo, &clone);
    for dir in clone.ancestors() {
        assert!(
            !dir.join("shared").exists(),
            "{} has a shared/ folder: the test needs a place without one",
            dir.display()
        );
    }
    // The built binary where `cargo build --release` puts it in the copy.
    let bin = clone.join("target/release");
    std::fs::create_dir_all(&bin).unwrap();
    let exe: PathBuf = bin.join("oif");
    std::fs::copy(env!("CARGO_BIN_EXE_oif"), &exe).unwrap();

    // The default scene, shortened, as the README's first command runs it.
    let o = oif_in(&exe, &["run", "--steps", "20"], &clone);
    let msg = text(&o);
    assert!(o.status.success(), "{msg}");
    assert!(
        !msg.contains("flipped"),
        "the first run flips a mesh:\n{msg}"
    );
    assert!(
        msg.contains("default: 20 steps, t = 4 µs, done"),
        "the run line:\n{msg}"
    );
    let out = clone.join("out/default");
    for f in [
        "summary.json",
        "series.csv",
        "outlines.png",
        "vtk/uniform.pvd",
        "vtk/fluid.pvd",
    ] {
        assert!(out.join(f).is_file(), "no {f} in {}", out.display());
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "done");
    assert_eq!(summary["converged"], serde_json::Value::Null);
    assert_eq!(summary["steps"], 20);

    // Every built-in scene that names the reference meshes loads from the copy.
    let mut with_meshes = 0;
    for (name, scene) in oif_scenarios::scene::BUILTIN {
        if !scene.contains("@meshes/") {
            continue;
        }
        with_meshes += 1;
        let o = oif_in(&exe, &["check", name], &clone);
        let msg = text(&o);
        assert!(o.status.success(), "oif check {name}:\n{msg}");
        assert!(
            msg.contains("meshes: @meshes/ is the built-in meshes"),
            "{name}:\n{msg}"
        );
        assert!(!msg.contains("flipped"), "{name}:\n{msg}");
    }
    assert!(with_meshes >= 5, "only {with_meshes} scenes name @meshes/");
}
