//! What the command-line tests share: the real binary, run in a folder.

use std::path::Path;
use std::process::{Command, Output};

pub fn vibrobed(args: &[&str], cwd: &Path) -> Output {
    vibrobed_with(args, cwd, &[])
}

/// The same with environment variables set for it.
#[allow(dead_code)] // not every test file sets any
pub fn vibrobed_with(args: &[&str], cwd: &Path, env: &[(&str, &str)]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vibrobed"))
        .args(args)
        .envs(env.iter().copied())
        .current_dir(cwd)
        .output()
        .expect("the binary runs")
}

/// Standard output and standard error, together.
pub fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}
