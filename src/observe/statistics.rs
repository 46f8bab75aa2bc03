//! Estimates over independent samples (seeds) and the tests that compare them.

use statrs::distribution::{ContinuousCDF, StudentsT};

/// Mean and standard error over independent samples (seeds).
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Estimate {
    pub mean: f64,
    pub se: f64,
    /// Number of samples (seeds).
    pub n: usize,
}

impl Estimate {
    /// A bin no sample reached (a phase never sampled): absent, not zero.
    pub const ABSENT: Estimate = Estimate { mean: f64::NAN, se: f64::NAN, n: 0 };
}

/// Mean and standard error of `xs`; a non-finite value makes both NaN (it is
/// never dropped).
pub fn estimate(xs: &[f64]) -> Estimate {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var =
        if xs.len() > 1 { xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { f64::NAN };
    Estimate { mean, se: (var / n).sqrt(), n: xs.len() }
}

/// One metric compared between two ensembles.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Comparison {
    pub metric: String,
    /// How the tolerance is set.
    pub tolerance: String,
    pub native: Vec<Estimate>,
    pub engine: Vec<Estimate>,
    /// Largest |difference| / (combined standard error) over the bins.
    pub worst_z: f64,
    pub threshold: f64,
    pub agree: bool,
    /// Per compared bin, the smallest change, relative to the bin's mean, that
    /// the comparison detects with 80 % probability at its false-alarm rate.
    pub detectable: Vec<f64>,
}

impl Comparison {
    /// The detectable change over the bins: the smallest (a change of every bin
    /// by that much is caught at least as often, since the family fails when any
    /// bin does), the median (a change of one bin alone) and the largest; None
    /// when no bin has a spread.
    pub fn power(&self) -> Option<(f64, f64, f64)> {
        let mut d: Vec<f64> = self.detectable.clone();
        d.sort_by(f64::total_cmp);
        let median = *d.get(d.len() / 2)?;
        Some((d[0], median, d[d.len() - 1]))
    }

    /// [`Comparison::power`] in words.
    pub fn power_text(&self) -> String {
        match self.power() {
            None => "no spread".to_string(),
            Some((lo, _, _)) if self.detectable.len() == 1 => format!("{:.1} %", 100.0 * lo),
            Some((lo, median, hi)) => format!(
                "{:.1} % in every bin; {:.1} % in one bin alone (median of {}, up to {:.1} %)",
                100.0 * lo,
                100.0 * median,
                self.detectable.len(),
                100.0 * hi
            ),
        }
    }
}

/// One bin of a comparison.
enum Bin {
    /// Neither ensemble reached it.
    Absent,
    /// The same value without spread on both sides: it agrees and tells nothing
    /// (it does not widen the Bonferroni bound).
    Identical,
    /// Welch's t of the difference, its degrees of freedom (Welch-Satterthwaite)
    /// and the standard error of the difference (infinite for a non-finite bin).
    Test(f64, f64, f64),
}

/// Welch's test of a difference of two estimates. A non-finite estimate, or a
/// bin only one ensemble reached, is an infinite t: a disagreement, never dropped.
fn welch(a: &Estimate, b: &Estimate) -> Bin {
    if a.n == 0 && b.n == 0 {
        return Bin::Absent;
    }
    let (va, vb) = (a.se * a.se, b.se * b.se);
    let se = (va + vb).sqrt();
    if ![a.mean, b.mean, se].iter().all(|v| v.is_finite()) {
        return Bin::Test(f64::INFINITY, 1e6, f64::INFINITY);
    }
    if se > 0.0 {
        let dof = (va + vb).powi(2) / (va * va / (a.n as f64 - 1.0) + vb * vb / (b.n as f64 - 1.0));
        Bin::Test((a.mean - b.mean).abs() / se, dof, se)
    } else if a.mean == b.mean {
        Bin::Identical
    } else {
        Bin::Test(f64::INFINITY, 1e6, 0.0)
    }
}

/// The quantile of Student's t at probability `p` > 1/2, by bisection on its CDF
/// (statrs's own inverse does not always converge for fractional dof).
pub fn student_t_quantile(p: f64, dof: f64) -> f64 {
    let Ok(t) = StudentsT::new(0.0, 1.0, dof.clamp(1.0, 1e6)) else { return f64::INFINITY };
    let (mut lo, mut hi) = (0.0, 1e6);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t.cdf(mid) < p { lo = mid } else { hi = mid }
    }
    hi
}

/// Compare per-bin estimates. Each bin's difference is a Welch t-test (the
/// standard errors come from few seeds, so the statistic has Student's tails);
/// the family passes when no bin is beyond the two-sided Bonferroni bound for
/// false-alarm rate `alpha` shared by all its bins. The reported bound is that of
/// the worst bin.
pub fn compare(metric: &str, native: Vec<Estimate>, engine: Vec<Estimate>, alpha: f64) -> Comparison {
    let bins: Vec<Bin> = native.iter().zip(&engine).map(|(a, b)| welch(a, b)).collect();
    let mut tests: Vec<(f64, f64)> = bins
        .iter()
        .filter_map(|b| if let Bin::Test(t, dof, _) = b { Some((*t, *dof)) } else { None })
        .collect();
    let identical = bins.iter().any(|b| matches!(b, Bin::Identical));
    // Nothing compared (no bins, none reached, or bins that do not pair up) is
    // no agreement.
    if (tests.is_empty() && !identical) || native.len() != engine.len() {
        tests.push((f64::INFINITY, 1e6));
    }
    let k = tests.len().max(1) as f64;
    // The two-sided quantile of Student's t at 1 - alpha/(2k).
    let bound = |dof: f64| student_t_quantile(1.0 - alpha / (2.0 * k), dof);
    // The worst bin is the one furthest beyond its own bound.
    let (worst_z, threshold) = tests
        .iter()
        .map(|&(t, dof)| (t, bound(dof)))
        .max_by(|a, b| (a.0 / a.1).total_cmp(&(b.0 / b.1)))
        .unwrap_or((0.0, bound(1e6)));
    // A shift of (bound + t_0.8) standard errors is beyond the bound in 80 % of
    // draws (the far tail, below 1e-4 here, is left out).
    let detectable = bins
        .iter()
        .zip(&native)
        .filter_map(|(bin, a)| match bin {
            Bin::Test(_, dof, se) if se.is_finite() && *se > 0.0 => {
                Some((bound(*dof) + student_t_quantile(0.8, *dof)) * se / a.mean.abs())
            }
            _ => None,
        })
        .collect();
    let tolerance = format!(
        "Welch t per bin within the two-sided Bonferroni bound over {k} bin(s) at false-alarm rate \
         {alpha:.1e}"
    );
    Comparison {
        metric: metric.to_string(),
        tolerance,
        native,
        engine,
        worst_z,
        threshold,
        agree: worst_z <= threshold,
        detectable,
    }
}

/// The antimode of a sample with two groups: the lowest point of its Gaussian
/// kernel density (Silverman's bandwidth, 0.9 min(SD, IQR / 1.34) n^(-1/5))
/// between its two highest modes, on a grid of 1000 steps over the sample's range;
/// None for fewer than 10 values or a density with one mode.
pub fn antimode(xs: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if v.len() < 10 {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    let e = estimate(&v);
    let sd = e.se * n.sqrt();
    let iqr = v[(0.75 * n) as usize] - v[(0.25 * n) as usize];
    let h = 0.9 * sd.min(iqr / 1.34) * n.powf(-0.2);
    if !(h > 0.0) {
        return None;
    }
    let (lo, hi) = (v[0], v[v.len() - 1]);
    let grid: Vec<f64> = (0..=1000).map(|k| lo + (hi - lo) * k as f64 / 1000.0).collect();
    let density: Vec<f64> =
        grid.iter().map(|x| v.iter().map(|xi| (-0.5 * ((x - xi) / h).powi(2)).exp()).sum()).collect();
    let mut modes: Vec<usize> = (1..grid.len() - 1)
        .filter(|&k| density[k] > density[k - 1] && density[k] >= density[k + 1])
        .collect();
    if modes.len() < 2 {
        return None;
    }
    modes.sort_by(|a, b| density[*b].total_cmp(&density[*a]));
    let (a, b) = (modes[0].min(modes[1]), modes[0].max(modes[1]));
    (a..=b).min_by(|x, y| density[*x].total_cmp(&density[*y])).map(|k| grid[k])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_antimode_lies_between_two_groups_and_one_group_has_none() {
        let two: Vec<f64> = (0..40)
            .map(|i| if i % 2 == 0 { 0.1 + 0.001 * i as f64 } else { 0.6 - 0.001 * i as f64 })
            .collect();
        let a = antimode(&two).unwrap();
        assert!(a > 0.2 && a < 0.5, "{a}");
        let one: Vec<f64> = (0..40).map(|i| 0.3 + 0.001 * i as f64).collect();
        assert_eq!(antimode(&one), None);
        assert_eq!(antimode(&[0.1, 0.9]), None);
    }

    #[test]
    fn estimates_and_comparisons() {
        let a = estimate(&[1.0, 2.0, 3.0, 4.0]);
        assert!((a.mean - 2.5).abs() < 1e-15);
        assert!((a.se - (5.0f64 / 3.0 / 4.0).sqrt()).abs() < 1e-15);
        let same = compare("x", vec![a], vec![estimate(&[1.5, 2.5, 3.5, 2.5])], 0.01);
        assert!(same.agree);
        let far = compare("x", vec![a], vec![estimate(&[11.0, 12.0, 13.0, 14.0])], 0.01);
        assert!(!far.agree);
        // A NaN, a bin one side never reached, or nothing to compare never agrees.
        let nan = compare("x", vec![a], vec![estimate(&[1.0, f64::NAN, 3.0, 2.0])], 0.01);
        assert!(!nan.agree && nan.worst_z.is_infinite());
        assert!(!compare("x", vec![a], vec![Estimate::ABSENT], 0.01).agree);
        assert!(!compare("x", vec![], vec![], 0.01).agree);
        assert!(!compare("x", vec![a, a], vec![a], 0.01).agree);
        // A bin neither reached is not a bin; the others decide.
        assert!(compare("x", vec![a, Estimate::ABSENT], vec![a, Estimate::ABSENT], 0.01).agree);
        assert!(!compare("x", vec![Estimate::ABSENT], vec![Estimate::ABSENT], 0.01).agree);
        let zero = estimate(&[0.0, 0.0, 0.0]);
        assert!(compare("x", vec![zero], vec![zero], 0.01).agree);
        // Two ensembles of 8 with equal spread: Welch's dof is 14, and the bound for
        // one bin at 1 % is Student's 0.995 quantile, 2.98 (a normal would say 2.58).
        let e8 = estimate(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]);
        let one = compare("x", vec![e8], vec![e8], 0.01);
        assert!((one.threshold - 2.977).abs() < 0.01, "{}", one.threshold);
        // 200 bins share the rate: the bound rises.
        let many = compare("p", vec![e8; 200], vec![e8; 200], 0.01);
        assert!(many.threshold > 5.0, "{}", many.threshold);
    }

    #[test]
    fn the_stated_power_is_the_detection_rate_of_a_change_of_that_size() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        // Box-Muller: a standard normal from two uniforms.
        let mut normal = || {
            let (u, v): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let (mean, sd, seeds, alpha) = (10.0, 1.0, 8, 0.01);
        let mut draw =
            |shift: f64| estimate(&(0..seeds).map(|_| mean + shift + sd * normal()).collect::<Vec<_>>());
        // The change stated for ensembles with the true spread: Welch's dof is 14.
        let t = |p: f64| student_t_quantile(p, 14.0);
        let stated = (t(1.0 - alpha / 2.0) + t(0.8)) * sd * (2.0 / seeds as f64).sqrt() / mean;
        let trials = 4000;
        let (mut caught, mut said) = (0, Vec::new());
        for _ in 0..trials {
            let c = compare("x", vec![draw(0.0)], vec![draw(stated * mean)], alpha);
            caught += usize::from(!c.agree);
            said.push(c.detectable[0]);
        }
        let rate = caught as f64 / trials as f64;
        // 80 % within 5 binomial standard errors (0.6 %) plus 2 % for the
        // normal approximation of the noncentral t.
        assert!((rate - 0.8).abs() < 5.0 * (0.8f64 * 0.2 / trials as f64).sqrt() + 0.02, "{rate}");
        said.sort_by(f64::total_cmp);
        let median = said[trials / 2];
        assert!((median / stated - 1.0).abs() < 0.1, "stated {stated}, reported median {median}");
    }
}
