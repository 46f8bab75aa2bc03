//! Surfaces without waves, for the wave detector's false-alarm rate: h(x)
//! series that have no f/2 heaps by construction, each as a run's sampled
//! phases, read by the same tests as a bed ([`WaveReading`], [`Evidence`]).
//!
//! Three kinds, each a way a real bed's surface is not white noise:
//! - `static`: one rough profile that stays, with a little noise each cycle;
//! - `ar1`: every column wandering in time, h_n = phi h_(n-1) + noise;
//! - `correlated`: a smooth (spatially correlated) profile that stays, under
//!   smooth noise drawn afresh each cycle.

use super::surface::{Evidence, WaveReading, columns};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The kinds of surface without waves.
pub const KINDS: [&str; 3] = ["static", "ar1", "correlated"];
/// The Fig. 2 bed's h(x): W = 200 in columns of 2 d, 50 cycles after the
/// transient at 4 phases.
pub const WIDTH: f64 = 200.0;
const BIN: f64 = 2.0;
const CYCLES: usize = 50;
const PHASES: usize = 4;
/// Time correlation of the `ar1` kind, per cycle.
const PHI: f64 = 0.8;
/// Columns the `correlated` kind is smoothed over (a moving average): 20 d.
const SMOOTH: usize = 10;

/// One standard normal draw (Box-Muller).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let (u, v): (f64, f64) = (rng.random::<f64>().max(f64::MIN_POSITIVE), rng.random());
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

fn white(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    (0..n).map(|_| normal(rng)).collect()
}

/// A moving average over SMOOTH columns, the walls cutting it short.
fn smooth(h: &[f64]) -> Vec<f64> {
    let n = h.len();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(SMOOTH / 2), (i + SMOOTH / 2).min(n));
            h[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect()
}

/// The profiles of one phase of a surface of `kind`, one per cycle.
fn phase_series(kind: &str, rng: &mut ChaCha8Rng, n: usize) -> Vec<Vec<f64>> {
    match kind {
        "static" => {
            let base = white(rng, n);
            (0..CYCLES).map(|_| base.iter().map(|b| b + 0.1 * normal(rng)).collect()).collect()
        }
        "ar1" => {
            let mut h = white(rng, n);
            (0..CYCLES)
                .map(|_| {
                    h = h.iter().map(|v| PHI * v + (1.0 - PHI * PHI).sqrt() * normal(rng)).collect();
                    h.clone()
                })
                .collect()
        }
        "correlated" => {
            let base = smooth(&white(rng, n));
            (0..CYCLES)
                .map(|_| base.iter().zip(smooth(&white(rng, n))).map(|(b, e)| b + 0.5 * e).collect())
                .collect()
        }
        other => panic!("no surface kind {other}"),
    }
}

/// What the detector's tests find on surface `index` of `kind` (seeded by both).
pub fn evidence(kind: &str, index: u64) -> Evidence {
    let k = KINDS.iter().position(|k| *k == kind).expect("a surface kind") as u64;
    let mut rng = ChaCha8Rng::seed_from_u64(1996 + 1_000_003 * k + index);
    let xs = columns(WIDTH, BIN);
    let readings: Vec<WaveReading> =
        (0..PHASES).map(|_| WaveReading::of(&phase_series(kind, &mut rng, xs.len()), &xs, WIDTH)).collect();
    Evidence::of(&readings)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_surfaces_are_what_they_say() {
        use super::*;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let corr =
            |a: &[f64], b: &[f64]| crate::observe::surface::lag_correlation(&[a.to_vec(), b.to_vec()], 1);
        let s = phase_series("static", &mut rng, 100);
        assert!(corr(&s[0], &s[49]).unwrap() > 0.9, "a static surface stays");
        let a = phase_series("ar1", &mut rng, 100);
        let (near, far) = (corr(&a[10], &a[11]).unwrap(), corr(&a[10], &a[40]).unwrap());
        assert!(near > 0.6 && far.abs() < 0.4, "ar1 forgets: {near}, {far}");
        let c = phase_series("correlated", &mut rng, 100);
        assert!(corr(&c[0][..99], &c[0][1..]).unwrap() > 0.8, "neighbouring columns move together");
    }

    /// A few surfaces of each kind, through the whole detector: at the stated
    /// 5 % two or more alarms in five would happen with probability 2.3 %.
    #[test]
    fn surfaces_without_waves_rarely_pass_both_tests() {
        for kind in super::KINDS {
            let alarms = (0..5).filter(|i| super::evidence(kind, *i).contrast.is_some()).count();
            assert!(alarms <= 1, "{kind}: {alarms} of 5");
        }
    }
}
