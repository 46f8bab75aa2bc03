//! The particles' state, and a dumped snapshot of it.
//!
//! A [`State`] is in whichever frame its owner says; `Container::shift`
//! (in `container`) is the one function that takes it from one frame to the other.

use crate::Vec2;
use serde::{Deserialize, Serialize};

/// Positions and velocities with particle ids.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    pub id: Vec<u64>,
    pub x: Vec<Vec2>,
    pub v: Vec<Vec2>,
}

/// A state at one step, as a dump holds it (atoms sorted by id).
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    pub step: u64,
    pub time: Option<f64>,
    pub id: Vec<u64>,
    pub x: Vec<Vec2>,
    pub v: Vec<Vec2>,
}

impl Snapshot {
    /// The snapshot's positions and velocities.
    pub fn state(&self) -> State {
        State { id: self.id.clone(), x: self.x.clone(), v: self.v.clone() }
    }
}
