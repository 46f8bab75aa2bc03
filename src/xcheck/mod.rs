//! The cross-check: native against LAMMPS and LIGGGHTS on the same scenes.
//! - [`exactness`]: trajectories from the same state against the one-ulp floor.

pub mod exactness;
