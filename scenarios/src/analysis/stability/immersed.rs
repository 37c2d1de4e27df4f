//! Whether an immersed-boundary object's step is stable at the scene's dt, predicted from
//! the linearised membrane and the lattice's own response; and the same number for forces
//! held over k steps (multi-rate stepping, `forces_every: k`), which is information, not a
//! verdict.
//!
//! With the immersed boundary the nodes move with the fluid. Linearised about a state, a
//! displacement δ of the nodes gives the force −K δ (K = −∂F/∂x, the stiffness of the
//! object's laws and walls, by central differences as in the parent module); held for k
//! steps on a fluid at rest, that force moves the nodes by the lattice's k-step response
//! M_k (−K δ): spread at every step, the LB step, the carry. If that were the whole story one
//! cycle would be δ ↦ (I − A_k) δ with A_k = M_k K, stable while the largest eigenvalue μ of
//! A_k stays below 2.
//!
//! M_k is measured, not modelled: the scene's own lattice (its boundaries, kernel, viscosity,
//! `every`) is set to rest without its body force, the object's nodes carry a small force for
//! k steps through the scene's coupling, and their displacement (minus that of the same steps
//! without the force, which moving walls would cause) is the response; the state is put back
//! exactly afterwards. μ(k) is found by power iteration on A_k, each product one stiffness
//! product and k lattice steps.
//!
//! What it leaves out: the fluid's memory from one step to the next (each product starts from
//! a fluid at rest) and the other objects (contact, their flow). Measured against runs
//! (docs/STABILITY.md, "The immersed-boundary step"): at k = 1 the criterion μ(1) < 2 is
//! conservative (a cell ran at μ(1) = 2.38 and failed at 3.17); at k > 1 the measured onsets
//! fall well below μ(k) = 2 (at k = 4 a cell failed at μ(4) = 1.36), because the fluid's
//! memory, left out here, grows with the hold. So `oif check` gives a verdict for k = 1 only.

use super::{At, Linearised, StabilityError, eigen};
use crate::simulation::Simulation;
use oif_core::Vec3;
use oif_integrators::coupling::Nodes;
use std::time::Instant;

/// Power iterations per k at most.
const MAX_ITERATIONS: usize = 40;
/// Relative change of μ between iterations below which it has converged.
const TOLERANCE: f64 = 2e-3;
/// The largest node displacement the probe force causes, in lattice spacings: small enough
/// for the lattice's response to be linear, large enough for its digits.
const PROBE_DISPLACEMENT: f64 = 1e-6;

/// μ(k) of one object, as the power iteration found it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldRate {
    /// Steps the forces are held.
    pub k: u64,
    /// The largest eigenvalue of A_k (its ratio along the iterate at the last iteration).
    pub mu: f64,
    /// Whether the iteration converged within [`MAX_ITERATIONS`].
    pub converged: bool,
}

/// The analysis of one object.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    /// The object analysed.
    pub object: String,
    /// μ(k) for each k asked, in that order.
    pub rates: Vec<HoldRate>,
    /// Force evaluations spent.
    pub force_evals: usize,
    /// Lattice steps spent.
    pub lattice_steps: u64,
    /// Wall seconds spent.
    pub seconds: f64,
}

impl Analysis {
    /// μ at `k`, if asked.
    pub fn mu(&self, k: u64) -> Option<f64> {
        self.rates.iter().find(|r| r.k == k).map(|r| r.mu)
    }
}

/// μ(k) of object `o` of `sim` (an immersed-boundary scene) at its current state for each k
/// of `ks`; the simulation is put back exactly as it was. `None` when the scene's coupling does
/// not carry the nodes (the integrator's analysis applies there).
pub fn analyse(
    sim: &mut Simulation,
    o: usize,
    ks: &[u64],
) -> Result<Option<Analysis>, StabilityError> {
    if !sim.coupling().is_some_and(|c| c.carries_nodes()) || sim.fluid().is_none() {
        return Ok(None);
    }
    let t0 = Instant::now();
    let saved = sim.snapshot();
    let result = (|| {
        let mut lin = Linearised::new(sim, o, At::Initial, None);
        let mut probe = Probe::new(&lin);
        let rates = ks
            .iter()
            .map(|&k| probe.rate(&mut lin, k.max(1)))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Analysis {
            object: lin.name.clone(),
            rates,
            force_evals: lin.evals,
            lattice_steps: probe.lattice_steps,
            seconds: 0.0,
        })
    })();
    sim.restore(&saved);
    let mut a = result?;
    a.seconds = t0.elapsed().as_secs_f64();
    Ok(Some(a))
}

/// The lattice's k-step response of the object's nodes, with the buffers it reuses.
struct Probe {
    x0: Vec<Vec3>,
    positions: Vec<Vec3>,
    velocities: Vec<Vec3>,
    forces: Vec<Vec3>,
    pinned: Vec<bool>,
    /// The displacement without force, per k tried (moving walls carry the nodes too).
    baseline: Vec<(u64, Vec<Vec3>)>,
    lattice_steps: u64,
}

impl Probe {
    fn new(lin: &Linearised<'_>) -> Probe {
        let range = lin.sim.objects()[lin.object].range.clone();
        let n = range.len();
        Probe {
            x0: lin.x0.clone(),
            positions: vec![Vec3::zeros(); n],
            velocities: vec![Vec3::zeros(); n],
            forces: vec![Vec3::zeros(); n],
            pinned: lin.sim.particles().pinned[range].to_vec(),
            baseline: Vec::new(),
            lattice_steps: 0,
        }
    }

    /// μ_max(k) by power iteration on A_k = M_k K.
    fn rate(&mut self, lin: &mut Linearised<'_>, k: u64) -> Result<HoldRate, StabilityError> {
        let n = 3 * self.x0.len();
        let mut v = eigen::start_vector(n);
        let mut kv = vec![0.0; n];
        let (mut mu, mut converged) = (f64::NAN, false);
        for _ in 0..MAX_ITERATIONS {
            lin.jvp(&v, &mut kv, false)?;
            let d = self.respond(lin.sim, &kv, k);
            let norm = d.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(norm.is_finite() && norm > 0.0) {
                // no response (every node pinned, or no stiffness in this direction)
                mu = 0.0;
                converged = true;
                break;
            }
            // the sign of the ratio along v: a negative μ cannot make |1 − μ| > 1 below 2
            let along: f64 = d.iter().zip(&v).map(|(a, b)| a * b).sum();
            let next = norm * along.signum();
            let done = (next - mu).abs() <= TOLERANCE * next.abs();
            mu = next;
            v = d.iter().map(|x| x / norm).collect();
            if done {
                converged = true;
                break;
            }
        }
        Ok(HoldRate { k, mu, converged })
    }

    /// M_k f: the displacement of the object's nodes after k steps of the lattice at rest with
    /// the node forces `f` (3 per node) held, per unit force.
    fn respond(&mut self, sim: &mut Simulation, f: &[f64], k: u64) -> Vec<f64> {
        let fmax = f.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        if fmax == 0.0 {
            return vec![0.0; f.len()];
        }
        let target = PROBE_DISPLACEMENT * sim.fluid().map_or(1.0, |f| f.lattice.units().agrid);
        // a first guess of the scale, corrected once from the response it gives
        let mut scale = target / fmax;
        let mut moved = self.held(sim, f, scale, k);
        let base = self.baseline(sim, k).to_vec();
        let dmax = moved
            .iter()
            .zip(&base)
            .fold(0.0_f64, |m, (d, b)| m.max((d - b).amax()));
        if dmax > 0.0 && !(0.1..10.0).contains(&(dmax / target)) {
            scale *= target / dmax;
            moved = self.held(sim, f, scale, k);
        }
        moved
            .iter()
            .zip(&base)
            .flat_map(|(m, b)| {
                let d = (m - b) / scale;
                [d.x, d.y, d.z]
            })
            .collect()
    }

    /// The displacement without force after k steps, once per k.
    fn baseline(&mut self, sim: &mut Simulation, k: u64) -> &[Vec3] {
        if let Some(i) = self.baseline.iter().position(|(bk, _)| *bk == k) {
            return &self.baseline[i].1;
        }
        let zero = vec![0.0; 3 * self.x0.len()];
        let d = self.held(sim, &zero, 0.0, k);
        self.baseline.push((k, d));
        &self.baseline[self.baseline.len() - 1].1
    }

    /// The nodes' displacement after k steps from x0 on the lattice at rest, the forces
    /// `scale · f` held: each step spreads them (1/`every` of them, as the coupling does), the
    /// lattice steps when due, the nodes move with it.
    fn held(&mut self, sim: &mut Simulation, f: &[f64], scale: f64, k: u64) -> Vec<Vec3> {
        let dt = sim.dt();
        let Some((fluid, coupling)) = sim.fluid_and_coupling_mut() else {
            unreachable!("the caller checked the fluid and the coupling")
        };
        let density = fluid.lattice.params().density;
        fluid
            .lattice
            .initialize_with(&|_: &Vec3| (density, Vec3::zeros()));
        fluid.lattice.set_body_force_density(Vec3::zeros());
        let every = fluid.every.max(1);
        let share = 1.0 / every as f64;
        self.positions.copy_from_slice(&self.x0);
        for s in 1..=k {
            for (i, g) in self.forces.iter_mut().enumerate() {
                *g = scale * Vec3::new(f[3 * i], f[3 * i + 1], f[3 * i + 2]);
            }
            coupling.exchange(
                &mut *fluid.lattice,
                Nodes {
                    positions: &self.positions,
                    velocities: &self.velocities,
                    forces: &mut self.forces,
                    pinned: &self.pinned,
                },
                share,
            );
            if s.is_multiple_of(every) {
                // NOTE: a probe at 10⁻⁶ lattice spacings cannot make a density fail
                let _ = fluid.lattice.step();
                self.lattice_steps += 1;
            }
            coupling.carry(
                &*fluid.lattice,
                &mut self.positions,
                &mut self.velocities,
                &self.pinned,
                dt,
            );
        }
        self.positions
            .iter()
            .zip(&self.x0)
            .map(|(p, x)| p - x)
            .collect()
    }
}

/// The objects of `sim` in groups that share a mesh and laws (a template's copies): the first
/// of each group and how many it has. One analysis stands for its group: the copies differ only
/// by their place and orientation.
pub fn groups(sim: &Simulation) -> Vec<(usize, usize)> {
    // NOTE: the node stiffness of a rotated copy differs in its last digits
    let same = |a: &crate::build::parts::Object, b: &crate::build::parts::Object| {
        let (ka, kb) = (a.node_stiffness(), b.node_stiffness());
        std::sync::Arc::ptr_eq(&a.mesh, &b.mesh)
            && a.walls.is_some() == b.walls.is_some()
            && (ka - kb).abs() <= 1e-9 * ka.abs().max(kb.abs())
            && a.forces.moduli().len() == b.forces.moduli().len()
            && a.forces
                .moduli()
                .iter()
                .zip(b.forces.moduli())
                .all(|(x, y)| x.name() == y.name())
    };
    let mut out: Vec<(usize, usize)> = Vec::new();
    let objects = sim.objects();
    for (i, o) in objects.iter().enumerate() {
        match out.iter_mut().find(|(f, _)| same(&objects[*f], o)) {
            Some((_, n)) => *n += 1,
            None => out.push((i, 1)),
        }
    }
    out
}

/// What `oif check` prints of an immersed-boundary scene: one line per group of objects
/// ([`groups`]) with μ(1) and its verdict (and μ(k) at the scene's `forces_every` = k > 1, as
/// information), and a warning when μ(1) ≥ 2. `None` without an immersed-boundary coupling.
pub fn report(sim: &mut Simulation) -> Option<(Vec<String>, Vec<String>)> {
    if !sim.coupling().is_some_and(|c| c.carries_nodes()) || sim.fluid().is_none() {
        return None;
    }
    let every = sim.plan().forces_every();
    let ks: Vec<u64> = if every > 1 { vec![1, every] } else { vec![1] };
    let (mut lines, mut warnings) = (Vec::new(), Vec::new());
    for (o, n) in groups(sim) {
        let name = sim.objects()[o].name.clone();
        let copies = match n {
            1 => String::new(),
            2 => " and its copy".to_string(),
            _ => format!(" and its {} copies", n - 1),
        };
        match analyse(sim, o, &ks) {
            Ok(Some(a)) => {
                let mu1 = a.mu(1).unwrap_or(f64::NAN);
                let verdict = if mu1 < 2.0 {
                    "predicted stable"
                } else {
                    "predicted unstable"
                };
                let held = match a.rates.get(1) {
                    Some(r) => format!(
                        "; held for forces_every = {}: μ({}) = {:.3} (no verdict: the measured onsets lie below μ = 2 there)",
                        r.k, r.k, r.mu
                    ),
                    None => String::new(),
                };
                let unconverged = if a.rates.iter().any(|r| !r.converged) {
                    " (the power iteration did not converge: a rough value)"
                } else {
                    ""
                };
                lines.push(format!(
                    "object `{name}`{copies}: μ(1) = {mu1:.3}{unconverged}, {verdict} at dt = {}{held}; {} force evaluations, {} lattice steps, {:.2} s",
                    sim.dt(),
                    a.force_evals,
                    a.lattice_steps,
                    a.seconds
                ));
                if mu1 >= 2.0 {
                    warnings.push(format!(
                        "object `{name}`: the immersed-boundary step is predicted unstable at dt = {} (μ(1) = {mu1:.3} ≥ 2); hint: lower tau (and dt with it) or soften the stiffest law",
                        sim.dt()
                    ));
                }
            }
            Ok(None) => {}
            Err(e) => warnings.push(format!(
                "object `{name}`: the immersed-boundary analysis failed: {e}"
            )),
        }
    }
    Some((lines, warnings))
}
