//! What the command-line tests share: the real binary, run in a folder.

use std::path::Path;
use std::process::{Command, Output};

pub fn vibrobed(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vibrobed"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("the binary runs")
}

/// Standard output and standard error, together.
pub fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}
