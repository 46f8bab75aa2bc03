//! Hostile input: the scene, sweep and data-file parsers never panic, and every
//! refusal names where the problem is. Property tests (proptest) generate the
//! input; a failure found is kept by proptest under `proptest-regressions/` and
//! replayed first from then on. The hand-written corpora are `tests/scenes/bad`
//! and `tests/data/bad`, each file carrying the error it must produce.

use proptest::prelude::*;
use std::path::{Path, PathBuf};
use vibrobed::io::MAX_N;
use vibrobed::io::lammps_data;
use vibrobed::scene::{Layer, Scene};

const KEYS: &[&str] = &[
    "name",
    "model",
    "n",
    "width",
    "g_s",
    "amplitude",
    "accel",
    "gamma_n",
    "gamma_s",
    "k",
    "steps_per_cycle",
    "cycles",
    "steps",
    "seed",
    "frame",
    "initial.lattice",
    "initial.lammps_data",
    "output.transient_cycles",
    "output.density_bin",
    "output.phase_bins",
    "output.density_every",
    "output.surface_bin",
    "output.snapshot_cycles",
    "output.snapshots_per_cycle",
    "output.dump_every",
    "output.frame",
    "colour",
];

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e308".to_string()),
        Just("1000000000000".to_string()),
        Just("-1".to_string()),
        Just("0".to_string()),
        Just("true".to_string()),
        "\"[a-z./]{0,12}\"".prop_map(|s| s),
        Just("[1, 2]".to_string()),
        Just("{ a = 1 }".to_string()),
    ]
}

/// A scene of random keys (dotted ones written in their tables) and values.
fn scene_text() -> impl Strategy<Value = String> {
    proptest::collection::vec((proptest::sample::select(KEYS), value()), 0..8).prop_map(|kvs| {
        let (mut top, mut tables) = (String::new(), std::collections::BTreeMap::<&str, String>::new());
        for (k, v) in kvs {
            match k.split_once('.') {
                Some((t, key)) => tables.entry(t).or_default().push_str(&format!("{key} = {v}\n")),
                None => top.push_str(&format!("{k} = {v}\n")),
            }
        }
        tables.into_iter().fold(top, |s, (t, body)| format!("{s}[{t}]\n{body}"))
    })
}

fn resolve(text: &str) -> Result<Scene, vibrobed::scene::SceneError> {
    Scene::resolve(&[Layer::default_scene(), Layer::parse("fuzz.toml", Path::new("."), text)?])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn any_text_as_a_scene_is_a_scene_or_a_named_error(text in "\\PC{0,200}") {
        // A named error names its key, or, where the text is not TOML, its line:
        // the key "-" alone is no name.
        if let Err(e) = resolve(&text) {
            prop_assert!(!e.message.is_empty(), "{e:?}");
            prop_assert!((!e.key.is_empty() && e.key != "-") || e.message.contains("line"), "{e:?}");
        }
    }

    #[test]
    fn random_keys_and_values_give_a_bounded_scene_or_an_error_naming_the_key(text in scene_text()) {
        match resolve(&text) {
            Ok(s) => {
                prop_assert!(s.n as u64 <= MAX_N && s.width > 0.0 && s.width.is_finite() && s.steps >= 1);
                prop_assert!(s.g_s.is_finite() && s.gamma_n.is_finite() && s.gamma_s.is_finite());
                prop_assert!(s.amplitude().is_finite());
            }
            Err(e) => {
                prop_assert_eq!(&e.source_name, "fuzz.toml");
                prop_assert!(!e.key.is_empty() && e.key != "-" || e.message.contains("line"), "{:?}", e);
            }
        }
    }

    #[test]
    fn any_text_as_a_sweep_is_a_sweep_or_a_named_error(text in "\\PC{0,200}") {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.toml");
        std::fs::write(&p, &text).unwrap();
        if let Err(e) = vibrobed::study::sweep::Sweep::load(&p) {
            prop_assert!(e.source_name.contains("s.toml") && !e.message.is_empty(), "{e:?}");
        }
    }

    /// A valid data file, then lines dropped, doubled or with one token replaced.
    #[test]
    fn a_mangled_data_file_is_read_or_refused_with_its_line(
        edits in proptest::collection::vec((0usize..40, 0u8..3, "[-+0-9a-z.e]{0,8}"), 1..5)
    ) {
        let lattice = vibrobed::scene::initial::Lattice::new(vibrobed::physics::law::ModelKind::Wca, 10.0);
        let state = lattice.unwrap().generate(6, 1);
        let text = lammps_data::render(&state, (0.0, 10.0), (-1.0, 20.0), "fuzz");
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        for (at, how, token) in edits {
            let at = at % lines.len();
            match how {
                0 => { lines.remove(at); }
                1 => { let l = lines[at].clone(); lines.insert(at, l); }
                _ => {
                    let mut words: Vec<String> = lines[at].split_whitespace().map(str::to_string).collect();
                    if !words.is_empty() { let k = token.len() % words.len(); words[k] = token.clone(); }
                    lines[at] = words.join(" ");
                }
            }
            if lines.is_empty() { break; }
        }
        let mangled = lines.join("\n");
        match lammps_data::parse(Path::new("fuzz.data"), &mangled) {
            Ok(d) => {
                prop_assert!(d.state.x.len() as u64 <= MAX_N);
                prop_assert!(d.state.x.iter().all(|p| p.x.is_finite() && p.y.is_finite()));
            }
            Err(e) => prop_assert!(e.to_string().starts_with("fuzz.data"), "{e}"),
        }
    }
}

/// Each file in tests/data/bad names on its first line the error it must give,
/// through the binary, with the file and line, and exit code 1.
#[test]
fn bad_data_files_get_clear_errors_naming_file_and_line() {
    let bad = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad");
    let mut checked = 0;
    for entry in std::fs::read_dir(&bad).unwrap() {
        let path = entry.unwrap().path();
        let body = std::fs::read_to_string(&path).unwrap();
        let says = body
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect:"))
            .map(str::trim)
            .expect("first line: # expect: ...");
        let set = format!("initial.lammps_data={}", path.display());
        let dir = tempfile::tempdir().unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_vibrobed"))
            .args(["run", "--set", &set, "--set", "width=10", "--out", "r"])
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(!dir.path().join("r").exists(), "{}: nothing is written for bad input", path.display());
        let msg = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{}: {msg}", path.display());
        assert!(
            msg.contains(path.file_name().unwrap().to_str().unwrap())
                && msg.contains(says)
                && !msg.contains("panicked"),
            "{}: {msg}",
            path.display()
        );
        checked += 1;
    }
    assert!(checked >= 8);
}
