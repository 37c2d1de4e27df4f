//! Registered entries in a scene read like enum variants, `local_area_proportional(kal: 1.0)`
//! or `immersed_boundary(kernel: roma3)`, although their set is open: the variant name is
//! looked up in a registry and the variant's content is handed to that entry's own typed
//! parser. The moduli ([`ModulusEntry`], `oif_core::registry`), the couplings
//! ([`CouplingEntry`], `oif_integrators::coupling::registry`) and the interactions between
//! objects ([`InteractionEntry`], `oif_core::interaction`) and the integrators
//! ([`IntegratorEntry`], `oif_integrators::integrator`) share this reader: it is generic over
//! core's [`Entry`], which every registry declared with `oif_core::registry!` implements. A
//! name registered twice is refused with the registry's duplicate error.

use oif_core::ModulusSpec;
use oif_core::RegistryError;
use oif_core::interaction::{InteractionFactory, InteractionSpec};
use oif_core::registry::{self, Entry, ModulusFactory};
use oif_integrators::coupling::{CouplingFactory, CouplingSpec};
use oif_integrators::{IntegratorFactory, IntegratorSpec};
use serde::de::{self, DeserializeSeed, EnumAccess, VariantAccess, Visitor};
use serde::{Deserialize, Deserializer};
use std::fmt;
use std::marker::PhantomData;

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

/// A scene's `integrator` section: a parsed, typed parameter set of a registered integrator.
#[derive(Debug)]
pub struct IntegratorEntry(pub Box<dyn IntegratorSpec>);

/// Reads one entry of registry `R`.
fn read<'de, R: Entry, D: Deserializer<'de>>(d: D) -> Result<Box<R::Spec>, D::Error> {
    d.deserialize_enum(R::WHAT, R::names(), EntryVisitor::<R>(PhantomData))
}

impl<'de> Deserialize<'de> for ModulusEntry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        read::<ModulusFactory, D>(d).map(ModulusEntry)
    }
}

impl<'de> Deserialize<'de> for CouplingEntry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        read::<CouplingFactory, D>(d).map(CouplingEntry)
    }
}

impl<'de> Deserialize<'de> for InteractionEntry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        read::<InteractionFactory, D>(d).map(InteractionEntry)
    }
}

impl<'de> Deserialize<'de> for IntegratorEntry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        read::<IntegratorFactory, D>(d).map(IntegratorEntry)
    }
}

struct EntryVisitor<R>(PhantomData<R>);

impl<'de, R: Entry> Visitor<'de> for EntryVisitor<R> {
    type Value = Box<R::Spec>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a {} such as {}", R::WHAT, R::EXAMPLE)
    }

    fn visit_enum<A: EnumAccess<'de>>(self, data: A) -> Result<Box<R::Spec>, A::Error> {
        let (factory, variant) = data.variant_seed(NameSeed::<R>(PhantomData))?;
        variant.newtype_variant_seed(ParamsSeed::<R>(factory))
    }
}

/// Reads the variant name through `deserialize_identifier` and finds its factory.
struct NameSeed<R>(PhantomData<R>);

impl<'de, R: Entry> DeserializeSeed<'de> for NameSeed<R> {
    type Value = &'static R;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_identifier(NameVisitor::<R>(PhantomData))
    }
}

struct NameVisitor<R>(PhantomData<R>);

impl<'de, R: Entry> Visitor<'de> for NameVisitor<R> {
    type Value = &'static R;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "the name of a registered {}", R::WHAT)
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        registry::find::<R>(v).map_err(|e| match e {
            RegistryError::Unknown { .. } => E::unknown_variant(v, R::names()),
            duplicate => E::custom(duplicate),
        })
    }
}

/// Hands the variant's content to the factory's typed parser.
struct ParamsSeed<R: Entry>(&'static R);

impl<'de, R: Entry> DeserializeSeed<'de> for ParamsSeed<R> {
    type Value = Box<R::Spec>;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        let mut erased = <dyn erased_serde::Deserializer>::erase(d);
        (self.0.parser())(&mut erased)
            .map_err(|e| de::Error::custom(format_args!("in `{}`: {e}", self.0.name())))
    }
}
