//! Why a checkpoint cannot be used ([`CheckpointError`], exit status 2), apart from the
//! checkpoint's format (`crate::checkpoint`) so that the run's errors (`crate::run_error`)
//! can wrap it without naming the module that writes and reads checkpoints.

use std::path::PathBuf;

// NOTE: the names and the magic that the messages give live here, beside the messages;
// `crate::checkpoint` re-exports them.
/// The checkpoint's folder inside a run folder.
pub const FOLDER: &str = "checkpoint";
/// The first 8 bytes of a `state.bin`.
pub const MAGIC: &[u8; 8] = b"OIFCKPT\0";
/// The run description in the checkpoint folder.
pub const RUN_FILE: &str = "run.json";

/// Why a checkpoint cannot be used (exit status 2).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CheckpointError {
    /// The folder holds no checkpoint.
    #[error(
        "no checkpoint in {}: expected {}/{RUN_FILE} (or {RUN_FILE} in the folder itself); hint: give the --out folder of a run started with `oif run --checkpoint-every N`, or of a run stopped by Ctrl-C",
        dir.display(),
        FOLDER
    )]
    Missing {
        /// The folder given.
        dir: PathBuf,
    },
    /// A file of the checkpoint cannot be read.
    #[error("cannot read checkpoint file {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// `run.json` is malformed.
    #[error("{}: {message}; hint: the file is written by `oif run`, do not edit it", path.display())]
    RunInfo {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The state file does not start with the magic.
    #[error("{} is not an oif checkpoint (its first bytes are not {:?})", path.display(), String::from_utf8_lossy(MAGIC))]
    NotACheckpoint {
        /// The file.
        path: PathBuf,
    },
    /// The state file has another format version.
    #[error(
        "{}: checkpoint format version {found}, this oif reads versions 1 to {expected}; hint: resume it with the oif that wrote it, or start the run again",
        path.display()
    )]
    Version {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: u32,
        /// The version this build reads.
        expected: u32,
    },
    /// The state file is shorter or longer than its header says, or ends inside a field.
    #[error("{}: the checkpoint is truncated or damaged: {what}", path.display())]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What was found.
        what: String,
    },
    /// The payload's checksum is not the stored one.
    #[error(
        "{}: checksum mismatch (stored {stored:#018x}, computed {computed:#018x}): the file is damaged",
        path.display()
    )]
    Checksum {
        /// The file.
        path: PathBuf,
        /// The stored checksum.
        stored: u64,
        /// The checksum of the payload read.
        computed: u64,
    },
    /// The state does not fit the scene rebuilt from the checkpoint's `scene.ron`.
    #[error(
        "{}: the checkpoint does not fit its scene: {what}: the checkpoint has {found}, the rebuilt scene {expected}; hint: the scene's mesh files may have changed since the run started",
        path.display()
    )]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// Which size.
        what: String,
        /// In the checkpoint.
        found: String,
        /// In the rebuilt scene.
        expected: String,
    },
    /// `oif resume --set` of a field that only describes the initial state or the run's set-up.
    #[error(
        "`--set {arg}`: `{path}` cannot change in a running state: {reason}; hint: change it in the scene and run it from its start (`oif run SCENE --set {arg}`)"
    )]
    FixedField {
        /// The `PATH=VALUE` given.
        arg: String,
        /// The field.
        path: String,
        /// Why it cannot change.
        reason: &'static str,
    },
    /// The checkpoint's outputs have another layout (`record.cells`) than the rebuilt scene's.
    #[error(
        "{}: the checkpoint's outputs do not fit the scene's layout of `record.cells`: {detail}; a resumed run continues its files as they began; hint: resume with the layout the run began with, `--set record.cells=columns` (the objects' columns in `series.csv`, one `.pvd` per object) or `--set record.cells=table` (`cells.csv`, one `.pvd` per population)",
        dir.display()
    )]
    Layout {
        /// The run folder.
        dir: PathBuf,
        /// What does not fit.
        detail: String,
    },
    /// `oif resume --set` changes that would change the columns of the run's `series.csv`.
    #[error(
        "`--set {args}`: the change would change the columns of `series.csv` ({was} columns so far, {now} with it; the first that differs: `{first_was}` → `{first_now}`), and a resumed run continues its series; hint: record it in a new run (`oif run SCENE --set …`), or change only values that keep the columns"
    )]
    ColumnsChanged {
        /// The changes, joined.
        args: String,
        /// The series' columns so far.
        was: usize,
        /// With the change.
        now: usize,
        /// The first column that differs, so far (`none` past the end).
        first_was: String,
        /// That column with the change.
        first_now: String,
    },
    /// `scene.ron` is not the text the checkpointed run was built from.
    #[error(
        "{}:{line}: the scene was edited after the checkpoint was written: line {line} was `{was}`, now `{now}`; a resume continues the scene it checkpointed, and its state would keep part of what the edit changes (the fluid's forcing, the objects' rest shapes); hint: undo the edit to resume it (`oif resume DIR --steps N` runs on for N more steps; `oif resume DIR --set PATH=VALUE` continues with a change, applied whole), or run the edited scene from its start (`oif run {}`)",
        path.display(),
        path.display()
    )]
    SceneEdited {
        /// The edited `scene.ron`.
        path: PathBuf,
        /// The first line that differs (1-based).
        line: usize,
        /// That line as the run had it (`end of file` past its end).
        was: String,
        /// That line now.
        now: String,
    },
}

/// The first line (1-based) at which `now` differs from `was`, with both lines (`end of
/// file` for a text that ends before it); `None` when they are the same text.
pub(crate) fn first_difference(was: &str, now: &str) -> Option<(usize, String, String)> {
    if was == now {
        return None;
    }
    let mut a = was.lines();
    let mut b = now.lines();
    let mut line = 1;
    loop {
        match (a.next(), b.next()) {
            (Some(x), Some(y)) if x == y => line += 1,
            (None, None) => {
                // Only the line ends differ (a final newline, `\r\n`).
                return Some((line, "a line end".into(), "another line end".into()));
            }
            (x, y) => {
                let show =
                    |l: Option<&str>| l.map_or("end of file".to_owned(), |l| l.trim().to_owned());
                return Some((line, show(x), show(y)));
            }
        }
    }
}
