//! The speed benchmark: native and LAMMPS on the same deck from the same state,
//! side by side in one process, at one and two threads; then native throughput
//! and memory against N, and where the time goes. Figures are printed and a row
//! per configuration is appended to a CSV, so the history of speed is kept.

use crate::engine::deck::{DeckSettings, write_deck};
use crate::engine::log::loop_time;
use crate::engine::{Engine, Launch, run_deck_with};
use crate::physics::state::State;
use crate::scene::Scene;
use crate::scene::initial::equilibrated;
use crate::sim::integrator::{SKIN, Simulation, Timings};
use anyhow::Context;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;
use std::time::Instant;

/// Repeats of each timed configuration.
const REPEATS: usize = 5;

#[derive(Debug, Clone)]
pub struct Measurement {
    pub code: String,
    pub config: String,
    pub threads: usize,
    pub n: usize,
    pub steps: u64,
    pub seconds: f64,
}

impl Measurement {
    pub fn rate(&self) -> f64 {
        self.n as f64 * self.steps as f64 / self.seconds
    }
}

/// Native run of `steps` from `lab` on a pool of `threads`; returns the seconds
/// of the step loop (with the energy ledger, as a run books it) and the profile.
/// `block` steps go uninterrupted at a time (fused; 1 attributes the time of each
/// part of a step to that part).
pub fn time_native(
    scene: &Scene,
    lab: &State,
    steps: u64,
    threads: usize,
    block: u64,
) -> anyhow::Result<(f64, Timings, usize)> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    pool.install(|| {
        let mut sim = Simulation::new(scene.setup(), &lab)?;
        sim.profile = Some(Timings::default());
        // Both threads on every block: this measures what two threads do (a run
        // drops to one while the second core is busy elsewhere, see `team::Pace`).
        sim.pace = crate::sim::team::Pace::pinned();
        let block = block.clamp(1, steps.max(1));
        let t = Instant::now();
        for _ in 0..steps / block {
            sim.advance(block)?;
        }
        sim.advance(steps % block)?;
        let seconds = t.elapsed().as_secs_f64();
        Ok((seconds, sim.profile.unwrap_or_default(), sim.memory_bytes()))
    })
}

/// LAMMPS's own loop time for the same deck under a launch configuration.
pub fn time_lammps(
    scene: &Scene,
    lab: &State,
    steps: u64,
    launch: &Launch,
    dir: &Path,
) -> anyhow::Result<f64> {
    let settings =
        DeckSettings { steps, skin: SKIN, dump_every: steps, thermo_every: steps, sort_atoms: true };
    let deck = write_deck(Engine::Lammps, scene, lab, &settings, dir)?;
    run_deck_with(Engine::Lammps, &deck, launch)?;
    let log = std::fs::read_to_string(dir.join("log.txt"))?;
    loop_time(&log).context("no `Loop time` in the LAMMPS log")
}

/// The whole benchmark; returns the report text and appends to `history_csv`.
pub fn bench(
    scene: &Scene,
    cycles: u64,
    scaling: &[usize],
    history_csv: &Path,
    work: &Path,
) -> anyhow::Result<String> {
    let mut out = String::new();
    let lab = equilibrated(scene, 5)?;
    let steps = cycles * scene.steps_per_cycle;
    // As a run goes: uninterrupted between its density samples.
    let run_block = scene.output.density_every;
    let n = scene.n;
    let configs: [(&str, usize, Launch); 4] = [
        ("plain, 1 process", 1, Launch::default()),
        (
            "OPENMP styles, 1 thread",
            1,
            Launch {
                args: vec!["-sf".into(), "omp".into(), "-pk".into(), "omp".into(), "1".into()],
                ..Launch::default()
            },
        ),
        (
            "OPENMP styles, 2 threads",
            2,
            Launch {
                args: vec!["-sf".into(), "omp".into(), "-pk".into(), "omp".into(), "2".into()],
                omp_threads: 2,
                mpi_ranks: 1,
            },
        ),
        ("MPI, 2 processes", 2, Launch { mpi_ranks: 2, ..Launch::default() }),
    ];
    // Best of REPEATS rounds, each round timing every configuration of both codes
    // in turn: the machine is shared, its load drifts over minutes, and the
    // fastest repeat of each is the one least disturbed.
    let mut rows: Vec<Measurement> = [1, 2]
        .into_iter()
        .map(|threads| Measurement {
            code: "vibrobed".into(),
            config: format!("native, {threads} thread(s)"),
            threads,
            n,
            steps,
            seconds: f64::INFINITY,
        })
        .chain(configs.iter().map(|(config, threads, _)| Measurement {
            code: "LAMMPS".into(),
            config: config.to_string(),
            threads: *threads,
            n,
            steps,
            seconds: f64::INFINITY,
        }))
        .collect();
    for _ in 0..REPEATS {
        for (k, row) in rows.iter_mut().enumerate() {
            let seconds = match k.checked_sub(2) {
                None => time_native(scene, &lab, steps, row.threads, run_block)?.0,
                Some(i) => time_lammps(scene, &lab, steps, &configs[i].2, &work.join(format!("lammps-{i}")))?,
            };
            row.seconds = row.seconds.min(seconds);
        }
    }
    let best = |code: &str, threads: usize| {
        rows.iter()
            .filter(|r| r.code == code && r.threads == threads)
            .map(Measurement::rate)
            .fold(0.0, f64::max)
    };
    let _ = writeln!(
        out,
        "Bed: {} ({} discs, {} model, W = {}), {} steps from an equilibrated state, same deck for both \
         codes; best of {REPEATS} rounds over all configurations. LAMMPS times are its own loop times.\n",
        scene.name,
        n,
        scene.model.name(),
        scene.width,
        steps
    );
    let _ =
        writeln!(out, "| code | configuration | threads | atom-steps/s | seconds |\n|---|---|---|---|---|");
    for r in &rows {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.3e} | {:.2} |",
            r.code,
            r.config,
            r.threads,
            r.rate(),
            r.seconds
        );
    }
    let (r1, r2) = (best("vibrobed", 1) / best("LAMMPS", 1), best("vibrobed", 2) / best("LAMMPS", 2));
    let _ = writeln!(out, "\nRatio, one thread (native / best LAMMPS on one thread): **{r1:.1}x**");
    let _ = writeln!(out, "Ratio, two threads (native / best LAMMPS on two threads): **{r2:.1}x**\n");

    // Where the time goes, one thread, each part of the step on its own (unfused).
    let (seconds, p, _) = time_native(scene, &lab, steps, 1, 1)?;
    let part = |d: std::time::Duration| 100.0 * d.as_secs_f64() / seconds;
    let _ = writeln!(
        out,
        "Native time per part of the step (one thread): forces with the final kick {:.0} %, kick + drift \
         with the first ledger half {:.0} %, neighbour list {:.0} %.\n",
        part(p.forces),
        part(p.kick_drift),
        part(p.neighbours)
    );

    let best_of = |f: &mut dyn FnMut() -> anyhow::Result<f64>| -> anyhow::Result<f64> {
        let mut best = f64::INFINITY;
        for _ in 0..REPEATS {
            best = best.min(f()?);
        }
        Ok(best)
    };
    // Cost against N: widen the bed at the Fig. 1 depth (N / W = 9.8).
    let _ = writeln!(
        out,
        "| N | W | atom-steps/s, 1 thread | atom-steps/s, 2 threads | bytes per disc |\n|---|---|---|---|---|"
    );
    for &m in scaling {
        let mut s = scene.clone();
        s.n = m;
        s.width = (m as f64 / 9.8).max(10.0);
        let lab = equilibrated(&s, 1)?;
        let steps = (3_000_000 / m as u64).clamp(200, 5000);
        let bytes = time_native(&s, &lab, steps, 1, run_block)?.2;
        let a = best_of(&mut || Ok(time_native(&s, &lab, steps, 1, run_block)?.0))?;
        let b = best_of(&mut || Ok(time_native(&s, &lab, steps, 2, run_block)?.0))?;
        let _ = writeln!(
            out,
            "| {m} | {:.0} | {:.3e} | {:.3e} | {:.0} |",
            s.width,
            m as f64 * steps as f64 / a,
            m as f64 * steps as f64 / b,
            bytes as f64 / m as f64
        );
    }

    let new = !history_csv.exists();
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(history_csv)?;
    if new {
        writeln!(
            f,
            "date,git,machine_cores,lammps,code,configuration,threads,n,steps,atom_steps_per_second"
        )?;
    }
    let date = chrono::Local::now().format("%Y-%m-%d %H:%M").to_string();
    let cores = std::thread::available_parallelism().map(|c| c.get()).unwrap_or(1);
    let lammps = Engine::Lammps.version().unwrap_or_default().replace(',', " ");
    for r in &rows {
        writeln!(
            f,
            "{date},{},{cores},{lammps},{},{},{},{},{},{:.0}",
            env!("VIBROBED_GIT_COMMIT"),
            r.code,
            r.config,
            r.threads,
            r.n,
            r.steps,
            r.rate()
        )?;
    }
    // The processor, where the system names it (Linux).
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| {
            info.lines().find_map(|l| {
                l.strip_prefix("model name")
                    .and_then(|r| r.split_once(':'))
                    .map(|(_, m)| m.trim().to_string())
            })
        })
        .unwrap_or_else(|| "processor not named".to_string());
    let _ = writeln!(
        out,
        "\nMachine: {cores} cores ({cpu}); {lammps}; vibrobed git {}. History: {}",
        env!("VIBROBED_GIT_COMMIT"),
        history_csv.display()
    );
    Ok(out)
}
