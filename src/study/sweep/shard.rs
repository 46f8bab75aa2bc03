//! Shards of a sweep (`--shard K/N`): which runs each takes, and the locks
//! that keep two processes off the same runs.

use crate::io::lock::Lock;
use anyhow::bail;
use std::path::Path;

/// Shard `index` of `count` runs the planned runs whose place in the plan is
/// `index` modulo `count`. Shards run as separate processes, on one machine or
/// on many sharing the folder, and record into the one results.csv.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };
    /// Most shards a sweep may be split into.
    pub const MAX: usize = 10_000;

    pub(super) fn holds(&self, place: usize) -> bool {
        place % self.count == self.index
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("expected I/N with 0 <= I < N <= {} (got {s:?})", Shard::MAX);
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) =
            (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if count == 0 || index >= count || count > Shard::MAX {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

/// One whole sweep at a time per folder, or any number of its distinct shards:
/// a whole sweep holds `sweep.lock` exclusively, a shard holds it shared and its
/// own shard lock exclusively (OS locks, gone with their process).
pub(super) fn lock_sweep(out: &Path, shard: Shard) -> anyhow::Result<Vec<Lock>> {
    let whole = out.join("sweep.lock");
    pub(super) fn io(path: &Path) -> impl Fn(std::io::Error) -> anyhow::Error + '_ {
        move |e| anyhow::anyhow!("cannot lock {}: {e}", path.display())
    }
    if shard == Shard::WHOLE {
        return match Lock::try_exclusive(&whole).map_err(io(&whole))? {
            Some(lock) => Ok(vec![lock]),
            None => bail!(
                "another sweep is writing into {} (it holds {}): wait for it, or stop it first",
                out.display(),
                whole.display()
            ),
        };
    }
    let Some(shared) = Lock::try_shared(&whole).map_err(io(&whole))? else {
        bail!(
            "a whole (unsharded) sweep, {}, is writing into {}: shards wait until it is done",
            Lock::holder(&whole),
            out.display()
        );
    };
    let own = out.join(format!("sweep-shard-{}-of-{}.lock", shard.index, shard.count));
    match Lock::try_exclusive(&own).map_err(io(&own))? {
        Some(lock) => Ok(vec![shared, lock]),
        None => bail!(
            "shard {}/{} of this sweep already runs into {} ({})",
            shard.index,
            shard.count,
            out.display(),
            Lock::holder(&own)
        ),
    }
}
