//! Moduli in a scene read like enum variants, `local_area_proportional(kal: 1.0)`, although
//! their set is open: the variant name is looked up in the registry and the variant's content
//! is handed to that modulus's own typed parser.

use oif_core::ModulusSpec;
use oif_core::registry::{self, ModulusFactory};
use serde::de::{self, DeserializeSeed, EnumAccess, VariantAccess, Visitor};
use serde::{Deserialize, Deserializer};
use std::fmt;
use std::sync::OnceLock;

/// One entry of an object's `moduli` list: a parsed, typed parameter set of a registered
/// modulus.
#[derive(Debug)]
pub struct ModulusEntry(pub Box<dyn ModulusSpec>);

/// The registered names, as the `'static` slice serde's enum API wants.
pub fn registered_names() -> &'static [&'static str] {
    static NAMES: OnceLock<&'static [&'static str]> = OnceLock::new();
    NAMES.get_or_init(|| Box::leak(registry::names().into_boxed_slice()))
}

impl<'de> Deserialize<'de> for ModulusEntry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_enum("modulus", registered_names(), EntryVisitor)
    }
}

struct EntryVisitor;

impl<'de> Visitor<'de> for EntryVisitor {
    type Value = ModulusEntry;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a modulus such as `local_area_proportional(kal: 1.0)`")
    }

    fn visit_enum<A: EnumAccess<'de>>(self, data: A) -> Result<ModulusEntry, A::Error> {
        let (factory, variant) = data.variant_seed(NameSeed)?;
        let spec = variant.newtype_variant_seed(ParamsSeed(factory))?;
        Ok(ModulusEntry(spec))
    }
}

/// Reads the variant name through `deserialize_identifier` and finds its factory.
struct NameSeed;

impl<'de> DeserializeSeed<'de> for NameSeed {
    type Value = &'static ModulusFactory;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_identifier(NameVisitor)
    }
}

struct NameVisitor;

impl<'de> Visitor<'de> for NameVisitor {
    type Value = &'static ModulusFactory;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("the name of a registered modulus")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        registry::find(v).map_err(|_| E::unknown_variant(v, registered_names()))
    }
}

/// Hands the variant's content to the factory's typed parser.
struct ParamsSeed(&'static ModulusFactory);

impl<'de> DeserializeSeed<'de> for ParamsSeed {
    type Value = Box<dyn ModulusSpec>;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        let mut erased = <dyn erased_serde::Deserializer>::erase(d);
        (self.0.parse)(&mut erased)
            .map_err(|e| de::Error::custom(format_args!("in `{}`: {e}", self.0.name)))
    }
}
