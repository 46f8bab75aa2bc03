//! What friction adds to a simulation's state: each disc's angular velocity and
//! the torque its next half kick applies, and each contact's tangential spring.
//! Only a scene with `friction` has one.
//!
//! A checkpoint carries the springs keyed by the discs' ids ([`Spin`], see
//! `run::checkpoint`); the force pass keeps them beside each disc's place in the
//! arrays, each by its partner's id ([`Spinning`]), which a list build does not
//! move and the frictional step never reorders.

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

/// Rotation and tangential history as a checkpoint carries them: the arrays in
/// the simulation's order, the springs by ids.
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

/// A simulation's rotation and springs as its force pass keeps them: disc i's
/// pair springs, each with its partner's id and as i sees it, in `pairs[start[i]
/// .. start[i + 1]]`, and its springs on the three walls.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Spinning {
    pub omega: Vec<f64>,
    pub torque: Vec<f64>,
    pub torque_wall: Vec<f64>,
    pub springs: Contacts,
    /// The positions at the last list build: the frictional step builds again
    /// once a disc has moved half the skin from them.
    pub x_ref: Vec<Vec2>,
    /// The buffer the next force pass writes its springs into.
    pub spare: Contacts,
}

/// The springs beside the arrays (see [`Spinning`]); the wall springs by
/// (disc's place, wall), in that order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Contacts {
    start: Vec<u32>,
    pairs: Vec<(u64, Vec2)>,
    walls: Vec<((u32, u8), Vec2)>,
}

impl Contacts {
    /// No spring.
    pub fn clear(&mut self) {
        self.start.clear();
        self.pairs.clear();
        self.walls.clear();
    }

    /// The spring of discs i and j (ids `id_i`, `id_j`) as i sees it, stored with
    /// either; zero for a new contact.
    #[inline(always)]
    pub fn pair(&self, (i, id_i): (usize, u64), (j, id_j): (usize, u64)) -> Vec2 {
        let of = |k: usize| {
            if k + 1 < self.start.len() {
                &self.pairs[self.start[k] as usize..self.start[k + 1] as usize]
            } else {
                &[][..]
            }
        };
        if let Some(s) = of(i).iter().find(|p| p.0 == id_j) {
            return s.1;
        }
        of(j).iter().find(|p| p.0 == id_i).map_or(Vec2::zeros(), |s| -s.1)
    }
    #[inline(always)]
    pub fn wall(&self, i: usize, wall: Wall) -> Vec2 {
        let key = (i as u32, wall as u8);
        self.walls.binary_search_by_key(&key, |w| w.0).map_or(Vec2::zeros(), |k| self.walls[k].1)
    }

    /// Disc i's springs begin here: call for i = 0, 1, ... in order, then [`Contacts::end`].
    #[inline(always)]
    pub fn begin(&mut self, i: usize) {
        debug_assert_eq!(self.start.len(), i);
        self.start.push(self.pairs.len() as u32);
    }
    /// A spring of the disc begun last, with its partner's id.
    #[inline(always)]
    pub fn push(&mut self, partner: u64, spring: Vec2) {
        self.pairs.push((partner, spring));
    }
    /// A wall spring; call in the order of discs, and of walls within a disc.
    #[inline(always)]
    pub fn set_wall(&mut self, i: usize, wall: Wall, spring: Vec2) {
        let key = (i as u32, wall as u8);
        debug_assert!(self.walls.last().is_none_or(|w| w.0 < key));
        self.walls.push((key, spring));
    }
    pub fn end(&mut self) {
        self.start.push(self.pairs.len() as u32);
    }

    /// The springs by ids, for a checkpoint.
    fn by_id(&self, id: &[u64]) -> Springs {
        let mut s = Springs::default();
        for (i, &id_i) in id.iter().enumerate() {
            for &(id_j, spring) in &self.pairs[self.start[i] as usize..self.start[i + 1] as usize] {
                s.set_pair(id_i, id_j, spring);
            }
        }
        for &((i, w), spring) in &self.walls {
            s.set_wall(id[i as usize], WALLS_IN_ORDER[w as usize], spring);
        }
        s
    }

    /// The springs of a checkpoint beside the arrays of discs `id`, each pair's
    /// with its lower id's disc.
    fn from_ids(springs: &Springs, id: &[u64]) -> Contacts {
        let place: std::collections::HashMap<u64, usize> =
            id.iter().enumerate().map(|(i, &d)| (d, i)).collect();
        let mut by_disc = vec![Vec::new(); id.len()];
        for (&(a, b), &spring) in &springs.pairs {
            by_disc[place[&a]].push((b, spring));
        }
        let mut c = Contacts::default();
        for (i, list) in by_disc.into_iter().enumerate() {
            c.begin(i);
            c.pairs.extend(list);
        }
        c.end();
        c.walls = springs.walls.iter().map(|(&(d, w), &spring)| ((place[&d] as u32, w), spring)).collect();
        c.walls.sort_by_key(|w| w.0);
        c
    }
}

/// The walls by their index in [`Springs`] and [`Contacts`].
const WALLS_IN_ORDER: [Wall; 3] = [Wall::Bottom, Wall::Left, Wall::Right];

impl Spinning {
    /// `n` discs at rest, no contact yet, the list built at `x`.
    pub fn at_rest(x: &[Vec2]) -> Spinning {
        let n = x.len();
        let mut springs = Contacts::default();
        (0..n).for_each(|i| springs.begin(i));
        springs.end();
        Spinning {
            omega: vec![0.0; n],
            torque: vec![0.0; n],
            torque_wall: vec![0.0; n],
            springs,
            x_ref: x.to_vec(),
            spare: Contacts::default(),
        }
    }

    /// The checkpoint's form, for discs `id`.
    pub fn to_spin(&self, id: &[u64]) -> Spin {
        Spin {
            omega: self.omega.clone(),
            torque: self.torque.clone(),
            torque_wall: self.torque_wall.clone(),
            springs: self.springs.by_id(id),
        }
    }

    /// From a checkpoint's spin of discs `id` (checked with [`Spin::inconsistency`]),
    /// the list built at `x_ref`.
    pub fn from_spin(spin: Spin, id: &[u64], x_ref: Vec<Vec2>) -> Spinning {
        let springs = Contacts::from_ids(&spin.springs, id);
        Spinning {
            omega: spin.omega,
            torque: spin.torque,
            torque_wall: spin.torque_wall,
            springs,
            x_ref,
            spare: Contacts::default(),
        }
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

    fn at_rest(n: usize) -> Spin {
        Spinning::at_rest(&vec![Vec2::zeros(); n]).to_spin(&(1..=n as u64).collect::<Vec<_>>())
    }

    #[test]
    fn a_spin_of_other_discs_is_refused() {
        let mut spin = at_rest(2);
        assert_eq!(spin.inconsistency(&[1, 2]), None);
        spin.springs.set_pair(1, 3, Vec2::new(1.0, 0.0));
        assert!(spin.inconsistency(&[1, 2]).unwrap().contains("disc 3"));
        assert!(at_rest(3).inconsistency(&[1, 2]).unwrap().contains("for 2 discs"));
    }

    #[test]
    fn the_springs_beside_the_arrays_go_to_ids_and_back_exactly() {
        let id = [30, 10, 20];
        let mut c = Contacts::default();
        c.begin(0);
        c.push(10, Vec2::new(1.0, 2.0));
        c.begin(1);
        c.push(20, Vec2::new(-3.0, 0.5));
        c.begin(2);
        c.end();
        c.set_wall(2, Wall::Right, Vec2::new(0.0, 7.0));
        // Either disc finds a pair's spring, each as it sees it.
        assert_eq!(c.pair((1, 10), (0, 30)), Vec2::new(-1.0, -2.0));
        assert_eq!(c.pair((2, 20), (1, 10)), Vec2::new(3.0, -0.5));
        assert_eq!(c.pair((0, 30), (2, 20)), Vec2::zeros());
        let springs = c.by_id(&id);
        assert_eq!(
            (springs.pair(30, 10), springs.wall(20, Wall::Right)),
            (Vec2::new(1.0, 2.0), Vec2::new(0.0, 7.0))
        );
        let back = Contacts::from_ids(&springs, &id);
        for (a, b) in [(0, 1), (1, 2), (0, 2)] {
            assert_eq!(back.pair((a, id[a]), (b, id[b])), c.pair((a, id[a]), (b, id[b])));
        }
        assert_eq!(back.wall(2, Wall::Right), Vec2::new(0.0, 7.0));
    }
}
