// Records the git commit a binary was built from, so every output can name it.
fn main() {
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".to_string());
    let dirty = std::process::Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output()
        .ok()
        .is_some_and(|o| !o.stdout.is_empty());
    println!("cargo:rustc-env=VIBROBED_GIT_COMMIT={commit}{}", if dirty { "-dirty" } else { "" });
    // A commit moves the index; an edit not yet staged moves only the file, so
    // the sources (and the files the binary embeds) are watched too, or a
    // dirty build would name a clean commit.
    let embedded = ["src", "scenes", "suites", "sweeps", "templates"];
    for watched in
        [".git/HEAD", ".git/index", "Cargo.toml", "Cargo.lock", "build.rs"].into_iter().chain(embedded)
    {
        println!("cargo:rerun-if-changed={watched}");
    }
}
