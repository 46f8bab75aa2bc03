//! The committed reports and the README say what their files hold: the full
//! cross-check report is not older than the code it checks, and every README
//! figure tested here is recomputed from the report's CSVs.

use std::path::Path;
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// What the cross-check's verdicts rest on: a change here makes an older
/// report stale.
const HARNESS: &[&str] = &["src/xcheck", "src/engine", "templates/decks", "templates/xcheck", "suites"];

fn git(args: &[&str]) -> std::process::Output {
    Command::new("git")
        .args(args)
        .current_dir(ROOT)
        .output()
        .unwrap_or_else(|e| panic!("git {args:?}: {e}: the staleness test reads the project's history"))
}

#[test]
fn the_committed_full_report_is_not_older_than_the_harness() {
    let report = std::fs::read_to_string(Path::new(ROOT).join("reference/xcheck-full/REPORT.md")).unwrap();
    let line = report.lines().find(|l| l.contains("(git ")).expect("the report names the commit it ran at");
    let commit = line.split("(git ").nth(1).and_then(|r| r.split(')').next()).unwrap();
    assert!(!commit.ends_with("-dirty"), "the full report ran on uncommitted code ({commit}): rerun it");
    let last = git(&[&["log", "-1", "--format=%H", "--"], HARNESS].concat());
    assert!(last.status.success(), "{}", String::from_utf8_lossy(&last.stderr));
    let last = String::from_utf8_lossy(&last.stdout).trim().to_string();
    let fresh = git(&["merge-base", "--is-ancestor", &last, commit]);
    assert!(
        fresh.status.success(),
        "reference/xcheck-full/REPORT.md ran at {commit}, before {last}, the last change to {HARNESS:?}: \
         rerun `vibrobed xcheck --suite full` and commit its report"
    );
}

/// A CSV's rows as maps from column to value.
fn rows(file: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_path(Path::new(ROOT).join("reference/paper").join(file)).unwrap();
    let head = r.headers().unwrap().clone();
    r.records()
        .map(|rec| head.iter().map(String::from).zip(rec.unwrap().iter().map(String::from)).collect())
        .collect()
}

fn num(row: &std::collections::HashMap<String, String>, key: &str) -> f64 {
    row[key].parse().unwrap_or_else(|_| panic!("{key} = {:?} is not a number", row[key]))
}

/// Mean ± standard error, as the README writes it.
fn pm(xs: &[f64]) -> String {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    format!("{mean:.2} ± {:.2}", sd / n.sqrt())
}

#[test]
fn readme_figures_are_the_reports_csvs() {
    let readme = std::fs::read_to_string(Path::new(ROOT).join("README.md")).unwrap();
    let mut expected = Vec::new();
    // Fig. 1: heaps over seeds, native and LAMMPS.
    let fig1 = rows("fig1.csv");
    let heaps = |engine: &str| -> Vec<f64> {
        fig1.iter().filter(|r| r["engine"] == engine).map(|r| num(r, "heaps")).collect()
    };
    let (native, lammps) = (heaps("native"), heaps("LAMMPS"));
    expected.push(format!("{} heaps over {} seeds", pm(&native), native.len()));
    expected.push(format!("LAMMPS {} on the same scenes", pm(&lammps)));
    // Fig. 2 at one fixed Gamma: the three slopes.
    let fits = rows("fig2_gamma2_fits.csv");
    let alpha = |case: &str| {
        let r = fits.iter().find(|r| r["case"] == case).unwrap();
        format!("{:.1} ± {:.1}", num(r, "alpha"), num(r, "se_alpha"))
    };
    expected.push(format!("{}, {}, {}", alpha("I"), alpha("II"), alpha("III")));
    // Fig. 3 at its onset: the range of the six slopes.
    let fig3: Vec<f64> = rows("fig3_near_onset.csv").iter().map(|r| num(r, "alpha")).collect();
    let (lo, hi) = fig3.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
    expected.push(
        format!("all {} fits at the onset, slopes {lo:.1}–{hi:.1}", fig3.len()).replace("all 6", "all six"),
    );
    // The detector on synthetic surfaces without waves: each kind's rate.
    let nulls = rows("detector_nulls.csv");
    let rate = |kind: &str| {
        let of: Vec<_> = nulls.iter().filter(|r| r["kind"] == kind).collect();
        let hits = of.iter().filter(|r| !r["evidence_contrast"].is_empty()).count();
        let percent = 100.0 * hits as f64 / of.len() as f64;
        if percent == 0.0 { "0 %".to_string() } else { format!("{percent:.1} %") }
    };
    expected.push(format!(
        "500 seeded synthetic surfaces without waves of each of three kinds (static, AR(1) in time, spatially \
         correlated) the two tests pass {}, {} and {}",
        rate("static"),
        rate("ar1"),
        rate("correlated")
    ));
    for e in &expected {
        assert!(readme.contains(e.as_str()), "README.md should say `{e}` (from the CSVs)");
    }
}
