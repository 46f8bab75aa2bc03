//! Observables, each implemented once and applied alike to native states and to
//! the reference engines' dumps: they take positions and the bottom's height.
//! Imports only [`crate::physics`].

pub mod density;
pub mod distance;
pub mod null_surfaces;
pub mod statistics;
pub mod surface;
