//! `vibrobed sweep --slurm`'s script under a real scheduler: the single-node
//! Slurm of `scripts/install-slurm.sh` on localhost. The array gives what one
//! process gives, and a task stopped by the time-limit signal goes on when the
//! script is submitted again, with nothing lost or run twice.
//!
//! Behind the `engines` feature, with the reference engines (scripts/test.sh
//! starts the scheduler first); without a scheduler it fails saying how to start one.
#![cfg(feature = "engines")]

mod common;

use common::{text, vibrobed};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// Six runs in two shards, each long enough (about a second) to be stopped in.
const SWEEP: &str = "name = \"slurm-t\"\n[set]\nn = 600\nwidth = 60.0\ncycles = 40\n\
                     [[axis]]\nkeys = [\"seed\"]\nvalues = [1, 2, 3]\n\
                     [[axis]]\nkeys = [\"gamma_n\", \"gamma_s\"]\nvalues = [2.0, 4.0]\n";

fn command(program: &str, args: &[&str], cwd: &Path) -> String {
    let o = Command::new(program).args(args).current_dir(cwd).output().unwrap_or_else(|e| {
        panic!("{program}: {e}: start a single-node Slurm with scripts/install-slurm.sh (as root)")
    });
    assert!(o.status.success(), "{program} {args:?}: {}", text(&o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn scheduler_answers() {
    let o = Command::new("sinfo").args(["-h", "-o", "%T"]).output();
    let up = o.as_ref().is_ok_and(|o| {
        o.status.success()
            && String::from_utf8_lossy(&o.stdout).lines().any(|l| ["idle", "mixed"].contains(&l))
    });
    assert!(
        up,
        "no Slurm node answers ({o:?}): start a single-node Slurm with scripts/install-slurm.sh (as root)"
    );
}

/// The rows of a results.csv without their wall times, sorted by run id.
fn rows(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().clone();
    let skip = ["wall_seconds"].map(|c| h.iter().position(|x| x == c).unwrap());
    let mut rows: Vec<Vec<String>> = r
        .records()
        .map(|rec| {
            let rec = rec.unwrap();
            rec.iter().enumerate().filter(|(k, _)| !skip.contains(k)).map(|(_, f)| f.to_string()).collect()
        })
        .collect();
    rows.sort();
    rows
}

fn wait_until(what: &str, limit: Duration, ready: impl Fn() -> bool) {
    let t0 = Instant::now();
    while !ready() {
        assert!(t0.elapsed() < limit, "{what} never happened");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Whether any task of job `id` is still queued or running.
fn in_queue(id: &str) -> bool {
    let o = Command::new("squeue").args(["-h", "-j", id, "-o", "%i"]).output().unwrap();
    !String::from_utf8_lossy(&o.stdout).trim().is_empty()
}

#[test]
fn a_slurm_array_gives_the_one_process_results_and_a_stopped_task_goes_on_when_resubmitted() {
    scheduler_answers();
    let dir = tempfile::tempdir().unwrap();
    // A space in the path: every path the script names must be quoted.
    let d = dir.path().join("with space");
    std::fs::create_dir(&d).unwrap();
    std::fs::write(d.join("t.toml"), SWEEP).unwrap();
    let one = vibrobed(&["sweep", "t.toml", "--out", "one", "--jobs", "1"], &d);
    assert!(one.status.success(), "{}", text(&one));
    let expected = rows(&d.join("one/results.csv"));
    assert_eq!(expected.len(), 6);

    // Submitted as written, waited for: the one-process rows, every run on the
    // one thread its task was given.
    let o = vibrobed(&["sweep", "t.toml", "--out", "array", "--slurm", "2"], &d);
    assert!(o.status.success(), "{}", text(&o));
    command("sbatch", &["--wait", "--quiet", "array/sweep.slurm"], &d);
    assert_eq!(rows(&d.join("array/results.csv")), expected);
    for run in std::fs::read_dir(d.join("array/runs")).unwrap() {
        let summary = std::fs::read_to_string(run.unwrap().path().join("summary.json")).unwrap();
        let summary: serde_json::Value = serde_json::from_str(&summary).unwrap();
        assert_eq!(summary["threads"].as_u64(), Some(1), "--cpus-per-task=1 gives one thread");
    }

    // Task 0 stopped by the signal its time limit sends (SIGTERM to the batch
    // step), once the array is under way: it says it was interrupted and exits
    // with 75; submitted again, the array finishes what is missing.
    let o = vibrobed(&["sweep", "t.toml", "--out", "cut", "--slurm", "2"], &d);
    assert!(o.status.success(), "{}", text(&o));
    let id = command("sbatch", &["--parsable", "cut/sweep.slurm"], &d).trim().to_string();
    let results = d.join("cut/results.csv");
    wait_until("a first recorded run", Duration::from_secs(120), || {
        std::fs::read_to_string(&results).is_ok_and(|t| t.lines().count() >= 2)
    });
    command("scancel", &["--batch", "--signal=TERM", &format!("{id}_0")], &d);
    wait_until("the array's end", Duration::from_secs(120), || !in_queue(&id));
    let log = std::fs::read_to_string(d.join(format!("cut/slurm-{id}_0.log"))).unwrap();
    assert!(log.contains("interrupted") && log.contains("Run the same command again"), "{log}");
    let job = command("scontrol", &["show", "job", &format!("{id}_0")], &d);
    assert!(job.contains("ExitCode=75:0"), "{job}");
    let recorded = rows(&results).len();
    assert!(recorded < 6, "task 0 must have been stopped before its end for the test to mean anything");
    command("sbatch", &["--wait", "--quiet", "cut/sweep.slurm"], &d);
    assert_eq!(rows(&results), expected, "after the resubmission: every run once, as one process gives");
}
