//! Observers of a simulation (after lumol's outputs): each says at which steps
//! it looks at the state, and looks. The simulation advances without a pause
//! from one step some observer is due at to the next, so unobserved steps run
//! fused. A run's observers (`run::observers`) also write their files at the
//! end; the cross-check's native run keeps what its observers saw in memory.

use super::integrator::{Simulation, Unstable};
use serde::{Deserialize, Serialize};

/// Something that samples a simulation.
pub trait Observer {
    /// Whether it looks at the state left by step `step` (> 0).
    fn due(&self, step: u64) -> bool;
    /// Look at the state, after a step it is due at.
    fn sample(&mut self, sim: &Simulation);
}

/// Steps `from + k every` for k >= 0, after step `after`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Every {
    pub every: u64,
    pub from: u64,
    /// Only steps strictly after this one.
    pub after: Option<u64>,
}

impl Every {
    /// Every `every` steps from the start (never, for 0).
    pub fn steps(every: u64) -> Every {
        Every { every, from: 0, after: None }
    }
    pub fn due(&self, step: u64) -> bool {
        self.every > 0
            && step >= self.from
            && (step - self.from).is_multiple_of(self.every)
            && self.after.is_none_or(|a| step > a)
    }
}

/// Steps from `step` to the next one any of `observers` is due at, at most
/// `limit` (so a run with no observer due still ends where it should).
pub fn ahead(observers: &[&mut dyn Observer], step: u64, limit: u64) -> u64 {
    (1..=limit.max(1)).find(|k| observers.iter().any(|o| o.due(step + k))).unwrap_or(limit.max(1))
}

/// Every one of `observers` due at the simulation's step samples it.
pub fn sample_due(observers: &mut [&mut dyn Observer], sim: &Simulation) {
    for o in observers.iter_mut() {
        if o.due(sim.step) {
            o.sample(sim);
        }
    }
}

/// Advance `sim` to step `end`, each observer sampling the steps it is due at.
pub fn advance_observed(
    sim: &mut Simulation,
    observers: &mut [&mut dyn Observer],
    end: u64,
) -> Result<(), Unstable> {
    while sim.step < end {
        sim.advance(ahead(observers, sim.step, end - sim.step))?;
        sample_due(observers, sim);
    }
    Ok(())
}
