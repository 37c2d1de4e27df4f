//! The `oif` binary when its outputs can no longer be written mid-run (a full disk, a file
//! grown past the size the system allows): the run ends with exit status 1 and a message
//! naming the file, the outputs written so far stay whole (`series.csv` holds whole rows, no
//! temporary file is left, no `summary.json` claims a finished run).
//!
//! The failure is made with the shell's `ulimit -f` (a file may not grow past N blocks of
//! 512 bytes; writes beyond fail with "File too large", the signal that would kill the
//! process ignored), which needs no privilege: a full disk (`ENOSPC`) takes the same path,
//! with its own hint (the run error's unit test).

use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::{text, walk};

/// A membrane (an icosphere of `level`) that records a series row every step and, with
/// `vtk`, a VTK frame every step.
fn scene(level: u32, vtk: bool) -> String {
    format!(
        "(objects: [(name: \"cell\", mesh: icosphere(level: {level}),
          moduli: [stretching(ks: 1.0), bending(kb: 0.05), volume_uniform(kv: 1.0)], mass: 1.0)],
        integrator: verlet(damping: 0.5), dt: 0.05, stop: steps(400),
        record: (series_every: 1, vtk: {vtk}, vtk_every: 1))"
    )
}

/// `oif run scene.ron --out out` in `dir`, with files limited to `blocks` × 512 bytes.
fn run_limited(dir: &Path, blocks: u32) -> Output {
    let oif = env!("CARGO_BIN_EXE_oif");
    Command::new("sh")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f {blocks} && exec \"$0\" run scene.ron --out out"
        ))
        .arg(oif)
        .current_dir(dir)
        .output()
        .expect("sh runs")
}

/// What must hold of the run folder `out` after a failed write: whole rows in `series.csv`
/// (a header and `rows_at_least` rows or more, every line with the header's columns and a
/// newline at the end), no temporary file, no `summary.json`.
fn outputs_whole(out: &Path, rows_at_least: usize) {
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    assert!(series.ends_with('\n'), "series.csv ends inside a row");
    let mut lines = series.lines();
    let columns = lines.next().unwrap().split(',').count();
    let rows: Vec<&str> = lines.collect();
    assert!(rows.len() >= rows_at_least, "{} rows", rows.len());
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r.split(',').count(), columns, "row {k} is cut: {r}");
    }
    let files = walk(out);
    assert!(
        !files.iter().any(|f| f.to_string_lossy().ends_with(".tmp")),
        "a temporary file is left: {files:?}"
    );
    assert!(
        !out.join("summary.json").exists(),
        "summary.json written for a run that failed"
    );
}

#[test]
fn a_series_that_cannot_grow_ends_the_run_with_exit_1_and_whole_rows() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.ron"), scene(2, false)).unwrap();
    // 8 KiB: the header and a few dozen rows, then a row that does not fit
    let o = run_limited(dir.path(), 16);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("cannot write out/series.csv"), "{t}");
    assert!(t.contains("File too large") && t.contains("hint:"), "{t}");
    outputs_whole(&dir.path().join("out"), 10);
}

#[test]
fn a_frame_that_cannot_be_written_ends_the_run_with_exit_1_and_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.ron"), scene(4, true)).unwrap();
    // 32 KiB: the series starts, the first frame of the 2562-node cell does not fit
    let o = run_limited(dir.path(), 64);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("cannot write out/vtk/cell_"), "{t}");
    outputs_whole(&dir.path().join("out"), 0);
}
