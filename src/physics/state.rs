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

impl State {
    /// The lowest and highest y of the particles, a box's bounds to pad (an
    /// empty state gives (inf, -inf)).
    pub fn y_range(&self) -> (f64, f64) {
        self.x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)))
    }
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
