//! Near the threshold: each Fig. 2 point's wave onset in Gamma, and Fig. 2 read
//! at Gamma = Gamma_c (1 + delta), with the fits' joint verdicts.

use super::detector::detector;
use super::fig2::{CASE_COLOURS, PAPER_FITS, PAPER_UNSTABLE_I, Reading, against_paper, agreement, reading};
use super::{G, GAMMA, case_name, read_rows, render, wave_length, write_csv};
use crate::io::plot::{self, Series};
use crate::observe::surface::Detector;
use crate::study::onset_search::{Bracket, Onset, plot_onsets};
use crate::study::sweep::{Status, Sweep, SweepResult};
use serde::Serialize;
use serde_json::json;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

pub use super::detector::{NEAR_ONSET, ONSET_FIG2};
/// Fig. 2's onset searches: the whole bed, then its window above lift-off
/// where the first found heaps below it.
pub const FIG2_ONSETS: &[&str] = &[ONSET_FIG2, "onset-fig2-lifted"];
/// Fig. 2's onset search again at the contrast cut's neighbours, each with its
/// reading at its own onsets: (search, reading).
pub const FIG2_CUTS: &[(&[&str], &str)] =
    &[(&["onset-fig2-cut023"], "fig2-near-onset-cut023"), (&["onset-fig2-cut035"], "fig2-near-onset-cut035")];
/// Fig. 3's onset searches, and its reading at their onsets.
pub const FIG3_ONSETS: &[&str] = &["onset-fig3", "onset-fig3-range"];
pub const NEAR_FIG3: &str = "fig3-near-onset";
/// Gamma = Gamma_c (1 + delta) for these deltas, with these seeds.
pub const DELTAS: &[f64] = &[0.1, 0.2];
pub const NEAR_SEEDS: &[u64] = &[1, 2, 3, 4];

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

/// The paper's case of a Fig. 2 point, from its first label (gamma_n, tied to gamma_s).
pub(super) fn case_of(b: &Bracket) -> &'static str {
    case_name(b.labels[0].split('+').next().and_then(|v| v.parse().ok()).unwrap_or(f64::NAN))
}

/// A bracket in words: the onset's bracket, the window of waves above it, and
/// each probe's seeds with waves.
pub(super) fn described(onset: &Onset, b: &Bracket) -> (String, String, String) {
    let refused = |v: f64| b.refused.iter().any(|r| (r.0 - v).abs() < 1e-9);
    let scanned = onset
        .scan
        .iter()
        .all(|&v| refused(v) || b.probes.iter().any(|p| (p.0 - v).abs() < 1e-9 && p.2 >= onset.seeds.len()));
    let refused_from = b.refused.iter().map(|r| r.0).reduce(f64::min);
    // An unstable run's message says so; any other is the scene checks' refusal.
    let word = |message: &str| if message.starts_with("unstable") { "unstable" } else { "refused" };
    let from_word = b.refused.iter().min_by(|a, c| a.0.total_cmp(&c.0)).map_or("refused", |r| word(&r.1));
    let bracket = match (b.low, b.high) {
        (Some(lo), Some(hi)) if lo == hi => format!("at lift-off, {hi} (waves there)"),
        (Some(lo), Some(hi)) => format!("({lo}, {hi}]"),
        (None, Some(hi)) => format!("<= {hi} (waves at the lowest value probed)"),
        _ if b.probes.is_empty() && refused_from.is_some() => format!("every probe {from_word}"),
        _ if b.probes.is_empty() => "not probed yet".into(),
        _ if !scanned => "scan in progress".into(),
        _ => format!("none up to {}", show(b.probes.iter().map(|p| p.0).reduce(f64::max))),
    };
    let bracket = match refused_from {
        Some(r) if !b.probes.is_empty() => format!("{bracket}; {from_word} from {r}"),
        _ => bracket,
    };
    let window = match (b.window_end, b.next_none) {
        (Some(end), Some(none)) => format!("waves to {end}, none at {none}"),
        (Some(end), None) => format!("waves to {end} (the highest probed)"),
        _ => "-".into(),
    };
    let mut probes: Vec<(f64, String)> =
        b.probes.iter().map(|(v, w, n)| (*v, format!("{v}: {w}/{n}"))).collect();
    probes.extend(b.refused.iter().map(|(v, m)| (*v, format!("{v}: {}", word(m)))));
    probes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let probes = probes.into_iter().map(|p| p.1).collect::<Vec<_>>().join(", ");
    (bracket, window, probes)
}

#[derive(Serialize)]
struct OtherRow {
    point: String,
    bracket: String,
    window: String,
    probes: String,
    /// The same probes read with the other rule (heaps, or any significant pattern).
    other_bracket: String,
    other_window: String,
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
        let brackets = onset.brackets(&results);
        let png = out.join(format!("{name}.png"));
        plot_onsets(&onset, &brackets, &png)?;
        let plot = png.is_file();
        // The other reading of "waves": any significant pattern when the file
        // asks for heaps, heaps (Fig. 2's onset rule) when it asks for any.
        let heaps = detector();
        let other = if onset.detector.contrast_cut > 0.0 { Detector { contrast_cut: 0.0 } } else { heaps };
        let others = onset.brackets_by(&results, other);
        let rows: Vec<OtherRow> = brackets
            .iter()
            .zip(&others)
            .map(|(b, o)| {
                let (bracket, window, probes) = described(&onset, b);
                let (other_bracket, other_window, _) = described(&onset, o);
                OtherRow { point: b.labels.join(", "), bracket, window, probes, other_bracket, other_window }
            })
            .collect();
        // Each refused probe's reason, once per point.
        let refused: Vec<String> = brackets
            .iter()
            .filter_map(|b| {
                let values: Vec<String> = b.refused.iter().map(|r| r.0.to_string()).collect();
                let reason = &b.refused.first()?.1;
                Some(format!("{} at {} {}: {reason}", b.labels.join(", "), onset.key, values.join(", ")))
            })
            .collect();
        searches.push(json!({
            "name": name, "found": true, "rows": rows, "refused": refused, "below": onset.below,
            "plot": plot,
            "key": onset.key, "scan": onset.scan,
            "seeds": onset.seeds.len(), "cut": onset.detector.contrast_cut, "resolution": onset.resolution,
            "other_cut": other.contrast_cut,
        }));
    }
    render("onset_others", json!({ "searches": searches }))
}

/// The brackets of the onset search `name` in `out`, planned from its file in `sweeps`.
pub fn brackets(sweeps: &Path, out: &Path, name: &str) -> Option<(Onset, Vec<Bracket>)> {
    let onset = Onset::load(&sweeps.join(format!("{name}.toml"))).ok()?;
    let rows = read_rows(out, name)?;
    let b = onset.brackets(&rows);
    Some((onset, b))
}

/// The brackets of the searches `names` (those with results), where each point
/// keeps its onset only in the first search that settles it: a later search may
/// settle a point an earlier one left open (`onset-fig2-lifted`), or repeat one
/// as a control, and a reading at the onsets must run and read each point once.
pub fn first_settled(sweeps: &Path, out: &Path, names: &[&str]) -> Vec<(Onset, Vec<Bracket>)> {
    let mut searches: Vec<(Onset, Vec<Bracket>)> =
        names.iter().filter_map(|name| brackets(sweeps, out, name)).collect();
    let settled: Vec<Vec<bool>> =
        searches.iter().map(|(o, bs)| bs.iter().map(|b| o.settled_onset(b).is_some()).collect()).collect();
    let mut lists: Vec<&mut Vec<Bracket>> = searches.iter_mut().map(|s| &mut s.1).collect();
    keep_first_settled(&mut lists, &settled);
    searches
}

/// Clear the onset (`low`) of every bracket whose point a different search
/// settles first; `settled[k][i]`: whether search k's bracket i is settled.
fn keep_first_settled(searches: &mut [&mut Vec<Bracket>], settled: &[Vec<bool>]) {
    let mut owner: BTreeMap<Vec<String>, usize> = BTreeMap::new();
    for (k, bs) in searches.iter().enumerate() {
        for (b, _) in bs.iter().zip(&settled[k]).filter(|(_, s)| **s) {
            owner.entry(b.labels.clone()).or_insert(k);
        }
    }
    for (k, bs) in searches.iter_mut().enumerate() {
        for b in bs.iter_mut() {
            if owner.get(&b.labels).is_some_and(|&first| first != k) {
                b.low = None;
            }
        }
    }
}

/// The runs at `1 + delta` times each settled onset of the searches `names`
/// (`Onset::near_onset`, each point once: `first_settled`), as one sweep called
/// `name`; None before any search has results.
pub fn near_sweep(sweeps: &Path, out: &Path, names: &[&str], name: &str) -> anyhow::Result<Option<Sweep>> {
    let mut all: Option<Sweep> = None;
    for (o, b) in first_settled(sweeps, out, names) {
        let search = &o.name;
        let part = o.near_onset(&b, DELTAS, NEAR_SEEDS)?;
        if part.runs.is_empty() {
            // Every point settled by an earlier search: a plan without columns.
            continue;
        }
        match &mut all {
            Some(sweep) if sweep.columns != part.columns => {
                anyhow::bail!("{search}: its axes differ from those of {}", names[0])
            }
            Some(sweep) => sweep.runs.extend(part.runs),
            None => all = Some(part),
        }
    }
    Ok(all.map(|s| Sweep { name: name.to_string(), ..s }))
}

/// The runs of a near-onset sweep by delta: each run's delta is its Gamma over
/// its point's onset, less 1 (the point's labels are the bracket's).
pub fn by_delta(rows: &[SweepResult], brackets: &[Bracket]) -> Vec<(f64, Vec<SweepResult>)> {
    let delta_of = |r: &SweepResult| {
        let b = brackets.iter().find(|b| {
            b.onset().is_some()
                && b.labels.len() <= r.axes.len()
                && b.labels.iter().zip(&r.axes).all(|(l, (_, v))| l == v)
        })?;
        Some(((r.axis("accel")? / b.onset()? - 1.0) * 100.0).round() / 100.0)
    };
    DELTAS
        .iter()
        .map(|&d| {
            (d, rows.iter().filter(|r| delta_of(r).is_some_and(|x| (x - d).abs() < 1e-9)).cloned().collect())
        })
        .collect()
}

/// The runs of Fig. 2's third reading by delta, read once (None before the runs).
fn near_runs(sweeps: &Path, out: &Path) -> Option<Vec<(f64, Vec<SweepResult>)>> {
    let rows = read_rows(out, NEAR_ONSET)?;
    let brackets: Vec<Bracket> =
        first_settled(sweeps, out, FIG2_ONSETS).into_iter().flat_map(|s| s.1).collect();
    Some(by_delta(&rows, &brackets))
}

/// Each delta's runs read as Fig. 2, with `waves` the rule for which runs show waves.
fn readings_of(
    runs: &[(f64, Vec<SweepResult>)],
    waves: &dyn Fn(&SweepResult) -> Option<f64>,
) -> Vec<(f64, Reading)> {
    runs.iter().map(|(d, mine)| (*d, reading(mine, Some(PAPER_UNSTABLE_I), waves))).collect()
}

/// Fig. 2 read at Gamma_c (1 + delta), one reading per delta (None before the runs).
pub fn near_readings(sweeps: &Path, out: &Path) -> Option<Vec<(f64, Reading)>> {
    Some(readings_of(&near_runs(sweeps, out)?, &wave_length))
}

/// A run's wavelength when it shows waves by `rule`, None otherwise.
pub(super) fn waves_at(rule: Detector) -> impl Fn(&SweepResult) -> Option<f64> {
    move |r: &SweepResult| {
        (r.row.status == Status::Ok && rule.waves(r.row.wave_contrast))
            .then_some(r.row.wave_wavelength)
            .flatten()
    }
}

/// Contrast cuts the third reading is refitted at, besides the detector's own.
const CUTS: &[f64] = &[0.0, 0.2, 0.4];

#[derive(Serialize)]
struct CutRow {
    cut: String,
    delta: String,
    cells: Vec<String>,
}

/// The third reading's fits at other contrast cuts (the runs stay where the
/// detector's onset put them; only which of them count as waves changes).
fn cut_rows(sweeps: &Path, out: &Path) -> Vec<CutRow> {
    let own = detector().contrast_cut;
    let mut cuts: Vec<f64> = CUTS.iter().copied().chain([own]).collect();
    cuts.sort_by(f64::total_cmp);
    let runs = near_runs(sweeps, out).unwrap_or_default();
    let mut rows = Vec::new();
    for cut in cuts {
        for (delta, r) in readings_of(&runs, &waves_at(Detector { contrast_cut: cut })) {
            let cells = PAPER_FITS
                .iter()
                .map(|p| match r.fits.iter().find(|f| f.0 == p.0).and_then(|f| f.2) {
                    Some(f) => match against_paper(p.0, &f) {
                        Some((_, q, ok)) => format!(
                            "{:.1} + {:.1} g ({} runs; chi-square {q:.2}, {})",
                            f.intercept,
                            f.slope,
                            f.n,
                            if ok { "agrees" } else { "disagrees" }
                        ),
                        None => format!("{:.1} + {:.1} g ({} runs)", f.intercept, f.slope, f.n),
                    },
                    None => "no fit".into(),
                })
                .collect();
            let label = if cut == own { format!("{cut} (the detector's)") } else { cut.to_string() };
            rows.push(CutRow { cut: label, delta: delta.to_string(), cells });
        }
    }
    rows
}

pub fn section(sweeps: &Path, out: &Path) -> anyhow::Result<String> {
    let Some((onset, brackets)) = brackets(sweeps, out, ONSET_FIG2) else {
        return render("onset", json!({ "found": false, "sweep": ONSET_FIG2 }));
    };
    let mut csv = String::from("gamma,g_s_over_2pi2,onset_low,onset_high,onset,window_end,next_none\n");
    let mut rows = Vec::new();
    let mut series: Vec<Series> = Vec::new();
    for b in &brackets {
        let (gamma, g) = (b.labels[0].clone(), b.labels[1].clone());
        let case = case_of(b);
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
                    marked: false,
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
    let at_lift_off = brackets.iter().filter(|b| b.low.is_some() && b.low == b.high).count();
    // What lies below lift-off: waves going on through it, or heaps with none above.
    let lift = onset.lift_off.unwrap_or(f64::NEG_INFINITY);
    let waves_below =
        |b: &Bracket| b.probes.iter().filter(|p| p.0 < lift && 2 * p.1 > p.2).map(|p| p.0).reduce(f64::min);
    let name = |b: &Bracket| format!("case {} at g_s {}", case_of(b), b.labels[1]);
    let through: Vec<String> = brackets
        .iter()
        .filter(|b| b.low.is_some() && b.low == b.high)
        .filter_map(|b| Some(format!("{} (waves from {})", name(b), waves_below(b)?)))
        .collect();
    let gap: Vec<String> =
        brackets.iter().filter(|b| b.low != b.high && waves_below(b).is_some()).map(name).collect();
    render(
        "onset",
        json!({
            "found": true, "sweep": ONSET_FIG2, "rows": rows, "chart": chart, "settled": settled,
            "without": none, "at_lowest": at_lowest, "at_lift_off": at_lift_off, "through": through, "gap": gap,
            "points": brackets.len(), "scan": onset.scan, "resolution": onset.resolution,
            "seeds": onset.seeds.len(), "key": onset.key, "sublift": sublift(out), "lift_off": onset.lift_off,
        }),
    )
}

/// Gamma of the heaps below lift-off that `SUBLIFT` runs again in LAMMPS.
const SUBLIFT_ACCEL: f64 = 0.8;
const SUBLIFT: &str = "sublift-lammps";

/// The heaps below lift-off in both codes: each seed of `SUBLIFT`'s point, native
/// (its onset-fig2 probe) beside LAMMPS; None before the LAMMPS runs.
fn sublift(out: &Path) -> Option<serde_json::Value> {
    let lammps = read_rows(out, SUBLIFT)?;
    let native = read_rows(out, ONSET_FIG2).unwrap_or_default();
    let reading = |r: &SweepResult| {
        let row = &r.row;
        match (row.status, row.wave_contrast) {
            (Status::Ok, Some(c)) => format!(
                "{}: contrast {c:.2}, {:.1} heaps at phase {}",
                if detector().waves(Some(c)) { "heaps" } else { "ripples" },
                row.wave_heaps.unwrap_or(f64::NAN),
                row.wave_phase.unwrap_or(f64::NAN)
            ),
            (Status::Ok, None) => "no pattern".to_string(),
            (status, _) => status.to_string(),
        }
    };
    let same = |a: &SweepResult, b: &SweepResult, key: &str| a.label(key) == b.label(key);
    let rows: Vec<serde_json::Value> = lammps
        .iter()
        .map(|l| {
            let n = native.iter().find(|n| {
                same(n, l, GAMMA)
                    && same(n, l, G)
                    && same(n, l, "seed")
                    && n.axis("accel").is_some_and(|a| (a - SUBLIFT_ACCEL).abs() < 1e-9)
            });
            json!({
                "gamma": l.label(GAMMA), "g": l.label(G), "seed": l.label("seed"),
                "native": n.map_or("not run".to_string(), reading), "lammps": reading(l),
            })
        })
        .collect();
    Some(json!({ "sweep": SUBLIFT, "accel": SUBLIFT_ACCEL, "rows": rows }))
}

#[derive(Serialize)]
struct JointRow {
    delta: String,
    case: String,
    runs: usize,
    fit: String,
    paper: String,
    slope: String,
    level: String,
    statistic: String,
    verdict: &'static str,
}

/// lambda against g_s at the onset's 1 + delta, one chart per delta.
pub fn delta_charts(path: &Path, figure: &str, charts: &[(f64, Vec<Series>)]) -> anyhow::Result<()> {
    plot::png(path, (1100, 520 * charts.len() as u32), |a| {
        for (area, (delta, series)) in a.split_evenly((charts.len(), 1)).iter().zip(charts) {
            let title = format!("{figure} at Gamma = Gamma_c (1 + {delta}): lambda vs g_s");
            plot::xy_chart(area, &title, ("g_s / (2 pi)^2", "lambda / d"), (0.4, 2.6), (0.0, 70.0), series);
        }
    })
}

/// Fig. 2's third reading: Gamma held at Gamma_c (1 + delta).
pub fn near_section(sweeps: &Path, out: &Path, near: Option<&[(f64, Reading)]>) -> anyhow::Result<String> {
    let Some(near) = near else {
        return render("near_onset", json!({ "found": false, "sweep": NEAR_ONSET }));
    };
    let mut joint = Vec::new();
    let mut csv = String::from("delta,case,runs,lambda_s0,alpha,chi2,agrees\n");
    let mut charts = Vec::new();
    for (delta, r) in near {
        for (name, _, fit) in &r.fits {
            let Some(p) = PAPER_FITS.iter().find(|p| p.0 == name) else { continue };
            let (text, stat, verdict) = match fit.as_ref().and_then(|f| Some((f, against_paper(name, f)?))) {
                Some((f, (_, q, ok))) => {
                    let _ = writeln!(csv, "{delta},{name},{},{},{},{q},{ok}", f.n, f.intercept, f.slope);
                    (format!("{:.1} + {:.1} g", f.intercept, f.slope), format!("{q:.2}"), agreement(ok))
                }
                None => ("no fit".into(), "-".into(), "-"),
            };
            // The primary tests: our own standard errors only, each with its power.
            let tested = fit.as_ref().map(|f| super::fixed_gamma::against(f, (p.2, p.3)));
            joint.push(JointRow {
                delta: delta.to_string(),
                case: name.to_string(),
                runs: fit.map_or(0, |f| f.n),
                fit: text,
                paper: format!("{} + {} g", p.2, p.3),
                slope: tested.as_ref().map_or("-".into(), |a| a.slope.text()),
                level: tested.as_ref().map_or("-".into(), |a| a.level.text()),
                statistic: stat,
                verdict,
            });
        }
        charts.push((*delta, r.case_series(&|name| format!("case {name}"))));
    }
    write_csv(out, "fig2_near_onset.csv", &csv)?;
    delta_charts(&out.join("fig2_near_onset.png"), "Fig. 2", &charts)?;
    let cases: Vec<&str> = PAPER_FITS.iter().map(|p| p.0).collect();
    render(
        "near_onset",
        json!({ "found": true, "rows": joint, "deltas": DELTAS, "seeds": NEAR_SEEDS.len(),
                "cut_rows": cut_rows(sweeps, out), "cases": cases }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bracket(g: &str, low: Option<f64>, high: Option<f64>) -> Bracket {
        Bracket {
            labels: vec!["6.0".into(), g.into()],
            low,
            high,
            window_end: None,
            next_none: None,
            probes: Vec::new(),
            refused: Vec::new(),
        }
    }

    #[test]
    fn a_point_keeps_its_onset_only_in_the_first_search_that_settles_it() {
        // The whole bed: 2.0 has waves at its lowest probe (no onset), 2.5 is settled.
        let mut whole = vec![bracket("2.0", None, Some(0.8)), bracket("2.5", Some(1.35), Some(1.4))];
        // Above lift-off: 2.0 settled there, 2.5 repeated as a control.
        let mut lifted = vec![bracket("2.0", Some(1.25), Some(1.3)), bracket("2.5", Some(1.35), Some(1.4))];
        keep_first_settled(&mut [&mut whole, &mut lifted], &[vec![false, true], vec![true, true]]);
        assert_eq!(whole[1].onset(), Some(1.375), "the first search keeps what it settled");
        assert_eq!(lifted[1].onset(), None, "the control is not read twice");
        assert_eq!(lifted[0].onset(), Some(1.275), "the lifted search settles what the first left open");
        assert_eq!(whole[0].onset(), None);
        // The runs of each point are read at the onset they were planned from.
        let run = |g: &str, accel: f64| SweepResult {
            axes: vec![
                (GAMMA.into(), "6.0".into()),
                (G.into(), g.into()),
                ("accel".into(), accel.to_string()),
            ],
            row: crate::study::sweep::ResultRow::new("", None, Status::Ok, 0.0, String::new()),
        };
        let brackets: Vec<Bracket> = whole.into_iter().chain(lifted).collect();
        let by = by_delta(&[run("2.0", 1.275 * 1.1), run("2.5", 1.375 * 1.2)], &brackets);
        assert_eq!(by.iter().map(|(d, rs)| (*d, rs.len())).collect::<Vec<_>>(), vec![(0.1, 1), (0.2, 1)]);
    }
}
