//! A scene driven step by step by another program (the Python module `oif`, `python/`): load
//! it with overrides, take steps, read the state, change a value between steps, write a
//! checkpoint. The steps are the runner's: the protocol's values, the step, the run checks,
//! and a diagnosis when a step or a check fails ([`crate::runner`]); nothing is written
//! unless asked for.

use crate::build::LoadOptions;
use crate::checkpoint::{self, CheckpointError, Checkpointer, Outputs};
use crate::loaded::{Scene, load};
use crate::overrides::Override;
use crate::run_error::RunError;
use crate::scene::SceneSource;
use std::path::Path;

/// A loaded scene and where it came from, stepped on request.
#[derive(Debug)]
pub struct Session {
    scene: Scene,
    src: SceneSource,
    opts: LoadOptions,
}

impl Session {
    /// Loads `name` (a built-in scene's name or a `.ron` file) with the overrides `set`
    /// (`PATH=VALUE`, as `oif run --set`).
    pub fn load(name: &str, set: &[String], opts: LoadOptions) -> Result<Session, RunError> {
        let changes = set
            .iter()
            .map(|s| Override::parse(s).map_err(crate::SceneError::from))
            .collect::<Result<Vec<_>, _>>()?;
        let src = SceneSource::find(name)?.with_overrides(&changes)?;
        let mut scene = load(&src, &opts)?;
        scene.sim.mark();
        Ok(Session { scene, src, opts })
    }

    /// The scene, its simulation at the current step.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The scene's text with every change applied so far.
    pub fn text(&self) -> &str {
        &self.src.text
    }

    /// Takes `n` steps: before each the protocol's values, after each the run checks. A step
    /// or a check that fails stops with the diagnosis ([`RunError::Unstable`]); a failed check
    /// first puts back the last state that passed one.
    pub fn step(&mut self, n: u64) -> Result<(), RunError> {
        let scene = &mut self.scene;
        for _ in 0..n {
            crate::runner::protocol_step(scene, None)?;
            if let Err(u) = scene.sim.step() {
                return Err(scene.checks.diagnose(u, &scene.sim).into());
            }
            if let Err(u) = scene.checks.after_step(&mut scene.sim) {
                scene.sim.restore_mark();
                return Err(scene.checks.diagnose(u, &scene.sim).into());
            }
        }
        Ok(())
    }

    /// Changes one field between steps (`PATH=VALUE`, what `oif resume --set` takes: a field
    /// a running state can take, [`checkpoint::fixed_field`]): the scene is rebuilt from the
    /// changed text and the state put back into it, so the change applies whole from the next
    /// step. On an error nothing changes.
    pub fn set(&mut self, change: &str) -> Result<(), RunError> {
        let c = Override::parse(change).map_err(crate::SceneError::from)?;
        if let Some(reason) = checkpoint::fixed_field(&c.path) {
            return Err(CheckpointError::FixedField {
                arg: c.to_string(),
                path: c.path.to_string(),
                reason,
            }
            .into());
        }
        let src = self.src.with_overrides(std::slice::from_ref(&c))?;
        let mut scene = load(&src, &self.opts)?;
        let here = Path::new("<session>");
        let state = checkpoint::decode(
            here,
            &checkpoint::encode(&self.scene.sim, Outputs::default()),
        )?;
        checkpoint::restore_changed(&state, &mut scene, std::slice::from_ref(&c), here)?;
        scene.sim.mark();
        self.scene = scene;
        self.src = src;
        Ok(())
    }

    /// Writes a checkpoint of the current state into `dir/checkpoint/`, which `oif resume DIR`
    /// continues (with the scene as changed so far; its outputs start at the resumed step).
    pub fn checkpoint(&self, dir: &Path) -> Result<(), RunError> {
        let mut c = Checkpointer::new(dir, &self.src, &self.opts, self.scene.stop.max_steps, None);
        c.write(&self.scene.sim, Outputs::default())
    }
}
