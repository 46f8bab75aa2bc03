//! Fig. 3: the standard model, Eq. (10), read as Fig. 2 is: with Gamma held at
//! 1.2, and at each point's own onset.

use super::fig2::{Reading, fit_series, points_series, reading};
use super::fit::{joint_between, joint_between_power};
use super::fixed_gamma::{POWER_NEEDED, SLOPE_OFF};
use super::{distinct, onset, read_rows, render, wave_length, write_csv};
use crate::io::plot;
use crate::study::sweep::SweepResult;
use plotters::style::{BLUE, GREEN, MAGENTA, RED, RGBColor};
use serde::Serialize;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

pub fn section(out: &Path, accel: Option<&Reading>) -> anyhow::Result<String> {
    let Some(rows) = read_rows(out, "fig3-hertz") else {
        return render("fig3", json!({ "found": false }));
    };
    let r = reading(&rows, None, &wave_length);
    let mut csv = String::from("reading,case,runs,lambda_s0,ci95_lambda_s0,alpha,ci95_alpha\n");
    let fits = r.fit_rows(&mut csv, "hertz");
    write_csv(out, "fig3_fits.csv", &csv)?;
    // The slopes of both laws, for "the same law?".
    let slopes: Option<Vec<String>> = accel.map(|a| {
        let hertz = r.fits.iter().map(|f| ("Hertz", f));
        let wca = a.fits.iter().filter(|f| !f.0.contains("all")).map(|f| ("WCA", f));
        hertz
            .chain(wca)
            .map(|(law, (name, _, fit))| match fit {
                Some(f) => format!(
                    "{law}, {name}: alpha = {:.1} ± {:.1}, lambda_s0 = {:.1} ± {:.1}",
                    f.slope,
                    f.ci(f.se_slope),
                    f.intercept,
                    f.ci(f.se_intercept)
                ),
                None => format!("{law}, {name}: fewer than 3 runs with waves, no fit"),
            })
            .collect()
    });
    let series = r.case_series(&|name| name.to_string());
    plot::png(&out.join("fig3_lambda.png"), (1100, 520), |a| {
        let axes = ("g_s / (2 pi)^2", "lambda / d");
        plot::xy_chart(a, "Fig. 3, Hertz k = 1.82e4: lambda vs g_s", axes, (0.4, 2.6), (0.0, 70.0), &series)
    })?;
    render("fig3", json!({ "found": true, "points": r.point_rows(), "fits": fits, "slopes": slopes }))
}

/// One colour per bed and gamma.
const COLOURS: [RGBColor; 4] = [BLUE, RED, GREEN, MAGENTA];

#[derive(Serialize)]
struct NearRow {
    delta: String,
    n: String,
    gamma: String,
    runs: usize,
    fit: String,
    rises: &'static str,
    against_wca: Vec<String>,
    against_scaled: Vec<String>,
    verdict: String,
}

/// The paper's effective diameter of the WCA disc (ref. 10; Fig. 3's k is the
/// WCA stiffness there).
const D_EFF: f64 = 0.71;

fn shown(j: &Option<(f64, bool, f64)>) -> String {
    j.map_or("-".into(), |j| format!("{:.2} ({:.0} %)", j.0, 100.0 * j.2))
}

/// Fig. 3 at its onset: the Hertz bed at Gamma_c (1 + delta) of the onset
/// searches `onset::FIG3_ONSETS`, each bed (N) and gamma fitted to Eq. (6) and
/// compared with the WCA fits of Fig. 2 at the same delta (`near`).
pub fn near_section(sweeps: &Path, out: &Path, near: Option<&[(f64, Reading)]>) -> anyhow::Result<String> {
    let brackets: Vec<_> =
        onset::first_settled(sweeps, out, onset::FIG3_ONSETS).into_iter().flat_map(|b| b.1).collect();
    let Some(rows) = read_rows(out, onset::NEAR_FIG3).filter(|_| !brackets.is_empty()) else {
        return render("fig3_near_onset", json!({ "found": false, "sweep": onset::NEAR_FIG3 }));
    };
    let wca_cases = ["I", "II", "III"];
    let mut table = Vec::new();
    let mut csv = String::from("delta,n,gamma,runs,lambda_s0,alpha,ci95_alpha,chi2_I,chi2_II,chi2_III,");
    csv.push_str("chi2_deff_I,chi2_deff_II,chi2_deff_III\n");
    let mut charts = Vec::new();
    let mut beds = Vec::new();
    for (delta, mine) in onset::by_delta(&rows, &brackets) {
        let wca = near.and_then(|n| n.iter().find(|r| r.0 == delta)).map(|r| &r.1);
        let (mut series, mut drawn) = (Vec::new(), 0);
        for n in distinct(&mine, "n") {
            let bed: Vec<SweepResult> = mine.iter().filter(|r| r.axis("n") == Some(n)).cloned().collect();
            let r = reading(&bed, None, &wave_length);
            beds.push(json!({ "delta": delta.to_string(), "n": n.to_string(), "points": r.point_rows() }));
            for (name, gamma, fit) in &r.fits {
                let colour = COLOURS[drawn % COLOURS.len()];
                drawn += 1;
                series.push(points_series(&r, *gamma, colour, format!("N = {n}, {name}")));
                series
                    .extend(fit.iter().flat_map(|f| fit_series(f, colour, &format!("fit N = {n}, {name}"))));
                let Some(f) = fit else {
                    let on = r.points.iter().filter(|p| p.0 == *gamma && p.3 > 0);
                    let (points, runs) = on.fold((0, 0), |(k, n), p| (k + 1, n + p.3));
                    table.push(NearRow {
                        delta: delta.to_string(),
                        n: n.to_string(),
                        gamma: gamma.to_string(),
                        runs,
                        fit: format!("no line: waves at {points} g_s (a line needs two, and 3 runs)"),
                        rises: "-",
                        against_wca: vec!["-".into(); wca_cases.len()],
                        against_scaled: vec!["-".into(); wca_cases.len()],
                        verdict: "no fit".into(),
                    });
                    continue;
                };
                let rises = f.slope - f.ci(f.se_slope) > 0.0;
                // Against each WCA case in units of d, and in units of the WCA
                // disc's effective diameter (the paper's d_eff, at which k was set).
                // Each with its power against the WCA line turned 20 % off in
                // slope about the Hertz data's centroid: a match without that
                // power is no match, only inconclusive.
                let against = |s: f64| -> Vec<Option<(f64, bool, f64)>> {
                    wca_cases
                        .iter()
                        .map(|case| {
                            let w = wca?.fits.iter().find(|w| w.0 == *case)?.2.as_ref()?;
                            let (q, ok) = joint_between(f, w, s)?;
                            Some((q, ok, joint_between_power(f, w, s, SLOPE_OFF)))
                        })
                        .collect()
                };
                let (joint, scaled) = (against(1.0), against(D_EFF));
                let same = |j: &[Option<(f64, bool, f64)>], powered: bool| -> Vec<&str> {
                    let keep = |j: &(f64, bool, f64)| j.1 && (j.2 >= POWER_NEEDED) == powered;
                    wca_cases
                        .iter()
                        .zip(j)
                        .filter(|(_, j)| j.as_ref().is_some_and(keep))
                        .map(|(c, _)| *c)
                        .collect()
                };
                let (same_d, same_eff) = (same(&joint, true), same(&scaled, true));
                let (weak_d, weak_eff) = (same(&joint, false), same(&scaled, false));
                let chi = |j: &Option<(f64, bool, f64)>| j.map_or(String::new(), |j| j.0.to_string());
                let _ = writeln!(
                    csv,
                    "{delta},{n},{gamma},{},{},{},{},{},{}",
                    f.n,
                    f.intercept,
                    f.slope,
                    f.ci(f.se_slope),
                    joint.iter().map(chi).collect::<Vec<_>>().join(","),
                    scaled.iter().map(chi).collect::<Vec<_>>().join(",")
                );
                let unit = |c: &[&str], unit: &str| {
                    (!c.is_empty()).then(|| format!("in units of {unit} as WCA case {}", c.join(", ")))
                };
                let same_as: Vec<String> =
                    [unit(&same_d, "d"), unit(&same_eff, "d_eff")].into_iter().flatten().collect();
                let weak: Vec<String> =
                    [unit(&weak_d, "d"), unit(&weak_eff, "d_eff")].into_iter().flatten().collect();
                let verdict = match (rises, same_as.is_empty(), weak.is_empty()) {
                    (false, _, _) => "**disagrees**: lambda does not rise with g_s".to_string(),
                    (true, false, _) => format!("**agrees** {}", same_as.join("; ")),
                    (true, true, false) => format!(
                        "inconclusive: rises; consistent {} without the power to tell a slope 20 % off",
                        weak.join("; ")
                    ),
                    (true, true, true) => "**disagrees**: rises, but as no WCA case".to_string(),
                };
                table.push(NearRow {
                    delta: delta.to_string(),
                    n: n.to_string(),
                    gamma: gamma.to_string(),
                    runs: f.n,
                    fit: format!(
                        "{:.1} ± {:.1} + ({:.1} ± {:.1}) g",
                        f.intercept,
                        f.ci(f.se_intercept),
                        f.slope,
                        f.ci(f.se_slope)
                    ),
                    rises: if rises { "yes" } else { "no" },
                    against_wca: joint.iter().map(shown).collect(),
                    against_scaled: scaled.iter().map(shown).collect(),
                    verdict,
                });
            }
        }
        charts.push((delta, series));
    }
    write_csv(out, "fig3_near_onset.csv", &csv)?;
    onset::delta_charts(&out.join("fig3_near_onset.png"), "Fig. 3, Hertz", &charts)?;
    let deltas: Vec<String> = onset::DELTAS.iter().map(|d| d.to_string()).collect();
    render(
        "fig3_near_onset",
        json!({ "found": true, "rows": table, "beds": beds, "deltas": deltas,
                "seeds": onset::NEAR_SEEDS.len(), "searches": onset::FIG3_ONSETS }),
    )
}
