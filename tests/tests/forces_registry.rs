//! The registry lists exactly the moduli linked into this binary and fails usefully otherwise.

use oif_core::{ModulusFactory, RegistryError};
use oif_tests::{Body, build};

#[test]
fn registered_names_are_the_expected_list() {
    // The names oif-forces registers (one per parameter set of its benchmark) and the
    // example crate's: the one literal list of laws of the tests.
    let mut expected: Vec<&str> = oif_forces::registered();
    expected.push(oif_custom_modulus::NAME);
    expected.sort_unstable();
    assert_eq!(ModulusFactory::names(), expected);
    assert_eq!(
        ModulusFactory::names(),
        [
            "bending",
            "global_area_proportional",
            "global_area_uniform",
            "harmonic_spring",
            "local_area_proportional",
            "local_area_uniform",
            "membrane_viscosity",
            "node_force",
            "stretching",
            "volume_proportional",
            "volume_uniform",
        ]
    );
    ModulusFactory::check().expect("no name is registered twice");
    for f in ModulusFactory::all() {
        assert!(!f.summary.is_empty(), "{} has a summary", f.name);
    }
}

#[test]
fn an_unknown_name_lists_the_known_ones() {
    let err = ModulusFactory::find("local_area").unwrap_err();
    let RegistryError::Unknown { what, name, known } = &err else {
        panic!("wrong error {err:?}")
    };
    assert_eq!(*what, "modulus");
    assert_eq!(name, "local_area");
    assert_eq!(known, ModulusFactory::names());
    let msg = err.to_string();
    for n in ModulusFactory::names() {
        assert!(msg.contains(n), "message lists {n}: {msg}");
    }
}

#[test]
fn parameters_are_typed_and_strict() {
    let body = Body::icosphere(0);
    let unknown = build("local_area_uniform", "(kal: 1.0, kag: 2.0)", &body).unwrap_err();
    assert!(unknown.contains("kag"), "{unknown}");
    let missing = build("stretching", "(kslin: 1.0)", &body).unwrap_err();
    assert!(missing.contains("ks"), "{missing}");
    let negative = build("volume_uniform", "(kv: -1.0)", &body).unwrap_err();
    assert!(
        negative.contains("kv") && negative.contains("≥ 0"),
        "{negative}"
    );
    let open = Body::new(
        &oif_core::shapes::unit_triangle().0,
        &[[0, 1, 2]],
        oif_core::Surface::Open,
    );
    let needs_closed = build("volume_proportional", "(kv: 1.0)", &open).unwrap_err();
    assert!(needs_closed.contains("closed"), "{needs_closed}");
}

#[test]
fn every_registry_lists_sorted_unique_names_with_summaries() {
    use oif_core::interaction::InteractionFactory;
    use oif_core::registry::{self, Entry};
    use oif_integrators::IntegratorFactory;
    use oif_integrators::coupling::CouplingFactory;
    fn holds<E: Entry>(expected: &[&str]) {
        registry::check::<E>().unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(E::names(), expected, "{}", E::WHAT);
        for e in registry::all::<E>() {
            assert!(
                !e.summary().is_empty(),
                "{} `{}` has a summary",
                E::WHAT,
                e.name()
            );
            assert_eq!(registry::find::<E>(e.name()).unwrap().name(), e.name());
        }
        let err = registry::find::<E>("no_such_style")
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with(&format!("unknown {} `no_such_style`", E::WHAT)),
            "{err}"
        );
        assert!(expected.iter().all(|n| err.contains(n)), "{err}");
    }
    holds::<CouplingFactory>(&["friction", "immersed_boundary"]);
    holds::<InteractionFactory>(&["membrane_normal", "soft_sphere"]);
    holds::<IntegratorFactory>(&["langevin", "overdamped", "verlet"]);
    holds::<ModulusFactory>(ModulusFactory::names());
}
