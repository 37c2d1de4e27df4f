//! Checkpoints: a run's state written to disk so that `oif resume` continues it with the same
//! bits as a run that was never stopped.
//!
//! A run folder `DIR` (the run's `--out`) holds the checkpoint in `DIR/checkpoint/`:
//!
//! - `scene.ron`: the exact RON text the run was built from;
//! - `run.json` ([`RunInfo`]): what else rebuilding the scene needs (its name, the file name
//!   messages use, the folder its relative paths resolve against, the `@meshes/` folder) and
//!   the command line's overrides (the step cap after `--steps`, the checkpoint interval);
//! - `state.bin`: the state, in the binary format below.
//!
//! The state is the simulation's one [`Snapshot`] (particle positions, velocities and forces,
//! the held forces of multi-rate stepping, the integrator's [`IntegratorState`](oif_integrators::IntegratorState), the fluid's
//! [`FluidSnapshot`], step and time) plus what the outputs have accumulated that the state
//! cannot give back: the `series.csv` and `cells.csv` texts, the files of the `.pvd`
//! collections and the outline recorder's frames. Everything else (meshes, rest shapes, masses, the plan) is
//! rebuilt from the scene; the scene's sizes (objects, their names and node counts, the
//! integrator, the fluid's grid and precision) are stored too and checked against the rebuilt
//! scene, so that a checkpoint of another scene is a typed error, not a wrong run.
//!
//! ## `state.bin`
//! All numbers little-endian; `f64` as their IEEE bits, so a resumed run starts from the same
//! bits. A 32-byte header: the magic `OIFCKPT\0` (8 bytes), the format version
//! ([`VERSION`], `u32`), 4 reserved bytes (zero), the payload's length (`u64`) and its
//! checksum (`u64`, [`checksum`]); then the payload: the scene's sizes, the state, the
//! outputs' state, each list prefixed by its length as `u64`, each string as its UTF-8 length
//! and bytes, each optional part by a `u8` (0 absent, 1 present). A file of a version this
//! build does not read ([`READS`]) is refused naming the found and expected versions; a short file, a wrong length or a wrong
//! checksum is refused before anything is restored.
//!
//! ## Writing
//! `state.bin` is written to `state.bin.tmp`, flushed to the disk (`fsync`), renamed over the
//! previous one and the folder flushed, so that the previous checkpoint stays whole until the
//! new one is: a `kill -9` at any moment leaves the last complete checkpoint.

use crate::build::LoadOptions;
pub use crate::checkpoint_error::{CheckpointError, FOLDER, MAGIC, RUN_FILE};
use crate::fluid::SavedFluid;
use crate::loaded::Scene;
use crate::outlines::Frame;
use crate::output::Collection;
use crate::run_error::RunError;
use crate::scene::SceneSource;
use crate::simulation::{Simulation, Snapshot};
use oif_core::Vec3;
use oif_core::fluid::{FluidSnapshot, Populations};
use oif_integrators::IntegratorState;
use serde::{Deserialize, Serialize};
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The format version this build writes. Version 2 added the held forces of multi-rate
/// stepping after the forces; version 3 the `cells.csv` text of the `table` layout after the
/// outline frames.
pub const VERSION: u32 = 3;
/// The format versions this build reads: version 1 is version 2 without the held forces
/// (written before multi-rate stepping existed, by scenes that held none); version 2 is
/// version 3 without `cells.csv` (written before the `table` layout existed: every run had the
/// `columns` layout).
pub const READS: [u32; 3] = [1, 2, 3];
/// The state file in the checkpoint folder.
pub const STATE_FILE: &str = "state.bin";
/// The scene text in the checkpoint folder.
pub const SCENE_FILE: &str = "scene.ron";

const HEADER: usize = 32;

/// `run.json`: what rebuilding the scene needs besides its text, and the run's overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunInfo {
    /// Always `oif-checkpoint`.
    pub format: String,
    /// [`VERSION`] of the `state.bin` beside it.
    pub version: u32,
    /// The scene's name (outputs, messages).
    pub name: String,
    /// What messages call the scene file (a path or `builtin:NAME`).
    pub file: String,
    /// The folder the scene's relative paths resolve against (absolute).
    pub dir: PathBuf,
    /// The folder `@meshes/` resolves against (absolute); empty for the built-in meshes.
    pub mesh_dir: PathBuf,
    /// The run's step cap: the scene's own, or lower after `--steps`.
    pub max_steps: u64,
    /// Steps between two checkpoints (`--checkpoint-every`); none when only an interruption
    /// wrote the checkpoint.
    pub checkpoint_every: Option<u64>,
    /// The scene's text as the run was built from it, to refuse a `scene.ron` edited before a
    /// resume ([`CheckpointError::SceneEdited`]); absent in checkpoints written before it was
    /// kept.
    #[serde(default)]
    pub scene: Option<String>,
}

/// What the outputs had recorded at a checkpoint, read back: the parts of the output files
/// that the state alone cannot give back.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OutputState {
    /// The `series.csv` text (header and rows so far), if the run writes one.
    pub series: Option<String>,
    /// The step of the last series row.
    pub last_row: Option<u64>,
    /// The VTK files so far, per object and for the fluid: (time, file name).
    pub vtk: Option<(Vec<Collection>, Collection)>,
    /// The outline recorder's progress: `at` times taken and frames.
    pub outlines: Option<(usize, Vec<Frame>)>,
    /// The `cells.csv` text (header and rows so far) of the `table` layout.
    pub cells: Option<String>,
}

/// What the outputs have recorded, borrowed from a running run for writing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Outputs<'a> {
    /// The `series.csv` text so far.
    pub series: Option<&'a str>,
    /// The step of the last series row.
    pub last_row: Option<u64>,
    /// The VTK files so far ([`crate::output::VtkWriter::written`]).
    pub vtk: Option<(&'a [Collection], &'a Collection)>,
    /// The outline recorder's progress ([`crate::outlines::Outlines::progress`]).
    pub outlines: Option<(usize, &'a [Frame])>,
    /// The `cells.csv` text so far (the `table` layout).
    pub cells: Option<&'a str>,
}

/// A checkpoint read from `state.bin`.
#[derive(Debug)]
pub struct Checkpoint {
    /// The simulation's state.
    pub snapshot: Snapshot,
    /// The outputs' state.
    pub outputs: OutputState,
    sizes: Sizes,
}

/// The scene's sizes a checkpoint must fit.
#[derive(Debug, Clone, PartialEq)]
struct Sizes {
    objects: Vec<(String, u64)>,
    integrator: String,
    /// Grid and precision of the fluid.
    fluid: Option<([u64; 3], String)>,
}

impl Sizes {
    fn of(sim: &Simulation) -> Self {
        Sizes {
            objects: sim
                .objects()
                .iter()
                .map(|o| (o.name.clone(), o.range.len() as u64))
                .collect(),
            integrator: sim.integrator().name().to_owned(),
            fluid: sim.fluid().map(|f| {
                (
                    f.lattice.grid().map(|n| n as u64),
                    f.lattice.precision().to_string(),
                )
            }),
        }
    }
}

/// A 64-bit hash of `bytes`, taken 8 bytes at a time (an FNV-1a-style multiply with a shift
/// mix after each word; the tail byte by byte, then the length). Each step is a bijection of
/// the running hash, so a change confined to one 8-byte word is always detected.
pub fn checksum(bytes: &[u8]) -> u64 {
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut words = bytes.chunks_exact(8);
    for w in &mut words {
        let w = u64::from_le_bytes([w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]]);
        h = (h ^ w).wrapping_mul(PRIME);
        h ^= h >> 29;
    }
    for &b in words.remainder() {
        h = (h ^ u64::from(b)).wrapping_mul(PRIME);
    }
    (h ^ bytes.len() as u64).wrapping_mul(PRIME)
}

/// The little-endian encoder of the payload.
#[derive(Default)]
struct Enc(Vec<u8>);

impl Enc {
    fn u8(&mut self, x: u8) {
        self.0.push(x);
    }
    fn u32(&mut self, x: u32) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn u64(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn f64(&mut self, x: f64) {
        self.u64(x.to_bits());
    }
    fn len(&mut self, n: usize) {
        self.u64(n as u64);
    }
    fn str(&mut self, s: &str) {
        self.len(s.len());
        self.0.extend_from_slice(s.as_bytes());
    }
    fn vec3s(&mut self, v: &[Vec3]) {
        for x in v {
            self.f64(x.x);
            self.f64(x.y);
            self.f64(x.z);
        }
    }
    fn arr3s(&mut self, v: &[[f64; 3]]) {
        self.len(v.len());
        for x in v {
            x.iter().for_each(|&c| self.f64(c));
        }
    }
    fn files(&mut self, v: &[(f64, String)]) {
        self.len(v.len());
        for (t, f) in v {
            self.f64(*t);
            self.str(f);
        }
    }
}

/// The decoder of a payload, each read bounded by what is left.
struct Dec<'a> {
    bytes: &'a [u8],
    at: usize,
    path: &'a Path,
}

impl<'a> Dec<'a> {
    fn damaged(&self, what: String) -> CheckpointError {
        CheckpointError::Damaged {
            path: self.path.to_owned(),
            what,
        }
    }
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], CheckpointError> {
        let left = self.bytes.len() - self.at;
        if n > left {
            return Err(self.damaged(format!(
                "{what}: needs {n} more bytes at offset {}, {left} left",
                HEADER + self.at
            )));
        }
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn u8(&mut self, what: &str) -> Result<u8, CheckpointError> {
        Ok(self.take(1, what)?[0])
    }
    fn flag(&mut self, what: &str) -> Result<bool, CheckpointError> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(self.damaged(format!("{what}: flag byte {b}, expected 0 or 1"))),
        }
    }
    fn u32(&mut self, what: &str) -> Result<u32, CheckpointError> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn u64(&mut self, what: &str) -> Result<u64, CheckpointError> {
        let b = self.take(8, what)?;
        Ok(u64::from_le_bytes([
            b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7],
        ]))
    }
    fn f64(&mut self, what: &str) -> Result<f64, CheckpointError> {
        Ok(f64::from_bits(self.u64(what)?))
    }
    /// A list length whose `item` bytes each must still be there (bounds the allocation).
    fn len(&mut self, item: usize, what: &str) -> Result<usize, CheckpointError> {
        let n = self.u64(what)?;
        let left = (self.bytes.len() - self.at) as u64;
        if n.saturating_mul(item.max(1) as u64) > left {
            return Err(self.damaged(format!(
                "{what}: {n} entries of {item} bytes, {left} bytes left"
            )));
        }
        Ok(n as usize)
    }
    fn str(&mut self, what: &str) -> Result<String, CheckpointError> {
        let n = self.len(1, what)?;
        let b = self.take(n, what)?;
        String::from_utf8(b.to_vec()).map_err(|e| self.damaged(format!("{what}: {e}")))
    }
    fn vec3s(&mut self, n: usize, what: &str) -> Result<Vec<Vec3>, CheckpointError> {
        (0..n)
            .map(|_| Ok(Vec3::new(self.f64(what)?, self.f64(what)?, self.f64(what)?)))
            .collect()
    }
    fn arr3s(&mut self, what: &str) -> Result<Vec<[f64; 3]>, CheckpointError> {
        let n = self.len(24, what)?;
        (0..n)
            .map(|_| Ok([self.f64(what)?, self.f64(what)?, self.f64(what)?]))
            .collect()
    }
    fn files(&mut self, what: &str) -> Result<Collection, CheckpointError> {
        let n = self.len(16, what)?;
        (0..n)
            .map(|_| Ok((self.f64(what)?, self.str(what)?)))
            .collect()
    }
}

/// The `state.bin` bytes of `sim`'s current state and the outputs' `outputs`.
pub fn encode(sim: &Simulation, outputs: Outputs<'_>) -> Vec<u8> {
    let snap = sim.snapshot();
    let mut e = Enc::default();
    let sizes = Sizes::of(sim);
    e.len(sizes.objects.len());
    for (name, nodes) in &sizes.objects {
        e.str(name);
        e.u64(*nodes);
    }
    e.str(&sizes.integrator);
    e.u8(u8::from(sizes.fluid.is_some()));
    if let Some((grid, precision)) = &sizes.fluid {
        grid.iter().for_each(|&n| e.u64(n));
        e.str(precision);
    }
    e.u64(snap.step);
    e.f64(snap.time);
    e.u64(snap.lb_steps);
    e.len(snap.positions.len());
    e.vec3s(&snap.positions);
    e.vec3s(&snap.velocities);
    e.vec3s(&snap.forces);
    e.len(snap.held.len());
    e.vec3s(&snap.held);
    let words = snap.integrator.words();
    e.len(words.len());
    words.iter().for_each(|&w| e.u64(w));
    let fluid = snap.fluid.snapshot();
    e.u8(u8::from(fluid.is_some()));
    if let Some(f) = fluid {
        e.u64(f.steps);
        match &f.populations {
            Populations::F64(p) => {
                e.u8(0);
                e.len(p.len());
                p.iter().for_each(|&x| e.f64(x));
            }
            Populations::F32(p) => {
                e.u8(1);
                e.len(p.len());
                p.iter().for_each(|&x| e.u32(x.to_bits()));
            }
        }
        e.arr3s(&f.pending_forces);
        e.len(f.pending_nodes.len());
        f.pending_nodes.iter().for_each(|&n| e.u32(n));
        e.arr3s(&f.last_forces);
        e.len(f.last_nodes.len());
        f.last_nodes.iter().for_each(|&n| e.u32(n));
        e.arr3s(&f.boundary_momentum);
        f.body_force_density.iter().for_each(|&x| e.f64(x));
    }
    e.u8(u8::from(outputs.series.is_some()));
    if let Some(s) = outputs.series {
        e.str(s);
    }
    e.u8(u8::from(outputs.last_row.is_some()));
    if let Some(r) = outputs.last_row {
        e.u64(r);
    }
    e.u8(u8::from(outputs.vtk.is_some()));
    if let Some((objects, fluid)) = outputs.vtk {
        e.len(objects.len());
        objects.iter().for_each(|o| e.files(o));
        e.files(fluid);
    }
    e.u8(u8::from(outputs.outlines.is_some()));
    if let Some((next, frames)) = outputs.outlines {
        e.len(next);
        e.len(frames.len());
        for f in frames {
            e.u64(f.step);
            e.f64(f.time);
            e.len(f.segments.len());
            for segs in &f.segments {
                e.len(segs.len());
                for [(a, b), (c, d)] in segs {
                    [*a, *b, *c, *d].iter().for_each(|&x| e.f64(x));
                }
            }
        }
    }
    e.u8(u8::from(outputs.cells.is_some()));
    if let Some(c) = outputs.cells {
        e.str(c);
    }
    let payload = e.0;
    let mut file = Vec::with_capacity(HEADER + payload.len());
    file.extend_from_slice(MAGIC);
    file.extend_from_slice(&VERSION.to_le_bytes());
    file.extend_from_slice(&0u32.to_le_bytes());
    file.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    file.extend_from_slice(&checksum(&payload).to_le_bytes());
    file.extend_from_slice(&payload);
    file
}

/// Reads the `state.bin` bytes `bytes` of file `path`: the magic, the version, the length and
/// the checksum are checked before the payload is decoded.
pub fn decode(path: &Path, bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(CheckpointError::NotACheckpoint {
            path: path.to_owned(),
        });
    }
    let damaged = |what: String| CheckpointError::Damaged {
        path: path.to_owned(),
        what,
    };
    if bytes.len() < HEADER {
        return Err(damaged(format!(
            "{} bytes, shorter than the {HEADER}-byte header",
            bytes.len()
        )));
    }
    let word = |at: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[at..at + 8]);
        u64::from_le_bytes(b)
    };
    let found = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if !READS.contains(&found) {
        return Err(CheckpointError::Version {
            path: path.to_owned(),
            found,
            expected: VERSION,
        });
    }
    let (len, stored) = (word(16), word(24));
    let payload = &bytes[HEADER..];
    if payload.len() as u64 != len {
        return Err(damaged(format!(
            "the header announces a {len}-byte payload, the file holds {}",
            payload.len()
        )));
    }
    let computed = checksum(payload);
    if computed != stored {
        return Err(CheckpointError::Checksum {
            path: path.to_owned(),
            stored,
            computed,
        });
    }
    let mut d = Dec {
        bytes: payload,
        at: 0,
        path,
    };
    let n_objects = d.len(16, "objects")?;
    let objects = (0..n_objects)
        .map(|_| Ok((d.str("object name")?, d.u64("object nodes")?)))
        .collect::<Result<Vec<_>, CheckpointError>>()?;
    let integrator = d.str("integrator")?;
    let fluid = if d.flag("fluid")? {
        let grid = [d.u64("grid")?, d.u64("grid")?, d.u64("grid")?];
        Some((grid, d.str("precision")?))
    } else {
        None
    };
    let sizes = Sizes {
        objects,
        integrator,
        fluid,
    };
    let mut snapshot = Snapshot {
        step: d.u64("step")?,
        time: d.f64("time")?,
        lb_steps: d.u64("LB steps")?,
        ..Snapshot::default()
    };
    let n = d.len(72, "particles")?;
    snapshot.positions = d.vec3s(n, "positions")?;
    snapshot.velocities = d.vec3s(n, "velocities")?;
    snapshot.forces = d.vec3s(n, "forces")?;
    if found >= 2 {
        let held = d.len(24, "held forces")?;
        snapshot.held = d.vec3s(held, "held forces")?;
    }
    let n_words = d.len(8, "integrator state")?;
    let words = (0..n_words)
        .map(|_| d.u64("integrator state"))
        .collect::<Result<Vec<_>, _>>()?;
    snapshot.integrator = IntegratorState::default();
    snapshot.integrator.set_words(&words);
    if d.flag("fluid state")? {
        let steps = d.u64("fluid steps")?;
        let populations = match d.u8("precision")? {
            0 => {
                let n = d.len(8, "populations")?;
                Populations::F64(
                    (0..n)
                        .map(|_| d.f64("populations"))
                        .collect::<Result<_, _>>()?,
                )
            }
            1 => {
                let n = d.len(4, "populations")?;
                Populations::F32(
                    (0..n)
                        .map(|_| d.u32("populations").map(f32::from_bits))
                        .collect::<Result<_, _>>()?,
                )
            }
            p => return Err(d.damaged(format!("population precision code {p}, expected 0 or 1"))),
        };
        let pending_forces = d.arr3s("pending forces")?;
        let n = d.len(4, "pending nodes")?;
        let pending_nodes = (0..n)
            .map(|_| d.u32("pending nodes"))
            .collect::<Result<_, _>>()?;
        let last_forces = d.arr3s("last forces")?;
        let n = d.len(4, "last nodes")?;
        let last_nodes = (0..n)
            .map(|_| d.u32("last nodes"))
            .collect::<Result<_, _>>()?;
        let boundary_momentum = d.arr3s("boundary momentum")?;
        let body_force_density = [
            d.f64("body force")?,
            d.f64("body force")?,
            d.f64("body force")?,
        ];
        snapshot.fluid = SavedFluid::from_snapshot(FluidSnapshot {
            steps,
            populations,
            pending_forces,
            pending_nodes,
            last_forces,
            last_nodes,
            boundary_momentum,
            body_force_density,
        });
    }
    if let Some(f) = snapshot.fluid.snapshot()
        && f.steps != snapshot.lb_steps
    {
        return Err(d.damaged(format!(
            "the fluid state is of LB step {}, the snapshot of LB step {}",
            f.steps, snapshot.lb_steps
        )));
    }
    let mut outputs = OutputState::default();
    if d.flag("series")? {
        outputs.series = Some(d.str("series")?);
    }
    if d.flag("last row")? {
        outputs.last_row = Some(d.u64("last row")?);
    }
    if d.flag("vtk")? {
        let n = d.len(8, "vtk objects")?;
        let objects = (0..n)
            .map(|_| d.files("vtk files"))
            .collect::<Result<Vec<_>, _>>()?;
        outputs.vtk = Some((objects, d.files("fluid vtk files")?));
    }
    if d.flag("outlines")? {
        let next = d.u64("outlines")? as usize;
        let n = d.len(24, "outline frames")?;
        let mut frames = Vec::with_capacity(n);
        for _ in 0..n {
            let step = d.u64("frame step")?;
            let time = d.f64("frame time")?;
            let n_obj = d.len(8, "frame objects")?;
            let mut segments = Vec::with_capacity(n_obj);
            for _ in 0..n_obj {
                let n_seg = d.len(32, "frame segments")?;
                let mut segs = Vec::with_capacity(n_seg);
                for _ in 0..n_seg {
                    let [a, b, c, e] = [d.f64("seg")?, d.f64("seg")?, d.f64("seg")?, d.f64("seg")?];
                    segs.push([(a, b), (c, e)]);
                }
                segments.push(segs);
            }
            frames.push(Frame {
                step,
                time,
                segments,
            });
        }
        outputs.outlines = Some((next, frames));
    }
    if found >= 3 && d.flag("cells")? {
        outputs.cells = Some(d.str("cells")?);
    }
    if d.at != payload.len() {
        return Err(d.damaged(format!(
            "{} bytes left after the last field",
            payload.len() - d.at
        )));
    }
    Ok(Checkpoint {
        snapshot,
        outputs,
        sizes,
    })
}

/// Reads and decodes the `state.bin` at `path`.
pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
    let bytes = std::fs::read(path).map_err(|source| CheckpointError::Read {
        path: path.to_owned(),
        source,
    })?;
    decode(path, &bytes)
}

impl Checkpoint {
    /// Puts this checkpoint's state into `sim` (built from the checkpoint's scene), after
    /// checking that it fits: the objects (names and node counts), the integrator and its
    /// state's size, the fluid's grid and precision and its snapshot. On a mismatch `sim` is
    /// left as it was. `path` names the file in errors.
    pub fn restore_into(&self, sim: &mut Simulation, path: &Path) -> Result<(), CheckpointError> {
        let mismatch = |what: &str, found: String, expected: String| CheckpointError::Mismatch {
            path: path.to_owned(),
            what: what.to_owned(),
            found,
            expected,
        };
        let have = Sizes::of(sim);
        let list = |o: &[(String, u64)]| {
            o.iter()
                .map(|(n, k)| format!("`{n}` ({k} nodes)"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        if self.sizes.objects != have.objects {
            return Err(mismatch(
                "objects",
                list(&self.sizes.objects),
                list(&have.objects),
            ));
        }
        if self.sizes.integrator != have.integrator {
            return Err(mismatch(
                "integrator",
                self.sizes.integrator.clone(),
                have.integrator,
            ));
        }
        let fluid = |f: &Option<([u64; 3], String)>| match f {
            None => "no fluid".to_owned(),
            Some((g, p)) => format!("a {}×{}×{} {p} lattice", g[0], g[1], g[2]),
        };
        if self.sizes.fluid != have.fluid {
            return Err(mismatch(
                "fluid",
                fluid(&self.sizes.fluid),
                fluid(&have.fluid),
            ));
        }
        let n = sim.particles().len();
        if self.snapshot.positions.len() != n {
            return Err(mismatch(
                "particles",
                self.snapshot.positions.len().to_string(),
                n.to_string(),
            ));
        }
        let held = if sim.plan().forces_every() > 1 { n } else { 0 };
        if self.snapshot.held.len() != held {
            return Err(mismatch(
                "held forces (multi-rate stepping, `forces_every`)",
                self.snapshot.held.len().to_string(),
                held.to_string(),
            ));
        }
        let words = sim.integrator().state().words().len();
        if self.snapshot.integrator.words().len() != words {
            return Err(mismatch(
                "integrator state words",
                self.snapshot.integrator.words().len().to_string(),
                words.to_string(),
            ));
        }
        if let Some(saved) = self.snapshot.fluid.snapshot() {
            let Some(f) = sim.fluid_mut() else {
                unreachable!("the sizes say both have a fluid")
            };
            // NOTE: restoring into the lattice checks every size and changes nothing when one
            // does not fit; `Simulation::restore` below then puts the same state back as part
            // of the whole snapshot.
            f.lattice
                .restore_state(saved)
                .map_err(|e| mismatch("fluid state", e.what, "this scene's lattice".into()))?;
        } else if sim.fluid().is_some() {
            return Err(mismatch("fluid state", "none".into(), "a lattice".into()));
        }
        sim.restore(&self.snapshot);
        Ok(())
    }
}

/// Writes `bytes` to `path` durably: a temporary file beside it, flushed to the disk, renamed
/// over `path`, then the folder flushed. The previous file stays whole until the rename.
pub fn write_durable(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    let err = |source| RunError::Write {
        path: path.to_owned(),
        source,
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(err)?;
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    // NOTE: a temporary file that could not be written whole (a full disk) is removed; the
    // previous checkpoint stays
    std::fs::File::create(&tmp)
        .and_then(|mut f| {
            f.write_all(bytes)?;
            f.sync_all()
        })
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            err(e)
        })?;
    // The rename is durable once the folder's entry is.
    std::fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(err)
}

/// Writes a run's checkpoints into `OUT/checkpoint/`.
#[derive(Debug)]
pub struct Checkpointer {
    out: PathBuf,
    info: RunInfo,
    text: String,
    /// Whether `scene.ron` and `run.json` are written.
    described: bool,
}

impl Checkpointer {
    /// Checkpoints of the run of `src` (loaded with `opts`) into the run folder `out`, every
    /// `every` steps (and on interruption and at the end); `max_steps` is the run's step cap.
    pub fn new(
        out: &Path,
        src: &SceneSource,
        opts: &LoadOptions,
        max_steps: u64,
        every: Option<u64>,
    ) -> Self {
        let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_owned());
        Self {
            out: out.to_owned(),
            info: RunInfo {
                format: "oif-checkpoint".into(),
                version: VERSION,
                name: src.name.clone(),
                file: src.file.clone(),
                dir: abs(&src.dir),
                // NOTE: a run without a mesh folder read the built-in meshes: the empty path
                // says so, and the resumed run reads them too.
                mesh_dir: opts.mesh_dir.dir.as_deref().map(abs).unwrap_or_default(),
                max_steps,
                checkpoint_every: every,
                scene: Some(src.text.clone()),
            },
            text: src.text.clone(),
            described: false,
        }
    }

    /// The run folder.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// The checkpoint folder.
    pub fn folder(&self) -> PathBuf {
        self.out.join(FOLDER)
    }

    /// Whether the run writes checkpoints every so many steps (not only when interrupted).
    pub fn periodic(&self) -> bool {
        self.info.checkpoint_every.is_some()
    }

    /// Steps between two periodic checkpoints, if the run writes them.
    pub fn every(&self) -> Option<u64> {
        self.info.checkpoint_every
    }

    /// Whether a periodic checkpoint is due after `step`.
    pub fn due(&self, step: u64) -> bool {
        self.info
            .checkpoint_every
            .is_some_and(|k| step.is_multiple_of(k))
    }

    /// For a fresh run: removes a previous run's `state.bin`, which would not belong to the
    /// scene this run writes.
    pub fn clear(&self) -> Result<(), RunError> {
        let path = self.folder().join(STATE_FILE);
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                Err(RunError::Write { path, source: e })
            }
            _ => Ok(()),
        }
    }

    /// The `run.json` text of this run.
    fn info_json(&self) -> String {
        serde_json::to_string_pretty(&self.info).unwrap_or_default()
    }

    /// Writes the checkpoint of `sim` and `outputs` (with `scene.ron` and `run.json` the
    /// first time).
    pub fn write(&mut self, sim: &Simulation, outputs: Outputs<'_>) -> Result<(), RunError> {
        let dir = self.folder();
        if !self.described {
            write_durable(&dir.join(SCENE_FILE), self.text.as_bytes())?;
            write_durable(&dir.join(RUN_FILE), self.info_json().as_bytes())?;
            self.described = true;
        }
        write_durable(&dir.join(STATE_FILE), &encode(sim, outputs))
    }
}

/// A run rebuilt from its checkpoint, ready for [`crate::runner::run_with`].
#[derive(Debug)]
pub struct Resumed {
    /// The scene, its simulation at the checkpoint's step.
    pub scene: Scene,
    /// The run folder (outputs continue there).
    pub out: PathBuf,
    /// Writes the run's next checkpoints.
    pub checkpointer: Checkpointer,
    /// The outputs' state at the checkpoint.
    pub outputs: OutputState,
}

/// The checkpoint folder and run folder of `dir`: a run folder holding `checkpoint/`, or the
/// checkpoint folder itself.
fn locate(dir: &Path) -> Result<(PathBuf, PathBuf), CheckpointError> {
    if dir.join(FOLDER).join(RUN_FILE).is_file() {
        return Ok((dir.join(FOLDER), dir.to_owned()));
    }
    if dir.join(RUN_FILE).is_file() {
        let out = dir
            .parent()
            .map_or_else(|| PathBuf::from("."), Path::to_owned);
        return Ok((dir.to_owned(), out));
    }
    Err(CheckpointError::Missing {
        dir: dir.to_owned(),
    })
}

/// Rebuilds the run whose checkpoint is in `dir` (its run folder or its checkpoint folder):
/// the scene from `scene.ron` and `run.json`, then the state of `state.bin`. With
/// `steps = Some(m)` the run goes on for at most `m` more steps, otherwise to the step cap
/// it had; never past the scene's own stop rule. The VTK files that the stopped run wrote
/// after its checkpoint are removed (the resumed run writes them again).
/// `max_memory` bounds the rebuilt scene as `--max-memory` bounds a new run.
pub fn resume(
    dir: &Path,
    steps: Option<u64>,
    max_memory: crate::memory::Limit,
) -> Result<Resumed, RunError> {
    resume_with(dir, steps, max_memory, &[])
}

/// The file of the run folder that lists the changes resumes made (`oif resume --set`).
pub const CHANGES_FILE: &str = "changes.csv";

/// Why the field at `path` cannot change in a running state, or `None` when a resume can
/// apply it whole. A resume rebuilds everything from the changed scene and restores the
/// positions, velocities, forces, held forces, integrator state and populations: a field that
/// only describes those at the start (meshes, placements, seeding, the fluid's initial state)
/// would be silently overridden, and one that sizes or sets up the state (the lattice, the
/// boundaries, the time step, `forces_every`) does not fit it.
pub fn fixed_field(path: &crate::overrides::FieldPath) -> Option<&'static str> {
    use crate::overrides::Segment;
    let field = |i: usize| match path.0.get(i) {
        Some(Segment::Field(f)) => Some(f.as_str()),
        _ => None,
    };
    const SHAPE: &str = "an object's mesh, name, placement and deformation are its initial state, which the checkpoint's positions replace, and its rest shape, which its state was integrated against";
    const LATTICE: &str = "the lattice's grid, spacing, tau, density, precision and initial state are set up once, and the checkpoint's populations belong to them";
    match field(0) {
        Some(
            "stop" | "record" | "checks" | "interactions" | "coupling" | "integrator" | "loads"
            | "protocol" | "description",
        ) => None,
        Some("fluid") => match field(1) {
            Some("body_force_density" | "kinematic_viscosity" | "collision") => None,
            _ => Some(LATTICE),
        },
        Some("objects" | "templates") => match (path.0.get(1), field(2)) {
            (Some(_), Some("moduli" | "walls" | "mass" | "max_step_move")) => None,
            (Some(_), Some(_)) => Some(SHAPE),
            _ => Some(
                "the objects and templates are the state's objects: their number, names and meshes must stay",
            ),
        },
        Some("seeding" | "placements") => Some(
            "the seeded or placed cells' number, places and orientations are the initial state, which the checkpoint's positions replace",
        ),
        Some("boundaries") => {
            Some("the boundaries make the lattice's solid nodes and links, set up once")
        }
        Some("dt") => Some(
            "the time step sets the time of every step so far (t = steps × dt) and the LB rate",
        ),
        Some("forces_every") => {
            Some("the held forces of multi-rate stepping are part of the state on its schedule")
        }
        Some("units") => Some("the units convert every number of the scene and the state"),
        Some("name") => Some("the name is the run's"),
        _ => Some("not a field a resume knows to apply to a running state"),
    }
}

/// [`resume`] with `changes` (`oif resume --set`) applied to the checkpoint's scene: each must
/// be a field a running state can take ([`fixed_field`]), the changed scene must fit the
/// checkpoint (objects, integrator, fluid, held forces) and keep the columns of `series.csv`;
/// then the scene is rebuilt from the changed text and the state restored into it, so the change
/// applies whole from the resumed step on. The changed text replaces the checkpoint's
/// `scene.ron` (a later resume continues with it), and [`CHANGES_FILE`] in the run folder gets
/// a row `step,time,set` per change.
pub fn resume_with(
    dir: &Path,
    steps: Option<u64>,
    max_memory: crate::memory::Limit,
    changes: &[crate::overrides::Override],
) -> Result<Resumed, RunError> {
    for c in changes {
        if let Some(reason) = fixed_field(&c.path) {
            return Err(CheckpointError::FixedField {
                arg: c.to_string(),
                path: c.path.to_string(),
                reason,
            }
            .into());
        }
    }
    let (folder, out) = locate(dir)?;
    let read_text = |name: &str| {
        let path = folder.join(name);
        std::fs::read_to_string(&path).map_err(|source| CheckpointError::Read { path, source })
    };
    let run_path = folder.join(RUN_FILE);
    let info: RunInfo =
        serde_json::from_str(&read_text(RUN_FILE)?).map_err(|e| CheckpointError::RunInfo {
            path: run_path.clone(),
            message: e.to_string(),
        })?;
    if !READS.contains(&info.version) {
        return Err(CheckpointError::Version {
            path: run_path,
            found: info.version,
            expected: VERSION,
        }
        .into());
    }
    let state_path = folder.join(STATE_FILE);
    if !state_path.is_file() {
        return Err(CheckpointError::Missing {
            dir: dir.to_owned(),
        }
        .into());
    }
    let text = read_text(SCENE_FILE)?;
    let original = text.clone();
    if let Some((line, was, now)) = info
        .scene
        .as_deref()
        .and_then(|was| crate::checkpoint_error::first_difference(was, &text))
    {
        return Err(CheckpointError::SceneEdited {
            path: folder.join(SCENE_FILE),
            line,
            was,
            now,
        }
        .into());
    }
    let src = SceneSource {
        name: info.name.clone(),
        file: info.file.clone(),
        text,
        dir: info.dir.clone(),
    }
    .with_overrides(changes)?;
    // NOTE: against the checkpoint's own scene.ron, which older checkpoints (without the text
    // in run.json) have too
    let changed = src.text != original;
    let opts = LoadOptions {
        mesh_dir: if info.mesh_dir.as_os_str().is_empty() {
            crate::meshes::MeshDir::built_in()
        } else {
            info.mesh_dir.clone().into()
        },
        max_memory,
    };
    let mut scene = crate::loaded::load(&src, &opts)?;
    let ckpt = read(&state_path)?;
    restore_changed(&ckpt, &mut scene, changes, &state_path)?;
    let table = scene.record.populations.is_some();
    if ckpt.outputs.series.is_some()
        && ckpt.outputs.cells.is_some() != table
        && !scene.sim.objects().is_empty()
    {
        let layout = |t: bool| if t { "table" } else { "columns" };
        return Err(CheckpointError::Layout {
            dir: out.clone(),
            detail: format!(
                "the run began with the `{}` layout, the scene has the `{}` layout{}",
                layout(!table),
                layout(table),
                if ckpt.outputs.cells.is_none() && info.version < 3 {
                    " (the checkpoint was written before the `table` layout existed, and `auto` now chooses it for copies of templates)"
                } else {
                    ""
                }
            ),
        }
        .into());
    }
    if let Some(text) = &ckpt.outputs.series {
        same_columns(text, &scene, changes)?;
    }
    let at = scene.sim.step_count();
    let cap = match steps {
        Some(m) => at.saturating_add(m),
        None => info.max_steps,
    };
    scene.stop.max_steps = scene.stop.max_steps.min(cap);
    let checkpointer = Checkpointer::new(
        &out,
        &src,
        &opts,
        scene.stop.max_steps,
        info.checkpoint_every,
    );
    drop_later_changes(&out.join(CHANGES_FILE), at)?;
    if changed {
        // NOTE: the checkpoint folder takes the changed scene at once, so that a resume of
        // this checkpoint continues with the change whether or not this run writes another
        write_durable(&folder.join(SCENE_FILE), src.text.as_bytes())?;
        write_durable(&folder.join(RUN_FILE), checkpointer.info_json().as_bytes())?;
        record_changes(&out.join(CHANGES_FILE), at, scene.sim.time(), changes)?;
    }
    remove_later_vtk(&out.join("vtk"), at, &ckpt.outputs);
    // A checkpoint the stopped run did not finish writing.
    let _ = std::fs::remove_file(folder.join(format!("{STATE_FILE}.tmp")));
    Ok(Resumed {
        scene,
        out,
        checkpointer,
        outputs: ckpt.outputs,
    })
}

/// Puts the state of `ckpt` (read from `path`) into `scene`, rebuilt from a scene text with
/// `changes` applied: what the state holds comes back, except what the changes set (the
/// fluid's snapshot holds the body force, which a run may change as it goes; a change of it is
/// the rebuilt scene's).
pub fn restore_changed(
    ckpt: &Checkpoint,
    scene: &mut Scene,
    changes: &[crate::overrides::Override],
    path: &Path,
) -> Result<(), CheckpointError> {
    let body_force = scene
        .sim
        .fluid()
        .map(|f| f.lattice.params().body_force_density);
    ckpt.restore_into(&mut scene.sim, path)?;
    let forced = changes.iter().any(|c| {
        matches!(&c.path.0[..], [crate::overrides::Segment::Field(a), crate::overrides::Segment::Field(b), ..] if a == "fluid" && b == "body_force_density")
    });
    if let (true, Some(f), Some(fluid)) = (forced, body_force, scene.sim.fluid_mut()) {
        fluid.lattice.set_body_force_density(f);
    }
    Ok(())
}

/// Refuses `changes` that would change the columns of `series` (a checkpoint's series text)
/// against those the rebuilt `scene` writes.
fn same_columns(
    series: &str,
    scene: &Scene,
    changes: &[crate::overrides::Override],
) -> Result<(), CheckpointError> {
    let units = crate::units::Units::new(&scene.units);
    let fresh = crate::output::Series::of_scene(scene, &units, None);
    let header = |t: &str| t.lines().next().unwrap_or("").to_owned();
    let (was, now) = (header(series), header(fresh.text()));
    if was == now {
        return Ok(());
    }
    let cols = |h: &str| h.split(',').map(str::to_owned).collect::<Vec<_>>();
    let (a, b) = (cols(&was), cols(&now));
    let i = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let none = || "none".to_owned();
    Err(CheckpointError::ColumnsChanged {
        args: changes
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join(" --set "),
        was: a.len(),
        now: b.len(),
        first_was: a.get(i).cloned().unwrap_or_else(none),
        first_now: b.get(i).cloned().unwrap_or_else(none),
    })
}

/// Appends a row `step,time,set` per change to the run folder's [`CHANGES_FILE`]
/// (its header first when it is new).
fn record_changes(
    path: &Path,
    step: u64,
    time: f64,
    changes: &[crate::overrides::Override],
) -> Result<(), RunError> {
    let lines: Vec<String> = changes.iter().map(ToString::to_string).collect();
    append_changes(path, step, time, &lines)
}

/// Appends a row `step,time,set` per line of `lines` to the changes file `path` (its header
/// first when it is new): the `--set` of a resume, the changes of a protocol.
pub fn append_changes(path: &Path, step: u64, time: f64, lines: &[String]) -> Result<(), RunError> {
    let mut text = std::fs::read_to_string(path).unwrap_or_else(|_| "step,time,set\n".to_owned());
    for l in lines {
        text.push_str(&format!("{step},{time:e},{}\n", crate::names::csv_field(l)));
    }
    crate::outdir::write_atomic(path, text.as_bytes())
}

/// Drops from the changes file `path` the rows a stopped run wrote after its checkpoint of
/// step `step`: a protocol's (`protocol[..`) at `step` or later, any other after it. A
/// resumed run writes them again as it passes those steps.
fn drop_later_changes(path: &Path, step: u64) -> Result<(), RunError> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
    let mut kept = String::with_capacity(text.len());
    for (i, line) in text.lines().enumerate() {
        let later = line.split_once(',').and_then(|(s, rest)| {
            let s: u64 = s.parse().ok()?;
            let set = rest.split_once(',')?.1.trim_start_matches('"');
            Some(if set.starts_with("protocol[") {
                s >= step
            } else {
                s > step
            })
        });
        if i == 0 || later != Some(true) {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    if kept != text {
        crate::outdir::write_atomic(path, kept.as_bytes())?;
    }
    Ok(())
}

/// Removes the files `NAME_STEP.vtp` / `.vti` in `vtk` of a step at or after `step` that the
/// checkpoint's collections do not list (a stopped run wrote them after its checkpoint), and
/// the temporary files of writes it did not finish.
fn remove_later_vtk(vtk: &Path, step: u64, outputs: &OutputState) {
    let Ok(entries) = std::fs::read_dir(vtk) else {
        return;
    };
    let listed = |name: &str| {
        outputs.vtk.as_ref().is_some_and(|(objects, fluid)| {
            objects
                .iter()
                .flatten()
                .chain(fluid)
                .any(|(_, f)| f == name)
        })
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.ends_with(".tmp") {
            // A write the stopped run did not finish.
            let _ = std::fs::remove_file(entry.path());
            continue;
        }
        let Some(stem) = name
            .strip_suffix(".vtp")
            .or_else(|| name.strip_suffix(".vti"))
        else {
            continue;
        };
        let Some(at) = stem
            .rsplit_once('_')
            .and_then(|(_, n)| n.parse::<u64>().ok())
        else {
            continue;
        };
        if at >= step && !listed(&name) {
            // NOTE: a file that cannot be removed stays; the collections do not list it.
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stopped run's log after its checkpoint goes: a protocol's rows from the checkpoint's
    /// step on (the resumed run applies them again), a resume's `--set` rows after it.
    #[test]
    fn the_rows_a_stopped_run_logged_after_its_checkpoint_are_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(CHANGES_FILE);
        let rows = [
            "step,time,set",
            "0,0e0,\"protocol[0]: a ramps from (0e0, 0e0, 0e0) at t = 0e0 to (1e0, 0e0, 0e0) at t = 1e1\"",
            "8,8e0,stop=steps(40)",
            "8,8e0,\"protocol[1]: b off\"",
            "10,1e1,\"protocol[0]: a reached (1e0, 0e0, 0e0)\"",
            "12,1.2e1,record.vtk=false",
        ];
        std::fs::write(&path, rows.join("\n") + "\n").unwrap();
        drop_later_changes(&path, 8).unwrap();
        let kept = std::fs::read_to_string(&path).unwrap();
        assert_eq!(kept, [rows[0], rows[1], rows[2]].join("\n") + "\n");
        // Nothing to drop: the file stays as it is.
        drop_later_changes(&path, 8).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), kept);
    }
}
