//! The suspension scene and its observables (`oif_scenarios::suspension`): the built-in
//! `suspension/channel` loads, seeds its cells and runs a few steps with the suspension
//! columns in `series.csv` and `summary.json`; its cell-free twin (`--set 'seeding=[]'`)
//! loads without cells; the volume-fraction profile adds up to the cells' volume; the flow
//! rate of the fluid-only Poiseuille slab matches f H³ W / (12 ρ ν).

use oif_scenarios::overrides::Override;
use oif_scenarios::spec::SuspensionSpec;
use oif_scenarios::suspension::observe;
use oif_scenarios::{LoadOptions, SceneSource, load, runner};
use serde_json::Value;

fn scene(name: &str, sets: &[&str]) -> oif_scenarios::Scene {
    let ovs: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    let src = SceneSource::find(name)
        .unwrap()
        .with_overrides(&ovs)
        .unwrap();
    load(&src, &LoadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn spec(s: &oif_scenarios::Scene) -> SuspensionSpec {
    s.record.suspension.expect("the scene records `suspension`")
}

fn cells_volume(s: &oif_scenarios::Scene) -> f64 {
    (0..s.sim.objects().len())
        .map(|o| s.sim.object_state(o).volume)
        .sum()
}

#[test]
fn suspension_channel_seeds_tens_of_cells_and_runs_a_few_steps() {
    let mut s = scene("suspension/channel", &["stop=steps(4)"]);
    let n = s.sim.objects().len();
    assert!((10..=40).contains(&n), "{n} cells");
    let sp = spec(&s);
    let o = observe(&s.sim, &sp).unwrap();
    assert!(
        (0.10..=0.12).contains(&o.volume_fraction),
        "volume fraction {}",
        o.volume_fraction
    );
    // Seeded at least `gap` = 0.6 inside the fluid.
    assert!(
        o.cell_free_lower >= 0.6 && o.cell_free_upper >= 0.6,
        "{o:?}"
    );
    let dir = tempfile::tempdir().unwrap();
    runner::run(&mut s, Some(dir.path()), &mut |_, _| {}).unwrap();
    let doc: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    let sus = &doc["suspension"];
    assert_eq!(sus["across"], "y");
    assert_eq!(sus["profile"].as_array().unwrap().len(), 24, "{sus}");
    // The body force starts the flow along +x.
    assert!(sus["flow_rate"].as_f64().unwrap() > 0.0, "{sus}");
    let series = std::fs::read_to_string(dir.path().join("series.csv")).unwrap();
    let header: Vec<&str> = series.lines().next().unwrap().split(',').collect();
    for c in [
        "suspension.flow_rate",
        "suspension.volume_fraction",
        "suspension.cell_free_lower",
        "suspension.cell_free_upper",
        "suspension.phi[y=1.5]",
        "suspension.phi[y=24.5]",
    ] {
        assert!(header.contains(&c), "no column {c} in {header:?}");
    }
    for row in series.lines().skip(1) {
        assert_eq!(row.split(',').count(), header.len(), "{row}");
    }
}

#[test]
fn the_cell_free_twin_has_the_channel_without_cells() {
    let s = scene("suspension/channel", &["seeding=[]"]);
    assert!(s.sim.objects().is_empty());
    let o = observe(&s.sim, &spec(&s)).unwrap();
    assert_eq!(o.volume_fraction, 0.0);
    assert!(o.cell_free_lower.is_nan() && o.cell_free_upper.is_nan());
    assert_eq!(o.layers.len(), 24);
}

#[test]
fn the_profile_sums_to_the_cells_volume_fraction() {
    let s = scene("suspension/channel", &[]);
    let o = observe(&s.sim, &spec(&s)).unwrap();
    let in_layers: f64 = o.layers.iter().map(|l| l.cell_volume).sum();
    let total = cells_volume(&s);
    assert!(
        (in_layers - total).abs() <= 1e-9 * total,
        "{in_layers} vs {total}"
    );
    let fluid: f64 = o.layers.iter().map(|l| l.fluid_nodes as f64).sum();
    let weighted: f64 = o
        .layers
        .iter()
        .map(|l| l.phi * l.fluid_nodes as f64)
        .sum::<f64>()
        / fluid;
    assert!((weighted - o.volume_fraction).abs() < 1e-12);
    assert!((o.volume_fraction - total / fluid).abs() < 1e-12);
    for l in &o.layers {
        assert!(l.phi >= -1e-12 && l.phi < 1.0, "{l:?}");
    }
}

#[test]
fn a_centred_sphere_has_half_its_volume_in_the_lower_layers() {
    // An icosphere is symmetric about its centre plane; centred on a layer face (y = 12) its
    // lower twelve layers hold half its volume, to round-off.
    let text = "(objects: [(name: \"ball\", mesh: icosphere(level: 3, radius: 3.0), \
                place: (translate: (8.0, 12.0, 8.0)), moduli: [stretching(ks: 0.001)])], \
                fluid: (grid: (16, 24, 16), agrid: 1.0, tau: 0.2, density: 1.0, \
                kinematic_viscosity: 1.0), coupling: immersed_boundary(kernel: trilinear), \
                boundaries: [(shape: wall(normal: (0.0, 1.0, 0.0), offset: 0.0))], \
                dt: 0.2, stop: steps(1), record: (suspension: (across: y, flow: x)))";
    let s = load(
        &SceneSource::from_text("ball", text.into()),
        &LoadOptions::default(),
    )
    .unwrap();
    let o = observe(&s.sim, &spec(&s)).unwrap();
    let v = cells_volume(&s);
    let lower: f64 = o
        .layers
        .iter()
        .filter(|l| l.position < 12.0)
        .map(|l| l.cell_volume)
        .sum();
    assert!((lower - 0.5 * v).abs() < 1e-10 * v, "{lower} vs {v}");
    // A sphere of radius 3 reaches from y = 9 to 15: the layers outside hold nothing, and the
    // layer 11–12 holds the analytic slab volume π(r²h − (d₁³ − d₀³)/3) to the mesh's error.
    for l in &o.layers {
        if l.position < 9.0 || l.position > 15.0 {
            assert!(l.cell_volume.abs() < 1e-12, "{l:?}");
        }
    }
    let slab = std::f64::consts::PI * (9.0 - 1.0 / 3.0);
    let l = o.layers.iter().find(|l| l.position == 11.5).unwrap();
    assert!(
        (l.cell_volume - slab).abs() < 0.03 * slab,
        "{} vs {slab}",
        l.cell_volume
    );
    // The cell-free layers: from the wall at y = 0 and from the top face of the box (y = 24).
    let ys: Vec<f64> = s.sim.particles().positions.iter().map(|p| p.y).collect();
    let (lo, hi) = ys
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(*y), b.max(*y))
        });
    assert_eq!(o.cell_free_lower, lo);
    assert_eq!(o.cell_free_upper, 24.0 - hi);
    assert!((8.9..9.1).contains(&lo), "{lo}");
}

#[test]
fn the_flow_rate_of_a_poiseuille_slab_matches_the_analytic_one() {
    let mut s = scene(
        "lb/poiseuille-slab",
        &["record.suspension=(across: y, flow: x)"],
    );
    runner::run(&mut s, None, &mut |_, _| {}).unwrap();
    let f = s.sim.fluid().unwrap();
    let p = f.lattice.params();
    let (rho, nu, force) = (p.density, p.kinematic_viscosity, p.body_force_density[0]);
    let g = f.lattice.grid();
    // Walls at y = 1 and 10 (H = 9), the section g[2] µm wide.
    let (h, w) = (9.0, g[2] as f64 * p.agrid);
    // The continuum flux f H³ W / (12 ρ ν), and what the lattice sums: the node-centred layers
    // are the midpoint rule, which adds (a²/24)·∫|u''| to the parabola's integral, a relative
    // a²/(2H²) (0.6 % here).
    let a = p.agrid;
    let continuum = force * h * h * h * w / (12.0 * rho * nu);
    let analytic = continuum * (1.0 + a * a / (2.0 * h * h));
    let o = observe(&s.sim, &spec(&s)).unwrap();
    assert!(
        (o.flow_rate - analytic).abs() < 1e-4 * analytic,
        "Q {} vs {analytic} (continuum {continuum})",
        o.flow_rate
    );
    assert_eq!(o.volume_fraction, 0.0);
}
