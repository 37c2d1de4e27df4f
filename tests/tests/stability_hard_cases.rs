//! The stability analysis on issue 11's case 1 (`tests/hard-cases/`, ESPResSo's rbc670
//! mesh): what it says about the proportional laws and the uniform-volume control.

use oif_scenarios::stability::{At, Options, analyse_object, scheme_of};
use oif_scenarios::{LoadOptions, SceneSource, load};

fn rest_analysis(file: &str, without: Option<usize>) -> oif_scenarios::stability::ObjectAnalysis {
    let path = format!("{}/../tests/hard-cases/{file}", env!("CARGO_MANIFEST_DIR"));
    let src = SceneSource::find(&path).unwrap();
    let mut s = load(&src, &LoadOptions::default()).unwrap();
    let scheme = scheme_of(&s.sim).unwrap();
    analyse_object(
        &mut s.sim,
        0,
        At::Rest,
        scheme,
        without,
        &Options::default(),
    )
    .unwrap()
}

#[test]
fn case_1_is_dynamically_unstable_and_its_uniform_volume_control_is_not() {
    let flutter = rest_analysis("rbc670-proportional-flutter.ron", None);
    assert!(flutter.unstable, "{:?}", flutter.rightmost);
    let control = rest_analysis("rbc670-uniform-volume.ron", None);
    assert!(!control.unstable, "{:?}", control.rightmost);
    // Removing the proportional volume law (modulus 4) makes case 1 stable.
    let without = rest_analysis("rbc670-proportional-flutter.ron", Some(4));
    assert_eq!(without.without, Some("volume_proportional"));
    assert!(!without.unstable, "{:?}", without.rightmost);
}
