//! The command line, end to end through the real binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use vibrobed::io::{dump, lammps_data};

fn vibrobed(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vibrobed")).args(args).current_dir(cwd).output().expect("the binary runs")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

#[test]
fn default_scene_runs_end_to_end_and_writes_every_file() {
    let dir = tempfile::tempdir().unwrap();
    let o = vibrobed(&["run", "--set", "cycles=3", "--out", "r"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let out = dir.path().join("r");
    for f in
        ["scene.toml", "thermo.csv", "density.csv", "surface.csv", "summary.json", "final.lammpstrj", "snapshots.lammpstrj", "bed.svg", "surface.svg"]
    {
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
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in ["wave", "corr_lag1", "corr_lag2", "budget_error_rel", "steps", "wall_seconds", "atom_steps_per_second", "git_commit"] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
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
    let mut state = vibrobed::initial::initial_state(&scene).unwrap();
    state.v[3].x = 0.1 + 0.2; // a value with a long expansion
    let data = dir.path().join("start.data");
    std::fs::write(&data, lammps_data::render(&state, (0.0, 15.0), (-2.0, 40.0), "test")).unwrap();
    // n comes from the file; a data path in --set is taken from the working directory.
    let o = vibrobed(&["run", "--set", "initial.lammps_data=start.data", "--set", "width=15", "--set", "steps=1", "--out", "r"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let resolved = vibrobed::scene::Scene::load(Some(&dir.path().join("r/scene.toml")), &[]).unwrap();
    assert_eq!(resolved.n, 40);
    assert_eq!(vibrobed::initial::initial_state(&resolved).unwrap(), state);
    // A mismatched n is an error naming both.
    let o = vibrobed(&["run", "--set", "initial.lammps_data=start.data", "--set", "n=41", "--out", "q"], dir.path());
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
            body.lines().find_map(|l| l.strip_prefix(tag)).map(str::trim).unwrap_or_else(|| panic!("{} lacks {tag}", path.display())).to_string()
        };
        let (key, says) = (expect("# expect-key:"), expect("# expect:"));
        let file = path.to_str().unwrap();
        for args in [vec!["scene", file], vec!["run", file, "--out", "/nonexistent/never-written"]] {
            let o = vibrobed(&args, &bad);
            let msg = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{}: {msg}", path.display());
            assert!(!msg.contains("panicked"), "{}: {msg}", path.display());
            assert!(msg.contains(path.file_name().unwrap().to_str().unwrap()), "{}: error does not name the file: {msg}", path.display());
            assert!(msg.contains(&format!("`{key}`")), "{}: error does not name `{key}`: {msg}", path.display());
            assert!(msg.contains(&says), "{}: error does not say `{says}`: {msg}", path.display());
        }
        checked += 1;
    }
    assert!(checked >= 12);
}

#[test]
fn bad_overrides_name_the_override() {
    let dir = tempfile::tempdir().unwrap();
    for (set, says) in
        [("cycels=3", "unknown field"), ("n=-3", "invalid value"), ("gamma_n", "KEY=VALUE"), ("output.phase_bins=0", "between 1 and 1000")]
    {
        let o = vibrobed(&["run", "--set", set, "--out", "r"], dir.path());
        let msg = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{set}: {msg}");
        assert!(msg.contains("--set") && msg.contains(says) && !msg.contains("panicked"), "{set}: {msg}");
    }
    assert!(!dir.path().join("r").exists(), "nothing is written for a bad scene");
}
