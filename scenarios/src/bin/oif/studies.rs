//! `oif list`, `oif study` and `oif sweep`: what is registered and built in, and the runs
//! of many members.

use crate::{ListWhat, LoadOptions};
use oif_scenarios::run_error::RunError;
use oif_scenarios::{scene, studies, sweep};
use std::io::Write;
use std::path::Path;

/// `oif list`.
pub(crate) fn list(what: ListWhat) -> Result<(), RunError> {
    match what {
        ListWhat::Moduli => entries::<oif_core::ModulusFactory>()?,
        ListWhat::Couplings => entries::<oif_integrators::coupling::CouplingFactory>()?,
        ListWhat::Interactions => entries::<oif_core::interaction::InteractionFactory>()?,
        ListWhat::Integrators => entries::<oif_integrators::IntegratorFactory>()?,
        ListWhat::Scenes => {
            for n in scene::builtin_names() {
                say!("{n}");
            }
        }
        ListWhat::Studies => {
            for (n, what) in studies::STUDIES {
                say!("{n:<28} {what}");
            }
            for s in oif_scenarios::accuracy::STUDIES {
                say!("{:<28} {}", s.name, s.what);
            }
        }
    }
    Ok(())
}

/// One line per registered entry of kind `E`: its name and summary.
fn entries<E: oif_core::registry::Entry>() -> Result<(), RunError> {
    for f in oif_core::registry::all::<E>() {
        say!("{:<26} {}", f.name(), f.summary());
    }
    Ok(())
}

/// `oif sweep`: every combination run, and what the sweep found.
pub(crate) fn sweep(options: sweep::Options) -> Result<(), RunError> {
    let out = options.out.clone();
    let s = sweep::run(&options)?;
    say!(
        "sweep of `{}`: {} runs; {}; outputs in {} (sweep.csv, sweep.md, error-*.png/.svg)",
        s.scene,
        s.rows.len(),
        sweep::report::timing_note(s.jobs),
        out.display()
    );
    for b in &s.bases {
        say!("  {}: errors against {}", b.key, b.basis);
        for g in &b.groups {
            say!("    {}", g.describe(b.ladder.as_deref().unwrap_or("")));
        }
    }
    let bad = s.rows.iter().filter(|r| !sweep::usable(r)).count();
    if bad > 0 {
        say!("  {bad} run(s) without usable results (see sweep.md)");
    }
    if let Some(line) = sweep::report::target_line(&s) {
        say!("{line}");
    }
    Ok(())
}

/// `oif study NAME`: a study of the paper's or an accuracy study (with `--docs`, its section
/// of the docs regenerated).
pub(crate) fn study(
    name: &str,
    out: &Path,
    docs: Option<&Path>,
    opts: &LoadOptions,
) -> Result<(), RunError> {
    let report = match oif_scenarios::accuracy::run(name, out, opts, docs) {
        Some(r) => r?,
        None if docs.is_some() => {
            return Err(RunError::Usage(format!(
                "--docs is for the accuracy studies ({}); `{name}` is not one",
                oif_scenarios::accuracy::STUDIES
                    .iter()
                    .map(|s| s.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        None => studies::run(name, out, opts)?,
    };
    say!("{report}");
    Ok(())
}
