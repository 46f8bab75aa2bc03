//! A run's folder is written whole or not at all. The run works in a hidden
//! sibling, `.NAME.partial`, locked by an OS lock while it writes (one writer per
//! folder), and only a finished run takes the folder's name, replacing what was
//! there. An interrupted run waits in its `.partial` folder for `--resume`.

use super::RESULT_FILES;
use super::checkpoint::CHECKPOINT;
use crate::io::TEMP_PREFIX;
use crate::io::lock::Lock;
use anyhow::{Context, bail};
use std::path::{Path, PathBuf};

/// The lock file inside the working folder (it moves with it into the result).
const LOCK: &str = ".lock";

/// The hidden sibling `.NAME.suffix` of `out`.
fn sibling(out: &Path, suffix: &str) -> PathBuf {
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into());
    out.with_file_name(format!(".{name}.{suffix}"))
}

/// The working folder of a run into `out`.
pub fn partial_of(out: &Path) -> PathBuf {
    sibling(out, "partial")
}

/// Result files present in `dir`.
pub fn results_in(dir: &Path) -> Vec<&'static str> {
    RESULT_FILES.iter().copied().filter(|f| dir.join(f).exists()).collect()
}

/// Entries of `dir` that are not a run's (a run's folder is replaced whole).
fn others_in(dir: &Path) -> anyhow::Result<Vec<String>> {
    if !dir.is_dir() {
        return Ok(Vec::new());
    }
    let mut others = Vec::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))? {
        let name = entry?.file_name().to_string_lossy().into_owned();
        if name != LOCK && !RESULT_FILES.contains(&name.as_str()) {
            others.push(name);
        }
    }
    others.sort();
    Ok(others)
}

/// Whether an interrupted run of `out` can be resumed.
pub fn resumable(out: &Path) -> bool {
    partial_of(out).join(CHECKPOINT).is_file()
}

/// The right to write the run into `out`, held until dropped.
pub struct Claim {
    out: PathBuf,
    work: PathBuf,
    _lock: Lock,
}

impl Claim {
    /// For a new run: `out` must hold no results unless `force`, and an
    /// interrupted run waiting there is discarded only when forced.
    pub fn fresh(out: &Path, force: bool) -> anyhow::Result<Claim> {
        named(out)?;
        if out.exists() && !out.is_dir() {
            bail!("{} exists and is not a folder", out.display());
        }
        let present = results_in(out);
        if !present.is_empty() && !force {
            bail!(
                "{} already holds results ({}): choose another --out, or pass --force to replace them",
                out.display(),
                present.join(", ")
            );
        }
        refuse_others(out, "a run replaces its folder whole")?;
        let claim = Claim::take(out)?;
        if claim.work.join(CHECKPOINT).exists() && !force {
            bail!(
                "an interrupted run into {} waits in {}: go on with `vibrobed run --resume {}`, or pass \
                 --force to discard it",
                out.display(),
                claim.work.display(),
                out.display()
            );
        }
        claim.clear(|_| true)?;
        Ok(claim)
    }

    /// For a folder the caller owns outright (a sweep's run): whatever it or an
    /// earlier attempt left is replaced.
    pub fn owned(out: &Path) -> anyhow::Result<Claim> {
        let claim = Claim::take(out)?;
        claim.clear(|_| true)?;
        Ok(claim)
    }

    /// For a resume: the interrupted run's folder, as it was left (bar the
    /// temporary files of a write that was killed).
    pub fn resume(out: &Path) -> anyhow::Result<Claim> {
        if !resumable(out) {
            bail!(
                "{}: no interrupted run to resume (its checkpoint would be {})",
                out.display(),
                partial_of(out).join(CHECKPOINT).display()
            );
        }
        refuse_others(out, "the resumed run would replace its folder whole")?;
        let claim = Claim::take(out)?;
        claim.clear(|name| name.starts_with(TEMP_PREFIX))?;
        Ok(claim)
    }

    fn take(out: &Path) -> anyhow::Result<Claim> {
        named(out)?;
        let work = partial_of(out);
        let lock_path = work.join(LOCK);
        // A run that finishes renames its working folder away; a lock taken on
        // the file as it leaves is not a lock on the new working folder: retry.
        for _ in 0..3 {
            std::fs::create_dir_all(&work).with_context(|| format!("cannot create {}", work.display()))?;
            let lock = Lock::try_exclusive(&lock_path)
                .with_context(|| format!("cannot lock {}", lock_path.display()))?;
            match lock {
                Some(lock) if lock.is_at(&lock_path) => {
                    return Ok(Claim { out: out.to_path_buf(), work, _lock: lock });
                }
                Some(_) => continue,
                None => bail!(
                    "{} is being written by {} (it holds the lock {}): wait for it, or stop it first",
                    out.display(),
                    Lock::holder(&lock_path),
                    lock_path.display()
                ),
            }
        }
        bail!("cannot lock {}: it keeps moving", lock_path.display())
    }

    /// Remove the working folder's entries whose names match (never the lock).
    fn clear(&self, matches: impl Fn(&str) -> bool) -> anyhow::Result<()> {
        for entry in std::fs::read_dir(&self.work)? {
            let entry = entry?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if name == LOCK || !matches(&name) {
                continue;
            }
            let path = entry.path();
            let gone = if entry.file_type()?.is_dir() {
                std::fs::remove_dir_all(&path)
            } else {
                std::fs::remove_file(&path)
            };
            gone.with_context(|| format!("cannot remove {}", path.display()))?;
        }
        Ok(())
    }

    /// Where the run writes.
    pub fn dir(&self) -> &Path {
        &self.work
    }

    /// Whether `out` holds a finished run (its summary), which a failed run
    /// must not replace.
    pub fn replaces_finished(&self) -> bool {
        self.out.join("summary.json").exists()
    }

    /// Give the written run the folder's name, replacing the old folder whole,
    /// unless files no run writes came into it while the run went (a sweep, a
    /// user's notes): then the old folder stays as it is and the results wait
    /// in the working folder.
    pub fn publish(self) -> anyhow::Result<PathBuf> {
        let out = &self.out;
        let old = sibling(out, "old");
        if out.exists() {
            if old.exists() {
                std::fs::remove_dir_all(&old).with_context(|| format!("cannot remove {}", old.display()))?;
            }
            std::fs::rename(out, &old).with_context(|| format!("cannot move {} aside", out.display()))?;
            // Looked at once moved aside, so nothing can come in after the look.
            let others = others_in(&old)?;
            if !others.is_empty() {
                std::fs::rename(&old, out)
                    .with_context(|| format!("cannot move {} back to {}", old.display(), out.display()))?;
                bail!(
                    "{} came to hold files that no run writes while this run went ({}): it is left as \
                     it is, and this run's results wait in {}",
                    out.display(),
                    others.join(", "),
                    self.work.display()
                );
            }
        }
        std::fs::rename(&self.work, out)
            .with_context(|| format!("cannot rename {} to {}", self.work.display(), out.display()))?;
        if old.exists() {
            std::fs::remove_dir_all(&old).with_context(|| format!("cannot remove {}", old.display()))?;
        }
        Ok(self.out)
    }
}
/// Refuse `out` if it holds files no run writes: `why` they would be lost.
fn refuse_others(out: &Path, why: &str) -> anyhow::Result<()> {
    let others = others_in(out)?;
    if !others.is_empty() {
        bail!(
            "{} holds files that no run writes ({}): {why}, so move them away or choose another --out",
            out.display(),
            others.join(", ")
        );
    }
    Ok(())
}

/// A run publishes by renaming its working folder to `out`, which needs a last
/// component to rename onto: `.`, `..` and `/` are refused before any work. A
/// symbolic link would be replaced by the folder, its target's results left
/// where they were: it is refused too.
fn named(out: &Path) -> anyhow::Result<()> {
    if !matches!(out.components().next_back(), Some(std::path::Component::Normal(_))) {
        bail!(
            "{}: a run's folder must end in a name of its own (not `.`, `..` or `/`): choose another --out",
            out.display()
        );
    }
    if std::fs::symlink_metadata(out).is_ok_and(|m| m.file_type().is_symlink()) {
        let target = std::fs::read_link(out).map(|t| t.display().to_string()).unwrap_or_default();
        bail!(
            "{} is a symbolic link (to {target}): a run replaces its folder whole, which would replace \
             the link and leave its target as it was; give the folder itself as --out",
            out.display()
        );
    }
    Ok(())
}
