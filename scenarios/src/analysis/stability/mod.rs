//! The stability analysis of a scene's membranes (issue 11): the linearised dynamics of each
//! object, from Jacobian–vector products of the real force field, and what its spectrum says.
//!
//! - The stiffness K = −∂F/∂x and the viscous matrix C = −∂F/∂v are known only by their
//!   products, each a central finite difference of the forces that the plan's force stages
//!   compute ([`Simulation::object_forces`]: the object's laws as its [`oif_core::ForceSet`]
//!   runs them, then its walls), at the scene's initial state or at the rest shape. No second
//!   derivative is written by hand.
//! - [`eigen::arnoldi`] finds the largest-modulus eigenvalues κ of K (non-symmetric for the
//!   laws that are no gradients) and of C; [`eigen::lanczos`] gives K's largest eigenvalue
//!   when every law claims to be conservative (`oif_core::Law::conservative`) and a probe
//!   confirms K symmetric.
//! - (a) The stable time step: every integrator's scheme ([`Scheme`]) is linear in a mode of
//!   K, so each κ (with C's largest eigenvalue or none, friction included) gives a 2 × 2
//!   amplification matrix whose spectral radius must stay ≤ 1; the step is the smallest, over
//!   the extreme modes, of the largest dt below which that holds ([`mode_radius`],
//!   [`DtLimit`]). Explicit Euler with an explicit viscous force (overdamped) has the
//!   determinant −c/γ whatever dt: with C's largest eigenvalue c ≥ γ it is unstable at every
//!   step (issue 11, item 9).
//! - (b) Dynamic instability: the rightmost eigenvalues s of the continuous system —
//!   `[[0, I], [−K/m, −(γ I + C)/m]]` for Verlet and Langevin, −K/γ for overdamped — by Arnoldi
//!   on a polynomial filter of it (a few classical Runge–Kutta steps of length 2/ρ, under which
//!   |R(τs)| orders the eigenvalues by their real parts), each read back as the Rayleigh
//!   quotient of its Ritz vector. Rigid translations and rotations are projected out (unless
//!   nodes are pinned or walls hold the object). At the rest shape (an equilibrium), an
//!   eigenvalue with Re s > 10⁻⁶ ρ (ρ the spectrum's scale) and above its own residual is an
//!   instability no time step cures; the analysis is then repeated with each modulus removed
//!   to name those whose removal makes the object stable. At the initial state the same
//!   numbers are printed but are no verdict: there the linearisation is frozen along the
//!   relaxation path, and a prestressed shape diverges locally (real s > 0) without being
//!   unstable.
//!
//! Cost: a product is two force evaluations; the defaults spend a few thousand force
//! evaluations per object and state (about a second on a 670-node cell, see
//! `docs/STABILITY.md`); above [`Options::max_nodes`] nodes `oif check` falls back to the cheap
//! bound ([`Simulation::stable_dt`]).

pub mod bisect;
pub mod eigen;
pub mod immersed;
pub mod preflight;
pub mod report;

use crate::simulation::Simulation;
use eigen::{Operator, Want};
use nalgebra::Complex;
use oif_core::Vec3;
use oif_integrators::Scheme;
use std::fmt;
use std::time::Instant;

/// Where the dynamics is linearised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum At {
    /// The scene's initial positions and velocities.
    Initial,
    /// The rest shape, at rest (an equilibrium of the elastic laws).
    Rest,
    /// The state after `step` steps of a relaxation run at a safe dt ([`along_path`]).
    Path {
        /// Steps run.
        step: u64,
    },
}

impl fmt::Display for At {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(
            match self {
                At::Initial => "initial state".to_string(),
                At::Rest => "rest shape".to_string(),
                At::Path { step } => format!("state after {step} relaxation steps"),
            }
            .as_str(),
        )
    }
}

/// How hard the solvers work.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Krylov vectors for K's and C's largest eigenvalues.
    pub krylov: usize,
    /// Restarts of that Arnoldi at most.
    pub restarts: usize,
    /// Krylov vectors for the rightmost eigenvalues.
    pub rightmost_krylov: usize,
    /// Runge–Kutta steps per product of the rightmost filter.
    pub filter_steps: usize,
    /// Objects with more nodes are not analysed by `oif check` (the cheap bound stands).
    pub max_nodes: usize,
    /// Whether to look for the rightmost eigenvalues ((b)); the path samples do not.
    pub rightmost: bool,
    /// Steps of the relaxation run along which the stiffness is sampled ([`along_path`]).
    pub path_steps: u64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            krylov: 60,
            restarts: 6,
            rightmost_krylov: 40,
            filter_steps: 12,
            max_nodes: 5000,
            rightmost: true,
            path_steps: 2000,
        }
    }
}

/// Why the analysis could not finish.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("stability analysis of object `{object}` at the {at}: {detail}")]
pub struct StabilityError {
    /// The object.
    pub object: String,
    /// The state analysed.
    pub at: At,
    /// What failed (a law at a perturbed configuration).
    pub detail: String,
}

/// The stable time step an analysis predicts.
#[derive(Debug, Clone, PartialEq)]
pub enum DtLimit {
    /// Stable for every dt below this one.
    Below(f64),
    /// No mode limits the step (no stiffness).
    Unbounded,
    /// Unstable at every dt: the scheme's mode has a radius above 1 however small dt is.
    EveryDt {
        /// Why (which mode).
        reason: String,
    },
}

impl DtLimit {
    /// The step, if there is a finite one.
    pub fn dt(&self) -> Option<f64> {
        match self {
            DtLimit::Below(dt) => Some(*dt),
            _ => None,
        }
    }
}

impl fmt::Display for DtLimit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DtLimit::Below(dt) => write!(f, "dt < {dt:.4e}"),
            DtLimit::Unbounded => f.write_str("no limit"),
            DtLimit::EveryDt { reason } => write!(f, "unstable at every dt ({reason})"),
        }
    }
}

/// One eigenvalue with the residual of its vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eigenvalue {
    /// The value.
    pub value: Complex<f64>,
    /// ‖A y − λ y‖ / ρ for the unit vector y (ρ the operator's scale).
    pub residual: f64,
}

/// The analysis of one object at one state.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectAnalysis {
    /// The object's name.
    pub object: String,
    /// Where it was linearised.
    pub at: At,
    /// The modulus left out, if any.
    pub without: Option<&'static str>,
    /// Whether every law analysed claims to be conservative (`Law::conservative`): K is then
    /// symmetric and, under damping, the rest shape cannot be dynamically unstable.
    pub conservative: bool,
    /// |uᵀKv − vᵀKu| / (‖u‖ ‖v‖ ‖K‖) for two fixed probes: 0 for a gradient field.
    pub asymmetry: f64,
    /// The largest-modulus eigenvalues of K, largest first.
    pub stiffness: Vec<Eigenvalue>,
    /// Lanczos' largest eigenvalue of K, when the probe finds K symmetric.
    pub lanczos: Option<f64>,
    /// The largest eigenvalue of C (membrane viscosity), if a law depends on velocities.
    pub viscosity: Option<f64>,
    /// The rightmost eigenvalues of the continuous system, rightmost first.
    pub rightmost: Vec<Eigenvalue>,
    /// ρ, the continuous system's spectral scale the tolerance of (b) is relative to.
    pub scale: f64,
    /// (b): an eigenvalue with Re s > 10⁻⁶ ρ and above its residual. Only a verdict at the
    /// rest shape (an equilibrium): at the initial state the linearisation is frozen along a
    /// relaxation path, where a prestressed shape can diverge locally without being unstable.
    pub unstable: bool,
    /// (a): the stable time step of the scene's integrator, from the spectrum.
    pub dt: DtLimit,
    /// The largest dt whose first step from this state moves no node farther than the
    /// blow-up guard allows (half the shortest rest edge): not a stability limit, but a run
    /// above it stops with exit 3 all the same. `None` when no force acts.
    pub guard_dt: Option<f64>,
    /// The modulus that contributes most to the stiffest mode (its Rayleigh quotient).
    pub dominant: Option<&'static str>,
    /// Force evaluations spent.
    pub force_evals: usize,
    /// Operator products of the eigen-solvers (K, C and the filtered system).
    pub products: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// Relative size of a finite-difference step, against the object's mean rest edge (positions)
/// or its velocity scale.
const FD_STEP: f64 = 1e-6;
/// The guard's first-move limit is taken this fraction below the dt at which a node would
/// move exactly the largest move allowed.
const GUARD_MARGIN: f64 = 1e-6;
/// (b)'s tolerance on Re s, relative to the spectral scale ρ.
const UNSTABLE_TOL: f64 = 1e-6;

/// The linearised force field of one object around one state.
struct Linearised<'a> {
    sim: &'a mut Simulation,
    object: usize,
    name: String,
    at: At,
    x0: Vec<Vec3>,
    v0: Vec<Vec3>,
    mask: Option<Vec<bool>>,
    /// Per component: whether the node is free (not pinned).
    free: Vec<bool>,
    /// Orthonormal rigid motions to project out (empty: none).
    rigid: Vec<Vec<f64>>,
    hx: f64,
    hv: f64,
    xp: Vec<Vec3>,
    fp: Vec<Vec3>,
    fm: Vec<Vec3>,
    evals: usize,
}

impl<'a> Linearised<'a> {
    fn new(
        sim: &'a mut Simulation,
        object: usize,
        at: At,
        mask: Option<Vec<bool>>,
    ) -> Linearised<'a> {
        let obj = &sim.objects()[object];
        let range = obj.range.clone();
        let (x0, v0) = match at {
            At::Initial | At::Path { .. } => (
                sim.particles().positions[range.clone()].to_vec(),
                sim.particles().velocities[range.clone()].to_vec(),
            ),
            At::Rest => (obj.rest.positions.clone(), vec![Vec3::zeros(); range.len()]),
        };
        let pinned = &sim.particles().pinned[range.clone()];
        let free: Vec<bool> = pinned.iter().flat_map(|p| [!p; 3]).collect();
        let edges = &obj.rest.edge_lengths;
        let mean_edge = if edges.is_empty() {
            1.0
        } else {
            edges.iter().sum::<f64>() / edges.len() as f64
        };
        let vmax = v0.iter().map(|v| v.amax()).fold(0.0, f64::max);
        let rigid = if pinned.iter().any(|&p| p) || obj.walls.is_some() {
            Vec::new()
        } else {
            rigid_motions(&x0)
        };
        let n = x0.len();
        Linearised {
            name: obj.name.clone(),
            sim,
            object,
            at,
            x0,
            v0,
            mask,
            free,
            rigid,
            hx: FD_STEP * mean_edge,
            hv: FD_STEP * vmax.max(mean_edge),
            xp: vec![Vec3::zeros(); n],
            fp: vec![Vec3::zeros(); n],
            fm: vec![Vec3::zeros(); n],
            evals: 0,
        }
    }

    fn n(&self) -> usize {
        3 * self.x0.len()
    }

    fn forces(&mut self, x: &[Vec3], v: &[Vec3], plus: bool) -> Result<(), StabilityError> {
        self.evals += 1;
        let out = if plus { &mut self.fp } else { &mut self.fm };
        self.sim
            .object_forces(self.object, x, v, self.mask.as_deref(), out)
            .map_err(|detail| StabilityError {
                object: self.name.clone(),
                at: self.at,
                detail,
            })
    }

    /// y = −∂F/∂x · d (velocity = false) or −∂F/∂v · d, by central differences.
    fn jvp(&mut self, d: &[f64], y: &mut [f64], velocity: bool) -> Result<(), StabilityError> {
        let dmax = d.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        if dmax == 0.0 {
            y.fill(0.0);
            return Ok(());
        }
        let h = if velocity { self.hv } else { self.hx } / dmax;
        let base = if velocity {
            self.v0.clone()
        } else {
            self.x0.clone()
        };
        for sign in [1.0, -1.0] {
            for (i, p) in self.xp.iter_mut().enumerate() {
                *p = base[i] + sign * h * Vec3::new(d[3 * i], d[3 * i + 1], d[3 * i + 2]);
            }
            let moved = std::mem::take(&mut self.xp);
            let r = if velocity {
                let x0 = std::mem::take(&mut self.x0);
                let r = self.forces(&x0, &moved, sign > 0.0);
                self.x0 = x0;
                r
            } else {
                let v0 = std::mem::take(&mut self.v0);
                let r = self.forces(&moved, &v0, sign > 0.0);
                self.v0 = v0;
                r
            };
            self.xp = moved;
            r?;
        }
        for (i, (p, m)) in self.fp.iter().zip(&self.fm).enumerate() {
            for k in 0..3 {
                y[3 * i + k] = -(p[k] - m[k]) / (2.0 * h);
            }
        }
        self.mask_pinned(y);
        Ok(())
    }

    fn mask_pinned(&self, x: &mut [f64]) {
        x.iter_mut()
            .zip(&self.free)
            .filter(|(_, f)| !**f)
            .for_each(|(x, _)| *x = 0.0);
    }

    fn project(&self, x: &mut [f64]) {
        self.mask_pinned(x);
        for r in &self.rigid {
            let c = eigen::dot(r, x);
            x.iter_mut().zip(r).for_each(|(a, b)| *a -= c * b);
        }
    }
}

/// The translations and the rotations about the centroid of nodes at `x`, orthonormalised
/// (a direction that vanishes, such as a rotation of a flat or linear object about an axis it
/// lies on, is dropped).
fn rigid_motions(x: &[Vec3]) -> Vec<Vec<f64>> {
    let n = x.len();
    let c = x.iter().sum::<Vec3>() / n.max(1) as f64;
    let mut out: Vec<Vec<f64>> = Vec::new();
    for axis in 0..6 {
        let mut v = vec![0.0; 3 * n];
        for (i, p) in x.iter().enumerate() {
            let u = if axis < 3 {
                let mut e = Vec3::zeros();
                e[axis] = 1.0;
                e
            } else {
                let mut e = Vec3::zeros();
                e[axis - 3] = 1.0;
                e.cross(&(p - c))
            };
            v[3 * i..3 * i + 3].copy_from_slice(u.as_slice());
        }
        let before = eigen::norm(&v);
        for r in &out {
            let d = eigen::dot(r, &v);
            v.iter_mut().zip(r).for_each(|(a, b)| *a -= d * b);
        }
        let after = eigen::norm(&v);
        if after > 1e-8 * before.max(f64::MIN_POSITIVE) {
            v.iter_mut().for_each(|a| *a /= after);
            out.push(v);
        }
    }
    out
}

/// K (`velocities: false`, ∂F/∂x) or C (`velocities: true`, ∂F/∂v) as an operator.
struct Jacobian<'l, 'a> {
    lin: &'l mut Linearised<'a>,
    velocities: bool,
}

impl Operator for Jacobian<'_, '_> {
    type Error = StabilityError;
    fn dim(&self) -> usize {
        self.lin.n()
    }
    fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), StabilityError> {
        self.lin.jvp(x, y, self.velocities)
    }
    fn project(&self, x: &mut [f64]) {
        self.lin.project(x)
    }
}

/// The continuous system ż = A z of the scheme.
struct System<'l, 'a> {
    lin: &'l mut Linearised<'a>,
    scheme: Scheme,
    mass: f64,
    viscous: bool,
    tmp: Vec<f64>,
}

impl Operator for System<'_, '_> {
    type Error = StabilityError;
    fn dim(&self) -> usize {
        match self.scheme {
            Scheme::Overdamped { .. } => self.lin.n(),
            Scheme::Verlet { .. } => 2 * self.lin.n(),
        }
    }
    fn apply(&mut self, z: &[f64], y: &mut [f64]) -> Result<(), StabilityError> {
        match self.scheme {
            Scheme::Overdamped { gamma } => {
                self.lin.jvp(z, y, false)?;
                y.iter_mut().for_each(|a| *a /= -gamma);
            }
            Scheme::Verlet { friction } => {
                let n = self.lin.n();
                let (x, w) = z.split_at(n);
                let (dx, dw) = y.split_at_mut(n);
                dx.copy_from_slice(w);
                self.lin.jvp(x, dw, false)?;
                if self.viscous {
                    self.tmp.resize(n, 0.0);
                    let mut tmp = std::mem::take(&mut self.tmp);
                    self.lin.jvp(w, &mut tmp, true)?;
                    dw.iter_mut().zip(&tmp).for_each(|(a, b)| *a += b);
                    self.tmp = tmp;
                }
                for (a, b) in dw.iter_mut().zip(w) {
                    *a = -(*a + friction * b) / self.mass;
                }
            }
        }
        Ok(())
    }
    fn project(&self, z: &mut [f64]) {
        for half in z.chunks_mut(self.lin.n()) {
            self.lin.project(half);
        }
    }
}

/// `steps` classical Runge–Kutta steps of length `tau` on ż = A z: the operator R(τA)^steps.
struct Filter<O> {
    inner: O,
    tau: f64,
    steps: usize,
}

impl<O: Operator> Operator for Filter<O> {
    type Error = O::Error;
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), O::Error> {
        let n = x.len();
        let t = self.tau;
        y.copy_from_slice(x);
        let (mut k, mut acc, mut arg) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for _ in 0..self.steps {
            acc.fill(0.0);
            arg.copy_from_slice(y);
            for (stage, (weight, next)) in [(1.0, 0.5), (2.0, 0.5), (2.0, 1.0), (1.0, 0.0)]
                .into_iter()
                .enumerate()
            {
                self.inner.apply(&arg, &mut k)?;
                for i in 0..n {
                    acc[i] += weight * k[i];
                    if stage < 3 {
                        arg[i] = y[i] + next * t * k[i];
                    }
                }
            }
            for i in 0..n {
                y[i] += t / 6.0 * acc[i];
            }
        }
        self.inner.project(y);
        Ok(())
    }
    fn project(&self, x: &mut [f64]) {
        self.inner.project(x)
    }
}

/// The Rayleigh quotient s = yᴴAy / yᴴy of the complex vector (re, im), with the relative
/// residual ‖Ay − sy‖ / (‖y‖ scale).
fn rayleigh<O: Operator>(
    op: &mut O,
    (re, im): (&[f64], &[f64]),
    scale: f64,
) -> Result<Eigenvalue, O::Error> {
    let n = re.len();
    let (mut ar, mut ai) = (vec![0.0; n], vec![0.0; n]);
    op.apply(re, &mut ar)?;
    op.apply(im, &mut ai)?;
    let yy = eigen::dot(re, re) + eigen::dot(im, im);
    let num = Complex::new(
        eigen::dot(re, &ar) + eigen::dot(im, &ai),
        eigen::dot(re, &ai) - eigen::dot(im, &ar),
    );
    let s = num / yy;
    let mut r2 = 0.0;
    for i in 0..n {
        let dr = ar[i] - (s.re * re[i] - s.im * im[i]);
        let di = ai[i] - (s.re * im[i] + s.im * re[i]);
        r2 += dr * dr + di * di;
    }
    Ok(Eigenvalue {
        value: s,
        residual: (r2 / yy).sqrt() / scale.max(f64::MIN_POSITIVE),
    })
}

/// The spectral radius of one mode of the scheme's amplification matrix at step `dt`: `k` is
/// the mode's stiffness eigenvalue (per unit mass for Verlet), `c` its viscous eigenvalue
/// (likewise), and for Verlet `g` the friction per unit mass, for overdamped γ.
///
/// Verlet (the damping and the viscous force on the half-step velocity w): w' = (1 − (g+c)dt) w
/// − k dt x, x' = x + dt w'; trace 2 − k dt² − (g+c) dt, determinant 1 − (g+c) dt.
/// Overdamped (v the previous step's F/γ): x' = x + dt v, v' = −(k x' + c v)/γ; trace
/// 1 − (k dt + c)/γ, determinant −c/γ.
pub fn mode_radius(scheme: Scheme, k: Complex<f64>, c: f64, dt: f64) -> f64 {
    let (t, d) = match scheme {
        Scheme::Verlet { friction: g } => (
            Complex::new(2.0 - (g + c) * dt, 0.0) - k * dt * dt,
            Complex::new(1.0 - (g + c) * dt, 0.0),
        ),
        Scheme::Overdamped { gamma } => (
            Complex::new(1.0 - c / gamma, 0.0) - k * (dt / gamma),
            Complex::new(-c / gamma, 0.0),
        ),
    };
    let root = (t * t - d * 4.0).sqrt();
    let a = (t + root) * 0.5;
    let b = (t - root) * 0.5;
    a.norm().max(b.norm())
}

/// The largest dt below which every mode `(k, c)` of `modes` keeps a radius ≤ 1 (a mode that
/// exceeds 1 for dt → 0 makes the scheme unstable at every dt).
pub fn stable_dt(scheme: Scheme, modes: &[(Complex<f64>, f64)]) -> DtLimit {
    const TOL: f64 = 1e-9;
    let mut best = DtLimit::Unbounded;
    // NOTE: what is left of the rigid motions (and of a flat object's out-of-plane motion) is
    // a κ at rounding level, no mode of the scheme.
    let kmax = modes.iter().map(|(k, _)| k.norm()).fold(0.0, f64::max);
    for &(k, c) in modes
        .iter()
        .filter(|(k, c)| k.norm() > 1e-8 * kmax || *c > 0.0)
    {
        let scale = match scheme {
            Scheme::Verlet { friction: g } => 1.0 / (k.norm().sqrt() + g + c).max(1e-300),
            Scheme::Overdamped { gamma } => gamma / (k.norm() + c).max(1e-300),
        };
        let ok = |dt: f64| mode_radius(scheme, k, c, dt) <= 1.0 + TOL;
        let tiny = 1e-7 * scale;
        if !ok(tiny) {
            let reason = match scheme {
                Scheme::Overdamped { gamma } if c >= gamma => format!(
                    "the explicit viscous force: C's eigenvalue {c:.4e} ≥ γ = {gamma} makes |det| = c/γ ≥ 1"
                ),
                _ => format!("mode κ = {:.4e}{:+.4e}i grows as dt → 0", k.re, k.im),
            };
            return DtLimit::EveryDt { reason };
        }
        let mut lo = tiny;
        let mut hi = None;
        while lo < 1e4 * scale {
            let next = lo * 1.02;
            if !ok(next) {
                hi = Some(next);
                break;
            }
            lo = next;
        }
        let Some(mut hi) = hi else { continue };
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if ok(mid) { lo = mid } else { hi = mid }
        }
        best = match best {
            DtLimit::Below(d) if d <= lo => DtLimit::Below(d),
            _ => DtLimit::Below(lo),
        };
    }
    best
}

/// The scheme the analysis uses for the scene's integrator, with the friction of a friction
/// coupling added to a Verlet scheme's; `None` when no integrator moves the nodes.
pub fn scheme_of(sim: &Simulation) -> Option<Scheme> {
    if sim.coupling().is_some_and(|c| c.carries_nodes()) {
        return None;
    }
    let extra = sim.coupling().and_then(|c| c.friction()).unwrap_or(0.0);
    match sim.integrator().scheme()? {
        Scheme::Verlet { friction } => Some(Scheme::Verlet {
            friction: friction + extra,
        }),
        s => Some(s),
    }
}

/// A solver's error as the analysis's: a failed product as it is, a solver that hit its
/// iteration cap with the object and state it was run for.
fn solved<T>(
    r: Result<T, eigen::SolveError<StabilityError>>,
    object: &str,
    at: At,
) -> Result<T, StabilityError> {
    r.map_err(|e| match e {
        eigen::SolveError::Operator(e) => e,
        eigen::SolveError::NotConverged(e) => StabilityError {
            object: object.to_string(),
            at,
            detail: e.to_string(),
        },
    })
}

/// Analyses object `o` at `at` with `scheme`, leaving out modulus `without` if given.
pub fn analyse_object(
    sim: &mut Simulation,
    o: usize,
    at: At,
    scheme: Scheme,
    without: Option<usize>,
    opts: &Options,
) -> Result<ObjectAnalysis, StabilityError> {
    let t0 = Instant::now();
    let obj = &sim.objects()[o];
    let names: Vec<&'static str> = obj.forces.moduli().iter().map(|m| m.name()).collect();
    // Whether every law analysed claims to be conservative (`Law::conservative`).
    let conservative = obj
        .forces
        .moduli()
        .iter()
        .enumerate()
        .all(|(i, m)| without == Some(i) || m.conservative());
    let viscous = obj.needs().velocities;
    let mass = obj.mass;
    let mask = without.map(|w| (0..names.len()).map(|m| m != w).collect::<Vec<bool>>());
    let mut lin = Linearised::new(sim, o, at, mask);
    let object = lin.name.clone();
    let n = lin.n();
    let mut products = 0;

    // Symmetry probe: uᵀKv against vᵀKu.
    let u = eigen::start_vector(n);
    let mut v: Vec<f64> = eigen::start_vector(n + 7)[7..].to_vec();
    v.reverse();
    let (mut ku, mut kv) = (vec![0.0; n], vec![0.0; n]);
    lin.jvp(&u, &mut ku, false)?;
    lin.jvp(&v, &mut kv, false)?;
    let kscale = eigen::norm(&ku).max(eigen::norm(&kv)) / eigen::norm(&u);
    let asymmetry = if kscale > 0.0 {
        (eigen::dot(&u, &kv) - eigen::dot(&v, &ku)).abs()
            / (eigen::norm(&u) * eigen::norm(&v) * kscale)
    } else {
        0.0
    };
    products += 2;

    let k = solved(
        eigen::arnoldi(
            &mut Jacobian {
                lin: &mut lin,
                velocities: false,
            },
            opts.krylov,
            opts.restarts,
            Want::LargestModulus,
            4,
            1e-7,
        ),
        &object,
        at,
    )?;
    products += k.products;
    let kmax = k.ritz.first().map_or(0.0, |r| r.value.norm());
    let stiffness: Vec<Eigenvalue> = k
        .ritz
        .iter()
        .map(|r| Eigenvalue {
            value: r.value,
            residual: r.residual,
        })
        .collect();
    // NOTE: Lanczos needs a symmetric K: the laws' claim decides, the probe confirms it (a
    // claim the probe contradicts is reported, `ObjectAnalysis::claim_contradicted`).
    let lanczos = if conservative && asymmetry < 1e-6 {
        let l = solved(
            eigen::lanczos(
                &mut Jacobian {
                    lin: &mut lin,
                    velocities: false,
                },
                opts.krylov * (opts.restarts + 1),
                1e-8,
            ),
            &object,
            at,
        )?;
        products += l.products;
        Some(l.largest)
    } else {
        None
    };
    let viscosity = if viscous {
        let c = solved(
            eigen::arnoldi(
                &mut Jacobian {
                    lin: &mut lin,
                    velocities: true,
                },
                opts.krylov,
                opts.restarts,
                Want::LargestModulus,
                1,
                1e-7,
            ),
            &object,
            at,
        )?;
        products += c.products;
        Some(c.ritz.first().map_or(0.0, |r| r.value.re.max(0.0)))
    } else {
        None
    };

    // The dominating modulus of the stiffest mode.
    let dominant = match k.ritz.first() {
        Some(top) if names.len() > 1 && without.is_none() => {
            let mut best: Option<(&'static str, f64)> = None;
            for (m, name) in names.iter().enumerate() {
                let only: Vec<bool> = (0..names.len()).map(|i| i == m).collect();
                let saved = lin.mask.replace(only);
                let q = rayleigh(
                    &mut Jacobian {
                        lin: &mut lin,
                        velocities: false,
                    },
                    (&top.vector.0, &top.vector.1),
                    kmax,
                )?;
                lin.mask = saved;
                products += 2;
                if best.is_none_or(|(_, b)| q.value.re > b) {
                    best = Some((name, q.value.re));
                }
            }
            best.map(|(n, _)| n)
        }
        _ => None,
    };

    // The guard's limit on the first move from this state.
    let max_move = lin.sim.objects()[o].max_step_move;
    let (x0, v0) = (lin.x0.clone(), lin.v0.clone());
    lin.forces(&x0, &v0, true)?;
    let guard_dt = lin
        .fp
        .iter()
        .zip(&v0)
        .zip(lin.free.chunks(3))
        .filter(|(_, free)| free[0])
        .filter_map(|((f, v), _)| {
            let (f, v) = (f.norm(), v.norm());
            match scheme {
                Scheme::Overdamped { gamma } => (f > 0.0).then(|| gamma * max_move / f),
                // |dt v + dt² F/(2m)| ≤ dt |v| + dt² |F|/(2m) ≤ max_move.
                Scheme::Verlet { .. } => {
                    let a = f / (2.0 * mass);
                    if a > 0.0 {
                        Some((-v + (v * v + 4.0 * a * max_move).sqrt()) / (2.0 * a))
                    } else if v > 0.0 {
                        Some(max_move / v)
                    } else {
                        None
                    }
                }
            }
        })
        .fold(None, |m: Option<f64>, d| Some(m.map_or(d, |m| m.min(d))))
        // NOTE: at the limit itself a node moves exactly the largest move and rounding decides
        // (`paper/tetrahedron-proportional` failed at step 1 of a trial at it): the largest dt
        // strictly below.
        .map(|d| d * (1.0 - GUARD_MARGIN));

    // (a) from the extreme modes.
    let (per_mass, cmax) = match scheme {
        Scheme::Verlet { .. } => (1.0 / mass, viscosity.unwrap_or(0.0) / mass),
        Scheme::Overdamped { .. } => (1.0, viscosity.unwrap_or(0.0)),
    };
    let scheme_per_mass = match scheme {
        Scheme::Verlet { friction } => Scheme::Verlet {
            friction: friction / mass,
        },
        s => s,
    };
    let mut modes: Vec<(Complex<f64>, f64)> = Vec::new();
    for e in &stiffness {
        for c in [0.0, cmax] {
            modes.push((e.value * per_mass, c));
        }
    }
    if let Some(l) = lanczos {
        modes.push((Complex::new(l * per_mass, 0.0), cmax));
    }
    let dt = stable_dt(scheme_per_mass, &modes);

    // (b) the rightmost eigenvalues of the continuous system.
    let scale = match scheme {
        Scheme::Verlet { friction } => (kmax / mass).sqrt() + (friction + cmax * mass) / mass,
        Scheme::Overdamped { gamma } => kmax / gamma,
    };
    let mut rightmost = Vec::new();
    if scale > 0.0 && opts.rightmost {
        let mut filter = Filter {
            inner: System {
                lin: &mut lin,
                scheme,
                mass,
                viscous,
                tmp: Vec::new(),
            },
            tau: 2.0 / scale,
            steps: opts.filter_steps,
        };
        let r = solved(
            eigen::arnoldi(
                &mut filter,
                opts.rightmost_krylov,
                1,
                Want::LargestModulus,
                3,
                1e-8,
            ),
            &object,
            at,
        )?;
        products += r.products * 4 * opts.filter_steps;
        let mut system = filter.inner;
        for ritz in &r.ritz {
            rightmost.push(rayleigh(
                &mut system,
                (&ritz.vector.0, &ritz.vector.1),
                scale,
            )?);
            products += 2;
        }
        rightmost.sort_by(|a, b| b.value.re.total_cmp(&a.value.re));
    }
    // NOTE: an eigenvalue counts only when its real part also exceeds its own residual, the
    // uncertainty of the Rayleigh quotient.
    let unstable = rightmost
        .iter()
        .any(|e| e.value.re > UNSTABLE_TOL * scale && e.value.re > e.residual * scale);
    let force_evals = lin.evals;
    Ok(ObjectAnalysis {
        object,
        at,
        without: without.map(|w| names[w]),
        conservative,
        asymmetry,
        stiffness,
        lanczos,
        viscosity,
        rightmost,
        scale,
        unstable,
        dt,
        guard_dt,
        dominant,
        force_evals,
        products,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

impl ObjectAnalysis {
    /// Whether the laws claim to be conservative but the symmetry probe finds K not symmetric
    /// (a law's `conservative()` is wrong, or the finite differences are).
    pub fn claim_contradicted(&self) -> bool {
        self.conservative && self.asymmetry >= 1e-6
    }
}

/// Both states of one object, and when the rest shape is dynamically unstable the runs there
/// with each modulus left out (only when `removals`).
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectReport {
    /// The object's name.
    pub object: String,
    /// Its node count.
    pub nodes: usize,
    /// The analyses at the initial state and at the rest shape.
    pub states: Vec<ObjectAnalysis>,
    /// With each modulus left out in turn, at the rest shape when it was found unstable.
    pub removals: Vec<ObjectAnalysis>,
    /// The stable dt at states along a relaxation run ([`along_path`]), if one was run.
    pub path: Vec<ObjectAnalysis>,
}

impl ObjectReport {
    /// The predicted stable step: the smallest of the states' and the path samples' spectral
    /// limits and guard limits (`None` when the spectrum gives no finite limit: unbounded or
    /// unstable at every dt).
    pub fn dt(&self) -> Option<f64> {
        let spectral = self.spectral_dt()?;
        Some(
            self.states
                .iter()
                .chain(&self.path)
                .filter_map(|a| a.guard_dt)
                .fold(spectral, f64::min),
        )
    }

    /// The smallest spectral limit alone.
    pub fn spectral_dt(&self) -> Option<f64> {
        self.states
            .iter()
            .chain(&self.path)
            .filter_map(|a| a.dt.dt())
            .fold(None, |m, d| Some(m.map_or(d, |m: f64| m.min(d))))
    }

    /// The smallest guard limit alone.
    pub fn guard_dt(&self) -> Option<f64> {
        self.states
            .iter()
            .chain(&self.path)
            .filter_map(|a| a.guard_dt)
            .fold(None, |m, d| Some(m.map_or(d, |m: f64| m.min(d))))
    }

    /// Whether the object is dynamically unstable: at its rest shape, the equilibrium.
    pub fn unstable(&self) -> bool {
        self.rest().is_some_and(|a| a.unstable)
    }

    /// The analysis at the rest shape.
    pub fn rest(&self) -> Option<&ObjectAnalysis> {
        self.states.iter().find(|a| a.at == At::Rest)
    }

    /// The moduli whose removal alone makes the rest shape stable.
    pub fn culprits(&self) -> Vec<&'static str> {
        self.removals
            .iter()
            .filter(|r| r.at == At::Rest && !r.unstable)
            .filter_map(|r| r.without)
            .collect()
    }

    /// The first state's every-dt reason, if any.
    pub fn every_dt(&self) -> Option<&str> {
        self.states.iter().find_map(|a| match &a.dt {
            DtLimit::EveryDt { reason } => Some(reason.as_str()),
            _ => None,
        })
    }
}

/// The analysis of every object of `sim` at its initial state and rest shape, with the
/// per-modulus removals when `removals` and the rest shape is unstable. Objects with more than
/// `opts.max_nodes` nodes are skipped (not in the result). `None` when no integrator moves
/// the nodes.
pub fn analyse(
    sim: &mut Simulation,
    opts: &Options,
    removals: bool,
) -> Result<Option<Vec<ObjectReport>>, StabilityError> {
    let Some(scheme) = scheme_of(sim) else {
        return Ok(None);
    };
    let mut out = Vec::new();
    for o in 0..sim.objects().len() {
        let obj = &sim.objects()[o];
        let nodes = obj.mesh.nodes();
        if nodes > opts.max_nodes {
            continue;
        }
        let object = obj.name.clone();
        let moduli = obj.forces.moduli().len();
        let mut states = Vec::new();
        let mut removed = Vec::new();
        for at in [At::Initial, At::Rest] {
            let a = analyse_object(sim, o, at, scheme, None, opts)?;
            if removals && at == At::Rest && a.unstable && moduli > 1 {
                for m in 0..moduli {
                    removed.push(analyse_object(sim, o, at, scheme, Some(m), opts)?);
                }
            }
            states.push(a);
        }
        out.push(ObjectReport {
            object,
            nodes,
            states,
            removals: removed,
            path: Vec::new(),
        });
    }
    Ok(Some(out))
}

/// Samples the stable dt along the relaxation: the scene `src` rebuilt at `dt_run` (a
/// fraction of the prediction, so that the run itself is stable), stepped
/// `opts.path_steps` steps, its stiffness analysed at steps 1, 2, 3, 5, 10, 20, 30, 60, 100,
/// 300, … (no rightmost eigenvalues) and the samples added to `reports`. A large deformation passes through shapes
/// stiffer than both the initial and the rest one (issue 11's case 3: the two states alone
/// predicted 2.4 times the measured limit). A run that fails stops the sampling there.
pub fn along_path(
    reports: &mut [ObjectReport],
    src: &crate::SceneSource,
    load: &crate::LoadOptions,
    dt_run: f64,
    opts: &Options,
) -> Result<(), StabilityError> {
    let scene_error = |e: crate::SceneError| StabilityError {
        object: String::new(),
        at: At::Initial,
        detail: format!("rebuilding the scene for the relaxation run: {e}"),
    };
    let mut spec = src.parse().map_err(scene_error)?;
    // With a fluid the step must divide the LB step: the largest tau/n at or below dt_run.
    let dt_run = match &spec.fluid {
        Some(f) if f.tau > 0.0 && dt_run > 0.0 => {
            crate::fluid::largest_dividing_step(f.tau, dt_run)
        }
        _ => dt_run,
    };
    spec.dt = Some(dt_run);
    let built = crate::build::build(src, spec, load).map_err(scene_error)?;
    let mut sim = crate::simulation::simulate(built.parts, src).map_err(scene_error)?;
    let Some(scheme) = scheme_of(&sim) else {
        return Ok(());
    };
    let sample = Options {
        rightmost: false,
        ..*opts
    };
    // NOTE: dense in the first steps: a stretched shape is stiffest (and its forces largest,
    // the guard's limit smallest) early in its relaxation, which the samples from step 10
    // missed (issue 11: the sphere393 scenes 3–4 % and the proportional tetrahedron 0.7 %
    // above the bisected limit).
    const SAMPLES: [u64; 13] = [1, 2, 3, 5, 10, 20, 30, 60, 100, 300, 1000, 3000, 10000];
    for step in 1..=opts.path_steps {
        if sim.step().is_err() {
            break;
        }
        if !SAMPLES.contains(&step) {
            continue;
        }
        for r in reports.iter_mut() {
            let Some(o) = sim.objects().iter().position(|o| o.name == r.object) else {
                continue;
            };
            let mut a = analyse_object(&mut sim, o, At::Initial, scheme, None, &sample)?;
            a.at = At::Path { step };
            r.path.push(a);
        }
    }
    Ok(())
}

/// K = −∂F/∂x of object `o` at `at` as a dense matrix, column by column from the same
/// finite differences the solvers use (3N products: for tests and small meshes).
pub fn dense_stiffness(
    sim: &mut Simulation,
    o: usize,
    at: At,
) -> Result<nalgebra::DMatrix<f64>, StabilityError> {
    let mut lin = Linearised::new(sim, o, at, None);
    let n = lin.n();
    let mut k = nalgebra::DMatrix::<f64>::zeros(n, n);
    let mut e = vec![0.0; n];
    let mut col = vec![0.0; n];
    for j in 0..n {
        e[j] = 1.0;
        lin.jvp(&e, &mut col, false)?;
        e[j] = 0.0;
        k.set_column(j, &nalgebra::DVector::from_column_slice(&col));
    }
    Ok(k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{LoadOptions, SceneSource, load};
    use nalgebra::DMatrix;

    fn scene(moduli: &str, integrator: &str, dt: f64) -> crate::Scene {
        let text = format!(
            "(objects: [(name: \"s\", mesh: icosphere(level: 1), deform: [scale(factors: (1.2, 1.0, 0.9))], \
             moduli: [{moduli}], mass: 1.0)], integrator: {integrator}, dt: {dt:?}, stop: steps(10))"
        );
        load(&SceneSource::from_text("t", text), &LoadOptions::default()).unwrap()
    }

    /// K's asymmetry max |K − Kᵀ| / max |K| at `at`, from the dense finite differences.
    fn dense_asymmetry(moduli: &str, at: At) -> f64 {
        let mut s = scene(moduli, "overdamped(gamma: 1.0)", 0.01);
        let k = dense_stiffness(&mut s.sim, 0, at).unwrap();
        (&k - k.transpose()).amax() / k.amax()
    }

    #[test]
    fn k_is_symmetric_exactly_for_the_gradient_laws() {
        // MODEL.md §2: stretching, bending and volume_uniform are gradients of an energy, so
        // their K is a Hessian; the area laws and volume_proportional are not.
        for at in [At::Rest, At::Initial] {
            for moduli in [
                "stretching(ks: 1.0)",
                "stretching(ks: 1.0), bending(kb: 0.3), volume_uniform(kv: 1.0)",
            ] {
                let asym = dense_asymmetry(moduli, at);
                assert!(asym < 1e-6, "{moduli} at the {at}: {asym}");
            }
            // The Dupin allocation is along w_X, not along ∂S/∂X: not a gradient.
            let asym = dense_asymmetry("stretching(ks: 1.0), local_area_uniform(kal: 1.0)", at);
            assert!(asym > 1e-3, "local_area_uniform at the {at}: {asym}");
        }
    }

    #[test]
    fn lanczos_and_arnoldi_match_the_dense_jacobian() {
        let mut s = scene(
            "stretching(ks: 1.0), bending(kb: 0.3), volume_uniform(kv: 1.0)",
            "overdamped(gamma: 1.0)",
            0.01,
        );
        let scheme = scheme_of(&s.sim).unwrap();
        let a = analyse_object(&mut s.sim, 0, At::Rest, scheme, None, &Options::default()).unwrap();
        let k = dense_stiffness(&mut s.sim, 0, At::Rest).unwrap();
        let asym = (&k - k.transpose()).amax() / k.amax();
        assert!(asym < 1e-6, "a gradient field's K is symmetric: {asym}");
        let exact = eigen::symmetric_largest(&k).unwrap();
        let lanczos = a.lanczos.expect("the probe finds K symmetric");
        assert!(
            (lanczos - exact).abs() < 1e-6 * exact,
            "{lanczos} vs {exact}"
        );
        let arnoldi = a.stiffness[0].value;
        assert!(
            (arnoldi.norm() - exact).abs() < 1e-6 * exact,
            "{arnoldi} vs {exact}"
        );
        // Overdamped explicit Euler: dt < 2γ/λ_max.
        let DtLimit::Below(dt) = a.dt else {
            panic!("{:?}", a.dt)
        };
        assert!(
            (dt - 2.0 / exact).abs() < 1e-5 * dt,
            "{dt} vs {}",
            2.0 / exact
        );
    }

    #[test]
    fn arnoldi_rightmost_matches_the_dense_damped_system() {
        let mut s = scene(
            "stretching(ks: 0.2), local_area_proportional(kal: 1.0), global_area_proportional(kag: 1.0), volume_proportional(kv: 1.0)",
            "verlet(damping: 0.5)",
            0.01,
        );
        let scheme = scheme_of(&s.sim).unwrap();
        for at in [At::Rest, At::Initial] {
            let a = analyse_object(&mut s.sim, 0, at, scheme, None, &Options::default()).unwrap();
            let k = dense_stiffness(&mut s.sim, 0, at).unwrap();
            let n = k.nrows();
            // The rigid motions are projected out of the analysis: project them out of K too.
            let x: Vec<Vec3> = match at {
                At::Rest => s.sim.objects()[0].rest.positions.clone(),
                _ => s.sim.particles().positions[s.sim.objects()[0].range.clone()].to_vec(),
            };
            let mut p = DMatrix::<f64>::identity(n, n);
            for r in rigid_motions(&x) {
                let r = nalgebra::DVector::from_vec(r);
                p -= &r * r.transpose();
            }
            let kp = &p * k * &p;
            let mut sys = DMatrix::<f64>::zeros(2 * n, 2 * n);
            for i in 0..n {
                sys[(i, n + i)] = 1.0;
                sys[(n + i, n + i)] = -0.5;
                for j in 0..n {
                    sys[(n + i, j)] = -kp[(i, j)];
                }
            }
            let values = eigen::dense_eigenvalues(&sys).unwrap();
            let rho = a.scale;
            let rightmost = values
                .iter()
                .filter(|z| z.norm() > 1e-7 * rho)
                .map(|z| z.re)
                .fold(f64::NEG_INFINITY, f64::max);
            let found = a.rightmost[0].value.re;
            assert!(
                (found - rightmost).abs() < 1e-4 * rho,
                "{at}: Arnoldi {found} vs dense {rightmost} (ρ {rho})"
            );
            // And K's largest modulus against the dense one.
            let kmax = eigen::dense_eigenvalues(&kp)
                .unwrap()
                .iter()
                .map(|z| z.norm())
                .fold(0.0, f64::max);
            assert!((a.stiffness[0].value.norm() - kmax).abs() < 1e-6 * kmax);
        }
    }

    #[test]
    fn the_predicted_dt_is_just_below_the_limit_a_run_finds() {
        let text = |dt: f64| {
            format!(
                "(objects: [(name: \"s\", mesh: icosphere(level: 1), deform: [scale(factors: (1.2, 1.0, 0.9))], \
                 moduli: [stretching(ks: 1.0), local_area_uniform(kal: 1.0), volume_uniform(kv: 1.0)])], \
                 integrator: overdamped(gamma: 1.0), dt: {dt:?}, stop: steps(10))"
            )
        };
        let src = SceneSource::from_text("t", text(0.01));
        let mut s = load(&src, &LoadOptions::default()).unwrap();
        let r = analyse(&mut s.sim, &Options::default(), false)
            .unwrap()
            .unwrap();
        let dt = r[0].dt().unwrap();
        let opts = LoadOptions::default();
        let below = bisect::trial(&src, &opts, 0.97 * dt, 2000).unwrap();
        assert!(below.stable, "{below:?}");
        let above = bisect::trial(&src, &opts, 1.1 * dt, 2000).unwrap();
        assert!(!above.stable, "{above:?}");
    }

    #[test]
    fn explicit_membrane_viscosity_above_the_friction_is_unstable_at_every_dt() {
        let viscous = |kvisc: f64| {
            let mut s = scene(
                &format!("stretching(ks: 1.0), membrane_viscosity(kvisc: {kvisc:?})"),
                "overdamped(gamma: 1.0)",
                0.001,
            );
            let scheme = scheme_of(&s.sim).unwrap();
            analyse_object(&mut s.sim, 0, At::Rest, scheme, None, &Options::default()).unwrap()
        };
        let strong = viscous(0.5);
        assert!(strong.viscosity.unwrap() > 1.0, "{:?}", strong.viscosity);
        assert!(
            matches!(strong.dt, DtLimit::EveryDt { .. }),
            "{:?}",
            strong.dt
        );
        let weak = viscous(0.05);
        assert!(weak.viscosity.unwrap() < 1.0);
        assert!(matches!(weak.dt, DtLimit::Below(_)), "{:?}", weak.dt);
    }

    #[test]
    fn a_verlet_spring_is_stable_below_two_over_omega() {
        // k/m = 4: ω = 2, dt < 2/ω = 1 without damping.
        let s = Scheme::Verlet { friction: 0.0 };
        let DtLimit::Below(dt) = stable_dt(s, &[(Complex::new(4.0, 0.0), 0.0)]) else {
            panic!("bounded")
        };
        assert!((dt - 1.0).abs() < 1e-6, "{dt}");
    }

    #[test]
    fn an_overdamped_spring_is_stable_below_two_gamma_over_k() {
        let s = Scheme::Overdamped { gamma: 3.0 };
        let DtLimit::Below(dt) = stable_dt(s, &[(Complex::new(2.0, 0.0), 0.0)]) else {
            panic!("bounded")
        };
        assert!((dt - 3.0).abs() < 1e-6, "{dt}");
        // A complex eigenvalue: |1 − dt λ/γ| < 1 is dt < 2γ Re λ / |λ|².
        let l = Complex::new(2.0, 1.0);
        let DtLimit::Below(dt) = stable_dt(s, &[(l, 0.0)]) else {
            panic!()
        };
        assert!((dt - 2.0 * 3.0 * 2.0 / 5.0).abs() < 1e-6, "{dt}");
    }

    #[test]
    fn explicit_viscosity_at_or_above_gamma_is_unstable_at_every_dt() {
        let s = Scheme::Overdamped { gamma: 1.0 };
        assert!(matches!(
            stable_dt(s, &[(Complex::new(2.0, 0.0), 1.2)]),
            DtLimit::EveryDt { .. }
        ));
        assert!(matches!(
            stable_dt(s, &[(Complex::new(2.0, 0.0), 0.8)]),
            DtLimit::Below(_)
        ));
    }
}
