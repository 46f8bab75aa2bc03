//! Which listed pairs touch: the pairs (i, j) of a neighbour list with
//! |x_i - x_j|^2 < range^2, packed in list order. The force pass calls this for
//! every list entry of every step, and most entries do not touch, so it is
//! written twice: plainly, and with AVX-512 lanes (eight entries at a time,
//! their positions gathered, the touching ones compressed into place), chosen at
//! run time. Both compute r^2 as dx dx + dy dy with the same roundings and keep
//! the same pairs in the same order.

use crate::Vec2;

/// One touching pair, i then j.
pub type Pair = [u32; 2];

/// Entries the vector kernel may write past the last touching pair (a full
/// vector of them), so a buffer for `n` entries holds `n + SLACK`.
pub const SLACK: usize = 8;

/// The pairs `(i[k], j[k])` with |x_i - x_j|^2 < `range2` into `out` from its
/// start, in order; returns how many. `out` must hold `i.len() + SLACK` pairs.
///
/// # Panics
/// If `i` and `j` differ in length, `out` is too short, or an index is out of `x`.
#[inline(always)]
pub fn touching(x: &[Vec2], i: &[u32], j: &[u32], range2: f64, out: &mut [Pair]) -> usize {
    assert!(i.len() == j.len() && out.len() >= i.len() + SLACK);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512vl") {
        // SAFETY: the processor has AVX-512F and VL, checked just now.
        return unsafe { lanes::touching(x, i, j, range2, out) };
    }
    plain(x, i.iter().copied().zip(j.iter().copied()), range2, out)
}

/// [`touching`] one pair at a time, for any iterator of pairs; `out` must hold
/// as many as it yields.
#[inline(always)]
pub fn plain(x: &[Vec2], pairs: impl Iterator<Item = (u32, u32)>, range2: f64, out: &mut [Pair]) -> usize {
    let mut len = 0;
    for (i, j) in pairs {
        // Written whether or not it touches (a branch here is a coin toss the
        // predictor loses); a pair that does not is overwritten by the next.
        out[len] = [i, j];
        len += usize::from(r2(x[i as usize], x[j as usize]) < range2);
    }
    len
}

/// |a - b|^2 as both kernels round it.
#[inline(always)]
fn r2(a: Vec2, b: Vec2) -> f64 {
    let (dx, dy) = (a.x - b.x, a.y - b.y);
    dx * dx + dy * dy
}

#[cfg(target_arch = "x86_64")]
mod lanes {
    use super::{Pair, Vec2};
    use std::arch::x86_64::*;

    const LANES: usize = 8;

    /// [`super::touching`] eight entries at a time.
    ///
    /// # Safety
    /// The processor has AVX-512F and VL; the lengths are as `super::touching` asserts.
    #[target_feature(enable = "avx512f,avx512vl")]
    pub unsafe fn touching(x: &[Vec2], i: &[u32], j: &[u32], range2: f64, out: &mut [Pair]) -> usize {
        let n = i.len();
        let full = n - n % LANES;
        // Each index is checked against x before it is gathered: a list is built
        // for the state it is used with, so this never fails, but a gather out of
        // bounds would read anything.
        let bound = _mm256_set1_epi32(i32::try_from(x.len()).expect("at most 2^31 particles"));
        let base = x.as_ptr().cast::<f64>();
        let limit = _mm512_set1_pd(range2);
        let mut len = 0;
        for k in (0..full).step_by(LANES) {
            // SAFETY: k + 8 <= n entries of i and j.
            let (vi, vj) = unsafe {
                (_mm256_loadu_si256(i.as_ptr().add(k).cast()), _mm256_loadu_si256(j.as_ptr().add(k).cast()))
            };
            let inside = _mm256_cmplt_epu32_mask(vi, bound) & _mm256_cmplt_epu32_mask(vj, bound);
            assert!(inside == 0xff, "a listed particle is beyond the state's {}", x.len());
            // Positions are (x, y) pairs of f64: particle p's x is f64 2p, its y 2p + 1.
            let (xi, xj) = (_mm256_slli_epi32::<1>(vi), _mm256_slli_epi32::<1>(vj));
            // SAFETY: every index is below x.len(), checked above.
            let r2 = unsafe {
                let dx =
                    _mm512_sub_pd(_mm512_i32gather_pd::<8>(xi, base), _mm512_i32gather_pd::<8>(xj, base));
                let dy = _mm512_sub_pd(
                    _mm512_i32gather_pd::<8>(xi, base.add(1)),
                    _mm512_i32gather_pd::<8>(xj, base.add(1)),
                );
                _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy))
            };
            let touch = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(r2, limit);
            // (i, j) as one 64-bit lane, i in its low half as in a [u32; 2].
            let pairs = _mm512_or_si512(
                _mm512_cvtepu32_epi64(vi),
                _mm512_slli_epi64::<32>(_mm512_cvtepu32_epi64(vj)),
            );
            // A whole vector is stored, the touching pairs first: len + 8 <= k + 8
            // <= n + SLACK, inside out, and the rest is overwritten or past len.
            assert!(len + LANES <= out.len());
            unsafe {
                _mm512_storeu_si512(
                    out.as_mut_ptr().add(len).cast(),
                    _mm512_maskz_compress_epi64(touch, pairs),
                )
            };
            len += touch.count_ones() as usize;
        }
        let pairs = i[full..].iter().copied().zip(j[full..].iter().copied());
        len + super::plain(x, pairs, range2, &mut out[len..])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lists with touching and missing pairs at random, some r^2 right at the
    /// range (where a different rounding would show), of lengths around the lanes.
    fn cases() -> Vec<(Vec<Vec2>, Vec<u32>, Vec<u32>)> {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 200;
        let x: Vec<Vec2> =
            (0..n).map(|_| Vec2::new(rng.random_range(0.0..6.0), rng.random_range(0.0..6.0))).collect();
        (0..40)
            .map(|len| {
                let len = len * 3 + len % 5;
                let i: Vec<u32> = (0..len).map(|_| rng.random_range(0..n as u32 - 1)).collect();
                let j = i.iter().map(|&i| rng.random_range(i + 1..n as u32)).collect();
                (x.clone(), i, j)
            })
            .collect()
    }

    fn run(kernel: impl Fn(&[Vec2], &[u32], &[u32], f64, &mut [Pair]) -> usize) -> Vec<Vec<Pair>> {
        let mut seen = Vec::new();
        for (x, i, j) in cases() {
            // The range: 1, and exactly the r^2 of one listed pair.
            let edge = i.first().map_or(1.0, |&a| r2(x[a as usize], x[j[0] as usize]));
            for range2 in [1.0, edge] {
                let mut out = vec![[0, 0]; i.len() + SLACK];
                let len = kernel(&x, &i, &j, range2, &mut out);
                seen.push(out[..len].to_vec());
            }
        }
        seen
    }

    #[test]
    fn plain_keeps_exactly_the_pairs_closer_than_the_range_in_order() {
        for ((x, i, j), range2) in cases().into_iter().flat_map(|c| [(c.clone(), 1.0), (c, 4.0)]) {
            let mut out = vec![[0, 0]; i.len() + SLACK];
            let len = plain(&x, i.iter().copied().zip(j.iter().copied()), range2, &mut out);
            let want: Vec<Pair> = i
                .iter()
                .zip(&j)
                .filter(|(a, b)| (x[**a as usize] - x[**b as usize]).norm_squared() < range2)
                .map(|(a, b)| [*a, *b])
                .collect();
            assert_eq!(out[..len], want[..]);
        }
    }

    /// The kernel [`touching`] runs here gives what [`plain`] gives. A processor
    /// without AVX-512F and VL never runs the lanes, and cannot test them: it says so.
    #[test]
    fn the_vector_kernel_gives_the_plain_kernels_pairs() {
        let plain_seen = run(|x, i, j, r, out| plain(x, i.iter().copied().zip(j.iter().copied()), r, out));
        assert!(plain_seen.iter().any(|p| p.len() > 20), "the cases have pairs to keep");
        #[cfg(target_arch = "x86_64")]
        {
            let has = std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl");
            if !has {
                eprintln!("this processor has no AVX-512F and VL: the vector kernel is not tested here");
            }
            if has {
                // SAFETY: checked just now.
                let lanes_seen = run(|x, i, j, r, out| unsafe { lanes::touching(x, i, j, r, out) });
                assert_eq!(lanes_seen, plain_seen);
            }
        }
        assert_eq!(run(touching), plain_seen);
    }

    #[test]
    #[should_panic(expected = "beyond the state")]
    fn an_index_beyond_the_state_is_refused() {
        let x = vec![Vec2::zeros(); 4];
        let mut out = vec![[0, 0]; 16 + SLACK];
        touching(&x, &[0; 16], &[9; 16], 1.0, &mut out);
    }
}
