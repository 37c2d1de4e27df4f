//! Contact between objects in scenes (`interactions: [soft_sphere(..)]`, `[membrane_normal(..)]`):
//! two cells pressed into each other never interpenetrate at the scene's parameters (no node of
//! one inside the other, by the winding number of its mesh), while without the interaction the
//! same push drives them through each other; a coarse cell against a fine one is held apart by
//! `membrane_normal` but not by `soft_sphere` at the same cutoff; the plan gets the interaction
//! only with two objects or more.

use oif_core::measure::winding_number;
use oif_scenarios::{LoadOptions, Scene, SceneSource, load, runner};

fn scene(text: &str) -> Scene {
    load(
        &SceneSource::from_text("contact", text.to_string()),
        &LoadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// Two unit spheres (642 nodes each) 0.3 apart along x, each pushed towards the other by a
/// force `push` per node, relaxing under damped Verlet.
fn pressed(interactions: &str, push: f64, steps: u64) -> String {
    pressed_levels(interactions, push, steps, [3, 3])
}

/// [`pressed`] with the icosphere levels of the left and the right sphere.
fn pressed_levels(interactions: &str, push: f64, steps: u64, levels: [usize; 2]) -> String {
    let cell = |name: &str, x: f64, f: f64, level: usize| {
        format!(
            "(name: \"{name}\", mesh: icosphere(level: {level}), place: (translate: ({x}, 0.0, 0.0)),
              moduli: [stretching(ks: 1.0), bending(kb: 0.05), local_area_uniform(kal: 1.0),
                       volume_uniform(kv: 1.0), node_force(f: ({f}, 0.0, 0.0))])"
        )
    };
    format!(
        "(objects: [{}, {}], interactions: [{interactions}],
          integrator: verlet(damping: 1.0), dt: 0.01, stop: steps({steps}))",
        cell("left", -1.15, push, levels[0]),
        cell("right", 1.15, -push, levels[1])
    )
}

const CONTACT: &str = "soft_sphere(a: 0.0001, n: 1.2, cutoff: 0.15)";

/// The number of nodes of each object inside the other.
fn crossings(s: &Scene) -> usize {
    let x = &s.sim.particles().positions;
    let objs = s.sim.objects();
    let mut n = 0;
    for (a, b) in [(0, 1), (1, 0)] {
        let (ob, ra) = (&objs[b], objs[a].range.clone());
        let xb = &x[ob.range.clone()];
        n += x[ra]
            .iter()
            .filter(|p| winding_number(&ob.mesh, xb, p) > 0.5)
            .count();
    }
    n
}

#[test]
fn pressed_cells_stay_apart_with_contact_and_pass_through_without() {
    let mut with = scene(&pressed(CONTACT, 0.05, 600));
    let mut closest = f64::INFINITY;
    for _ in 0..12 {
        for _ in 0..50 {
            with.sim.step().unwrap_or_else(|u| panic!("{u}"));
        }
        assert_eq!(crossings(&with), 0, "step {}", with.sim.step_count());
        let x = &with.sim.particles().positions;
        let objs = with.sim.objects();
        let gap = x[objs[1].range.clone()]
            .iter()
            .map(|p| p.x)
            .fold(f64::INFINITY, f64::min)
            - x[objs[0].range.clone()]
                .iter()
                .map(|p| p.x)
                .fold(f64::NEG_INFINITY, f64::max);
        closest = closest.min(gap);
    }
    // The cells did meet: the push closed the 0.3 gap down to the contact's range.
    assert!(closest < 0.15, "closest approach {closest}");
    let energy = with.sim.interaction_energies();
    assert_eq!(energy.len(), 1);
    assert!(energy[0].1 > 0.0, "{energy:?}");

    // The same push without the interaction: the cells overlap (the test can fail).
    let mut without = scene(&pressed("", 0.05, 600));
    for _ in 0..600 {
        if without.sim.step().is_err() {
            break;
        }
    }
    let crossed = crossings(&without);
    eprintln!(
        "with contact: closest approach {closest:.4}; without: {crossed} nodes inside the other cell"
    );
    assert!(crossed > 10, "{crossed} crossings");
}

#[test]
fn the_plan_has_the_interaction_only_between_objects() {
    let two = scene(&pressed(CONTACT, 0.0, 1));
    let names = two.sim.plan().names();
    let i = names.iter().position(|n| n == "interactions/soft_sphere");
    let k = names.iter().position(|n| n == "integrate/verlet");
    assert!(matches!((i, k), (Some(i), Some(k)) if i < k), "{names:?}");
    let one = scene(&format!(
        "(objects: [(name: \"alone\", mesh: icosphere(level: 1), moduli: [stretching(ks: 1.0)])],
          interactions: [{CONTACT}], integrator: overdamped(gamma: 1.0), dt: 0.01, stop: steps(1))"
    ));
    assert!(
        !one.sim
            .plan()
            .names()
            .iter()
            .any(|n| n.starts_with("interactions/")),
        "{:?}",
        one.sim.plan().names()
    );
}

#[test]
fn bad_interaction_parameters_and_names_are_scene_errors() {
    for (entry, expect) in [
        ("soft_sphere(a: -1.0, n: 1.2, cutoff: 0.1)", "parameter `a`"),
        ("soft_sphere(a: 1.0, n: 1.2)", "cutoff"),
        ("glue(k: 1.0)", "soft_sphere"),
    ] {
        let text = pressed(entry, 0.0, 1);
        let err = load(
            &SceneSource::from_text("bad", text),
            &LoadOptions::default(),
        )
        .err()
        .unwrap_or_else(|| panic!("{entry} was accepted"))
        .to_string();
        assert!(err.contains(expect), "{entry}: {err}");
    }
}

#[test]
fn a_run_writes_the_interaction_energy() {
    let dir = std::env::temp_dir().join(format!("oif-contact-{}", std::process::id()));
    let mut s = scene(&pressed(CONTACT, 0.05, 600));
    runner::run(&mut s, Some(&dir), &mut |_, _| {}).unwrap();
    let series = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let header = series.lines().next().unwrap();
    let col = header
        .split(',')
        .position(|c| c == "interactions.energy.soft_sphere")
        .unwrap_or_else(|| panic!("{header}"));
    let last: f64 = series
        .lines()
        .last()
        .unwrap()
        .split(',')
        .nth(col)
        .unwrap()
        .parse()
        .unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let e = summary["interactions"][0]["energy"].as_f64().unwrap();
    assert!(e > 0.0 && (e - last).abs() <= 1e-12 * e, "{e} vs {last}");
    std::fs::remove_dir_all(&dir).ok();
}

const NORMAL: &str = "membrane_normal(a: 0.0001, n: 1.2, cutoff: 0.15)";

/// Steps `s` `steps` times, checking every 50 steps that no node is inside the other cell;
/// the closest approach of the two cells' x extents, or the step that failed.
fn press(s: &mut Scene, steps: u64) -> Result<f64, String> {
    let mut closest = f64::INFINITY;
    while s.sim.step_count() < steps {
        s.sim.step().map_err(|u| u.to_string())?;
        if s.sim.step_count().is_multiple_of(50) {
            let inside = crossings(s);
            if inside > 0 {
                return Err(format!(
                    "step {}: {inside} nodes inside the other cell",
                    s.sim.step_count()
                ));
            }
            let x = &s.sim.particles().positions;
            let objs = s.sim.objects();
            let lo = x[objs[1].range.clone()]
                .iter()
                .map(|p| p.x)
                .fold(f64::INFINITY, f64::min);
            let hi = x[objs[0].range.clone()]
                .iter()
                .map(|p| p.x)
                .fold(f64::NEG_INFINITY, f64::max);
            closest = closest.min(lo - hi);
        }
    }
    Ok(closest)
}

#[test]
fn pressed_cells_stay_apart_with_the_normal_contact_alone() {
    let mut with = scene(&pressed(NORMAL, 0.05, 600));
    let closest = press(&mut with, 600).unwrap_or_else(|e| panic!("{e}"));
    // The cells did meet: the push closed the 0.3 gap down to the contact's range.
    assert!(closest < 0.15, "closest approach {closest}");
    let energy = with.sim.interaction_energies();
    assert_eq!(energy[0].0, "membrane_normal");
    assert!(energy[0].1 > 0.0, "{energy:?}");
    eprintln!("membrane_normal, two 642-node spheres: closest approach {closest:.4}");
}

/// A coarse cell (icosphere level 0, 12 nodes, edges about 1.05, or level 1, 42 nodes, edges
/// about 0.6) pressed against a fine one (level 3, 642 nodes, edges about 0.15): the normal
/// contact at a cutoff of 0.15 holds the cells apart; node–node contact at the same parameters
/// lets the fine cell's nodes through the icosahedron's triangles, between their corners.
#[test]
fn a_coarse_cell_against_a_fine_one_is_held_by_the_normal_contact() {
    let steps = 600;
    let mut node_failed = Vec::new();
    for coarse in [0, 1] {
        let mut normal = scene(&pressed_levels(NORMAL, 0.05, steps, [coarse, 3]));
        let closest = press(&mut normal, steps).unwrap_or_else(|e| panic!("level {coarse}: {e}"));
        assert!(closest < 0.15, "level {coarse}: closest approach {closest}");
        let mut node = scene(&pressed_levels(CONTACT, 0.05, steps, [coarse, 3]));
        let outcome = press(&mut node, steps);
        eprintln!(
            "coarse level {coarse} against level 3: membrane_normal closest approach {closest:.4}; soft_sphere {outcome:?}"
        );
        node_failed.push(outcome.is_err());
    }
    assert_eq!(
        node_failed,
        [true, false],
        "soft_sphere failed at levels 0, 1"
    );
}

#[test]
fn the_normal_contact_is_listed_planned_and_checked() {
    let two = scene(&pressed(&format!("{CONTACT}, {NORMAL}"), 0.0, 1));
    let names = two.sim.plan().names();
    let a = names.iter().position(|n| n == "interactions/soft_sphere");
    let b = names
        .iter()
        .position(|n| n == "interactions/membrane_normal");
    assert!(matches!((a, b), (Some(a), Some(b)) if a < b), "{names:?}");
    for (entry, expect) in [
        (
            "membrane_normal(a: 1.0, n: 0.0, cutoff: 0.1)",
            "parameter `n`",
        ),
        (
            "membrane_normal(a: 1.0, n: 1.2, cutoff: 0.1, k: 2.0)",
            "Unexpected field named `k`",
        ),
    ] {
        let err = load(
            &SceneSource::from_text("bad", pressed(entry, 0.0, 1)),
            &LoadOptions::default(),
        )
        .err()
        .unwrap_or_else(|| panic!("{entry} was accepted"))
        .to_string();
        assert!(err.contains(expect), "{entry}: {err}");
    }
}
