//! Studies made of many runs: sweeps over scene keys, onset searches, time-step
//! convergence, and the speed benchmark against LAMMPS.

pub mod bench;
pub mod convergence;
pub mod onset_search;
pub mod sweep;
