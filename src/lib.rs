//! vibrobed: a 2D simulator of vertically vibrated granular layers after
//! K. M. Aoki and T. Akiyama, Phys. Rev. Lett. 77, 4166 (1996), and a harness
//! that checks it against LAMMPS, LIGGGHTS and Yade.
//!
//! The layers, each importing only those above it in this list:
//! - [`physics`]: contact laws and dissipation (Eqs. 2-4, 10), the container and
//!   its frames, the particles' state, the setup of a simulation.
//! - [`sim`]: the thread team, neighbour search, forces, the integrator, the energy ledger.
//! - [`observe`]: observables of a state or a series of states (density, surface,
//!   wavelength) and the statistics of estimates.
//! - [`io`]: LAMMPS data and dump files, figures, atomic writes, size limits.
//! - [`scene`]: the scene file (the one source of truth for a run), initial states,
//!   the stability bound of its time step.
//! - [`run`]: a whole run: the simulation, its observers and its files.
//! - [`engine`]: LAMMPS, LIGGGHTS and Yade decks from a scene, their runs and logs.
//! - [`xcheck`]: the cross-check of native against the engines.
//! - [`study`]: sweeps, convergence and the benchmark.
//! - [`report`]: the paper's reproduction report.

// `!(x > 0.0)` is how this code says "not a positive number", NaN included:
// the clippy lint that would have it spelled with partial_cmp is off.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod engine;
pub mod io;
pub mod observe;
pub mod physics;
pub mod report;
pub mod run;
pub mod scene;
pub mod sim;
pub mod study;
pub mod xcheck;

/// A 2D vector (positions, velocities, forces).
pub type Vec2 = nalgebra::Vector2<f64>;
