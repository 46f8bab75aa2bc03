//! The command line, end to end through the real binary.

mod common;

use common::{text, vibrobed};
use std::path::{Path, PathBuf};
use std::process::Command;
use vibrobed::io::{dump, lammps_data};

#[test]
fn default_scene_runs_end_to_end_and_writes_every_file() {
    let dir = tempfile::tempdir().unwrap();
    let o = vibrobed(&["run", "--set", "cycles=3", "--out", "r"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let out = dir.path().join("r");
    for f in [
        "scene.toml",
        "thermo.csv",
        "density.csv",
        "surface.csv",
        "summary.json",
        "final.lammpstrj",
        "snapshots.lammpstrj",
        "bed.svg",
        "surface.svg",
    ] {
        assert!(
            out.join(f).is_file(),
            "{f} missing; wrote {:?}",
            std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name()).collect::<Vec<_>>()
        );
    }
    let printed = String::from_utf8_lossy(&o.stdout);
    for says in ["heaps:", "period doubling:", "energy budget error:", "atom-steps/s", "files:"] {
        assert!(printed.contains(says), "summary lacks {says}: {printed}");
    }
    // thermo: a row at t = 0 and one per cycle; the budget closes on every cycle.
    let mut rd = csv::Reader::from_path(out.join("thermo.csv")).unwrap();
    let rows: Vec<csv::StringRecord> = rd.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 4);
    let rel = rd.headers().unwrap().iter().position(|h| h == "budget_error_rel").unwrap();
    for r in &rows[1..] {
        let e: f64 = r[rel].parse().unwrap();
        assert!(e < 1e-3, "budget error {e}");
    }
    // The final dump is the lab-frame state of every particle, and it reads back.
    let frames = dump::read(&out.join("final.lammpstrj")).unwrap();
    assert_eq!((frames.len(), frames[0].id.len(), frames[0].step), (1, 1470, 7500));
    // Two snapshot cycles at four phases each: the nine frames of Fig. 1.
    assert_eq!(dump::read(&out.join("snapshots.lammpstrj")).unwrap().len(), 9);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "wave",
        "corr_lag1",
        "corr_lag2",
        "budget_error_rel",
        "steps",
        "wall_seconds",
        "atom_steps_per_second",
        "git_commit",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    // Their contents: the summary's wave is the one the written h(x) holds (its
    // phase-0 profiles read back from surface.csv and fitted again), its heap
    // count within the scanned 1 ... W/4.
    let wave = &summary["wave"];
    let (heaps, wavelength) = (wave["heaps"].as_f64().unwrap(), wave["wavelength"].as_f64().unwrap());
    let mut profiles = std::collections::BTreeMap::<u64, Vec<(f64, f64)>>::new();
    for r in csv::Reader::from_path(out.join("surface.csv")).unwrap().records().map(Result::unwrap) {
        if r[1].parse::<f64>().unwrap() == 0.0 {
            profiles
                .entry(r[0].parse().unwrap())
                .or_default()
                .push((r[2].parse().unwrap(), r[3].parse().unwrap()));
        }
    }
    let xs: Vec<f64> = profiles.values().next().unwrap().iter().map(|p| p.0).collect();
    let hs: Vec<Vec<f64>> = profiles.values().map(|p| p.iter().map(|q| q.1).collect()).collect();
    let refit = vibrobed::observe::surface::dominant_wave(&hs, &xs, 150.0).unwrap();
    assert!(
        (refit.heaps - heaps).abs() < 1e-9 && (refit.wavelength - wavelength).abs() < 1e-9,
        "{wave} {refit:?}"
    );
    assert!((1.0..=150.0 / 4.0).contains(&heaps), "{wave}");
    assert!(wave["contrast"].as_f64().is_some_and(|c| (0.0..=1.0).contains(&c)), "{wave}");
    assert!(summary["budget_error_rel"].as_f64().is_some_and(|b| b < 1e-3));
    assert_eq!(summary["steps"].as_u64(), Some(7500));
    // density.csv: in every sampled phase bin the profile holds every disc once,
    // sum of rho * W * bin = n.
    let mut rd = csv::Reader::from_path(out.join("density.csv")).unwrap();
    let mut per_phase = std::collections::BTreeMap::<String, f64>::new();
    for r in rd.records().map(Result::unwrap) {
        let rho: f64 = r[3].parse().unwrap();
        assert!(rho.is_finite() && rho >= 0.0, "{r:?}");
        *per_phase.entry(r[0].to_string()).or_default() += rho * 150.0 * 0.5;
    }
    assert_eq!(per_phase.len(), 8);
    for (phase, discs) in per_phase {
        assert!((discs - 1470.0).abs() < 1e-6, "phase bin {phase} holds {discs} discs");
    }
    // surface.csv: the two cycles after the transient at four phases, 75 columns
    // each, heights within the bed.
    let mut rd = csv::Reader::from_path(out.join("surface.csv")).unwrap();
    let heights: Vec<f64> = rd.records().map(|r| r.unwrap()[3].parse().unwrap()).collect();
    assert_eq!(heights.len(), 2 * 4 * 75);
    assert!(heights.iter().all(|h| *h > 0.0 && *h < 30.0), "{heights:?}");
    // The figures draw what they say: each of the nine snapshots' 1470 discs, and h(x).
    let bed = std::fs::read_to_string(out.join("bed.svg")).unwrap();
    assert_eq!(bed.matches("<circle").count(), 9 * 1470);
    let surface = std::fs::read_to_string(out.join("surface.svg")).unwrap();
    assert!(surface.starts_with("<svg") && surface.contains("<polyline"));
    // The resolved scene reads back as a scene.
    let o = vibrobed(&["scene", out.join("scene.toml").to_str().unwrap()], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("cycles = 3"));
}

#[test]
fn existing_results_are_never_overwritten_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["run", "--set", "n=50", "--set", "width=20", "--set", "cycles=1", "--out", "r"];
    assert!(vibrobed(&args, dir.path()).status.success());
    let thermo = dir.path().join("r/thermo.csv");
    std::fs::write(&thermo, "mine").unwrap();
    let o = vibrobed(&args, dir.path());
    assert!(!o.status.success());
    assert!(text(&o).contains("already holds results") && text(&o).contains("--force"), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(&thermo).unwrap(), "mine");
    let mut forced = args.to_vec();
    forced.push("--force");
    assert!(vibrobed(&forced, dir.path()).status.success());
    assert_ne!(std::fs::read_to_string(&thermo).unwrap(), "mine");
}

#[test]
fn without_out_each_run_gets_a_new_folder_under_runs() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["run", "--set", "n=20", "--set", "width=10", "--set", "cycles=1"];
    assert!(vibrobed(&args, dir.path()).status.success());
    assert!(vibrobed(&args, dir.path()).status.success());
    assert_eq!(std::fs::read_dir(dir.path().join("runs")).unwrap().count(), 2);
}

#[test]
fn a_lammps_data_file_is_the_initial_state_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let scene = vibrobed::scene::Scene::load(None, &["n=40".into(), "width=15".into()]).unwrap();
    let mut state = vibrobed::scene::initial::initial_state(&scene).unwrap();
    state.v[3].x = 0.1 + 0.2; // a value with a long expansion
    let data = dir.path().join("start.data");
    std::fs::write(&data, lammps_data::render(&state, (0.0, 15.0), (-2.0, 40.0), "test")).unwrap();
    // n comes from the file; a data path in --set is taken from the working directory.
    let from_file = |extra: &str, out: &str| {
        let args = [
            "run",
            "--set",
            "initial.lammps_data=start.data",
            "--set",
            "width=15",
            "--set",
            extra,
            "--out",
            out,
        ];
        vibrobed(&args, dir.path())
    };
    let o = from_file("steps=1", "r");
    assert!(o.status.success(), "{}", text(&o));
    let resolved = vibrobed::scene::Scene::load(Some(&dir.path().join("r/scene.toml")), &[]).unwrap();
    assert_eq!(resolved.n, 40);
    assert_eq!(vibrobed::scene::initial::initial_state(&resolved).unwrap(), state);
    // A mismatched n is an error naming both.
    let o = from_file("n=41", "q");
    assert!(!o.status.success() && text(&o).contains("`n`") && text(&o).contains("40 atoms"), "{}", text(&o));
}

/// Each file in tests/scenes/bad carries the key and the words its error must have.
#[test]
fn bad_scene_files_get_clear_errors_naming_file_and_key() {
    let bad = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/bad");
    let mut checked = 0;
    for entry in std::fs::read_dir(&bad).unwrap() {
        let path = entry.unwrap().path();
        let body = std::fs::read_to_string(&path).unwrap();
        let expect = |tag: &str| {
            body.lines()
                .find_map(|l| l.strip_prefix(tag))
                .map(str::trim)
                .unwrap_or_else(|| panic!("{} lacks {tag}", path.display()))
                .to_string()
        };
        let (key, says) = (expect("# expect-key:"), expect("# expect:"));
        let file = path.to_str().unwrap();
        let dir = tempfile::tempdir().unwrap();
        for args in [vec!["scene", file], vec!["run", file, "--out", "r"]] {
            let o = vibrobed(&args, dir.path());
            let msg = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{}: {msg}", path.display());
            assert!(!msg.contains("panicked"), "{}: {msg}", path.display());
            assert!(
                msg.contains(path.file_name().unwrap().to_str().unwrap()),
                "{}: error does not name the file: {msg}",
                path.display()
            );
            assert!(
                msg.contains(&format!("`{key}`")),
                "{}: error does not name `{key}`: {msg}",
                path.display()
            );
            assert!(msg.contains(&says), "{}: error does not say `{says}`: {msg}", path.display());
        }
        assert!(!dir.path().join("r").exists(), "{}: nothing is written for a bad scene", path.display());
        checked += 1;
    }
    assert!(checked >= 12);
}

#[test]
fn bad_overrides_name_the_override() {
    let dir = tempfile::tempdir().unwrap();
    for (set, says) in [
        ("cycels=3", "unknown field"),
        ("n=-3", "invalid value"),
        ("gamma_n", "KEY=VALUE"),
        ("output.phase_bins=0", "between 1 and 1000"),
    ] {
        let o = vibrobed(&["run", "--set", set, "--out", "r"], dir.path());
        let msg = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{set}: {msg}");
        assert!(msg.contains("--set") && msg.contains(says) && !msg.contains("panicked"), "{set}: {msg}");
    }
    assert!(!dir.path().join("r").exists(), "nothing is written for a bad scene");
}

#[test]
fn a_sweep_records_every_run_and_an_interrupted_one_does_only_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = "name = \"t\"\nallow_unstable_dt = true\n\
                 [set]\nn = 100\nwidth = 20.0\ncycles = 2\n[set.output]\ndensity_every = 5\n\
                 [[axis]]\nkeys = [\"steps_per_cycle\"]\nvalues = [2500, 20]\n\
                 [[axis]]\nkeys = [\"seed\"]\nvalues = [1, 2, 3]\n";
    std::fs::write(dir.path().join("t.toml"), sweep).unwrap();
    let o = vibrobed(&["sweep", "t.toml", "--out", "s", "--jobs", "2"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("6 runs done now in") && text(&o).contains("0 already done"), "{}", text(&o));
    let results = dir.path().join("s/results.csv");
    let full = std::fs::read_to_string(&results).unwrap();
    let rows: Vec<&str> = full.lines().skip(1).collect();
    assert_eq!(rows.len(), 6);
    // dt = 1/20 cycle is far beyond the bound: those runs go unstable and say so.
    assert_eq!(rows.iter().filter(|r| r.contains(",unstable,")).count(), 3, "{full}");
    assert_eq!(rows.iter().filter(|r| r.contains(",ok,")).count(), 3, "{full}");
    // An interruption: one row lost and the last one torn in half.
    let mut cut: Vec<String> = full.lines().map(str::to_string).collect();
    cut.remove(2);
    let last = cut.pop().unwrap();
    cut.push(last[..last.len() / 2].to_string());
    std::fs::write(&results, cut.join("\n")).unwrap();
    let o = vibrobed(&["sweep", "t.toml", "--out", "s"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("2 runs done now in") && text(&o).contains("4 already done"), "{}", text(&o));
    // The same rows as before the interruption, wall times aside.
    let rows_of = |text: &str| {
        let mut r = csv::Reader::from_reader(text.as_bytes());
        let seconds = r.headers().unwrap().iter().position(|h| h == "wall_seconds").unwrap();
        let mut rows: Vec<Vec<String>> = r
            .records()
            .map(|rec| {
                rec.unwrap()
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| *k != seconds)
                    .map(|(_, f)| f.to_string())
                    .collect()
            })
            .collect();
        rows.sort();
        rows
    };
    assert_eq!(rows_of(&std::fs::read_to_string(&results).unwrap()), rows_of(&full));
}

#[test]
fn a_sweep_records_a_scene_its_checks_refuse_once_and_does_not_retry_it() {
    let dir = tempfile::tempdir().unwrap();
    // Without allow_unstable_dt, dt = 1/20 cycle is refused before the first step.
    let sweep = "name = \"t\"\n[set]\nn = 100\nwidth = 20.0\ncycles = 1\n\
                 [[axis]]\nkeys = [\"steps_per_cycle\"]\nvalues = [2500, 20]\n";
    std::fs::write(dir.path().join("t.toml"), sweep).unwrap();
    let o = vibrobed(&["sweep", "t.toml", "--out", "s", "--jobs", "2"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let full = std::fs::read_to_string(dir.path().join("s/results.csv")).unwrap();
    let refused: Vec<&str> = full.lines().filter(|r| r.contains(",refused,")).collect();
    assert_eq!(refused.len(), 1, "{full}");
    assert!(refused[0].contains("beyond the stability bound"), "the reason is kept: {full}");
    assert_eq!(full.lines().filter(|r| r.contains(",ok,")).count(), 1, "{full}");
    let o = vibrobed(&["sweep", "t.toml", "--out", "s"], dir.path());
    assert!(text(&o).contains("0 runs done now") && text(&o).contains("2 already done"), "{}", text(&o));
}

#[test]
fn a_sweep_file_with_a_bad_value_is_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.toml"),
        "name = \"t\"\n[[axis]]\nkeys = [\"n\"]\nvalues = [100, 1000000000000]\n",
    )
    .unwrap();
    let o = vibrobed(&["sweep", "bad.toml", "--out", "s"], dir.path());
    assert!(!o.status.success());
    assert!(
        text(&o).contains("bad.toml") && text(&o).contains("`n`") && text(&o).contains("between 1 and"),
        "{}",
        text(&o)
    );
    assert!(!dir.path().join("s").exists(), "nothing ran");
}

/// A bench whose history file has another layout is refused before it times
/// anything, so with no LAMMPS to be found it still names the history, and the
/// file is left as it was.
#[test]
fn a_bench_refuses_a_foreign_history_before_timing_anything() {
    let dir = tempfile::tempdir().unwrap();
    let history = dir.path().join("old.csv");
    std::fs::write(&history, "date,git\n1,2\n").unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_vibrobed"))
        .args(["bench", "--history", "old.csv", "--scaling", "300"])
        .env("VIBROBED_LMP", dir.path().join("no-lammps-here"))
        .current_dir(dir.path())
        .output()
        .unwrap();
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(1), "{msg}");
    assert!(msg.contains("old.csv: its header is `date,git`"), "{msg}");
    assert_eq!(std::fs::read_to_string(&history).unwrap(), "date,git\n1,2\n");
}

/// Every way the command line refuses: the exit code, the words, no panic, and
/// nothing written where nothing should be.
#[test]
fn every_cli_error_path_says_what_is_wrong_without_panicking() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("a-file"), "").unwrap();
    std::fs::create_dir_all(d.join("has-report")).unwrap();
    std::fs::write(d.join("has-report/REPORT.md"), "mine").unwrap();
    std::fs::create_dir_all(d.join("has-deck")).unwrap();
    std::fs::write(d.join("has-deck/in.bed"), "mine").unwrap();
    std::fs::create_dir_all(d.join("other-sweep")).unwrap();
    std::fs::write(d.join("other-sweep/results.csv"), "a,b\n1,2\n").unwrap();
    std::fs::write(d.join("s.toml"), "name = \"s\"\n[set]\nn = 50\nwidth = 20.0\ncycles = 1\n").unwrap();
    let cases: &[(&[&str], i32, &str)] = &[
        (&[], 2, "Usage"),
        (&["frobnicate"], 2, "unrecognized subcommand"),
        (&["run", "--threads", "many"], 2, "invalid value"),
        (&["run", "--resume", "x", "--set", "n=3"], 2, "cannot be used with"),
        (&["run", "nosuch.toml"], 1, "cannot read the scene file"),
        (&["run", "--out", "a-file"], 1, "exists and is not a folder"),
        (&["run", "--set", "steps_per_cycle=100", "--out", "r"], 1, "--allow-unstable-dt"),
        (&["scene", "--set", "width=-1"], 1, "`width`: must be > 0"),
        (&["run", "--set", "width=1e308", "--out", "w"], 1, "`width`: must be at most"),
        (&["run", "--set", "name=../../escape"], 1, "`name`: must be 1 to 100 ASCII letters"),
        (&["run", "--set", "gamma_n=1e12", "--out", "g"], 1, "the largest a scene allows, is not stable"),
        (&["run", "--set", "steps_per_cycle=10", "--out", "s10"], 1, "`steps_per_cycle` = 10 gives dt"),
        (&["xcheck", "--out", "a-file"], 1, "exists and is not a folder"),
        (&["deck", "--engine", "liggghts", "--out", "dk"], 1, "LIGGGHTS runs only the hooke law"),
        (&["deck", "--engine", "lammps", "--out", "has-deck"], 1, "already holds a deck"),
        (&["deck", "--engine", "gromacs", "--out", "dk2"], 2, "invalid value"),
        (&["xcheck", "--out", "has-report"], 1, "already holds a report"),
        (&["xcheck", "--suite", "huge"], 1, "huge: not a built-in suite (quick, full)"),
        (
            &["xcheck", "--set", "model=wca", "--engine", "liggghts", "--out", "x1"],
            1,
            "runs only the hooke law",
        ),
        (&["xcheck", "--set", "model=hooke", "--out", "x2"], 1, "no engine can run this scene"),
        (&["xcheck", "s.toml", "--suite", "quick"], 2, "cannot be used with"),
        (&["xcheck", "--set", "model=wca", "--seeds", "1"], 2, "1 is not in 2..=256"),
        (&["xcheck", "--set", "gamma_n=-1"], 1, "`gamma_n`"),
        (
            &["run", "--set", "limit_damping=contact", "--out", "ld"],
            1,
            "`limit_damping`: applies to the granular",
        ),
        (&["run", "--set", "limit_damping=yes", "--out", "ld"], 1, "`limit_damping`"),
        (&["convergence", "--out", "has-report"], 1, "already holds a report"),
        (&["sweep", "nosuch.toml"], 1, "cannot read the sweep file"),
        (&["sweep", "s.toml", "--jobs", "0"], 2, "0 is not in 1..=1024"),
        (&["sweep", "s.toml", "--shard", "0/1", "--slurm", "2"], 2, "cannot be used with"),
        (&["sweep", "s.toml", "--out", "other-sweep"], 1, "choose another --out"),
        (&["paper", "--sweeps", "nowhere", "--out", "p"], 1, "cannot read the sweep file"),
        (&["bench", "--scaling", "0"], 2, "0 is not in 1..=1000000"),
        (&["bench", "--scaling", "2000000"], 2, "2000000 is not in 1..=1000000"),
        (&["bench", "--cycles", "0"], 2, "0 is not in 1..=1000"),
    ];
    for (args, code, says) in cases {
        let o = vibrobed(args, d);
        let msg = text(&o);
        assert_eq!(o.status.code(), Some(*code), "{args:?}: {msg}");
        assert!(msg.contains(says), "{args:?}: expected `{says}` in: {msg}");
        assert!(!msg.contains("panicked"), "{args:?}: {msg}");
    }
    assert_eq!(std::fs::read_to_string(d.join("has-report/REPORT.md")).unwrap(), "mine");
    assert_eq!(std::fs::read_to_string(d.join("has-deck/in.bed")).unwrap(), "mine");
    for never in ["r", "dk", "dk2", "p", "w", "../escape", "g", "s10", "x1", "x2", "ld"] {
        assert!(!d.join(never).exists(), "{never} was written by a refused command");
    }
}

#[test]
fn an_onset_search_writes_its_brackets_and_resumes_without_running_again() {
    let dir = tempfile::tempdir().unwrap();
    let onset = "name = \"t\"\n[set]\nn = 100\nwidth = 20.0\ncycles = 4\n\
                 [[axis]]\nkeys = [\"gamma_n\", \"gamma_s\"]\nvalues = [2.0, 4.0]\n\
                 [onset]\nscan = [0.8, 1.6]\nresolution = 0.4\nseeds = [1, 2, 3]\n";
    std::fs::write(dir.path().join("o.toml"), onset).unwrap();
    let o = vibrobed(&["onset", "o.toml", "--out", "out", "--jobs", "2"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let csv = std::fs::read_to_string(dir.path().join("out/onset.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("gamma_n+gamma_s,onset_low,onset_high,onset"), "{csv}");
    assert_eq!(lines.len(), 3, "one row a point: {csv}");
    // Every probe of the scan ran with every seed.
    for line in &lines[1..] {
        assert!(line.contains("0.8:") && line.contains("1.6:") && line.matches("/3").count() >= 2, "{line}");
    }
    let rows = std::fs::read_to_string(dir.path().join("out/results.csv")).unwrap().lines().count();
    assert!(rows > 2 * 2 * 3, "{rows} lines");
    let again = vibrobed(&["onset", "o.toml", "--out", "out"], dir.path());
    assert!(again.status.success() && text(&again).contains("0 probes run now"), "{}", text(&again));
    // An onset file is not a sweep, nor the reverse; a bad [onset] names its key.
    let o = vibrobed(&["sweep", "o.toml", "--out", "s"], dir.path());
    assert!(!o.status.success() && text(&o).contains("vibrobed onset"), "{}", text(&o));
    std::fs::write(dir.path().join("bad.toml"), onset.replace("resolution = 0.4", "resolution = -1"))
        .unwrap();
    let o = vibrobed(&["onset", "bad.toml"], dir.path());
    assert!(!o.status.success() && text(&o).contains("onset.resolution"), "{}", text(&o));
    // Probes closer than the grid keeps them apart would merge into one (finding M).
    for (k, (from, to)) in
        [("resolution = 0.4", "resolution = 1e-10"), ("scan = [0.8, 1.6]", "scan = [0.8, 0.8000000001]")]
            .iter()
            .enumerate()
    {
        let file = format!("fine{k}.toml");
        std::fs::write(dir.path().join(&file), onset.replace(from, to)).unwrap();
        let o = vibrobed(&["onset", &file, "--out", "fine"], dir.path());
        let key = if k == 0 { "onset.resolution" } else { "onset.scan" };
        assert!(!o.status.success() && text(&o).contains(key), "{to}: {}", text(&o));
        assert!(!dir.path().join("fine").exists(), "{to}: ran");
    }
    std::fs::write(dir.path().join("plain.toml"), "name = \"p\"\n").unwrap();
    let o = vibrobed(&["onset", "plain.toml"], dir.path());
    assert!(!o.status.success() && text(&o).contains("[onset]"), "{}", text(&o));
}

#[test]
fn the_paper_report_renders_from_a_folder_without_results_and_says_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let sweeps = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/paper");
    let o =
        vibrobed(&["paper", "--report-only", "--out", "p", "--sweeps", sweeps.to_str().unwrap()], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let report = std::fs::read_to_string(dir.path().join("p/REPORT.md")).unwrap();
    for sweep in [
        "null-still",
        "onset-fig2",
        "fig2-near-onset",
        "fig3-near-onset",
        "fig1-native",
        "fig2-accel",
        "nowave",
        "sublift-width",
        "case3-long",
    ] {
        assert!(report.contains(&format!("`{sweep}` has no results")), "{sweep}:\n{report}");
    }
}

#[test]
fn results_take_the_umask_and_a_failed_write_to_stdout_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let o = vibrobed(
        &["run", "--set", "cycles=1", "--set", "n=50", "--set", "width=20", "--out", "r"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let status = std::fs::read_to_string("/proc/self/status").unwrap();
        let umask = status
            .lines()
            .find_map(|l| l.strip_prefix("Umask:"))
            .map(|u| u32::from_str_radix(u.trim(), 8).unwrap());
        let expected = 0o666 & !umask.unwrap_or(0o022);
        for f in ["scene.toml", "summary.json", "thermo.csv", "final.lammpstrj"] {
            let mode = std::fs::metadata(dir.path().join("r").join(f)).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, expected, "{f}: {mode:o}, the umask gives {expected:o}");
        }
    }
    if Path::new("/dev/full").exists() {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_vibrobed")).arg("scene").stdout(full).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains("cannot write to standard output") && !err.contains("panicked"), "{err}");
        // Help and version too: written to a full disk they are an error, not exit 0.
        for arg in ["--help", "--version"] {
            let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
            let o = Command::new(env!("CARGO_BIN_EXE_vibrobed")).arg(arg).stdout(full).output().unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{arg}: {err}");
            assert!(err.contains("cannot write to standard output"), "{arg}: {err}");
        }
    }
}

/// The README's sample output is what the default run prints today: every line
/// but the speed and the folder, which depend on the machine and the clock, and
/// those two in their form.
#[test]
fn the_readme_shows_what_the_default_run_prints() {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let block = readme
        .split("<!-- default-run -->")
        .nth(1)
        .and_then(|b| b.split("<!-- /default-run -->").next())
        .expect("README.md marks the default run's output");
    let shown: Vec<&str> = block.lines().filter(|l| !l.is_empty() && !l.starts_with("```")).collect();
    let dir = tempfile::tempdir().unwrap();
    let o = vibrobed(&["run"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let printed = String::from_utf8_lossy(&o.stdout).to_string();
    let printed: Vec<&str> = printed.lines().collect();
    assert_eq!(shown.len(), printed.len(), "README:\n{}\nprinted:\n{}", shown.join("\n"), printed.join("\n"));
    for (s, p) in shown.iter().zip(&printed) {
        for (prefix, form) in [("speed: ", " atom-steps/s on "), ("files: ", "runs/fig1-")] {
            if s.starts_with(prefix) {
                assert!(p.starts_with(prefix) && p.contains(form) && s.contains(form), "{s:?} against {p:?}");
            }
        }
        if !s.starts_with("speed: ") && !s.starts_with("files: ") {
            assert_eq!(s, p, "the README's line differs from the run's");
        }
    }
}

/// A LAMMPS data file of `atoms` (x, y) at rest, with the box `xlo xhi`.
fn data_file(path: &Path, atoms: &[(f64, f64)], xbox: (f64, f64)) {
    let mut t = format!(
        "LAMMPS data\n\n{} atoms\n1 atom types\n{} {} xlo xhi\n0 20 ylo yhi\n",
        atoms.len(),
        xbox.0,
        xbox.1
    );
    t += "-0.5 0.5 zlo zhi\n\nAtoms # atomic\n\n";
    for (i, (x, y)) in atoms.iter().enumerate() {
        t += &format!("{} 1 {x:e} {y:e} 0\n", i + 1);
    }
    t += "\nVelocities\n\n";
    for i in 0..atoms.len() {
        t += &format!("{} 0 0 0\n", i + 1);
    }
    std::fs::write(path, t).unwrap();
}

/// What each message says is what happened (issue 35, J and K).
#[test]
fn messages_name_what_is_wrong_and_what_would_help() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = |extra: &[&str]| {
        let o = vibrobed(&[&["run", "--set", "width=20", "--set", "cycles=1"], extra].concat(), d);
        (o.status.code(), text(&o))
    };
    // The disc that flew off is named, not its companion on the bottom.
    data_file(&d.join("far.data"), &[(5.0, 1e300), (10.0, 1.0)], (0.0, 20.0));
    let (code, msg) = run(&["--set", "initial.lammps_data=far.data", "--out", "o1"]);
    assert!(code == Some(1) && msg.contains("atom 1 at") && !msg.contains("atom 2"), "{msg}");
    // Coincident discs: no time step resolves them, so none is offered.
    data_file(&d.join("co.data"), &[(5.0, 1.0), (5.0, 1.0)], (0.0, 20.0));
    let (code, msg) = run(&["--set", "initial.lammps_data=co.data", "--out", "o2"]);
    assert!(
        code == Some(1) && msg.contains("no time step resolves") && !msg.contains("steps_per_cycle >="),
        "{msg}"
    );
    // A device or a folder as a data file is called what it is.
    for (path, says) in [("/dev/zero", "not a regular file"), ("/tmp", "is a folder")] {
        let (code, msg) = run(&["--set", &format!("initial.lammps_data={path}"), "--out", "o3"]);
        assert!(code == Some(1) && msg.contains(says) && !msg.contains("no such file"), "{path}: {msg}");
    }
    // A box that is not the container's is refused, naming both (K).
    data_file(&d.join("box.data"), &[(5.0, 1.0), (10.0, 1.0)], (0.0, 20.0));
    let o =
        vibrobed(&["run", "--set", "initial.lammps_data=box.data", "--set", "cycles=1", "--out", "o4"], d);
    let msg = text(&o);
    assert!(
        o.status.code() == Some(1) && msg.contains("its box is 0 ... 20") && msg.contains("W = 150"),
        "{msg}"
    );
    assert!(msg.contains("set width = 20"), "{msg}");
    // Far beyond the stability bound, allowed, is not called stable.
    let (_, msg) =
        run(&["--set", "n=100", "--set", "steps_per_cycle=40", "--allow-unstable-dt", "--out", "o5"]);
    assert!(msg.contains("times the stability bound") && !msg.contains("stable, but"), "{msg}");
    // Gravity so weak that no heap fits: the count stays in the scanned range.
    let (code, _) = run(&["--set", "n=100", "--set", "g_s=1e-300", "--set", "cycles=2", "--out", "o6"]);
    assert_eq!(code, Some(0));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("o6/summary.json")).unwrap()).unwrap();
    let heaps = summary["wave"]["heaps"].as_f64().unwrap();
    assert!((1.0..=5.0).contains(&heaps), "heaps {heaps} outside the scan's 1 ... W/4");
    for never in ["o1", "o2", "o3", "o4"] {
        assert!(!d.join(never).exists(), "{never} was written by a refused run");
    }
}

/// Without gravity discs fly beyond the density profile's top: the file says how
/// many per sample it leaves out, so each phase still accounts for every disc (E).
#[test]
fn the_density_profile_accounts_for_every_disc() {
    let dir = tempfile::tempdir().unwrap();
    let o = vibrobed(
        &[
            "run",
            "--set",
            "g_s=0",
            "--set",
            "n=100",
            "--set",
            "width=20",
            "--set",
            "cycles=30",
            "--set",
            "output.density_bin=0.01",
            "--out",
            "r",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let mut rd = csv::Reader::from_path(dir.path().join("r/density.csv")).unwrap();
    assert_eq!(rd.headers().unwrap().iter().next_back(), Some("above"));
    let mut per_phase = std::collections::BTreeMap::<String, (f64, f64)>::new();
    for r in rd.records().map(Result::unwrap) {
        let e = per_phase.entry(r[0].to_string()).or_default();
        e.0 += r[3].parse::<f64>().unwrap() * 20.0 * 0.01;
        e.1 = r[5].parse().unwrap();
    }
    assert!(per_phase.values().any(|(_, above)| *above > 0.0), "the test needs discs above the profile");
    for (phase, (inside, above)) in per_phase {
        assert!((inside + above - 100.0).abs() < 1e-9, "phase {phase}: {inside} inside + {above} above");
    }
}
