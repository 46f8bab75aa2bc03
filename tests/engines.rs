//! The cross-check harness against the real engines (LAMMPS 22 Jul 2025 from the
//! project's venv, LIGGGHTS 3.8.0 and Yade 2023.02a from Debian). Nothing here is
//! skipped: without an engine these tests fail with the install command.
//!
//! Behind the `engines` feature (`cargo test --features engines`, as
//! scripts/test.sh runs it): a plain `cargo test` needs no engine.
#![cfg(feature = "engines")]

use std::path::Path;
use vibrobed::Vec2;
use vibrobed::engine::deck::{DeckSettings, write_deck};
use vibrobed::engine::{Engine, run_deck, run_engine};
use vibrobed::physics::container::Frame;
use vibrobed::scene::initial::equilibrated;
use vibrobed::scene::{Drive, Scene};
use vibrobed::sim::integrator::SKIN;
use vibrobed::xcheck::exactness::{compare, compare_scenes};
use vibrobed::xcheck::plan::Plan;
use vibrobed::xcheck::suite::run_suite;
use vibrobed::xcheck::{ensembles, native_run};

fn scene(sets: &[&str]) -> Scene {
    let mut all = vec!["n=300".to_string(), "width=40".to_string(), "cycles=1".to_string()];
    all.extend(sets.iter().map(|s| s.to_string()));
    Scene::load(None, &all).unwrap()
}

fn deck_text(engine: Engine, sc: &Scene, dir: &Path) -> String {
    let lab = vibrobed::scene::initial::initial_state(sc).unwrap();
    let deck = write_deck(engine, sc, &lab, &DeckSettings::for_scene(sc), dir).unwrap();
    std::fs::read_to_string(deck).unwrap()
}

#[test]
fn decks_carry_the_scene_in_each_engines_words() {
    let dir = tempfile::tempdir().unwrap();
    let wca = deck_text(Engine::Lammps, &scene(&["gamma_n=3", "gamma_s=1.5"]), &dir.path().join("wca"));
    for must in [
        "atom_style      atomic",
        "pair_style      hybrid/overlay lj/cut 1.122462048309373e0 dpd/ext/tstat 0.0 0.0 1.122462048309373e0",
        "pair_coeff      * * lj/cut 2.5e-1 1.0",
        "pair_coeff      * * dpd/ext/tstat 3e0 1.5e0 0.0 0.0",
        "pair_modify     pair lj/cut shift yes",
        "wall/lj126 xlo EDGE 2.5e-1 1.0 1.122462048309373e0",
        "ylo v_yb",
        "variable        yb equal 1.2e0*sin(2.0*PI*v_t)",
        "fix             gravity all gravity 3.947841760435743e1 vector 0 -1 0",
        "-v_bot*1.5e0*vx-(v_lft+v_rgt)*3e0*vx",
        "timestep        4e-4",
        "fix             integrate all nve",
        "run             2500",
    ] {
        assert!(wca.contains(must), "wca deck lacks `{must}`:\n{wca}");
    }
    // Hertz, Eq. (10): k_N = (5/2) k / sqrt(R_eff), R_eff = 1/4 for pairs, 1/2 on walls.
    let hertz = deck_text(
        Engine::Lammps,
        &scene(&["model=hertz", "frame=container", "k=1e4"]),
        &dir.path().join("hertz"),
    );
    for must in [
        "atom_style      sphere",
        "set             type 1 mass 1.0",
        "pair_coeff      * * hertz 5e4 2e0 tangential linear_nohistory 1e0 1e12 damping velocity",
        "hertz 3.535533905932737e4",
        "yplane 0.5 NULL",
        "xplane 0.5 3.95e1",
        "variable        g_eff equal 3.947841760435743e1-(2.0*PI)^2*1.2e0*sin(2.0*PI*v_t)",
    ] {
        assert!(hertz.contains(must), "hertz deck lacks `{must}`:\n{hertz}");
    }
    let lig = deck_text(
        Engine::Liggghts,
        &scene(&["model=hooke", "frame=container", "k=2e4", "gamma_s=3"]),
        &dir.path().join("lig"),
    );
    for must in [
        "hooke/stiffness tangential no_history absolute_damping on",
        "kn peratomtypepair 1 2e4",
        "gamman_abs peratomtypepair 1 2e0",
        "gammat_abs peratomtypepair 1 3e0",
        "gammat peratomtypepair 1 3e0",
        "primitive type 1 yplane 0.5",
        "coefficientFriction peratomtypepair 1 1e12",
    ] {
        assert!(lig.contains(must), "LIGGGHTS deck lacks `{must}`:\n{lig}");
    }
    let yade = deck_text(
        Engine::Yade,
        &scene(&["model=hooke", "k=2e4", "gamma_n=3", "gamma_s=1.5", "limit_damping=normal"]),
        &dir.path().join("yade"),
    );
    for must in [
        "ViscElMat(kn=4e4, cn=6e0, ks=0.0, cs=3e0,",
        "Law2_ScGeom_ViscElPhys_Basic()",
        "b.state.blockedDOFs = \"zXYZ\"",
        "DT = 4e-4",
        "AMPLITUDE = 1.2e0",
        "LAB = \"lab\" == \"lab\"",
        "sys.path.insert(1, \"/",
    ] {
        assert!(yade.contains(must), "Yade deck lacks `{must}`:\n{yade}");
    }
    let paper = scene(&["model=hooke"]);
    let lab = vibrobed::scene::initial::initial_state(&paper).unwrap();
    let e = write_deck(Engine::Yade, &paper, &lab, &DeckSettings::for_scene(&paper), &dir.path().join("y2"));
    assert!(e.unwrap_err().to_string().contains("limit_damping = \"normal\""));
    // LAMMPS sorts its atoms in space unless told to keep the data file's order
    // (the engines verdict's control).
    assert!(!wca.contains("atom_modify"), "{wca}");
    let sc = scene(&["model=hooke", "frame=container"]);
    let lab = vibrobed::scene::initial::initial_state(&sc).unwrap();
    let unsorted = DeckSettings { sort_atoms: false, ..DeckSettings::for_scene(&sc) };
    let deck = std::fs::read_to_string(
        write_deck(Engine::Lammps, &sc, &lab, &unsorted, &dir.path().join("unsorted")).unwrap(),
    )
    .unwrap();
    assert!(deck.contains("atom_modify     sort 0 0.0"), "{deck}");
    // What an engine cannot run is refused with the reason.
    let lab = vibrobed::scene::initial::initial_state(&scene(&["model=hooke"])).unwrap();
    let e = write_deck(
        Engine::Lammps,
        &scene(&["model=hooke"]),
        &lab,
        &DeckSettings::for_scene(&scene(&[])),
        dir.path(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("frame = \"container\""), "{e}");
    let e = write_deck(
        Engine::Liggghts,
        &scene(&["frame=container"]),
        &lab,
        &DeckSettings::for_scene(&scene(&[])),
        dir.path(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("only the hooke law"), "{e}");
}

#[test]
fn a_deck_the_engine_rejects_is_an_error_with_its_message() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scene(&[]);
    let lab = vibrobed::scene::initial::initial_state(&sc).unwrap();
    let deck = write_deck(Engine::Lammps, &sc, &lab, &DeckSettings::for_scene(&sc), dir.path()).unwrap();
    let text = std::fs::read_to_string(&deck)
        .unwrap()
        .replace("pair_modify     pair lj/cut shift yes", "pair_modify     pair lj/cut shift sideways");
    std::fs::write(&deck, text).unwrap();
    let e = run_deck(Engine::Lammps, &deck).unwrap_err().to_string();
    assert!(e.contains("LAMMPS rejected") && e.contains("ERROR"), "{e}");
}

#[test]
fn a_missing_engine_names_the_install_script_or_the_variable() {
    // Run in a child so the environment change stays local.
    if std::env::var("VIBROBED_TEST_MISSING").is_ok() {
        let e = Engine::Lammps.binary().unwrap_err().to_string();
        assert!(e.contains("VIBROBED_LMP"), "{e}");
        return;
    }
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "a_missing_engine_names_the_install_script_or_the_variable"])
        .env("VIBROBED_TEST_MISSING", "1")
        .env("VIBROBED_LMP", "/nonexistent/lmp")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    // A renamed test would run nothing in the child and pass: it must run one.
    assert!(out.status.success() && stdout.contains("test result: ok. 1 passed"), "{stdout}");
}

#[test]
fn engine_output_is_parsed_and_starts_from_the_deck_state_exactly() {
    let dir = tempfile::tempdir().unwrap();
    for (engine, sets) in
        [(Engine::Lammps, vec!["frame=lab"]), (Engine::Liggghts, vec!["model=hooke", "frame=container"])]
    {
        let sc = scene(&sets);
        let lab = vibrobed::scene::initial::initial_state(&sc).unwrap();
        let settings =
            DeckSettings { steps: 500, skin: SKIN, dump_every: 100, thermo_every: 25, sort_atoms: true };
        let run = run_engine(engine, &sc, &lab, &settings, &dir.path().join(engine.name())).unwrap();
        assert_eq!(run.frames.len(), 6);
        assert_eq!(run.frames[5].step, 500);
        assert_eq!(run.frames[0].x, sc.container().shift(&lab, Frame::Lab, sc.frame, 0.0).x);
        assert_eq!(run.thermo.rows.len(), 21);
        let t = run.thermo.column("v_t").unwrap();
        assert!((t[20] - 500.0 * sc.dt()).abs() < 1e-12);
        assert!(run.thermo.column("v_vcmy").is_some());
        // The smallest centre-to-wall distance, which the harness checks for engine
        // walls passed beyond their plane: the lattice starts clear of every wall.
        for wall in ["b", "l", "r"] {
            let gap = run.thermo.column(&format!("v_gap{wall}")).unwrap();
            assert!(gap.iter().all(|g| *g > 0.5 && *g < sc.width / 2.0), "{wall}: {gap:?}");
        }
        // The log as parsed holds what the deck's state gives, computed here
        // independently: the steps, the centre-of-mass velocity, the kinetic
        // energy (mass 1, norm no) and the bottom gap at step 0.
        let steps = run.thermo.column("Step").unwrap();
        assert_eq!(steps, (0..=20).map(|k| 25.0 * k as f64).collect::<Vec<_>>());
        let start = sc.container().shift(&lab, Frame::Lab, sc.frame, 0.0);
        let n = start.v.len() as f64;
        let vcm = start.v.iter().fold(Vec2::zeros(), |a, v| a + v) / n;
        let ke: f64 = start.v.iter().map(|v| 0.5 * v.norm_squared()).sum();
        let bottom = sc.container().walls_at(sc.frame, 0.0).bottom;
        let gap_b = start.x.iter().map(|p| p.y - bottom).fold(f64::INFINITY, f64::min);
        let first = |c: &str| run.thermo.column(c).unwrap()[0];
        let close = |a: f64, b: f64, what: &str| {
            assert!(
                (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                "{}: {what} {a} in the log, {b} from the state",
                engine.name()
            )
        };
        close(first("v_vcmx"), vcm.x, "vcm x");
        close(first("v_vcmy"), vcm.y, "vcm y");
        close(first("KinEng"), ke, "kinetic energy");
        close(first("v_gapb"), gap_b, "bottom gap");
    }
}

/// Every deck, with gamma_n != gamma_s (so x_t = gamma_s / gamma_n and any
/// gamman / gammat mix-up are run): the right deck follows the native run to
/// within 100 floors, and one with gamma_s or gamma_n 10 % off does not.
#[test]
fn every_deck_sees_a_ten_percent_wrong_gamma_n_or_gamma_s_in_the_exactness_check() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(Engine, &[&str]); 6] = [
        (Engine::Lammps, &["model=wca", "frame=lab"]),
        (Engine::Lammps, &["model=hertz", "frame=container"]),
        (Engine::Lammps, &["model=hooke", "k=2e4", "frame=container"]),
        (Engine::Liggghts, &["model=hooke", "k=2e4", "frame=container"]),
        (Engine::Yade, &["model=hooke", "k=2e4", "frame=container", "limit_damping=normal"]),
        (Engine::Yade, &["model=hooke", "k=2e4", "frame=lab", "limit_damping=normal"]),
    ];
    for (engine, sets) in cases {
        let sc = scene(&[sets, &["gamma_n=3", "gamma_s=1"][..]].concat());
        let label = format!("{} {}", engine.name(), sets.join(" "));
        let at = dir.path().join(label.replace(' ', "_"));
        let lab = equilibrated(&sc, 3).unwrap();
        let right = compare(engine, &sc, &lab, 1000, 100, &at.join("right")).unwrap();
        assert!(right.worst_floor_ratio() <= 1.0, "{label}: {right:?}");
        for (key, wrong_scene) in [
            ("gamma_s", {
                let mut w = sc.clone();
                w.gamma_s *= 1.1;
                w
            }),
            ("gamma_n", {
                let mut w = sc.clone();
                w.gamma_n *= 1.1;
                w
            }),
        ] {
            let wrong = compare_scenes(engine, &sc, &wrong_scene, &lab, 1000, 100, &at.join(key)).unwrap();
            println!(
                "{label}: right {:.3}, {key} 10 % off {:.3e} floors",
                right.worst_floor_ratio(),
                wrong.worst_floor_ratio()
            );
            assert!(wrong.worst_floor_ratio() > 100.0, "{label}, {key} 10 % off passed: {wrong:?}");
        }
    }
}

#[test]
fn the_container_work_from_the_momentum_balance_matches_the_native_ledger() {
    // D = W_in - dE with W_in from the centre-of-mass velocity every 25 steps (what
    // the engines report) against the ledger's exact booking, in both frames.
    for frame in ["lab", "container"] {
        let sc = Scene::load(
            None,
            &[
                "n=300".into(),
                "width=40".into(),
                "cycles=4".into(),
                "output.transient_cycles=1".into(),
                format!("frame={frame}"),
            ],
        )
        .unwrap();
        let lab = vibrobed::scene::initial::initial_state(&sc).unwrap();
        let run = native_run(
            &sc,
            &lab,
            &DeckSettings {
                steps: sc.steps,
                skin: SKIN,
                dump_every: 125,
                thermo_every: 25,
                sort_atoms: true,
            },
        )
        .unwrap();
        let observed = ensembles::observe(&sc, &run, false).unwrap().dissipated_per_cycle;
        let mut sim = vibrobed::sim::integrator::Simulation::new(sc.setup(), &lab).unwrap();
        for _ in 0..sc.steps_per_cycle {
            sim.step().unwrap();
        }
        let before = sim.ledger;
        for _ in sc.steps_per_cycle..sc.steps {
            sim.step().unwrap();
        }
        let ledger = sim.ledger.since(&before).dissipated() / 3.0;
        println!("{frame}: momentum balance {observed:.6e}, ledger {ledger:.6e}");
        assert!(((observed - ledger) / ledger).abs() < 2e-3, "{frame}: {observed} vs {ledger}");
    }
}

/// Processes whose working folder lies under `dir` (the engine runs of a sweep there).
fn processes_in(dir: &Path) -> Vec<String> {
    let Ok(dir) = dir.canonicalize() else { return Vec::new() };
    std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            let cwd = std::fs::read_link(p.join("cwd")).ok()?;
            cwd.starts_with(&dir).then(|| std::fs::read_to_string(p.join("comm")).unwrap_or_default())
        })
        .collect()
}

#[test]
fn a_stopped_sweep_stops_its_engine_runs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep = "name = \"t\"\nengine = \"lammps\"\n[set]\nn = 300\nwidth = 40.0\ncycles = 400\n\
                 [[axis]]\nkeys = [\"seed\"]\nvalues = [1, 2, 3, 4]\n";
    std::fs::write(d.join("t.toml"), sweep).unwrap();
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_vibrobed"))
        .args(["sweep", "t.toml", "--out", "s", "--jobs", "2"])
        .current_dir(d)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Until both engines run (the venv's lmp script starts the binary as its
    // child, and the binary writes its log): a stop before that would not show
    // whether the binary itself is stopped.
    let t0 = std::time::Instant::now();
    let logs = || {
        std::fs::read_dir(d.join("s/runs"))
            .map(|dirs| dirs.filter(|e| e.as_ref().is_ok_and(|e| e.path().join("log.txt").is_file())).count())
            .unwrap_or(0)
    };
    while logs() < 2 {
        assert!(t0.elapsed().as_secs() < 120, "the engine runs never started");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    let term = std::process::Command::new("kill").args(["-TERM", &child.id().to_string()]).status();
    assert!(term.unwrap().success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("interrupted"), "{err}");
    // Stopped, not failed (exit 75), and it does not promise checkpoints that
    // an engine run does not keep.
    assert_eq!(out.status.code(), Some(75), "{err}");
    assert!(err.contains("start again") && !err.contains("saved at their checkpoints"), "{err}");
    let left = processes_in(&d.join("s/runs"));
    assert!(left.is_empty(), "engine processes outlived the sweep: {left:?}");
    let results = std::fs::read_to_string(d.join("s/results.csv")).unwrap();
    assert_eq!(results.lines().count(), 1, "a stopped engine run was recorded: {results}");
}

/// The quick suite's statistics (not only its exactness) see a deck whose gamma_n
/// is 10 % off, on every bed that has statistics and in every engine (wca and
/// hertz in LAMMPS, hooke in LAMMPS, LIGGGHTS and Yade in both frames), and pass
/// the right LAMMPS hooke deck (the quick suite itself passes every right deck).
/// The right half fails by chance at the suite's false-alarm rate, 1 %.
#[test]
fn the_quick_statistics_fail_every_deck_with_gamma_n_ten_percent_off_and_pass_the_right_one() {
    let quick = Plan::suite("quick").unwrap();
    let mut wrong = Vec::new();
    for c in quick.cases.iter().filter(|c| !c.metrics.is_empty()) {
        for &engine in &c.engines {
            let mut case = c.clone();
            case.label = format!("{}, {} deck with gamma_n 10 % off", c.label, engine.name());
            case.engines = vec![engine];
            case.exactness = false;
            // Every bed at the suite's own seeds. On the stiff hooke bed a 10 % gamma_n
            // moves the kinetic energy by 7-11 standard errors at 8 seeds (measured), too
            // close to LIGGGHTS's bound of ~7.7 for a test of power: one run gave 6.9
            // (2026-12-17). The shift grows as the root of the seeds. On the wca and
            // hertz beds it moves by 2-3 %, and the granular temperature by about 9
            // standard errors at the suite's 16 seeds (measured 2026-12-16).
            case.engine_scene.gamma_n *= 1.1;
            wrong.push(case);
        }
    }
    // wca and hertz in LAMMPS; hooke in LAMMPS and LIGGGHTS; Yade in both frames;
    // hooke with friction in LAMMPS.
    assert_eq!(wrong.len(), 7);
    let mut right = quick.cases.iter().find(|c| c.scene.model.name() == "hooke").unwrap().clone();
    right.label = "right LAMMPS hooke deck".into();
    right.engines = vec![Engine::Lammps];
    right.exactness = false;
    for (cases, agrees) in [(vec![right], true), (wrong, false)] {
        let plan = Plan { control: None, cases, ..quick.clone() };
        let dir = tempfile::tempdir().unwrap();
        let outcome = run_suite(&plan, dir.path()).unwrap();
        println!("{}", outcome.table);
        assert!(outcome.verdicts.iter().all(|v| v.group == "statistics"));
        if agrees {
            assert!(outcome.failures.is_empty(), "{}", outcome.table);
        } else {
            for case in &plan.cases {
                let failed = outcome.verdicts.iter().any(|v| !v.ok && v.name.starts_with(&case.label));
                assert!(failed, "{} passed every statistic:\n{}", case.label, outcome.table);
            }
        }
    }
}

/// The statistics see a wrong shear damping and a wrong stiffness too, not only
/// gamma_n: the quick suite's LAMMPS hooke bed with gamma_s, and with k, 10 % off.
#[test]
fn the_quick_statistics_fail_a_deck_with_gamma_s_or_k_ten_percent_off() {
    let quick = Plan::suite("quick").unwrap();
    let hooke =
        quick.cases.iter().find(|c| c.scene.model.name() == "hooke" && c.engines.contains(&Engine::Lammps));
    let edits: [(&str, Edit); 2] = [("gamma_s", |s| s.gamma_s *= 1.1), ("k", |s| s.k *= 1.1)];
    each_wrong_lammps_deck_fails_a_statistic(&quick, hooke.unwrap(), &edits);
}

type Edit = fn(&mut Scene);

/// `bed` of the suite `suite` against a LAMMPS deck with each of `edits` made:
/// every one fails some statistic.
fn each_wrong_lammps_deck_fails_a_statistic(
    suite: &Plan,
    bed: &vibrobed::xcheck::plan::Case,
    edits: &[(&str, Edit)],
) {
    let cases: Vec<_> = edits
        .iter()
        .map(|(key, edit)| {
            let mut case = bed.clone();
            case.label = format!("{}, LAMMPS deck with {key} 10 % off", bed.label);
            case.engines = vec![Engine::Lammps];
            case.exactness = false;
            edit(&mut case.engine_scene);
            case
        })
        .collect();
    let plan = Plan { control: None, cases, ..suite.clone() };
    let dir = tempfile::tempdir().unwrap();
    let outcome = run_suite(&plan, dir.path()).unwrap();
    println!("{}", outcome.table);
    for case in &plan.cases {
        let failed = outcome.verdicts.iter().any(|v| !v.ok && v.name.starts_with(&case.label));
        assert!(failed, "{} passed every statistic:\n{}", case.label, outcome.table);
    }
}

/// limit_damping (no normal force attracts) is run in the engine's words: native
/// follows LAMMPS's `limit_damping` decks to within 100 floors, and a deck of the
/// paper's unlimited law does not (so the cut does act in this bed).
#[test]
fn limit_damping_follows_lammps_and_differs_from_the_papers_law() {
    let dir = tempfile::tempdir().unwrap();
    for model in [&["model=hooke", "k=2e4"][..], &["model=hertz"][..]] {
        let sc = scene(
            &[model, &["frame=container", "gamma_n=3", "gamma_s=1", "limit_damping=contact"][..]].concat(),
        );
        let at = dir.path().join(model[0]);
        let lab = equilibrated(&sc, 3).unwrap();
        let right = compare(Engine::Lammps, &sc, &lab, 1000, 100, &at.join("right")).unwrap();
        let mut paper = sc.clone();
        paper.limit_damping = vibrobed::physics::dissipation::LimitDamping::Off;
        let wrong = compare_scenes(Engine::Lammps, &sc, &paper, &lab, 1000, 100, &at.join("paper")).unwrap();
        println!(
            "{}: limited {:.3}, against the unlimited deck {:.3e} floors",
            model[0],
            right.worst_floor_ratio(),
            wrong.worst_floor_ratio()
        );
        assert!(right.worst_floor_ratio() <= 1.0, "{model:?}: {right:?}");
        assert!(wrong.worst_floor_ratio() > 100.0, "{model:?}: the cut did not act: {wrong:?}");
    }
}

/// Yade runs as a library in its own Python, not through its launcher, which
/// opens a TCP prompt and an XML-RPC server: the deck's process holds no socket
/// at any time it is looked at.
#[test]
fn a_yade_deck_opens_no_socket() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scene(&["model=hooke", "k=2e4", "frame=container", "limit_damping=normal"]);
    let lab = vibrobed::scene::initial::initial_state(&sc).unwrap();
    let deck = write_deck(Engine::Yade, &sc, &lab, &DeckSettings::for_scene(&sc), dir.path()).unwrap();
    let (python, _) = vibrobed::engine::yade_python().unwrap();
    let mut child = std::process::Command::new(python)
        .arg(deck.file_name().unwrap())
        .current_dir(dir.path())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut looked = 0;
    while child.try_wait().unwrap().is_none() {
        if let Ok(fds) = std::fs::read_dir(format!("/proc/{}/fd", child.id())) {
            looked += 1;
            for fd in fds.flatten() {
                let target =
                    std::fs::read_link(fd.path()).map(|t| t.display().to_string()).unwrap_or_default();
                assert!(!target.starts_with("socket:"), "the Yade deck holds {target}");
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    assert!(child.wait().unwrap().success());
    assert!(looked > 3, "the run ended before it was looked at ({looked} times)");
}

/// A `nan` in an engine's dump, end to end: LAMMPS runs the deck and its one-ulp
/// twin, `nan` is written over one coordinate of the last frame of the dump on
/// disk, and the dump read back through the reader and the comparison the
/// cross-check uses fails exactness, where the same dump undoctored passes; the
/// harness's engine run refuses such a dump by name.
#[test]
fn a_nan_written_into_an_engine_dump_fails_exactness_and_the_engine_run() {
    use vibrobed::engine::{first_not_finite, read_run};
    use vibrobed::xcheck::exactness::{calibrated, calibration, of_frames, one_ulp_moved};
    let dir = tempfile::tempdir().unwrap();
    let sc = scene(&["model=hooke", "k=2e4", "frame=container", "gamma_n=3", "gamma_s=1"]);
    let lab = equilibrated(&sc, 3).unwrap();
    let settings =
        DeckSettings { steps: 500, skin: SKIN, dump_every: 100, thermo_every: 100, sort_atoms: true };
    let (engine_dir, twin_dir) = (dir.path().join("engine"), dir.path().join("twin"));
    let run = run_engine(Engine::Lammps, &sc, &lab, &settings, &engine_dir).unwrap();
    let twin =
        run_engine(Engine::Lammps, &sc, &one_ulp_moved(&lab, sc.range()), &settings, &twin_dir).unwrap();
    let (start, calibrating) = calibration(Engine::Lammps, &lab, &settings);
    let run_c =
        run_engine(Engine::Lammps, &sc, &start, &calibrating, &dir.path().join("calibration")).unwrap();
    let calib = calibrated(Engine::Lammps, &run_c.frames, &lab).unwrap();
    let native = native_run(&sc, &lab, &settings).unwrap().frames;
    let right = of_frames(Engine::Lammps, &sc, &native, &run.frames, &twin.frames, &calib).unwrap();
    assert!(right.worst_floor_ratio() <= 1.0, "{right:?}");

    let dump = engine_dir.join("traj.dump");
    let text = std::fs::read_to_string(&dump).unwrap();
    let last = text.trim_end().lines().last().unwrap().to_string();
    let mut fields: Vec<&str> = last.split_whitespace().collect();
    fields[1] = "nan";
    let doctored_line = fields.join(" ");
    std::fs::write(&dump, text.replacen(&last, &doctored_line, 1)).unwrap();
    let doctored = read_run(&engine_dir).unwrap();
    let wrong = of_frames(Engine::Lammps, &sc, &native, &doctored.frames, &twin.frames, &calib).unwrap();
    assert!(wrong.worst_floor_ratio() > 1.0 && wrong.last().is_nan(), "a nan passed: {wrong:?}");
    let id: u64 = fields[0].parse().unwrap();
    assert_eq!(first_not_finite(&doctored), Some((id, 500)));
    assert_eq!(first_not_finite(&run), None);
}

/// `deck --force` with another engine replaces the old deck whole (finding N):
/// no LAMMPS input is left beside a Yade script; a deck refused for its scene
/// removes nothing.
#[test]
fn a_forced_deck_of_another_engine_leaves_no_old_deck_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_vibrobed"))
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let hooke = [
        "--set",
        "model=hooke",
        "--set",
        "k=2e4",
        "--set",
        "frame=container",
        "--set",
        "n=50",
        "--set",
        "width=20",
    ];
    let o = run(&[&["deck", "--engine", "lammps", "--out", "d"], &hooke[..]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let refused = run(&["deck", "--engine", "yade", "--out", "d", "--force"]);
    assert!(
        !refused.status.success() && dir.path().join("d/in.bed").is_file(),
        "a refused deck removed the old one"
    );
    let o = run(&[
        &["deck", "--engine", "yade", "--out", "d", "--force", "--set", "limit_damping=normal"],
        &hooke[..],
    ]
    .concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut left: Vec<String> = std::fs::read_dir(dir.path().join("d"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    left.sort();
    assert_eq!(left, ["bed.csv", "bed.py"]);
}

/// A deck whose physics is a little wrong in any one way fails the cheap
/// exactness check (1000 steps) with DISAGREES, never passes and never stops
/// the check with an error: the stiffness 1 % off either way, one step more or
/// less per cycle, the drive's amplitude, gravity and the width 1 % off, the
/// other frame, and a disc's mass and radius 1 % off (written into the deck).
#[test]
fn every_kind_of_wrong_deck_fails_the_exactness_check() {
    let dir = tempfile::tempdir().unwrap();
    type Edit = fn(&mut Scene);
    let scene_edits: [(&str, Edit); 8] = [
        ("k + 1 %", |s| s.k *= 1.01),
        ("k - 1 %", |s| s.k *= 0.99),
        ("steps_per_cycle + 1", |s| s.steps_per_cycle += 1),
        ("steps_per_cycle - 1", |s| s.steps_per_cycle -= 1),
        ("amplitude + 1 %", |s| s.drive = Drive::Amplitude(1.01 * s.drive.amplitude(s.g_s))),
        ("g_s + 1 %", |s| s.g_s *= 1.01),
        ("width + 1 %", |s| s.width *= 1.01),
        ("the other frame", |s| {
            s.frame = match s.frame {
                Frame::Lab => Frame::Container,
                Frame::Container => Frame::Lab,
            }
        }),
    ];
    let cases: [(Engine, &[&str]); 3] = [
        (Engine::Lammps, &["model=hooke", "k=2e4", "frame=container"]),
        (Engine::Lammps, &["model=wca", "frame=lab"]),
        (Engine::Liggghts, &["model=hooke", "k=2e4", "frame=container"]),
    ];
    let settings =
        DeckSettings { steps: 1000, skin: SKIN, dump_every: 100, thermo_every: 100, sort_atoms: true };
    let mut tried = std::collections::BTreeSet::new();
    for (engine, sets) in cases {
        let sc = scene(sets);
        let label = format!("{} {}", engine.name(), sets.join(" "));
        let at = dir.path().join(label.replace(' ', "_"));
        let lab = equilibrated(&sc, 3).unwrap();
        let right = compare(engine, &sc, &lab, 1000, 100, &at.join("right")).unwrap();
        assert!(right.worst_floor_ratio() <= 1.0, "{label}: {right:?}");
        for (what, edit) in &scene_edits {
            // The WCA law has no stiffness to set.
            if what.starts_with('k') && sc.model == vibrobed::physics::law::ModelKind::Wca {
                continue;
            }
            let mut wrong = sc.clone();
            edit(&mut wrong);
            // An engine that cannot run the wrong scene (LAMMPS moves no
            // granular walls in the lab frame) is not given it.
            if engine.can_run(&wrong).is_err() {
                continue;
            }
            tried.insert(*what);
            let r = compare_scenes(engine, &sc, &wrong, &lab, 1000, 100, &at.join(what.replace(' ', "_")))
                .unwrap_or_else(|e| panic!("{label}, {what}: the check stopped instead of judging: {e:#}"));
            println!("{label}: {what}: {:.3e} floors", r.worst_floor_ratio());
            assert!(r.worst_floor_ratio() > 1.0, "{label}, {what} passed: {r:?}");
        }
        // Mass and radius are the deck's own words: written wrong into it, in the
        // run and in its one-ulp floor and calibration runs alike.
        let moved = vibrobed::xcheck::exactness::one_ulp_moved(&lab, sc.range());
        let native = vibrobed::xcheck::native_run(&sc, &lab, &settings).unwrap().frames;
        for what in ["mass + 1 %", "radius + 1 %"] {
            let d = at.join(what.replace(' ', "_"));
            let run = |state: &vibrobed::physics::state::State, name: &str, settings: &DeckSettings| {
                let dir = d.join(name);
                let deck = write_deck(engine, &sc, state, settings, &dir).unwrap();
                if what.starts_with("mass") {
                    let text = std::fs::read_to_string(&deck).unwrap();
                    // `mass 1 1.0` for point particles, `set type 1 mass 1.0` for discs.
                    let wrong =
                        text.replace("mass 1.0", "mass 1.01").replace("mass            1 1.0", "mass 1 1.01");
                    assert_ne!(wrong, text, "{label}: the deck sets no unit mass");
                    std::fs::write(&deck, wrong).unwrap();
                } else {
                    wrong_radius(engine, &sc, &deck, &dir);
                }
                run_deck(engine, &deck).unwrap();
                vibrobed::engine::read_run(&dir).unwrap().frames
            };
            let (wrong, wrong_ulp) = (run(&lab, "engine", &settings), run(&moved, "engine_ulp", &settings));
            let (start, calibrating) = vibrobed::xcheck::exactness::calibration(engine, &lab, &settings);
            let wrong_all = vibrobed::xcheck::exactness::calibrated(
                engine,
                &run(&start, "engine_calibration", &calibrating),
                &lab,
            )
            .unwrap();
            let r =
                vibrobed::xcheck::exactness::of_frames(engine, &sc, &native, &wrong, &wrong_ulp, &wrong_all)
                    .unwrap();
            println!("{label}: {what}: {:.3e} floors", r.worst_floor_ratio());
            assert!(r.worst_floor_ratio() > 1.0, "{label}, {what} passed: {r:?}");
        }
    }
    assert_eq!(tried.len(), scene_edits.len(), "every wrong scene was tried somewhere: {tried:?}");
}

/// A disc's radius 1 % larger in the deck: the diameter column of a granular
/// data file, or the WCA's sigma and cutoff.
fn wrong_radius(engine: Engine, sc: &Scene, deck: &Path, dir: &Path) {
    if sc.model == vibrobed::physics::law::ModelKind::Wca {
        let text = std::fs::read_to_string(deck).unwrap();
        let line = text.lines().find(|l| l.starts_with("pair_coeff") && l.contains("lj/cut")).unwrap();
        let words: Vec<&str> = line.split_whitespace().collect();
        // pair_coeff * * lj/cut epsilon sigma
        assert_eq!(words.len(), 6, "{line}");
        let sigma: f64 = words[5].parse().unwrap();
        let wrong = format!("{} {:e}", words[..5].join(" "), 1.01 * sigma);
        std::fs::write(deck, text.replace(line, &wrong)).unwrap();
        return;
    }
    let data = dir.join(engine.data_file());
    let text = std::fs::read_to_string(&data).unwrap();
    let mut atoms = false;
    let wrong: Vec<String> = text
        .lines()
        .map(|l| {
            if l.starts_with("Atoms") {
                atoms = true;
            } else if l.starts_with("Velocities") {
                atoms = false;
            }
            let w: Vec<&str> = l.split_whitespace().collect();
            // id type diameter density x y z
            if atoms && w.len() == 7 {
                let d: f64 = w[2].parse().unwrap();
                format!("{} {} {:e} {}", w[0], w[1], 1.01 * d, w[3..].join(" "))
            } else {
                l.to_string()
            }
        })
        .collect();
    assert_ne!(wrong.join("\n"), text.trim_end(), "no diameter column changed");
    std::fs::write(&data, wrong.join("\n") + "\n").unwrap();
}

/// The frictional bed: native follows LAMMPS's linear_history deck within 100
/// floors, and a deck with mu or kt 10 % off, or a sphere's inertia for a
/// disc's, does not.
#[test]
fn the_frictional_deck_fails_with_mu_kt_or_inertia_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scene(&["model=hooke", "k=2e4", "frame=container", "friction=0.5", "amplitude=2"]);
    let lab = equilibrated(&sc, 3).unwrap();
    let right = compare(Engine::Lammps, &sc, &lab, 1000, 100, &dir.path().join("right")).unwrap();
    assert!(right.worst_floor_ratio() <= 1.0, "{right:?}");
    type Edit = fn(&mut vibrobed::physics::friction::Friction);
    let edits: [(&str, Edit); 3] = [
        ("mu", |f| f.mu *= 1.1),
        ("kt", |f| f.kt *= 1.1),
        ("inertia", |f| f.inertia = vibrobed::physics::friction::Inertia::Sphere),
    ];
    for (key, edit) in edits {
        let mut wrong = sc.clone();
        edit(wrong.friction.as_mut().unwrap());
        let r = compare_scenes(Engine::Lammps, &sc, &wrong, &lab, 1000, 100, &dir.path().join(key)).unwrap();
        println!("right {:.3}, {key} wrong {:.3e} floors", right.worst_floor_ratio(), r.worst_floor_ratio());
        assert!(r.worst_floor_ratio() > 100.0, "{key} wrong passed: {r:?}");
    }
}

/// The quick suite's frictional bed's statistics against a LAMMPS deck with mu,
/// and with kt, 10 % off: each fails some statistic. Only just: the kinetic
/// energy per phase reached z = 4.52 against its bound 4.43 (mu) and 4.58 against
/// 4.49 (kt) on 2026-12-25, every other metric agreeing, so 16 seeds have about
/// half a chance, not 80 %, of seeing either (exactness sees them at 10^11 floors).
/// The runs are deterministic, so the test does not flicker; a change that moves
/// these z below their bounds fails it, and then the seeds must grow.
#[test]
fn the_quick_statistics_fail_a_frictional_deck_with_mu_or_kt_ten_percent_off() {
    let quick = Plan::suite("quick").unwrap();
    let bed = quick
        .cases
        .iter()
        .find(|c| c.scene.friction.is_some())
        .expect("the quick suite has a frictional bed");
    let edits: [(&str, Edit); 2] = [
        ("mu", |s| s.friction.as_mut().unwrap().mu *= 1.1),
        ("kt", |s| s.friction.as_mut().unwrap().kt *= 1.1),
    ];
    each_wrong_lammps_deck_fails_a_statistic(&quick, bed, &edits);
}
