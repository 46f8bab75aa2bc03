//! Observables, each implemented once and applied alike to native states and to
//! the reference engines' dumps: they take positions and the bottom's height.

pub mod density;
pub mod energy;
pub mod surface;
