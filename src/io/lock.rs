//! One writer at a time: an OS lock on a file (flock). The OS drops it with the
//! process that held it, so no stale lock outlives a crash and no reused pid
//! fools it. The file stays; only the lock on it matters.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::Write;
use std::path::{Path, PathBuf};

pub struct Lock {
    file: File,
    pub path: PathBuf,
}

impl Lock {
    fn open(path: &Path) -> std::io::Result<File> {
        OpenOptions::new().create(true).truncate(false).read(true).write(true).open(path)
    }

    /// The exclusive lock on `path` (created if missing), or None while another
    /// process holds it. The holder's pid is written into the file, for messages.
    pub fn try_exclusive(path: &Path) -> std::io::Result<Option<Lock>> {
        let file = Lock::open(path)?;
        match file.try_lock() {
            Ok(()) => {
                file.set_len(0)?;
                write!(&file, "{}", std::process::id())?;
                Ok(Some(Lock { file, path: path.to_path_buf() }))
            }
            Err(TryLockError::WouldBlock) => Ok(None),
            Err(TryLockError::Error(e)) => Err(e),
        }
    }

    /// A shared lock on `path`: many may hold it, none while an exclusive one is held.
    pub fn try_shared(path: &Path) -> std::io::Result<Option<Lock>> {
        let file = Lock::open(path)?;
        match file.try_lock_shared() {
            Ok(()) => Ok(Some(Lock { file, path: path.to_path_buf() })),
            Err(TryLockError::WouldBlock) => Ok(None),
            Err(TryLockError::Error(e)) => Err(e),
        }
    }

    /// The exclusive lock on `path`, waiting for it (for short critical sections).
    pub fn wait_exclusive(path: &Path) -> std::io::Result<Lock> {
        let file = Lock::open(path)?;
        file.lock()?;
        Ok(Lock { file, path: path.to_path_buf() })
    }

    /// Whether this lock is on the file now at `path` (not on one renamed away).
    pub fn is_at(&self, path: &Path) -> bool {
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            match (self.file.metadata(), std::fs::metadata(path)) {
                (Ok(a), Ok(b)) => a.ino() == b.ino() && a.dev() == b.dev(),
                _ => false,
            }
        }
        #[cfg(not(unix))]
        path.exists()
    }

    /// Who holds the lock at `path`, as written by [`Lock::try_exclusive`].
    pub fn holder(path: &Path) -> String {
        match std::fs::read_to_string(path) {
            Ok(pid) if !pid.trim().is_empty() => format!("process {}", pid.trim()),
            _ => "another process".to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_lock_refuses_a_second_holder_until_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.lock");
        let first = Lock::try_exclusive(&path).unwrap().expect("free");
        assert!(Lock::try_exclusive(&path).unwrap().is_none());
        assert!(Lock::try_shared(&path).unwrap().is_none());
        assert_eq!(Lock::holder(&path), format!("process {}", std::process::id()));
        assert!(first.is_at(&path));
        drop(first);
        let a = Lock::try_shared(&path).unwrap().expect("free");
        let b = Lock::try_shared(&path).unwrap().expect("shared");
        assert!(Lock::try_exclusive(&path).unwrap().is_none());
        drop((a, b));
        assert!(Lock::try_exclusive(&path).unwrap().is_some());
    }
}
