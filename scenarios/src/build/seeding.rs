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
//! 1. every node lies inside the region at least `gap` from its surface: a box's faces, or
//!    for `fluid` every boundary's `SignedDistance` at the node's image in the lattice's box
//!    (which is periodic: a cell may straddle its faces, as cells carried by the flow do;
//!    centres are drawn over the whole box, and a cell must be shorter than the box), and
//! 2. it overlaps no cell placed before (written out or seeded) and keeps `gap` from its
//!    surface: no triangle of the candidate intersects a triangle of another cell
//!    ([`crate::tritri::intersect`], exact up to a tolerance of 10⁻¹⁰ of a triangle pair's
//!    extent, which only ever refuses more), no pair of their triangles is closer than `gap`
//!    ([`crate::tritri::distance`]: the exact triangle–triangle distance, vertex–triangle
//!    and edge–edge), and neither cell lies inside the other (one node of each by
//!    `oif_core::measure::winding_number`). Surfaces that do not cross are apart or one
//!    inside the other, which that one node decides, so the test is exact: the cells'
//!    closed surfaces are disjoint and at least `gap` apart.
//!
//! NOTE: why not node–triangle distances both ways alone for the gap: two disjoint
//! triangles are closest either at a corner of one or at an edge of each, and the edge–edge
//! case is real on a mesh (two ridges crossing at right angles, every node far from the other
//! surface); the 9 edge–edge distances of a pair cost about what its 6 node–triangle ones do,
//! so the seeding takes both and the gap is the exact surface-to-surface distance.
//!
//! The pairs tested come from a grid over the triangles of every cell placed (cell size
//! 2h + gap, h the longest edge of any cell; wrapped along the periodic axes of a fluid's box,
//! each pair at the minimum image of their centroids): a candidate's triangle looks at the 27
//! grid cells around its centroid, so one candidate costs O(its triangles) however many cells
//! are placed. The grid lists its triangles in the order they were placed, and the candidate's
//! are visited in mesh order.
//!
//! The random numbers come from SplitMix64 seeded with `seed`, and every step runs in one
//! fixed order on one thread, so the same scene seeds the same bits. A cell that finds no
//! place in `attempts` candidates in a row ends the seeding with a [`SeedingError`] that
//! says how many it placed.

use crate::error::{BuildError, Near};
use crate::meshes::{self, Paths, RawMesh};
use crate::spec::{
    ObjectSpec, PlaceSpec, Placement, RegionSpec, RotateSpec, SceneSpec, SeedSpec, Triple,
};
use crate::tritri;
use oif_core::measure::winding_number;
use oif_core::{Mesh, SignedDistance, Surface, Vec3};
use std::collections::HashMap;
use std::path::PathBuf;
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

/// What [`expand`] did besides filling `spec.objects`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Expanded {
    /// What the placements file and each seeding entry placed.
    pub notices: Vec<String>,
    /// The index in `spec.objects` of the first copy the placements file or a seeding entry
    /// placed (all after it are such copies): what a run writes to `placements.ron`.
    pub placed_from: usize,
}

/// Appends the copies of the `placements` file to `spec.objects`, resolves the copies of
/// templates in it (their mesh, mass, walls and `max_step_move` from the template) and
/// appends the cells of every `seeding` entry, in order.
pub fn expand(spec: &mut SceneSpec, paths: &Paths) -> Result<Expanded, BuildError> {
    let written = spec.objects.len();
    let mut notices = Vec::new();
    if let Some(file) = spec.placements.clone() {
        let (list, path) = read_placements(&file, paths)?;
        let mut names: std::collections::HashSet<&str> =
            spec.objects.iter().map(|o| o.name.as_str()).collect();
        for p in &list {
            if !names.insert(p.name.as_str()) {
                return Err(BuildError::invalid(
                    Near::text("placements"),
                    format!(
                        "placements file {}: two objects are named `{}` (an object of the scene or an earlier copy of the file); hint: object names must be unique: rename one",
                        path.display(),
                        p.name
                    ),
                ));
            }
            if !spec.templates.contains_key(&p.template) {
                return Err(BuildError::invalid(
                    Near::text("placements"),
                    format!(
                        "placements file {}: copy `{}` names template `{}`, which the scene does not define; the scene's templates: {}",
                        path.display(),
                        p.name,
                        p.template,
                        known(spec)
                    ),
                ));
            }
        }
        notices.push(format!(
            "placements: {} copies of templates read from {}",
            list.len(),
            path.display()
        ));
        spec.objects.extend(list.into_iter().map(|p| ObjectSpec {
            name: p.name,
            mesh: None,
            place: p.place,
            deform: Vec::new(),
            moduli: Vec::new(),
            mass: None,
            max_step_move: None,
            walls: None,
            template: Some(p.template),
        }));
    }
    let mut objects = std::mem::take(&mut spec.objects);
    let resolved = objects.iter_mut().try_for_each(|o| resolve(o, spec));
    spec.objects = objects;
    resolved?;
    let done = |notices| Expanded {
        notices,
        placed_from: written,
    };
    if spec.seeding.is_empty() {
        return Ok(done(notices));
    }
    let mut seeder = Seeder::new(spec, paths)?;
    // NOTE: errors of entry k point at occurrence `copies + k` of `template:`, which is the
    // entry's when the copies written out come before the `seeding` section.
    let copies = spec.objects[..written]
        .iter()
        .filter(|o| o.template.is_some())
        .count();
    for (k, s) in spec.seeding.clone().iter().enumerate() {
        let (cells, notice) = seeder.seed(spec, paths, (k, copies + k), s)?;
        notices.push(notice);
        spec.objects.extend(cells);
    }
    Ok(done(notices))
}

/// The copies listed in the placements file `file` (relative to the scene's folder), and
/// the path read.
fn read_placements(file: &str, paths: &Paths) -> Result<(Vec<Placement>, PathBuf), BuildError> {
    let path = paths.scene_dir.join(file);
    let near = || Near::text("placements");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        BuildError::invalid(
            near(),
            format!(
                "cannot read the placements file {}: {e}; hint: a relative path is read from the scene file's folder (built-in scenes: the current folder); a run whose scene seeds cells writes its `placements.ron` into its output folder",
                path.display()
            ),
        )
    })?;
    let list: Vec<Placement> = crate::scene::ron_options().from_str(&text).map_err(|e| {
        BuildError::invalid(
            near(),
            format!(
                "placements file {}:{}:{}: {}; hint: it lists copies as `[(name: \"rbc_0001\", template: \"rbc\", place: (scale: (1.0, 1.0, 1.0), rotate: (axis: (0.0, 0.0, 1.0), degrees: 30.0), translate: (4.0, 5.0, 6.0))), ..]`, as a run writes its `placements.ron`",
                path.display(),
                e.span.start.line,
                e.span.start.col,
                e.code
            ),
        )
    })?;
    if list.is_empty() {
        return Err(BuildError::invalid(
            near(),
            format!(
                "the placements file {} lists no copy; hint: remove `placements`, or give a file a run wrote",
                path.display()
            ),
        ));
    }
    Ok((list, path))
}

/// The `placements.ron` text of the copies `objects` (after the index an [`Expanded`] gives):
/// a comment naming `scene`, then one copy per line, which `placements:` reads back to the
/// same bits.
pub fn placements_text(scene: &str, objects: &[ObjectSpec]) -> String {
    let config = ron::ser::PrettyConfig::new().depth_limit(1);
    let list: Vec<Placement> = objects
        .iter()
        .filter_map(|o| {
            Some(Placement {
                name: o.name.clone(),
                template: o.template.clone()?,
                place: o.place.clone(),
            })
        })
        .collect();
    // NOTE: in the scene dialect (`Some` left out), which `placements:` reads
    let body = crate::scene::ron_options()
        .to_string_pretty(&list, config)
        .unwrap_or_default();
    format!(
        "// The copies of templates that scene `{scene}` placed (from its `placements` file and its `seeding`): {} copies.\n// A scene loads them with `placements: \"PATH\"` (relative to its folder), e.g.\n// `oif run SCENE --set 'seeding=[]' --set 'placements=\"PATH\"'`.\n{body}\n",
        list.len()
    )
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
    triangles: Arc<Vec<[usize; 3]>>,
    /// The topology of a closed surface (the point-in-mesh test needs one).
    mesh: Option<Arc<Mesh>>,
    center: Vec3,
    radius: f64,
    longest_edge: f64,
}

impl Placed {
    fn new(
        positions: Vec<Vec3>,
        triangles: Arc<Vec<[usize; 3]>>,
        mesh: Option<Arc<Mesh>>,
    ) -> Placed {
        let center = positions.iter().sum::<Vec3>() / positions.len() as f64;
        let radius = positions
            .iter()
            .map(|p| (p - center).norm())
            .fold(0.0, f64::max);
        Placed {
            longest_edge: longest_edge(&positions, &triangles),
            triangles,
            mesh,
            positions,
            center,
            radius,
        }
    }

    fn triangle(&self, j: usize) -> tritri::Tri {
        self.triangles[j].map(|i| self.positions[i])
    }

    fn centroid(&self, j: usize) -> Vec3 {
        let [a, b, c] = self.triangle(j);
        (a + b + c) / 3.0
    }
}

fn longest_edge(x: &[Vec3], triangles: &[[usize; 3]]) -> f64 {
    triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (x[a] - x[b]).norm())
        .fold(0.0, f64::max)
}

/// The triangles of every cell placed, binned by their centroids (module docs).
struct TriangleGrid {
    /// The largest distance of two centroids whose triangles may be within the gap.
    reach: f64,
    /// Per axis: the bin width, and the number of bins of a periodic axis.
    width: [f64; 3],
    wrap: [Option<i64>; 3],
    bins: HashMap<[i64; 3], Vec<(u32, u32)>>,
}

impl TriangleGrid {
    fn new(h: f64, gap: f64, periods: [Option<f64>; 3]) -> TriangleGrid {
        let reach = (2.0 * h + gap).max(f64::MIN_POSITIVE);
        let mut width = [reach; 3];
        let mut wrap = [None; 3];
        for a in 0..3 {
            if let Some(p) = periods[a] {
                let n = ((p / reach).floor() as i64).max(1);
                width[a] = p / n as f64;
                wrap[a] = Some(n);
            }
        }
        TriangleGrid {
            reach,
            width,
            wrap,
            bins: HashMap::new(),
        }
    }

    fn bin(&self, a: usize, x: f64) -> i64 {
        let i = (x / self.width[a]).floor() as i64;
        match self.wrap[a] {
            Some(n) => i.rem_euclid(n),
            None => i,
        }
    }

    fn insert(&mut self, k: usize, cell: &Placed) {
        for j in 0..cell.triangles.len() {
            let c = cell.centroid(j);
            let key = [0, 1, 2].map(|a| self.bin(a, c[a]));
            self.bins.entry(key).or_default().push((k as u32, j as u32));
        }
    }

    /// Calls `f` with every triangle binned within `reach` of `c` along each axis, once each
    /// (a periodic axis of fewer bins than the range is visited once per bin).
    fn near(&self, c: &Vec3, mut f: impl FnMut(u32, u32) -> bool) -> bool {
        let range = |a: usize| {
            let lo = ((c[a] - self.reach) / self.width[a]).floor() as i64;
            let hi = ((c[a] + self.reach) / self.width[a]).floor() as i64;
            match self.wrap[a] {
                Some(n) => (lo, hi.min(lo + n - 1)),
                None => (lo, hi),
            }
        };
        let (rx, ry, rz) = (range(0), range(1), range(2));
        for i in rx.0..=rx.1 {
            for j in ry.0..=ry.1 {
                for k in rz.0..=rz.1 {
                    let key = [(0, i), (1, j), (2, k)].map(|(a, b)| match self.wrap[a] {
                        Some(n) => b.rem_euclid(n),
                        None => b,
                    });
                    if let Some(list) = self.bins.get(&key) {
                        for &(o, t) in list {
                            if f(o, t) {
                                return true;
                            }
                        }
                    }
                }
            }
        }
        false
    }
}

/// A template's mesh as loaded, its triangles (shared by its copies' [`Placed`]) and its
/// closed topology.
type Template = (RawMesh, Arc<Vec<[usize; 3]>>, Option<Arc<Mesh>>);

/// The state of the seeding: every cell placed so far, and the scene's periodic box.
struct Seeder {
    placed: Vec<Placed>,
    periods: [Option<f64>; 3],
    raw: HashMap<String, Template>,
    grid: Option<TriangleGrid>,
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
        let mut seeder = Seeder {
            placed: Vec::new(),
            periods: spec.periods(),
            raw: HashMap::new(),
            grid: None,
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
            let triangles = Arc::new(raw.triangles.clone());
            seeder.placed.push(Placed::new(x, triangles, mesh));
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
            let triangles = Arc::new(raw.triangles.clone());
            self.raw.insert(s.template.clone(), (raw, triangles, mesh));
        }
        let (raw, triangles, mesh) = &self.raw[&s.template];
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
        // The grid's reach: the longest edge of any cell placed or to place (a rotation keeps
        // the template's edges).
        let h = self
            .placed
            .iter()
            .map(|p| p.longest_edge)
            .fold(longest_edge(&base, &raw.triangles), f64::max);
        let mut grid = TriangleGrid::new(h, s.gap, self.periods);
        for (k, p) in self.placed.iter().enumerate() {
            grid.insert(k, p);
        }
        self.grid = Some(grid);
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
                let (from, to) = if region.periodic() {
                    // The fluid's box is periodic: any centre, a cell shorter than the box.
                    if (0..3).any(|a| below[a] + above[a] + s.gap >= hi[a] - lo[a]) {
                        continue;
                    }
                    (lo, hi)
                } else {
                    (
                        lo + below + Vec3::repeat(s.gap),
                        hi - above - Vec3::repeat(s.gap),
                    )
                };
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
                let candidate = Placed::new(x, triangles.clone(), mesh.clone());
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
            if let Some(g) = &mut self.grid {
                g.insert(self.placed.len(), &candidate);
            }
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

    /// Whether `c` keeps `gap` from every cell placed and overlaps none (module docs, test 2).
    fn free(&self, c: &Placed, gap: f64) -> Result<bool, String> {
        let Some(grid) = &self.grid else {
            return Err("the seeding's triangle grid was not built".into());
        };
        // The images of every cell whose bounding sphere comes within `gap` of the candidate's.
        let mut near = Vec::new();
        for (k, p) in self.placed.iter().enumerate() {
            for shift in self.images() {
                let d = (c.center - p.center - shift).norm();
                if d < c.radius + p.radius + gap {
                    near.push((k, shift));
                }
            }
        }
        if near.is_empty() {
            return Ok(true);
        }
        for j in 0..c.triangles.len() {
            let tc = c.triangle(j);
            let cc = (tc[0] + tc[1] + tc[2]) / 3.0;
            let hit = grid.near(&cc, |o, t| {
                let p = &self.placed[o as usize];
                let cp = p.centroid(t as usize);
                // The triangle's image nearest to the candidate's.
                let shift = (cc - cp) - self.displacement(&cc, &cp);
                if ((cp + shift) - cc).amax() >= grid.reach {
                    return false;
                }
                let tp = p.triangle(t as usize).map(|x| x + shift);
                if gap > 0.0 {
                    tritri::distance(&tc, &tp) < gap
                } else {
                    tritri::intersect(&tc, &tp)
                }
            });
            if hit {
                return Ok(false);
            }
        }
        for &(k, shift) in &near {
            // No surfaces cross: one node of each inside the other decides.
            let p = &self.placed[k];
            if let Some(m) = &p.mesh
                && winding_number(m, &p.positions, &(c.positions[0] - shift)).abs() > 0.5
            {
                return Ok(false);
            }
            if let Some(m) = &c.mesh
                && winding_number(m, &c.positions, &(p.positions[0] + shift)).abs() > 0.5
            {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// The shifts by whole periods (−1, 0, 1 along each periodic axis) at which a cell may
    /// meet another.
    fn images(&self) -> Vec<Vec3> {
        let mut out = vec![Vec3::zeros()];
        for (a, period) in self.periods.iter().enumerate() {
            if let Some(p) = period {
                out = out
                    .into_iter()
                    .flat_map(|s| {
                        [-1.0, 0.0, 1.0].map(|k| {
                            let mut s = s;
                            s[a] += k * p;
                            s
                        })
                    })
                    .collect();
            }
        }
        out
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
    /// Whether `p` lies inside, at least `gap` from the surface. The fluid's box is periodic
    /// (a cell may straddle its faces, as cells carried by the flow do): `p` is taken at its
    /// image in the box, and only the boundaries bound it.
    fn inside(&self, p: &Vec3, gap: f64) -> bool {
        let (lo, hi) = self.bounds();
        match self {
            Region::Box { .. } => (0..3).all(|a| p[a] - lo[a] >= gap && hi[a] - p[a] >= gap),
            Region::Fluid { size, shapes, .. } => {
                let q = Vec3::from_fn(|a, _| p[a].rem_euclid(size[a]));
                shapes
                    .iter()
                    .all(|s| s.distance(&q) >= gap.max(f64::MIN_POSITIVE))
            }
        }
    }

    /// Whether the region is the fluid's periodic box.
    fn periodic(&self) -> bool {
        matches!(self, Region::Fluid { .. })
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
