//! The arrays of a step as a thread team shares them: two copies of the
//! state, the forces, the pieces' working memory and their sums, each piece's
//! slot written by the member doing it alone.

use super::pairs::ContactWork;
use super::{Fault, ParticleForce, StepSums};
use crate::Vec2;
use crate::sim::neighbour::NeighbourList;
use crate::sim::neighbour::PIECES;
use crate::sim::shared::Disjoint;
use crate::sim::team::Member;

/// Working memory of a step, kept between steps.
#[derive(Default)]
pub struct Scratch {
    /// The second copy of the state (see [`ForceField::compute_shared`]).
    pub(super) x: Vec<Vec2>,
    pub(super) v: Vec<Vec2>,
    /// Per state copy and piece: its sums or its fault.
    pub(super) sums: Vec<Result<StepSums, Fault>>,
    /// Per piece: its contacts and pair sums.
    pub(super) work: Vec<ContactWork>,
    /// Per state copy and piece: the particles its last drift took beyond
    /// [`Drift::fast_beyond`] from their list positions, in order.
    pub(super) fast: Vec<Vec<u32>>,
}

/// Where piece h's sums go when the state is read from copy `cur`.
#[inline]
pub fn slot(cur: usize, h: usize) -> usize {
    cur * PIECES + h
}

/// The arrays of a step as a team shares them (see [`crate::sim::team`]): two copies
/// of the state, the forces, the pieces' working memory and their sums.
pub struct StepViews<'a> {
    pub x: [Disjoint<'a, Vec2>; 2],
    pub v: [Disjoint<'a, Vec2>; 2],
    pub out: Disjoint<'a, ParticleForce>,
    pub sums: Disjoint<'a, Result<StepSums, Fault>>,
    pub(super) work: Disjoint<'a, ContactWork>,
    pub(super) fast: Disjoint<'a, Vec<u32>>,
}

impl StepViews<'_> {
    /// Piece h's fast particles in state copy `copy`, for its drift to note.
    ///
    /// # Safety
    /// The caller is the member doing piece h, drifting into copy `copy`.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn fast_of(&self, copy: usize, h: usize) -> &mut Vec<u32> {
        let s = slot(copy, h);
        unsafe { &mut self.fast.part(s..s + 1)[0] }
    }

    /// All pieces' fast particles in state copy `copy` (see [`Scratch`]).
    ///
    /// # Safety
    /// Call after a barrier that follows the drift into `copy`, until the next
    /// drift into it (a step later: the drift between writes the other copy's).
    pub unsafe fn fast(&self, copy: usize) -> [&[u32]; PIECES] {
        let fast = unsafe { self.fast.whole() };
        std::array::from_fn(|h| fast[slot(copy, h)].as_slice())
    }

    /// The pieces' sums added in order (so the same for any team), or the first
    /// piece's fault. Call after a barrier that follows their writing.
    pub fn reduce(&self, cur: usize) -> Result<StepSums, Fault> {
        let mut total = StepSums::default();
        for h in 0..PIECES {
            // SAFETY: the slots of `cur` are only read until a later step writes them.
            let s = unsafe { self.sums.whole() }[slot(cur, h)].as_ref().map_err(|f| *f)?;
            total.powers.add(&s.powers);
            total.next.add(&s.next);
            total.moved = total.moved.max(s.moved);
        }
        Ok(total)
    }

    /// Leave the state in copy 0 (the simulation's own arrays) if it is in copy
    /// `cur`: each member copies its pieces. The last thing a team does.
    pub fn settle(&self, cur: usize, nl: &NeighbourList, m: &Member) {
        if cur == 1 {
            for h in m.pieces() {
                let own = nl.pieces()[h].particles.clone();
                // SAFETY: after the last barrier no one reads copy 0, and each piece is its member's.
                unsafe {
                    views_copy(&self.x, own.clone());
                    views_copy(&self.v, own);
                }
            }
        }
    }
}

/// Copy `range` of copy 1 into copy 0.
///
/// # Safety
/// The caller alone touches `range` of both copies.
pub(super) unsafe fn views_copy<T: Copy>(copies: &[Disjoint<T>; 2], range: std::ops::Range<usize>) {
    unsafe { copies[0].part(range.clone()).copy_from_slice(copies[1].part(range)) };
}

impl Scratch {
    /// The step's arrays, with the state's second copy, the pair sums and the
    /// pieces' sums sized for them.
    pub fn views<'a>(
        &'a mut self,
        x: &'a mut [Vec2],
        v: &'a mut [Vec2],
        out: &'a mut [ParticleForce],
    ) -> StepViews<'a> {
        let n = x.len();
        self.x.resize(n, Vec2::zeros());
        self.v.resize(n, Vec2::zeros());
        self.sums.resize(2 * PIECES, Ok(StepSums::default()));
        self.work.resize_with(PIECES, ContactWork::default);
        self.fast.resize_with(2 * PIECES, Vec::new);
        StepViews {
            x: [Disjoint::new(x), Disjoint::new(&mut self.x)],
            v: [Disjoint::new(v), Disjoint::new(&mut self.v)],
            out: Disjoint::new(out),
            sums: Disjoint::new(&mut self.sums),
            work: Disjoint::new(&mut self.work),
            fast: Disjoint::new(&mut self.fast),
        }
    }

    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        (self.x.capacity() + self.v.capacity()) * size_of::<Vec2>()
            + self.work.iter().map(ContactWork::memory_bytes).sum::<usize>()
            + self.fast.iter().map(|f| f.capacity() * size_of::<u32>()).sum::<usize>()
    }
}
