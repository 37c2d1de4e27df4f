//! Templates and seeding (`templates`, `seeding` in a scene; `oif_scenarios::seeding`):
//! copies of a template run with the bits of the same objects written out in full and share
//! one topology and layout; seeding is deterministic, keeps its cells apart by the gap and
//! inside the region, names them `PREFIX_0001`.., and says how far it got when it cannot
//! place them all.

use oif_core::Vec3;
use oif_core::measure::winding_number;
use oif_core::neighbors::CellList;
use oif_scenarios::{LoadOptions, Scene, SceneSource, load};
use std::sync::Arc;

fn scene(text: &str) -> Scene {
    load(
        &SceneSource::from_text("templates", text.to_string()),
        &LoadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

const MODULI: &str = "[stretching(ks: 1.0), bending(kb: 0.05), local_area_uniform(kal: 1.0),
                       global_area_uniform(kag: 1.0), volume_uniform(kv: 1.0)]";

/// Three placements: (rotation, translation, scale).
const PLACES: [&str; 3] = [
    "(translate: (0.0, 0.0, 0.0))",
    "(rotate: (axis: (1.0, 2.0, 0.5), degrees: 37.0), translate: (3.1, 0.2, -0.4))",
    "(scale: (1.2, 0.9, 1.0), rotate: (axis: (0.0, 0.0, 1.0), degrees: 90.0), translate: (-2.9, 0.1, 0.3))",
];

fn tail() -> &'static str {
    "integrator: verlet(damping: 0.5), dt: 0.01, stop: steps(30),
     record: (vtk: false)"
}

/// The three cells as copies of one template.
fn copies() -> String {
    let objs: Vec<String> = PLACES
        .iter()
        .enumerate()
        .map(|(k, p)| {
            format!("(name: \"c{k}\", template: \"cell\", place: {p}, deform: [scale(factors: (1.1, 1.0, 0.95))])")
        })
        .collect();
    format!(
        "(templates: {{ \"cell\": (mesh: ellipsoid(level: 2, axes: (1.0, 0.8, 0.6)), moduli: {MODULI}, mass: 0.7) }},
          objects: [{}], {})",
        objs.join(", "),
        tail()
    )
}

/// The same cells written out in full.
fn written_out() -> String {
    let objs: Vec<String> = PLACES
        .iter()
        .enumerate()
        .map(|(k, p)| {
            format!(
                "(name: \"c{k}\", mesh: ellipsoid(level: 2, axes: (1.0, 0.8, 0.6)), place: {p},
                  deform: [scale(factors: (1.1, 1.0, 0.95))], moduli: {MODULI}, mass: 0.7)"
            )
        })
        .collect();
    format!("(objects: [{}], {})", objs.join(", "), tail())
}

fn bits(s: &Scene) -> Vec<u64> {
    let p = s.sim.particles();
    p.positions
        .iter()
        .chain(&p.velocities)
        .chain(&p.forces)
        .flat_map(|v| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
        .collect()
}

#[test]
fn copies_of_a_template_run_with_the_bits_of_the_objects_written_out() {
    let (mut a, mut b) = (scene(&copies()), scene(&written_out()));
    assert_eq!(bits(&a), bits(&b), "the initial state differs");
    for _ in 0..30 {
        a.sim.step().unwrap_or_else(|u| panic!("{u}"));
        b.sim.step().unwrap_or_else(|u| panic!("{u}"));
    }
    assert_eq!(bits(&a), bits(&b));
    for (x, y) in a.sim.objects().iter().zip(b.sim.objects()) {
        assert_eq!(x.mass, y.mass);
        assert_eq!(x.rest.edge_lengths, y.rest.edge_lengths);
    }
}

#[test]
fn copies_at_one_scale_share_topology_and_layout_and_a_written_out_object_does_not() {
    let text = copies().replace(
        "objects: [",
        &format!(
            "objects: [(name: \"alone\", mesh: ellipsoid(level: 2, axes: (1.0, 0.8, 0.6)), place: (translate: (0.0, 4.0, 0.0)), moduli: {MODULI}), "
        ),
    );
    let s = scene(&text);
    let o = s.sim.objects();
    assert_eq!(o[0].name, "alone");
    // c0 and c1 have the unit scale; c2 its own.
    assert!(Arc::ptr_eq(&o[1].mesh, &o[2].mesh));
    assert!(Arc::ptr_eq(
        o[1].forces.shared_layout(),
        o[2].forces.shared_layout()
    ));
    assert!(!Arc::ptr_eq(&o[1].mesh, &o[3].mesh));
    assert!(!Arc::ptr_eq(&o[0].mesh, &o[1].mesh));
    assert!(!Arc::ptr_eq(
        o[0].forces.shared_layout(),
        o[1].forces.shared_layout()
    ));
    assert_eq!(Arc::strong_count(&o[1].mesh), 2);
    // Each copy its own particles.
    assert_ne!(o[1].range, o[2].range);
    assert_eq!(o[1].range.len(), o[2].range.len());
}

/// 14 unit balls (162 nodes) seeded in a box or a channel between two walls.
fn seeded(seed: u64, region: &str, fluid: &str) -> String {
    format!(
        "(templates: {{ \"ball\": (mesh: icosphere(level: 2), moduli: [stretching(ks: 1.0), volume_uniform(kv: 1.0)]) }},
          seeding: [(template: \"ball\", prefix: \"b\", count: 14, region: {region}, gap: 0.4, seed: {seed})],
          {fluid}
          integrator: overdamped(gamma: 1.0), dt: 0.01, stop: steps(1), record: (vtk: false))"
    )
}

const BOX: &str = "box(lower: (0.0, 0.0, 0.0), upper: (9.0, 8.0, 7.0))";

#[test]
fn seeding_is_deterministic_and_the_seed_decides() {
    let a = scene(&seeded(7, BOX, ""));
    let b = scene(&seeded(7, BOX, ""));
    let c = scene(&seeded(8, BOX, ""));
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
    let names: Vec<&str> = a.sim.objects().iter().map(|o| o.name.as_str()).collect();
    assert_eq!(names.len(), 14);
    assert_eq!(names[0], "b_0001");
    assert_eq!(names[13], "b_0014");
}

/// The smallest distance between nodes of different objects, and the number of nodes of one
/// object inside another.
fn apart(s: &Scene) -> (f64, usize) {
    let x = &s.sim.particles().positions;
    let objs = s.sim.objects();
    let mut owner = vec![0usize; x.len()];
    for (k, o) in objs.iter().enumerate() {
        owner[o.range.clone()].fill(k);
    }
    let mut cells = CellList::new(2.0, [None; 3]).unwrap();
    cells.rebuild(x).unwrap();
    let mut min = f64::INFINITY;
    for i in 0..x.len() {
        cells.for_each_neighbor(x, i, |j, _, r2| {
            if owner[i] != owner[j] {
                min = min.min(r2.sqrt());
            }
        });
    }
    let mut inside = 0;
    for a in objs {
        for b in objs {
            if std::ptr::eq(a, b) || (a.initial_centroid - b.initial_centroid).norm() > 2.5 {
                continue;
            }
            let xb = &x[b.range.clone()];
            inside += x[a.range.clone()]
                .iter()
                .filter(|p| winding_number(&b.mesh, xb, p).abs() > 0.5)
                .count();
        }
    }
    (min, inside)
}

#[test]
fn seeded_cells_keep_the_gap_and_stay_in_the_box() {
    let s = scene(&seeded(1, BOX, ""));
    let (min, inside) = apart(&s);
    assert!(min >= 0.4, "two cells are {min} apart");
    assert_eq!(inside, 0);
    let hi = Vec3::new(9.0, 8.0, 7.0);
    for p in &s.sim.particles().positions {
        for a in 0..3 {
            assert!(
                p[a] >= 0.4 && hi[a] - p[a] >= 0.4,
                "node {p:?} outside the box"
            );
        }
    }
}

#[test]
fn seeded_cells_stay_in_the_fluid_between_walls() {
    // Solid where y < 2 and where y > 12 (in a 10 × 14 × 8 lattice of spacing 1).
    let fluid =
        "fluid: (grid: (10, 14, 8), agrid: 1.0, tau: 0.01, density: 1.0, kinematic_viscosity: 1.0),
                 boundaries: [(shape: wall(normal: (0.0, 1.0, 0.0), offset: 2.0)),
                              (shape: wall(normal: (0.0, -1.0, 0.0), offset: -12.0))],";
    let s = scene(&seeded(5, "fluid", fluid));
    let (min, inside) = apart(&s);
    assert!(min >= 0.4, "two cells are {min} apart");
    assert_eq!(inside, 0);
    for p in &s.sim.particles().positions {
        assert!(
            p.y >= 2.4 && p.y <= 11.6,
            "node {p:?} within the gap of a wall"
        );
        // Periodic along x and z: a cell may straddle the box's faces there.
    }
}

#[test]
fn an_unreachable_fraction_is_refused_with_the_count_reached() {
    let text = seeded(2, BOX, "")
        .replace("count: 14", "volume_fraction: 0.5")
        .replace("gap: 0.4", "gap: 0.4, attempts: 200");
    let e = load(
        &SceneSource::from_text("templates", text),
        &LoadOptions::default(),
    )
    .expect_err("a fraction of 0.5 of unit balls cannot be seeded at random");
    let msg = e.to_string();
    let number = |after: &str| -> u64 {
        msg.split(after)
            .nth(1)
            .and_then(|r| r.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no number after {after:?} in {msg}"))
    };
    let (placed, asked) = (number("placed "), number(" of "));
    // 0.5 of the box's 504 over the level-2 icosphere's volume of 4.05.
    assert_eq!(asked, 62, "{msg}");
    assert!(placed > 10 && placed < asked, "{msg}");
    assert!(msg.contains("of 0.5000 asked"), "{msg}");
}
