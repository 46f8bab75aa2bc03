//! The bits of a run, guarded: SHA-256 checksums of every file a small run writes
//! (its summary without the wall-clock fields), and of the forces after one step,
//! per law, frame and thread count, against `tests/data/golden/runs.txt`.
//!
//! A refactoring must leave every line unchanged. A change that is meant to move
//! the last bits (a new summation order, say) regenerates the file with
//! `VIBROBED_BLESS_GOLDEN=1 cargo test --release --test golden`, and the diff of
//! `runs.txt` goes into the commit with the reason.

mod common;

use common::{text, vibrobed, vibrobed_with};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;
use vibrobed::scene::Scene;
use vibrobed::scene::initial::initial_state;
use vibrobed::sim::integrator::Simulation;

const GOLDEN: &str = "tests/data/golden/runs.txt";
/// The laws whose bits are held, the last with friction (its lines come last).
const LAWS: [&str; 4] = ["wca", "hooke", "hertz", "friction"];
const BLESS: &str = "VIBROBED_BLESS_GOLDEN";

/// Files of a run whose every byte is a result. `summary.json` is checked apart,
/// without the fields that measure the machine rather than the physics.
const FILES: &[&str] = &[
    "scene.toml",
    "thermo.csv",
    "density.csv",
    "surface.csv",
    "final.lammpstrj",
    "snapshots.lammpstrj",
    "bed.svg",
    "surface.svg",
];
const MACHINE_FIELDS: &[&str] =
    &["wall_seconds", "atom_steps_per_second", "steps_on_both_threads", "threads", "version", "git_commit"];

/// A bed of more discs than four stretches of the force pass (4 x 2048), so each
/// piece of a step has more than one stretch and two threads split it with
/// contacts across the split; three cycles rebuild the lists many times.
fn sets(law: &str, frame: &str) -> Vec<String> {
    let mut s: Vec<String> =
        ["n=9000", "width=120", "cycles=3", "seed=7"].iter().map(|s| s.to_string()).collect();
    s.push(format!("frame={frame}"));
    match law {
        "hooke" => s.extend(["model=hooke".into(), "k=5e4".into()]),
        "hertz" => s.extend(["model=hertz".into(), "k=1.82e4".into()]),
        // The linear law with friction: its spins and springs are in the checkpoint's bits.
        "friction" => s.extend(["model=hooke".into(), "k=5e4".into(), "friction=0.5".into()]),
        _ => s.push(format!("model={law}")),
    }
    s
}

fn sha(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// In the library, on `threads` threads: the checksums of the forces after one
/// step, and of the simulation's part of a checkpoint after one cycle.
fn library_checksums(law: &str, frame: &str, threads: usize) -> [(String, String); 2] {
    let scene = Scene::load(None, &sets(law, frame)).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut sim = Simulation::new(scene.setup(), &initial_state(&scene).unwrap()).unwrap();
        sim.step().unwrap();
        let mut bytes = Vec::new();
        for f in sim.forces() {
            for v in [f.total, f.pair_normal, f.pair_shear, f.wall_total, f.wall_dissipation] {
                bytes.extend(v.x.to_bits().to_le_bytes());
                bytes.extend(v.y.to_bits().to_le_bytes());
            }
        }
        let forces = sha(&bytes);
        sim.advance(scene.steps_per_cycle - 1).unwrap();
        let mut state = postcard::to_stdvec(&sim.state()).unwrap();
        if let Some(spin) = sim.spin() {
            state.extend(postcard::to_stdvec(&spin).unwrap());
        }
        let state = sha(&state);
        [("forces-after-one-step".into(), forces), ("checkpoint-state-after-one-cycle".into(), state)]
    })
}

/// Each checked file of one run through the binary, by name, with `env` set for it.
fn file_checksums(
    law: &str,
    frame: &str,
    threads: usize,
    dir: &Path,
    env: &[(&str, &str)],
) -> BTreeMap<String, String> {
    let tag: String = env.iter().map(|(_, v)| format!("-{v}")).collect();
    let out = dir.join(format!("{law}-{frame}-{threads}{tag}"));
    let mut args = vec!["--threads".to_string(), threads.to_string(), "run".to_string()];
    for s in sets(law, frame) {
        args.extend(["--set".to_string(), s]);
    }
    args.extend(["--out".to_string(), out.display().to_string()]);
    let o = vibrobed_with(&args.iter().map(String::as_str).collect::<Vec<_>>(), dir, env);
    assert!(o.status.success(), "{law} {frame} {threads} {env:?}: {}", text(&o));
    let mut sums = BTreeMap::new();
    for f in FILES {
        let bytes = std::fs::read(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        sums.insert(f.to_string(), sha(&bytes));
    }
    let mut summary: serde_json::Map<String, serde_json::Value> =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    for field in MACHINE_FIELDS {
        assert!(summary.remove(*field).is_some(), "summary.json lacks {field}");
    }
    sums.insert("summary.json".into(), sha(serde_json::to_string(&summary).unwrap().as_bytes()));
    sums
}

/// Each checked item of one run: its files, and the library's checksums.
fn run_checksums(law: &str, frame: &str, threads: usize, dir: &Path) -> BTreeMap<String, String> {
    let mut sums = file_checksums(law, frame, threads, dir, &[]);
    sums.extend(library_checksums(law, frame, threads));
    sums
}

fn measured() -> String {
    let dir = tempfile::tempdir().unwrap();
    let mut lines = String::new();
    for law in LAWS {
        for frame in ["lab", "container"] {
            for threads in [1, 2] {
                for (item, sum) in run_checksums(law, frame, threads, dir.path()) {
                    lines += &format!("{law} {frame} {threads} {item} {sum}\n");
                }
            }
        }
    }
    lines
}

#[test]
fn every_file_of_a_run_keeps_its_bits() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(GOLDEN);
    let now = measured();
    if std::env::var_os(BLESS).is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &now).unwrap();
        return;
    }
    let stored = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e}; write it with {BLESS}=1", path.display()));
    let changed: Vec<String> = stored
        .lines()
        .zip(now.lines())
        .filter(|(a, b)| a != b)
        .map(|(a, b)| format!("  stored   {a}\n  measured {b}"))
        .collect();
    assert_eq!(stored.lines().count(), now.lines().count(), "the golden file lists other items:\n{now}");
    assert!(
        changed.is_empty(),
        "{} of {} checksums changed:\n{}",
        changed.len(),
        now.lines().count(),
        changed.join("\n")
    );
}

/// The checksums of one and two threads are the same, so the file holds every
/// thread count's bits and a difference between them cannot be blessed unseen.
#[test]
fn the_golden_bits_do_not_depend_on_the_thread_count() {
    let stored = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(GOLDEN)).unwrap();
    let mut by_item: BTreeMap<(String, String, String), Vec<String>> = BTreeMap::new();
    for line in stored.lines() {
        let f: Vec<&str> = line.split(' ').collect();
        assert_eq!(f.len(), 5, "{line}");
        by_item.entry((f[0].into(), f[1].into(), f[3].into())).or_default().push(f[4].into());
    }
    assert_eq!(by_item.len(), LAWS.len() * 2 * (FILES.len() + 3));
    for (item, sums) in by_item {
        assert_eq!(sums.len(), 2, "{item:?}");
        assert_eq!(sums[0], sums[1], "{item:?}: one and two threads differ");
    }
}

/// The widths the lane test must cover: those `VIBROBED_TEST_LANES` names
/// (CI names its machine's), else every width this processor has.
#[cfg(target_arch = "x86_64")]
fn widths_to_test() -> Vec<&'static str> {
    use vibrobed::sim::force::Width;
    let here = [("avx512", Width::Avx512), ("avx2", Width::Avx2)];
    match std::env::var("VIBROBED_TEST_LANES") {
        Ok(named) => named
            .split([' ', ','])
            .filter(|w| !w.is_empty())
            .map(|w| {
                let (name, width) = here
                    .iter()
                    .find(|(n, _)| *n == w)
                    .unwrap_or_else(|| panic!("VIBROBED_TEST_LANES names {w:?}: expected avx2 or avx512"));
                assert!(width.here(), "VIBROBED_TEST_LANES names {name}, which this processor lacks");
                *name
            })
            .collect(),
        Err(_) => here
            .iter()
            .filter(|(name, width)| {
                let has = width.here();
                if !has {
                    eprintln!("this processor has no {name}: its lanes are not tested here");
                }
                has
            })
            .map(|(name, _)| *name)
            .collect(),
    }
}

/// A whole run in each width of vector lanes gives the bits of the scalar path,
/// for every law, on one and two threads.
#[cfg(target_arch = "x86_64")]
#[test]
fn every_width_of_vector_lanes_gives_the_bits_of_the_scalar_path() {
    let dir = tempfile::tempdir().unwrap();
    let widths = widths_to_test();
    println!("vector lanes tested: scalar, {}", widths.join(", "));
    for (law, frame) in [("wca", "lab"), ("hooke", "container"), ("hertz", "container")] {
        for threads in [1, 2] {
            let scalar = file_checksums(law, frame, threads, dir.path(), &[("VIBROBED_LANES", "scalar")]);
            for width in &widths {
                let lanes = file_checksums(law, frame, threads, dir.path(), &[("VIBROBED_LANES", width)]);
                assert_eq!(lanes, scalar, "{law} {frame}, {threads} threads: {width} against scalar");
            }
        }
    }
}

/// A width the processor lacks, or no width at all, is refused by name.
#[test]
fn the_lanes_variable_refuses_what_it_cannot_run() {
    let dir = tempfile::tempdir().unwrap();
    let o = vibrobed_with(&["scene"], dir.path(), &[("VIBROBED_LANES", "avx1024")]);
    assert!(
        !o.status.success()
            && text(&o).contains("VIBROBED_LANES=\"avx1024\": expected scalar, avx2 or avx512"),
        "{}",
        text(&o)
    );
    assert!(vibrobed_with(&["scene"], dir.path(), &[("VIBROBED_LANES", "scalar")]).status.success());
    assert!(vibrobed(&["scene"], dir.path()).status.success());
}
