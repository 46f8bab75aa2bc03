//! Straight-line fits of lambda against g_s (Eq. 6) and their verdicts
//! against the paper's coefficients.

use crate::observe::statistics::student_t_quantile;

/// A 95 % interval wider than this fraction of the paper's value decides nothing.
pub const INCONCLUSIVE: f64 = 0.5;

/// lambda = lambda0 + alpha x by least squares, with standard errors.
#[derive(Debug, Clone, Copy)]
pub struct Fit {
    pub intercept: f64,
    pub slope: f64,
    pub se_intercept: f64,
    pub se_slope: f64,
    pub n: usize,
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
        Some(Fit { intercept, slope, se_intercept, se_slope: (s2 / sxx).sqrt(), n })
    }
    /// Half-width of the 95 % confidence interval for an estimate with this SE.
    pub fn ci(&self, se: f64) -> f64 {
        student_t_quantile(0.975, (self.n - 2) as f64) * se
    }
}

/// "agrees" when the paper's value is inside our interval, else by how much it is
/// off; "inconclusive" when the interval is too wide to tell.
pub fn verdict(paper: f64, ours: f64, half: f64) -> String {
    if half > INCONCLUSIVE * paper.abs() && (ours - paper).abs() <= half {
        format!(
            "inconclusive (interval ±{half:.1} wider than {:.0} % of the paper's value)",
            100.0 * INCONCLUSIVE
        )
    } else if (ours - paper).abs() <= half {
        "**agrees**".to_string()
    } else {
        format!(
            "**disagrees**: off by {:+.2} ({:.1}x the half-width)",
            ours - paper,
            (ours - paper).abs() / half
        )
    }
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
    }
}
