//! Only what the scene calls for: the plan holds exactly the effects a scene needs, the step
//! runs exactly those (captured `tracing` spans and per-effect counters), and object
//! reductions are the union of the moduli's declared needs.

use oif_core::Needs;
use oif_scenarios::plan::{EffectKind, Stage};
use oif_scenarios::{LoadOptions, Scene, SceneSource, load};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use tracing::field::{Field, Visit};
use tracing_subscriber::layer::{Context, Layer, SubscriberExt};

fn scene(objects: &str) -> Scene {
    let text = format!(
        "(objects: [{objects}], integrator: overdamped(gamma: 1.0), dt: 0.01, stop: steps(5))"
    );
    load(
        &SceneSource::from_text("test", text),
        &LoadOptions::default(),
    )
    .unwrap()
}

/// Counts `effect` spans by their `name` field.
#[derive(Clone, Default)]
struct Spans(Arc<Mutex<BTreeMap<String, usize>>>);

struct NameField(Option<String>);

impl Visit for NameField {
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "name" {
            self.0 = Some(value.to_owned());
        }
    }
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "name" {
            self.0 = Some(format!("{value:?}"));
        }
    }
}

impl<S: tracing::Subscriber> Layer<S> for Spans {
    fn on_new_span(
        &self,
        attrs: &tracing::span::Attributes<'_>,
        _id: &tracing::span::Id,
        _ctx: Context<'_, S>,
    ) {
        if attrs.metadata().name() == "effect" {
            let mut v = NameField(None);
            attrs.record(&mut v);
            *self
                .0
                .lock()
                .unwrap()
                .entry(v.0.unwrap_or_default())
                .or_default() += 1;
        }
    }
}

#[test]
fn a_local_area_scene_computes_nothing_else() {
    let spans = Spans::default();
    let subscriber = tracing_subscriber::registry().with(spans.clone());
    let mut s = tracing::subscriber::with_default(subscriber, || {
        let mut s = scene(
            "(name: \"cell\", mesh: icosphere(level: 1), deform: [scale(factors: (1.2, 1.0, 0.9))], moduli: [local_area_uniform(kal: 1.0)])",
        );
        for _ in 0..5 {
            s.sim.step().unwrap();
        }
        s
    });
    assert_eq!(
        s.sim.plan().names(),
        ["cell/triangles[local_area_uniform]", "integrate/overdamped"]
    );
    // Initial forces once, then one force pass per step; the integrator once per step.
    assert_eq!(s.sim.effect_runs(), [6, 5]);
    let seen = spans.0.lock().unwrap().clone();
    let names: Vec<&str> = seen.keys().map(String::as_str).collect();
    assert_eq!(
        names,
        ["cell/triangles[local_area_uniform]", "integrate/overdamped"]
    );
    assert_eq!(seen["cell/triangles[local_area_uniform]"], 6);
    // Drift and kick each open the integrator's span.
    assert_eq!(seen["integrate/overdamped"], 10);
    // And the object's reductions were never computed.
    assert_eq!(s.sim.objects()[0].quantities.present(), Needs::NONE);
    s.sim.step().unwrap();
    assert_eq!(s.sim.objects()[0].quantities.present(), Needs::NONE);
}

/// A step with parallel work runs on a rayon worker thread (`Simulation::step`): its effect
/// spans must still reach the caller's subscriber, and forces must not depend on where the
/// step ran.
#[test]
fn a_large_object_steps_on_a_worker_and_its_spans_still_reach_the_caller() {
    let big = "(name: \"cell\", mesh: icosphere(level: 5), deform: [scale(factors: (1.1, 1.0, 0.95))], moduli: [local_area_proportional(kal: 1.0), stretching(ks: 1.0)])";
    let spans = Spans::default();
    let subscriber = tracing_subscriber::registry().with(spans.clone());
    let mut s = tracing::subscriber::with_default(subscriber, || {
        // This test thread is not a rayon worker, so the steps hop to the global pool.
        let mut s = scene(big);
        for _ in 0..3 {
            s.sim.step().unwrap();
        }
        s
    });
    let seen = spans.0.lock().unwrap().clone();
    assert_eq!(seen["cell/triangles[local_area_proportional]"], 4);
    assert_eq!(seen["cell/edges[stretching]"], 4);
    // The same steps on this thread inside a one-thread pool give the same bits.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut t = scene(big);
    one.install(|| {
        for _ in 0..3 {
            t.sim.step().unwrap();
        }
    });
    s.sim.step().unwrap();
    one.install(|| t.sim.step().unwrap());
    assert!(s.sim.particles().positions == t.sim.particles().positions);
    assert!(s.sim.particles().forces == t.sim.particles().forces);
}

#[test]
fn reductions_are_the_union_of_the_declared_needs_per_object() {
    let s = scene(
        "(name: \"a\", mesh: icosphere(level: 1), moduli: [local_area_proportional(kal: 1.0), stretching(ks: 1.0)]), \
         (name: \"b\", mesh: icosphere(level: 1), moduli: [global_area_proportional(kag: 1.0), volume_uniform(kv: 1.0)]), \
         (name: \"c\", mesh: icosphere(level: 1), moduli: [volume_proportional(kv: 1.0)])",
    );
    let plan = s.sim.plan();
    assert_eq!(
        plan.names(),
        [
            "a/triangles[local_area_proportional]",
            "a/edges[stretching]",
            "b/quantities",
            "b/triangles[global_area_proportional+volume_uniform]",
            "c/quantities",
            "c/volume_proportional",
            "integrate/overdamped",
        ]
    );
    let needs: Vec<Needs> = plan
        .effects()
        .iter()
        .filter_map(|e| match e.kind {
            EffectKind::Quantities { needs, .. } => Some(needs),
            _ => None,
        })
        .collect();
    assert_eq!(
        needs[0],
        Needs {
            area: true,
            volume: true,
            centroid: false,
            velocities: false
        }
    );
    assert!(needs[1].volume && needs[1].centroid && !needs[1].area);
    assert_eq!(s.sim.objects()[0].quantities.present(), Needs::NONE);
    assert_eq!(s.sim.objects()[1].quantities.present(), needs[0]);
}

/// The initial forces of a scene of one object (computed when the scene is built).
fn initial_forces(moduli: &str) -> Vec<oif_core::Vec3> {
    let s = scene(&format!(
        "(name: \"a\", mesh: icosphere(level: 1), deform: [scale(factors: (1.2, 1.0, 0.9))], moduli: [{moduli}])"
    ));
    s.sim.particles().forces.clone()
}

fn assert_same_forces(a: &[oif_core::Vec3], b: &[oif_core::Vec3]) {
    let scale = b.iter().map(|f| f.norm()).fold(0.0, f64::max);
    assert!(scale > 1e-3, "the deformation makes forces ({scale})");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).norm() <= 1e-12 * scale, "node {i}: {x:?} vs {y:?}");
    }
}

#[test]
fn the_same_element_law_twice_shares_one_pass_and_both_act() {
    let s = scene(
        "(name: \"a\", mesh: tetrahedron, moduli: [local_area_uniform(kal: 1.0), local_area_uniform(kal: 2.0)])",
    );
    assert_eq!(
        s.sim.plan().names(),
        [
            "a/triangles[local_area_uniform+local_area_uniform]",
            "integrate/overdamped"
        ]
    );
    // Both laws of the pass add their forces: the pair acts as one law of the summed stiffness.
    assert_same_forces(
        &initial_forces("local_area_uniform(kal: 1.0), local_area_uniform(kal: 1.0)"),
        &initial_forces("local_area_uniform(kal: 2.0)"),
    );
}

#[test]
fn the_same_alone_modulus_twice_gets_distinct_effect_names_and_both_act() {
    let s = scene(
        "(name: \"a\", mesh: tetrahedron, moduli: [volume_proportional(kv: 1.0), volume_proportional(kv: 2.0)])",
    );
    assert_eq!(
        s.sim.plan().names(),
        [
            "a/quantities",
            "a/volume_proportional",
            "a/volume_proportional#2",
            "integrate/overdamped"
        ]
    );
    assert_same_forces(
        &initial_forces("volume_proportional(kv: 1.0), volume_proportional(kv: 1.0)"),
        &initial_forces("volume_proportional(kv: 2.0)"),
    );
}

const FLUID: &str = "fluid: (grid: (4, 6, 4), agrid: 1.0, tau: 0.1, density: 1.0, kinematic_viscosity: 1.0, body_force_density: (0.01, 0.0, 0.0)), \
                     boundaries: [(shape: wall(normal: (0.0, 1.0, 0.0), offset: 1.0)), (shape: wall(normal: (0.0, -1.0, 0.0), offset: -5.0))]";

fn load_text(text: String) -> Scene {
    load(
        &SceneSource::from_text("test", text),
        &LoadOptions::default(),
    )
    .unwrap()
}

#[test]
fn a_fluid_only_scene_runs_the_lb_effect_and_nothing_else() {
    let spans = Spans::default();
    let subscriber = tracing_subscriber::registry().with(spans.clone());
    let s = tracing::subscriber::with_default(subscriber, || {
        let mut s = load_text(format!("({FLUID}, stop: steps(5))"));
        for _ in 0..5 {
            s.sim.step().unwrap();
        }
        s
    });
    assert_eq!(s.sim.plan().names(), ["fluid/lb"]);
    assert_eq!(
        s.sim.plan().effects()[0].kind,
        EffectKind::Fluid { every: 1 }
    );
    assert_eq!(s.sim.effect_runs(), [5]);
    let seen = spans.0.lock().unwrap().clone();
    assert_eq!(seen.keys().collect::<Vec<_>>(), ["fluid/lb"]);
    assert_eq!(seen["fluid/lb"], 5);
    assert_eq!(s.sim.fluid().unwrap().lattice.steps(), 5);
    // dt defaults to the LB step.
    assert_eq!(s.sim.dt(), 0.1);
}

#[test]
fn objects_and_a_fluid_step_side_by_side_at_their_own_rates() {
    let mut s = load_text(format!(
        "(objects: [(name: \"cell\", mesh: icosphere(level: 1), deform: [scale(factors: (1.2, 1.0, 0.9))], moduli: [local_area_uniform(kal: 1.0)])], \
         integrator: overdamped(gamma: 1.0), dt: 0.025, {FLUID}, stop: steps(8))"
    ));
    assert_eq!(
        s.sim.plan().names(),
        [
            "cell/triangles[local_area_uniform]",
            "integrate/overdamped",
            "fluid/lb"
        ]
    );
    assert_eq!(
        s.sim.plan().effects()[2].kind,
        EffectKind::Fluid { every: 4 }
    );
    // A step: drift, the guard, zero forces, the forces, kick (drift and kick are the two
    // phases of `integrate/overdamped`), the fluid. Set-up computes the initial forces.
    assert_eq!(
        s.sim.plan().stages(),
        [
            Stage::Drift(1),
            Stage::CheckMoves,
            Stage::ZeroForces,
            Stage::Run(0),
            Stage::Kick(1),
            Stage::Run(2)
        ]
    );
    assert_eq!(s.sim.plan().setup(), [Stage::ZeroForces, Stage::Run(0)]);
    assert!(!s.sim.plan().writes_into_fluid());
    for _ in 0..8 {
        s.sim.step().unwrap();
    }
    // tau = 4 dt: two LB steps in eight scene steps.
    assert_eq!(s.sim.effect_runs(), [9, 8, 2]);
    assert_eq!(s.sim.fluid().unwrap().lattice.steps(), 2);
    assert!(
        s.notices.iter().any(|n| n.contains("without coupling")),
        "{:?}",
        s.notices
    );
}

#[test]
fn a_membrane_scene_has_no_fluid_effect() {
    let s = scene("(name: \"cell\", mesh: tetrahedron, moduli: [local_area_uniform(kal: 1.0)])");
    assert!(s.sim.fluid().is_none());
    assert!(
        s.sim
            .plan()
            .effects()
            .iter()
            .all(|e| !matches!(e.kind, EffectKind::Fluid { .. }) && e.name != "fluid/lb")
    );
}
