//! The free surface h(x) of the bed and the heaps on it.
//!
//! h(x): the container is cut into columns of width `bin`; in each, going up from
//! the lowest particle, the surface is the top of the last particle reached
//! without a vertical gap larger than `GAP` (so particles flying above the bed do
//! not count). Heights are measured from the container bottom.
//!
//! Wavelength: with side walls the heap count need not be whole (the paper finds
//! 5.5 heaps in W = 150), so instead of the FFT's whole-heap bins a fine grid of
//! heap counts (1/100 apart, by a zero-padded FFT) is scanned, fitting
//! h(x) = a + b cos(kx) + c sin(kx) by least squares at each, and the k that
//! explains most of the variance summed over all sampled profiles is refined.

use crate::Vec2;
use crate::physics::state::Snapshot;
use serde::{Deserialize, Serialize};

/// Largest vertical gap, in d, within the connected bed.
pub const GAP: f64 = 2.0;

/// Where and when h(x) is sampled: in columns of `bin` across the width, at
/// `phases` equally spaced phases of every cycle after step `after` (the end of
/// the transient). A native run and an engine's dump are sampled by the same rule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sampling {
    pub width: f64,
    pub bin: f64,
    pub steps_per_cycle: u64,
    pub after: u64,
    /// Phases per cycle (1: phase 0 only); divides `steps_per_cycle`.
    pub phases: u64,
}

impl Sampling {
    fn every(&self) -> u64 {
        self.steps_per_cycle / self.phases
    }
    pub fn due(&self, step: u64) -> bool {
        step > self.after && step.is_multiple_of(self.every())
    }
    /// Which of the phases `step` falls on (0: phase 0, the cycle's end).
    pub fn phase_of(&self, step: u64) -> usize {
        ((step % self.steps_per_cycle) / self.every()) as usize
    }
    pub fn columns(&self) -> Vec<f64> {
        columns(self.width, self.bin)
    }
    pub fn profile(&self, x: &[Vec2], bottom: f64) -> Vec<f64> {
        height_profile(x, bottom, self.width, self.bin)
    }
    /// The profiles of the dumped snapshots it is due at, per phase and in time
    /// order; `bottom_at(t)` is the bottom's height in the snapshots' frame.
    pub fn profiles_by_phase(
        &self,
        snapshots: &[Snapshot],
        dt: f64,
        bottom_at: impl Fn(f64) -> f64,
    ) -> Vec<Vec<Vec<f64>>> {
        let mut by_phase = vec![Vec::new(); self.phases as usize];
        for f in snapshots.iter().filter(|f| self.due(f.step)) {
            by_phase[self.phase_of(f.step)].push(self.profile(&f.x, bottom_at(f.step as f64 * dt)));
        }
        by_phase
    }
    /// The phase-0 profiles of the dumped snapshots.
    pub fn profiles(&self, snapshots: &[Snapshot], dt: f64, bottom_at: impl Fn(f64) -> f64) -> Vec<Vec<f64>> {
        self.profiles_by_phase(snapshots, dt, bottom_at).swap_remove(0)
    }
}

/// Column centres for a container of this width.
pub fn columns(width: f64, bin: f64) -> Vec<f64> {
    let n = (width / bin).round().max(1.0) as usize;
    let w = width / n as f64;
    (0..n).map(|i| (i as f64 + 0.5) * w).collect()
}

/// h at each column of `columns(width, bin)`; 0 for an empty column.
pub fn height_profile(x: &[Vec2], bottom: f64, width: f64, bin: f64) -> Vec<f64> {
    let n = columns(width, bin).len();
    let w = width / n as f64;
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); n];
    for p in x {
        let c = ((p.x / w).max(0.0) as usize).min(n - 1);
        cols[c].push(p.y - bottom);
    }
    cols.into_iter()
        .map(|mut ys| {
            if ys.is_empty() {
                return 0.0;
            }
            ys.sort_by(f64::total_cmp);
            let mut top = ys[0];
            for &y in &ys[1..] {
                if y - top > GAP {
                    break;
                }
                top = y;
            }
            top + 0.5
        })
        .collect()
}

/// The dominant wave on a set of profiles.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wave {
    /// lambda, in d.
    pub wavelength: f64,
    /// W / lambda.
    pub heaps: f64,
    /// Fraction of the profiles' variance the best sinusoid explains (0..1).
    pub contrast: f64,
}

/// One wavenumber k's basis on the columns: cos(kx) and sin(kx) less their means,
/// and the matrix of the normal equations [[Scc Scs] [Scs Sss]].
struct Basis {
    c: Vec<f64>,
    s: Vec<f64>,
    scc: f64,
    scs: f64,
    sss: f64,
}

impl Basis {
    fn new(xs: &[f64], k: f64) -> Basis {
        let n = xs.len() as f64;
        let (cs, sn): (Vec<f64>, Vec<f64>) = xs.iter().map(|x| ((k * x).cos(), (k * x).sin())).unzip();
        let (mc, ms) = (cs.iter().sum::<f64>() / n, sn.iter().sum::<f64>() / n);
        let c: Vec<f64> = cs.iter().map(|v| v - mc).collect();
        let s: Vec<f64> = sn.iter().map(|v| v - ms).collect();
        let (mut scc, mut scs, mut sss) = (0.0, 0.0, 0.0);
        for (a, b) in c.iter().zip(&s) {
            scc += a * a;
            scs += a * b;
            sss += b * b;
        }
        Basis { c, s, scc, scs, sss }
    }
}

/// Profiles less their means, and their total sum of squares: what the contrast
/// needs of them at every wavenumber, worked out once instead of once per k.
struct Centred {
    d: Vec<Vec<f64>>,
    tss: f64,
}

impl Centred {
    fn new(profiles: &[Vec<f64>], columns: usize) -> Centred {
        let n = columns as f64;
        let mut tss = 0.0;
        let d = profiles
            .iter()
            .map(|h| {
                let h = &h[..columns];
                let mh = h.iter().sum::<f64>() / n;
                let d: Vec<f64> = h.iter().map(|v| v - mh).collect();
                let mut shh = 0.0;
                for v in &d {
                    shh += v * v;
                }
                tss += shh;
                d
            })
            .collect();
        Centred { d, tss }
    }

    /// The fraction of the variance that a + b cos(kx) + c sin(kx), fitted to each
    /// profile by least squares, explains summed over the profiles.
    fn contrast(&self, basis: &Basis) -> f64 {
        let Basis { c, s, scc, scs, sss } = basis;
        let det = scc * sss - scs * scs;
        let mut ess = 0.0;
        if det > 1e-12 * scc * sss {
            for d in &self.d {
                let (mut sch, mut ssh) = (0.0, 0.0);
                for ((d, c), s) in d.iter().zip(c).zip(s) {
                    sch += c * d;
                    ssh += s * d;
                }
                let b = (sss * sch - scs * ssh) / det;
                let c = (scc * ssh - scs * sch) / det;
                ess += b * sch + c * ssh;
            }
        }
        if self.tss > 0.0 { ess / self.tss } else { 0.0 }
    }
}

/// k = 2 pi q / W for q heaps.
fn wavenumber(q: f64, width: f64) -> f64 {
    std::f64::consts::TAU * q / width
}

/// The contrast at every heap count q = j / per_heap from 1 to W / (4 d) (at
/// most half the columns), for many sets of profiles on the same columns.
///
/// The columns sit at x_i = (i + 1/2) w, so k x_i = theta_j (i + 1/2) with
/// theta_j = 2 pi j / L, L = columns * per_heap: the sums of a profile against
/// cos(k x) and sin(k x) at every j are one zero-padded real FFT of length L,
/// and the matrix of the normal equations one FFT of the ones. A scan costs
/// O(L log L) per profile instead of O(columns) per profile and heap count.
struct Scan {
    per_heap: usize,
    /// The heap counts' indices j.
    js: std::ops::RangeInclusive<usize>,
    columns: usize,
    fft: std::sync::Arc<dyn realfft::RealToComplex<f64>>,
    /// Per j: what the profiles' transforms are combined with (see [`Gram`]).
    gram: Vec<Gram>,
}

/// One heap count's basis, as the scan needs it for every profile: the mean cos
/// and sin over the columns, [Scc, Scs, Sss] of the centred basis and its
/// determinant (None where the fit is degenerate), and e^(i theta_j / 2), which
/// turns the transform's phase from column i to column centre i + 1/2.
struct Gram {
    mc: f64,
    ms: f64,
    matrix: [f64; 3],
    det: Option<f64>,
    half_turn: (f64, f64),
}

impl Scan {
    fn new(xs: &[f64], width: f64, per_heap: usize) -> Scan {
        let columns = xs.len();
        let w = width / columns as f64;
        assert!(
            xs.iter().enumerate().all(|(i, x)| (x - (i as f64 + 0.5) * w).abs() <= 1e-9 * width),
            "the heap scan needs the evenly spaced columns of `columns()`"
        );
        let q_max = (width / 4.0).min(columns as f64 / 2.0);
        let js = per_heap..=((q_max * per_heap as f64 + 1e-9).floor() as usize).max(per_heap);
        let len = columns * per_heap;
        let fft = realfft::RealFftPlanner::<f64>::new().plan_fft_forward(len);
        let ones = Self::sums(&fft, &vec![1.0; columns], len);
        let n = columns as f64;
        // Sum over the columns of e^(i m theta_j (i + 1/2)), from the ones' transform.
        let at = |m: usize, j: usize| {
            let k = (m * j) % len;
            // The conjugate, e^(+i ...): O_k's for k <= L / 2, O_(L - k) itself above.
            let (o, sign) = if k <= len / 2 { (ones[k], -1.0) } else { (ones[len - k], 1.0) };
            let (sin, cos) = (std::f64::consts::PI * (m * j) as f64 / len as f64).sin_cos();
            turned(o.re, sign * o.im, (cos, sin))
        };
        let gram = js
            .clone()
            .map(|j| {
                let (c1, s1) = at(1, j);
                let (c2, s2) = at(2, j);
                let (mc, ms) = (c1 / n, s1 / n);
                // cos^2 = (1 + cos 2a) / 2, sin^2 = (1 - cos 2a) / 2, cos sin = sin 2a / 2.
                let scc = 0.5 * (n + c2) - n * mc * mc;
                let sss = 0.5 * (n - c2) - n * ms * ms;
                let scs = 0.5 * s2 - n * mc * ms;
                let det = scc * sss - scs * scs;
                let (sin, cos) = (std::f64::consts::PI * j as f64 / len as f64).sin_cos();
                Gram {
                    mc,
                    ms,
                    matrix: [scc, scs, sss],
                    det: (det > 1e-12 * scc * sss).then_some(det),
                    half_turn: (cos, sin),
                }
            })
            .collect();
        Scan { per_heap, js, columns, fft, gram }
    }

    /// The transform sum_i h_i e^(-2 pi i j i / L) of `h` zero-padded to `len`.
    fn sums(
        fft: &std::sync::Arc<dyn realfft::RealToComplex<f64>>,
        h: &[f64],
        len: usize,
    ) -> Vec<realfft::num_complex::Complex<f64>> {
        let mut input = vec![0.0; len];
        input[..h.len()].copy_from_slice(h);
        let mut output = fft.make_output_vec();
        fft.process(&mut input, &mut output).expect("buffers sized by the plan");
        output
    }

    /// Each heap count's contrast on `centred`: the fraction of the profiles'
    /// variance that a + b cos(kx) + c sin(kx), fitted to each, explains.
    fn contrasts(&self, centred: &Centred) -> Vec<f64> {
        let len = self.columns * self.per_heap;
        let mut ess = vec![0.0; self.gram.len()];
        for d in &centred.d {
            let sd: f64 = d.iter().sum();
            let sums = Self::sums(&self.fft, d, len);
            for ((j, e), g) in self.js.clone().zip(&mut ess).zip(&self.gram) {
                let Some(det) = g.det else { continue };
                let (c, s) = turned(sums[j].re, -sums[j].im, g.half_turn);
                let (sch, ssh) = (c - g.mc * sd, s - g.ms * sd);
                let [scc, scs, sss] = g.matrix;
                let b = (sss * sch - scs * ssh) / det;
                let c = (scc * ssh - scs * sch) / det;
                *e += b * sch + c * ssh;
            }
        }
        ess.iter().map(|e| if centred.tss > 0.0 { e / centred.tss } else { 0.0 }).collect()
    }

    /// The heap count of index j of `contrasts`.
    fn heaps(&self, index: usize) -> f64 {
        (self.js.start() + index) as f64 / self.per_heap as f64
    }
}

/// (re + i im) (cos + i sin), as (re, im).
fn turned(re: f64, im: f64, (cos, sin): (f64, f64)) -> (f64, f64) {
    (re * cos - im * sin, re * sin + im * cos)
}

/// The first largest value and its index.
fn first_max(values: &[f64]) -> (usize, f64) {
    let mut best = (0, values[0]);
    for (i, &v) in values.iter().enumerate() {
        if v > best.1 {
            best = (i, v);
        }
    }
    best
}

/// Scan heap counts from 1 to W / (4 d) and refine the best one.
pub fn dominant_wave(profiles: &[Vec<f64>], xs: &[f64], width: f64) -> Option<Wave> {
    if profiles.is_empty() || xs.len() < 4 {
        return None;
    }
    let centred = Centred::new(profiles, xs.len());
    let score = |q: f64| centred.contrast(&Basis::new(xs, wavenumber(q, width)));
    let scan = Scan::new(xs, width, 100);
    let step = 1.0 / scan.per_heap as f64;
    let contrasts = scan.contrasts(&centred);
    let (index, contrast) = first_max(&contrasts);
    let best = (scan.heaps(index), contrast);
    // Golden-section refinement within one scan step either side, never
    // beyond the scanned range (heap counts 1 ... W / 4).
    let (lo, hi) = (scan.heaps(0), scan.heaps(contrasts.len() - 1));
    let (mut a, mut b) = ((best.0 - step).max(lo), (best.0 + step).min(hi));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..40 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if score(c) > score(d) { b = d } else { a = c }
    }
    let q = 0.5 * (a + b);
    let s = score(q);
    let (q, s) = if s >= best.1 { (q, s) } else { best };
    Some(Wave { wavelength: width / q, heaps: q, contrast: s })
}

/// Mean Pearson correlation of profile n with profile n + lag. For f/2 waves
/// sampled once a cycle it is negative at lag 1 and positive at lag 2.
pub fn lag_correlation(profiles: &[Vec<f64>], lag: usize) -> Option<f64> {
    if profiles.len() <= lag {
        return None;
    }
    let corr = |a: &[f64], b: &[f64]| {
        let n = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
        let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
        for (x, y) in a.iter().zip(b) {
            sab += (x - ma) * (y - mb);
            saa += (x - ma) * (x - ma);
            sbb += (y - mb) * (y - mb);
        }
        if saa > 0.0 && sbb > 0.0 { sab / (saa * sbb).sqrt() } else { 0.0 }
    };
    let pairs = profiles.len() - lag;
    Some((0..pairs).map(|i| corr(&profiles[i], &profiles[i + lag])).sum::<f64>() / pairs as f64)
}

/// Random orderings of the cycles behind each period-doubling p-value: a p-value
/// resolves 1 / (PERMUTATIONS + 1).
pub const PERMUTATIONS: usize = 999;

/// Random placements of the columns behind each contrast p-value.
pub const SHUFFLES: usize = 99;
/// Heap counts per heap in the contrast test's scan (coarser than the
/// wavelength's 100, the same for the observed profiles and their shuffles).
const TEST_PER_HEAP: usize = 20;

/// How likely a surface without a spatial pattern, as rough as this one, shows a
/// contrast as high: the fraction of SHUFFLES random placements of each profile's
/// columns (one placement per shuffle, the same for every cycle, which keeps the
/// heights and their changes from cycle to cycle and destroys their arrangement
/// in x) whose best contrast is at least the observed one, (1 + k) / (1 + SHUFFLES).
/// Seeded, so a run's p-value is reproducible.
pub fn contrast_p_value(profiles: &[Vec<f64>], xs: &[f64], width: f64) -> Option<f64> {
    use rand::SeedableRng;
    use rand::seq::SliceRandom;
    if profiles.is_empty() || xs.len() < 4 {
        return None;
    }
    let scan = Scan::new(xs, width, TEST_PER_HEAP);
    let best = |ps: &[Vec<f64>]| first_max(&scan.contrasts(&Centred::new(ps, xs.len()))).1;
    let observed = best(profiles);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0xc0ffee);
    let mut order: Vec<usize> = (0..xs.len()).collect();
    let mut shuffled = profiles.to_vec();
    let mut at_least = 0;
    for _ in 0..SHUFFLES {
        order.shuffle(&mut rng);
        for (to, from) in shuffled.iter_mut().zip(profiles) {
            for (slot, &i) in to.iter_mut().zip(&order) {
                *slot = from[i];
            }
        }
        at_least += usize::from(best(&shuffled) >= observed);
    }
    Some((1 + at_least) as f64 / (1 + SHUFFLES) as f64)
}

/// The period-doubling statistic corr(lag 2) - corr(lag 1): near +2 for f/2 waves,
/// near 0 for a pattern that does not alternate.
fn doubling(profiles: &[Vec<f64>]) -> Option<f64> {
    Some(lag_correlation(profiles, 2)? - lag_correlation(profiles, 1)?)
}

/// How likely a pattern that does not alternate from cycle to cycle shows period
/// doubling as strong as these profiles: the fraction of random orderings of the
/// cycles (a permutation test; the orderings destroy any period, keep the shapes)
/// whose statistic is at least the observed one, (1 + k) / (1 + PERMUTATIONS).
/// Seeded, so a run's p-value is reproducible.
pub fn doubling_p_value(profiles: &[Vec<f64>]) -> Option<f64> {
    use rand::SeedableRng;
    use rand::seq::SliceRandom;
    let observed = doubling(profiles)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed);
    let mut order: Vec<usize> = (0..profiles.len()).collect();
    let mut shuffled: Vec<Vec<f64>> = profiles.to_vec();
    let mut at_least = 0;
    for _ in 0..PERMUTATIONS {
        order.shuffle(&mut rng);
        for (slot, &i) in shuffled.iter_mut().zip(&order) {
            slot.clone_from(&profiles[i]);
        }
        at_least += usize::from(doubling(&shuffled).is_some_and(|d| d >= observed));
    }
    Some((1 + at_least) as f64 / (1 + PERMUTATIONS) as f64)
}

/// False-positive rate of each test of one run (period doubling; contrast above
/// a surface without a pattern), shared by its sampled phases (Bonferroni).
pub const ALPHA: f64 = 0.05;

/// Fewest heaps (W / lambda) of a wave pattern: one tilted surface sloshing from
/// wall to wall is not one.
pub const MIN_HEAPS: f64 = 2.0;

/// The strongest wave pattern among a run's phases: the largest contrast among the
/// phases whose period doubling and whose contrast are both significant (each
/// p <= ALPHA / phases: a run without alternation, or without a spatial pattern,
/// qualifies with probability at most ALPHA) and that have at least MIN_HEAPS
/// heaps; None when no phase qualifies. A run shows waves when it has evidence
/// (and, for a stricter reading, when its contrast reaches a stated cut).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Evidence {
    pub contrast: Option<f64>,
    /// The phase it was seen at, as a fraction of the cycle (None: no phase qualified).
    pub phase: Option<f64>,
    pub heaps: Option<f64>,
    pub wavelength: Option<f64>,
}

impl Evidence {
    pub fn of(readings: &[WaveReading]) -> Evidence {
        let alpha = ALPHA / readings.len().max(1) as f64;
        let qualifies = |r: &&WaveReading| {
            r.doubling_p.is_some_and(|p| p <= alpha)
                && r.contrast_p.is_some_and(|p| p <= alpha)
                && r.wave.is_some_and(|w| w.heaps >= MIN_HEAPS)
        };
        let best = readings
            .iter()
            .enumerate()
            .filter(|(_, r)| qualifies(r))
            .filter_map(|(k, r)| r.wave.map(|w| (k, w)))
            .max_by(|a, b| a.1.contrast.total_cmp(&b.1.contrast));
        match best {
            Some((k, w)) => Evidence {
                contrast: Some(w.contrast),
                phase: Some(k as f64 / readings.len() as f64),
                heaps: Some(w.heaps),
                wavelength: Some(w.wavelength),
            },
            None => Evidence { contrast: None, phase: None, heaps: None, wavelength: None },
        }
    }
}

/// The rule that says a run shows waves: it has [`Evidence`] (both tests pass
/// at ALPHA), and its contrast reaches `contrast_cut` (0: any significant
/// pattern is a wave; a higher cut asks for heaps that stand out more).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Detector {
    pub contrast_cut: f64,
}

impl Detector {
    /// Whether a run whose evidence contrast is `contrast` shows waves; no
    /// evidence, or a non-finite contrast, shows none.
    pub fn waves(&self, contrast: Option<f64>) -> bool {
        contrast.is_some_and(|c| c >= self.contrast_cut)
    }
}

/// What the heaps on a run's profiles (one per cycle, same phase) show.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WaveReading {
    pub wave: Option<Wave>,
    /// Mean correlation of h(x) between cycles n and n+1 (negative for f/2 waves).
    pub corr_lag1: Option<f64>,
    /// ... and between n and n+2 (positive).
    pub corr_lag2: Option<f64>,
    /// The pattern repeats every two cycles and not every one: f/2 waves.
    pub period_doubled: bool,
    /// The permutation p-value of the period doubling ([`doubling_p_value`]).
    pub doubling_p: Option<f64>,
    /// The shuffle p-value of the contrast against a surface without a pattern
    /// ([`contrast_p_value`]).
    pub contrast_p: Option<f64>,
}

impl WaveReading {
    pub fn of(profiles: &[Vec<f64>], xs: &[f64], width: f64) -> WaveReading {
        let (corr_lag1, corr_lag2) = (lag_correlation(profiles, 1), lag_correlation(profiles, 2));
        WaveReading {
            wave: dominant_wave(profiles, xs, width),
            corr_lag1,
            corr_lag2,
            period_doubled: matches!((corr_lag1, corr_lag2), (Some(a), Some(b)) if a < 0.0 && b > 0.0),
            doubling_p: doubling_p_value(profiles),
            contrast_p: contrast_p_value(profiles, xs, width),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn a_non_integer_heap_count_is_found() {
        let width = 150.0;
        let xs = columns(width, 2.0);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        // 5.5 heaps, alternating sign every cycle, with noise.
        let profiles: Vec<Vec<f64>> = (0..10)
            .map(|c| {
                let sign = if c % 2 == 0 { 1.0 } else { -1.0 };
                xs.iter()
                    .map(|x| {
                        10.0 + sign * 2.0 * (std::f64::consts::TAU * 5.5 * x / width + 0.3).cos()
                            + 0.5 * (rng.random::<f64>() - 0.5)
                    })
                    .collect()
            })
            .collect();
        let wave = dominant_wave(&profiles, &xs, width).unwrap();
        assert!((wave.heaps - 5.5).abs() < 0.02, "{wave:?}");
        assert!((wave.wavelength - 150.0 / 5.5).abs() < 0.1);
        assert!(wave.contrast > 0.9);
        assert!(lag_correlation(&profiles, 1).unwrap() < -0.9);
        assert!(lag_correlation(&profiles, 2).unwrap() > 0.9);
    }

    #[test]
    fn period_doubling_is_significant_only_when_the_pattern_alternates() {
        let width = 150.0;
        let xs = columns(width, 2.0);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let wave = |sign: f64, rng: &mut ChaCha8Rng| -> Vec<f64> {
            let shape = |x: &f64| sign * (std::f64::consts::TAU * 5.5 * x / width).cos();
            xs.iter().map(|x| 10.0 + shape(x) + 0.5 * (rng.random::<f64>() - 0.5)).collect()
        };
        let alternating: Vec<Vec<f64>> =
            (0..40).map(|c| wave(if c % 2 == 0 { 1.0 } else { -1.0 }, &mut rng)).collect();
        let p = doubling_p_value(&alternating).unwrap();
        assert!(p <= 2.0 / (PERMUTATIONS + 1) as f64, "alternating heaps: p = {p}");
        // The same heaps standing still, or flipping at random, are not period doubled.
        let still: Vec<Vec<f64>> = (0..40).map(|_| wave(1.0, &mut rng)).collect();
        assert!(doubling_p_value(&still).unwrap() > 0.05);
        let random: Vec<Vec<f64>> =
            (0..40).map(|_| wave(if rng.random::<bool>() { 1.0 } else { -1.0 }, &mut rng)).collect();
        assert!(doubling_p_value(&random).unwrap() > 0.01);
    }

    #[test]
    fn a_pattern_stands_out_of_shuffled_columns_and_roughness_does_not() {
        let width = 150.0;
        let xs = columns(width, 2.0);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let bed = |amplitude: f64, rng: &mut ChaCha8Rng| -> Vec<Vec<f64>> {
            (0..30)
                .map(|c| {
                    let sign = if c % 2 == 0 { 1.0 } else { -1.0 };
                    let shape = |x: &f64| sign * amplitude * (std::f64::consts::TAU * 5.5 * x / width).cos();
                    xs.iter().map(|x| 10.0 + shape(x) + (rng.random::<f64>() - 0.5)).collect()
                })
                .collect()
        };
        // Heaps as high as the roughness: a pattern beyond any placement of the columns.
        let p = contrast_p_value(&bed(0.3, &mut rng), &xs, width).unwrap();
        assert!(p <= 1.0 / (SHUFFLES + 1) as f64, "{p}");
        // Roughness alone: the best sinusoid explains no more than shuffles do.
        let p = contrast_p_value(&bed(0.0, &mut rng), &xs, width).unwrap();
        assert!(p > 0.05, "{p}");
        // With both tests passing at one phase, the run has evidence; without, none.
        let waves = WaveReading::of(&bed(0.3, &mut rng), &xs, width);
        assert!(Evidence::of(&[waves]).contrast.is_some());
        let flat = WaveReading::of(&bed(0.0, &mut rng), &xs, width);
        assert_eq!(Evidence::of(&[flat, flat]).contrast, None);
    }

    /// The contrast as a direct sum, every profile centred at every k: the
    /// oracle the FFT scan and the shared basis must match to roundoff.
    fn direct_contrast(profiles: &[Vec<f64>], xs: &[f64], width: f64, q: f64) -> f64 {
        let k = std::f64::consts::TAU * q / width;
        let (cs, sn): (Vec<f64>, Vec<f64>) = xs.iter().map(|x| ((k * x).cos(), (k * x).sin())).unzip();
        let n = xs.len() as f64;
        let (mc, ms) = (cs.iter().sum::<f64>() / n, sn.iter().sum::<f64>() / n);
        let (mut scc, mut scs, mut sss) = (0.0, 0.0, 0.0);
        for i in 0..xs.len() {
            let (c, s) = (cs[i] - mc, sn[i] - ms);
            scc += c * c;
            scs += c * s;
            sss += s * s;
        }
        let det = scc * sss - scs * scs;
        let (mut ess, mut tss) = (0.0, 0.0);
        for h in profiles {
            let mh = h.iter().sum::<f64>() / n;
            let (mut sch, mut ssh, mut shh) = (0.0, 0.0, 0.0);
            for i in 0..xs.len() {
                let (c, s, d) = (cs[i] - mc, sn[i] - ms, h[i] - mh);
                sch += c * d;
                ssh += s * d;
                shh += d * d;
            }
            if det > 1e-12 * scc * sss {
                ess += (sss * sch - scs * ssh) / det * sch + (scc * ssh - scs * sch) / det * ssh;
            }
            tss += shh;
        }
        if tss > 0.0 { ess / tss } else { 0.0 }
    }

    #[test]
    fn the_fft_scan_gives_the_direct_sums_contrasts_and_p_value() {
        let width = 150.0;
        let xs = columns(width, 1.0);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let profiles: Vec<Vec<f64>> = (0..12)
            .map(|c| {
                let sign = if c % 2 == 0 { 0.04 } else { -0.04 };
                xs.iter().map(|x| 8.0 + sign * (0.2 * x).cos() + rng.random::<f64>()).collect()
            })
            .collect();
        let scan = Scan::new(&xs, width, TEST_PER_HEAP);
        let direct_scan = |ps: &[Vec<f64>]| -> Vec<f64> {
            (0..scan.gram.len()).map(|i| direct_contrast(ps, &xs, width, scan.heaps(i))).collect()
        };
        let fft = scan.contrasts(&Centred::new(&profiles, xs.len()));
        let direct = direct_scan(&profiles);
        assert_eq!((scan.heaps(0), scan.heaps(fft.len() - 1)), (1.0, 37.5));
        let worst = fft.iter().zip(&direct).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-12, "largest difference {worst:e}");
        // The direct sums' own contrast, one centring per heap count, agrees too.
        let centred = Centred::new(&profiles, xs.len());
        let shared = centred.contrast(&Basis::new(&xs, wavenumber(5.5, width)));
        assert!((shared - direct_contrast(&profiles, &xs, width, 5.5)).abs() < 1e-15);
        // The p-value by a direct scan of each shuffle.
        use rand::seq::SliceRandom;
        let scan_max = |ps: &[Vec<f64>]| direct_scan(ps).into_iter().fold(f64::NEG_INFINITY, f64::max);
        let observed = scan_max(&profiles);
        let mut rng = ChaCha8Rng::seed_from_u64(0xc0ffee);
        let mut order: Vec<usize> = (0..xs.len()).collect();
        let at_least = (0..SHUFFLES)
            .filter(|_| {
                order.shuffle(&mut rng);
                let shuffled: Vec<Vec<f64>> =
                    profiles.iter().map(|h| order.iter().map(|&i| h[i]).collect()).collect();
                scan_max(&shuffled) >= observed
            })
            .count();
        let p = contrast_p_value(&profiles, &xs, width).unwrap();
        assert_eq!(p, (1 + at_least) as f64 / (1 + SHUFFLES) as f64);
        assert!(p > 1.0 / (SHUFFLES + 1) as f64 && p < 1.0, "the test must decide something: p = {p}");
    }

    #[test]
    fn a_flat_noisy_bed_has_no_contrast() {
        let xs = columns(150.0, 2.0);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let profiles: Vec<Vec<f64>> =
            (0..10).map(|_| xs.iter().map(|_| 10.0 + rng.random::<f64>()).collect()).collect();
        let wave = dominant_wave(&profiles, &xs, 150.0).unwrap();
        assert!(wave.contrast < 0.3, "{wave:?}");
        assert!(lag_correlation(&profiles, 1).unwrap().abs() < 0.2);
    }

    #[test]
    fn height_profile_ignores_flyers_and_finds_the_top() {
        // A column of particles 0.5 apart from the bottom up to y = 5, plus a flyer at 12.
        let mut x: Vec<Vec2> = (0..10).map(|i| Vec2::new(1.0, 1.0 + 0.5 * i as f64)).collect();
        x.push(Vec2::new(1.5, 12.0));
        x.push(Vec2::new(3.0, 1.0));
        let h = height_profile(&x, 1.0, 4.0, 2.0);
        assert_eq!(h, vec![4.5 + 0.5, 0.5]);
    }
}
