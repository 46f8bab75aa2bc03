//! Files: LAMMPS data and dump files, and writes that never leave a torn file.

pub mod dump;
pub mod lammps_data;

use std::io::Write;
use std::path::Path;

/// Write a file atomically: a temporary file in the same folder, then a rename,
/// so a crash leaves either the old or the new complete file.
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut tmp = tempfile::NamedTempFile::new_in(dir)?;
    tmp.write_all(contents)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}
