//! The `oif` command: run, check and plan scenes, list what is registered and built in, run
//! the paper's studies, and benchmark the force kernels and the fluid. One module per group of
//! subcommands: `run` (run, resume), `check` (check, plan, stability), `studies` (list, study,
//! sweep), `bench`; this file holds the command line and hands each subcommand to its module.

use clap::{Args, Parser, Subcommand, ValueEnum};
use oif_scenarios::error::SceneError;
use oif_scenarios::overrides::Override;
use oif_scenarios::run_error::RunError;
use oif_scenarios::{LoadOptions, Scene, SceneSource};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use tracing_subscriber::prelude::*;

/// `println!` that returns a [`RunError::Write`] from the enclosing function when stdout
/// cannot be written (a closed pipe: `oif list scenes | head -c 0`) instead of panicking.
macro_rules! say {
    ($($arg:tt)*) => {
        writeln!(std::io::stdout(), $($arg)*).map_err(crate::stdout_error)?
    };
}

mod bench;
mod check;
mod run;
mod studies;

/// The error of a failed write to stdout.
fn stdout_error(source: std::io::Error) -> RunError {
    RunError::Write {
        path: PathBuf::from("<stdout>"),
        source,
    }
}

/// Whether `e` is a write to stdout that failed because its reader went away.
fn broken_pipe(e: &RunError) -> bool {
    matches!(e, RunError::Write { path, source }
        if path.as_os_str() == "<stdout>" && source.kind() == std::io::ErrorKind::BrokenPipe)
}

// NOTE: moduli register through `inventory`; without this the linker drops them.
use oif_forces as _;

/// Elastic cell membranes (spring networks): scenes, studies and benchmarks.
#[derive(Debug, Parser)]
#[command(name = "oif", version, about)]
pub(crate) struct Cli {
    /// Write a Chrome trace (chrome://tracing, Perfetto) of every effect span to FILE.
    #[arg(long, global = true, value_name = "FILE")]
    trace_chrome: Option<PathBuf>,
    /// Folder that `@meshes/` in scenes resolves against (default: $OIF_MESHES, else the
    /// built-in meshes, ESPResSo's rbc374, rbc670 and sphere393).
    #[arg(long, global = true, value_name = "DIR")]
    meshes: Option<PathBuf>,
    /// Refuse scenes estimated to need more memory than SIZE (bytes, or with K, M, G, T, P;
    /// default: $OIF_MAX_MEMORY, else the host's available memory).
    #[arg(long, global = true, value_name = "SIZE")]
    max_memory: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Run a scene (a .ron path or a built-in name; none: the built-in default).
    Run {
        /// Scene file or built-in name.
        scene: Option<String>,
        /// Output folder (default: out/NAME).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Stop after at most N steps (a shortened run of the scene; outputs as usual).
        #[arg(long, value_name = "N")]
        steps: Option<u64>,
        /// Write a checkpoint into OUT/checkpoint/ every N steps and at the end, for `oif
        /// resume` (a run stopped by SIGINT or SIGTERM writes one in any case).
        #[arg(long, value_name = "N")]
        checkpoint_every: Option<u64>,
        /// Print the progress line on stderr even when it is not a terminal.
        #[arg(long)]
        progress: bool,
        /// Override one field of the scene, e.g. `dt=0.1`, `objects[0].mass=2.0` (repeatable).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
    /// Continue a run from its checkpoint, with the same bits as a run never stopped; the
    /// outputs continue in the run folder. Exit status as `run`.
    Resume {
        /// The run folder (the run's --out), or its checkpoint/ folder.
        dir: PathBuf,
        /// Take at most M more steps (default: up to the run's own step cap; never past the
        /// scene's stop rule).
        #[arg(long, value_name = "M")]
        steps: Option<u64>,
        /// Print the progress line on stderr even when it is not a terminal.
        #[arg(long)]
        progress: bool,
        /// Continue with one field of the scene changed (repeatable; PATH=VALUE as for
        /// `oif run --set`): values a running state can take (the stop rule, the record, the
        /// checks, moduli, walls, masses, loads, interactions, coupling and integrator parameters, the
        /// fluid's body force, viscosity and collision); applied whole from the resumed step,
        /// kept in the checkpoint's scene and listed in DIR/changes.csv
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
    /// Validate a scene; print its plan, units and the estimated stable time step.
    Check {
        /// Scene file or built-in name.
        scene: String,
        /// Override one field of the scene (repeatable; see `oif run --help`).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// One line per object and effect (by default the copies of a template that run the
        /// same effects share one line, `FIRST..LAST (N copies of `TEMPLATE`)`)
        #[arg(long)]
        verbose: bool,
    },
    /// The stability analysis of a scene's membranes in detail: the extreme eigenvalues of
    /// the linearised dynamics, the stable dt, and for a dynamically unstable object each
    /// modulus removed in turn; with `--bisect`, the largest stable dt found by running it.
    Stability {
        /// Scene file or built-in name.
        scene: String,
        /// Override one field of the scene (repeatable; see `oif run --help`).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Also bisect the largest stable dt by running the scene (docs/STABILITY.md).
        #[arg(long)]
        bisect: bool,
        /// Steps per bisection trial.
        #[arg(long, default_value_t = 3000)]
        steps: u64,
        /// Relative width at which the bisection stops.
        #[arg(long, default_value_t = 0.01)]
        tolerance: f64,
    },
    /// Print the effects one step of a scene runs, in order.
    Plan {
        /// Scene file or built-in name.
        scene: String,
        /// Override one field of the scene (repeatable; see `oif run --help`).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// One line per effect of every object (by default the copies of a template that
        /// run the same effects share their lines)
        #[arg(long)]
        verbose: bool,
    },
    /// Print a scene's RON (a built-in's or a file's), ready to copy and edit.
    Show {
        /// Scene file or built-in name.
        scene: String,
        /// Override one field first and print the modified scene (repeatable).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
    /// List registered moduli or built-in scenes.
    List {
        /// What to list.
        what: ListWhat,
    },
    /// Run a family of scenes and write its table and figure.
    Study {
        /// Study name (see `oif list studies`).
        name: String,
        /// Output folder.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// For the `accuracy/…` studies: the document whose section the study regenerates
        /// (between its markers; `docs/ACCURACY.md`), with its figures copied beside it.
        #[arg(long, value_name = "FILE")]
        docs: Option<PathBuf>,
    },
    /// Run a scene for every combination of values of some of its fields and put each run's
    /// observables, errors and cost side by side (sweep.csv, sweep.md, error-vs-seconds
    /// plots; docs/ACCURACY.md). Exit status 2 for a bad --vary or --observe; a member that
    /// fails is a row with its status.
    Sweep {
        /// Scene file or built-in name.
        scene: String,
        /// Change one field of the scene for every member (repeatable; see `oif run --help`),
        /// before the knobs are applied (a knob on the same path wins).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// A field and its values, PATH=V1,V2,… (any `--set` path, or the derived knobs
        /// `fluid.resolution`, `time_step` and `mesh.level`); repeatable: every combination runs.
        #[arg(long = "vary", value_name = "PATH=V1,V2,...", required = true)]
        vary: Vec<String>,
        /// An observable: a summary.json path (`fluid.max_velocity`, `objects.0.volume`),
        /// `series:COLUMN` (its last value) or `rate:COLUMN` (its fitted exponential rate;
        /// `rate:COLUMN@T` from time T on); repeatable.
        #[arg(long = "observe", value_name = "KEY", required = true)]
        observe: Vec<String>,
        /// The exact value of an observable, KEY=V: errors are taken against it (otherwise
        /// against Richardson's extrapolation when one knob has ≥ 3 values in geometric ratio).
        #[arg(long = "exact", value_name = "KEY=V")]
        exact: Vec<String>,
        /// Output folder.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Print the cheapest measured setting whose relative errors are all at most E.
        #[arg(long, value_name = "E")]
        target_error: Option<f64>,
        /// Members run at once (default 1: serial, for clean timings).
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Stop every member after at most N steps.
        #[arg(long, value_name = "N")]
        steps: Option<u64>,
    },
    /// One member of a sweep (internal: `oif sweep` starts it).
    #[command(hide = true)]
    SweepMember {
        /// Scene file or built-in name.
        scene: String,
        /// Output folder.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Overrides.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Stop after at most N steps.
        #[arg(long, value_name = "N")]
        steps: Option<u64>,
    },
    /// Benchmarks: `forces` (all moduli on one mesh) or `lb` (the fluid's stream–collide).
    Bench(BenchArgs),
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub(crate) enum ListWhat {
    /// Registered moduli.
    Moduli,
    /// Registered fluid–membrane couplings.
    Couplings,
    /// Registered interactions between objects (contact).
    Interactions,
    /// Registered particle integrators.
    Integrators,
    /// Built-in scenes.
    Scenes,
    /// Studies.
    Studies,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub(crate) enum BenchWhat {
    /// All moduli on one mesh.
    Forces,
    /// The lattice-Boltzmann stream–collide (TRT) on a periodic N³ box.
    Lb,
    /// Interpolation of the fluid velocity at membrane nodes and spreading of their forces
    /// (ns per node per step; threads from RAYON_NUM_THREADS, not --threads).
    Coupling,
    /// Bytes and seconds per VTK frame, ASCII against binary, of a 642-node cell and an N³
    /// fluid (--size), and the share of wall time spent writing frames in the default scene
    /// (--steps steps, a frame every tenth of them).
    Vtk,
    /// A suspension of --cells 642-node cells at 11.4 % volume fraction in a periodic box
    /// growing with the cells (immersed boundary, soft-sphere contact): ms per step split into
    /// LB, membrane forces, the coupling's spread and carry, and contact, per cell and per
    /// node, and memory per cell (--steps steps, --threads threads).
    Suspension,
}

// The options of `oif bench` (the variant's doc comment is its help).
#[derive(Debug, Args)]
pub(crate) struct BenchArgs {
    /// What to benchmark.
    pub(crate) what: BenchWhat,
    /// Mesh, as `icosphere:LEVEL` (forces).
    #[arg(long, default_value = "icosphere:5")]
    pub(crate) mesh: String,
    /// Lattice side N, an N³ periodic box (lb, coupling).
    #[arg(long, default_value_t = 64)]
    pub(crate) size: usize,
    /// Interpolation and spreading kernel: trilinear, roma3 or peskin4 (coupling).
    #[arg(long, default_value = "trilinear")]
    pub(crate) kernel: String,
    /// Membrane nodes exchanging with the fluid (coupling).
    #[arg(long, default_value_t = 2562)]
    pub(crate) nodes: usize,
    /// Population storage, f64 or f32 (lb).
    #[arg(long, default_value = "f64")]
    pub(crate) precision: String,
    /// Rayon threads.
    #[arg(long, default_value_t = 1)]
    pub(crate) threads: usize,
    /// Steps to time.
    #[arg(long, default_value_t = 100)]
    pub(crate) steps: usize,
    /// Cells of the suspension (suspension).
    #[arg(long, default_value_t = 10)]
    pub(crate) cells: usize,
    /// Run the membranes one object after another instead of in parallel over objects
    /// (suspension; the same bits, for comparison).
    #[arg(long)]
    pub(crate) serial_objects: bool,
    /// Pair the cells along x with this gap (µm) between their surfaces, so that pairs
    /// closer than the contact's 0.5 µm cutoff touch (suspension; 0 < GAP < 5.18).
    #[arg(long, value_name = "GAP")]
    pub(crate) gap: Option<f64>,
    /// The interactions between the cells, comma-separated: soft_sphere, membrane_normal
    /// or both (suspension; each its own line of the contact's time).
    #[arg(long, value_name = "NAMES", default_value = "soft_sphere")]
    pub(crate) contact: String,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = setup(&cli).and_then(|(opts, guard)| {
        let r = execute(cli.command, &opts);
        drop(guard);
        r
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // NOTE: a reader that went away (`| head`) wants no more output, and no message: the
        // run stops quietly with status 1, where coreutils die of SIGPIPE (which Rust ignores).
        Err(e) if broken_pipe(&e) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}

/// The load options and the tracing of `cli`.
fn setup(cli: &Cli) -> Result<(LoadOptions, Option<tracing_chrome::FlushGuard>), RunError> {
    let max_memory = match &cli.max_memory {
        Some(s) => oif_scenarios::memory::parse_size(s)
            .map(oif_scenarios::memory::Limit::Bytes)
            .map_err(|e| RunError::Usage(format!("--max-memory {e}")))?,
        None => oif_scenarios::memory::Limit::from_env().map_err(RunError::Usage)?,
    };
    let guard = init_tracing(cli.trace_chrome.as_deref())?;
    let opts = LoadOptions {
        mesh_dir: oif_scenarios::meshes::MeshDir::locate(cli.meshes.clone()),
        max_memory,
    };
    Ok((opts, guard))
}

fn init_tracing(
    chrome: Option<&std::path::Path>,
) -> Result<Option<tracing_chrome::FlushGuard>, RunError> {
    // Span closes carry their busy time, so `RUST_LOG=oif=debug` lists every effect that ran
    // and what it cost.
    let fmt = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_span_events(tracing_subscriber::fmt::format::FmtSpan::CLOSE)
        .with_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        );
    match chrome {
        Some(path) => {
            // NOTE: the builder's own `file` panics when the file cannot be created; opening
            // it here turns that into an error (exit status 1).
            let file = std::fs::File::create(path).map_err(|source| RunError::Write {
                path: path.to_owned(),
                source,
            })?;
            let (layer, guard) = tracing_chrome::ChromeLayerBuilder::new()
                .writer(std::io::BufWriter::new(file))
                .include_args(true)
                .build();
            tracing_subscriber::registry()
                .with(fmt)
                .with(layer.with_filter(tracing_subscriber::filter::LevelFilter::DEBUG))
                .init();
            Ok(Some(guard))
        }
        None => {
            tracing_subscriber::registry().with(fmt).init();
            Ok(None)
        }
    }
}

fn load(name: &str, set: &[String], opts: &LoadOptions) -> Result<Scene, SceneError> {
    load_source(&source(name, set)?, opts)
}

fn load_source(src: &SceneSource, opts: &LoadOptions) -> Result<Scene, SceneError> {
    let scene = oif_scenarios::load(src, opts)?;
    for n in &scene.notices {
        eprintln!("notice: {n}");
    }
    Ok(scene)
}

/// The scene's source with the `--set` overrides applied.
fn source(name: &str, set: &[String]) -> Result<SceneSource, SceneError> {
    let src = SceneSource::find(name)?;
    let overrides = set
        .iter()
        .map(|a| Override::parse(a))
        .collect::<Result<Vec<_>, _>>()?;
    src.with_overrides(&overrides)
}

/// Hands the subcommand to its module.
fn execute(command: Command, opts: &LoadOptions) -> Result<(), RunError> {
    match command {
        Command::Run {
            scene,
            out,
            steps,
            checkpoint_every,
            progress,
            set,
        } => run::run(scene, out, steps, checkpoint_every, progress, &set, opts),
        Command::Resume {
            dir,
            steps,
            progress,
            set,
        } => run::resume(&dir, steps, progress, &set, opts),
        Command::Check {
            scene,
            set,
            verbose,
        } => check::check(&scene, &set, verbose, opts),
        Command::Stability {
            scene,
            set,
            bisect,
            steps,
            tolerance,
        } => check::stability(&scene, &set, bisect, steps, tolerance, opts),
        Command::Plan {
            scene,
            set,
            verbose,
        } => {
            let scene = load(&scene, &set, opts)?;
            check::print_plan(&scene, verbose)
        }
        Command::Show { scene, set } => {
            let src = source(&scene, &set)?;
            write!(std::io::stdout(), "{}", src.text).map_err(stdout_error)?;
            if !src.text.ends_with('\n') {
                say!();
            }
            Ok(())
        }
        Command::List { what } => studies::list(what),
        Command::Sweep {
            scene,
            set,
            vary,
            observe,
            exact,
            out,
            target_error,
            jobs,
            steps,
        } => studies::sweep(oif_scenarios::sweep::Options {
            scene,
            set,
            vary,
            observe,
            exact,
            out,
            target_error,
            jobs,
            steps,
            launcher: oif_scenarios::sweep::member::Launcher::this_binary(opts)?,
        }),
        Command::SweepMember {
            scene,
            out,
            set,
            steps,
        } => oif_scenarios::sweep::member::run_child(&scene, &set, &out, steps, opts),
        Command::Study { name, out, docs } => studies::study(&name, &out, docs.as_deref(), opts),
        Command::Bench(args) => bench::run(args),
    }
}
