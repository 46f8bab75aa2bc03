//! The reproduction of Aoki & Akiyama (1996): runs the committed sweeps
//! (`sweeps/paper/*.toml`, resumable), then sets every number of the paper beside
//! the project's measurement with a verdict, in `REPORT.md` with its CSVs and PNGs.
//!
//! One file per figure or section; each computes its numbers and renders its
//! template (`templates/paper/`), where the prose lives.
//!
//! A run shows waves by the rule of `detector`: at some sampled phase, a period
//! doubling and a spatial pattern both significant, with two heaps or more.

mod coarsening;
mod cut_onsets;
mod depth;
mod detector;
mod eq9;
mod fig1;
mod fig2;
mod fig3;
mod fit;
mod fixed_gamma;
mod nowave;
mod onset;
mod sublift;

use crate::io::template;
use crate::io::write_atomic;
use crate::observe::statistics::Estimate;
use crate::study::onset_search::{Onset, run_onset};
use crate::study::sweep::{RESULTS, Status, Sweep, SweepOptions, SweepResult, read_results, run_sweep};
use anyhow::{Context, bail};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One stage of the campaign: an onset search, a reading at the onsets of some
/// searches (a sweep planned from their brackets), or a plain sweep; each is
/// named by its file in `sweeps/paper/` (a reading, by its results folder).
enum Stage {
    Onset(&'static str),
    Near(&'static [&'static str], &'static str),
    Sweep(&'static str),
}

/// The campaign, most needed first: the Fig. 2 onset and the reading at it, the
/// detector's checks, the held readings, the no-wave cases, Fig. 3 at its onset
/// (read again once its wider range has onsets), then the other figures. A
/// reading at the onset runs right after the searches it needs.
const STAGES: &[Stage] = &[
    Stage::Onset(onset::FIG2_ONSETS[0]),
    Stage::Onset(onset::FIG2_ONSETS[1]),
    Stage::Near(onset::FIG2_ONSETS, onset::NEAR_ONSET),
    Stage::Onset(onset::FIG2_CUTS[0].0[0]),
    Stage::Near(onset::FIG2_CUTS[0].0, onset::FIG2_CUTS[0].1),
    Stage::Onset(onset::FIG2_CUTS[1].0[0]),
    Stage::Near(onset::FIG2_CUTS[1].0, onset::FIG2_CUTS[1].1),
    Stage::Sweep("null-still"),
    Stage::Sweep("null-gamma1"),
    Stage::Sweep("fig2-accel"),
    Stage::Sweep("fig2-amplitude"),
    Stage::Sweep(fixed_gamma::FIXED),
    Stage::Onset("onset-nowave"),
    Stage::Sweep("nowave"),
    Stage::Onset(onset::FIG3_ONSETS[0]),
    Stage::Near(onset::FIG3_ONSETS, onset::NEAR_FIG3),
    Stage::Onset(onset::FIG3_ONSETS[1]),
    Stage::Near(onset::FIG3_ONSETS, onset::NEAR_FIG3),
    Stage::Onset("onset-fig3-scaled"),
    Stage::Sweep("fig1-native"),
    Stage::Sweep("fig3-hertz"),
    Stage::Sweep("depth"),
    Stage::Sweep("fig2-lammps"),
    Stage::Sweep("fig1-lammps"),
    Stage::Sweep("nowave-lammps"),
    Stage::Sweep("sublift-lammps"),
    Stage::Sweep(sublift::WIDTHS),
    Stage::Sweep(sublift::HALF_DT),
    Stage::Sweep(coarsening::LONG),
];

/// The onset searches other than Fig. 2's, for the report's section on them.
const OTHER_ONSETS: &[&str] = &[
    onset::FIG2_ONSETS[1],
    "onset-nowave",
    onset::FIG3_ONSETS[0],
    onset::FIG3_ONSETS[1],
    "onset-fig3-scaled",
];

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

/// Run what is missing (unless told not to) and write the report; returns its
/// path. The stages run in the order of `STAGES`; each resumes where it stopped.
pub fn paper(opts: &PaperOptions) -> anyhow::Result<PathBuf> {
    if opts.run {
        let mut errors = Vec::new();
        let sweep_opts = |name: &str| SweepOptions {
            progress: opts.progress,
            ..SweepOptions::new(opts.out.join(name), opts.jobs)
        };
        for stage in STAGES {
            let outcome = match stage {
                Stage::Onset(name) => {
                    let o = Onset::load(&opts.sweeps.join(format!("{name}.toml")))?;
                    run_onset(&o, &sweep_opts(name))?.errors
                }
                Stage::Near(names, name) => match onset::near_sweep(&opts.sweeps, &opts.out, names, name)? {
                    Some(sweep) => run_sweep(&sweep, &sweep_opts(name))?.errors,
                    None => Vec::new(),
                },
                Stage::Sweep(name) => {
                    let sweep = Sweep::load(&opts.sweeps.join(format!("{name}.toml")))?;
                    run_sweep(&sweep, &sweep_opts(name))?.errors
                }
            };
            errors.extend(outcome);
        }
        detector::measure_nulls(&opts.out)?;
        if !errors.is_empty() {
            bail!("{} run(s) failed (run again to retry them):\n  {}", errors.len(), errors.join("\n  "));
        }
    }
    std::fs::create_dir_all(&opts.out).with_context(|| format!("cannot create {}", opts.out.display()))?;
    let text = build(&opts.sweeps, &opts.out)?;
    let path = opts.out.join("REPORT.md");
    write_atomic(&path, text.as_bytes())?;
    Ok(path)
}

/// The whole report, section by section.
fn build(sweeps: &Path, out: &Path) -> anyhow::Result<String> {
    let near = onset::near_readings(sweeps, out);
    let fig2 = fig2::section(out, near.as_deref())?;
    let fixed = fixed_gamma::fixed_reading(out);
    let sections = vec![
        detector::section(out)?,
        onset::section(sweeps, out)?,
        onset::near_section(sweeps, out, near.as_deref())?,
        cut_onsets::section(sweeps, out)?,
        onset::others_section(sweeps, out, OTHER_ONSETS)?,
        fig3::near_section(sweeps, out, near.as_deref())?,
        fig1::section(out)?,
        fig2.text.clone(),
        fixed_gamma::section(out, fixed.as_ref())?,
        coarsening::section(out)?,
        fig2::lammps_section(out)?,
        eq9::section(out, fig2.accel.as_ref(), fixed.as_ref())?,
        fig3::section(out, fig2.accel.as_ref())?,
        nowave::section(out)?,
        sublift::section(out)?,
        depth::section(out)?,
    ];
    template::render(
        "paper/report.md",
        serde_json::json!({
            "version": env!("CARGO_PKG_VERSION"), "commit": env!("VIBROBED_GIT_COMMIT"),

            "sections": sections,
        }),
    )
}

/// The rows of a sweep's results (None when it has none yet).
fn read_rows(out: &Path, sweep: &str) -> Option<Vec<SweepResult>> {
    read_results(&out.join(sweep).join(RESULTS)).ok().filter(|rows| !rows.is_empty())
}

/// A run's wavelength when it shows waves (see `detector`), None otherwise.
fn wave_length(r: &SweepResult) -> Option<f64> {
    detector::waves(r).then_some(r.row.wave_wavelength).flatten()
}

fn ok(r: &SweepResult) -> bool {
    r.row.status == Status::Ok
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
        2.0 => "I",
        4.0 => "II",
        6.0 => "III",
        _ => "-",
    }
}

/// An estimate over seeds as the tables show it: mean ± SE (the mean alone for one seed).
fn pm(e: &Estimate) -> String {
    if e.n > 1 { format!("{:.2} ± {:.2}", e.mean, e.se) } else { format!("{:.2}", e.mean) }
}

/// Figures measured from runs' files, which are not committed: kept in the CSV
/// `name` beside the report when measured here (`found`), read back from it
/// when the runs are not on disk.
fn kept<T: Serialize + serde::de::DeserializeOwned>(out: &Path, name: &str, found: Vec<T>) -> Vec<T> {
    if !found.is_empty() {
        let mut csv = csv::Writer::from_writer(Vec::new());
        if found.iter().all(|f| csv.serialize(f).is_ok())
            && let Ok(bytes) = csv.into_inner()
        {
            let _ = write_atomic(&out.join(name), &bytes);
        }
        return found;
    }
    csv::Reader::from_path(out.join(name))
        .map(|mut r| r.deserialize().map_while(Result::ok).collect())
        .unwrap_or_default()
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
