//! The `oif` command: run, check and plan scenes, list what is registered and built in, run
//! the paper's studies, and benchmark the force kernels and the fluid.

use clap::{Parser, Subcommand, ValueEnum};
use oif_scenarios::build::{LoadOptions, Scene};
use oif_scenarios::error::{RunError, SceneError};
use oif_scenarios::outlines::Outlines;
use oif_scenarios::{SceneSource, plan, runner, scene, studies};
use std::path::PathBuf;
use std::process::ExitCode;
use tracing_subscriber::prelude::*;

// NOTE: moduli register through `inventory`; without this the linker drops them.
use oif_forces as _;

/// Elastic cell membranes (spring networks): scenes, studies and benchmarks.
#[derive(Debug, Parser)]
#[command(name = "oif", version, about)]
struct Cli {
    /// Write a Chrome trace (chrome://tracing, Perfetto) of every effect span to FILE.
    #[arg(long, global = true, value_name = "FILE")]
    trace_chrome: Option<PathBuf>,
    /// Folder that `@meshes/` in scenes resolves against (default: $OIF_MESHES, else
    /// ../shared/reference/meshes beside the repository).
    #[arg(long, global = true, value_name = "DIR")]
    meshes: Option<PathBuf>,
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
    },
    /// Validate a scene; print its plan, units and the estimated stable time step.
    Check {
        /// Scene file or built-in name.
        scene: String,
    },
    /// Print the effects one step of a scene runs, in order.
    Plan {
        /// Scene file or built-in name.
        scene: String,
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
    },
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ListWhat {
    /// Registered moduli.
    Moduli,
    /// Registered fluid–membrane couplings.
    Couplings,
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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let _guard = init_tracing(cli.trace_chrome.as_deref());
    let opts = LoadOptions {
        mesh_dir: cli
            .meshes
            .clone()
            .unwrap_or_else(oif_scenarios::meshes::Paths::default_mesh_dir),
    };
    match execute(cli.command, &opts) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}

fn init_tracing(chrome: Option<&std::path::Path>) -> Option<tracing_chrome::FlushGuard> {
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
            let (layer, guard) = tracing_chrome::ChromeLayerBuilder::new()
                .file(path)
                .include_args(true)
                .build();
            tracing_subscriber::registry()
                .with(fmt)
                .with(layer.with_filter(tracing_subscriber::filter::LevelFilter::DEBUG))
                .init();
            Some(guard)
        }
        None => {
            tracing_subscriber::registry().with(fmt).init();
            None
        }
    }
}

fn load(name: &str, opts: &LoadOptions) -> Result<Scene, SceneError> {
    let src = SceneSource::find(name)?;
    let scene = oif_scenarios::load(&src, opts)?;
    for n in &scene.notices {
        eprintln!("notice: {n}");
    }
    Ok(scene)
}

fn execute(command: Command, opts: &LoadOptions) -> Result<(), RunError> {
    match command {
        Command::Run { scene, out, steps } => {
            let name = scene.unwrap_or_else(|| "default".to_owned());
            let mut scene = load(&name, opts)?;
            if let Some(n) = steps {
                if n == 0 {
                    return Err(RunError::Usage("--steps must be ≥ 1".into()));
                }
                scene.stop.max_steps = scene.stop.max_steps.min(n);
            }
            let out = out.unwrap_or_else(|| PathBuf::from("out").join(&scene.name));
            warn_unstable_dt(&scene);
            if let Some(f) = scene.sim.fluid() {
                for w in &f.report.warnings {
                    eprintln!("warning: fluid: {w}");
                }
            }
            let bar = indicatif::ProgressBar::with_draw_target(
                Some(scene.stop.max_steps),
                indicatif::ProgressDrawTarget::stderr(),
            );
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} {msg} [{bar:40}] step {pos}/{len} ({elapsed}, ETA {eta})",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar.set_message(scene.name.clone());
            let result = runner::run(&mut scene, Some(&out), &mut |s, _| {
                if s.is_multiple_of(64) {
                    bar.set_position(s);
                }
            });
            bar.finish_and_clear();
            let o = result?;
            for w in &o.warnings {
                eprintln!("warning: {w}");
            }
            println!(
                "{}: {} steps, t = {}, {}, {:.2} s wall; outputs in {}",
                scene.name,
                o.steps,
                o.time,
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
                println!("  {}", f.display());
            }
            if let Some(left) = scene.outlines.as_ref().map(Outlines::pending)
                && !left.is_empty()
            {
                println!("  (outlines: the run ended before t = {left:?})");
            }
            Ok(())
        }
        Command::Check { scene } => {
            let scene = load(&scene, opts)?;
            println!("scene `{}` ({}) is valid", scene.name, scene.file);
            if !scene.description.is_empty() {
                println!("  {}", scene.description);
            }
            let u = &scene.units;
            match scene.sim.fluid() {
                None => println!(
                    "units: length {}, time {}, mass {} (membrane-only scene: no conversion to lattice units)",
                    u.length, u.time, u.mass
                ),
                Some(f) => {
                    let p = f.lattice.params();
                    let (a, t) = (p.agrid, p.tau);
                    println!(
                        "units: length {}, time {}, mass {}; the fluid's lattice units: length agrid = {a} {}, time tau = {t} {}, mass kept",
                        u.length, u.time, u.mass, u.length, u.time
                    );
                    println!(
                        "  x_lb = x / {a}, u_lb = u × {:.6e}, nu_lb = nu × {:.6e}, rho_lb = rho × {:.6e}, f_lb = f × {:.6e} (force density)",
                        t / a,
                        t / (a * a),
                        a * a * a,
                        t * t * a * a
                    );
                }
            }
            print_plan(&scene);
            if let Some(f) = scene.sim.fluid() {
                print!("{}", f.report);
                if !scene.sim.objects().is_empty() {
                    match scene.sim.coupling() {
                        None => println!(
                            "  the objects run side by side with the fluid, without coupling"
                        ),
                        Some(c) => println!(
                            "  coupling: {}, {} membrane step(s) per LB step (lb_every = tau / dt), each spreading 1/{} of its force",
                            c.label(),
                            f.every,
                            f.every
                        ),
                    }
                    if let Some(gamma) = scene.sim.coupling().and_then(|c| c.friction()) {
                        for o in scene.sim.objects() {
                            println!(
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
                println!(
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
                    println!("time step: dt = {} (the LB step)", scene.sim.dt())
                }
                None => println!(
                    "time step: dt = {}; the nodes are massless and move with the fluid, so no particle-integrator bound applies (the fluid's Mach estimate above and the blow-up guard watch the run)",
                    scene.sim.dt()
                ),
                Some(stable) => {
                    println!(
                        "time step: dt = {}, estimated stable dt ≈ {:.4e} ({})",
                        scene.sim.dt(),
                        stable,
                        scene.sim.integrator().name()
                    );
                    warn_unstable_dt(&scene);
                }
            }
            Ok(())
        }
        Command::Plan { scene } => {
            let scene = load(&scene, opts)?;
            print_plan(&scene);
            Ok(())
        }
        Command::List { what } => {
            match what {
                ListWhat::Moduli => {
                    for f in oif_core::registry::all() {
                        println!("{:<26} {}", f.name, f.summary);
                    }
                }
                ListWhat::Couplings => {
                    for f in oif_integrators::coupling::registry::all() {
                        println!("{:<26} {}", f.name, f.summary);
                    }
                }
                ListWhat::Scenes => {
                    for n in scene::builtin_names() {
                        println!("{n}");
                    }
                }
                ListWhat::Studies => {
                    for (n, what) in studies::STUDIES {
                        println!("{n:<28} {what}");
                    }
                }
            }
            Ok(())
        }
        Command::Study { name, out } => {
            let report = studies::run(&name, &out, opts)?;
            println!("{report}");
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
            println!("{report}");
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
            println!("{report}");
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
                    println!(
                        "icosphere:{level}, {threads} thread(s), all moduli: {ns:.1} ns per vertex per step"
                    );
                    Ok(())
                }
                Err(e) => Err(RunError::Bench(e)),
            }
        }
    }
}

fn print_plan(scene: &Scene) {
    println!("plan (each step, in order):");
    if !scene.sim.objects().is_empty() {
        println!("  zero forces");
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
        println!("  {:<w$}{what}", e.name);
    }
    let s = &scene.stop;
    match (s.max_force, s.max_velocity) {
        (None, None) => println!("stop: after {} steps", s.max_steps),
        (f, v) => println!(
            "stop: converged when{}{} (at most {} steps)",
            f.map_or(String::new(), |t| format!(" max|F| < {t:e}")),
            v.map_or(String::new(), |t| format!(" max|v| < {t:e}")),
            s.max_steps
        ),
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
