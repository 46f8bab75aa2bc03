//! The `vibrobed` command line: it parses and dispatches; the work is the library's.

use anyhow::Context;
use clap::Parser;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use vibrobed::engine::Engine;
use vibrobed::engine::deck::{DeckSettings, write_deck};
use vibrobed::run::{RunOptions, default_out_dir};
use vibrobed::study::sweep::{Shard, SweepOptions};
use vibrobed::xcheck::plan::{Engines, Plan};

mod cli;

use cli::{Cli, Command};

/// A line to standard output; a failed write (a closed pipe, a full disk) is an
/// error that ends the command, not a panic.
macro_rules! say {
    ($($t:tt)*) => {
        writeln!(std::io::stdout(), $($t)*).context("cannot write to standard output")?
    };
}

/// The exit code of a command stopped by an interrupt, whose work the same
/// command goes on with (EX_TEMPFAIL of sysexits.h: "try again").
const INTERRUPTED: u8 = 75;

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // Help and version go to standard output, which may be closed or full.
        Err(e) => {
            if let Err(w) = e.print().and_then(|()| std::io::stdout().flush()) {
                eprintln!("error: cannot write to standard output: {w}");
                return ExitCode::FAILURE;
            }
            return ExitCode::from(e.exit_code() as u8);
        }
    };
    if let Err(e) = vibrobed::sim::force::check_lanes() {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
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
            // Stopped, not failed: the same command goes on (a scheduler's
            // resubmission too), so say it with EX_TEMPFAIL.
            let stopped =
                e.is::<vibrobed::run::Interrupted>() || e.is::<vibrobed::study::sweep::SweepInterrupted>();
            if stopped { ExitCode::from(INTERRUPTED) } else { ExitCode::FAILURE }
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
    let progress = std::io::stderr().is_terminal();
    match command {
        Command::Run { scene, out, resume, checkpoint_every, force, allow_unstable_dt, allow_long } => {
            on_interrupt_checkpoint()?;
            let opts = |out: PathBuf, force: bool| RunOptions {
                progress,
                allow_unstable_dt,
                checkpoint_cycles: checkpoint_every,
                allow_long,
                force,
                ..RunOptions::new(out)
            };
            let (summary, out) = match resume {
                Some(dir) => (vibrobed::run::resume(&dir, &opts(dir.clone(), true))?, dir),
                None => {
                    let scene = scene.load()?;
                    // What a long run will cost, before it starts.
                    let budget = vibrobed::scene::budget::Budget::of(&scene);
                    if budget.seconds() > 60.0 {
                        eprintln!("estimate: {}", budget.describe());
                    }
                    let defaulted = out.is_none();
                    let out = match out {
                        Some(out) => out,
                        None => default_out_dir(&scene)?,
                    };
                    let summary = vibrobed::run::run(&scene, &opts(out.clone(), force));
                    if summary.is_err() && defaulted {
                        // The folder made for it, if the run left it empty.
                        let _ = std::fs::remove_dir(&out);
                    }
                    (summary?, out)
                }
            };
            say!("{summary}");
            say!("files: {}", out.display());
        }
        Command::Deck { scene, engine, out, force } => {
            let scene = scene.load()?;
            vibrobed::io::refuse_overwrite(&out, &Engine::DECK_FILES, "a deck", force)?;
            let state = vibrobed::scene::initial::initial_state(&scene)?;
            engine.can_run(&scene).map_err(anyhow::Error::msg)?;
            vibrobed::engine::deck::clear_decks(&out)?;
            let deck = write_deck(engine, &scene, &state, &DeckSettings::for_scene(&scene), &out)?;
            say!(
                "wrote {} and {}; run it with: {} (in {})",
                deck.display(),
                out.join(engine.data_file()).display(),
                engine.run_hint()?,
                out.display()
            );
        }
        Command::Xcheck { scene, engine, seeds, suite, out, force, junit, summary } => {
            let plan = if scene.given() {
                let mut command: Vec<String> = scene.scene.iter().map(|p| p.display().to_string()).collect();
                command.extend(scene.set.iter().map(|s| format!("--set {s}")));
                command.push(format!("--seeds {seeds}"));
                if let Engines::Only(e) = engine {
                    command.push(format!("--engine {}", e.slug()));
                }
                Plan::scene(scene.load()?, command.join(" "), engine, seeds)?
            } else {
                Plan::suite(suite.as_deref().unwrap_or("quick"))?
            };
            let out = out.unwrap_or_else(|| plan.default_out());
            let files: Vec<&std::path::Path> = junit.iter().chain(&summary).map(PathBuf::as_path).collect();
            vibrobed::xcheck::suite::prepare_out(&out, force, &files)?;
            for (e, why) in plan.cases.iter().flat_map(|c| &c.cannot) {
                say!("not in {}: {why}", e.name());
            }
            let outcome = vibrobed::xcheck::suite::run_suite(&plan, &out)?;
            say!("{}", outcome.table);
            say!("report: {}", outcome.report.display());
            outcome.publish(
                &format!("vibrobed xcheck {}", plan.command),
                junit.as_deref(),
                summary.as_deref(),
            )?;
            if let Some(path) = &junit {
                say!("junit: {}", path.display());
            }
            if !outcome.failures.is_empty() {
                anyhow::bail!(
                    "{} cross-check comparison(s) disagree:\n  {}",
                    outcome.failures.len(),
                    outcome.failures.join("\n  ")
                );
            }
            say!("every comparison agrees");
        }
        Command::Bench { scene, cycles, scaling, history } => {
            // No scene and no keys: every law.
            let scenes = if scene.given() {
                vec![scene.load()?]
            } else {
                vibrobed::study::bench::default_scenes(&scene.load()?)?
            };
            let work = tempfile::tempdir()?;
            let scaling: Vec<usize> = scaling.into_iter().map(|n| n as usize).collect();
            let text = vibrobed::study::bench::bench(&scenes, cycles, &scaling, &history, work.path())?;
            say!("{}", text.trim_end());
        }
        Command::Sweep { sweep, out, jobs, plan: only_plan, shard, slurm } => {
            let plan = vibrobed::study::sweep::Sweep::load(&sweep)?;
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{}", plan.name)));
            if let Some(count) = slurm {
                let path = vibrobed::study::sweep::write_slurm_script(&plan, &sweep, &out, count as usize)?;
                let runs = plan.runs.len();
                let shown = path.to_string_lossy();
                let quoted = shlex::try_quote(&shown).unwrap_or(shown.clone());
                say!("{}: {runs} runs in {count} shards; submit with: sbatch {quoted}", plan.name);
                return Ok(());
            }
            if only_plan {
                say!("{}", vibrobed::study::sweep::plan_listing(&plan, &out)?.trim_end());
                return Ok(());
            }
            on_interrupt_checkpoint()?;
            let shard = shard.unwrap_or(Shard::WHOLE);
            let (jobs, opts) = (jobs.count(), SweepOptions::new(out, jobs.count()));
            let o = vibrobed::study::sweep::run_sweep(&plan, &SweepOptions { progress, shard, ..opts })?;
            say!(
                "{}: {} runs done now in {:.0} s on {jobs} job(s), {} already done; results in {}",
                plan.name,
                o.ran,
                o.seconds,
                o.skipped,
                o.results.display()
            );
            failed("run(s) failed (run the sweep again to retry them)", &o.errors)?;
        }
        Command::Onset { file, out, jobs } => {
            let onset = vibrobed::study::onset_search::Onset::load(&file)?;
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("onset-{}", onset.name)));
            let opts = SweepOptions { progress, ..SweepOptions::new(out, jobs.count()) };
            on_interrupt_checkpoint()?;
            let o = vibrobed::study::onset_search::run_onset(&onset, &opts)?;
            for b in &o.brackets {
                say!("{b}");
            }
            say!("{}: {} probes run now, brackets in {}", onset.name, o.ran, o.csv.display());
            failed("probe(s) failed (run again to retry them)", &o.errors)?;
        }
        Command::Paper { sweeps, out, jobs, report_only } => {
            if !report_only {
                on_interrupt_checkpoint()?;
            }
            let opts = vibrobed::report::PaperOptions {
                sweeps,
                out,
                jobs: jobs.count(),
                progress,
                run: !report_only,
            };
            say!("report: {}", vibrobed::report::paper(&opts)?.display());
        }
        Command::Convergence { out, no_lammps, force } => {
            vibrobed::io::refuse_overwrite(&out, &["REPORT.md"], "a report", force)?;
            say!("{}", vibrobed::study::convergence::convergence(&out, !no_lammps)?.trim_end());
        }
        Command::Scene { scene } => say!("{}", scene.load()?.to_toml().trim_end()),
    }
    Ok(())
}

/// An error listing what failed, if anything did.
fn failed(what: &str, errors: &[String]) -> anyhow::Result<()> {
    if errors.is_empty() {
        return Ok(());
    }
    anyhow::bail!("{} {what}:\n  {}", errors.len(), errors.join("\n  "))
}
