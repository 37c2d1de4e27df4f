//! Shared helpers for oif's cross-crate integration tests (the tests live in `tests/tests/`),
//! and the input fuzzer ([`fuzz`]; its long run is `cargo run --release -p oif-tests --bin fuzz`).

use oif_core::{
    BuildContext, ForceContext, ForceSet, Law, Mesh, ModulusError, ObjectQuantities, RestShape,
    Surface, Vec3, shapes,
};

pub mod fuzz;

// The crates whose moduli the tests look up by name must be linked.
use oif_custom_modulus as _;
use oif_forces as _;

/// Asserts that each of `files` (paths relative to both) has the same bytes in run folder `a`
/// as in `b`, naming the first that differs.
pub fn assert_same_files(a: &std::path::Path, b: &std::path::Path, files: &[&str]) {
    for f in files {
        let read = |d: &std::path::Path| {
            std::fs::read(d.join(f)).unwrap_or_else(|e| panic!("{}: {e}", d.join(f).display()))
        };
        assert!(
            read(a) == read(b),
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

/// A mesh with its rest shape taken at `positions`.
pub struct Body {
    /// Topology.
    pub mesh: Mesh,
    /// Rest shape.
    pub rest: RestShape,
}

impl Body {
    /// Builds a body from node positions and triangles.
    pub fn new(positions: &[Vec3], triangles: &[[usize; 3]], surface: Surface) -> Body {
        let (mesh, _) = Mesh::new(positions, triangles, surface).expect("test mesh is valid");
        let rest = RestShape::new(&mesh, positions).expect("rest shape");
        Body { mesh, rest }
    }

    /// A unit icosphere subdivided `level` times, at rest.
    pub fn icosphere(level: u32) -> Body {
        let (p, t) = shapes::icosphere(level);
        Body::new(&p, &t, Surface::Closed)
    }

    /// Builds the registered modulus `name` with RON parameters `params`, e.g. `"(kal: 1.0)"`.
    pub fn modulus(&self, name: &str, params: &str) -> Law {
        build(name, params, self).unwrap_or_else(|e| panic!("building {name}{params}: {e}"))
    }

    /// Forces of `m` at `x` with velocities `v`.
    pub fn forces(&self, m: &mut Law, x: &[Vec3], v: &[Vec3]) -> Vec<Vec3> {
        self.with_context(x, v, m.needs(), |ctx, f| m.add_forces(ctx, f))
            .expect("finite forces")
    }

    /// Forces of a whole [`ForceSet`] at `x` with velocities `v`, as the engine computes them.
    pub fn set_forces(
        &self,
        set: &mut ForceSet,
        x: &[Vec3],
        v: &[Vec3],
    ) -> Result<Vec<Vec3>, ModulusError> {
        self.with_context(x, v, set.needs(), |ctx, f| set.add_forces(ctx, f))
    }

    /// Runs `add` on zeroed forces with the context of this body at `x`, `v` and the object
    /// quantities `needs` asks for.
    fn with_context(
        &self,
        x: &[Vec3],
        v: &[Vec3],
        needs: oif_core::Needs,
        add: impl FnOnce(&ForceContext<'_>, &mut [Vec3]) -> Result<(), ModulusError>,
    ) -> Result<Vec<Vec3>, ModulusError> {
        let q = ObjectQuantities::compute(&self.mesh, x, needs);
        let ctx = ForceContext {
            mesh: &self.mesh,
            rest: &self.rest,
            positions: x,
            velocities: v,
            object: &q,
        };
        let mut f = vec![Vec3::zeros(); x.len()];
        add(&ctx, &mut f)?;
        Ok(f)
    }

    /// Energy of `m` at `x`.
    pub fn energy(&self, m: &Law, x: &[Vec3]) -> f64 {
        let q = ObjectQuantities::compute(&self.mesh, x, m.needs());
        let v = vec![Vec3::zeros(); x.len()];
        let ctx = ForceContext {
            mesh: &self.mesh,
            rest: &self.rest,
            positions: x,
            velocities: &v,
            object: &q,
        };
        m.energy(&ctx)
    }

    /// Rest positions.
    pub fn x0(&self) -> Vec<Vec3> {
        self.rest.positions.clone()
    }
}

/// Builds registered modulus `name` from RON `params` through the registry, as a scene would.
pub fn build(name: &str, params: &str, body: &Body) -> Result<Law, String> {
    let factory = oif_core::ModulusFactory::find(name).map_err(|e| e.to_string())?;
    let mut de = ron::Deserializer::from_str(params).map_err(|e| e.to_string())?;
    let spec = (factory.parse)(&mut <dyn erased_serde::Deserializer>::erase(&mut de))
        .map_err(|e| e.to_string())?;
    spec.build(&BuildContext {
        object: "test",
        mesh: &body.mesh,
        rest: &body.rest,
    })
    .map_err(|e| e.to_string())
}

/// A small deterministic generator (SplitMix64) so tests need no RNG crate.
pub struct Rng(pub u64);

impl Rng {
    /// Next value uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A vector with components uniform in [−a, a).
    pub fn vec(&mut self, a: f64) -> Vec3 {
        Vec3::new(
            self.uniform() - 0.5,
            self.uniform() - 0.5,
            self.uniform() - 0.5,
        ) * (2.0 * a)
    }
}

/// `x` with every node displaced by a random vector of components in [−a, a).
pub fn perturb(x: &[Vec3], a: f64, rng: &mut Rng) -> Vec<Vec3> {
    x.iter().map(|p| p + rng.vec(a)).collect()
}

/// Net force Σ F and net torque Σ x × F about the origin.
pub fn net(x: &[Vec3], f: &[Vec3]) -> (Vec3, Vec3) {
    let force = f.iter().sum();
    let torque = x.iter().zip(f).map(|(x, f)| x.cross(f)).sum();
    (force, torque)
}

/// Node centroid.
pub fn centroid(x: &[Vec3]) -> Vec3 {
    x.iter().sum::<Vec3>() / x.len() as f64
}

/// Energy-conserving laws, each as (name, RON parameters).
pub const CONSERVATIVE: [(&str, &str); 3] = [
    ("stretching", "(ks: 1.3, kslin: 0.7)"),
    ("bending", "(kb: 0.9)"),
    ("volume_uniform", "(kv: 1.1)"),
];

/// Every law that must be force-free and torque-free.
pub const BALANCED: [(&str, &str); 7] = [
    ("stretching", "(ks: 1.3, kslin: 0.7)"),
    ("bending", "(kb: 0.9)"),
    ("local_area_proportional", "(kal: 1.2)"),
    ("global_area_proportional", "(kag: 0.8)"),
    ("volume_uniform", "(kv: 1.1)"),
    ("volume_proportional", "(kv: 1.4)"),
    ("membrane_viscosity", "(kvisc: 0.6)"),
];

/// Every law of `oif-forces`, each once, built for `body` with the benchmark's parameters
/// and in its order ([`oif_forces::bench::specs`], one per name the crate registers).
pub fn all_laws(body: &Body) -> Vec<Law> {
    let laws = buildable_laws(body);
    assert_eq!(
        laws.len(),
        oif_forces::registered().len(),
        "every law builds"
    );
    laws
}

/// The laws of `oif-forces` that build for `body` with the benchmark's parameters (on an
/// open mesh the volume laws refuse), in the benchmark's order.
pub fn buildable_laws(body: &Body) -> Vec<Law> {
    let ctx = BuildContext {
        object: "test",
        mesh: &body.mesh,
        rest: &body.rest,
    };
    oif_forces::bench::specs()
        .iter()
        .filter_map(|s| s.build(&ctx).ok())
        .collect()
}

/// The `.ron` files of `dir`, sorted by path (the folders of scenes the tests run one by one:
/// `bad-scenes/`, `fuzz-regressions/`).
pub fn ron_files(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    files
}

/// A circle in the import graph `graph` (module → the modules it names), as the modules along
/// it from the first to the one that closes it, or `None`. Depth-first in the map's order, so
/// the same graph always gives the same circle; names without an entry are leaves. The
/// architecture tests of `core` and `scenarios` share it.
pub fn import_circle(
    graph: &std::collections::BTreeMap<String, std::collections::BTreeSet<String>>,
) -> Option<Vec<String>> {
    use std::collections::{BTreeMap, BTreeSet};
    // A module met again while still on the path closes a circle.
    fn visit(
        m: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if done.contains(m) {
            return None;
        }
        if let Some(at) = path.iter().position(|p| p == m) {
            let mut circle = path[at..].to_vec();
            circle.push(m.to_owned());
            return Some(circle);
        }
        path.push(m.to_owned());
        for next in graph.get(m).into_iter().flatten() {
            if graph.contains_key(next)
                && let Some(c) = visit(next, graph, path, done)
            {
                return Some(c);
            }
        }
        path.pop();
        done.insert(m.to_owned());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|m| visit(m, graph, &mut Vec::new(), &mut done))
}

#[cfg(test)]
mod tests {
    use super::import_circle;
    use std::collections::{BTreeMap, BTreeSet};

    fn graph(edges: &[(&str, &[&str])]) -> BTreeMap<String, BTreeSet<String>> {
        edges
            .iter()
            .map(|(m, to)| {
                (
                    (*m).to_owned(),
                    to.iter().map(|t| (*t).to_owned()).collect(),
                )
            })
            .collect()
    }

    #[test]
    fn an_import_circle_is_found_and_a_tree_has_none() {
        let g = graph(&[("a", &["b", "x"]), ("b", &["c"]), ("c", &["a"]), ("d", &[])]);
        assert_eq!(
            import_circle(&g),
            Some(vec!["a".into(), "b".into(), "c".into(), "a".into()])
        );
        let tree = graph(&[("a", &["b", "c"]), ("b", &["c"]), ("c", &[])]);
        assert_eq!(import_circle(&tree), None);
    }
}
