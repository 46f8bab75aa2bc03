//! A sweep's `results.csv`: one row per run, read back with a bound, and
//! rewritten atomically as rows land.

use super::{PlannedRun, Sweep, scene_matches};
use crate::engine::Engine;
use crate::io::lock::Lock;
use crate::io::write_atomic;
use crate::observe::surface::{Evidence, WaveReading};
use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What became of a run, as its row records it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// It ran to its end.
    Ok,
    /// It went unstable (recorded where the sweep allows an unstable dt).
    Unstable,
    /// An engine's wall was passed where it is not the paper's.
    Invalid,
    /// The checks before the first step refused its scene.
    Refused,
    /// Anything else.
    Error,
}

impl Status {
    pub const ALL: [Status; 5] =
        [Status::Ok, Status::Unstable, Status::Invalid, Status::Refused, Status::Error];

    /// The word in results.csv.
    pub fn word(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Unstable => "unstable",
            Status::Invalid => "invalid",
            Status::Refused => "refused",
            Status::Error => "error",
        }
    }

    pub fn of_word(word: &str) -> Option<Status> {
        Status::ALL.into_iter().find(|s| s.word() == word)
    }

    /// Whether the next run of the sweep runs it again: errors only, since the
    /// others would come out the same.
    pub fn is_retried(self) -> bool {
        self == Status::Error
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(self.word())
    }
}

/// One row of results.csv.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ResultRow {
    pub id: String,
    pub engine: String,
    pub status: Status,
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
        status: Status,
        seconds: f64,
        message: String,
    ) -> ResultRow {
        ResultRow {
            id: id.to_string(),
            engine: engine.map_or("native", Engine::name).to_string(),
            status,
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
            // One line per row, for readers that split on lines, and bounded.
            message: cut(&message.replace('\n', "; "), MAX_MESSAGE),
            scene_sha256: String::new(),
        }
    }

    /// The phase-0 reading and the evidence over all sampled phases.
    pub(super) fn with_waves(mut self, phases: &[WaveReading]) -> ResultRow {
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

/// `text` cut to at most `max` bytes, at a character boundary.
fn cut(text: &str, max: usize) -> String {
    let mut end = text.len().min(max);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    text[..end].to_string()
}

/// The rows of a results file, keyed by the axes' labels as extra columns.
pub const RESULTS: &str = "results.csv";

/// A row's message is cut to this many bytes.
const MAX_MESSAGE: usize = 4096;
/// A results file larger than this is not one a sweep wrote (its most runs, with
/// a message of [`MAX_MESSAGE`] each, come to under half of it); it is refused
/// unread (a device such as /dev/zero would never end).
const MAX_RESULTS_BYTES: u64 = 1 << 30;

pub(super) fn header(sweep: &Sweep) -> Vec<String> {
    let mut h: Vec<String> = sweep.columns.clone();
    let mut w = csv::WriterBuilder::new().has_headers(true).from_writer(Vec::new());
    w.serialize(ResultRow::new("", None, Status::Error, 0.0, String::new())).expect("a row serialises");
    let text = String::from_utf8(w.into_inner().expect("in memory")).expect("utf-8");
    h.extend(text.lines().next().unwrap_or_default().split(',').map(str::to_string));
    h
}

pub(super) fn record(sweep: &Sweep, run: &PlannedRun, row: &ResultRow) -> anyhow::Result<Vec<String>> {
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
pub(super) fn read_rows(
    sweep: &Sweep,
    out: &Path,
    check_scenes: bool,
) -> anyhow::Result<Vec<(String, Vec<String>)>> {
    let path = out.join(RESULTS);
    if !path.exists() {
        return Ok(Vec::new());
    }
    let head = header(sweep);
    let text = crate::io::read_bounded(&path, MAX_RESULTS_BYTES)
        .with_context(|| format!("cannot read {}", path.display()))?;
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
pub(super) fn is_retried(sweep: &Sweep, fields: &[String]) -> bool {
    Status::of_word(&fields[sweep.columns.len() + 2]).is_none_or(Status::is_retried)
}

/// Rows done in `out`: ok, unstable, invalid or refused, from the same scene as planned.
pub(super) fn done_rows(sweep: &Sweep, out: &Path) -> anyhow::Result<Vec<(String, Vec<String>)>> {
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
    let text = crate::io::read_bounded(path, MAX_RESULTS_BYTES)
        .with_context(|| format!("cannot read {}", path.display()))?;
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

/// The planned runs, each marked done or pending, and a closing count.
pub fn plan_listing(sweep: &Sweep, out: &Path) -> anyhow::Result<String> {
    let done = done_ids(sweep, out)?;
    let mut text = String::new();
    for r in &sweep.runs {
        text += &format!("{} {}\n", if done.contains(&r.id) { "done   " } else { "pending" }, r.id);
    }
    text +=
        &format!("{}: {} runs, {} done, into {}\n", sweep.name, sweep.runs.len(), done.len(), out.display());
    Ok(text)
}

pub(super) fn csv_line(fields: &[String]) -> anyhow::Result<Vec<u8>> {
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    w.write_record(fields)?;
    Ok(w.into_inner()?)
}

/// Rewrite results.csv with `rows` in one order whoever wrote them: rows of
/// other plans first as found (an onset search adds plans), then this plan's
/// in plan order. So shards give the file one process gives.
pub(super) fn write_rows(
    sweep: &Sweep,
    out: &Path,
    mut rows: Vec<(String, Vec<String>)>,
) -> anyhow::Result<()> {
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
pub(super) fn update_rows(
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
