//! The free surface h(x) of the bed and the heaps on it.
//!
//! h(x): the container is cut into columns of width `bin`; in each, going up from
//! the lowest particle, the surface is the top of the last particle reached
//! without a vertical gap larger than `GAP` (so particles flying above the bed do
//! not count). Heights are measured from the container bottom.
//!
//! Wavelength: with side walls the heap count need not be whole (the paper finds
//! 5.5 heaps in W = 150), so instead of FFT bins a continuous range of
//! wavenumbers is scanned, fitting h(x) = a + b cos(kx) + c sin(kx) by least
//! squares at each and keeping the k that explains most of the variance summed
//! over all sampled profiles.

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
        step > self.after && step % self.every() == 0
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

/// The heap counts a scan visits: from 1 to W / (4 d) (at most half the columns)
/// in steps of `step`, 1 first as the starting best.
fn scan_counts(xs: &[f64], width: f64, step: f64) -> Vec<f64> {
    let q_max = (width / 4.0).min(xs.len() as f64 / 2.0);
    let mut counts = vec![1.0];
    let mut q = 1.0;
    while q <= q_max {
        counts.push(q);
        q += step;
    }
    counts
}

/// The best (q, contrast) over `counts` (the first of equals), with each count's
/// basis from `basis`.
fn best_of(counts: &[f64], basis: impl Fn(usize) -> f64, start: Option<(f64, f64)>) -> (f64, f64) {
    let mut best = start;
    for (i, &q) in counts.iter().enumerate() {
        let s = basis(i);
        match best {
            Some((_, b)) if !(s > b) => {}
            _ => best = Some((q, s)),
        }
    }
    best.expect("a scan visits q = 1 at least")
}

/// Bytes of bases a contrast test keeps at once: it scans in chunks of heap
/// counts, each chunk's bases shared by the observed profiles and all shuffles.
const BASES_BYTES: usize = 4 << 20;

/// Scan heap counts from 1 to W / (4 d) and refine the best one.
pub fn dominant_wave(profiles: &[Vec<f64>], xs: &[f64], width: f64) -> Option<Wave> {
    if profiles.is_empty() || xs.len() < 4 {
        return None;
    }
    let centred = Centred::new(profiles, xs.len());
    let score = |q: f64| centred.contrast(&Basis::new(xs, wavenumber(q, width)));
    let step = 0.01;
    let counts = scan_counts(xs, width, step);
    let best = best_of(&counts, |i| score(counts[i]), None);
    // Golden-section refinement within one scan step either side.
    let (mut a, mut b) = (best.0 - step, best.0 + step);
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
/// The heap-count step of the contrast scan in the contrast test (coarser than
/// the wavelength's, the same for the observed profiles and their shuffles).
const TEST_STEP: f64 = 0.05;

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
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0xc0ffee);
    let mut order: Vec<usize> = (0..xs.len()).collect();
    let orders: Vec<Vec<usize>> = (0..SHUFFLES)
        .map(|_| {
            order.shuffle(&mut rng);
            order.clone()
        })
        .collect();
    let observed_profiles = Centred::new(profiles, xs.len());
    let mut shuffled = profiles.to_vec();
    let (mut observed, mut shuffles) = (None, vec![None; SHUFFLES]);
    let counts = scan_counts(xs, width, TEST_STEP);
    let per_chunk = (BASES_BYTES / (16 * xs.len())).max(1);
    for chunk in counts.chunks(per_chunk) {
        let bases: Vec<Basis> = chunk.iter().map(|&q| Basis::new(xs, wavenumber(q, width))).collect();
        observed = Some(best_of(chunk, |i| observed_profiles.contrast(&bases[i]), observed));
        for (best, order) in shuffles.iter_mut().zip(&orders) {
            for (to, from) in shuffled.iter_mut().zip(profiles) {
                for (slot, &i) in to.iter_mut().zip(order) {
                    *slot = from[i];
                }
            }
            let centred = Centred::new(&shuffled, xs.len());
            *best = Some(best_of(chunk, |i| centred.contrast(&bases[i]), *best));
        }
    }
    let observed = observed?.1;
    let at_least = shuffles.iter().filter(|b| b.is_some_and(|b| b.1 >= observed)).count();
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
    /// oracle the scans' shared bases and centred profiles must equal bit for bit.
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
    fn the_shared_bases_give_the_bits_of_the_direct_sum_and_the_p_value_of_a_scan_per_shuffle() {
        let width = 150.0;
        let xs = columns(width, 1.0);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let profiles: Vec<Vec<f64>> = (0..12)
            .map(|c| {
                let sign = if c % 2 == 0 { 0.04 } else { -0.04 };
                xs.iter().map(|x| 8.0 + sign * (0.2 * x).cos() + rng.random::<f64>()).collect()
            })
            .collect();
        let centred = Centred::new(&profiles, xs.len());
        for q in [1.0, 2.37, 5.5, 11.0, 37.5] {
            let shared = centred.contrast(&Basis::new(&xs, wavenumber(q, width)));
            assert_eq!(shared.to_bits(), direct_contrast(&profiles, &xs, width, q).to_bits(), "q = {q}");
        }
        // The p-value by a full scan of each shuffle, one basis per (shuffle, q).
        use rand::seq::SliceRandom;
        let scan_max = |ps: &[Vec<f64>]| {
            let counts = scan_counts(&xs, width, TEST_STEP);
            counts.iter().map(|&q| direct_contrast(ps, &xs, width, q)).fold(f64::NEG_INFINITY, f64::max)
        };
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
