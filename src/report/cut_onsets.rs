//! The contrast cut carried into the Fig. 2 fits through the onsets: the onset
//! search bisected again at the cut's neighbours (`FIG2_CUTS`), each with its
//! own reading at Gamma_c (1 + delta), beside the detector's own. Which
//! brackets move, and what the fits and the trend of alpha do when they do.

use super::fig2::{PAPER_FITS, PAPER_UNSTABLE_I, reading};
use super::fixed_gamma::{against, paper_line, trend};
use super::onset::{
    FIG2_CUTS, FIG2_ONSETS, NEAR_ONSET, by_delta, case_of, described, first_settled, waves_at,
};
use super::{read_rows, render, write_csv};
use crate::study::onset_search::{Bracket, Onset};
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

/// One search (its first file, for the cut) with its brackets, each point once;
/// None before it has results.
fn search(sweeps: &Path, out: &Path, names: &[&str]) -> Option<(Onset, Vec<Bracket>)> {
    let searches = first_settled(sweeps, out, names);
    let onset = Onset::load(&sweeps.join(format!("{}.toml", names[0]))).ok()?;
    let brackets: Vec<Bracket> = searches.into_iter().flat_map(|s| s.1).collect();
    (!brackets.is_empty()).then_some((onset, brackets))
}

pub fn section(sweeps: &Path, out: &Path) -> anyhow::Result<String> {
    let Some((primary_onset, primary)) = search(sweeps, out, FIG2_ONSETS) else {
        return render("cut_onsets", json!({ "found": false, "sweep": FIG2_ONSETS[0] }));
    };
    let mut csv = String::from("cut,delta,case,runs,lambda_s0,se_lambda_s0,alpha,se_alpha\n");
    let mut cuts = Vec::new();
    let all = std::iter::once((FIG2_ONSETS, NEAR_ONSET)).chain(FIG2_CUTS.iter().copied());
    for (names, near) in all {
        let Some((onset, brackets)) = search(sweeps, out, names) else {
            cuts.push(json!({ "search": names[0], "found": false }));
            continue;
        };
        let cut = onset.detector.contrast_cut;
        let moved: Vec<serde_json::Value> = brackets
            .iter()
            .filter_map(|b| {
                let p = primary.iter().find(|p| p.labels == b.labels)?;
                (p.onset() != b.onset()).then(|| {
                    json!({
                        "case": case_of(b), "g": b.labels[1],
                        "primary": described(&primary_onset, p).0, "here": described(&onset, b).0,
                    })
                })
            })
            .collect();
        let runs = read_rows(out, near).map(|rows| by_delta(&rows, &brackets));
        let (mut fits, mut steps) = (Vec::new(), Vec::new());
        for (delta, mine) in runs.iter().flatten() {
            let r = reading(mine, Some(PAPER_UNSTABLE_I), &waves_at(onset.detector));
            let fit_of = |case: &str| r.fits.iter().find(|f| f.0 == case).and_then(|f| f.2);
            for p in PAPER_FITS {
                let Some(f) = fit_of(p.0) else {
                    fits.push(json!({ "delta": delta, "case": p.0, "fit": "no fit" }));
                    continue;
                };
                let a = against(&f, paper_line(p.0));
                let (case, n) = (p.0, f.n);
                let (i, si, s, ss) = (f.intercept, f.se_intercept, f.slope, f.se_slope);
                writeln!(csv, "{cut},{delta},{case},{n},{i},{si},{s},{ss}")?;
                fits.push(json!({
                    "delta": delta, "case": case, "runs": n, "fit": f.with_errors(),
                    "slope": a.slope.text(), "level": a.level.text(),
                }));
            }
            for mut step in trend(&fit_of) {
                step["delta"] = json!(delta);
                steps.push(step);
            }
        }
        cuts.push(json!({
            "search": names.join(" + "), "near": near, "found": true, "cut": cut, "own": names == FIG2_ONSETS,
            "moved": moved, "points": brackets.len(), "read": runs.is_some(), "fits": fits, "trend": steps,
        }));
    }
    write_csv(out, "fig2_cut_onsets.csv", &csv)?;
    render("cut_onsets", json!({ "found": true, "cuts": cuts }))
}
