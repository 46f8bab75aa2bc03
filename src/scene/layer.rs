//! The raw layers of a scene: the embedded default, a scene file and `--set`
//! overrides, each parsed as written, before anything is resolved.

use super::{DEFAULT_SCENE, DEFAULT_SOURCE, SceneError, err};
use crate::physics::container::Frame;
use crate::physics::dissipation::LimitDamping;
use crate::physics::friction::Inertia;
use crate::physics::law::ModelKind;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One layer as written: every key optional, unknown keys rejected.
#[derive(Debug, Default, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RawScene {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelKind>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub n: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub width: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub g_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accel: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gamma_n: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gamma_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limit_damping: Option<LimitDamping>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kt: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inertia: Option<Inertia>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steps_per_cycle: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cycles: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steps: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frame: Option<Frame>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial: Option<RawInitial>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub output: Option<RawOutput>,
}

#[derive(Debug, Default, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RawInitial {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lattice: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lammps_data: Option<PathBuf>,
}

#[derive(Debug, Default, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transient_cycles: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density_bin: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase_bins: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density_every: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub surface_bin: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub surface_phases: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub snapshot_cycles: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub snapshots_per_cycle: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dump_every: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frame: Option<Frame>,
}

/// A layer and where it came from. Relative data-file paths are taken from `base`.
#[derive(Debug, Clone)]
pub struct Layer {
    pub source_name: String,
    pub base: PathBuf,
    pub raw: RawScene,
    /// The embedded default scene, whose output values shrink to fit a scene
    /// where a user's are checked (see `resolve`).
    pub is_default: bool,
}

impl Layer {
    /// Parse TOML text; `source_name` names it in errors.
    pub fn parse(source_name: &str, base: &Path, text: &str) -> Result<Layer, SceneError> {
        let raw: RawScene = toml::from_str(text).map_err(|e| toml_error(source_name, text, &e))?;
        Ok(Layer { source_name: source_name.to_string(), base: base.to_path_buf(), raw, is_default: false })
    }

    /// A layer from a TOML table (a sweep's `[set]`, or one point of its grid).
    pub fn from_table(source_name: &str, base: &Path, table: toml::Table) -> Result<Layer, SceneError> {
        let raw = toml::Value::Table(table).try_into::<RawScene>().map_err(|e| {
            let message = e.to_string().trim().to_string();
            let key = message
                .strip_prefix("unknown field `")
                .and_then(|m| m.split('`').next())
                .unwrap_or("-")
                .to_string();
            err(source_name, &key, message)
        })?;
        Ok(Layer { source_name: source_name.to_string(), base: base.to_path_buf(), raw, is_default: false })
    }

    pub fn default_scene() -> Layer {
        let layer = Layer::parse(DEFAULT_SOURCE, Path::new("."), DEFAULT_SCENE)
            .expect("the embedded default scene parses");
        Layer { is_default: true, ..layer }
    }

    pub fn from_file(path: &Path) -> Result<Layer, SceneError> {
        let name = path.display().to_string();
        let text = crate::io::read_bounded(path, crate::io::MAX_TEXT_FILE)
            .map_err(|e| err(&name, "-", format!("cannot read the scene file: {e}")))?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Layer::parse(&name, &base, &text)
    }

    /// `--set KEY=VALUE` overrides; a dotted key reaches into a table
    /// (`initial.lammps_data=x.data`). Values are read as TOML, or else as a string.
    pub fn from_overrides(sets: &[String]) -> Result<Layer, SceneError> {
        let mut table = toml::Table::new();
        for set in sets {
            let source = format!("--set {set}");
            let (key, value) = set.split_once('=').ok_or_else(|| err(&source, set, "expected KEY=VALUE"))?;
            let value = toml::from_str::<toml::Table>(&format!("v = {value}"))
                .ok()
                .and_then(|mut t| t.remove("v"))
                .unwrap_or_else(|| toml::Value::String(value.to_string()));
            insert_dotted(&mut table, key, value.clone()).map_err(|m| err(&source, key, m))?;
            // Check each override alone, so an error names the one that is wrong.
            let mut single = toml::Table::new();
            insert_dotted(&mut single, key, value).map_err(|m| err(&source, key, m))?;
            toml::Value::Table(single)
                .try_into::<RawScene>()
                .map_err(|e| err(&source, key, e.to_string().trim().to_string()))?;
        }
        let raw =
            toml::Value::Table(table).try_into::<RawScene>().map_err(|e| err("--set", "-", e.to_string()))?;
        Ok(Layer {
            source_name: "--set".to_string(),
            base: std::env::current_dir().unwrap_or_default(),
            raw,
            is_default: false,
        })
    }
}

/// Set `a.b.c = value` in a TOML table, making the tables on the way.
pub(crate) fn insert_dotted(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let mut parts: Vec<&str> = key.trim().split('.').collect();
    let last = parts.pop().unwrap_or_default();
    let mut at = table;
    for part in parts {
        at = at
            .entry(part)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or(format!("`{part}` is not a table"))?;
    }
    at.insert(last.to_string(), value);
    Ok(())
}

/// A TOML error with the key it points at: the key on the error's line, inside
/// the `[table]` above it; for an unknown key, the name in the message.
pub(super) fn toml_error(source_name: &str, text: &str, e: &toml::de::Error) -> SceneError {
    let at = e.span().map(|s| s.start.min(text.len())).unwrap_or(0);
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let table = text[..line_start]
        .lines()
        .rev()
        .find_map(|l| l.trim().strip_prefix('[').and_then(|l| l.strip_suffix(']')))
        .map(str::trim);
    let unknown = e.message().strip_prefix("unknown field `").and_then(|m| m.split('`').next());
    let key = match (unknown, line.split_once('=')) {
        (Some(k), _) => k.to_string(),
        (None, Some((k, _))) => k.trim().to_string(),
        (None, None) => line.trim().trim_matches(['[', ']']).to_string(),
    };
    let key = match table {
        Some(t) if !key.starts_with(t) && !key.is_empty() => format!("{t}.{key}"),
        _ if key.is_empty() => "-".to_string(),
        _ => key,
    };
    SceneError { source_name: source_name.to_string(), key, message: e.to_string().trim().to_string() }
}
