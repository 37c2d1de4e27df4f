//! Mesh sources (`MODEL.md` §7): the generators, the file readers (ESPResSo `nodes.dat` +
//! `triangles.dat`, OFF, OBJ), placement and the deformations applied after the rest shape.

use crate::error::SceneError;
use crate::spec::{About, DeformSpec, MeshSpec, PlaceSpec};
use oif_core::{Surface, Vec3, shapes};
use std::path::{Path, PathBuf};

/// Node positions, triangles, and whether the surface is closed.
#[derive(Debug, Clone)]
pub struct RawMesh {
    /// Node positions.
    pub positions: Vec<Vec3>,
    /// Triangles (0-based).
    pub triangles: Vec<[usize; 3]>,
    /// Closed or open.
    pub surface: Surface,
}

/// Where relative paths of a scene resolve.
#[derive(Debug, Clone)]
pub struct Paths {
    /// Folder of the scene file (built-in scenes: the current folder).
    pub scene_dir: PathBuf,
    /// The reference mesh folder that `@meshes/` names.
    pub mesh_dir: MeshDir,
}

/// Where a [`MeshDir`] came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshDirSource {
    /// `--meshes DIR` (or a folder given by the caller).
    Given,
    /// `$OIF_MESHES`.
    Env,
    /// Neither: `@meshes/` names the built-in meshes ([`BUILTIN_MESHES`]).
    BuiltIn,
}

/// The meshes that `@meshes/FILE` names when no folder is given: the project's
/// `scenarios/meshes/` (ESPResSo's triangulations, GPL-3.0-or-later, with their triangles
/// ordered outward; its README states their origin), compiled into the binary so that a bare
/// clone, and the binary wherever it is copied, runs every built-in scene.
pub const BUILTIN_MESHES: &[(&str, &str)] = &[
    (
        "rbc374nodes.dat",
        include_str!("../../meshes/rbc374nodes.dat"),
    ),
    (
        "rbc374triangles.dat",
        include_str!("../../meshes/rbc374triangles.dat"),
    ),
    (
        "rbc670nodes.dat",
        include_str!("../../meshes/rbc670nodes.dat"),
    ),
    (
        "rbc670triangles.dat",
        include_str!("../../meshes/rbc670triangles.dat"),
    ),
    (
        "sphere393nodes.dat",
        include_str!("../../meshes/sphere393nodes.dat"),
    ),
    (
        "sphere393triangles.dat",
        include_str!("../../meshes/sphere393triangles.dat"),
    ),
];

/// The prefix of a scene path that names the mesh folder.
const PREFIX: &str = "@meshes/";

/// The text of the built-in mesh file that a resolved `path` names (`@meshes/FILE` itself, as
/// [`Paths::resolve`] leaves it when no folder is given), if it is one.
fn builtin_text(path: &Path) -> Option<&'static str> {
    let name = path.to_str()?.strip_prefix(PREFIX)?;
    BUILTIN_MESHES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

/// The size in bytes of the mesh file a resolved `path` names (built in or on disk), 0 if it
/// cannot be read (the reader reports that).
pub fn file_len(path: &Path) -> u64 {
    match builtin_text(path) {
        Some(text) => text.len() as u64,
        None => std::fs::metadata(path).map_or(0, |m| m.len()),
    }
}

/// What `@meshes/` resolves against, decided at run time: `--meshes DIR`, else
/// `$OIF_MESHES`, else the built-in meshes ([`BUILTIN_MESHES`]). A given or environment folder
/// is used as it is: a file missing there is an error, not replaced by the built-in one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MeshDir {
    /// The folder, if one was given (`None`: the built-in meshes).
    pub dir: Option<PathBuf>,
    /// How it was decided.
    pub source: MeshDirSource,
}

impl From<PathBuf> for MeshDir {
    fn from(dir: PathBuf) -> Self {
        Self {
            dir: Some(dir),
            source: MeshDirSource::Given,
        }
    }
}

impl MeshDir {
    /// The built-in meshes.
    pub fn built_in() -> Self {
        Self {
            dir: None,
            source: MeshDirSource::BuiltIn,
        }
    }

    /// `given` (`--meshes`), else `$OIF_MESHES`, else the built-in meshes.
    pub fn locate(given: Option<PathBuf>) -> Self {
        if let Some(dir) = given {
            return dir.into();
        }
        match std::env::var_os("OIF_MESHES").filter(|d| !d.is_empty()) {
            Some(dir) => Self {
                dir: Some(dir.into()),
                source: MeshDirSource::Env,
            },
            None => Self::built_in(),
        }
    }

    /// One line for `oif check`: the folder and how it was decided.
    pub fn describe(&self) -> String {
        match (&self.dir, self.source) {
            (Some(d), MeshDirSource::Env) => format!("{} ($OIF_MESHES)", d.display()),
            (Some(d), _) => format!("{} (--meshes)", d.display()),
            (None, _) => {
                let shapes: Vec<&str> = builtin_names()
                    .into_iter()
                    .filter_map(|n| n.strip_suffix("nodes.dat"))
                    .collect();
                format!(
                    "the built-in meshes (ESPResSo's {}: scenarios/meshes/ in the project)",
                    shapes.join(", ")
                )
            }
        }
    }
}

/// The file names of [`BUILTIN_MESHES`].
fn builtin_names() -> Vec<&'static str> {
    BUILTIN_MESHES.iter().map(|(n, _)| *n).collect()
}

impl Paths {
    /// The default reference mesh folder, [`MeshDir::locate`] without `--meshes`.
    pub fn default_mesh_dir() -> MeshDir {
        MeshDir::locate(None)
    }

    /// Resolves a path written in a scene: relative to the scene's folder, or for `@meshes/…`
    /// in the mesh folder, or (none given) as the built-in mesh of that name, which it stays
    /// (`@meshes/FILE`, read by the mesh readers from the binary). A built-in name that does
    /// not exist is the error that lists those that do.
    pub fn resolve(&self, p: &str) -> Result<PathBuf, SceneError> {
        match p.strip_prefix(PREFIX) {
            Some(rest) => match &self.mesh_dir.dir {
                Some(d) => Ok(d.join(rest)),
                None if builtin_text(Path::new(p)).is_some() => Ok(PathBuf::from(p)),
                None => Err(SceneError::NoBuiltinMesh {
                    file: p.to_owned(),
                    known: builtin_names()
                        .iter()
                        .map(|n| format!("{PREFIX}{n}"))
                        .collect(),
                }),
            },
            None => Ok(self.scene_dir.join(p)),
        }
    }
}

/// The most nodes a mesh may have: level 9 of the icosphere generators (2,621,442 nodes) is
/// the finest accepted. A mesh takes about [`crate::memory::BYTES_PER_MESH_NODE`] per node, and
/// one step over ten million nodes takes seconds; a level beyond it (12: 168 million nodes) is
/// refused before it is generated rather than running for minutes and gigabytes.
pub const MAX_NODES: u64 = 3_000_000;

/// Refuses a mesh of `nodes` nodes above [`MAX_NODES`]; `what` names the source.
pub fn bounded(nodes: u64, what: &str) -> Result<(), String> {
    if nodes > MAX_NODES {
        return Err(format!(
            "{what} has {nodes} nodes, more than the limit of {MAX_NODES}; hint: use a coarser mesh (level 9 is the finest generated one accepted, 2621442 nodes)"
        ));
    }
    Ok(())
}

/// Refuses a generator whose level gives more than [`MAX_NODES`] nodes, before it runs.
pub fn check_generator(spec: &MeshSpec) -> Result<(), String> {
    match spec {
        MeshSpec::Icosphere { level, .. }
        | MeshSpec::Ellipsoid { level, .. }
        | MeshSpec::Rbc { level, .. } => bounded(
            crate::memory::icosphere_nodes(*level),
            &format!("the generated mesh of level {level}"),
        ),
        _ => Ok(()),
    }
}

/// Evans–Fung coefficients (`MODEL.md` §7).
const EVANS_FUNG: [f64; 3] = [0.207161, 2.002558, -1.122762];

/// Generates or reads the mesh of `spec`. The caller bounds its size first
/// ([`check_generator`], and [`bounded`] on what a file gave).
pub fn load(spec: &MeshSpec, paths: &Paths) -> Result<RawMesh, SceneError> {
    let closed = |(positions, triangles): shapes::Shape| RawMesh {
        positions,
        triangles,
        surface: Surface::Closed,
    };
    Ok(match spec {
        MeshSpec::Triangle { a, b, c } => RawMesh {
            positions: vec![v(a), v(b), v(c)],
            triangles: vec![[0, 1, 2]],
            surface: Surface::Open,
        },
        MeshSpec::Tetrahedron => closed(shapes::tetrahedron()),
        MeshSpec::Icosphere { level, radius } => {
            let (p, t) = shapes::icosphere(*level);
            closed((p.into_iter().map(|x| x * *radius).collect(), t))
        }
        MeshSpec::Ellipsoid { level, axes } => {
            let (p, t) = shapes::icosphere(*level);
            let s = v(axes);
            closed((p.into_iter().map(|x| x.component_mul(&s)).collect(), t))
        }
        MeshSpec::Rbc { level, radius } => {
            let (p, t) = shapes::icosphere(*level);
            let [c0, c1, c2] = EVANS_FUNG;
            let r0 = *radius;
            let p = p
                .into_iter()
                .map(|x| {
                    let r2 = (x.x * x.x + x.y * x.y).min(1.0);
                    let z = 0.5 * r0 * (1.0 - r2).sqrt() * (c0 + c1 * r2 + c2 * r2 * r2);
                    Vec3::new(r0 * x.x, r0 * x.y, z.copysign(x.z))
                })
                .collect();
            closed((p, t))
        }
        MeshSpec::Espresso { nodes, triangles } => {
            let np = paths.resolve(nodes)?;
            let tp = paths.resolve(triangles)?;
            let positions = read_rows::<f64>(&np, 3)?
                .into_iter()
                .map(|r| Vec3::new(r[0], r[1], r[2]))
                .collect();
            let triangles = read_rows::<usize>(&tp, 3)?
                .into_iter()
                .map(|r| [r[0], r[1], r[2]])
                .collect();
            RawMesh {
                positions,
                triangles,
                surface: Surface::Closed,
            }
        }
        MeshSpec::Off { path } => read_off(&paths.resolve(path)?)?,
        MeshSpec::Obj { path } => read_obj(&paths.resolve(path)?)?,
    })
}

fn v(t: &[f64; 3]) -> Vec3 {
    Vec3::new(t[0], t[1], t[2])
}

fn read_text(path: &Path) -> Result<String, SceneError> {
    if let Some(text) = builtin_text(path) {
        return Ok(text.to_owned());
    }
    std::fs::read_to_string(path).map_err(|source| SceneError::Io {
        path: path.to_owned(),
        source,
    })
}

fn bad(path: &Path, line: usize, message: impl Into<String>) -> SceneError {
    SceneError::MeshFile {
        path: path.to_owned(),
        line,
        message: message.into(),
    }
}

/// Whitespace-separated rows of exactly `n` numbers; blank lines and `#` comments skipped.
fn read_rows<T: std::str::FromStr>(path: &Path, n: usize) -> Result<Vec<Vec<T>>, SceneError> {
    let text = read_text(path)?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let row: Vec<T> = line
            .split_whitespace()
            .map(|w| w.parse::<T>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad(path, i + 1, format!("expected {n} numbers, found `{line}`")))?;
        if row.len() != n {
            return Err(bad(
                path,
                i + 1,
                format!("expected {n} numbers, found {}", row.len()),
            ));
        }
        rows.push(row);
    }
    Ok(rows)
}

fn read_off(path: &Path) -> Result<RawMesh, SceneError> {
    let text = read_text(path)?;
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim()))
        .filter(|(_, l)| !l.is_empty());
    let (n, header) = lines.next().ok_or_else(|| bad(path, 1, "empty OFF file"))?;
    let mut counts_line = header.strip_prefix("OFF").map(str::trim).unwrap_or(header);
    let mut at = n;
    if counts_line.is_empty() {
        let (n, l) = lines
            .next()
            .ok_or_else(|| bad(path, n, "expected the counts `nv nf ne`"))?;
        counts_line = l;
        at = n;
    }
    let counts: Vec<usize> = counts_line
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()
        .map_err(|_| bad(path, at, "expected the counts `nv nf ne`"))?;
    if counts.len() < 2 {
        return Err(bad(path, at, "expected the counts `nv nf ne`"));
    }
    // NOTE: the counts are the file's claim; reserving them unchecked lets a header of
    // 99,999,999,999 vertices abort the process. A vertex line takes at least 6 bytes
    // (`0 0 0\n`), a face line at least 8 (`3 0 1 2\n`).
    let len = text.len();
    let (nv, nf) = (counts[0], counts[1]);
    if nv.saturating_mul(6).saturating_add(nf.saturating_mul(8)) > len {
        return Err(bad(
            path,
            at,
            format!(
                "the header announces {nv} vertices and {nf} faces, more than a file of {len} bytes can hold (at least 6 bytes per vertex, 8 per face); hint: the file is truncated or its counts are wrong"
            ),
        ));
    }
    let mut positions = Vec::with_capacity(counts[0]);
    for _ in 0..counts[0] {
        let (n, l) = lines
            .next()
            .ok_or_else(|| bad(path, at, "fewer vertices than announced"))?;
        let x: Vec<f64> = l
            .split_whitespace()
            .take(3)
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|_| bad(path, n, "expected a vertex `x y z`"))?;
        if x.len() != 3 {
            return Err(bad(path, n, "expected a vertex `x y z`"));
        }
        positions.push(Vec3::new(x[0], x[1], x[2]));
    }
    let mut triangles = Vec::with_capacity(counts[1]);
    for _ in 0..counts[1] {
        let (n, l) = lines
            .next()
            .ok_or_else(|| bad(path, at, "fewer faces than announced"))?;
        let f: Vec<usize> = l
            .split_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|_| bad(path, n, "expected a face `3 i j k`"))?;
        if f.len() != 4 || f[0] != 3 {
            return Err(bad(
                path,
                n,
                "expected a triangle `3 i j k`; hint: triangulate polygons first",
            ));
        }
        triangles.push([f[1], f[2], f[3]]);
    }
    Ok(RawMesh {
        positions,
        triangles,
        surface: Surface::Closed,
    })
}

fn read_obj(path: &Path) -> Result<RawMesh, SceneError> {
    let text = read_text(path)?;
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split('#').next().unwrap_or("").split_whitespace();
        match words.next() {
            Some("v") => {
                let x: Vec<f64> = words
                    .take(3)
                    .map(str::parse)
                    .collect::<Result<_, _>>()
                    .map_err(|_| bad(path, i + 1, "expected `v x y z`"))?;
                if x.len() != 3 {
                    return Err(bad(path, i + 1, "expected `v x y z`"));
                }
                positions.push(Vec3::new(x[0], x[1], x[2]));
            }
            Some("f") => {
                let f: Vec<usize> = words
                    .map(|w| w.split('/').next().unwrap_or("").parse::<usize>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| bad(path, i + 1, "expected `f i j k` (1-based)"))?;
                if f.len() != 3 || f.contains(&0) {
                    return Err(bad(
                        path,
                        i + 1,
                        "expected a triangle `f i j k` with 1-based indices; hint: triangulate polygons first",
                    ));
                }
                triangles.push([f[0] - 1, f[1] - 1, f[2] - 1]);
            }
            _ => {}
        }
    }
    Ok(RawMesh {
        positions,
        triangles,
        surface: Surface::Closed,
    })
}

/// Applies a placement: scale, rotate, translate.
pub fn place(positions: &mut [Vec3], place: &PlaceSpec) -> Result<(), String> {
    let s = v(&place.scale);
    let rot = match &place.rotate {
        Some(r) => {
            let axis = v(&r.axis);
            if axis.norm() == 0.0 || !axis.norm().is_finite() {
                return Err("rotation axis must be a non-zero finite vector".into());
            }
            Some(nalgebra::Rotation3::from_axis_angle(
                &nalgebra::Unit::new_normalize(axis),
                r.degrees.to_radians(),
            ))
        }
        None => None,
    };
    let t = v(&place.translate);
    for x in positions {
        let mut y = x.component_mul(&s);
        if let Some(r) = &rot {
            y = r * y;
        }
        *x = y + t;
    }
    Ok(())
}

/// Applies one deformation to the current positions; pins are returned as node indices.
pub fn deform(
    positions: &mut [Vec3],
    pinned: &mut Vec<usize>,
    d: &DeformSpec,
) -> Result<(), String> {
    let n = positions.len();
    match d {
        DeformSpec::Scale { factors, about } => {
            let c = match about {
                About::Centroid => positions.iter().sum::<Vec3>() / n as f64,
                About::Origin => Vec3::zeros(),
            };
            let f = v(factors);
            for x in positions {
                *x = c + (*x - c).component_mul(&f);
            }
        }
        DeformSpec::MoveVertex { node, to } => {
            if *node >= n {
                return Err(format!(
                    "move_vertex: node {node} does not exist (the mesh has {n} nodes, 0-based)"
                ));
            }
            positions[*node] = v(to);
        }
        DeformSpec::Pin { nodes } => {
            for &i in nodes {
                if i >= n {
                    return Err(format!(
                        "pin: node {i} does not exist (the mesh has {n} nodes, 0-based)"
                    ));
                }
                pinned.push(i);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paths() -> Paths {
        Paths {
            scene_dir: PathBuf::from("."),
            mesh_dir: Paths::default_mesh_dir(),
        }
    }

    #[test]
    fn built_in_meshes_are_closed_outward_and_need_no_flip() {
        let p = Paths {
            scene_dir: PathBuf::from("."),
            mesh_dir: MeshDir::built_in(),
        };
        for (shape, nodes, triangles) in [
            ("rbc374", 374, 744),
            ("rbc670", 670, 1336),
            ("sphere393", 393, 782),
        ] {
            let m = load(
                &MeshSpec::Espresso {
                    nodes: format!("@meshes/{shape}nodes.dat"),
                    triangles: format!("@meshes/{shape}triangles.dat"),
                },
                &p,
            )
            .unwrap();
            assert_eq!(
                (m.positions.len(), m.triangles.len()),
                (nodes, triangles),
                "{shape}"
            );
            let (_, notices) =
                oif_core::Mesh::new(&m.positions, &m.triangles, Surface::Closed).unwrap();
            assert!(notices.is_empty(), "{shape}: {notices:?}");
            // The estimate reads the built-in file's size, not 0.
            let len = file_len(&p.resolve(&format!("@meshes/{shape}nodes.dat")).unwrap());
            assert!(len > 30 * nodes as u64, "{shape}: {len} bytes");
        }
        let e = p
            .resolve("@meshes/rbc999nodes.dat")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("no built-in mesh") && e.contains("@meshes/sphere393nodes.dat"),
            "{e}"
        );
    }

    #[test]
    fn rbc_has_the_evans_fung_thickness() {
        let m = load(
            &MeshSpec::Rbc {
                level: 3,
                radius: 3.91,
            },
            &paths(),
        )
        .unwrap();
        let zmax = m.positions.iter().map(|p| p.z).fold(f64::MIN, f64::max);
        let rmax = m
            .positions
            .iter()
            .map(|p| p.xy().norm())
            .fold(0.0, f64::max);
        assert!((rmax - 3.91).abs() < 1e-9);
        // The thickest point of the Evans–Fung profile is near ρ ≈ 0.8 R0, ≈ 2.6 µm thick.
        assert!(zmax > 1.1 && zmax < 1.4, "half thickness {zmax}");
        oif_core::Mesh::new(&m.positions, &m.triangles, Surface::Closed).unwrap();
    }

    #[test]
    fn off_and_obj_read_the_same_tetrahedron() {
        let dir = tempfile::tempdir().unwrap();
        let off = dir.path().join("t.off");
        std::fs::write(
            &off,
            "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n",
        )
        .unwrap();
        let obj = dir.path().join("t.obj");
        std::fs::write(
            &obj,
            "# tet\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1/1 4/1 3/1\nf 2 3 4\n",
        )
        .unwrap();
        let p = Paths {
            scene_dir: dir.path().to_owned(),
            mesh_dir: dir.path().to_owned().into(),
        };
        let a = load(
            &MeshSpec::Off {
                path: "t.off".into(),
            },
            &p,
        )
        .unwrap();
        let b = load(
            &MeshSpec::Obj {
                path: "t.obj".into(),
            },
            &p,
        )
        .unwrap();
        assert_eq!(a.triangles, b.triangles);
        assert_eq!(a.positions, b.positions);
        assert_eq!(a.triangles, shapes::tetrahedron().1);
    }

    #[test]
    fn malformed_files_name_the_line() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("n.dat"), "0 0 0\n1 0\n").unwrap();
        let p = Paths {
            scene_dir: dir.path().to_owned(),
            mesh_dir: dir.path().to_owned().into(),
        };
        let e = load(
            &MeshSpec::Espresso {
                nodes: "n.dat".into(),
                triangles: "n.dat".into(),
            },
            &p,
        )
        .unwrap_err();
        assert!(e.to_string().contains("n.dat:2: expected 3 numbers"), "{e}");
    }

    #[test]
    fn rotation_and_scaling_about_the_centroid() {
        let mut p = vec![Vec3::new(1.0, 0.0, 0.0), Vec3::new(3.0, 0.0, 0.0)];
        place(
            &mut p,
            &PlaceSpec {
                scale: [2.0, 1.0, 1.0],
                rotate: Some(crate::spec::RotateSpec {
                    axis: [0.0, 0.0, 1.0],
                    degrees: 90.0,
                }),
                translate: [0.0, 0.0, 1.0],
            },
        )
        .unwrap();
        assert!((p[0] - Vec3::new(0.0, 2.0, 1.0)).norm() < 1e-12);
        let mut pins = Vec::new();
        deform(
            &mut p,
            &mut pins,
            &DeformSpec::Scale {
                factors: [1.0, 0.5, 1.0],
                about: About::Centroid,
            },
        )
        .unwrap();
        assert!((p[0] - Vec3::new(0.0, 3.0, 1.0)).norm() < 1e-12);
        assert!((p[1] - Vec3::new(0.0, 5.0, 1.0)).norm() < 1e-12);
    }
}
