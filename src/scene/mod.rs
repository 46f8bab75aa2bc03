//! The scene: everything a run depends on, read from a flat TOML file. It is the
//! one source of truth from which the native run and every engine deck are made.
//!
//! A scene is resolved from layers, later ones winning key by key: the embedded
//! default scene (`scenes/fig1.toml`), the scene file, then `--set KEY=VALUE`
//! overrides. Every error names the layer (file or `--set`) and the key.

pub mod budget;
pub mod initial;
pub mod stability;

use crate::io::{MAX_N, MAX_STEPS};
use crate::observe::density::MAX_BINS;
use crate::observe::surface::Sampling;
use crate::physics::container::{Container, Frame, OMEGA};
use crate::physics::dissipation::{Dissipation, LimitDamping};
use crate::physics::law::{Model, ModelKind};
use crate::physics::setup::Setup;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Most columns of h(x) (the wave reading's scans grow with their square).
pub const MAX_SURFACE_COLUMNS: f64 = 100_000.0;
/// Finest time step a scene may ask for: 1 / MAX_STEPS_PER_CYCLE cycle.
pub const MAX_STEPS_PER_CYCLE: u64 = 100_000_000;

/// Widest container, in d: ten times the 10^7 discs side by side, so that every
/// cell grid and surface profile over it stays bounded.
pub const MAX_WIDTH: f64 = 1e8;

/// The embedded default scene: the paper's Fig. 1 bed.
pub const DEFAULT_SCENE: &str = include_str!("../../scenes/fig1.toml");

/// How the embedded default scene is named in errors.
pub const DEFAULT_SOURCE: &str = "default scene";

#[derive(Debug, PartialEq)]
pub struct SceneError {
    /// The file (or `--set`) the offending value came from.
    pub source_name: String,
    pub key: String,
    pub message: String,
}

impl std::fmt::Display for SceneError {
    // "-" stands for no key: the whole file is at fault.
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self.key.as_str() {
            "-" => write!(f, "{}: {}", self.source_name, self.message),
            key => write!(f, "{}: `{key}`: {}", self.source_name, self.message),
        }
    }
}

impl std::error::Error for SceneError {}

impl SceneError {
    /// The error of `key` (or "-", the whole file) of the file or `--set` named `source_name`.
    pub fn new(source_name: &str, key: &str, message: impl Into<String>) -> SceneError {
        SceneError { source_name: source_name.to_string(), key: key.to_string(), message: message.into() }
    }
}

fn err(source_name: &str, key: &str, message: impl Into<String>) -> SceneError {
    SceneError::new(source_name, key, message)
}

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
}

impl Layer {
    /// Parse TOML text; `source_name` names it in errors.
    pub fn parse(source_name: &str, base: &Path, text: &str) -> Result<Layer, SceneError> {
        let raw: RawScene = toml::from_str(text).map_err(|e| toml_error(source_name, text, &e))?;
        Ok(Layer { source_name: source_name.to_string(), base: base.to_path_buf(), raw })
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
        Ok(Layer { source_name: source_name.to_string(), base: base.to_path_buf(), raw })
    }

    pub fn default_scene() -> Layer {
        Layer::parse(DEFAULT_SOURCE, Path::new("."), DEFAULT_SCENE)
            .expect("the embedded default scene parses")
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
        Ok(Layer { source_name: "--set".to_string(), base: std::env::current_dir().unwrap_or_default(), raw })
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
fn toml_error(source_name: &str, text: &str, e: &toml::de::Error) -> SceneError {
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

/// How the initial state is made.
#[derive(Debug, Clone, PartialEq)]
pub enum Initial {
    /// A jittered, non-overlapping lattice on the bottom, at rest, seeded.
    Lattice,
    /// A LAMMPS data file (atom style atomic, with Velocities), lab frame at t = 0.
    LammpsData(PathBuf),
}

/// What the run observes and writes.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// Cycles skipped before profiles and wavelengths are averaged.
    pub transient_cycles: u64,
    pub density_bin: f64,
    pub phase_bins: u64,
    pub density_every: u64,
    pub surface_bin: f64,
    /// Phases per cycle at which h(x) is sampled.
    pub surface_phases: u64,
    pub snapshot_cycles: u64,
    pub snapshots_per_cycle: u64,
    pub dump_every: u64,
    pub frame: Frame,
}

/// How the drive was given (the other is derived).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drive {
    Amplitude(f64),
    Accel(f64),
}

/// A resolved, validated scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub name: String,
    pub model: ModelKind,
    pub n: usize,
    pub width: f64,
    pub g_s: f64,
    pub drive: Drive,
    pub gamma_n: f64,
    pub gamma_s: f64,
    /// Where a contact's damping would make its normal force attract: the paper's
    /// Eq. (3) (off), or cut as LAMMPS or Yade cut it. Granular laws only.
    pub limit_damping: LimitDamping,
    pub k: f64,
    pub steps_per_cycle: u64,
    /// Total steps of the run.
    pub steps: u64,
    pub seed: u64,
    pub frame: Frame,
    pub initial: Initial,
    pub output: Output,
}

/// The largest divisor of `steps` that is at most `at_most` (>= 1).
fn largest_divisor(steps: u64, at_most: u64) -> u64 {
    (1..=at_most).rev().find(|p| steps.is_multiple_of(*p)).unwrap_or(1)
}

/// The last layer that sets a field, with that layer's name.
fn pick<T: Clone>(layers: &[Layer], get: impl Fn(&RawScene) -> Option<T>) -> Option<(T, &str)> {
    layers.iter().rev().find_map(|l| get(&l.raw).map(|v| (v, l.source_name.as_str())))
}

fn require<'a, T: Clone>(
    layers: &'a [Layer],
    key: &str,
    get: impl Fn(&RawScene) -> Option<T>,
) -> Result<(T, &'a str), SceneError> {
    pick(layers, get).ok_or_else(|| err("scene", key, "is missing"))
}

fn finite(source: &str, key: &str, v: f64) -> Result<f64, SceneError> {
    if v.is_finite() { Ok(v) } else { Err(err(source, key, format!("must be a finite number (got {v})"))) }
}

fn non_negative(source: &str, key: &str, v: f64) -> Result<f64, SceneError> {
    if finite(source, key, v)? >= 0.0 {
        Ok(v)
    } else {
        Err(err(source, key, format!("must be >= 0 (got {v})")))
    }
}

fn positive(source: &str, key: &str, v: f64) -> Result<f64, SceneError> {
    if finite(source, key, v)? > 0.0 {
        Ok(v)
    } else {
        Err(err(source, key, format!("must be > 0 (got {v})")))
    }
}

fn in_range(source: &str, key: &str, v: u64, lo: u64, hi: u64) -> Result<u64, SceneError> {
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(err(source, key, format!("must be between {lo} and {hi} (got {v})")))
    }
}

impl Scene {
    /// The embedded default scene, with nothing overridden.
    pub fn default_scene() -> Scene {
        Scene::resolve(&[Layer::default_scene()]).expect("the default scene is valid")
    }

    /// The default scene under a scene file (if any) and `--set` overrides.
    pub fn load(file: Option<&Path>, sets: &[String]) -> Result<Scene, SceneError> {
        let mut layers = vec![Layer::default_scene()];
        if let Some(f) = file {
            layers.push(Layer::from_file(f)?);
        }
        if !sets.is_empty() {
            layers.push(Layer::from_overrides(sets)?);
        }
        Scene::resolve(&layers)
    }

    pub fn resolve(layers: &[Layer]) -> Result<Scene, SceneError> {
        let (name, src) = require(layers, "name", |r| r.name.clone())?;
        // The name becomes a folder under runs/: one plain path component.
        let plain = |c: char| c.is_ascii_alphanumeric() || "._-+=".contains(c);
        if name.is_empty() || name.len() > 100 || name.starts_with('.') || !name.chars().all(plain) {
            return Err(err(
                src,
                "name",
                format!(
                    "must be 1 to 100 letters, digits or . _ - + = and not start with a dot (got {name:?})"
                ),
            ));
        }
        let (model, _) = require(layers, "model", |r| r.model)?;
        let (k, src) = require(layers, "k", |r| r.k)?;
        let k = positive(src, "k", k)?;
        let (width, src) = require(layers, "width", |r| r.width)?;
        let width = positive(src, "width", width)?;
        if width > MAX_WIDTH {
            return Err(err(src, "width", format!("must be at most {MAX_WIDTH:e} d (got {width:e})")));
        }
        let (g_s, src) = require(layers, "g_s", |r| r.g_s)?;
        let g_s = non_negative(src, "g_s", g_s)?;
        let (gamma_n, src) = require(layers, "gamma_n", |r| r.gamma_n)?;
        let gamma_n = non_negative(src, "gamma_n", gamma_n)?;
        let (gamma_s, src) = require(layers, "gamma_s", |r| r.gamma_s)?;
        let gamma_s = non_negative(src, "gamma_s", gamma_s)?;
        let (limit_damping, src) = require(layers, "limit_damping", |r| r.limit_damping)?;
        if limit_damping != LimitDamping::Off && model == ModelKind::Wca {
            return Err(err(
                src,
                "limit_damping",
                "applies to the granular laws (hertz, hooke), whose repulsion is a contact's: WCA's \
                 dissipation acts beyond its repulsive core",
            ));
        }
        let (seed, _) = require(layers, "seed", |r| r.seed)?;
        let (frame, _) = require(layers, "frame", |r| r.frame)?;

        // The drive: the last layer that gives either amplitude or accel decides.
        let drive_layer = layers
            .iter()
            .rev()
            .find(|l| l.raw.amplitude.is_some() || l.raw.accel.is_some())
            .ok_or_else(|| err("scene", "amplitude", "is missing"))?;
        let src = drive_layer.source_name.as_str();
        let drive = match (drive_layer.raw.amplitude, drive_layer.raw.accel) {
            (Some(_), Some(_)) => {
                return Err(err(
                    src,
                    "amplitude",
                    "and `accel` are both given: give exactly one (accel = A (2 pi)^2 / g_s)",
                ));
            }
            (Some(a), None) => Drive::Amplitude(non_negative(src, "amplitude", a)?),
            (None, Some(g)) => {
                if g_s == 0.0 {
                    return Err(err(
                        src,
                        "accel",
                        "needs g_s > 0 (accel = A (2 pi)^2 / g_s); give `amplitude` instead",
                    ));
                }
                let accel = non_negative(src, "accel", g)?;
                if !(accel * g_s / (OMEGA * OMEGA)).is_finite() {
                    return Err(err(
                        src,
                        "accel",
                        format!("gives an infinite amplitude A = accel g_s / (2 pi)^2 (got accel = {g})"),
                    ));
                }
                Drive::Accel(accel)
            }
            (None, None) => unreachable!(),
        };

        let (spc, src) = require(layers, "steps_per_cycle", |r| r.steps_per_cycle)?;
        let steps_per_cycle = in_range(src, "steps_per_cycle", spc, 10, MAX_STEPS_PER_CYCLE)?;
        let steps = match pick(layers, |r| r.steps) {
            Some((s, src)) => in_range(src, "steps", s, 1, MAX_STEPS)?,
            None => {
                let (c, src) = require(layers, "cycles", |r| r.cycles)?;
                let c = in_range(src, "cycles", c, 1, MAX_STEPS / steps_per_cycle)?;
                c * steps_per_cycle
            }
        };

        // Initial state: the last layer that says anything about it decides.
        let init_layer = layers
            .iter()
            .rev()
            .find(|l| l.raw.initial.as_ref().is_some_and(|i| i.lattice.is_some() || i.lammps_data.is_some()))
            .ok_or_else(|| {
                err("scene", "initial", "is missing: set `lattice = true` or `lammps_data = \"FILE\"`")
            })?;
        let raw_init = init_layer.raw.initial.clone().unwrap();
        let src = init_layer.source_name.as_str();
        let initial = match (raw_init.lattice, raw_init.lammps_data) {
            (Some(true), Some(_)) => {
                return Err(err(
                    src,
                    "initial.lattice",
                    "and `initial.lammps_data` are both given: choose one",
                ));
            }
            (_, Some(p)) => {
                let path = init_layer.base.join(&p);
                if !path.is_file() {
                    return Err(err(src, "initial.lammps_data", format!("no such file: {}", path.display())));
                }
                Initial::LammpsData(std::path::absolute(&path).unwrap_or(path))
            }
            (Some(true), None) => Initial::Lattice,
            (Some(false), None) => {
                return Err(err(src, "initial.lattice", "is false but no `initial.lammps_data` is given"));
            }
            (None, None) => unreachable!(),
        };

        // n: from the data file when it is the initial state and no layer above the
        // default gives n; otherwise as given, and then it must match the file.
        let (n_given, n_src) = require(layers, "n", |r| r.n)?;
        let n_explicit = layers.iter().skip(1).any(|l| l.raw.n.is_some());
        let n = match &initial {
            Initial::LammpsData(path) => {
                let atoms = crate::io::lammps_data::atom_count(path)
                    .map_err(|e| err(src, "initial.lammps_data", e.to_string()))?;
                if n_explicit && atoms != n_given {
                    return Err(err(
                        n_src,
                        "n",
                        format!("is {n_given} but {} holds {atoms} atoms", path.display()),
                    ));
                }
                atoms
            }
            Initial::Lattice => n_given,
        };
        let n = in_range(n_src, "n", n, 1, MAX_N)? as usize;
        if initial == Initial::Lattice {
            initial::Lattice::new(model, width)
                .map_err(|m| err(pick(layers, |r| r.width).unwrap().1, "width", m))?;
        }

        let out = |get: &dyn Fn(&RawOutput) -> Option<f64>| pick(layers, |r| r.output.as_ref().and_then(get));
        let outu =
            |get: &dyn Fn(&RawOutput) -> Option<u64>| pick(layers, |r| r.output.as_ref().and_then(get));
        let cycles_total = steps / steps_per_cycle;
        let transient_cycles = match outu(&|o| o.transient_cycles) {
            Some((t, src)) => in_range(src, "output.transient_cycles", t, 0, cycles_total.saturating_sub(1))?,
            None => cycles_total / 2,
        };
        let (density_bin, src) =
            out(&|o| o.density_bin).ok_or_else(|| err("scene", "output.density_bin", "is missing"))?;
        let density_bin = positive(src, "output.density_bin", density_bin)?;
        let amplitude = match drive {
            Drive::Amplitude(a) => a,
            Drive::Accel(g) => g * g_s / (OMEGA * OMEGA),
        };
        let height = budget::profile_height(n as u64, width, amplitude, g_s);
        // The default scene's bin coarsens to reach a taller bed.
        let density_bin = if src == DEFAULT_SOURCE {
            density_bin.max(budget::finest_density_bin(height))
        } else {
            density_bin
        };
        if density_bin < budget::finest_density_bin(height) {
            return Err(err(
                src,
                "output.density_bin",
                format!(
                    "{density_bin:e} d bins reach only {:.3} d in the profile's {} bins, short of the \
                     {height:.1} d the bed may reach (4 x its packed height, drive travel and flight): \
                     set it to at least {:.2e}",
                    density_bin * MAX_BINS as f64,
                    MAX_BINS,
                    budget::finest_density_bin(height)
                ),
            ));
        }
        let (phase_bins, src) =
            outu(&|o| o.phase_bins).ok_or_else(|| err("scene", "output.phase_bins", "is missing"))?;
        let phase_bins = in_range(src, "output.phase_bins", phase_bins, 1, 1000)?;
        let (density_every, src) =
            outu(&|o| o.density_every).ok_or_else(|| err("scene", "output.density_every", "is missing"))?;
        // The default scene's 25 steps shrink to fit a coarser time step.
        let density_every = if src == DEFAULT_SOURCE {
            density_every.min(steps_per_cycle)
        } else {
            in_range(src, "output.density_every", density_every, 1, steps_per_cycle)?
        };
        let (surface_bin, src) =
            out(&|o| o.surface_bin).ok_or_else(|| err("scene", "output.surface_bin", "is missing"))?;
        let surface_bin = positive(src, "output.surface_bin", surface_bin)?;
        let columns = width / surface_bin;
        if columns > MAX_SURFACE_COLUMNS {
            return Err(err(
                src,
                "output.surface_bin",
                format!(
                    "gives {columns:.3e} columns of h(x) over the width {width}; at most \
                     {MAX_SURFACE_COLUMNS:e}: set it to at least {:.3e}",
                    width / MAX_SURFACE_COLUMNS
                ),
            ));
        }
        if surface_bin > width {
            return Err(err(
                src,
                "output.surface_bin",
                format!("must not exceed the width {width} (got {surface_bin})"),
            ));
        }
        let (surface_phases, src) =
            outu(&|o| o.surface_phases).ok_or_else(|| err("scene", "output.surface_phases", "is missing"))?;
        let surface_phases = in_range(src, "output.surface_phases", surface_phases, 1, 64)?;
        // The default scene's 4 phases shrink to what a coarse time step can place.
        let surface_phases = if src == DEFAULT_SOURCE {
            largest_divisor(steps_per_cycle, surface_phases)
        } else {
            surface_phases
        };
        if steps_per_cycle % surface_phases != 0 {
            return Err(err(
                src,
                "output.surface_phases",
                format!("must divide steps_per_cycle = {steps_per_cycle} (got {surface_phases})"),
            ));
        }
        let (snapshot_cycles, src) = outu(&|o| o.snapshot_cycles)
            .ok_or_else(|| err("scene", "output.snapshot_cycles", "is missing"))?;
        // The default scene's two snapshot cycles shrink to fit a shorter run.
        let snapshot_cycles = if src == DEFAULT_SOURCE {
            snapshot_cycles.min(cycles_total)
        } else {
            in_range(src, "output.snapshot_cycles", snapshot_cycles, 0, cycles_total)?
        };
        let (snapshots_per_cycle, src) = outu(&|o| o.snapshots_per_cycle)
            .ok_or_else(|| err("scene", "output.snapshots_per_cycle", "is missing"))?;
        let snapshots_per_cycle = in_range(src, "output.snapshots_per_cycle", snapshots_per_cycle, 1, 64)?;
        // So do its 4 snapshots per cycle.
        let snapshots_per_cycle = if src == DEFAULT_SOURCE {
            largest_divisor(steps_per_cycle, snapshots_per_cycle)
        } else {
            snapshots_per_cycle
        };
        if steps_per_cycle % snapshots_per_cycle != 0 {
            return Err(err(
                src,
                "output.snapshots_per_cycle",
                format!("must divide steps_per_cycle = {steps_per_cycle} (got {snapshots_per_cycle})"),
            ));
        }
        let (dump_every, src) =
            outu(&|o| o.dump_every).ok_or_else(|| err("scene", "output.dump_every", "is missing"))?;
        let dump_every = in_range(src, "output.dump_every", dump_every, 0, MAX_STEPS)?;
        let (out_frame, _) = pick(layers, |r| r.output.as_ref().and_then(|o| o.frame))
            .ok_or_else(|| err("scene", "output.frame", "is missing"))?;

        let scene = Scene {
            name,
            model,
            n,
            width,
            g_s,
            drive,
            gamma_n,
            gamma_s,
            limit_damping,
            k,
            steps_per_cycle,
            steps,
            seed,
            frame,
            initial,
            output: Output {
                transient_cycles,
                density_bin,
                phase_bins,
                density_every,
                surface_bin,
                surface_phases,
                snapshot_cycles,
                snapshots_per_cycle,
                dump_every,
                frame: out_frame,
            },
        };
        Ok(scene)
    }

    /// A, in d, whichever way the drive was given.
    pub fn amplitude(&self) -> f64 {
        match self.drive {
            Drive::Amplitude(a) => a,
            Drive::Accel(g) => g * self.g_s / (OMEGA * OMEGA),
        }
    }
    pub fn dt(&self) -> f64 {
        1.0 / self.steps_per_cycle as f64
    }
    /// Whole cycles in the run.
    pub fn cycles(&self) -> u64 {
        self.steps / self.steps_per_cycle
    }
    pub fn container(&self) -> Container {
        Container { width: self.width, amplitude: self.amplitude(), g_s: self.g_s }
    }
    pub fn dissipation(&self) -> Dissipation {
        Dissipation { gamma_n: self.gamma_n, gamma_s: self.gamma_s, limit_damping: self.limit_damping }
    }
    pub fn law(&self) -> Model {
        Model::new(self.model, self.k)
    }
    /// Where and when h(x) is sampled.
    pub fn surface_sampling(&self) -> Sampling {
        let spc = self.steps_per_cycle;
        Sampling {
            width: self.width,
            bin: self.output.surface_bin,
            steps_per_cycle: spc,
            after: self.output.transient_cycles * spc,
            phases: self.output.surface_phases,
        }
    }
    /// The bottom's height at time t in the frame of integration.
    pub fn bottom_at(&self, t: f64) -> f64 {
        self.container().walls_at(self.frame, t).bottom
    }
    /// What the simulation of this scene steps with.
    pub fn setup(&self) -> Setup {
        Setup {
            law: self.law(),
            dissipation: self.dissipation(),
            container: self.container(),
            frame: self.frame,
            dt: self.dt(),
        }
    }

    /// SHA-256 of [`Scene::to_toml`] in hex: what a results row records of the
    /// scene it came from, so a sweep folder can be checked without its runs.
    pub fn digest(&self) -> String {
        use sha2::{Digest, Sha256};
        Sha256::digest(self.to_toml().as_bytes()).iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The resolved scene as TOML that reads back to the same scene.
    pub fn to_toml(&self) -> String {
        let (amplitude, accel) = match self.drive {
            Drive::Amplitude(a) => (Some(a), None),
            Drive::Accel(g) => (None, Some(g)),
        };
        let steps_whole = self.steps.is_multiple_of(self.steps_per_cycle);
        let raw = RawScene {
            name: Some(self.name.clone()),
            model: Some(self.model),
            n: Some(self.n as u64),
            width: Some(self.width),
            g_s: Some(self.g_s),
            amplitude,
            accel,
            gamma_n: Some(self.gamma_n),
            gamma_s: Some(self.gamma_s),
            // Written only when set, so the TOML (and digest) of every scene from
            // before the key is unchanged.
            limit_damping: (self.limit_damping != LimitDamping::Off).then_some(self.limit_damping),
            k: Some(self.k),
            steps_per_cycle: Some(self.steps_per_cycle),
            cycles: steps_whole.then_some(self.cycles()),
            steps: (!steps_whole).then_some(self.steps),
            seed: Some(self.seed),
            frame: Some(self.frame),
            initial: Some(match &self.initial {
                Initial::Lattice => RawInitial { lattice: Some(true), lammps_data: None },
                Initial::LammpsData(p) => RawInitial { lattice: None, lammps_data: Some(p.clone()) },
            }),
            output: Some(RawOutput {
                transient_cycles: Some(self.output.transient_cycles),
                density_bin: Some(self.output.density_bin),
                phase_bins: Some(self.output.phase_bins),
                density_every: Some(self.output.density_every),
                surface_bin: Some(self.output.surface_bin),
                surface_phases: Some(self.output.surface_phases),
                snapshot_cycles: Some(self.output.snapshot_cycles),
                snapshots_per_cycle: Some(self.output.snapshots_per_cycle),
                dump_every: Some(self.output.dump_every),
                frame: Some(self.output.frame),
            }),
        };
        let accel_note = format!(
            "# resolved scene; A = {} d, Gamma = A (2 pi)^2 / g_s = {}, g_s = {} (2 pi)^2, dt = 1/{} cycle\n",
            self.amplitude(),
            if self.g_s > 0.0 {
                self.container().accel().to_string()
            } else {
                "undefined (no gravity)".into()
            },
            self.g_s / (OMEGA * OMEGA),
            self.steps_per_cycle
        );
        accel_note + &toml::to_string(&raw).expect("a scene serialises")
    }

    /// Interaction range of the scene's law: where contacts and walls begin.
    pub fn range(&self) -> f64 {
        self.law().range()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(text: &str) -> Result<Scene, SceneError> {
        Scene::resolve(&[Layer::default_scene(), Layer::parse("test.toml", Path::new("."), text)?])
    }

    #[test]
    fn default_scene_is_the_papers_fig1_bed() {
        let s = Scene::default_scene();
        assert_eq!((s.model, s.n, s.width), (ModelKind::Wca, 1470, 150.0));
        assert_eq!(s.g_s, std::f64::consts::TAU * std::f64::consts::TAU);
        assert_eq!((s.amplitude(), s.gamma_n, s.gamma_s), (1.2, 2.0, 2.0));
        assert_eq!((s.steps_per_cycle, s.steps), (2500, 125_000));
        assert_eq!(s.output.transient_cycles, 25);
        assert_eq!(s.initial, Initial::Lattice);
    }

    #[test]
    fn resolved_scene_reads_back_identically() {
        for text in ["accel = 2.5\ncycles = 7", "steps = 1234\nmodel = \"hooke\"\nframe = \"container\"", ""]
        {
            let s = with(text).unwrap();
            let again = with(&s.to_toml()).unwrap();
            assert_eq!(s, again);
        }
    }

    #[test]
    fn accel_gives_the_amplitude() {
        let s = with("accel = 2.0\ng_s = 19.739208802178716").unwrap();
        assert!((s.amplitude() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn overrides_win_and_replace_the_drive() {
        let layers = [
            Layer::default_scene(),
            Layer::from_overrides(&["cycles=3".into(), "accel=2".into(), "output.phase_bins=4".into()])
                .unwrap(),
        ];
        let s = Scene::resolve(&layers).unwrap();
        assert_eq!((s.steps, s.output.phase_bins, s.drive), (7500, 4, Drive::Accel(2.0)));
        let e = Layer::from_overrides(&["cycle=3".into()]).unwrap_err();
        assert_eq!((e.source_name.as_str(), e.key.as_str()), ("--set cycle=3", "cycle"));
        assert!(e.message.contains("unknown field"), "{e}");
    }

    #[test]
    fn bad_values_name_the_key() {
        let cases = [
            ("n = 0", "n", "between 1"),
            ("n = 20000000000", "n", "between 1"),
            ("gamma_n = -1.0", "gamma_n", ">= 0"),
            ("width = nan", "width", "finite"),
            ("width = 1.5", "width", "too narrow"),
            ("amplitude = 1.0\naccel = 2.0", "amplitude", "both"),
            ("steps_per_cycle = 2", "steps_per_cycle", "between"),
            ("[initial]\nlammps_data = \"/no/such/file.data\"", "initial.lammps_data", "no such file"),
            ("[output]\nsnapshots_per_cycle = 3", "output.snapshots_per_cycle", "divide"),
        ];
        for (text, key, says) in cases {
            let e = with(text).unwrap_err();
            assert_eq!(e.key, key, "{text}: {e}");
            assert_eq!(e.source_name, "test.toml", "{text}: {e}");
            assert!(e.message.contains(says), "{text}: {e}");
        }
        let e = with("colour = 3").unwrap_err();
        assert_eq!(e.key, "colour");
        assert!(e.to_string().contains("line 1"), "{e}");
        let e = with("n = \"many\"").unwrap_err();
        assert!(e.to_string().contains("invalid type"), "{e}");
    }
}
