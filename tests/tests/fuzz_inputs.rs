//! Inputs that must not crash `oif`: a seeded run of the fuzzer (`oif_tests::fuzz`, structured
//! scenes and mutated built-in scenes) within a case and time budget, and every input that
//! ever made it panic (`tests/fuzz-regressions/`).

use oif_tests::fuzz::{self, Case, Counts, Outcome};
use std::path::Path;
use std::time::{Duration, Instant};

/// Cases of the seeded run in the test suite, and the wall time it may take (the run stops
/// at whichever comes first, after at least `MIN_CASES`).
const CASES: u64 = 3000;
const MIN_CASES: u64 = 300;
const BUDGET: Duration = Duration::from_secs(60);

#[test]
fn seeded_fuzz_cases_never_panic() {
    let t0 = Instant::now();
    let work = tempfile::tempdir().unwrap();
    let mut counts = Counts::default();
    let mut panics = Vec::new();
    fuzz::quietly(|| {
        for k in 0..CASES {
            if k >= MIN_CASES && t0.elapsed() > BUDGET {
                break;
            }
            let case = fuzz::case(2026, k);
            let dir = work.path().join(k.to_string());
            std::fs::create_dir_all(&dir).unwrap();
            let o = fuzz::run_case(&case, &dir, k.is_multiple_of(8));
            counts.add(&o);
            if let Outcome::Panicked(m) = o {
                panics.push(format!("case {k}: {m}\n{}", case.text));
            }
            std::fs::remove_dir_all(&dir).ok();
        }
    });
    eprintln!("{counts} in {:.1} s", t0.elapsed().as_secs_f64());
    assert!(panics.is_empty(), "{}", panics.join("\n\n"));
    // The generator reaches every outcome: a fuzzer that only writes unparsable text would
    // pass without testing the builder or the run.
    assert!(counts.refused > 0 && counts.ran > 0, "{counts}");
}

#[test]
fn the_same_seed_gives_the_same_cases() {
    for k in 0..50 {
        assert_eq!(fuzz::case(7, k), fuzz::case(7, k));
    }
    assert_ne!(fuzz::case(7, 0), fuzz::case(8, 0));
}

#[test]
fn every_input_that_once_failed_runs_without_a_panic() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz-regressions");
    let files = oif_tests::ron_files(&dir);
    assert!(!files.is_empty());
    let work = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    fuzz::quietly(|| {
        for path in &files {
            let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
            // A case's mesh files sit in a folder of its name.
            let mut case = Case {
                text: std::fs::read_to_string(path).unwrap(),
                files: Vec::new(),
            };
            if let Ok(entries) = std::fs::read_dir(dir.join(&stem)) {
                for e in entries.flatten() {
                    let name = e.file_name().to_string_lossy().into_owned();
                    case.files.push((name, std::fs::read(e.path()).unwrap()));
                }
            }
            let d = work.path().join(&stem);
            std::fs::create_dir_all(&d).unwrap();
            match fuzz::run_case(&case, &d, true) {
                Outcome::Panicked(m) => failures.push(format!("{stem}: {m}")),
                o => eprintln!("{stem}: {o:?}"),
            }
        }
    });
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
