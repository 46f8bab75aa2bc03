//! Near the threshold: each Fig. 2 point's wave onset in Gamma, and Fig. 2 read
//! at Gamma = Gamma_c (1 + delta), with the fits' joint verdicts.

use super::fig2::{CASE_COLOURS, PAPER_FITS, PAPER_UNSTABLE_I, reading};
use super::fit::{design_of, joint_verdict};
use super::{case_name, read_rows, render, wave_length, write_csv};
use crate::io::plot::{self, Series};
use crate::study::onset::{Bracket, Onset};
use serde::Serialize;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

/// The onset search of Fig. 2's bed, and the readings made from it.
pub const ONSET_FIG2: &str = "onset-fig2";
pub const NEAR_ONSET: &str = "fig2-near-onset";
/// Gamma = Gamma_c (1 + delta) for these deltas, with these seeds.
pub const DELTAS: &[f64] = &[0.1, 0.2];
pub const NEAR_SEEDS: &[u64] = &[1, 2, 3, 4];

/// The g_s points of the paper's own fits (single runs): case I without its last
/// two points, and with them; cases II and III over the whole range. Read off
/// Fig. 2 (0.25 apart above the paper's lower limit 0.75); the estimate of the
/// paper's uncertainty rests on them.
fn paper_design(case: &str) -> Vec<f64> {
    let upto =
        |hi: f64| (0..).map(|k| 1.0 + 0.25 * k as f64).take_while(|g| *g <= hi + 1e-9).collect::<Vec<_>>();
    match case {
        "I" => upto(2.0),
        _ => upto(2.5),
    }
}

#[derive(Serialize)]
struct Row {
    case: &'static str,
    g: String,
    bracket: String,
    onset: String,
    window: String,
    probes: String,
}

fn show(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v}"))
}

/// A bracket in words: the onset's bracket, the window of waves above it, and
/// each probe's seeds with waves.
fn described(onset: &Onset, b: &Bracket) -> (String, String, String) {
    let scanned = onset
        .scan
        .iter()
        .all(|v| b.probes.iter().any(|p| (p.0 - v).abs() < 1e-9 && p.2 >= onset.seeds.len()));
    let bracket = match (b.low, b.high) {
        (Some(lo), Some(hi)) => format!("({lo}, {hi}]"),
        (None, Some(hi)) => format!("<= {hi} (waves at the lowest value probed)"),
        _ if b.probes.is_empty() => "not probed yet".into(),
        _ if !scanned => "scan in progress".into(),
        _ => format!("none up to {}", show(b.probes.iter().map(|p| p.0).reduce(f64::max))),
    };
    let window = match (b.window_end, b.next_none) {
        (Some(end), Some(none)) => format!("waves to {end}, none at {none}"),
        (Some(end), None) => format!("waves to {end} (the highest probed)"),
        _ => "-".into(),
    };
    let probes = b.probes.iter().map(|(v, w, n)| format!("{v}: {w}/{n}")).collect::<Vec<_>>().join(", ");
    (bracket, window, probes)
}

#[derive(Serialize)]
struct OtherRow {
    point: String,
    bracket: String,
    window: String,
    probes: String,
}

/// The other onset searches (the no-wave cases, Fig. 3), each point's bracket as
/// measured so far, with the contrast cut its file states.
pub fn others_section(sweeps: &Path, out: &Path, names: &[&str]) -> anyhow::Result<String> {
    let mut searches = Vec::new();
    for name in names {
        let Ok(onset) = Onset::load(&sweeps.join(format!("{name}.toml"))) else { continue };
        let Some(results) = read_rows(out, name) else {
            searches.push(json!({ "name": name, "found": false }));
            continue;
        };
        let rows: Vec<OtherRow> = onset
            .brackets(&results)
            .iter()
            .map(|b| {
                let (bracket, window, probes) = described(&onset, b);
                OtherRow { point: b.labels.join(", "), bracket, window, probes }
            })
            .collect();
        searches.push(json!({
            "name": name, "found": true, "rows": rows, "key": onset.key, "scan": onset.scan,
            "seeds": onset.seeds.len(), "cut": onset.detector.contrast_cut, "resolution": onset.resolution,
        }));
    }
    render("onset_others", json!({ "searches": searches }))
}

/// The brackets of the onset search in `out`, planned from its file in `sweeps`.
pub fn brackets(sweeps: &Path, out: &Path) -> Option<(Onset, Vec<Bracket>)> {
    let onset = Onset::load(&sweeps.join(format!("{ONSET_FIG2}.toml"))).ok()?;
    let rows = read_rows(out, ONSET_FIG2)?;
    let b = onset.brackets(&rows);
    Some((onset, b))
}

pub fn section(sweeps: &Path, out: &Path) -> anyhow::Result<String> {
    let Some((onset, brackets)) = brackets(sweeps, out) else {
        return render("onset", json!({ "found": false, "sweep": ONSET_FIG2 }));
    };
    let mut csv = String::from("gamma,g_s_over_2pi2,onset_low,onset_high,onset,window_end,next_none\n");
    let mut rows = Vec::new();
    let mut series: Vec<Series> = Vec::new();
    for b in &brackets {
        let (gamma, g) = (b.labels[0].clone(), b.labels[1].clone());
        let case = case_name(
            gamma.replace("+", " ").split(' ').next().and_then(|v| v.parse().ok()).unwrap_or(f64::NAN),
        );
        let (bracket, window, probes) = described(&onset, b);
        let _ = writeln!(
            csv,
            "{gamma},{g},{},{},{},{},{}",
            show(b.low),
            show(b.high),
            show(b.onset()),
            show(b.window_end),
            show(b.next_none)
        );
        rows.push(Row { case, g: g.clone(), bracket, onset: show(b.onset()), window, probes });
        let k = ["I", "II", "III"].iter().position(|c| *c == case).unwrap_or(0);
        if let (Some(o), Ok(x)) = (b.onset(), g.parse::<f64>()) {
            let lo = b.low.unwrap_or(o);
            let half = o - lo;
            match series.iter_mut().find(|s| s.label.starts_with(&format!("case {case} "))) {
                Some(s) => s.points.push((x, o, half)),
                None => series.push(Series {
                    label: format!("case {case} (gamma = {gamma}): Gamma_c"),
                    colour: CASE_COLOURS[k % 3],
                    points: vec![(x, o, half)],
                    line: false,
                    thin: false,
                }),
            }
        }
    }
    write_csv(out, "onset_fig2.csv", &csv)?;
    let chart = !series.is_empty();
    if chart {
        plot::png(&out.join("onset_fig2.png"), (1100, 520), |a| {
            let axes = ("g_s / (2 pi)^2", "Gamma_c");
            plot::xy_chart(
                a,
                "Fig. 2 bed: wave onset Gamma_c (bar: the bracket)",
                axes,
                (0.4, 2.6),
                (0.0, 2.6),
                &series,
            )
        })?;
    }
    let settled = brackets.iter().filter(|b| b.low.is_some() && b.high.is_some()).count();
    let none = brackets.iter().filter(|b| b.high.is_none()).count();
    let at_lowest = brackets.iter().filter(|b| b.high.is_some() && b.low.is_none()).count();
    render(
        "onset",
        json!({
            "found": true, "sweep": ONSET_FIG2, "rows": rows, "chart": chart, "settled": settled,
            "without": none, "at_lowest": at_lowest,
            "points": brackets.len(), "scan": onset.scan, "resolution": onset.resolution,
            "seeds": onset.seeds.len(), "key": onset.key,
        }),
    )
}

#[derive(Serialize)]
struct JointRow {
    delta: String,
    case: String,
    runs: usize,
    fit: String,
    paper: String,
    statistic: String,
    verdict: &'static str,
}

/// Fig. 2's third reading: Gamma held at Gamma_c (1 + delta).
pub fn near_section(sweeps: &Path, out: &Path) -> anyhow::Result<String> {
    let (Some(rows), Some((_, brackets))) = (read_rows(out, NEAR_ONSET), brackets(sweeps, out)) else {
        return render("near_onset", json!({ "found": false, "sweep": NEAR_ONSET }));
    };
    // Each run's delta, from its Gamma over its point's onset.
    let onset_of = |r: &crate::study::sweep::SweepResult| {
        let labels: Vec<&str> = r.axes.iter().take(2).map(|(_, v)| v.as_str()).collect();
        brackets.iter().find(|b| b.labels.iter().map(String::as_str).eq(labels.iter().copied()))?.onset()
    };
    let delta_of = |r: &crate::study::sweep::SweepResult| {
        Some(((r.axis("accel")? / onset_of(r)? - 1.0) * 100.0).round() / 100.0)
    };
    let mut joint = Vec::new();
    let mut csv = String::from("delta,case,runs,lambda_s0,alpha,chi2,agrees\n");
    let mut charts = Vec::new();
    for &delta in DELTAS {
        let mine: Vec<_> =
            rows.iter().filter(|r| delta_of(r).is_some_and(|d| (d - delta).abs() < 1e-9)).cloned().collect();
        let r = reading(&mine, Some(PAPER_UNSTABLE_I), &wave_length);
        for (name, _, fit) in &r.fits {
            let Some(p) = PAPER_FITS.iter().find(|p| p.0 == name) else { continue };
            let case = name.split(',').next().unwrap_or(name);
            let mut design = paper_design(case);
            if name.contains("all") {
                design.extend([2.25, 2.5]);
            }
            let (text, stat, verdict) =
                match fit.as_ref().and_then(|f| Some((f, joint_verdict(f, (p.2, p.3), design_of(&design))?)))
                {
                    Some((f, (q, ok))) => {
                        let _ = writeln!(csv, "{delta},{name},{},{},{},{q},{ok}", f.n, f.intercept, f.slope);
                        (
                            format!("{:.1} + {:.1} g", f.intercept, f.slope),
                            format!("{q:.2}"),
                            if ok { "**agrees**" } else { "**disagrees**" },
                        )
                    }
                    None => ("no fit".into(), "-".into(), "-"),
                };
            joint.push(JointRow {
                delta: delta.to_string(),
                case: name.to_string(),
                runs: fit.map_or(0, |f| f.n),
                fit: text,
                paper: format!("{} + {} g", p.2, p.3),
                statistic: stat,
                verdict,
            });
        }
        let series = r.case_series(&|name| format!("case {name}"));
        charts.push((delta, series));
    }
    write_csv(out, "fig2_near_onset.csv", &csv)?;
    plot::png(&out.join("fig2_near_onset.png"), (1100, 520 * charts.len() as u32), |a| {
        for (area, (delta, series)) in a.split_evenly((charts.len(), 1)).iter().zip(&charts) {
            let title = format!("Fig. 2 at Gamma = Gamma_c (1 + {delta}): lambda vs g_s");
            plot::xy_chart(area, &title, ("g_s / (2 pi)^2", "lambda / d"), (0.4, 2.6), (0.0, 70.0), series);
        }
    })?;
    render("near_onset", json!({ "found": true, "rows": joint, "deltas": DELTAS, "seeds": NEAR_SEEDS.len() }))
}
