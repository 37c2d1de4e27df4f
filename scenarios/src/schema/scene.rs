//! Finding and parsing scenes: files on disk and the built-in scenes embedded from
//! `scenarios/scenes/**/*.ron`.

use crate::error::{SceneError, snippet};
use crate::overrides::{self, Edit, Override, OverrideError};
use crate::spec::SceneSpec;
use ron::extensions::Extensions;
use std::path::{Path, PathBuf};

/// The built-in scenes, by name.
pub const BUILTIN: &[(&str, &str)] = &[
    ("default", include_str!("../../scenes/default.ron")),
    (
        "paper/tetrahedron-uniform",
        include_str!("../../scenes/paper/tetrahedron-uniform.ron"),
    ),
    (
        "paper/tetrahedron-proportional",
        include_str!("../../scenes/paper/tetrahedron-proportional.ron"),
    ),
    (
        "paper/triangle",
        include_str!("../../scenes/paper/triangle.ron"),
    ),
    (
        "paper/sphere-3x2x1-proportional",
        include_str!("../../scenes/paper/sphere-3x2x1-proportional.ron"),
    ),
    ("paper/rbc", include_str!("../../scenes/paper/rbc.ron")),
    (
        "paper/rbc-opening",
        include_str!("../../scenes/paper/rbc-opening.ron"),
    ),
    (
        "paper/sphere-3x2x1",
        include_str!("../../scenes/paper/sphere-3x2x1.ron"),
    ),
    (
        "paper/capsule-shear",
        include_str!("../../scenes/paper/capsule-shear.ron"),
    ),
    (
        "espresso/sphere393-ks",
        include_str!("../../scenes/espresso/sphere393-ks.ron"),
    ),
    (
        "espresso/sphere393-kslin",
        include_str!("../../scenes/espresso/sphere393-kslin.ron"),
    ),
    (
        "espresso/motivation",
        include_str!("../../scenes/espresso/motivation.ron"),
    ),
    (
        "espresso/motivation-4.2",
        include_str!("../../scenes/espresso/motivation-4.2.ron"),
    ),
    (
        "lb/poiseuille-slab",
        include_str!("../../scenes/lb/poiseuille-slab.ron"),
    ),
    (
        "lb/poiseuille-duct",
        include_str!("../../scenes/lb/poiseuille-duct.ron"),
    ),
    ("lb/couette", include_str!("../../scenes/lb/couette.ron")),
    (
        "lb/taylor-green",
        include_str!("../../scenes/lb/taylor-green.ron"),
    ),
    (
        "suspension/channel",
        include_str!("../../scenes/suspension/channel.ron"),
    ),
    (
        "suspension/constriction",
        include_str!("../../scenes/suspension/constriction.ron"),
    ),
    (
        "lb/channel-constriction",
        include_str!("../../scenes/lb/channel-constriction.ron"),
    ),
    (
        "validation/stretch",
        include_str!("../../scenes/validation/stretch.ron"),
    ),
];

/// The names of the built-in scenes.
pub fn builtin_names() -> Vec<&'static str> {
    BUILTIN.iter().map(|(n, _)| *n).collect()
}

/// The text of a scene and where it came from.
#[derive(Debug, Clone)]
pub struct SceneSource {
    /// Scene name (file stem or built-in name).
    pub name: String,
    /// What messages call the file: a path or `builtin:NAME`.
    pub file: String,
    /// The RON text.
    pub text: String,
    /// The folder relative paths resolve against.
    pub dir: PathBuf,
}

impl SceneSource {
    /// A scene from RON text (for studies and tests).
    pub fn from_text(name: &str, text: String) -> Self {
        Self {
            name: name.to_owned(),
            file: format!("builtin:{name}"),
            text,
            dir: PathBuf::from("."),
        }
    }

    /// A built-in scene by name, or a `.ron` file by path.
    pub fn find(name_or_path: &str) -> Result<Self, SceneError> {
        if let Some((name, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
            return Ok(Self::from_text(name, (*text).to_owned()));
        }
        let path = Path::new(name_or_path);
        if path.exists() || name_or_path.ends_with(".ron") {
            let text = std::fs::read_to_string(path).map_err(|source| SceneError::ReadScene {
                path: path.to_owned(),
                source,
            })?;
            return Ok(Self {
                name: path
                    .file_stem()
                    .map_or("scene".into(), |s| s.to_string_lossy().into_owned()),
                file: name_or_path.to_owned(),
                text,
                dir: path.parent().map_or(PathBuf::from("."), Path::to_owned),
            });
        }
        Err(SceneError::UnknownScene {
            name: name_or_path.to_owned(),
            known: builtin_names(),
        })
    }

    /// The scene with `overrides` applied to its text, in order (`--set`, a sweep's members;
    /// [`crate::overrides`]). The result is the text that [`Self::parse`] reads and `oif show`
    /// prints; a value of the wrong type is left for the parse to report. A path that runs past
    /// the text adds the fields it names; when the schema has no such field the error is
    /// [`OverrideError::NoSuchPath`] with the schema's fields at that level.
    pub fn with_overrides(&self, overrides: &[Override]) -> Result<Self, SceneError> {
        let mut out = self.clone();
        let mut added: Vec<(Override, Edit)> = Vec::new();
        for ov in overrides {
            let (text, edit) = overrides::apply(&out.text, ov)?;
            // Earlier additions move by what this edit inserted before them, or grow when it
            // replaced a value inside them.
            let grow = text.len() as isize - out.text.len() as isize;
            let moved = |x: usize| x.saturating_add_signed(grow);
            for (_, e) in &mut added {
                if edit.span.start < e.span.start {
                    e.span = moved(e.span.start)..moved(e.span.end);
                } else if edit.span.start < e.span.end {
                    e.span.end = moved(e.span.end);
                }
            }
            out.text = text;
            if edit.added.is_some() {
                added.push((ov.clone(), edit));
            }
        }
        if added.is_empty() {
            return Ok(out);
        }
        if let Err(e) = ron_options().from_str::<SceneSpec>(&out.text) {
            let at = offset_of(&out.text, e.span.start.line, e.span.start.col);
            let found = match &e.code {
                ron::Error::NoSuchStructField {
                    expected, found, ..
                } => Some((
                    found.clone(),
                    expected.iter().map(|s| s.to_string()).collect(),
                )),
                // A registered entry's own parser reports through a message:
                // "in `stretching`: Unexpected field named `kss`, expected `ks`".
                ron::Error::Message(m) => unknown_field_in_message(m),
                _ => None,
            };
            if let Some((found, valid)) = found
                && let Some((ov, edit)) = added
                    .iter()
                    .find(|(_, ed)| ed.span.start <= at && at <= ed.span.end)
                && let Some(a) = &edit.added
                && a.fields.contains(&found)
            {
                let k = a.fields.iter().position(|f| *f == found).unwrap_or(0);
                let at = if k == 0 {
                    a.at.clone()
                } else {
                    let before = ov.path.0.len() - (a.fields.len() - k);
                    format!(
                        "`{}`",
                        crate::overrides::FieldPath(ov.path.0[..before].to_vec())
                    )
                };
                return Err(OverrideError::NoSuchPath {
                    arg: ov.to_string(),
                    missing: found,
                    at,
                    valid,
                }
                .into());
            }
        }
        Ok(out)
    }

    /// Parses the text against the schema; errors carry file:line:column and a snippet.
    pub fn parse(&self) -> Result<SceneSpec, SceneError> {
        ron_options()
            .from_str::<SceneSpec>(&self.text)
            .map_err(|e| {
                let (line, col) = (e.span.start.line.max(1), e.span.start.col.max(1));
                SceneError::Parse {
                    file: self.file.clone(),
                    line,
                    col,
                    message: e.code.to_string(),
                    snippet: snippet(&self.text, line, col),
                }
            })
    }
}

/// The RON dialect of scenes: newtype variants unwrapped (`local_area_uniform(kal: 1.0)`)
/// and optional values written without `Some(..)`.
pub fn ron_options() -> ron::Options {
    ron::Options::default()
        .with_default_extension(Extensions::UNWRAP_VARIANT_NEWTYPES)
        .with_default_extension(Extensions::IMPLICIT_SOME)
}

/// The byte offset of 1-based `line` and `col` (characters) in `text`.
fn offset_of(text: &str, line: usize, col: usize) -> usize {
    let mut off = 0;
    for (i, l) in text.split_inclusive('\n').enumerate() {
        if i + 1 == line {
            return off
                + l.char_indices()
                    .nth(col.saturating_sub(1))
                    .map_or(l.len(), |(b, _)| b);
        }
        off += l.len();
    }
    text.len()
}

/// `(found, expected)` from a message "… Unexpected field named `x`, expected `a`, `b` …".
fn unknown_field_in_message(m: &str) -> Option<(String, Vec<String>)> {
    let rest = &m[m.find("Unexpected field named `")? + "Unexpected field named `".len()..];
    let found = rest[..rest.find('`')?].to_owned();
    let valid = rest
        .find("expected")
        .map(|i| {
            rest[i..]
                .split('`')
                .skip(1)
                .step_by(2)
                .map(str::to_owned)
                .collect()
        })
        .unwrap_or_default();
    Some((found, valid))
}
