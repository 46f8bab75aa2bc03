//! The wave detector: its two tests, checked on beds that cannot have waves, the
//! paper's no-wave case gamma = 1 on the Fig. 2 bed, and how the fits of the
//! first campaign moved with the contrast cut it used.

use super::fig2::{PAPER_UNSTABLE_I, reading};
use super::{G, read_rows, render};
use crate::observe::null_surfaces::{self, KINDS};
use crate::observe::statistics::antimode;
use crate::observe::surface::{ALPHA, Detector, MIN_HEAPS, PERMUTATIONS, SHUFFLES};
use crate::study::sweep::{Status, SweepResult};
use rayon::prelude::*;
use serde::Serialize;
use serde_json::json;
use statrs::distribution::{Beta, Binomial, ContinuousCDF, DiscreteCDF};
use std::fmt::Write as _;
use std::path::Path;

/// The onset search of Fig. 2's bed, and the readings made from it: the runs
/// whose contrasts the cut is derived from.
pub const ONSET_FIG2: &str = "onset-fig2";
pub const NEAR_ONSET: &str = "fig2-near-onset";

/// The cut's derivation redone on every evidence contrast now on disk: the
/// antimode, and how many contrasts it rests on.
pub fn recomputed_cut(out: &Path) -> (Option<f64>, usize) {
    let contrasts: Vec<f64> = [ONSET_FIG2, NEAR_ONSET]
        .iter()
        .filter_map(|s| read_rows(out, s))
        .flatten()
        .filter_map(|r| r.row.wave_contrast)
        .collect();
    (antimode(&contrasts), contrasts.len())
}

/// Synthetic surfaces without waves per kind: a rate of 5 % is measured to
/// within 1 % (its binomial standard error).
pub const NULL_SURFACES: u64 = 500;
const NULLS_CSV: &str = "detector_nulls.csv";

/// The tests' evidence on every synthetic surface without waves, into
/// `detector_nulls.csv` (kept once complete: the surfaces are seeded).
pub fn measure_nulls(out: &Path) -> anyhow::Result<()> {
    if read_nulls(out).is_some_and(|rows| rows.len() as u64 == NULL_SURFACES * KINDS.len() as u64) {
        return Ok(());
    }
    let surfaces: Vec<(&str, u64)> =
        KINDS.iter().flat_map(|k| (0..NULL_SURFACES).map(move |i| (*k, i))).collect();
    let found: Vec<(&str, u64, Option<f64>)> =
        surfaces.into_par_iter().map(|(k, i)| (k, i, null_surfaces::evidence(k, i).contrast)).collect();
    let mut csv = String::from("kind,index,evidence_contrast\n");
    for (k, i, c) in found {
        let _ = writeln!(csv, "{k},{i},{}", c.map_or(String::new(), |c| c.to_string()));
    }
    super::write_csv(out, NULLS_CSV, &csv)
}

/// The synthetic surfaces' rows: kind and evidence contrast (None: no evidence).
fn read_nulls(out: &Path) -> Option<Vec<(String, Option<f64>)>> {
    let mut reader = csv::Reader::from_path(out.join(NULLS_CSV)).ok()?;
    let rows: Vec<(String, Option<f64>)> =
        reader.records().map_while(Result::ok).map(|r| (r[0].to_string(), r[2].parse().ok())).collect();
    (!rows.is_empty()).then_some(rows)
}

/// k alarms in n runs against a stated rate: the measured rate, its exact
/// (Clopper-Pearson) 95 % interval, and the chance of k or more at the stated rate.
fn rate(k: usize, n: usize, stated: f64) -> serde_json::Value {
    let (kf, nf) = (k as f64, n as f64);
    let lower =
        if k == 0 { 0.0 } else { Beta::new(kf, nf - kf + 1.0).map_or(f64::NAN, |b| b.inverse_cdf(0.025)) };
    let upper =
        if k == n { 1.0 } else { Beta::new(kf + 1.0, nf - kf).map_or(f64::NAN, |b| b.inverse_cdf(0.975)) };
    let at_least =
        if k == 0 { 1.0 } else { Binomial::new(stated, n as u64).map_or(f64::NAN, |b| b.sf(k as u64 - 1)) };
    json!({
        "k": k, "n": n,
        "rate": format!("{:.3}", kf / nf),
        "interval": format!("{:.3}-{:.3}", lower, upper),
        "p": format!("{at_least:.2e}"),
        // Exceeds the stated rate when k or more would happen at it less than 1 % of the time.
        "exceeds": at_least < 0.01,
    })
}

/// The onset file whose wave rule every section reads runs with: the one
/// source of the contrast cut.
const RULE_FILE: &str = include_str!("../../sweeps/paper/onset-fig2.toml");

/// The detector of the committed Fig. 2 onset search.
pub fn detector() -> Detector {
    static RULE: std::sync::OnceLock<Detector> = std::sync::OnceLock::new();
    *RULE.get_or_init(|| {
        let table: toml::Table = toml::from_str(RULE_FILE).expect("the committed onset file parses");
        let cut = table.get("onset").and_then(|o| o.get("contrast_cut")).and_then(toml::Value::as_float);
        Detector { contrast_cut: cut.expect("the committed onset file states its contrast cut") }
    })
}

/// Whether a run of the current campaign shows waves.
pub fn waves(r: &SweepResult) -> bool {
    r.row.status == Status::Ok && detector().waves(r.row.wave_contrast)
}

#[derive(Serialize)]
struct NullRow {
    point: String,
    runs: usize,
    detected: usize,
    contrast: String,
}

#[derive(Serialize)]
struct CutRow {
    cut: String,
    fits: Vec<String>,
}

pub fn section(out: &Path) -> anyhow::Result<String> {
    let points = |rows: &[SweepResult], label: &dyn Fn(&SweepResult) -> String| -> Vec<NullRow> {
        let mut keys: Vec<String> = rows.iter().map(label).collect();
        keys.dedup();
        keys.into_iter()
            .map(|k| {
                let rs: Vec<&SweepResult> = rows.iter().filter(|r| label(r) == k).collect();
                let c: Vec<String> =
                    rs.iter().map(|r| r.row.contrast.map_or("-".into(), |c| format!("{c:.2}"))).collect();
                NullRow {
                    point: k,
                    runs: rs.len(),
                    detected: rs.iter().filter(|r| waves(r)).count(),
                    contrast: c.join(", "),
                }
            })
            .collect()
    };
    let still = read_rows(out, "null-still");
    let still_rows = still.as_ref().map(|rows| {
        points(rows, &|r: &SweepResult| {
            format!(
                "gamma = {}, g_s = {}",
                r.label("gamma_n+gamma_s").unwrap_or("-"),
                r.label(G).unwrap_or("-")
            )
        })
    });
    let still_detected = still.as_ref().map(|rows| (rows.iter().filter(|r| waves(r)).count(), rows.len()));
    // The two tests alone on the still beds, and what their doubling test saw:
    // the smallest p-value it can give, with lag-2 correlation above lag-1, is an
    // alternation that is there, however small.
    let floor = 1.0 / (1 + PERMUTATIONS) as f64;
    let still_tests = still.as_ref().map(|rows| {
        let evidence = rows.iter().filter(|r| r.row.wave_contrast.is_some()).count();
        let alternating = rows
            .iter()
            .filter(|r| {
                r.row.doubling_p.is_some_and(|p| p <= floor)
                    && matches!((r.row.corr_lag1, r.row.corr_lag2), (Some(a), Some(b)) if b > a)
            })
            .count();
        json!({ "evidence": rate(evidence, rows.len(), ALPHA), "alternating": alternating, "runs": rows.len() })
    });
    let cut = detector().contrast_cut;
    let nulls = read_nulls(out).map(|rows| {
        KINDS
            .iter()
            .map(|kind| {
                let of: Vec<Option<f64>> = rows.iter().filter(|r| r.0 == *kind).map(|r| r.1).collect();
                let evidence = of.iter().filter(|c| c.is_some()).count();
                let waves = of.iter().filter(|c| c.is_some_and(|c| c >= cut)).count();
                json!({ "kind": kind, "evidence": rate(evidence, of.len(), ALPHA), "waves": waves })
            })
            .collect::<Vec<_>>()
    });
    let gamma1 = read_rows(out, "null-gamma1")
        .map(|rows| points(&rows, &|r: &SweepResult| format!("g_s = {}", r.label(G).unwrap_or("-"))));
    // The first campaign's Gamma-held reading, refitted with other contrast cuts
    // under its own rule (phase 0, contrast, heaps, period doubled by sign).
    let v1 = out.parent().map(|p| p.join("paper-v1")).and_then(|p| read_rows(&p, "fig2-accel"));
    let cuts = v1.map(|rows| {
        [0.1, 0.2, 0.3, 0.4]
            .iter()
            .map(|&cut| {
                let v1 = |r: &SweepResult| {
                    let w = &r.row;
                    let shows = w.contrast.is_some_and(|c| c >= cut)
                        && w.heaps.is_some_and(|h| h >= MIN_HEAPS)
                        && w.period_doubled == Some(true)
                        && w.status == Status::Ok;
                    shows.then_some(w.wavelength).flatten()
                };
                let fits = reading(&rows, Some(PAPER_UNSTABLE_I), &v1)
                    .fits
                    .iter()
                    .map(|(name, _, f)| match f {
                        Some(f) => format!("{name}: {:.1} + {:.1} g ({} runs)", f.intercept, f.slope, f.n),
                        None => format!("{name}: no fit"),
                    })
                    .collect();
                CutRow { cut: cut.to_string(), fits }
            })
            .collect::<Vec<_>>()
    });
    let (antimode, evidence_runs) = recomputed_cut(out);
    let antimode = antimode.map(|a| format!("{a:.2}"));
    render(
        "detector",
        json!({
            "cut": detector().contrast_cut, "antimode": antimode, "evidence_runs": evidence_runs,
            "alpha": ALPHA, "permutations": PERMUTATIONS, "shuffles": SHUFFLES, "min_heaps": MIN_HEAPS,
            "still": still_rows, "still_detected": still_detected, "gamma1": gamma1, "cuts": cuts,
            "still_tests": still_tests, "nulls": nulls, "null_surfaces": NULL_SURFACES, "csv": NULLS_CSV,
        }),
    )
}

#[cfg(test)]
mod tests {
    /// The referee's figure: 8 of 30 at a stated 5 % has probability 8.5e-5.
    #[test]
    fn a_rate_says_how_likely_as_many_alarms_are_at_the_stated_one() {
        let r = super::rate(8, 30, 0.05);
        assert_eq!(r["p"], "8.46e-5");
        assert_eq!(r["exceeds"], true);
        assert_eq!(r["interval"], "0.123-0.459");
        let none = super::rate(0, 500, 0.05);
        assert_eq!((none["p"].as_str(), none["exceeds"].as_bool()), (Some("1.00e0"), Some(false)));
        assert_eq!(none["interval"], "0.000-0.007");
    }
}
