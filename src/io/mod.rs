//! Files: LAMMPS data and dump files, figures, writes that never leave a torn
//! file, and the limits on what a file may make the program allocate.
//! Imports only [`crate::physics`] and [`crate::observe`].

pub mod dump;
pub mod interrupt;
pub mod lammps_data;
pub mod lock;
pub mod plot;
pub mod template;

/// Largest particle count a scene or a file may ask for (memory is bounded
/// before anything is allocated).
pub const MAX_N: u64 = 10_000_000;
/// Largest total step count of a run.
pub const MAX_STEPS: u64 = 1_000_000_000_000;

use std::io::Write;
use std::path::Path;

/// Largest scene or sweep file read (they are a few hundred bytes).
pub const MAX_TEXT_FILE: u64 = 1 << 20;
/// Largest LAMMPS data file read: MAX_N atoms of 256 bytes a line.
pub const MAX_DATA_FILE: u64 = MAX_N * 256;

/// A text file of at most `limit` bytes (a device such as /dev/zero is not read
/// without bound).
pub fn read_bounded(path: &Path, limit: u64) -> std::io::Result<String> {
    use std::io::Read;
    let mut text = String::new();
    std::fs::File::open(path)?.take(limit.saturating_add(1)).read_to_string(&mut text)?;
    if text.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than {limit} bytes, more than such a file holds"),
        ));
    }
    Ok(text)
}

/// Names of [`write_atomic`]'s temporary files: one left by a killed process is
/// removed by whoever takes the folder next.
pub const TEMP_PREFIX: &str = ".vibrobed-tmp";

/// Write a file atomically: a temporary file in the same folder, then a rename,
/// so a crash leaves either the old or the new complete file.
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    // Created with the mode the umask gives an ordinary file, not tempfile's 0600
    // (the OS applies the umask to the mode asked at creation).
    let mut builder = tempfile::Builder::new();
    builder.prefix(TEMP_PREFIX);
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let mut tmp = builder.tempfile_in(dir)?;
    tmp.write_all(contents)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// Refuse to write into `dir` where it already holds one of `files` (what they
/// make up: `holds`), unless the user passed --force.
pub fn refuse_overwrite(dir: &Path, files: &[&str], holds: &str, force: bool) -> anyhow::Result<()> {
    if !force && files.iter().any(|f| dir.join(f).exists()) {
        anyhow::bail!(
            "{} already holds {holds}: choose another --out, or pass --force to overwrite it",
            dir.display()
        );
    }
    Ok(())
}
