//! A sweep file read and planned: its base scene, overrides and axes, and the
//! resolved scene of every run, bounded before anything is resolved.

use crate::engine::Engine;
use crate::physics::container::OMEGA;
use crate::scene::budget::Budget;
use crate::scene::{Layer, Scene, SceneError, insert_dotted, plain_name};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Most runs one sweep may plan (bounded before anything is resolved).
pub const MAX_RUNS: usize = 100_000;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSweep {
    pub(crate) name: String,
    pub(super) scene: Option<PathBuf>,
    pub(super) engine: Option<String>,
    /// Run points whose dt is beyond the stability bound (they may go unstable,
    /// and are recorded so).
    #[serde(default)]
    pub(crate) allow_unstable_dt: bool,
    /// Run points beyond the stated limits of work and memory (see `budget`).
    #[serde(default)]
    pub(crate) allow_long: bool,
    pub(super) set: Option<toml::Table>,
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
pub(super) fn scaled(file: &str, key: &str, v: &toml::Value, unit: f64) -> Result<toml::Value, SceneError> {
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

pub(super) fn label(v: &toml::Value) -> String {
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
        // The name becomes a folder (runs/sweep-NAME) and a Slurm job name.
        plain_name(&raw.name).map_err(|m| SceneError::new(&file, "name", m))?;
        let engine = match raw.engine.as_deref() {
            None | Some("native") => None,
            Some(slug) => Some(Engine::from_slug(slug).ok_or_else(|| {
                SceneError::new(
                    &file,
                    "engine",
                    format!("must be native, lammps, liggghts or yade (got {slug:?})"),
                )
            })?),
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
            let id = if id.is_empty() { "single".to_string() } else { run_id(&id.join("_")) };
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

/// Longest run id kept as written; a longer one is shortened to a digest.
const MAX_ID: usize = 160;

/// A run's id as one safe path component (it names the run's folder under
/// `OUT/runs/`): the `key=value` pairs as written where every character is a
/// plain one (letters, digits, `. _ - + =`), any other byte as `%XX`, and an id
/// longer than [`MAX_ID`] as its first characters and a SHA-256 prefix. The
/// ids of plain values, every sweep's so far, are unchanged.
pub(super) fn run_id(pairs: &str) -> String {
    use sha2::Digest;
    let plain = |b: u8| b.is_ascii_alphanumeric() || b"._-+=".contains(&b);
    let mut id: String =
        pairs.bytes().map(|b| if plain(b) { (b as char).to_string() } else { format!("%{b:02X}") }).collect();
    if id.starts_with('.') {
        id.replace_range(..1, "%2E");
    }
    if id.len() > MAX_ID {
        let digest: String =
            sha2::Sha256::digest(pairs.as_bytes()).iter().take(8).map(|b| format!("{b:02x}")).collect();
        id = format!("{}-{digest}", &id[..MAX_ID - 17]);
    }
    id
}

/// Whether two axis values set the same (1 and 1.0 do).
pub(super) fn same_value(a: &toml::Value, b: &toml::Value) -> bool {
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
