//! The wave detector: its two tests, checked on beds that cannot have waves, the
//! paper's no-wave case gamma = 1 on the Fig. 2 bed, and how the fits of the
//! first campaign moved with the contrast cut it used.

use super::fig2::{PAPER_UNSTABLE_I, reading};
use super::{G, read_rows, render};
use crate::observe::statistics::antimode;
use crate::observe::surface::{ALPHA, Detector, MIN_HEAPS, PERMUTATIONS, SHUFFLES};
use crate::study::sweep::{Status, SweepResult};
use serde::Serialize;
use serde_json::json;
use std::path::Path;

/// The onset search of Fig. 2's bed, and the readings made from it: the runs
/// whose contrasts the cut is derived from.
pub const ONSET_FIG2: &str = "onset-fig2";
pub const NEAR_ONSET: &str = "fig2-near-onset";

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
    // The cut's derivation, redone on every evidence contrast now on disk.
    let contrasts: Vec<f64> = [ONSET_FIG2, NEAR_ONSET]
        .iter()
        .filter_map(|s| read_rows(out, s))
        .flatten()
        .filter_map(|r| r.row.wave_contrast)
        .collect();
    let antimode = antimode(&contrasts).map(|a| format!("{a:.2}"));
    render(
        "detector",
        json!({
            "cut": detector().contrast_cut, "antimode": antimode, "evidence_runs": contrasts.len(),
            "alpha": ALPHA, "permutations": PERMUTATIONS, "shuffles": SHUFFLES, "min_heaps": MIN_HEAPS,
            "still": still_rows, "still_detected": still_detected, "gamma1": gamma1, "cuts": cuts,
        }),
    )
}
