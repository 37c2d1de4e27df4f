//! Registered entries in a scene read like enum variants, `local_area_proportional(kal: 1.0)`
//! or `immersed_boundary(kernel: roma3)`, although their set is open: the variant name is
//! looked up in a registry and the variant's content is handed to that entry's own typed
//! parser. The moduli ([`ModulusEntry`], `oif_core::registry`), the couplings
//! ([`CouplingEntry`], `oif_integrators::coupling::registry`) and the interactions between
//! objects ([`InteractionEntry`], `oif_core::interaction`) share this reader through
//! [`Registry`].

use oif_core::ModulusSpec;
use oif_core::interaction::{self, InteractionFactory, InteractionSpec};
use oif_core::registry::{self, Entry, ModulusFactory};
use oif_integrators::coupling::registry as couplings;
use oif_integrators::coupling::{CouplingFactory, CouplingSpec};
use serde::de::{self, DeserializeSeed, EnumAccess, VariantAccess, Visitor};
use serde::{Deserialize, Deserializer};
use std::fmt;
use std::marker::PhantomData;
use std::sync::OnceLock;

/// One entry of an object's `moduli` list: a parsed, typed parameter set of a registered
/// modulus.
#[derive(Debug)]
pub struct ModulusEntry(pub Box<dyn ModulusSpec>);

/// A scene's `coupling` section: a parsed, typed parameter set of a registered coupling.
#[derive(Debug)]
pub struct CouplingEntry(pub Box<dyn CouplingSpec>);

/// One entry of a scene's `interactions` list: a parsed, typed parameter set of a registered
/// interaction between objects.
#[derive(Debug)]
pub struct InteractionEntry(pub Box<dyn InteractionSpec>);

/// What the reader needs of a registry.
pub trait Registry: 'static {
    /// A registered entry.
    type Factory: Entry;
    /// What its parser returns.
    type Spec;
    /// What an entry is, for messages: `"modulus"`.
    const WHAT: &'static str;
    /// An example, for messages.
    const EXAMPLE: &'static str;
    /// The registered names, as the `'static` slice serde's enum API wants.
    fn names() -> &'static [&'static str];
    /// Parses its parameters.
    fn parse(
        f: &Self::Factory,
        d: &mut dyn erased_serde::Deserializer<'_>,
    ) -> Result<Self::Spec, erased_serde::Error>;
}

fn leak(names: Vec<&'static str>) -> &'static [&'static str] {
    Box::leak(names.into_boxed_slice())
}

/// The moduli of `oif_core::registry`.
#[derive(Debug)]
pub struct Moduli;

impl Registry for Moduli {
    type Factory = ModulusFactory;
    type Spec = Box<dyn ModulusSpec>;
    const WHAT: &'static str = "modulus";
    const EXAMPLE: &'static str = "`local_area_proportional(kal: 1.0)`";
    fn names() -> &'static [&'static str] {
        static NAMES: OnceLock<&'static [&'static str]> = OnceLock::new();
        NAMES.get_or_init(|| leak(registry::names()))
    }
    fn parse(
        f: &ModulusFactory,
        d: &mut dyn erased_serde::Deserializer<'_>,
    ) -> Result<Self::Spec, erased_serde::Error> {
        (f.parse)(d)
    }
}

/// The couplings of `oif_integrators::coupling::registry`.
#[derive(Debug)]
pub struct Couplings;

impl Registry for Couplings {
    type Factory = CouplingFactory;
    type Spec = Box<dyn CouplingSpec>;
    const WHAT: &'static str = "coupling";
    const EXAMPLE: &'static str = "`immersed_boundary(kernel: roma3)`";
    fn names() -> &'static [&'static str] {
        static NAMES: OnceLock<&'static [&'static str]> = OnceLock::new();
        NAMES.get_or_init(|| leak(couplings::names()))
    }
    fn parse(
        f: &CouplingFactory,
        d: &mut dyn erased_serde::Deserializer<'_>,
    ) -> Result<Self::Spec, erased_serde::Error> {
        (f.parse)(d)
    }
}

/// The interactions of `oif_core::interaction`.
#[derive(Debug)]
pub struct Interactions;

impl Registry for Interactions {
    type Factory = InteractionFactory;
    type Spec = Box<dyn InteractionSpec>;
    const WHAT: &'static str = "interaction";
    const EXAMPLE: &'static str = "`soft_sphere(a: 0.001, n: 1.2, cutoff: 0.3)`";
    fn names() -> &'static [&'static str] {
        static NAMES: OnceLock<&'static [&'static str]> = OnceLock::new();
        NAMES.get_or_init(|| leak(interaction::names()))
    }
    fn parse(
        f: &InteractionFactory,
        d: &mut dyn erased_serde::Deserializer<'_>,
    ) -> Result<Self::Spec, erased_serde::Error> {
        (f.parse)(d)
    }
}

/// The registered modulus names.
pub fn registered_names() -> &'static [&'static str] {
    Moduli::names()
}

/// Reads one entry of registry `R`.
fn read<'de, R: Registry, D: Deserializer<'de>>(d: D) -> Result<R::Spec, D::Error> {
    d.deserialize_enum(R::WHAT, R::names(), EntryVisitor::<R>(PhantomData))
}

impl<'de> Deserialize<'de> for ModulusEntry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        read::<Moduli, D>(d).map(ModulusEntry)
    }
}

impl<'de> Deserialize<'de> for CouplingEntry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        read::<Couplings, D>(d).map(CouplingEntry)
    }
}

impl<'de> Deserialize<'de> for InteractionEntry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        read::<Interactions, D>(d).map(InteractionEntry)
    }
}

struct EntryVisitor<R>(PhantomData<R>);

impl<'de, R: Registry> Visitor<'de> for EntryVisitor<R> {
    type Value = R::Spec;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a {} such as {}", R::WHAT, R::EXAMPLE)
    }

    fn visit_enum<A: EnumAccess<'de>>(self, data: A) -> Result<R::Spec, A::Error> {
        let (factory, variant) = data.variant_seed(NameSeed::<R>(PhantomData))?;
        variant.newtype_variant_seed(ParamsSeed::<R>(factory))
    }
}

/// Reads the variant name through `deserialize_identifier` and finds its factory.
struct NameSeed<R>(PhantomData<R>);

impl<'de, R: Registry> DeserializeSeed<'de> for NameSeed<R> {
    type Value = &'static R::Factory;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_identifier(NameVisitor::<R>(PhantomData))
    }
}

struct NameVisitor<R>(PhantomData<R>);

impl<'de, R: Registry> Visitor<'de> for NameVisitor<R> {
    type Value = &'static R::Factory;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "the name of a registered {}", R::WHAT)
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        registry::entry::<R::Factory>(v).ok_or_else(|| E::unknown_variant(v, R::names()))
    }
}

/// Hands the variant's content to the factory's typed parser.
struct ParamsSeed<R: Registry>(&'static R::Factory);

impl<'de, R: Registry> DeserializeSeed<'de> for ParamsSeed<R> {
    type Value = R::Spec;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        let mut erased = <dyn erased_serde::Deserializer>::erase(d);
        R::parse(self.0, &mut erased)
            .map_err(|e| de::Error::custom(format_args!("in `{}`: {e}", self.0.name())))
    }
}
