//! The paper's no-wave cases, followed over time.

use super::{GAMMA, read_rows, render, write_csv};
use crate::io::dump;
use crate::io::plot::{self, Series};
use crate::observe::surface;
use crate::scene::Scene;
use anyhow::Context;
use plotters::style::{BLACK, BLUE, GREEN, MAGENTA, RED};
use serde::Serialize;
use serde_json::json;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// Cycles per window of the contrast series.
const WINDOW: usize = 10;

#[derive(Serialize)]
struct Row {
    engine: &'static str,
    case: String,
    seed: String,
    windows: String,
    windows_with_waves: String,
    last: String,
    waves: &'static str,
}

#[derive(Serialize)]
struct Verdict {
    case: String,
    paper: &'static str,
    measured: String,
    verdict: &'static str,
}

pub fn section(out: &Path) -> anyhow::Result<String> {
    let Some(rows) = read_rows(out, "nowave") else {
        return render("nowave", json!({ "found": false }));
    };
    let mut csv = String::from("engine,case,seed,window_start_cycle,contrast,corr_lag1,waves\n");
    let mut series = Vec::new();
    let mut table = Vec::new();
    let mut missing = Vec::new();
    let mut cases: BTreeMap<String, Vec<(bool, usize)>> = BTreeMap::new();
    let lammps = read_rows(out, "nowave-lammps").unwrap_or_default();
    let all = rows.iter().map(|r| ("native", r)).chain(lammps.iter().map(|r| ("LAMMPS", r)));
    for (k, (engine, r)) in all.enumerate() {
        let case = r.label(GAMMA).unwrap_or_default().to_string();
        let seed = r.label("seed").unwrap_or("1").to_string();
        let read = if engine == "native" {
            surface_profiles(&out.join("nowave/runs").join(&r.row.id).join("surface.csv"))
        } else {
            dump_profiles(&out.join("nowave-lammps/runs").join(&r.row.id))
        };
        // Run folders are not committed: a report from a clone says which are missing.
        let (xs, profiles) = match read {
            Ok(p) => p,
            Err(e) => {
                missing.push(format!("{engine} {}: {e:#}", r.row.id));
                continue;
            }
        };
        let width = xs.last().map_or(150.0, |x| x + xs[0]);
        let contrast =
            |chunk: &[Vec<f64>]| surface::dominant_wave(chunk, &xs, width).map_or(f64::NAN, |w| w.contrast);
        let mut contrasts = Vec::new();
        // The detector's rule on each window (phase 0): heaps that appear and die
        // show in some windows and not at the end.
        let mut windows_with_waves = 0;
        for (w, chunk) in profiles.chunks(WINDOW).enumerate() {
            let c1 = surface::lag_correlation(chunk, 1).unwrap_or(f64::NAN);
            let shows =
                surface::Evidence::of(&[surface::WaveReading::of(chunk, &xs, width)]).contrast.is_some();
            windows_with_waves += usize::from(shows);
            let start = w * WINDOW + 1;
            let _ = writeln!(csv, "{engine},{case},{seed},{start},{},{c1},{shows}", contrast(chunk));
            contrasts.push(((w * WINDOW + WINDOW / 2) as f64, contrast(chunk), 0.0));
        }
        let last = surface::WaveReading::of(&profiles[profiles.len().saturating_sub(50)..], &xs, width);
        let lc = last.wave.map_or(f64::NAN, |w| w.contrast);
        // The detector's rule on phase 0 of the last 50 cycles.
        let waves = surface::Evidence::of(&[last]).contrast.is_some();
        if engine == "native" {
            cases.entry(case.clone()).or_default().push((waves, windows_with_waves));
        }
        table.push(Row {
            engine,
            case: case.clone(),
            seed: seed.clone(),
            windows: contrasts.iter().map(|c| format!("{:.2}", c.1)).collect::<Vec<_>>().join(" "),
            windows_with_waves: format!("{windows_with_waves}/{}", contrasts.len()),
            last: format!(
                "{lc:.2}, {:+.2}, {:+.2}",
                last.corr_lag1.unwrap_or(f64::NAN),
                last.corr_lag2.unwrap_or(f64::NAN)
            ),
            waves: if waves { "yes" } else { "no" },
        });
        let colour = [BLUE, RED, GREEN, MAGENTA, BLACK][(k / 2) % 5];
        let label = format!("{engine}: gamma_n, gamma_s = {case}, seed {seed}");
        series.push(Series { label, colour, points: contrasts, line: true, thin: k % 2 == 1 });
    }
    write_csv(out, "nowave_series.csv", &csv)?;
    let verdicts: Vec<Verdict> = cases
        .iter()
        .map(|(case, runs)| {
            let ends = runs.iter().filter(|r| r.0).count();
            let windows: usize = runs.iter().map(|r| r.1).sum();
            let (paper, ok) = match case.as_str() {
                "2.0+2.0" => ("waves (Fig. 1)", ends == runs.len()),
                "0.4+0.0" => ("heaps appear, do not last", ends == 0 && windows > 0),
                _ => ("no waves", ends == 0),
            };
            let measured =
                format!("waves at the end in {ends}/{} seeds; {windows} windows with waves", runs.len());
            Verdict {
                case: case.clone(),
                paper,
                measured,
                verdict: if ok { "**agrees**" } else { "**disagrees**" },
            }
        })
        .collect();
    plot::png(&out.join("nowave_contrast.png"), (1100, 520), |a| {
        let title = "wave contrast over 10-cycle windows (thin: second seed or run)";
        plot::xy_chart(a, title, ("cycle", "contrast"), (0.0, 100.0), (0.0, 1.0), &series)
    })?;
    render("nowave", json!({ "found": true, "rows": table, "verdicts": verdicts, "missing": missing }))
}

/// Phase-0 profiles per cycle from a run's surface.csv, and the column centres.
fn surface_profiles(path: &Path) -> anyhow::Result<(Vec<f64>, Vec<Vec<f64>>)> {
    let mut r = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    let head = r.headers()?.clone();
    let col = |name: &str| {
        head.iter().position(|h| h == name).with_context(|| format!("{}: no {name}", path.display()))
    };
    let (cycle, x, h) = (col("cycle")?, col("x")?, col("h")?);
    // Phase 0 (surface.csv without a phase column has nothing else).
    let phase = head.iter().position(|h| h == "phase");
    let mut by_cycle: BTreeMap<u64, Vec<(f64, f64)>> = BTreeMap::new();
    for rec in r.records() {
        let rec = rec?;
        if phase.is_some_and(|p| rec[p].parse::<f64>().ok() != Some(0.0)) {
            continue;
        }
        by_cycle.entry(rec[cycle].parse()?).or_default().push((rec[x].parse()?, rec[h].parse()?));
    }
    let xs = by_cycle.values().next().map(|v| v.iter().map(|p| p.0).collect()).unwrap_or_default();
    Ok((xs, by_cycle.into_values().map(|v| v.into_iter().map(|p| p.1).collect()).collect()))
}

/// The per-cycle profiles of an engine run's dump (its scene keeps every cycle).
fn dump_profiles(dir: &Path) -> anyhow::Result<(Vec<f64>, Vec<Vec<f64>>)> {
    let scene = Scene::load(Some(&dir.join("scene.toml")), &[])?;
    let frames = dump::read(&dir.join("traj.dump"))?;
    let at = scene.surface_sampling();
    Ok((at.columns(), at.profiles(&frames, scene.dt(), |t| scene.bottom_at(t))))
}
