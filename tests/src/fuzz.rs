//! A fuzz harness for the scene loader: inputs that must not crash `oif`.
//!
//! Two kinds of case, both from one seeded [`Rng`] (xorshift64*), so a seed and a case number
//! name an input exactly:
//!
//! - **structured** ([`structured`]): scenes written from the scene grammar (objects with
//!   generated or file meshes, placements, deformations, moduli, integrators, a fluid with
//!   boundaries and a coupling, stop rules, records) whose numbers are drawn from the extremes
//!   (0, negative, NaN, ±inf, 1e300, 1e-300, huge grids and levels, tiny dt), with mesh files
//!   that have bad headers, truncated rows, out-of-range or non-manifold triangles;
//! - **mutated** ([`mutated`]): the bytes of a built-in scene with a few insertions, deletions,
//!   replacements and splices of grammar tokens.
//!
//! [`run_case`] loads and builds a case in-process and, if it is accepted and small, runs a
//! few steps (outputs into a temporary folder for some of them), all inside `catch_unwind`.
//! A case passes if nothing panics: a refusal is a typed `SceneError` (the type system says
//! so) with a message; a run that blows up is a typed `Unstable`. The memory limit is a fixed
//! [`MEMORY_LIMIT`], so that no case allocates much and the outcome does not depend on the host.

use oif_scenarios::memory::Limit;
use oif_scenarios::{LoadOptions, SceneSource, load, runner, scene};
use std::fmt::Write as _;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

/// The memory limit of every case: 256 MiB.
pub const MEMORY_LIMIT: u64 = 256 << 20;

/// A case is run (not only loaded) if its estimated memory is below this and its meshes have
/// fewer nodes than [`RUN_MAX_NODES`].
pub const RUN_MAX_BYTES: u64 = 16 << 20;

/// See [`RUN_MAX_BYTES`].
pub const RUN_MAX_NODES: usize = 20_000;

/// Steps run of an accepted case.
pub const RUN_STEPS: u64 = 3;

/// xorshift64* (Vigna 2016): small, seeded, the same numbers on every platform.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from `seed` (0 is mapped to a non-zero state).
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in `0..n` (`n` ≥ 1).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// True with probability `1/n`.
    pub fn one_in(&mut self, n: usize) -> bool {
        self.below(n) == 0
    }

    /// One of `items`.
    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// A scene case: its RON text and the mesh files it names (written beside it).
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// The scene text.
    pub text: String,
    /// Files `(name, bytes)` in the scene's folder.
    pub files: Vec<(String, Vec<u8>)>,
}

/// What a case did.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Refused with a typed scene error (its message).
    Refused(String),
    /// Accepted and not run (too large to step in a fuzz budget).
    Accepted,
    /// Accepted and run for a few steps: `Ok` or the typed run error's message.
    Ran(Result<(), String>),
    /// Something panicked: the panic message.
    Panicked(String),
}

/// Counts of outcomes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Counts {
    /// Cases tried.
    pub cases: u64,
    /// Refused with a scene error.
    pub refused: u64,
    /// Accepted, not run.
    pub accepted: u64,
    /// Run to the end of their steps.
    pub ran: u64,
    /// Run and stopped by a typed run error (unstable, output).
    pub run_errors: u64,
    /// Panics (must stay 0).
    pub panics: u64,
}

impl Counts {
    /// Adds one outcome.
    pub fn add(&mut self, o: &Outcome) {
        self.cases += 1;
        match o {
            Outcome::Refused(_) => self.refused += 1,
            Outcome::Accepted => self.accepted += 1,
            Outcome::Ran(Ok(())) => self.ran += 1,
            Outcome::Ran(Err(_)) => self.run_errors += 1,
            Outcome::Panicked(_) => self.panics += 1,
        }
    }
}

impl std::fmt::Display for Counts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} cases: {} refused, {} accepted without running, {} ran {RUN_STEPS} steps, {} stopped by a run error, {} panics",
            self.cases, self.refused, self.accepted, self.ran, self.run_errors, self.panics
        )
    }
}

/// Numbers at the extremes, and a few ordinary ones so that some cases get far.
const NUMBERS: &[&str] = &[
    "0.0", "-0.0", "1.0", "-1.0", "0.5", "2.0", "1e-300", "-1e-300", "1e300", "-1e300", "NaN",
    "inf", "-inf", "1e-12", "1e12", "0.01", "3.91", "1e-8", "100.0", "-1e-5",
];

/// Integers at the extremes.
const INTEGERS: &[&str] = &[
    "0",
    "1",
    "2",
    "3",
    "7",
    "100",
    "1000",
    "65535",
    "4294967295",
    "18446744073709551615",
];

fn num(r: &mut Rng) -> String {
    if r.one_in(3) {
        // An ordinary positive number.
        format!("{:.3}", 0.05 + (r.below(2000) as f64) / 100.0)
    } else {
        (*r.pick(NUMBERS)).to_owned()
    }
}

fn int(r: &mut Rng) -> String {
    if r.one_in(2) {
        r.below(6).to_string()
    } else {
        (*r.pick(INTEGERS)).to_owned()
    }
}

fn triple(r: &mut Rng) -> String {
    format!("({}, {}, {})", num(r), num(r), num(r))
}

/// A mesh spec, adding the files it names to `files`.
fn mesh(r: &mut Rng, files: &mut Vec<(String, Vec<u8>)>) -> String {
    let level = |r: &mut Rng| {
        if r.one_in(8) {
            (*r.pick(&["9", "10", "12", "40", "4294967295"])).to_owned()
        } else {
            r.below(4).to_string()
        }
    };
    match r.below(9) {
        0 => format!(
            "triangle(a: {}, b: {}, c: {})",
            triple(r),
            triple(r),
            triple(r)
        ),
        1 => "tetrahedron".into(),
        2 => format!("icosphere(level: {}, radius: {})", level(r), num(r)),
        3 => format!("ellipsoid(level: {}, axes: {})", level(r), triple(r)),
        4 => format!("rbc(level: {}, radius: {})", level(r), num(r)),
        5 => {
            let n = format!("n{}.dat", files.len());
            let t = format!("t{}.dat", files.len());
            let (nodes, tris) = espresso_files(r);
            files.push((n.clone(), nodes));
            files.push((t.clone(), tris));
            format!("espresso(nodes: \"{n}\", triangles: \"{t}\")")
        }
        6 => {
            let p = format!("m{}.off", files.len());
            files.push((p.clone(), off_file(r)));
            format!("off(path: \"{p}\")")
        }
        7 => {
            let p = format!("m{}.obj", files.len());
            files.push((p.clone(), obj_file(r)));
            format!("obj(path: \"{p}\")")
        }
        _ => (*r.pick(&[
            "espresso(nodes: \"@meshes/rbc374nodes.dat\", triangles: \"@meshes/rbc374triangles.dat\")",
            "off(path: \"missing.off\")",
            "espresso(nodes: \"/nonexistent/n.dat\", triangles: \"/\")",
        ]))
        .to_owned(),
    }
}

/// A tetrahedron's vertices, with one of them sometimes extreme.
fn tet_vertices(r: &mut Rng) -> Vec<String> {
    let mut v: Vec<String> = ["0 0 0", "1 0 0", "0 1 0", "0 0 1"]
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
    if r.one_in(3) {
        let i = r.below(4);
        v[i] = format!("{} {} {}", num(r), num(r), num(r));
    }
    v
}

/// Triangles over 4 nodes (0-based): the tetrahedron, or a broken variant.
fn tet_triangles(r: &mut Rng) -> Vec<[String; 3]> {
    let mut t: Vec<[String; 3]> = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
        .iter()
        .map(|f| f.map(|i: usize| i.to_string()))
        .collect();
    match r.below(7) {
        0 => {
            // An index far out of range.
            let i = r.below(t.len());
            t[i][r.below(3)] = (*r.pick(&["4", "99999999999", "18446744073709551615"])).into();
        }
        1 => {
            // Non-manifold: a third triangle on an edge.
            t.push(["0".into(), "1".into(), "2".into()]);
        }
        2 => {
            // Degenerate: a repeated corner.
            t[0] = ["0".into(), "0".into(), "1".into()];
        }
        3 => {
            // Open: one face missing.
            t.pop();
        }
        4 => {
            // Flipped orientation of one face.
            t[1].swap(0, 1);
        }
        _ => {}
    }
    t
}

fn espresso_files(r: &mut Rng) -> (Vec<u8>, Vec<u8>) {
    let mut n = tet_vertices(r).join("\n");
    let mut t = tet_triangles(r)
        .iter()
        .map(|f| f.join(" "))
        .collect::<Vec<_>>()
        .join("\n");
    match r.below(6) {
        0 => n.push_str("\n1 2"),
        1 => t.truncate(t.len() / 2),
        2 => n.push_str("\nx y z"),
        _ => {}
    }
    (n.into_bytes(), t.into_bytes())
}

fn off_file(r: &mut Rng) -> Vec<u8> {
    let v = tet_vertices(r);
    let t = tet_triangles(r);
    let (nv, nf) = match r.below(5) {
        0 => (
            (*r.pick(&["99999999999", "18446744073709551615", "-1", "5"])).to_owned(),
            "4".to_owned(),
        ),
        1 => (
            "4".to_owned(),
            (*r.pick(&["99999999999", "0", "100"])).to_owned(),
        ),
        _ => (v.len().to_string(), t.len().to_string()),
    };
    let mut s = format!("OFF\n{nv} {nf} 0\n");
    for x in &v {
        s.push_str(x);
        s.push('\n');
    }
    for f in &t {
        let _ = writeln!(s, "3 {} {} {}", f[0], f[1], f[2]);
    }
    if r.one_in(4) {
        s.truncate(r.below(s.len() + 1));
    }
    if r.one_in(8) {
        s = String::from("OFF\n");
    }
    s.into_bytes()
}

fn obj_file(r: &mut Rng) -> Vec<u8> {
    let mut s = String::from("# fuzz\n");
    for x in tet_vertices(r) {
        let _ = writeln!(s, "v {x}");
    }
    for f in tet_triangles(r) {
        // OBJ indices are 1-based: a "0" stays 0 (invalid) one time in four.
        let keep_zero = r.one_in(4);
        let one = |i: &String| match i.parse::<u64>() {
            Ok(0) if keep_zero => "0".to_owned(),
            Ok(k) => k.saturating_add(1).to_string(),
            Err(_) => i.clone(),
        };
        let line = format!("f {} {} {}", one(&f[0]), one(&f[1]), one(&f[2]));
        s.push_str(&line);
        s.push('\n');
    }
    if r.one_in(5) {
        s.push_str("f 1 2 3 4\n");
    }
    s.into_bytes()
}

/// The registered moduli with their parameters.
fn modulus(r: &mut Rng) -> String {
    match r.below(11) {
        0 => format!("stretching(ks: {})", num(r)),
        1 => format!("stretching(ks: {}, kslin: {})", num(r), num(r)),
        2 => format!("bending(kb: {})", num(r)),
        3 => format!("local_area_uniform(kal: {})", num(r)),
        4 => format!("local_area_proportional(kal: {})", num(r)),
        5 => format!("global_area_uniform(kag: {})", num(r)),
        6 => format!("global_area_proportional(kag: {})", num(r)),
        7 => format!("volume_uniform(kv: {})", num(r)),
        8 => format!("volume_proportional(kv: {})", num(r)),
        9 => format!("membrane_viscosity(kvisc: {})", num(r)),
        _ => (*r.pick(&["no_such_law(k: 1.0)", "stretching(k: 1.0)", "stretching()"])).to_owned(),
    }
}

fn deform(r: &mut Rng) -> String {
    match r.below(3) {
        0 => format!(
            "scale(factors: {}{})",
            triple(r),
            if r.one_in(2) { ", about: origin" } else { "" }
        ),
        1 => format!("move_vertex(node: {}, to: {})", int(r), triple(r)),
        _ => format!("pin(nodes: [{}, {}])", int(r), int(r)),
    }
}

fn object(r: &mut Rng, k: usize, files: &mut Vec<(String, Vec<u8>)>) -> String {
    let name = match r.below(8) {
        0 => "a,b".to_owned(),
        1 => "a_b".to_owned(),
        2 => "fluid".to_owned(),
        3 => "cell".to_owned(),
        4 => r#"q\"uote"#.to_owned(),
        _ => format!("cell{k}"),
    };
    let mut s = format!("(name: \"{name}\", mesh: {}", mesh(r, files));
    if r.one_in(3) {
        let _ = write!(
            s,
            ", place: (scale: {}, translate: {}{})",
            triple(r),
            triple(r),
            if r.one_in(3) {
                format!(", rotate: (axis: {}, degrees: {})", triple(r), num(r))
            } else {
                String::new()
            }
        );
    }
    if r.one_in(3) {
        let d: Vec<String> = (0..1 + r.below(2)).map(|_| deform(r)).collect();
        let _ = write!(s, ", deform: [{}]", d.join(", "));
    }
    let m: Vec<String> = (0..r.below(4)).map(|_| modulus(r)).collect();
    let _ = write!(s, ", moduli: [{}]", m.join(", "));
    if r.one_in(3) {
        let _ = write!(s, ", mass: {}", num(r));
    }
    if r.one_in(6) {
        let _ = write!(s, ", max_step_move: {}", num(r));
    }
    if r.one_in(6) {
        let _ = write!(
            s,
            ", walls: soft_sphere(a: {}, n: {}, cutoff: {})",
            num(r),
            num(r),
            num(r)
        );
    }
    s.push(')');
    s
}

/// A `templates` section with one template, and maybe copies of it and a `seeding` entry
/// (few cells and attempts: a case must stay quick).
fn templates_and_seeding(r: &mut Rng, files: &mut Vec<(String, Vec<u8>)>, copies: bool) -> String {
    let m: Vec<String> = (0..r.below(3)).map(|_| modulus(r)).collect();
    let mut s = format!(
        "templates: {{ \"t\": (mesh: {}, moduli: [{}]{}) }},\n",
        mesh(r, files),
        m.join(", "),
        if r.one_in(3) {
            format!(", mass: {}", num(r))
        } else {
            String::new()
        }
    );
    let template = |r: &mut Rng| *r.pick(&["t", "t", "u"]);
    if copies && r.one_in(3) {
        let _ = writeln!(
            s,
            "objects: [(name: \"copy\", template: \"{}\"{})],",
            template(r),
            if r.one_in(2) {
                format!(", place: (translate: {})", triple(r))
            } else {
                String::new()
            }
        );
    }
    if r.below(3) > 0 {
        let how = if r.one_in(2) {
            format!("count: {}", r.below(6))
        } else {
            format!("volume_fraction: {}", num(r))
        };
        let region = if r.one_in(3) {
            "fluid".to_owned()
        } else {
            format!("box(lower: {}, upper: {})", triple(r), triple(r))
        };
        let _ = writeln!(
            s,
            "seeding: [(template: \"{}\", {how}, region: {region}, gap: {}, seed: {}, attempts: {}{})],",
            template(r),
            num(r),
            int(r),
            r.below(20),
            if r.one_in(4) {
                format!(", scale: {}", triple(r))
            } else {
                String::new()
            }
        );
    }
    s
}

fn shape(r: &mut Rng, depth: usize) -> String {
    match r.below(if depth > 1 { 4 } else { 7 }) {
        0 => format!("wall(normal: {}, offset: {})", triple(r), num(r)),
        1 => format!("box(lower: {}, upper: {})", triple(r), triple(r)),
        2 => format!(
            "cylinder(center: {}, axis: {}, radius: {}{})",
            triple(r),
            triple(r),
            num(r),
            if r.one_in(2) {
                format!(", length: {}", num(r))
            } else {
                String::new()
            }
        ),
        3 => format!("sphere(center: {}, radius: {})", triple(r), num(r)),
        4 => format!("union([{}, {}])", shape(r, depth + 1), shape(r, depth + 1)),
        5 => format!(
            "difference({}, {})",
            shape(r, depth + 1),
            shape(r, depth + 1)
        ),
        _ => format!("complement({})", shape(r, depth + 1)),
    }
}

fn fluid(r: &mut Rng) -> String {
    let g = |r: &mut Rng| {
        if r.one_in(6) {
            (*r.pick(&["0", "1000", "100000", "4294967295", "18446744073709551615"])).to_owned()
        } else {
            (1 + r.below(8)).to_string()
        }
    };
    let mut s = format!(
        "fluid: (grid: ({}, {}, {}), agrid: {}, tau: {}, density: {}, kinematic_viscosity: {}",
        g(r),
        g(r),
        g(r),
        num(r),
        num(r),
        num(r),
        num(r)
    );
    if r.one_in(3) {
        let _ = write!(s, ", body_force_density: {}", triple(r));
    }
    if r.one_in(3) {
        let p: &&str = r.pick(&[", precision: f32", ", precision: f64"]);
        s.push_str(p);
    }
    if r.one_in(3) {
        let c = match r.below(3) {
            0 => "bgk".to_owned(),
            1 => format!("trt(magic: {})", num(r)),
            _ => format!("mrt(magic: {}, bulk_viscosity: {})", num(r), num(r)),
        };
        let _ = write!(s, ", collision: {c}");
    }
    if r.one_in(3) {
        let i = match r.below(4) {
            0 => "rest".to_owned(),
            1 => format!("uniform(velocity: {})", triple(r)),
            2 => format!("taylor_green(u0: {})", num(r)),
            _ => format!("shear(rate: {}, y0: {})", num(r), num(r)),
        };
        let _ = write!(s, ", initial: {i}");
    }
    s.push_str("),\n");
    if r.one_in(2) {
        let b: Vec<String> = (0..1 + r.below(3))
            .map(|_| {
                format!(
                    "(shape: {}{})",
                    shape(r, 0),
                    if r.one_in(2) {
                        format!(", velocity: {}", triple(r))
                    } else {
                        String::new()
                    }
                )
            })
            .collect();
        let _ = writeln!(s, "boundaries: [{}],", b.join(", "));
    }
    if r.one_in(2) {
        let c = match r.below(3) {
            0 => "immersed_boundary(kernel: trilinear)".to_owned(),
            1 => format!("friction(gamma: {})", num(r)),
            _ => (*r.pick(&[
                "immersed_boundary(kernel: roma3)",
                "immersed_boundary(kernel: peskin4)",
                "immersed_boundary(kernel: nearest)",
            ]))
            .to_owned(),
        };
        let _ = writeln!(s, "coupling: {c},");
    }
    s
}

/// A structured case from the scene grammar.
pub fn structured(r: &mut Rng) -> Case {
    let mut files = Vec::new();
    let mut s = String::from("(\n");
    if r.one_in(4) {
        let name = *r.pick(&["../x", "/tmp/abs", "a//b", ".", "ok/name", "fuzz"]);
        let _ = writeln!(s, "name: \"{name}\",");
    }
    let n_objects = r.below(4);
    let objects = n_objects > 0 || r.one_in(4);
    if objects {
        let o: Vec<String> = (0..n_objects).map(|k| object(r, k, &mut files)).collect();
        let _ = writeln!(s, "objects: [{}],", o.join(",\n"));
    }
    if r.one_in(4) {
        s.push_str(&templates_and_seeding(r, &mut files, !objects));
    }
    if r.one_in(3) {
        s.push_str(&fluid(r));
    }
    if r.below(5) > 0 {
        let i = match r.below(4) {
            0 => format!("overdamped(gamma: {})", num(r)),
            1 => format!("verlet(damping: {})", num(r)),
            2 => format!(
                "langevin(gamma: {}, kT: {}, seed: {})",
                num(r),
                num(r),
                int(r)
            ),
            _ => "overdamped(gamma: 1.0)".to_owned(),
        };
        let _ = writeln!(s, "integrator: {i},");
    }
    if r.below(4) > 0 {
        let dt = if r.one_in(2) {
            (*r.pick(&["0.01", "0.1", "1e-300", "1e-12"])).to_owned()
        } else {
            num(r)
        };
        let _ = writeln!(s, "dt: {dt},");
    }
    let stop = match r.below(4) {
        0 => format!("steps({})", int(r)),
        1 => format!("time({})", num(r)),
        2 => format!("converged(max_force: {}, max_steps: {})", num(r), int(r)),
        _ => "steps(10)".to_owned(),
    };
    let _ = writeln!(s, "stop: {stop},");
    if r.one_in(3) {
        let _ = writeln!(
            s,
            "record: (series_every: {}, vtk: {}{}{}),",
            int(r),
            r.pick(&["true", "false"]),
            if r.one_in(2) {
                format!(", vtk_every: {}", int(r))
            } else {
                String::new()
            },
            if r.one_in(3) {
                let axis = |r: &mut Rng| *r.pick(&["x", "y", "z", "w"]);
                format!(
                    ", suspension: (across: {}, flow: {}{})",
                    axis(r),
                    axis(r),
                    if r.one_in(2) {
                        format!(", average_from: {}", num(r))
                    } else {
                        String::new()
                    }
                )
            } else {
                String::new()
            }
        );
    }
    s.push(')');
    Case { text: s, files }
}

/// Grammar tokens that mutations splice in.
const TOKENS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    ",",
    ":",
    "\"",
    "//",
    "/*",
    "NaN",
    "inf",
    "-",
    "1e308",
    "0",
    "99999999999",
    "name",
    "objects",
    "fluid",
    "grid: (1000, 1000, 1000)",
    "level: 12",
    "dt: 0.0",
    "Some(",
    "\\",
    "\u{feff}",
    "é",
    "\0",
];

/// A built-in scene with a few byte-level mutations.
pub fn mutated(r: &mut Rng) -> Case {
    let (_, text) = *r.pick(scene::BUILTIN);
    let mut b = text.as_bytes().to_vec();
    for _ in 0..1 + r.below(4) {
        let at = r.below(b.len() + 1);
        match r.below(5) {
            0 => {
                let end = (at + 1 + r.below(16)).min(b.len());
                b.drain(at.min(end)..end);
            }
            1 => {
                let t = r.pick(TOKENS).as_bytes();
                b.splice(at..at, t.iter().copied());
            }
            2 if at < b.len() => b[at] = r.next_u64() as u8,
            3 if at < b.len() => b[at] = *r.pick(b"()[],:\"0123456789-.eE "),
            _ => {
                // Duplicate a chunk elsewhere.
                let start = r.below(b.len().max(1));
                let end = (start + r.below(64)).min(b.len());
                let chunk = b[start..end].to_vec();
                b.splice(at..at, chunk);
            }
        }
    }
    Case {
        text: String::from_utf8_lossy(&b).into_owned(),
        files: Vec::new(),
    }
}

/// Case number `k` of the run with `seed`: structured and mutated alternate.
pub fn case(seed: u64, k: u64) -> Case {
    let mut r = Rng::new(seed ^ k.wrapping_mul(0xD1B5_4A32_D192_ED03));
    if k.is_multiple_of(2) {
        structured(&mut r)
    } else {
        mutated(&mut r)
    }
}

/// The load options of every case: mesh files resolve in `dir`, `@meshes/` as usual.
pub fn options() -> LoadOptions {
    LoadOptions {
        max_memory: Limit::Bytes(MEMORY_LIMIT),
        ..LoadOptions::default()
    }
}

fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}

/// Loads `case` with its files in `dir` and, if it is accepted and small, runs
/// [`RUN_STEPS`] steps, writing outputs into `dir/out` when `write` is set.
pub fn run_case(case: &Case, dir: &Path, write: bool) -> Outcome {
    for (name, bytes) in &case.files {
        std::fs::write(dir.join(name), bytes).expect("the case's folder is writable");
    }
    let src = SceneSource {
        name: "fuzz".into(),
        file: "fuzz.ron".into(),
        text: case.text.clone(),
        dir: dir.to_owned(),
    };
    let opts = options();
    IN_CASE.with(|c| c.set(true));
    let result = catch_unwind(AssertUnwindSafe(|| {
        let mut scene = match load(&src, &opts) {
            Ok(s) => s,
            Err(e) => {
                let msg = e.to_string();
                return Outcome::Refused(msg);
            }
        };
        let nodes: usize = scene.sim.objects().iter().map(|o| o.mesh.nodes()).sum();
        if scene.memory.total() > RUN_MAX_BYTES || nodes > RUN_MAX_NODES {
            return Outcome::Accepted;
        }
        scene.stop.max_steps = scene.stop.max_steps.min(RUN_STEPS);
        let out: Option<PathBuf> = write.then(|| dir.join("out"));
        let r = runner::run(&mut scene, out.as_deref(), &mut |_, _| {});
        Outcome::Ran(r.map(|_| ()).map_err(|e| e.to_string()))
    }));
    IN_CASE.with(|c| c.set(false));
    let outcome = result.unwrap_or_else(|p| Outcome::Panicked(panic_message(p)));
    if let Outcome::Refused(m) | Outcome::Ran(Err(m)) = &outcome
        && m.trim().is_empty()
    {
        return Outcome::Panicked("an error without a message".into());
    }
    outcome
}

thread_local! {
    /// Whether this thread is inside a case (its panics are reported by [`run_case`]).
    static IN_CASE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f` with the panic messages of cases silenced (the harness reports them itself):
/// installs, once per process, a hook that passes every other panic (a failing assertion of
/// a test running beside) to the previous hook.
pub fn quietly<T>(f: impl FnOnce() -> T) -> T {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !IN_CASE.with(|c| c.get()) {
                previous(info);
            }
        }));
    });
    f()
}
