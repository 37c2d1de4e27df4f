//! The plan: the ordered effects one step of a scene runs, and nothing else.
//!
//! [`Plan::new`] builds it from the built objects, the integrator and the fluid. It has two
//! lists. The *effects* are what is named and reported (`oif plan`, `summary.json`'s
//! `effects` and `effect_seconds`, the `effect` tracing spans), in report order. The *stages*
//! are what a step executes, in order; each stage runs one effect, or one phase of one (the
//! integrator's drift and kick are the two phases of `integrate/NAME` and report under that
//! one name), or one unnamed chore (zeroing forces, the blow-up guard on the moves).
//! [`crate::simulation::Simulation`] runs the stages with one arm per [`Stage`] and one arm per
//! [`EffectKind`], so a new kind of effect (a coupling, interactions, a checkpoint) is one
//! variant, its arm, and the place where `Plan::new` puts it.

use crate::fluid::FluidState;
use crate::simulation::Object;
use oif_core::Needs;

/// One thing a step does, in plan order.
#[derive(Debug, Clone, PartialEq)]
pub enum EffectKind {
    /// Object-wide reductions (area, volume, centroid) of one object, exactly as its moduli
    /// declared in `Modulus::needs`.
    Quantities {
        /// Object index.
        object: usize,
        /// What is computed.
        needs: Needs,
    },
    /// One step of one object's [`oif_core::ForceSet`] adds its forces: the shared pass of
    /// the moduli of one element kind, or one modulus that is not element-wise.
    Forces {
        /// Object index.
        object: usize,
        /// Index into the object's force steps ([`oif_core::ForceSet::steps`]).
        step: usize,
    },
    /// The particle integrator (both halves of the step: [`Stage::Drift`] and
    /// [`Stage::Kick`]).
    Integrate,
    /// The lattice-Boltzmann fluid collides and streams, once every `every` steps.
    Fluid {
        /// Scene steps per LB step.
        every: u64,
    },
}

impl EffectKind {
    /// Whether the effect writes into the fluid's input from outside the fluid (a coupling
    /// spreading forces would). While no planned effect does, the fluid's future depends on
    /// its own state only, and the blow-up guard may replay LB steps instead of copying the
    /// lattice every step ([`crate::simulation`]).
    pub fn writes_into_fluid(&self) -> bool {
        match self {
            EffectKind::Quantities { .. }
            | EffectKind::Forces { .. }
            | EffectKind::Integrate
            | EffectKind::Fluid { .. } => false,
        }
    }
}

/// A named effect.
#[derive(Debug, Clone, PartialEq)]
pub struct Effect {
    /// Unique name: `OBJECT/quantities`, `OBJECT/KIND[MODULUS+..]` (a shared element pass,
    /// e.g. `cell/triangles[local_area_uniform+volume_uniform]`), `OBJECT/MODULUS` (a modulus
    /// alone, `#2`, `#3`.. appended when it repeats), `integrate/NAME`, `fluid/lb`.
    pub name: String,
    /// What it does.
    pub kind: EffectKind,
}

/// One entry of what a step executes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The integrator's first half, timed under effect `.0` (an [`EffectKind::Integrate`]).
    Drift(usize),
    /// The blow-up guard: every node finite and no move beyond its object's bound.
    CheckMoves,
    /// Forces are zeroed.
    ZeroForces,
    /// Effect `.0` runs whole (reductions, a force step, the fluid).
    Run(usize),
    /// The integrator's second half, timed under effect `.0`; it completes one run of it.
    Kick(usize),
}

/// The ordered effects of a scene and the stages a step runs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Plan {
    effects: Vec<Effect>,
    stages: Vec<Stage>,
    setup: Vec<Stage>,
}

impl Plan {
    /// The plan of `objects` moved by `integrator` (named `integrator`), with `fluid` if the
    /// scene has one. Each object with reductions to compute gets `OBJECT/quantities`, then
    /// one effect per step of its `ForceSet`; the integrator enters only if there are
    /// particles, the fluid only if there is one.
    ///
    /// A step runs: drift, the guard on the moves, zero forces, the reductions and force
    /// steps in object order, kick, the fluid (when due). Set-up runs: zero forces, the
    /// reductions and force steps (the forces of the initial configuration).
    pub fn new(objects: &[Object], integrator: &str, fluid: Option<&FluidState>) -> Plan {
        let mut effects: Vec<Effect> = Vec::new();
        for (o, obj) in objects.iter().enumerate() {
            let reductions = Needs {
                velocities: false,
                ..obj.needs()
            };
            if reductions != Needs::NONE {
                effects.push(Effect {
                    name: format!("{}/quantities", obj.name),
                    kind: EffectKind::Quantities {
                        object: o,
                        needs: reductions,
                    },
                });
            }
            for step in 0..obj.forces.steps().len() {
                let base = format!("{}/{}", obj.name, obj.forces.step_name(step));
                let mut name = base.clone();
                let mut k = 2;
                while effects.iter().any(|e| e.name == name) {
                    name = format!("{base}#{k}");
                    k += 1;
                }
                effects.push(Effect {
                    name,
                    kind: EffectKind::Forces { object: o, step },
                });
            }
        }
        let mut setup = vec![Stage::ZeroForces];
        setup.extend((0..effects.len()).map(Stage::Run));
        let mut stages = Vec::new();
        // Objects always have nodes, so particles exist exactly when objects do.
        if !objects.is_empty() {
            let integrate = effects.len();
            effects.push(Effect {
                name: format!("integrate/{integrator}"),
                kind: EffectKind::Integrate,
            });
            stages.push(Stage::Drift(integrate));
            stages.push(Stage::CheckMoves);
            stages.extend(&setup);
            stages.push(Stage::Kick(integrate));
        }
        if let Some(f) = fluid {
            stages.push(Stage::Run(effects.len()));
            effects.push(Effect {
                name: "fluid/lb".into(),
                kind: EffectKind::Fluid { every: f.every },
            });
        }
        Plan {
            effects,
            stages,
            setup,
        }
    }

    /// The named effects, in report order.
    pub fn effects(&self) -> &[Effect] {
        &self.effects
    }

    /// What one step executes, in order.
    pub fn stages(&self) -> &[Stage] {
        &self.stages
    }

    /// What set-up executes, in order: the forces of the initial configuration.
    pub fn setup(&self) -> &[Stage] {
        &self.setup
    }

    /// Effect names in order.
    pub fn names(&self) -> Vec<String> {
        self.effects.iter().map(|e| e.name.clone()).collect()
    }

    /// Whether some planned effect writes into the fluid's input ([`EffectKind::writes_into_fluid`]).
    pub fn writes_into_fluid(&self) -> bool {
        self.effects.iter().any(|e| e.kind.writes_into_fluid())
    }
}

/// The human-readable list of reductions in `needs`.
pub fn describe_needs(needs: Needs) -> String {
    let mut v = Vec::new();
    if needs.area {
        v.push("area");
    }
    if needs.volume {
        v.push("volume");
    }
    if needs.centroid {
        v.push("centroid");
    }
    v.join(", ")
}
