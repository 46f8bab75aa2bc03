//! Checkpoints: everything a run in flight carries, so that a resumed run goes
//! on bit for bit. Binary (postcard), so that every f64, NaN included, comes
//! back with the same bits.

use super::observers::Observers;
use crate::io::write_atomic;
use crate::scene::stability::StepBound;
use crate::sim::integrator::{SimState, Simulation};
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The checkpoint file in a run's folder.
pub const CHECKPOINT: &str = "checkpoint.bin";
/// Written first in every checkpoint; a checkpoint of another layout is refused.
const FORMAT: &str = "vibrobed checkpoint 2";

#[derive(Serialize, Deserialize)]
pub struct Progress {
    /// [`FORMAT`].
    format: String,
    /// The resolved scene it belongs to, as in scene.toml.
    pub scene: String,
    pub sim: SimState,
    pub obs: Observers,
    pub dt_bound: StepBound,
    /// Wall time spent before this stretch.
    pub seconds: f64,
}

impl Progress {
    pub fn new(scene: String, sim: &Simulation, obs: Observers, dt_bound: StepBound) -> Progress {
        Progress { format: FORMAT.to_string(), scene, sim: sim.state(), obs, dt_bound, seconds: 0.0 }
    }

    /// Write the checkpoint of `sim` into `out`.
    pub fn save(&mut self, out: &Path, sim: &Simulation, seconds: f64) -> anyhow::Result<()> {
        self.sim = sim.state();
        self.seconds = seconds;
        let bytes = postcard::to_stdvec(self)?;
        let path = out.join(CHECKPOINT);
        write_atomic(&path, &bytes).with_context(|| format!("cannot write {}", path.display()))
    }

    /// The checkpoint in `dir`.
    pub fn load(dir: &Path) -> anyhow::Result<Progress> {
        let path = dir.join(CHECKPOINT);
        let bytes = std::fs::read(&path)
            .with_context(|| format!("{}: no checkpoint to resume from", path.display()))?;
        postcard::from_bytes(&bytes).ok().filter(|p: &Progress| p.format == FORMAT).with_context(|| {
            format!("{}: not a checkpoint of this version of vibrobed ({FORMAT})", path.display())
        })
    }
}
