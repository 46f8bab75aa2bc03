//! [`Wide`] in AVX2: four f64 in one register. Eight in two would be fewer
//! loops, but AVX2's sixteen registers do not hold the finish's eight-lane
//! values, which spilled a quarter of its instructions to the stack. AVX2's
//! gathers are slow on some processors, so the velocities of a pair are loaded
//! one particle at a time (as the touching kernel loads positions) and the
//! sums' fields by transposing.

use super::{Pair, PairSum, Vec2, Wide};
use crate::physics::real::{Real, V2};
use crate::sim::force::touching::lanes::differences;
use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Four f64 in an AVX register: made only inside the AVX2 kernels, which run
/// where the processor has AVX2, so its operations run only there.
#[derive(Clone, Copy)]
pub struct F4(__m256d);

macro_rules! f4_op {
    ($trait:ident, $method:ident, $intrinsic:ident) => {
        impl $trait for F4 {
            type Output = F4;
            #[inline(always)]
            fn $method(self, o: F4) -> F4 {
                // SAFETY: an F4 exists only where the processor has AVX2.
                F4(unsafe { $intrinsic(self.0, o.0) })
            }
        }
    };
}
f4_op!(Add, add, _mm256_add_pd);
f4_op!(Sub, sub, _mm256_sub_pd);
f4_op!(Mul, mul, _mm256_mul_pd);
f4_op!(Div, div, _mm256_div_pd);

impl Mul<f64> for F4 {
    type Output = F4;
    #[inline(always)]
    fn mul(self, o: f64) -> F4 {
        self * F4::splat(o)
    }
}

impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        // SAFETY: as above. The sign bit flipped, as `-x` flips it (zero too).
        F4(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
    }
}

impl Real for F4 {
    /// All ones in a lane where the comparison held.
    type Mask = __m256d;
    #[inline(always)]
    fn splat(a: f64) -> F4 {
        // SAFETY: as above.
        F4(unsafe { _mm256_set1_pd(a) })
    }
    #[inline(always)]
    fn sqrt(self) -> F4 {
        // SAFETY: as above.
        F4(unsafe { _mm256_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn lt(self, o: F4) -> __m256d {
        // SAFETY: as above. Ordered and quiet, false at a NaN as `<` is.
        unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn select(mask: __m256d, a: F4, b: F4) -> F4 {
        // SAFETY: as above. The blend takes its second operand where the mask is set.
        F4(unsafe { _mm256_blendv_pd(b.0, a.0, mask) })
    }
    #[inline(always)]
    fn any(mask: __m256d) -> bool {
        F4::bits(mask) != 0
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
fn unzip(p: [__m256d; 2]) -> V2<F4> {
    // (x0 y0 x2 y2) and (x1 y1 x3 y3).
    let (a, b) = (_mm256_permute2f128_pd::<0x20>(p[0], p[1]), _mm256_permute2f128_pd::<0x31>(p[0], p[1]));
    V2::new(F4(_mm256_unpacklo_pd(a, b)), F4(_mm256_unpackhi_pd(a, b)))
}

/// [`Wide::split`].
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn split(p: &[Vec2]) -> V2<F4> {
    let base = p.as_ptr().cast::<f64>();
    // SAFETY: as the caller promises: four Vec2 are eight f64.
    unsafe { unzip([_mm256_loadu_pd(base), _mm256_loadu_pd(base.add(4))]) }
}

/// [`Wide::join`], into four `Vec2`.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn join(p: &mut [Vec2], v: V2<F4>) {
    let base = p.as_mut_ptr().cast::<f64>();
    // (x0 y0 x2 y2) and (x1 y1 x3 y3).
    let (a, b) = (_mm256_unpacklo_pd(v.x.0, v.y.0), _mm256_unpackhi_pd(v.x.0, v.y.0));
    // SAFETY: as the caller promises: four Vec2 are eight f64.
    unsafe {
        _mm256_storeu_pd(base, _mm256_permute2f128_pd::<0x20>(a, b));
        _mm256_storeu_pd(base.add(4), _mm256_permute2f128_pd::<0x31>(a, b));
    }
}

/// [`Wide::sums`]: the sums' first four f64 (total, normal) transposed, and
/// their last four (shear, two zeros).
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn sums(s: &[PairSum]) -> [F4; 6] {
    let p = s.as_ptr().cast::<f64>();
    // SAFETY: as the caller promises: four PairSum of eight f64 from p.
    let (first, last) = unsafe {
        let rows = |at: usize| [0, 8, 16, 24].map(|r| _mm256_loadu_pd(p.add(r + at)));
        (transpose(rows(0)), transpose(rows(4)))
    };
    [first[0], first[1], first[2], first[3], last[0], last[1]].map(F4)
}

/// [`Wide::rows`].
#[target_feature(enable = "avx2")]
#[inline]
fn rows(p: [F4; 6]) -> [[__m256d; 2]; 4] {
    let zero = _mm256_setzero_pd();
    let first = transpose([p[0].0, p[1].0, p[2].0, p[3].0]);
    let last = transpose([p[4].0, p[5].0, zero, zero]);
    [[first[0], last[0]], [first[1], last[1]], [first[2], last[2]], [first[3], last[3]]]
}

/// A row added to a pair sum's eight f64, or taken from them where `SUB`.
#[target_feature(enable = "avx2")]
#[inline]
fn combine<const SUB: bool>(s: &mut PairSum, r: [__m256d; 2]) {
    let p = s.0.as_mut_ptr();
    // SAFETY: a pair sum is eight f64.
    unsafe {
        for (h, r) in r.into_iter().enumerate() {
            let (a, at) = (_mm256_loadu_pd(p.add(4 * h)), p.add(4 * h));
            _mm256_storeu_pd(at, if SUB { _mm256_sub_pd(a, r) } else { _mm256_add_pd(a, r) });
        }
    }
}

/// [`Wide::relative`], by the touching kernel's [`differences`].
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn relative(v: &[Vec2], pairs: &[Pair], live: usize) -> V2<F4> {
    // Particle 0's velocity stands in for the lanes past `live`.
    // SAFETY: as the caller promises: four pairs, the first `live` within v.
    let side = |s: usize| {
        std::array::from_fn(|l| unsafe { pairs.get_unchecked(l) }[s] as usize * usize::from(l < live))
    };
    // SAFETY: as above.
    let (dx, dy) = unsafe { differences(v, side(0), side(1)) };
    V2::new(F4(dx), F4(dy))
}

impl Wide for F4 {
    const N: usize = 4;
    type Row = [__m256d; 2];
    type Rows = [[__m256d; 2]; 4];
    #[inline(always)]
    unsafe fn load(p: &[f64]) -> F4 {
        // SAFETY: as the caller promises.
        F4(unsafe { _mm256_loadu_pd(p.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, p: &mut [f64]) {
        assert!(p.len() >= F4::N);
        // SAFETY: an F4 exists only where the processor has AVX2; four f64.
        unsafe { _mm256_storeu_pd(p.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    unsafe fn split(p: &[Vec2]) -> V2<F4> {
        // SAFETY: as the caller promises.
        unsafe { split(p) }
    }
    #[inline(always)]
    fn join(p: &mut [Vec2], v: V2<F4>) {
        assert!(p.len() >= F4::N);
        // SAFETY: as above; four Vec2.
        unsafe { join(p, v) }
    }
    #[inline(always)]
    unsafe fn sums(s: &[PairSum]) -> [F4; 6] {
        // SAFETY: as the caller promises.
        unsafe { sums(s) }
    }
    #[inline(always)]
    fn rows(p: [F4; 6]) -> [[__m256d; 2]; 4] {
        // SAFETY: as above.
        unsafe { rows(p) }
    }
    #[inline(always)]
    fn add_row(s: &mut PairSum, r: [__m256d; 2]) {
        // SAFETY: as above.
        unsafe { combine::<false>(s, r) }
    }
    #[inline(always)]
    fn sub_row(s: &mut PairSum, r: [__m256d; 2]) {
        // SAFETY: as above.
        unsafe { combine::<true>(s, r) }
    }
    #[inline(always)]
    unsafe fn relative(v: &[Vec2], pairs: &[Pair], live: usize) -> V2<F4> {
        // SAFETY: as the caller promises.
        unsafe { relative(v, pairs, live) }
    }
    #[inline(always)]
    fn bits(mask: __m256d) -> u8 {
        // SAFETY: as above.
        unsafe { _mm256_movemask_pd(mask) as u8 }
    }
    #[inline(always)]
    fn max_lane(self) -> f64 {
        // SAFETY: as above.
        unsafe {
            let m = _mm_max_pd(_mm256_castpd256_pd128(self.0), _mm256_extractf128_pd::<1>(self.0));
            _mm_cvtsd_f64(_mm_max_sd(m, _mm_unpackhi_pd(m, m)))
        }
    }
}
