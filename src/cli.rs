//! The command line's arguments (the binary's own module): what `vibrobed`
//! accepts, and the help it prints.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use vibrobed::engine::Engine;
use vibrobed::scene::Scene;
use vibrobed::xcheck::plan::Engines;

#[derive(Parser)]
#[command(
    name = "vibrobed",
    version,
    about = "Vibrated granular beds after Aoki & Akiyama (1996), cross-checked against LAMMPS, LIGGGHTS and Yade"
)]
pub struct Cli {
    /// Worker threads (default: all cores). A run shares its steps between at most two of
    /// them; sweeps spread runs over all. Results are identical for any count.
    #[arg(long, global = true, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub threads: Option<u64>,
    #[command(subcommand)]
    pub command: Command,
}

/// A scene: the embedded Fig. 1 bed, under a scene file and `--set` overrides.
#[derive(Args)]
pub struct SceneArgs {
    /// Scene file (TOML).
    pub scene: Option<PathBuf>,
    /// Override a scene key: --set cycles=2 --set initial.lammps_data=x.data
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl SceneArgs {
    pub fn load(&self) -> anyhow::Result<Scene> {
        Ok(Scene::load(self.scene.as_deref(), &self.set)?)
    }
    pub fn given(&self) -> bool {
        self.scene.is_some() || !self.set.is_empty()
    }
}

/// How many runs at a time.
#[derive(Args)]
pub struct JobsArgs {
    /// Runs at a time (default: one per core).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    jobs: Option<u64>,
}

impl JobsArgs {
    pub fn count(&self) -> usize {
        self.jobs.map_or_else(rayon::current_num_threads, |j| j as usize)
    }
}

#[derive(Subcommand)]
pub enum Command {
    /// Run a scene (the embedded Fig. 1 bed when none is given). Ctrl-C saves a
    /// checkpoint; --resume DIR goes on from it, bit for bit.
    Run {
        #[command(flatten)]
        scene: SceneArgs,
        /// Output folder (default: a new folder under runs/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Go on with the interrupted run in DIR from its checkpoint.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["scene", "set", "out"])]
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
        #[command(flatten)]
        scene: SceneArgs,
        #[arg(long, value_enum)]
        engine: Engine,
        #[arg(long)]
        out: PathBuf,
        /// Overwrite a deck already in the folder.
        #[arg(long)]
        force: bool,
    },
    /// Cross-check native against LAMMPS, LIGGGHTS and Yade: a scene of yours (SCENE.toml
    /// and/or --set), or a suite (default: quick). Writes REPORT.md with its CSV and
    /// figures, prints the agreement table, fails on any disagreement.
    Xcheck {
        /// A scene to cross-check, in every engine that can run it.
        #[command(flatten)]
        scene: SceneArgs,
        /// The engines for a scene: lammps, liggghts, yade, or all that can run it.
        #[arg(long, default_value = "all", conflicts_with = "suite")]
        engine: Engines,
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
        #[command(flatten)]
        scene: SceneArgs,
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
        #[command(flatten)]
        jobs: JobsArgs,
        /// Print the planned runs and what is already done, and run nothing.
        #[arg(long)]
        plan: bool,
        /// Run only shard I of N (I from 0): the runs whose place in the plan is I
        /// modulo N. Shards run as separate processes (on one machine, or on many
        /// sharing OUT) and record into the one OUT/results.csv.
        #[arg(long, value_name = "I/N", conflicts_with = "slurm")]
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
        #[command(flatten)]
        jobs: JobsArgs,
    },
    /// Reproduce the paper: run what is missing of the sweeps in sweeps/paper/ (long:
    /// hours on two cores) and write REPORT.md with its CSVs and PNG plots.
    Paper {
        #[arg(long, default_value = "sweeps/paper")]
        sweeps: PathBuf,
        #[arg(long, default_value = "reference/paper")]
        out: PathBuf,
        #[command(flatten)]
        jobs: JobsArgs,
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
        #[command(flatten)]
        scene: SceneArgs,
    },
}
