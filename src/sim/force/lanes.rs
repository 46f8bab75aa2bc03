//! The force pass in vector lanes: each contact's force by the law's own
//! formula, a vector of contacts at a time, added to the pair sums one vector a
//! sum as they come (see [`contacts`]), and a fused step's finish of a group of
//! eight particles ([`finish`]): the walls by the law's own formula, the force,
//! the second half kick, the next step's first half kick and drift, and the
//! ledger's powers of both. Every operation is the scalar path's
//! (`ForceField::finish`, `Powers::of`, `Drift::book`) in the same
//! order, so the bits are too; from a vector where anything is at fault on, a
//! group is left to the scalar path, which finds the fault.
//!
//! The kernels are written once over [`Wide`], f64 side by side, for each
//! [`Width`] a processor may have: AVX-512 holds eight in a register
//! ([`avx512`]), AVX2 four ([`avx2`]). Lane by lane the operations are the
//! same IEEE ones, so every width gives the same bits.
//!
//! They are inlined, as the whole force pass is, into the step loop, which is
//! compiled for each processor's units (`integrator::Stepper::run`). As calls
//! into functions compiled for their units they cost a hooke step ~9 % more: a
//! call a group, each setting up its constants again. Inlined anywhere else (a
//! test's step, say) they give the same bits, their intrinsics called rather
//! than inlined.

use super::touching::Pair;
use super::{Contacts, LANES, PairSum, PowerParts, Ring};
use crate::Vec2;
use crate::physics::container::{WALLS, WallsAt};
use crate::physics::dissipation::Dissipation;
use crate::physics::law::{ContactLaw, WallContact};
use crate::physics::real::{Real, V2};

mod avx2;
mod avx512;

/// The vector units the kernels run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Width {
    /// AVX-512F: eight f64 in a register.
    Avx512,
    /// AVX2: four f64 in a register.
    Avx2,
}

/// Names the lanes every force pass of a process runs (`scalar`, `avx2` or
/// `avx512`), for tests that run a whole run on each path; unset, the widest
/// the processor has. A width the processor lacks is an error, never a fallback.
pub const LANES_VAR: &str = "VIBROBED_LANES";

impl Width {
    /// The widest units this processor has, if it has either.
    pub fn widest() -> Option<Width> {
        [Width::Avx512, Width::Avx2].into_iter().find(|w| w.here())
    }
    /// The lanes this process runs: [`LANES_VAR`]'s, or the widest here; read once.
    ///
    /// # Panics
    /// If [`LANES_VAR`] names no width, or one the processor lacks (the command
    /// line checks it first, with [`Width::from_env`]).
    pub fn chosen() -> Option<Width> {
        static CHOSEN: std::sync::OnceLock<Option<Width>> = std::sync::OnceLock::new();
        *CHOSEN.get_or_init(|| Width::from_env().unwrap_or_else(|e| panic!("{e}")))
    }
    /// What [`LANES_VAR`] asks for, checked against this processor.
    pub fn from_env() -> Result<Option<Width>, String> {
        match std::env::var(LANES_VAR) {
            Err(_) => Ok(Width::widest()),
            Ok(name) => Width::named(&name),
        }
    }
    /// The lanes of a name [`LANES_VAR`] takes, where this processor has them.
    pub fn named(name: &str) -> Result<Option<Width>, String> {
        let width = match name {
            "scalar" => return Ok(None),
            "avx2" => Width::Avx2,
            "avx512" => Width::Avx512,
            other => return Err(format!("{LANES_VAR}={other:?}: expected scalar, avx2 or avx512")),
        };
        if width.here() {
            Ok(Some(width))
        } else {
            Err(format!("{LANES_VAR}={name}: this processor has no {width:?} units"))
        }
    }
    /// Whether this processor has these units, with every feature the steps
    /// around the kernels are compiled for (`Stepper::run` dispatches on this).
    pub fn here(self) -> bool {
        use std::arch::is_x86_feature_detected as has;
        match self {
            Width::Avx512 => {
                has!("avx512f") && has!("avx512vl") && has!("avx512dq") && has!("avx2") && has!("fma")
            }
            Width::Avx2 => has!("avx2") && has!("fma"),
        }
    }
}

/// f64 side by side in a processor's vector registers, [`Wide::N`] of them, as
/// a [`Real`] whose lane l is f64 l in memory, with the loads and stores the
/// kernels need. A value is made only inside the kernels of its [`Width`], which
/// run where the processor has its units, so its operations run only there.
trait Wide: Real {
    /// The lanes: a divisor of [`LANES`].
    const N: usize;
    /// The eight f64 of one [`PairSum`], in registers.
    type Row: Copy;
    /// A row for each lane.
    type Rows: IntoIterator<Item = Self::Row>;
    /// N f64 from the first N of `p`.
    ///
    /// # Safety
    /// The processor has the units, and `p` holds N.
    unsafe fn load(p: &[f64]) -> Self;
    /// The lanes into the first N of `p` (which holds N).
    fn store(self, p: &mut [f64]);
    /// N (x, y) pairs as their x and their y.
    ///
    /// # Safety
    /// As [`Wide::load`], for N `Vec2`.
    unsafe fn split(p: &[Vec2]) -> V2<Self>;
    /// The inverse of [`Wide::split`], into N `Vec2`.
    fn join(p: &mut [Vec2], v: V2<Self>);
    /// The fields of N pair sums: total, normal and shear, x then y, lane l
    /// from sum l.
    ///
    /// # Safety
    /// As [`Wide::load`], for N `PairSum`.
    unsafe fn sums(s: &[PairSum]) -> [Self; 6];
    /// Six fields as N rows of a [`PairSum`]: row l holds lane l of each, then
    /// two zeros.
    fn rows(p: [Self; 6]) -> Self::Rows;
    /// A row added to a pair sum, and taken from one.
    fn add_row(s: &mut PairSum, r: Self::Row);
    fn sub_row(s: &mut PairSum, r: Self::Row);
    /// v_i - v_j of the first `live` of N pairs; the other lanes hold anything.
    ///
    /// # Safety
    /// As [`Wide::load`], for N pairs, the first `live` within `v`.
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

/// What the lanes did of a group: how many particles they finished (the first
/// of them; the rest, from a piece at fault, are left), which of those moved
/// beyond `fast_beyond` (bit l for particle l), and the largest squared
/// displacement among them.
pub struct Finished {
    pub done: usize,
    pub fast: u8,
    pub moved: f64,
}

/// N lanes added into the first N of `sums` (a ledger part's).
#[inline(always)]
fn add_into<W: Wide>(sums: &mut [f64], p: W) {
    assert!(sums.len() >= W::N);
    // SAFETY: a `W` exists, so the processor has its units; N f64.
    (unsafe { W::load(sums) } + p).store(sums);
}

/// Every lane of `W` as a bit.
#[inline(always)]
fn all<W: Wide>() -> u8 {
    u8::MAX >> (LANES - W::N)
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
/// its `parts`, [`Wide::N`] at a time. From a piece where anything is at fault
/// (a centre on or past a wall, or anything not finite) on, nothing is touched:
/// the scalar path then does the rest of the group and finds the fault. Each
/// particle has its own part, so the sums are the same either way.
///
/// # Safety
/// The processor has `c.width`'s units, and every slice of `g` holds eight.
#[inline(always)]
pub unsafe fn finish<L: ContactLaw>(law: &L, d: &Dissipation, c: &Fused, g: Group) -> Finished {
    // SAFETY: as the caller promises.
    unsafe {
        match c.width {
            Width::Avx512 => finish_in::<avx512::F8, L>(law, d, c, g),
            Width::Avx2 => finish_in::<avx2::F4, L>(law, d, c, g),
        }
    }
}

/// [`finish`] in `W`'s lanes: the group [`W::N`](Wide::N) particles at a time,
/// up to the first piece at fault.
#[inline(always)]
unsafe fn finish_in<W: Wide, L: ContactLaw>(law: &L, d: &Dissipation, c: &Fused, g: Group) -> Finished {
    let mut done = Finished { done: 0, fast: 0, moved: 0.0 };
    let [this, after] = g.parts;
    for p in (0..LANES).step_by(W::N) {
        let at = p..p + W::N;
        let (x, v, x_ref) = (&g.x[at.clone()], &g.v[at.clone()], &g.x_ref[at.clone()]);
        let [x_next, v_next] = [&mut g.x_next[at.clone()], &mut g.v_next[at.clone()]];
        // SAFETY: as `finish`'s caller promises, for this piece's N.
        let Some(piece) = (unsafe { piece::<W, L>(law, d, c, &g.sums[at.clone()], [x, v, x_ref]) }) else {
            break;
        };
        W::join(x_next, piece.x);
        W::join(v_next, piece.v);
        for (part, q) in [(&mut *this, piece.now), (&mut *after, piece.next)] {
            add_into(&mut part.pair_normal[at.clone()], q[0]);
            add_into(&mut part.pair_shear[at.clone()], q[1]);
            add_into(&mut part.wall_dissipation[at.clone()], q[2]);
            add_into(&mut part.container[at.clone()], q[3]);
        }
        done =
            Finished { done: at.end, fast: done.fast | piece.fast << p, moved: done.moved.max(piece.moved) };
    }
    done
}

/// What [`piece`] made of its particles: their next state, their powers (this
/// step's and the next's), which moved beyond `fast_beyond`, and the largest
/// squared displacement.
struct Piece<W> {
    x: V2<W>,
    v: V2<W>,
    now: [W; 4],
    next: [W; 4],
    fast: u8,
    moved: f64,
}

/// N particles of a group finished; None at a fault.
///
/// # Safety
/// The processor has `W`'s units, and every slice holds N.
#[inline(always)]
unsafe fn piece<W: Wide, L: ContactLaw>(
    law: &L,
    d: &Dissipation,
    c: &Fused,
    sums: &[PairSum],
    [x, v, x_ref]: [&[Vec2]; 3],
) -> Option<Piece<W>> {
    // SAFETY: as the caller promises.
    let (x, v, pair, x_ref) = unsafe { (W::split(x), W::split(v), W::sums(sums), W::split(x_ref)) };
    let zero = W::splat(0.0);
    let distances = c.walls.distances_of(x);
    // `ForceField::finish` faults where a distance is not > 0.
    if distances.iter().fold(all::<W>(), |m, d| m & W::bits(zero.lt(*d))) != all::<W>() {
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
    if finite(f.x) & finite(f.y) & finite(x.x) & finite(x.y) != all::<W>() {
        return None;
    }
    let next = powers(split_parts, &wall, v, c.booked);
    let moved = (x - x_ref).dot(x - x_ref);
    let fast = W::bits(W::splat(c.fast_beyond).lt(moved));
    Some(Piece { x, v, now, next, fast, moved: moved.max_lane() })
}

/// The force of each touching pair of `g` (as `touching::touching` left them)
/// on its i, by the law's formula in vector lanes, added into the ring as
/// [`Ring::each`] adds it, one vector a sum; the lanes past `len` of a last
/// vector compute from whatever lies there and are not added.
///
/// # Safety
/// The processor has `width`'s units, and every index in the first `len` pairs
/// is within `v` (as `touching` checked them against positions of the same length).
#[inline(always)]
pub(super) unsafe fn contacts<L: ContactLaw>(width: Width, law: &L, d: &Dissipation, a: Adding) {
    // SAFETY: as the caller promises.
    unsafe {
        match width {
            Width::Avx512 => contacts_in::<avx512::F8, L>(law, d, a),
            Width::Avx2 => contacts_in::<avx2::F4, L>(law, d, a),
        }
    }
}

/// What [`contacts`] reads and adds into: the velocities, the touching pairs,
/// the ring of pair sums, the piece's own particles, and whether each force is
/// added to its i (see `ForceField::add_contacts`).
pub(super) struct Adding<'a, 'r> {
    pub v: &'a [Vec2],
    pub g: &'a Contacts,
    pub ring: &'a mut Ring<'r>,
    pub own: &'a std::ops::Range<usize>,
    pub to_i: bool,
}

/// [`contacts`] in `W`'s lanes.
#[inline(always)]
unsafe fn contacts_in<W: Wide, L: ContactLaw>(law: &L, d: &Dissipation, a: Adding) {
    let Adding { v, g, ring, own, to_i } = a;
    let whole = g.len.next_multiple_of(LANES);
    assert!(g.pairs.len().min(g.dx.len()).min(g.dy.len()).min(g.r2.len()) >= whole);
    for k in (0..g.len).step_by(W::N) {
        let live = (g.len - k).min(W::N);
        let at = k..k + W::N;
        // SAFETY: N entries from k of every part (asserted above), the first
        // `live` pairs within v, as the caller promises.
        let (r, r2, dv) = unsafe {
            let load = |part: &[f64]| W::load(part.get_unchecked(at.clone()));
            let dv = W::relative(v, g.pairs.get_unchecked(at.clone()), live);
            (V2::new(load(&g.dx), load(&g.dy)), load(&g.r2), dv)
        };
        let c = law.contact(r, r2, dv, d);
        let rows = W::rows([c.total.x, c.total.y, c.normal.x, c.normal.y, c.shear.x, c.shear.y]);
        for (&pair, row) in g.pairs[k..k + live].iter().zip(rows) {
            ring.add(pair, row, own, to_i, W::add_row, W::sub_row);
        }
    }
}
