//! Errors of loading, building and running scenes. Each names where (file:line:column, object,
//! step, element), what was expected, and a hint.

use std::path::PathBuf;
use thiserror::Error;

/// Why a scene could not be loaded or built (exit status 2).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The RON text does not match the schema.
    #[error("{file}:{line}:{col}: {message}\n{snippet}")]
    Parse {
        /// File name (or `builtin:NAME`).
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What went wrong.
        message: String,
        /// The offending source line with a caret.
        snippet: String,
    },
    /// A value is out of its domain or inconsistent with another.
    #[error("{file}:{line}:{col}: {what}\n{snippet}")]
    Invalid {
        /// File name.
        file: String,
        /// 1-based line of the closest place in the source.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What is wrong, with a hint.
        what: String,
        /// The source line with a caret.
        snippet: String,
    },
    /// A mesh file could not be read.
    #[error("cannot read mesh file {}: {source}; hint: check the path (`@meshes/` resolves against --meshes or OIF_MESHES)", path.display())]
    Io {
        /// The path tried.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A mesh file is malformed.
    #[error("{}:{line}: {message}", path.display())]
    MeshFile {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What was expected.
        message: String,
    },
    /// No built-in scene and no file of that name.
    #[error("no scene file `{name}` and no built-in scene of that name; built-in scenes: {}", known.join(", "))]
    UnknownScene {
        /// What was asked for.
        name: String,
        /// The built-in names.
        known: Vec<&'static str>,
    },
    /// The scene file could not be read.
    #[error("cannot read scene {}: {source}; hint: give the path of a .ron file, or a built-in scene name (`oif list scenes`)", path.display())]
    ReadScene {
        /// The path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Why a run stopped early (exit status 3).
#[derive(Debug, Clone, PartialEq)]
pub struct Unstable {
    /// The step during which it was detected (1-based: the step being taken).
    pub step: u64,
    /// Object name (`"fluid"` for the lattice).
    pub object: String,
    /// Whether the fluid, not a membrane, became unstable.
    pub fluid: bool,
    /// The node or element and what was found.
    pub detail: String,
    /// What to change.
    pub hint: String,
}

impl std::fmt::Display for Unstable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "numerically unstable at step {}: ", self.step)?;
        if self.fluid {
            write!(f, "the fluid")?;
        } else {
            write!(f, "object `{}`", self.object)?;
        }
        write!(f, ": {}; hint: {}", self.detail, self.hint)
    }
}

impl std::error::Error for Unstable {}

/// The hint of a membrane blow-up.
pub const MEMBRANE_HINT: &str = "lower dt (see `oif check` for the estimated stable step)";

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
    /// Writing outputs failed.
    #[error("cannot write {}: {source}; hint: check that the output folder is writable", path.display())]
    Write {
        /// The path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

impl RunError {
    /// The process exit status for this error: 2 invalid input, 3 unstable, 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            RunError::Scene(_) => 2,
            RunError::Unstable(_) => 3,
            RunError::Usage(_) => 2,
            RunError::Write { .. } | RunError::Bench(_) => 1,
        }
    }
}

/// A source line with a caret under column `col` (1-based).
pub fn snippet(src: &str, line: usize, col: usize) -> String {
    let text = src.lines().nth(line.saturating_sub(1)).unwrap_or("");
    let pad: String = text
        .chars()
        .take(col.saturating_sub(1))
        .map(|c| if c == '\t' { '\t' } else { ' ' })
        .collect();
    format!("{line:>5} | {text}\n      | {pad}^")
}

/// The 1-based line and column of the first occurrence of `needle` in `src` outside `//`
/// comments, or (1, 1).
pub fn locate(src: &str, needle: &str) -> (usize, usize) {
    locate_nth(src, needle, 0)
}

/// The 1-based line and column of the first of `needles` that occurs in `src` outside `//`
/// comments as a whole word (not preceded by a letter, digit or `_`), or (1, 1).
pub fn locate_word(src: &str, needles: &[&str]) -> (usize, usize) {
    for needle in needles {
        for (i, line) in src.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for (at, _) in code.match_indices(needle) {
                let before = code[..at].chars().next_back();
                if !before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                    return (i + 1, code[..at].chars().count() + 1);
                }
            }
        }
    }
    (1, 1)
}

/// Like [`locate`], for the occurrence number `nth` (0-based); the last one if there are fewer.
pub fn locate_nth(src: &str, needle: &str, nth: usize) -> (usize, usize) {
    let mut found = Vec::new();
    for (i, line) in src.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        for (at, _) in code.match_indices(needle) {
            found.push((i + 1, code[..at].chars().count() + 1));
        }
    }
    found.get(nth).or(found.last()).copied().unwrap_or((1, 1))
}
