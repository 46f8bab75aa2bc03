//! Checkpoints: everything a run in flight carries, so that a resumed run goes
//! on bit for bit. Binary (postcard), so that every f64, NaN included, comes
//! back with the same bits, behind a header with the payload's length and
//! CRC-32, so that damage is named as damage. Dumps already on disk are not
//! carried: the checkpoint holds their lengths (see [`Observers::flush`]).
//!
//! Format 5 is the payload [`Progress`]. Format 6, written only by a scene with
//! friction, appends the rotation and tangential springs ([`Spin`]: angular
//! velocities, torques, wall torques, then the springs of pairs by (lower id,
//! higher id) and of walls by (id, wall)) to the same payload, so a
//! frictionless run's checkpoint keeps every byte of format 5.

use super::observers::Observers;
use crate::io::write_atomic;
use crate::scene::stability::StepBound;
use crate::sim::integrator::{SimState, Simulation};
use crate::sim::spin::Spin;
use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The checkpoint file in a run's folder.
pub const CHECKPOINT: &str = "checkpoint.bin";
/// The first line of every checkpoint; one of another layout is refused.
const MAGIC: &str = "vibrobed checkpoint 5\n";
/// The first line of a checkpoint with a [`Spin`] after its progress.
const MAGIC_SPIN: &str = "vibrobed checkpoint 6\n";
const FAMILY: &str = "vibrobed checkpoint ";
/// Header after the magic line: payload length (u64) and CRC-32 (u32), little-endian.
const HEADER: usize = 12;

#[derive(Serialize, Deserialize)]
pub struct Progress {
    /// The resolved scene it belongs to, as in scene.toml.
    pub scene: String,
    pub sim: SimState,
    pub obs: Observers,
    pub dt_bound: StepBound,
    /// Wall time spent before this stretch.
    pub seconds: f64,
    /// Rotation and springs, where the scene has friction (after the rest, format 6).
    #[serde(skip)]
    pub spin: Option<Spin>,
}

impl Progress {
    pub fn new(scene: String, sim: &Simulation, obs: Observers, dt_bound: StepBound) -> Progress {
        Progress { scene, sim: sim.state(), obs, dt_bound, seconds: 0.0, spin: sim.spin() }
    }

    /// Write the checkpoint of `sim` into `out`, after the dumps so far.
    pub fn save(&mut self, out: &Path, sim: &Simulation, seconds: f64) -> anyhow::Result<()> {
        self.obs.flush(out)?;
        self.sim = sim.state();
        self.spin = sim.spin();
        self.seconds = seconds;
        let mut payload = postcard::to_stdvec(self)?;
        let magic = match &self.spin {
            Some(spin) => {
                payload.extend(postcard::to_stdvec(spin)?);
                MAGIC_SPIN
            }
            None => MAGIC,
        };
        let mut bytes = Vec::with_capacity(magic.len() + HEADER + payload.len());
        bytes.extend(magic.as_bytes());
        bytes.extend((payload.len() as u64).to_le_bytes());
        bytes.extend(crc32fast::hash(&payload).to_le_bytes());
        bytes.extend(payload);
        let path = out.join(CHECKPOINT);
        write_atomic(&path, &bytes).with_context(|| format!("cannot write {}", path.display()))
    }

    /// The checkpoint in `dir`, checked against its own header; one of more than
    /// `limit` bytes is refused unread (a sparse or endless file is not read).
    pub fn load(dir: &Path, limit: u64) -> anyhow::Result<Progress> {
        use std::io::Read;
        let path = dir.join(CHECKPOINT);
        let mut bytes = Vec::new();
        std::fs::File::open(&path)
            .and_then(|f| f.take(limit.saturating_add(1)).read_to_end(&mut bytes))
            .with_context(|| format!("{}: no checkpoint to resume from", path.display()))?;
        if bytes.len() as u64 > limit {
            bail!(
                "{}: larger than the {limit} bytes this scene's checkpoint can hold: not a checkpoint of it",
                path.display()
            );
        }
        decode(&bytes).with_context(|| format!("{}", path.display()))
    }
}

/// The progress in a checkpoint's bytes, or what is wrong with them.
fn decode(bytes: &[u8]) -> anyhow::Result<Progress> {
    let spun = bytes.starts_with(MAGIC_SPIN.as_bytes());
    let Some(rest) =
        bytes.strip_prefix(MAGIC.as_bytes()).or_else(|| bytes.strip_prefix(MAGIC_SPIN.as_bytes()))
    else {
        if bytes.starts_with(FAMILY.as_bytes()) {
            let line = bytes.split(|&b| b == b'\n').next().unwrap_or_default();
            bail!(
                "a checkpoint of another version of vibrobed (\"{}\", this one reads \"{}\" and \"{}\")",
                String::from_utf8_lossy(line),
                MAGIC.trim(),
                MAGIC_SPIN.trim()
            );
        }
        bail!("not a vibrobed checkpoint (it does not begin with \"{}\")", MAGIC.trim());
    };
    if rest.len() < HEADER {
        bail!("damaged: truncated within its header ({} bytes)", bytes.len());
    }
    let (header, payload) = rest.split_at(HEADER);
    let length = u64::from_le_bytes(header[..8].try_into().expect("8 bytes"));
    let crc = u32::from_le_bytes(header[8..].try_into().expect("4 bytes"));
    if payload.len() as u64 != length {
        bail!(
            "damaged: {} bytes of state where its header says {length} (truncated or extended)",
            payload.len()
        );
    }
    if crc32fast::hash(payload) != crc {
        bail!("damaged: its contents do not match their checksum (CRC-32)");
    }
    let undecoded = "damaged: its checksum holds but its contents do not decode";
    let (mut progress, rest): (Progress, _) = postcard::take_from_bytes(payload).context(undecoded)?;
    match (spun, rest.is_empty()) {
        (false, true) => {}
        (false, false) => bail!("damaged: {} bytes after its state", rest.len()),
        (true, _) => progress.spin = Some(postcard::from_bytes(rest).context(undecoded)?),
    }
    Ok(progress)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damage_is_named_as_damage() {
        let good = [MAGIC.as_bytes(), &4u64.to_le_bytes(), &crc32fast::hash(b"abcd").to_le_bytes(), b"abcd"]
            .concat();
        let says = |b: &[u8]| format!("{:#}", decode(b).err().expect("refused"));
        // The payload is not a Progress: intact bytes that do not decode.
        assert!(says(&good).contains("do not decode"), "{}", says(&good));
        let mut flipped = good.clone();
        *flipped.last_mut().unwrap() ^= 1;
        assert!(says(&flipped).contains("checksum"));
        assert!(says(&good[..good.len() - 1]).contains("truncated"));
        assert!(says(&good[..MAGIC.len() + 3]).contains("header"));
        assert!(says(b"vibrobed checkpoint 2\nxyz").contains("another version"));
        assert!(says(b"hello").contains("not a vibrobed checkpoint"));
    }
}
