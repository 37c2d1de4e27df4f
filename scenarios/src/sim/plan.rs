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
//!
//! With multi-rate stepping (the scene's `forces_every: k` > 1) a step runs one of two stage
//! lists: at steps 0, k, 2k, .. the list that evaluates the forces and then holds them
//! ([`Stage::Hold`]), at the others the same list with the evaluation replaced by the held
//! forces ([`Stage::Held`]); [`Plan::stages_at`] picks.

use crate::build::parts::Object;
use crate::fluid::FluidState;
use oif_core::Needs;
use oif_core::interaction::Interaction;
use oif_integrators::coupling::Coupling;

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
    /// The repulsion of one object's nodes from the scene's boundaries (its `walls`).
    Walls {
        /// Object index.
        object: usize,
    },
    /// One interaction between objects (the scene's `interactions`, in scene order), over all
    /// nodes of all objects.
    Interaction {
        /// Index into the scene's interactions.
        index: usize,
    },
    /// One half of the fluid–membrane coupling, over all nodes of all objects.
    Coupling {
        /// Which half.
        half: CouplingHalf,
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
    /// The object the effect runs on, for the effects of one object.
    pub fn object(&self) -> Option<usize> {
        match self {
            EffectKind::Quantities { object, .. }
            | EffectKind::Forces { object, .. }
            | EffectKind::Walls { object } => Some(*object),
            EffectKind::Interaction { .. }
            | EffectKind::Coupling { .. }
            | EffectKind::Integrate
            | EffectKind::Fluid { .. } => None,
        }
    }

    /// Whether the effect writes into the fluid's input from outside the fluid (a coupling
    /// spreading forces would). While no planned effect does, the fluid's future depends on
    /// its own state only, and the blow-up guard may replay LB steps instead of copying the
    /// lattice every step ([`crate::simulation`]).
    pub fn writes_into_fluid(&self) -> bool {
        match self {
            EffectKind::Coupling {
                half: CouplingHalf::Exchange,
            } => true,
            EffectKind::Quantities { .. }
            | EffectKind::Forces { .. }
            | EffectKind::Walls { .. }
            | EffectKind::Interaction { .. }
            | EffectKind::Coupling {
                half: CouplingHalf::Carry,
            }
            | EffectKind::Integrate
            | EffectKind::Fluid { .. } => false,
        }
    }
}

/// The two halves of a coupling ([`oif_integrators::coupling::Coupling`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CouplingHalf {
    /// Forces: the fluid's force on the nodes, the nodes' force spread onto the fluid.
    Exchange,
    /// Motion: massless nodes move with the interpolated fluid velocity.
    Carry,
}

/// A named effect.
#[derive(Debug, Clone, PartialEq)]
pub struct Effect {
    /// Unique name: `OBJECT/quantities`, `OBJECT/KIND[MODULUS+..]` (a shared element pass,
    /// e.g. `cell/triangles[local_area_uniform+volume_uniform]`), `OBJECT/MODULUS` (a modulus
    /// alone, `#2`, `#3`.. appended when it repeats), `OBJECT/walls[soft_sphere]`,
    /// `interactions/NAME` (`#2`.. when it repeats),
    /// `coupling/SCHEME` (friction) or `coupling/SCHEME/spread` and `coupling/SCHEME/carry`
    /// (a scheme that carries the nodes), `integrate/NAME`, `fluid/lb`.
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
    /// Multi-rate stepping: the forces just evaluated (the objects' and the interactions')
    /// are kept as the held forces.
    Hold,
    /// Multi-rate stepping: the forces are set to the held forces, in place of zeroing them
    /// and evaluating the objects' effects and the interactions.
    Held,
}

/// The ordered effects of a scene and the stages a step runs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Plan {
    effects: Vec<Effect>,
    stages: Vec<Stage>,
    /// The stages of a step that holds the forces (empty when `forces_every` is 1).
    held_stages: Vec<Stage>,
    setup: Vec<Stage>,
    /// Steps between evaluations of the forces.
    forces_every: u64,
}

impl Plan {
    /// The plan of `objects` moved by `integrator` (named `integrator`), with `fluid` if the
    /// scene has one, `coupling` between them and `interactions` between the objects. Each
    /// object with reductions to compute gets `OBJECT/quantities`, then one effect per step of
    /// its `ForceSet`, then its walls if it has any; then each interaction, if there are two
    /// objects or more to interact; the coupling enters only if there are both objects and a fluid; the integrator only
    /// if there are particles and no coupling carries them; the fluid only if there is one.
    ///
    /// A step runs, with the integrator (no coupling, or `friction`, ESPResSo's order): drift,
    /// the guard on the moves, zero forces, the reductions, force steps and walls in object
    /// order, the interactions, the coupling's exchange, kick, the fluid (when due). With a coupling that carries
    /// the nodes (`immersed_boundary`, Krüger's order): zero forces, the object effects, the
    /// exchange (spreading), the fluid (when due), the carry (interpolation and move), the
    /// guard on the moves. Set-up runs: zero forces, the object effects (the forces of the
    /// initial configuration, without the coupling). With `forces_every` > 1 the evaluation
    /// (zero forces, the object effects, the interactions) is followed by [`Stage::Hold`] in
    /// the steps that evaluate, and replaced by [`Stage::Held`] in the others.
    pub fn new(
        objects: &[Object],
        integrator: &str,
        fluid: Option<&FluidState>,
        coupling: Option<&dyn Coupling>,
        interactions: &[Box<dyn Interaction>],
        forces_every: u64,
    ) -> Plan {
        // Without objects there is nothing to hold.
        let forces_every = if objects.is_empty() {
            1
        } else {
            forces_every.max(1)
        };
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
                let name = unique_name(
                    &effects,
                    format!("{}/{}", obj.name, obj.forces.step_name(step)),
                );
                effects.push(Effect {
                    name,
                    kind: EffectKind::Forces { object: o, step },
                });
            }
            if obj.walls.is_some() {
                effects.push(Effect {
                    name: format!("{}/walls[soft_sphere]", obj.name),
                    kind: EffectKind::Walls { object: o },
                });
            }
        }
        if objects.len() > 1 {
            for (index, i) in interactions.iter().enumerate() {
                let name = unique_name(&effects, format!("interactions/{}", i.name()));
                effects.push(Effect {
                    name,
                    kind: EffectKind::Interaction { index },
                });
            }
        }
        let mut setup = vec![Stage::ZeroForces];
        setup.extend((0..effects.len()).map(Stage::Run));
        // What a step that evaluates the forces runs of them; where it starts in `stages`.
        let mut evaluation = setup.clone();
        if forces_every > 1 {
            evaluation.push(Stage::Hold);
        }
        let mut evaluation_at = 0;
        let mut stages = Vec::new();
        let push = |effects: &mut Vec<Effect>, name: String, kind: EffectKind| {
            effects.push(Effect { name, kind });
            effects.len() - 1
        };
        let fluid_effect = |effects: &mut Vec<Effect>, f: &FluidState| {
            effects.push(Effect {
                name: "fluid/lb".into(),
                kind: EffectKind::Fluid { every: f.every },
            });
            Stage::Run(effects.len() - 1)
        };
        // Objects always have nodes, so particles exist exactly when objects do.
        let coupling = coupling.filter(|_| !objects.is_empty() && fluid.is_some());
        match (coupling, fluid) {
            (Some(c), Some(f)) if c.carries_nodes() => {
                let exchange = push(
                    &mut effects,
                    format!("coupling/{}/spread", c.name()),
                    EffectKind::Coupling {
                        half: CouplingHalf::Exchange,
                    },
                );
                evaluation_at = stages.len();
                stages.extend(&evaluation);
                stages.push(Stage::Run(exchange));
                stages.push(fluid_effect(&mut effects, f));
                let carry = push(
                    &mut effects,
                    format!("coupling/{}/carry", c.name()),
                    EffectKind::Coupling {
                        half: CouplingHalf::Carry,
                    },
                );
                stages.push(Stage::Run(carry));
                stages.push(Stage::CheckMoves);
            }
            _ => {
                let exchange = coupling.map(|c| {
                    push(
                        &mut effects,
                        format!("coupling/{}", c.name()),
                        EffectKind::Coupling {
                            half: CouplingHalf::Exchange,
                        },
                    )
                });
                if !objects.is_empty() {
                    let integrate = push(
                        &mut effects,
                        format!("integrate/{integrator}"),
                        EffectKind::Integrate,
                    );
                    stages.push(Stage::Drift(integrate));
                    stages.push(Stage::CheckMoves);
                    evaluation_at = stages.len();
                    stages.extend(&evaluation);
                    stages.extend(exchange.map(Stage::Run));
                    stages.push(Stage::Kick(integrate));
                }
                if let Some(f) = fluid {
                    stages.push(fluid_effect(&mut effects, f));
                }
            }
        }
        let held_stages = if forces_every > 1 {
            let rest = evaluation_at + evaluation.len();
            let mut held = stages[..evaluation_at].to_vec();
            held.push(Stage::Held);
            held.extend_from_slice(&stages[rest..]);
            held
        } else {
            Vec::new()
        };
        Plan {
            effects,
            stages,
            held_stages,
            setup,
            forces_every,
        }
    }

    /// Steps between evaluations of the objects' forces and the interactions (1: every step).
    pub fn forces_every(&self) -> u64 {
        self.forces_every
    }

    /// Whether the step after `done` steps evaluates the forces (or holds them).
    pub fn evaluates_forces(&self, done: u64) -> bool {
        done.is_multiple_of(self.forces_every)
    }

    /// What the step after `done` steps executes: [`Plan::stages`], or with multi-rate
    /// stepping, in a step that holds the forces, those stages with the evaluation replaced
    /// by [`Stage::Held`].
    pub fn stages_at(&self, done: u64) -> &[Stage] {
        if self.evaluates_forces(done) {
            &self.stages
        } else {
            &self.held_stages
        }
    }

    /// Runs of effect `e` per scene step: `1/every` for the fluid, `1/forces_every` for the
    /// object effects and the interactions, 1 for the others.
    pub fn runs_per_step(&self, e: usize) -> f64 {
        match self.effects[e].kind {
            EffectKind::Fluid { every } => 1.0 / every.max(1) as f64,
            EffectKind::Quantities { .. }
            | EffectKind::Forces { .. }
            | EffectKind::Walls { .. }
            | EffectKind::Interaction { .. } => 1.0 / self.forces_every as f64,
            EffectKind::Coupling { .. } | EffectKind::Integrate => 1.0,
        }
    }

    /// The named effects, in report order.
    pub fn effects(&self) -> &[Effect] {
        &self.effects
    }

    /// What one step executes, in order (one that evaluates the forces: [`Plan::stages_at`]).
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

/// `base`, or `base#2`, `base#3`.. if an effect of that name exists already.
fn unique_name(effects: &[Effect], base: String) -> String {
    let mut name = base.clone();
    let mut k = 2;
    while effects.iter().any(|e| e.name == name) {
        name = format!("{base}#{k}");
        k += 1;
    }
    name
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
