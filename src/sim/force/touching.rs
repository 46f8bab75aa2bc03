//! Which listed pairs touch: the pairs (i, j) of a neighbour list with
//! |x_i - x_j|^2 < range^2, packed in list order. The force pass calls this for
//! every list entry of every step, and most entries do not touch, so it is
//! written three times: plainly, with AVX-512 lanes (eight entries at a time,
//! their positions gathered, the touching ones compressed into place) and with
//! AVX2's (four at a time, compressed by a permutation), chosen at run time.
//! All compute r^2 as dx dx + dy dy with the same roundings and keep the same
//! pairs in the same order, each with its separation x_i - x_j and r^2 (which
//! the contact law then takes as they are).

use crate::Vec2;

/// One touching pair, i then j.
pub type Pair = [u32; 2];

/// Entries the vector kernel may write past the last touching pair (a full
/// vector of them), so a buffer for `n` entries holds `n + SLACK`.
pub const SLACK: usize = 8;

/// Where the touching pairs go: pair k, its separation (dx[k], dy[k]) = x_i -
/// x_j and r2[k] = |x_i - x_j|^2.
pub struct Out<'a> {
    pub pairs: &'a mut [Pair],
    pub dx: &'a mut [f64],
    pub dy: &'a mut [f64],
    pub r2: &'a mut [f64],
}

impl Out<'_> {
    /// How many entries every part holds.
    fn len(&self) -> usize {
        self.pairs.len().min(self.dx.len()).min(self.dy.len()).min(self.r2.len())
    }
}

/// The pairs `(i[k], j[k])` with |x_i - x_j|^2 < `range2` into `out` from its
/// start, in order; returns how many. `out` must hold `i.len() + SLACK` of each.
///
/// # Panics
/// If `i` and `j` differ in length, `out` is too short, or an index is out of `x`.
#[inline(always)]
pub fn touching(x: &[Vec2], i: &[u32], j: &[u32], range2: f64, out: Out) -> usize {
    assert!(i.len() == j.len() && out.len() >= i.len() + SLACK);
    // The same lanes as the rest of the force pass (`Width::chosen`).
    #[cfg(target_arch = "x86_64")]
    match super::vector_lanes() {
        // SAFETY: `Width::here` found AVX-512F and VL (and more) for `Avx512`, AVX2 for `Avx2`.
        Some(super::Width::Avx512) => return unsafe { lanes::touching(x, i, j, range2, out) },
        Some(super::Width::Avx2) => return unsafe { lanes::touching_avx2(x, i, j, range2, out) },
        None => {}
    }
    plain(x, i.iter().copied().zip(j.iter().copied()), range2, out)
}

/// [`touching`] one pair at a time, for any iterator of pairs; `out` must hold
/// as many as it yields.
#[inline(always)]
pub fn plain(x: &[Vec2], pairs: impl Iterator<Item = (u32, u32)>, range2: f64, out: Out) -> usize {
    let mut len = 0;
    for (i, j) in pairs {
        let (a, b) = (x[i as usize], x[j as usize]);
        let (dx, dy) = (a.x - b.x, a.y - b.y);
        let r2 = dx * dx + dy * dy;
        // Written whether or not it touches (a branch here is a coin toss the
        // predictor loses); a pair that does not is overwritten by the next.
        (out.pairs[len], out.dx[len], out.dy[len], out.r2[len]) = ([i, j], dx, dy, r2);
        len += usize::from(r2 < range2);
    }
    len
}

#[cfg(target_arch = "x86_64")]
pub(crate) mod lanes {
    use super::{Out, Vec2};
    use std::arch::x86_64::*;

    const LANES: usize = 8;

    /// [`super::touching`] eight entries at a time.
    ///
    /// # Safety
    /// The processor has AVX-512F and VL; the lengths are as `super::touching` asserts.
    #[target_feature(enable = "avx512f,avx512vl")]
    pub unsafe fn touching(x: &[Vec2], i: &[u32], j: &[u32], range2: f64, out: Out) -> usize {
        let n = i.len();
        let full = n - n % LANES;
        // Each index is checked against x before it is gathered: a list is built
        // for the state it is used with, so this never fails, but a gather out of
        // bounds would read anything.
        let bound = _mm256_set1_epi32(i32::try_from(x.len()).expect("at most 2^31 particles"));
        let base = x.as_ptr().cast::<f64>();
        let limit = _mm512_set1_pd(range2);
        let room = out.len();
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
            let (dx, dy) = unsafe {
                (
                    _mm512_sub_pd(_mm512_i32gather_pd::<8>(xi, base), _mm512_i32gather_pd::<8>(xj, base)),
                    _mm512_sub_pd(
                        _mm512_i32gather_pd::<8>(xi, base.add(1)),
                        _mm512_i32gather_pd::<8>(xj, base.add(1)),
                    ),
                )
            };
            let r2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
            let touch = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(r2, limit);
            // (i, j) as one 64-bit lane, i in its low half as in a [u32; 2].
            let pairs = _mm512_or_si512(
                _mm512_cvtepu32_epi64(vi),
                _mm512_slli_epi64::<32>(_mm512_cvtepu32_epi64(vj)),
            );
            // Whole vectors are stored, the touching entries first: len + 8 <= k
            // + 8 <= n + SLACK, inside out, and the rest is overwritten or past len.
            assert!(len + LANES <= room);
            unsafe {
                _mm512_storeu_si512(
                    out.pairs.as_mut_ptr().add(len).cast(),
                    _mm512_maskz_compress_epi64(touch, pairs),
                );
                for (to, a) in [(&mut *out.dx, dx), (&mut *out.dy, dy), (&mut *out.r2, r2)] {
                    _mm512_storeu_pd(to.as_mut_ptr().add(len), _mm512_maskz_compress_pd(touch, a));
                }
            }
            len += touch.count_ones() as usize;
        }
        len + rest(x, &i[full..], &j[full..], range2, out, len)
    }

    /// The entries past the last whole vector, plainly, after the `len` kept.
    #[inline(always)]
    fn rest(x: &[Vec2], i: &[u32], j: &[u32], range2: f64, out: Out, len: usize) -> usize {
        let pairs = i.iter().copied().zip(j.iter().copied());
        let rest = Out {
            pairs: &mut out.pairs[len..],
            dx: &mut out.dx[len..],
            dy: &mut out.dy[len..],
            r2: &mut out.r2[len..],
        };
        super::plain(x, pairs, range2, rest)
    }

    /// p_i - p_j of four pairs, as their x and their y: each `Vec2` loaded as
    /// it lies (AVX2's gathers are slow on some processors), two pairs
    /// subtracted in one register, then split. The touching kernel's positions
    /// and the AVX2 contact lanes' velocities.
    ///
    /// # Safety
    /// The processor has AVX2, and every index is within `p`.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn differences(p: &[Vec2], i: [usize; 4], j: [usize; 4]) -> (__m256d, __m256d) {
        let base = p.as_ptr();
        // SAFETY: as the caller promises.
        let at = |q: usize| unsafe { _mm_loadu_pd(base.add(q).cast()) };
        // p_i - p_j of pairs l and l + 1, as (dx, dy, dx, dy).
        let two = |l: usize| {
            _mm256_sub_pd(_mm256_set_m128d(at(i[l + 1]), at(i[l])), _mm256_set_m128d(at(j[l + 1]), at(j[l])))
        };
        let (d01, d23) = (two(0), two(2));
        // (dx0 dy0 dx2 dy2) and (dx1 dy1 dx3 dy3), then dx and dy.
        let (a, b) = (_mm256_permute2f128_pd::<0x20>(d01, d23), _mm256_permute2f128_pd::<0x31>(d01, d23));
        (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b))
    }

    /// For each mask of four lanes, the 32-bit lanes that put its 64-bit lanes
    /// first, in order: AVX2's compress, by a permutation.
    const COMPRESS: [[i32; 8]; 16] = {
        let mut table = [[0; 8]; 16];
        let mut mask = 0;
        while mask < 16 {
            let (mut to, mut lane) = (0, 0usize);
            while lane < 4 {
                if mask >> lane & 1 == 1 {
                    table[mask][2 * to] = 2 * lane as i32;
                    table[mask][2 * to + 1] = 2 * lane as i32 + 1;
                    to += 1;
                }
                lane += 1;
            }
            mask += 1;
        }
        table
    };

    /// [`super::touching`] four entries at a time in AVX2: the positions loaded
    /// one particle at a time (AVX2's gathers are slow on some processors), the
    /// touching entries compressed into place by a permutation.
    ///
    /// # Safety
    /// The processor has AVX2; the lengths are as `super::touching` asserts.
    #[target_feature(enable = "avx2")]
    pub unsafe fn touching_avx2(x: &[Vec2], i: &[u32], j: &[u32], range2: f64, out: Out) -> usize {
        const FOUR: usize = 4;
        let n = i.len();
        let full = n - n % FOUR;
        // Each index is checked against x before it is loaded, as the AVX-512
        // kernel checks: all four of i and j at most the last particle's.
        let last = _mm_set1_epi32(i32::try_from(x.len()).expect("at most 2^31 particles").wrapping_sub(1));
        let limit = _mm256_set1_pd(range2);
        let room = out.len();
        let mut len = 0;
        for k in (0..full).step_by(FOUR) {
            // SAFETY: k + 4 <= n entries of i and j.
            let (vi, vj) = unsafe {
                (_mm_loadu_si128(i.as_ptr().add(k).cast()), _mm_loadu_si128(j.as_ptr().add(k).cast()))
            };
            let highest = _mm_max_epu32(vi, vj);
            let inside = _mm_movemask_epi8(_mm_cmpeq_epi32(_mm_max_epu32(highest, last), last));
            assert!(!x.is_empty() && inside == 0xffff, "a listed particle is beyond the state's {}", x.len());
            let four = |at: &[u32]| {
                let at = &at[k..k + FOUR];
                std::array::from_fn(|l| at[l] as usize)
            };
            // SAFETY: every index is below x.len(), checked above.
            let (dx, dy) = unsafe { differences(x, four(i), four(j)) };
            let r2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
            let touch = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(r2, limit)) as usize;
            // (i, j) as one 64-bit lane, i in its low half as in a [u32; 2].
            let pairs = _mm256_set_m128i(_mm_unpackhi_epi32(vi, vj), _mm_unpacklo_epi32(vi, vj));
            // SAFETY: the table is 16 rows of eight i32.
            let order = unsafe { _mm256_loadu_si256(COMPRESS[touch].as_ptr().cast()) };
            let packed = |a: __m256i| _mm256_permutevar8x32_epi32(a, order);
            // Whole vectors are stored, the touching entries first: len + 4 <= k
            // + 4 <= n + SLACK, inside out, and the rest is overwritten or past len.
            assert!(len + FOUR <= room);
            unsafe {
                _mm256_storeu_si256(out.pairs.as_mut_ptr().add(len).cast(), packed(pairs));
                for (to, a) in [(&mut *out.dx, dx), (&mut *out.dy, dy), (&mut *out.r2, r2)] {
                    _mm256_storeu_pd(
                        to.as_mut_ptr().add(len),
                        _mm256_castsi256_pd(packed(_mm256_castpd_si256(a))),
                    );
                }
            }
            len += touch.count_ones() as usize;
        }
        len + rest(x, &i[full..], &j[full..], range2, out, len)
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

    /// What a kernel kept: each pair with its dx, dy and r^2.
    type Kept = Vec<(Pair, f64, f64, f64)>;

    /// Room for `n` entries, and what a kernel put in the first `len`.
    struct Buffers {
        pairs: Vec<Pair>,
        dx: Vec<f64>,
        dy: Vec<f64>,
        r2: Vec<f64>,
    }

    impl Buffers {
        fn new(n: usize) -> Buffers {
            let f = vec![0.0; n + SLACK];
            Buffers { pairs: vec![[0, 0]; n + SLACK], dx: f.clone(), dy: f.clone(), r2: f }
        }
        fn out(&mut self) -> Out<'_> {
            Out { pairs: &mut self.pairs, dx: &mut self.dx, dy: &mut self.dy, r2: &mut self.r2 }
        }
        fn kept(&self, len: usize) -> Kept {
            (0..len).map(|k| (self.pairs[k], self.dx[k], self.dy[k], self.r2[k])).collect()
        }
    }

    fn r2(a: Vec2, b: Vec2) -> f64 {
        (a - b).norm_squared()
    }

    fn run(kernel: impl Fn(&[Vec2], &[u32], &[u32], f64, Out) -> usize) -> Vec<Kept> {
        let mut seen = Vec::new();
        for (x, i, j) in cases() {
            // The range: 1, and exactly the r^2 of one listed pair.
            let edge = i.first().map_or(1.0, |&a| r2(x[a as usize], x[j[0] as usize]));
            for range2 in [1.0, edge] {
                let mut out = Buffers::new(i.len());
                let len = kernel(&x, &i, &j, range2, out.out());
                seen.push(out.kept(len));
            }
        }
        seen
    }

    /// The pairs closer than the range, in order, each with x_i - x_j and
    /// |x_i - x_j|^2 as `Vec2` rounds them.
    #[test]
    fn plain_keeps_exactly_the_pairs_closer_than_the_range_in_order() {
        for ((x, i, j), range2) in cases().into_iter().flat_map(|c| [(c.clone(), 1.0), (c, 4.0)]) {
            let mut out = Buffers::new(i.len());
            let len = plain(&x, i.iter().copied().zip(j.iter().copied()), range2, out.out());
            let want: Kept = i
                .iter()
                .zip(&j)
                .map(|(a, b)| ([*a, *b], x[*a as usize] - x[*b as usize]))
                .filter(|(_, r)| r.norm_squared() < range2)
                .map(|(p, r)| (p, r.x, r.y, r.norm_squared()))
                .collect();
            assert_eq!(out.kept(len), want);
        }
    }

    /// Each vector kernel, and the one [`touching`] runs here, gives what
    /// [`plain`] gives. A kernel whose units this processor lacks cannot be
    /// tested here: the test says so.
    #[test]
    fn the_vector_kernel_gives_the_plain_kernels_pairs() {
        let plain_seen = run(|x, i, j, r, out| plain(x, i.iter().copied().zip(j.iter().copied()), r, out));
        assert!(plain_seen.iter().any(|p| p.len() > 20), "the cases have pairs to keep");
        #[cfg(target_arch = "x86_64")]
        {
            let has = std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl");
            if !has {
                eprintln!("this processor has no AVX-512F and VL: the AVX-512 kernel is not tested here");
            }
            if has {
                // SAFETY: checked just now.
                let lanes_seen = run(|x, i, j, r, out| unsafe { lanes::touching(x, i, j, r, out) });
                assert_eq!(lanes_seen, plain_seen);
            }
            if !std::arch::is_x86_feature_detected!("avx2") {
                eprintln!("this processor has no AVX2: the AVX2 kernel is not tested here");
            } else {
                // SAFETY: checked just now.
                let lanes_seen = run(|x, i, j, r, out| unsafe { lanes::touching_avx2(x, i, j, r, out) });
                assert_eq!(lanes_seen, plain_seen);
            }
        }
        assert_eq!(run(touching), plain_seen);
    }

    #[test]
    #[should_panic(expected = "beyond the state")]
    fn an_index_beyond_the_state_is_refused() {
        let x = vec![Vec2::zeros(); 4];
        touching(&x, &[0; 16], &[9; 16], 1.0, Buffers::new(16).out());
    }
}
