//! The force pass in AVX-512 lanes: each contact's force by the law's own
//! formula, eight contacts at a time, added to the pair sums one vector a sum
//! as they come (see [`contacts`]), and a fused step's finish of eight particles
//! at once ([`finish`]): the walls by the law's own formula, the force, the
//! second half kick, the next step's first half kick and drift, and the
//! ledger's powers of both. Every operation is the scalar path's
//! (`ForceField::finish`, `Powers::of`, `Drift::kick_and_drift`) in the same
//! order, so the bits are too; a group where anything is at fault is left to
//! the scalar path, which finds the fault.

use super::{Contacts, LANES, PairSum, PowerParts, Ring};
use crate::Vec2;
use crate::physics::container::{WALLS, WallsAt};
use crate::physics::dissipation::Dissipation;
use crate::physics::law::{ContactLaw, WallContact};
use crate::physics::real::{Real, V2};
use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// What a fused step's finish needs besides the particles.
#[derive(Clone, Copy, Debug)]
pub struct Fused {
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
}

/// What the lanes did of a group: which particles moved beyond `fast_beyond`
/// (bit l for particle l), and the largest squared displacement among them.
pub struct Finished {
    pub fast: u8,
    pub moved: f64,
}

/// Eight (x, y) pairs as their x and their y.
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn split(p: &[Vec2]) -> (__m512d, __m512d) {
    let base = p.as_ptr().cast::<f64>();
    // SAFETY: eight Vec2 are sixteen f64.
    let (a, b) = unsafe { (_mm512_loadu_pd(base), _mm512_loadu_pd(base.add(8))) };
    let even = _mm512_set_epi64(14, 12, 10, 8, 6, 4, 2, 0);
    let odd = _mm512_set_epi64(15, 13, 11, 9, 7, 5, 3, 1);
    (_mm512_permutex2var_pd(a, even, b), _mm512_permutex2var_pd(a, odd, b))
}

/// The inverse of [`split`].
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn join(p: &mut [Vec2], x: __m512d, y: __m512d) {
    let base = p.as_mut_ptr().cast::<f64>();
    let low = _mm512_set_epi64(11, 3, 10, 2, 9, 1, 8, 0);
    let high = _mm512_set_epi64(15, 7, 14, 6, 13, 5, 12, 4);
    // SAFETY: eight Vec2 are sixteen f64; particle l's x and y are f64 2l and 2l + 1.
    unsafe {
        _mm512_storeu_pd(base, _mm512_permutex2var_pd(x, low, y));
        _mm512_storeu_pd(base.add(8), _mm512_permutex2var_pd(x, high, y));
    }
}

/// Eight lanes added into `parts`' eight.
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn book(parts: &mut [f64; LANES], p: __m512d) {
    // SAFETY: eight f64.
    unsafe {
        let old = _mm512_loadu_pd(parts.as_ptr());
        _mm512_storeu_pd(parts.as_mut_ptr(), _mm512_add_pd(old, p));
    }
}

#[target_feature(enable = "avx512f")]
#[inline]
fn finite(a: __m512d) -> __mmask8 {
    // a - a is 0 for a finite a and NaN otherwise.
    _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(_mm512_sub_pd(a, a), _mm512_setzero_pd())
}

/// x . (vx, vy) as `Vec2::dot` rounds it.
#[target_feature(enable = "avx512f")]
#[inline]
fn dot(ax: __m512d, ay: __m512d, bx: __m512d, by: __m512d) -> __m512d {
    _mm512_add_pd(_mm512_mul_pd(ax, bx), _mm512_mul_pd(ay, by))
}

/// The ledger's powers of a particle (`Powers::of`): pair normal, pair shear,
/// wall dissipation, container.
#[target_feature(enable = "avx512f")]
#[inline]
fn powers(
    pair: [__m512d; 4],
    wall: &WallContact<F8>,
    vx: __m512d,
    vy: __m512d,
    at: [f64; 2],
) -> [__m512d; 4] {
    let (rx, ry) = (_mm512_sub_pd(vx, _mm512_setzero_pd()), _mm512_sub_pd(vy, _mm512_set1_pd(at[0])));
    let (t, d) = (wall.total, wall.dissipation);
    [
        dot(pair[0], pair[1], vx, vy),
        dot(pair[2], pair[3], vx, vy),
        dot(d.x.0, d.y.0, rx, ry),
        _mm512_mul_pd(t.y.0, _mm512_set1_pd(at[1])),
    ]
}

/// Finish the particles of group `g` as a fused step does, and book them into
/// `parts` (this step's, then the next's). Where anything is at fault (a centre
/// on or past a wall, or anything not finite), nothing is touched and None
/// returned: the scalar path then does the group and finds the fault.
///
/// # Safety
/// The processor has AVX-512F, and every slice of `g` holds eight.
#[target_feature(enable = "avx512f")]
pub unsafe fn finish<L: ContactLaw>(
    law: &L,
    d: &Dissipation,
    c: &Fused,
    g: Group,
    parts: [&mut PowerParts; 2],
) -> Option<Finished> {
    let (x, y) = unsafe { split(g.x) };
    let (vx, vy) = unsafe { split(g.v) };
    let zero = _mm512_setzero_pd();
    let distances = c.walls.distances_of(V2::new(F8(x), F8(y)));
    // `ForceField::finish` faults where a distance is not > 0.
    if distances.iter().fold(0xff, |m, d| m & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(d.0, zero)) != 0xff {
        return None;
    }
    let rel = V2::new(F8(_mm512_sub_pd(vx, zero)), F8(_mm512_sub_pd(vy, _mm512_set1_pd(c.walls.velocity))));
    let wall = law.walls(std::array::from_fn(|w| (distances[w], WALLS[w].1)), rel, d);
    // The pair sums: eight f64 a particle (total, normal, shear; x then y; two zeros).
    let base = g.sums.as_ptr().cast::<f64>();
    let at = _mm512_set_epi64(56, 48, 40, 32, 24, 16, 8, 0);
    // SAFETY: eight PairSum (eight f64 each) from `base`.
    let pair: [__m512d; 6] =
        std::array::from_fn(|field| unsafe { _mm512_i64gather_pd::<8>(at, base.add(field)) });
    // f = pair.total + wall_total + (0, m g_body), as `finish` adds it.
    let fx = _mm512_add_pd(_mm512_add_pd(pair[0], wall.total.x.0), zero);
    let fy = _mm512_add_pd(_mm512_add_pd(pair[1], wall.total.y.0), _mm512_set1_pd(c.body));
    let split_parts = [pair[2], pair[3], pair[4], pair[5]];
    let now = powers(split_parts, &wall, vx, vy, c.ledger);
    let kick = |v: __m512d, f: __m512d, h: f64| _mm512_add_pd(v, _mm512_mul_pd(_mm512_set1_pd(h), f));
    let (vx, vy) = (kick(vx, fx, c.kick), kick(vy, fy, c.kick));
    let (vx, vy) = (kick(vx, fx, c.next_kick), kick(vy, fy, c.next_kick));
    let dt = _mm512_set1_pd(c.dt);
    let (x, y) = (_mm512_add_pd(x, _mm512_mul_pd(dt, vx)), _mm512_add_pd(y, _mm512_mul_pd(dt, vy)));
    if finite(fx) & finite(fy) & finite(x) & finite(y) != 0xff {
        return None;
    }
    let next = powers(split_parts, &wall, vx, vy, c.booked);
    let (rx, ry) = unsafe { split(g.x_ref) };
    let (dx, dy) = (_mm512_sub_pd(x, rx), _mm512_sub_pd(y, ry));
    let moved = dot(dx, dy, dx, dy);
    let fast = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(moved, _mm512_set1_pd(c.fast_beyond));
    let [this, after] = parts;
    unsafe {
        join(g.x_next, x, y);
        join(g.v_next, vx, vy);
        for (p, q) in [(this, now), (after, next)] {
            book(&mut p.pair_normal, q[0]);
            book(&mut p.pair_shear, q[1]);
            book(&mut p.wall_dissipation, q[2]);
            book(&mut p.container, q[3]);
        }
    }
    Some(Finished { fast, moved: _mm512_reduce_max_pd(moved) })
}

/// Eight f64 in AVX-512 lanes, as a [`Real`]: made only inside this module's
/// kernels, which run where the processor has AVX-512F, so its operations run
/// only there.
#[derive(Clone, Copy)]
struct F8(__m512d);

macro_rules! f8_op {
    ($trait:ident, $method:ident, $intrinsic:ident) => {
        impl $trait for F8 {
            type Output = F8;
            #[inline(always)]
            fn $method(self, o: F8) -> F8 {
                // SAFETY: an F8 exists only where the processor has AVX-512F.
                F8(unsafe { $intrinsic(self.0, o.0) })
            }
        }
    };
}
f8_op!(Add, add, _mm512_add_pd);
f8_op!(Sub, sub, _mm512_sub_pd);
f8_op!(Mul, mul, _mm512_mul_pd);
f8_op!(Div, div, _mm512_div_pd);

impl Mul<f64> for F8 {
    type Output = F8;
    #[inline(always)]
    fn mul(self, o: f64) -> F8 {
        self * F8::splat(o)
    }
}

impl Neg for F8 {
    type Output = F8;
    #[inline(always)]
    fn neg(self) -> F8 {
        // SAFETY: as above. The sign bit flipped, as `-x` flips it (zero too).
        F8(unsafe {
            _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(self.0), _mm512_set1_epi64(i64::MIN)))
        })
    }
}

impl Real for F8 {
    type Mask = __mmask8;
    #[inline(always)]
    fn splat(a: f64) -> F8 {
        // SAFETY: as above.
        F8(unsafe { _mm512_set1_pd(a) })
    }
    #[inline(always)]
    fn sqrt(self) -> F8 {
        // SAFETY: as above.
        F8(unsafe { _mm512_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn lt(self, o: F8) -> __mmask8 {
        // SAFETY: as above. Ordered and quiet, false at a NaN as `<` is.
        unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn select(mask: __mmask8, a: F8, b: F8) -> F8 {
        // SAFETY: as above. The blend takes its second operand where the mask is set.
        F8(unsafe { _mm512_mask_blend_pd(mask, b.0, a.0) })
    }
    #[inline(always)]
    fn any(mask: __mmask8) -> bool {
        mask != 0
    }
}

/// The force of each touching pair of `g` (as `touching::touching` left them)
/// on its i, by the law's formula in eight lanes, added into the ring as
/// [`Ring::each`] adds it, one vector a sum; the lanes past `len` of a last
/// vector compute from whatever lies there and are not added.
///
/// # Safety
/// The processor has AVX-512F, and every index in the first `len` pairs is
/// within `v` (as `touching` checked them against positions of the same length).
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn contacts<L: ContactLaw>(
    law: &L,
    d: &Dissipation,
    v: &[Vec2],
    g: &Contacts,
    ring: &mut Ring,
    own: &std::ops::Range<usize>,
    to_i: bool,
) {
    let whole = g.len.next_multiple_of(LANES);
    assert!(g.pairs.len().min(g.dx.len()).min(g.dy.len()).min(g.r2.len()) >= whole);
    let with = |op: fn(__m512d, __m512d) -> __m512d| {
        move |s: &mut PairSum, f: __m512d| {
            // SAFETY: a PairSum is eight f64, 64-byte aligned.
            unsafe { _mm512_store_pd(s.0.as_mut_ptr(), op(_mm512_load_pd(s.0.as_ptr()), f)) }
        }
    };
    let base = v.as_ptr().cast::<f64>();
    let zero = _mm512_setzero_pd();
    for k in (0..g.len).step_by(LANES) {
        // The lanes holding pairs; the others gather nothing.
        let live = if g.len - k >= LANES { 0xff } else { (1u8 << (g.len - k)) - 1 };
        // SAFETY: eight entries from k of every part, and gathers from v only at
        // the indices of the first `len` pairs.
        let (r, r2, dv) = unsafe {
            let pairs = _mm512_loadu_si512(g.pairs.as_ptr().add(k).cast());
            // Velocities are (x, y) pairs of f64: particle p's x is f64 2p, its y 2p + 1.
            let i = _mm256_slli_epi32::<1>(_mm512_cvtepi64_epi32(pairs));
            let j = _mm256_slli_epi32::<1>(_mm512_cvtepi64_epi32(_mm512_srli_epi64::<32>(pairs)));
            let at = |p: __m256i, part: usize| _mm512_mask_i32gather_pd::<8>(zero, live, p, base.add(part));
            let dv = V2::new(F8(_mm512_sub_pd(at(i, 0), at(j, 0))), F8(_mm512_sub_pd(at(i, 1), at(j, 1))));
            let load = |part: &[f64]| F8(_mm512_loadu_pd(part.as_ptr().add(k)));
            (V2::new(load(&g.dx), load(&g.dy)), load(&g.r2), dv)
        };
        let c = law.contact(r, r2, dv, d);
        let rows =
            transpose([c.total.x, c.total.y, c.normal.x, c.normal.y, c.shear.x, c.shear.y].map(|p| p.0));
        for (&pair, row) in g.pairs[k..g.len.min(k + LANES)].iter().zip(rows) {
            ring.add(pair, row, own, to_i, with(_mm512_add_pd), with(_mm512_sub_pd));
        }
    }
}

/// Six vectors of eight as eight rows of [`PairSum`]: row l holds lane l of
/// each, then two zeros.
#[target_feature(enable = "avx512f")]
#[inline]
fn transpose(p: [__m512d; 6]) -> [__m512d; LANES] {
    let zero = _mm512_setzero_pd();
    // Each 128-bit chunk c of lo[f] holds lanes 2c of p[2f] and p[2f + 1]; of
    // hi[f], lanes 2c + 1.
    let lo: [__m512d; 3] = std::array::from_fn(|f| _mm512_unpacklo_pd(p[2 * f], p[2 * f + 1]));
    let hi: [__m512d; 3] = std::array::from_fn(|f| _mm512_unpackhi_pd(p[2 * f], p[2 * f + 1]));
    // Chunks 0, 1 (imm 0x44) or 2, 3 (0xee) of two vectors side by side, then
    // chunk c of each of the three and a zero chunk (0x88 for c even, 0xdd odd).
    let rows = |q: [__m512d; 3], m: usize| {
        let (a, b) = if m < 2 {
            (_mm512_shuffle_f64x2::<0x44>(q[0], q[1]), _mm512_shuffle_f64x2::<0x44>(q[2], zero))
        } else {
            (_mm512_shuffle_f64x2::<0xee>(q[0], q[1]), _mm512_shuffle_f64x2::<0xee>(q[2], zero))
        };
        if m & 1 == 0 { _mm512_shuffle_f64x2::<0x88>(a, b) } else { _mm512_shuffle_f64x2::<0xdd>(a, b) }
    };
    std::array::from_fn(|l| rows(if l & 1 == 0 { lo } else { hi }, l / 2))
}
