//! The memory a scene will take, estimated from its spec before anything is allocated, and
//! the limit it is checked against (`--max-memory`, `OIF_MAX_MEMORY`, else the host's
//! `MemAvailable`).
//!
//! A scene that asks for more than the host has must be refused with the estimate (exit 2),
//! not abort on a failed allocation half-way through building the lattice. The estimate
//! counts what grows with the grid and the meshes:
//!
//! - the fluid's populations, 19 per node in the storage precision, twice: the AA pattern of
//!   `oif_integrators::lb::stream` keeps one array, and the simulation one copy of it, the
//!   anchor that the blow-up guard's states and the run checks' last passed state are replayed
//!   from (`crate::simulation::SNAPSHOT_EVERY`; measured: a 60³ box without VTK peaks at
//!   70.7 MiB resident, 133.5 MiB when the guard and the run checks kept four copies,
//!   docs/STABILITY.md);
//! - the boundary flags (one byte per node, and a transient copy in the set-up report);
//! - with a coupling, the dense force fields the coupling spreads into (the pending and the
//!   last step's, 3 × f64 and a mark each) and their copies in the snapshot, and the
//!   exchange's per-node tables (`oif_integrators::lb::exchange`: the interpolation's cache of
//!   node velocities and stamps, the friction exchange's node slots);
//! - with VTK recording, the velocity, density and flag fields a frame is written from (33
//!   bytes per node: the frame in flight on the writer thread, the next one and the encoded
//!   bytes), or for ASCII frames the `.vti` text (about 80 bytes per node) and the fields;
//! - per membrane node, [`BYTES_PER_MESH_NODE`] (positions, velocities, forces, the rest shape,
//!   the element tables and the snapshot); a mesh file counts the most nodes its size can hold.
//!
//! It is an estimate of what dominates, not an accounting of every allocation: small tables
//! (the wall links, the runs of fluid nodes) are left out.

use crate::spec::{MeshSpec, PrecisionSpec, SceneSpec, VtkFormat};
use std::fmt;

/// Bytes per membrane node (every array an object holds, over its nodes; a mesh has about
/// two triangles and three edges and hinges per node). An upper estimate: `oif run` of a
/// 163,842-node icosphere (level 7, five moduli, two steps) peaks at 224 MB resident, 1.4 kB
/// per node.
///
/// The fluid's terms were measured the same way: a 60³ box estimated at 63.0 MiB (86.1 MiB
/// with VTK) peaks at 69.7 MiB (86.0 MiB) resident, a 100³ box estimated at 291.8 MiB at
/// 297.3 MiB (`/usr/bin/time -f %M oif run`, two steps).
pub const BYTES_PER_MESH_NODE: u64 = 2048;

/// The fewest bytes a mesh file spends per node: `0 0 0\n` (a node line of three one-digit
/// numbers). A header or a file claiming more nodes than its size allows is refused by the
/// readers ([`crate::meshes`]); here it bounds the nodes a file can bring.
pub const MIN_BYTES_PER_FILE_NODE: u64 = 6;

/// One line of the estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    /// What it is, with its count: `fluid populations: 1000000000 nodes × 19 × 8 B × 2`.
    pub what: String,
    /// Bytes.
    pub bytes: u64,
}

/// The memory a scene is estimated to take.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Estimate {
    /// What it is made of, in the order of the scene.
    pub parts: Vec<Part>,
}

impl Estimate {
    /// The total in bytes (saturating).
    pub fn total(&self) -> u64 {
        self.parts
            .iter()
            .fold(0u64, |a, p| a.saturating_add(p.bytes))
    }

    fn add(&mut self, what: String, bytes: u64) {
        self.parts.push(Part { what, bytes });
    }
}

impl fmt::Display for Estimate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "≈ {}", human(self.total()))?;
        if !self.parts.is_empty() {
            let parts: Vec<String> = self
                .parts
                .iter()
                .map(|p| format!("{} = {}", p.what, human(p.bytes)))
                .collect();
            write!(f, " ({})", parts.join("; "))?;
        }
        Ok(())
    }
}

/// `n` bytes with a binary-prefixed unit: `1.5 GiB`.
pub fn human(n: u64) -> String {
    const UNITS: [&str; 6] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut x = n as f64;
    let mut u = 0;
    while x >= 1024.0 && u + 1 < UNITS.len() {
        x /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{n} B")
    } else {
        format!("{x:.1} {}", UNITS[u])
    }
}

/// Parses a size: bytes, or a number with a suffix K, M, G, T, P (powers of 1024; an optional
/// `iB` or `B` after it), e.g. `512M`, `2GiB`, `1.5G`.
pub fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let t = t
        .strip_suffix("iB")
        .or_else(|| t.strip_suffix('B'))
        .unwrap_or(t);
    let (num, mult) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let m: u64 = match c.to_ascii_uppercase() {
                'K' => 1 << 10,
                'M' => 1 << 20,
                'G' => 1 << 30,
                'T' => 1 << 40,
                'P' => 1 << 50,
                _ => {
                    return Err(format!(
                        "`{s}`: unknown unit `{c}`; expected K, M, G, T or P"
                    ));
                }
            };
            (&t[..i], m)
        }
        _ => (t, 1),
    };
    let x: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: expected a size such as 4G, 512M or 1000000"))?;
    if !(x.is_finite() && x >= 0.0) {
        return Err(format!("`{s}`: a size must be finite and ≥ 0"));
    }
    Ok((x * mult as f64).min(u64::MAX as f64) as u64)
}

/// The host's available memory (`MemAvailable` of `/proc/meminfo`), if it can be read.
pub fn available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    text.lines()
        .find_map(|l| l.strip_prefix("MemAvailable:"))
        .and_then(|rest| rest.trim().strip_suffix("kB"))
        .and_then(|kb| kb.trim().parse::<u64>().ok())
        .map(|kb| kb.saturating_mul(1024))
}

/// The nodes of a generated icosphere of `level` subdivisions, 10·4^level + 2 (saturating).
pub fn icosphere_nodes(level: u32) -> u64 {
    4u64.checked_pow(level)
        .and_then(|p| p.checked_mul(10))
        .and_then(|p| p.checked_add(2))
        .unwrap_or(u64::MAX)
}

/// The most nodes the mesh of `spec` can have (generators: exactly; files: what their size
/// can hold, 0 if they cannot be read: the reader reports that). `file_len` gives the size in
/// bytes of a scene's mesh file (0 if it cannot be read).
fn mesh_nodes(spec: &MeshSpec, file_len: &dyn Fn(&str) -> u64) -> u64 {
    let file_nodes = |p: &str| file_len(p) / MIN_BYTES_PER_FILE_NODE;
    match spec {
        MeshSpec::Triangle { .. } => 3,
        MeshSpec::Tetrahedron => 4,
        MeshSpec::Icosphere { level, .. }
        | MeshSpec::Ellipsoid { level, .. }
        | MeshSpec::Rbc { level, .. } => icosphere_nodes(*level),
        MeshSpec::Espresso { nodes, .. } => file_nodes(nodes),
        MeshSpec::Off { path } | MeshSpec::Obj { path } => file_nodes(path),
    }
}

/// The estimate of `spec`; `file_len` gives the size in bytes of a mesh file the scene names
/// (0 if it cannot be read).
pub fn estimate(spec: &SceneSpec, file_len: &dyn Fn(&str) -> u64) -> Estimate {
    let mut e = Estimate::default();
    if let Some(f) = &spec.fluid {
        let n = f.grid.iter().fold(1u64, |a, &g| a.saturating_mul(g as u64));
        let (size, name) = match f.precision {
            PrecisionSpec::F64 => (8u64, "f64"),
            PrecisionSpec::F32 => (4u64, "f32"),
        };
        e.add(
            format!("fluid populations: {n} nodes × 19 × {size} B ({name}) × 2 (the array and the one copy that restores replay from)"),
            n.saturating_mul(19 * size * 2),
        );
        e.add(
            format!("boundary flags: {n} nodes × 2 B"),
            n.saturating_mul(2),
        );
        if spec.coupling.is_some() {
            e.add(
                format!("coupling force fields: {n} nodes × 2 × 25 B × 2 (and the guard's copy)"),
                n.saturating_mul(100),
            );
            e.add(
                format!(
                    "coupling exchange tables: {n} nodes × 32 B (the interpolation's velocity cache and stamps, 28 B; the friction exchange's slot numbers, 4 B)"
                ),
                n.saturating_mul(32),
            );
        }
        if spec.record.vtk {
            match spec.record.vtk_format {
                VtkFormat::Ascii => e.add(
                    format!("fluid VTK: {n} nodes × (80 B of text + 32 B of fields)"),
                    n.saturating_mul(112),
                ),
                // The frame in flight on the writer thread, the next one copied out, and the
                // encoded bytes before compression: 33 B of fields per node each.
                VtkFormat::Binary => e.add(
                    format!("fluid VTK: {n} nodes × 3 × 33 B of fields (binary frames)"),
                    n.saturating_mul(99),
                ),
            }
        }
    }
    let nodes = spec.objects.iter().fold(0u64, |a, o| {
        a.saturating_add(o.mesh.as_ref().map_or(0, |m| mesh_nodes(m, file_len)))
    });
    if nodes > 0 {
        e.add(
            format!(
                "membranes: {nodes} nodes × {BYTES_PER_MESH_NODE} B ({} object(s))",
                spec.objects.len()
            ),
            nodes.saturating_mul(BYTES_PER_MESH_NODE),
        );
    }
    e
}

/// Whether `estimate` fits in `limit` bytes; the error says both and where the limit came
/// from.
pub fn check(estimate: &Estimate, limit: Limit) -> Result<(), String> {
    let (bytes, from) = match limit {
        Limit::Bytes(b) => (b, "the limit set by --max-memory or OIF_MAX_MEMORY"),
        Limit::Available => match available() {
            Some(b) => (b, "the memory available on this host (MemAvailable)"),
            None => return Ok(()),
        },
        Limit::None => return Ok(()),
    };
    if estimate.total() > bytes {
        return Err(format!(
            "the scene needs {estimate}, more than {from}, {}; hint: use a smaller grid or coarser meshes, f32 precision for the fluid, or raise --max-memory",
            human(bytes)
        ));
    }
    Ok(())
}

/// What memory a scene may take.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Limit {
    /// The host's `MemAvailable` (no limit where it cannot be read).
    #[default]
    Available,
    /// At most this many bytes.
    Bytes(u64),
    /// No check.
    None,
}

impl Limit {
    /// `OIF_MAX_MEMORY` if set (a size for [`parse_size`]), else [`Limit::Available`].
    pub fn from_env() -> Result<Self, String> {
        match std::env::var("OIF_MAX_MEMORY") {
            Ok(s) => parse_size(&s)
                .map(Limit::Bytes)
                .map_err(|e| format!("OIF_MAX_MEMORY={e}")),
            Err(_) => Ok(Limit::Available),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_binary_units() {
        assert_eq!(parse_size("1000").unwrap(), 1000);
        assert_eq!(parse_size("4K").unwrap(), 4096);
        assert_eq!(parse_size("512M").unwrap(), 512 << 20);
        assert_eq!(parse_size("2GiB").unwrap(), 2 << 30);
        assert_eq!(parse_size("1.5G").unwrap(), 3 << 29);
        assert!(parse_size("lots").is_err());
        assert!(parse_size("5X").is_err());
        assert!(parse_size("-1").is_err());
    }

    #[test]
    fn icosphere_node_counts_saturate() {
        assert_eq!(icosphere_nodes(3), 642);
        assert_eq!(icosphere_nodes(5), 10242);
        assert_eq!(icosphere_nodes(40), u64::MAX);
    }

    #[test]
    fn human_sizes() {
        assert_eq!(human(512), "512 B");
        assert_eq!(human(3 << 29), "1.5 GiB");
    }
}
