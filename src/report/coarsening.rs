//! Case III over 300 cycles (`case3-long`): is lambda still coarsening at the
//! 100 cycles the Fig. 2 readings stop at? lambda per 50-cycle window from each
//! run's h(x) at the detector's phase, its drift tested against none, the
//! slope alpha of the last window against the paper's, and the heap count of
//! the last profile beside the sinusoid fit's W / lambda.

use super::fit::Fit;
use super::fixed_gamma::{SLOPE_OFF, Tested, paper_line};
use super::{G, detector, kept, read_rows, render, wave_length};
use crate::observe::statistics::estimate;
use crate::observe::surface::dominant_wave;
use crate::study::sweep::SweepResult;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::Path;

pub const LONG: &str = "case3-long";
const WINDOWS_CSV: &str = "case3_windows.csv";
/// Cycles per window.
const WINDOW: u64 = 50;
/// The cycles before h(x) is kept (`output.transient_cycles` of the sweep file):
/// window k covers the times (TRANSIENT + k WINDOW, TRANSIENT + (k + 1) WINDOW].
const TRANSIENT: u64 = 50;
/// The drift the coarsening test states its power against: this share of the
/// mean lambda over the span between the first and last windows.
const DRIFT: f64 = 0.2;
/// Columns of the moving average that smooths the last profile before its
/// heaps are counted: 10 d, under half of any lambda measured here.
const SMOOTH: usize = 5;

/// One window of one run.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct Window {
    id: String,
    #[serde(rename = "g_s")]
    g: f64,
    from: u64,
    to: u64,
    wavelength: f64,
    /// Heaps counted in the run's last profile (on its last window only).
    #[serde(rename = "counted_heaps")]
    counted: Option<f64>,
}

/// The heaps of a profile: the stretches where its moving average stands above
/// its mean, one that reaches a wall counting half (W / lambda counts a heap
/// against a wall so).
fn count_heaps(h: &[f64]) -> f64 {
    let n = h.len();
    let half = SMOOTH / 2;
    let smooth: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(n));
            h[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect();
    let mean = smooth.iter().sum::<f64>() / n as f64;
    let up: Vec<bool> = smooth.iter().map(|v| *v > mean).collect();
    let mut heaps = 0.0;
    let mut i = 0;
    while i < n {
        if up[i] {
            let start = i;
            while i < n && up[i] {
                i += 1;
            }
            heaps += if start == 0 || i == n { 0.5 } else { 1.0 };
        } else {
            i += 1;
        }
    }
    heaps
}

/// The windows of one run from its surface.csv, at the phase its detector chose.
fn windows_of(out: &Path, r: &SweepResult) -> Option<Vec<Window>> {
    let phase = r.row.wave_phase.filter(|_| detector::waves(r))?;
    let path = out.join(LONG).join("runs").join(&r.row.id).join("surface.csv");
    let mut reader = csv::Reader::from_path(path).ok()?;
    // By window, each profile in time order (a row's time is its cycle plus its phase).
    let mut by_time: BTreeMap<(u64, u64), Vec<(f64, f64)>> = BTreeMap::new();
    for rec in reader.records().map_while(Result::ok) {
        let (Ok(cycle), Ok(p), Ok(x), Ok(h)) =
            (rec[0].parse::<u64>(), rec[1].parse::<f64>(), rec[2].parse::<f64>(), rec[3].parse::<f64>())
        else {
            continue;
        };
        if p == phase {
            by_time.entry((cycle, (p * 1e6) as u64)).or_default().push((x, h));
        }
    }
    let window_of = |(cycle, micro): (u64, u64)| {
        let t = cycle as f64 + micro as f64 * 1e-6 - TRANSIENT as f64;
        (t > 0.0).then(|| ((t / WINDOW as f64).ceil() as u64).saturating_sub(1))
    };
    let first = by_time.values().next()?;
    let xs: Vec<f64> = first.iter().map(|p| p.0).collect();
    let column = 2.0 * xs.first()?;
    let width = xs.len() as f64 * column;
    let last = by_time.values().next_back()?;
    let counted = count_heaps(&last.iter().map(|p| p.1).collect::<Vec<_>>());
    let mut windows: BTreeMap<u64, Vec<Vec<f64>>> = BTreeMap::new();
    for (&time, profile) in &by_time {
        if let Some(k) = window_of(time) {
            windows.entry(k).or_default().push(profile.iter().map(|q| q.1).collect());
        }
    }
    let last_window = *windows.keys().next_back()?;
    let mut found = Vec::new();
    for (k, profiles) in windows {
        // Only whole windows: a run's last may be cut short.
        if profiles.len() as u64 != WINDOW {
            continue;
        }
        let wave = dominant_wave(&profiles, &xs, width)?;
        let from = TRANSIENT + k * WINDOW;
        found.push(Window {
            id: r.row.id.clone(),
            g: r.axis(G)?,
            from,
            to: from + WINDOW,
            wavelength: wave.wavelength,
            counted: (k == last_window).then_some(counted),
        });
    }
    Some(found)
}

/// The windows from the runs' files where they are here (and written to the
/// CSV), else as the CSV kept them.
fn windows(out: &Path, rows: &[SweepResult]) -> Vec<Window> {
    let found: Vec<Window> = rows.iter().filter_map(|r| windows_of(out, r)).flatten().collect();
    kept(out, WINDOWS_CSV, found)
}

pub fn section(out: &Path) -> anyhow::Result<String> {
    let Some(rows) = read_rows(out, LONG) else {
        return render(
            "coarsening",
            json!({ "found": false, "sweep": LONG, "fixed": super::fixed_gamma::FIXED }),
        );
    };
    let all = windows(out, &rows);
    if all.is_empty() {
        return render(
            "coarsening",
            json!({ "found": false, "sweep": LONG, "fixed": super::fixed_gamma::FIXED }),
        );
    }
    let mut spans: Vec<(u64, u64)> = all.iter().map(|w| (w.from, w.to)).collect();
    spans.sort();
    spans.dedup();
    let mut gs: Vec<f64> = all.iter().map(|w| w.g).collect();
    gs.sort_by(f64::total_cmp);
    gs.dedup();
    // lambda at 100 cycles at the same point, from the fixed-Gamma reading.
    let hundred = read_rows(out, super::fixed_gamma::FIXED);
    let mut points = Vec::new();
    for g in &gs {
        let of_g: Vec<&Window> = all.iter().filter(|w| w.g == *g).collect();
        let cells: Vec<String> = spans
            .iter()
            .map(|s| {
                let ls: Vec<f64> =
                    of_g.iter().filter(|w| (w.from, w.to) == *s).map(|w| w.wavelength).collect();
                if ls.is_empty() { "-".into() } else { super::pm(&estimate(&ls)) }
            })
            .collect();
        let series: Vec<(f64, f64)> =
            of_g.iter().map(|w| (0.5 * (w.from + w.to) as f64, w.wavelength)).collect();
        let drift = Fit::of(&series).map(|f| {
            let mean = series.iter().map(|p| p.1).sum::<f64>() / series.len() as f64;
            let span = (spans.last().unwrap().0 - spans[0].0) as f64;
            let t = Tested::of(f.slope, f.se_slope, (f.n - 2) as f64, 0.0, DRIFT * mean / span);
            format!("{:.4} ± {:.4} d per cycle: {}", f.slope, f.se_slope, t.text())
        });
        let last: Vec<&&Window> = of_g.iter().filter(|w| w.counted.is_some()).collect();
        let fitted: Vec<f64> = last.iter().map(|w| 200.0 / w.wavelength).collect();
        let counted: Vec<f64> = last.iter().filter_map(|w| w.counted).collect();
        let at_100: Vec<f64> = hundred
            .iter()
            .flatten()
            .filter(|r| r.axis(super::GAMMA) == Some(6.0) && r.axis(G) == Some(*g))
            .filter_map(wave_length)
            .collect();
        points.push(json!({
            "g": g,
            "cells": cells,
            "drift": drift.unwrap_or("-".into()),
            "hundred": if at_100.is_empty() { "-".into() } else { super::pm(&estimate(&at_100)) },
            "fitted": if fitted.is_empty() { "-".into() } else { super::pm(&estimate(&fitted)) },
            "counted": if counted.is_empty() { "-".into() } else { super::pm(&estimate(&counted)) },
        }));
    }
    // alpha in each window, over every run's lambda there.
    let paper_alpha = paper_line("III").1;
    let alphas: Vec<serde_json::Value> = spans
        .iter()
        .map(|s| {
            let pts: Vec<(f64, f64)> =
                all.iter().filter(|w| (w.from, w.to) == *s).map(|w| (w.g, w.wavelength)).collect();
            let fit = Fit::of(&pts);
            json!({
                "span": format!("({}, {}]", s.0, s.1),
                "alpha": fit.map_or("-".into(), |f| format!("{:.1} ± {:.1}", f.slope, f.se_slope)),
                "paper": fit.map_or("-".into(), |f| Tested::of(f.slope, f.se_slope, (f.n - 2) as f64,
                    paper_alpha, SLOPE_OFF * paper_alpha).text()),
            })
        })
        .collect();
    let mut all_gs: Vec<f64> = rows.iter().filter_map(|r| r.axis(G)).collect();
    all_gs.sort_by(f64::total_cmp);
    all_gs.dedup();
    let silent: Vec<f64> = all_gs.into_iter().filter(|g| !gs.contains(g)).collect();
    render(
        "coarsening",
        json!({
            "found": true,
            "silent": silent,
            "sweep": LONG,
            "fixed": super::fixed_gamma::FIXED,
            "spans": spans.iter().map(|s| format!("({}, {}]", s.0, s.1)).collect::<Vec<_>>(),
            "points": points,
            "alphas": alphas,
            "paper_alpha": paper_alpha,
            "slope_off": SLOPE_OFF,
            "drift": DRIFT,
            "smooth": SMOOTH,
            "csv": WINDOWS_CSV,
            "runs": rows.len(),
        }),
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn heaps_are_counted_as_stretches_above_the_mean() {
        let w = 200.0;
        let h: Vec<f64> =
            (0..100).map(|i| (2.0 * std::f64::consts::PI * 6.0 * (2 * i + 1) as f64 / w).cos()).collect();
        // Six periods from wall to wall: five whole heaps and a half at each wall.
        assert_eq!(super::count_heaps(&h), 6.0);
        let shifted: Vec<f64> = h.iter().map(|v| -v).collect();
        assert_eq!(super::count_heaps(&shifted), 6.0, "troughs at the walls: six whole heaps");
        assert_eq!(super::count_heaps(&vec![1.0; 100]), 0.0, "a flat surface has no heaps");
    }
}
