//! Files: LAMMPS data and dump files, figures, writes that never leave a torn
//! file, and the limits on what a file may make the program allocate.
//! Imports only [`crate::physics`] and [`crate::observe`].

pub mod dump;
pub mod lammps_data;
pub mod plot;
pub mod template;

/// Largest particle count a scene or a file may ask for (memory is bounded
/// before anything is allocated).
pub const MAX_N: u64 = 10_000_000;
/// Largest total step count of a run.
pub const MAX_STEPS: u64 = 1_000_000_000_000;

use std::io::Write;
use std::path::Path;

/// Write a file atomically: a temporary file in the same folder, then a rename,
/// so a crash leaves either the old or the new complete file.
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    // Created with the mode the umask gives an ordinary file, not tempfile's 0600
    // (the OS applies the umask to the mode asked at creation).
    let mut builder = tempfile::Builder::new();
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let mut tmp = builder.tempfile_in(dir)?;
    tmp.write_all(contents)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}
