//! The rules of the suite's verdicts beside exactness's own: the engines'
//! control, the floor factor's check and an absolute bound, each a function of
//! the distances measured, so that each can be shown failing.

use crate::observe::statistics::estimate;
use statrs::distribution::{ContinuousCDF, StudentsT};

/// The engines' control: native's log distance from LIGGGHTS less the
/// control's (unsorted LAMMPS), per start. Native is no farther when the mean
/// is not above zero at 1 % one-sided (Student's t over the starts): (t, its
/// bound, agrees). Fewer than two starts, or a NaN, never agree.
pub(super) fn control_verdict(versus: &[f64]) -> anyhow::Result<(f64, f64, bool)> {
    if versus.len() < 2 {
        return Ok((f64::NAN, f64::NAN, false));
    }
    let v = estimate(versus);
    let t = v.mean / v.se;
    let t_crit =
        StudentsT::new(0.0, 1.0, (versus.len() - 1) as f64).map_err(anyhow::Error::msg)?.inverse_cdf(0.99);
    Ok((t, t_crit, t <= t_crit))
}

/// The floor factor's check over further starts: unsorted LAMMPS against
/// LAMMPS, in one-ulp floors, at every dump, must stay within the factor that
/// law's exactness case calibrated at its one start: (worst, median, covered).
/// A NaN ratio is the worst there is; no dump, or no factor, covers nothing.
pub(super) fn floor_factor_verdict(reordered: &[f64], factor: f64) -> (f64, f64, bool) {
    let worst = reordered.iter().fold(0.0f64, |w, r| if r.is_nan() { f64::INFINITY } else { w.max(*r) });
    let mut sorted = reordered.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN);
    (worst, median, !reordered.is_empty() && factor.is_finite() && worst <= factor)
}

/// An exactness case's absolute bound: the last distance below it, where one is set.
pub(super) fn within_bound(last: f64, bound: Option<f64>) -> bool {
    bound.is_none_or(|b| last < b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The engines' control, shown failing: native 1.3x farther from LIGGGHTS
    /// than the control at every start disagrees; the measured 1.27x spread as
    /// the quick suite's starts were, and a NaN, are told apart.
    #[test]
    fn the_engines_control_fails_when_native_is_farther_at_every_start() {
        let farther: Vec<f64> =
            [1.31, 1.29, 1.33, 1.28, 1.30, 1.32, 1.27, 1.30].iter().map(|r: &f64| r.ln()).collect();
        let (t, bound, ok) = control_verdict(&farther).unwrap();
        assert!(!ok && t > bound, "t {t} bound {bound}");
        let scattered: Vec<f64> =
            [2.1, 0.6, 1.5, 0.8, 1.9, 0.7, 1.2, 0.9].iter().map(|r: &f64| r.ln()).collect();
        assert!(control_verdict(&scattered).unwrap().2, "a ratio within its scatter agrees");
        assert!(!control_verdict(&[0.1, f64::NAN, 0.2]).unwrap().2, "a NaN never agrees");
        assert!(!control_verdict(&[0.1]).unwrap().2, "one start decides nothing");
    }

    /// The floor factor's verdict, shown failing: a reordered run past the
    /// factor at one dump, a NaN, no dump at all, or no factor calibrated.
    #[test]
    fn the_floor_factor_fails_beyond_its_factor_or_on_nan() {
        assert_eq!(floor_factor_verdict(&[1.0, 15.45, 3.0], 100.0), (15.45, 3.0, true));
        assert!(!floor_factor_verdict(&[1.0, 100.5, 3.0], 100.0).2);
        assert!(!floor_factor_verdict(&[1.0, f64::NAN], 100.0).2);
        assert!(!floor_factor_verdict(&[], 100.0).2);
        assert!(!floor_factor_verdict(&[1.0, 3.0], f64::NAN).2);
    }

    /// The absolute bound, shown failing: a last distance at or above it, or a NaN.
    #[test]
    fn the_absolute_bound_fails_at_or_above_it() {
        assert!(within_bound(9e-7, Some(1e-6)) && within_bound(1.0, None));
        assert!(!within_bound(1e-6, Some(1e-6)) && !within_bound(f64::NAN, Some(1e-6)));
    }
}
