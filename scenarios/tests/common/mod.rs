//! What the `oif` binary's end-to-end tests share: running it in a folder and reading what it
//! printed.

use std::path::Path;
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
