//! The physics of Aoki & Akiyama (1996) in reduced units (eps = d = m = 1, one
//! vibration cycle = one time unit): the contact laws and their dissipation, the
//! vibrating container and the two frames it can be seen from, the particles'
//! state, and the one [`setup::Setup`] value a simulation is made from.
//!
//! This layer imports nothing else of the crate.

pub mod container;
pub mod dissipation;
pub mod friction;
pub mod law;
pub mod real;
pub mod setup;
pub mod state;

/// Particle diameter d, the unit of length.
pub const D: f64 = 1.0;
/// Particle mass m, the unit of mass. It multiplies gamma in Eqs. (3), (4).
pub const M: f64 = 1.0;
/// Energy scale eps of Eq. (2), the unit of energy.
pub const EPS: f64 = 1.0;
