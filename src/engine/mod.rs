//! The reference engines: finding them, writing their decks from a scene
//! (`deck`), running them and reading what they wrote (`log`, and the dumps).

pub mod deck;
pub mod log;

use self::log::{ThermoLog, parse_log};
use crate::io::dump;
use crate::io::interrupt;
use crate::physics::container::Frame;
use crate::physics::law::EngineLaw;
use crate::physics::setup::Setup;
use crate::physics::state::{Snapshot, State};
use crate::scene::Scene;
use anyhow::{Context, bail};
use deck::{DeckSettings, write_deck};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    Lammps,
    Liggghts,
    Yade,
}

impl Engine {
    pub const ALL: [Engine; 3] = [Engine::Lammps, Engine::Liggghts, Engine::Yade];

    /// Every file a deck of some engine writes into its folder.
    pub const DECK_FILES: [&str; 4] = ["in.bed", "bed.data", "bed.py", "bed.csv"];

    /// Its name in commands, files and folders (and in serde).
    pub fn slug(self) -> &'static str {
        match self {
            Engine::Lammps => "lammps",
            Engine::Liggghts => "liggghts",
            Engine::Yade => "yade",
        }
    }

    /// The engine whose slug this is.
    pub fn from_slug(slug: &str) -> Option<Engine> {
        Engine::ALL.into_iter().find(|e| e.slug() == slug)
    }

    /// The deck's input: Yade's Python script, or LAMMPS's and LIGGGHTS's input file.
    pub fn deck_file(self) -> &'static str {
        if self == Engine::Yade { "bed.py" } else { "in.bed" }
    }

    /// The initial state beside it: a CSV of bodies for Yade, a LAMMPS data file otherwise.
    pub fn data_file(self) -> &'static str {
        if self == Engine::Yade { "bed.csv" } else { "bed.data" }
    }

    /// The command that runs a deck from inside its folder.
    pub fn run_hint(self) -> anyhow::Result<String> {
        Ok(match self {
            Engine::Lammps => "lmp -in in.bed".to_string(),
            Engine::Liggghts => "liggghts -in in.bed".to_string(),
            Engine::Yade => format!("{} bed.py", yade_python()?.0),
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Engine::Lammps => "LAMMPS",
            Engine::Liggghts => "LIGGGHTS",
            Engine::Yade => "Yade",
        }
    }

    fn env_var(self) -> &'static str {
        match self {
            Engine::Lammps => "VIBROBED_LMP",
            Engine::Liggghts => "VIBROBED_LIGGGHTS",
            Engine::Yade => "VIBROBED_YADE",
        }
    }

    /// The engine's binary: `VIBROBED_LMP` / `VIBROBED_LIGGGHTS` / `VIBROBED_YADE`,
    /// else the project's venv (LAMMPS) or the PATH (LIGGGHTS, Yade's launcher).
    pub fn binary(self) -> anyhow::Result<PathBuf> {
        if let Some(p) = std::env::var_os(self.env_var()) {
            let p = PathBuf::from(p);
            return if p.is_file() {
                Ok(p)
            } else {
                bail!("{} = {} is not a file", self.env_var(), p.display())
            };
        }
        let candidates: Vec<PathBuf> = match self {
            Engine::Lammps => vec![
                Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/lmp"),
                PathBuf::from(".venv/bin/lmp"),
            ],
            Engine::Liggghts | Engine::Yade => {
                let name = if self == Engine::Yade { "yade" } else { "liggghts" };
                std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default())
                    .map(|d| d.join(name))
                    .collect()
            }
        };
        candidates.into_iter().find(|p| p.is_file()).ok_or_else(|| {
            let what = match self {
                Engine::Lammps => {
                    "LAMMPS 22 Jul 2025 (lmp from the pip package lammps[mpi]==2025.7.22.4.0 in .venv/)"
                }
                Engine::Liggghts => "LIGGGHTS 3.8.0 (the Debian package liggghts, on the PATH)",
                Engine::Yade => "Yade 2023.02a (the Debian package yade, its launcher `yade` on the PATH)",
            };
            anyhow::anyhow!(
                "{what} was not found: run scripts/install-engines.sh, or set {} to the binary",
                self.env_var()
            )
        })
    }

    /// The version line the engine prints.
    pub fn version(self) -> anyhow::Result<String> {
        if self == Engine::Yade {
            let text = yade_launcher()?;
            let (_, py) = parse_yade_launcher(&text)?;
            return Ok(format!("Yade {} (its Python module {py})", yade_version(&text).unwrap_or("unknown")));
        }
        self.version_in(tempfile::tempdir()?.path())
    }

    /// The version line of LAMMPS or LIGGGHTS, asked in `dir`. With `-log none`:
    /// LIGGGHTS 3.8.0 writes `log.liggghts` into its folder even for `-h`, which
    /// would replace a user's own log where vibrobed was started.
    fn version_in(self, dir: &Path) -> anyhow::Result<String> {
        let out = Command::new(self.binary()?).args(["-log", "none", "-h"]).current_dir(dir).output()?;
        let text = String::from_utf8_lossy(&out.stdout);
        let line = text
            .lines()
            .find(|l| l.contains("Large-scale") || l.contains("LIGGGHTS (Version"))
            .unwrap_or("unknown version");
        Ok(line.trim().to_string())
    }

    /// How this engine runs the setup's law.
    pub fn law(self, setup: &Setup) -> Result<EngineLaw, String> {
        match (self, &setup.friction) {
            (Engine::Lammps, None) => setup.law.lammps(&setup.dissipation),
            (Engine::Lammps, Some(f)) => {
                setup.law.lammps(&setup.dissipation).map(|l| l.with_lammps_friction(f))
            }
            (Engine::Liggghts, None) => setup.law.liggghts(&setup.dissipation),
            (Engine::Yade, None) => setup.law.yade(&setup.dissipation),
            (_, Some(_)) => Err(format!(
                "{}'s frictional deck is not built yet: only LAMMPS runs a scene with friction",
                self.name()
            )),
        }
    }

    /// How the deck is run: Yade's own Python on `bed.py`, or the engine's binary
    /// with `-in` (under the venv's mpirun for more than one rank).
    fn command(self, deck: &Path, mpi_ranks: usize) -> anyhow::Result<Command> {
        let name = deck.file_name().and_then(|n| n.to_str()).context("a deck file name")?.to_string();
        if self == Engine::Yade {
            if mpi_ranks > 1 {
                bail!("Yade decks run in one process (MPI ranks were asked for)");
            }
            let mut c = launcher(yade_python()?.0);
            c.arg(name);
            return Ok(c);
        }
        let bin = self.binary()?;
        let mut c = if mpi_ranks > 1 {
            let mut c = launcher(bin.with_file_name("mpirun"));
            c.args(["-np", &mpi_ranks.to_string()]).arg(&bin);
            c
        } else {
            launcher(bin)
        };
        c.args(["-in", &name, "-log", "log.txt", "-screen", "none"]);
        Ok(c)
    }

    /// The engine's law for `scene`, or why the engine cannot run the scene
    /// exactly (its law, or walls it cannot move in the lab frame).
    pub fn can_run(self, scene: &Scene) -> Result<EngineLaw, String> {
        let law = self.law(&scene.setup())?;
        if !law.moving_walls && scene.frame == Frame::Lab {
            return Err(format!(
                "{} cannot move its {} walls as A sin(2 pi t): run this scene with frame = \"container\" \
                 (--set frame=container)",
                self.name(),
                scene.model.name()
            ));
        }
        Ok(law)
    }
}

/// The text of Yade's launcher (a Python script).
fn yade_launcher() -> anyhow::Result<String> {
    let path = Engine::Yade.binary()?;
    std::fs::read_to_string(&path).with_context(|| format!("cannot read Yade's launcher {}", path.display()))
}

/// Yade's Python interpreter and the folder of its `yade` module, read off its
/// launcher.
pub fn yade_python() -> anyhow::Result<(String, String)> {
    parse_yade_launcher(&yade_launcher()?)
}

/// The launcher's interpreter (first line) and the folder of its `yade` module
/// (its `sys.path.insert(1, ...)`).
fn parse_yade_launcher(launcher: &str) -> anyhow::Result<(String, String)> {
    let python = launcher.lines().next().and_then(|l| l.strip_prefix("#!")).map(str::trim);
    let module = launcher.lines().find_map(|l| {
        let rest = l.trim().strip_prefix("sys.path.insert(1,")?;
        Some(rest.trim().trim_end_matches(')').trim().trim_matches(|c| c == '\'' || c == '"').to_string())
    });
    match (python, module) {
        (Some(p), Some(m)) => Ok((p.to_string(), m)),
        _ => bail!("Yade's launcher names no Python (#! line) or no module folder (sys.path.insert(1, ...))"),
    }
}

/// The version Yade's launcher states (`...,version,...='...','2023.02a',...`).
fn yade_version(launcher: &str) -> Option<&str> {
    let line = launcher.lines().find(|l| l.starts_with("features,version,"))?;
    line.split('\'').find(|p| p.starts_with(|c: char| c.is_ascii_digit()))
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
    let mut cmd = engine.command(deck, launch.mpi_ranks)?;
    // A short private TMPDIR per launch: Open MPI (LIGGGHTS's) keeps its session
    // directory there, and singletons started at the same moment can otherwise
    // collide on one ("ORTE_ERROR_LOG ... session_dir.c").
    let tmp = tempfile::Builder::new().prefix("vb").tempdir_in(std::env::temp_dir())?;
    cmd.args(&launch.args)
        .current_dir(dir)
        .env("OMP_NUM_THREADS", launch.omp_threads.to_string())
        .env("TMPDIR", tmp.path());
    let stderr_path = dir.join("stderr.txt");
    let stderr = std::fs::File::create(&stderr_path)
        .with_context(|| format!("cannot create {}", stderr_path.display()))?;
    cmd.stdout(std::process::Stdio::null()).stderr(stderr);
    let mut child = cmd.spawn().with_context(|| format!("cannot start {}", engine.name()))?;
    let status = wait_unless_interrupted(&mut child, engine)?;
    drop(tmp);
    if !status.success() {
        let log = std::fs::read_to_string(dir.join("log.txt")).unwrap_or_default();
        let stderr = std::fs::read_to_string(&stderr_path).unwrap_or_default();
        // Else stderr's last word: a launcher that could not start the engine says why there.
        let err = log
            .lines()
            .chain(stderr.lines())
            .find(|l| l.contains("ERROR"))
            .or_else(|| stderr.lines().rev().find(|l| !l.trim().is_empty()))
            .unwrap_or("no ERROR line")
            .to_string();
        bail!("{} rejected {}: {err}", engine.name(), deck.display());
    }
    Ok(())
}

/// An engine run stopped by an interrupt (Ctrl-C, SIGTERM): nothing to record.
#[derive(Debug, thiserror::Error)]
#[error("{engine} stopped: interrupted")]
pub struct EngineStopped {
    pub engine: &'static str,
}

/// How long a stopped engine gets to end on SIGTERM before it is killed.
const STOP_GRACE: Duration = Duration::from_secs(10);

/// Wait for the engine; on an interrupt stop it and every process it started
/// (SIGTERM to its process group, then SIGKILL) and say so. The group matters:
/// the venv's `lmp` is a Python script that runs the real binary as its child,
/// which a signal to the script alone would leave running.
fn wait_unless_interrupted(child: &mut Child, engine: Engine) -> anyhow::Result<ExitStatus> {
    loop {
        if let Some(status) = child.try_wait()? {
            return Ok(status);
        }
        if interrupt::requested() {
            terminate(child);
            let asked = Instant::now();
            while child.try_wait()?.is_none() {
                if asked.elapsed() > STOP_GRACE {
                    kill_group(child);
                    child.wait()?;
                    break;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            return Err(EngineStopped { engine: engine.name() }.into());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[cfg(unix)]
fn terminate(child: &Child) {
    signal_group(child, libc::SIGTERM);
}
#[cfg(unix)]
fn kill_group(child: &mut Child) {
    signal_group(child, libc::SIGKILL);
}
/// Signal the child's process group (the child leads it, see `launcher`).
#[cfg(unix)]
fn signal_group(child: &Child, signal: libc::c_int) {
    // SAFETY: kill(2) on the group of a child not yet reaped (so its pid, which
    // names the group, is not reused).
    unsafe {
        libc::kill(-(child.id() as libc::pid_t), signal);
    }
}
#[cfg(not(unix))]
fn terminate(child: &mut Child) {
    let _ = child.kill();
}
#[cfg(not(unix))]
fn kill_group(child: &mut Child) {
    let _ = child.kill();
}

/// Run by [`launcher`]'s shell: the engine as its child, and a SIGTERM to the
/// shell alone (all that dying parent's signal reaches) sent on to the whole
/// process group, the shell's own trap reset first so that it ends too.
#[cfg(target_os = "linux")]
const PASS_ON_TERM: &str = "trap 'trap - TERM; kill 0' TERM; \"$@\" & wait $!";

/// A command that runs `program` with the arguments given to it later, as the
/// leader of its own process group that stops with vibrobed (see
/// [`stop_with_parent`]). On Linux it runs under a shell that passes a SIGTERM on
/// to every process in that group: the venv's `lmp` is a Python script that runs
/// the real binary as its child and passes no signal on, so the signal a dying
/// vibrobed leaves would otherwise stop the script and leave LAMMPS running. The
/// group is the shell's own, so its `kill 0` reaches the engine and never vibrobed.
fn launcher(program: impl AsRef<std::ffi::OsStr>) -> Command {
    #[cfg(target_os = "linux")]
    let mut c = {
        let mut c = Command::new("/bin/sh");
        c.args(["-c", PASS_ON_TERM, "sh"]).arg(program);
        c
    };
    #[cfg(not(target_os = "linux"))]
    let mut c = Command::new(program);
    stop_with_parent(&mut c);
    c
}

/// The engine leads a process group of its own, so that a stop reaches what it
/// starts (Unix); and it gets SIGTERM when vibrobed dies, however it dies
/// (Linux), through the shell of [`launcher`], which passes it on to the group.
fn stop_with_parent(cmd: &mut Command) {
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        cmd.process_group(0);
    }
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::process::CommandExt;
        let parent = std::process::id() as libc::pid_t;
        // SAFETY: prctl and getppid are async-signal-safe, as pre_exec requires.
        unsafe {
            cmd.pre_exec(move || {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                // The parent may have died before the prctl.
                if libc::getppid() != parent {
                    libc::raise(libc::SIGTERM);
                }
                Ok(())
            });
        }
    }
}

/// The dump file an engine deck writes, in the deck's folder.
pub const TRAJECTORY: &str = "traj.dump";

/// What an engine run left: its dumped frames and its thermo log.
pub struct EngineRun {
    pub frames: Vec<Snapshot>,
    pub thermo: ThermoLog,
}

pub fn read_run(dir: &Path) -> anyhow::Result<EngineRun> {
    let frames = dump::read(&dir.join(TRAJECTORY))?;
    let log = std::fs::read_to_string(dir.join("log.txt"))
        .with_context(|| format!("no log in {}", dir.display()))?;
    Ok(EngineRun { frames, thermo: parse_log(&log)? })
}

/// Write, run and read back a deck in `dir`. A run in which a disc came closer to
/// a wall than the engine's wall acts as the paper's is refused ([`WallsLeftBehind`]).
pub fn run_engine(
    engine: Engine,
    scene: &Scene,
    lab: &State,
    settings: &DeckSettings,
    dir: &Path,
) -> anyhow::Result<EngineRun> {
    let deck = write_deck(engine, scene, lab, settings, dir)?;
    run_deck(engine, &deck)?;
    let run = read_run(dir)?;
    if let Some((id, step)) = first_not_finite(&run) {
        bail!(
            "{} wrote a position or velocity that is not a finite number (disc {id} at step {step}): \
             the run has failed",
            engine.name()
        );
    }
    let setup = scene.setup();
    if let Some(depth) = engine.law(&setup).map_err(anyhow::Error::msg)?.walls_hold_to
        && let Some(e) = walls_left_behind(engine, &setup, depth, &run)
    {
        return Err(e.into());
    }
    Ok(run)
}

/// The first disc (id, step) whose position or velocity in a frame is not a
/// finite number: the dump reader takes `nan` and `inf` as written, and no
/// check after this one may see them as small numbers.
pub fn first_not_finite(run: &EngineRun) -> Option<(u64, u64)> {
    let finite = |v: &crate::Vec2| v.x.is_finite() && v.y.is_finite();
    run.frames.iter().find_map(|f| {
        (0..f.id.len()).find(|&i| !finite(&f.x[i]) || !finite(&f.v[i])).map(|i| (f.id[i], f.step))
    })
}

/// An engine run in which a disc passed the depth where the engine's wall stops
/// being the paper's: what was computed there is not the scene.
#[derive(Debug, thiserror::Error)]
#[error(
    "{engine}: {who} was {distance:.4} d from {wall} at step {step}, where the engine's wall is no \
     longer the paper's (it flips its normal within {depth} d of the wall; the native wall is a half-space): \
     this engine run is not the scene"
)]
pub struct WallsLeftBehind {
    pub engine: &'static str,
    /// "disc ID", or "a disc" when only the thermo's smallest distance saw it.
    pub who: String,
    pub step: u64,
    pub distance: f64,
    pub wall: String,
    pub depth: f64,
}

/// The first time a disc came closer than `depth` to a wall: in a dumped frame
/// (frames in the setup's frame of integration), or at a thermo step, whose
/// `v_gapb`, `v_gapl`, `v_gapr` columns are the smallest centre-to-wall
/// distances (bottom, left, right; LIGGGHTS cuts names to 8 characters); what
/// happens between thermo steps is not seen.
pub fn walls_left_behind(
    engine: Engine,
    setup: &Setup,
    depth: f64,
    run: &EngineRun,
) -> Option<WallsLeftBehind> {
    let in_frames = run.frames.iter().find_map(|f| {
        let walls = setup.walls_at(f.step as f64 * setup.dt);
        f.id.iter().zip(&f.x).find_map(|(&id, &x)| {
            let (wall, distance) = walls.closest(x);
            // A distance that is not a number is `first_not_finite`'s to refuse.
            (distance < depth)
                .then(|| (format!("disc {id}"), f.step, distance, format!("the {}", wall.name())))
        })
    });
    let in_thermo = || {
        let steps = run.thermo.column("Step")?;
        [("b", "bottom"), ("l", "left"), ("r", "right")].into_iter().find_map(|(key, wall)| {
            let gaps = run.thermo.column(&format!("v_gap{key}"))?;
            let (step, gap) = steps.iter().zip(&gaps).find(|(_, g)| !(**g >= depth))?;
            Some(("a disc".to_string(), *step as u64, *gap, format!("the {wall} wall")))
        })
    };
    let (who, step, distance, wall) = in_frames.or_else(in_thermo)?;
    Some(WallsLeftBehind { engine: engine.name(), who, step, distance, wall, depth })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vec2;

    /// Asked in an empty folder, LAMMPS and LIGGGHTS say their version and leave
    /// the folder empty; without `-log none`, LIGGGHTS leaves `log.liggghts`.
    /// It runs the engines, so it is one of the `engines` feature's tests.
    #[cfg(feature = "engines")]
    #[test]
    fn asking_an_engine_its_version_writes_nothing() {
        for (engine, says) in [(Engine::Lammps, "Large-scale"), (Engine::Liggghts, "LIGGGHTS (Version")] {
            let dir = tempfile::tempdir().unwrap();
            let version = engine.version_in(dir.path()).unwrap();
            assert!(version.contains(says), "{}: {version}", engine.name());
            let left: Vec<_> =
                std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
            assert!(left.is_empty(), "{} left {left:?}", engine.name());
        }
    }

    /// What a dying vibrobed's SIGTERM reaches: the launcher alone. A stand-in for
    /// the venv's `lmp` (a shell that runs `sleep` as its child and passes no
    /// signal on) must end with its child. Run with `Command::new` for `launcher`,
    /// the `sleep` outlives its parent and this fails.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_sigterm_to_the_launcher_alone_stops_what_the_engine_started() {
        let dir = tempfile::tempdir().unwrap();
        let pid_file = dir.path().join("child.pid");
        let mut cmd = launcher("sh");
        cmd.args(["-c", "sleep 60 & echo $! > \"$0\"; wait", pid_file.to_str().unwrap()]);
        let mut launched = cmd.spawn().unwrap();
        let started = Instant::now();
        let grandchild = loop {
            if let Some(pid) =
                std::fs::read_to_string(&pid_file).ok().and_then(|t| t.trim().parse::<i32>().ok())
            {
                break pid;
            }
            assert!(started.elapsed() < Duration::from_secs(10), "the stand-in never started its child");
            std::thread::sleep(Duration::from_millis(10));
        };
        // SAFETY: kill(2) on our own child, not yet reaped.
        unsafe { libc::kill(launched.id() as libc::pid_t, libc::SIGTERM) };
        launched.wait().unwrap();
        // Gone, or a zombie waiting for whoever adopted it to reap it.
        let alive = || {
            std::fs::read_to_string(format!("/proc/{grandchild}/stat")).is_ok_and(|stat| {
                stat.rsplit(')').next().is_some_and(|rest| !rest.trim_start().starts_with('Z'))
            })
        };
        let asked = Instant::now();
        while alive() && asked.elapsed() < Duration::from_secs(5) {
            std::thread::sleep(Duration::from_millis(20));
        }
        let still = alive();
        if still {
            // SAFETY: kill(2) on the stray sleep this test started.
            unsafe { libc::kill(grandchild, libc::SIGKILL) };
        }
        assert!(!still, "the engine's child {grandchild} outlived the SIGTERM to its launcher");
    }

    #[test]
    fn a_disc_past_a_granular_plane_is_seen_in_the_frames_or_in_the_thermo() {
        let scene = Scene::load(None, &["model=hooke".into(), "frame=container".into()]).unwrap();
        let setup = scene.setup();
        let frame = |y: f64| Snapshot {
            step: 50,
            time: None,
            id: vec![3, 7],
            x: vec![Vec2::new(5.0, 2.0), Vec2::new(6.0, y)],
            v: vec![Vec2::zeros(); 2],
        };
        let thermo = |gap: f64| ThermoLog {
            columns: vec!["Step".into(), "v_gapb".into()],
            rows: vec![vec![0.0, 0.9], vec![25.0, gap]],
        };
        let depth = 0.5;
        let fine = EngineRun { frames: vec![frame(0.6)], thermo: thermo(0.6) };
        assert!(walls_left_behind(Engine::Lammps, &setup, depth, &fine).is_none());
        let deep = EngineRun { frames: vec![frame(0.3)], thermo: thermo(0.6) };
        let e = walls_left_behind(Engine::Lammps, &setup, depth, &deep).unwrap();
        assert_eq!((e.who.as_str(), e.step, e.wall.as_str()), ("disc 7", 50, "the bottom"));
        let between = EngineRun { frames: vec![frame(0.6)], thermo: thermo(0.45) };
        let e = walls_left_behind(Engine::Lammps, &setup, depth, &between).unwrap();
        assert_eq!((e.who.as_str(), e.step), ("a disc", 25));
        // A gap the engine could not compute is not a pass.
        let nan = EngineRun { frames: vec![frame(0.6)], thermo: thermo(f64::NAN) };
        assert!(walls_left_behind(Engine::Lammps, &setup, depth, &nan).is_some());
        assert!(e.to_string().contains("not the scene"), "{e}");
    }
}
