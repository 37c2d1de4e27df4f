//! Object names as file names and as CSV fields.
//!
//! An object's name is free text in a scene and names its outputs: `vtk/NAME_00000100.vtp`,
//! `vtk/NAME.pvd`, the `NAME.area` columns of `series.csv`, the object column of
//! `outlines.csv`. [`file_stem`] maps it to a portable file name; two names that map to the
//! same one (`"a,b"` and `"a_b"`, or `"A"` and `"a"` on a case-insensitive file system) would
//! write the same files, so [`check_unique`] refuses them. [`csv_field`] quotes a field as
//! RFC 4180 says. A modulus listed twice in one object acts twice; [`apart`] names its
//! energies apart in the outputs as the plan names its effects (`volume_proportional#2`).

use std::borrow::Cow;

/// The file-name form of an object name: ASCII letters, digits, `-` and `_` kept, every other
/// character `_`.
///
/// ```
/// assert_eq!(oif_scenarios::names::file_stem("a,b"), "a_b");
/// assert_eq!(oif_scenarios::names::file_stem("cell-1"), "cell-1");
/// ```
pub fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The first pair `(i, j)`, i < j, of `names` whose file names are the same, ignoring case
/// (so that outputs do not overwrite each other on case-insensitive file systems either).
/// Names equal as text are left to the caller's own duplicate check.
pub fn check_unique(names: &[&str]) -> Option<(usize, usize)> {
    let stems: Vec<String> = names
        .iter()
        .map(|n| file_stem(n).to_ascii_lowercase())
        .collect();
    for j in 0..names.len() {
        for i in 0..j {
            if stems[i] == stems[j] && names[i] != names[j] {
                return Some((i, j));
            }
        }
    }
    None
}

/// `field` as one CSV field (RFC 4180): in double quotes, with quotes doubled, if it holds a
/// comma, a quote or a line break; as it is otherwise.
///
/// ```
/// use oif_scenarios::names::csv_field;
/// assert_eq!(csv_field("a.area"), "a.area");
/// assert_eq!(csv_field("a,b.area"), "\"a,b.area\"");
/// assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
/// ```
pub fn csv_field(field: &str) -> Cow<'_, str> {
    if field.contains([',', '"', '\n', '\r']) {
        Cow::Owned(format!("\"{}\"", field.replace('"', "\"\"")))
    } else {
        Cow::Borrowed(field)
    }
}

/// `names` with every repeat numbered from its second occurrence, as the plan names repeated
/// effects: `[a, b, a]` → `[a, b, a#2]`. The outputs key an object's energies by these, so that
/// the energies of a modulus listed twice do not overwrite each other.
///
/// ```
/// let n = oif_scenarios::names::apart(["stretching", "bending", "stretching"]);
/// assert_eq!(n, ["stretching", "bending", "stretching#2"]);
/// ```
pub fn apart<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut seen: Vec<&str> = Vec::new();
    for n in names {
        let k = seen.iter().filter(|s| **s == n).count();
        seen.push(n);
        out.push(if k == 0 {
            n.to_owned()
        } else {
            format!("{n}#{}", k + 1)
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_that_collide_as_files_are_found() {
        assert_eq!(check_unique(&["a,b", "c", "a_b"]), Some((0, 2)));
        assert_eq!(check_unique(&["Cell", "cell"]), Some((0, 1)));
        assert_eq!(check_unique(&["a", "b", "a"]), None);
        assert_eq!(check_unique(&["uniform", "proportional"]), None);
    }
}
