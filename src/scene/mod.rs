//! The scene: everything a run depends on, read from a flat TOML file. It is the
//! one source of truth from which the native run and every engine deck are made.
//!
//! A scene is resolved from layers, later ones winning key by key: the embedded
//! default scene (`scenes/fig1.toml`), the scene file, then `--set KEY=VALUE`
//! overrides. Every error names the layer (file or `--set`) and the key.

pub mod budget;
pub mod initial;
mod layer;
mod resolve;

pub use resolve::plain_name;
pub mod stability;

pub(crate) use layer::insert_dotted;
pub use layer::{Layer, RawInitial, RawOutput, RawScene};

use crate::observe::surface::Sampling;
use crate::physics::container::{Container, Frame, OMEGA};
use crate::physics::dissipation::{Dissipation, LimitDamping};
use crate::physics::friction::Friction;
use crate::physics::law::{Model, ModelKind};
use crate::physics::setup::Setup;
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

impl Drive {
    /// A, in d, under gravity g_s: Gamma = A (2 pi)^2 / g_s.
    pub fn amplitude(self, g_s: f64) -> f64 {
        match self {
            Drive::Amplitude(a) => a,
            Drive::Accel(g) => g * g_s / (OMEGA * OMEGA),
        }
    }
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
    /// Coulomb friction with a tangential spring, and rotation (`friction`,
    /// `kt`, `inertia`); None: the paper's laws, which have neither.
    pub friction: Option<Friction>,
    pub steps_per_cycle: u64,
    /// Total steps of the run.
    pub steps: u64,
    pub seed: u64,
    pub frame: Frame,
    pub initial: Initial,
    pub output: Output,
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

    /// A, in d, whichever way the drive was given.
    pub fn amplitude(&self) -> f64 {
        self.drive.amplitude(self.g_s)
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
            friction: self.friction,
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
            // Written only when set, as limit_damping.
            friction: self.friction.map(|f| f.mu),
            kt: self.friction.map(|f| f.kt),
            inertia: self.friction.map(|f| f.inertia),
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
