//! Finishing eight particles at once in AVX-512 lanes, for the common case of a
//! fused step: no wall within range of any of them, so the force is the pair sum
//! and the body force, then the second half kick, the next step's first half
//! kick and drift, and the ledger's powers of both. Every operation is the
//! scalar path's (`ForceField::finish`, `Powers::of`, `Drift::kick_and_drift`) in
//! the same order, so the bits are too; a group where any particle is near a
//! wall or anything is not finite is left to the scalar path.

use super::{LANES, PairSum, PowerParts};
use crate::Vec2;
use std::arch::x86_64::*;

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
    /// The law's range, and the walls: bottom height and right wall at `width`.
    pub range: f64,
    pub bottom: f64,
    pub width: f64,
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

/// What the lanes did of a group (bit l for particle l): which particles they
/// finished (the others are near a wall, left to the scalar path), which of those
/// moved beyond `fast_beyond`, and the largest squared displacement among them.
pub struct Finished {
    pub finished: u8,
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

/// Each mask of eight particles as the mask of their sixteen f64 (x, y pairs).
const PAIRS: [u16; 256] = {
    let mut pairs = [0u16; 256];
    let mut mask = 0;
    while mask < 256 {
        let mut l = 0;
        while l < LANES {
            if mask >> l & 1 == 1 {
                pairs[mask] |= 3 << (2 * l);
            }
            l += 1;
        }
        mask += 1;
    }
    pairs
};

/// The inverse of [`split`], for the particles in `mask` only.
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn join(p: &mut [Vec2], x: __m512d, y: __m512d, mask: __mmask8) {
    let base = p.as_mut_ptr().cast::<f64>();
    let low = _mm512_set_epi64(11, 3, 10, 2, 9, 1, 8, 0);
    let high = _mm512_set_epi64(15, 7, 14, 6, 13, 5, 12, 4);
    // Particle l's x and y are f64 2l and 2l + 1.
    let pairs = PAIRS[mask as usize];
    // SAFETY: eight Vec2 are sixteen f64.
    unsafe {
        _mm512_mask_storeu_pd(base, pairs as u8, _mm512_permutex2var_pd(x, low, y));
        _mm512_mask_storeu_pd(base.add(8), (pairs >> 8) as u8, _mm512_permutex2var_pd(x, high, y));
    }
}

/// The lanes in `mask` added into `parts`' eight.
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn book(parts: &mut [f64; LANES], p: __m512d, mask: __mmask8) {
    // SAFETY: eight f64.
    unsafe {
        let old = _mm512_loadu_pd(parts.as_ptr());
        _mm512_storeu_pd(parts.as_mut_ptr(), _mm512_mask_add_pd(old, mask, old, p));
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

/// The ledger's powers of a particle with no wall in range (`Powers::of` with
/// the walls' parts zero): pair normal, pair shear, wall dissipation, container.
#[target_feature(enable = "avx512f")]
#[inline]
fn powers(pair: [__m512d; 4], vx: __m512d, vy: __m512d, at: [f64; 2]) -> [__m512d; 4] {
    let zero = _mm512_setzero_pd();
    let (rx, ry) = (_mm512_sub_pd(vx, zero), _mm512_sub_pd(vy, _mm512_set1_pd(at[0])));
    [
        dot(pair[0], pair[1], vx, vy),
        dot(pair[2], pair[3], vx, vy),
        dot(zero, zero, rx, ry),
        _mm512_mul_pd(zero, _mm512_set1_pd(at[1])),
    ]
}

/// Finish the particles of group `g` that have no wall in range as a fused
/// step does, and book them into `parts` (this step's, then the next's). Where
/// any of those is not finite, nothing is touched and None returned: the scalar
/// path then does the group and finds the fault.
///
/// # Safety
/// The processor has AVX-512F, and every slice of `g` holds eight.
#[target_feature(enable = "avx512f")]
pub unsafe fn finish(c: &Fused, g: Group, parts: [&mut PowerParts; 2]) -> Option<Finished> {
    let (x, y) = unsafe { split(g.x) };
    let (vx, vy) = unsafe { split(g.v) };
    let range = _mm512_set1_pd(c.range);
    let zero = _mm512_setzero_pd();
    // Where `ForceField::finish` finds every wall beyond the range and no fault:
    // distance > 0 and !(distance < range) for the bottom, left and right walls.
    let clear =
        |d: __m512d| _mm512_cmp_pd_mask::<_CMP_GT_OQ>(d, zero) & _mm512_cmp_pd_mask::<_CMP_NLT_UQ>(d, range);
    let plain = clear(_mm512_sub_pd(y, _mm512_set1_pd(c.bottom)))
        & clear(x)
        & clear(_mm512_sub_pd(_mm512_set1_pd(c.width), x));
    if plain == 0 {
        return Some(Finished { finished: 0, fast: 0, moved: 0.0 });
    }
    // The pair sums: six f64 a particle (total, normal, shear; x then y).
    let base = g.sums.as_ptr().cast::<f64>();
    let at = _mm512_set_epi64(42, 36, 30, 24, 18, 12, 6, 0);
    // SAFETY: eight PairSum (repr(C), six f64 each) from `base`.
    let pair: [__m512d; 6] =
        std::array::from_fn(|field| unsafe { _mm512_i64gather_pd::<8>(at, base.add(field)) });
    // f = pair.total + wall_total (zero) + (0, m g_body), as `finish` adds it.
    let fx = _mm512_add_pd(_mm512_add_pd(pair[0], zero), zero);
    let fy = _mm512_add_pd(_mm512_add_pd(pair[1], zero), _mm512_set1_pd(c.body));
    let split_parts = [pair[2], pair[3], pair[4], pair[5]];
    let now = powers(split_parts, vx, vy, c.ledger);
    let kick = |v: __m512d, f: __m512d, h: f64| _mm512_add_pd(v, _mm512_mul_pd(_mm512_set1_pd(h), f));
    let (vx, vy) = (kick(vx, fx, c.kick), kick(vy, fy, c.kick));
    let (vx, vy) = (kick(vx, fx, c.next_kick), kick(vy, fy, c.next_kick));
    let dt = _mm512_set1_pd(c.dt);
    let (x, y) = (_mm512_add_pd(x, _mm512_mul_pd(dt, vx)), _mm512_add_pd(y, _mm512_mul_pd(dt, vy)));
    if finite(fx) & finite(fy) & finite(x) & finite(y) & plain != plain {
        return None;
    }
    let next = powers(split_parts, vx, vy, c.booked);
    let (rx, ry) = unsafe { split(g.x_ref) };
    let (dx, dy) = (_mm512_sub_pd(x, rx), _mm512_sub_pd(y, ry));
    let moved = dot(dx, dy, dx, dy);
    let fast = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(moved, _mm512_set1_pd(c.fast_beyond)) & plain;
    let [this, after] = parts;
    unsafe {
        join(g.x_next, x, y, plain);
        join(g.v_next, vx, vy, plain);
        for (p, q) in [(this, now), (after, next)] {
            book(&mut p.pair_normal, q[0], plain);
            book(&mut p.pair_shear, q[1], plain);
            book(&mut p.wall_dissipation, q[2], plain);
            book(&mut p.container, q[3], plain);
        }
    }
    let moved = _mm512_mask_reduce_max_pd(plain, moved);
    Some(Finished { finished: plain, fast, moved })
}
