//! A loaded scene, ready to run: the built scene ([`crate::build`]) assembled into its
//! simulation ([`crate::simulation::simulate`]), with the run-time parts the runner applies,
//! the run checks and the outline recorder, validated against it.

use crate::build::{LoadOptions, Record, Stop, scene_name};
use crate::checks::Checks;
use crate::error::{BuildError, SceneError};
use crate::outlines::Outlines;
use crate::scene::SceneSource;
use crate::simulation::{Simulation, simulate};
use crate::spec::UnitsSpec;

/// A validated scene, ready to run.
#[derive(Debug)]
pub struct Scene {
    /// Name for outputs.
    pub name: String,
    /// Where it came from (file path or `builtin:NAME`).
    pub file: String,
    /// Free text.
    pub description: String,
    /// Units as stated.
    pub units: UnitsSpec,
    /// Stop rule.
    pub stop: Stop,
    /// Recording.
    pub record: Record,
    /// State and plan.
    pub sim: Simulation,
    /// Things the user should know (flipped meshes).
    pub notices: Vec<String>,
    /// The memory the scene was estimated to take before it was built.
    pub memory: crate::memory::Estimate,
    /// The recorder of `record.outlines`, validated against the built scene; the runner takes
    /// it out for a run and puts it back.
    pub outlines: Option<Outlines>,
    /// The run checks of the `checks` section (`crate::checks`), which the runner applies.
    pub checks: Checks,
    /// The changes of the run at given times (`crate::protocol`), which the runner applies.
    pub protocol: Option<crate::protocol::Protocol>,
    /// The `placements.ron` text of the copies its `placements` file and `seeding` placed
    /// (`crate::seeding::placements_text`), which a run writes into its output folder.
    pub placements: Option<String>,
}

/// Parses and loads a scene: builds it ([`crate::build::build`]), assembles its simulation,
/// then validates its run checks, its name and its outlines against it, in that order.
pub fn load(src: &SceneSource, opts: &LoadOptions) -> Result<Scene, SceneError> {
    let built = crate::build::build(src, src.parse()?, opts)?;
    let placed = |e: BuildError| e.into_scene_error(&src.file, &src.text);
    let sim = simulate(built.parts, src)?;
    let checks = Checks::new(&built.spec, &sim, &built.record).map_err(placed)?;
    scene_name(&built.name).map_err(placed)?;
    let outlines = built
        .spec
        .record
        .outlines
        .as_ref()
        .map(|o| Outlines::new(o, &sim, &built.units))
        .transpose()
        .map_err(placed)?;
    let protocol = crate::protocol::Protocol::new(&built.spec, &sim).map_err(placed)?;
    let mut sim = sim;
    if let Some(p) = &protocol {
        // NOTE: the initial forces are those of the values in effect at t = 0, so that a
        // protocol's `set(at: 0.0, ..)` runs as the scene that gives the value
        p.apply(&mut sim)
            .and_then(|()| sim.setup_again().map_err(|u| u.to_string()))
            .map_err(|e| {
                placed(BuildError::invalid(
                    crate::error::Near::text("protocol"),
                    format!("the protocol's values at t = 0 cannot run: {e}"),
                ))
            })?;
    }
    let copies = &built.spec.objects[built.placed_from..];
    let placements =
        (!copies.is_empty()).then(|| crate::seeding::placements_text(&built.name, copies));
    Ok(Scene {
        name: built.name,
        file: built.file,
        description: built.description,
        units: built.units,
        stop: built.stop,
        record: built.record,
        sim,
        notices: built.notices,
        memory: built.memory,
        outlines,
        checks,
        protocol,
        placements,
    })
}
