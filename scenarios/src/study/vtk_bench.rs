//! `oif bench vtk`: bytes and seconds per VTK frame, ASCII against binary, and the share of a
//! long run's wall time spent writing frames.
//!
//! Frames: a 642-node cell (icosphere level 3, 1280 triangles) and a 128³ fluid started as a
//! Taylor–Green vortex (so that the arrays are not constant). Each frame is encoded and
//! written (temp + rename) into a temporary folder `repeats` times per format, the formats
//! alternating, and the median seconds reported. The run: the default scene for `steps` steps
//! with a frame every `every` steps, timing the steps apart from the time the step loop waits
//! for the frames (copying the arrays, and any wait for the writer thread's previous frame;
//! the final wait included).

use crate::outdir::write_atomic;
use crate::output::{CellFrame, FluidFrame, VtkWriter, image_data, polydata};
use crate::run_error::RunError;
use crate::scene::SceneSource;
use crate::spec::VtkFormat;
use crate::units::Units;
use crate::{LoadOptions, Scene, load};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

const CELL: &str = "(name: \"bench-cell\", units: (length: \"µm\", time: \"µs\", mass: \"pg\"), \
    objects: [(name: \"cell\", mesh: icosphere(level: 3), moduli: [stretching(ks: 1.0)])], \
    integrator: overdamped(), dt: 0.01, stop: steps(1))";

fn fluid_scene(n: usize) -> String {
    format!(
        "(name: \"bench-fluid\", units: (length: \"µm\", time: \"µs\", mass: \"pg\"), \
         fluid: (grid: ({n}, {n}, {n}), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1, \
         initial: taylor_green(u0: 0.01)), stop: steps(1))"
    )
}

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    let n = x.len();
    if n % 2 == 1 {
        x[n / 2]
    } else {
        0.5 * (x[n / 2 - 1] + x[n / 2])
    }
}

fn loaded(name: &str, text: String) -> Result<Scene, RunError> {
    load(&SceneSource::from_text(name, text), &LoadOptions::default())
        .map_err(|e| RunError::Bench(format!("{name}: {e}")))
}

const FORMATS: [VtkFormat; 2] = [VtkFormat::Ascii, VtkFormat::Binary];

/// Median (bytes, seconds) per format of `frame`, written to `path`.
fn time_frames(
    path: &Path,
    repeats: usize,
    frame: &dyn Fn(VtkFormat) -> Vec<u8>,
) -> Result<[(usize, f64); 2], RunError> {
    let mut seconds = [Vec::new(), Vec::new()];
    let mut bytes = [0; 2];
    for _ in 0..repeats {
        for (k, f) in FORMATS.into_iter().enumerate() {
            let t = Instant::now();
            let data = frame(f);
            write_atomic(path, &data)?;
            seconds[k].push(t.elapsed().as_secs_f64());
            bytes[k] = data.len();
        }
    }
    let [a, b] = seconds;
    Ok([(bytes[0], median(a)), (bytes[1], median(b))])
}

/// Runs the benchmark: frames of the cell and of an `n`³ fluid `repeats` times each, and the
/// default scene for `steps` steps with a frame every `every`; returns the report.
pub fn run(n: usize, repeats: usize, steps: u64, every: u64) -> Result<String, RunError> {
    let dir = tempfile_dir()?;
    let mut report = String::new();
    writeln!(
        report,
        "frame                      format    bytes/frame   seconds/frame (median of {repeats})"
    )
    .ok();
    let cell = loaded("bench-cell", CELL.into())?;
    let units = Units::new(&cell.units);
    let rows = time_frames(&dir.join("cell.vtp"), repeats, &|f| {
        polydata(&CellFrame::of(&cell.sim, 0), f, &units)
    })?;
    let nodes = cell.sim.objects()[0].mesh.nodes();
    for (f, (b, s)) in FORMATS.iter().zip(rows) {
        writeln!(
            report,
            "cell, {nodes} nodes            {f:<8?}  {b:>12}   {s:.6}"
        )
        .ok();
    }
    drop(cell);
    let fluid = loaded("bench-fluid", fluid_scene(n))?;
    let units = Units::new(&fluid.units);
    let lattice = fluid
        .sim
        .fluid()
        .ok_or_else(|| RunError::Bench("the fluid scene has no fluid".into()))?;
    let rows = time_frames(&dir.join("fluid.vti"), repeats, &|f| {
        image_data(&FluidFrame::of(lattice), f, &units)
    })?;
    for (f, (b, s)) in FORMATS.iter().zip(rows) {
        writeln!(
            report,
            "fluid, {n}^3 nodes{:<9}{f:<8?}  {b:>12}   {s:.6}",
            ""
        )
        .ok();
    }
    drop(fluid);
    for f in FORMATS {
        let (step_s, write_s, frames) = stall(&dir, f, steps, every)?;
        writeln!(
            report,
            "default scene, {steps} steps, a frame every {every} ({f:?}): steps {step_s:.3} s, \
             {frames} frames {write_s:.3} s = {:.1} % of the run",
            100.0 * write_s / (step_s + write_s)
        )
        .ok();
    }
    std::fs::remove_dir_all(&dir).ok();
    Ok(report)
}

/// Seconds stepping and seconds writing (and frames written) of the default scene.
fn stall(
    dir: &Path,
    format: VtkFormat,
    steps: u64,
    every: u64,
) -> Result<(f64, f64, usize), RunError> {
    let (_, text) = crate::scene::BUILTIN
        .iter()
        .find(|(n, _)| *n == "default")
        .ok_or_else(|| RunError::Bench("no built-in default scene".into()))?;
    let mut scene = loaded("default", (*text).to_owned())?;
    let mut w = VtkWriter::new(
        dir.join(format!("run-{format:?}")),
        crate::output::groups(&scene.sim, &scene.record),
        format,
        Units::new(&scene.units),
    );
    let (mut step_s, mut write_s, mut frames) = (0.0, 0.0, 0);
    for _ in 0..steps {
        let t = Instant::now();
        scene
            .sim
            .step()
            .map_err(|u| RunError::Bench(u.to_string()))?;
        step_s += t.elapsed().as_secs_f64();
        if scene.sim.step_count().is_multiple_of(every) {
            let t = Instant::now();
            w.write(&scene.sim)?;
            write_s += t.elapsed().as_secs_f64();
            frames += 1;
        }
    }
    let t = Instant::now();
    w.finish()?;
    write_s += t.elapsed().as_secs_f64();
    Ok((step_s, write_s, frames))
}

/// A fresh folder under the system's temporary folder.
fn tempfile_dir() -> Result<std::path::PathBuf, RunError> {
    let dir = std::env::temp_dir().join(format!("oif-bench-vtk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|source| RunError::Write {
        path: dir.clone(),
        source,
    })?;
    Ok(dir)
}
