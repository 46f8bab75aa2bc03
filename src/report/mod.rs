//! The reproduction of Aoki & Akiyama (1996): runs the committed sweeps
//! (`sweeps/paper/*.toml`, resumable), then sets every number of the paper beside
//! the project's measurement with a verdict, in `REPORT.md` with its CSVs and PNGs.
//!
//! Waves are present in a run when the best sinusoid explains at least
//! `WAVE_CONTRAST` of the variance of h(x) after the transient, it has at least
//! `MIN_HEAPS` heaps (one tilted surface sloshing from wall to wall is not a
//! wave pattern), and the pattern is period doubled (h(x) anti-correlated one
//! cycle on, correlated two cycles on).

use crate::io::dump;
use crate::io::plot::{self, Series};
use crate::observe::statistics::{Estimate, compare, estimate, student_t_quantile};
use crate::observe::surface;
use crate::physics::law::{ContactLaw, Wca};
use crate::scene::Scene;
use crate::study::sweep::{RESULTS, Sweep, SweepOptions, run_sweep};
use anyhow::{Context, bail};
use plotters::style::{BLACK, BLUE, GREEN, MAGENTA, RED, RGBColor};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The sweeps of the report, in the order they run.
pub const SWEEPS: &[&str] = &[
    "fig1-native",
    "fig2-accel",
    "fig2-amplitude",
    "fig2-lammps",
    "fig1-lammps",
    "nowave",
    "nowave-lammps",
    "fig3-hertz",
    "fig3-onset",
    "onset",
    "depth",
];

/// Fraction of h(x)'s variance the wave must explain.
pub const WAVE_CONTRAST: f64 = 0.3;
/// Fewest heaps (W / lambda) of a wave pattern.
pub const MIN_HEAPS: f64 = 2.0;
/// A 95 % interval wider than this fraction of the paper's value decides nothing.
const INCONCLUSIVE: f64 = 0.5;

/// The paper's numbers.
const PAPER_HEAPS: f64 = 5.5;
const PAPER_D_EFF: f64 = 0.71;
const PAPER_ONSET: f64 = 0.75;
const PAPER_UNSTABLE_I: f64 = 2.25;
/// Eq. (6) fits: (case, gamma, lambda_s0, alpha per unit g_s / (2 pi)^2, Eq. 9's D in mm).
const PAPER_FITS: &[(&str, f64, f64, f64, f64)] =
    &[("I", 2.0, 9.1, 16.3, 0.32), ("I, all points", 2.0, 13.5, 12.2, 0.43), ("II", 4.0, 8.7, 18.1, 0.29), ("III", 6.0, 7.0, 21.4, 0.25)];
/// Eq. (7)-(9): g_eff = 310 cm/s^2 (in mm/s^2) and f0 = 28 Hz of Melo et al.
const G_EFF_MM: f64 = 3100.0;
const F0: f64 = 28.0;

pub struct PaperOptions {
    pub sweeps: PathBuf,
    pub out: PathBuf,
    pub jobs: usize,
    pub progress: bool,
    /// Run what is missing of the sweeps first (else report on what is there).
    pub run: bool,
}

/// Run the sweeps (unless told not to) and write the report; returns its path.
pub fn paper(opts: &PaperOptions) -> anyhow::Result<PathBuf> {
    if opts.run {
        let mut errors = Vec::new();
        for name in SWEEPS {
            let sweep = Sweep::load(&opts.sweeps.join(format!("{name}.toml")))?;
            let o = run_sweep(&sweep, &SweepOptions { out: opts.out.join(name), jobs: opts.jobs, progress: opts.progress })?;
            errors.extend(o.errors);
        }
        if !errors.is_empty() {
            bail!("{} run(s) failed (run again to retry them):\n  {}", errors.len(), errors.join("\n  "));
        }
    }
    let report = Report::build(&opts.out)?;
    let path = opts.out.join("REPORT.md");
    crate::io::write_atomic(&path, report.text.as_bytes())?;
    Ok(path)
}

/// One row of a sweep's results.csv.
#[derive(Debug, Clone)]
struct Row(BTreeMap<String, String>);

impl Row {
    fn f(&self, col: &str) -> Option<f64> {
        self.0.get(col).and_then(|v| v.parse().ok())
    }
    fn ok(&self) -> bool {
        self.0.get("status").is_some_and(|s| s == "ok")
    }
    fn waves(&self) -> bool {
        self.ok()
            && self.f("contrast").is_some_and(|c| c >= WAVE_CONTRAST)
            && self.f("heaps").is_some_and(|h| h >= MIN_HEAPS)
            && self.0.get("period_doubled").is_some_and(|p| p == "true")
    }
    fn id(&self) -> &str {
        self.0.get("id").map_or("", String::as_str)
    }
}

fn read_rows(out: &Path, sweep: &str) -> Option<Vec<Row>> {
    let mut r = csv::Reader::from_path(out.join(sweep).join(RESULTS)).ok()?;
    let head = r.headers().ok()?.clone();
    let rows: Vec<Row> =
        r.records().filter_map(Result::ok).map(|rec| Row(head.iter().map(str::to_string).zip(rec.iter().map(str::to_string)).collect())).collect();
    (!rows.is_empty()).then_some(rows)
}

/// The values a column takes, in order.
fn distinct(rows: &[Row], col: &str) -> Vec<f64> {
    let mut v: Vec<f64> = rows.iter().filter_map(|r| r.f(col)).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

const GAMMA: &str = "gamma_n+gamma_s";
const G: &str = "g_s / (2 pi)^2";

/// lambda = lambda0 + alpha x by least squares, with standard errors.
#[derive(Debug, Clone, Copy)]
struct Fit {
    intercept: f64,
    slope: f64,
    se_intercept: f64,
    se_slope: f64,
    n: usize,
}

impl Fit {
    fn of(points: &[(f64, f64)]) -> Option<Fit> {
        let n = points.len();
        if n < 3 {
            return None;
        }
        let nf = n as f64;
        let mx = points.iter().map(|p| p.0).sum::<f64>() / nf;
        let my = points.iter().map(|p| p.1).sum::<f64>() / nf;
        let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
        if sxx <= 0.0 {
            return None;
        }
        let slope = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
        let intercept = my - slope * mx;
        let s2 = points.iter().map(|p| (p.1 - intercept - slope * p.0).powi(2)).sum::<f64>() / (nf - 2.0);
        Some(Fit { intercept, slope, se_intercept: (s2 * (1.0 / nf + mx * mx / sxx)).sqrt(), se_slope: (s2 / sxx).sqrt(), n })
    }
    /// Half-width of the 95 % confidence interval for an estimate with this SE.
    fn ci(&self, se: f64) -> f64 {
        student_t_quantile(0.975, (self.n - 2) as f64) * se
    }
}

/// "agrees" when the paper's value is inside our interval, else by how much it is
/// off; "inconclusive" when the interval is too wide to tell.
fn verdict(paper: f64, ours: f64, half: f64) -> String {
    if half > INCONCLUSIVE * paper.abs() && (ours - paper).abs() <= half {
        format!("inconclusive (interval ±{half:.1} wider than {:.0} % of the paper's value)", 100.0 * INCONCLUSIVE)
    } else if (ours - paper).abs() <= half {
        "**agrees**".to_string()
    } else {
        format!("**disagrees**: off by {:+.2} ({:.1}x the half-width)", ours - paper, (ours - paper).abs() / half)
    }
}

fn pm(e: &Estimate) -> String {
    if e.n > 1 { format!("{:.2} ± {:.2}", e.mean, e.se) } else { format!("{:.2}", e.mean) }
}

/// Group rows by (gamma, g) label, in numeric order.
fn by_point(rows: &[Row]) -> BTreeMap<(i64, i64), Vec<&Row>> {
    let key = |r: &Row| ((r.f(GAMMA).unwrap_or(f64::NAN) * 1000.0).round() as i64, (r.f(G).unwrap_or(f64::NAN) * 1000.0).round() as i64);
    let mut m: BTreeMap<(i64, i64), Vec<&Row>> = BTreeMap::new();
    for r in rows {
        m.entry(key(r)).or_default().push(r);
    }
    m
}

fn case_name(gamma: f64) -> &'static str {
    match gamma {
        g if g == 2.0 => "I",
        g if g == 4.0 => "II",
        g if g == 6.0 => "III",
        _ => "-",
    }
}

const CASE_COLOURS: [RGBColor; 3] = [BLUE, RED, GREEN];

struct Report {
    text: String,
}

/// The fits of one reading of Fig. 2 (or of Fig. 3), by case label.
struct Reading {
    fits: Vec<(String, f64, Option<Fit>)>,
    /// Lowest and highest g with waves in every seed, per gamma.
    span: Vec<(f64, Option<(f64, f64)>)>,
    /// Per point: gamma, g, lambda over wave seeds, seeds with waves, seeds.
    points: Vec<(f64, f64, Option<Estimate>, usize, usize)>,
}

fn reading(rows: &[Row], exclude_from: Option<f64>) -> Reading {
    let mut points = Vec::new();
    for ((_, _), rs) in by_point(rows) {
        let (gamma, g) = (rs[0].f(GAMMA).unwrap_or(f64::NAN), rs[0].f(G).unwrap_or(f64::NAN));
        let lambdas: Vec<f64> = rs.iter().filter(|r| r.waves()).filter_map(|r| r.f("wavelength")).collect();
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
                .filter(|r| r.f(GAMMA) == Some(gamma) && r.waves() && r.f(G).is_some_and(|g| g < limit))
                .filter_map(|r| Some((r.f(G)?, r.f("wavelength")?)))
                .collect()
        };
        let name = case_name(gamma).to_string();
        match exclude_from.filter(|_| gamma == 2.0) {
            Some(limit) => {
                fits.push((name.clone(), gamma, Fit::of(&runs(limit))));
                fits.push((format!("{name}, all points"), gamma, Fit::of(&runs(f64::INFINITY))));
            }
            None => fits.push((if name == "-" { format!("gamma = {gamma}") } else { name }, gamma, Fit::of(&runs(f64::INFINITY)))),
        }
    }
    Reading { fits, span, points }
}

/// What one reading of Fig. 2 shows, for choosing between the readings.
struct ReadingSummary {
    first_i: Option<f64>,
    last_i: Option<f64>,
    /// Points with waves in every seed, cases I, II, III.
    wave_points: [usize; 3],
    agreeing: usize,
    decided: usize,
}

impl ReadingSummary {
    fn of(r: &Reading) -> ReadingSummary {
        let span = r.span.iter().find(|p| p.0 == 2.0).and_then(|p| p.1);
        let count = |gamma: f64| r.points.iter().filter(|p| p.0 == gamma && p.4 > 0 && p.3 == p.4).count();
        let (mut agreeing, mut decided) = (0, 0);
        for (name, _, fit) in &r.fits {
            let (Some(f), Some(p)) = (fit, PAPER_FITS.iter().find(|p| p.0 == name)) else { continue };
            for (paper, ours, half) in [(p.2, f.intercept, f.ci(f.se_intercept)), (p.3, f.slope, f.ci(f.se_slope))] {
                let v = verdict(paper, ours, half);
                if !v.starts_with("inconclusive") {
                    decided += 1;
                    agreeing += usize::from(v.contains("agrees") && !v.contains("disagrees"));
                }
            }
        }
        ReadingSummary { first_i: span.map(|s| s.0), last_i: span.map(|s| s.1), wave_points: [count(2.0), count(4.0), count(6.0)], agreeing, decided }
    }
}

fn points_table(s: &mut String, r: &Reading) {
    let _ = writeln!(s, "| gamma_n = gamma_s | g_s / (2 pi)^2 | waves (seeds) | lambda / d (seeds with waves) |\n|---|---|---|---|");
    for (gamma, g, est, w, n) in &r.points {
        let l = est.as_ref().map_or("-".to_string(), pm);
        let _ = writeln!(s, "| {gamma} | {g} | {w}/{n} | {l} |");
    }
}

fn fits_table(s: &mut String, r: &Reading, csv: &mut String, label: &str) {
    let _ = writeln!(
        s,
        "| case | points | lambda_s0 (95 % CI) | paper | verdict | alpha (2 pi)^2 (95 % CI) | paper | verdict |\n|---|---|---|---|---|---|---|---|"
    );
    for (name, _, fit) in &r.fits {
        let paper = PAPER_FITS.iter().find(|p| p.0 == name);
        match fit {
            Some(f) => {
                let (ci0, ci1) = (f.ci(f.se_intercept), f.ci(f.se_slope));
                let (p0, p1, v0, v1) = match paper {
                    Some(p) => (format!("{}", p.2), format!("{}", p.3), verdict(p.2, f.intercept, ci0), verdict(p.3, f.slope, ci1)),
                    None => ("-".into(), "-".into(), "-".into(), "-".into()),
                };
                let _ = writeln!(s, "| {name} | {} | {:.1} ± {ci0:.1} | {p0} | {v0} | {:.1} ± {ci1:.1} | {p1} | {v1} |", f.n, f.intercept, f.slope);
                let _ = writeln!(csv, "{label},{name},{},{},{ci0},{},{ci1}", f.n, f.intercept, f.slope);
            }
            None => {
                let _ = writeln!(s, "| {name} | <3 runs with waves | - | - | no fit | - | - | no fit |");
            }
        }
    }
}

/// The effective core diameter: phi(d_eff) = E_k with Eq. (2), by bisection.
fn d_eff(ek: f64) -> f64 {
    let (mut lo, mut hi) = (0.3, Wca.range());
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if Wca.energy(mid) > ek { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

/// One case's mean lambda per g_s (seeds with waves), with standard errors.
fn points_series(r: &Reading, gamma: f64, colour: RGBColor, label: String) -> Series {
    let points =
        r.points.iter().filter(|p| p.0 == gamma).filter_map(|p| p.2.map(|e| (p.1, e.mean, if e.se.is_finite() { e.se } else { 0.0 }))).collect();
    Series { label, colour, points, line: false, thin: false }
}

/// A fitted line across the g_s range of the figures.
fn fit_series(f: &Fit, colour: RGBColor, label: &str) -> Series {
    Series {
        label: format!("{label}: {:.1} + {:.1} g", f.intercept, f.slope),
        colour,
        points: vec![(0.5, f.intercept + 0.5 * f.slope, 0.0), (2.5, f.intercept + 2.5 * f.slope, 0.0)],
        line: true,
        thin: false,
    }
}

fn lambda_series(r: &Reading) -> Vec<Series> {
    let mut series = Vec::new();
    for (k, (name, gamma, fit)) in r.fits.iter().enumerate() {
        let colour = CASE_COLOURS[(*gamma as usize / 2).saturating_sub(1) % 3];
        if !name.contains("all points") {
            series.push(points_series(r, *gamma, colour, format!("case {name} (gamma = {gamma}), runs with waves")));
        }
        series.extend(fit.as_ref().map(|f| fit_series(f, colour, &format!("fit {name}"))));
        let _ = k;
    }
    for (k, p) in PAPER_FITS.iter().enumerate() {
        let colour = if k == 1 { MAGENTA } else { CASE_COLOURS[(p.1 as usize / 2).saturating_sub(1) % 3] };
        series.push(Series {
            label: format!("paper {}: {} + {} g", p.0, p.2, p.3),
            colour,
            points: vec![(0.5, p.2 + 0.5 * p.3, 0.0), (2.5, p.2 + 2.5 * p.3, 0.0)],
            line: true,
            thin: true,
        });
    }
    series
}

/// Profiles per cycle from a run's surface.csv, and the column centres.
fn surface_profiles(path: &Path) -> anyhow::Result<(Vec<f64>, Vec<Vec<f64>>)> {
    let mut r = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut by_cycle: BTreeMap<u64, Vec<(f64, f64)>> = BTreeMap::new();
    for rec in r.records() {
        let rec = rec?;
        by_cycle.entry(rec[0].parse()?).or_default().push((rec[1].parse()?, rec[2].parse()?));
    }
    let xs = by_cycle.values().next().map(|v| v.iter().map(|p| p.0).collect()).unwrap_or_default();
    Ok((xs, by_cycle.into_values().map(|v| v.into_iter().map(|p| p.1).collect()).collect()))
}

/// The per-cycle profiles of an engine run's dump (its scene keeps every cycle).
fn dump_profiles(dir: &Path) -> anyhow::Result<(Vec<f64>, Vec<Vec<f64>>)> {
    let scene = Scene::load(Some(&dir.join("scene.toml")), &[])?;
    let frames = dump::read(&dir.join("traj.dump"))?;
    Ok((surface::columns(scene.width, scene.output.surface_bin), scene.surface_sampling().profiles(&frames, scene.dt(), |t| scene.bottom_at(t))))
}

impl Report {
    fn build(out: &Path) -> anyhow::Result<Report> {
        let mut s = String::new();
        let commit = env!("VIBROBED_GIT_COMMIT");
        let _ = writeln!(
            s,
            "# Aoki & Akiyama (1996) reproduced\n\nEvery number below is measured by vibrobed {} (commit `{commit}`) from the sweeps in \
             `sweeps/paper/`, regenerated by `vibrobed paper` (resumable; `--report-only` rewrites this file from the results). \
             Each sweep's rows are in `<sweep>/results.csv`; the tables are also in the CSV files beside this report.\n\n\
             A run shows **waves** when the best sinusoid explains at least {WAVE_CONTRAST} of the variance of h(x) over the cycles \
             after the transient (the *contrast*), has at least {MIN_HEAPS} heaps, and the pattern is period doubled (h(x) anti-correlated with itself one cycle on and \
             correlated two cycles on). Wavelengths are averaged over the seeds that show waves; ± is one standard error over seeds; \
             fits are least squares over the individual runs, with 95 % Student-t intervals.\n",
            env!("CARGO_PKG_VERSION")
        );
        Self::fig1(&mut s, out)?;
        let accel = Self::fig2(&mut s, out)?;
        Self::fig2_lammps(&mut s, out)?;
        Self::eq9(&mut s, out, accel.as_ref())?;
        Self::fig3(&mut s, out, accel.as_ref())?;
        Self::onset(
            &mut s,
            out,
            "fig3-onset",
            "### The Hertz bed's wave onset\n\nFig. 3's bed at g_s = (2 pi)^2, 60 cycles, one seed: waves (contrast) at each Gamma.",
        )?;
        Self::nowave(&mut s, out)?;
        Self::onset(
            &mut s,
            out,
            "onset",
            "## Beyond the paper: the wave onset in Gamma\n\nThe Fig. 2 bed (wca), 60 cycles, one seed: waves (contrast) at each Gamma = A (2 pi)^2 / g_s.",
        )?;
        Self::depth(&mut s, out)?;
        Ok(Report { text: s })
    }

    fn missing(s: &mut String, sweep: &str) {
        let _ = writeln!(s, "*Not measured yet: `{sweep}` has no results (run `vibrobed paper`).*\n");
    }

    /// A section's heading and preamble, and the rows of its sweep (None, said so, when it has none).
    fn section(s: &mut String, out: &Path, sweep: &str, heading: &str) -> Option<Vec<Row>> {
        let _ = writeln!(s, "{heading}\n");
        let rows = read_rows(out, sweep);
        if rows.is_none() {
            Self::missing(s, sweep);
        }
        rows
    }

    fn fig1(s: &mut String, out: &Path) -> anyhow::Result<()> {
        let _ = writeln!(
            s,
            "## Fig. 1: f/2 waves, 5.5 heaps in W = 150\n\nN = 1470, W = 150, g_s = (2 pi)^2, A = 1.2, gamma_n = gamma_s = 2, 50 cycles.\n"
        );
        let native = read_rows(out, "fig1-native");
        let lammps = read_rows(out, "fig1-lammps");
        let mut csv = String::from("engine,seed,heaps,wavelength,contrast,corr_lag1,corr_lag2,period_doubled\n");
        let mut ests = Vec::new();
        let _ = writeln!(
            s,
            "| engine | seeds | heaps | per-seed SD | period doubled | corr. 1 cycle | corr. 2 cycles | paper 5.5 |\n|---|---|---|---|---|---|---|---|"
        );
        for (label, rows) in [("native", &native), ("LAMMPS", &lammps)] {
            let Some(rows) = rows else { continue };
            let heaps: Vec<f64> = rows.iter().filter(|r| r.ok()).filter_map(|r| r.f("heaps")).collect();
            if heaps.is_empty() {
                continue;
            }
            for r in rows {
                let g = |c: &str| r.0.get(c).cloned().unwrap_or_default();
                let _ = writeln!(
                    csv,
                    "{label},{},{},{},{},{},{},{}",
                    g("seed"),
                    g("heaps"),
                    g("wavelength"),
                    g("contrast"),
                    g("corr_lag1"),
                    g("corr_lag2"),
                    g("period_doubled")
                );
            }
            let e = estimate(&heaps);
            let sd = e.se * (e.n as f64).sqrt();
            let doubled = rows.iter().filter(|r| r.0.get("period_doubled").is_some_and(|p| p == "true")).count();
            let mean = |c: &str| rows.iter().filter_map(|r| r.f(c)).sum::<f64>() / rows.len() as f64;
            let v = if (e.mean - PAPER_HEAPS).abs() <= 2.0 * sd {
                format!("**agrees** (paper within 2 SD of the seeds: {:+.1} SD)", (PAPER_HEAPS - e.mean) / sd)
            } else {
                format!("**disagrees** ({:+.1} SD)", (PAPER_HEAPS - e.mean) / sd)
            };
            let _ = writeln!(
                s,
                "| {label} | {} | {} | {sd:.2} | {doubled}/{} | {:+.2} | {:+.2} | {v} |",
                e.n,
                pm(&e),
                rows.len(),
                mean("corr_lag1"),
                mean("corr_lag2")
            );
            ests.push(e);
        }
        crate::io::write_atomic(&out.join("fig1.csv"), csv.as_bytes())?;
        if ests.is_empty() {
            Self::missing(s, "fig1-native");
            return Ok(());
        }
        if ests.len() == 2 {
            let c = compare("heaps", vec![ests[0]], vec![ests[1]], 0.01);
            let _ = writeln!(
                s,
                "\nNative against LAMMPS on the same scenes: Welch t = {:.2} against the bound {:.2} at a 1 % false-alarm rate: {}.\n",
                c.worst_z,
                c.threshold,
                if c.agree { "**agree**" } else { "**disagree**" }
            );
        }
        let _ = writeln!(
            s,
            "\nThe paper's period of two cycles: every seed counted as period doubled above has h(x) anti-correlated one cycle on and correlated two cycles on.\n"
        );
        // d_eff from the mean kinetic energy per disc (paper, ref. 10).
        if let Some(rows) = &native {
            let ek = |c: &str| estimate(&rows.iter().filter_map(|r| r.f(c)).collect::<Vec<_>>());
            let (lab, rel) = (ek("kinetic_per_disc"), ek("kinetic_per_disc_relative"));
            let _ = writeln!(
                s,
                "**Effective core diameter** (paper's ref. 10: phi(d_eff) = E_k, the mean kinetic energy per disc; paper: d_eff = {PAPER_D_EFF}).\n\n\
                 | E_k taken as | E_k (native, 8 seeds) | d_eff | paper | verdict |\n|---|---|---|---|---|\n\
                 | lab-frame kinetic energy per disc, all phases | {} | {:.3} | {PAPER_D_EFF} | {} |\n\
                 | kinetic energy relative to the bed's centre of mass | {} | {:.3} | {PAPER_D_EFF} | {} |\n\n\
                 The paper does not say which kinetic energy it used; both are shown, with 'agrees' meaning within 0.01 d.\n",
                pm(&lab),
                d_eff(lab.mean),
                if (d_eff(lab.mean) - PAPER_D_EFF).abs() <= 0.01 {
                    "**agrees**".to_string()
                } else {
                    format!("**disagrees** by {:+.3}", d_eff(lab.mean) - PAPER_D_EFF)
                },
                pm(&rel),
                d_eff(rel.mean),
                if (d_eff(rel.mean) - PAPER_D_EFF).abs() <= 0.01 {
                    "**agrees**".to_string()
                } else {
                    format!("**disagrees** by {:+.3}", d_eff(rel.mean) - PAPER_D_EFF)
                },
            );
        }
        // The nine phases 0 ... 4 pi of the first seed.
        let run = out.join("fig1-native/runs/seed=1");
        if let (Ok(frames), Ok(scene)) = (dump::read(&run.join("snapshots.lammpstrj")), Scene::load(Some(&run.join("scene.toml")), &[])) {
            let c = scene.container();
            let png = out.join("fig1_panel.png");
            plot::png(&png, plot::bed_size(frames.len()), |a| {
                plot::draw_bed(a, &frames, scene.width, &|t| c.y_b(t), "Fig. 1 bed, seed 1, after 48 cycles")
            })?;
            let _ = writeln!(s, "![The Fig. 1 bed at the phases 0 ... 4 pi after 48 cycles (seed 1, native)](fig1_panel.png)\n");
        }
        Ok(())
    }

    fn fig2(s: &mut String, out: &Path) -> anyhow::Result<Option<Reading>> {
        let _ = writeln!(
            s,
            "## Fig. 2: lambda against g_s, and which drive was held fixed\n\n\
             N = 1960, W = 200, 100 cycles, gamma_n = gamma_s = 2 (I), 4 (II), 6 (III), g_s from 0.5 to 2.5 (2 pi)^2 (seeds per point in the tables). \
             The paper says only that Fig. 2 is \"near the threshold vibration acceleration\". Two readings were run: **Gamma held** at Fig. 1's \
             A (2 pi)^2 / g_s = 1.2 (so A = 1.2 g_s / (2 pi)^2), and **A held** at Fig. 1's 1.2 (so Gamma = 1.2 / (g_s / (2 pi)^2)). \
             Case I is fitted without its last two points (g_s >= {PAPER_UNSTABLE_I}), as in the paper, and with them.\n"
        );
        let mut csv = String::from("reading,case,runs,lambda_s0,ci95_lambda_s0,alpha,ci95_alpha\n");
        let mut pts = String::from("reading,gamma,g_s_over_2pi2,seeds_with_waves,seeds,lambda_mean,lambda_se\n");
        let mut accel = None;
        let mut charts = Vec::new();
        let mut readings = Vec::new();
        for (sweep, label) in [("fig2-accel", "Gamma = 1.2 held"), ("fig2-amplitude", "A = 1.2 held")] {
            let _ = writeln!(s, "### Reading: {label}\n");
            let Some(rows) = read_rows(out, sweep) else {
                Self::missing(s, sweep);
                continue;
            };
            let r = reading(&rows, Some(PAPER_UNSTABLE_I));
            points_table(s, &r);
            let _ = writeln!(s);
            fits_table(s, &r, &mut csv, label);
            for (gamma, g, e, w, n) in &r.points {
                let (m, se) = e.map_or((f64::NAN, f64::NAN), |e| (e.mean, e.se));
                let _ = writeln!(pts, "{label},{gamma},{g},{w},{n},{m},{se}");
            }
            let _ = writeln!(s, "\nWaves in every seed (lowest and highest g_s / (2 pi)^2):");
            for (gamma, span) in &r.span {
                let text = span.map_or("none".to_string(), |(a, b)| format!("{a} to {b}"));
                let _ = writeln!(s, "- case {} (gamma = {gamma}): {text}", case_name(*gamma));
            }
            let i_at = |g: f64| r.points.iter().find(|p| p.0 == 2.0 && (p.1 - g).abs() < 1e-9).map(|p| (p.3, p.4));
            let onset = r.span.iter().find(|p| p.0 == 2.0).and_then(|p| p.1).map(|p| p.0);
            let _ = writeln!(
                s,
                "\nThe paper's lower limit (waves only for g_s > {PAPER_ONSET} (2 pi)^2): here the lowest g_s with waves in every seed of case I is {}; \
                 at {PAPER_ONSET} case I has waves in {} seeds: {}.\n",
                onset.map_or("none".into(), |o| format!("{o} (2 pi)^2")),
                i_at(PAPER_ONSET).map_or("-".into(), |(w, n)| format!("{w}/{n}")),
                match (onset, i_at(PAPER_ONSET)) {
                    (Some(o), Some((w, _))) if o > PAPER_ONSET && w == 0 => "**agrees**".to_string(),
                    (Some(o), _) => format!("**disagrees**: onset at {o}"),
                    _ => "**disagrees**: no waves".to_string(),
                }
            );
            let _ = writeln!(
                s,
                "The paper's case I \"not stable at g_s = {PAPER_UNSTABLE_I} (2 pi)^2\": here case I at {PAPER_UNSTABLE_I} shows waves in {} seeds (contrast {}).\n",
                i_at(PAPER_UNSTABLE_I).map_or("-".into(), |(w, n)| format!("{w}/{n}")),
                rows.iter()
                    .filter(|r| r.f(GAMMA) == Some(2.0) && r.f(G) == Some(PAPER_UNSTABLE_I))
                    .filter_map(|r| r.f("contrast"))
                    .map(|c| format!("{c:.2}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            charts.push((label, lambda_series(&r)));
            readings.push((label, ReadingSummary::of(&r)));
            if sweep == "fig2-accel" {
                accel = Some(r);
            }
        }
        if readings.len() == 2 {
            let _ = writeln!(
                s,
                "### Which reading reproduces Fig. 2\n\n| reading | case I: waves from | to | g_s with waves in every seed, cases I / II / III | \
                 fitted parameters agreeing with the paper (of those decided) |\n|---|---|---|---|---|"
            );
            for (label, r) in &readings {
                let _ = writeln!(
                    s,
                    "| {label} | {} | {} | {} / {} / {} | {} of {} |",
                    r.first_i.map_or("-".into(), |g| format!("{g}")),
                    r.last_i.map_or("-".into(), |g| format!("{g}")),
                    r.wave_points[0],
                    r.wave_points[1],
                    r.wave_points[2],
                    r.agreeing,
                    r.decided
                );
            }
            let _ = writeln!(
                s,
                "\nThe paper has waves in all three cases over 0.75 < g_s / (2 pi)^2 <= 2.5 (case I losing them at 2.25). With A held at 1.2, \
                 Gamma = 1.2 / (g_s / (2 pi)^2) falls below 1 beyond g_s = 1.2 (2 pi)^2: the bed no longer leaves the bottom and the waves end, so \
                 that reading cannot give Fig. 2's range whatever its slope. The reading whose waves span the paper's range is the one that \
                 reproduces it; the table says which, and the fits above by how much.\n"
            );
        }
        crate::io::write_atomic(&out.join("fig2_fits.csv"), csv.as_bytes())?;
        crate::io::write_atomic(&out.join("fig2_points.csv"), pts.as_bytes())?;
        if !charts.is_empty() {
            let png = out.join("fig2_lambda.png");
            plot::png(&png, (1100, 520 * charts.len() as u32), |a| {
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
            let _ = writeln!(s, "![lambda against g_s in both readings, with the fits and the paper's lines](fig2_lambda.png)\n");
        }
        Ok(accel)
    }

    fn fig2_lammps(s: &mut String, out: &Path) -> anyhow::Result<()> {
        let _ = writeln!(s, "## Fig. 2 in LAMMPS\n\nThe same scenes (Gamma held at 1.2, seeds 1 and 2) run by LAMMPS through the harness's decks.\n");
        let (Some(lmp), Some(native)) = (read_rows(out, "fig2-lammps"), read_rows(out, "fig2-accel")) else {
            Self::missing(s, "fig2-lammps");
            return Ok(());
        };
        let native_points = by_point(&native);
        let mut csv = String::from("gamma,g_s_over_2pi2,native_waves,lammps_waves,native_lambda,native_se,lammps_lambda,lammps_se\n");
        let _ = writeln!(
            s,
            "| case | g_s / (2 pi)^2 | waves native | waves LAMMPS | lambda native | lambda LAMMPS | difference / combined SE |\n|---|---|---|---|---|---|---|"
        );
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let mut waves_agree = true;
        for (key, rs) in by_point(&lmp) {
            let Some(ns) = native_points.get(&key) else { continue };
            let seeds: Vec<&str> = rs.iter().map(|r| r.0.get("seed").map_or("", String::as_str)).collect();
            let ns: Vec<&&Row> = ns.iter().filter(|r| seeds.contains(&r.0.get("seed").map_or("", String::as_str))).collect();
            let lam = |v: &[&Row]| {
                let l: Vec<f64> = v.iter().filter(|r| r.waves()).filter_map(|r| r.f("wavelength")).collect();
                (!l.is_empty()).then(|| estimate(&l))
            };
            let nsr: Vec<&Row> = ns.iter().map(|r| **r).collect();
            let (en, el) = (lam(&nsr), lam(&rs));
            let (wn, wl) = (nsr.iter().filter(|r| r.waves()).count(), rs.iter().filter(|r| r.waves()).count());
            waves_agree &= (wn > 0) == (wl > 0);
            let gamma = rs[0].f(GAMMA).unwrap_or(f64::NAN);
            let g = rs[0].f(G).unwrap_or(f64::NAN);
            let show = |e: &Option<Estimate>| e.as_ref().map_or("-".into(), pm);
            let z = match (en, el) {
                (Some(x), Some(y)) if x.n > 1 && y.n > 1 => format!("{:+.2}", (x.mean - y.mean) / (x.se * x.se + y.se * y.se).sqrt()),
                _ => "-".into(),
            };
            let _ = writeln!(s, "| {} | {g} | {wn}/{} | {wl}/{} | {} | {} | {z} |", case_name(gamma), nsr.len(), rs.len(), show(&en), show(&el));
            let num = |e: &Option<Estimate>| e.map_or((f64::NAN, f64::NAN), |e| (e.mean, e.se));
            let _ = writeln!(csv, "{gamma},{g},{wn},{wl},{},{},{},{}", num(&en).0, num(&en).1, num(&el).0, num(&el).1);
            if let (Some(x), Some(y)) = (en, el).clone() {
                if x.n > 1 && y.n > 1 {
                    a.push(x);
                    b.push(y);
                }
            }
        }
        crate::io::write_atomic(&out.join("fig2_lammps.csv"), csv.as_bytes())?;
        // Pooled over the points: the mean of native - LAMMPS, whose spread over the
        // points includes the seed noise (more power than two seeds per point give).
        let diffs: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x.mean - y.mean).collect();
        let beyond = a.iter().zip(&b).filter(|(x, y)| (x.mean - y.mean).abs() > 2.0 * (x.se * x.se + y.se * y.se).sqrt()).count();
        let _ = writeln!(
            s,
            "\nPer point, {beyond} of {} differences exceed twice their combined standard error; a standard error from two seeds is itself \
             uncertain by about 70 % (two seeds that happen to agree give a near-zero one), which is why the pooled test below is the verdict.",
            diffs.len()
        );
        if diffs.len() > 2 {
            let d = estimate(&diffs);
            let t = d.mean.abs() / d.se;
            let bound = student_t_quantile(1.0 - 0.01 / 2.0, (d.n - 1) as f64);
            let _ = writeln!(
                s,
                "\nPooled over the {} points, native - LAMMPS = {:+.2} ± {:.2} d: t = {t:.2} against the two-sided 1 % bound {bound:.2}: {}.",
                d.n,
                d.mean,
                d.se,
                if t <= bound { "**agree**" } else { "**disagree**" }
            );
        }
        let c = compare("lambda", a, b, 0.01);
        let _ = writeln!(
            s,
            "\nWavelengths where both have waves in both seeds, Welch t per point with a Bonferroni bound over the {} points (1 % false-alarm rate): \
             worst t = {:.2} against {:.2}: {}. Wave or no wave agree at every point: {}.\n",
            c.native.len(),
            c.worst_z,
            c.threshold,
            if c.agree { "**agree**" } else { "**disagree**" },
            if waves_agree { "**yes**" } else { "**no**" }
        );
        Ok(())
    }

    fn eq9(s: &mut String, out: &Path, accel: Option<&Reading>) -> anyhow::Result<()> {
        let _ = writeln!(
            s,
            "## Eq. (9): the particle sizes\n\nD = g_eff / (alpha g_s,c f0^2) with g_eff = 310 cm/s^2, f0 = 28 (Melo et al.), alpha per unit g_s / (2 pi)^2 \
             from the Gamma-held fits, and g_s,c the lower limit of the waves: the paper's {PAPER_ONSET}, and the one measured here.\n"
        );
        let Some(r) = accel else {
            Self::missing(s, "fig2-accel");
            return Ok(());
        };
        let onset = r.span.iter().find(|p| p.0 == 2.0).and_then(|p| p.1).map(|p| p.0);
        let mut csv = String::from("case,alpha,alpha_ci95,D_mm_paper_onset,D_mm_ci_low,D_mm_ci_high,D_mm_measured_onset,D_mm_paper\n");
        let _ = writeln!(
            s,
            "| case | alpha | D (mm), g_s,c = 0.75 (95 % CI) | D (mm), measured g_s,c | paper D (mm) | verdict |\n|---|---|---|---|---|---|"
        );
        for (name, _, fit) in &r.fits {
            let (Some(f), Some(p)) = (fit, PAPER_FITS.iter().find(|p| p.0 == name)) else { continue };
            let half = f.ci(f.se_slope);
            let d = |alpha: f64, gc: f64| G_EFF_MM / (alpha * gc * F0 * F0);
            let (lo, hi) = (d(f.slope + half, PAPER_ONSET), if f.slope > half { d(f.slope - half, PAPER_ONSET) } else { f64::INFINITY });
            let measured = onset.map_or("-".into(), |o| format!("{:.2} (g_s,c = {o})", d(f.slope, o)));
            let v = if hi - lo > 2.0 * INCONCLUSIVE * p.4 {
                "inconclusive (interval too wide)".to_string()
            } else if (lo..=hi).contains(&p.4) {
                "**agrees**".to_string()
            } else {
                format!("**disagrees** by {:+.2} mm", d(f.slope, PAPER_ONSET) - p.4)
            };
            let _ = writeln!(s, "| {name} | {:.1} | {:.2} ({lo:.2} to {hi:.2}) | {measured} | {} | {v} |", f.slope, d(f.slope, PAPER_ONSET), p.4);
            let _ = writeln!(
                csv,
                "{name},{},{half},{},{lo},{hi},{},{}",
                f.slope,
                d(f.slope, PAPER_ONSET),
                onset.map_or(f64::NAN, |o| d(f.slope, o)),
                p.4
            );
        }
        crate::io::write_atomic(&out.join("eq9.csv"), csv.as_bytes())?;
        let _ = writeln!(s);
        Ok(())
    }

    fn fig3(s: &mut String, out: &Path, accel: Option<&Reading>) -> anyhow::Result<()> {
        let Some(rows) = Self::section(
            s,
            out,
            "fig3-hertz",
            "## Fig. 3: the standard model (Eq. 10)\n\nV = k (d - r)^(5/2), k = 1.82e4, gamma_n = gamma_s = 5 and 10, on the Fig. 2 bed with Gamma held at 1.2.",
        ) else {
            return Ok(());
        };
        let r = reading(&rows, None);
        points_table(s, &r);
        let mut csv = String::from("reading,case,runs,lambda_s0,ci95_lambda_s0,alpha,ci95_alpha\n");
        let _ = writeln!(s);
        fits_table(s, &r, &mut csv, "hertz");
        crate::io::write_atomic(&out.join("fig3_fits.csv"), csv.as_bytes())?;
        if let Some(a) = accel {
            let _ = writeln!(s, "\nSame law as the WCA model? The slopes alpha with 95 % intervals, Hertz against WCA:\n");
            for (name, _, fit) in r.fits.iter().chain(a.fits.iter().filter(|f| !f.0.contains("all"))) {
                if let Some(f) = fit {
                    let _ = writeln!(
                        s,
                        "- {name}: alpha = {:.1} ± {:.1}, lambda_s0 = {:.1} ± {:.1}",
                        f.slope,
                        f.ci(f.se_slope),
                        f.intercept,
                        f.ci(f.se_intercept)
                    );
                }
            }
            let _ = writeln!(s);
        }
        let series: Vec<Series> = r
            .fits
            .iter()
            .enumerate()
            .flat_map(|(k, (name, gamma, fit))| {
                let colour = CASE_COLOURS[k % 3];
                let mut v = vec![points_series(&r, *gamma, colour, format!("{name}, runs with waves"))];
                v.extend(fit.as_ref().map(|f| fit_series(f, colour, "fit")));
                v
            })
            .collect();
        plot::png(&out.join("fig3_lambda.png"), (1100, 520), |a| {
            plot::xy_chart(a, "Fig. 3, Hertz k = 1.82e4: lambda vs g_s", ("g_s / (2 pi)^2", "lambda / d"), (0.4, 2.6), (0.0, 70.0), &series)
        })?;
        let _ = writeln!(s, "![lambda against g_s for the Hertz model](fig3_lambda.png)\n");
        Ok(())
    }

    fn nowave(s: &mut String, out: &Path) -> anyhow::Result<()> {
        let Some(rows) = Self::section(
            s,
            out,
            "nowave",
            "## The no-wave cases\n\nThe Fig. 1 bed for 100 cycles with every cycle kept. Over windows of 10 cycles: the wave contrast and the \
             one-cycle correlation of h(x) (negative when the pattern alternates, the period-doubling indicator); the peak over 2-cycle windows \
             catches heaps that last only a few cycles. The paper: no waves for gamma_n = gamma_s = 1 and for gamma_n = 4, gamma_s = 0; heaps that \
             appear and do not last for gamma_n = 0.4, gamma_s = 0. The two no-shear cases were also run by LAMMPS (seed 1).",
        ) else {
            return Ok(());
        };
        const WINDOW: usize = 10;
        let mut csv = String::from("engine,case,seed,window_start_cycle,contrast,corr_lag1\n");
        let mut series = Vec::new();
        let mut cases: BTreeMap<String, Vec<(bool, f64)>> = BTreeMap::new();
        let _ = writeln!(
            s,
            "| engine | gamma_n, gamma_s | seed | contrast per window (cycles 1-10, 11-20, ...) | peak, 2-cycle windows | last 50 cycles: contrast, corr. 1, 2 | waves at the end |\n|---|---|---|---|---|---|---|"
        );
        let lammps = read_rows(out, "nowave-lammps").unwrap_or_default();
        let all = rows.iter().map(|r| ("native", r)).chain(lammps.iter().map(|r| ("LAMMPS", r)));
        for (k, (engine, r)) in all.enumerate() {
            let case = r.0.get(GAMMA).cloned().unwrap_or_default();
            let seed = r.0.get("seed").cloned().unwrap_or_else(|| "1".into());
            let (xs, profiles) = if engine == "native" {
                surface_profiles(&out.join("nowave/runs").join(r.id()).join("surface.csv"))?
            } else {
                dump_profiles(&out.join("nowave-lammps/runs").join(r.id()))?
            };
            let width = xs.last().map_or(150.0, |x| x + xs[0]);
            let contrast = |chunk: &[Vec<f64>]| surface::dominant_wave(chunk, &xs, width).map_or(f64::NAN, |w| w.contrast);
            let mut contrasts = Vec::new();
            for (w, chunk) in profiles.chunks(WINDOW).enumerate() {
                let c1 = surface::lag_correlation(chunk, 1).unwrap_or(f64::NAN);
                let _ = writeln!(csv, "{engine},{case},{seed},{},{},{c1}", w * WINDOW + 1, contrast(chunk));
                contrasts.push(((w * WINDOW + WINDOW / 2) as f64, contrast(chunk), 0.0));
            }
            let peak = profiles.chunks(2).map(contrast).fold(0.0, f64::max);
            let last = surface::WaveReading::of(&profiles[profiles.len().saturating_sub(50)..], &xs, width);
            let lc = last.wave.map_or(f64::NAN, |w| w.contrast);
            let waves = lc >= WAVE_CONTRAST && last.period_doubled && last.wave.is_some_and(|w| w.heaps >= MIN_HEAPS);
            if engine == "native" {
                cases.entry(case.clone()).or_default().push((waves, peak));
            }
            let _ = writeln!(
                s,
                "| {engine} | {case} | {seed} | {} | {peak:.2} | {lc:.2}, {:+.2}, {:+.2} | {} |",
                contrasts.iter().map(|c| format!("{:.2}", c.1)).collect::<Vec<_>>().join(" "),
                last.corr_lag1.unwrap_or(f64::NAN),
                last.corr_lag2.unwrap_or(f64::NAN),
                if waves { "yes" } else { "no" }
            );
            let colour = [BLUE, RED, GREEN, MAGENTA, BLACK][(k / 2) % 5];
            series.push(Series {
                label: format!("{engine}: gamma_n, gamma_s = {case}, seed {seed}"),
                colour,
                points: contrasts,
                line: true,
                thin: k % 2 == 1,
            });
        }
        crate::io::write_atomic(&out.join("nowave_series.csv"), csv.as_bytes())?;
        // The noise floor of the 2-cycle peak: the case the paper and this project agree has no waves.
        let floor = cases.get("1.0+1.0").map_or(f64::NAN, |v| v.iter().map(|r| r.1).fold(0.0, f64::max));
        let _ = writeln!(s, "\n| gamma_n, gamma_s | paper | measured (native) | verdict |\n|---|---|---|---|");
        for (case, runs) in &cases {
            let ends = runs.iter().filter(|r| r.0).count();
            let peak = runs.iter().map(|r| r.1).fold(0.0, f64::max);
            let (paper, ok) = match case.as_str() {
                "2.0+2.0" => ("waves (Fig. 1)", ends == runs.len()),
                "0.4+0.0" => ("heaps appear, do not last", ends == 0 && peak > floor),
                _ => ("no waves", ends == 0),
            };
            let measured = format!("waves at the end in {ends}/{} seeds; peak 2-cycle contrast {peak:.2} (no-wave floor {floor:.2})", runs.len());
            let _ = writeln!(s, "| {case} | {paper} | {measured} | {} |", if ok { "**agrees**" } else { "**disagrees**" });
        }
        let _ = writeln!(s);
        plot::png(&out.join("nowave_contrast.png"), (1100, 520), |a| {
            plot::xy_chart(
                a,
                "wave contrast over 10-cycle windows (thin: second seed or run)",
                ("cycle", "contrast"),
                (0.0, 100.0),
                (0.0, 1.0),
                &series,
            )
        })?;
        let _ = writeln!(s, "![wave contrast over time for the no-wave cases](nowave_contrast.png)\n");
        Ok(())
    }

    fn onset(s: &mut String, out: &Path, sweep: &str, heading: &str) -> anyhow::Result<()> {
        let Some(rows) = Self::section(s, out, sweep, heading) else {
            return Ok(());
        };
        let accels = distinct(&rows, "accel");
        let mut csv = String::from("gamma,g_s_over_2pi2,accel,waves,contrast,heaps\n");
        let _ = writeln!(
            s,
            "| gamma | g_s / (2 pi)^2 | {} | onset Gamma_c |\n|---|---|{}---|",
            accels.iter().map(|a| format!("Gamma = {a}")).collect::<Vec<_>>().join(" | "),
            "---|".repeat(accels.len())
        );
        for ((_, _), rs) in by_point(&rows) {
            let (gamma, g) = (rs[0].f(GAMMA).unwrap_or(f64::NAN), rs[0].f(G).unwrap_or(f64::NAN));
            let mut cells = Vec::new();
            let mut onset = None;
            for a in &accels {
                let r = rs.iter().find(|r| r.f("accel") == Some(*a));
                let cell = r
                    .map_or("-".into(), |r| format!("{} ({:.2})", if r.waves() { "**waves**" } else { "none" }, r.f("contrast").unwrap_or(f64::NAN)));
                if let Some(r) = r {
                    let _ =
                        writeln!(csv, "{gamma},{g},{a},{},{},{}", r.waves(), r.f("contrast").unwrap_or(f64::NAN), r.f("heaps").unwrap_or(f64::NAN));
                    if r.waves() && onset.is_none() {
                        onset = Some(*a);
                    }
                }
                cells.push(cell);
            }
            let g = if g.is_nan() { "1 (fixed)".to_string() } else { g.to_string() };
            let _ = writeln!(s, "| {gamma} | {g} | {} | {} |", cells.join(" | "), onset.map_or("none".into(), |o| format!("{o}")));
        }
        crate::io::write_atomic(&out.join(format!("{sweep}.csv")), csv.as_bytes())?;
        let _ = writeln!(s);
        Ok(())
    }

    fn depth(s: &mut String, out: &Path) -> anyhow::Result<()> {
        let Some(rows) = Self::section(
            s,
            out,
            "depth",
            "## Beyond the paper: lambda against the layer depth N / W\n\nW = 200, case I, g_s = (2 pi)^2, Gamma = 1.2, 100 cycles (the paper's note 12: lambda is smaller in thin layers).",
        ) else {
            return Ok(());
        };
        let ns = distinct(&rows, "n");
        let mut csv = String::from("n,n_over_w,seeds_with_waves,seeds,lambda_mean,lambda_se\n");
        let _ = writeln!(s, "| N | N / W | waves (seeds) | lambda / d |\n|---|---|---|---|");
        for n in ns {
            let rs: Vec<&Row> = rows.iter().filter(|r| r.f("n") == Some(n)).collect();
            let l: Vec<f64> = rs.iter().filter(|r| r.waves()).filter_map(|r| r.f("wavelength")).collect();
            let e = (!l.is_empty()).then(|| estimate(&l));
            let _ = writeln!(s, "| {n} | {:.2} | {}/{} | {} |", n / 200.0, l.len(), rs.len(), e.as_ref().map_or("-".into(), pm));
            let _ = writeln!(csv, "{n},{},{},{},{},{}", n / 200.0, l.len(), rs.len(), e.map_or(f64::NAN, |e| e.mean), e.map_or(f64::NAN, |e| e.se));
        }
        crate::io::write_atomic(&out.join("depth.csv"), csv.as_bytes())?;
        let _ = writeln!(s);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_is_fitted_with_its_uncertainty() {
        let pts: Vec<(f64, f64)> = (0..10).map(|i| (i as f64 * 0.2, 9.0 + 16.0 * i as f64 * 0.2 + if i % 2 == 0 { 0.5 } else { -0.5 })).collect();
        let f = Fit::of(&pts).unwrap();
        assert!((f.slope - 16.0).abs() < 0.5 && (f.intercept - 9.0).abs() < 0.6, "{f:?}");
        assert!(f.ci(f.se_slope) > 0.0 && f.ci(f.se_slope) < 1.0);
        assert!(Fit::of(&pts[..2]).is_none());
    }

    #[test]
    fn the_papers_d_eff_and_eq9_sizes_come_back_from_its_own_numbers() {
        // phi(0.71) = E_k: the inverse returns the diameter.
        assert!((d_eff(Wca.energy(0.71)) - 0.71).abs() < 1e-9);
        // Eq. (9) with the paper's alpha and g_s,c = 0.75 gives the paper's D.
        for p in PAPER_FITS {
            let d = G_EFF_MM / (p.3 * PAPER_ONSET * F0 * F0);
            assert!((d - p.4).abs() < 0.006, "{}: {d}", p.0);
        }
    }
}
