//! The reference engines: finding them, writing their decks from a scene,
//! running them and reading what they wrote.
//!
//! A deck is the template `lammps_inputs/<engine>/bed.in` with the law's fragment
//! and the frame's drive pasted in and every `{{value}}` taken from the scene, so
//! it reads as ordinary LAMMPS input that runs by hand (`lmp -in in.bed`).

use crate::contact::{AtomStyle, EngineLaw, engine_number};
use crate::container::Frame;
use crate::integrator::{LabState, SKIN};
use crate::io::{dump, lammps_data};
use crate::scene::Scene;
use anyhow::{Context, bail};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The deck templates, embedded so that the binary writes decks anywhere.
const TEMPLATES: &[(&str, &str)] = &[
    ("lammps/bed.in", include_str!("../lammps_inputs/lammps/bed.in")),
    ("lammps/drive_lab.in", include_str!("../lammps_inputs/lammps/drive_lab.in")),
    ("lammps/drive_container.in", include_str!("../lammps_inputs/lammps/drive_container.in")),
    ("lammps/law_wca.in", include_str!("../lammps_inputs/lammps/law_wca.in")),
    ("lammps/law_granular.in", include_str!("../lammps_inputs/lammps/law_granular.in")),
    ("liggghts/bed.in", include_str!("../lammps_inputs/liggghts/bed.in")),
];

fn template(name: &str) -> &'static str {
    TEMPLATES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t).expect("every fragment a law names is embedded")
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Engine {
    Lammps,
    Liggghts,
}

impl Engine {
    pub fn name(self) -> &'static str {
        match self {
            Engine::Lammps => "LAMMPS",
            Engine::Liggghts => "LIGGGHTS",
        }
    }

    fn env_var(self) -> &'static str {
        match self {
            Engine::Lammps => "VIBROBED_LMP",
            Engine::Liggghts => "VIBROBED_LIGGGHTS",
        }
    }

    /// The engine's binary: `VIBROBED_LMP` / `VIBROBED_LIGGGHTS`, else the
    /// project's venv (LAMMPS) or the PATH (LIGGGHTS).
    pub fn binary(self) -> anyhow::Result<PathBuf> {
        if let Some(p) = std::env::var_os(self.env_var()) {
            let p = PathBuf::from(p);
            return if p.is_file() { Ok(p) } else { bail!("{} = {} is not a file", self.env_var(), p.display()) };
        }
        let candidates: Vec<PathBuf> = match self {
            Engine::Lammps => vec![Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/lmp"), PathBuf::from(".venv/bin/lmp")],
            Engine::Liggghts => std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default()).map(|d| d.join("liggghts")).collect(),
        };
        candidates.into_iter().find(|p| p.is_file()).ok_or_else(|| {
            let what = match self {
                Engine::Lammps => "LAMMPS 22 Jul 2025 (lmp from the pip package lammps[mpi]==2025.7.22.4.0 in .venv/)",
                Engine::Liggghts => "LIGGGHTS 3.8.0 (the Debian package liggghts, on the PATH)",
            };
            anyhow::anyhow!("{what} was not found: run scripts/install-engines.sh, or set {} to the binary", self.env_var())
        })
    }

    /// The version line the engine prints.
    pub fn version(self) -> anyhow::Result<String> {
        let out = Command::new(self.binary()?).arg("-h").output()?;
        let text = String::from_utf8_lossy(&out.stdout);
        let line = text.lines().find(|l| l.contains("Large-scale") || l.contains("LIGGGHTS (Version")).unwrap_or("unknown version");
        Ok(line.trim().to_string())
    }

    /// How this engine runs the scene's law.
    pub fn law(self, scene: &Scene) -> Result<EngineLaw, String> {
        match self {
            Engine::Lammps => scene.law().lammps(&scene.dissipation()),
            Engine::Liggghts => scene.law().liggghts(&scene.dissipation()),
        }
    }
}

/// What a deck runs and writes, beyond the scene itself.
#[derive(Clone, Debug)]
pub struct DeckSettings {
    pub steps: u64,
    /// Neighbour skin (changes only the order of the force sums).
    pub skin: f64,
    pub dump_every: u64,
    pub thermo_every: u64,
    /// LAMMPS's spatial sort of its atoms (its default). Off, LAMMPS sums its
    /// forces in the data file's order, as the native code does (LAMMPS only).
    pub sort_atoms: bool,
}

impl DeckSettings {
    pub fn for_scene(scene: &Scene) -> DeckSettings {
        let dump_every = if scene.output.dump_every > 0 { scene.output.dump_every } else { scene.steps_per_cycle };
        DeckSettings { steps: scene.steps, skin: SKIN, dump_every, thermo_every: 25.min(scene.steps_per_cycle), sort_atoms: true }
    }
}

/// Fill `{{key}}` placeholders; every placeholder must be known.
pub fn render(text: &str, values: &[(&str, String)]) -> Result<String, String> {
    let mut out = String::with_capacity(text.len() + 256);
    let mut rest = text;
    while let Some(at) = rest.find("{{") {
        out.push_str(&rest[..at]);
        let end = rest[at..].find("}}").ok_or("unclosed {{ in a template")? + at;
        let key = &rest[at + 2..end];
        let v = values.iter().find(|(k, _)| *k == key).ok_or_else(|| format!("the template needs {{{{{key}}}}}, which nothing provides"))?;
        out.push_str(&v.1);
        rest = &rest[end + 2..];
    }
    out.push_str(rest);
    Ok(out)
}

/// The initial state in the frame of integration, as the native run sees it.
pub fn state_in_frame(scene: &Scene, lab: &LabState) -> LabState {
    let (dy, dvy) = scene.container().to_lab(scene.frame, 0.0);
    LabState {
        id: lab.id.clone(),
        x: lab.x.iter().map(|p| p - crate::Vec2::new(0.0, dy)).collect(),
        v: lab.v.iter().map(|v| v - crate::Vec2::new(0.0, dvy)).collect(),
    }
}

/// Write `in.bed` and `bed.data` for the engine into `dir`; returns the deck's path.
pub fn write_deck(engine: Engine, scene: &Scene, lab: &LabState, settings: &DeckSettings, dir: &Path) -> anyhow::Result<PathBuf> {
    let law = engine.law(scene).map_err(anyhow::Error::msg)?;
    if !law.moving_walls && scene.frame == Frame::Lab {
        bail!(
            "{} cannot move its {} walls as A sin(2 pi t): run this scene with frame = \"container\" (--set frame=container)",
            engine.name(),
            scene.model.name()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let n = engine_number;
    let state = state_in_frame(scene, lab);
    let (lo, hi) = state.x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
    let y_box = ((lo - scene.amplitude() - 2.0).min(-scene.amplitude() - 2.0), hi + 2.0);
    let data = lammps_data::render_style(
        &state,
        (0.0, scene.width),
        y_box,
        &format!("vibrobed scene {} ({} frame)", scene.name, frame_name(scene.frame)),
        law.atom_style,
    );
    crate::io::write_atomic(&dir.join("bed.data"), data.as_bytes())?;

    let mut values: Vec<(&str, String)> = vec![
        ("name", scene.name.clone()),
        ("model", scene.model.name().to_string()),
        ("frame", frame_name(scene.frame).to_string()),
        ("atom_style", if law.atom_style == AtomStyle::Sphere { "sphere".into() } else { "atomic".into() }),
        ("data_file", "bed.data".into()),
        ("mass", if law.atom_style == AtomStyle::Sphere { "set             type 1 mass 1.0".into() } else { "mass            1 1.0".into() }),
        ("dt", n(scene.dt())),
        ("skin", n(settings.skin)),
        ("atom_sort", if settings.sort_atoms { "# atoms sorted in space (LAMMPS's default)".into() } else { "atom_modify     sort 0 0.0".into() }),
        ("amplitude", n(scene.amplitude())),
        ("g_s", n(scene.g_s)),
        ("width", n(scene.width)),
        ("inner_right", n(scene.width - 0.5)),
        ("steps", settings.steps.to_string()),
        ("dump_every", settings.dump_every.to_string()),
        ("thermo_every", settings.thermo_every.to_string()),
    ];
    values.extend(law.values.iter().cloned());
    let deck = match engine {
        Engine::Lammps => {
            let drive = match scene.frame {
                Frame::Lab => template("lammps/drive_lab.in"),
                Frame::Container => template("lammps/drive_container.in"),
            };
            values.push(("drive", render(drive, &values).map_err(anyhow::Error::msg)?));
            values.push(("law", render(template(law.fragment), &values).map_err(anyhow::Error::msg)?));
            render(template("lammps/bed.in"), &values)
        }
        Engine::Liggghts => render(template(law.fragment), &values),
    }
    .map_err(anyhow::Error::msg)?;
    let path = dir.join("in.bed");
    crate::io::write_atomic(&path, deck.as_bytes())?;
    Ok(path)
}

fn frame_name(f: Frame) -> &'static str {
    match f {
        Frame::Lab => "lab",
        Frame::Container => "container",
    }
}

/// Run the deck in its folder; on failure, the engine's ERROR line.
pub fn run_deck(engine: Engine, deck: &Path) -> anyhow::Result<()> {
    run_deck_with(engine, deck, &Launch::default())
}

/// How to start an engine beyond `-in deck`: extra arguments (e.g. `-sf omp -pk omp 2`),
/// OpenMP threads, and MPI ranks (through the venv's mpirun).
#[derive(Clone, Debug)]
pub struct Launch {
    pub args: Vec<String>,
    pub omp_threads: usize,
    pub mpi_ranks: usize,
}

impl Default for Launch {
    fn default() -> Launch {
        Launch { args: Vec::new(), omp_threads: 1, mpi_ranks: 1 }
    }
}

pub fn run_deck_with(engine: Engine, deck: &Path, launch: &Launch) -> anyhow::Result<()> {
    let dir = deck.parent().unwrap_or(Path::new("."));
    let bin = engine.binary()?;
    let mut cmd = if launch.mpi_ranks > 1 {
        let mpirun = bin.with_file_name("mpirun");
        let mut c = Command::new(&mpirun);
        c.args(["-np", &launch.mpi_ranks.to_string()]).arg(&bin);
        c
    } else {
        Command::new(&bin)
    };
    cmd.args(["-in", deck.file_name().unwrap().to_str().unwrap(), "-log", "log.txt", "-screen", "none"])
        .args(&launch.args)
        .current_dir(dir)
        .env("OMP_NUM_THREADS", launch.omp_threads.to_string());
    let out = cmd.output().with_context(|| format!("cannot start {}", engine.name()))?;
    if !out.status.success() {
        let log = std::fs::read_to_string(dir.join("log.txt")).unwrap_or_default();
        let err =
            log.lines().chain(String::from_utf8_lossy(&out.stderr).lines()).find(|l| l.contains("ERROR")).unwrap_or("no ERROR line").to_string();
        bail!("{} rejected {}: {err}", engine.name(), deck.display());
    }
    Ok(())
}

/// The engine's own timing of its run loop: "Loop time of T on P procs for S steps".
pub fn loop_time(log: &str) -> Option<f64> {
    log.lines().find_map(|l| l.strip_prefix("Loop time of ")?.split_whitespace().next()?.parse().ok())
}

/// Rows of a thermo block in an engine log: step, t, vcm_x, vcm_y (and the rest).
#[derive(Debug, Clone, PartialEq)]
pub struct ThermoLog {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl ThermoLog {
    /// A column by name; `v_x` also finds `x` (LIGGGHTS drops the prefix of variables).
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let bare = name.strip_prefix("v_").unwrap_or(name);
        let c = self.columns.iter().position(|h| h == name || h == bare)?;
        Some(self.rows.iter().map(|r| r[c]).collect())
    }
}

/// Parse the thermo block of a LAMMPS or LIGGGHTS log (the one after `run`).
pub fn parse_log(text: &str) -> anyhow::Result<ThermoLog> {
    let mut lines = text.lines();
    let header = lines.by_ref().find(|l| l.trim_start().starts_with("Step ")).context("no thermo header (a line starting with `Step`) in the log")?;
    let columns: Vec<String> = header.split_whitespace().map(str::to_string).collect();
    let mut rows = Vec::new();
    for l in lines {
        let w: Vec<&str> = l.split_whitespace().collect();
        if w.len() != columns.len() {
            break;
        }
        match w.iter().map(|x| x.parse::<f64>()).collect::<Result<Vec<f64>, _>>() {
            Ok(r) => rows.push(r),
            Err(_) => break,
        }
    }
    if rows.is_empty() {
        bail!("the thermo block after `{}` has no rows", header.trim());
    }
    Ok(ThermoLog { columns, rows })
}

/// What an engine run left: its dumped frames and its thermo log.
pub struct EngineRun {
    pub frames: Vec<dump::Frame>,
    pub thermo: ThermoLog,
}

pub fn read_run(dir: &Path) -> anyhow::Result<EngineRun> {
    let frames = dump::read(&dir.join("traj.dump"))?;
    let log = std::fs::read_to_string(dir.join("log.txt")).with_context(|| format!("no log in {}", dir.display()))?;
    Ok(EngineRun { frames, thermo: parse_log(&log)? })
}

/// Write, run and read back a deck in `dir`.
pub fn run_engine(engine: Engine, scene: &Scene, lab: &LabState, settings: &DeckSettings, dir: &Path) -> anyhow::Result<EngineRun> {
    let deck = write_deck(engine, scene, lab, settings, dir)?;
    run_deck(engine, &deck)?;
    read_run(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn render_fills_every_placeholder_or_says_which_is_missing() {
        assert_eq!(render("a {{x}} b {{y}}", &[("x", "1".into()), ("y", "2".into())]).unwrap(), "a 1 b 2");
        assert!(render("a {{z}}", &[("x", "1".into())]).unwrap_err().contains("{{z}}"));
    }

    #[test]
    fn every_fragment_a_law_names_is_embedded() {
        use crate::contact::{Dissipation, Hertz, Hooke, Model, Wca};
        let d = Dissipation { gamma_n: 2.0, gamma_s: 2.0 };
        for m in [Model::Wca(Wca), Model::Hertz(Hertz { k: 1.0 }), Model::Hooke(Hooke { k: 1.0 })] {
            template(m.lammps(&d).unwrap().fragment);
        }
        template(Model::Hooke(Hooke { k: 1.0 }).liggghts(&d).unwrap().fragment);
        assert!(Model::Wca(Wca).liggghts(&d).is_err());
    }

    #[test]
    fn parses_a_thermo_block() {
        let log = "LAMMPS\nStep v_t v_vcmx v_vcmy KinEng PotEng \n0 0 1.5 -2 3 4\n25 0.01 1.25 -2.5 3 4\nLoop time of 0.1\n";
        let t = parse_log(log).unwrap();
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.column("v_vcmy").unwrap(), vec![-2.0, -2.5]);
    }
}
