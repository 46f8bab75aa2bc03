//! Nothing lost, nothing contradictory: one writer per folder, checked
//! checkpoints, folders written whole, interrupts that save, sharded sweeps.
//! Every test goes through the real binary, the concurrent ones with real
//! concurrent processes.

mod common;

use common::{signal, spawn, text, vibrobed, wait_until};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Whether the lock file at `path` names process `pid` as its holder.
fn held_by(path: &Path, pid: u32) -> bool {
    std::fs::read_to_string(path).is_ok_and(|t| t.trim() == pid.to_string())
}

const BED: &[&str] =
    &["--set", "cycles=30", "--set", "n=600", "--set", "width=60", "--checkpoint-every", "1"];
const COMPARED: &[&str] = &[
    "thermo.csv",
    "density.csv",
    "surface.csv",
    "final.lammpstrj",
    "snapshots.lammpstrj",
    "trajectory.lammpstrj",
];
const DUMPS: &[&str] = &["--set", "output.dump_every=250"];

fn assert_same_results(a: &Path, b: &Path) {
    for f in COMPARED {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert!(x == y, "{f} differs between {} and {}", a.display(), b.display());
    }
    assert!(!b.join("checkpoint.bin").exists(), "a finished run leaves no checkpoint");
    let partial = b.with_file_name(format!(".{}.partial", b.file_name().unwrap().to_string_lossy()));
    assert!(!partial.exists(), "a finished run leaves no working folder");
}

/// The bed with friction: its checkpoints carry rotation and springs.
const FRICTION: &[&str] =
    &["--set", "model=hooke", "--set", "k=2e4", "--set", "friction=0.5", "--set", "accel=2"];

fn whole_run(dir: &Path) -> PathBuf {
    whole_run_with(dir, &[])
}

fn whole_run_with(dir: &Path, extra: &[&str]) -> PathBuf {
    let o = vibrobed(&[&["run", "--out", "whole"], BED, DUMPS, extra].concat(), dir);
    assert!(o.status.success(), "{}", text(&o));
    dir.join("whole")
}

/// The bed run into `dir/cut`, stopped by `how` once its first checkpoint is written.
fn cut_run(dir: &Path, how: &str) -> Output {
    cut_run_with(dir, how, &[])
}

fn cut_run_with(dir: &Path, how: &str, extra: &[&str]) -> Output {
    let child = spawn(&[&["run", "--out", "cut"], BED, DUMPS, extra].concat(), dir);
    wait_until("a checkpoint", || dir.join(".cut.partial/checkpoint.bin").exists());
    signal(&child, how);
    let out = child.wait_with_output().unwrap();
    assert!(!dir.join("cut").exists(), "the run must be cut before its end for the test to mean anything");
    out
}

#[test]
fn two_runs_into_one_folder_one_wins_and_the_folder_agrees_with_itself() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let first = spawn(&["run", "--set", "cycles=12", "--set", "seed=1", "--out", "same"], d);
    wait_until("the first run's lock", || held_by(&d.join(".same.partial/.lock"), first.id()));
    let second =
        vibrobed(&["run", "--set", "cycles=6", "--set", "seed=2", "--set", "n=1000", "--out", "same"], d);
    assert!(!second.status.success() && text(&second).contains("is being written by"), "{}", text(&second));
    let first = first.wait_with_output().unwrap();
    assert!(first.status.success(), "{}", text(&first));
    let scene = std::fs::read_to_string(d.join("same/scene.toml")).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("same/summary.json")).unwrap()).unwrap();
    assert!(scene.contains("seed = 1\n") && scene.contains("n = 1470\n"), "{scene}");
    assert_eq!((summary["seed"].as_u64(), summary["n"].as_u64()), (Some(1), Some(1470)));
    // A lock file naming a live process (pid 1) without an OS lock blocks nothing.
    std::fs::create_dir(d.join(".other.partial")).unwrap();
    std::fs::write(d.join(".other.partial/.lock"), "1").unwrap();
    let o = vibrobed(&["run", "--set", "cycles=1", "--out", "other"], d);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn two_resumes_of_one_run_one_wins() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    cut_run(d, "KILL");
    let first = spawn(&["run", "--resume", "cut"], d);
    wait_until("the resume's lock", || held_by(&d.join(".cut.partial/.lock"), first.id()));
    let second = vibrobed(&["run", "--resume", "cut"], d);
    assert!(!second.status.success() && text(&second).contains("is being written by"), "{}", text(&second));
    assert!(first.wait_with_output().unwrap().status.success());
    assert_same_results(&whole_run(d), &d.join("cut"));
}

#[test]
fn sigkill_sigint_and_sigterm_all_resume_bit_identically() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let whole = whole_run(d);
    for how in ["KILL", "INT", "TERM"] {
        let out = cut_run(d, how);
        let err = String::from_utf8_lossy(&out.stderr);
        if how != "KILL" {
            assert!(
                !out.status.success() && err.contains("interrupted at step") && err.contains("--resume cut"),
                "{how}: {err}"
            );
        }
        // A write killed midway leaves a temporary file: the resume clears it.
        std::fs::write(d.join(".cut.partial/.vibrobed-tmpXXXX"), "torn").unwrap();
        let checkpoint = std::fs::metadata(d.join(".cut.partial/checkpoint.bin")).unwrap().len();
        let dumped = std::fs::metadata(d.join(".cut.partial/trajectory.lammpstrj")).unwrap().len();
        assert!(checkpoint < dumped, "{how}: the checkpoint ({checkpoint} B) carries the dumps ({dumped} B)");
        let resumed = vibrobed(&["run", "--resume", "cut"], d);
        assert!(resumed.status.success(), "{how}: {}", text(&resumed));
        assert_same_results(&whole, &d.join("cut"));
        let names: Vec<String> = std::fs::read_dir(d.join("cut"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into())
            .collect();
        assert!(!names.iter().any(|n| n.starts_with(".vibrobed-tmp")), "{how}: {names:?}");
        std::fs::remove_dir_all(d.join("cut")).unwrap();
    }
}

/// Rotation and the tangential springs come back from a checkpoint bit for bit
/// (format 6); a frictionless run's checkpoint stays format 5.
#[test]
fn a_frictional_run_resumes_bit_identically() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let whole = whole_run_with(d, FRICTION);
    cut_run_with(d, "KILL", FRICTION);
    let checkpoint = std::fs::read(d.join(".cut.partial/checkpoint.bin")).unwrap();
    assert!(checkpoint.starts_with(b"vibrobed checkpoint 6\n"), "{:?}", &checkpoint[..24]);
    let work = d.join(".cut.partial");
    let p = vibrobed::run::checkpoint::Progress::load(&work, u64::MAX).unwrap();
    let springs = p.spin.as_ref().expect("a frictional checkpoint has a spin").springs.len();
    assert!(springs > 300, "only {springs} springs in a bed of 600 discs at rest on each other");
    let resumed = vibrobed(&["run", "--resume", "cut"], d);
    assert!(resumed.status.success(), "{}", text(&resumed));
    assert_same_results(&whole, &d.join("cut"));
    std::fs::remove_dir_all(d.join("cut")).unwrap();
    cut_run(d, "KILL");
    let checkpoint = std::fs::read(d.join(".cut.partial/checkpoint.bin")).unwrap();
    assert!(checkpoint.starts_with(b"vibrobed checkpoint 5\n"), "{:?}", &checkpoint[..24]);
}

#[test]
fn a_damaged_checkpoint_is_named_as_damage() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    cut_run(d, "KILL");
    let good = std::fs::read(d.join(".cut.partial/checkpoint.bin")).unwrap();
    let write = |bytes: &[u8]| std::fs::write(d.join(".cut.partial/checkpoint.bin"), bytes).unwrap();
    for offset in [3600, 20000, 50000] {
        assert!(offset < good.len(), "the checkpoint ({} B) is shorter than the test assumes", good.len());
        let mut bad = good.clone();
        bad[offset] ^= 0x55;
        write(&bad);
        let o = vibrobed(&["run", "--resume", "cut"], d);
        assert!(
            !o.status.success() && text(&o).contains("damaged") && text(&o).contains("checksum"),
            "{}",
            text(&o)
        );
    }
    write(&good[..good.len() / 2]);
    let o = vibrobed(&["run", "--resume", "cut"], d);
    assert!(
        !o.status.success() && text(&o).contains("damaged") && text(&o).contains("truncated"),
        "{}",
        text(&o)
    );
    write(b"vibrobed checkpoint 2\nold");
    let o = vibrobed(&["run", "--resume", "cut"], d);
    assert!(!o.status.success() && text(&o).contains("another version"), "{}", text(&o));
    // A checkpoint that is whole but saved past the run's end (a bug, or a
    // hand-made file) is refused, not resumed into NaN.
    write(&good);
    let work = d.join(".cut.partial");
    let mut p = vibrobed::run::checkpoint::Progress::load(&work, u64::MAX).unwrap();
    let scene = vibrobed::scene::Scene::load(Some(&work.join("scene.toml")), &[]).unwrap();
    let mut sim =
        vibrobed::sim::integrator::Simulation::resume(scene.setup(), p.sim.clone(), p.spin.clone()).unwrap();
    sim.step = scene.steps + 10;
    p.save(&work, &sim, 0.0).unwrap();
    let o = vibrobed(&["run", "--resume", "cut"], d);
    assert!(!o.status.success() && text(&o).contains("but the run ends at step"), "{}", text(&o));
    // A working folder without its scene says so, naming the file.
    write(&good);
    let scene = std::fs::read(d.join(".cut.partial/scene.toml")).unwrap();
    std::fs::remove_file(d.join(".cut.partial/scene.toml")).unwrap();
    let o = vibrobed(&["run", "--resume", "cut"], d);
    assert!(
        !o.status.success() && text(&o).contains("scene.toml: missing") && !text(&o).contains("`-`"),
        "{}",
        text(&o)
    );
    std::fs::write(d.join(".cut.partial/scene.toml"), scene).unwrap();
    // Nothing was lost: the good checkpoint still resumes.
    assert!(vibrobed(&["run", "--resume", "cut"], d).status.success());
    let o = vibrobed(&["run", "--resume", "nowhere"], d);
    assert!(!o.status.success() && text(&o).contains("no interrupted run to resume"), "{}", text(&o));
}

#[test]
fn a_forced_run_replaces_the_folder_whole_or_leaves_it_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let short = ["run", "--set", "cycles=2", "--set", "n=300", "--set", "width=40", "--out", "r"];
    assert!(vibrobed(&[&short[..], DUMPS].concat(), d).status.success());
    assert!(d.join("r/trajectory.lammpstrj").exists());
    // A new run without dumps: no old trajectory beside its results.
    let o = vibrobed(&[&short[..], &["--force", "--set", "seed=7"]].concat(), d);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!d.join("r/trajectory.lammpstrj").exists());
    let before: Vec<Vec<u8>> =
        ["scene.toml", "summary.json"].iter().map(|f| std::fs::read(d.join("r").join(f)).unwrap()).collect();
    // A forced run that fails (it goes unstable) leaves the old folder intact.
    let o = vibrobed(
        &[&short[..], &["--force", "--set", "steps_per_cycle=20", "--allow-unstable-dt"]].concat(),
        d,
    );
    assert!(!o.status.success() && text(&o).contains("unstable"), "{}", text(&o));
    let after: Vec<Vec<u8>> =
        ["scene.toml", "summary.json"].iter().map(|f| std::fs::read(d.join("r").join(f)).unwrap()).collect();
    assert!(before == after, "the old results changed");
    // A folder holding a user's own files is never replaced.
    std::fs::create_dir(d.join("mine")).unwrap();
    std::fs::write(d.join("mine/notes.txt"), "keep").unwrap();
    let o = vibrobed(&["run", "--set", "cycles=1", "--out", "mine", "--force"], d);
    assert!(!o.status.success() && text(&o).contains("notes.txt"), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(d.join("mine/notes.txt")).unwrap(), "keep");
}

const SWEEP: &str = "name = \"t\"\n[set]\nn = 200\nwidth = 30.0\ncycles = 3\n\
                     [[axis]]\nkeys = [\"gamma_n\", \"gamma_s\"]\nvalues = [2.0, 4.0]\n\
                     [[axis]]\nkeys = [\"seed\"]\nvalues = [1, 2, 3]\n";

/// A results.csv without its wall-time column (the one that differs run to run).
fn rows_without_times(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let seconds = r.headers().unwrap().iter().position(|h| h == "wall_seconds").unwrap();
    let keep = |rec: &csv::StringRecord| -> Vec<String> {
        rec.iter().enumerate().filter(|(k, _)| *k != seconds).map(|(_, f)| f.to_string()).collect()
    };
    let mut rows = vec![keep(r.headers().unwrap())];
    rows.extend(r.records().map(|rec| keep(&rec.unwrap())));
    rows
}

#[test]
fn shards_in_separate_processes_give_the_one_process_results() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("t.toml"), SWEEP).unwrap();
    let one = vibrobed(&["sweep", "t.toml", "--out", "one", "--jobs", "1"], d);
    assert!(one.status.success(), "{}", text(&one));
    let shards: Vec<Child> = (0..2)
        .map(|i| spawn(&["sweep", "t.toml", "--out", "two", "--jobs", "1", "--shard", &format!("{i}/2")], d))
        .collect();
    for s in shards {
        let o = s.wait_with_output().unwrap();
        assert!(o.status.success() && text(&o).contains("3 runs done now"), "{}", text(&o));
    }
    let (a, b) =
        (rows_without_times(&d.join("one/results.csv")), rows_without_times(&d.join("two/results.csv")));
    assert_eq!(a.len(), 7);
    assert_eq!(a, b, "the shards' results.csv differs from one process's");
    // A whole sweep is refused while a shard runs, and the same shard twice.
    let shard = spawn(&["sweep", "t.toml", "--out", "three", "--jobs", "1", "--shard", "0/2"], d);
    wait_until("the shard's lock", || held_by(&d.join("three/sweep-shard-0-of-2.lock"), shard.id()));
    let whole = vibrobed(&["sweep", "t.toml", "--out", "three"], d);
    assert!(!whole.status.success() && text(&whole).contains("another sweep"), "{}", text(&whole));
    let again = vibrobed(&["sweep", "t.toml", "--out", "three", "--shard", "0/2"], d);
    assert!(!again.status.success() && text(&again).contains("already runs"), "{}", text(&again));
    assert!(shard.wait_with_output().unwrap().status.success());
    for bad in ["2/2", "0/0", "x"] {
        let o = vibrobed(&["sweep", "t.toml", "--shard", bad], d);
        assert!(!o.status.success() && text(&o).contains("I/N"), "{bad}: {}", text(&o));
    }
}

#[test]
fn a_sweep_folder_without_its_runs_goes_on_and_still_refuses_another_scene() {
    // What a fresh clone holds of a campaign: results.csv, not the ignored runs/.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("t.toml"), SWEEP).unwrap();
    assert!(vibrobed(&["sweep", "t.toml", "--out", "s", "--jobs", "2"], d).status.success());
    let before = rows_without_times(&d.join("s/results.csv"));
    let digest = before[0].iter().position(|h| h == "scene_sha256").expect("a scene_sha256 column");
    assert!(before[1..].iter().all(|r| r[digest].len() == 64), "{before:?}");
    std::fs::remove_dir_all(d.join("s/runs")).unwrap();
    let o = vibrobed(&["sweep", "t.toml", "--out", "s"], d);
    assert!(o.status.success() && text(&o).contains("0 runs done now"), "{}", text(&o));
    assert_eq!(rows_without_times(&d.join("s/results.csv")), before);
    // Another scene under the same run ids is refused from the rows alone.
    std::fs::write(d.join("u.toml"), SWEEP.replace("width = 30.0", "width = 31.0")).unwrap();
    let o = vibrobed(&["sweep", "u.toml", "--out", "s"], d);
    assert!(!o.status.success() && text(&o).contains("different scene"), "{}", text(&o));
    // A results.csv from before the column: taken as from the plan, with a note,
    // and written back with the digests.
    let csv = std::fs::read_to_string(d.join("s/results.csv")).unwrap();
    let old: String = csv.lines().map(|l| format!("{}\n", &l[..l.rfind(',').unwrap()])).collect();
    std::fs::write(d.join("s/results.csv"), old).unwrap();
    let o = vibrobed(&["sweep", "t.toml", "--out", "s"], d);
    assert!(o.status.success() && text(&o).contains("6 rows of"), "{}", text(&o));
    assert_eq!(rows_without_times(&d.join("s/results.csv")), before);
}

#[test]
fn a_slurm_job_array_runs_the_shards() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("t.toml"), SWEEP).unwrap();
    let o = vibrobed(&["sweep", "t.toml", "--out", "s", "--slurm", "3"], d);
    assert!(o.status.success() && text(&o).contains("sbatch"), "{}", text(&o));
    let script = std::fs::read_to_string(d.join("s/sweep.slurm")).unwrap();
    for needed in
        ["#SBATCH --array=0-2", "--shard \"${SLURM_ARRAY_TASK_ID}/3\"", "#SBATCH --signal=B:TERM@120"]
    {
        assert!(script.contains(needed), "{needed} missing:\n{script}");
    }
    assert!(Command::new("bash").args(["-n", "s/sweep.slurm"]).current_dir(d).status().unwrap().success());
    assert!(!d.join("s/results.csv").exists(), "--slurm runs nothing");
    // What the array does, by hand: each task's shard, one process each.
    for i in 0..3 {
        let o = vibrobed(&["sweep", "t.toml", "--out", "s", "--jobs", "1", "--shard", &format!("{i}/3")], d);
        assert!(o.status.success() && text(&o).contains("2 runs done now"), "{}", text(&o));
    }
    assert_eq!(rows_without_times(&d.join("s/results.csv")).len(), 7);
}

#[test]
fn a_stopped_sweep_saves_its_runs_and_goes_on_where_it_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let long = SWEEP.replace("cycles = 3", "cycles = 40");
    std::fs::write(d.join("t.toml"), long).unwrap();
    let sweep = spawn(&["sweep", "t.toml", "--out", "s", "--jobs", "2"], d);
    let first = d.join("s/runs/.gamma_n+gamma_s=2.0_seed=1.partial/checkpoint.bin");
    wait_until("a run's checkpoint", || first.exists());
    signal(&sweep, "TERM");
    let o = sweep.wait_with_output().unwrap();
    assert!(!o.status.success() && text(&o).contains("interrupted"), "{}", text(&o));
    let rows = rows_without_times(&d.join("s/results.csv"));
    assert!(
        rows.iter().all(|r| !r.contains(&"error".to_string())),
        "an interrupt was recorded as a failure: {rows:?}"
    );
    assert!(first.exists(), "the run in flight saved no checkpoint");
    // A stale lock naming a live process does not block the sweep.
    std::fs::write(d.join("s/sweep.lock"), "1").unwrap();
    let o = vibrobed(&["sweep", "t.toml", "--out", "s", "--jobs", "2"], d);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(rows_without_times(&d.join("s/results.csv")).len(), 7);
}

#[test]
fn a_sweep_that_would_run_one_run_twice_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (text_of, says) in [
        ("name = \"t\"\n[[axis]]\nkeys = [\"seed\"]\nvalues = [1, 1, 2]\n", "repeats value 1"),
        (
            "name = \"t\"\n[[axis]]\nkeys = [\"seed\"]\nvalues = [1]\n\
             [[axis]]\nkeys = [\"seed\"]\nvalues = [2]\n",
            "already set",
        ),
    ] {
        std::fs::write(d.join("t.toml"), text_of).unwrap();
        let o = vibrobed(&["sweep", "t.toml", "--out", "s"], d);
        assert!(
            !o.status.success() && text(&o).contains(says) && text(&o).contains("t.toml"),
            "{}",
            text(&o)
        );
        assert!(!d.join("s").exists());
    }
}

#[test]
fn keys_that_size_work_or_memory_are_bounded_before_anything_is_spent() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let refused = |sets: &[&str], says: &str| {
        let mut args = vec!["run", "--out", "r"];
        for s in sets {
            args.extend(["--set", s]);
        }
        let t0 = Instant::now();
        let o = vibrobed(&args, d);
        assert!(!o.status.success() && text(&o).contains(says), "{sets:?}: {}", text(&o));
        assert!(!text(&o).contains("panicked"), "{sets:?}: {}", text(&o));
        assert!(t0.elapsed() < Duration::from_secs(10), "{sets:?} took {:?} to refuse", t0.elapsed());
        assert!(!d.join("r").exists() && !d.join(".r.partial").exists(), "{sets:?} wrote into r");
    };
    refused(&["width=1e308"], "`width`");
    refused(&["width=1e12"], "`width`");
    refused(&["output.surface_bin=1e-12"], "`output.surface_bin`");
    refused(&["n=300", "width=1e7"], "`output.surface_bin`");
    refused(&["output.density_bin=1e-4"], "`output.density_bin`");
    refused(&["output.density_bin=1e-9"], "`output.density_bin`");
    refused(&["steps_per_cycle=100000000", "cycles=10000"], "--allow-long");
    refused(&["gamma_n=1e12"], "steps_per_cycle");
    let o = vibrobed(&["run", "--threads", "100000", "--set", "cycles=1"], d);
    assert!(!o.status.success() && text(&o).contains("--threads"), "{}", text(&o));
    let t0 = Instant::now();
    let o = vibrobed(&["scene", "/dev/zero"], d);
    assert!(
        !o.status.success() && text(&o).contains("/dev/zero") && text(&o).contains("larger than"),
        "{}",
        text(&o)
    );
    assert!(t0.elapsed() < Duration::from_secs(10));
    // A wide, sparse bed is a bed, not a disc "far outside" it.
    let o = vibrobed(
        &[
            "run",
            "--set",
            "n=300",
            "--set",
            "width=2000",
            "--set",
            "output.surface_bin=10",
            "--set",
            "cycles=2",
            "--out",
            "wide",
        ],
        d,
    );
    assert!(o.status.success(), "{}", text(&o));
    // A long run says what it will cost before it starts.
    let child = spawn(&["run", "--set", "cycles=2000", "--out", "long"], d);
    std::thread::sleep(Duration::from_millis(500));
    signal(&child, "KILL");
    let o = child.wait_with_output().unwrap();
    assert!(text(&o).contains("estimate:") && text(&o).contains("disc-steps"), "{}", text(&o));
}

#[test]
fn observables_without_meaning_are_absent_not_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let summary = |out: &str, sets: &[&str]| -> serde_json::Value {
        let mut args = vec!["run", "--out", out, "--set", "cycles=2"];
        for s in sets {
            args.extend(["--set", s]);
        }
        let o = vibrobed(&args, d);
        assert!(o.status.success(), "{}", text(&o));
        assert!(!text(&o).contains("NaN"), "{}", text(&o));
        serde_json::from_str(&std::fs::read_to_string(d.join(out).join("summary.json")).unwrap()).unwrap()
    };
    let still = summary("still", &["amplitude=0"]);
    assert!(still["waves_absent"].as_str().unwrap().contains("no drive"));
    assert!(still["wave"].is_null() && still["phases"][0]["wave"].is_null(), "{still}");
    let one = summary("one", &["n=1"]);
    assert!(one["waves_absent"].as_str().unwrap().contains("1 discs"));
    assert!(one["wave"].is_null());
    let free = summary("free", &["g_s=0", "amplitude=0"]);
    assert!(free["budget_error_rel"].is_null(), "{free}");
    assert!(std::fs::read_to_string(d.join("free/scene.toml")).unwrap().contains("undefined (no gravity)"));
    // A driven bed still reads its waves.
    let driven = summary("driven", &[]);
    assert!(driven["waves_absent"].is_null() && driven["wave"]["heaps"].as_f64().is_some_and(f64::is_finite));
    assert!(driven["budget_error_rel"].as_f64().is_some_and(|b| b < 1e-2));
}

/// A sweep's run id names its folder under `OUT/runs/`: a value with `..` and
/// slashes (issue 35, finding A) once made the run's folder claim replace a
/// directory outside OUT. Now the id is one component, the run lands under
/// OUT/runs/, and nothing outside OUT changes.
#[test]
fn a_sweep_value_with_dots_and_slashes_stays_inside_its_output_folder() {
    let dir = tempfile::tempdir().unwrap();
    let t = dir.path();
    let sweep_dir = t.join("a/b/c");
    std::fs::create_dir_all(sweep_dir.join("sub")).unwrap();
    std::fs::create_dir_all(t.join("data")).unwrap();
    let scene = vibrobed::scene::Scene::load(None, &["n=40".into(), "width=15".into()]).unwrap();
    let state = vibrobed::scene::initial::initial_state(&scene).unwrap();
    let data = vibrobed::io::lammps_data::render(&state, (0.0, 15.0), (-2.0, 40.0), "test");
    std::fs::write(t.join("data/x.data"), data).unwrap();
    // What the run's folder path resolved to before: T/p/data/x.data.
    std::fs::create_dir_all(t.join("p/data/x.data")).unwrap();
    std::fs::write(t.join("p/data/x.data/precious.txt"), "keep me").unwrap();
    std::fs::write(
        sweep_dir.join("sweep.toml"),
        "name = \"escape\"\n[set]\nwidth = 15.0\nsteps = 10\n[[axis]]\nkeys = [\"initial.lammps_data\"]\n\
         values = [\"sub/../../../../data/x.data\"]\n",
    )
    .unwrap();
    let o = vibrobed(&["sweep", "a/b/c/sweep.toml", "--out", "p/q/out", "--jobs", "1"], t);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(t.join("p/data/x.data/precious.txt")).unwrap(), "keep me");
    let runs: Vec<_> =
        std::fs::read_dir(t.join("p/q/out/runs")).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(runs.len(), 1, "{runs:?}");
    let id = runs[0].to_string_lossy().to_string();
    assert!(!id.contains('/') && id.starts_with("initial.lammps_data=sub%2F..%2F"), "{id}");
    assert!(t.join("p/q/out/runs").join(&id).join("summary.json").is_file());
    // A value whose digits alone are too long for a file name (k = 1e300 as a
    // decimal has 301) gets an id that fits, and its run is decided, not lost.
    std::fs::write(
        t.join("k.toml"),
        "name = \"k\"\n[set]\nmodel = \"hooke\"\nn = 50\nwidth = 20.0\nsteps = 10\n[[axis]]\nkeys = [\"k\"]\n\
         values = [1e300]\n",
    )
    .unwrap();
    let o = vibrobed(&["sweep", "k.toml", "--out", "k", "--jobs", "1"], t);
    assert!(o.status.success() && !text(&o).contains("too long"), "{}", text(&o));
    let rows = std::fs::read_to_string(t.join("k/results.csv")).unwrap();
    assert!(rows.lines().nth(1).is_some_and(|r| r.contains(",refused,")), "{rows}");
}

/// A sweep's name becomes a folder and a Slurm job name (finding C): one that
/// is not one plain path component is refused before anything is written, by
/// file and key, and no script is written for it.
#[test]
fn a_sweep_name_that_is_not_one_plain_component_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (k, name) in ["a/../../../../escaped", "x\\ntouch PWNED\\n#", ".hidden", "émigré"].iter().enumerate()
    {
        let file = format!("s{k}.toml");
        std::fs::write(
            dir.path().join(&file),
            format!(
                "name = \"{name}\"\n[set]\nn = 10\nwidth = 10.0\nsteps = 10\n\
                 [[axis]]\nkeys = [\"seed\"]\nvalues = [1]\n"
            ),
        )
        .unwrap();
        for extra in [&[][..], &["--slurm", "2"][..]] {
            let mut args = vec!["sweep", file.as_str(), "--out", "o"];
            args.extend(extra);
            let o = vibrobed(&args, dir.path());
            let says = text(&o);
            assert!(
                !o.status.success() && says.contains(&file) && says.contains("`name`"),
                "{name:?}: {says}"
            );
            assert!(!dir.path().join("o").exists() && !dir.path().join("PWNED").exists(), "{name:?} wrote");
        }
    }
    assert!(!dir.path().parent().unwrap().join("escaped").exists());
}

/// The printed submit command works as printed for a folder with a space in it.
#[test]
fn the_slurm_submit_line_quotes_its_path() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("s.toml"),
        "name = \"ok\"\n[set]\nn = 10\nwidth = 10.0\nsteps = 10\n[[axis]]\nkeys = [\"seed\"]\nvalues = [1]\n",
    )
    .unwrap();
    let o = vibrobed(&["sweep", "s.toml", "--out", "with space", "--slurm", "2"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("submit with: sbatch 'with space/sweep.slurm'"), "{}", text(&o));
}

/// A sweep whose standard output is closed after its first line (`| head -n 1`,
/// finding D) records every run and does not panic; the closed output is
/// reported as an error at the end, not as a crash.
#[test]
fn a_closed_standard_output_stops_the_lines_not_the_recording() {
    use std::io::BufRead;
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("s.toml"),
        "name = \"pipe\"\n[set]\nn = 300\nwidth = 20.0\nsteps = 50000\n\
         [[axis]]\nkeys = [\"seed\"]\nvalues = [1, 2, 3, 4]\n",
    )
    .unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_vibrobed"))
        .args(["sweep", "s.toml", "--out", "o", "--jobs", "1"])
        .current_dir(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap()).read_line(&mut first).unwrap();
    assert!(first.contains("pipe seed=1"), "{first}");
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    let rows = rows_without_times(&dir.path().join("o/results.csv"));
    assert_eq!(rows.len(), 1 + 4, "the header and a row a run: {rows:?}\n{err}");
    assert!(!out.status.success() && err.contains("cannot write to standard output"), "{err}");
}

/// `--checkpoint-every` beyond any run's length means never (finding L): the old
/// product of cycles and steps wrapped round, 2^62 + 1 cycles to one cycle, and
/// the run checkpointed every cycle. An interrupt still saves one.
#[test]
fn a_checkpoint_interval_beyond_the_run_never_checkpoints_but_an_interrupt_does() {
    let dir = tempfile::tempdir().unwrap();
    let child = spawn(
        &[
            "run",
            "--set",
            "cycles=2000",
            "--set",
            "n=300",
            "--set",
            "width=20",
            "--checkpoint-every",
            "4611686018427387905",
            "--out",
            "cx",
        ],
        dir.path(),
    );
    let partial = dir.path().join(".cx.partial");
    wait_until("the run's folder", || partial.join("scene.toml").exists());
    std::thread::sleep(Duration::from_millis(1500));
    assert!(
        !partial.join("checkpoint.bin").exists(),
        "a checkpoint after 1.5 s of a run that asked for none"
    );
    signal(&child, "TERM");
    let out = child.wait_with_output().unwrap();
    assert!(!out.status.success() && partial.join("checkpoint.bin").exists(), "{}", text(&out));
}

/// A folder a run cannot rename its results onto (`.`, `..`, `/`: finding I) is
/// refused before the run, not after it with the results stranded beside it.
#[test]
fn an_output_folder_without_a_name_of_its_own_is_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let inner = dir.path().join("inner");
    std::fs::create_dir(&inner).unwrap();
    for out in [".", "..", "/"] {
        let t0 = Instant::now();
        let o = vibrobed(&["run", "--set", "cycles=1000", "--out", out], &inner);
        assert!(
            !o.status.success() && text(&o).contains("must end in a name of its own"),
            "{out}: {}",
            text(&o)
        );
        assert!(t0.elapsed() < Duration::from_secs(10), "{out}: refused only after {:?}", t0.elapsed());
    }
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, ["inner"]);
    assert_eq!(std::fs::read_dir(&inner).unwrap().count(), 0);
}

/// Two runs started in the same second without `--out` (finding H) each get a
/// folder of their own under runs/, and both finish.
#[test]
fn two_runs_without_out_in_the_same_second_get_a_folder_each() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["run", "--set", "cycles=2", "--set", "n=100", "--set", "width=20"];
    let (a, b) = (spawn(&args, dir.path()), spawn(&args, dir.path()));
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success() && b.status.success(), "{}\n{}", text(&a), text(&b));
    let mut folders: Vec<String> = std::fs::read_dir(dir.path().join("runs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    folders.sort();
    assert_eq!(folders.len(), 2, "{folders:?}");
    for f in &folders {
        assert!(dir.path().join("runs").join(f).join("summary.json").is_file(), "{f}");
    }
    // A run refused before it starts leaves no empty folder behind.
    let o = vibrobed(&["run", "--set", "steps_per_cycle=10"], dir.path());
    assert!(!o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read_dir(dir.path().join("runs")).unwrap().count(), 2);
}

/// Every file read has a bound (finding F): a results.csv that is /dev/zero, and
/// a sparse checkpoint of 3 GB, are refused in a moment, not read until memory
/// runs out.
#[test]
fn an_endless_results_file_or_a_huge_checkpoint_is_refused_unread() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("s.toml"),
        "name = \"big\"\n[set]\nn = 10\nwidth = 10.0\nsteps = 10\n[[axis]]\nkeys = [\"seed\"]\nvalues = [1]\n",
    )
    .unwrap();
    std::fs::create_dir(dir.path().join("o")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", dir.path().join("o/results.csv")).unwrap();
    let t0 = Instant::now();
    let o = vibrobed(&["sweep", "s.toml", "--out", "o", "--plan"], dir.path());
    assert!(!o.status.success() && text(&o).contains("larger than"), "{}", text(&o));
    assert!(t0.elapsed() < Duration::from_secs(20), "{:?}", t0.elapsed());

    // An interrupted run, its checkpoint then made a sparse 3 GB file.
    let out = cut_run(dir.path(), "INT");
    assert!(!out.status.success(), "{}", text(&out));
    let checkpoint = dir.path().join(".cut.partial/checkpoint.bin");
    std::fs::OpenOptions::new().write(true).open(&checkpoint).unwrap().set_len(3 << 30).unwrap();
    let t0 = Instant::now();
    let o = vibrobed(&["run", "--resume", "cut"], dir.path());
    assert!(!o.status.success() && text(&o).contains("larger than"), "{}", text(&o));
    assert!(t0.elapsed() < Duration::from_secs(20), "{:?}", t0.elapsed());
}

/// A run publishes only into a folder that still holds nothing but a run's
/// files: a sweep started into it meanwhile, or notes added to an interrupted
/// run's folder, are never replaced (issue 35, B).
#[test]
fn files_added_to_a_run_folder_while_it_runs_are_never_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("small.toml"), "name = \"small\"\n[set]\nn = 50\nwidth = 20.0\nsteps = 10\n")
        .unwrap();
    let run = spawn(&["run", "--set", "cycles=100", "--set", "n=600", "--set", "width=60", "--out", "cx"], d);
    wait_until("the run's lock", || held_by(&d.join(".cx.partial/.lock"), run.id()));
    let sweep = vibrobed(&["sweep", "small.toml", "--out", "cx", "--jobs", "1"], d);
    assert!(sweep.status.success(), "{}", text(&sweep));
    let run = run.wait_with_output().unwrap();
    let msg = text(&run);
    assert!(
        !d.join(".cx.partial/checkpoint.bin").exists(),
        "the run must have ended for the test to mean anything"
    );
    assert!(!run.status.success() && msg.contains("came to hold files that no run writes"), "{msg}");
    assert!(d.join("cx/results.csv").is_file() && d.join("cx/runs").is_dir(), "the sweep's results are gone");
    assert!(
        d.join(".cx.partial/summary.json").is_file(),
        "the run's results must wait in its working folder"
    );
    // Notes added beside an interrupted run: the resume is refused, as a fresh run is.
    cut_run(d, "INT");
    std::fs::create_dir(d.join("cut")).unwrap();
    std::fs::write(d.join("cut/notes.txt"), "mine").unwrap();
    let o = vibrobed(&["run", "--resume", "cut"], d);
    assert!(!o.status.success() && text(&o).contains("notes.txt"), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(d.join("cut/notes.txt")).unwrap(), "mine");
    std::fs::remove_dir_all(d.join("cut")).unwrap();
    let o = vibrobed(&["run", "--resume", "cut"], d);
    assert!(o.status.success(), "{}", text(&o));
    assert_same_results(&whole_run(d), &d.join("cut"));
}

/// An `--out` that is a symbolic link would be replaced by a real folder, the
/// old results left at its target: refused before the run (issue 35, G).
#[cfg(unix)]
#[test]
fn an_output_folder_that_is_a_symbolic_link_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o =
        vibrobed(&["run", "--set", "cycles=1", "--set", "n=50", "--set", "width=20", "--out", "target"], d);
    assert!(o.status.success(), "{}", text(&o));
    std::os::unix::fs::symlink("target", d.join("link")).unwrap();
    std::os::unix::fs::symlink("nowhere", d.join("dangling")).unwrap();
    let before = std::fs::read(d.join("target/summary.json")).unwrap();
    for link in ["link", "dangling"] {
        let o = vibrobed(
            &["run", "--set", "cycles=1", "--set", "n=50", "--set", "width=20", "--force", "--out", link],
            d,
        );
        assert!(!o.status.success() && text(&o).contains("is a symbolic link"), "{link}: {}", text(&o));
        assert!(std::fs::symlink_metadata(d.join(link)).unwrap().file_type().is_symlink(), "{link} replaced");
    }
    assert_eq!(std::fs::read(d.join("target/summary.json")).unwrap(), before);
    assert!(!d.join(".link.partial").exists() && !d.join("nowhere").exists());
}

/// A write that fails near the end (here: a folder where the summary goes, as a
/// full disk would fail it) says the run can go on from its checkpoint, and the
/// resume writes what the whole run would have (issue 35, J).
#[test]
fn a_run_whose_write_fails_says_it_can_be_resumed_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let child = spawn(&[&["run", "--out", "cut"], BED, DUMPS].concat(), d);
    wait_until("a checkpoint", || d.join(".cut.partial/checkpoint.bin").exists());
    std::fs::create_dir_all(d.join(".cut.partial/summary.json/in-the-way")).unwrap();
    let o = child.wait_with_output().unwrap();
    let msg = text(&o);
    assert!(!o.status.success() && msg.contains("cannot write"), "{msg}");
    assert!(msg.contains("goes on with: vibrobed run --resume cut"), "{msg}");
    std::fs::remove_dir_all(d.join(".cut.partial/summary.json")).unwrap();
    let o = vibrobed(&["run", "--resume", "cut"], d);
    assert!(o.status.success(), "{}", text(&o));
    assert_same_results(&whole_run(d), &d.join("cut"));
}
