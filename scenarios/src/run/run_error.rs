//! Why a run, a study or a benchmark failed ([`RunError`]), and the process exit status of
//! each kind: the run layer's errors. A scene's own errors ([`SceneError`]) and the unstable
//! state ([`Unstable`]) are in [`crate::error`], below it.

use crate::checkpoint_error::CheckpointError;
use crate::error::{SceneError, Unstable};
use std::path::PathBuf;
use thiserror::Error;

/// Why a run failed.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum RunError {
    /// The scene was invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The run blew up; the last good state was written.
    #[error(transparent)]
    Unstable(#[from] Unstable),
    /// A command-line argument is invalid.
    #[error("{0}")]
    Usage(String),
    /// A benchmark failed.
    #[error("benchmark failed: {0}")]
    Bench(String),
    /// A study could not measure what it reports.
    #[error("study {study}: {message}")]
    Study {
        /// The study.
        study: String,
        /// What failed, with the member it failed on.
        message: String,
    },
    /// Writing outputs failed (the outputs written before stay whole: `series.csv` holds
    /// whole rows, a file being replaced keeps its old content, no temporary file is left).
    #[error("cannot write {}: {source}; hint: {}", path.display(), write_hint(source))]
    Write {
        /// The path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A checkpoint cannot be read or does not fit the scene it names (exit status 2).
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// SIGINT or SIGTERM stopped the run; the outputs so far (and, with an output folder, a
    /// final checkpoint) were written. Exit status 128 + the signal's number: 130 for SIGINT,
    /// 143 for SIGTERM.
    #[error("interrupted by {} at step {step}{}", signal_name(*signal), match checkpoint {
        Some(dir) => format!("; checkpoint written: continue with `oif resume {}`", dir.display()),
        None => String::new(),
    })]
    Interrupted {
        /// The signal's number.
        signal: i32,
        /// The last step taken.
        step: u64,
        /// The run folder holding the final checkpoint, if one was written.
        checkpoint: Option<PathBuf>,
    },
}

/// `SIGINT`, `SIGTERM` or `signal N`.
fn signal_name(signal: i32) -> String {
    match signal {
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        n => format!("signal {n}"),
    }
}

impl RunError {
    /// The process exit status for this error: 2 invalid input (a checkpoint that cannot be
    /// read included), 3 unstable, 128 + signal when interrupted (130 SIGINT, 143 SIGTERM),
    /// 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            RunError::Scene(_) => 2,
            RunError::Unstable(_) => 3,
            RunError::Usage(_) => 2,
            RunError::Write { .. } | RunError::Bench(_) | RunError::Study { .. } => 1,
            RunError::Checkpoint(_) => 2,
            RunError::Interrupted { signal, .. } => 128 + signal,
        }
    }
}

/// What to do about a failed write, by its kind.
fn write_hint(e: &std::io::Error) -> &'static str {
    match e.kind() {
        std::io::ErrorKind::StorageFull | std::io::ErrorKind::QuotaExceeded => {
            "the disk is full: free space or write to another folder (--out); the outputs so far are kept, whole"
        }
        std::io::ErrorKind::FileTooLarge => {
            "a file outgrew the largest size allowed (`ulimit -f`, the file system's limit): raise the limit, or write fewer or smaller outputs (record.series_every, record.vtk_every)"
        }
        _ => "check that the output folder is writable",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_disk_and_a_file_too_large_get_their_own_hint() {
        let write = |kind| RunError::Write {
            path: PathBuf::from("out/series.csv"),
            source: std::io::Error::from(kind),
        };
        let full = write(std::io::ErrorKind::StorageFull).to_string();
        assert!(full.starts_with("cannot write out/series.csv: "), "{full}");
        assert!(full.contains("hint: the disk is full"), "{full}");
        let large = write(std::io::ErrorKind::FileTooLarge).to_string();
        assert!(large.contains("ulimit -f"), "{large}");
        let denied = write(std::io::ErrorKind::PermissionDenied).to_string();
        assert!(
            denied.contains("hint: check that the output folder is writable"),
            "{denied}"
        );
    }
}
