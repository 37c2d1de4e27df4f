//! The modulus registry: each modulus announces itself with
//! `inventory::submit! { ModulusFactory { .. } }` from whichever crate defines it, and scenes
//! find it by name.
//!
//! Because registration goes through `inventory`, a binary must link every crate that
//! registers (`use oif_forces as _;`), or the linker drops it.

use crate::error::RegistryError;
use crate::spec::ModulusSpec;
use serde::de::DeserializeOwned;

/// Parses a modulus's parameters from any self-describing format.
pub type ParseFn = fn(
    &mut dyn erased_serde::Deserializer<'_>,
) -> Result<Box<dyn ModulusSpec>, erased_serde::Error>;

/// A registered modulus: its name, a one-line summary, and its parameter parser.
#[derive(Debug)]
pub struct ModulusFactory {
    /// The name used in scenes, e.g. `"local_area_proportional"`.
    pub name: &'static str,
    /// One line: the law and its parameters.
    pub summary: &'static str,
    /// Parses the typed parameters (a `deny_unknown_fields` struct).
    pub parse: ParseFn,
}

inventory::collect!(ModulusFactory);

/// The [`ParseFn`] of a parameter struct `T`.
pub fn parse_spec<T>(
    d: &mut dyn erased_serde::Deserializer<'_>,
) -> Result<Box<dyn ModulusSpec>, erased_serde::Error>
where
    T: ModulusSpec + DeserializeOwned + 'static,
{
    Ok(Box::new(erased_serde::deserialize::<T>(d)?))
}

/// Every registered factory, sorted by name.
pub fn all() -> Vec<&'static ModulusFactory> {
    let mut v: Vec<&'static ModulusFactory> =
        inventory::iter::<ModulusFactory>.into_iter().collect();
    v.sort_by_key(|f| f.name);
    v
}

/// Every registered name, sorted.
pub fn names() -> Vec<&'static str> {
    all().iter().map(|f| f.name).collect()
}

/// The factory registered as `name`.
pub fn find(name: &str) -> Result<&'static ModulusFactory, RegistryError> {
    inventory::iter::<ModulusFactory>
        .into_iter()
        .find(|f| f.name == name)
        .ok_or_else(|| RegistryError::Unknown {
            name: name.to_owned(),
            known: names(),
        })
}

/// Fails if two factories share a name.
pub fn check() -> Result<(), RegistryError> {
    let all = all();
    for w in all.windows(2) {
        if w[0].name == w[1].name {
            return Err(RegistryError::Duplicate {
                name: w[0].name,
                first: w[0].summary,
                second: w[1].summary,
            });
        }
    }
    Ok(())
}
