//! [`Wide`] in AVX-512: the eight f64 in one register.

use super::{LANES, Pair, PairSum, Vec2, Wide};
use crate::physics::real::{Real, V2};
use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Eight f64 in AVX-512 lanes: made only inside the AVX-512 kernels, which run
/// where the processor has AVX-512F, so its operations run only there.
#[derive(Clone, Copy)]
pub struct F8(__m512d);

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

// The work of the loads, stores and shuffles below is in functions compiled for
// AVX-512F (and inlined into its kernels), since a closure or function compiled
// without it would not take an intrinsic inline.

/// [`Wide::split`].
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn split(p: &[Vec2]) -> V2<F8> {
    let base = p.as_ptr().cast::<f64>();
    // SAFETY: as the caller promises: eight Vec2 are sixteen f64.
    let (a, b) = unsafe { (_mm512_loadu_pd(base), _mm512_loadu_pd(base.add(8))) };
    let even = _mm512_set_epi64(14, 12, 10, 8, 6, 4, 2, 0);
    let odd = _mm512_set_epi64(15, 13, 11, 9, 7, 5, 3, 1);
    V2::new(F8(_mm512_permutex2var_pd(a, even, b)), F8(_mm512_permutex2var_pd(a, odd, b)))
}

/// [`Wide::join`], into eight `Vec2`: particle l's x and y are f64 2l and 2l + 1.
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn join(p: &mut [Vec2], v: V2<F8>) {
    let base = p.as_mut_ptr().cast::<f64>();
    let low = _mm512_set_epi64(11, 3, 10, 2, 9, 1, 8, 0);
    let high = _mm512_set_epi64(15, 7, 14, 6, 13, 5, 12, 4);
    // SAFETY: as the caller promises: eight Vec2 are sixteen f64.
    unsafe {
        _mm512_storeu_pd(base, _mm512_permutex2var_pd(v.x.0, low, v.y.0));
        _mm512_storeu_pd(base.add(8), _mm512_permutex2var_pd(v.x.0, high, v.y.0));
    }
}

/// [`Wide::sums`], gathered.
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn sums(s: &[PairSum]) -> [F8; 6] {
    let base = s.as_ptr().cast::<f64>();
    let at = _mm512_set_epi64(56, 48, 40, 32, 24, 16, 8, 0);
    // SAFETY: as the caller promises: eight PairSum, eight f64 each, from `base`.
    std::array::from_fn(|field| F8(unsafe { _mm512_i64gather_pd::<8>(at, base.add(field)) }))
}

/// [`Wide::rows`].
#[target_feature(enable = "avx512f")]
#[inline]
fn rows(p: [F8; 6]) -> [F8; LANES] {
    let zero = _mm512_setzero_pd();
    // Each 128-bit chunk c of lo[f] holds lanes 2c of p[2f] and p[2f + 1]; of
    // hi[f], lanes 2c + 1.
    let lo: [__m512d; 3] = std::array::from_fn(|f| _mm512_unpacklo_pd(p[2 * f].0, p[2 * f + 1].0));
    let hi: [__m512d; 3] = std::array::from_fn(|f| _mm512_unpackhi_pd(p[2 * f].0, p[2 * f + 1].0));
    // Chunks 0, 1 (imm 0x44) or 2, 3 (0xee) of two vectors side by side, then
    // chunk c of each of the three and a zero chunk (0x88 for c even, 0xdd odd).
    let rows = |q: [__m512d; 3], m: usize| {
        let (a, b) = if m < 2 {
            (_mm512_shuffle_f64x2::<0x44>(q[0], q[1]), _mm512_shuffle_f64x2::<0x44>(q[2], zero))
        } else {
            (_mm512_shuffle_f64x2::<0xee>(q[0], q[1]), _mm512_shuffle_f64x2::<0xee>(q[2], zero))
        };
        F8(if m & 1 == 0 { _mm512_shuffle_f64x2::<0x88>(a, b) } else { _mm512_shuffle_f64x2::<0xdd>(a, b) })
    };
    std::array::from_fn(|l| rows(if l & 1 == 0 { lo } else { hi }, l / 2))
}

/// [`Wide::relative`], gathered.
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn relative(v: &[Vec2], pairs: &[Pair], live: usize) -> V2<F8> {
    let base = v.as_ptr().cast::<f64>();
    // The lanes holding pairs; the others gather nothing.
    let live = if live >= LANES { 0xff } else { (1u8 << live) - 1 };
    let zero = _mm512_setzero_pd();
    // SAFETY: as the caller promises: eight pairs.
    let pairs = unsafe { _mm512_loadu_si512(pairs.as_ptr().cast()) };
    // Velocities are (x, y) pairs of f64: particle p's x is f64 2p, its y 2p + 1.
    let i = _mm256_slli_epi32::<1>(_mm512_cvtepi64_epi32(pairs));
    let j = _mm256_slli_epi32::<1>(_mm512_cvtepi64_epi32(_mm512_srli_epi64::<32>(pairs)));
    // SAFETY: gathers from v only at the indices of the first `live`, within v.
    let at =
        |p: __m256i, part: usize| unsafe { _mm512_mask_i32gather_pd::<8>(zero, live, p, base.add(part)) };
    V2::new(F8(_mm512_sub_pd(at(i, 0), at(j, 0))), F8(_mm512_sub_pd(at(i, 1), at(j, 1))))
}

impl Wide for F8 {
    const N: usize = LANES;
    type Row = F8;
    type Rows = [F8; LANES];
    #[inline(always)]
    unsafe fn load(p: &[f64]) -> F8 {
        // SAFETY: as the caller promises.
        F8(unsafe { _mm512_loadu_pd(p.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, p: &mut [f64]) {
        assert!(p.len() >= LANES);
        // SAFETY: an F8 exists only where the processor has AVX-512F; eight f64.
        unsafe { _mm512_storeu_pd(p.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    unsafe fn split(p: &[Vec2]) -> V2<F8> {
        // SAFETY: as the caller promises.
        unsafe { split(p) }
    }
    #[inline(always)]
    fn join(p: &mut [Vec2], v: V2<F8>) {
        assert!(p.len() >= LANES);
        // SAFETY: as above; eight Vec2.
        unsafe { join(p, v) }
    }
    #[inline(always)]
    unsafe fn sums(s: &[PairSum]) -> [F8; 6] {
        // SAFETY: as the caller promises.
        unsafe { sums(s) }
    }
    #[inline(always)]
    fn rows(p: [F8; 6]) -> [F8; LANES] {
        // SAFETY: as above.
        unsafe { rows(p) }
    }
    #[inline(always)]
    fn add_row(s: &mut PairSum, r: F8) {
        super::add_into(&mut s.0, r);
    }
    #[inline(always)]
    fn sub_row(s: &mut PairSum, r: F8) {
        // SAFETY: as above; a pair sum is eight f64.
        (unsafe { F8::load(&s.0) } - r).store(&mut s.0);
    }
    #[inline(always)]
    unsafe fn relative(v: &[Vec2], pairs: &[Pair], live: usize) -> V2<F8> {
        // SAFETY: as the caller promises.
        unsafe { relative(v, pairs, live) }
    }
    #[inline(always)]
    fn bits(mask: __mmask8) -> u8 {
        mask
    }
    #[inline(always)]
    fn max_lane(self) -> f64 {
        // SAFETY: as above.
        unsafe { _mm512_reduce_max_pd(self.0) }
    }
}
