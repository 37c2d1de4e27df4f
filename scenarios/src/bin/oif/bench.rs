//! `oif bench`: the force kernels, the fluid, the coupling, VTK output and a suspension,
//! timed.

use crate::{BenchArgs, BenchWhat, stdout_error};
use oif_scenarios::run_error::RunError;
use std::io::Write;

/// `oif bench WHAT`.
pub(crate) fn run(args: BenchArgs) -> Result<(), RunError> {
    let BenchArgs {
        what,
        mesh,
        size,
        kernel,
        nodes,
        precision,
        threads,
        steps,
        cells,
        serial_objects,
        gap,
        contact,
    } = args;
    match what {
        BenchWhat::Lb => {
            let precision: oif_integrators::lb::Precision = precision.parse().map_err(|_| {
                RunError::Usage(format!("--precision {precision}: expected f64 or f32"))
            })?;
            if size == 0 || threads == 0 || steps == 0 {
                return Err(RunError::Usage(
                    "--size, --threads and --steps must be ≥ 1".into(),
                ));
            }
            let report = oif_integrators::lb::bench::run(size, precision, threads, steps)
                .map_err(|e| RunError::Bench(e.to_string()))?;
            say!("{report}");
            Ok(())
        }
        BenchWhat::Coupling => {
            let report = oif_integrators::coupling::bench::run(&kernel, nodes, size, steps)
                .map_err(|e| RunError::Bench(e.to_string()))?;
            say!("{report}");
            Ok(())
        }
        BenchWhat::Vtk => {
            if size < 2 || steps < 10 {
                return Err(RunError::Usage(
                    "bench vtk: --size must be ≥ 2 and --steps ≥ 10".into(),
                ));
            }
            let steps = steps as u64;
            let report = oif_scenarios::vtk_bench::run(size, 5, steps, steps / 10)?;
            write!(std::io::stdout(), "{report}").map_err(stdout_error)?;
            Ok(())
        }
        BenchWhat::Suspension => {
            let contact: Vec<&str> = contact.split(',').map(str::trim).collect();
            let report = oif_scenarios::suspension_bench::run_with_contact(
                cells,
                steps as u64,
                threads,
                serial_objects,
                gap,
                &contact,
            )?;
            write!(std::io::stdout(), "{report}").map_err(stdout_error)?;
            Ok(())
        }
        BenchWhat::Forces => {
            let level = mesh
                .strip_prefix("icosphere:")
                .and_then(|l| l.parse::<u32>().ok())
                .ok_or_else(|| {
                    RunError::Usage(format!(
                        "--mesh {mesh}: expected icosphere:LEVEL, e.g. icosphere:5"
                    ))
                })?;
            match oif_forces::bench::ns_per_vertex(level, threads, steps) {
                Ok(ns) => {
                    say!(
                        "icosphere:{level}, {threads} thread(s), all moduli: {ns:.1} ns per vertex per step"
                    );
                    Ok(())
                }
                Err(e) => Err(RunError::Bench(e)),
            }
        }
    }
}
