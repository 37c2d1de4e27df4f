//! A suspension of 1000 cells end to end through the `oif` binary: `oif check` and `oif plan`
//! fit on a screen (the copies of the template share their lines; `--verbose` lists every
//! object), and a run writes one row per cell per record to `cells.csv`, the scene's columns
//! only to `series.csv`, and one ParaView collection for the template's 1000 cells beside the
//! fluid's, which the VTK library and the Python reader read back cell by cell.

use std::path::Path;
use std::process::Command;

mod common;
use common::{oif, text};

/// 1000 icospheres (42 nodes) seeded in a periodic box of fluid, immersed boundary, contact.
const SCENE: &str = "(name: \"thousand\",
    templates: { \"cell\": (mesh: icosphere(level: 1, radius: 0.8),
      moduli: [stretching(ks: 0.01), bending(kb: 0.001), volume_uniform(kv: 0.5)]) },
    seeding: [(template: \"cell\", count: 1000, region: fluid, gap: 0.2, seed: 3)],
    interactions: [soft_sphere(a: 1e-3, n: 1.2, cutoff: 0.3)],
    fluid: (grid: (40, 40, 40), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1666666,
      body_force_density: (1e-5, 0.0, 0.0)),
    coupling: immersed_boundary(kernel: trilinear),
    stop: steps(4),
    record: (series_every: 2, vtk: true))";

#[test]
fn a_thousand_cells_fit_on_a_screen_and_write_one_table_and_one_collection() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("thousand.ron");
    std::fs::write(&file, SCENE).unwrap();
    let scene = file.to_str().unwrap();

    let o = oif(&["check", scene], dir.path());
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let lines = String::from_utf8_lossy(&o.stdout).lines().count();
    assert!(lines <= 50, "oif check prints {lines} lines:\n{t}");
    assert!(
        t.contains("object `cell_0001`..`cell_1000` (1000 copies of `cell`): 42 nodes"),
        "{t}"
    );
    let o = oif(&["check", scene, "--verbose"], dir.path());
    assert!(o.status.success());
    let verbose = String::from_utf8_lossy(&o.stdout).lines().count();
    assert!(verbose > 3000, "oif check --verbose prints {verbose} lines");

    let o = oif(&["plan", scene], dir.path());
    let plan = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", text(&o));
    assert!(plan.lines().count() <= 12, "{plan}");
    assert!(
        plan.contains("cell_0001..cell_1000 (1000 copies of `cell`)/quantities"),
        "{plan}"
    );

    let o = oif(&["run", scene, "--out", "run"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let out = dir.path().join("run");
    let cells = std::fs::read_to_string(out.join("cells.csv")).unwrap();
    // A record at steps 0, 2 and 4: 3000 rows after the header.
    assert_eq!(cells.lines().count(), 1 + 3 * 1000);
    assert!(
        cells
            .lines()
            .nth(1000)
            .unwrap()
            .starts_with("0,0e0,cell_1000,cell,")
    );
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    assert!(!series.lines().next().unwrap().contains("cell_0001"));
    let mut pvd: Vec<String> = std::fs::read_dir(out.join("vtk"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".pvd"))
        .collect();
    pvd.sort();
    assert_eq!(pvd, ["cell.pvd", "fluid.pvd"]);

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("python/check_runs.py");
    let o = Command::new("python3")
        .arg(&script)
        .arg(&out)
        .output()
        .expect("python3 runs (set up with `python3 -m pip install -r scenarios/python/requirements.txt`)");
    assert!(o.status.success(), "{}", text(&o));
}
