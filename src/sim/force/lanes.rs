//! The force pass in vector lanes: each contact's force by the law's own
//! formula, eight contacts at a time, added to the pair sums one vector a sum
//! as they come (see [`contacts`]), and a fused step's finish of eight particles
//! at once ([`finish`]): the walls by the law's own formula, the force, the
//! second half kick, the next step's first half kick and drift, and the
//! ledger's powers of both. Every operation is the scalar path's
//! (`ForceField::finish`, `Powers::of`, `Drift::kick_and_drift`) in the same
//! order, so the bits are too; a group where anything is at fault is left to
//! the scalar path, which finds the fault.
//!
//! The kernels are written once over [`Wide`], eight f64 side by side, and
//! compiled for each [`Width`] a processor may have: AVX-512 holds the eight in
//! one register ([`avx512`]), AVX2 in two ([`avx2`]). Lane by lane the
//! operations are the same IEEE ones, so every width gives the same bits.

use super::{Contacts, LANES, PairSum, PowerParts, Ring};
use crate::Vec2;
use crate::physics::container::{WALLS, WallsAt};
use crate::physics::dissipation::Dissipation;
use crate::physics::law::{ContactLaw, WallContact};
use crate::physics::real::{Real, V2};
use crate::sim::touching::Pair;

mod avx2;
mod avx512;

/// The vector units the kernels run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Width {
    /// AVX-512F: the eight f64 in one register.
    Avx512,
    /// AVX2: the eight f64 in two registers of four.
    Avx2,
}

impl Width {
    /// The widest units this processor has, if it has either.
    pub fn widest() -> Option<Width> {
        [Width::Avx512, Width::Avx2].into_iter().find(|w| w.here())
    }
    /// Whether this processor has these units.
    pub fn here(self) -> bool {
        match self {
            Width::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            Width::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
        }
    }
}

/// Eight f64 side by side in a processor's vector registers, as a [`Real`]
/// whose lane l is f64 l in memory, with the loads and stores the kernels need.
/// A value is made only inside the kernels of its [`Width`], which run where the
/// processor has its units, so its operations run only there.
trait Wide: Real {
    /// Eight f64 from the first eight of `p`.
    ///
    /// # Safety
    /// The processor has the units, and `p` holds eight.
    unsafe fn load(p: &[f64]) -> Self;
    /// The eight lanes into the first eight of `p` (which holds eight).
    fn store(self, p: &mut [f64]);
    /// Eight (x, y) pairs as their x and their y.
    ///
    /// # Safety
    /// As [`Wide::load`], for eight `Vec2`.
    unsafe fn split(p: &[Vec2]) -> V2<Self>;
    /// The inverse of [`Wide::split`], into eight `Vec2`.
    fn join(p: &mut [Vec2], v: V2<Self>);
    /// The fields of eight pair sums: total, normal and shear, x then y, lane l
    /// from sum l.
    ///
    /// # Safety
    /// As [`Wide::load`], for eight `PairSum`.
    unsafe fn sums(s: &[PairSum]) -> [Self; 6];
    /// Six fields of eight as eight rows of a [`PairSum`]: row l holds lane l of
    /// each, then two zeros.
    fn rows(p: [Self; 6]) -> [Self; LANES];
    /// v_i - v_j of the first `live` of eight pairs; the other lanes hold
    /// anything.
    ///
    /// # Safety
    /// As [`Wide::load`], for eight pairs, the first `live` within `v`.
    unsafe fn relative(v: &[Vec2], pairs: &[Pair], live: usize) -> V2<Self>;
    /// Where `mask` holds, lane l as bit l.
    fn bits(mask: Self::Mask) -> u8;
    /// The largest lane, where none is NaN.
    fn max_lane(self) -> f64;
}

/// What a fused step's finish needs besides the particles.
#[derive(Clone, Copy, Debug)]
pub struct Fused {
    /// The units it runs on.
    pub width: Width,
    /// h / m of the second half kick, and of the next step's first.
    pub kick: f64,
    pub next_kick: f64,
    pub dt: f64,
    /// m times the frame's body acceleration.
    pub body: f64,
    /// The walls' velocity and the container's, as this step's ledger books them
    /// and as the next step's does.
    pub ledger: [f64; 2],
    pub booked: [f64; 2],
    pub walls: WallsAt,
    pub fast_beyond: f64,
}

/// A group of eight particles, as slices of eight.
pub struct Group<'a> {
    pub sums: &'a [PairSum],
    pub x: &'a [Vec2],
    pub v: &'a [Vec2],
    pub x_ref: &'a [Vec2],
    pub x_next: &'a mut [Vec2],
    pub v_next: &'a mut [Vec2],
    /// Where they are booked: this step's powers, then the next's.
    pub parts: [&'a mut PowerParts; 2],
}

/// What the lanes did of a group: which particles moved beyond `fast_beyond`
/// (bit l for particle l), and the largest squared displacement among them.
pub struct Finished {
    pub fast: u8,
    pub moved: f64,
}

/// Eight lanes added into `sums`' eight (a ledger part, or a pair sum).
#[inline(always)]
fn add_into<W: Wide>(sums: &mut [f64; LANES], p: W) {
    // SAFETY: a `W` exists, so the processor has its units; eight f64.
    (unsafe { W::load(sums) } + p).store(sums);
}

/// The lanes where `a` is finite: a - a is 0 there and NaN elsewhere.
#[allow(clippy::eq_op)]
#[inline(always)]
fn finite<W: Wide>(a: W) -> u8 {
    W::bits((a - a).lt(W::splat(1.0)))
}

/// The ledger's powers of a particle (`Powers::of`): pair normal, pair shear,
/// wall dissipation, container.
#[inline(always)]
fn powers<W: Wide>(pair: [W; 4], wall: &WallContact<W>, v: V2<W>, at: [f64; 2]) -> [W; 4] {
    let rel = V2::new(v.x - W::splat(0.0), v.y - W::splat(at[0]));
    [
        V2::new(pair[0], pair[1]).dot(v),
        V2::new(pair[2], pair[3]).dot(v),
        wall.dissipation.dot(rel),
        wall.total.y * W::splat(at[1]),
    ]
}

/// Finish the particles of group `g` as a fused step does, and book them into
/// its `parts`. Where anything is at fault (a centre
/// on or past a wall, or anything not finite), nothing is touched and None
/// returned: the scalar path then does the group and finds the fault.
///
/// # Safety
/// The processor has `c.width`'s units, and every slice of `g` holds eight.
pub unsafe fn finish<L: ContactLaw>(law: &L, d: &Dissipation, c: &Fused, g: Group) -> Option<Finished> {
    // SAFETY: as the caller promises.
    unsafe {
        match c.width {
            Width::Avx512 => finish_avx512(law, d, c, g),
            Width::Avx2 => finish_avx2(law, d, c, g),
        }
    }
}

/// [`finish`] in `W`'s lanes, inlined into each width's kernel.
#[inline(always)]
unsafe fn finish_in<W: Wide, L: ContactLaw>(
    law: &L,
    d: &Dissipation,
    c: &Fused,
    g: Group,
) -> Option<Finished> {
    // SAFETY: as `finish`'s caller promises.
    let (x, v, pair, x_ref) = unsafe { (W::split(g.x), W::split(g.v), W::sums(g.sums), W::split(g.x_ref)) };
    let zero = W::splat(0.0);
    let distances = c.walls.distances_of(x);
    // `ForceField::finish` faults where a distance is not > 0.
    if distances.iter().fold(0xff, |m, d| m & W::bits(zero.lt(*d))) != 0xff {
        return None;
    }
    let rel = V2::new(v.x - zero, v.y - W::splat(c.walls.velocity));
    let wall = law.walls(std::array::from_fn(|w| (distances[w], WALLS[w].1)), rel, d);
    // f = pair.total + wall_total + (0, m g_body), as `finish` adds it.
    let f = V2::new(pair[0] + wall.total.x + zero, pair[1] + wall.total.y + W::splat(c.body));
    let split_parts = [pair[2], pair[3], pair[4], pair[5]];
    let now = powers(split_parts, &wall, v, c.ledger);
    let kick = |v: V2<W>, h: f64| V2::new(v.x + W::splat(h) * f.x, v.y + W::splat(h) * f.y);
    let v = kick(kick(v, c.kick), c.next_kick);
    let dt = W::splat(c.dt);
    let x = V2::new(x.x + dt * v.x, x.y + dt * v.y);
    if finite(f.x) & finite(f.y) & finite(x.x) & finite(x.y) != 0xff {
        return None;
    }
    let next = powers(split_parts, &wall, v, c.booked);
    let moved = (x - x_ref).dot(x - x_ref);
    let fast = W::bits(W::splat(c.fast_beyond).lt(moved));
    W::join(g.x_next, x);
    W::join(g.v_next, v);
    let [this, after] = g.parts;
    for (p, q) in [(this, now), (after, next)] {
        add_into(&mut p.pair_normal, q[0]);
        add_into(&mut p.pair_shear, q[1]);
        add_into(&mut p.wall_dissipation, q[2]);
        add_into(&mut p.container, q[3]);
    }
    Some(Finished { fast, moved: moved.max_lane() })
}

/// The force of each touching pair of `g` (as `touching::touching` left them)
/// on its i, by the law's formula in eight lanes, added into the ring as
/// [`Ring::each`] adds it, one vector a sum; the lanes past `len` of a last
/// vector compute from whatever lies there and are not added.
///
/// # Safety
/// The processor has `width`'s units, and every index in the first `len` pairs
/// is within `v` (as `touching` checked them against positions of the same length).
pub(super) unsafe fn contacts<L: ContactLaw>(width: Width, law: &L, d: &Dissipation, a: Adding) {
    // SAFETY: as the caller promises.
    unsafe {
        match width {
            Width::Avx512 => contacts_avx512(law, d, a),
            Width::Avx2 => contacts_avx2(law, d, a),
        }
    }
}

/// What [`contacts`] reads and adds into: the velocities, the touching pairs,
/// the ring of pair sums, the half's own particles, and whether each force is
/// added to its i (see `ForceField::add_contacts`).
pub(super) struct Adding<'a, 'r> {
    pub v: &'a [Vec2],
    pub g: &'a Contacts,
    pub ring: &'a mut Ring<'r>,
    pub own: &'a std::ops::Range<usize>,
    pub to_i: bool,
}

/// [`contacts`] in `W`'s lanes, inlined into each width's kernel.
#[inline(always)]
unsafe fn contacts_in<W: Wide, L: ContactLaw>(law: &L, d: &Dissipation, a: Adding) {
    let Adding { v, g, ring, own, to_i } = a;
    let whole = g.len.next_multiple_of(LANES);
    assert!(g.pairs.len().min(g.dx.len()).min(g.dy.len()).min(g.r2.len()) >= whole);
    let add = |s: &mut PairSum, f: W| add_into(&mut s.0, f);
    // SAFETY: a `W` exists, so the processor has its units.
    let sub = |s: &mut PairSum, f: W| (unsafe { W::load(&s.0) } - f).store(&mut s.0);
    for k in (0..g.len).step_by(LANES) {
        let live = (g.len - k).min(LANES);
        let at = k..k + LANES;
        // SAFETY: eight entries from k of every part (asserted above), the first
        // `live` pairs within v, as the caller promises.
        let (r, r2, dv) = unsafe {
            let load = |part: &[f64]| W::load(part.get_unchecked(at.clone()));
            let dv = W::relative(v, g.pairs.get_unchecked(at.clone()), live);
            (V2::new(load(&g.dx), load(&g.dy)), load(&g.r2), dv)
        };
        let c = law.contact(r, r2, dv, d);
        let rows = W::rows([c.total.x, c.total.y, c.normal.x, c.normal.y, c.shear.x, c.shear.y]);
        for (&pair, row) in g.pairs[k..k + live].iter().zip(rows) {
            ring.add(pair, row, own, to_i, add, sub);
        }
    }
}

/// The kernels compiled for one width's units: `$finish` runs [`finish_in`]
/// and `$contacts` runs [`contacts_in`] in `$wide`'s lanes, each with its
/// callers' safety contract ([`finish`], [`contacts`]).
macro_rules! kernels {
    ($units:literal, $wide:ty, $finish:ident, $contacts:ident) => {
        #[target_feature(enable = $units)]
        unsafe fn $finish<L: ContactLaw>(law: &L, d: &Dissipation, c: &Fused, g: Group) -> Option<Finished> {
            // SAFETY: as `finish`'s caller promises.
            unsafe { finish_in::<$wide, L>(law, d, c, g) }
        }

        #[target_feature(enable = $units)]
        unsafe fn $contacts<L: ContactLaw>(law: &L, d: &Dissipation, a: Adding) {
            // SAFETY: as `contacts`' caller promises.
            unsafe { contacts_in::<$wide, L>(law, d, a) }
        }
    };
}
kernels!("avx512f", avx512::F8, finish_avx512, contacts_avx512);
kernels!("avx2", avx2::F4x2, finish_avx2, contacts_avx2);
