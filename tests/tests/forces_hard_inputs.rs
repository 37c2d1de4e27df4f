//! Hard inputs give a typed error at mesh build, or finite forces: never a panic, never a
//! silent NaN.

use oif_core::{ForceContext, MeshError, ModulusError, ObjectQuantities, Surface, Vec3, shapes};
use oif_core::{Mesh, RestShape};
use oif_tests::{BALANCED, Body};
use proptest::prelude::*;

fn v(x: f64, y: f64, z: f64) -> Vec3 {
    Vec3::new(x, y, z)
}

fn build(p: &[Vec3], t: &[[usize; 3]], s: Surface) -> Result<Mesh, MeshError> {
    Mesh::new(p, t, s).map(|(m, _)| m)
}

#[test]
fn degenerate_triangles_are_refused_naming_the_triangle() {
    let (mut p, t) = shapes::tetrahedron();
    // Coincident vertices.
    let mut q = p.clone();
    q[3] = q[0];
    assert!(matches!(
        build(&q, &t, Surface::Closed),
        Err(MeshError::ZeroArea { .. })
    ));
    // Collinear vertices in one open triangle.
    let line = [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(2.0, 0.0, 0.0)];
    assert!(matches!(
        build(&line, &[[0, 1, 2]], Surface::Open),
        Err(MeshError::ZeroArea { triangle: 0, .. })
    ));
    // A flat tetrahedron has zero-area faces or zero volume.
    p[3] = v(0.3, 0.3, 0.0);
    let flat = build(&p, &t, Surface::Closed).unwrap_err();
    assert!(
        matches!(
            flat,
            MeshError::ZeroArea { .. } | MeshError::ZeroVolume { .. }
        ),
        "{flat}"
    );
    // A repeated node inside a triangle.
    assert!(matches!(
        build(&line, &[[0, 1, 1]], Surface::Open),
        Err(MeshError::RepeatedVertex { .. })
    ));
}

#[test]
fn non_finite_coordinates_are_refused() {
    let (mut p, t) = shapes::tetrahedron();
    p[2].y = f64::NAN;
    assert!(matches!(
        build(&p, &t, Surface::Closed),
        Err(MeshError::NonFinite { node: 2, .. })
    ));
    p[2].y = f64::INFINITY;
    assert!(matches!(
        build(&p, &t, Surface::Closed),
        Err(MeshError::NonFinite { node: 2, .. })
    ));
}

#[test]
fn topology_errors_name_what_is_wrong() {
    let (p, t) = shapes::tetrahedron();
    // One triangle flipped against its neighbours.
    let mut bad = t.clone();
    bad[2].swap(1, 2);
    let err = build(&p, &bad, Surface::Closed).unwrap_err();
    assert!(
        matches!(err, MeshError::InconsistentOrientation { .. }),
        "{err}"
    );
    assert!(err.to_string().contains("triangle"), "{err}");
    // A hole.
    assert!(matches!(
        build(&p, &t[..3], Surface::Closed),
        Err(MeshError::OpenEdge { .. })
    ));
    // Three triangles on one edge.
    let mut p5 = p.clone();
    p5.push(v(0.5, -1.0, 0.2));
    let mut fan = t.clone();
    fan.push([0, 1, 4]);
    assert!(matches!(
        build(&p5, &fan, Surface::Open),
        Err(MeshError::NonManifoldEdge {
            a: 0,
            b: 1,
            count: 3,
            ..
        })
    ));
    // Two tetrahedra sharing one vertex: every edge is fine, the vertex is not.
    let mut two = p.clone();
    two.extend([v(-1.0, 0.0, 0.0), v(0.0, -1.0, 0.0), v(0.0, 0.0, -1.0)]);
    let mut tt = t.clone();
    tt.extend([[0, 5, 4], [0, 4, 6], [0, 6, 5], [4, 5, 6]]);
    let err = build(&two, &tt, Surface::Closed).unwrap_err();
    assert!(
        matches!(err, MeshError::NonManifoldVertex { node: 0 }),
        "{err}"
    );
    // Duplicates, unused nodes, bad indices, disconnected parts.
    let mut dup = t.clone();
    dup.push([1, 2, 0]);
    assert!(build(&p, &dup, Surface::Open).is_err());
    let mut extra = p.clone();
    extra.push(v(9.0, 9.0, 9.0));
    assert!(matches!(
        build(&extra, &t, Surface::Closed),
        Err(MeshError::UnusedNode { node: 4 })
    ));
    assert!(matches!(
        build(&p, &[[0, 1, 7]], Surface::Open),
        Err(MeshError::IndexOutOfRange { index: 7, .. })
    ));
    let mut apart = p.clone();
    apart.extend(p.iter().map(|q| q + v(5.0, 0.0, 0.0)));
    let mut both = t.clone();
    both.extend(t.iter().map(|tri| [tri[0] + 4, tri[1] + 4, tri[2] + 4]));
    assert!(matches!(
        build(&apart, &both, Surface::Closed),
        Err(MeshError::Disconnected { parts: 2, .. })
    ));
    assert!(matches!(
        build(&[], &[], Surface::Closed),
        Err(MeshError::Empty { .. })
    ));
}

#[test]
fn a_triangle_collapsed_during_a_run_is_a_typed_error() {
    let sphere = Body::icosphere(1);
    let mut x = sphere.x0();
    let t = sphere.mesh.triangles()[5].0;
    x[t[1]] = x[t[0]];
    x[t[2]] = x[t[0]];
    let vel = vec![Vec3::zeros(); x.len()];
    for (name, params) in BALANCED.iter().chain(&[
        ("local_area_uniform", "(kal: 1.0)"),
        ("global_area_uniform", "(kag: 1.0)"),
    ]) {
        let mut m = sphere.modulus(name, params);
        let q = ObjectQuantities::compute(&sphere.mesh, &x, m.needs());
        let ctx = ForceContext {
            mesh: &sphere.mesh,
            rest: &sphere.rest,
            positions: &x,
            velocities: &vel,
            object: &q,
        };
        let mut f = vec![Vec3::zeros(); x.len()];
        match m.add_forces(&ctx, &mut f) {
            Ok(()) => assert!(
                f.iter().all(|f| f.iter().all(|c| c.is_finite())),
                "{name}: Ok with non-finite forces"
            ),
            Err(ModulusError::Degenerate {
                modulus, element, ..
            }) => {
                assert_eq!(modulus, *name);
                assert!(["edge", "hinge", "triangle", "node"].contains(&element));
            }
            Err(e) => panic!("{name}: unexpected error {e}"),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Random and nearly degenerate triangles: the mesh is refused, or every open-surface law
    /// gives finite forces, or names the degenerate element.
    #[test]
    fn random_and_near_degenerate_triangles(
        a in prop::array::uniform3(-1.0..1.0f64),
        b in prop::array::uniform3(-1.0..1.0f64),
        t in -0.5..1.5f64,
        lift_exp in -16.0..0.0f64,
        squash in prop::array::uniform3(-1e-3..1e-3f64),
    ) {
        let (a, b) = (Vec3::from(a), Vec3::from(b));
        let n = (b - a).cross(&Vec3::new(0.3, -0.7, 0.2)).normalize();
        let c = a + (b - a) * t + n * 10f64.powf(lift_exp);
        let rest = [a, b, c];
        let Ok((mesh, _)) = Mesh::new(&rest, &[[0, 1, 2]], Surface::Open) else { return Ok(()) };
        let rest_shape = RestShape::new(&mesh, &rest).unwrap();
        let body = Body { mesh, rest: rest_shape };
        // Current positions: squashed towards the first vertex, possibly degenerate.
        let x: Vec<Vec3> = rest.iter().map(|p| a + (p - a) * 1e-3 + Vec3::from(squash)).collect();
        let vel = vec![Vec3::new(1.0, 0.0, 0.0); 3];
        for (name, params) in [
            ("stretching", "(ks: 1.0, kslin: 1.0)"),
            ("bending", "(kb: 1.0)"),
            ("local_area_uniform", "(kal: 1.0)"),
            ("local_area_proportional", "(kal: 1.0)"),
            ("global_area_uniform", "(kag: 1.0)"),
            ("global_area_proportional", "(kag: 1.0)"),
            ("membrane_viscosity", "(kvisc: 1.0)"),
        ] {
            let mut m = body.modulus(name, params);
            for pos in [&rest[..], &x[..]] {
                let q = ObjectQuantities::compute(&body.mesh, pos, m.needs());
                let ctx = ForceContext { mesh: &body.mesh, rest: &body.rest, positions: pos, velocities: &vel, object: &q };
                let mut f = vec![Vec3::zeros(); 3];
                match m.add_forces(&ctx, &mut f) {
                    Ok(()) => prop_assert!(f.iter().all(|f| f.iter().all(|c| c.is_finite())), "{name}: silent NaN"),
                    Err(ModulusError::Degenerate { .. }) => {}
                    Err(e) => prop_assert!(false, "{name}: unexpected {e}"),
                }
                let e = m.energy(&ctx);
                prop_assert!(!e.is_nan() || pos.as_ptr() == x.as_ptr(), "{name}: NaN energy at the rest shape");
            }
        }
    }
}
