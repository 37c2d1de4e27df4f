//! The long run of the input fuzzer (`oif_tests::fuzz`): `cargo run --release -p oif-tests
//! --bin fuzz -- --cases 100000 [--seed S] [--save DIR]`. Prints the counts of outcomes and
//! every panic with its seed and case number; `--save DIR` writes each panicking case there
//! (its scene as `seed-S-case-K.ron` and its mesh files beside it) for
//! `tests/fuzz-regressions/`. Exits 1 if anything panicked.

use oif_tests::fuzz::{self, Counts, Outcome};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

fn main() -> ExitCode {
    let mut cases: u64 = 10_000;
    let mut seed: u64 = 1;
    let mut save: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let value = args.next();
        let parsed = match (a.as_str(), value) {
            ("--cases", Some(v)) => v.parse().map(|n| cases = n).is_ok(),
            ("--seed", Some(v)) => v.parse().map(|n| seed = n).is_ok(),
            ("--save", Some(v)) => {
                save = Some(PathBuf::from(v));
                true
            }
            _ => false,
        };
        if !parsed {
            eprintln!("usage: fuzz [--cases N] [--seed S] [--save DIR]");
            return ExitCode::from(2);
        }
    }
    let t0 = Instant::now();
    let mut counts = Counts::default();
    let work = match tempfile::tempdir() {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: no temporary folder: {e}");
            return ExitCode::from(1);
        }
    };
    fuzz::quietly(|| {
        for k in 0..cases {
            let case = fuzz::case(seed, k);
            let dir = work.path().join(k.to_string());
            std::fs::create_dir_all(&dir).expect("the temporary folder is writable");
            let outcome = fuzz::run_case(&case, &dir, k.is_multiple_of(8));
            counts.add(&outcome);
            if let Outcome::Panicked(m) = &outcome {
                eprintln!("panic: seed {seed} case {k}: {m}\n{}\n", case.text);
                if let Some(s) = &save {
                    let stem = format!("seed-{seed}-case-{k}");
                    std::fs::create_dir_all(s.join(&stem)).ok();
                    std::fs::write(s.join(format!("{stem}.ron")), &case.text).ok();
                    for (name, bytes) in &case.files {
                        std::fs::write(s.join(&stem).join(name), bytes).ok();
                    }
                }
            }
            std::fs::remove_dir_all(&dir).ok();
            if (k + 1).is_multiple_of(10_000) {
                eprintln!("{counts} ({:.0} s)", t0.elapsed().as_secs_f64());
            }
        }
    });
    println!("seed {seed}: {counts}; {:.1} s", t0.elapsed().as_secs_f64());
    if counts.panics > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}
