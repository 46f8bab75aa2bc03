//! Sweeps: a grid of scenes, run in parallel across runs (each run on one
//! thread, which beats two threads within a run at the paper's sizes), one row
//! per run appended to `results.csv` as it finishes, and resumable: run again
//! and only what is missing runs.
//!
//! A sweep file names a base scene, fixed overrides and axes:
//! ```toml
//! name = "fig2-accel"
//! scene = "../scenes/fig2.toml"   # optional; relative to this file
//! engine = "native"               # native | lammps | liggghts
//! allow_unstable_dt = false       # run points beyond the dt bound (recorded if unstable)
//! allow_long = false              # run points beyond the limits of work and memory
//! [set]                           # any scene keys, fixed for every run
//! accel = 1.2
//! [[axis]]                        # the grid is the product of the axes
//! keys = ["gamma_n", "gamma_s"]   # one value sets every key of the axis
//! values = [2.0, 4.0, 6.0]
//! [[axis]]
//! keys = ["g_s"]
//! unit = "(2 pi)^2"               # values are multiples of (2 pi)^2
//! values = [0.5, 1.0, 1.5]
//! ```
//! An axis over several keys may also give one value per key: `keys =
//! ["gamma_n", "gamma_s"]`, `values = [[4.0, 0.0], [0.4, 0.0]]`.

use crate::engine::deck::DeckSettings;
use crate::engine::{Engine, EngineStopped, WallsLeftBehind, run_engine};
use crate::io::interrupt;
use crate::io::lock::Lock;
use crate::io::write_atomic;
use crate::observe::surface::{Evidence, WaveReading};
use crate::physics::container::OMEGA;
use crate::run::folder::{self, Claim};
use crate::run::{Interrupted, Refused, RunOptions, RunUnstable, resume, run};
use crate::scene::budget::Budget;
use crate::scene::initial::initial_state;
use crate::scene::{Layer, Scene, SceneError, insert_dotted};
use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Most runs one sweep may plan (bounded before anything is resolved).
pub const MAX_RUNS: usize = 100_000;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSweep {
    pub(crate) name: String,
    scene: Option<PathBuf>,
    engine: Option<String>,
    /// Run points whose dt is beyond the stability bound (they may go unstable,
    /// and are recorded so).
    #[serde(default)]
    pub(crate) allow_unstable_dt: bool,
    /// Run points beyond the stated limits of work and memory (see `budget`).
    #[serde(default)]
    pub(crate) allow_long: bool,
    set: Option<toml::Table>,
    #[serde(default)]
    pub(crate) axis: Vec<RawAxis>,
    /// An onset search over the grid's points (`vibrobed onset`, see `onset`).
    pub(crate) onset: Option<toml::Table>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawAxis {
    pub(crate) keys: Vec<String>,
    pub(crate) values: Vec<toml::Value>,
    pub(crate) unit: Option<String>,
}

/// One run of the grid.
#[derive(Debug, Clone)]
pub struct PlannedRun {
    /// `key=value` per axis, joined: also the run's folder under `runs/`.
    pub id: String,
    /// The value of each axis as written in the sweep file.
    pub labels: Vec<String>,
    pub scene: Scene,
}

#[derive(Debug, Clone)]
pub struct Sweep {
    pub name: String,
    /// Native (None) or an engine.
    pub engine: Option<Engine>,
    pub allow_unstable_dt: bool,
    /// One column name per axis: its keys joined by `+`, with the unit.
    pub columns: Vec<String>,
    pub runs: Vec<PlannedRun>,
}

/// An axis value as a scene value: numbers times the axis unit.
fn scaled(file: &str, key: &str, v: &toml::Value, unit: f64) -> Result<toml::Value, SceneError> {
    if unit == 1.0 {
        return Ok(v.clone());
    }
    match v {
        toml::Value::Float(f) => Ok(toml::Value::Float(f * unit)),
        toml::Value::Integer(i) => Ok(toml::Value::Float(*i as f64 * unit)),
        other => {
            Err(SceneError::new(file, key, format!("a value with a unit must be a number (got {other})")))
        }
    }
}

fn label(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// An axis value as its column shows it: a tied axis's values joined by `+`.
pub(crate) fn axis_label(value: &toml::Value) -> String {
    match value {
        toml::Value::Array(vs) => vs.iter().map(label).collect::<Vec<_>>().join("+"),
        v => label(v),
    }
}

impl Sweep {
    /// Read a sweep file and resolve every run's scene (so that any bad value is
    /// reported before anything runs).
    pub fn load(path: &Path) -> Result<Sweep, SceneError> {
        let (file, base, raw) = read_raw(path)?;
        if raw.onset.is_some() {
            return Err(SceneError::new(
                &file,
                "onset",
                "makes this file an onset search: run it with `vibrobed onset`",
            ));
        }
        Sweep::from_raw(&file, &base, raw)
    }

    /// The sweep of a parsed file; `file` names it in errors, relative paths are
    /// taken from `base`.
    pub(crate) fn from_raw(file: &str, base: &Path, raw: RawSweep) -> Result<Sweep, SceneError> {
        let file = file.to_string();
        let base = base.to_path_buf();
        let engine = match raw.engine.as_deref() {
            None | Some("native") => None,
            Some("lammps") => Some(Engine::Lammps),
            Some("liggghts") => Some(Engine::Liggghts),
            Some("yade") => Some(Engine::Yade),
            Some(other) => {
                return Err(SceneError::new(
                    &file,
                    "engine",
                    format!("must be native, lammps, liggghts or yade (got {other:?})"),
                ));
            }
        };
        let mut layers = vec![Layer::default_scene()];
        if let Some(scene) = &raw.scene {
            layers.push(Layer::from_file(&base.join(scene))?);
        }
        if let Some(set) = raw.set.clone() {
            layers.push(Layer::from_table(&format!("{file} [set]"), &base, set)?);
        }
        let mut columns = Vec::new();
        let mut units = Vec::new();
        let mut size = 1usize;
        let mut keys_seen: Vec<(&str, usize)> = Vec::new();
        for (i, axis) in raw.axis.iter().enumerate() {
            let at = format!("axis[{}]", i + 1);
            if axis.keys.is_empty() || axis.values.is_empty() {
                return Err(SceneError::new(
                    &file,
                    &format!("{at}.keys"),
                    "an axis needs at least one key and one value",
                ));
            }
            // A key set twice would make one of the two settings a lie.
            for key in &axis.keys {
                if let Some((_, j)) = keys_seen.iter().find(|(k, _)| k == key) {
                    let whose = if *j == i { "this axis".to_string() } else { format!("axis[{}]", j + 1) };
                    return Err(SceneError::new(
                        &file,
                        &format!("{at}.keys"),
                        format!("{key:?} is already set by {whose}"),
                    ));
                }
                keys_seen.push((key, i));
            }
            // A repeated value would run one run twice, into one folder.
            for (k, v) in axis.values.iter().enumerate() {
                if let Some(first) = axis.values[..k].iter().position(|w| same_value(w, v)) {
                    return Err(SceneError::new(
                        &file,
                        &format!("{at}.values"),
                        format!("value {} repeats value {} ({})", k + 1, first + 1, axis_label(v)),
                    ));
                }
            }
            let unit = match axis.unit.as_deref() {
                None | Some("1") => 1.0,
                Some("(2 pi)^2") => OMEGA * OMEGA,
                Some(other) => {
                    return Err(SceneError::new(
                        &file,
                        &format!("{at}.unit"),
                        format!("must be \"1\" or \"(2 pi)^2\" (got {other:?})"),
                    ));
                }
            };
            size = size.checked_mul(axis.values.len()).filter(|&s| s <= MAX_RUNS).ok_or_else(|| {
                SceneError::new(
                    &file,
                    &format!("{at}.values"),
                    format!("the grid would hold more than {MAX_RUNS} runs"),
                )
            })?;
            let unit_note = if unit == 1.0 {
                String::new()
            } else {
                format!(" / {}", axis.unit.as_deref().unwrap_or_default())
            };
            columns.push(format!("{}{unit_note}", axis.keys.join("+")));
            units.push(unit);
        }
        let mut runs = Vec::with_capacity(size);
        for index in 0..size {
            // Mixed radix over the axes, the last axis fastest.
            let mut rest = index;
            let mut picks = vec![0; raw.axis.len()];
            for (a, axis) in raw.axis.iter().enumerate().rev() {
                picks[a] = rest % axis.values.len();
                rest /= axis.values.len();
            }
            let mut table = toml::Table::new();
            let mut labels = Vec::new();
            let mut id = Vec::new();
            for (a, axis) in raw.axis.iter().enumerate() {
                let value = &axis.values[picks[a]];
                // One value for every key, or an array with one value per key.
                let per_key: Vec<&toml::Value> = match value {
                    toml::Value::Array(vs) if axis.keys.len() > 1 && vs.len() == axis.keys.len() => {
                        vs.iter().collect()
                    }
                    toml::Value::Array(_) if axis.keys.len() > 1 => {
                        return Err(SceneError::new(
                            &file,
                            &format!("axis[{}].values", a + 1),
                            format!("an array value needs one entry per key ({})", axis.keys.len()),
                        ));
                    }
                    v => vec![v; axis.keys.len()],
                };
                for (key, v) in axis.keys.iter().zip(&per_key) {
                    let at = format!("axis[{}] {key}", a + 1);
                    insert_dotted(&mut table, key, scaled(&file, &at, v, units[a])?)
                        .map_err(|m| SceneError::new(&file, &at, m))?;
                }
                let shown = axis_label(value);
                labels.push(shown.clone());
                id.push(format!("{}={shown}", axis.keys.join("+")));
            }
            let id = if id.is_empty() { "single".to_string() } else { id.join("_") };
            let point = Layer::from_table(&format!("{file} {id}"), &base, table)?;
            let mut all = layers.clone();
            all.push(point);
            let scene = Scene::resolve(&all)?;
            let budget = Budget::of(&scene);
            if let Some(why) = budget.beyond_limits().filter(|_| !raw.allow_long) {
                return Err(SceneError::new(
                    &file,
                    &id,
                    format!(
                        "this run would need {}: {why}; set allow_long = true to run it",
                        budget.describe()
                    ),
                ));
            }
            runs.push(PlannedRun { id, labels, scene });
        }
        Ok(Sweep { name: raw.name, engine, allow_unstable_dt: raw.allow_unstable_dt, columns, runs })
    }
}

/// Whether two axis values set the same (1 and 1.0 do).
fn same_value(a: &toml::Value, b: &toml::Value) -> bool {
    let number = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    match (a, b) {
        (toml::Value::Array(x), toml::Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(x, y)| same_value(x, y))
        }
        _ => match (number(a), number(b)) {
            (Some(x), Some(y)) => x == y,
            _ => a == b,
        },
    }
}

/// A sweep file as written: its name for errors, its folder, its contents.
pub(crate) fn read_raw(path: &Path) -> Result<(String, PathBuf, RawSweep), SceneError> {
    let file = path.display().to_string();
    let text = crate::io::read_bounded(path, crate::io::MAX_TEXT_FILE)
        .map_err(|e| SceneError::new(&file, "-", format!("cannot read the sweep file: {e}")))?;
    let raw: RawSweep =
        toml::from_str(&text).map_err(|e| SceneError::new(&file, "-", e.to_string().trim().to_string()))?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    Ok((file, base, raw))
}

/// One row of results.csv.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ResultRow {
    pub id: String,
    pub engine: String,
    /// ok | unstable | invalid (an engine's wall was passed where it is not the
    /// paper's) | error (errors are retried on resume, the others are not).
    pub status: String,
    pub heaps: Option<f64>,
    pub wavelength: Option<f64>,
    pub contrast: Option<f64>,
    pub corr_lag1: Option<f64>,
    pub corr_lag2: Option<f64>,
    pub period_doubled: Option<bool>,
    /// The permutation p-value of the period doubling at phase 0.
    #[serde(default)]
    pub doubling_p: Option<f64>,
    /// The strongest wave pattern among the sampled phases (`surface::Evidence`;
    /// empty when no phase passes both tests).
    #[serde(default)]
    pub wave_contrast: Option<f64>,
    #[serde(default)]
    pub wave_phase: Option<f64>,
    #[serde(default)]
    pub wave_heaps: Option<f64>,
    #[serde(default)]
    pub wave_wavelength: Option<f64>,
    pub budget_error_rel: Option<f64>,
    pub kinetic_per_disc: Option<f64>,
    pub kinetic_per_disc_relative: Option<f64>,
    pub wall_seconds: f64,
    pub message: String,
    /// [`Scene::digest`] of the run's scene; empty in rows written before
    /// digests were recorded.
    #[serde(default)]
    pub scene_sha256: String,
}

impl ResultRow {
    pub(crate) fn new(
        id: &str,
        engine: Option<Engine>,
        status: &str,
        seconds: f64,
        message: String,
    ) -> ResultRow {
        ResultRow {
            id: id.to_string(),
            engine: engine.map_or("native", Engine::name).to_string(),
            status: status.to_string(),
            heaps: None,
            wavelength: None,
            contrast: None,
            corr_lag1: None,
            corr_lag2: None,
            period_doubled: None,
            doubling_p: None,
            wave_contrast: None,
            wave_phase: None,
            wave_heaps: None,
            wave_wavelength: None,
            budget_error_rel: None,
            kinetic_per_disc: None,
            kinetic_per_disc_relative: None,
            wall_seconds: seconds,
            // One line per row, for readers that split on lines.
            message: message.replace('\n', "; "),
            scene_sha256: String::new(),
        }
    }

    /// The phase-0 reading and the evidence over all sampled phases.
    fn with_waves(mut self, phases: &[WaveReading]) -> ResultRow {
        let w = &phases[0];
        let e = Evidence::of(phases);
        (self.wave_contrast, self.wave_phase, self.wave_heaps, self.wave_wavelength) =
            (e.contrast, e.phase, e.heaps, e.wavelength);
        self.doubling_p = w.doubling_p;
        self.heaps = w.wave.map(|w| w.heaps);
        self.wavelength = w.wave.map(|w| w.wavelength);
        self.contrast = w.wave.map(|w| w.contrast);
        self.corr_lag1 = w.corr_lag1;
        self.corr_lag2 = w.corr_lag2;
        self.period_doubled = Some(w.period_doubled);
        self
    }
}

/// The rows of a results file, keyed by the axes' labels as extra columns.
pub const RESULTS: &str = "results.csv";

pub struct SweepOptions {
    pub out: PathBuf,
    /// Runs at a time.
    pub jobs: usize,
    pub progress: bool,
    /// The share of the planned runs this process runs.
    pub shard: Shard,
}

impl SweepOptions {
    /// The whole sweep into `out`, no progress bar.
    pub fn new(out: impl Into<PathBuf>, jobs: usize) -> SweepOptions {
        SweepOptions { out: out.into(), jobs, progress: false, shard: Shard::WHOLE }
    }
}

/// Shard `index` of `count` runs the planned runs whose place in the plan is
/// `index` modulo `count`. Shards run as separate processes, on one machine or
/// on many sharing the folder, and record into the one results.csv.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };
    /// Most shards a sweep may be split into.
    pub const MAX: usize = 10_000;

    fn holds(&self, place: usize) -> bool {
        place % self.count == self.index
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("expected I/N with 0 <= I < N <= {} (got {s:?})", Shard::MAX);
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) =
            (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if count == 0 || index >= count || count > Shard::MAX {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

#[derive(Debug)]
pub struct SweepOutcome {
    /// Wall time of this invocation.
    pub seconds: f64,
    pub ran: usize,
    pub skipped: usize,
    pub errors: Vec<String>,
    /// Runs stopped by an interrupt (saved at their checkpoints, not recorded).
    pub interrupted: usize,
    pub results: PathBuf,
}

fn header(sweep: &Sweep) -> Vec<String> {
    let mut h: Vec<String> = sweep.columns.clone();
    let mut w = csv::WriterBuilder::new().has_headers(true).from_writer(Vec::new());
    w.serialize(ResultRow::new("", None, "", 0.0, String::new())).expect("a row serialises");
    let text = String::from_utf8(w.into_inner().expect("in memory")).expect("utf-8");
    h.extend(text.lines().next().unwrap_or_default().split(',').map(str::to_string));
    h
}

fn record(sweep: &Sweep, run: &PlannedRun, row: &ResultRow) -> anyhow::Result<Vec<String>> {
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    w.serialize(ResultRow { scene_sha256: run.scene.digest(), ..row.clone() })?;
    let mut fields = run.labels.clone();
    let bytes = w.into_inner()?;
    let mut r = csv::ReaderBuilder::new().has_headers(false).from_reader(bytes.as_slice());
    let parsed = r.records().next().context("a serialised row reads back")??;
    fields.extend(parsed.iter().map(str::to_string));
    debug_assert_eq!(fields.len(), header(sweep).len());
    Ok(fields)
}

/// The well-formed rows of `out`'s results.csv; with `check_scenes`, a done one
/// (ok, unstable or invalid) must come from the scene now planned: its recorded
/// digest must be the plan's. A row written before digests were recorded (a
/// file without the last column) is checked against its run's scene.toml if
/// that is still there, and otherwise taken as from this plan, with a note. A
/// torn last line is dropped.
fn read_rows(sweep: &Sweep, out: &Path, check_scenes: bool) -> anyhow::Result<Vec<(String, Vec<String>)>> {
    let path = out.join(RESULTS);
    if !path.exists() {
        return Ok(Vec::new());
    }
    let head = header(sweep);
    let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    // Every row is written with its newline: a last line without one was torn.
    let whole = &text[..text.rfind('\n').map_or(0, |i| i + 1)];
    let mut reader = csv::ReaderBuilder::new().flexible(true).from_reader(whole.as_bytes());
    let found: Vec<String> = reader.headers()?.iter().map(str::to_string).collect();
    let before_digests = found[..] == head[..head.len() - 1];
    if found != head && !before_digests {
        bail!(
            "{} has the columns {:?}, but this sweep writes {:?}: choose another --out",
            path.display(),
            found,
            head
        );
    }
    let id_at = sweep.columns.len();
    let mut rows = Vec::new();
    let mut unverified = 0;
    for record in reader.records() {
        let Ok(record) = record else { continue };
        if record.len() != found.len() {
            continue;
        }
        let mut fields: Vec<String> = record.iter().map(str::to_string).collect();
        let id = fields[id_at].clone();
        let planned = sweep.runs.iter().find(|r| r.id == id);
        if before_digests {
            fields.push(String::new());
        }
        if let Some(run) = planned.filter(|_| check_scenes && !is_retried(sweep, &fields)) {
            let recorded = &fields[head.len() - 1];
            let scene_file = out.join("runs").join(&id).join("scene.toml");
            let matches = if !recorded.is_empty() {
                recorded == &run.scene.digest()
            } else if scene_file.exists() {
                scene_matches(&out.join("runs").join(&id), &run.scene)
            } else {
                unverified += 1;
                true
            };
            if !matches {
                bail!(
                    "{} holds run {id} from a different scene than the sweep now plans (scene_sha256 {}; \
                     the run's own scene is in {} if kept): choose another --out",
                    path.display(),
                    run.scene.digest(),
                    scene_file.display()
                );
            }
            fields[head.len() - 1] = run.scene.digest();
        }
        rows.push((id, fields));
    }
    if unverified > 0 {
        eprintln!(
            "note: {unverified} rows of {} were written before rows recorded their scene and their run \
             folders are gone; they are taken as from the scene now planned",
            path.display()
        );
    }
    Ok(rows)
}

/// Whether a row records a failure that the next sweep retries (an error).
fn is_retried(sweep: &Sweep, fields: &[String]) -> bool {
    !matches!(fields[sweep.columns.len() + 2].as_str(), "ok" | "unstable" | "invalid" | "refused")
}

/// Rows done in `out`: ok, unstable, invalid or refused, from the same scene as planned.
fn done_rows(sweep: &Sweep, out: &Path) -> anyhow::Result<Vec<(String, Vec<String>)>> {
    Ok(read_rows(sweep, out, true)?.into_iter().filter(|(_, f)| !is_retried(sweep, f)).collect())
}

/// One row of a results.csv as it reads back: the axes' labels (the columns
/// before `id`) and the run's [`ResultRow`], through the same serde type that
/// wrote it.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepResult {
    pub axes: Vec<(String, String)>,
    pub row: ResultRow,
}

impl SweepResult {
    /// An axis's value as a number (a tied axis such as `4.0+0.0` is not one).
    pub fn axis(&self, name: &str) -> Option<f64> {
        self.label(name)?.parse().ok()
    }
    /// An axis's label as written.
    pub fn label(&self, name: &str) -> Option<&str> {
        self.axes.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }
}

/// The rows of `path` (a sweep's results.csv, whatever its axes), in file order;
/// a torn last line is left out.
pub fn read_results(path: &Path) -> anyhow::Result<Vec<SweepResult>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let whole = &text[..text.rfind('\n').map_or(0, |i| i + 1)];
    let mut reader = csv::ReaderBuilder::new().from_reader(whole.as_bytes());
    let head = reader.headers()?.clone();
    let axes_end =
        head.iter().position(|h| h == "id").with_context(|| format!("{}: no `id` column", path.display()))?;
    let row_head: csv::StringRecord = head.iter().skip(axes_end).collect();
    let mut out = Vec::new();
    for (k, record) in reader.records().enumerate() {
        let record = record.with_context(|| format!("{}: row {}", path.display(), k + 1))?;
        let tail: csv::StringRecord = record.iter().skip(axes_end).collect();
        let row: ResultRow = tail
            .deserialize(Some(&row_head))
            .with_context(|| format!("{}: row {}", path.display(), k + 1))?;
        let axes = head
            .iter()
            .zip(record.iter())
            .take(axes_end)
            .map(|(h, v)| (h.to_string(), v.to_string()))
            .collect();
        out.push(SweepResult { axes, row });
    }
    Ok(out)
}

/// Ids of the planned runs already done in `out`.
pub fn done_ids(sweep: &Sweep, out: &Path) -> anyhow::Result<Vec<String>> {
    let done = done_rows(sweep, out)?;
    Ok(sweep.runs.iter().filter(|r| done.iter().any(|(id, _)| id == &r.id)).map(|r| r.id.clone()).collect())
}

fn csv_line(fields: &[String]) -> anyhow::Result<Vec<u8>> {
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    w.write_record(fields)?;
    Ok(w.into_inner()?)
}

/// One whole sweep at a time per folder, or any number of its distinct shards:
/// a whole sweep holds `sweep.lock` exclusively, a shard holds it shared and its
/// own shard lock exclusively (OS locks, gone with their process).
fn lock_sweep(out: &Path, shard: Shard) -> anyhow::Result<Vec<Lock>> {
    let whole = out.join("sweep.lock");
    fn io(path: &Path) -> impl Fn(std::io::Error) -> anyhow::Error + '_ {
        move |e| anyhow::anyhow!("cannot lock {}: {e}", path.display())
    }
    if shard == Shard::WHOLE {
        return match Lock::try_exclusive(&whole).map_err(io(&whole))? {
            Some(lock) => Ok(vec![lock]),
            None => bail!(
                "another sweep is writing into {} (it holds {}): wait for it, or stop it first",
                out.display(),
                whole.display()
            ),
        };
    }
    let Some(shared) = Lock::try_shared(&whole).map_err(io(&whole))? else {
        bail!(
            "a whole (unsharded) sweep, {}, is writing into {}: shards wait until it is done",
            Lock::holder(&whole),
            out.display()
        );
    };
    let own = out.join(format!("sweep-shard-{}-of-{}.lock", shard.index, shard.count));
    match Lock::try_exclusive(&own).map_err(io(&own))? {
        Some(lock) => Ok(vec![shared, lock]),
        None => bail!(
            "shard {}/{} of this sweep already runs into {} ({})",
            shard.index,
            shard.count,
            out.display(),
            Lock::holder(&own)
        ),
    }
}

/// Rewrite results.csv with `rows` in one order whoever wrote them: rows of
/// other plans first as found (an onset search adds plans), then this plan's
/// in plan order. So shards give the file one process gives.
fn write_rows(sweep: &Sweep, out: &Path, mut rows: Vec<(String, Vec<String>)>) -> anyhow::Result<()> {
    let place = |id: &str| sweep.runs.iter().position(|r| r.id == id);
    rows.sort_by_key(|(id, _)| place(id).map_or((0, 0), |p| (1, p)));
    let mut text = csv_line(&header(sweep))?;
    for (_, fields) in &rows {
        text.extend(csv_line(fields)?);
    }
    let results = out.join(RESULTS);
    write_atomic(&results, &text).with_context(|| format!("cannot write {}", results.display()))
}

/// Change the rows of results.csv under its lock (shards record into one file);
/// `check_scenes` as for [`read_rows`].
fn update_rows(
    sweep: &Sweep,
    out: &Path,
    check_scenes: bool,
    change: impl FnOnce(&mut Vec<(String, Vec<String>)>) -> anyhow::Result<()>,
) -> anyhow::Result<Vec<(String, Vec<String>)>> {
    let path = out.join("results.lock");
    let _guard = Lock::wait_exclusive(&path).with_context(|| format!("cannot lock {}", path.display()))?;
    let mut rows = read_rows(sweep, out, check_scenes)?;
    change(&mut rows)?;
    write_rows(sweep, out, rows.clone())?;
    Ok(rows)
}

/// Run what is missing of a sweep (of its shard) into `opts.out`.
pub fn run_sweep(sweep: &Sweep, opts: &SweepOptions) -> anyhow::Result<SweepOutcome> {
    std::fs::create_dir_all(opts.out.join("runs"))
        .with_context(|| format!("cannot create {}", opts.out.display()))?;
    let _locks = lock_sweep(&opts.out, opts.shard)?;
    let started = Instant::now();
    let mine: Vec<&PlannedRun> =
        sweep.runs.iter().enumerate().filter(|(p, _)| opts.shard.holds(*p)).map(|(_, r)| r).collect();
    // This shard's failed runs go again: their rows go now.
    // The rows found are checked against the plan once, here; rows recorded
    // later come from runs of this plan.
    let done = update_rows(sweep, &opts.out, true, |rows| {
        rows.retain(|(id, f)| !(is_retried(sweep, f) && mine.iter().any(|r| &r.id == id)));
        Ok(())
    })?;
    let pending: Vec<&PlannedRun> =
        mine.iter().copied().filter(|r| !done.iter().any(|(id, _)| id == &r.id)).collect();
    let skipped = mine.len() - pending.len();

    let jobs = opts.jobs.clamp(1, pending.len().max(1));
    let inner = (rayon::current_num_threads() / jobs).max(1);
    let bar = if opts.progress {
        indicatif::ProgressBar::new(mine.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs, elapsed {elapsed}, eta {eta} {msg}",
        )
        .expect("template"),
    );
    bar.set_position(skipped as u64);
    let next = AtomicUsize::new(0);
    let (tx, rx) = std::sync::mpsc::channel::<(usize, Option<ResultRow>)>();
    let (mut errors, mut interrupted, mut ran) = (Vec::new(), 0, 0);
    std::thread::scope(|scope| -> anyhow::Result<()> {
        for _ in 0..jobs {
            let tx = tx.clone();
            let (next, pending, out) = (&next, &pending, &opts.out);
            let (engine, allow) = (sweep.engine, sweep.allow_unstable_dt);
            scope.spawn(move || {
                let pool =
                    rayon::ThreadPoolBuilder::new().num_threads(inner).build().expect("a worker pool starts");
                // An interrupt starts no new run.
                while !interrupt::requested() {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(run) = pending.get(i) else { break };
                    let row = pool.install(|| execute(engine, allow, run, &out.join("runs").join(&run.id)));
                    if tx.send((i, row)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (i, row) in rx {
            let run = pending[i];
            let Some(row) = row else {
                interrupted += 1;
                continue;
            };
            let fields = record(sweep, run, &row)?;
            update_rows(sweep, &opts.out, false, |rows| {
                rows.retain(|(id, _)| id != &run.id);
                rows.push((run.id.clone(), fields));
                Ok(())
            })?;
            ran += 1;
            if row.status == "error" {
                errors.push(format!("{}: {}", run.id, row.message));
            }
            bar.inc(1);
            bar.set_message(run.id.clone());
            let heaps = row.heaps.map_or("-".to_string(), |h| format!("{h:.2}"));
            let line =
                format!("{} {}: {} heaps {heaps}, {:.1} s", sweep.name, run.id, row.status, row.wall_seconds);
            // A hidden bar swallows its lines; logs still get one line per run.
            if opts.progress { bar.println(line) } else { println!("{line}") }
        }
        Ok(())
    })?;
    bar.finish_and_clear();
    let outcome = SweepOutcome {
        seconds: started.elapsed().as_secs_f64(),
        ran,
        skipped,
        errors,
        interrupted,
        results: opts.out.join(RESULTS),
    };
    if interrupt::requested() {
        return Err(SweepInterrupted { sweep: sweep.name.clone(), out: opts.out.clone(), outcome }.into());
    }
    Ok(outcome)
}

/// A sweep stopped by an interrupt: what was recorded stays, runs in flight
/// wait at their checkpoints.
#[derive(Debug, thiserror::Error)]
#[error(
    "{sweep}: interrupted after {} run(s) recorded now; {} run(s) in flight saved at their checkpoints. \
     Run the same command again to go on (into {})",
    outcome.ran,
    outcome.interrupted,
    out.display()
)]
pub struct SweepInterrupted {
    pub sweep: String,
    pub out: PathBuf,
    pub outcome: SweepOutcome,
}

/// The Slurm job array that runs `sweep` (from `sweep_file`) into `out` in
/// `shards` shards, as a script for `sbatch`; the shell sees every path quoted.
pub fn slurm_script(sweep: &Sweep, sweep_file: &Path, out: &Path, shards: Shard) -> anyhow::Result<String> {
    let quote = |p: &Path| -> anyhow::Result<String> {
        let text =
            p.to_str().with_context(|| format!("{}: not UTF-8, which a script cannot name", p.display()))?;
        Ok(shlex::try_quote(text)
            .with_context(|| format!("{text:?} cannot be quoted for the shell"))?
            .into_owned())
    };
    let absolute = |p: &Path| std::path::absolute(p).with_context(|| format!("{}", p.display()));
    let binary = std::env::current_exe().context("cannot find this vibrobed binary")?;
    let atom_steps: f64 = sweep.runs.iter().map(|r| r.scene.n as f64 * r.scene.steps as f64).sum();
    let cpus = 1;
    let hours = atom_steps / shards.count as f64 / (1.5e7 * cpus as f64) / 3600.0;
    let context = serde_json::json!({
        "name": sweep.name,
        "runs": sweep.runs.len(),
        "shards": shards.count,
        "script": quote(&out.join(SLURM_SCRIPT))?,
        "out": quote(&absolute(out)?)?,
        "workdir": quote(&absolute(Path::new("."))?)?,
        "binary": quote(&binary)?,
        "sweep": quote(&absolute(sweep_file)?)?,
        "cpus": cpus,
        "hours_per_shard": format!("{:.2}", hours),
        // Twice the estimate and an hour more, for slower nodes.
        "time": format!("{:02}:00:00", (2.0 * hours).ceil() as u64 + 1),
    });
    crate::io::template::render("slurm/sweep.sh", context)
}

/// The script `vibrobed sweep --slurm` writes into the sweep's folder.
pub const SLURM_SCRIPT: &str = "sweep.slurm";

/// Cycles between the checkpoints of a sweep's native runs.
const SWEEP_CHECKPOINT_CYCLES: u64 = 10;

fn scene_matches(dir: &Path, scene: &Scene) -> bool {
    std::fs::read_to_string(dir.join("scene.toml")).is_ok_and(|t| t == scene.to_toml())
}

/// Run one point; every failure becomes a row, and an interrupt none.
fn execute(
    engine: Option<Engine>,
    allow_unstable_dt: bool,
    run_plan: &PlannedRun,
    dir: &Path,
) -> Option<ResultRow> {
    let started = Instant::now();
    let result = match engine {
        // A run cut short goes on from its checkpoint (same bits as a whole run).
        None => {
            let opts = RunOptions {
                force: true,
                allow_unstable_dt,
                checkpoint_cycles: SWEEP_CHECKPOINT_CYCLES,
                ..RunOptions::new(dir)
            };
            let resumable =
                folder::resumable(dir) && scene_matches(&folder::partial_of(dir), &run_plan.scene);
            if resumable { resume(dir, &opts) } else { run(&run_plan.scene, &opts) }
        }
        .map(|s| {
            let mut row =
                ResultRow::new(&run_plan.id, None, "ok", s.wall_seconds, String::new()).with_waves(&s.phases);
            row.budget_error_rel = s.budget_error_rel;
            row.kinetic_per_disc = Some(s.kinetic_per_disc);
            row.kinetic_per_disc_relative = Some(s.kinetic_per_disc_relative);
            row
        }),
        Some(e) => engine_point(e, &run_plan.scene, dir).map(|w| {
            ResultRow::new(&run_plan.id, engine, "ok", started.elapsed().as_secs_f64(), String::new())
                .with_waves(&w)
        }),
    };
    let seconds = started.elapsed().as_secs_f64();
    Some(match result {
        Ok(row) => row,
        Err(e)
            if e.downcast_ref::<Interrupted>().is_some() || e.downcast_ref::<EngineStopped>().is_some() =>
        {
            return None;
        }
        Err(e) if e.downcast_ref::<RunUnstable>().is_some() => {
            ResultRow::new(&run_plan.id, engine, "unstable", seconds, format!("{e:#}"))
        }
        // Rerunning would give the same engine run: recorded, not retried.
        Err(e) if e.downcast_ref::<WallsLeftBehind>().is_some() => {
            ResultRow::new(&run_plan.id, engine, "invalid", seconds, format!("{e:#}"))
        }
        Err(e) if e.downcast_ref::<Refused>().is_some() => {
            ResultRow::new(&run_plan.id, engine, "refused", seconds, format!("{e:#}"))
        }
        Err(e) => ResultRow::new(&run_plan.id, engine, "error", seconds, format!("{e:#}")),
    })
}

/// An engine run of the scene, read as the native run reads itself: h(x) at the
/// sampled phases of each cycle after the transient.
fn engine_point(engine: Engine, scene: &Scene, dir: &Path) -> anyhow::Result<Vec<WaveReading>> {
    let claim = Claim::owned(dir)?;
    write_atomic(&claim.dir().join("scene.toml"), scene.to_toml().as_bytes())?;
    let lab = initial_state(scene)?;
    let settings = DeckSettings::for_scene(scene);
    // The engine's files go into the run's folder whether or not the run is the scene.
    let done = run_engine(engine, scene, &lab, &settings, claim.dir());
    claim.publish()?;
    let done = done?;
    let at = scene.surface_sampling();
    let by_phase = at.profiles_by_phase(&done.frames, scene.dt(), |t| scene.bottom_at(t));
    Ok(by_phase.iter().map(|p| WaveReading::of(p, &at.columns(), scene.width)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep_file(dir: &Path, text: &str) -> PathBuf {
        let p = dir.join("s.toml");
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn the_grid_is_the_product_of_the_axes_and_units_scale() {
        let dir = tempfile::tempdir().unwrap();
        let text = "name = \"t\"\n[set]\nn = 50\nwidth = 20.0\n\
                    [[axis]]\nkeys = [\"gamma_n\", \"gamma_s\"]\nvalues = [1.0, 2.0]\n\
                    [[axis]]\nkeys = [\"g_s\"]\nunit = \"(2 pi)^2\"\nvalues = [0.5, 1, 2.0]\n";
        let s = Sweep::load(&sweep_file(dir.path(), text)).unwrap();
        assert_eq!(s.runs.len(), 6);
        assert_eq!(s.columns, vec!["gamma_n+gamma_s".to_string(), "g_s / (2 pi)^2".to_string()]);
        let r = &s.runs[4];
        assert_eq!(r.id, "gamma_n+gamma_s=2.0_g_s=1");
        assert_eq!((r.scene.gamma_n, r.scene.gamma_s, r.scene.n), (2.0, 2.0, 50));
        assert_eq!(r.scene.g_s, OMEGA * OMEGA);
        let text = "name = \"t\"\n[[axis]]\nkeys = [\"gamma_n\", \"gamma_s\"]\nvalues = [[4.0, 0.0], 1.0]\n";
        let s = Sweep::load(&sweep_file(dir.path(), text)).unwrap();
        assert_eq!(
            (s.runs[0].id.as_str(), s.runs[0].scene.gamma_n, s.runs[0].scene.gamma_s),
            ("gamma_n+gamma_s=4.0+0.0", 4.0, 0.0)
        );
        assert_eq!((s.runs[1].scene.gamma_n, s.runs[1].scene.gamma_s), (1.0, 1.0));
    }

    #[test]
    fn bad_sweeps_name_the_file_and_key() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            ("name = \"t\"\nengine = \"gromacs\"\n", "engine", "native, lammps"),
            (
                "name = \"t\"\n[[axis]]\nkeys = [\"g_s\"]\nunit = \"m/s\"\nvalues = [1.0]\n",
                "axis[1].unit",
                "(2 pi)^2",
            ),
            (
                "name = \"t\"\n[[axis]]\nkeys = [\"g_s\"]\nunit = \"(2 pi)^2\"\nvalues = [\"x\"]\n",
                "axis[1] g_s",
                "number",
            ),
            ("name = \"t\"\n[[axis]]\nkeys = [\"gamma_n\"]\nvalues = [-1.0]\n", "gamma_n", ">= 0"),
            ("name = \"t\"\n[set]\ncolour = 1\n", "colour", "unknown field"),
            ("name = \"t\"\n[[axis]]\nkeys = []\nvalues = [1]\n", "axis[1].keys", "at least one"),
            (
                "name = \"t\"\n[[axis]]\nkeys = [\"seed\"]\nvalues = [1, 1.0, 2]\n",
                "axis[1].values",
                "repeats",
            ),
            (
                "name = \"t\"\n[[axis]]\nkeys = [\"seed\"]\nvalues = [1]\n\
                 [[axis]]\nkeys = [\"n\", \"seed\"]\nvalues = [2]\n",
                "axis[2].keys",
                "already set by axis[1]",
            ),
            ("name = \"t\"\n[[axis]]\nkeys = [\"n\", \"n\"]\nvalues = [2]\n", "axis[1].keys", "this axis"),
        ];
        for (text, key, says) in cases {
            let e = Sweep::load(&sweep_file(dir.path(), text)).unwrap_err();
            assert!(e.source_name.contains("s.toml"), "{text}: {e}");
            assert_eq!(e.key, key, "{text}: {e}");
            assert!(e.message.contains(says), "{text}: {e}");
        }
        let huge = format!(
            "name = \"t\"\n[[axis]]\nkeys = [\"seed\"]\nvalues = [{}]\n",
            (0..400).map(|i| i.to_string()).collect::<Vec<_>>().join(",")
        );
        let huge = format!(
            "{huge}[[axis]]\nkeys = [\"n\"]\nvalues = [{}]\n",
            (1..400).map(|i| i.to_string()).collect::<Vec<_>>().join(",")
        );
        let e = Sweep::load(&sweep_file(dir.path(), &huge)).unwrap_err();
        assert!(e.message.contains("more than"), "{e}");
    }
}
