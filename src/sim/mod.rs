//! The simulation: the threads that share its steps, the neighbour search, the
//! forces, the velocity-Verlet integrator and the energy ledger it books.
//! Imports only [`crate::physics`].

pub mod force;
pub mod integrator;
pub mod ledger;
pub mod neighbour;
pub mod observer;
pub mod pace;
pub mod shared;
pub mod spin;
pub mod team;
