//! `oif bench suspension --cells N`: a suspension of N cells in a periodic box, its time per
//! step split into the fluid, the membrane forces, the coupling's spread and carry, the
//! contact and the rest, per cell and per node (the lattice's for the fluid, the membranes'
//! for the others), and its memory per cell.
//!
//! The scene: N spheres of radius [`RADIUS`] µm (icosphere level 3: 642 nodes, 1280
//! triangles; the red cell's moduli of `paper/rbc-opening`), centred on a simple cubic
//! lattice of spacing [`SPACING`] µm, in a periodic box of `SPACING` × (nx, ny, nz) lattice
//! nodes (agrid 1 µm, nx·ny·nz = N, as near a cube as N allows): a volume fraction of
//! 4πR³/3 / SPACING³ = 11.4 % whatever N, so the fluid grows with N (2,197 lattice nodes per
//! cell). Plasma driven by a body force, the immersed-boundary coupling (trilinear), and the
//! soft-sphere contact between the nodes of different cells (ESPResSo's parameters of the
//! scene's walls, with a cutoff of half a lattice spacing). The cells start 5.2 µm apart, so
//! for the few steps timed the contact finds no pair within its cutoff: its cost is the cell
//! list over all nodes and the empty queries, the part that grows with N.
//!
//! After set-up and [`WARMUP`] steps, `steps` steps are timed one by one; the split comes from
//! the effects' seconds ([`crate::simulation::Simulation::effect_seconds`]) and, for the
//! membranes when they run in parallel over objects, from the wall time of those regions.
//! "Rest" is the step's wall time minus the parts: the blow-up guard's copy of the state
//! (with a coupling it copies the populations every step), its check of the moves, zeroing
//! forces. Memory is the process's peak resident set (`VmHWM`) less the resident set before
//! the scene was built, against the scene's estimate ([`crate::memory`]).

use crate::plan::{CouplingHalf, EffectKind};
use crate::run_error::RunError;
use crate::scene::SceneSource;
use crate::{LoadOptions, load};
use std::fmt::Write as _;
use std::time::Instant;

/// Cell radius (µm): the rbc670 disc's radius in `paper/rbc-opening` (diameter 7.82 µm).
pub const RADIUS: f64 = 3.91;

/// Distance between neighbouring cell centres and the box's side per cell (µm, = lattice
/// nodes at agrid 1).
pub const SPACING: usize = 13;

/// Steps taken before timing (caches and buffers grow in the first steps).
pub const WARMUP: u64 = 2;

/// The cells along x, y and z: nx ≥ ny ≥ nz, nx·ny·nz = `n`, the most compact such box.
pub fn layout(n: usize) -> [usize; 3] {
    let mut best = [n, 1, 1];
    for nz in 1..=n {
        if nz * nz * nz > n {
            break;
        }
        if !n.is_multiple_of(nz) {
            continue;
        }
        let m = n / nz;
        for ny in nz..=m {
            if ny * ny > m {
                break;
            }
            if m.is_multiple_of(ny) {
                let c = [m / ny, ny, nz];
                if c[0] - c[2] < best[0] - best[2] {
                    best = c;
                }
            }
        }
    }
    best
}

/// The largest gap of [`scene_with_gap`]: that of cells on the plain lattice, SPACING − 2 R.
pub const MAX_GAP: f64 = SPACING as f64 - 2.0 * RADIUS;

/// The scene text of `n` cells, `steps` steps.
pub fn scene(n: usize, steps: u64) -> String {
    scene_with_gap(n, steps, None)
}

/// The x offset of the cell at lattice column `i` of `nx`: with a gap, columns 2m and 2m + 1
/// (when both exist) move towards each other until their spheres are `gap` apart.
fn pair_shift(i: usize, nx: usize, gap: Option<f64>) -> f64 {
    match gap {
        Some(g) if !i.is_multiple_of(2) || i + 1 < nx => {
            let s = 0.5 * (SPACING as f64 - (2.0 * RADIUS + g));
            if i.is_multiple_of(2) { s } else { -s }
        }
        _ => 0.0,
    }
}

/// The scene text of `n` cells, `steps` steps; with `gap`, the cells paired along x with
/// `gap` µm between the spheres of a pair (a lone last column stays in place).
pub fn scene_with_gap(n: usize, steps: u64, gap: Option<f64>) -> String {
    scene_with_contact(n, steps, gap, &[SOFT_SPHERE])
}

/// The registered interactions the benchmark can put between its cells, each at ESPResSo's
/// parameters of the scene's walls with a cutoff of half a lattice spacing.
pub const CONTACTS: [&str; 2] = [SOFT_SPHERE, "membrane_normal"];

/// The benchmark's default contact, node–node soft spheres.
pub const SOFT_SPHERE: &str = "soft_sphere";

/// [`scene_with_gap`] with the interactions `contact` (names of [`CONTACTS`]) between the
/// cells.
pub fn scene_with_contact(n: usize, steps: u64, gap: Option<f64>, contact: &[&str]) -> String {
    let interactions: Vec<String> = contact
        .iter()
        .map(|c| format!("{c}(a: 1e-4, n: 1.2, cutoff: 0.5)"))
        .collect();
    let interactions = interactions.join(", ");
    let [nx, ny, nz] = layout(n);
    let s = SPACING as f64;
    let mut objects = String::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let c = |q: usize| (q as f64 + 0.5) * s;
                let cx = c(i) + pair_shift(i, nx, gap);
                writeln!(
                    objects,
                    "(name: \"cell{}\", mesh: icosphere(level: 3), \
                     place: (scale: ({RADIUS}, {RADIUS}, {RADIUS}), translate: ({}, {}, {})), \
                     moduli: [stretching(ks: 0.0045), bending(kb: 0.155), \
                     local_area_uniform(kal: 0.003), global_area_proportional(kag: 0.423), \
                     volume_uniform(kv: 1.25)]),",
                    (k * ny + j) * nx + i,
                    cx,
                    c(j),
                    c(k)
                )
                .ok();
            }
        }
    }
    format!(
        "(name: \"bench-suspension\", units: (length: \"µm\", time: \"µs\", mass: \"pg\"),\n\
         objects: [\n{objects}],\n\
         interactions: [{interactions}],\n\
         fluid: (grid: ({}, {}, {}), agrid: 1.0, tau: 0.2, density: 1.025, \
         kinematic_viscosity: 1.17, body_force_density: (1e-3, 0.0, 0.0)),\n\
         coupling: immersed_boundary(kernel: trilinear),\n\
         dt: 0.2, stop: steps({steps}))",
        nx * SPACING,
        ny * SPACING,
        nz * SPACING
    )
}

/// The parts of a step, in report order: the coupling's two halves apart ("spread" is the
/// exchange, which with the immersed boundary spreads the membrane forces; "carry" moves the
/// nodes with the interpolated velocity).
const PARTS: [&str; 6] = ["LB", "membranes", "spread", "carry", "contact", "rest"];

/// One benchmark's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct Figures {
    /// Cells.
    pub cells: usize,
    /// Membrane nodes in all.
    pub nodes: usize,
    /// Lattice nodes.
    pub lattice: usize,
    /// Whether the membranes ran in parallel over objects.
    pub parallel_objects: bool,
    /// Median wall seconds per step.
    pub median_step: f64,
    /// Mean wall seconds per step.
    pub mean_step: f64,
    /// Mean seconds per step of each of [`PARTS`].
    pub parts: [f64; 6],
    /// Mean seconds per step of each interaction (the part "contact" split), in scene order.
    pub contacts: Vec<(&'static str, f64)>,
    /// Peak resident bytes less the resident bytes before set-up.
    pub resident: Option<u64>,
    /// The scene's memory estimate.
    pub estimate: u64,
    /// Seconds to build the scene.
    pub setup: f64,
    /// CPU seconds (user and system, all threads) per step, if readable.
    pub cpu_step: Option<f64>,
}

/// CPU seconds this process has used, user and system, all threads (`/proc/self/stat`, in
/// clock ticks of 1/100 s, the kernel's `USER_HZ` on every Linux architecture oif runs on).
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The fields after the command name, which is in parentheses and may hold spaces.
    let rest = &stat[stat.rfind(')')? + 1..];
    let mut f = rest.split_whitespace().skip(11);
    let utime: u64 = f.next()?.parse().ok()?;
    let stime: u64 = f.next()?.parse().ok()?;
    Some((utime + stime) as f64 / 100.0)
}

/// Resident and peak resident bytes of this process (`/proc/self/status`), if readable.
fn resident() -> Option<(u64, u64)> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().strip_suffix("kB"))
            .and_then(|v| v.trim().parse::<u64>().ok())
            .map(|kb| kb * 1024)
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

/// Builds the scene of `cells` cells and times `steps` steps on the current rayon pool, the
/// membranes in parallel over objects unless `serial_objects`.
pub fn measure(cells: usize, steps: u64, serial_objects: bool) -> Result<Figures, RunError> {
    measure_with_gap(cells, steps, serial_objects, None)
}

/// [`measure`] of the scene with the cells paired at `gap` ([`scene_with_gap`]).
pub fn measure_with_gap(
    cells: usize,
    steps: u64,
    serial_objects: bool,
    gap: Option<f64>,
) -> Result<Figures, RunError> {
    measure_with_contact(cells, steps, serial_objects, gap, &[SOFT_SPHERE])
}

/// [`measure_with_gap`] with the interactions `contact` between the cells.
pub fn measure_with_contact(
    cells: usize,
    steps: u64,
    serial_objects: bool,
    gap: Option<f64>,
    contact: &[&str],
) -> Result<Figures, RunError> {
    let before = resident().map(|r| r.0);
    let t = Instant::now();
    let text = scene_with_contact(cells, WARMUP + steps, gap, contact);
    let mut scene = load(
        &SceneSource::from_text("bench-suspension", text),
        &LoadOptions::default(),
    )
    .map_err(|e| RunError::Bench(format!("bench suspension, {cells} cells: {e}")))?;
    let setup = t.elapsed().as_secs_f64();
    let sim = &mut scene.sim;
    if serial_objects {
        sim.set_parallel_objects(false);
    }
    let step = |sim: &mut crate::simulation::Simulation| {
        sim.step()
            .map_err(|u| RunError::Bench(format!("bench suspension, {cells} cells: {u}")))
    };
    for _ in 0..WARMUP {
        step(sim)?;
    }
    let seconds0 = sim.effect_seconds().to_vec();
    let wall0 = sim.objects_wall_seconds();
    let mut times = Vec::with_capacity(steps as usize);
    let cpu0 = cpu_seconds();
    for _ in 0..steps {
        let t = Instant::now();
        step(sim)?;
        times.push(t.elapsed().as_secs_f64());
    }
    let cpu_step = cpu0.zip(cpu_seconds()).map(|(a, b)| (b - a) / steps as f64);
    let mut parts = [0.0; 6];
    let mut contacts = Vec::new();
    for ((e, s), s0) in sim
        .plan()
        .effects()
        .iter()
        .zip(sim.effect_seconds())
        .zip(&seconds0)
    {
        let part = match e.kind {
            EffectKind::Fluid { .. } => 0,
            EffectKind::Quantities { .. }
            | EffectKind::Forces { .. }
            | EffectKind::Walls { .. } => 1,
            EffectKind::Coupling {
                half: CouplingHalf::Exchange,
            } => 2,
            EffectKind::Coupling {
                half: CouplingHalf::Carry,
            } => 3,
            EffectKind::Interaction { index } => {
                contacts.push((sim.interactions()[index].name(), (s - s0) / steps as f64));
                4
            }
            EffectKind::Integrate => 5,
        };
        parts[part] += s - s0;
    }
    if sim.parallel_objects() {
        parts[1] = sim.objects_wall_seconds() - wall0;
    }
    // The rest (the integrator's seconds among it, if the scene had one) is what the parts do
    // not account for.
    let total: f64 = times.iter().sum();
    parts[5] = total - parts[..5].iter().sum::<f64>();
    let n = steps as f64;
    for p in &mut parts {
        *p /= n;
    }
    times.sort_by(f64::total_cmp);
    let median_step = if times.len() % 2 == 1 {
        times[times.len() / 2]
    } else {
        0.5 * (times[times.len() / 2 - 1] + times[times.len() / 2])
    };
    let resident = match (before, resident()) {
        (Some(b), Some((_, peak))) => Some(peak.saturating_sub(b)),
        _ => None,
    };
    Ok(Figures {
        cells,
        nodes: sim.particles().len(),
        lattice: sim.fluid().map_or(0, |f| f.lattice.grid().iter().product()),
        parallel_objects: sim.parallel_objects(),
        median_step,
        mean_step: total / n,
        parts,
        contacts,
        resident,
        estimate: scene.memory.total(),
        setup,
        cpu_step,
    })
}

/// ESPResSo's cost model for its membrane forces: one full particle loop per object, at
/// 2.1 µs per vertex per step measured with 2 cells (the figure on this machine), so
/// `2.1 µs × vertices × cells / 2` per step.
pub fn espresso_seconds(cells: usize, vertices: usize) -> f64 {
    2.1e-6 * vertices as f64 * cells as f64 / 2.0
}

/// Runs the benchmark and returns its report.
pub fn run(
    cells: usize,
    steps: u64,
    threads: usize,
    serial_objects: bool,
) -> Result<String, RunError> {
    run_with_gap(cells, steps, threads, serial_objects, None)
}

/// [`run`] with the cells paired along x at `gap` µm ([`scene_with_gap`]), 0 < gap <
/// [`MAX_GAP`].
pub fn run_with_gap(
    cells: usize,
    steps: u64,
    threads: usize,
    serial_objects: bool,
    gap: Option<f64>,
) -> Result<String, RunError> {
    run_with_contact(cells, steps, threads, serial_objects, gap, &[SOFT_SPHERE])
}

/// [`run_with_gap`] with the interactions `contact` (names of [`CONTACTS`], each once)
/// between the cells; the report splits the contact by interaction.
pub fn run_with_contact(
    cells: usize,
    steps: u64,
    threads: usize,
    serial_objects: bool,
    gap: Option<f64>,
    contact: &[&str],
) -> Result<String, RunError> {
    for (k, c) in contact.iter().enumerate() {
        if !CONTACTS.contains(c) || contact[..k].contains(c) {
            return Err(RunError::Usage(format!(
                "bench suspension: --contact {c:?} is not one of {} or is listed twice; hint: --contact soft_sphere,membrane_normal",
                CONTACTS.join(", ")
            )));
        }
    }
    if cells == 0 || steps == 0 || threads == 0 {
        return Err(RunError::Usage(
            "bench suspension: --cells, --steps and --threads must be ≥ 1".into(),
        ));
    }
    if let Some(g) = gap
        && !(g > 0.0 && g < MAX_GAP)
    {
        return Err(RunError::Usage(format!(
            "bench suspension: --gap {g} is not in (0, {MAX_GAP:.2}) µm; hint: below the contact's cutoff of 0.5 µm the paired cells touch"
        )));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| {
            RunError::Bench(format!(
                "bench suspension: a pool of {threads} threads: {e}"
            ))
        })?;
    let f = pool.install(|| measure_with_contact(cells, steps, serial_objects, gap, contact))?;
    let ms = |s: f64| s * 1e3;
    let mut r = String::new();
    let [nx, ny, nz] = layout(cells);
    writeln!(
        r,
        "suspension: {} cells ({nx} × {ny} × {nz}) of {} nodes, {} membrane nodes, {} lattice nodes \
         ({} × {} × {}), volume fraction {:.1} %, {threads} thread(s), membranes {}; set-up {:.2} s",
        f.cells,
        f.nodes / f.cells,
        f.nodes,
        f.lattice,
        nx * SPACING,
        ny * SPACING,
        nz * SPACING,
        100.0 * 4.0 / 3.0 * std::f64::consts::PI * RADIUS.powi(3) / (SPACING.pow(3) as f64),
        if f.parallel_objects {
            "parallel over objects"
        } else {
            "one object after another"
        },
        f.setup
    )
    .ok();
    if let Some(g) = gap {
        writeln!(
            r,
            "cells paired along x with {g} µm between the spheres of a pair ({} pairs)",
            cells / nx * (nx / 2)
        )
        .ok();
    }
    writeln!(
        r,
        "{steps} steps after {WARMUP}: median {:.2} ms per step (mean {:.2}); per cell {:.1} µs; per membrane node {:.0} ns",
        ms(f.median_step),
        ms(f.mean_step),
        1e6 * f.mean_step / f.cells as f64,
        1e9 * f.mean_step / f.nodes as f64
    )
    .ok();
    if let Some(cpu) = f.cpu_step {
        writeln!(
            r,
            "CPU time (all threads, 10 ms ticks): {:.2} ms per step; a busy host shows as wall ≫ CPU / threads",
            ms(cpu)
        )
        .ok();
    }
    for (name, s) in PARTS.iter().zip(f.parts) {
        // per node of what the part works on: the lattice's for the LB, else the membranes'
        let (per, of) = if *name == "LB" {
            (f.lattice, "lattice")
        } else {
            (f.nodes, "membrane")
        };
        writeln!(
            r,
            "  {name:<10} {:>9.2} ms per step  {:>5.1} %  {:>8.1} µs per cell  {:>6.1} ns per {of} node",
            ms(s),
            100.0 * s / f.mean_step,
            1e6 * s / f.cells as f64,
            1e9 * s / per.max(1) as f64
        )
        .ok();
        if *name == "contact" {
            for (c, s) in &f.contacts {
                writeln!(
                    r,
                    "    {c:<16} {:>9.3} ms per step  {:>5.1} %  {:>8.2} µs per cell",
                    ms(*s),
                    100.0 * s / f.mean_step,
                    1e6 * s / f.cells as f64
                )
                .ok();
            }
        }
    }
    let per_cell = |b: u64| b as f64 / f.cells as f64 / (1 << 20) as f64;
    match f.resident {
        Some(b) => writeln!(
            r,
            "memory: peak resident {:.1} MiB = {:.2} MiB per cell (estimate {:.1} MiB = {:.2} MiB per cell)",
            b as f64 / (1 << 20) as f64,
            per_cell(b),
            f.estimate as f64 / (1 << 20) as f64,
            per_cell(f.estimate)
        ),
        None => writeln!(
            r,
            "memory: estimate {:.1} MiB = {:.2} MiB per cell (no /proc/self/status)",
            f.estimate as f64 / (1 << 20) as f64,
            per_cell(f.estimate)
        ),
    }
    .ok();
    let esp = espresso_seconds(f.cells, f.nodes);
    writeln!(
        r,
        "ESPResSo's membrane forces by its model (2.1 µs × vertices × cells / 2): {:.1} ms per step, \
         {:.0}× our membrane forces, {:.1}× our whole step",
        ms(esp),
        esp / f.parts[1],
        esp / f.mean_step
    )
    .ok();
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_hold_every_cell_in_the_most_compact_box() {
        assert_eq!(layout(1), [1, 1, 1]);
        assert_eq!(layout(10), [5, 2, 1]);
        assert_eq!(layout(100), [5, 5, 4]);
        assert_eq!(layout(1000), [10, 10, 10]);
        assert_eq!(layout(7), [7, 1, 1]);
        for n in 1..200 {
            let [a, b, c] = layout(n);
            assert_eq!(a * b * c, n);
            assert!(a >= b && b >= c, "{n}: {a} {b} {c}");
        }
    }

    #[test]
    fn a_gap_pairs_the_columns_into_touching_cells() {
        // Five columns: 0–1 and 2–3 paired, 4 alone; centres of a pair 2 R + gap apart.
        let g = Some(0.2);
        let x: Vec<f64> = (0..5)
            .map(|i| (i as f64 + 0.5) * SPACING as f64 + pair_shift(i, 5, g))
            .collect();
        for (a, b) in [(0, 1), (2, 3)] {
            assert!((x[b] - x[a] - (2.0 * RADIUS + 0.2)).abs() < 1e-12, "{x:?}");
        }
        assert_eq!(pair_shift(4, 5, g), 0.0);
        assert_eq!(pair_shift(1, 5, None), 0.0);
        // The meshes' nodes of a pair come within the bench's 0.5 µm cutoff at that gap.
        let (points, _) = oif_core::shapes::icosphere(3);
        let close = |d: f64| {
            let mut n = 0;
            for p in &points {
                for q in &points {
                    let d = (q - p) * RADIUS + oif_core::Vec3::new(d, 0.0, 0.0);
                    if d.norm() < 0.5 {
                        n += 1;
                    }
                }
            }
            n
        };
        assert!(close(2.0 * RADIUS + 0.2) > 0);
        assert_eq!(close(SPACING as f64), 0);
        assert!(scene_with_gap(10, 1, g).contains(&format!("translate: ({}, ", x[1])));
    }

    #[test]
    fn the_espresso_model_grows_with_cells_times_vertices() {
        // Two cells of 642 nodes: 2.1 µs per vertex.
        assert!((espresso_seconds(2, 1284) - 2.1e-6 * 1284.0).abs() < 1e-15);
        // Ten times the cells: a hundred times the cost.
        let r = espresso_seconds(20, 12840) / espresso_seconds(2, 1284);
        assert!((r - 100.0).abs() < 1e-9);
    }
}
