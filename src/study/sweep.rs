//! Sweeps: a grid of scenes, run in parallel across runs (each run on one
//! thread, which beats two threads within a run at the paper's sizes), one row
//! per run appended to `results.csv` as it finishes, and resumable: run again
//! and only what is missing runs.
//!
//! A sweep file names a base scene, fixed overrides and axes:
//! ```toml
//! name = "fig2-accel"
//! scene = "../scenes/fig2.toml"   # optional; relative to this file
//! engine = "native"               # native | lammps | liggghts | yade
//! allow_unstable_dt = false       # run points beyond the dt bound (recorded if unstable)
//! allow_long = false              # run points beyond the limits of work and memory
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
use crate::engine::{Engine, EngineStopped, WallsLeftBehind, run_engine};
use crate::io::interrupt;
use crate::io::write_atomic;
use crate::observe::surface::WaveReading;
use crate::run::folder::{self, Claim};
use crate::run::{Interrupted, Refused, RunOptions, RunUnstable, resume, run};
use crate::scene::Scene;
use crate::scene::initial::initial_state;
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

mod plan;
pub use plan::{MAX_RUNS, PlannedRun, Sweep};
pub(crate) use plan::{RawAxis, RawSweep, axis_label, read_raw};
mod results;
pub use results::{RESULTS, ResultRow, Status, SweepResult, done_ids, plan_listing, read_results};
use results::{is_retried, record, update_rows};
mod shard;
pub use shard::Shard;
use shard::lock_sweep;
mod slurm;
pub use slurm::{SLURM_SCRIPT, slurm_script, write_slurm_script};

pub struct SweepOptions {
    pub out: PathBuf,
    /// Runs at a time.
    pub jobs: usize,
    pub progress: bool,
    /// The share of the planned runs this process runs.
    pub shard: Shard,
}

impl SweepOptions {
    /// The whole sweep into `out`, no progress bar.
    pub fn new(out: impl Into<PathBuf>, jobs: usize) -> SweepOptions {
        SweepOptions { out: out.into(), jobs, progress: false, shard: Shard::WHOLE }
    }
}

#[derive(Debug)]
pub struct SweepOutcome {
    /// Wall time of this invocation.
    pub seconds: f64,
    pub ran: usize,
    pub skipped: usize,
    pub errors: Vec<String>,
    /// Runs stopped by an interrupt (not recorded; native ones saved at their checkpoints).
    pub interrupted: usize,
    pub results: PathBuf,
}

/// Run what is missing of a sweep (of its shard) into `opts.out`.
pub fn run_sweep(sweep: &Sweep, opts: &SweepOptions) -> anyhow::Result<SweepOutcome> {
    std::fs::create_dir_all(opts.out.join("runs"))
        .with_context(|| format!("cannot create {}", opts.out.display()))?;
    let _locks = lock_sweep(&opts.out, opts.shard)?;
    let started = Instant::now();
    let mine: Vec<&PlannedRun> =
        sweep.runs.iter().enumerate().filter(|(p, _)| opts.shard.holds(*p)).map(|(_, r)| r).collect();
    // This shard's failed runs go again: their rows go now.
    // The rows found are checked against the plan once, here; rows recorded
    // later come from runs of this plan.
    let done = update_rows(sweep, &opts.out, true, |rows| {
        rows.retain(|(id, f)| !(is_retried(sweep, f) && mine.iter().any(|r| &r.id == id)));
        Ok(())
    })?;
    let pending: Vec<&PlannedRun> =
        mine.iter().copied().filter(|r| !done.iter().any(|(id, _)| id == &r.id)).collect();
    let skipped = mine.len() - pending.len();

    let jobs = opts.jobs.clamp(1, pending.len().max(1));
    let inner = (rayon::current_num_threads() / jobs).max(1);
    let bar = if opts.progress {
        indicatif::ProgressBar::new(mine.len() as u64)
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
    let (tx, rx) = std::sync::mpsc::channel::<(usize, Option<ResultRow>)>();
    let (mut errors, mut interrupted, mut ran) = (Vec::new(), 0, 0);
    std::thread::scope(|scope| -> anyhow::Result<()> {
        for _ in 0..jobs {
            let tx = tx.clone();
            let (next, pending, out) = (&next, &pending, &opts.out);
            let (engine, allow) = (sweep.engine, sweep.allow_unstable_dt);
            scope.spawn(move || {
                let pool =
                    rayon::ThreadPoolBuilder::new().num_threads(inner).build().expect("a worker pool starts");
                // An interrupt starts no new run.
                while !interrupt::requested() {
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
        let mut printing = true;
        for (i, row) in rx {
            let run = pending[i];
            let Some(row) = row else {
                interrupted += 1;
                continue;
            };
            let fields = record(sweep, run, &row)?;
            update_rows(sweep, &opts.out, false, |rows| {
                rows.retain(|(id, _)| id != &run.id);
                rows.push((run.id.clone(), fields));
                Ok(())
            })?;
            ran += 1;
            if row.status.is_retried() {
                errors.push(format!("{}: {}", run.id, row.message));
            }
            bar.inc(1);
            bar.set_message(run.id.clone());
            let heaps = row.heaps.map_or("-".to_string(), |h| format!("{h:.2}"));
            let line =
                format!("{} {}: {} heaps {heaps}, {:.1} s", sweep.name, run.id, row.status, row.wall_seconds);
            // A hidden bar swallows its lines; logs still get one line per run.
            // A closed or full standard output stops the lines, never the
            // recording: every run still gets its row (the command's last line
            // then reports the failed write).
            if opts.progress {
                bar.println(line)
            } else if printing {
                use std::io::Write as _;
                printing = writeln!(std::io::stdout(), "{line}").is_ok();
            }
        }
        Ok(())
    })?;
    bar.finish_and_clear();
    let outcome = SweepOutcome {
        seconds: started.elapsed().as_secs_f64(),
        ran,
        skipped,
        errors,
        interrupted,
        results: opts.out.join(RESULTS),
    };
    if interrupt::requested() {
        return Err(SweepInterrupted {
            sweep: sweep.name.clone(),
            engine: sweep.engine,
            out: opts.out.clone(),
            outcome,
        }
        .into());
    }
    Ok(outcome)
}

/// A sweep stopped by an interrupt: what was recorded stays, runs in flight
/// wait at their checkpoints.
#[derive(Debug, thiserror::Error)]
#[error(
    "{sweep}: interrupted after {} run(s) recorded now; {} run(s) in flight {}. \
     Run the same command again to go on (into {})",
    outcome.ran,
    outcome.interrupted,
    if engine.is_some() { "stopped: an engine run keeps no checkpoint, so they start again" }
    else { "saved at their checkpoints" },
    out.display()
)]
pub struct SweepInterrupted {
    pub sweep: String,
    /// The engine the runs are made by (none: native runs, which checkpoint).
    pub engine: Option<Engine>,
    pub out: PathBuf,
    pub outcome: SweepOutcome,
}

/// Cycles between the checkpoints of a sweep's native runs.
const SWEEP_CHECKPOINT_CYCLES: u64 = 10;

fn scene_matches(dir: &Path, scene: &Scene) -> bool {
    std::fs::read_to_string(dir.join("scene.toml")).is_ok_and(|t| t == scene.to_toml())
}

/// Run one point; every failure becomes a row, and an interrupt none.
fn execute(
    engine: Option<Engine>,
    allow_unstable_dt: bool,
    run_plan: &PlannedRun,
    dir: &Path,
) -> Option<ResultRow> {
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
                folder::resumable(dir) && scene_matches(&folder::partial_of(dir), &run_plan.scene);
            if resumable { resume(dir, &opts) } else { run(&run_plan.scene, &opts) }
        }
        .map(|s| {
            let mut row = ResultRow::new(&run_plan.id, None, Status::Ok, s.wall_seconds, String::new())
                .with_waves(&s.phases);
            row.budget_error_rel = s.budget_error_rel;
            row.kinetic_per_disc = Some(s.kinetic_per_disc);
            row.kinetic_per_disc_relative = Some(s.kinetic_per_disc_relative);
            row
        }),
        Some(e) => engine_point(e, &run_plan.scene, dir).map(|w| {
            ResultRow::new(&run_plan.id, engine, Status::Ok, started.elapsed().as_secs_f64(), String::new())
                .with_waves(&w)
        }),
    };
    let seconds = started.elapsed().as_secs_f64();
    Some(match result {
        Ok(row) => row,
        Err(e)
            if e.downcast_ref::<Interrupted>().is_some() || e.downcast_ref::<EngineStopped>().is_some() =>
        {
            return None;
        }
        Err(e) if e.downcast_ref::<RunUnstable>().is_some() => {
            ResultRow::new(&run_plan.id, engine, Status::Unstable, seconds, format!("{e:#}"))
        }
        // Rerunning would give the same engine run: recorded, not retried.
        Err(e) if e.downcast_ref::<WallsLeftBehind>().is_some() => {
            ResultRow::new(&run_plan.id, engine, Status::Invalid, seconds, format!("{e:#}"))
        }
        Err(e) if e.downcast_ref::<Refused>().is_some() => {
            ResultRow::new(&run_plan.id, engine, Status::Refused, seconds, format!("{e:#}"))
        }
        Err(e) => ResultRow::new(&run_plan.id, engine, Status::Error, seconds, format!("{e:#}")),
    })
}

/// An engine run of the scene, read as the native run reads itself: h(x) at the
/// sampled phases of each cycle after the transient.
fn engine_point(engine: Engine, scene: &Scene, dir: &Path) -> anyhow::Result<Vec<WaveReading>> {
    let claim = Claim::owned(dir)?;
    write_atomic(&claim.dir().join("scene.toml"), scene.to_toml().as_bytes())?;
    let lab = initial_state(scene)?;
    let settings = DeckSettings::for_scene(scene);
    // The engine's files go into the run's folder whether or not the run is the scene.
    let done = run_engine(engine, scene, &lab, &settings, claim.dir());
    claim.publish()?;
    let done = done?;
    let at = scene.surface_sampling();
    let by_phase = at.profiles_by_phase(&done.frames, scene.dt(), |t| scene.bottom_at(t));
    Ok(by_phase.iter().map(|p| WaveReading::of(p, &at.columns(), scene.width)).collect())
}

#[cfg(test)]
mod tests {

    #[test]
    fn an_interrupted_sweep_says_what_became_of_its_runs_in_flight() {
        let outcome = |interrupted| SweepOutcome {
            seconds: 1.0,
            ran: 2,
            skipped: 0,
            errors: Vec::new(),
            interrupted,
            results: PathBuf::from("o/results.csv"),
        };
        let says = |engine| {
            SweepInterrupted { sweep: "s".into(), engine, out: PathBuf::from("o"), outcome: outcome(1) }
                .to_string()
        };
        assert!(says(None).contains("1 run(s) in flight saved at their checkpoints"), "{}", says(None));
        let lammps = says(Some(Engine::Lammps));
        assert!(lammps.contains("start again") && !lammps.contains("checkpoints."), "{lammps}");
    }
    use super::*;
    use crate::physics::container::OMEGA;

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
            (
                "name = \"t\"\n[[axis]]\nkeys = [\"seed\"]\nvalues = [1, 1.0, 2]\n",
                "axis[1].values",
                "repeats",
            ),
            (
                "name = \"t\"\n[[axis]]\nkeys = [\"seed\"]\nvalues = [1]\n\
                 [[axis]]\nkeys = [\"n\", \"seed\"]\nvalues = [2]\n",
                "axis[2].keys",
                "already set by axis[1]",
            ),
            ("name = \"t\"\n[[axis]]\nkeys = [\"n\", \"n\"]\nvalues = [2]\n", "axis[1].keys", "this axis"),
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
