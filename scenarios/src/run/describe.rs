//! The reports of `oif check` and `oif plan` as text, built from a loaded scene, so that the
//! binary, the tests and other front ends print the same lines.

use crate::loaded::Scene;
use crate::meshes::MeshDir;
use crate::plan;
use crate::simulation::Simulation;
use std::fmt::Write;

/// `writeln!` into a `String`, which cannot fail.
macro_rules! w {
    ($out:expr, $($arg:tt)*) => {{
        let _ = writeln!($out, $($arg)*);
    }};
}

/// Consecutive objects that are copies of one template and run the same effects (the same
/// moduli, walls and loads): the reports print them once, as `FIRST..LAST (N copies of
/// `TEMPLATE`)`, unless asked for every object.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ObjectRun {
    /// The objects, by index.
    pub objects: std::ops::Range<usize>,
    /// Their template (`None` for a written-out object, alone in its run).
    pub template: Option<String>,
}

impl ObjectRun {
    /// How the reports name the run's objects: the object's name alone, else
    /// `FIRST..LAST (N copies of `TEMPLATE`)`.
    pub fn label(&self, sim: &Simulation) -> String {
        self.named(sim, "")
    }

    /// [`ObjectRun::label`] with the names in backticks: `` `a` `` or
    /// `` `FIRST`..`LAST` (N copies of `TEMPLATE`) ``.
    pub fn quoted(&self, sim: &Simulation) -> String {
        self.named(sim, "`")
    }

    fn named(&self, sim: &Simulation, q: &str) -> String {
        let objects = sim.objects();
        let first = &objects[self.objects.start].name;
        match (&self.template, self.objects.len()) {
            (Some(t), n) if n > 1 => {
                let last = &objects[self.objects.end - 1].name;
                format!("{q}{first}{q}..{q}{last}{q} ({n} copies of `{t}`)")
            }
            _ => format!("{q}{first}{q}"),
        }
    }
}

/// The objects of `sim` in runs ([`ObjectRun`]); with `every`, one run per object.
pub fn object_runs(sim: &Simulation, every: bool) -> Vec<ObjectRun> {
    let objects = sim.objects();
    // Each object's effects, named without the object's name.
    let mut suffixes: Vec<Vec<&str>> = vec![Vec::new(); objects.len()];
    for e in sim.plan().effects() {
        if let Some(o) = e.kind.object()
            && let Some(rest) = e.name.strip_prefix(objects[o].name.as_str())
        {
            suffixes[o].push(rest);
        }
    }
    let mut runs: Vec<ObjectRun> = Vec::new();
    for (o, obj) in objects.iter().enumerate() {
        if let Some(r) = runs.last_mut()
            && !every
            && obj.template.is_some()
            && r.template == obj.template
            && suffixes[r.objects.start] == suffixes[o]
            && objects[r.objects.start].mesh.nodes() == obj.mesh.nodes()
        {
            r.objects.end = o + 1;
            continue;
        }
        runs.push(ObjectRun {
            objects: o..o + 1,
            template: obj.template.clone(),
        });
    }
    runs
}

/// What `oif check` says of `scene` before its stability analysis and run-time prediction: that
/// it is valid, the mesh folder `meshes` its `@meshes/` paths used (when they did), its units,
/// plan, memory, fluid, objects and time step; the copies of a template once per run of them
/// ([`object_runs`]) unless `every` object is asked for.
pub fn check(scene: &Scene, meshes: Option<&MeshDir>, every: bool) -> String {
    let mut out = String::new();
    w!(out, "scene `{}` ({}) is valid", scene.name, scene.file);
    if let Some(dir) = meshes {
        w!(out, "meshes: @meshes/ is {}", dir.describe());
    }
    if !scene.description.is_empty() {
        w!(out, "  {}", scene.description);
    }
    let u = &scene.units;
    match scene.sim.fluid() {
        None => w!(
            out,
            "units: length {}, time {}, mass {} (membrane-only scene: no conversion to lattice units)",
            u.length,
            u.time,
            u.mass
        ),
        Some(f) => {
            let p = f.lattice.params();
            let (a, t) = (p.agrid, p.tau);
            w!(
                out,
                "units: length {}, time {}, mass {}; the fluid's lattice units: length agrid = {a} {}, time tau = {t} {}, mass kept",
                u.length,
                u.time,
                u.mass,
                u.length,
                u.time
            );
            w!(
                out,
                "  x_lb = x / {a}, u_lb = u × {:.6e}, nu_lb = nu × {:.6e}, rho_lb = rho × {:.6e}, f_lb = f × {:.6e} (force density)",
                t / a,
                t / (a * a),
                a * a * a,
                t * t * a * a
            );
        }
    }
    out.push_str(&plan(scene, every));
    if let Some(p) = &scene.protocol {
        w!(
            out,
            "protocol (each from the first step whose start time reaches it):"
        );
        for e in p.events(None, f64::INFINITY) {
            w!(out, "  {e}");
        }
    }
    w!(out, "memory: {}", scene.memory);
    let runs = object_runs(&scene.sim, every);
    if let Some(f) = scene.sim.fluid() {
        let _ = write!(out, "{}", f.report);
        if !scene.sim.objects().is_empty() {
            match scene.sim.coupling() {
                None => {
                    w!(
                        out,
                        "  the objects run side by side with the fluid, without coupling"
                    )
                }
                Some(c) => w!(
                    out,
                    "  coupling: {}, {} membrane step(s) per LB step (lb_every = tau / dt), each spreading 1/{} of its force",
                    c.label(),
                    f.every,
                    f.every
                ),
            }
            if let Some(gamma) = scene.sim.coupling().and_then(|c| c.friction()) {
                let objects = scene.sim.objects();
                for r in split_by(&runs, |o| {
                    (gamma * scene.sim.dt() / objects[o].mass).to_bits()
                }) {
                    w!(
                        out,
                        "  object {}: γ·dt/m = {:.4} (non-oscillatory below 1, unstable from 2)",
                        r.quoted(&scene.sim),
                        gamma * scene.sim.dt() / objects[r.objects.start].mass
                    );
                }
            }
        }
    }
    let carried = scene.sim.coupling().is_some_and(|c| c.carries_nodes());
    let objects = scene.sim.objects();
    // NOTE: copies at other scales or masses differ in stiffness or mass: lines of their own
    let same = |o: usize| {
        let obj = &objects[o];
        (format!("{:.4e}", obj.node_stiffness()), obj.mass.to_bits())
    };
    for r in split_by(&runs, same) {
        let o = &objects[r.objects.start];
        w!(
            out,
            "object {}: {} nodes, {} triangles, node stiffness ≈ {:.4e}, {}",
            r.quoted(&scene.sim),
            o.mesh.nodes(),
            o.mesh.triangles().len(),
            o.node_stiffness(),
            if carried {
                "massless nodes (carried by the fluid)".to_string()
            } else {
                format!("mass {}", o.mass)
            }
        );
    }
    match scene.sim.stable_dt() {
        None if scene.sim.objects().is_empty() => {
            w!(out, "time step: dt = {} (the LB step)", scene.sim.dt())
        }
        None => w!(
            out,
            "time step: dt = {}; the nodes are massless and move with the fluid, so no particle-integrator bound applies (the fluid's Mach estimate above and the blow-up guard watch the run)",
            scene.sim.dt()
        ),
        Some(stable) => w!(
            out,
            "time step: dt = {}, estimated stable dt ≈ {:.4e} ({})",
            scene.sim.dt(),
            stable,
            scene.sim.integrator().name()
        ),
    }
    out
}

/// `runs` split further where `key` of consecutive objects differs.
fn split_by<K: PartialEq>(runs: &[ObjectRun], key: impl Fn(usize) -> K) -> Vec<ObjectRun> {
    let mut out = Vec::new();
    for r in runs {
        let mut start = r.objects.start;
        for o in r.objects.clone().skip(1) {
            if key(o) != key(start) {
                out.push(ObjectRun {
                    objects: start..o,
                    template: r.template.clone(),
                });
                start = o;
            }
        }
        out.push(ObjectRun {
            objects: start..r.objects.end,
            template: r.template.clone(),
        });
    }
    out
}

/// `oif plan`: the effects each step runs, in order, and the stop rule; the effects of a run
/// of copies of a template ([`object_runs`]) once, unless `every` object is asked for.
pub fn plan(scene: &Scene, every: bool) -> String {
    let mut out = String::new();
    w!(out, "plan (each step, in order):");
    let k = scene.sim.plan().forces_every();
    if k > 1 {
        w!(
            out,
            "  zero forces, at steps 0, {k}, {}, ..; the {} steps between apply the forces held from the last of them (forces_every: {k})",
            2 * k,
            k - 1
        );
    } else if !scene.sim.objects().is_empty() {
        w!(out, "  zero forces");
    }
    let objects = scene.sim.objects();
    let runs = object_runs(&scene.sim, every);
    let mut run_of = vec![0; objects.len()];
    for (i, r) in runs.iter().enumerate() {
        run_of[r.objects.clone()].fill(i);
    }
    // An object's effects are listed under its run's label, for the run's first object only.
    let shown: Vec<(String, &plan::Effect)> = scene
        .sim
        .plan()
        .effects()
        .iter()
        .filter_map(|e| match e.kind.object() {
            None => Some((e.name.clone(), e)),
            Some(o) => {
                let r = &runs[run_of[o]];
                (r.objects.start == o).then(|| {
                    let rest = e.name.strip_prefix(objects[o].name.as_str()).unwrap_or("");
                    (format!("{}{rest}", r.label(&scene.sim)), e)
                })
            }
        })
        .collect();
    // Pass names list their moduli and can be long: align the descriptions past the longest.
    let w = shown
        .iter()
        .map(|(n, _)| n.chars().count() + 2)
        .fold(40, usize::max);
    for (name, e) in shown {
        let what = match &e.kind {
            plan::EffectKind::Quantities { needs, .. } => {
                format!("reductions: {}", plan::describe_needs(*needs))
            }
            plan::EffectKind::Forces { .. } => "forces".to_string(),
            plan::EffectKind::Walls { .. } => "repulsion from the boundaries".to_string(),
            plan::EffectKind::Interaction { .. } => {
                "forces between nodes of different objects".to_string()
            }
            plan::EffectKind::Coupling { half } => {
                let c = scene
                    .sim
                    .coupling()
                    .expect("a coupling effect has a coupling");
                match (half, c.carries_nodes()) {
                    (plan::CouplingHalf::Exchange, true) => {
                        format!("spread the node forces onto the fluid: {}", c.label())
                    }
                    (plan::CouplingHalf::Exchange, false) => format!(
                        "drag γ(u − v) on the nodes, its opposite spread onto the fluid: {}",
                        c.label()
                    ),
                    (plan::CouplingHalf::Carry, _) => {
                        "move the nodes with the interpolated fluid velocity".to_string()
                    }
                }
            }
            plan::EffectKind::Integrate => "move particles".to_string(),
            plan::EffectKind::Fluid { every } => format!(
                "collide and stream the fluid{}",
                if *every == 1 {
                    String::new()
                } else {
                    format!(" (every {every} steps)")
                }
            ),
        };
        let held = matches!(
            e.kind,
            plan::EffectKind::Quantities { .. }
                | plan::EffectKind::Forces { .. }
                | plan::EffectKind::Walls { .. }
                | plan::EffectKind::Interaction { .. }
        );
        let what = if held && k > 1 {
            format!("{what} (every {k} steps, held between)")
        } else {
            what
        };
        w!(out, "  {name:<w$}{what}");
    }
    let s = &scene.stop;
    match (s.max_force, s.max_velocity) {
        (None, None) => w!(out, "stop: after {} steps", s.max_steps),
        (f, v) => w!(
            out,
            "stop: converged when{}{} (at most {} steps)",
            f.map_or(String::new(), |t| format!(" max|F| < {t:e}")),
            v.map_or(String::new(), |t| format!(" max|v| < {t:e}")),
            s.max_steps
        ),
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{LoadOptions, SceneSource, load};

    #[test]
    fn the_check_report_holds_the_plan_and_names_the_mesh_folder_only_when_asked() {
        let src = SceneSource::find("espresso/motivation").unwrap();
        let scene = load(&src, &LoadOptions::default()).unwrap();
        let dir = MeshDir::built_in();
        let text = check(&scene, Some(&dir), false);
        assert!(
            text.starts_with(
                "scene `espresso/motivation` (builtin:espresso/motivation) is valid\n"
            ),
            "{text}"
        );
        assert!(
            text.contains("meshes: @meshes/ is the built-in meshes"),
            "{text}"
        );
        // The plan's report is a part of the check's, line for line.
        assert!(text.contains(&plan(&scene, false)), "{text}");
        assert!(plan(&scene, false).starts_with("plan (each step, in order):\n"));
        let last = text.lines().last().unwrap();
        assert!(last.starts_with("time step: dt = "), "{last}");
        assert!(!check(&scene, None, false).contains("meshes:"));
    }
}
