//! Every built-in scene's outputs, read back by the real VTK library and the repository's
//! Python reader (`scenarios/python/oif_run.py`): each scene shortened to 3 steps in the default
//! binary VTK, and the default scene once more in ASCII, then `check_runs.py` over all of them
//! (counts, the object area and volume from the `.vtp` triangles and the fluid mass from the
//! `.vti` densities against `summary.json`, units). Fails, naming the set-up command, when
//! python3 or its modules are missing.

use std::path::{Path, PathBuf};
use std::process::Command;

const SETUP: &str = "python3 -m pip install -r scenarios/python/requirements.txt";

fn run_scene(scene: &str, out: &Path, cwd: &Path, extra: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_oif"))
        .args(["run", scene, "--steps", "3", "--out"])
        .arg(out)
        .args(extra)
        .current_dir(cwd)
        .output()
        .expect("the oif binary runs");
    assert!(
        o.status.success(),
        "oif run {scene}: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn every_built_in_scene_writes_files_that_vtk_and_the_python_reader_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let mut runs: Vec<PathBuf> = Vec::new();
    for (name, _) in oif_scenarios::scene::BUILTIN {
        let out = dir.path().join(name.replace('/', "-"));
        run_scene(name, &out, dir.path(), &[]);
        runs.push(out);
    }
    // The `table` layout on written-out objects (each its own population), and the `columns`
    // layout on a seeded suspension.
    for (name, layout) in [("default", "table"), ("suspension/channel", "columns")] {
        let out = dir
            .path()
            .join(format!("{}-{layout}", name.replace('/', "-")));
        let set = format!("record.cells={layout}");
        run_scene(name, &out, dir.path(), &["--set", &set]);
        assert_eq!(
            out.join("cells.csv").exists(),
            layout == "table",
            "{name} with {set}"
        );
        runs.push(out);
    }
    // The default scene (objects, fluid and coupling) once more with ASCII VTK.
    let (_, text) = oif_scenarios::scene::BUILTIN
        .iter()
        .find(|(n, _)| *n == "default")
        .expect("a built-in default scene");
    assert!(
        text.contains("record: ("),
        "the default scene has a record section"
    );
    let ascii = text.replacen("record: (", "record: (vtk_format: ascii, ", 1);
    let file = dir.path().join("default-ascii.ron");
    std::fs::write(&file, ascii).unwrap();
    let out = dir.path().join("default-ascii");
    run_scene(file.to_str().unwrap(), &out, dir.path(), &[]);
    let vtp = std::fs::read_dir(out.join("vtk"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "vtp"))
        .expect("a .vtp file");
    assert!(
        std::fs::read_to_string(vtp)
            .unwrap()
            .contains("format=\"ascii\"")
    );
    runs.push(out);

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("python/check_runs.py");
    let o = Command::new("python3")
        .arg(&script)
        .args(&runs)
        .output()
        .unwrap_or_else(|e| panic!("python3 does not run ({e}); set up with `{SETUP}`"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        o.status.code() != Some(2),
        "the Python check cannot run: {text}\nset up with `{SETUP}`"
    );
    assert!(o.status.success(), "the Python check failed:\n{text}");
    assert_eq!(
        text.lines()
            .filter(|l| l.contains("VTK files read"))
            .count(),
        runs.len(),
        "{text}"
    );
}
