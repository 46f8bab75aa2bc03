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
use crate::engine::{Engine, WallsLeftBehind, run_engine};
use crate::io::write_atomic;
use crate::observe::surface::{Evidence, WaveReading};
use crate::physics::container::OMEGA;
use crate::run::{RunOptions, RunUnstable, resume, run};
use crate::scene::initial::initial_state;
use crate::scene::{Layer, Scene, SceneError, insert_dotted};
use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use std::io::Write as _;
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

fn err(source: &str, key: &str, message: impl Into<String>) -> SceneError {
    SceneError { source_name: source.to_string(), key: key.to_string(), message: message.into() }
}

/// An axis value as a scene value: numbers times the axis unit.
fn scaled(file: &str, key: &str, v: &toml::Value, unit: f64) -> Result<toml::Value, SceneError> {
    if unit == 1.0 {
        return Ok(v.clone());
    }
    match v {
        toml::Value::Float(f) => Ok(toml::Value::Float(f * unit)),
        toml::Value::Integer(i) => Ok(toml::Value::Float(*i as f64 * unit)),
        other => Err(err(file, key, format!("a value with a unit must be a number (got {other})"))),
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
            return Err(err(&file, "onset", "makes this file an onset search: run it with `vibrobed onset`"));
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
            Some(other) => {
                return Err(err(
                    &file,
                    "engine",
                    format!("must be native, lammps or liggghts (got {other:?})"),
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
        for (i, axis) in raw.axis.iter().enumerate() {
            let at = format!("axis[{}]", i + 1);
            if axis.keys.is_empty() || axis.values.is_empty() {
                return Err(err(
                    &file,
                    &format!("{at}.keys"),
                    "an axis needs at least one key and one value",
                ));
            }
            let unit = match axis.unit.as_deref() {
                None | Some("1") => 1.0,
                Some("(2 pi)^2") => OMEGA * OMEGA,
                Some(other) => {
                    return Err(err(
                        &file,
                        &format!("{at}.unit"),
                        format!("must be \"1\" or \"(2 pi)^2\" (got {other:?})"),
                    ));
                }
            };
            size = size.checked_mul(axis.values.len()).filter(|&s| s <= MAX_RUNS).ok_or_else(|| {
                err(&file, &format!("{at}.values"), format!("the grid would hold more than {MAX_RUNS} runs"))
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
                        return Err(err(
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
                        .map_err(|m| err(&file, &at, m))?;
                }
                let shown = axis_label(value);
                labels.push(shown.clone());
                id.push(format!("{}={shown}", axis.keys.join("+")));
            }
            let id = if id.is_empty() { "single".to_string() } else { id.join("_") };
            let point = Layer::from_table(&format!("{file} {id}"), &base, table)?;
            let mut all = layers.clone();
            all.push(point);
            runs.push(PlannedRun { id, labels, scene: Scene::resolve(&all)? });
        }
        Ok(Sweep { name: raw.name, engine, allow_unstable_dt: raw.allow_unstable_dt, columns, runs })
    }
}

/// A sweep file as written: its name for errors, its folder, its contents.
pub(crate) fn read_raw(path: &Path) -> Result<(String, PathBuf, RawSweep), SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| err(&file, "-", format!("cannot read the sweep file: {e}")))?;
    let raw: RawSweep =
        toml::from_str(&text).map_err(|e| err(&file, "-", e.to_string().trim().to_string()))?;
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
}

impl ResultRow {
    fn new(id: &str, engine: Option<Engine>, status: &str, seconds: f64, message: String) -> ResultRow {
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
}

pub struct SweepOutcome {
    /// Wall time of this invocation.
    pub seconds: f64,
    pub ran: usize,
    pub skipped: usize,
    pub errors: Vec<String>,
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
    w.serialize(row)?;
    let mut fields = run.labels.clone();
    let bytes = w.into_inner()?;
    let mut r = csv::ReaderBuilder::new().has_headers(false).from_reader(bytes.as_slice());
    let parsed = r.records().next().context("a serialised row reads back")??;
    fields.extend(parsed.iter().map(str::to_string));
    debug_assert_eq!(fields.len(), header(sweep).len());
    Ok(fields)
}

/// Rows already done in `out` (ok or unstable, from the same scene as planned).
/// A torn last line or an error row is dropped: those runs go again.
fn done_rows(sweep: &Sweep, out: &Path) -> anyhow::Result<Vec<(String, Vec<String>)>> {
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
    if found != head {
        bail!(
            "{} has the columns {:?}, but this sweep writes {:?}: choose another --out",
            path.display(),
            found,
            head
        );
    }
    let id_at = sweep.columns.len();
    let status_at = id_at + 2;
    let mut rows = Vec::new();
    for record in reader.records() {
        let Ok(record) = record else { continue };
        if record.len() != head.len() || !matches!(&record[status_at], "ok" | "unstable" | "invalid") {
            continue;
        }
        let id = record[id_at].to_string();
        if let Some(run) = sweep.runs.iter().find(|r| r.id == id) {
            if !scene_matches(&out.join("runs").join(&id), &run.scene) {
                bail!(
                    "{} holds run {id} from a different scene than the sweep now plans (see {}): choose \
                     another --out",
                    path.display(),
                    out.join("runs").join(&id).join("scene.toml").display()
                );
            }
        }
        rows.push((id, record.iter().map(str::to_string).collect()));
    }
    Ok(rows)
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

/// One sweep at a time per folder: `sweep.lock` holds the owner's pid and goes
/// when the sweep ends. A lock whose process is gone is stale and taken over.
struct Lock(PathBuf);

impl Lock {
    fn take(out: &Path) -> anyhow::Result<Lock> {
        let path = out.join("sweep.lock");
        for _ in 0..2 {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    write!(f, "{}", std::process::id())?;
                    return Ok(Lock(path));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let pid = std::fs::read_to_string(&path).unwrap_or_default();
                    let alive = !pid.trim().is_empty() && Path::new("/proc").join(pid.trim()).exists();
                    if alive {
                        bail!(
                            "another sweep (process {}) is writing into {}: wait for it, or stop it first",
                            pid.trim(),
                            out.display()
                        );
                    }
                    std::fs::remove_file(&path)?;
                }
                Err(e) => return Err(e).with_context(|| format!("cannot create {}", path.display())),
            }
        }
        bail!("cannot take {}", path.display())
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Run what is missing of a sweep into `opts.out`.
pub fn run_sweep(sweep: &Sweep, opts: &SweepOptions) -> anyhow::Result<SweepOutcome> {
    std::fs::create_dir_all(opts.out.join("runs"))
        .with_context(|| format!("cannot create {}", opts.out.display()))?;
    let _lock = Lock::take(&opts.out)?;
    let started = Instant::now();
    let done = done_rows(sweep, &opts.out)?;
    // Rewrite the file with only complete rows, so appends start on a clean line.
    let mut text = csv_line(&header(sweep))?;
    for (_, fields) in &done {
        text.extend(csv_line(fields)?);
    }
    let results = opts.out.join(RESULTS);
    write_atomic(&results, &text).with_context(|| format!("cannot write {}", results.display()))?;
    let pending: Vec<&PlannedRun> =
        sweep.runs.iter().filter(|r| !done.iter().any(|(id, _)| id == &r.id)).collect();
    let skipped = sweep.runs.len() - pending.len();

    let jobs = opts.jobs.clamp(1, pending.len().max(1));
    let inner = (rayon::current_num_threads() / jobs).max(1);
    let bar = if opts.progress {
        indicatif::ProgressBar::new(sweep.runs.len() as u64)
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
    let (tx, rx) = std::sync::mpsc::channel::<(usize, ResultRow)>();
    let mut file = std::fs::OpenOptions::new().append(true).open(&results)?;
    let mut errors = Vec::new();
    std::thread::scope(|scope| -> anyhow::Result<()> {
        for _ in 0..jobs {
            let tx = tx.clone();
            let (next, pending, out) = (&next, &pending, &opts.out);
            let (engine, allow) = (sweep.engine, sweep.allow_unstable_dt);
            scope.spawn(move || {
                let pool =
                    rayon::ThreadPoolBuilder::new().num_threads(inner).build().expect("a worker pool starts");
                loop {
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
            file.write_all(&csv_line(&record(sweep, run, &row)?)?)?;
            file.flush()?;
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
    Ok(SweepOutcome {
        seconds: started.elapsed().as_secs_f64(),
        ran: pending.len(),
        skipped,
        errors,
        results,
    })
}

/// Cycles between the checkpoints of a sweep's native runs.
const SWEEP_CHECKPOINT_CYCLES: u64 = 10;

fn scene_matches(dir: &Path, scene: &Scene) -> bool {
    std::fs::read_to_string(dir.join("scene.toml")).is_ok_and(|t| t == scene.to_toml())
}

/// Run one point; every failure becomes a row.
fn execute(engine: Option<Engine>, allow_unstable_dt: bool, run_plan: &PlannedRun, dir: &Path) -> ResultRow {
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
                dir.join(crate::run::checkpoint::CHECKPOINT).is_file() && scene_matches(dir, &run_plan.scene);
            if resumable { resume(dir, &opts) } else { run(&run_plan.scene, &opts) }
        }
        .map(|s| {
            let mut row =
                ResultRow::new(&run_plan.id, None, "ok", s.wall_seconds, String::new()).with_waves(&s.phases);
            row.budget_error_rel = Some(s.budget_error_rel);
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
    match result {
        Ok(row) => row,
        Err(e) if e.downcast_ref::<RunUnstable>().is_some() => {
            ResultRow::new(&run_plan.id, engine, "unstable", seconds, format!("{e:#}"))
        }
        // Rerunning would give the same engine run: recorded, not retried.
        Err(e) if e.downcast_ref::<WallsLeftBehind>().is_some() => {
            ResultRow::new(&run_plan.id, engine, "invalid", seconds, format!("{e:#}"))
        }
        Err(e) => ResultRow::new(&run_plan.id, engine, "error", seconds, format!("{e:#}")),
    }
}

/// An engine run of the scene, read as the native run reads itself: h(x) at the
/// sampled phases of each cycle after the transient.
fn engine_point(engine: Engine, scene: &Scene, dir: &Path) -> anyhow::Result<Vec<WaveReading>> {
    std::fs::create_dir_all(dir)?;
    write_atomic(&dir.join("scene.toml"), scene.to_toml().as_bytes())?;
    let lab = initial_state(scene)?;
    let settings = DeckSettings::for_scene(scene);
    let done = run_engine(engine, scene, &lab, &settings, dir)?;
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
