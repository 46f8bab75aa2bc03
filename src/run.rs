//! A whole run: the simulation, the observables sampled along it, and the files
//! it writes into its output folder.

use crate::container::Frame;
use crate::initial::initial_state;
use crate::integrator::{LabState, SimState, Simulation, Unstable};
use crate::io::{dump, write_atomic};
use crate::observe::density::DensityProfile;
use crate::observe::energy::{Energies, Ledger, budget_error};
use crate::observe::surface::{self, WaveReading};
use crate::scene::{Initial, Scene};
use crate::stability::{self, StepBound};
use crate::{Vec2, plot};
use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Files a run writes; a folder holding any of them holds results.
pub const RESULT_FILES: &[&str] = &[
    "scene.toml",
    "thermo.csv",
    "density.csv",
    "surface.csv",
    "summary.json",
    "final.lammpstrj",
    "snapshots.lammpstrj",
    "trajectory.lammpstrj",
    "last_good.lammpstrj",
    CHECKPOINT,
    "bed.svg",
    "surface.svg",
];

pub struct RunOptions {
    pub out: PathBuf,
    /// Write into a folder that already holds results.
    pub force: bool,
    /// Show a progress bar (only drawn on a terminal).
    pub progress: bool,
    /// Run even when dt exceeds the scene's stability bound.
    pub allow_unstable_dt: bool,
    /// Cycles between checkpoints (0: only on Ctrl-C).
    pub checkpoint_cycles: u64,
}

impl RunOptions {
    /// Into `out`, which must not hold results; no progress bar; dt checked.
    pub fn new(out: impl Into<PathBuf>) -> RunOptions {
        RunOptions { out: out.into(), force: false, progress: false, allow_unstable_dt: false, checkpoint_cycles: 0 }
    }
}

/// One row of thermo.csv: the state at the end of a cycle and what the cycle booked.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ThermoRow {
    pub cycle: f64,
    pub step: u64,
    pub kinetic: f64,
    pub pair: f64,
    pub wall: f64,
    pub gravity: f64,
    pub total: f64,
    pub work_container: f64,
    pub dissipated_pair_normal: f64,
    pub dissipated_pair_shear: f64,
    pub dissipated_wall: f64,
    pub budget_error: f64,
    pub budget_error_rel: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub name: String,
    pub model: String,
    pub n: usize,
    pub steps: u64,
    pub cycles: f64,
    pub seed: u64,
    /// Heaps, wavelength and period doubling from h(x) at phase 0 after the transient.
    #[serde(flatten)]
    pub waves: WaveReading,
    pub sampled_cycles: usize,
    /// The scene's stability bound on dt (see `stability`).
    pub dt_bound: StepBound,
    /// |dE - (W_in - D)| / D over the cycles after the transient.
    pub budget_error_rel: f64,
    /// Mean energy dissipated per cycle after the transient.
    pub dissipated_per_cycle: f64,
    /// Mean kinetic energy per disc after the transient (lab frame, all phases),
    /// the E_k of the effective core diameter phi(d_eff) = E_k (paper, ref. 10).
    pub kinetic_per_disc: f64,
    /// ... and of the velocities relative to the bed's centre of mass.
    pub kinetic_per_disc_relative: f64,
    pub wall_seconds: f64,
    pub atom_steps_per_second: f64,
    pub neighbour_builds: u64,
    /// Threads that share the steps (at most two).
    pub threads: usize,
    /// Share of the steps both of them ran (the rest ran on one while the
    /// second core was slower, see `team::Pace`).
    pub steps_on_both_threads: f64,
    pub version: String,
    pub git_commit: String,
}

/// Everything sampled during a run.
#[derive(Serialize, Deserialize)]
struct Observers {
    density: DensityProfile,
    xs: Vec<f64>,
    profiles: Vec<Vec<f64>>,
    thermo: Vec<ThermoRow>,
    /// Sums over the density samples of the kinetic energy per disc (lab frame,
    /// and relative to the centre of mass), and the sample count.
    kinetic: (f64, f64, u64),
    snapshots: String,
    trajectory: String,
}

/// Refuse to write into a folder that already holds results, unless forced.
pub fn prepare_out_dir(out: &Path, force: bool) -> anyhow::Result<()> {
    if out.exists() {
        if !out.is_dir() {
            bail!("{} exists and is not a folder", out.display());
        }
        let present: Vec<&str> = RESULT_FILES.iter().copied().filter(|f| out.join(f).exists()).collect();
        if !present.is_empty() && !force {
            bail!("{} already holds results ({}): choose another --out, or pass --force to overwrite them", out.display(), present.join(", "));
        }
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))
}

/// A new folder under `runs/` named after the scene and the time.
pub fn default_out_dir(scene: &Scene) -> PathBuf {
    let stamp = chrono::Local::now().format("%Y%m%d-%H%M%S");
    let base = PathBuf::from("runs").join(format!("{}-{stamp}", scene.name));
    let mut out = base.clone();
    let mut k = 1;
    while out.exists() {
        k += 1;
        out = PathBuf::from(format!("{}-{k}", base.display()));
    }
    out
}

fn write(out: &Path, name: &str, contents: &str) -> anyhow::Result<()> {
    write_atomic(&out.join(name), contents.as_bytes()).with_context(|| format!("cannot write {}", out.join(name).display()))
}

/// Positions and velocities in the requested output frame.
fn state_for_output(sim: &Simulation, frame: Frame) -> LabState {
    let lab = sim.lab_state();
    match frame {
        Frame::Lab => lab,
        Frame::Container => {
            let t = sim.time();
            let (dy, dv) = (sim.container.y_b(t), sim.container.v_b(t));
            LabState {
                id: lab.id,
                x: lab.x.iter().map(|p| p - Vec2::new(0.0, dy)).collect(),
                v: lab.v.iter().map(|v| v - Vec2::new(0.0, dv)).collect(),
            }
        }
    }
}

fn dump_frame(out: &mut String, sim: &Simulation, scene: &Scene) {
    let s = state_for_output(sim, scene.output.frame);
    let (lo, hi) = s.x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
    let bottom = if scene.output.frame == Frame::Lab { sim.container.y_b(sim.time()) } else { 0.0 };
    let frame = dump::Frame { step: sim.step, time: Some(sim.time()), id: s.id, x: s.x, v: s.v };
    dump::render(out, &frame, scene.width, (lo.min(bottom), hi + 0.5));
}

/// Set by Ctrl-C: the run writes a checkpoint and stops.
pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// The checkpoint file in a run's folder: binary (postcard), so that every f64,
/// NaN included, comes back with the same bits.
pub const CHECKPOINT: &str = "checkpoint.bin";
const CHECKPOINT_FORMAT: &str = "vibrobed checkpoint 1";

/// Everything a run in flight carries, so that a resumed run goes on bit for bit.
#[derive(Serialize, Deserialize)]
struct Progress {
    /// `CHECKPOINT_FORMAT`.
    format: String,
    /// The resolved scene it belongs to, as in scene.toml.
    scene: String,
    sim: SimState,
    obs: Observers,
    last_energies: Energies,
    last_ledger: Ledger,
    window_start: Option<(Energies, Ledger, u64)>,
    last_good: LabState,
    dt_bound: StepBound,
    /// Wall time spent before this stretch.
    seconds: f64,
}

pub fn run(scene: &Scene, opts: &RunOptions) -> anyhow::Result<Summary> {
    // Everything that can refuse the scene comes before anything is written.
    let state = initial_state(scene)?;
    let dt_bound = check_time_step(scene, &state, opts.allow_unstable_dt)?;
    prepare_out_dir(&opts.out, opts.force)?;
    let out = opts.out.as_path();
    write(out, "scene.toml", &scene.to_toml())?;
    let sim = Simulation::new(scene.law(), scene.dissipation(), scene.container(), scene.frame, scene.dt(), state)?;
    let o = &scene.output;
    let mut obs = Observers {
        density: DensityProfile::new(o.density_bin, o.phase_bins as usize, scene.width),
        xs: surface::columns(scene.width, o.surface_bin),
        profiles: Vec::new(),
        thermo: Vec::new(),
        kinetic: (0.0, 0.0, 0),
        snapshots: String::new(),
        trajectory: String::new(),
    };
    let last_energies = sim.energies();
    let window_start = (o.transient_cycles == 0).then_some((last_energies, Ledger::default(), 0));
    obs.thermo.push(thermo_row(&sim, &last_energies, &last_energies, &Ledger::default()));
    if o.dump_every > 0 {
        dump_frame(&mut obs.trajectory, &sim, scene);
    }
    let progress = Progress {
        format: CHECKPOINT_FORMAT.to_string(),
        scene: scene.to_toml(),
        sim: sim.state(),
        obs,
        last_energies,
        last_ledger: Ledger::default(),
        window_start,
        last_good: sim.lab_state(),
        dt_bound,
        seconds: 0.0,
    };
    drive(scene, opts, sim, progress)
}

/// Go on with the run whose folder is `dir`, from its last checkpoint, into the
/// same folder; the result is the one the uninterrupted run would have written.
pub fn resume(dir: &Path, opts: &RunOptions) -> anyhow::Result<Summary> {
    let path = dir.join(CHECKPOINT);
    let bytes = std::fs::read(&path).with_context(|| format!("{}: no checkpoint to resume from", path.display()))?;
    let progress: Progress = postcard::from_bytes(&bytes)
        .ok()
        .filter(|p: &Progress| p.format == CHECKPOINT_FORMAT)
        .with_context(|| format!("{}: not a checkpoint of this version of vibrobed ({CHECKPOINT_FORMAT})", path.display()))?;
    let scene = Scene::load(Some(&dir.join("scene.toml")), &[])?;
    if scene.to_toml() != progress.scene {
        bail!("{}: the checkpoint belongs to another scene than {}", path.display(), dir.join("scene.toml").display());
    }
    if progress.sim.x.len() != scene.n {
        bail!("{}: the checkpoint holds {} discs, the scene {}", path.display(), progress.sim.x.len(), scene.n);
    }
    let sim = Simulation::resume(scene.law(), scene.dissipation(), scene.container(), scene.frame, scene.dt(), progress.sim.clone())?;
    drive(&scene, &RunOptions { out: dir.to_path_buf(), ..*opts }, sim, progress)
}

fn save(out: &Path, sim: &Simulation, p: &mut Progress, seconds: f64) -> anyhow::Result<()> {
    p.sim = sim.state();
    p.seconds = seconds;
    let bytes = postcard::to_stdvec(p)?;
    write_atomic(&out.join(CHECKPOINT), &bytes).with_context(|| format!("cannot write {}", out.join(CHECKPOINT).display()))
}

/// Step the run to its end from where `p` left it, sampling and checkpointing.
fn drive(scene: &Scene, opts: &RunOptions, mut sim: Simulation, mut p: Progress) -> anyhow::Result<Summary> {
    let out = opts.out.as_path();
    let o = &scene.output;
    let spc = scene.steps_per_cycle;
    let sample_from = o.transient_cycles * spc;
    let snapshot_from = scene.steps.saturating_sub(o.snapshot_cycles * spc);
    let snapshot_every = spc / o.snapshots_per_cycle;
    let checkpoint_every = opts.checkpoint_cycles * spc;

    let bar = if opts.progress { indicatif::ProgressBar::new(scene.steps) } else { indicatif::ProgressBar::hidden() };
    bar.set_style(indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps, {per_sec}, eta {eta}").expect("template"));
    bar.set_position(sim.step);
    let (started, before) = (Instant::now(), p.seconds);

    // Steps at which something looks at the state; between them the simulation
    // runs uninterrupted (and fuses each step's kick and drift into the last pass).
    let observed = |step: u64| {
        step == scene.steps
            || step % spc == 0
            || (step > sample_from && step % o.density_every == 0)
            || (o.dump_every > 0 && step % o.dump_every == 0)
            || (o.snapshot_cycles > 0 && step >= snapshot_from && (step - snapshot_from) % snapshot_every == 0)
    };
    while sim.step < scene.steps {
        let ahead = (1..).find(|k| observed(sim.step + k)).expect("the last step is observed");
        if let Err(e) = sim.advance(ahead) {
            bar.abandon();
            return Err(unstable(out, scene, &sim, &p.last_good, &p.obs, e));
        }
        let step = sim.step;
        bar.set_position(step);
        let obs = &mut p.obs;
        let walls = sim.walls();
        if step > sample_from && step % o.density_every == 0 {
            obs.density.sample(sim.time(), &sim.x, walls.bottom);
            let (lab, relative) = kinetic_per_disc(&sim);
            obs.kinetic = (obs.kinetic.0 + lab, obs.kinetic.1 + relative, obs.kinetic.2 + 1);
        }
        if o.dump_every > 0 && step % o.dump_every == 0 {
            dump_frame(&mut obs.trajectory, &sim, scene);
        }
        if o.snapshot_cycles > 0 && step >= snapshot_from && (step - snapshot_from) % snapshot_every == 0 {
            dump_frame(&mut obs.snapshots, &sim, scene);
        }
        if step % spc == 0 || step == scene.steps {
            let e = sim.energies();
            obs.thermo.push(thermo_row(&sim, &p.last_energies, &e, &sim.ledger.since(&p.last_ledger)));
            p.last_energies = e;
            p.last_ledger = sim.ledger;
            p.last_good = sim.lab_state();
            if step >= sample_from && step % spc == 0 {
                if p.window_start.is_none() {
                    p.window_start = Some((e, sim.ledger, step));
                } else {
                    obs.profiles.push(surface::height_profile(&sim.x, walls.bottom, scene.width, o.surface_bin));
                }
            }
        }
        let interrupted = INTERRUPTED.load(Ordering::Relaxed);
        if (checkpoint_every > 0 && step % checkpoint_every == 0 && step < scene.steps) || interrupted {
            save(out, &sim, &mut p, before + started.elapsed().as_secs_f64())?;
        }
        if interrupted {
            bar.abandon();
            bail!(
                "interrupted at step {step} of {}: the state is saved in {}; go on with: vibrobed run --resume {}",
                scene.steps,
                out.join(CHECKPOINT).display(),
                out.display()
            );
        }
    }
    bar.finish_and_clear();
    let seconds = before + started.elapsed().as_secs_f64();
    let obs = &p.obs;

    let waves = WaveReading::of(&obs.profiles, &obs.xs, scene.width);
    let kinetic_samples = obs.kinetic.2.max(1) as f64;
    let (budget_rel, dissipated_per_cycle) = match p.window_start {
        Some((e0, l0, s0)) if sim.step > s0 => {
            let booked = sim.ledger.since(&l0);
            let (_, rel) = budget_error(&e0, &sim.energies(), &booked);
            (rel, booked.dissipated() / ((sim.step - s0) as f64 / spc as f64))
        }
        _ => (f64::NAN, f64::NAN),
    };
    let summary = Summary {
        name: scene.name.clone(),
        model: scene.model.name().to_string(),
        n: scene.n,
        steps: scene.steps,
        cycles: scene.steps as f64 / spc as f64,
        seed: scene.seed,
        waves,
        sampled_cycles: obs.profiles.len(),
        dt_bound: p.dt_bound,
        budget_error_rel: budget_rel,
        dissipated_per_cycle,
        kinetic_per_disc: obs.kinetic.0 / kinetic_samples,
        kinetic_per_disc_relative: obs.kinetic.1 / kinetic_samples,
        wall_seconds: seconds,
        atom_steps_per_second: scene.n as f64 * scene.steps as f64 / seconds,
        neighbour_builds: sim.neighbours().builds(),
        threads: sim.threads(),
        steps_on_both_threads: if sim.threads() > 1 { sim.pace.steps_shared as f64 / sim.pace.steps.max(1) as f64 } else { 0.0 },
        version: env!("CARGO_PKG_VERSION").to_string(),
        git_commit: env!("VIBROBED_GIT_COMMIT").to_string(),
    };
    write_outputs(out, scene, &sim, obs, &summary)?;
    // The run is complete: its checkpoint has nothing left to resume.
    let _ = std::fs::remove_file(out.join(CHECKPOINT));
    Ok(summary)
}

/// Refuse a dt beyond the scene's stability bound unless allowed, and a start
/// with a disc outside the container; the bound.
fn check_time_step(scene: &Scene, state: &LabState, allow: bool) -> anyhow::Result<StepBound> {
    let bottom = scene.container().y_b(0.0);
    if let Some((id, p)) = state.id.iter().zip(&state.x).find(|(_, p)| !(p.x > 0.0 && p.x < scene.width && p.y > bottom)) {
        let source = match &scene.initial {
            Initial::LammpsData(file) => file.display().to_string(),
            Initial::Lattice => "the lattice".to_string(),
        };
        bail!(
            "{source}: atom {id} starts at ({}, {}), outside the container (0 < x < W = {}, y > the bottom at {bottom}): \
             the container's walls are the paper's, at x = 0, x = W and y = y_b(t)",
            p.x,
            p.y,
            scene.width
        );
    }
    let b = stability::scene_bound(scene, state).map_err(anyhow::Error::msg)?;
    if let (Some(deep), Initial::LammpsData(file)) = (b.initial, &scene.initial) {
        let law = scene.law();
        let what = match deep.b {
            Some(other) => format!("atoms {} and {other} start {:.4} d apart", deep.a, deep.distance),
            None => format!("atom {} starts {:.4} d from a wall", deep.a, deep.distance),
        };
        if (scene.dt() > b.dt_max && !allow) || !law.energy(deep.distance).is_finite() {
            bail!(
                "{}: {what}, deeper than any impact or load of the scene reaches (V = {:.4e}, V'' = {:.4e}); \
                 at dt = {:.4e} the run would explode (stable only for dt < {:.4e}): relax the state first \
                 (for instance LAMMPS `minimize` with the same law), or set steps_per_cycle >= {}",
                file.display(),
                law.energy(deep.distance),
                law.stiffness(deep.distance),
                scene.dt(),
                b.dt_max,
                (1.0 / b.dt_max).ceil() as u64
            );
        }
    }
    if scene.dt() > b.dt_max && !allow {
        bail!(
            "`steps_per_cycle` = {} gives dt = {:.4e} cycle, beyond the stability bound dt < {:.4e} set by the {} {} \
             (impact at {:.1} d/cycle reaching r = {:.4} d from a disc and {:.4} d from a wall; load {:.3e} carried at r = {:.4} d): \
             set steps_per_cycle >= {}, or pass --allow-unstable-dt to run anyway",
            scene.steps_per_cycle,
            scene.dt(),
            b.dt_max,
            scene.model.name(),
            b.mode.describe(),
            b.impact_speed,
            b.closest_pair,
            b.closest_wall,
            b.load,
            b.loaded,
            (1.0 / b.dt_max).ceil() as u64
        );
    }
    if b.omega * scene.dt() > stability::ACCURATE_OMEGA_DT {
        eprintln!(
            "warning: omega dt = {:.2} for the {} ({}): stable, but the energy budget may close only to ~{:.0e} of the dissipation; \
             steps_per_cycle >= {} keeps omega dt <= {}",
            b.omega * scene.dt(),
            b.mode.describe(),
            scene.model.name(),
            0.025 * (b.omega * scene.dt()).powi(2),
            (b.omega / stability::ACCURATE_OMEGA_DT).ceil() as u64,
            stability::ACCURATE_OMEGA_DT
        );
    }
    Ok(b)
}

/// Kinetic energy per disc in the lab frame, and relative to the centre of mass.
fn kinetic_per_disc(sim: &Simulation) -> (f64, f64) {
    let shift = Vec2::new(0.0, sim.container.to_lab(sim.frame, sim.time()).1);
    let n = sim.len() as f64;
    let vcm = sim.v.iter().fold(Vec2::zeros(), |a, v| a + v) / n;
    let (lab, relative) = sim.v.iter().fold((0.0, 0.0), |(l, r), v| (l + (v + shift).norm_squared(), r + (v - vcm).norm_squared()));
    (0.5 * crate::contact::M * lab / n, 0.5 * crate::contact::M * relative / n)
}

fn thermo_row(sim: &Simulation, before: &Energies, e: &Energies, booked: &Ledger) -> ThermoRow {
    let (miss, rel) = budget_error(before, e, booked);
    ThermoRow {
        cycle: sim.time(),
        step: sim.step,
        kinetic: e.kinetic,
        pair: e.pair,
        wall: e.wall,
        gravity: e.gravity,
        total: e.total(),
        work_container: booked.work_container,
        dissipated_pair_normal: booked.dissipated_pair_normal,
        dissipated_pair_shear: booked.dissipated_pair_shear,
        dissipated_wall: booked.dissipated_wall,
        budget_error: miss,
        budget_error_rel: rel,
    }
}

fn thermo_csv(rows: &[ThermoRow]) -> anyhow::Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)?;
    }
    Ok(String::from_utf8(w.into_inner()?)?)
}

fn surface_csv(obs: &Observers, first_cycle: u64) -> String {
    let mut s = String::from("cycle,x,h\n");
    for (c, h) in obs.profiles.iter().enumerate() {
        for (x, h) in obs.xs.iter().zip(h) {
            let _ = writeln!(s, "{},{x},{h}", first_cycle + c as u64);
        }
    }
    s
}

fn write_outputs(out: &Path, scene: &Scene, sim: &Simulation, obs: &Observers, summary: &Summary) -> anyhow::Result<()> {
    write(out, "thermo.csv", &thermo_csv(&obs.thermo)?)?;
    write(out, "density.csv", &obs.density.to_csv())?;
    let first_profile_cycle = scene.output.transient_cycles + 1;
    write(out, "surface.csv", &surface_csv(obs, first_profile_cycle))?;
    let mut fin = String::new();
    dump_frame(&mut fin, sim, scene);
    write(out, "final.lammpstrj", &fin)?;
    let figures = plot::ready().map_err(|e| eprintln!("warning: figures skipped: {e}")).is_ok();
    if !obs.snapshots.is_empty() {
        write(out, "snapshots.lammpstrj", &obs.snapshots)?;
    }
    if !obs.snapshots.is_empty() && figures {
        let frames = dump::parse("snapshots", &obs.snapshots)?;
        let bottom_at = |t: f64| {
            if scene.output.frame == Frame::Lab { sim.container.y_b(t) } else { 0.0 }
        };
        write(out, "bed.svg", &plot::bed_snapshots(&frames, scene.width, &bottom_at, &scene.name))?;
    }
    if !obs.trajectory.is_empty() {
        write(out, "trajectory.lammpstrj", &obs.trajectory)?;
    }
    if let Some(last) = obs.profiles.last().filter(|_| figures) {
        let prev = obs.profiles.len().checked_sub(2).map(|i| obs.profiles[i].as_slice());
        write(out, "surface.svg", &plot::surface_profile(&obs.xs, last, prev, summary.waves.wave, scene.width))?;
    }
    write(out, "summary.json", &serde_json::to_string_pretty(summary)?)?;
    Ok(())
}

/// Stop an unstable run: keep the last good state (end of the last whole cycle)
/// and the thermo so far, and say where and why.
fn unstable(out: &Path, scene: &Scene, sim: &Simulation, last_good: &LabState, obs: &Observers, e: Unstable) -> anyhow::Error {
    let mut text = String::new();
    let good_step = obs.thermo.last().map(|r| r.step).unwrap_or(0);
    let frame = dump::Frame {
        step: good_step,
        time: Some(good_step as f64 * sim.dt),
        id: last_good.id.clone(),
        x: last_good.x.clone(),
        v: last_good.v.clone(),
    };
    let (lo, hi) = frame.x.iter().fold((0.0f64, 0.0f64), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
    dump::render(&mut text, &frame, scene.width, (lo - 1.0, hi + 1.0));
    let saved = write(out, "last_good.lammpstrj", &text).and_then(|_| write(out, "thermo.csv", &thermo_csv(&obs.thermo)?));
    let note = match saved {
        Ok(()) => format!("the last good state (step {good_step}) is in {}", out.join("last_good.lammpstrj").display()),
        Err(w) => format!("the last good state could not be written: {w}"),
    };
    RunUnstable { unstable: e, note }.into()
}

/// A run stopped because it went unstable (a sweep records these as such).
#[derive(Debug, thiserror::Error)]
#[error("{unstable}\n{note}")]
pub struct RunUnstable {
    pub unstable: Unstable,
    pub note: String,
}
