//! Straight-line fits of lambda against g_s (Eq. 6) and their verdicts
//! against the paper's coefficients.

use crate::observe::statistics::student_t_quantile;

/// lambda = lambda0 + alpha x by least squares, with standard errors.
#[derive(Debug, Clone, Copy)]
pub struct Fit {
    pub intercept: f64,
    pub slope: f64,
    pub se_intercept: f64,
    pub se_slope: f64,
    pub n: usize,
    /// The residual variance s^2 and the design's sums (n, sum x, sum x^2), for
    /// the joint covariance of intercept and slope.
    pub s2: f64,
    pub design: (f64, f64, f64),
}

impl Fit {
    pub fn of(points: &[(f64, f64)]) -> Option<Fit> {
        let n = points.len();
        if n < 3 {
            return None;
        }
        let nf = n as f64;
        let mx = points.iter().map(|p| p.0).sum::<f64>() / nf;
        let my = points.iter().map(|p| p.1).sum::<f64>() / nf;
        let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
        if sxx <= 0.0 {
            return None;
        }
        let slope = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
        let intercept = my - slope * mx;
        let s2 = points.iter().map(|p| (p.1 - intercept - slope * p.0).powi(2)).sum::<f64>() / (nf - 2.0);
        let se_intercept = (s2 * (1.0 / nf + mx * mx / sxx)).sqrt();
        let sx: f64 = points.iter().map(|p| p.0).sum();
        let sxx_raw: f64 = points.iter().map(|p| p.0 * p.0).sum();
        Some(Fit {
            intercept,
            slope,
            se_intercept,
            se_slope: (s2 / sxx).sqrt(),
            n,
            s2,
            design: (nf, sx, sxx_raw),
        })
    }

    /// The covariance of (intercept, slope): s^2 (X^T X)^-1.
    pub fn covariance(&self) -> [[f64; 2]; 2] {
        covariance(self.s2, self.design)
    }
    /// The line with the standard errors of its intercept and slope.
    pub fn with_errors(&self) -> String {
        format!(
            "{:.1} ± {:.1} + ({:.1} ± {:.1}) g",
            self.intercept, self.se_intercept, self.slope, self.se_slope
        )
    }
    /// Half-width of the 95 % confidence interval for an estimate with this SE.
    pub fn ci(&self, se: f64) -> f64 {
        student_t_quantile(0.975, (self.n - 2) as f64) * se
    }
}

/// s^2 (X^T X)^-1 for a straight line through points with sums (n, sum x, sum x^2).
pub fn covariance(s2: f64, (n, sx, sxx): (f64, f64, f64)) -> [[f64; 2]; 2] {
    let det = n * sxx - sx * sx;
    [[s2 * sxx / det, -s2 * sx / det], [-s2 * sx / det, s2 * n / det]]
}

/// The design sums of the paper's own fit: one run at each of its g_s points.
pub fn design_of(xs: &[f64]) -> (f64, f64, f64) {
    (xs.len() as f64, xs.iter().sum(), xs.iter().map(|x| x * x).sum())
}

/// Whether (intercept, slope) of our fit and of the paper's agree jointly: the
/// difference against its covariance, ours plus the paper's (a single-seed fit,
/// estimated from our per-run scatter on the paper's design), in the chi-square
/// with two degrees of freedom at 95 % (5.991). Intercept and slope of a line
/// fitted to g_s > 0 are strongly correlated, so separate tests of each say little.
/// Returns (the statistic, agrees), or None without a finite statistic.
pub fn joint_verdict(ours: &Fit, paper: (f64, f64), paper_design: (f64, f64, f64)) -> Option<(f64, bool)> {
    let d = (ours.intercept - paper.0, ours.slope - paper.1);
    joint(d, ours.covariance(), covariance(ours.s2, paper_design))
}

/// Whether two fits (say, of two laws) have the same intercept and slope: the
/// same test, with each fit's own covariance. `b` is first read with lengths in
/// a unit `s` times its own (lambda / s against g_s / s, as when a disc's
/// effective diameter s is taken as the unit): its intercept becomes
/// lambda_s0 / s and its slope stays.
pub fn joint_between(a: &Fit, b: &Fit, s: f64) -> Option<(f64, bool)> {
    let c = b.covariance();
    let scaled = [[c[0][0] / (s * s), c[0][1] / s], [c[1][0] / s, c[1][1]]];
    joint((a.intercept - b.intercept / s, a.slope - b.slope), a.covariance(), scaled)
}

/// The chi-square with two degrees of freedom at 95 %.
const CHI2_2_95: f64 = 5.991;

/// d^T (A + B)^-1 d against the chi-square with two degrees of freedom at 95 %.
fn joint(d: (f64, f64), a: [[f64; 2]; 2], b: [[f64; 2]; 2]) -> Option<(f64, bool)> {
    let q = quadratic(d, sum(a, b));
    q.is_finite().then_some((q, q <= CHI2_2_95))
}

fn sum(a: [[f64; 2]; 2], b: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    [[a[0][0] + b[0][0], a[0][1] + b[0][1]], [a[1][0] + b[1][0], a[1][1] + b[1][1]]]
}

/// d^T C^-1 d.
fn quadratic(d: (f64, f64), c: [[f64; 2]; 2]) -> f64 {
    let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
    (c[1][1] * d.0 * d.0 - 2.0 * c[0][1] * d.0 * d.1 + c[0][0] * d.1 * d.1) / det
}

/// The power of [`joint_between`] against `b`'s line turned about the
/// centroid of `a`'s g_s so that its slope is `off` (a fraction) away: the
/// probability that the statistic passes 5.991 when the difference is that
/// shift, a non-central chi-square with two degrees of freedom and
/// non-centrality d^T C^-1 d. As a Poisson mixture of central chi-squares of
/// even degrees, each of whose tails is a finite sum: exact to the sum's end.
pub fn joint_between_power(a: &Fit, b: &Fit, s: f64, off: f64) -> f64 {
    let c = b.covariance();
    let scaled = [[c[0][0] / (s * s), c[0][1] / s], [c[1][0] / s, c[1][1]]];
    let centroid = a.design.1 / a.design.0;
    let shift = off * b.slope;
    let lambda = quadratic((-shift * centroid, shift), sum(a.covariance(), scaled));
    if !lambda.is_finite() {
        return f64::NAN;
    }
    let (half, x) = (lambda / 2.0, CHI2_2_95 / 2.0);
    let terms = (half + 12.0 * half.sqrt() + 40.0) as usize;
    let (mut pois, mut tail_term, mut tail, mut power) = ((-half).exp(), (-x).exp(), 0.0, 0.0);
    for j in 0..terms {
        if j > 0 {
            pois *= half / j as f64;
            tail_term *= x / j as f64;
        }
        // P(chi-square with 2 + 2j degrees > 2x) = e^-x sum_{i <= j} x^i / i!.
        tail += tail_term;
        power += pois * tail;
    }
    power.min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_is_fitted_with_its_uncertainty() {
        let pts: Vec<(f64, f64)> = (0..10)
            .map(|i| (i as f64 * 0.2, 9.0 + 16.0 * i as f64 * 0.2 + if i % 2 == 0 { 0.5 } else { -0.5 }))
            .collect();
        let f = Fit::of(&pts).unwrap();
        assert!((f.slope - 16.0).abs() < 0.5 && (f.intercept - 9.0).abs() < 0.6, "{f:?}");
        assert!(f.ci(f.se_slope) > 0.0 && f.ci(f.se_slope) < 1.0);
        assert!(Fit::of(&pts[..2]).is_none());
        // The covariance's diagonal is the squared standard errors.
        let c = f.covariance();
        assert!(
            (c[0][0].sqrt() - f.se_intercept).abs() < 1e-12 && (c[1][1].sqrt() - f.se_slope).abs() < 1e-12
        );
        assert!(c[0][1] < 0.0, "x > 0: intercept and slope anticorrelate");
    }

    #[test]
    fn the_joint_verdict_sees_a_shifted_line_and_allows_for_the_papers_own_scatter() {
        let xs: Vec<f64> = (0..8).map(|i| 0.75 + 0.25 * i as f64).collect();
        let noise = [0.5, -0.4, 0.3, -0.6, 0.2, 0.4, -0.3, -0.1];
        let line = |a: f64, b: f64| -> Vec<(f64, f64)> {
            xs.iter().zip(noise).map(|(x, e)| (*x, a + b * x + 2.0 * e)).collect()
        };
        let f = Fit::of(&line(9.0, 16.0)).unwrap();
        let paper = design_of(&xs);
        let (q, ok) = joint_verdict(&f, (9.0, 16.0), paper).unwrap();
        assert!(ok, "the same line: {q}");
        // Intercept and slope each inside their own interval, but moved together the
        // wrong way: the joint test says no.
        let (q, ok) = joint_verdict(&f, (9.0 + 3.0, 16.0 + 2.5), paper).unwrap();
        assert!(!ok, "moved along the anticorrelation's wrong side: {q}");
    }

    #[test]
    fn two_fits_of_one_line_agree_and_of_two_lines_do_not() {
        let xs: Vec<f64> = (0..12).map(|i| 0.5 + 0.2 * i as f64).collect();
        let noise = [0.5, -0.4, 0.3, -0.6, 0.2, 0.4, -0.3, -0.1, 0.6, -0.5, 0.1, -0.2];
        let line = |a: f64, b: f64, flip: f64| -> Fit {
            Fit::of(&xs.iter().zip(noise).map(|(x, e)| (*x, a + b * x + flip * e)).collect::<Vec<_>>())
                .unwrap()
        };
        let (q, ok) = joint_between(&line(9.0, 16.0, 1.0), &line(9.0, 16.0, -1.0), 1.0).unwrap();
        assert!(ok, "the same line, other noise: {q}");
        let (q, ok) = joint_between(&line(9.0, 16.0, 1.0), &line(9.0, 12.0, -1.0), 1.0).unwrap();
        assert!(!ok, "slopes 16 and 12 with scatter 0.4: {q}");
        // A line in units of d against the same bed measured in units of 0.5 d:
        // lambda doubles, and so does g_s, so the intercept doubles and the slope stays.
        let half = line(18.0, 16.0, -1.0);
        assert!(joint_between(&half, &line(9.0, 16.0, 1.0), 0.5).unwrap().1, "the same law, rescaled");
        assert!(!joint_between(&half, &line(9.0, 16.0, 1.0), 1.0).unwrap().1, "not without the rescaling");
    }

    /// The power at no shift is the test's own 5 %, it grows with the shift, and
    /// it matches a simulation of the same test.
    #[test]
    fn the_joint_power_is_the_false_alarm_rate_at_no_shift_and_matches_a_simulation() {
        use rand::{RngExt, SeedableRng};
        let xs: Vec<f64> = (0..12).map(|i| 0.5 + 0.2 * i as f64).collect();
        let noise = [0.5, -0.4, 0.3, -0.6, 0.2, 0.4, -0.3, -0.1, 0.6, -0.5, 0.1, -0.2];
        let f =
            Fit::of(&xs.iter().zip(noise).map(|(x, e)| (*x, 9.0 + 16.0 * x + 3.0 * e)).collect::<Vec<_>>())
                .unwrap();
        assert!((joint_between_power(&f, &f, 1.0, 0.0) - 0.05).abs() < 1e-3);
        let (p10, p20) = (joint_between_power(&f, &f, 1.0, 0.1), joint_between_power(&f, &f, 1.0, 0.2));
        assert!(p10 > 0.05 && p20 > p10, "{p10} {p20}");
        // Simulated: draws of the difference from N(shift, C), C = 2 f's covariance.
        let c = sum(f.covariance(), f.covariance());
        let (l00, l10) = (c[0][0].sqrt(), c[1][0] / c[0][0].sqrt());
        let l11 = (c[1][1] - l10 * l10).sqrt();
        let centroid = f.design.1 / f.design.0;
        let shift = 0.1 * f.slope;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut z = || {
            let (u, v): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let draws = 40_000;
        let hits = (0..draws)
            .filter(|_| {
                let (a, b) = (z(), z());
                let d = (-shift * centroid + l00 * a, shift + l10 * a + l11 * b);
                quadratic(d, c) > CHI2_2_95
            })
            .count();
        let simulated = hits as f64 / draws as f64;
        assert!((simulated - p10).abs() < 0.01, "simulated {simulated}, computed {p10}");
    }
}
