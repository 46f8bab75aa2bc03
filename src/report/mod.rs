//! The reproduction of Aoki & Akiyama (1996): runs the committed sweeps
//! (`sweeps/paper/*.toml`, resumable), then sets every number of the paper beside
//! the project's measurement with a verdict, in `REPORT.md` with its CSVs and PNGs.
//!
//! One file per figure or section; each computes its numbers and renders its
//! template (`templates/paper/`), where the prose lives.
//!
//! Waves are present in a run when the best sinusoid explains at least
//! `WAVE_CONTRAST` of the variance of h(x) after the transient, it has at least
//! `MIN_HEAPS` heaps (one tilted surface sloshing from wall to wall is not a
//! wave pattern), and the pattern is period doubled (h(x) anti-correlated one
//! cycle on, correlated two cycles on).

mod eq9;
mod fig1;
mod fig2;
mod fig3;
mod fit;
mod nowave;
mod onset;

use crate::io::template;
use crate::io::write_atomic;
use crate::observe::statistics::Estimate;
use crate::study::sweep::{RESULTS, Sweep, SweepOptions, SweepResult, read_results, run_sweep};
use anyhow::bail;
use serde::Serialize;
use std::collections::BTreeMap;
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

/// The sweeps' axis columns the report reads.
const GAMMA: &str = "gamma_n+gamma_s";
const G: &str = "g_s / (2 pi)^2";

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
            let o = run_sweep(
                &sweep,
                &SweepOptions { out: opts.out.join(name), jobs: opts.jobs, progress: opts.progress },
            )?;
            errors.extend(o.errors);
        }
        if !errors.is_empty() {
            bail!("{} run(s) failed (run again to retry them):\n  {}", errors.len(), errors.join("\n  "));
        }
    }
    let text = build(&opts.out)?;
    let path = opts.out.join("REPORT.md");
    write_atomic(&path, text.as_bytes())?;
    Ok(path)
}

/// The whole report, section by section.
fn build(out: &Path) -> anyhow::Result<String> {
    let fig2 = fig2::section(out)?;
    let sections = vec![
        fig1::section(out)?,
        fig2.text.clone(),
        fig2::lammps_section(out)?,
        eq9::section(out, fig2.accel.as_ref())?,
        fig3::section(out, fig2.accel.as_ref())?,
        onset::section(out, "fig3-onset", "hertz")?,
        nowave::section(out)?,
        onset::section(out, "onset", "wca")?,
        onset::depth_section(out)?,
    ];
    template::render(
        "paper/report.md",
        serde_json::json!({
            "version": env!("CARGO_PKG_VERSION"), "commit": env!("VIBROBED_GIT_COMMIT"),
            "wave_contrast": WAVE_CONTRAST.to_string(), "min_heaps": MIN_HEAPS.to_string(),
            "sections": sections,
        }),
    )
}

/// The rows of a sweep's results (None when it has none yet).
fn read_rows(out: &Path, sweep: &str) -> Option<Vec<SweepResult>> {
    read_results(&out.join(sweep).join(RESULTS)).ok().filter(|rows| !rows.is_empty())
}

/// Whether a run shows the wave pattern (see the module's doc).
fn waves(r: &SweepResult) -> bool {
    let row = &r.row;
    ok(r)
        && row.contrast.is_some_and(|c| c >= WAVE_CONTRAST)
        && row.heaps.is_some_and(|h| h >= MIN_HEAPS)
        && row.period_doubled == Some(true)
}

fn ok(r: &SweepResult) -> bool {
    r.row.status == "ok"
}

/// The values a column takes, in order.
fn distinct(rows: &[SweepResult], axis: &str) -> Vec<f64> {
    let mut v: Vec<f64> = rows.iter().filter_map(|r| r.axis(axis)).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// Group rows by (gamma, g) label, in numeric order.
fn by_point(rows: &[SweepResult]) -> BTreeMap<(i64, i64), Vec<&SweepResult>> {
    let key = |r: &SweepResult| {
        let k = |axis: &str| (r.axis(axis).unwrap_or(f64::NAN) * 1000.0).round() as i64;
        (k(GAMMA), k(G))
    };
    let mut m: BTreeMap<(i64, i64), Vec<&SweepResult>> = BTreeMap::new();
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

/// An estimate over seeds as the tables show it: mean ± SE (the mean alone for one seed).
fn pm(e: &Estimate) -> String {
    if e.n > 1 { format!("{:.2} ± {:.2}", e.mean, e.se) } else { format!("{:.2}", e.mean) }
}

/// Write a CSV beside the report.
fn write_csv(out: &Path, name: &str, text: &str) -> anyhow::Result<()> {
    write_atomic(&out.join(name), text.as_bytes())?;
    Ok(())
}

/// A section's template with its context; `sweep` names the results it needs
/// when they are missing.
fn render(name: &str, context: impl Serialize) -> anyhow::Result<String> {
    template::render(&format!("paper/{name}.md"), context)
}
