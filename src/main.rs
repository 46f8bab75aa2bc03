//! The `vibrobed` command line.

use anyhow::Context;
use clap::{Parser, Subcommand};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use vibrobed::engine::Engine;
use vibrobed::engine::deck::{DeckSettings, write_deck};
use vibrobed::run::{RunOptions, default_out_dir, run};
use vibrobed::scene::Scene;
use vibrobed::xcheck::plan::Plan;
use vibrobed::xcheck::suite::run_suite;

#[derive(Parser)]
#[command(
    name = "vibrobed",
    version,
    about = "Vibrated granular beds after Aoki & Akiyama (1996), cross-checked against LAMMPS and LIGGGHTS"
)]
struct Cli {
    /// Worker threads (default: all cores). A run shares its steps between at most two of
    /// them; sweeps spread runs over all. Results are identical for any count.
    #[arg(long, global = true, value_parser = clap::value_parser!(u64).range(1..=256))]
    threads: Option<u64>,
    #[command(subcommand)]
    command: Command,
}

/// Which engines cross-check a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum EngineChoice {
    Lammps,
    Liggghts,
    Yade,
    /// Every engine that can run the scene.
    All,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene (the embedded Fig. 1 bed when none is given). Ctrl-C saves a
    /// checkpoint; --resume DIR goes on from it, bit for bit.
    Run {
        /// Scene file (TOML).
        #[arg(conflicts_with = "resume")]
        scene: Option<PathBuf>,
        /// Override a scene key: --set cycles=2 --set initial.lammps_data=x.data
        #[arg(long = "set", value_name = "KEY=VALUE", conflicts_with = "resume")]
        set: Vec<String>,
        /// Output folder (default: a new folder under runs/).
        #[arg(long, conflicts_with = "resume")]
        out: Option<PathBuf>,
        /// Go on with the interrupted run in DIR from its checkpoint.
        #[arg(long, value_name = "DIR")]
        resume: Option<PathBuf>,
        /// Cycles between checkpoints (0: only on Ctrl-C).
        #[arg(long, default_value_t = 10)]
        checkpoint_every: u64,
        /// Overwrite results already in the output folder.
        #[arg(long)]
        force: bool,
        /// Run even when dt exceeds the scene's stability bound.
        #[arg(long)]
        allow_unstable_dt: bool,
        /// Run even when the estimated work (2 days on one core) or memory (8 GiB)
        /// is beyond the stated limits.
        #[arg(long)]
        allow_long: bool,
    },
    /// Write an engine deck (in.bed plus bed.data) for the scene's initial state.
    Deck {
        scene: Option<PathBuf>,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        #[arg(long, value_enum)]
        engine: Engine,
        #[arg(long)]
        out: PathBuf,
        /// Overwrite a deck already in the folder.
        #[arg(long)]
        force: bool,
    },
    /// Cross-check native against LAMMPS and LIGGGHTS: a scene of yours (SCENE.toml
    /// and/or --set), or a suite (default: quick). Writes REPORT.md with its CSV and
    /// figures, prints the agreement table, fails on any disagreement.
    Xcheck {
        /// A scene to cross-check, in every engine that can run it.
        scene: Option<PathBuf>,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// The engines for a scene: lammps, liggghts, yade, or all that can run it.
        #[arg(long, value_enum, default_value = "all", conflicts_with = "suite")]
        engine: EngineChoice,
        /// Seeds per ensemble for a scene.
        #[arg(
            long,
            default_value_t = 8,
            conflicts_with = "suite",
            value_parser = clap::value_parser!(u64).range(2..=vibrobed::xcheck::plan::MAX_SEEDS)
        )]
        seeds: u64,
        /// A built-in suite (quick, full; files in suites/) or a suite file of your own.
        #[arg(long, value_name = "NAME|FILE", conflicts_with_all = ["scene", "set"])]
        suite: Option<String>,
        /// Report folder (default: reference/xcheck-full for full, runs/xcheck-<name>-<time> otherwise).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite a report already in the folder.
        #[arg(long)]
        force: bool,
        /// Also write JUnit XML: one test case per comparison, with its figures and bound.
        #[arg(long, value_name = "FILE")]
        junit: Option<PathBuf>,
        /// Also write a Markdown summary (appended to $GITHUB_STEP_SUMMARY when that is set).
        #[arg(long, value_name = "FILE")]
        summary: Option<PathBuf>,
    },
    /// Speed: native against LAMMPS on the same deck (1 and 2 threads), cost against N,
    /// where the time goes. Prints the figures and appends them to reference/bench.csv.
    Bench {
        scene: Option<PathBuf>,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Cycles timed per configuration.
        #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=1000))]
        cycles: u64,
        /// Particle counts for the scaling table (each timed in every round for about as many
        /// atom-steps as the largest's one cycle, at most 100 cycles; best of five on one and on two
        /// threads).
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "300,1470,10000,100000",
            value_parser = clap::value_parser!(u64).range(1..=1_000_000)
        )]
        scaling: Vec<u64>,
        #[arg(long, default_value = "reference/bench.csv")]
        history: PathBuf,
    },
    /// Run a grid of scenes (SWEEP.toml), several runs at a time; one row per run
    /// is appended to OUT/results.csv as it finishes. Run it again to finish an
    /// interrupted sweep: only what is missing runs.
    Sweep {
        sweep: PathBuf,
        /// Output folder (default: runs/sweep-<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Runs at a time (default: one per core).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
        jobs: Option<u64>,
        /// Print the planned runs and what is already done, and run nothing.
        #[arg(long)]
        plan: bool,
        /// Run only shard I of N (I from 0): the runs whose place in the plan is I
        /// modulo N. Shards run as separate processes (on one machine, or on many
        /// sharing OUT) and record into the one OUT/results.csv.
        #[arg(long, value_name = "I/N")]
        shard: Option<vibrobed::study::sweep::Shard>,
        /// Write OUT/sweep.slurm, a Slurm job array of N shards (one task each),
        /// and run nothing.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=10_000))]
        slurm: Option<u64>,
    },
    /// Find the wave onset of every point of an onset file (a sweep file with an
    /// [onset] table): scan a key (Gamma by default), then bisect the lowest edge;
    /// resumable like a sweep. Writes OUT/onset.csv beside OUT/results.csv.
    Onset {
        file: PathBuf,
        /// Output folder (default: runs/onset-<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Runs at a time (default: one per core).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
        jobs: Option<u64>,
    },
    /// Reproduce the paper: run what is missing of the sweeps in sweeps/paper/ (long:
    /// hours on two cores) and write REPORT.md with its CSVs and PNG plots.
    Paper {
        #[arg(long, default_value = "sweeps/paper")]
        sweeps: PathBuf,
        #[arg(long, default_value = "reference/paper")]
        out: PathBuf,
        /// Runs at a time (default: one per core).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
        jobs: Option<u64>,
        /// Write the report from the results already there; run nothing.
        #[arg(long)]
        report_only: bool,
    },
    /// Speed against error: time-step convergence of each law, the largest stable
    /// dt, and wall time against error for native and LAMMPS (minutes).
    Convergence {
        #[arg(long, default_value = "reference/convergence")]
        out: PathBuf,
        /// Leave LAMMPS out (native columns only).
        #[arg(long)]
        no_lammps: bool,
        /// Overwrite a report already in the folder.
        #[arg(long)]
        force: bool,
    },
    /// Print the resolved scene (defaults filled in) without running it.
    Scene {
        scene: Option<PathBuf>,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
}

/// A line to standard output; a failed write (a closed pipe, a full disk) is an
/// error that ends the command, not a panic.
macro_rules! say {
    ($($t:tt)*) => {
        writeln!(std::io::stdout(), $($t)*).context("cannot write to standard output")?
    };
}

/// The same without the newline.
macro_rules! say_raw {
    ($($t:tt)*) => {
        write!(std::io::stdout(), $($t)*).context("cannot write to standard output")?
    };
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(t) = cli.threads
        && let Err(e) = rayon::ThreadPoolBuilder::new().num_threads(t as usize).build_global()
    {
        eprintln!("error: cannot start {t} threads: {e}");
        return ExitCode::FAILURE;
    }
    match execute(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Ctrl-C or SIGTERM (what batch schedulers send before a kill): runs save a
/// checkpoint at the end of the step and stop, sweeps start nothing new, engine
/// runs are stopped. A second one exits at once.
fn on_interrupt_checkpoint() -> anyhow::Result<()> {
    use std::sync::atomic::Ordering;
    ctrlc::set_handler(|| {
        if vibrobed::io::interrupt::INTERRUPTED.swap(true, Ordering::Relaxed) {
            std::process::exit(130);
        }
    })?;
    Ok(())
}

fn execute(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Run { scene, set, out, resume, checkpoint_every, force, allow_unstable_dt, allow_long } => {
            on_interrupt_checkpoint()?;
            let progress = std::io::stderr().is_terminal();
            let (s, out) = match resume {
                Some(dir) => {
                    let opts = RunOptions {
                        out: dir.clone(),
                        force: true,
                        progress,
                        allow_unstable_dt,
                        checkpoint_cycles: checkpoint_every,
                        allow_long,
                        quiet: false,
                    };
                    (vibrobed::run::resume(&dir, &opts)?, dir)
                }
                None => {
                    let scene = Scene::load(scene.as_deref(), &set)?;
                    // What a long run will cost, before it starts.
                    let budget = vibrobed::scene::budget::Budget::of(&scene);
                    if budget.seconds() > 60.0 {
                        eprintln!("estimate: {}", budget.describe());
                    }
                    let out = out.unwrap_or_else(|| default_out_dir(&scene));
                    let opts = RunOptions {
                        out: out.clone(),
                        force,
                        progress,
                        allow_unstable_dt,
                        checkpoint_cycles: checkpoint_every,
                        allow_long,
                        quiet: false,
                    };
                    (run(&scene, &opts)?, out)
                }
            };
            say!("{}: {} discs, {} model, {} steps ({:.1} cycles)", s.name, s.n, s.model, s.steps, s.cycles);
            match (&s.waves_absent, s.waves.wave) {
                (Some(why), _) => say!("heaps: absent ({why})"),
                (None, Some(w)) => {
                    say!(
                        "heaps: {:.2} (wavelength {:.2} d, contrast {:.2}) over {} cycles",
                        w.heaps,
                        w.wavelength,
                        w.contrast,
                        s.sampled_cycles
                    );
                    let f = |c: Option<f64>| c.map_or("n/a".to_string(), |c| format!("{c:+.2}"));
                    say!(
                        "period doubling: {} (h(x) correlation {} at one cycle, {} at two)",
                        if s.waves.period_doubled { "yes, f/2" } else { "no" },
                        f(s.waves.corr_lag1),
                        f(s.waves.corr_lag2)
                    );
                }
                (None, None) => say!("heaps: none measured (no cycles sampled after the transient)"),
            }
            match s.budget_error_rel {
                Some(e) => say!("energy budget error: {e:.2e} of the energy dissipated after the transient"),
                None => say!("energy budget error: absent (nothing was dissipated after the transient)"),
            }
            let both = if s.threads > 1 {
                format!(", both on {:.0} % of the steps", 100.0 * s.steps_on_both_threads)
            } else {
                String::new()
            };
            let threads =
                if s.threads == 1 { "1 thread".to_string() } else { format!("{} threads", s.threads) };
            say!(
                "speed: {:.3e} atom-steps/s on {threads}{both} ({:.1} s)",
                s.atom_steps_per_second,
                s.wall_seconds
            );
            say!("files: {}", out.display());
            Ok(())
        }
        Command::Deck { scene, set, engine, out, force } => {
            let scene = Scene::load(scene.as_deref(), &set)?;
            if !force && ["in.bed", "bed.data", "bed.py", "bed.csv"].iter().any(|f| out.join(f).exists()) {
                anyhow::bail!(
                    "{} already holds a deck: choose another --out, or pass --force to overwrite it",
                    out.display()
                );
            }
            let state = vibrobed::scene::initial::initial_state(&scene)?;
            let deck = write_deck(engine, &scene, &state, &DeckSettings::for_scene(&scene), &out)?;
            let (data, how) = match engine {
                Engine::Lammps => ("bed.data", "lmp -in in.bed".to_string()),
                Engine::Liggghts => ("bed.data", "liggghts -in in.bed".to_string()),
                Engine::Yade => ("bed.csv", format!("{} bed.py", vibrobed::engine::yade_python()?.0)),
            };
            say!(
                "wrote {} and {}; run it with: {how} (in {})",
                deck.display(),
                out.join(data).display(),
                out.display()
            );
            Ok(())
        }
        Command::Xcheck { scene, set, engine, seeds, suite, out, force, junit, summary } => {
            let plan = if scene.is_some() || !set.is_empty() {
                let sc = Scene::load(scene.as_deref(), &set)?;
                let mut command: Vec<String> = scene.iter().map(|p| p.display().to_string()).collect();
                command.extend(set.iter().map(|s| format!("--set {s}")));
                command.push(format!("--seeds {seeds}"));
                let asked = match engine {
                    EngineChoice::All => None,
                    EngineChoice::Lammps => Some(vec![Engine::Lammps]),
                    EngineChoice::Liggghts => Some(vec![Engine::Liggghts]),
                    EngineChoice::Yade => Some(vec![Engine::Yade]),
                };
                if let Some(e) = asked.as_ref() {
                    command.push(format!("--engine {}", e[0].name().to_lowercase()));
                }
                Plan::scene(sc, command.join(" "), asked.as_deref(), seeds)?
            } else {
                Plan::suite(suite.as_deref().unwrap_or("quick"))?
            };
            let out = out.unwrap_or_else(|| match plan.command.as_str() {
                "--suite full" => PathBuf::from("reference/xcheck-full"),
                _ => PathBuf::from(format!(
                    "runs/xcheck-{}-{}",
                    plan.name,
                    chrono::Local::now().format("%Y%m%d-%H%M%S")
                )),
            });
            if out.exists() && !out.is_dir() {
                anyhow::bail!("{} exists and is not a folder: choose another --out", out.display());
            }
            if out.join("REPORT.md").exists() && !force {
                anyhow::bail!(
                    "{} already holds a report: choose another --out, or pass --force to overwrite it",
                    out.display()
                );
            }
            for file in junit.iter().chain(&summary) {
                if file.is_dir() {
                    anyhow::bail!("{}: is a folder; --junit and --summary name files", file.display());
                }
            }
            for (e, why) in plan.cases.iter().flat_map(|c| &c.cannot) {
                say!("not in {}: {why}", e.name());
            }
            // --force over a report: the new one replaces its files, none left beside it.
            if force && out.join("REPORT.md").exists() {
                vibrobed::xcheck::suite::clear_report(&out)?;
            }
            let outcome = run_suite(&plan, &out)?;
            say!("{}", outcome.table);
            say!("report: {}", outcome.report.display());
            let name = format!("vibrobed xcheck {}", plan.command);
            let write = |path: &std::path::Path, text: &str| {
                vibrobed::io::write_atomic(path, text.as_bytes())
                    .with_context(|| format!("cannot write {}", path.display()))
            };
            if let Some(path) = &junit {
                write(path, &outcome.junit(&name)?)?;
                say!("junit: {}", path.display());
            }
            let md = outcome.summary(&name)?;
            if let Some(path) = &summary {
                write(path, &md)?;
            }
            // A CI job's summary page, when the CI offers one.
            if let Some(path) = std::env::var_os("GITHUB_STEP_SUMMARY").filter(|p| !p.is_empty()) {
                use std::io::Write as _;
                std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(&path)
                    .and_then(|mut f| f.write_all(md.as_bytes()))
                    .with_context(|| format!("cannot append to $GITHUB_STEP_SUMMARY ({})", path.display()))?;
            }
            if !outcome.failures.is_empty() {
                anyhow::bail!(
                    "{} cross-check comparison(s) disagree:\n  {}",
                    outcome.failures.len(),
                    outcome.failures.join("\n  ")
                );
            }
            say!("every comparison agrees");
            Ok(())
        }
        Command::Bench { scene, set, cycles, scaling, history } => {
            let one = Scene::load(scene.as_deref(), &set)?;
            // No scene and no keys: every law.
            let scenes = if scene.is_none() && set.is_empty() {
                vibrobed::study::bench::default_scenes(&one)?
            } else {
                vec![one]
            };
            let work = tempfile::tempdir()?;
            let scaling: Vec<usize> = scaling.into_iter().map(|n| n as usize).collect();
            say_raw!("{}", vibrobed::study::bench::bench(&scenes, cycles, &scaling, &history, work.path())?);
            Ok(())
        }
        Command::Sweep { sweep, out, jobs, plan: only_plan, shard, slurm } => {
            use vibrobed::study::sweep::{SLURM_SCRIPT, Shard, SweepOptions, run_sweep, slurm_script};
            let plan = vibrobed::study::sweep::Sweep::load(&sweep)?;
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{}", plan.name)));
            if let Some(count) = slurm {
                let shards = Shard { index: 0, count: count as usize };
                let script = slurm_script(&plan, &sweep, &out, shards)?;
                std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
                let path = out.join(SLURM_SCRIPT);
                match std::fs::read_to_string(&path) {
                    Ok(old) if old != script => anyhow::bail!(
                        "{} exists with other contents: remove it to write a new one",
                        path.display()
                    ),
                    _ => vibrobed::io::write_atomic(&path, script.as_bytes())
                        .with_context(|| format!("cannot write {}", path.display()))?,
                }
                say!(
                    "{}: {} runs in {count} shards; submit with: sbatch {}",
                    plan.name,
                    plan.runs.len(),
                    path.display()
                );
                return Ok(());
            }
            if only_plan {
                let done = vibrobed::study::sweep::done_ids(&plan, &out)?;
                for r in &plan.runs {
                    say!("{} {}", if done.contains(&r.id) { "done   " } else { "pending" }, r.id);
                }
                say!("{}: {} runs, {} done, into {}", plan.name, plan.runs.len(), done.len(), out.display());
                return Ok(());
            }
            let jobs = jobs.map_or_else(rayon::current_num_threads, |j| j as usize);
            let progress = std::io::stderr().is_terminal();
            on_interrupt_checkpoint()?;
            let shard = shard.unwrap_or(Shard::WHOLE);
            let o = run_sweep(&plan, &SweepOptions { progress, shard, ..SweepOptions::new(out, jobs) })?;
            say!(
                "{}: {} runs done now in {:.0} s on {jobs} job(s), {} already done; results in {}",
                plan.name,
                o.ran,
                o.seconds,
                o.skipped,
                o.results.display()
            );
            if !o.errors.is_empty() {
                anyhow::bail!(
                    "{} run(s) failed (run the sweep again to retry them):\n  {}",
                    o.errors.len(),
                    o.errors.join("\n  ")
                );
            }
            Ok(())
        }
        Command::Onset { file, out, jobs } => {
            let onset = vibrobed::study::onset::Onset::load(&file)?;
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("onset-{}", onset.name)));
            let jobs = jobs.map_or_else(rayon::current_num_threads, |j| j as usize);
            let progress = std::io::stderr().is_terminal();
            let opts = vibrobed::study::sweep::SweepOptions {
                progress,
                ..vibrobed::study::sweep::SweepOptions::new(out, jobs)
            };
            on_interrupt_checkpoint()?;
            let o = vibrobed::study::onset::run_onset(&onset, &opts)?;
            for b in &o.brackets {
                let show = |v: Option<f64>| v.map_or("-".to_string(), |v| v.to_string());
                say!(
                    "{}: onset {} in ({}, {}], waves up to {}, none again at {}",
                    b.labels.join(" "),
                    show(b.onset()),
                    show(b.low),
                    show(b.high),
                    show(b.window_end),
                    show(b.next_none)
                );
            }
            say!("{}: {} probes run now, brackets in {}", onset.name, o.ran, o.csv.display());
            if !o.errors.is_empty() {
                anyhow::bail!(
                    "{} probe(s) failed (run again to retry them):\n  {}",
                    o.errors.len(),
                    o.errors.join("\n  ")
                );
            }
            Ok(())
        }
        Command::Paper { sweeps, out, jobs, report_only } => {
            let jobs = jobs.map_or_else(rayon::current_num_threads, |j| j as usize);
            let progress = std::io::stderr().is_terminal();
            if !report_only {
                on_interrupt_checkpoint()?;
            }
            let report = vibrobed::report::paper(&vibrobed::report::PaperOptions {
                sweeps,
                out,
                jobs,
                progress,
                run: !report_only,
            })?;
            say!("report: {}", report.display());
            Ok(())
        }
        Command::Convergence { out, no_lammps, force } => {
            if out.join("REPORT.md").exists() && !force {
                anyhow::bail!(
                    "{} already holds a report: choose another --out, or pass --force to overwrite it",
                    out.display()
                );
            }
            say_raw!("{}", vibrobed::study::convergence::convergence(&out, !no_lammps)?);
            Ok(())
        }
        Command::Scene { scene, set } => {
            say_raw!("{}", Scene::load(scene.as_deref(), &set)?.to_toml());
            Ok(())
        }
    }
}
