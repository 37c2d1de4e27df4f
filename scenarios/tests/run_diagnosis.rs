//! `oif run` diagnoses from the stability analysis (`stability::preflight`): issue 11's case 9
//! (explicit membrane viscosity under overdamped dynamics, C's largest eigenvalue above γ)
//! warns before its first step that no dt is stable and ends with exit status 3 and the
//! diagnosis `viscosity_unstable`, not "lower dt".

use std::path::{Path, PathBuf};
use std::process::Command;

fn hard_case(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/hard-cases")
        .join(file)
}

#[test]
fn case_9_is_unstable_at_every_dt_not_a_dt_too_large() {
    let dir = tempfile::tempdir().unwrap();
    let case = hard_case("viscous-overdamped.ron");
    let o = Command::new(env!("CARGO_BIN_EXE_oif"))
        .args(["run", case.to_str().unwrap(), "--out", "out"])
        .current_dir(dir.path())
        .output()
        .expect("the oif binary runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    // The warning before the run, from the analysis.
    let warned = err
        .lines()
        .position(|l| l.contains("warning: object `sphere` is unstable at every dt"))
        .unwrap_or_else(|| panic!("no every-dt warning: {err}"));
    assert!(err.lines().nth(warned).unwrap().contains("kvisc"), "{err}");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(summary["status"], "unstable");
    let d = &summary["diagnosis"];
    assert_eq!(d["kind"], "viscosity_unstable", "{d}");
    let hint = d["hint"].as_str().unwrap();
    assert!(
        hint.contains("lower the viscous moduli") && hint.contains("raise γ"),
        "{hint}"
    );
    assert!(hint.contains("lowering dt will not help"), "{hint}");
    assert!(!hint.starts_with("lower dt"), "{hint}");
}

#[test]
fn the_same_sphere_with_a_friction_above_c_runs_without_that_warning() {
    // γ = 4 > c ≈ 3.06: the explicit viscous force is stable, the analysis says so.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(hard_case("viscous-overdamped.ron"))
        .unwrap()
        .replace("overdamped(gamma: 1.0)", "overdamped(gamma: 4.0)")
        .replace("steps(2000)", "steps(200)");
    std::fs::write(dir.path().join("case.ron"), text).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_oif"))
        .args(["run", "case.ron", "--out", "out"])
        .current_dir(dir.path())
        .output()
        .expect("the oif binary runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("unstable at every dt"), "{err}");
}
