//! The pair sums of a step: the touching pairs of a stretch of a piece, each
//! contact's force (Eqs. 2-4 or 10) added to its i and taken from its j in list
//! order, the sums kept in a ring as long as a stretch and the lists' reach.

use super::touching::{self, Pair};
use super::{ForceField, LANES};
#[cfg(target_arch = "x86_64")]
use super::{lanes, vector_lanes};
use crate::Vec2;
use crate::physics::law::{Contact, ContactLaw};
use crate::physics::real::V2;

/// The pair forces on one particle summed, or one contact's force on its i:
/// total, normal (Eq. 3) and shear (Eq. 4), x then y, and two zeros that make
/// it one 64-byte line, which a vector adds at once and the vector lanes read.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
pub struct PairSum(pub [f64; 8]);

impl PairSum {
    #[inline(always)]
    pub(super) fn of(c: &Contact) -> PairSum {
        let [t, n, s] = [c.total, c.normal, c.shear];
        PairSum([t.x, t.y, n.x, n.y, s.x, s.y, 0.0, 0.0])
    }
    #[inline(always)]
    pub(super) fn part(&self, f: usize) -> Vec2 {
        Vec2::new(self.0[2 * f], self.0[2 * f + 1])
    }
    #[inline(always)]
    pub fn total(&self) -> Vec2 {
        self.part(0)
    }
    #[inline(always)]
    pub fn normal(&self) -> Vec2 {
        self.part(1)
    }
    #[inline(always)]
    pub fn shear(&self) -> Vec2 {
        self.part(2)
    }
    #[inline(always)]
    pub(super) fn add(&mut self, c: &PairSum) {
        for (a, b) in self.0.iter_mut().zip(&c.0) {
            *a += b;
        }
    }
    /// The reaction (Newton's third law): the same bits as adding -c.
    #[inline(always)]
    pub(super) fn sub(&mut self, c: &PairSum) {
        for (a, b) in self.0.iter_mut().zip(&c.0) {
            *a -= b;
        }
    }
}

/// Particles a piece's step takes at a time (see [`ForceField::piece_step`]): with
/// their lists, contacts and pair sums, ~1 MB, inside a 2 MB L2 cache (512 and
/// 1024 ran at the same speed on a bed of 10^5).
pub(super) const STRETCH: usize = 2048;

/// A piece's working memory in a step (see [`ForceField::piece_step`]).
#[derive(Default)]
pub struct ContactWork {
    pub(super) contacts: Contacts,
    /// The pair sums of the particles from the current stretch's first to as far
    /// as its lists reach, particle k of the piece at k mod the ring's length.
    pub(super) ring: Vec<PairSum>,
    /// Whether every sum in the ring is zero: a step takes each particle's sum
    /// as it finishes it, so that is so after every step but one that failed.
    pub(super) clean: bool,
}

impl ContactWork {
    /// The contacts, and the ring long enough for `span` particles (a power of
    /// two at least that).
    pub(super) fn parts(&mut self, span: usize) -> (&mut Contacts, Ring<'_>) {
        let len = span.next_power_of_two();
        if !self.clean {
            self.ring.fill(PairSum::default());
        }
        if self.ring.len() < len {
            self.ring.resize(len, PairSum::default());
        }
        self.clean = false;
        (&mut self.contacts, Ring { sums: &mut self.ring[..len], mask: len - 1 })
    }

    pub(super) fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        let c = &self.contacts;
        c.pairs.capacity() * size_of::<Pair>()
            + (c.dx.capacity() + c.dy.capacity() + c.r2.capacity()) * size_of::<f64>()
            + c.forces.capacity() * size_of::<PairSum>()
            + self.ring.capacity() * size_of::<PairSum>()
    }
}

/// The pair sums of a piece's particles in a ring (see [`ContactWork`]), zero
/// but where a contact has added to them.
pub(super) struct Ring<'a> {
    pub(super) sums: &'a mut [PairSum],
    pub(super) mask: usize,
}

impl Ring<'_> {
    #[inline(always)]
    pub(super) fn at(&mut self, k: usize) -> &mut PairSum {
        &mut self.sums[k & self.mask]
    }
    /// The sums of the piece's particles k..k + LANES, where k is a multiple of
    /// LANES and the ring holds them in one piece.
    #[inline(always)]
    pub(super) fn group(&self, k: usize) -> Option<&[PairSum]> {
        let at = k & self.mask;
        self.sums.get(at..at + LANES)
    }
    /// Particle k's sum, leaving zero in its slot for the particle that comes
    /// to it next.
    #[inline(always)]
    pub(super) fn take(&mut self, k: usize) -> PairSum {
        std::mem::take(self.at(k))
    }
    /// Each contact of `c` (its force in `c.forces`) added to its i's sum (where
    /// `to_i`) and taken from its j's (where j is the piece's `own`), in order.
    #[inline(always)]
    pub(super) fn each(&mut self, c: &Contacts, own: &std::ops::Range<usize>, to_i: bool) {
        for (&pair, f) in c.pairs[..c.len].iter().zip(&c.forces) {
            self.add(pair, f, own, to_i, PairSum::add, PairSum::sub);
        }
    }
    /// One contact's force `f` added as [`Ring::each`] adds it, with the given
    /// ways to add and to subtract.
    #[inline(always)]
    pub(super) fn add<F>(
        &mut self,
        [i, j]: Pair,
        f: F,
        own: &std::ops::Range<usize>,
        to_i: bool,
        add: impl Fn(&mut PairSum, F),
        sub: impl Fn(&mut PairSum, F),
    ) where
        F: Copy,
    {
        if to_i {
            add(self.at(i as usize - own.start), f);
        }
        if (j as usize) < own.end {
            sub(self.at(j as usize - own.start), f);
        }
    }
    /// [`Ring::take`] for the first `done` of the group of [`Ring::group`],
    /// whose sums have been read.
    #[inline(always)]
    pub(super) fn clear_group(&mut self, k: usize, done: usize) {
        let at = k & self.mask;
        self.sums[at..at + done].fill(PairSum::default());
    }
}

/// The touching pairs of a stretch of a piece (see [`touching`]): the first
/// `len` of each part.
#[derive(Default)]
pub struct Contacts {
    pub(super) pairs: Vec<Pair>,
    /// Each pair's separation x_i - x_j and its square.
    pub(super) dx: Vec<f64>,
    pub(super) dy: Vec<f64>,
    pub(super) r2: Vec<f64>,
    pub(super) len: usize,
    /// Each pair's force on its i, where the contacts are done one at a time.
    pub(super) forces: Vec<PairSum>,
}

impl Contacts {
    /// The list entries (i[k], j[k]) that touch (see [`touching`]).
    #[inline(always)]
    pub(super) fn keep_touching_listed(&mut self, x: &[Vec2], i: &[u32], j: &[u32], range2: f64) {
        self.room(i.len());
        self.len = touching::touching(x, i, j, range2, self.out());
    }
    /// The given pairs that touch (those that cross from earlier pieces).
    #[inline(always)]
    pub(super) fn keep_touching(&mut self, x: &[Vec2], pairs: &[(u32, u32)], range2: f64) {
        self.room(pairs.len());
        self.len = touching::plain(x, pairs.iter().copied(), range2, self.out());
    }
    #[inline(always)]
    pub(super) fn out(&mut self) -> touching::Out<'_> {
        touching::Out { pairs: &mut self.pairs, dx: &mut self.dx, dy: &mut self.dy, r2: &mut self.r2 }
    }
    /// Room for `count` candidates and the vector kernels' slack: grown, never
    /// cleared, since every slot read was written by the pass that reads it
    /// (the vector kernels read past the last pair, into the slack, but use
    /// nothing they read there).
    #[inline(always)]
    pub(super) fn room(&mut self, count: usize) {
        let len = (count + touching::SLACK).next_multiple_of(LANES);
        if self.pairs.len() < len {
            self.pairs.resize(len, [0, 0]);
            for part in [&mut self.dx, &mut self.dy, &mut self.r2] {
                part.resize(len, 0.0);
            }
        }
    }
}

impl<L: ContactLaw> ForceField<L> {
    /// Each gathered contact's force on its i, added to its i's sum (where
    /// `to_i`) and taken from its j's (where j is the piece's `own`), in order. In
    /// vector lanes where the processor has them (see [`lanes`]): the law's
    /// formula a vector of contacts at a time, its operations lane by lane, and
    /// each sum's eight f64 added at once, so the same bits as one contact and
    /// one f64 at a time.
    #[inline(always)]
    pub(super) fn add_contacts(
        &self,
        v: &[Vec2],
        work: &mut Contacts,
        ring: &mut Ring,
        own: &std::ops::Range<usize>,
        to_i: bool,
    ) {
        #[cfg(target_arch = "x86_64")]
        if let Some(width) = vector_lanes() {
            // SAFETY: `vector_lanes` found the units; `touching` checked the pairs'
            // indices against x, which `piece_step` asserts is as long as v.
            let adding = lanes::Adding { v, g: work, ring, own, to_i };
            return unsafe { lanes::contacts(width, &self.law, &self.dissipation, adding) };
        }
        self.contacts_one_at_a_time(v, work);
        ring.each(work, own, to_i);
    }

    /// Each gathered contact's force on its i, one contact at a time.
    #[inline(always)]
    pub(super) fn contacts_one_at_a_time(&self, v: &[Vec2], work: &mut Contacts) {
        // Only this path keeps each contact's force.
        if work.forces.len() < work.len {
            work.forces.resize(work.len, PairSum::default());
        }
        for k in 0..work.len {
            let [i, j] = work.pairs[k];
            let r = V2::new(work.dx[k], work.dy[k]);
            let dv = V2::from(v[i as usize] - v[j as usize]);
            work.forces[k] = PairSum::of(&self.law.contact(r, work.r2[k], dv, &self.dissipation));
        }
    }
}
