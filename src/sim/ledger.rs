//! The energy budget of the bed: E = kinetic + contact potential + gravitational
//! potential (all lab frame) must change by the work W_in the container does on
//! the particles minus the energy D dissipated by Eqs. (3) and (4).
//!
//! The ledger books the work of each cause exactly as the velocity-Verlet
//! integrator applies it: each half kick moves v by dt/2 f/m, and the half-step
//! velocity v_{n+1/2} is the one that multiplies both half kicks of a step, so
//!   W_cause = sum over steps of dt/2 (f_cause(n) + f_cause(n+1)) . v_{n+1/2}.
//! The walls are booked at their mid-step velocity. With this bookkeeping the
//! dissipation's own integration error (it sees lagged velocities) cancels from
//! the budget, and what is left is the error of the conservative forces, O(dt^2).

use crate::sim::force::Powers;
use serde::{Deserialize, Serialize};

/// Running totals since the start of the run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Ledger {
    /// Work done by the container (all three walls) on the particles.
    pub work_container: f64,
    /// Energy removed by Eq. (3) between particles.
    pub dissipated_pair_normal: f64,
    /// Energy removed by Eq. (4) between particles.
    pub dissipated_pair_shear: f64,
    /// Energy removed by Eqs. (3), (4) against the walls.
    pub dissipated_wall: f64,
}

impl Ledger {
    /// Book one half kick of length dt/2 with the powers f . v of each cause.
    pub fn book(&mut self, half_dt: f64, p: &Powers) {
        self.work_container += half_dt * p.container;
        self.dissipated_pair_normal -= half_dt * p.pair_normal;
        self.dissipated_pair_shear -= half_dt * p.pair_shear;
        self.dissipated_wall -= half_dt * p.wall_dissipation;
    }
    pub fn dissipated(&self) -> f64 {
        self.dissipated_pair_normal + self.dissipated_pair_shear + self.dissipated_wall
    }
    /// The change from `earlier` to `self`.
    pub fn since(&self, earlier: &Ledger) -> Ledger {
        Ledger {
            work_container: self.work_container - earlier.work_container,
            dissipated_pair_normal: self.dissipated_pair_normal - earlier.dissipated_pair_normal,
            dissipated_pair_shear: self.dissipated_pair_shear - earlier.dissipated_pair_shear,
            dissipated_wall: self.dissipated_wall - earlier.dissipated_wall,
        }
    }
}

/// Energies of a state, lab frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Energies {
    pub kinetic: f64,
    /// Pair potential, Eq. (2) or (10), each pair once.
    pub pair: f64,
    /// The same law against the walls.
    pub wall: f64,
    /// m g_s y summed, y from the container's rest level.
    pub gravity: f64,
}

impl Energies {
    pub fn contact(&self) -> f64 {
        self.pair + self.wall
    }
    pub fn total(&self) -> f64 {
        self.kinetic + self.pair + self.wall + self.gravity
    }
}

/// How far a stretch of the run is from closing its budget:
/// |dE - (W_in - D)|, and that relative to D (or to |W_in| when nothing dissipates).
pub fn budget_error(before: &Energies, after: &Energies, booked: &Ledger) -> (f64, f64) {
    let miss = ((after.total() - before.total()) - (booked.work_container - booked.dissipated())).abs();
    let scale = if booked.dissipated() > 0.0 { booked.dissipated() } else { booked.work_container.abs() };
    (miss, if scale > 0.0 { miss / scale } else { f64::NAN })
}
