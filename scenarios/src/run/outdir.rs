//! A reused output folder: before a run writes into `--out`, the files a previous run wrote
//! there are removed, so that nothing stale survives next to the new outputs (a `vtk/` file of
//! an object the new scene no longer has, an `outlines.png` the new scene does not draw, a
//! `profile.csv` of another fluid).
//!
//! Only what a run writes is removed: `summary.json`, `series.csv` and `cells.csv` with their
//! `.units.json`, `profile.csv`, `outlines.{png,svg,csv}`, `changes.csv` (of
//! `oif resume --set`), `placements.ron`, their `.tmp` leftovers, and in `vtk/` the `.vtp`, `.vti` and `.pvd`
//! files (the folder itself if that empties it). Other files in the folder are kept.

use crate::run_error::RunError;
use std::path::{Path, PathBuf};

/// The files of the output folder's top level that a run writes.
pub const OWNED: &[&str] = &[
    "summary.json",
    "series.csv",
    "series.units.json",
    "cells.csv",
    "cells.units.json",
    "profile.csv",
    "outlines.png",
    "outlines.svg",
    "outlines.csv",
    "changes.csv",
    "placements.ron",
];

/// The extensions of the files a run writes in `vtk/`.
const VTK: &[&str] = &["vtp", "vti", "pvd"];

/// Removes what an earlier run wrote into `dir`; returns what was removed. A folder that does
/// not exist is left alone.
pub fn clear_previous(dir: &Path) -> Result<Vec<PathBuf>, RunError> {
    let mut removed = Vec::new();
    let remove = |p: PathBuf, removed: &mut Vec<PathBuf>| -> Result<(), RunError> {
        match std::fs::remove_file(&p) {
            Ok(()) => {
                removed.push(p);
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(source) => Err(RunError::Write { path: p, source }),
        }
    };
    for name in OWNED {
        remove(dir.join(name), &mut removed)?;
        remove(dir.join(format!("{name}.tmp")), &mut removed)?;
    }
    let vtk = dir.join("vtk");
    let entries = match std::fs::read_dir(&vtk) {
        Ok(e) => e,
        Err(_) => return Ok(removed),
    };
    for entry in entries.flatten() {
        let p = entry.path();
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned());
        let stem = name.as_deref().map(|n| n.strip_suffix(".tmp").unwrap_or(n));
        let ours = stem
            .and_then(|n| {
                Path::new(n)
                    .extension()
                    .map(|e| e.to_string_lossy().into_owned())
            })
            .is_some_and(|e| VTK.contains(&e.as_str()));
        if ours && p.is_file() {
            remove(p, &mut removed)?;
        }
    }
    // NOTE: `remove_dir` removes only an empty folder: one with the user's files stays.
    std::fs::remove_dir(&vtk).ok();
    Ok(removed)
}

/// Writes `contents` to `path` atomically (temporary file, then rename).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), RunError> {
    let err = |source| RunError::Write {
        path: path.to_owned(),
        source,
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(err)?;
    }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    // NOTE: a temporary file that could not be written whole (a full disk) is removed, so
    // that nothing half-written stays beside the outputs
    std::fs::write(&tmp, contents)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            err(e)
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn removes_what_a_run_wrote_and_keeps_the_rest() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::create_dir(d.join("vtk")).unwrap();
        for f in [
            "summary.json",
            "series.csv",
            "outlines.png",
            "notes.txt",
            "vtk/old_00000000.vtp",
            "vtk/old.pvd",
            "vtk/fluid_00000000.vti",
        ] {
            std::fs::write(d.join(f), "x").unwrap();
        }
        let removed = clear_previous(d).unwrap();
        assert_eq!(removed.len(), 6, "{removed:?}");
        assert!(d.join("notes.txt").exists());
        assert!(!d.join("vtk").exists());
        // A vtk/ folder holding a file of the user's stays.
        std::fs::create_dir(d.join("vtk")).unwrap();
        std::fs::write(d.join("vtk/mine.txt"), "x").unwrap();
        std::fs::write(d.join("vtk/a.pvd"), "x").unwrap();
        clear_previous(d).unwrap();
        assert!(d.join("vtk/mine.txt").exists() && !d.join("vtk/a.pvd").exists());
        // No folder: nothing to do.
        assert!(clear_previous(&d.join("absent")).unwrap().is_empty());
    }
}
