//! What the `oif` binary's end-to-end tests share: running it in a folder and reading what it
//! printed.

// NOTE: each test crate includes this module and uses some of its helpers, not all.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `oif ARGS` in `cwd` and waits for it.
pub fn oif(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_oif"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("the oif binary runs")
}

/// Its stdout, then its stderr.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Runs the binary `exe` (the built one, or a copy of it placed elsewhere) with `args` in
/// `cwd`, with `$OIF_MESHES` unset and then `env` set, and waits for it.
pub fn oif_at(exe: &Path, args: &[&str], cwd: &Path, env: &[(&str, &Path)]) -> Output {
    let mut c = Command::new(exe);
    c.args(args).current_dir(cwd).env_remove("OIF_MESHES");
    for (k, v) in env {
        c.env(k, v);
    }
    // NOTE: a binary just linked or copied can be briefly busy (ETXTBSY) while another test
    // thread forks; retry a few times.
    for _ in 0..20 {
        match c.output() {
            Ok(o) => return o,
            Err(e) if e.raw_os_error() == Some(26) => {
                std::thread::sleep(std::time::Duration::from_millis(50))
            }
            Err(e) => panic!("{} does not run: {e}", exe.display()),
        }
    }
    panic!("{} stays busy", exe.display())
}

/// Every file under `d`, in the folder's order (sort the paths to compare two folders).
pub fn walk(d: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(d).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            v.extend(walk(&p));
        } else {
            v.push(p);
        }
    }
    v
}
