//! The stability analysis before a run (`oif_scenarios::stability::preflight`): issue 11's
//! case 9 (explicit membrane viscosity, C's largest eigenvalue above γ) fails as
//! `viscosity_unstable` only with the analysis given to the run checks, the analysis leaves the
//! run's bits unchanged, and a dt above the prediction is named in the diagnosis. The `oif run`
//! binary end to end: `scenarios/tests/run_diagnosis.rs`.

use oif_scenarios::error::{Unstable, UnstableKind};
use oif_scenarios::stability::preflight::preflight;
use oif_scenarios::{LoadOptions, RunError, SceneSource, load, runner};

fn scene(kvisc: f64, gamma: f64) -> oif_scenarios::Scene {
    let text = format!(
        "(objects: [(name: \"s\", mesh: icosphere(level: 2), deform: [scale(factors: (1.2, 1.0, 0.9))], \
         moduli: [stretching(ks: 1.0), local_area_uniform(kal: 1.0), volume_uniform(kv: 1.0), membrane_viscosity(kvisc: {kvisc:?})])], \
         integrator: overdamped(gamma: {gamma:?}), dt: 0.001, stop: steps(300), record: (series_every: 100))"
    );
    load(&SceneSource::from_text("t", text), &LoadOptions::default()).unwrap()
}

fn failure(s: &mut oif_scenarios::Scene) -> Unstable {
    match runner::run(s, None, &mut |_, _| {}) {
        Err(RunError::Unstable(u)) => u,
        other => panic!("expected a failure: {other:?}"),
    }
}

#[test]
fn the_viscous_case_fails_as_viscosity_unstable_only_with_the_analysis() {
    let mut s = scene(0.5, 1.0);
    let a = preflight(&mut s.sim).unwrap().unwrap();
    let v = a.object("s").unwrap();
    let (c, gamma) = v.viscous.expect("c ≥ γ");
    assert!(c > gamma, "{c} vs {gamma}");
    assert!(v.every_dt.is_some() && v.dt.is_none(), "{v:?}");
    assert!(
        a.warnings[0].contains("unstable at every dt"),
        "{:?}",
        a.warnings
    );
    // Without the analysis the guard or the checks catch it as a time-step problem.
    let plain = failure(&mut scene(0.5, 1.0));
    assert_ne!(plain.kind, UnstableKind::ViscosityUnstable, "{plain}");
    s.checks.set_analysis(a);
    let u = failure(&mut s);
    assert_eq!(u.kind, UnstableKind::ViscosityUnstable, "{u}");
    assert_eq!(u.step, plain.step, "the same failure, diagnosed");
    assert!(
        u.hint.contains("kvisc") && u.hint.contains("raise γ"),
        "{u}"
    );
}

#[test]
fn the_analysis_leaves_the_run_bit_for_bit_unchanged() {
    // γ = 4 > c: stable; a run after the analysis equals one without it.
    let mut a = scene(0.5, 4.0);
    let r = preflight(&mut a.sim).unwrap().unwrap();
    let v = r.object("s").unwrap();
    assert!(v.every_dt.is_none() && v.dt.is_some(), "{v:?}");
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    a.checks.set_analysis(r);
    let mut b = scene(0.5, 4.0);
    runner::run(&mut a, None, &mut |_, _| {}).unwrap();
    runner::run(&mut b, None, &mut |_, _| {}).unwrap();
    let bits = |s: &oif_scenarios::Scene| {
        s.sim
            .particles()
            .positions
            .iter()
            .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
            .collect::<Vec<u64>>()
    };
    assert_eq!(bits(&a), bits(&b));
}

#[test]
fn a_dt_above_the_prediction_is_said_in_the_warning_and_the_diagnosis() {
    let mut s = scene(0.0, 1.0);
    let a = preflight(&mut s.sim).unwrap().unwrap();
    let p = a.object("s").unwrap().dt.unwrap();
    let u = Unstable {
        step: 5,
        object: "s".into(),
        fluid: false,
        detail: "a node moved too far".into(),
        hint: "lower dt".into(),
        kind: UnstableKind::BlowUp,
    };
    let above = a.diagnose(u.clone(), 2.0 * p);
    assert_eq!(above.kind, UnstableKind::BlowUp);
    assert!(
        above.detail.contains("above the predicted stable dt"),
        "{above}"
    );
    let below = a.diagnose(u, 0.5 * p);
    assert!(below.detail.contains("below the stable dt"), "{below}");
}
