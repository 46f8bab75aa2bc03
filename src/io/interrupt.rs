//! The process's request to stop (Ctrl-C or SIGTERM, set by the command line's
//! handler): runs save a checkpoint and stop, sweeps start no new run, engine
//! runs are stopped.

use std::sync::atomic::{AtomicBool, Ordering};

pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Whether a stop was asked for.
pub fn requested() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}
