//! Registries of styles: every modulus, interaction, coupling scheme and integrator announces
//! itself with `inventory::submit! { SomeFactory { name, summary, parse } }` from whichever
//! crate defines it, and scenes find it by name. One generic implementation serves them all:
//! the [`registry!`](crate::registry!) macro declares a factory type (its struct, its
//! `inventory` collection and its [`Entry`] impl), and the listing, lookup and duplicate check
//! are the generic functions below.
//!
//! Because registration goes through `inventory`, a binary must link every crate that
//! registers (`use oif_forces as _;`), or the linker drops it.
//!
//! ```
//! use oif_core::ModulusFactory;
//! // Nothing in core registers a modulus; a binary linking `oif-forces` would list them.
//! assert!(ModulusFactory::find("no_such_modulus").is_err());
//! assert!(ModulusFactory::check().is_ok());
//! ```

use crate::error::RegistryError;
use crate::spec::ModulusSpec;

#[doc(hidden)]
pub use erased_serde as __erased_serde;
#[doc(hidden)]
pub use inventory as __inventory;
#[doc(hidden)]
pub use serde as __serde;

/// Parses the typed parameters of one registered style from any self-describing format into
/// the registry's spec trait object (`Box<dyn ModulusSpec>`, ...).
pub type ParseFn<S> =
    fn(&mut dyn erased_serde::Deserializer<'_>) -> Result<Box<S>, erased_serde::Error>;

/// A factory type declared with [`registry!`](crate::registry!): what the generic listing,
/// lookup and duplicate check need of it, and what a scene reader needs to parse an entry.
pub trait Entry: inventory::Collect + Sync + std::fmt::Debug + 'static {
    /// The spec trait object its parser returns (`dyn ModulusSpec`).
    type Spec: ?Sized;
    /// What one entry is, for messages: `"modulus"`.
    const WHAT: &'static str;
    /// An entry as a scene writes it, for messages: `` `stretching(ks: 1.0)` ``.
    const EXAMPLE: &'static str;
    /// The name scenes use.
    fn name(&self) -> &'static str;
    /// One line: what it is and its parameters.
    fn summary(&self) -> &'static str;
    /// Its parameter parser.
    fn parser(&self) -> ParseFn<Self::Spec>;
    /// Every registered name, sorted, as the `'static` slice serde's enum API wants (computed
    /// once: the set is fixed when the program starts).
    fn names() -> &'static [&'static str];
}

/// Every registered entry of kind `E`, sorted by name.
pub fn all<E: Entry>() -> Vec<&'static E> {
    let mut v: Vec<&'static E> = inventory::iter::<E>.into_iter().collect();
    v.sort_by_key(|e| e.name());
    v
}

/// The entry of kind `E` registered as `name`: an error naming the registered ones if there is
/// none, and the duplicate error if two crates registered that name (a scene would otherwise
/// get whichever the linker put first).
pub fn find<E: Entry>(name: &str) -> Result<&'static E, RegistryError> {
    let mut found = inventory::iter::<E>
        .into_iter()
        .filter(|e| e.name() == name);
    match (found.next(), found.next()) {
        (Some(only), None) => Ok(only),
        (Some(first), Some(second)) => Err(duplicate_error(first, second)),
        (None, _) => Err(RegistryError::Unknown {
            what: E::WHAT,
            name: name.to_owned(),
            known: E::names().to_vec(),
        }),
    }
}

/// Fails if two entries of kind `E` share a name.
pub fn check<E: Entry>() -> Result<(), RegistryError> {
    match all::<E>().windows(2).find(|w| w[0].name() == w[1].name()) {
        Some(w) => Err(duplicate_error(w[0], w[1])),
        None => Ok(()),
    }
}

fn duplicate_error<E: Entry>(first: &E, second: &E) -> RegistryError {
    RegistryError::Duplicate {
        what: E::WHAT,
        name: first.name(),
        first: first.summary(),
        second: second.summary(),
    }
}

/// The sorted names of kind `E`, leaked once into the `'static` slice of [`Entry::names`]
/// (for the macro).
#[doc(hidden)]
pub fn leak_names<E: Entry>() -> &'static [&'static str] {
    Box::leak(
        all::<E>()
            .iter()
            .map(|e| e.name())
            .collect::<Vec<_>>()
            .into_boxed_slice(),
    )
}

/// Declares a registry of styles whose parameters parse into `Box<dyn Trait>`: the factory
/// struct (`name`, `summary`, `parse`), its `inventory` collection, its [`Entry`] impl, and
/// the associated functions `parse_spec::<T>` (the `parse` of a parameter struct `T`), `all`,
/// `names`, `find` and `check`.
///
/// ```
/// pub trait GreetingSpec: std::fmt::Debug + Send + Sync {
///     fn text(&self) -> String;
/// }
/// oif_core::registry! {
///     /// A registered greeting.
///     pub struct GreetingFactory for dyn GreetingSpec {
///         what: "greeting",
///         example: "`hello(to: \"you\")`",
///     }
/// }
/// #[derive(Debug, serde::Deserialize)]
/// struct Hello {
///     to: String,
/// }
/// impl GreetingSpec for Hello {
///     fn text(&self) -> String {
///         format!("hello, {}", self.to)
///     }
/// }
/// inventory::submit! {
///     GreetingFactory { name: "hello", summary: "says hello", parse: GreetingFactory::parse_spec::<Hello> }
/// }
/// assert_eq!(GreetingFactory::names(), ["hello"]);
/// let json = serde_json::json!({ "to": "you" });
/// let mut d = <dyn erased_serde::Deserializer>::erase(json);
/// let spec = (GreetingFactory::find("hello").unwrap().parse)(&mut d).unwrap();
/// assert_eq!(spec.text(), "hello, you");
/// let err = GreetingFactory::find("bye").unwrap_err().to_string();
/// assert_eq!(err, "unknown greeting `bye`; registered: hello");
/// ```
#[macro_export]
macro_rules! registry {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident for dyn $spec:path {
            what: $what:literal,
            example: $example:literal $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug)]
        $vis struct $name {
            /// The name used in scenes.
            pub name: &'static str,
            /// One line: what it is and its parameters.
            pub summary: &'static str,
            /// Parses the typed parameters (a `deny_unknown_fields` struct).
            pub parse: $crate::registry::ParseFn<dyn $spec>,
        }

        $crate::registry::__inventory::collect!($name);

        impl $crate::registry::Entry for $name {
            type Spec = dyn $spec;
            const WHAT: &'static str = $what;
            const EXAMPLE: &'static str = $example;
            fn name(&self) -> &'static str {
                self.name
            }
            fn summary(&self) -> &'static str {
                self.summary
            }
            fn parser(&self) -> $crate::registry::ParseFn<dyn $spec> {
                self.parse
            }
            fn names() -> &'static [&'static str] {
                static NAMES: ::std::sync::OnceLock<&'static [&'static str]> =
                    ::std::sync::OnceLock::new();
                NAMES.get_or_init($crate::registry::leak_names::<$name>)
            }
        }

        impl $name {
            /// The parser of the parameter struct `T`, for the `parse` of a registration.
            pub fn parse_spec<T>(
                d: &mut dyn $crate::registry::__erased_serde::Deserializer<'_>,
            ) -> ::std::result::Result<
                ::std::boxed::Box<dyn $spec>,
                $crate::registry::__erased_serde::Error,
            >
            where
                T: $spec + $crate::registry::__serde::de::DeserializeOwned + 'static,
            {
                Ok(::std::boxed::Box::new(
                    $crate::registry::__erased_serde::deserialize::<T>(d)?,
                ))
            }

            /// Every registered entry, sorted by name.
            pub fn all() -> ::std::vec::Vec<&'static $name> {
                $crate::registry::all::<$name>()
            }

            /// Every registered name, sorted.
            pub fn names() -> &'static [&'static str] {
                <$name as $crate::registry::Entry>::names()
            }

            /// The entry registered as `name` (an error if none is, or if two are).
            pub fn find(
                name: &str,
            ) -> ::std::result::Result<&'static $name, $crate::RegistryError> {
                $crate::registry::find::<$name>(name)
            }

            /// Fails if two entries share a name.
            pub fn check() -> ::std::result::Result<(), $crate::RegistryError> {
                $crate::registry::check::<$name>()
            }
        }
    };
}

crate::registry! {
    /// A registered modulus: its name, a one-line summary, and its parameter parser.
    pub struct ModulusFactory for dyn ModulusSpec {
        what: "modulus",
        example: "`local_area_proportional(kal: 1.0)`",
    }
}

#[cfg(test)]
mod tests {
    use super::Entry;

    pub trait Echo: std::fmt::Debug + Send + Sync {}

    #[derive(Debug, serde::Deserialize)]
    struct Unit {}
    impl Echo for Unit {}

    crate::registry! {
        /// Two crates that chose the same name.
        pub struct EchoFactory for dyn Echo { what: "echo", example: "`twice()`" }
    }
    inventory::submit! {
        EchoFactory { name: "twice", summary: "the first", parse: EchoFactory::parse_spec::<Unit> }
    }
    inventory::submit! {
        EchoFactory { name: "twice", summary: "the second", parse: EchoFactory::parse_spec::<Unit> }
    }
    inventory::submit! {
        EchoFactory { name: "once", summary: "alone", parse: EchoFactory::parse_spec::<Unit> }
    }

    #[test]
    fn a_name_registered_twice_is_refused_by_lookup_and_by_check() {
        assert_eq!(EchoFactory::names(), ["once", "twice", "twice"]);
        assert_eq!(EchoFactory::all().len(), 3);
        assert_eq!(EchoFactory::find("once").unwrap().summary(), "alone");
        let e = EchoFactory::find("twice").unwrap_err().to_string();
        assert!(
            e.starts_with("echo name `twice` is registered twice"),
            "{e}"
        );
        assert!(e.contains("the first") && e.contains("the second"), "{e}");
        let c = EchoFactory::check().unwrap_err().to_string();
        assert!(c.contains("`twice` is registered twice"), "{c}");
    }
}
