//! Phase-resolved vertical number density rho(y, phase): particles per unit area
//! in horizontal slabs of height `bin`, y measured from the container bottom,
//! averaged over all samples that fall in the same phase bin of the cycle.

use crate::Vec2;
use std::fmt::Write as _;

/// Heights beyond this many bins are counted as `above` (a particle thrown far up
/// must not grow the profile without bound).
pub const MAX_BINS: usize = 20_000;

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct DensityProfile {
    pub bin: f64,
    pub width: f64,
    /// counts[phase][height bin]
    counts: Vec<Vec<u64>>,
    samples: Vec<u64>,
    /// Per phase bin: particles counted above the profile's top, over its samples.
    above: Vec<u64>,
}

impl DensityProfile {
    pub fn new(bin: f64, phase_bins: usize, width: f64) -> DensityProfile {
        DensityProfile {
            bin,
            width,
            counts: vec![Vec::new(); phase_bins],
            samples: vec![0; phase_bins],
            above: vec![0; phase_bins],
        }
    }

    pub fn phase_bins(&self) -> usize {
        self.counts.len()
    }

    /// Phase bin of time t (cycles): bin k covers phases [k, k+1) / phase_bins.
    pub fn phase_bin(&self, t: f64) -> usize {
        ((t.rem_euclid(1.0) * self.phase_bins() as f64) as usize).min(self.phase_bins() - 1)
    }

    /// Add one state at time t, the bottom at height `bottom` (same frame as x).
    pub fn sample(&mut self, t: f64, x: &[Vec2], bottom: f64) {
        let p = self.phase_bin(t);
        self.samples[p] += 1;
        let counts = &mut self.counts[p];
        for xi in x {
            let b = ((xi.y - bottom) / self.bin).max(0.0) as usize;
            if b >= MAX_BINS {
                self.above[p] += 1;
                continue;
            }
            if b >= counts.len() {
                counts.resize(b + 1, 0);
            }
            counts[b] += 1;
        }
    }

    pub fn samples(&self, phase: usize) -> u64 {
        self.samples[phase]
    }

    /// rho in particles per d^2 at (phase bin, height bin); NaN where never sampled.
    pub fn rho(&self, phase: usize, bin: usize) -> f64 {
        let c = self.counts[phase].get(bin).copied().unwrap_or(0);
        c as f64 / (self.samples[phase] as f64 * self.width * self.bin)
    }

    pub fn height_bins(&self) -> usize {
        self.counts.iter().map(Vec::len).max().unwrap_or(0)
    }

    /// Particles per sample above the profile's top (MAX_BINS bins) at a phase
    /// bin: those the profile leaves out; NaN where never sampled.
    pub fn above(&self, phase: usize) -> f64 {
        self.above[phase] as f64 / self.samples[phase] as f64
    }

    /// CSV: phase_bin, phase (start of the bin, in cycles), y (bin centre), rho,
    /// samples, and the particles per sample above the profile's top (left out).
    pub fn to_csv(&self) -> String {
        let mut s = String::from("phase_bin,phase,y,rho,samples,above\n");
        for p in 0..self.phase_bins() {
            for b in 0..self.height_bins() {
                let _ = writeln!(
                    s,
                    "{p},{},{},{:.10e},{},{}",
                    p as f64 / self.phase_bins() as f64,
                    (b as f64 + 0.5) * self.bin,
                    self.rho(p, b),
                    self.samples[p],
                    self.above(p)
                );
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_uniform_slab_has_the_expected_density() {
        // 10 x 4 particles, one per unit area, from the bottom up to height 4.
        let x: Vec<Vec2> =
            (0..40).map(|i| Vec2::new((i % 10) as f64 + 0.5, 2.0 + (i / 10) as f64 + 0.25)).collect();
        let mut d = DensityProfile::new(0.5, 8, 10.0);
        d.sample(3.01, &x, 2.0);
        d.sample(3.06, &x, 2.0);
        assert_eq!(d.phase_bin(3.01), 0);
        assert_eq!(d.phase_bin(4.99), 7);
        // Rows at heights 0.25, 1.25, ...: bins 0, 2, 4, 6 each hold 10 particles.
        assert!((d.rho(0, 0) - 10.0 / (10.0 * 0.5)).abs() < 1e-12);
        assert_eq!(d.rho(0, 1), 0.0);
        let total: f64 = (0..d.height_bins()).map(|b| d.rho(0, b) * d.width * d.bin).sum();
        assert!((total - 40.0).abs() < 1e-12);
        assert!(d.rho(3, 0).is_nan(), "phase never sampled");
        // A particle beyond the profile's top is not dropped unsaid: the file
        // counts it per sample at its phase.
        let mut up = x.clone();
        up[0].y = 2.0 + MAX_BINS as f64 * 0.5 + 1.0;
        d.sample(3.02, &up, 2.0);
        assert_eq!(d.above(0), 1.0 / 3.0);
        assert!(d.above(1).is_nan(), "phase never sampled");
        let total: f64 = (0..d.height_bins()).map(|b| d.rho(0, b) * d.width * d.bin).sum();
        assert!((total + d.above(0) - 40.0).abs() < 1e-12, "{total}");
        assert!(d.to_csv().lines().nth(1).unwrap().ends_with(&format!(",{}", 1.0 / 3.0)));
    }
}
