//! [`Wide`] in AVX2: the eight f64 in two registers of four, lanes 0-3 and 4-7.
//! AVX2's gathers are slow on some processors, so the velocities of a pair are
//! loaded one particle at a time and the sums' fields by transposing.

use super::{LANES, Pair, PairSum, Vec2, Wide};
use crate::physics::real::{Real, V2};
use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Eight f64 in two AVX registers: made only inside the AVX2 kernels, which run
/// where the processor has AVX2, so its operations run only there.
#[derive(Clone, Copy)]
pub struct F4x2([__m256d; 2]);

macro_rules! f4x2_op {
    ($trait:ident, $method:ident, $intrinsic:ident) => {
        impl $trait for F4x2 {
            type Output = F4x2;
            #[inline(always)]
            fn $method(self, o: F4x2) -> F4x2 {
                // SAFETY: an F4x2 exists only where the processor has AVX2. No
                // closure: one would not take the intrinsic inline.
                unsafe { F4x2([$intrinsic(self.0[0], o.0[0]), $intrinsic(self.0[1], o.0[1])]) }
            }
        }
    };
}
f4x2_op!(Add, add, _mm256_add_pd);
f4x2_op!(Sub, sub, _mm256_sub_pd);
f4x2_op!(Mul, mul, _mm256_mul_pd);
f4x2_op!(Div, div, _mm256_div_pd);

impl Mul<f64> for F4x2 {
    type Output = F4x2;
    #[inline(always)]
    fn mul(self, o: f64) -> F4x2 {
        self * F4x2::splat(o)
    }
}

impl Neg for F4x2 {
    type Output = F4x2;
    #[inline(always)]
    fn neg(self) -> F4x2 {
        // SAFETY: as above. The sign bit flipped, as `-x` flips it (zero too).
        unsafe {
            let sign = _mm256_set1_pd(-0.0);
            F4x2([_mm256_xor_pd(self.0[0], sign), _mm256_xor_pd(self.0[1], sign)])
        }
    }
}

impl Real for F4x2 {
    /// All ones in a lane where the comparison held.
    type Mask = [__m256d; 2];
    #[inline(always)]
    fn splat(a: f64) -> F4x2 {
        // SAFETY: as above.
        F4x2([unsafe { _mm256_set1_pd(a) }; 2])
    }
    #[inline(always)]
    fn sqrt(self) -> F4x2 {
        // SAFETY: as above.
        unsafe { F4x2([_mm256_sqrt_pd(self.0[0]), _mm256_sqrt_pd(self.0[1])]) }
    }
    #[inline(always)]
    fn lt(self, o: F4x2) -> [__m256d; 2] {
        // SAFETY: as above. Ordered and quiet, false at a NaN as `<` is.
        unsafe {
            [_mm256_cmp_pd::<_CMP_LT_OQ>(self.0[0], o.0[0]), _mm256_cmp_pd::<_CMP_LT_OQ>(self.0[1], o.0[1])]
        }
    }
    #[inline(always)]
    fn select(mask: [__m256d; 2], a: F4x2, b: F4x2) -> F4x2 {
        // SAFETY: as above. The blend takes its second operand where the mask is set.
        unsafe {
            F4x2([_mm256_blendv_pd(b.0[0], a.0[0], mask[0]), _mm256_blendv_pd(b.0[1], a.0[1], mask[1])])
        }
    }
    #[inline(always)]
    fn any(mask: [__m256d; 2]) -> bool {
        F4x2::bits(mask) != 0
    }
}

// The work of the loads, stores and shuffles below is in functions compiled for
// AVX2 (and inlined into the AVX2 kernels), since a closure or function compiled
// without it would not take an intrinsic inline.

/// Four vectors of four as their transpose: lane l of result r is lane r of `m[l]`.
#[target_feature(enable = "avx2")]
#[inline]
fn transpose(m: [__m256d; 4]) -> [__m256d; 4] {
    // m0 m1 lanes 0, 2 interleaved; 1, 3; the same of m2 m3.
    let (a, b) = (_mm256_unpacklo_pd(m[0], m[1]), _mm256_unpackhi_pd(m[0], m[1]));
    let (c, d) = (_mm256_unpacklo_pd(m[2], m[3]), _mm256_unpackhi_pd(m[2], m[3]));
    [
        _mm256_permute2f128_pd::<0x20>(a, c),
        _mm256_permute2f128_pd::<0x20>(b, d),
        _mm256_permute2f128_pd::<0x31>(a, c),
        _mm256_permute2f128_pd::<0x31>(b, d),
    ]
}

/// Four (x, y) pairs, in two registers, as their x and their y.
#[target_feature(enable = "avx2")]
#[inline]
fn unzip(p: [__m256d; 2]) -> (__m256d, __m256d) {
    // (x0 y0 x2 y2) and (x1 y1 x3 y3).
    let (a, b) = (_mm256_permute2f128_pd::<0x20>(p[0], p[1]), _mm256_permute2f128_pd::<0x31>(p[0], p[1]));
    (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b))
}

/// Lanes 0-3 and 4-7 of x and of y, as eight of each.
#[inline(always)]
fn halves(lo: (__m256d, __m256d), hi: (__m256d, __m256d)) -> V2<F4x2> {
    V2::new(F4x2([lo.0, hi.0]), F4x2([lo.1, hi.1]))
}

/// [`Wide::split`].
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn split(p: &[Vec2]) -> V2<F4x2> {
    let base = p.as_ptr().cast::<f64>();
    // SAFETY: as the caller promises: eight Vec2 are sixteen f64.
    let half =
        |h: usize| unsafe { unzip([_mm256_loadu_pd(base.add(8 * h)), _mm256_loadu_pd(base.add(8 * h + 4))]) };
    halves(half(0), half(1))
}

/// [`Wide::join`], into eight `Vec2`.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn join(p: &mut [Vec2], v: V2<F4x2>) {
    let base = p.as_mut_ptr().cast::<f64>();
    for h in 0..2 {
        let (x, y) = (v.x.0[h], v.y.0[h]);
        // (x0 y0 x2 y2) and (x1 y1 x3 y3).
        let (a, b) = (_mm256_unpacklo_pd(x, y), _mm256_unpackhi_pd(x, y));
        // SAFETY: as the caller promises: eight Vec2 are sixteen f64.
        unsafe {
            _mm256_storeu_pd(base.add(8 * h), _mm256_permute2f128_pd::<0x20>(a, b));
            _mm256_storeu_pd(base.add(8 * h + 4), _mm256_permute2f128_pd::<0x31>(a, b));
        }
    }
}

/// [`Wide::sums`]: per half, the sums' first four f64 (total, normal)
/// transposed, and their last four (shear, two zeros).
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn sums(s: &[PairSum]) -> [F4x2; 6] {
    // SAFETY: as the caller promises: eight PairSum of eight f64.
    let [lo, hi] = unsafe { [sums_of_four(s.as_ptr().cast()), sums_of_four(s.as_ptr().add(4).cast())] };
    [
        F4x2([lo[0], hi[0]]),
        F4x2([lo[1], hi[1]]),
        F4x2([lo[2], hi[2]]),
        F4x2([lo[3], hi[3]]),
        F4x2([lo[4], hi[4]]),
        F4x2([lo[5], hi[5]]),
    ]
}

/// The six fields of the four pair sums from `p`, in one register each (no
/// closure: one was not taken inline).
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn sums_of_four(p: *const f64) -> [__m256d; 6] {
    // SAFETY: as the caller promises: four PairSum of eight f64 from p.
    let (first, last) = unsafe {
        (
            transpose([
                _mm256_loadu_pd(p),
                _mm256_loadu_pd(p.add(8)),
                _mm256_loadu_pd(p.add(16)),
                _mm256_loadu_pd(p.add(24)),
            ]),
            transpose([
                _mm256_loadu_pd(p.add(4)),
                _mm256_loadu_pd(p.add(12)),
                _mm256_loadu_pd(p.add(20)),
                _mm256_loadu_pd(p.add(28)),
            ]),
        )
    };
    [first[0], first[1], first[2], first[3], last[0], last[1]]
}

/// [`Wide::rows`].
#[target_feature(enable = "avx2")]
#[inline]
fn rows(p: [F4x2; 6]) -> [F4x2; LANES] {
    let zero = _mm256_setzero_pd();
    let half = |h: usize| {
        let first = transpose([p[0].0[h], p[1].0[h], p[2].0[h], p[3].0[h]]);
        let last = transpose([p[4].0[h], p[5].0[h], zero, zero]);
        (first, last)
    };
    let (lo, hi) = (half(0), half(1));
    [
        F4x2([lo.0[0], lo.1[0]]),
        F4x2([lo.0[1], lo.1[1]]),
        F4x2([lo.0[2], lo.1[2]]),
        F4x2([lo.0[3], lo.1[3]]),
        F4x2([hi.0[0], hi.1[0]]),
        F4x2([hi.0[1], hi.1[1]]),
        F4x2([hi.0[2], hi.1[2]]),
        F4x2([hi.0[3], hi.1[3]]),
    ]
}

/// [`Wide::relative`]: each pair's two velocities loaded as they lie, four (x,
/// y) pairs subtracted at a time, then split.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn relative(v: &[Vec2], pairs: &[Pair], live: usize) -> V2<F4x2> {
    // Particle 0's velocity stands in for the lanes past `live`.
    let at = |l: usize, side: usize| {
        // SAFETY: as the caller promises: eight pairs, the first `live` within v.
        unsafe {
            let p = pairs.get_unchecked(l)[side] as usize * usize::from(l < live);
            _mm_loadu_pd(v.as_ptr().add(p).cast())
        }
    };
    let two = |l: usize, side: usize| _mm256_set_m128d(at(l + 1, side), at(l, side));
    let four = |l: usize| _mm256_sub_pd(two(l, 0), two(l, 1));
    halves(unzip([four(0), four(2)]), unzip([four(4), four(6)]))
}

impl Wide for F4x2 {
    #[inline(always)]
    unsafe fn load(p: &[f64]) -> F4x2 {
        // SAFETY: as the caller promises.
        unsafe { F4x2([_mm256_loadu_pd(p.as_ptr()), _mm256_loadu_pd(p.as_ptr().add(4))]) }
    }
    #[inline(always)]
    fn store(self, p: &mut [f64]) {
        assert!(p.len() >= LANES);
        // SAFETY: an F4x2 exists only where the processor has AVX2; eight f64.
        unsafe {
            _mm256_storeu_pd(p.as_mut_ptr(), self.0[0]);
            _mm256_storeu_pd(p.as_mut_ptr().add(4), self.0[1]);
        }
    }
    #[inline(always)]
    unsafe fn split(p: &[Vec2]) -> V2<F4x2> {
        // SAFETY: as the caller promises.
        unsafe { split(p) }
    }
    #[inline(always)]
    fn join(p: &mut [Vec2], v: V2<F4x2>) {
        assert!(p.len() >= LANES);
        // SAFETY: as above; eight Vec2.
        unsafe { join(p, v) }
    }
    #[inline(always)]
    unsafe fn sums(s: &[PairSum]) -> [F4x2; 6] {
        // SAFETY: as the caller promises.
        unsafe { sums(s) }
    }
    #[inline(always)]
    fn rows(p: [F4x2; 6]) -> [F4x2; LANES] {
        // SAFETY: as above.
        unsafe { rows(p) }
    }
    #[inline(always)]
    unsafe fn relative(v: &[Vec2], pairs: &[Pair], live: usize) -> V2<F4x2> {
        // SAFETY: as the caller promises.
        unsafe { relative(v, pairs, live) }
    }
    #[inline(always)]
    fn bits(mask: [__m256d; 2]) -> u8 {
        // SAFETY: as above.
        unsafe { (_mm256_movemask_pd(mask[0]) | _mm256_movemask_pd(mask[1]) << 4) as u8 }
    }
    #[inline(always)]
    fn max_lane(self) -> f64 {
        // SAFETY: as above.
        unsafe {
            let m = _mm256_max_pd(self.0[0], self.0[1]);
            let m = _mm_max_pd(_mm256_castpd256_pd128(m), _mm256_extractf128_pd::<1>(m));
            _mm_cvtsd_f64(_mm_max_sd(m, _mm_unpackhi_pd(m, m)))
        }
    }
}
