//! Templates and seeding: what a scene's `objects` are once the copies of its `templates` are
//! resolved and its `seeding` entries have placed theirs (docs/SCENES.md "Templates and
//! seeding").
//!
//! [`expand`] runs first when a scene is built. A copy (`(template: "rbc", name: .., place:
//! ..)`) takes its template's mesh, mass, walls and `max_step_move`; its moduli are read from
//! the template when the object is built ([`crate::build`]), and copies at one scale share the
//! template's `Mesh` and the engine's `Layout` (an `Arc` each). Each copy keeps its own rest
//! shape, taken at its placed positions exactly as a written-out object's, so that a scene of
//! copies runs with the bits of the same objects written in full.
//!
//! A `seeding` entry places `count` copies (or as many as fill `volume_fraction` of the
//! region with their rest volume) one after the other: a candidate gets a uniform random
//! centre in the region and a uniform random orientation (a uniform unit quaternion), and is
//! kept when
//! 1. every node lies inside the region at least `gap` from its surface (a box's faces, or
//!    the lattice's box and every boundary's `SignedDistance`), and
//! 2. it overlaps no cell placed before (written out or seeded): cells whose bounding spheres
//!    are `gap` apart or more are skipped at once; for the others no two nodes may be closer
//!    than d = max(gap, (h₁ + h₂)/√3), h the longest rest edge of each (a cell list over the
//!    nodes of the candidate and of those cells), and one node of each may not lie inside the
//!    other (`oif_core::measure::winding_number`).
//!
//! NOTE: why that is enough: every point of a triangle lies within (longest edge)/√3 of one
//! of its corners, so two surfaces that cross have a node of each within (h₁ + h₂)/√3 of a
//! common point; surfaces that do not cross are either apart or one inside the other, which
//! the point-in-mesh test of one node decides.
//!
//! The random numbers come from SplitMix64 seeded with `seed`, and every step runs in one
//! fixed order on one thread, so the same scene seeds the same bits. A cell that finds no
//! place in `attempts` candidates in a row ends the seeding with a [`SeedingError`] that
//! says how many it placed.

use crate::error::{BuildError, Near};
use crate::meshes::{self, Paths, RawMesh};
use crate::spec::{ObjectSpec, PlaceSpec, RegionSpec, RotateSpec, SceneSpec, SeedSpec, Triple};
use oif_core::measure::winding_number;
use oif_core::neighbors::CellList;
use oif_core::{Mesh, SignedDistance, Surface, Vec3};
use std::collections::HashMap;
use std::sync::Arc;

/// A seeding entry that could not place all its cells.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "seeding `{template}`: placed {placed} of {asked} cells (volume fraction {reached:.4} of {target:.4} asked) before {attempts} candidates in a row for the next one found no free place; hint: lower `count`/`volume_fraction` or `gap`, enlarge the region, or raise `attempts`"
)]
pub struct SeedingError {
    /// The template seeded.
    pub template: String,
    /// Cells placed before it gave up.
    pub placed: u64,
    /// Cells asked for.
    pub asked: u64,
    /// The volume fraction the placed cells fill.
    pub reached: f64,
    /// The volume fraction asked for (the count's, when a count was given).
    pub target: f64,
    /// Candidates tried in a row for the cell that found no place.
    pub attempts: u64,
}

/// Resolves the copies of templates in `spec.objects` (their mesh, mass, walls and
/// `max_step_move` from the template) and appends the cells of every `seeding` entry, in
/// order; returns notices (what each seeding entry placed).
pub fn expand(spec: &mut SceneSpec, paths: &Paths) -> Result<Vec<String>, BuildError> {
    let mut objects = std::mem::take(&mut spec.objects);
    let resolved = objects.iter_mut().try_for_each(|o| resolve(o, spec));
    spec.objects = objects;
    resolved?;
    let mut notices = Vec::new();
    if spec.seeding.is_empty() {
        return Ok(notices);
    }
    let mut seeder = Seeder::new(spec, paths)?;
    // NOTE: errors of entry k point at occurrence `copies + k` of `template:`, which is the
    // entry's when the copies written out come before the `seeding` section.
    let copies = spec.objects.iter().filter(|o| o.template.is_some()).count();
    for (k, s) in spec.seeding.clone().iter().enumerate() {
        let (cells, notice) = seeder.seed(spec, paths, (k, copies + k), s)?;
        notices.push(notice);
        spec.objects.extend(cells);
    }
    Ok(notices)
}

/// Where to point for the object named `name`: its `template` keyword.
fn near_template(name: &str) -> Near {
    Near::After {
        anchor: format!("\"{name}\""),
        anchor_nth: 0,
        keyword: "template",
    }
}

/// Fills a copy from its template; refuses an object with neither a mesh nor a template, and
/// a copy that gives what its template gives.
fn resolve(o: &mut ObjectSpec, spec: &SceneSpec) -> Result<(), BuildError> {
    let Some(name) = &o.template else {
        if o.mesh.is_none() {
            return Err(BuildError::invalid(
                Near::text(format!("\"{}\"", o.name)),
                format!(
                    "object `{}` has no `mesh`; hint: give `mesh` and `moduli`, or `template: \"NAME\"` with NAME one of the scene's `templates`",
                    o.name
                ),
            ));
        }
        return Ok(());
    };
    let Some(t) = spec.templates.get(name) else {
        return Err(BuildError::invalid(
            near_template(&o.name),
            format!(
                "object `{}`: unknown template `{name}`; the scene's templates: {}",
                o.name,
                known(spec)
            ),
        ));
    };
    let given: Vec<&str> = [
        ("mesh", o.mesh.is_some()),
        ("moduli", !o.moduli.is_empty()),
        ("mass", o.mass.is_some()),
        ("walls", o.walls.is_some()),
        ("max_step_move", o.max_step_move.is_some()),
    ]
    .into_iter()
    .filter_map(|(f, g)| g.then_some(f))
    .collect();
    if !given.is_empty() {
        return Err(BuildError::invalid(
            near_template(&o.name),
            format!(
                "object `{}` is a copy of template `{name}` and gives {}, which the template gives; hint: remove {} from the object, or define another template",
                o.name,
                given
                    .iter()
                    .map(|f| format!("`{f}`"))
                    .collect::<Vec<_>>()
                    .join(", "),
                if given.len() == 1 { "it" } else { "them" }
            ),
        ));
    }
    o.mesh = Some(t.mesh.clone());
    o.mass = Some(t.mass);
    o.walls = t.walls;
    o.max_step_move = t.max_step_move;
    Ok(())
}

fn known(spec: &SceneSpec) -> String {
    if spec.templates.is_empty() {
        "none (add a `templates: { \"NAME\": (mesh: .., moduli: [..]) }` section)".into()
    } else {
        spec.templates
            .keys()
            .map(|k| format!("`{k}`"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// A cell placed (written out or seeded), as the overlap tests see it.
struct Placed {
    positions: Vec<Vec3>,
    /// The topology of a closed surface (the point-in-mesh test needs one).
    mesh: Option<Arc<Mesh>>,
    center: Vec3,
    radius: f64,
    longest_edge: f64,
}

impl Placed {
    fn new(positions: Vec<Vec3>, raw: &RawMesh, mesh: Option<Arc<Mesh>>) -> Placed {
        let center = positions.iter().sum::<Vec3>() / positions.len() as f64;
        let radius = positions
            .iter()
            .map(|p| (p - center).norm())
            .fold(0.0, f64::max);
        Placed {
            longest_edge: longest_edge(&positions, &raw.triangles),
            mesh,
            positions,
            center,
            radius,
        }
    }
}

fn longest_edge(x: &[Vec3], triangles: &[[usize; 3]]) -> f64 {
    triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (x[a] - x[b]).norm())
        .fold(0.0, f64::max)
}

/// The state of the seeding: every cell placed so far, and the scene's periodic box.
struct Seeder {
    placed: Vec<Placed>,
    periods: [Option<f64>; 3],
    raw: HashMap<String, (RawMesh, Option<Arc<Mesh>>)>,
}

/// The topology of a closed `raw` at `x`, for the point-in-mesh test.
fn closed_mesh(raw: &RawMesh, x: &[Vec3]) -> Result<Option<Arc<Mesh>>, String> {
    if raw.surface != Surface::Closed {
        return Ok(None);
    }
    let (mesh, _) = Mesh::new(x, &raw.triangles, raw.surface).map_err(|e| e.to_string())?;
    Ok(Some(Arc::new(mesh)))
}

impl Seeder {
    /// The cells written out in `objects` (placed and deformed as they start).
    fn new(spec: &SceneSpec, paths: &Paths) -> Result<Seeder, BuildError> {
        let periods = match &spec.fluid {
            Some(f) => [0, 1, 2].map(|a| Some(f.grid[a] as f64 * f.agrid)),
            None => [None; 3],
        };
        let mut seeder = Seeder {
            placed: Vec::new(),
            periods,
            raw: HashMap::new(),
        };
        for o in &spec.objects {
            let Some(mesh) = &o.mesh else { continue };
            let near = || Near::text(format!("\"{}\"", o.name));
            meshes::check_generator(mesh)
                .map_err(|e| BuildError::invalid(near(), format!("object `{}`: {e}", o.name)))?;
            let raw = meshes::load(mesh, paths)?;
            let mut x = raw.positions.clone();
            meshes::place(&mut x, &o.place)
                .map_err(|e| BuildError::invalid(near(), format!("object `{}`: {e}", o.name)))?;
            let mut pinned = Vec::new();
            for d in &o.deform {
                meshes::deform(&mut x, &mut pinned, d).map_err(|e| {
                    BuildError::invalid(near(), format!("object `{}`: {e}", o.name))
                })?;
            }
            let mesh = closed_mesh(&raw, &x)
                .map_err(|e| BuildError::invalid(near(), format!("object `{}`: {e}", o.name)))?;
            seeder.placed.push(Placed::new(x, &raw, mesh));
        }
        Ok(seeder)
    }

    /// The minimum-image displacement `a − b` in the scene's box.
    fn displacement(&self, a: &Vec3, b: &Vec3) -> Vec3 {
        let mut d = a - b;
        for (axis, period) in self.periods.iter().enumerate() {
            if let Some(p) = period {
                d[axis] -= p * (d[axis] / p).round();
            }
        }
        d
    }

    /// Places the cells of entry `k`, whose `template:` is occurrence `nth` in the text.
    fn seed(
        &mut self,
        spec: &SceneSpec,
        paths: &Paths,
        (k, nth): (usize, usize),
        s: &SeedSpec,
    ) -> Result<(Vec<ObjectSpec>, String), BuildError> {
        let at = || Near::Nth("template:".into(), nth);
        let bad = |what: String| BuildError::invalid(at(), format!("seeding {k}: {what}"));
        let Some(t) = spec.templates.get(&s.template) else {
            return Err(BuildError::invalid(
                Near::text(format!("\"{}\"", s.template)),
                format!(
                    "seeding {k}: unknown template `{}`; the scene's templates: {}",
                    s.template,
                    known(spec)
                ),
            ));
        };
        if !(s.gap.is_finite() && s.gap >= 0.0) {
            return Err(bad(format!(
                "`gap` must be finite and ≥ 0, found {}",
                s.gap
            )));
        }
        if s.attempts == 0 {
            return Err(bad("`attempts` must be ≥ 1".into()));
        }
        if !s.scale.iter().all(|c| c.is_finite() && *c > 0.0) {
            return Err(bad(format!(
                "`scale` must be finite and > 0 on every axis (a seeded cell is not mirrored), found {:?}",
                s.scale
            )));
        }
        if !self.raw.contains_key(&s.template) {
            meshes::check_generator(&t.mesh)
                .map_err(|e| bad(format!("template `{}`: {e}", s.template)))?;
            let raw = meshes::load(&t.mesh, paths)?;
            meshes::bounded(raw.positions.len() as u64, "the mesh")
                .map_err(|e| bad(format!("template `{}`: {e}", s.template)))?;
            let mesh = closed_mesh(&raw, &raw.positions)
                .map_err(|e| bad(format!("template `{}`: {e}", s.template)))?;
            self.raw.insert(s.template.clone(), (raw, mesh));
        }
        let (raw, mesh) = &self.raw[&s.template];
        let region = Region::new(spec, &s.region).map_err(bad)?;
        // The template at the copies' scale, centred: a copy is this rotated and moved.
        let mut base = raw.positions.clone();
        let scale = PlaceSpec {
            scale: s.scale,
            ..PlaceSpec::default()
        };
        meshes::place(&mut base, &scale).map_err(bad)?;
        let cell_volume = volume(&base, &raw.triangles).abs();
        let region_volume = region.volume();
        let asked = match (s.count, s.volume_fraction) {
            (Some(n), None) => n,
            (None, Some(phi)) => {
                if !(phi.is_finite() && (0.0..1.0).contains(&phi)) {
                    return Err(bad(format!(
                        "`volume_fraction` must be in [0, 1), found {phi}"
                    )));
                }
                if raw.surface != Surface::Closed || cell_volume <= 0.0 {
                    return Err(bad(format!(
                        "`volume_fraction` needs a closed template with a volume; template `{}` has none; hint: give `count`",
                        s.template
                    )));
                }
                (phi * region_volume / cell_volume).round() as u64
            }
            _ => {
                return Err(bad(
                    "give exactly one of `count` and `volume_fraction`".into()
                ));
            }
        };
        if asked > meshes::MAX_NODES / raw.positions.len() as u64 {
            return Err(bad(format!(
                "{asked} cells of {} nodes exceed the limit of {} nodes; hint: fewer cells or a coarser mesh",
                raw.positions.len(),
                meshes::MAX_NODES
            )));
        }
        let fraction = |n: u64| n as f64 * cell_volume / region_volume;
        let prefix = s.prefix.clone().unwrap_or_else(|| s.template.clone());
        let width = asked.to_string().len().max(4);
        let mut rng = SplitMix64(s.seed);
        let mut cells = Vec::new();
        let (lo, hi) = region.bounds();
        for n in 0..asked {
            let mut found = None;
            for _ in 0..s.attempts {
                let rotate = random_rotation(&mut rng);
                let mut place = PlaceSpec {
                    scale: s.scale,
                    rotate,
                    translate: [0.0; 3],
                };
                // NOTE: the copy is placed by `meshes::place` with this very spec when the
                // scene is built, so the tests below see the bits the run starts from.
                let mut x = raw.positions.clone();
                meshes::place(&mut x, &place).map_err(bad)?;
                let c = x.iter().sum::<Vec3>() / x.len() as f64;
                // The centre is drawn where this orientation keeps the cell inside the
                // region's box by the gap (the region's own test follows).
                let (mut below, mut above) = (Vec3::zeros(), Vec3::zeros());
                for p in &x {
                    below = below.sup(&(c - p));
                    above = above.sup(&(p - c));
                }
                let from = lo + below + Vec3::repeat(s.gap);
                let to = hi - above - Vec3::repeat(s.gap);
                if (0..3).any(|a| from[a] > to[a]) {
                    continue;
                }
                let center = Vec3::from_fn(|a, _| from[a] + (to[a] - from[a]) * rng.uniform());
                let t = center - c;
                place.translate = [t.x, t.y, t.z];
                let mut x = raw.positions.clone();
                meshes::place(&mut x, &place).map_err(bad)?;
                if !x.iter().all(|p| region.inside(p, s.gap)) {
                    continue;
                }
                let candidate = Placed::new(x, raw, mesh.clone());
                if self.free(&candidate, s.gap).map_err(bad)? {
                    found = Some((candidate, place));
                    break;
                }
            }
            let Some((candidate, place)) = found else {
                let e = SeedingError {
                    template: s.template.clone(),
                    placed: n,
                    asked,
                    reached: fraction(n),
                    target: s.volume_fraction.unwrap_or(fraction(asked)),
                    attempts: s.attempts,
                };
                return Err(BuildError::caused(at(), format!("seeding {k}: {e}"), e));
            };
            self.placed.push(candidate);
            cells.push(ObjectSpec {
                name: format!("{prefix}_{:0width$}", n + 1),
                template: Some(s.template.clone()),
                mesh: Some(t.mesh.clone()),
                place,
                deform: Vec::new(),
                moduli: Vec::new(),
                mass: Some(t.mass),
                max_step_move: t.max_step_move,
                walls: t.walls,
            });
        }
        let notice = format!(
            "seeding {k}: {asked} cells of template `{}` placed (volume fraction {:.4} of the region's {region_volume:.4e})",
            s.template,
            fraction(asked)
        );
        Ok((cells, notice))
    }

    /// Whether `c` keeps its distance from every cell placed (module docs, test 2).
    fn free(&self, c: &Placed, gap: f64) -> Result<bool, String> {
        let near: Vec<&Placed> = self
            .placed
            .iter()
            .filter(|p| {
                let d = self.displacement(&c.center, &p.center).norm();
                let reach = gap.max((c.longest_edge + p.longest_edge) / 3f64.sqrt());
                d < c.radius + p.radius + reach
            })
            .collect();
        if near.is_empty() {
            return Ok(true);
        }
        // NOTE: the cutoff is the largest pair distance; each pair compares its own.
        let d_of =
            |p: &Placed| gap.max((c.longest_edge + p.longest_edge) / 3f64.sqrt() * (1.0 + 1e-9));
        let cutoff = near.iter().map(|p| d_of(p)).fold(0.0, f64::max);
        let mut points = c.positions.clone();
        let mut owner = vec![usize::MAX; points.len()];
        for (k, p) in near.iter().enumerate() {
            points.extend_from_slice(&p.positions);
            owner.extend(std::iter::repeat_n(k, p.positions.len()));
        }
        let periods = self.periods.map(|p| p.filter(|&l| l >= 2.0 * cutoff));
        let mut cells = CellList::new(cutoff, periods).map_err(|e| e.to_string())?;
        cells.rebuild(&points).map_err(|e| e.to_string())?;
        let mut close = false;
        for i in 0..c.positions.len() {
            cells.for_each_neighbor(&points, i, |j, _, r2| {
                if owner[j] != usize::MAX {
                    let d = d_of(near[owner[j]]);
                    close |= r2 < d * d;
                }
            });
            if close {
                return Ok(false);
            }
        }
        for p in &near {
            // One node of each inside the other (the surfaces do not cross, as tested above).
            if let Some(m) = &p.mesh {
                let x = p.center + self.displacement(&c.positions[0], &p.center);
                if winding_number(m, &p.positions, &x).abs() > 0.5 {
                    return Ok(false);
                }
            }
            if let Some(m) = &c.mesh {
                let x = c.center + self.displacement(&p.positions[0], &c.center);
                if winding_number(m, &c.positions, &x).abs() > 0.5 {
                    return Ok(false);
                }
            }
        }
        Ok(true)
    }
}

/// The signed volume enclosed by `triangles` (positive for outward normals).
fn volume(x: &[Vec3], triangles: &[[usize; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| x[t[0]].dot(&x[t[1]].cross(&x[t[2]])))
        .sum::<f64>()
        / 6.0
}

/// Where seeded cells go, in runtime form.
enum Region {
    Box {
        lower: Vec3,
        upper: Vec3,
    },
    Fluid {
        size: Vec3,
        agrid: f64,
        grid: [usize; 3],
        shapes: Vec<oif_integrators::lb::Shape>,
    },
}

fn v(t: &Triple) -> Vec3 {
    Vec3::new(t[0], t[1], t[2])
}

impl Region {
    fn new(spec: &SceneSpec, r: &RegionSpec) -> Result<Region, String> {
        Ok(match r {
            RegionSpec::Box { lower, upper } => {
                let ok = (0..3)
                    .all(|a| lower[a].is_finite() && upper[a].is_finite() && lower[a] < upper[a]);
                if !ok {
                    return Err(format!(
                        "region box: need finite corners with lower < upper on every axis, found lower {lower:?}, upper {upper:?}"
                    ));
                }
                Region::Box {
                    lower: v(lower),
                    upper: v(upper),
                }
            }
            RegionSpec::Fluid => {
                let Some(f) = &spec.fluid else {
                    return Err("region `fluid` is the fluid's domain, and the scene has no `fluid`; hint: add one, or give `region: box(lower: .., upper: ..)`".into());
                };
                if !(f.agrid.is_finite() && f.agrid > 0.0) {
                    return Err(format!(
                        "region `fluid`: `agrid` must be finite and > 0, found {}",
                        f.agrid
                    ));
                }
                let shapes = spec
                    .boundaries
                    .iter()
                    .enumerate()
                    .map(|(b, bs)| {
                        crate::fluid::shape(&bs.shape).map_err(|e| format!("boundary {b}: {e}"))
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                Region::Fluid {
                    size: Vec3::from_fn(|a, _| f.grid[a] as f64 * f.agrid),
                    agrid: f.agrid,
                    grid: f.grid,
                    shapes,
                }
            }
        })
    }

    /// The box the centres are drawn from.
    fn bounds(&self) -> (Vec3, Vec3) {
        match self {
            Region::Box { lower, upper } => (*lower, *upper),
            Region::Fluid { size, .. } => (Vec3::zeros(), *size),
        }
    }

    /// Whether `p` lies inside, at least `gap` from the surface.
    fn inside(&self, p: &Vec3, gap: f64) -> bool {
        let (lo, hi) = self.bounds();
        let in_box = (0..3).all(|a| p[a] - lo[a] >= gap && hi[a] - p[a] >= gap);
        match self {
            Region::Box { .. } => in_box,
            Region::Fluid { shapes, .. } => {
                in_box
                    && shapes
                        .iter()
                        .all(|s| s.distance(p) >= gap.max(f64::MIN_POSITIVE))
            }
        }
    }

    /// The volume: a box's, or the fluid nodes' (a node outside every boundary) times a³.
    fn volume(&self) -> f64 {
        match self {
            Region::Box { lower, upper } => (upper - lower).product(),
            Region::Fluid {
                agrid,
                grid,
                shapes,
                ..
            } => {
                let mut n = 0u64;
                for k in 0..grid[2] {
                    for j in 0..grid[1] {
                        for i in 0..grid[0] {
                            let x = Vec3::new(
                                (i as f64 + 0.5) * agrid,
                                (j as f64 + 0.5) * agrid,
                                (k as f64 + 0.5) * agrid,
                            );
                            n += u64::from(shapes.iter().all(|s| s.distance(&x) > 0.0));
                        }
                    }
                }
                n as f64 * agrid.powi(3)
            }
        }
    }
}

/// SplitMix64 (Steele, Lea and Flood 2014): a tiny generator whose stream the seed decides.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// A uniformly random rotation (Shoemake's uniform unit quaternion) as an axis and an angle.
fn random_rotation(rng: &mut SplitMix64) -> Option<RotateSpec> {
    use std::f64::consts::TAU;
    let (u1, u2, u3) = (rng.uniform(), rng.uniform(), rng.uniform());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let q = [
        a * (TAU * u2).sin(),
        a * (TAU * u2).cos(),
        b * (TAU * u3).sin(),
        b * (TAU * u3).cos(),
    ];
    // q = (x, y, z, w); the rotation by 2·acos(w) about (x, y, z).
    let s = if q[3] < 0.0 { -1.0 } else { 1.0 };
    let axis = [s * q[0], s * q[1], s * q[2]];
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    (n > 0.0).then(|| RotateSpec {
        axis,
        degrees: (2.0 * (s * q[3]).min(1.0).acos()).to_degrees(),
    })
}
