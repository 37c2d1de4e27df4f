//! One member of a sweep, run as a child process of the same binary (`oif sweep-member`, a
//! hidden subcommand), so that a member that fails in any way, a panic or an abort included,
//! is a row of the sweep and not the end of it.
//!
//! The child loads the scene with the member's overrides, runs it into its folder as `oif run`
//! does (`summary.json`, `series.csv`, …), and writes `member.json` last: its exit status, the
//! error's message and its peak resident memory, `VmHWM` of `/proc/self/status` read as the
//! run ends (the kernel's high-water mark of the process's resident set, the `ru_maxrss` of
//! `getrusage`; Linux only, `null` elsewhere). The parent measures the member's wall time
//! from spawn to exit (the build and the writes included) and keeps the child's stdout and
//! stderr in `stdout.txt` and `stderr.txt`.

use crate::build::LoadOptions;
use crate::outdir::write_atomic;
use crate::overrides::Override;
use crate::run_error::RunError;
use crate::scene::SceneSource;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

/// The child's side: runs `scene` with `set` into `out` and writes `member.json`.
pub fn run_child(
    scene: &str,
    set: &[String],
    out: &Path,
    steps: Option<u64>,
    opts: &LoadOptions,
) -> Result<(), RunError> {
    std::fs::create_dir_all(out).map_err(|source| RunError::Write {
        path: out.to_owned(),
        source,
    })?;
    let result = run_scene(scene, set, out, steps, opts);
    let peak = peak_rss_bytes();
    let t0 = Instant::now();
    // A member that did not build has nothing to probe; one whose probe goes unstable has no
    // prediction (its run said why).
    let predicted = load_scene(scene, set, steps, opts)
        .ok()
        .and_then(|mut s| crate::predict::predict_run(&mut s).ok())
        .map(|p| p.seconds);
    let doc = serde_json::json!({
        "exit_code": result.as_ref().map_or_else(|e| e.exit_code(), |()| 0),
        "error": result.as_ref().err().map(ToString::to_string),
        "peak_rss_bytes": peak,
        "predicted_seconds": predicted,
        "probe_wall_seconds": t0.elapsed().as_secs_f64(),
    });
    let text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    write_atomic(&out.join("member.json"), text.as_bytes())?;
    result
}

fn run_scene(
    scene: &str,
    set: &[String],
    out: &Path,
    steps: Option<u64>,
    opts: &LoadOptions,
) -> Result<(), RunError> {
    let mut scene = load_scene(scene, set, steps, opts)?;
    crate::runner::run(&mut scene, Some(out), &mut |_, _| {})?;
    Ok(())
}

fn load_scene(
    scene: &str,
    set: &[String],
    steps: Option<u64>,
    opts: &LoadOptions,
) -> Result<crate::Scene, RunError> {
    let overrides = set
        .iter()
        .map(|a| Override::parse(a))
        .collect::<Result<Vec<_>, _>>()
        .map_err(crate::error::SceneError::from)?;
    let src = SceneSource::find(scene)?.with_overrides(&overrides)?;
    let mut scene = crate::load(&src, opts)?;
    if let Some(n) = steps {
        scene.stop.max_steps = scene.stop.max_steps.min(n.max(1));
    }
    Ok(scene)
}

/// `VmHWM` of `/proc/self/status` in bytes (module docs).
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line
        .trim_start_matches("VmHWM:")
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kib * 1024)
}

/// How to start a member: the binary and the global options it passes on.
#[derive(Debug, Clone)]
pub struct Launcher {
    /// The `oif` binary.
    pub exe: PathBuf,
    /// Global options given before the subcommand (`--meshes DIR`, `--max-memory SIZE`).
    pub global: Vec<String>,
}

/// What the parent saw of one member.
#[derive(Debug, Clone, Default)]
pub struct Finished {
    /// The child's exit status (None: killed by a signal or not started).
    pub exit_code: Option<i32>,
    /// Wall seconds from spawn to exit, less the prediction's probe.
    pub wall_seconds: f64,
    /// `member.json`'s predicted seconds of the run ([`crate::predict`]).
    pub predicted_seconds: Option<f64>,
    /// `member.json`'s peak resident memory.
    pub peak_rss_bytes: Option<u64>,
    /// The error's message (`member.json`, else the last line of stderr, else why the child
    /// could not start).
    pub error: Option<String>,
}

impl Launcher {
    /// Members run by this very binary with the mesh folder and memory limit of `opts`, as
    /// `oif sweep` and the accuracy studies start them (the members resolve `@meshes/` where
    /// this process did).
    pub fn this_binary(opts: &LoadOptions) -> Result<Self, RunError> {
        let exe = std::env::current_exe()
            .map_err(|e| RunError::Usage(format!("oif sweep: cannot find its own binary: {e}")))?;
        let mut global = Vec::new();
        if let Some(m) = &opts.mesh_dir.dir {
            global.extend(["--meshes".to_owned(), m.display().to_string()]);
        }
        if let crate::memory::Limit::Bytes(b) = opts.max_memory {
            global.extend(["--max-memory".to_owned(), b.to_string()]);
        }
        Ok(Self { exe, global })
    }

    /// Runs one member into `out` and waits for it.
    pub fn run(
        &self,
        scene: &str,
        set: &[Override],
        out: &Path,
        steps: Option<u64>,
    ) -> Result<Finished, RunError> {
        let write = |path: &Path, source| RunError::Write {
            path: path.to_owned(),
            source,
        };
        std::fs::create_dir_all(out).map_err(|e| write(out, e))?;
        let stdout = out.join("stdout.txt");
        let stderr = out.join("stderr.txt");
        let so = std::fs::File::create(&stdout).map_err(|e| write(&stdout, e))?;
        let se = std::fs::File::create(&stderr).map_err(|e| write(&stderr, e))?;
        let mut cmd = Command::new(&self.exe);
        cmd.args(&self.global)
            .arg("sweep-member")
            .arg(scene)
            .arg("--out")
            .arg(out);
        for o in set {
            cmd.arg("--set").arg(o.to_string());
        }
        if let Some(n) = steps {
            cmd.arg("--steps").arg(n.to_string());
        }
        cmd.stdin(Stdio::null())
            .stdout(Stdio::from(so))
            .stderr(Stdio::from(se));
        let t0 = Instant::now();
        let status = match cmd.status() {
            Ok(s) => s,
            Err(e) => {
                return Ok(Finished {
                    error: Some(format!("cannot start {}: {e}", self.exe.display())),
                    ..Default::default()
                });
            }
        };
        let wall_seconds = t0.elapsed().as_secs_f64();
        let member: Option<serde_json::Value> = std::fs::read_to_string(out.join("member.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        let last_line = std::fs::read_to_string(&stderr).ok().and_then(|t| {
            t.lines()
                .rev()
                .find(|l| !l.trim().is_empty())
                .map(str::to_owned)
        });
        let error = member
            .as_ref()
            .and_then(|m| m["error"].as_str().map(str::to_owned))
            .or_else(|| (!status.success()).then_some(last_line).flatten());
        let probe = member
            .as_ref()
            .and_then(|m| m["probe_wall_seconds"].as_f64())
            .unwrap_or(0.0);
        Ok(Finished {
            exit_code: status.code(),
            wall_seconds: (wall_seconds - probe).max(0.0),
            predicted_seconds: member
                .as_ref()
                .and_then(|m| m["predicted_seconds"].as_f64()),
            peak_rss_bytes: member.as_ref().and_then(|m| m["peak_rss_bytes"].as_u64()),
            error,
        })
    }
}
