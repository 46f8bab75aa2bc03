//! vibrobed: a 2D simulator of vertically vibrated granular layers after
//! K. M. Aoki and T. Akiyama, Phys. Rev. Lett. 77, 4166 (1996), and a harness
//! that checks it against LAMMPS and LIGGGHTS.
//!
//! Where things live:
//! - [`contact`]: the contact laws (Eqs. 2, 10, linear spring) and the dissipation (Eqs. 3, 4).
//! - [`container`]: the vibrating bottom and side walls, and the frame of integration.
//! - [`neighbour`]: cell-list Verlet neighbour search.
//! - [`force`]: forces on particles from pairs, walls and gravity.
//! - [`integrator`]: the velocity-Verlet time step and the simulation state.
//! - [`observe`]: energy budget, density profile, surface profile, heap wavelength.
//! - [`scene`]: the scene file, the one source of truth for a run.
//! - [`stability`]: the largest stable time step of a scene's contacts.
//! - [`initial`]: initial states (seeded lattice, LAMMPS data file).
//! - [`engine`]: LAMMPS and LIGGGHTS: decks from a scene (templates in lammps_inputs/), runs, logs.
//! - [`io`]: LAMMPS data and dump files, atomic file writes.
//! - [`run`]: a whole run: simulation plus observables plus output files.
//! - [`sweep`]: grids of runs, in parallel across runs, resumable, one CSV row per run.
//! - [`paper`]: the reproduction report of the paper's figures from the committed sweeps.
//! - [`convergence`]: speed against error: dt convergence per law, stable dt, wall time per error.
//! - [`bench`]: the speed benchmark against LAMMPS.
//! - [`team`]: the threads that share a simulation's steps.
//! - [`plot`]: SVG figures of the bed and of the surface profile.

pub mod bench;
pub mod contact;
pub mod container;
pub mod convergence;
pub mod engine;
pub mod force;
pub mod initial;
pub mod integrator;
pub mod io;
pub mod neighbour;
pub mod observe;
pub mod paper;
pub mod plot;
pub mod run;
pub mod scene;
pub mod stability;
pub mod sweep;
pub mod team;
pub mod xcheck;

/// A 2D vector (positions, velocities, forces).
pub type Vec2 = nalgebra::Vector2<f64>;
