//! A whole run: the simulation, the observers sampling it (`observers`), its
//! checkpoints (`checkpoint`) and the files it writes into its output folder.

pub mod checkpoint;
pub mod folder;
pub mod observers;
mod summary;

pub use summary::Summary;

use crate::Vec2;
use crate::io::{dump, interrupt, plot, write_atomic};
use crate::observe::surface::WaveReading;
use crate::physics::container::Frame;
use crate::physics::state::{Snapshot, State};
use crate::scene::budget::{self, Budget};
use crate::scene::initial::initial_state;
use crate::scene::stability::{self, StepBound};
use crate::scene::{Initial, MAX_STEPS_PER_CYCLE, Scene};
use crate::sim::integrator::{Simulation, Unstable};
use anyhow::{Context, bail};
use checkpoint::{CHECKPOINT, Progress};
use folder::Claim;
use observers::{Observers, Thermo, dump_state};
use std::path::{Path, PathBuf};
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
    /// Run even when the estimated work or memory is beyond the stated limits.
    pub allow_long: bool,
    /// No warning about the scene's accuracy (for a caller that runs the same
    /// scene over and over, such as the benchmark).
    pub quiet: bool,
}

impl RunOptions {
    /// Into `out`, which must not hold results; no progress bar; dt checked.
    pub fn new(out: impl Into<PathBuf>) -> RunOptions {
        RunOptions {
            out: out.into(),
            force: false,
            progress: false,
            allow_unstable_dt: false,
            checkpoint_cycles: 0,
            allow_long: false,
            quiet: false,
        }
    }
}

/// A new folder under `runs/` named after the scene and the time, made here so
/// that two runs started in the same second each get their own (the second
/// takes `-2`, and so on).
pub fn default_out_dir(scene: &Scene) -> anyhow::Result<PathBuf> {
    let stamp = chrono::Local::now().format("%Y%m%d-%H%M%S");
    let base = PathBuf::from("runs").join(format!("{}-{stamp}", scene.name));
    std::fs::create_dir_all("runs").context("cannot create runs/")?;
    for k in 1..=1000 {
        let out = if k == 1 { base.clone() } else { PathBuf::from(format!("{}-{k}", base.display())) };
        match std::fs::create_dir(&out) {
            Ok(()) => return Ok(out),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e).with_context(|| format!("cannot create {}", out.display())),
        }
    }
    bail!(
        "{}: a thousand runs of this scene started in this second; name a folder with --out",
        base.display()
    )
}

fn write(out: &Path, name: &str, contents: &str) -> anyhow::Result<()> {
    write_atomic(&out.join(name), contents.as_bytes())
        .with_context(|| format!("cannot write {}", out.join(name).display()))
}

/// A run stopped by an interrupt ([`interrupt`]), its state saved for `--resume`.
#[derive(Debug, thiserror::Error)]
#[error(
    "interrupted at step {step} of {steps}: the state is saved in {checkpoint}; go on with: \
     vibrobed run --resume {out}"
)]
pub struct Interrupted {
    pub step: u64,
    pub steps: u64,
    pub checkpoint: String,
    pub out: String,
}

pub fn run(scene: &Scene, opts: &RunOptions) -> anyhow::Result<Summary> {
    // Everything that can refuse the scene comes before anything is written.
    let state = initial_state(scene)?;
    let dt_bound = check_time_step(scene, &state, opts.allow_unstable_dt, opts.quiet)
        .map_err(|e| Refused(format!("{e:#}")))?;
    check_budget(scene, opts.allow_long)?;
    let claim = Claim::fresh(&opts.out, opts.force)?;
    write(claim.dir(), "scene.toml", &scene.to_toml())?;
    let mut sim = Simulation::new(scene.setup(), &state)?;
    sim.pair_guard = dt_bound.pair_guard;
    let obs = Observers::new(scene, &sim);
    let progress = Progress::new(scene.to_toml(), &sim, obs, dt_bound);
    drive(scene, opts, claim, sim, progress)
}

/// Go on with the interrupted run into `dir` from its last checkpoint; the
/// result is the one the uninterrupted run would have written.
pub fn resume(dir: &Path, opts: &RunOptions) -> anyhow::Result<Summary> {
    let claim = Claim::resume(dir)?;
    let work = claim.dir();
    let path = work.join(CHECKPOINT);
    let scene_file = work.join("scene.toml");
    if !scene_file.is_file() {
        bail!("{}: missing: a run folder keeps its scene beside its checkpoint", scene_file.display());
    }
    let scene = Scene::load(Some(&scene_file), &[])?;
    // A checkpoint holds what the run holds in memory: twice the estimate, and
    // a little more, is as large as one can be.
    let limit = 2.0 * Budget::of(&scene).bytes + 16.0 * (1 << 20) as f64;
    let progress = Progress::load(work, limit as u64)?;
    if scene.to_toml() != progress.scene {
        bail!("{}: the checkpoint belongs to another scene than {}", path.display(), scene_file.display());
    }
    if let Some(why) = progress.sim.inconsistency(scene.n) {
        bail!("{}: damaged: {why}", path.display());
    }
    if progress.sim.step >= scene.steps {
        bail!(
            "{}: damaged: saved at step {}, but the run ends at step {} (a checkpoint is saved before \
             the end)",
            path.display(),
            progress.sim.step,
            scene.steps
        );
    }
    progress.obs.restore(work)?;
    let mut sim = Simulation::resume(scene.setup(), progress.sim.clone(), progress.spin.clone())?;
    sim.pair_guard = progress.dt_bound.pair_guard;
    drive(&scene, &RunOptions { out: dir.to_path_buf(), ..*opts }, claim, sim, progress)
}

/// Step the run to its end from where `p` left it, sampling and checkpointing
/// into the claimed folder, which takes the folder's name once the run is done.
fn drive(
    scene: &Scene,
    opts: &RunOptions,
    claim: Claim,
    mut sim: Simulation,
    mut p: Progress,
) -> anyhow::Result<Summary> {
    let work = claim.dir();
    let spc = scene.steps_per_cycle;
    // More cycles than a run can have means never, not a product that wraps round.
    let checkpoint_every = opts.checkpoint_cycles.saturating_mul(spc);

    let bar = if opts.progress {
        indicatif::ProgressBar::new(scene.steps)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let style = indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps, {per_sec}, eta {eta}");
    bar.set_style(style.expect("template"));
    bar.set_position(sim.step);
    let (started, before) = (Instant::now(), p.seconds);
    let stretch = (budget::ATOM_STEPS_PER_SECOND / scene.n as f64).max(1.0) as u64;
    // A write that fails (a full disk, say) leaves the last checkpoint, and a
    // resume from it writes what the whole run would have: say so.
    let kept = |step: u64| {
        move |e: anyhow::Error| {
            if work.join(CHECKPOINT).is_file() {
                e.context(format!(
                "the run stopped at step {step} of {}; its last checkpoint is kept in {}, so once the cause is \
                 mended it goes on with: vibrobed run --resume {}",
                scene.steps,
                work.display(),
                opts.out.display()
            ))
            } else {
                e
            }
        }
    };

    while sim.step < scene.steps {
        // Between two observed steps the simulation runs uninterrupted (and fuses
        // each step's kick and drift into the last pass).
        // ... in stretches of about a second, so that an interrupt is seen soon.
        if let Err(e) = sim.advance(p.obs.ahead(sim.step, scene.steps - sim.step).min(stretch)) {
            bar.abandon();
            return Err(unstable(claim, scene, &sim, &p.obs.thermo, e));
        }
        let step = sim.step;
        bar.set_position(step);
        p.obs.sample(&sim);
        p.obs.flush_if_large(work).map_err(kept(step))?;
        let interrupted = interrupt::requested();
        if step < scene.steps
            && ((checkpoint_every > 0 && step.is_multiple_of(checkpoint_every)) || interrupted)
        {
            p.save(work, &sim, before + started.elapsed().as_secs_f64()).map_err(kept(step))?;
        }
        if interrupted && step < scene.steps {
            bar.abandon();
            return Err(Interrupted {
                step,
                steps: scene.steps,
                checkpoint: work.join(CHECKPOINT).display().to_string(),
                out: opts.out.display().to_string(),
            }
            .into());
        }
    }
    bar.finish_and_clear();
    let seconds = before + started.elapsed().as_secs_f64();
    p.obs.finish(work).map_err(kept(sim.step))?;
    let obs = &p.obs;
    let (budget_rel, dissipated_per_cycle) = obs.thermo.budget(&sim);
    let waves_absent = waves_absent(scene);
    let readings = match waves_absent {
        Some(_) => vec![WaveReading::default(); scene.output.surface_phases as usize],
        None => obs.surface.readings(),
    };
    let (kinetic_per_disc, kinetic_per_disc_relative) = obs.density.kinetic_per_disc();
    let summary = Summary {
        name: scene.name.clone(),
        model: scene.model.name().to_string(),
        n: scene.n,
        steps: scene.steps,
        cycles: scene.steps as f64 / spc as f64,
        seed: scene.seed,
        waves: readings[0],
        phases: readings,
        sampled_cycles: obs.surface.phase0().len(),
        dt_bound: p.dt_bound,
        waves_absent,
        budget_error_rel: budget_rel.is_finite().then_some(budget_rel),
        dissipated_per_cycle,
        kinetic_per_disc,
        kinetic_per_disc_relative,
        wall_seconds: seconds,
        atom_steps_per_second: scene.n as f64 * scene.steps as f64 / seconds,
        neighbour_builds: sim.neighbours().builds(),
        threads: sim.threads(),
        steps_on_both_threads: if sim.threads() > 1 {
            sim.pace.steps_shared as f64 / sim.pace.steps.max(1) as f64
        } else {
            0.0
        },
        version: env!("CARGO_PKG_VERSION").to_string(),
        git_commit: env!("VIBROBED_GIT_COMMIT").to_string(),
    };
    write_outputs(work, scene, &sim, obs, &summary).map_err(kept(sim.step))?;
    // The run is complete: its checkpoint has nothing left to resume.
    let _ = std::fs::remove_file(work.join(CHECKPOINT));
    claim.publish()?;
    Ok(summary)
}

/// Why a scene has no surface waves to read, if it has none.
fn waves_absent(scene: &Scene) -> Option<String> {
    let columns = scene.surface_sampling().columns().len();
    if scene.amplitude() == 0.0 {
        Some("no drive (amplitude 0): a bed at rest makes no waves".to_string())
    } else if scene.n < columns {
        Some(format!("{} discs cannot cover the {columns} columns of h(x): there is no surface", scene.n))
    } else {
        None
    }
}

/// Refuse a run beyond the stated limits of work and memory unless allowed.
pub fn check_budget(scene: &Scene, allow: bool) -> anyhow::Result<()> {
    let budget = Budget::of(scene);
    if let Some(why) = budget.beyond_limits().filter(|_| !allow) {
        bail!(
            "{}: this run would need {}: {why}, beyond the stated limit; shorten it (cycles, n, width), \
             or pass --allow-long to run it anyway",
            scene.name,
            budget.describe()
        );
    }
    Ok(())
}

/// Refuse a dt beyond the scene's stability bound unless allowed, and a start
/// with a disc outside the container; the bound.
fn check_time_step(scene: &Scene, state: &State, allow: bool, quiet: bool) -> anyhow::Result<StepBound> {
    let walls = scene.container().walls_at(Frame::Lab, 0.0);
    let bottom = walls.bottom;
    let outside = |p: &&Vec2| !walls.distances(**p).iter().all(|w| w.1 > 0.0);
    if let Some((id, p)) = state.id.iter().zip(&state.x).find(|(_, p)| outside(p)) {
        let source = match &scene.initial {
            Initial::LammpsData(file) => file.display().to_string(),
            Initial::Lattice => "the lattice".to_string(),
        };
        bail!(
            "{source}: atom {id} starts at ({}, {}), outside the container \
             (0 < x < W = {}, y > the bottom at {bottom}): \
             the container's walls are the paper's, at x = 0, x = W and y = y_b(t)",
            p.x,
            p.y,
            scene.width
        );
    }
    let b = stability::bound_for(&scene.setup(), state).map_err(anyhow::Error::msg)?;
    if let (Some(deep), Initial::LammpsData(file)) = (b.initial, &scene.initial) {
        let law = scene.law();
        let what = match deep.b {
            Some(other) => format!("atoms {} and {other} start {:.4} d apart", deep.a, deep.distance),
            None => format!("atom {} starts {:.4} d from a wall", deep.a, deep.distance),
        };
        if !law.energy(deep.distance).is_finite() {
            bail!(
                "{}: {what}, where the {} law's energy is not finite (V = {:.4e}): no time step resolves \
                 that; move them apart, or relax the state first (for instance LAMMPS `minimize` with \
                 the same law)",
                file.display(),
                scene.model.name(),
                law.energy(deep.distance)
            );
        }
        if scene.dt() > b.dt_max && !allow {
            bail!(
                "{}: {what}, deeper than any impact or load of the scene reaches (V = {:.4e}, V'' = {:.4e}); \
                 at dt = {:.4e} the run would explode (stable only for dt < {:.4e}): relax the state first \
                 (for instance LAMMPS `minimize` with the same law), or set {}",
                file.display(),
                law.energy(deep.distance),
                law.stiffness(deep.distance),
                scene.dt(),
                b.dt_max,
                steps_needed(b.dt_max)
            );
        }
    }
    if scene.dt() > b.dt_max && !allow {
        bail!(
            "`steps_per_cycle` = {} gives dt = {:.4e} cycle, beyond the stability bound dt < {:.4e} \
             set by the {} {} (impact at {:.1} d/cycle reaching r = {:.4} d from a disc and {:.4} d \
             from a wall; load {:.3e} carried at r = {:.4} d): \
             set {}, or pass --allow-unstable-dt to run anyway",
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
            steps_needed(b.dt_max)
        );
    }
    if let Some(guard) = b.pair_guard
        && !quiet
    {
        eprintln!(
            "warning: the {} law cannot stop the hardest pair impact the scene allows ({:.1} d/cycle; its \
             barrier is finite): the run goes on, and stops as unstable if two centres come within {guard} d",
            scene.model.name(),
            b.impact_speed
        );
    }
    if scene.dt() > b.dt_max && !quiet {
        eprintln!(
            "warning: dt = {:.4e} cycle is {:.1} times the stability bound dt < {:.4e} set by the {} ({}): \
             it runs only because of --allow-unstable-dt and may blow up; {} would be stable",
            scene.dt(),
            scene.dt() / b.dt_max,
            b.dt_max,
            b.mode.describe(),
            scene.model.name(),
            steps_needed(b.dt_max)
        );
    } else if b.omega * scene.dt() > stability::ACCURATE_OMEGA_DT && !quiet {
        eprintln!(
            "warning: omega dt = {:.2} for the {} ({}): stable, but the energy budget may close \
             only to ~{:.0e} of the dissipation; steps_per_cycle >= {} keeps omega dt <= {}",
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

fn write_outputs(
    out: &Path,
    scene: &Scene,
    sim: &Simulation,
    obs: &Observers,
    summary: &Summary,
) -> anyhow::Result<()> {
    let mut fin = String::new();
    dump_state(&mut fin, sim, scene.output.frame, scene.width);
    write(out, "final.lammpstrj", &fin)?;
    let figures = plot::ready().map_err(|e| eprintln!("warning: figures skipped: {e}")).is_ok();
    if obs.has_snapshots() && figures {
        write(out, "bed.svg", &obs.bed_figure(out, scene, sim)?)?;
    }
    let profiles = obs.surface.phase0();
    if let Some(last) = profiles.last().filter(|_| figures) {
        let prev = profiles.len().checked_sub(2).map(|i| profiles[i].as_slice());
        let svg = plot::surface_profile(&obs.surface.xs, last, prev, summary.waves.wave, scene.width);
        write(out, "surface.svg", &svg)?;
    }
    write(out, "summary.json", &serde_json::to_string_pretty(summary)?)?;
    Ok(())
}

/// What to set for a stable dt: steps_per_cycle >= N, or, beyond the scene's
/// largest steps_per_cycle, that no step the scene allows is stable.
fn steps_needed(dt_max: f64) -> String {
    let n = (1.0 / dt_max).ceil();
    if n <= MAX_STEPS_PER_CYCLE as f64 {
        format!("steps_per_cycle >= {n}")
    } else {
        format!(
            "a softer or less damped contact: even steps_per_cycle = {MAX_STEPS_PER_CYCLE}, the largest \
             a scene allows, is not stable (it would need {n:.3e})"
        )
    }
}

/// Stop an unstable run: keep the last good state (end of the last whole cycle)
/// and the thermo so far, and say where and why. They take the folder's name
/// unless it holds a finished run, which is left as it was.
fn unstable(claim: Claim, scene: &Scene, sim: &Simulation, thermo: &Thermo, e: Unstable) -> anyhow::Error {
    let mut text = String::new();
    let good_step = thermo.rows.last().map(|r| r.step).unwrap_or(0);
    let last_good = &thermo.last_good;
    let frame = Snapshot {
        step: good_step,
        time: Some(good_step as f64 * sim.setup.dt),
        id: last_good.id.clone(),
        x: last_good.x.clone(),
        v: last_good.v.clone(),
    };
    let (lo, hi) = frame.x.iter().fold((0.0f64, 0.0f64), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
    dump::render(&mut text, &frame, scene.width, (lo - 1.0, hi + 1.0));
    let work = claim.dir().to_path_buf();
    let _ = std::fs::remove_file(work.join(CHECKPOINT));
    let saved = write(&work, "last_good.lammpstrj", &text)
        .and_then(|_| write(&work, "thermo.csv", &thermo.csv()?))
        .and_then(|_| if claim.replaces_finished() { Ok(work) } else { claim.publish() });
    let note = match saved {
        Ok(dir) => format!(
            "the last good state (step {good_step}) is in {}",
            dir.join("last_good.lammpstrj").display()
        ),
        Err(w) => format!("the last good state could not be written: {w}"),
    };
    RunUnstable { unstable: e, note }.into()
}

/// A scene the checks before the first step refuse (a start outside the container,
/// a dt beyond the stability bound, an impact the law cannot stop): running it
/// again refuses it again, so a sweep records it as such and does not retry it.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Refused(pub String);

/// A run stopped because it went unstable (a sweep records these as such).
#[derive(Debug, thiserror::Error)]
#[error("{unstable}\n{note}")]
pub struct RunUnstable {
    pub unstable: Unstable,
    pub note: String,
}
