//! The wave onset: for every point of a sweep's grid, the lowest value of one key
//! (Gamma by default) at which the bed shows waves, bracketed and bisected to a
//! stated resolution.
//!
//! An onset file is a sweep file with an `[onset]` table:
//! ```toml
//! [onset]
//! key = "accel"                          # the key whose threshold is sought
//! scan = [0.6, 0.8, 1.0, 1.2, 1.6, 2.0]  # probed first, at every point
//! resolution = 0.05                      # bisect the lowest edge to this width
//! seeds = [1, 2, 3]                      # every probe runs each seed
//! contrast_cut = 0.0                     # the wave rule (`surface::Detector`)
//! below = [0.8, 0.6]                     # optional: probed in turn, highest first,
//!                                        # while the lowest value probed has waves
//! lift_off = 1.0                         # optional: the onset is sought at or above it
//! ```
//! With `lift_off` (Gamma = 1, where the container first pulls away from a bed
//! that rests on it), probes below it are run and shown but decide nothing: the
//! onset is the lowest edge of the waves at or above it, and a point with waves
//! at `lift_off` itself has its onset there (waves that began below it go on
//! through it). One rule for every point, whatever happens below lift-off.
//! A probe shows waves when the majority of its seeds do. The scan comes first:
//! waves need not persist above the onset (a bed may have waves at 1.2 and none
//! at 1.6), so after it the lowest edge is refined by bisection between the
//! lowest value with waves and the highest value below it without, and the
//! window of waves above the onset is reported with it.
//!
//! Every probe is a run of a sweep in the output folder; each round of probes is
//! planned from what `results.csv` already holds, so running the same command
//! again goes on where it stopped, and the rounds of all points run in parallel.

use super::sweep::{
    RawAxis, RawSweep, Status, Sweep, SweepOptions, SweepResult, read_raw, read_results, run_sweep,
};
use crate::io::write_atomic;
use crate::observe::surface::Detector;
use crate::scene::SceneError;
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Most bisection rounds (a resolution of 1e-6 of the scan's span needs 20).
const MAX_ROUNDS: usize = 40;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOnset {
    #[serde(default = "default_key")]
    key: String,
    scan: Vec<f64>,
    resolution: f64,
    seeds: Vec<u64>,
    #[serde(default)]
    contrast_cut: f64,
    #[serde(default)]
    below: Vec<f64>,
    lift_off: Option<f64>,
}

fn default_key() -> String {
    "accel".to_string()
}

/// A parsed onset file.
pub struct Onset {
    pub name: String,
    pub key: String,
    pub scan: Vec<f64>,
    pub resolution: f64,
    pub seeds: Vec<u64>,
    pub detector: Detector,
    /// Values below the scan, probed highest first only while waves reach down to
    /// the lowest value probed (descending).
    pub below: Vec<f64>,
    /// Where the onset is sought from (a scan value): probes below decide nothing.
    pub lift_off: Option<f64>,
    /// The file's name, folder and grid, for planning probes.
    file: String,
    base: PathBuf,
    raw: RawSweep,
    /// Each point's value index on every axis, in grid order.
    points: Vec<Vec<usize>>,
}

/// Where a point's onset lies, from its probes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bracket {
    /// The point's axis labels.
    pub labels: Vec<String>,
    /// The highest value probed without waves below `high` (None: waves already
    /// at the lowest value probed); `lift_off` itself where waves are there.
    pub low: Option<f64>,
    /// The lowest value probed with waves (None: no waves up to the highest).
    pub high: Option<f64>,
    /// The highest value with waves before the next value probed without, above
    /// `high`: the window of waves starting at the onset.
    pub window_end: Option<f64>,
    /// The lowest value above the window probed without waves.
    pub next_none: Option<f64>,
    /// Values probed, with (seeds showing waves, seeds run).
    pub probes: Vec<(f64, usize, usize)>,
    /// Values whose scene the run's checks refused, or where a seed's run went
    /// unstable, with the first reason given: they decide nothing and are not
    /// probed again.
    pub refused: Vec<(f64, String)>,
}

impl Bracket {
    /// Whether the onset is bracketed to the resolution, or cannot be narrowed.
    fn settled(&self, resolution: f64) -> bool {
        match (self.low, self.high) {
            (Some(lo), Some(hi)) => hi - lo <= resolution * (1.0 + 1e-9),
            _ => true,
        }
    }
    /// The onset estimate: the middle of the bracket.
    pub fn onset(&self) -> Option<f64> {
        // Without the float noise of the halving (1.1749999999999998 for 1.175).
        Some((0.5 * (self.low? + self.high?) * 1e9).round() / 1e9)
    }
}

impl std::fmt::Display for Bracket {
    /// One line: the point, its onset and bracket, and the window of waves above it.
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let show = |v: Option<f64>| v.map_or("-".to_string(), |v| v.to_string());
        write!(
            f,
            "{}: onset {} in ({}, {}], waves up to {}, none again at {}",
            self.labels.join(" "),
            show(self.onset()),
            show(self.low),
            show(self.high),
            show(self.window_end),
            show(self.next_none)
        )
    }
}

/// The finest resolution, and the closest scan values, an onset file may ask for.
const FINEST: f64 = 1e-8;

/// A value on the resolution's grid, with its float noise removed (so that a
/// probe's id is the same every time it is planned).
fn on_grid(x: f64, resolution: f64) -> f64 {
    let snapped = (x / resolution).round() * resolution;
    (snapped * 1e9).round() / 1e9
}

impl Onset {
    pub fn load(path: &Path) -> Result<Onset, SceneError> {
        let (file, base, mut raw) = read_raw(path)?;
        let table = raw.onset.take().ok_or_else(|| {
            SceneError::new(&file, "onset", "is missing: an onset file is a sweep file with an [onset] table")
        })?;
        let o: RawOnset = toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| {
            SceneError::new(&file, "onset", e.to_string().trim().to_string())
        })?;
        if raw.axis.iter().any(|a| a.keys.iter().any(|k| *k == o.key || k == "seed")) {
            return Err(SceneError::new(
                &file,
                "onset.key",
                format!("`{}` and `seed` are set by the search, not by an axis", o.key),
            ));
        }
        if o.scan.len() < 2
            || o.scan.iter().any(|v| !v.is_finite())
            || o.scan.windows(2).any(|w| w[1] <= w[0])
        {
            return Err(SceneError::new(
                &file,
                "onset.scan",
                "needs at least two finite values in increasing order",
            ));
        }
        let span = o.scan[o.scan.len() - 1] - o.scan[0];
        // Probe values are kept to 1e-9 (`on_grid`), bisections to a tenth of the
        // resolution: anything finer would merge two probes into one.
        if !(o.resolution >= FINEST && o.resolution.is_finite() && o.resolution >= span / (1u64 << 20) as f64)
        {
            return Err(SceneError::new(
                &file,
                "onset.resolution",
                format!(
                    "must be at least {FINEST:e} and at least 1e-6 of the scan's span {span} (got {})",
                    o.resolution
                ),
            ));
        }
        if let Some(w) = o.scan.windows(2).find(|w| w[1] - w[0] < FINEST) {
            return Err(SceneError::new(
                &file,
                "onset.scan",
                format!("values {} and {} are closer than {FINEST:e}, where probes would merge", w[0], w[1]),
            ));
        }
        if o.seeds.is_empty() || o.seeds.len() > 64 {
            return Err(SceneError::new(&file, "onset.seeds", "needs 1 to 64 seeds"));
        }
        if !(0.0..=1.0).contains(&o.contrast_cut) {
            return Err(SceneError::new(
                &file,
                "onset.contrast_cut",
                format!("must be in 0..=1 (got {})", o.contrast_cut),
            ));
        }
        let mut below = o.below;
        below.sort_by(|a, b| b.total_cmp(a));
        if below.iter().any(|v| !v.is_finite() || *v >= o.scan[0]) || below.windows(2).any(|w| w[0] == w[1]) {
            return Err(SceneError::new(
                &file,
                "onset.below",
                format!("needs distinct finite values below the scan's lowest {}", o.scan[0]),
            ));
        }
        if let Some(l) = o.lift_off
            && (!below.is_empty() || !o.scan.iter().any(|v| (v - l).abs() < 1e-9))
        {
            return Err(SceneError::new(
                &file,
                "onset.lift_off",
                format!(
                    "must be one of the scan's values {:?}, so that the edge there is probed, and excludes \
                     `below` (got {l})",
                    o.scan
                ),
            ));
        }
        let detector = Detector { contrast_cut: o.contrast_cut };
        // Every point must resolve at every scan value: plan the scan once now.
        let points = grid(&raw.axis);
        let onset = Onset {
            name: raw.name.clone(),
            key: o.key,
            scan: o.scan,
            resolution: o.resolution,
            seeds: o.seeds,
            detector,
            below,
            lift_off: o.lift_off,
            file,
            base,
            raw,
            points,
        };
        let every: Vec<f64> = onset.scan.iter().chain(&onset.below).copied().collect();
        onset.plan(&vec![every; onset.points.len()])?;
        Ok(onset)
    }

    /// The sweep of the probes `values[p]` at point p, every seed each.
    fn plan(&self, values: &[Vec<f64>]) -> Result<Sweep, SceneError> {
        self.plan_with(values, &self.seeds)
    }

    fn plan_with(&self, values: &[Vec<f64>], seeds: &[u64]) -> Result<Sweep, SceneError> {
        let seeds: Vec<toml::Value> = seeds.iter().map(|s| toml::Value::Integer(*s as i64)).collect();
        let mut all: Option<Sweep> = None;
        for (picks, vals) in self.points.iter().zip(values) {
            if vals.is_empty() {
                continue;
            }
            let mut raw = self.raw.clone();
            for (axis, &pick) in raw.axis.iter_mut().zip(picks) {
                axis.values = vec![axis.values[pick].clone()];
            }
            let float = |v: &f64| toml::Value::Float(*v);
            raw.axis.push(RawAxis {
                keys: vec![self.key.clone()],
                values: vals.iter().map(float).collect(),
                unit: None,
            });
            raw.axis.push(RawAxis { keys: vec!["seed".into()], values: seeds.clone(), unit: None });
            let part = Sweep::from_raw(&self.file, &self.base, raw)?;
            match &mut all {
                Some(sweep) => sweep.runs.extend(part.runs),
                None => all = Some(part),
            }
        }
        Ok(all.unwrap_or_else(|| Sweep {
            name: self.name.clone(),
            engine: None,
            allow_unstable_dt: self.raw.allow_unstable_dt,
            columns: Vec::new(),
            runs: Vec::new(),
        }))
    }

    /// Where each point stands, from the probes in `rows`.
    pub fn brackets(&self, rows: &[SweepResult]) -> Vec<Bracket> {
        self.brackets_by(rows, self.detector)
    }

    /// The same probes read with another wave rule (the bisection followed the
    /// file's own, so these brackets are as narrow as its probes happen to allow).
    pub fn brackets_by(&self, rows: &[SweepResult], detector: Detector) -> Vec<Bracket> {
        let axes = self.raw.axis.len();
        // The key's column is named by the key itself (it has no unit).
        let column = &self.key;
        // Per point's labels, per value (in units of 1e-9).
        type ByValue<T> = BTreeMap<Vec<String>, BTreeMap<i64, T>>;
        let mut by_point: ByValue<(f64, usize, usize)> = BTreeMap::new();
        let mut refused: ByValue<(f64, String)> = BTreeMap::new();
        for r in rows.iter().filter(|r| !r.row.status.is_retried()) {
            let labels: Vec<String> = r.axes.iter().take(axes).map(|(_, v)| v.clone()).collect();
            let Some(value) = r.axis(column) else { continue };
            // A refused scene, or a run that went unstable, cannot say whether
            // the bed has waves: its value decides nothing, whatever its other seeds show.
            if matches!(r.row.status, Status::Refused | Status::Unstable) {
                let key = (value * 1e9).round() as i64;
                refused
                    .entry(labels)
                    .or_default()
                    .entry(key)
                    .or_insert_with(|| (value, r.row.message.clone()));
                continue;
            }
            let e = by_point
                .entry(labels)
                .or_default()
                .entry((value * 1e9).round() as i64)
                .or_insert((value, 0, 0));
            e.1 += usize::from(r.row.status == Status::Ok && detector.waves(r.row.wave_contrast));
            e.2 += 1;
        }
        self.point_labels()
            .into_iter()
            .map(|labels| {
                let refused: Vec<(f64, String)> =
                    refused.get(&labels).map(|m| m.values().cloned().collect()).unwrap_or_default();
                let probes: Vec<(f64, usize, usize)> = by_point
                    .get(&labels)
                    .map(|m| {
                        m.values()
                            .copied()
                            .filter(|p| !refused.iter().any(|r| (r.0 - p.0).abs() < 1e-9))
                            .collect()
                    })
                    .unwrap_or_default();
                Bracket { refused, ..bracket(labels, probes, self.seeds.len(), self.lift_off) }
            })
            .collect()
    }

    /// Runs at `1 + delta` times each point's onset (the middle of its bracket),
    /// for every delta and seed: the points without an onset bisected to the
    /// resolution are left out.
    /// The key's values are on the resolution's grid / 10, so ids are stable.
    pub fn near_onset(
        &self,
        brackets: &[Bracket],
        deltas: &[f64],
        seeds: &[u64],
    ) -> Result<Sweep, SceneError> {
        let values: Vec<Vec<f64>> = brackets
            .iter()
            .map(|b| {
                let onset = self.settled_onset(b);
                deltas
                    .iter()
                    .filter_map(|d| onset.map(|o| on_grid(o * (1.0 + d), self.resolution / 10.0)))
                    .collect()
            })
            .collect();
        self.plan_with(&values, seeds)
    }

    /// A bracket's onset once it is bisected to the resolution: a bracket still
    /// being narrowed would place runs at a provisional value.
    pub fn settled_onset(&self, b: &Bracket) -> Option<f64> {
        b.onset().filter(|_| b.settled(self.resolution))
    }

    /// Each point's axis labels, as the sweep writes them.
    fn point_labels(&self) -> Vec<Vec<String>> {
        let labels = |picks: &Vec<usize>| {
            self.raw.axis.iter().zip(picks).map(|(a, &p)| super::sweep::axis_label(&a.values[p])).collect()
        };
        self.points.iter().map(labels).collect()
    }

    /// The probes each point still needs: the scan, then the bisection of its
    /// lowest edge, one value per round.
    fn next_round(&self, brackets: &[Bracket]) -> Vec<Vec<f64>> {
        brackets
            .iter()
            .map(|b| {
                let probed = |v: f64| {
                    b.probes.iter().any(|p| (p.0 - v).abs() < 1e-9 && p.2 >= self.seeds.len())
                        || b.refused.iter().any(|r| (r.0 - v).abs() < 1e-9)
                };
                let scan: Vec<f64> = self.scan.iter().copied().filter(|v| !probed(*v)).collect();
                if !scan.is_empty() {
                    return scan;
                }
                match (b.low, b.high) {
                    // Waves at the lowest value probed: go down while the file allows.
                    (None, Some(hi)) => {
                        self.below.iter().copied().find(|v| *v < hi && !probed(*v)).into_iter().collect()
                    }
                    (Some(lo), Some(hi)) if !b.settled(self.resolution) => {
                        let mid = on_grid(0.5 * (lo + hi), self.resolution);
                        // On a coarse grid the middle may round onto an edge.
                        let mid = if mid <= lo || mid >= hi { 0.5 * (lo + hi) } else { mid };
                        if probed(mid) { Vec::new() } else { vec![mid] }
                    }
                    _ => Vec::new(),
                }
            })
            .collect()
    }
}

/// A probe shows waves when the majority of its seeds do.
fn shows_waves(p: &(f64, usize, usize)) -> bool {
    2 * p.1 > p.2
}

fn bracket(
    labels: Vec<String>,
    mut probes: Vec<(f64, usize, usize)>,
    seeds: usize,
    lift_off: Option<f64>,
) -> Bracket {
    probes.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Only probes with every seed, at or above lift-off, decide.
    let from = lift_off.map_or(f64::NEG_INFINITY, |l| l - 1e-9);
    let whole: Vec<&(f64, usize, usize)> = probes.iter().filter(|p| p.2 >= seeds && p.0 >= from).collect();
    let high = whole.iter().find(|p| shows_waves(p)).map(|p| p.0);
    let at_lift_off = lift_off.filter(|l| high.is_some_and(|h| (h - l).abs() < 1e-9));
    let low = at_lift_off
        .or_else(|| high.and_then(|h| whole.iter().rev().find(|p| p.0 < h && !shows_waves(p)).map(|p| p.0)));
    let above: Vec<&&(f64, usize, usize)> = whole.iter().filter(|p| high.is_some_and(|h| p.0 >= h)).collect();
    let gap = above.iter().position(|p| !shows_waves(p));
    let window_end = high.map(|_| above[..gap.unwrap_or(above.len())].last().map_or(f64::NAN, |p| p.0));
    let next_none = gap.map(|g| above[g].0);
    Bracket { labels, low, high, window_end, next_none, probes, refused: Vec::new() }
}

/// Each grid point's value index on every axis, the last axis fastest (the
/// order of `Sweep::from_raw`).
fn grid(axes: &[RawAxis]) -> Vec<Vec<usize>> {
    let size: usize = axes.iter().map(|a| a.values.len()).product();
    (0..size)
        .map(|index| {
            let mut rest = index;
            let mut picks = vec![0; axes.len()];
            for (a, axis) in axes.iter().enumerate().rev() {
                picks[a] = rest % axis.values.len().max(1);
                rest /= axis.values.len().max(1);
            }
            picks
        })
        .collect()
}

pub struct OnsetOutcome {
    pub brackets: Vec<Bracket>,
    /// Probes run now, and run before.
    pub ran: usize,
    pub skipped: usize,
    pub errors: Vec<String>,
    pub csv: PathBuf,
}

/// Search every point's onset into `opts.out`: probes in `runs/`, one row each in
/// results.csv, the brackets in onset.csv.
pub fn run_onset(onset: &Onset, opts: &SweepOptions) -> anyhow::Result<OnsetOutcome> {
    let (mut ran, mut skipped, mut errors) = (0, 0, Vec::new());
    let mut planned: Vec<Vec<f64>> = vec![Vec::new(); onset.points.len()];
    for _ in 0..MAX_ROUNDS {
        let rows = read_done(&opts.out)?;
        let round = onset.next_round(&onset.brackets(&rows));
        if round.iter().all(Vec::is_empty) {
            break;
        }
        for (all, new) in planned.iter_mut().zip(&round) {
            for &v in new {
                if !all.iter().any(|a| (a - v).abs() < 1e-9) {
                    all.push(v);
                }
            }
        }
        // Every probe planned so far (so the results file keeps every row), of
        // which the sweep runs only the missing ones.
        let sweep = onset.plan(&planned)?;
        let o = run_sweep(&sweep, opts)?;
        ran += o.ran;
        skipped = skipped.max(o.skipped);
        if !o.errors.is_empty() {
            // An error is retried by running the command again; bisecting past it
            // would decide on fewer seeds than stated.
            errors.extend(o.errors);
            break;
        }
    }
    let brackets = onset.brackets(&read_done(&opts.out)?);
    let csv = opts.out.join("onset.csv");
    write_atomic(&csv, onset_csv(onset, &brackets).as_bytes())?;
    // A missing font costs the figure, not the search.
    if let Err(e) = plot_onsets(onset, &brackets, &opts.out.join("onset.png")) {
        eprintln!("warning: {}: no onset plot: {e:#}", onset.name);
    }
    Ok(OnsetOutcome { brackets, ran, skipped, errors, csv })
}

/// onset.png: each bracketed onset (its middle, the bar spanning the bracket)
/// against the last axis, one series per value of the other axes; against the
/// point's place in the grid when the last axis is not a number.
pub fn plot_onsets(onset: &Onset, brackets: &[Bracket], path: &Path) -> anyhow::Result<()> {
    use crate::io::plot::{self, Series};
    use plotters::style::{BLACK, BLUE, CYAN, GREEN, MAGENTA, RED};
    let Some(last) = onset.raw.axis.last() else { return Ok(()) };
    let numeric = brackets.iter().all(|b| b.labels.last().is_some_and(|l| l.parse::<f64>().is_ok()));
    let mut series: Vec<Series> = Vec::new();
    for (k, b) in brackets.iter().enumerate() {
        let (Some(lo), Some(hi)) = (b.low, b.high) else { continue };
        let x =
            if numeric { b.labels.last().and_then(|l| l.parse().ok()).unwrap_or(f64::NAN) } else { k as f64 };
        let rest = b.labels[..b.labels.len() - 1].join(", ");
        let label = if numeric { rest } else { b.labels.join(", ") };
        let point = (x, 0.5 * (lo + hi), 0.5 * (hi - lo));
        match series.iter_mut().find(|s| s.label == label && numeric) {
            Some(s) => s.points.push(point),
            None => {
                let colour = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK][series.len() % 6];
                series.push(Series {
                    label,
                    colour,
                    points: vec![point],
                    line: false,
                    thin: false,
                    marked: false,
                })
            }
        }
    }
    if series.is_empty() {
        return Ok(());
    }
    let top = onset.scan.last().copied().unwrap_or(1.0) * 1.1;
    let axis = match (&last.unit, numeric) {
        (_, false) => "point (in the file's order)".to_string(),
        (Some(unit), true) => format!("{} / {unit}", last.keys.join(" = ")),
        (None, true) => last.keys.join(" = "),
    };
    let title = format!("{}: onset of {} (bar: the bracket)", onset.name, onset.key);
    plot::png(path, (1100, 520), |a| {
        plot::xy_chart(a, &title, (&axis, &onset.key), plot::x_span(&series), (0.0, top), &series)
    })
}

fn read_done(out: &Path) -> anyhow::Result<Vec<SweepResult>> {
    let path = out.join(super::sweep::RESULTS);
    if !path.exists() {
        return Ok(Vec::new());
    }
    read_results(&path).with_context(|| format!("reading {}", path.display()))
}

/// onset.csv: one row per point.
fn onset_csv(onset: &Onset, brackets: &[Bracket]) -> String {
    let axes: Vec<String> = onset.raw.axis.iter().map(|a| a.keys.join("+")).collect();
    let mut s =
        format!("{},onset_low,onset_high,onset,window_end,next_none,probes,contrast_cut\n", axes.join(","));
    let f = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    for b in brackets {
        let probes: Vec<String> = b.probes.iter().map(|(v, w, n)| format!("{v}:{w}/{n}")).collect();
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{}",
            b.labels.iter().map(|l| format!("\"{l}\"")).collect::<Vec<_>>().join(","),
            f(b.low),
            f(b.high),
            f(b.onset()),
            f(b.window_end),
            f(b.next_none),
            probes.join(" "),
            onset.detector.contrast_cut
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An onset file of one point (g_s = (2 pi)^2, 50 discs, 2 cycles) with this `[onset]` table.
    fn one_point(onset: &str) -> String {
        format!(
            "name = \"t\"\n[set]\nn = 50\nwidth = 20.0\ncycles = 2\n[[axis]]\nkeys = [\"g_s\"]\n\
             values = [39.47841760435743]\n[onset]\n{onset}"
        )
    }

    /// An onset file of `text` in a new folder, loaded; the folder lives as long as the result.
    fn onset_file(text: &str) -> (tempfile::TempDir, PathBuf, Onset) {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("o.toml");
        std::fs::write(&file, text).unwrap();
        let onset = Onset::load(&file).unwrap();
        (dir, file, onset)
    }

    #[test]
    fn the_bracket_is_the_lowest_wave_value_and_the_highest_none_below_it() {
        // Waves at 1.2 and 1.6 (majority of 3), none at 0.8, 1.0 and 2.0; one seed at 0.6.
        let probes = vec![(0.6, 1, 3), (0.8, 0, 3), (1.0, 1, 3), (1.2, 2, 3), (1.6, 3, 3), (2.0, 1, 3)];
        let b = bracket(vec!["x".into()], probes, 3, None);
        assert_eq!((b.low, b.high, b.window_end, b.next_none), (Some(1.0), Some(1.2), Some(1.6), Some(2.0)));
        assert!(!b.settled(0.1) && b.settled(0.2 + 1e-12));
        assert!((b.onset().unwrap() - 1.1).abs() < 1e-12);
        // No waves anywhere: no onset up to the top; waves from the start: no lower edge.
        let none = bracket(vec![], vec![(1.0, 0, 3), (2.0, 1, 3)], 3, None);
        assert_eq!((none.low, none.high), (None, None));
        let all = bracket(vec![], vec![(1.0, 3, 3), (2.0, 2, 3)], 3, None);
        assert_eq!((all.low, all.high, all.window_end), (None, Some(1.0), Some(2.0)));
        // A probe missing a seed does not decide.
        let partial = bracket(vec![], vec![(1.0, 1, 1), (2.0, 3, 3)], 3, None);
        assert_eq!(partial.high, Some(2.0));
    }

    #[test]
    fn with_lift_off_the_probes_below_it_decide_nothing_and_waves_at_it_put_the_onset_there() {
        // Heaps at 0.8, none at 1.0 and 1.2, waves from 1.6: the edge above 1.0 is sought.
        let gap = vec![(0.8, 3, 3), (1.0, 0, 3), (1.2, 0, 3), (1.6, 3, 3)];
        let b = bracket(vec![], gap.clone(), 3, Some(1.0));
        assert_eq!((b.low, b.high, b.probes.len()), (Some(1.2), Some(1.6), 4), "probes below are kept");
        assert_eq!(bracket(vec![], gap, 3, None).high, Some(0.8), "without it the heaps below decide");
        // Waves from 0.9 on, through 1.0: the onset is at lift-off, settled.
        let through = bracket(vec![], vec![(0.8, 0, 3), (0.9, 3, 3), (1.0, 3, 3), (1.2, 2, 3)], 3, Some(1.0));
        assert_eq!((through.low, through.high, through.onset()), (Some(1.0), Some(1.0), Some(1.0)));
        assert!(through.settled(0.05));
        // A bracket above lift-off is bisected as without it.
        let above = bracket(vec![], vec![(0.8, 0, 3), (1.0, 0, 3), (1.2, 3, 3)], 3, Some(1.0));
        assert_eq!((above.low, above.high), (Some(1.0), Some(1.2)));
        // lift_off must be a scan value and excludes `below`.
        let text = &one_point("scan = [0.8, 1.0, 1.6]\nresolution = 0.2\nseeds = [1]\nlift_off = 1.0\n");
        let (_dir, file, onset) = onset_file(text);
        assert_eq!(onset.lift_off, Some(1.0));
        for bad in ["lift_off = 1.1", "lift_off = 1.0\nbelow = [0.6]"] {
            std::fs::write(&file, text.replace("lift_off = 1.0", bad)).unwrap();
            assert_eq!(Onset::load(&file).err().unwrap().key, "onset.lift_off", "{bad}");
        }
    }

    #[test]
    fn the_scan_comes_first_then_the_lowest_edge_is_bisected_to_the_resolution() {
        let text = &one_point("scan = [0.8, 1.6, 2.4]\nresolution = 0.2\nseeds = [1, 2, 3]\n");
        let (_dir, file, onset) = onset_file(text);
        let round = |probes: Vec<(f64, usize, usize)>| onset.next_round(&[bracket(vec![], probes, 3, None)]);
        assert_eq!(round(vec![]), vec![vec![0.8, 1.6, 2.4]]);
        assert_eq!(round(vec![(0.8, 0, 3), (1.6, 2, 3)]), vec![vec![2.4]]);
        let scanned = vec![(0.8, 0, 3), (1.6, 2, 3), (2.4, 0, 3)];
        assert_eq!(round(scanned.clone()), vec![vec![1.2]]);
        let mut more = scanned.clone();
        more.push((1.2, 1, 3));
        assert_eq!(round(more.clone()), vec![vec![1.4]]);
        more.push((1.4, 3, 3));
        assert_eq!(round(more), vec![Vec::<f64>::new()], "(1.2, 1.4] is as narrow as the resolution");
        // The planned probes resolve to scenes with the key and seed set.
        let sweep = onset.plan(&[vec![1.2]]).unwrap();
        assert_eq!(sweep.runs.len(), 3);
        assert!(
            (sweep.runs[2].scene.container().accel() - 1.2).abs() < 1e-12 && sweep.runs[2].scene.seed == 3
        );
        // The search sets the key and the seed itself.
        std::fs::write(&file, text.replace("keys = [\"g_s\"]", "keys = [\"accel\"]")).unwrap();
        assert_eq!(Onset::load(&file).err().unwrap().key, "onset.key");
    }

    /// A run that went unstable cannot say whether the bed has waves: its value
    /// decides nothing, whatever its other seeds show, and is not probed again.
    #[test]
    fn a_value_with_an_unstable_seed_decides_nothing_and_is_not_probed_again() {
        let text = &one_point("scan = [1.0, 1.6, 2.0]\nresolution = 0.2\nseeds = [1, 2, 3]\n");
        let (_dir, _file, onset) = onset_file(text);
        let row = |accel: f64, status: Status, contrast: Option<f64>| SweepResult {
            axes: vec![("g_s".into(), "39.47841760435743".into()), ("accel".into(), accel.to_string())],
            row: crate::study::sweep::ResultRow {
                wave_contrast: contrast,
                ..crate::study::sweep::ResultRow::new("", None, status, 0.0, "unstable at step 9".into())
            },
        };
        let mut rows = Vec::new();
        for _ in 0..3 {
            rows.push(row(1.0, Status::Ok, None));
            rows.push(row(2.0, Status::Ok, Some(0.6)));
        }
        // Two seeds with waves at 1.6 would make it the onset; the third went unstable.
        rows.extend([
            row(1.6, Status::Ok, Some(0.6)),
            row(1.6, Status::Ok, Some(0.6)),
            row(1.6, Status::Unstable, None),
        ]);
        let b = &onset.brackets(&rows)[0];
        assert_eq!((b.low, b.high), (Some(1.0), Some(2.0)), "{b:?}");
        assert_eq!(b.refused.iter().map(|r| r.0).collect::<Vec<_>>(), vec![1.6]);
        assert!(b.probes.iter().all(|p| p.0 != 1.6));
        // The middle of (1.0, 2.0] on the 0.2 grid is 1.6, which is not run again.
        assert_eq!(onset.next_round(std::slice::from_ref(b)), vec![Vec::<f64>::new()]);
    }

    #[test]
    fn waves_from_the_scans_start_go_down_the_values_below_and_refusals_are_not_probed_again() {
        let text = "name = \"t\"\n[set]\nn = 50\nwidth = 20.0\ncycles = 2\n\
                    [onset]\nscan = [1.2, 1.6]\nresolution = 0.1\nseeds = [1, 2]\nbelow = [0.8, 1.0]\n";
        let (_dir, file, onset) = onset_file(text);
        assert_eq!(onset.below, vec![1.0, 0.8], "highest first");
        let round = |probes: Vec<(f64, usize, usize)>, refused: Vec<(f64, String)>| {
            onset.next_round(&[Bracket { refused, ..bracket(vec![], probes, 2, None) }])
        };
        let scanned = vec![(1.2, 2, 2), (1.6, 2, 2)];
        assert_eq!(round(scanned.clone(), vec![]), vec![vec![1.0]]);
        let mut lower = scanned.clone();
        lower.push((1.0, 2, 2));
        assert_eq!(round(lower.clone(), vec![]), vec![vec![0.8]]);
        // None at 1.0: the edge (1.0, 1.2] is bisected as any other.
        let none = vec![(1.0, 0, 2), (1.2, 2, 2), (1.6, 2, 2)];
        assert_eq!(round(none, vec![]), vec![vec![1.1]]);
        // Waves down to the last value below: nothing more to probe.
        lower.push((0.8, 2, 2));
        assert_eq!(round(lower, vec![]), vec![Vec::<f64>::new()]);
        // Without waves anywhere, the values below are not probed.
        assert_eq!(round(vec![(1.2, 0, 2), (1.6, 0, 2)], vec![]), vec![Vec::<f64>::new()]);
        // A refused value counts as probed: it is neither planned again nor decides.
        let refused = vec![(1.6, "refused".to_string())];
        assert_eq!(round(vec![(1.2, 0, 2)], refused.clone()), vec![Vec::<f64>::new()]);
        assert_eq!(round(vec![], refused), vec![vec![1.2]]);
        // Values below must lie below the scan.
        std::fs::write(&file, text.replace("below = [0.8, 1.0]", "below = [1.2]")).unwrap();
        assert_eq!(Onset::load(&file).err().unwrap().key, "onset.below");
    }

    #[test]
    fn the_onset_plot_shows_the_bracketed_points_and_is_skipped_without_any() {
        let text = "name = \"t\"\n[set]\nn = 50\nwidth = 20.0\ncycles = 2\n[[axis]]\nkeys = [\"g_s\"]\n\
                    unit = \"(2 pi)^2\"\nvalues = [1.0, 2.0]\n\
                    [onset]\nscan = [0.8, 1.6]\nresolution = 0.1\nseeds = [1]\n";
        let (dir, _file, onset) = onset_file(text);
        let png = dir.path().join("onset.png");
        let none = vec![bracket(vec!["1.0".into()], vec![(0.8, 0, 1), (1.6, 0, 1)], 1, None)];
        plot_onsets(&onset, &none, &png).unwrap();
        assert!(!png.exists(), "no onset, no figure");
        if let Err(e) = crate::io::plot::ready() {
            panic!("{e}: install a TrueType font (Debian's fonts-dejavu-core) to test the figures");
        }
        let some = vec![bracket(vec!["1.0".into()], vec![(0.8, 0, 1), (1.6, 1, 1)], 1, None)];
        plot_onsets(&onset, &some, &png).unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 1000, "a figure was drawn");
    }

    #[test]
    fn probes_land_on_the_resolution_grid() {
        assert_eq!(on_grid(0.5 * (1.0 + 1.2), 0.05), 1.1);
        assert_eq!(on_grid(0.5 * (1.1 + 1.2), 0.05), 1.15);
        assert_eq!(on_grid(0.30000000000000004, 0.05), 0.3);
    }
}
