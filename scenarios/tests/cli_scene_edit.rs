//! `oif show`, `--set PATH=VALUE` and the run-time location of `@meshes/`, end to end through
//! the binary. The mesh folder depends on the flag and the environment, so those tests spawn
//! the binary with their own (never touching this process's environment, which parallel tests
//! share).

mod common;

use common::{oif_at, text};
use std::path::{Path, PathBuf};
use std::process::Output;

fn oif(args: &[&str], cwd: &Path) -> Output {
    oif_at(Path::new(env!("CARGO_BIN_EXE_oif")), args, cwd, &[])
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn builtins(cwd: &Path) -> Vec<String> {
    let o = oif(&["list", "scenes"], cwd);
    assert!(o.status.success(), "{}", text(&o));
    stdout(&o).lines().map(str::to_owned).collect()
}

/// `oif check` output without its first line (which names the file), the mesh folder line
/// and the stability analysis's wall-clock seconds (`…force evaluations, 1.54 s)`).
fn check_body(o: &Output) -> String {
    assert!(o.status.success(), "{}", text(o));
    // The run-time prediction comes last and is timed: keep its step count and how many
    // lines it has, not its seconds.
    let out = stdout(o);
    let (body, prediction) = match out.find("predicted run time") {
        Some(i) => (&out[..i], &out[i..]),
        None => (&out[..], ""),
    };
    let mut lines: Vec<String> = body
        .lines()
        .skip(1)
        .filter(|l| !l.starts_with("meshes:"))
        .map(without_seconds)
        .collect();
    if let Some(head) = prediction.lines().next() {
        let steps = head
            .split(" for ")
            .nth(1)
            .and_then(|t| t.split(" steps").next())
            .unwrap_or("none");
        lines.push(format!(
            "prediction for {steps} steps, {} lines",
            prediction.lines().count()
        ));
    }
    lines.join("\n")
}

fn without_seconds(line: &str) -> String {
    const EVALS: &str = " force evaluations";
    match line.find(EVALS) {
        Some(i) => {
            let head = &line[..i + EVALS.len()];
            let tail = line[i..].find(" s)").map_or("", |j| &line[i + j + 2..]);
            format!("{head}{tail}")
        }
        None => line.to_owned(),
    }
}

#[test]
fn show_prints_every_builtin_scene_as_a_file_that_builds_to_the_same_plan() {
    let dir = tempfile::tempdir().unwrap();
    let names = builtins(dir.path());
    assert!(names.len() >= 10, "{names:?}");
    for name in &names {
        let o = oif(&["show", name], dir.path());
        assert!(o.status.success(), "{name}: {}", text(&o));
        let ron = stdout(&o);
        let file = dir.path().join(format!("{}.ron", name.replace('/', "-")));
        std::fs::write(&file, &ron).unwrap();
        let f = file.to_str().unwrap();
        for cmd in ["check", "plan"] {
            let builtin = oif(&[cmd, name], dir.path());
            let copy = oif(&[cmd, f], dir.path());
            let (a, b) = if cmd == "check" {
                (check_body(&builtin), check_body(&copy))
            } else {
                (stdout(&builtin), stdout(&copy))
            };
            assert!(builtin.status.success() && copy.status.success(), "{name}");
            assert_eq!(a, b, "`oif {cmd}` of {name} and of its `oif show` copy");
        }
    }
    let o = oif(&["show", "no/such-scene"], dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn set_overrides_fields_on_check_plan_run_and_show() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = oif(
        &[
            "check",
            "paper/triangle",
            "--set",
            "objects[triangle].mass=2.5",
            "--set",
            "stop.max_steps=7",
        ],
        d,
    );
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("mass 2.5"), "{t}");
    assert!(t.contains("(at most 7 steps)"), "{t}");
    // A field the scene leaves out (its default) is added.
    let o = oif(
        &["plan", "paper/capsule-shear", "--set", "stop=steps(3)"],
        d,
    );
    assert!(stdout(&o).contains("stop: after 3 steps"), "{}", text(&o));
    let o = oif(
        &[
            "show",
            "espresso/sphere393-ks",
            "--set",
            "objects[0].moduli[stretching].ks=2.0",
            "--set",
            "record.vtk=false",
        ],
        d,
    );
    let shown = stdout(&o);
    assert!(o.status.success(), "{}", text(&o));
    assert!(shown.contains("stretching(ks: 2.0),"), "{shown}");
    assert!(
        shown.contains("record: (series_every: 10, vtk: false)"),
        "{shown}"
    );
    assert!(shown.contains("// The 1.5× stretch"), "comments are kept");
    let o = oif(
        &[
            "run",
            "paper/triangle",
            "--out",
            "o",
            "--set",
            "stop=steps(4)",
            "--set",
            "dt=0.01",
        ],
        d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("o/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 4);
    let t = summary["time"].as_f64().unwrap();
    assert!((t - 0.04).abs() < 1e-12, "time {t}");
}

#[test]
fn a_bad_set_exits_2_naming_what_does_not_exist() {
    let dir = tempfile::tempdir().unwrap();
    let refused = |args: &[&str], needles: &[&str]| {
        let o = oif(args, dir.path());
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {t}");
        for n in needles {
            assert!(t.contains(n), "{args:?}: `{n}` not in\n{t}");
        }
    };
    refused(
        &["check", "paper/triangle", "--set", "objects[cell].mass=1"],
        &["`[cell]` does not exist in `objects`", "[0], [triangle]"],
    );
    refused(
        &["run", "paper/triangle", "--set", "objects[0].mas=1"],
        &[
            "`mas` does not exist in `objects[0]`",
            "name, mesh, place, deform, moduli, mass",
        ],
    );
    refused(
        &["plan", "default", "--set", "fluid.grid.x=1"],
        &["`x` does not exist in `fluid.grid`; valid here: [0]..[2]"],
    );
    // Past the text the schema decides: `fluid` and its `grid` exist, a tuple has no `x`.
    refused(
        &["plan", "paper/triangle", "--set", "fluid.grid.x=1"],
        &["fluid: (grid: (x: 1))", "Expected integer"],
    );
    refused(
        &[
            "check",
            "default",
            "--set",
            "objects[uniform].moduli[stretching].kss=1",
        ],
        &[
            "`kss` does not exist in `objects[uniform].moduli[stretching]`",
            "valid here: ks",
        ],
    );
    refused(
        &["show", "default", "--set", "dtt=1"],
        &["`dtt` does not exist in the scene", "dt"],
    );
    refused(
        &["check", "paper/triangle", "--set", "dt"],
        &["expected PATH=VALUE"],
    );
    refused(
        &["check", "paper/triangle", "--set", "dt=1, x: 2"],
        &["not one RON value"],
    );
    // A value of the wrong type is the scene's usual typed error, in the modified text.
    refused(
        &["check", "paper/triangle", "--set", "dt=\"fast\""],
        &["builtin:paper/triangle:", "dt: \"fast\"", "Expected float"],
    );
    refused(
        &[
            "check",
            "paper/triangle",
            "--set",
            "objects[0].moduli[0].kal=-1",
        ],
        &["parameter `kal` = -1 must be finite and ≥ 0"],
    );
}

/// A scene whose one object reads `@meshes/m.off`.
const MESH_SCENE: &str = r#"(
    objects: [(name: "m", mesh: off(path: "@meshes/m.off"), moduli: [stretching(ks: 1.0)])],
    integrator: overdamped(gamma: 1.0),
    dt: 0.01,
    stop: steps(1),
)"#;

/// A mesh folder holding `m.off`: a tetrahedron (4 nodes) or a triangular bipyramid (5).
fn mesh_dir(at: &Path, nodes: usize) -> PathBuf {
    std::fs::create_dir_all(at).unwrap();
    let off = match nodes {
        4 => "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n",
        5 => {
            "OFF\n5 6 0\n1 0 0\n-0.5 0.866 0\n-0.5 -0.866 0\n0 0 1\n0 0 -1\n\
             3 0 1 3\n3 1 2 3\n3 2 0 3\n3 1 0 4\n3 2 1 4\n3 0 2 4\n"
        }
        _ => unreachable!(),
    };
    std::fs::write(at.join("m.off"), off).unwrap();
    at.to_owned()
}

/// The node count `oif check` reports, or the failure.
fn nodes_seen(o: &Output) -> Result<usize, String> {
    let t = text(o);
    if !o.status.success() {
        return Err(t);
    }
    let l = t
        .lines()
        .find(|l| l.starts_with("object `m`"))
        .ok_or_else(|| t.clone())?;
    Ok(l.split(": ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap())
}

/// A copy (hard link where it can) of the binary in `dir`, away from any checkout.
fn exe_in(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let exe = dir.join("oif");
    if std::fs::hard_link(env!("CARGO_BIN_EXE_oif"), &exe).is_err() {
        std::fs::copy(env!("CARGO_BIN_EXE_oif"), &exe).unwrap();
    }
    exe
}

#[test]
fn meshes_resolve_from_the_flag_then_the_environment_then_the_built_in_set() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let flag = mesh_dir(&t.join("flag"), 4);
    let env = mesh_dir(&t.join("env"), 5);
    // A `shared/reference/meshes` above the working folder, as in a checkout with the
    // developers' folder beside it: no longer searched, so it must not be found.
    let work = t.join("checkout/sub");
    std::fs::create_dir_all(&work).unwrap();
    mesh_dir(&t.join("checkout/shared/reference/meshes"), 4);
    std::fs::write(work.join("s.ron"), MESH_SCENE).unwrap();
    let exe = exe_in(&t.join("bin"));
    let run = |args: &[&str], cwd: &Path, vars: &[(&str, &Path)]| {
        oif_at(&exe, &[&["check", "s.ron"], args].concat(), cwd, vars)
    };
    let f = flag.to_str().unwrap();
    // --meshes before $OIF_MESHES.
    let o = run(&["--meshes", f], &work, &[("OIF_MESHES", &env)]);
    assert_eq!(nodes_seen(&o), Ok(4));
    assert!(
        text(&o).contains(&format!("meshes: @meshes/ is {f} (--meshes)")),
        "{}",
        text(&o)
    );
    // $OIF_MESHES before the built-in set.
    let o = run(&[], &work, &[("OIF_MESHES", &env)]);
    assert_eq!(nodes_seen(&o), Ok(5));
    assert!(text(&o).contains("($OIF_MESHES)"), "{}", text(&o));
    // Neither: `@meshes/` names the built-in meshes, which have no `m.off`; the error lists
    // them and both settings, and the folder above is not searched.
    let o = run(&[], &work, &[]);
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(2), "{msg}");
    assert!(
        msg.contains("@meshes/m.off: no built-in mesh of that name")
            && msg.contains("@meshes/rbc670nodes.dat")
            && msg.contains("--meshes DIR")
            && msg.contains("OIF_MESHES=DIR"),
        "{msg}"
    );
    assert!(!msg.contains("shared/reference"), "{msg}");
    // A given folder is used as it is: a built-in name missing there is not read from the
    // binary.
    let o = oif_at(
        &exe,
        &["check", "espresso/motivation", "--meshes", f],
        &work,
        &[],
    );
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(2), "{msg}");
    assert!(msg.contains("rbc374nodes.dat"), "{msg}");

    // The built-in meshes need nothing beside the binary: a copy of it in a folder of its
    // own runs the scenes that name them, and `oif check` says where they came from.
    let alone = t.join("alone");
    std::fs::create_dir_all(&alone).unwrap();
    let exe2 = exe_in(&alone.join("bin"));
    let o = oif_at(&exe2, &["check", "espresso/motivation"], &alone, &[]);
    let msg = text(&o);
    assert!(o.status.success(), "{msg}");
    assert!(
        msg.contains("meshes: @meshes/ is the built-in meshes (")
            && msg.contains("scenarios/meshes/ in the project"),
        "{msg}"
    );
    // The shipped triangles point outward: no mesh is flipped, so no notice.
    assert!(!msg.contains("flipped"), "{msg}");
    // A scene without `@meshes/` says nothing about meshes.
    let o = oif_at(&exe2, &["check", "paper/triangle"], &alone, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!text(&o).contains("meshes: @meshes/"), "{}", text(&o));
}
