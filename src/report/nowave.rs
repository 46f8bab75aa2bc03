//! The paper's no-wave cases, followed over time.

use super::detector::detector;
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
use std::path::Path;

/// Cycles per window of the contrast series.
const WINDOW: usize = 10;

#[derive(Serialize)]
struct Row {
    engine: &'static str,
    case: String,
    seed: String,
    windows: String,
    windows_with_heaps: String,
    windows_with_patterns: String,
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

/// What a stretch of cycles shows: its phase-0 contrast and correlations, and,
/// over all its sampled phases, a significant pattern (the detector's tests)
/// and heaps (the detector's rule: a pattern with the contrast cut).
#[derive(Clone, Copy, Debug, Default)]
struct Stretch {
    contrast: f64,
    corr_lag1: f64,
    corr_lag2: f64,
    pattern: bool,
    heaps: bool,
}

impl Stretch {
    fn of(phases: &[Vec<Vec<f64>>], cycles: std::ops::Range<usize>, xs: &[f64], width: f64) -> Stretch {
        let readings: Vec<surface::WaveReading> =
            phases.iter().map(|p| surface::WaveReading::of(&p[cycles.clone()], xs, width)).collect();
        let evidence = surface::Evidence::of(&readings);
        let zero = &readings[0];
        Stretch {
            contrast: zero.wave.map_or(f64::NAN, |w| w.contrast),
            corr_lag1: zero.corr_lag1.unwrap_or(f64::NAN),
            corr_lag2: zero.corr_lag2.unwrap_or(f64::NAN),
            pattern: evidence.contrast.is_some(),
            heaps: detector().waves(evidence.contrast),
        }
    }
}

/// One run's windows (first cycle, what it shows) and its last 50 cycles.
struct RunWindows {
    windows: Vec<(usize, Stretch)>,
    last: Stretch,
}

/// CSV beside the report: one row per window and one (`last50`) per run. It is
/// also what the section reads when a run's folder is not on disk (run folders
/// are not committed), so a clone's report shows the same table.
const SERIES_CSV: &str = "nowave_series.csv";
const SERIES_HEADER: &str = "engine,case,seed,window_start_cycle,contrast,corr_lag1,corr_lag2,pattern,heaps";

pub fn section(out: &Path) -> anyhow::Result<String> {
    let Some(rows) = read_rows(out, "nowave") else {
        return render("nowave", json!({ "found": false }));
    };
    let kept = kept_series(&out.join(SERIES_CSV));
    let mut csv = format!("{SERIES_HEADER}\n");
    let mut series = Vec::new();
    let mut table = Vec::new();
    let mut missing = Vec::new();
    let mut cases: BTreeMap<String, Vec<(bool, usize, usize)>> = BTreeMap::new();
    let lammps = read_rows(out, "nowave-lammps").unwrap_or_default();
    let all = rows.iter().map(|r| ("native", r)).chain(lammps.iter().map(|r| ("LAMMPS", r)));
    for (k, (engine, r)) in all.enumerate() {
        let case = r.label(GAMMA).unwrap_or_default().to_string();
        let seed = r.label("seed").unwrap_or("1").to_string();
        let key = (engine.to_string(), case.clone(), seed.clone());
        let read = if engine == "native" {
            surface_profiles(&out.join("nowave/runs").join(&r.row.id).join("surface.csv"))
        } else {
            dump_profiles(&out.join("nowave-lammps/runs").join(&r.row.id)).map(|(xs, p)| (xs, vec![p]))
        };
        let run = match read {
            Ok((xs, phases)) => {
                let width = xs.last().map_or(150.0, |x| x + xs[0]);
                let cycles = phases[0].len();
                let windows = (0..cycles)
                    .step_by(WINDOW)
                    .map(|s| (s + 1, Stretch::of(&phases, s..(s + WINDOW).min(cycles), &xs, width)))
                    .collect();
                RunWindows {
                    windows,
                    last: Stretch::of(&phases, cycles.saturating_sub(50)..cycles, &xs, width),
                }
            }
            Err(e) => match kept.get(&key) {
                Some(run) => RunWindows { windows: run.windows.clone(), last: run.last },
                None => {
                    missing.push(format!("{engine} {}: {e:#}", r.row.id));
                    continue;
                }
            },
        };
        let line = |start: &str, s: &Stretch| {
            format!(
                "{engine},{case},{seed},{start},{},{},{},{},{}\n",
                s.contrast, s.corr_lag1, s.corr_lag2, s.pattern, s.heaps
            )
        };
        for (start, w) in &run.windows {
            csv.push_str(&line(&start.to_string(), w));
        }
        csv.push_str(&line("last50", &run.last));
        let with = |f: fn(&Stretch) -> bool| run.windows.iter().filter(|w| f(&w.1)).count();
        let (heaps, patterns) = (with(|s| s.heaps), with(|s| s.pattern));
        if engine == "native" {
            cases.entry(case.clone()).or_default().push((run.last.heaps, heaps, patterns));
        }
        let last = &run.last;
        table.push(Row {
            engine,
            case: case.clone(),
            seed: seed.clone(),
            windows: run.windows.iter().map(|w| format!("{:.2}", w.1.contrast)).collect::<Vec<_>>().join(" "),
            windows_with_heaps: format!("{heaps}/{}", run.windows.len()),
            windows_with_patterns: format!("{patterns}/{}", run.windows.len()),
            last: format!("{:.2}, {:+.2}, {:+.2}", last.contrast, last.corr_lag1, last.corr_lag2),
            waves: if last.heaps { "yes" } else { "no" },
        });
        let colour = [BLUE, RED, GREEN, MAGENTA, BLACK][(k / 2) % 5];
        let label = format!("{engine}: gamma_n, gamma_s = {case}, seed {seed}");
        let points =
            run.windows.iter().map(|(s, w)| ((s - 1 + WINDOW / 2) as f64, w.contrast, 0.0)).collect();
        series.push(Series { label, colour, points, line: true, thin: k % 2 == 1, marked: false });
    }
    write_csv(out, SERIES_CSV, &csv)?;
    let verdicts: Vec<Verdict> = cases
        .iter()
        .map(|(case, runs)| {
            let ends = runs.iter().filter(|r| r.0).count();
            let heaps: usize = runs.iter().map(|r| r.1).sum();
            let patterns: usize = runs.iter().map(|r| r.2).sum();
            let (paper, ok) = match case.as_str() {
                "2.0+2.0" => ("waves (Fig. 1)", ends == runs.len()),
                "0.4+0.0" => ("heaps appear, do not last", ends == 0 && heaps > 0),
                _ => ("no waves", ends == 0),
            };
            let measured = format!(
                "heaps at the end in {ends}/{} seeds; windows with heaps: {heaps}, with any significant \
                 pattern: {patterns}",
                runs.len()
            );
            Verdict {
                case: case.clone(),
                paper,
                measured,
                verdict: if ok { "**agrees**" } else { "**disagrees**" },
            }
        })
        .collect();
    plot::png(&out.join("nowave_contrast.png"), (1100, 520), |a| {
        let title = "phase-0 wave contrast over 10-cycle windows (thin: second seed or run)";
        plot::xy_chart(a, title, ("cycle", "contrast"), (0.0, 100.0), (0.0, 1.0), &series)
    })?;
    render(
        "nowave",
        json!({ "found": true, "rows": table, "verdicts": verdicts, "missing": missing,
                "cut": detector().contrast_cut }),
    )
}

/// The windows kept in the report's own CSV, by (engine, case, seed); empty when
/// there is none or it is of another layout.
fn kept_series(path: &Path) -> BTreeMap<(String, String, String), RunWindows> {
    let mut runs: BTreeMap<(String, String, String), RunWindows> = BTreeMap::new();
    let Ok(text) = std::fs::read_to_string(path) else { return runs };
    if text.lines().next() != Some(SERIES_HEADER) {
        return runs;
    }
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let [engine, case, seed, start, contrast, c1, c2, pattern, heaps] = f[..] else { continue };
        let num = |v: &str| v.parse::<f64>().unwrap_or(f64::NAN);
        let s = Stretch {
            contrast: num(contrast),
            corr_lag1: num(c1),
            corr_lag2: num(c2),
            pattern: pattern == "true",
            heaps: heaps == "true",
        };
        let run = runs
            .entry((engine.into(), case.into(), seed.into()))
            .or_insert_with(|| RunWindows { windows: Vec::new(), last: Stretch::default() });
        match start.parse::<usize>() {
            Ok(start) => run.windows.push((start, s)),
            Err(_) => run.last = s,
        }
    }
    runs
}

/// h(x) per sampled phase, per cycle.
type Phases = Vec<Vec<Vec<f64>>>;

/// Profiles per sampled phase (each one per cycle) from a run's surface.csv, and
/// the column centres.
fn surface_profiles(path: &Path) -> anyhow::Result<(Vec<f64>, Phases)> {
    let mut r = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    let head = r.headers()?.clone();
    let col = |name: &str| {
        head.iter().position(|h| h == name).with_context(|| format!("{}: no {name}", path.display()))
    };
    let (cycle, x, h) = (col("cycle")?, col("x")?, col("h")?);
    // A surface.csv without a phase column has phase 0 only.
    let phase = head.iter().position(|h| h == "phase");
    let mut by_phase: BTreeMap<i64, BTreeMap<u64, Vec<(f64, f64)>>> = BTreeMap::new();
    for rec in r.records() {
        let rec = rec?;
        let p = phase.map_or(Ok(0.0), |p| rec[p].parse::<f64>())?;
        let at = by_phase.entry((p * 1e6).round() as i64).or_default();
        at.entry(rec[cycle].parse()?).or_default().push((rec[x].parse()?, rec[h].parse()?));
    }
    let first = by_phase.values().next().and_then(|c| c.values().next());
    let xs = first.map(|v| v.iter().map(|p| p.0).collect()).unwrap_or_default();
    let phases: Phases = by_phase
        .into_values()
        .map(|cycles| cycles.into_values().map(|v| v.into_iter().map(|p| p.1).collect()).collect())
        .collect();
    if phases.is_empty() || phases.iter().any(|p| p.len() != phases[0].len() || p.is_empty()) {
        anyhow::bail!("{}: every sampled phase needs the same cycles", path.display());
    }
    Ok((xs, phases))
}

/// The per-cycle profiles of an engine run's dump (its scene keeps every cycle).
fn dump_profiles(dir: &Path) -> anyhow::Result<(Vec<f64>, Vec<Vec<f64>>)> {
    let scene = Scene::load(Some(&dir.join("scene.toml")), &[])?;
    let frames = dump::read(&dir.join("traj.dump"))?;
    let at = scene.surface_sampling();
    Ok((at.columns(), at.profiles(&frames, scene.dt(), |t| scene.bottom_at(t))))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kept_windows_are_read_back_and_a_file_of_another_layout_is_ignored() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(SERIES_CSV);
        let text = format!(
            "{SERIES_HEADER}\nnative,1.0+1.0,1,1,0.1,-0.2,0.3,true,false\n\
             native,1.0+1.0,1,11,0.5,-0.6,0.7,true,true\nnative,1.0+1.0,1,last50,0.4,-0.5,0.6,false,false\n"
        );
        std::fs::write(&path, text).unwrap();
        let kept = kept_series(&path);
        let run = &kept[&("native".to_string(), "1.0+1.0".to_string(), "1".to_string())];
        assert_eq!(run.windows.iter().map(|w| w.0).collect::<Vec<_>>(), vec![1, 11]);
        assert!(run.windows[1].1.heaps && !run.windows[0].1.heaps && run.windows[0].1.pattern);
        assert_eq!((run.last.contrast, run.last.heaps), (0.4, false));
        std::fs::write(&path, "engine,case,seed,window_start_cycle,contrast,corr_lag1,waves\n").unwrap();
        assert!(kept_series(&path).is_empty(), "the old layout has no phases: not read");
    }
}
