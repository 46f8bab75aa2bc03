//! Fig. 2 read at one fixed Gamma (`fig2-gamma2`): one protocol for the three
//! cases, each measured line tested against each of the paper's (its slope, and
//! its level at the data's centroid) with the power of each test against a
//! stated alternative, and the trend of alpha with gamma as a verdict of its own.
//!
//! The tests use our fits' own standard errors only: no scatter is assumed for
//! the paper, whose fits come from single runs it does not give.

use super::fig2::{PAPER_FITS, PAPER_UNSTABLE_I, lambda_series, reading};
use super::{read_rows, render, wave_length, write_csv};
use crate::io::plot;
use crate::observe::statistics::student_t_quantile;
use rand::{RngExt, SeedableRng};
use serde_json::json;
use statrs::distribution::{ContinuousCDF, Normal};
use std::fmt::Write as _;
use std::path::Path;

pub const FIXED: &str = "fig2-gamma2";
/// The Gamma its sweep file sets for every run (`[set] accel`).
const GAMMA: f64 = 2.0;
/// False-alarm rate of every test here, two-sided.
const ALPHA: f64 = 0.05;
/// Below this power an "agrees" is reported as inconclusive.
pub(super) const POWER_NEEDED: f64 = 0.8;
/// The alternatives each test states its power against.
pub(super) const SLOPE_OFF: f64 = 0.2;
const LEVEL_SHIFT: f64 = 5.0;
/// Draws of the power simulation (its own standard error is below 0.5 %).
const DRAWS: usize = 10_000;
/// The paper's cases, by their fit names in [`PAPER_FITS`].
const CASES: [&str; 3] = ["I", "II", "III"];

/// A two-sided t-test of an estimate against a value, with its power.
#[derive(Debug, Clone, Copy)]
pub struct Tested {
    pub t: f64,
    pub rejects: bool,
    /// The probability the test rejects the null when the truth is the
    /// alternative's distance from it.
    pub power: f64,
}

impl Tested {
    pub fn of(estimate: f64, se: f64, df: f64, null: f64, shift: f64) -> Tested {
        let t = (estimate - null) / se;
        let rejects = !(t.abs() <= student_t_quantile(1.0 - ALPHA / 2.0, df));
        Tested { t, rejects, power: power(se, df, shift) }
    }

    /// Disagrees when it rejects; agrees only when it could have rejected the
    /// alternative with at least [`POWER_NEEDED`]; inconclusive otherwise. A
    /// statistic that is not a number is a disagreement.
    pub fn verdict(&self) -> &'static str {
        if self.rejects || !self.t.is_finite() {
            "**disagrees**"
        } else if self.power >= POWER_NEEDED {
            "**agrees**"
        } else {
            "inconclusive"
        }
    }

    pub(super) fn text(&self) -> String {
        format!("{} (t = {:.2}, power {:.0} %)", self.verdict(), self.t, 100.0 * self.power)
    }
}

/// The probability that the two-sided t-test at [`ALPHA`] rejects its null when
/// the truth is `shift` from it: the estimate drawn from N(shift, se^2), its
/// standard error from se^2 chi^2_df / df (the chi-square as the sum of df
/// squared normals), by seeded simulation.
pub fn power(se: f64, df: f64, shift: f64) -> f64 {
    if !(se > 0.0 && df >= 1.0 && shift.is_finite()) {
        return f64::NAN;
    }
    let crit = student_t_quantile(1.0 - ALPHA / 2.0, df);
    let normal = Normal::new(0.0, 1.0).expect("the standard normal");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1996);
    let mut z = || normal.inverse_cdf(rng.random::<f64>().clamp(1e-300, 1.0 - 1e-16));
    let k = df.round() as usize;
    let hits = (0..DRAWS)
        .filter(|_| {
            let estimate = shift + se * z();
            let chi2: f64 = (0..k).map(|_| z().powi(2)).sum();
            let s = se * (chi2 / k as f64).sqrt();
            (estimate / s).abs() > crit
        })
        .count();
    hits as f64 / DRAWS as f64
}

/// A measured line against a paper line: its slope, and its level at the
/// centroid of its g_s (where the line's uncertainty is least and uncorrelated
/// with the slope's).
pub(super) struct Against {
    pub(super) slope: Tested,
    pub(super) level: Tested,
}

pub(super) fn against(fit: &super::fit::Fit, paper: (f64, f64)) -> Against {
    let df = (fit.n - 2) as f64;
    let centroid = fit.design.1 / fit.design.0;
    let level = fit.intercept + fit.slope * centroid;
    Against {
        slope: Tested::of(fit.slope, fit.se_slope, df, paper.1, SLOPE_OFF * paper.1),
        level: Tested::of(
            level,
            (fit.s2 / fit.design.0).sqrt(),
            df,
            paper.0 + paper.1 * centroid,
            LEVEL_SHIFT,
        ),
    }
}

/// The trend: each step of alpha between the paper's cases against the paper's
/// step, and whether the measurement could tell the paper's step from no step.
pub(super) fn trend(fit_of: &dyn Fn(&str) -> Option<super::fit::Fit>) -> Vec<serde_json::Value> {
    let mut steps = Vec::new();
    for pair in [("I", "II"), ("II", "III")] {
        let (Some(a), Some(b)) = (fit_of(pair.0), fit_of(pair.1)) else { continue };
        let step = b.slope - a.slope;
        let se = (a.se_slope.powi(2) + b.se_slope.powi(2)).sqrt();
        let df = (a.n.min(b.n) - 2) as f64;
        let paper = paper_line(pair.1).1 - paper_line(pair.0).1;
        let t = Tested::of(step, se, df, paper, paper);
        steps.push(json!({
            "step": format!("alpha_{} - alpha_{}", pair.1, pair.0),
            "measured": format!("{step:+.1} ± {se:.1}"),
            "paper": format!("{paper:+.1}"),
            "verdict": t.text(),
        }));
    }
    steps
}

pub(super) fn paper_line(case: &str) -> (f64, f64) {
    let p = PAPER_FITS.iter().find(|p| p.0 == case).expect("a paper case");
    (p.2, p.3)
}

/// The fixed-Gamma reading: its runs' fits, where its sweep has results.
/// Read once, for this section and for Eq. (9)'s sizes.
pub struct Fixed {
    pub rows: Vec<crate::study::sweep::SweepResult>,
    pub reading: super::fig2::Reading,
}

pub fn fixed_reading(out: &Path) -> Option<Fixed> {
    read_rows(out, FIXED)
        .map(|rows| Fixed { reading: reading(&rows, Some(PAPER_UNSTABLE_I), &wave_length), rows })
}

/// The section on the fixed-Gamma reading.
pub fn section(out: &Path, fixed: Option<&Fixed>) -> anyhow::Result<String> {
    let Some(Fixed { rows, reading: r }) = fixed else {
        return render("fixed_gamma", json!({ "found": false, "sweep": FIXED }));
    };
    let fit_of = |case: &str| r.fits.iter().find(|f| f.0 == case).and_then(|f| f.2);
    let mut csv = String::from("case,runs,lambda_s0,se_lambda_s0,alpha,se_alpha\n");
    let mut fits = Vec::new();
    for case in CASES.iter().copied().chain(["I (all points)"]) {
        let Some(f) = fit_of(case) else {
            fits.push(json!({ "case": case, "fit": null }));
            continue;
        };
        writeln!(csv, "{case},{},{},{},{},{}", f.n, f.intercept, f.se_intercept, f.slope, f.se_slope)?;
        let own = PAPER_FITS.iter().any(|p| p.0 == case).then(|| against(&f, paper_line(case)));
        fits.push(json!({
            "case": case,
            "fit": f.with_errors(),
            "runs": f.n,
            "paper": own.as_ref().map(|_| { let p = paper_line(case); format!("{} + {} g", p.0, p.1) }),
            "slope": own.as_ref().map(|a| a.slope.text()),
            "level": own.as_ref().map(|a| a.level.text()),
        }));
    }
    write_csv(out, "fig2_gamma2_fits.csv", &csv)?;
    // Each measured case against each of the paper's lines.
    let mut matrix = Vec::new();
    for case in CASES {
        let cells: Vec<String> = CASES
            .iter()
            .map(|line| match fit_of(case) {
                Some(f) => {
                    let a = against(&f, paper_line(line));
                    format!("slope {}; level {}", a.slope.verdict(), a.level.verdict())
                }
                None => "no fit".to_string(),
            })
            .collect();
        matrix.push(json!({ "case": case, "cells": cells }));
    }
    let trend = trend(&fit_of);
    // The cut's uncertainty carried into the slopes: the same reading with the
    // cut at the antimode recomputed on all evidence now (0.23), with none
    // (every significant pattern), and above the committed one.
    let cut = super::detector::detector().contrast_cut;
    let recomputed = super::detector::recomputed_cut(out).0;
    let mut at_cuts = vec![0.0];
    at_cuts.extend(recomputed.into_iter().flat_map(|a| [a, 2.0 * cut - a]));
    at_cuts.push(cut);
    let cuts: Vec<serde_json::Value> = at_cuts
        .into_iter()
        .map(|c| {
            let at = |r: &crate::study::sweep::SweepResult| {
                (r.row.status == crate::study::sweep::Status::Ok
                    && r.row.wave_contrast.is_some_and(|w| w >= c))
                .then_some(r.row.wave_wavelength)
                .flatten()
            };
            let r = reading(rows, Some(PAPER_UNSTABLE_I), &at);
            let slopes: Vec<String> = CASES
                .iter()
                .map(|case| match r.fits.iter().find(|f| f.0 == *case).and_then(|f| f.2) {
                    Some(f) => format!("{:.1} ± {:.1} ({} runs)", f.slope, f.se_slope, f.n),
                    None => "no fit".into(),
                })
                .collect();
            json!({ "cut": format!("{c:.2}"), "committed": c == cut, "slopes": slopes })
        })
        .collect();
    let mut series = lambda_series(r);
    series.retain(|s| !s.label.contains("all points"));
    let png = out.join("fig2_gamma2.png");
    let plotted = plot::png(&png, (1100, 560), |area| {
        let axes = ("g_s / (2 pi)^2", "lambda / d");
        let title =
            "Fig. 2 at Gamma = 2.0: lambda vs g_s, measured (points, fits) and the paper's lines (thin)";
        plot::xy_chart(area, title, axes, (0.4, 2.6), (0.0, 70.0), &series);
    });
    if let Err(e) = &plotted {
        eprintln!("warning: {e:#}; the report goes on without fig2_gamma2.png");
    }
    render(
        "fixed_gamma",
        json!({
            "found": true, "sweep": FIXED, "gamma": GAMMA, "points": r.point_rows(), "fits": fits,
            "matrix": matrix, "trend": trend, "plot": plotted.is_ok(), "cuts": cuts,
            "alpha": ALPHA, "power_needed": POWER_NEEDED, "slope_off": SLOPE_OFF, "level_shift": LEVEL_SHIFT,
        }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The simulated power matches the normal approximation where the t's tails
    /// no longer matter, and is the false-alarm rate with no shift.
    #[test]
    fn the_power_is_what_the_normal_approximation_gives_at_many_degrees_of_freedom() {
        let z = 1.959964;
        let normal = Normal::new(0.0, 1.0).unwrap();
        for delta in [1.0, 2.0, 2.8, 4.0] {
            let expected = normal.cdf(delta - z) + normal.cdf(-delta - z);
            let got = power(1.0, 200.0, delta);
            assert!((got - expected).abs() < 0.02, "delta {delta}: {got} against {expected}");
        }
        assert!((power(1.0, 30.0, 0.0) - ALPHA).abs() < 0.01);
    }

    /// A slope 20 % off with a small error disagrees; the paper's own agrees;
    /// with a large error the same test is inconclusive, not an agreement.
    #[test]
    fn a_verdict_rejects_a_wrong_slope_and_says_inconclusive_without_power() {
        let paper = 16.3;
        assert_eq!(Tested::of(1.2 * paper, 0.5, 60.0, paper, SLOPE_OFF * paper).verdict(), "**disagrees**");
        let right = Tested::of(paper, 0.5, 60.0, paper, SLOPE_OFF * paper);
        assert!(right.power > 0.99 && right.verdict() == "**agrees**", "{right:?}");
        let vague = Tested::of(paper, 3.0, 60.0, paper, SLOPE_OFF * paper);
        assert!(vague.power < 0.8 && vague.verdict() == "inconclusive", "{vague:?}");
        assert_eq!(Tested::of(f64::NAN, 0.5, 60.0, paper, 3.0).verdict(), "**disagrees**");
    }
}
