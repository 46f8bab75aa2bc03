//! What friction adds to a simulation's state: each disc's angular velocity and
//! the torque its next half kick applies, and each contact's tangential spring.
//! Only a scene with `friction` has one.
//!
//! The springs are keyed by the discs' ids, not their places in the arrays, so
//! they survive the list builds and every reordering; a checkpoint carries them
//! as they are (see `run::checkpoint`).

use crate::Vec2;
use crate::physics::container::Wall;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The tangential springs of the contacts touching after the last force pass.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Springs {
    /// Pairs by (lower id, higher id), each spring as the lower id's disc sees it
    /// (separation x_lower - x_higher); the other disc's is its negative.
    pairs: BTreeMap<(u64, u64), Vec2>,
    /// Disc-wall contacts by (id, wall).
    walls: BTreeMap<(u64, u8), Vec2>,
}

impl Springs {
    /// The spring of the pair (i, j) as disc i sees it; zero for a new contact.
    pub fn pair(&self, i: u64, j: u64) -> Vec2 {
        let s = self.pairs.get(&(i.min(j), i.max(j))).copied().unwrap_or_default();
        if i < j { s } else { -s }
    }
    pub fn set_pair(&mut self, i: u64, j: u64, spring: Vec2) {
        self.pairs.insert((i.min(j), i.max(j)), if i < j { spring } else { -spring });
    }
    pub fn wall(&self, id: u64, wall: Wall) -> Vec2 {
        self.walls.get(&(id, wall as u8)).copied().unwrap_or_default()
    }
    pub fn set_wall(&mut self, id: u64, wall: Wall, spring: Vec2) {
        self.walls.insert((id, wall as u8), spring);
    }
    /// How many contacts hold a spring.
    pub fn len(&self) -> usize {
        self.pairs.len() + self.walls.len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The springs' ids, for checking them against a state's.
    pub fn ids(&self) -> impl Iterator<Item = u64> + '_ {
        self.pairs.keys().flat_map(|&(a, b)| [a, b]).chain(self.walls.keys().map(|k| k.0))
    }
}

/// Rotation and tangential history, in the order of the simulation's arrays.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Spin {
    /// Angular velocity of each disc (counter-clockwise).
    pub omega: Vec<f64>,
    /// The torque of the last force pass, which the next half kick applies.
    pub torque: Vec<f64>,
    /// Its part from the walls (the ledger books it with the walls).
    pub torque_wall: Vec<f64>,
    pub springs: Springs,
}

impl Spin {
    /// `n` discs at rest, with no contact yet.
    pub fn at_rest(n: usize) -> Spin {
        Spin {
            omega: vec![0.0; n],
            torque: vec![0.0; n],
            torque_wall: vec![0.0; n],
            springs: Springs::default(),
        }
    }

    /// Why this cannot be the spin of the discs `ids`, if it cannot.
    pub fn inconsistency(&self, ids: &[u64]) -> Option<String> {
        let n = ids.len();
        let sizes = [self.omega.len(), self.torque.len(), self.torque_wall.len()];
        if sizes.iter().any(|&s| s != n) {
            return Some(format!(
                "it holds {sizes:?} angular velocities, torques and wall torques for {n} discs"
            ));
        }
        if !self.omega.iter().chain(&self.torque).all(|w| w.is_finite()) {
            return Some("it holds an angular velocity or torque that is not finite".into());
        }
        let known: std::collections::BTreeSet<u64> = ids.iter().copied().collect();
        if let Some(id) = self.springs.ids().find(|id| !known.contains(id)) {
            return Some(format!("it holds a tangential spring of disc {id}, which the state does not have"));
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pair_spring_reads_back_from_either_side() {
        let mut s = Springs::default();
        s.set_pair(9, 4, Vec2::new(1.0, -2.0));
        assert_eq!(s.pair(9, 4), Vec2::new(1.0, -2.0));
        assert_eq!(s.pair(4, 9), Vec2::new(-1.0, 2.0));
        assert_eq!(s.pair(4, 5), Vec2::zeros());
        s.set_wall(4, Wall::Left, Vec2::new(0.0, 3.0));
        assert_eq!(
            (s.wall(4, Wall::Left), s.wall(4, Wall::Right), s.len()),
            (Vec2::new(0.0, 3.0), Vec2::zeros(), 2)
        );
    }

    #[test]
    fn a_spin_of_other_discs_is_refused() {
        let mut spin = Spin::at_rest(2);
        assert_eq!(spin.inconsistency(&[1, 2]), None);
        spin.springs.set_pair(1, 3, Vec2::new(1.0, 0.0));
        assert!(spin.inconsistency(&[1, 2]).unwrap().contains("disc 3"));
        assert!(Spin::at_rest(3).inconsistency(&[1, 2]).unwrap().contains("for 2 discs"));
    }
}
