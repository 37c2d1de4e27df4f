//! Field overrides of a scene, `--set PATH=VALUE`: one field of the RON text replaced (or added)
//! before the scene is parsed and built.
//!
//! A PATH walks the RON structure of the scene from its outer `( … )`:
//!
//! - `.name` (or a leading `name`) is a field of a struct, `stop` or `fluid.grid`; a tagged
//!   value is transparent, so `mesh.level` is the `level` of `mesh: icosphere(level: 3)` and
//!   `stop.max_steps` that of `stop: converged(max_steps: 500)`;
//! - `[N]` or `.N` is item N (0-based) of a list or component N of a tuple, `objects[0]`,
//!   `fluid.grid[2]`, `stop.0` (the 450 of `stop: steps(450)`);
//! - `[word]` (or `["word"]`) is the item of a list whose `name` field is `"word"` or whose tag
//!   is `word`: `objects[cell]`, `moduli[stretching]`, `boundaries[wall]` (the first item so
//!   tagged when several are: use an index for the others).
//!
//! VALUE is RON text and replaces the field's value as written, so enum tags and struct names
//! of everything else stay as they are (`ron::Value` would lose them: it reads
//! `icosphere(level: 3)` as an anonymous map and `steps(450)` as a bare number). A field that
//! the text leaves out (a default) is added to its struct; the schema decides whether such a
//! field exists ([`crate::scene::SceneSource::with_overrides`] turns its refusal into
//! [`OverrideError::NoSuchPath`]). A value of the wrong type is the scene's usual parse error,
//! pointing into the modified text.
//!
//! The edit works on the text itself: [`parse_tree`] reads the RON into a small tree that keeps
//! every value's byte span, and [`apply`] splices VALUE into the span of the target. The
//! comments and layout of the rest of the scene are kept, and `oif show --set` prints it.
//! A sweep (`oif sweep --vary PATH=V1,V2`) applies one [`Override`] per member the same way.

use std::fmt;
use std::ops::Range;

/// One `PATH=VALUE`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Override {
    /// The path, parsed.
    pub path: FieldPath,
    /// The RON text of the new value.
    pub value: String,
}

impl Override {
    /// Parses `PATH=VALUE` (the first `=` that is not inside a `["…"]` selector splits).
    pub fn parse(arg: &str) -> Result<Self, OverrideError> {
        let split = split_at_equals(arg).ok_or_else(|| OverrideError::Syntax {
            arg: arg.to_owned(),
            message: "expected PATH=VALUE, e.g. `dt=0.1` or `objects[0].mass=2.0`".into(),
        })?;
        let (path, value) = (&arg[..split], arg[split + 1..].trim());
        let path = FieldPath::parse(path.trim()).map_err(|message| OverrideError::Syntax {
            arg: arg.to_owned(),
            message,
        })?;
        if value.is_empty() {
            return Err(OverrideError::Syntax {
                arg: arg.to_owned(),
                message: "the VALUE after `=` is empty".into(),
            });
        }
        if let Err(message) = check_single_value(value) {
            return Err(OverrideError::Syntax {
                arg: arg.to_owned(),
                message: format!("VALUE `{value}` is not one RON value: {message}"),
            });
        }
        Ok(Self {
            path,
            value: value.to_owned(),
        })
    }
}

impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.path, self.value)
    }
}

impl std::str::FromStr for Override {
    type Err = OverrideError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Override::parse(s)
    }
}

fn split_at_equals(arg: &str) -> Option<usize> {
    let mut in_quotes = false;
    for (i, c) in arg.char_indices() {
        match c {
            '"' => in_quotes = !in_quotes,
            '=' if !in_quotes => return Some(i),
            _ => {}
        }
    }
    None
}

/// One step of a [`FieldPath`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Segment {
    /// A struct field by name.
    Field(String),
    /// A list item or tuple component by 0-based index.
    Index(usize),
    /// The list item with `name: "…"` or tag `…`.
    Select(String),
}

impl fmt::Display for Segment {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Segment::Field(n) => write!(f, ".{n}"),
            Segment::Index(i) => write!(f, "[{i}]"),
            Segment::Select(s) if is_ident(s) => write!(f, "[{s}]"),
            Segment::Select(s) => write!(f, "[\"{s}\"]"),
        }
    }
}

/// A dotted path into a scene, `objects[cell].moduli[stretching].ks`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldPath(pub Vec<Segment>);

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s: String = self.0.iter().map(ToString::to_string).collect();
        f.write_str(s.strip_prefix('.').unwrap_or(&s))
    }
}

fn is_ident(s: &str) -> bool {
    let mut c = s.chars();
    c.next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && c.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

impl FieldPath {
    /// Parses the grammar of the module docs.
    pub fn parse(s: &str) -> Result<Self, String> {
        let b = s.as_bytes();
        let mut segs = Vec::new();
        let mut i = 0;
        let word = |i: &mut usize| {
            let start = *i;
            while *i < b.len() && (b[*i].is_ascii_alphanumeric() || b[*i] == b'_') {
                *i += 1;
            }
            &s[start..*i]
        };
        if s.is_empty() {
            return Err("the PATH is empty".into());
        }
        let mut first = true;
        while i < b.len() {
            match b[i] {
                b'[' => {
                    i += 1;
                    let inner = if b.get(i) == Some(&b'"') {
                        let end = s[i + 1..].find('"').ok_or("unterminated `[\"` in PATH")?;
                        let w = &s[i + 1..i + 1 + end];
                        i += end + 2;
                        Segment::Select(w.to_owned())
                    } else {
                        let w = word(&mut i);
                        if w.is_empty() {
                            return Err(format!("expected an index or a name after `[` at {i}"));
                        }
                        match w.parse::<usize>() {
                            Ok(n) => Segment::Index(n),
                            Err(_) if is_ident(w) => Segment::Select(w.to_owned()),
                            Err(_) => return Err(format!("`[{w}]`: expected an index or a name")),
                        }
                    };
                    if b.get(i) != Some(&b']') {
                        return Err(format!("expected `]` at {i} in PATH"));
                    }
                    i += 1;
                    segs.push(inner);
                }
                b'.' if !first => {
                    i += 1;
                    let w = word(&mut i);
                    segs.push(segment_of_word(w)?);
                }
                _ if first => {
                    let w = word(&mut i);
                    segs.push(segment_of_word(w)?);
                }
                c => return Err(format!("unexpected `{}` at {i} in PATH", c as char)),
            }
            first = false;
        }
        Ok(FieldPath(segs))
    }
}

fn segment_of_word(w: &str) -> Result<Segment, String> {
    if w.is_empty() {
        return Err("an empty segment in PATH (`..`, or a trailing `.`)".into());
    }
    match w.parse::<usize>() {
        Ok(n) => Ok(Segment::Index(n)),
        Err(_) if is_ident(w) => Ok(Segment::Field(w.to_owned())),
        Err(_) => Err(format!("`{w}` is neither a field name nor an index")),
    }
}

/// Why an override cannot be applied (exit status 2).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum OverrideError {
    /// `PATH=VALUE` is malformed.
    #[error("--set {arg}: {message}")]
    Syntax {
        /// The argument as given.
        arg: String,
        /// What is wrong.
        message: String,
    },
    /// A segment of the path does not exist in the scene.
    #[error("--set {arg}: `{missing}` does not exist in {at}; valid here: {}", if valid.is_empty() { "none".to_string() } else { valid.join(", ") })]
    NoSuchPath {
        /// The argument as given.
        arg: String,
        /// The first segment that does not exist, as written (`.kss`, `[4]`, `[cell]`).
        missing: String,
        /// The path before it (or `the scene`).
        at: String,
        /// What exists at that level.
        valid: Vec<String>,
    },
    /// The scene text is not RON that the override reader understands.
    #[error("--set {arg}: cannot read the scene's text: {message}")]
    Text {
        /// The argument as given.
        arg: String,
        /// What the reader met.
        message: String,
    },
}

/// A RON value with the byte span of its text.
#[derive(Debug, Clone)]
pub struct Node {
    /// Bytes of the value in the text.
    pub span: Range<usize>,
    /// What it is.
    pub kind: Kind,
}

/// The shapes of RON values that paths walk through.
#[derive(Debug, Clone)]
pub enum Kind {
    /// `tag(a: 1, b: 2)` or `(a: 1)`: fields by name; `close` is the byte of `)`.
    Struct {
        /// The tag, if any.
        tag: Option<String>,
        /// Fields in order.
        fields: Vec<(String, Node)>,
        /// Offset of the closing parenthesis.
        close: usize,
    },
    /// `tag(1, 2)`, `(1, 2)` or `()`: components by index.
    Tuple {
        /// The tag, if any.
        tag: Option<String>,
        /// The components.
        items: Vec<Node>,
        /// Offset of the closing parenthesis.
        close: usize,
    },
    /// `[a, b]`.
    List(Vec<Node>),
    /// `{k: v}` (no paths into maps).
    Map,
    /// A bare identifier: `true`, `trilinear`, `tetrahedron`.
    Ident(String),
    /// A string literal, unescaped.
    Str(String),
    /// A number or a character.
    Other,
}

impl Node {
    fn tag(&self) -> Option<&str> {
        match &self.kind {
            Kind::Struct { tag, .. } | Kind::Tuple { tag, .. } => tag.as_deref(),
            Kind::Ident(s) => Some(s),
            _ => None,
        }
    }

    fn field(&self, name: &str) -> Option<&Node> {
        match &self.kind {
            Kind::Struct { fields, .. } => fields.iter().find(|(n, _)| n == name).map(|(_, v)| v),
            _ => None,
        }
    }

    /// What a list item is called by a `[word]` selector: its `name` field, else its tag.
    fn selector(&self) -> Option<String> {
        match self.field("name").map(|n| &n.kind) {
            Some(Kind::Str(s)) => Some(s.clone()),
            _ => self.tag().map(str::to_owned),
        }
    }
}

/// Reads a whole scene text: attributes `#![…]`, one value, comments anywhere.
pub fn parse_tree(text: &str) -> Result<Node, String> {
    let mut p = Parser { s: text, i: 0 };
    p.skip_trivia()?;
    while p.s[p.i..].starts_with("#!") {
        let end = p.s[p.i..].find(']').ok_or("unterminated `#![`")?;
        p.i += end + 1;
        p.skip_trivia()?;
    }
    let v = p.value()?;
    p.skip_trivia()?;
    if p.i != text.len() {
        return Err(p.err("text after the scene's closing `)`"));
    }
    Ok(v)
}

/// Checks that `value` is one RON value (so that it cannot close the field it replaces and
/// open others).
pub fn check_single_value(value: &str) -> Result<(), String> {
    let mut p = Parser { s: value, i: 0 };
    p.skip_trivia()?;
    p.value()?;
    p.skip_trivia()?;
    if p.i != value.len() {
        return Err(p.err("text after the value"));
    }
    Ok(())
}

struct Parser<'a> {
    s: &'a str,
    i: usize,
}

impl Parser<'_> {
    fn err(&self, what: &str) -> String {
        let line = self.s[..self.i.min(self.s.len())].matches('\n').count() + 1;
        format!("{what} (line {line})")
    }

    fn peek(&self) -> Option<u8> {
        self.s.as_bytes().get(self.i).copied()
    }

    fn skip_trivia(&mut self) -> Result<(), String> {
        loop {
            let rest = &self.s[self.i..];
            if let Some(c) = rest.chars().next()
                && c.is_whitespace()
            {
                self.i += c.len_utf8();
            } else if rest.starts_with("//") {
                self.i += rest.find('\n').unwrap_or(rest.len());
            } else if rest.starts_with("/*") {
                // RON block comments nest.
                let mut depth = 0usize;
                let b = self.s.as_bytes();
                loop {
                    if self.i + 1 >= b.len() {
                        return Err(self.err("unterminated `/*` comment"));
                    }
                    match (b[self.i], b[self.i + 1]) {
                        (b'/', b'*') => {
                            depth += 1;
                            self.i += 2;
                        }
                        (b'*', b'/') => {
                            depth -= 1;
                            self.i += 2;
                            if depth == 0 {
                                break;
                            }
                        }
                        _ => self.i += 1,
                    }
                }
            } else {
                return Ok(());
            }
        }
    }

    fn expect(&mut self, c: u8) -> Result<(), String> {
        self.skip_trivia()?;
        if self.peek() == Some(c) {
            self.i += 1;
            Ok(())
        } else {
            Err(self.err(&format!("expected `{}`", c as char)))
        }
    }

    fn ident(&mut self) -> Option<String> {
        let b = self.s.as_bytes();
        let start = self.i;
        if self.s[self.i..].starts_with("r#") {
            self.i += 2;
        }
        let body = self.i;
        while self.i < b.len() && (b[self.i].is_ascii_alphanumeric() || b[self.i] == b'_') {
            self.i += 1;
        }
        if self.i == body || b[body].is_ascii_digit() {
            self.i = start;
            return None;
        }
        Some(self.s[body..self.i].to_owned())
    }

    /// Whether an identifier followed by `:` comes next (a struct's first field).
    fn field_ahead(&mut self) -> bool {
        let at = self.i;
        let ok = self.ident().is_some() && {
            let _ = self.skip_trivia();
            self.peek() == Some(b':')
        };
        self.i = at;
        ok
    }

    fn value(&mut self) -> Result<Node, String> {
        self.skip_trivia()?;
        let start = self.i;
        let c = self.peek().ok_or_else(|| self.err("expected a value"))?;
        let kind = match c {
            b'(' => self.parens(None)?,
            b'[' => {
                self.i += 1;
                let items = self.seq(b']')?;
                Kind::List(items)
            }
            b'{' => {
                self.i += 1;
                loop {
                    self.skip_trivia()?;
                    if self.peek() == Some(b'}') {
                        self.i += 1;
                        break;
                    }
                    self.value()?;
                    self.expect(b':')?;
                    self.value()?;
                    self.skip_trivia()?;
                    match self.peek() {
                        Some(b',') => self.i += 1,
                        Some(b'}') => {}
                        _ => return Err(self.err("expected `,` or `}` in a map")),
                    }
                }
                Kind::Map
            }
            b'"' => Kind::Str(self.string()?),
            b'\'' => {
                self.i += 1;
                if self.peek() == Some(b'\\') {
                    self.i += 1;
                }
                let ch = self.s[self.i..]
                    .chars()
                    .next()
                    .ok_or_else(|| self.err("unterminated character"))?;
                self.i += ch.len_utf8();
                let close = self.s[self.i..]
                    .find('\'')
                    .ok_or_else(|| self.err("unterminated character"))?;
                self.i += close + 1;
                Kind::Other
            }
            b'r' | b'b' if self.raw_or_byte_string()? => Kind::Other,
            c if c.is_ascii_digit() || c == b'-' || c == b'+' || c == b'.' => {
                let b = self.s.as_bytes();
                self.i += 1;
                while self.i < b.len()
                    && (b[self.i].is_ascii_alphanumeric()
                        || matches!(b[self.i], b'.' | b'_')
                        || (matches!(b[self.i], b'-' | b'+')
                            && matches!(b[self.i - 1], b'e' | b'E')))
                {
                    self.i += 1;
                }
                Kind::Other
            }
            _ => {
                let name = self
                    .ident()
                    .ok_or_else(|| self.err(&format!("unexpected `{}`", c as char)))?;
                let after = self.i;
                self.skip_trivia()?;
                if self.peek() == Some(b'(') {
                    self.parens(Some(name))?
                } else {
                    self.i = after;
                    Kind::Ident(name)
                }
            }
        };
        Ok(Node {
            span: start..self.i,
            kind,
        })
    }

    /// `(`…`)` from the opening parenthesis: a struct if a `name:` comes first.
    fn parens(&mut self, tag: Option<String>) -> Result<Kind, String> {
        self.i += 1;
        self.skip_trivia()?;
        if self.field_ahead() {
            let mut fields = Vec::new();
            loop {
                self.skip_trivia()?;
                if self.peek() == Some(b')') {
                    let close = self.i;
                    self.i += 1;
                    return Ok(Kind::Struct { tag, fields, close });
                }
                let name = self
                    .ident()
                    .ok_or_else(|| self.err("expected a field name"))?;
                self.expect(b':')?;
                let v = self.value()?;
                fields.push((name, v));
                self.skip_trivia()?;
                match self.peek() {
                    Some(b',') => self.i += 1,
                    Some(b')') => {}
                    _ => return Err(self.err("expected `,` or `)` after a field")),
                }
            }
        }
        let items = self.seq(b')')?;
        Ok(Kind::Tuple {
            tag,
            items,
            close: self.i - 1,
        })
    }

    /// Comma-separated values up to and including `end`.
    fn seq(&mut self, end: u8) -> Result<Vec<Node>, String> {
        let mut items = Vec::new();
        loop {
            self.skip_trivia()?;
            if self.peek() == Some(end) {
                self.i += 1;
                return Ok(items);
            }
            items.push(self.value()?);
            self.skip_trivia()?;
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(c) if c == end => {}
                _ => return Err(self.err(&format!("expected `,` or `{}`", end as char))),
            }
        }
    }

    fn string(&mut self) -> Result<String, String> {
        self.i += 1;
        let mut out = String::new();
        let mut chars = self.s[self.i..].char_indices();
        while let Some((k, c)) = chars.next() {
            match c {
                '"' => {
                    self.i += k + 1;
                    return Ok(out);
                }
                '\\' => {
                    if let Some((_, e)) = chars.next() {
                        out.push(match e {
                            'n' => '\n',
                            't' => '\t',
                            e => e,
                        });
                    }
                }
                c => out.push(c),
            }
        }
        Err(self.err("unterminated string"))
    }

    /// `r"…"`, `r#"…"#`, `b"…"`, `br"…"`: skips it and returns true; false if not one.
    fn raw_or_byte_string(&mut self) -> Result<bool, String> {
        let rest = &self.s[self.i..];
        let (skip, raw) = if rest.starts_with("br") {
            (2, true)
        } else if rest.starts_with('r') {
            (1, true)
        } else if rest.starts_with("b\"") {
            (1, false)
        } else {
            return Ok(false);
        };
        let after = &rest[skip..];
        if !raw {
            self.i += skip;
            self.string()?;
            return Ok(true);
        }
        let hashes = after.len() - after.trim_start_matches('#').len();
        if !after[hashes..].starts_with('"') {
            return Ok(false);
        }
        let close = format!("\"{}", "#".repeat(hashes));
        let body = skip + hashes + 1;
        let end = rest[body..]
            .find(&close)
            .ok_or_else(|| self.err("unterminated raw string"))?;
        self.i += body + end + close.len();
        Ok(true)
    }
}

/// Where [`apply`] put the value: the byte range in the new text, and whether it added a field
/// that the text did not have (which the schema may refuse), with the path to that field.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Edit {
    /// The bytes of the new text that the override wrote.
    pub span: Range<usize>,
    /// The fields added, outermost first, when the path ran past the text (`None`: replaced).
    pub added: Option<Added>,
}

/// Fields added by an override.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Added {
    /// The path up to the struct they were added to.
    pub at: String,
    /// The added field names, outermost first.
    pub fields: Vec<String>,
}

/// Applies one override to a scene text: the new text and where the value went.
pub fn apply(text: &str, ov: &Override) -> Result<(String, Edit), OverrideError> {
    let arg = ov.to_string();
    let root = parse_tree(text).map_err(|message| OverrideError::Text {
        arg: arg.clone(),
        message,
    })?;
    let mut node = &root;
    let segs = &ov.path.0;
    for (k, seg) in segs.iter().enumerate() {
        let here = if k == 0 {
            "the scene".to_string()
        } else {
            format!("`{}`", FieldPath(segs[..k].to_vec()))
        };
        let missing = |valid: Vec<String>| OverrideError::NoSuchPath {
            arg: arg.clone(),
            missing: seg.to_string().trim_start_matches('.').to_owned(),
            at: here.clone(),
            valid,
        };
        // A tagged newtype around a struct, `Some((a: 1))`, is as transparent as a tag.
        if let (Segment::Field(_), Kind::Tuple { items, .. }) = (seg, &node.kind)
            && items.len() == 1
            && matches!(items[0].kind, Kind::Struct { .. })
        {
            node = &items[0];
        }
        node = match (seg, &node.kind) {
            (Segment::Field(name), Kind::Struct { fields, close, .. }) => {
                match fields.iter().find(|(n, _)| n == name) {
                    Some((_, v)) => v,
                    None => {
                        // A field the text leaves out: add it (and any struct below it).
                        let rest = &segs[k..];
                        let mut names = Vec::new();
                        for s in rest {
                            match s {
                                Segment::Field(n) => names.push(n.clone()),
                                _ => {
                                    return Err(missing(
                                        fields.iter().map(|(n, _)| n.clone()).collect(),
                                    ));
                                }
                            }
                        }
                        let mut inner = ov.value.clone();
                        for n in names[1..].iter().rev() {
                            inner = format!("({n}: {inner})");
                        }
                        let (at, insert) = match fields.last() {
                            Some((_, last)) => (last.span.end, format!(", {name}: {inner}")),
                            None => (*close, format!("{name}: {inner}")),
                        };
                        let new = format!("{}{insert}{}", &text[..at], &text[at..]);
                        let start = at + insert.find(name.as_str()).unwrap_or(0);
                        return Ok((
                            new,
                            Edit {
                                span: start..at + insert.len(),
                                added: Some(Added {
                                    at: here,
                                    fields: names,
                                }),
                            },
                        ));
                    }
                }
            }
            (Segment::Field(name), Kind::Tuple { items, close, .. }) if items.is_empty() => {
                // `()` is an empty struct as much as an empty tuple.
                let mut inner = ov.value.clone();
                for s in segs[k + 1..].iter().rev() {
                    match s {
                        Segment::Field(n) => inner = format!("({n}: {inner})"),
                        _ => return Err(missing(Vec::new())),
                    }
                }
                let insert = format!("{name}: {inner}");
                let new = format!("{}{insert}{}", &text[..*close], &text[*close..]);
                return Ok((
                    new,
                    Edit {
                        span: *close..*close + insert.len(),
                        added: Some(Added {
                            at: here,
                            fields: segs[k..]
                                .iter()
                                .map(|s| s.to_string()[1..].to_owned())
                                .collect(),
                        }),
                    },
                ));
            }
            (Segment::Index(i), Kind::List(items))
            | (Segment::Index(i), Kind::Tuple { items, .. }) => items
                .get(*i)
                .ok_or_else(|| missing(index_range(items.len())))?,
            (Segment::Select(word), Kind::List(items)) => items
                .iter()
                .find(|it| it.selector().as_deref() == Some(word.as_str()))
                .ok_or_else(|| missing(selectors(items)))?,
            (_, Kind::Struct { fields, .. }) => {
                return Err(missing(fields.iter().map(|(n, _)| n.clone()).collect()));
            }
            (_, Kind::List(items)) => return Err(missing(selectors(items))),
            (Segment::Field(_) | Segment::Select(_), Kind::Tuple { items, .. }) => {
                return Err(missing(index_range(items.len())));
            }
            _ => return Err(missing(Vec::new())),
        };
    }
    let span = node.span.clone();
    let new = format!("{}{}{}", &text[..span.start], ov.value, &text[span.end..]);
    Ok((
        new,
        Edit {
            span: span.start..span.start + ov.value.len(),
            added: None,
        },
    ))
}

fn index_range(n: usize) -> Vec<String> {
    match n {
        0 => Vec::new(),
        1 => vec!["[0]".into()],
        n => vec![format!("[0]..[{}]", n - 1)],
    }
}

fn selectors(items: &[Node]) -> Vec<String> {
    let mut v = index_range(items.len());
    for it in items {
        if let Some(s) = it.selector() {
            let s = Segment::Select(s).to_string();
            if !v.contains(&s) {
                v.push(s);
            }
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = r#"// a scene
(
    name: "s", // the name
    objects: [
        (
            name: "cell",
            mesh: icosphere(level: 3),
            moduli: [stretching(ks: 1.0), bending(kb: 0.1)],
        ),
        (name: "b", mesh: tetrahedron, moduli: []),
    ],
    fluid: (grid: (10, 12, 14), agrid: 1.0),
    stop: steps(450),
    record: (),
)
"#;

    fn set(text: &str, arg: &str) -> Result<String, OverrideError> {
        apply(text, &Override::parse(arg)?).map(|(t, _)| t)
    }

    #[test]
    fn paths_parse_and_print_back() {
        for p in [
            "dt",
            "stop.max_steps",
            "objects[0].mass",
            "objects[cell].moduli[stretching].ks",
            "fluid.grid[2]",
            "objects[\"a b\"].mass",
        ] {
            assert_eq!(FieldPath::parse(p).unwrap().to_string(), p);
        }
        assert_eq!(
            FieldPath::parse("fluid.grid.2").unwrap(),
            FieldPath::parse("fluid.grid[2]").unwrap()
        );
        for bad in ["", ".dt", "a..b", "a[", "a[]", "a[1", "a.", "a-b"] {
            assert!(FieldPath::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn values_must_be_one_ron_value() {
        assert!(Override::parse("dt=0.1").is_ok());
        assert!(Override::parse("stop=converged(max_force: 1e-3, max_steps: 10)").is_ok());
        assert!(Override::parse("name=\"a=b\"").is_ok());
        for bad in ["dt", "dt=", "dt=1), x: (2", "dt=1 2", "=1"] {
            assert!(Override::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn replaces_the_span_and_keeps_the_rest() {
        let t = set(SCENE, "objects[cell].moduli[stretching].ks=2.5").unwrap();
        assert!(t.contains("stretching(ks: 2.5), bending(kb: 0.1)"), "{t}");
        assert!(t.contains("// the name") && t.contains("icosphere(level: 3)"));
        assert_eq!(t.len(), SCENE.len());
        let t = set(SCENE, "objects[0].mesh.level=4").unwrap();
        assert!(t.contains("icosphere(level: 4)"));
        let t = set(SCENE, "fluid.grid[1]=20").unwrap();
        assert!(t.contains("grid: (10, 20, 14)"));
        let t = set(SCENE, "stop.0=7").unwrap();
        assert!(t.contains("stop: steps(7)"));
        let t = set(SCENE, "stop=time(3.0)").unwrap();
        assert!(t.contains("stop: time(3.0)"));
        let t = set(SCENE, "objects[b].mesh=icosphere(level: 1)").unwrap();
        assert!(t.contains("(name: \"b\", mesh: icosphere(level: 1), moduli: [])"));
    }

    #[test]
    fn adds_fields_the_text_leaves_out() {
        let (t, e) = apply(SCENE, &Override::parse("dt=0.5").unwrap()).unwrap();
        assert!(t.contains("record: (), dt: 0.5,\n)"), "{t}");
        assert_eq!(&t[e.span.clone()], "dt: 0.5");
        assert_eq!(e.added.unwrap().fields, ["dt"]);
        let t = set(SCENE, "objects[1].place.rotate.degrees=90").unwrap();
        assert!(
            t.contains("moduli: [], place: (rotate: (degrees: 90))"),
            "{t}"
        );
        let t = set(SCENE, "record.vtk=false").unwrap();
        assert!(t.contains("record: (vtk: false)"), "{t}");
        parse_tree(&t).unwrap();
    }

    #[test]
    fn unknown_segments_are_named_with_what_exists() {
        let e = set(SCENE, "objects[cel].mass=1").unwrap_err().to_string();
        assert!(e.contains("`[cel]` does not exist in `objects`"), "{e}");
        assert!(e.contains("[0]..[1], [cell], [b]"), "{e}");
        let e = set(SCENE, "objects[2].mass=1").unwrap_err().to_string();
        assert!(e.contains("`[2]` does not exist"), "{e}");
        let e = set(SCENE, "fluid.grid.x=1").unwrap_err().to_string();
        assert!(
            e.contains("`x` does not exist in `fluid.grid`; valid here: [0]..[2]"),
            "{e}"
        );
        let e = set(SCENE, "name.x=1").unwrap_err().to_string();
        assert!(e.contains("`x` does not exist in `name`"), "{e}");
        let e = set(SCENE, "fluid[0]=1").unwrap_err().to_string();
        assert!(e.contains("valid here: grid, agrid"), "{e}");
    }

    #[test]
    fn reads_ron_lexical_forms() {
        let t = r##"#![enable(implicit_some)]
/* a /* nested */ comment */ (a: r#"x")y"#, b: 'c', c: -1.5e-3, d: {"k": [1]}, e: Some((f: 1)), g: "q\"(")"##;
        let n = parse_tree(t).unwrap();
        let Kind::Struct { fields, .. } = &n.kind else {
            panic!("{n:?}")
        };
        let names: Vec<&str> = fields.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["a", "b", "c", "d", "e", "g"]);
        assert!(matches!(&fields[5].1.kind, Kind::Str(s) if s == "q\"("));
        let t2 = set(t, "e.f=2").unwrap();
        assert!(t2.contains("e: Some((f: 2))"), "{t2}");
        let t2 = set(t, "c=2").unwrap();
        assert!(t2.contains("c: 2, d"));
    }

    #[test]
    fn a_sweep_builds_one_scene_per_value_through_the_library() {
        let base = crate::SceneSource::find("paper/triangle").unwrap();
        for dt in ["0.01", "0.02"] {
            let ov = Override::parse(&format!("dt={dt}")).unwrap();
            let src = base.with_overrides(&[ov]).unwrap();
            let scene = crate::load(&src, &crate::LoadOptions::default()).unwrap();
            assert_eq!(scene.sim.dt(), dt.parse::<f64>().unwrap());
        }
        let e = base
            .with_overrides(&[Override::parse("objects[0].mas=1").unwrap()])
            .unwrap_err();
        match e {
            crate::SceneError::Override(OverrideError::NoSuchPath { missing, valid, .. }) => {
                assert_eq!(missing, "mas");
                assert!(valid.iter().any(|v| v == "mass"), "{valid:?}");
            }
            e => panic!("{e}"),
        }
        // An addition still found after a later override inserted text before it.
        let two = ["dtt=1", "objects[0].mass=2"].map(|a| Override::parse(a).unwrap());
        let e = base.with_overrides(&two).unwrap_err().to_string();
        assert!(
            e.contains("--set dtt=1: `dtt` does not exist in the scene"),
            "{e}"
        );
    }
}
