//! The speed benchmark: native and LAMMPS on the same deck from the same state,
//! side by side in one process, at one and two threads; then native throughput
//! and memory against N, and where the time goes. Figures are printed and a row
//! per configuration is appended to a CSV, so the history of speed is kept.

use crate::engine::deck::{DeckSettings, write_deck};
use crate::engine::log::loop_time;
use crate::engine::{Engine, Launch, run_deck_with};
use crate::io::lammps_data;
use crate::physics::state::State;
use crate::run::{RunOptions, run};
use crate::scene::initial::equilibrated;
use crate::scene::{Layer, Scene};
use crate::sim::integrator::{SKIN, Simulation, Timings};
use anyhow::Context;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// Cycles between a timed run's checkpoints: `vibrobed run`'s default.
const RUN_CHECKPOINT_CYCLES: u64 = 10;

/// Repeats of each timed configuration.
const REPEATS: usize = 5;

/// Most cycles a bed of the cost-against-N table is timed for in a round, which
/// bounds what a round of a small bed costs.
const MAX_SCALING_CYCLES: usize = 100;

/// Cycles every bed is run from its lattice before it is timed, the scaling
/// table's too, so that beds of every N are timed alike.
const SETTLE_CYCLES: u64 = 5;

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
        let mut sim = Simulation::new(scene.setup(), lab)?;
        sim.profile = Some(Timings::default());
        // Both threads on every block: this measures what two threads do (a run
        // drops to one while the second core is busy elsewhere, see `sim::pace::Pace`).
        sim.pace = crate::sim::pace::Pace::pinned();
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

/// The scene a run is timed with (see [`time_run`]): `scene` from `lab`, written
/// as its data file into `dir`, for `steps`.
///
/// Its transient is cut to none, so that every observer samples from the first
/// step, as in every cycle of a run past its transient. Its snapshots are left
/// out: a run takes them in its last cycles only (2 of the Fig. 1 scene's 50),
/// where a timed run of a cycle would take them in every cycle.
pub fn run_scene(scene: &Scene, lab: &State, steps: u64, dir: &Path) -> anyhow::Result<Scene> {
    std::fs::create_dir_all(dir)?;
    let data = dir.join("bed.data");
    let (lo, hi) = lab.y_range();
    std::fs::write(&data, lammps_data::render(lab, (0.0, scene.width), (lo - 1.0, hi + 1.0), "bench bed"))?;
    let cycles = steps / scene.steps_per_cycle;
    let sets = [
        format!("initial.lammps_data={}", data.display()),
        format!("cycles={cycles}"),
        "output.transient_cycles=0".to_string(),
        "output.snapshot_cycles=0".to_string(),
    ];
    let layers = [
        Layer::default_scene(),
        Layer::parse("bench", dir, &scene.to_toml())?,
        Layer::from_overrides(&sets)?,
    ];
    Ok(Scene::resolve(&layers)?)
}

/// A run of `timed` (from [`run_scene`]) as `vibrobed run` goes, with its
/// observers and checkpoints, into `dir`, on a pool of `threads`: the seconds it
/// reports for its steps, and the share of them both threads ran.
pub fn time_run(timed: &Scene, threads: usize, dir: &Path) -> anyhow::Result<(f64, f64)> {
    let opts = RunOptions {
        force: true,
        checkpoint_cycles: RUN_CHECKPOINT_CYCLES,
        quiet: true,
        ..RunOptions::new(dir.join("run"))
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let summary = pool.install(|| run(timed, &opts))?;
    Ok((summary.wall_seconds, summary.steps_on_both_threads))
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

/// The configurations LAMMPS is timed in: its best at each thread count is the
/// one native is measured against.
fn lammps_configs() -> [(&'static str, usize, Launch); 4] {
    let omp = |threads: usize| Launch {
        args: vec!["-sf".into(), "omp".into(), "-pk".into(), "omp".into(), threads.to_string()],
        omp_threads: threads,
        mpi_ranks: 1,
    };
    [
        ("plain, 1 process", 1, Launch::default()),
        ("OPENMP styles, 1 thread", 1, omp(1)),
        ("OPENMP styles, 2 threads", 2, omp(2)),
        ("MPI, 2 processes", 2, Launch { mpi_ranks: 2, ..Launch::default() }),
    ]
}

/// The scenes `vibrobed bench` times when given none: every law on the Fig. 1 bed,
/// wca in the lab frame as the paper runs it, the granular laws in the container
/// frame, where LAMMPS holds its walls still, and the linear law with friction
/// (mu = 0.5, the default kt).
pub fn default_scenes(base: &Scene) -> anyhow::Result<Vec<Scene>> {
    let mut scenes = vec![base.clone()];
    for sets in [&["model=hooke"][..], &["model=hertz"], &["model=hooke", "friction=0.5"]] {
        let sets: Vec<String> = sets.iter().chain(&["frame=container"]).map(|s| s.to_string()).collect();
        scenes.push(Scene::load(None, &sets)?);
    }
    Ok(scenes)
}

/// A bench row's law: the model, and whether it has friction.
fn law(scene: &Scene) -> String {
    match scene.friction {
        Some(_) => format!("{}+friction", scene.model.name()),
        None => scene.model.name().to_string(),
    }
}

/// The code column of a timed `vibrobed run` (the core loop's is "vibrobed").
const RUN: &str = "vibrobed run";

/// One law timed side by side: every configuration of both codes, each round.
struct SideBySide {
    rows: Vec<Measurement>,
    /// Per round, each row's rate.
    rounds: Vec<Vec<f64>>,
    /// Per round, the share of the two-thread run's steps that both threads ran:
    /// the rest ran on one, where `sim::pace::Pace` found the second core slower.
    run_on_both: Vec<f64>,
}

impl SideBySide {
    /// Best of `rounds` rounds, each timing every configuration of both codes in
    /// turn: the machine is shared, its load drifts over minutes, and the fastest
    /// repeat of each is the one least disturbed.
    fn measure(scene: &Scene, lab: &State, cycles: u64, rounds: usize, work: &Path) -> anyhow::Result<Self> {
        let steps = cycles * scene.steps_per_cycle;
        // As a run goes: uninterrupted between its density samples.
        let run_block = scene.output.density_every;
        let configs = lammps_configs();
        let row = |code: &str, config: String, threads: usize| Measurement {
            code: code.into(),
            config,
            threads,
            n: scene.n,
            steps,
            seconds: f64::INFINITY,
        };
        let mut rows: Vec<Measurement> = [1, 2]
            .into_iter()
            .map(|t| row("vibrobed", format!("native, {t} thread(s)"), t))
            .chain([1, 2].map(|t| row(RUN, format!("run with its observers, {t} thread(s)"), t)))
            .chain(configs.iter().map(|(config, t, _)| row("LAMMPS", config.to_string(), *t)))
            .collect();
        let run_dir = work.join("run");
        let timed_run = run_scene(scene, lab, steps, &run_dir)?;
        let (mut timed, mut run_on_both) = (Vec::new(), Vec::new());
        for _ in 0..rounds {
            let mut round = vec![0.0; rows.len()];
            for (k, r) in rows.iter_mut().enumerate() {
                let seconds = match k.checked_sub(4) {
                    None if k < 2 => time_native(scene, lab, steps, r.threads, run_block)?.0,
                    None => {
                        let (seconds, both) = time_run(&timed_run, r.threads, &run_dir)?;
                        if r.threads > 1 {
                            run_on_both.push(both);
                        }
                        seconds
                    }
                    Some(i) => {
                        time_lammps(scene, lab, steps, &configs[i].2, &work.join(format!("lammps-{i}")))?
                    }
                };
                r.seconds = r.seconds.min(seconds);
                round[k] = r.n as f64 * steps as f64 / seconds;
            }
            timed.push(round);
        }
        Ok(SideBySide { rows, rounds: timed, run_on_both })
    }

    /// The best rate of `code` at `threads`, over all rounds or in one.
    fn best_of(&self, code: &str, threads: usize, round: Option<&[f64]>) -> f64 {
        self.rows
            .iter()
            .enumerate()
            .filter(|(_, r)| r.code == code && r.threads == threads)
            .map(|(k, r)| round.map_or_else(|| r.rate(), |rates| rates[k]))
            .fold(0.0, f64::max)
    }

    fn best(&self, code: &str, threads: usize) -> f64 {
        self.best_of(code, threads, None)
    }

    /// `code`'s best over `against`'s best at `threads`, and the median and range
    /// of the same ratio within each round (the median is what a shared machine
    /// cannot flatter by one quiet round).
    fn ratio_of(&self, code: &str, against: &str, threads: usize) -> Ratio {
        let mut per_round: Vec<f64> = self
            .rounds
            .iter()
            .map(|r| self.best_of(code, threads, Some(r)) / self.best_of(against, threads, Some(r)))
            .collect();
        per_round.sort_by(f64::total_cmp);
        let m = per_round.len();
        let median =
            if m % 2 == 1 { per_round[m / 2] } else { 0.5 * (per_round[m / 2 - 1] + per_round[m / 2]) };
        Ratio {
            best: self.best(code, threads) / self.best(against, threads),
            median,
            lo: per_round[0],
            hi: per_round[m - 1],
        }
    }

    /// Native's best over LAMMPS's best at `threads`, and the rounds' range.
    fn ratio(&self, threads: usize) -> Ratio {
        self.ratio_of("vibrobed", "LAMMPS", threads)
    }

    /// A timed run's best over the core loop's best at `threads`, and the rounds' range.
    fn run_share(&self, threads: usize) -> Ratio {
        self.ratio_of(RUN, "vibrobed", threads)
    }
}

/// A ratio of two codes' rates: of their best rounds, and the median and range
/// of the ratios within each round.
struct Ratio {
    best: f64,
    median: f64,
    lo: f64,
    hi: f64,
}

/// The history's columns; a file with others is not appended to.
const HISTORY_HEADER: [&str; 13] = [
    "date",
    "git",
    "machine_cores",
    "processor",
    "lammps",
    "model",
    "frame",
    "code",
    "configuration",
    "threads",
    "n",
    "steps",
    "atom_steps_per_second",
];

/// Whether the history is ours to append to: absent, empty, or with our header.
fn check_history(history_csv: &Path) -> anyhow::Result<()> {
    if let Ok(text) = std::fs::read_to_string(history_csv) {
        let header = text.lines().next().unwrap_or("");
        anyhow::ensure!(
            text.is_empty() || header == HISTORY_HEADER.join(","),
            "{}: its header is `{header}`, not `{}`; give another --history file (this one is \
             left as it is; histories from before 2026-12-18 lack the processor column)",
            history_csv.display(),
            HISTORY_HEADER.join(",")
        );
    }
    Ok(())
}

/// Append the rows of one law to the history, after checking that its header is ours.
fn append_history(history_csv: &Path, scene: &Scene, rows: &[Measurement]) -> anyhow::Result<()> {
    check_history(history_csv)?;
    let new = std::fs::metadata(history_csv).map(|m| m.len() == 0).unwrap_or(true);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(history_csv)
        .with_context(|| format!("cannot open {}", history_csv.display()))?;
    let mut w = csv::Writer::from_writer(file);
    if new {
        w.write_record(HISTORY_HEADER)?;
    }
    let date = chrono::Local::now().format("%Y-%m-%d %H:%M").to_string();
    let lammps = lammps_version().to_string();
    let processor = processor();
    for r in rows {
        w.write_record([
            date.clone(),
            env!("VIBROBED_GIT_COMMIT").to_string(),
            cores().to_string(),
            processor.clone(),
            lammps.clone(),
            law(scene).to_string(),
            scene.frame.name().to_string(),
            r.code.clone(),
            r.config.clone(),
            r.threads.to_string(),
            r.n.to_string(),
            r.steps.to_string(),
            format!("{:.0}", r.rate()),
        ])?;
    }
    w.flush()?;
    Ok(())
}

/// The processor, where the system names it (Linux), and the vector units the
/// force pass uses on it: rows from different machines differ by both.
fn processor() -> String {
    let name = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| {
            info.lines().find_map(|l| {
                l.strip_prefix("model name")
                    .and_then(|r| r.split_once(':'))
                    .map(|(_, m)| m.trim().to_string())
            })
        })
        .unwrap_or_else(|| "processor not named".to_string());
    format!("{name}, lanes {}", crate::sim::force::vector_units())
}

fn cores() -> usize {
    std::thread::available_parallelism().map(|c| c.get()).unwrap_or(1)
}

/// The whole benchmark over `scenes` (one per law by default); returns the report
/// text and appends to `history_csv`. The scaling table is of the first scene.
pub fn bench(
    scenes: &[Scene],
    cycles: u64,
    scaling: &[usize],
    history_csv: &Path,
    work: &Path,
) -> anyhow::Result<String> {
    // Refused before any is timed, not after minutes of it.
    check_history(history_csv)?;
    let mut out = String::new();
    let mut summary = String::from(
        "| law | frame | native 1 | best LAMMPS 1 | ratio 1: best, median (rounds) | native 2 | best LAMMPS 2 | \
         ratio 2: best, median (rounds) |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut runs = String::from(
        "A run with its observers (`vibrobed run`, from the same bed, with no transient), against the core \
         loop in the same rounds:\n\n| law | frame | run 1 | % of native 1 (rounds) | run 2 | % of native 2 \
         (rounds) | run 2 on both threads |\n|---|---|---|---|---|---|---|\n",
    );
    for scene in scenes {
        let _ = write!(runs, "| {} | {} |", law(scene), scene.frame.name());
        let lab = equilibrated(scene, SETTLE_CYCLES)?;
        let steps = cycles * scene.steps_per_cycle;
        let side = SideBySide::measure(scene, &lab, cycles, REPEATS, work)?;
        let _ = writeln!(
            out,
            "## {} ({} frame)\n\nBed: {} ({} discs, W = {}), {} steps from an equilibrated state, same deck \
             for both codes; best of {REPEATS} rounds over all configurations. LAMMPS times are its own \
             loop times.\n",
            law(scene),
            scene.frame.name(),
            scene.name,
            scene.n,
            scene.width,
            steps
        );
        let _ = writeln!(
            out,
            "| code | configuration | threads | atom-steps/s | seconds |\n|---|---|---|---|---|"
        );
        for r in &side.rows {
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
        // Two decimals: a ratio of 5.96 must not read as a target of 6x met.
        let (one, two) = (side.ratio(1), side.ratio(2));
        out.push('\n');
        for (on, r) in [("one thread", &one), ("two threads", &two)] {
            let _ = writeln!(
                out,
                "Ratio, {on} (native / best LAMMPS on {on}): **{:.2}x** best over best, median of the rounds' \
                 ratios {:.2}x (rounds {:.2}-{:.2})",
                r.best, r.median, r.lo, r.hi
            );
        }
        for (t, on) in [(1, "one thread"), (2, "two threads")] {
            let r = side.run_share(t);
            let (rate, share, lo, hi) = (side.best(RUN, t), 100.0 * r.best, 100.0 * r.lo, 100.0 * r.hi);
            let _ = writeln!(
                out,
                "A run with its observers on {on} (`vibrobed run` from the same bed, no transient): {rate:.3e}, \
                 **{share:.1} %** of the core loop's best (rounds {lo:.1}-{hi:.1} %)"
            );
            let _ = write!(runs, " {rate:.3e} | **{share:.1} %** ({lo:.1}-{hi:.1}) |");
        }
        let on_both = |f: fn(f64, f64) -> f64, start| 100.0 * side.run_on_both.iter().copied().fold(start, f);
        let (lo, hi) = (on_both(f64::min, f64::INFINITY), on_both(f64::max, 0.0));
        let _ = writeln!(
            out,
            "The two-thread run ran {lo:.1}-{hi:.1} % of its steps on both threads over the rounds (the rest on \
             one, where it found the second core slower; the core loop always runs both)."
        );
        let _ = write!(runs, " {lo:.1}-{hi:.1} % |");
        runs.push('\n');
        out.push('\n');
        let _ = writeln!(
            summary,
            "| {} | {} | {:.3e} | {:.3e} | **{:.2}x**, median {:.2}x ({:.2}-{:.2}) | {:.3e} | {:.3e} | **{:.2}x**, \
             median {:.2}x ({:.2}-{:.2}) |",
            law(scene),
            scene.frame.name(),
            side.best("vibrobed", 1),
            side.best("LAMMPS", 1),
            one.best,
            one.median,
            one.lo,
            one.hi,
            side.best("vibrobed", 2),
            side.best("LAMMPS", 2),
            two.best,
            two.median,
            two.lo,
            two.hi,
        );

        // Where the time goes, one thread, each part of the step on its own (unfused).
        let (seconds, p, _) = time_native(scene, &lab, steps, 1, 1)?;
        let part = |d: std::time::Duration| 100.0 * d.as_secs_f64() / seconds;
        let _ = writeln!(
            out,
            "Native time per part of the step (one thread): forces with the final kick {:.0} %, kick + \
             drift with the first ledger half {:.0} %, neighbour list {:.0} %.\n",
            part(p.forces),
            part(p.kick_drift),
            part(p.neighbours)
        );
        append_history(history_csv, scene, &side.rows)?;
    }
    out = format!("# Speed, native against LAMMPS\n\n{summary}\n{runs}\n{out}");

    // Cost against N: widen the first bed at the Fig. 1 depth (N / W = 9.8).
    let scene = &scenes[0];
    let run_block = scene.output.density_every;
    let _ = writeln!(
        out,
        "## Cost against N ({})\n\nEach round times every bed in turn, for about as many atom-steps as \
         the largest bed's one cycle; best of {REPEATS} rounds. The bytes are those the simulation \
         holds at the end of a round: its arrays grow to the most the round has needed.\n",
        law(scene)
    );
    let beds = scaling
        .iter()
        .map(|&m| {
            let mut s = scene.clone();
            s.n = m;
            s.width = (m as f64 / 9.8).max(10.0);
            let lab = equilibrated(&s, SETTLE_CYCLES)?;
            Ok((s, lab))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    // Whole cycles at every N: the impact at a cycle's start builds the list
    // most, and the first 200 steps of the bed of 10^5 ran at 3.6 x 10^7 against
    // 4.3-4.6 x 10^7 over the whole cycle. And about as many atom-steps for every
    // bed as for the largest's one cycle, up to MAX_SCALING_CYCLES: the best of
    // five short rounds finds a quieter moment of the machine than the best of
    // five long ones (rounds of 0.15 s of the Fig. 1 bed ran 25-31 us a step
    // within a minute), which would favour the small beds.
    let largest = beds.iter().map(|(s, _)| s.n).max().unwrap_or(1);
    let steps_of = |n: usize| scene.steps_per_cycle * largest.div_ceil(n).min(MAX_SCALING_CYCLES) as u64;
    // Each round times every bed in turn, as `SideBySide` does the codes: the
    // machine's load drifts over minutes, and beds timed one after another
    // would compare one minute's machine with another's. The memory is the
    // same at one and two threads, and in every round of the same length.
    let mut best = vec![[f64::INFINITY; 2]; beds.len()];
    let mut bytes = vec![0; beds.len()];
    for _ in 0..REPEATS {
        for (k, (s, lab)) in beds.iter().enumerate() {
            for threads in [1, 2] {
                let (seconds, _, held) = time_native(s, lab, steps_of(s.n), threads, run_block)?;
                best[k][threads - 1] = best[k][threads - 1].min(seconds);
                if threads == 1 {
                    bytes[k] = held;
                }
            }
        }
    }
    let _ = writeln!(
        out,
        "| N | W | cycles a round | atom-steps/s, 1 thread | atom-steps/s, 2 threads | bytes per disc |\n\
         |---|---|---|---|---|---|"
    );
    for ((s, _), (seconds, held)) in beds.iter().zip(best.iter().zip(&bytes)) {
        let steps = steps_of(s.n);
        let rate = |seconds: f64| s.n as f64 * steps as f64 / seconds;
        let _ = writeln!(
            out,
            "| {} | {:.0} | {} | {:.3e} | {:.3e} | {:.0} |",
            s.n,
            s.width,
            steps / scene.steps_per_cycle,
            rate(seconds[0]),
            rate(seconds[1]),
            *held as f64 / s.n as f64
        );
    }

    let _ = writeln!(
        out,
        "\nMachine: {} cores ({}); {}; vibrobed git {}. History: {}",
        cores(),
        processor(),
        lammps_version(),
        env!("VIBROBED_GIT_COMMIT"),
        history_csv.display()
    );
    Ok(out)
}

/// LAMMPS's version line, asked of the engine (a subprocess) once per run.
fn lammps_version() -> &'static str {
    static VERSION: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    VERSION.get_or_init(|| Engine::Lammps.version().unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    /// The timed run steps the bench's own bed (not the scene's lattice) for the
    /// same steps as the core loop: its final state is the core loop's, bit for bit.
    #[test]
    fn a_timed_run_steps_the_same_bed_as_the_core_loop() {
        let scene = Scene::load(None, &["n=300".into(), "width=31".into()]).unwrap();
        let lab = equilibrated(&scene, 1).unwrap();
        let steps = 2 * scene.steps_per_cycle;
        let dir = tempfile::tempdir().unwrap();
        let timed = run_scene(&scene, &lab, steps, dir.path()).unwrap();
        let (seconds, _) = time_run(&timed, 1, dir.path()).unwrap();
        assert!(seconds.is_finite() && seconds > 0.0, "{seconds}");

        let mut sim = Simulation::new(scene.setup(), &lab).unwrap();
        sim.advance(steps).unwrap();
        let want = sim.lab_state();
        let at: HashMap<u64, usize> = want.id.iter().enumerate().map(|(k, id)| (*id, k)).collect();
        let got = crate::io::dump::read(&dir.path().join("run/final.lammpstrj")).unwrap();
        let last = got.last().unwrap();
        assert_eq!(last.step, steps);
        assert_eq!(last.id.len(), want.id.len());
        for (id, x) in last.id.iter().zip(&last.x) {
            assert_eq!(*x, want.x[at[id]], "disc {id}");
        }
    }
}
