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
/// phase 0 of every cycle after step `after` (the end of the transient). A native
/// run and an engine's dump are sampled by the same rule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sampling {
    pub width: f64,
    pub bin: f64,
    pub steps_per_cycle: u64,
    pub after: u64,
}

impl Sampling {
    pub fn due(&self, step: u64) -> bool {
        step > self.after && step % self.steps_per_cycle == 0
    }
    pub fn columns(&self) -> Vec<f64> {
        columns(self.width, self.bin)
    }
    pub fn profile(&self, x: &[Vec2], bottom: f64) -> Vec<f64> {
        height_profile(x, bottom, self.width, self.bin)
    }
    /// The profiles of the dumped snapshots it is due at; `bottom_at(t)` is the
    /// bottom's height in the snapshots' frame.
    pub fn profiles(&self, snapshots: &[Snapshot], dt: f64, bottom_at: impl Fn(f64) -> f64) -> Vec<Vec<f64>> {
        snapshots
            .iter()
            .filter(|f| self.due(f.step))
            .map(|f| self.profile(&f.x, bottom_at(f.step as f64 * dt)))
            .collect()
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
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Wave {
    /// lambda, in d.
    pub wavelength: f64,
    /// W / lambda.
    pub heaps: f64,
    /// Fraction of the profiles' variance the best sinusoid explains (0..1).
    pub contrast: f64,
}

/// Fraction of variance explained by a + b cos(kx) + c sin(kx), summed over
/// profiles: (explained sum of squares, total sum of squares).
fn explained(profiles: &[Vec<f64>], xs: &[f64], k: f64) -> (f64, f64) {
    let (cs, sn): (Vec<f64>, Vec<f64>) = xs.iter().map(|x| ((k * x).cos(), (k * x).sin())).unzip();
    let n = xs.len() as f64;
    // Normal equations on centred basis functions: [[Scc Scs] [Scs Sss]] [b c] = [Sch Ssh].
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
            let b = (sss * sch - scs * ssh) / det;
            let c = (scc * ssh - scs * sch) / det;
            ess += b * sch + c * ssh;
        }
        tss += shh;
    }
    (ess, tss)
}

/// Scan heap counts from 1 to W / (4 d) and refine the best one.
pub fn dominant_wave(profiles: &[Vec<f64>], xs: &[f64], width: f64) -> Option<Wave> {
    if profiles.is_empty() || xs.len() < 4 {
        return None;
    }
    let score = |q: f64| {
        let (e, t) = explained(profiles, xs, std::f64::consts::TAU * q / width);
        if t > 0.0 { e / t } else { 0.0 }
    };
    let q_max = (width / 4.0).min(xs.len() as f64 / 2.0);
    let step = 0.01;
    let mut best = (1.0, score(1.0));
    let mut q = 1.0;
    while q <= q_max {
        let s = score(q);
        if s > best.1 {
            best = (q, s);
        }
        q += step;
    }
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

/// What the heaps on a run's profiles (one per cycle, same phase) show.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct WaveReading {
    pub wave: Option<Wave>,
    /// Mean correlation of h(x) between cycles n and n+1 (negative for f/2 waves).
    pub corr_lag1: Option<f64>,
    /// ... and between n and n+2 (positive).
    pub corr_lag2: Option<f64>,
    /// The pattern repeats every two cycles and not every one: f/2 waves.
    pub period_doubled: bool,
}

impl WaveReading {
    pub fn of(profiles: &[Vec<f64>], xs: &[f64], width: f64) -> WaveReading {
        let (corr_lag1, corr_lag2) = (lag_correlation(profiles, 1), lag_correlation(profiles, 2));
        WaveReading {
            wave: dominant_wave(profiles, xs, width),
            corr_lag1,
            corr_lag2,
            period_doubled: matches!((corr_lag1, corr_lag2), (Some(a), Some(b)) if a < 0.0 && b > 0.0),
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
