//! The reports of `oif check` and `oif plan` as text, built from a loaded scene, so that the
//! binary, the tests and other front ends print the same lines.

use crate::loaded::Scene;
use crate::meshes::MeshDir;
use crate::plan;
use std::fmt::Write;

/// `writeln!` into a `String`, which cannot fail.
macro_rules! w {
    ($out:expr, $($arg:tt)*) => {{
        let _ = writeln!($out, $($arg)*);
    }};
}

/// What `oif check` says of `scene` before its stability analysis and run-time prediction: that
/// it is valid, the mesh folder `meshes` its `@meshes/` paths used (when they did), its units,
/// plan, memory, fluid, objects and time step.
pub fn check(scene: &Scene, meshes: Option<&MeshDir>) -> String {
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
    out.push_str(&plan(scene));
    w!(out, "memory: {}", scene.memory);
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
                for o in scene.sim.objects() {
                    w!(
                        out,
                        "  object `{}`: γ·dt/m = {:.4} (non-oscillatory below 1, unstable from 2)",
                        o.name,
                        gamma * scene.sim.dt() / o.mass
                    );
                }
            }
        }
    }
    let carried = scene.sim.coupling().is_some_and(|c| c.carries_nodes());
    for o in scene.sim.objects() {
        w!(
            out,
            "object `{}`: {} nodes, {} triangles, node stiffness ≈ {:.4e}, {}",
            o.name,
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

/// `oif plan`: the effects each step runs, in order, and the stop rule.
pub fn plan(scene: &Scene) -> String {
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
    let effects = scene.sim.plan().effects();
    // Pass names list their moduli and can be long: align the descriptions past the longest.
    let w = effects
        .iter()
        .map(|e| e.name.chars().count() + 2)
        .fold(40, usize::max);
    for e in effects {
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
        w!(out, "  {:<w$}{what}", e.name);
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
        let text = check(&scene, Some(&dir));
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
        assert!(text.contains(&plan(&scene)), "{text}");
        assert!(plan(&scene).starts_with("plan (each step, in order):\n"));
        let last = text.lines().last().unwrap();
        assert!(last.starts_with("time step: dt = "), "{last}");
        assert!(!check(&scene, None).contains("meshes:"));
    }
}
