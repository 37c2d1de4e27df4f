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
        /// The error of a lower layer the problem came from (a mesh, a modulus, the initial
        /// forces), if any.
        #[source]
        source: Option<Box<dyn std::error::Error + Send + Sync>>,
    },
    /// A mesh file could not be read.
    #[error("cannot read mesh file {}: {source}; hint: check the path (`@meshes/` resolves against --meshes, else $OIF_MESHES, else names the built-in meshes; `oif check` prints which)", path.display())]
    Io {
        /// The path tried.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A scene names `@meshes/FILE`, no mesh folder was given, and no built-in mesh has that
    /// name.
    #[error("{file}: no built-in mesh of that name (--meshes is not given and $OIF_MESHES is not set, so `@meshes/` names the built-in meshes: {})\nhint: use one of those, or pass `--meshes DIR` or set `OIF_MESHES=DIR` to read `@meshes/` from a folder of your own", known.join(", "))]
    NoBuiltinMesh {
        /// The path written in the scene.
        file: String,
        /// The built-in mesh paths.
        known: Vec<String>,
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
    /// A `--set PATH=VALUE` does not apply to the scene.
    #[error(transparent)]
    Override(#[from] crate::overrides::OverrideError),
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
    /// Which kind of failure it is, for the diagnosis in `summary.json` and the tests.
    pub kind: UnstableKind,
}

/// The diagnosis of an unstable run: what kind of failure stopped it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum UnstableKind {
    /// The blow-up guard: a non-finite value, a node moving too far in one step, a node inside
    /// a boundary, a non-positive fluid density.
    #[default]
    BlowUp,
    /// An oscillation at the step's frequency (the run checks, `crate::checks`): the time
    /// step is too large for the stiffest mode.
    DtTooLarge,
    /// The stored energy grew under damping without driving at a dt well below the
    /// estimated stable step: the laws are dynamically unstable here, whatever the dt.
    LawsUnstable,
    /// The energy grew under damping at a dt near or above the estimate: lowering dt comes
    /// first.
    EnergyGrowth,
    /// The mesh degenerated: min Q_T collapsed, a hinge folded, the surface crossed itself, or
    /// the volume vanished or turned inside out.
    MeshDegenerate,
    /// The fluid's measured Mach number is above the limit.
    FlowTooFast,
    /// Nodes of two objects met inside a contact interaction's offset (`interactions`).
    ObjectsMet,
    /// The overdamped integrator's explicit viscous force is unstable at every dt: the
    /// stability analysis found the viscous operator C's largest eigenvalue at or above γ
    /// (`crate::stability::preflight`).
    ViscosityUnstable,
}

impl UnstableKind {
    /// The diagnosis as written in `summary.json`.
    pub fn name(self) -> &'static str {
        match self {
            UnstableKind::BlowUp => "blow_up",
            UnstableKind::DtTooLarge => "dt_too_large",
            UnstableKind::LawsUnstable => "laws_unstable",
            UnstableKind::EnergyGrowth => "energy_growth",
            UnstableKind::MeshDegenerate => "mesh_degenerate",
            UnstableKind::FlowTooFast => "flow_too_fast",
            UnstableKind::ObjectsMet => "objects_met",
            UnstableKind::ViscosityUnstable => "viscosity_unstable",
        }
    }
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

/// Why one section of a scene does not build, before it is placed in the text. The scene
/// builder's section functions return it; [`BuildError::into_scene_error`] turns it into a
/// [`SceneError`] with file:line:column and a snippet.
#[derive(Debug, Error)]
pub enum BuildError {
    /// A value is out of its domain or inconsistent with another section.
    #[error("{what}")]
    Invalid {
        /// Where in the text to point.
        near: Near,
        /// What is wrong, with a hint.
        what: String,
        /// The lower layer's error, if the problem came from one.
        #[source]
        source: Option<Box<dyn std::error::Error + Send + Sync>>,
    },
    /// Already a scene error (a mesh file that cannot be read or parsed).
    #[error(transparent)]
    Scene(#[from] SceneError),
}

impl BuildError {
    /// An invalid value near `near`.
    pub fn invalid(near: Near, what: String) -> Self {
        BuildError::Invalid {
            near,
            what,
            source: None,
        }
    }

    /// An invalid value near `near` because of `source`.
    pub fn caused(
        near: Near,
        what: String,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> Self {
        BuildError::Invalid {
            near,
            what,
            source: Some(Box::new(source)),
        }
    }

    /// Places the error in the scene text `text` of `file`.
    pub fn into_scene_error(self, file: &str, text: &str) -> SceneError {
        match self {
            BuildError::Invalid { near, what, source } => {
                let (line, col) = near.locate(text);
                SceneError::Invalid {
                    file: file.to_owned(),
                    line,
                    col,
                    what,
                    snippet: snippet(text, line, col),
                    source,
                }
            }
            BuildError::Scene(e) => e,
        }
    }
}

/// Where in a scene's text a validation error points.
///
/// NOTE: this is the one place that finds locations by searching the text. The RON parser
/// gives spans for parse errors only (`SceneSource::parse` uses them); after parsing the spec
/// types carry no positions (ron 0.12 has no span-carrying wrapper for values, and its
/// `RawValue` would give the span of a value, while these messages point at the key, `dt:`,
/// or the object's name). The search skips `//` comments; a needle not found points at 1:1.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Near {
    /// The first occurrence of the text.
    Text(String),
    /// Occurrence number `.1` (0-based) of the text, the last one if there are fewer.
    Nth(String, usize),
    /// The first of these that occurs as a whole word (not preceded by a letter, digit or
    /// `_`).
    Word(Vec<&'static str>),
    /// The first `keyword` at or after the line of occurrence `anchor_nth` of `anchor` (a
    /// deformation of one object: the first one after its name).
    After {
        /// The text to start from (an object's quoted name).
        anchor: String,
        /// Which occurrence of it (0-based).
        anchor_nth: usize,
        /// What to point at from there.
        keyword: &'static str,
    },
}

impl Near {
    /// The first occurrence of `text`.
    pub fn text(text: impl Into<String>) -> Self {
        Near::Text(text.into())
    }

    /// The 1-based line and column it points at in `src`.
    pub fn locate(&self, src: &str) -> (usize, usize) {
        match self {
            Near::Text(t) => locate_nth(src, t, 0),
            Near::Nth(t, n) => locate_nth(src, t, *n),
            Near::Word(needles) => locate_word(src, needles),
            Near::After {
                anchor,
                anchor_nth,
                keyword,
            } => {
                let (line, _) = locate_nth(src, anchor, *anchor_nth);
                let nth = src
                    .lines()
                    .take(line - 1)
                    .map(|l| l.split("//").next().unwrap_or("").matches(keyword).count())
                    .sum();
                locate_nth(src, keyword, nth)
            }
        }
    }
}

/// The 1-based line and column of the first of `needles` that occurs in `src` outside `//`
/// comments as a whole word (not preceded by a letter, digit or `_`), or (1, 1).
fn locate_word(src: &str, needles: &[&str]) -> (usize, usize) {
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

/// The 1-based line and column of occurrence number `nth` (0-based) of `needle` in `src`
/// outside `//` comments, the last one if there are fewer, or (1, 1).
fn locate_nth(src: &str, needle: &str, nth: usize) -> (usize, usize) {
    let mut found = Vec::new();
    for (i, line) in src.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        for (at, _) in code.match_indices(needle) {
            found.push((i + 1, code[..at].chars().count() + 1));
        }
    }
    found.get(nth).or(found.last()).copied().unwrap_or((1, 1))
}
