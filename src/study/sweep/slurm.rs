//! The Slurm job array of a sweep (`--slurm N`): a script for `sbatch` with
//! every path quoted.

use super::{Shard, Sweep};
use anyhow::Context;
use std::path::{Path, PathBuf};

/// The Slurm job array that runs `sweep` (from `sweep_file`) into `out` in
/// `shards` shards, as a script for `sbatch`; the shell sees every path quoted.
pub fn slurm_script(sweep: &Sweep, sweep_file: &Path, out: &Path, shards: Shard) -> anyhow::Result<String> {
    let quote = |p: &Path| -> anyhow::Result<String> {
        let text =
            p.to_str().with_context(|| format!("{}: not UTF-8, which a script cannot name", p.display()))?;
        Ok(shlex::try_quote(text)
            .with_context(|| format!("{text:?} cannot be quoted for the shell"))?
            .into_owned())
    };
    let absolute = |p: &Path| std::path::absolute(p).with_context(|| format!("{}", p.display()));
    let binary = std::env::current_exe().context("cannot find this vibrobed binary")?;
    let atom_steps: f64 = sweep.runs.iter().map(|r| r.scene.n as f64 * r.scene.steps as f64).sum();
    let cpus = 1;
    let hours = atom_steps
        / shards.count as f64
        / (crate::scene::budget::ATOM_STEPS_PER_SECOND * cpus as f64)
        / 3600.0;
    let context = serde_json::json!({
        "name": sweep.name,
        "runs": sweep.runs.len(),
        "shards": shards.count,
        "script": quote(&out.join(SLURM_SCRIPT))?,
        "out": quote(&absolute(out)?)?,
        "workdir": quote(&absolute(Path::new("."))?)?,
        "binary": quote(&binary)?,
        "sweep": quote(&absolute(sweep_file)?)?,
        "cpus": cpus,
        "hours_per_shard": format!("{:.2}", hours),
        "time": time_limit(hours),
    });
    crate::io::template::render("slurm/sweep.sh", context)
}

/// Slurm's `--time` for a shard estimated at `hours`: twice the estimate and
/// 10 minutes more, for slower nodes and the start, as D-HH:MM:SS.
fn time_limit(hours: f64) -> String {
    let minutes = (2.0 * hours * 60.0).ceil() as u64 + 10;
    let (days, rest) = (minutes / 1440, minutes % 1440);
    format!("{days}-{:02}:{:02}:00", rest / 60, rest % 60)
}

/// The script `vibrobed sweep --slurm` writes into the sweep's folder.
pub const SLURM_SCRIPT: &str = "sweep.slurm";

/// Write the script of [`slurm_script`] for `count` shards into `out` (made if
/// need be) and return its path; one with other contents already there is
/// refused, never replaced.
pub fn write_slurm_script(
    sweep: &Sweep,
    sweep_file: &Path,
    out: &Path,
    count: usize,
) -> anyhow::Result<PathBuf> {
    let script = slurm_script(sweep, sweep_file, out, Shard { index: 0, count })?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let path = out.join(SLURM_SCRIPT);
    match std::fs::read_to_string(&path) {
        Ok(old) if old != script => {
            anyhow::bail!("{} exists with other contents: remove it to write a new one", path.display())
        }
        _ => crate::io::write_atomic(&path, script.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?,
    }
    Ok(path)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_time_limit_is_twice_the_estimate_and_ten_minutes() {
        assert_eq!(super::time_limit(1e-6), "0-00:11:00", "a seconds-long sweep asks minutes, not hours");
        assert_eq!(super::time_limit(1.0), "0-02:10:00");
        assert_eq!(super::time_limit(30.0), "2-12:10:00");
    }
}
