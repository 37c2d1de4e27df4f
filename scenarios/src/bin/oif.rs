//! The `oif` command: run, check and plan scenes, list what is registered and built in, run
//! the paper's studies, and benchmark the force kernels and the fluid.

use clap::{Parser, Subcommand, ValueEnum};
use oif_scenarios::checkpoint::{self, Checkpointer};
use oif_scenarios::error::SceneError;
use oif_scenarios::outlines::Outlines;
use oif_scenarios::overrides::Override;
use oif_scenarios::run_error::RunError;
use oif_scenarios::{LoadOptions, Scene};
use oif_scenarios::{SceneSource, plan, predict, runner, scene, stability, studies, sweep};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::time::Instant;
use tracing_subscriber::prelude::*;

/// `println!` that returns a [`RunError::Write`] from the enclosing function when stdout
/// cannot be written (a closed pipe: `oif list scenes | head -c 0`) instead of panicking.
macro_rules! say {
    ($($arg:tt)*) => {
        writeln!(std::io::stdout(), $($arg)*).map_err(stdout_error)?
    };
}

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
struct Cli {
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
enum Command {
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
    },
    /// Validate a scene; print its plan, units and the estimated stable time step.
    Check {
        /// Scene file or built-in name.
        scene: String,
        /// Override one field of the scene (repeatable; see `oif run --help`).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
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
    Bench {
        /// What to benchmark.
        what: BenchWhat,
        /// Mesh, as `icosphere:LEVEL` (forces).
        #[arg(long, default_value = "icosphere:5")]
        mesh: String,
        /// Lattice side N, an N³ periodic box (lb, coupling).
        #[arg(long, default_value_t = 64)]
        size: usize,
        /// Interpolation and spreading kernel: trilinear, roma3 or peskin4 (coupling).
        #[arg(long, default_value = "trilinear")]
        kernel: String,
        /// Membrane nodes exchanging with the fluid (coupling).
        #[arg(long, default_value_t = 2562)]
        nodes: usize,
        /// Population storage, f64 or f32 (lb).
        #[arg(long, default_value = "f64")]
        precision: String,
        /// Rayon threads.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Steps to time.
        #[arg(long, default_value_t = 100)]
        steps: usize,
        /// Cells of the suspension (suspension).
        #[arg(long, default_value_t = 10)]
        cells: usize,
        /// Run the membranes one object after another instead of in parallel over objects
        /// (suspension; the same bits, for comparison).
        #[arg(long)]
        serial_objects: bool,
        /// Pair the cells along x with this gap (µm) between their surfaces, so that pairs
        /// closer than the contact's 0.5 µm cutoff touch (suspension; 0 < GAP < 5.18).
        #[arg(long, value_name = "GAP")]
        gap: Option<f64>,
        /// The interactions between the cells, comma-separated: soft_sphere, membrane_normal
        /// or both (suspension; each its own line of the contact's time).
        #[arg(long, value_name = "NAMES", default_value = "soft_sphere")]
        contact: String,
    },
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ListWhat {
    /// Registered moduli.
    Moduli,
    /// Registered fluid–membrane couplings.
    Couplings,
    /// Registered interactions between objects (contact).
    Interactions,
    /// Built-in scenes.
    Scenes,
    /// Studies.
    Studies,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum BenchWhat {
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
    /// LB, membrane forces, coupling and contact, per cell, and memory per cell (--steps
    /// steps, --threads threads).
    Suspension,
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

/// A flag that SIGINT and SIGTERM set to their number, for the run loop to stop at; a second
/// signal while the first is handled ends the process at once (exit status 128 + signal).
fn watch_signals() -> Arc<AtomicUsize> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let signal = Arc::new(AtomicUsize::new(0));
    let seen = Arc::new(AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        // NOTE: the order matters: the shutdown hook looks at `seen` before this signal sets it.
        let registered =
            signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, seen.clone())
                .and_then(|_| signal_hook::flag::register(sig, seen.clone()))
                .and_then(|_| signal_hook::flag::register_usize(sig, signal.clone(), sig as usize));
        if let Err(e) = registered {
            eprintln!(
                "warning: cannot watch signal {sig} ({e}): an interrupted run will not write its outputs"
            );
        }
    }
    signal
}

/// The progress line of a run on stderr: a bar when stderr is a terminal, otherwise (with
/// `--progress`) a plain line every second; the step, the simulated time, steps per second
/// and the ETA, at most four times a second.
struct ProgressLine {
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
    name: String,
    dt: f64,
    units: oif_scenarios::units::Units,
    first: u64,
    t0: Instant,
    last: Instant,
}

impl ProgressLine {
    fn new(scene: &Scene, forced: bool) -> Self {
        let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
        let now = Instant::now();
        let bar = tty.then(|| {
            let bar = indicatif::ProgressBar::with_draw_target(
                Some(scene.stop.max_steps),
                indicatif::ProgressDrawTarget::stderr_with_hz(4),
            );
            bar.set_style(
                indicatif::ProgressStyle::with_template("{spinner} [{bar:30}] {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar.set_position(scene.sim.step_count());
            bar
        });
        Self {
            bar,
            plain: !tty && forced,
            name: scene.name.clone(),
            dt: scene.sim.dt(),
            units: oif_scenarios::units::Units::new(&scene.units),
            first: scene.sim.step_count(),
            t0: now,
            last: now,
        }
    }

    fn update(&mut self, step: u64, max: u64) {
        if self.bar.is_none() && !self.plain {
            return;
        }
        let now = Instant::now();
        let every = if self.plain { 1.0 } else { 0.25 };
        if now.duration_since(self.last).as_secs_f64() < every {
            return;
        }
        self.last = now;
        let rate = (step - self.first) as f64 / now.duration_since(self.t0).as_secs_f64();
        let eta = max.saturating_sub(step) as f64 / rate;
        let line = format!(
            "{}: step {step}/{max}, t = {}, {rate:.1} steps/s, ETA {}",
            self.name,
            self.units.time_text(step as f64 * self.dt),
            if eta.is_finite() {
                format!("{:.0} s", eta.ceil())
            } else {
                "?".to_owned()
            }
        );
        match &self.bar {
            Some(bar) => {
                bar.set_position(step);
                bar.set_message(line);
            }
            None => eprintln!("{line}"),
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// Runs `scene` into `out` with its checkpoints, stopping at SIGINT or SIGTERM, and prints
/// how it ended.
fn run_scene(
    scene: &mut Scene,
    out: &std::path::Path,
    checkpointer: Checkpointer,
    resume: Option<checkpoint::OutputState>,
    progress: bool,
) -> Result<(), RunError> {
    analyse_before_run(scene);
    if let Some(f) = scene.sim.fluid() {
        for w in &f.report.warnings {
            eprintln!("warning: fluid: {w}");
        }
    }
    let signal = watch_signals();
    let mut line = ProgressLine::new(scene, progress);
    let result = runner::run_with(
        scene,
        Some(out),
        runner::Control {
            checkpoint: Some(checkpointer),
            resume,
            interrupt: Some(&signal),
        },
        &mut |s, max| line.update(s, max),
    );
    line.finish();
    let o = result?;
    for w in &o.warnings {
        eprintln!("warning: {w}");
    }
    say!(
        "{}: {} steps, t = {}, {}, {:.2} s wall; outputs in {}",
        scene.name,
        o.steps,
        oif_scenarios::units::Units::new(&scene.units).time_text(o.time),
        if scene.stop.is_convergence() {
            if o.converged {
                "converged"
            } else {
                "not converged (step cap reached)"
            }
        } else {
            "done"
        },
        o.wall_seconds,
        out.display()
    );
    for f in &o.files {
        say!("  {}", f.display());
    }
    if let Some(left) = scene.outlines.as_ref().map(Outlines::pending)
        && !left.is_empty()
    {
        say!("  (outlines: the run ended before t = {left:?})");
    }
    Ok(())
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

fn execute(command: Command, opts: &LoadOptions) -> Result<(), RunError> {
    match command {
        Command::Run {
            scene,
            out,
            steps,
            checkpoint_every,
            progress,
            set,
        } => {
            let name = scene.unwrap_or_else(|| "default".to_owned());
            let src = source(&name, &set)?;
            let mut scene = load_source(&src, opts)?;
            if let Some(n) = steps {
                if n == 0 {
                    return Err(RunError::Usage("--steps must be ≥ 1".into()));
                }
                scene.stop.max_steps = scene.stop.max_steps.min(n);
            }
            // The scene's name is checked to stay inside `out/` (`build::scene_name`).
            if checkpoint_every == Some(0) {
                return Err(RunError::Usage("--checkpoint-every must be ≥ 1".into()));
            }
            let out = out.unwrap_or_else(|| PathBuf::from("out").join(&scene.name));
            let checkpointer =
                Checkpointer::new(&out, &src, opts, scene.stop.max_steps, checkpoint_every);
            run_scene(&mut scene, &out, checkpointer, None, progress)
        }
        Command::Resume {
            dir,
            steps,
            progress,
        } => {
            if steps == Some(0) {
                return Err(RunError::Usage("--steps must be ≥ 1".into()));
            }
            let r = checkpoint::resume(&dir, steps, opts.max_memory)?;
            for n in &r.scene.notices {
                eprintln!("notice: {n}");
            }
            let mut scene = r.scene;
            eprintln!(
                "resuming `{}` at step {} (t = {}) up to step {}, outputs in {}",
                scene.name,
                scene.sim.step_count(),
                oif_scenarios::units::Units::new(&scene.units).time_text(scene.sim.time()),
                scene.stop.max_steps,
                r.out.display()
            );
            run_scene(
                &mut scene,
                &r.out,
                r.checkpointer,
                Some(r.outputs),
                progress,
            )
        }
        Command::Check { scene: name, set } => {
            let src = source(&name, &set)?;
            let uses_meshes = src.text.contains("@meshes/");
            let mut scene = load_source(&src, opts)?;
            say!("scene `{}` ({}) is valid", scene.name, scene.file);
            if uses_meshes {
                say!("meshes: @meshes/ is {}", opts.mesh_dir.describe());
            }
            if !scene.description.is_empty() {
                say!("  {}", scene.description);
            }
            let u = &scene.units;
            match scene.sim.fluid() {
                None => say!(
                    "units: length {}, time {}, mass {} (membrane-only scene: no conversion to lattice units)",
                    u.length,
                    u.time,
                    u.mass
                ),
                Some(f) => {
                    let p = f.lattice.params();
                    let (a, t) = (p.agrid, p.tau);
                    say!(
                        "units: length {}, time {}, mass {}; the fluid's lattice units: length agrid = {a} {}, time tau = {t} {}, mass kept",
                        u.length,
                        u.time,
                        u.mass,
                        u.length,
                        u.time
                    );
                    say!(
                        "  x_lb = x / {a}, u_lb = u × {:.6e}, nu_lb = nu × {:.6e}, rho_lb = rho × {:.6e}, f_lb = f × {:.6e} (force density)",
                        t / a,
                        t / (a * a),
                        a * a * a,
                        t * t * a * a
                    );
                }
            }
            print_plan(&scene)?;
            say!("memory: {}", scene.memory);
            if let Some(f) = scene.sim.fluid() {
                write!(std::io::stdout(), "{}", f.report).map_err(stdout_error)?;
                if !scene.sim.objects().is_empty() {
                    match scene.sim.coupling() {
                        None => {
                            say!("  the objects run side by side with the fluid, without coupling")
                        }
                        Some(c) => say!(
                            "  coupling: {}, {} membrane step(s) per LB step (lb_every = tau / dt), each spreading 1/{} of its force",
                            c.label(),
                            f.every,
                            f.every
                        ),
                    }
                    if let Some(gamma) = scene.sim.coupling().and_then(|c| c.friction()) {
                        for o in scene.sim.objects() {
                            say!(
                                "  object `{}`: γ·dt/m = {:.4} (non-oscillatory below 1, unstable from 2)",
                                o.name,
                                gamma * scene.sim.dt() / o.mass
                            );
                        }
                    }
                }
            }
            let carried = scene.sim.coupling().is_some_and(|c| c.carries_nodes());
            for o in scene.sim.objects() {
                say!(
                    "object `{}`: {} nodes, {} triangles, node stiffness ≈ {:.4e}, {}",
                    o.name,
                    o.mesh.nodes(),
                    o.mesh.triangles().len(),
                    o.node_stiffness(),
                    if carried {
                        "massless nodes (carried by the fluid)".to_string()
                    } else {
                        format!("mass {}", o.mass)
                    }
                );
            }
            match scene.sim.stable_dt() {
                None if scene.sim.objects().is_empty() => {
                    say!("time step: dt = {} (the LB step)", scene.sim.dt())
                }
                None => say!(
                    "time step: dt = {}; the nodes are massless and move with the fluid, so no particle-integrator bound applies (the fluid's Mach estimate above and the blow-up guard watch the run)",
                    scene.sim.dt()
                ),
                Some(stable) => {
                    say!(
                        "time step: dt = {}, estimated stable dt ≈ {:.4e} ({})",
                        scene.sim.dt(),
                        stable,
                        scene.sim.integrator().name()
                    );
                    if !check_stability(&mut scene, &name, &src, opts)? {
                        warn_unstable_dt(&scene);
                    }
                }
            }
            print_prediction(&mut scene)
        }
        Command::Stability {
            scene: name,
            set,
            bisect,
            steps,
            tolerance,
        } => stability(&name, &set, bisect, steps, tolerance, opts),
        Command::Plan { scene, set } => {
            let scene = load(&scene, &set, opts)?;
            print_plan(&scene)
        }
        Command::Show { scene, set } => {
            let src = source(&scene, &set)?;
            write!(std::io::stdout(), "{}", src.text).map_err(stdout_error)?;
            if !src.text.ends_with('\n') {
                say!();
            }
            Ok(())
        }
        Command::List { what } => {
            match what {
                ListWhat::Moduli => {
                    for f in oif_core::registry::all() {
                        say!("{:<26} {}", f.name, f.summary);
                    }
                }
                ListWhat::Couplings => {
                    for f in oif_integrators::coupling::registry::all() {
                        say!("{:<26} {}", f.name, f.summary);
                    }
                }
                ListWhat::Interactions => {
                    for f in oif_core::interaction::all() {
                        say!("{:<26} {}", f.name, f.summary);
                    }
                }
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
        Command::Sweep {
            scene,
            vary,
            observe,
            exact,
            out,
            target_error,
            jobs,
            steps,
        } => {
            let options = sweep::Options {
                scene,
                vary,
                observe,
                exact,
                out: out.clone(),
                target_error,
                jobs,
                steps,
                launcher: sweep::member::Launcher::this_binary(opts)?,
            };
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
        Command::SweepMember {
            scene,
            out,
            set,
            steps,
        } => sweep::member::run_child(&scene, &set, &out, steps, opts),
        Command::Study { name, out, docs } => {
            let report = match oif_scenarios::accuracy::run(&name, &out, opts, docs.as_deref()) {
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
                None => studies::run(&name, &out, opts)?,
            };
            say!("{report}");
            Ok(())
        }
        Command::Bench {
            what: BenchWhat::Lb,
            size,
            precision,
            threads,
            steps,
            ..
        } => {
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
        Command::Bench {
            what: BenchWhat::Coupling,
            size,
            kernel,
            nodes,
            steps,
            ..
        } => {
            let report = oif_integrators::coupling::bench::run(&kernel, nodes, size, steps)
                .map_err(|e| RunError::Bench(e.to_string()))?;
            say!("{report}");
            Ok(())
        }
        Command::Bench {
            what: BenchWhat::Vtk,
            size,
            steps,
            ..
        } => {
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
        Command::Bench {
            what: BenchWhat::Suspension,
            cells,
            steps,
            threads,
            serial_objects,
            gap,
            contact,
            ..
        } => {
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
        Command::Bench {
            what: BenchWhat::Forces,
            mesh,
            threads,
            steps,
            ..
        } => {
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

/// The run-time prediction of `oif check` ([`predict`]): a probe of the scene's first steps,
/// run last because it advances the simulation. A probe step that goes unstable is a warning
/// here (the scene is valid; its run would stop there too).
fn print_prediction(scene: &mut Scene) -> Result<(), RunError> {
    match predict::predict_run(scene) {
        Ok(p) => write!(std::io::stdout(), "{p}").map_err(stdout_error)?,
        Err(u) => say!(
            "predicted run time: none; warning: the probe run became unstable at step {} ({}): {} (hint: {})",
            u.step,
            u.object,
            u.detail,
            u.hint
        ),
    }
    Ok(())
}

fn print_plan(scene: &Scene) -> Result<(), RunError> {
    say!("plan (each step, in order):");
    if !scene.sim.objects().is_empty() {
        say!("  zero forces");
    }
    let effects = scene.sim.plan().effects();
    // Pass names list their moduli and can be long: align the descriptions past the longest.
    let w = effects
        .iter()
        .map(|e| e.name.chars().count() + 2)
        .fold(40, usize::max);
    for e in effects {
        let what = match &e.kind {
            plan::EffectKind::Quantities { needs, .. } => {
                format!("reductions: {}", plan::describe_needs(*needs))
            }
            plan::EffectKind::Forces { .. } => "forces".to_string(),
            plan::EffectKind::Walls { .. } => "repulsion from the boundaries".to_string(),
            plan::EffectKind::Interaction { .. } => {
                "forces between nodes of different objects".to_string()
            }
            plan::EffectKind::Coupling { half } => {
                let c = scene
                    .sim
                    .coupling()
                    .expect("a coupling effect has a coupling");
                match (half, c.carries_nodes()) {
                    (plan::CouplingHalf::Exchange, true) => {
                        format!("spread the node forces onto the fluid: {}", c.label())
                    }
                    (plan::CouplingHalf::Exchange, false) => format!(
                        "drag γ(u − v) on the nodes, its opposite spread onto the fluid: {}",
                        c.label()
                    ),
                    (plan::CouplingHalf::Carry, _) => {
                        "move the nodes with the interpolated fluid velocity".to_string()
                    }
                }
            }
            plan::EffectKind::Integrate => "move particles".to_string(),
            plan::EffectKind::Fluid { every } => format!(
                "collide and stream the fluid{}",
                if *every == 1 {
                    String::new()
                } else {
                    format!(" (every {every} steps)")
                }
            ),
        };
        say!("  {:<w$}{what}", e.name);
    }
    let s = &scene.stop;
    match (s.max_force, s.max_velocity) {
        (None, None) => say!("stop: after {} steps", s.max_steps),
        (f, v) => say!(
            "stop: converged when{}{} (at most {} steps)",
            f.map_or(String::new(), |t| format!(" max|F| < {t:e}")),
            v.map_or(String::new(), |t| format!(" max|v| < {t:e}")),
            s.max_steps
        ),
    }
    Ok(())
}

/// Prints the stability analysis's lines and warnings for `oif check`; whether it replaced
/// the cheap bound's warning (false: no analysis, the cheap bound's warning stands).
fn check_stability(
    scene: &mut Scene,
    name: &str,
    src: &SceneSource,
    load: &LoadOptions,
) -> Result<bool, RunError> {
    let opts = stability::Options::default();
    match stability::report::check(&mut scene.sim, name, Some((src, load)), &opts) {
        Ok(Some(summary)) => {
            say!(
                "stability analysis (the linearised dynamics' spectrum; the estimate above is the cheap per-node bound):"
            );
            for line in &summary.lines {
                say!("  {line}");
            }
            for w in &summary.warnings {
                eprintln!("warning: {w}");
            }
            Ok(summary.dt.is_some() || !summary.warnings.is_empty())
        }
        Ok(None) => Ok(false),
        Err(e) => {
            eprintln!("warning: {e}; the cheap bound above stands");
            Ok(false)
        }
    }
}

/// `oif stability`: the details, and the bisection when asked.
fn stability(
    name: &str,
    set: &[String],
    bisect: bool,
    steps: u64,
    tolerance: f64,
    opts: &LoadOptions,
) -> Result<(), RunError> {
    if !(tolerance > 0.0 && tolerance < 1.0) {
        return Err(RunError::Usage(format!(
            "--tolerance must be in (0, 1), found {tolerance}"
        )));
    }
    if steps < 10 {
        return Err(RunError::Usage(format!(
            "--steps must be at least 10, found {steps}"
        )));
    }
    let src = source(name, set)?;
    let mut scene = load_source(&src, opts)?;
    let sopts = stability::Options {
        max_nodes: usize::MAX,
        ..Default::default()
    };
    let Some(reports) =
        stability::analyse(&mut scene.sim, &sopts, true).map_err(|e| RunError::Study {
            study: "stability".into(),
            message: e.to_string(),
        })?
    else {
        say!(
            "scene `{}`: no integrator moves the nodes (none, or a coupling carries them); nothing to analyse",
            scene.name
        );
        return Ok(());
    };
    let reports =
        stability::report::with_path(reports, Some((&src, opts)), &sopts).map_err(|e| {
            RunError::Study {
                study: "stability".into(),
                message: e.to_string(),
            }
        })?;
    write!(
        std::io::stdout(),
        "{}",
        stability::report::details(&reports)
    )
    .map_err(stdout_error)?;
    let predicted = reports
        .iter()
        .map(|r| r.dt())
        .try_fold(f64::INFINITY, |m, d| d.map(|d| m.min(d)))
        .filter(|d| d.is_finite());
    let seconds: f64 = reports
        .iter()
        .flat_map(|r| r.states.iter().chain(&r.path))
        .map(|a| a.seconds)
        .sum();
    match predicted {
        Some(dt) => say!(
            "scene `{}`: predicted stable dt {dt:.4e} (analysis {seconds:.2} s: both states and the relaxation samples)",
            scene.name
        ),
        None => say!(
            "scene `{}`: no finite predicted stable dt (analysis {seconds:.2} s)",
            scene.name
        ),
    }
    if bisect {
        let start = predicted
            .or_else(|| scene.sim.stable_dt())
            .unwrap_or(scene.sim.dt());
        let b = stability::bisect::bisect(&src, opts, start, steps, tolerance)?;
        for t in &b.trials {
            say!(
                "  trial dt = {:.4e}: {} ({})",
                t.dt,
                if t.stable { "stable" } else { "unstable" },
                t.detail
            );
        }
        let fmt = |d: Option<f64>| d.map_or("-".to_string(), |d| format!("{d:.4e}"));
        say!(
            "bisection ({steps} steps per trial, {} trials, {:.1} s): largest stable dt {}, smallest unstable {}{}",
            b.trials.len(),
            b.seconds,
            fmt(b.stable),
            fmt(b.unstable),
            match (predicted, b.stable) {
                (Some(p), Some(s)) => format!("; predicted / bisected = {:.3}", p / s),
                _ => String::new(),
            }
        );
    }
    Ok(())
}

/// The stability analysis before a run (`stability::preflight`): its warnings, and its
/// verdicts handed to the run checks for the diagnosis of a failure. The cheap bound's
/// warning stands for what it did not analyse.
fn analyse_before_run(scene: &mut Scene) {
    match stability::preflight::preflight(&mut scene.sim) {
        Ok(Some(a)) => {
            for w in &a.warnings {
                eprintln!("warning: {w}");
            }
            if a.objects.len() < scene.sim.objects().len() {
                warn_unstable_dt(scene);
            }
            scene.checks.set_analysis(a);
        }
        Ok(None) => warn_unstable_dt(scene),
        Err(e) => {
            eprintln!("warning: {e}; only the cheap bound was checked");
            warn_unstable_dt(scene);
        }
    }
}

fn warn_unstable_dt(scene: &Scene) {
    if let Some(stable) = scene.sim.stable_dt()
        && scene.sim.dt() > stable
    {
        eprintln!(
            "warning: dt = {} is above the estimated stable time step {:.4e}; hint: lower dt if the run blows up",
            scene.sim.dt(),
            stable
        );
    }
}
