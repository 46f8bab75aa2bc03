//! Fig. 2: lambda against g_s in the readings of "near the threshold", its
//! fits (Eq. 6), and the same scenes in LAMMPS. Fig. 3 reads its sweep the
//! same way ([`reading`]).

use super::fit::{Fit, design_of, joint_verdict};
use super::{G, GAMMA, by_point, case_name, pm, read_rows, render, wave_length, write_csv};
use crate::io::plot::{self, Series};
use crate::observe::statistics::{Estimate, compare, estimate, student_t_quantile};
use crate::study::sweep::SweepResult;
use plotters::style::{BLUE, GREEN, MAGENTA, RED, RGBColor};
use serde::Serialize;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

pub const PAPER_ONSET: f64 = 0.75;
pub const PAPER_UNSTABLE_I: f64 = 2.25;
/// Eq. (6) fits: (case, gamma, lambda_s0, alpha per unit g_s / (2 pi)^2, Eq. 9's D in mm).
pub const PAPER_FITS: &[(&str, f64, f64, f64, f64)] = &[
    ("I", 2.0, 9.1, 16.3, 0.32),
    ("I (all points)", 2.0, 13.5, 12.2, 0.43),
    ("II", 4.0, 8.7, 18.1, 0.29),
    ("III", 6.0, 7.0, 21.4, 0.25),
];

pub const CASE_COLOURS: [RGBColor; 3] = [BLUE, RED, GREEN];

/// The g_s points of the paper's own fits (single runs): case I without its last
/// two points, and with them; cases II and III over the whole range. Read off
/// Fig. 2 (0.25 apart above the paper's lower limit 0.75); the estimate of the
/// paper's uncertainty rests on them.
fn paper_design(fit_name: &str) -> Vec<f64> {
    let upto =
        |hi: f64| (0..).map(|k| 1.0 + 0.25 * k as f64).take_while(|g| *g <= hi + 1e-9).collect::<Vec<_>>();
    match fit_name {
        "I" => upto(2.0),
        _ => upto(2.5),
    }
}

/// A fit against the paper's line of the same name, in one joint test of
/// intercept and slope (`fit::joint_verdict`): the paper's (lambda_s0, alpha),
/// the statistic and whether they agree. None without a paper line or a statistic.
pub fn against_paper(name: &str, fit: &Fit) -> Option<((f64, f64), f64, bool)> {
    let p = PAPER_FITS.iter().find(|p| p.0 == name)?;
    let (q, ok) = joint_verdict(fit, (p.2, p.3), design_of(&paper_design(name)))?;
    Some(((p.2, p.3), q, ok))
}

/// The joint verdict in words.
pub fn agreement(ok: bool) -> &'static str {
    if ok { "**agrees**" } else { "**disagrees**" }
}

/// The fits of one reading of Fig. 2 (or of Fig. 3), by case label.
pub struct Reading {
    pub fits: Vec<(String, f64, Option<Fit>)>,
    /// Lowest and highest g with waves in every seed, per gamma.
    pub span: Vec<(f64, Option<(f64, f64)>)>,
    /// Per point: gamma, g, lambda over wave seeds, seeds with waves, seeds.
    pub points: Vec<(f64, f64, Option<Estimate>, usize, usize)>,
}

/// The points and fits of `rows`, with `wave_length` the rule that says whether a
/// run shows waves (and its wavelength if so).
pub fn reading(
    rows: &[SweepResult],
    exclude_from: Option<f64>,
    wave_length: &dyn Fn(&SweepResult) -> Option<f64>,
) -> Reading {
    let mut points = Vec::new();
    for ((_, _), rs) in by_point(rows) {
        let (gamma, g) = (rs[0].axis(GAMMA).unwrap_or(f64::NAN), rs[0].axis(G).unwrap_or(f64::NAN));
        let lambdas: Vec<f64> = rs.iter().filter_map(|r| wave_length(r)).collect();
        let est = (!lambdas.is_empty()).then(|| estimate(&lambdas));
        points.push((gamma, g, est, lambdas.len(), rs.len()));
    }
    let mut gammas: Vec<f64> = points.iter().map(|p| p.0).collect();
    gammas.dedup();
    let mut fits = Vec::new();
    let mut span = Vec::new();
    for &gamma in &gammas {
        let all_waves: Vec<f64> = points.iter().filter(|p| p.0 == gamma && p.3 == p.4).map(|p| p.1).collect();
        span.push((gamma, all_waves.first().zip(all_waves.last()).map(|(a, b)| (*a, *b))));
        let runs = |limit: f64| -> Vec<(f64, f64)> {
            rows.iter()
                .filter(|r| r.axis(GAMMA) == Some(gamma) && r.axis(G).is_some_and(|g| g < limit))
                .filter_map(|r| Some((r.axis(G)?, wave_length(r)?)))
                .collect()
        };
        let name = case_name(gamma).to_string();
        match exclude_from.filter(|_| gamma == 2.0) {
            Some(limit) => {
                fits.push((name.clone(), gamma, Fit::of(&runs(limit))));
                fits.push((format!("{name} (all points)"), gamma, Fit::of(&runs(f64::INFINITY))));
            }
            None => {
                let label = if name == "-" { format!("gamma = {gamma}") } else { name };
                fits.push((label, gamma, Fit::of(&runs(f64::INFINITY))));
            }
        }
    }
    Reading { fits, span, points }
}

/// A row of the points table.
#[derive(Serialize)]
pub struct PointRow {
    gamma: String,
    g: String,
    waves: usize,
    seeds: usize,
    lambda: String,
}

/// A row of the fits table; `fit` is None when fewer than three runs have waves.
#[derive(Serialize)]
pub struct FitRow {
    name: String,
    fit: Option<FitCells>,
}

#[derive(Serialize)]
struct FitCells {
    runs: usize,
    intercept: String,
    slope: String,
    paper: String,
    chi2: String,
    verdict: String,
}

impl Reading {
    pub fn point_rows(&self) -> Vec<PointRow> {
        let row = |&(gamma, g, e, w, n): &(f64, f64, Option<Estimate>, usize, usize)| PointRow {
            gamma: gamma.to_string(),
            g: g.to_string(),
            waves: w,
            seeds: n,
            lambda: e.as_ref().map_or("-".to_string(), pm),
        };
        self.points.iter().map(row).collect()
    }

    /// The fits against the paper's, with their CSV lines appended to `csv`.
    pub fn fit_rows(&self, csv: &mut String, label: &str) -> Vec<FitRow> {
        let mut rows = Vec::new();
        for (name, _, fit) in &self.fits {
            let cells = fit.map(|f| {
                let (ci0, ci1) = (f.ci(f.se_intercept), f.ci(f.se_slope));
                let joint = against_paper(name, &f);
                let (q, ok) = joint.map_or((f64::NAN, String::new()), |j| (j.1, j.2.to_string()));
                let _ =
                    writeln!(csv, "{label},{name},{},{},{ci0},{},{ci1},{q},{ok}", f.n, f.intercept, f.slope);
                FitCells {
                    runs: f.n,
                    intercept: format!("{:.1} ± {ci0:.1}", f.intercept),
                    slope: format!("{:.1} ± {ci1:.1}", f.slope),
                    paper: joint.map_or("-".into(), |j| format!("{} + {} g", j.0.0, j.0.1)),
                    chi2: joint.map_or("-".into(), |j| format!("{:.2}", j.1)),
                    verdict: joint.map_or("-".into(), |j| agreement(j.2).to_string()),
                }
            });
            rows.push(FitRow { name: name.clone(), fit: cells });
        }
        rows
    }

    /// Each fit's joint verdict against the paper, in words, by fit name.
    pub fn verdicts(&self) -> Vec<(String, String)> {
        let word = |name: &str, fit: &Option<Fit>| match fit {
            None => "no fit (< 3 runs with waves)".to_string(),
            Some(f) => against_paper(name, f)
                .map_or("-".into(), |j| format!("{} (chi-square {:.2}, {} runs)", agreement(j.2), j.1, f.n)),
        };
        self.fits.iter().map(|(name, _, fit)| (name.clone(), word(name, fit))).collect()
    }
}

/// What one reading of Fig. 2 shows, for choosing between the readings.
#[derive(Serialize)]
struct ReadingSummary {
    label: String,
    first_i: String,
    last_i: String,
    /// Points with waves in every seed, cases I, II, III.
    wave_points: [usize; 3],
    agreeing: usize,
    decided: usize,
}

impl ReadingSummary {
    fn of(label: String, r: &Reading) -> ReadingSummary {
        let span = r.span.iter().find(|p| p.0 == 2.0).and_then(|p| p.1);
        let count = |gamma: f64| r.points.iter().filter(|p| p.0 == gamma && p.4 > 0 && p.3 == p.4).count();
        let joint: Vec<bool> =
            r.fits.iter().filter_map(|(name, _, fit)| Some(against_paper(name, fit.as_ref()?)?.2)).collect();
        let (agreeing, decided) = (joint.iter().filter(|ok| **ok).count(), joint.len());
        let g = |v: Option<f64>| v.map_or("-".into(), |g| g.to_string());
        ReadingSummary {
            label,
            first_i: g(span.map(|s| s.0)),
            last_i: g(span.map(|s| s.1)),
            wave_points: [count(2.0), count(4.0), count(6.0)],
            agreeing,
            decided,
        }
    }
}

/// One case's mean lambda per g_s (seeds with waves), with standard errors.
pub fn points_series(r: &Reading, gamma: f64, colour: RGBColor, label: String) -> Series {
    let se = |e: &Estimate| if e.se.is_finite() { e.se } else { 0.0 };
    let points =
        r.points.iter().filter(|p| p.0 == gamma).filter_map(|p| p.2.map(|e| (p.1, e.mean, se(&e)))).collect();
    Series { label, colour, points, line: false, thin: false, marked: false }
}

/// A fitted line across the g_s range of the figures.
/// A fitted line, and its 95 % confidence band (thin, unlabelled): at g,
/// lambda_s0 + alpha g +- t sqrt(var a + 2 g cov + g^2 var b).
pub fn fit_series(f: &Fit, colour: RGBColor, label: &str) -> Vec<Series> {
    let c = f.covariance();
    let t = f.ci(1.0);
    let gs: Vec<f64> = (0..=40).map(|k| 0.5 + 0.05 * k as f64).collect();
    // Pale, so the band is not read as one of the paper's (thin) lines.
    let pale = |c: u8| ((c as u16 + 2 * 255) / 3) as u8;
    let band = |sign: f64| Series {
        label: String::new(),
        colour: RGBColor(pale(colour.0), pale(colour.1), pale(colour.2)),
        points: gs
            .iter()
            .map(|&g| {
                let se = (c[0][0] + 2.0 * g * c[0][1] + g * g * c[1][1]).max(0.0).sqrt();
                (g, f.intercept + f.slope * g + sign * t * se, 0.0)
            })
            .collect(),
        line: true,
        thin: true,
        marked: false,
    };
    vec![
        Series {
            label: format!("{label}: {:.1} + {:.1} g (pale: its 95 % band)", f.intercept, f.slope),
            colour,
            points: vec![(0.5, f.intercept + 0.5 * f.slope, 0.0), (2.5, f.intercept + 2.5 * f.slope, 0.0)],
            line: true,
            thin: false,
            marked: false,
        },
        band(1.0),
        band(-1.0),
    ]
}

impl Reading {
    /// Each case's points and fitted line, one colour a case (the fits with all
    /// points left out), labelled `case_label(name)`.
    pub fn case_series(&self, case_label: &dyn Fn(&str) -> String) -> Vec<Series> {
        self.fits
            .iter()
            .filter(|f| !f.0.contains("all"))
            .enumerate()
            .flat_map(|(k, (name, gamma, fit))| {
                let colour = CASE_COLOURS[k % 3];
                let mut v = vec![points_series(
                    self,
                    *gamma,
                    colour,
                    format!("{}, runs with waves", case_label(name)),
                )];
                v.extend(fit.iter().flat_map(|f| fit_series(f, colour, "fit")));
                v
            })
            .collect()
    }
}

/// Every case's points and fit, with the paper's lines drawn thin beside them.
pub fn lambda_series(r: &Reading) -> Vec<Series> {
    let mut series = Vec::new();
    for (name, gamma, fit) in &r.fits {
        let colour = CASE_COLOURS[(*gamma as usize / 2).saturating_sub(1) % 3];
        if !name.contains("all points") {
            series.push(points_series(
                r,
                *gamma,
                colour,
                format!("case {name} (gamma = {gamma}), runs with waves"),
            ));
        }
        series.extend(fit.iter().flat_map(|f| fit_series(f, colour, &format!("fit {name}"))));
    }
    for (k, p) in PAPER_FITS.iter().enumerate() {
        let colour = if k == 1 { MAGENTA } else { CASE_COLOURS[(p.1 as usize / 2).saturating_sub(1) % 3] };
        series.push(Series {
            label: format!("paper {}: {} + {} g", p.0, p.2, p.3),
            colour,
            points: vec![(0.5, p.2 + 0.5 * p.3, 0.0), (2.5, p.2 + 2.5 * p.3, 0.0)],
            line: true,
            thin: true,
            marked: false,
        });
    }
    series
}

/// The Fig. 2 section, and the Gamma-held reading the sections after it use.
pub struct Fig2 {
    pub text: String,
    pub accel: Option<Reading>,
}

#[derive(Serialize)]
struct ReadingView {
    label: &'static str,
    sweep: &'static str,
    found: bool,
    points: Vec<PointRow>,
    fits: Vec<FitRow>,
    spans: Vec<String>,
    onset: String,
    at_onset: String,
    onset_verdict: String,
    at_unstable: String,
    unstable_contrasts: String,
}

/// A fit's verdicts in every reading, for the side-by-side table.
#[derive(Serialize)]
struct SideBySide {
    case: String,
    cells: Vec<String>,
}

/// `near`: the readings at the onset's 1 + delta, set beside the two held here.
pub fn section(out: &Path, near: Option<&[(f64, Reading)]>) -> anyhow::Result<Fig2> {
    let mut csv = String::from("reading,case,runs,lambda_s0,ci95_lambda_s0,alpha,ci95_alpha,chi2,agrees\n");
    let mut pts = String::from("reading,gamma,g_s_over_2pi2,seeds_with_waves,seeds,lambda_mean,lambda_se\n");
    let mut accel = None;
    let mut charts = Vec::new();
    let mut summaries = Vec::new();
    let mut views = Vec::new();
    let mut verdicts: Vec<(String, Vec<(String, String)>)> = Vec::new();
    for (sweep, label) in [("fig2-accel", "Gamma = 1.2 held"), ("fig2-amplitude", "A = 1.2 held")] {
        let Some(rows) = read_rows(out, sweep) else {
            views.push(ReadingView::missing(label, sweep));
            continue;
        };
        let r = reading(&rows, Some(PAPER_UNSTABLE_I), &wave_length);
        for (gamma, g, e, w, n) in &r.points {
            let (m, se) = e.map_or((f64::NAN, f64::NAN), |e| (e.mean, e.se));
            let _ = writeln!(pts, "{label},{gamma},{g},{w},{n},{m},{se}");
        }
        let spans = r
            .span
            .iter()
            .map(|(gamma, span)| {
                let text = span.map_or("none".to_string(), |(a, b)| format!("{a} to {b}"));
                format!("case {} (gamma = {gamma}): {text}", case_name(*gamma))
            })
            .collect();
        let i_at =
            |g: f64| r.points.iter().find(|p| p.0 == 2.0 && (p.1 - g).abs() < 1e-9).map(|p| (p.3, p.4));
        let onset = r.span.iter().find(|p| p.0 == 2.0).and_then(|p| p.1).map(|p| p.0);
        let seeds = |at: Option<(usize, usize)>| at.map_or("-".into(), |(w, n)| format!("{w}/{n}"));
        let onset_verdict = match (onset, i_at(PAPER_ONSET)) {
            (Some(o), Some((w, _))) if o > PAPER_ONSET && w == 0 => "**agrees**".to_string(),
            (Some(o), _) => format!("**disagrees**: onset at {o}"),
            _ => "**disagrees**: no waves".to_string(),
        };
        let unstable_contrasts = rows
            .iter()
            .filter(|r| r.axis(GAMMA) == Some(2.0) && r.axis(G) == Some(PAPER_UNSTABLE_I))
            .filter_map(|r| r.row.contrast)
            .map(|c| format!("{c:.2}"))
            .collect::<Vec<_>>()
            .join(", ");
        views.push(ReadingView {
            label,
            sweep,
            found: true,
            points: r.point_rows(),
            fits: r.fit_rows(&mut csv, label),
            spans,
            onset: onset.map_or("none".into(), |o| format!("{o} (2 pi)^2")),
            at_onset: seeds(i_at(PAPER_ONSET)),
            onset_verdict,
            at_unstable: seeds(i_at(PAPER_UNSTABLE_I)),
            unstable_contrasts,
        });
        charts.push((label, lambda_series(&r)));
        summaries.push(ReadingSummary::of(label.to_string(), &r));
        verdicts.push((label.to_string(), r.verdicts()));
        if sweep == "fig2-accel" {
            accel = Some(r);
        }
    }
    for (delta, r) in near.unwrap_or_default() {
        let label = format!("Gamma = Gamma_c (1 + {delta})");
        summaries.push(ReadingSummary::of(label.clone(), r));
        verdicts.push((label, r.verdicts()));
    }
    let side: Vec<SideBySide> = PAPER_FITS
        .iter()
        .map(|p| SideBySide {
            case: p.0.to_string(),
            cells: verdicts
                .iter()
                .map(|(_, v)| v.iter().find(|f| f.0 == p.0).map_or("not run".into(), |f| f.1.clone()))
                .collect(),
        })
        .collect();
    let headers: Vec<&String> = verdicts.iter().map(|v| &v.0).collect();
    write_csv(out, "fig2_fits.csv", &csv)?;
    write_csv(out, "fig2_points.csv", &pts)?;
    if !charts.is_empty() {
        plot::png(&out.join("fig2_lambda.png"), (1100, 520 * charts.len() as u32), |a| {
            for (area, (label, series)) in a.split_evenly((charts.len(), 1)).iter().zip(&charts) {
                plot::xy_chart(
                    area,
                    &format!("Fig. 2, {label}: lambda vs g_s (thin: the paper's fits)"),
                    ("g_s / (2 pi)^2", "lambda / d"),
                    (0.4, 2.6),
                    (0.0, 70.0),
                    series,
                );
            }
        })?;
    }
    let compared = summaries.len() >= 2;
    let text = render(
        "fig2",
        json!({
            "readings": views, "summaries": summaries, "compared": compared, "chart": !charts.is_empty(),
            "side": side, "headers": headers,
            "paper_onset": PAPER_ONSET.to_string(), "paper_unstable_i": PAPER_UNSTABLE_I.to_string(),
        }),
    )?;
    Ok(Fig2 { text, accel })
}

impl ReadingView {
    fn missing(label: &'static str, sweep: &'static str) -> ReadingView {
        ReadingView {
            label,
            sweep,
            found: false,
            points: Vec::new(),
            fits: Vec::new(),
            spans: Vec::new(),
            onset: String::new(),
            at_onset: String::new(),
            onset_verdict: String::new(),
            at_unstable: String::new(),
            unstable_contrasts: String::new(),
        }
    }
}

#[derive(Serialize)]
struct LammpsRow {
    case: &'static str,
    g: String,
    native_waves: usize,
    native_seeds: usize,
    lammps_waves: usize,
    lammps_seeds: usize,
    native: String,
    lammps: String,
    z: String,
}

/// Fig. 2's scenes run by LAMMPS against the native runs of the same seeds.
pub fn lammps_section(out: &Path) -> anyhow::Result<String> {
    let (Some(lmp), Some(native)) = (read_rows(out, "fig2-lammps"), read_rows(out, "fig2-accel")) else {
        return render("fig2_lammps", json!({ "found": false }));
    };
    let native_points = by_point(&native);
    let mut csv = String::from(
        "gamma,g_s_over_2pi2,native_waves,lammps_waves,native_lambda,native_se,lammps_lambda,lammps_se\n",
    );
    let mut rows = Vec::new();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let mut waves_agree = true;
    for (key, rs) in by_point(&lmp) {
        let Some(ns) = native_points.get(&key) else { continue };
        let seeds: Vec<&str> = rs.iter().map(|r| r.label("seed").unwrap_or("")).collect();
        let ns: Vec<&SweepResult> =
            ns.iter().copied().filter(|r| seeds.contains(&r.label("seed").unwrap_or(""))).collect();
        let lam = |v: &[&SweepResult]| {
            let l: Vec<f64> = v.iter().filter_map(|r| wave_length(r)).collect();
            (!l.is_empty()).then(|| estimate(&l))
        };
        let (en, el) = (lam(&ns), lam(&rs));
        let shows = |v: &[&SweepResult]| v.iter().filter(|r| wave_length(r).is_some()).count();
        let (wn, wl) = (shows(&ns), shows(&rs));
        waves_agree &= (wn > 0) == (wl > 0);
        let gamma = rs[0].axis(GAMMA).unwrap_or(f64::NAN);
        let g = rs[0].axis(G).unwrap_or(f64::NAN);
        let show = |e: &Option<Estimate>| e.as_ref().map_or("-".into(), pm);
        let z = match (en, el) {
            (Some(x), Some(y)) if x.n > 1 && y.n > 1 => {
                format!("{:+.2}", (x.mean - y.mean) / (x.se * x.se + y.se * y.se).sqrt())
            }
            _ => "-".into(),
        };
        rows.push(LammpsRow {
            case: case_name(gamma),
            g: g.to_string(),
            native_waves: wn,
            native_seeds: ns.len(),
            lammps_waves: wl,
            lammps_seeds: rs.len(),
            native: show(&en),
            lammps: show(&el),
            z,
        });
        let num = |e: &Option<Estimate>| e.map_or((f64::NAN, f64::NAN), |e| (e.mean, e.se));
        let _ = writeln!(
            csv,
            "{gamma},{g},{wn},{wl},{},{},{},{}",
            num(&en).0,
            num(&en).1,
            num(&el).0,
            num(&el).1
        );
        if let (Some(x), Some(y)) = (en, el)
            && x.n > 1
            && y.n > 1
        {
            a.push(x);
            b.push(y);
        }
    }
    write_csv(out, "fig2_lammps.csv", &csv)?;
    // Pooled over the points: the mean of native - LAMMPS, whose spread over the
    // points includes the seed noise (more power than two seeds per point give).
    let diffs: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x.mean - y.mean).collect();
    let beyond = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| (x.mean - y.mean).abs() > 2.0 * (x.se * x.se + y.se * y.se).sqrt())
        .count();
    let pooled = (diffs.len() > 2).then(|| {
        let d = estimate(&diffs);
        let t = d.mean.abs() / d.se;
        let bound = student_t_quantile(1.0 - 0.01 / 2.0, (d.n - 1) as f64);
        json!({
            "n": d.n, "mean": format!("{:+.2}", d.mean), "se": format!("{:.2}", d.se),
            "t": format!("{t:.2}"), "bound": format!("{bound:.2}"),
            "verdict": if t <= bound { "**agree**" } else { "**disagree**" },
        })
    });
    let c = compare("lambda", a, b, 0.01);
    render(
        "fig2_lammps",
        json!({
            "found": true, "rows": rows, "beyond": beyond, "points": diffs.len(), "pooled": pooled,
            "compared": c.native.len(), "worst": format!("{:.2}", c.worst_z),
            "bound": format!("{:.2}", c.threshold),
            "verdict": if c.agree { "**agree**" } else { "**disagree**" },
            "waves_agree": if waves_agree { "**yes**" } else { "**no**" },
        }),
    )
}
