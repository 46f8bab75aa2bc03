//! The quick and full cross-check suites: which scenes, which engines, which
//! verdicts, and the report (Markdown beside the CSV behind every number and figure).

use super::ensembles::{self, RunObservables};
use super::exactness;
use super::figures::{density_overlay, difference_curves};
use super::plan::{Metric, Plan};
use super::run_code;
use super::verdicts::{control_verdict, floor_factor_verdict, within_bound};
use crate::engine::deck::DeckSettings;
use crate::engine::{Engine, EngineRun};
use crate::io::template;
use crate::observe::distance::max_distance;
use crate::observe::statistics::{Comparison, Estimate, compare, estimate};
use crate::physics::state::State;
use crate::scene::Scene;
use crate::scene::initial::{equilibrated, initial_state};
use crate::sim::integrator::SKIN;
use anyhow::Context;
use rayon::prelude::*;
use serde_json::json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The exactness horizon: one cycle, dumped every 100 steps.
const EXACT_STEPS: u64 = 2500;
const EXACT_EVERY: u64 = 100;
const EQUILIBRATE_CYCLES: u64 = 3;

/// What a suite found.
pub struct Outcome {
    pub report: PathBuf,
    pub failures: Vec<String>,
    pub table: String,
    /// Every comparison, passed or not.
    pub verdicts: Vec<Verdict>,
}

/// One comparison's verdict: its figures and its bound in `message`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Verdict {
    pub group: &'static str,
    pub name: String,
    pub ok: bool,
    pub message: String,
}

impl Outcome {
    /// JUnit XML: a test suite per group, a test case per comparison, whose
    /// message carries the figures and the bound; `title` names the command.
    pub fn junit(&self, title: &str) -> anyhow::Result<String> {
        use quick_junit::{NonSuccessKind, Report, TestCase, TestCaseStatus, TestSuite};
        let mut report = Report::new(title);
        for group in ["exactness", "engines", "statistics"] {
            let mut ts = TestSuite::new(format!("{title}: {group}"));
            for v in self.verdicts.iter().filter(|v| v.group == group) {
                let status = if v.ok {
                    TestCaseStatus::success()
                } else {
                    let mut s = TestCaseStatus::non_success(NonSuccessKind::Failure);
                    s.set_message(v.message.clone());
                    s
                };
                let mut case = TestCase::new(v.name.clone(), status);
                case.set_system_out(v.message.clone());
                ts.add_test_case(case);
            }
            report.add_test_suite(ts);
        }
        Ok(report.to_string()?)
    }

    /// A Markdown summary for a CI job's page; `title` names the command.
    pub fn summary(&self, title: &str) -> anyhow::Result<String> {
        let context = json!({ "suite": title, "verdicts": self.verdicts, "failures": self.failures.len() });
        template::render("xcheck/summary.md", context)
    }

    /// Write the JUnit XML and the Markdown summary where asked, and append the
    /// summary to a CI job's summary page (`$GITHUB_STEP_SUMMARY`) when the CI
    /// offers one.
    pub fn publish(&self, title: &str, junit: Option<&Path>, summary: Option<&Path>) -> anyhow::Result<()> {
        let write = |path: &Path, text: &str| {
            crate::io::write_atomic(path, text.as_bytes())
                .with_context(|| format!("cannot write {}", path.display()))
        };
        if let Some(path) = junit {
            write(path, &self.junit(title)?)?;
        }
        let md = self.summary(title)?;
        if let Some(path) = summary {
            write(path, &md)?;
        }
        if let Some(path) = std::env::var_os("GITHUB_STEP_SUMMARY").filter(|p| !p.is_empty()) {
            use std::io::Write as _;
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .and_then(|mut f| f.write_all(md.as_bytes()))
                .with_context(|| format!("cannot append to $GITHUB_STEP_SUMMARY ({})", path.display()))?;
        }
        Ok(())
    }
}

/// Whether `name` is a file a report writes at the top of its folder.
fn written_by_a_report(name: &str) -> bool {
    ["REPORT.md", "exactness.csv", "exactness.svg", "engines.csv", "statistics.csv"].contains(&name)
        || (name.starts_with("density-") && name.ends_with(".svg"))
}

/// Check, before anything runs, that `out` is a folder (or absent) without a
/// report unless `force`, and that `files` (the JUnit and summary files) are not
/// folders. Under `force`, an earlier report's files go, so that none the new
/// report no longer writes is left beside it.
pub fn prepare_out(out: &Path, force: bool, files: &[&Path]) -> anyhow::Result<()> {
    if out.exists() && !out.is_dir() {
        anyhow::bail!("{} exists and is not a folder: choose another --out", out.display());
    }
    crate::io::refuse_overwrite(out, &["REPORT.md"], "a report", force)?;
    for file in files {
        if file.is_dir() {
            anyhow::bail!("{}: is a folder; --junit and --summary name files", file.display());
        }
    }
    if out.join("REPORT.md").exists() {
        clear_report(out)?;
    }
    Ok(())
}

/// Remove an earlier report's files from `out` (a report over it must not leave
/// figures the new one no longer writes beside it); other files stay.
pub fn clear_report(out: &Path) -> anyhow::Result<()> {
    let Ok(entries) = std::fs::read_dir(out) else { return Ok(()) };
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name();
        if entry.file_type()?.is_file() && name.to_str().is_some_and(written_by_a_report) {
            std::fs::remove_file(entry.path())
                .with_context(|| format!("cannot remove {}", entry.path().display()))?;
        }
    }
    Ok(())
}

/// Run a plan's cases into `out`: exactness, the engines' control, statistics,
/// and the report.
pub fn run_suite(plan: &Plan, out: &Path) -> anyhow::Result<Outcome> {
    std::fs::create_dir_all(out)?;
    let started = std::time::Instant::now();
    let mut found = Vec::new();
    let mut md = String::new();
    let mut table = String::new();
    header(&mut md, plan)?;

    // 1. Exactness.
    let intro = json!({ "equilibrate": EQUILIBRATE_CYCLES, "steps": EXACT_STEPS, "every": EXACT_EVERY });
    md.push_str(&template::render("xcheck/exactness.md", intro)?);
    let mut exact_csv = String::from(
        "bed,engine,step,native_vs_engine,floor,velocities,velocity_floor,every_disc,calibration_velocities\n",
    );
    // Each law and engine's floor factor, for the engines' control to check.
    let mut factors: Vec<(&str, String, f64)> = Vec::new();
    let mut curves = Vec::new();
    for (i, case) in plan.cases.iter().enumerate().filter(|(_, c)| c.exactness) {
        let sc = &case.scene;
        let lab = equilibrated(sc, EQUILIBRATE_CYCLES)?;
        for &engine in &case.engines {
            let dir = out.join("runs").join(format!("exact-{}-{}", i + 1, engine.slug()));
            let r = exactness::compare_scenes(
                engine,
                sc,
                &case.engine_scene,
                &lab,
                EXACT_STEPS,
                EXACT_EVERY,
                &dir,
            )
            .with_context(|| format!("exactness, {}", case.label))?;
            let ratio = r.worst_floor_ratio();
            let (every_disc, factor) = (r.calibration_floors(), r.factor());
            factors.push((sc.model.name(), r.engine.clone(), factor));
            let bound_ok = within_bound(r.last(), case.bound);
            let ok = ratio <= 1.0 && bound_ok;
            let verdict = if ok { "agrees" } else { "DISAGREES" };
            let floor = r.floor.last().copied().unwrap_or(f64::NAN);
            let (v, v_floor) = (
                r.velocities.last().copied().unwrap_or(f64::NAN),
                r.velocity_floor.last().copied().unwrap_or(f64::NAN),
            );
            let _ = writeln!(
                md,
                "| {} | {} | {:.2e} | {floor:.2e} | {v:.2e} ({v_floor:.2e}) | {every_disc:.2} | {factor:.0} | \
                 {ratio:.3} | {} | {verdict} |",
                case.label,
                r.engine,
                r.last(),
                case.bound.map_or("-".into(), |b| format!("{b:.0e}"))
            );
            let _ = writeln!(
                table,
                "exactness  {:<44} {:<8} {:.2e} (floor {floor:.2e}, factor {factor:.0}, worst/(factor x floor) \
                 {ratio:.3})  {verdict}",
                case.label,
                r.engine,
                r.last(),
            );
            found.push(Verdict {
                group: "exactness",
                name: format!("{} vs {}", case.label, r.engine),
                ok,
                message: format!(
                    "exactness {} vs {}: {:.2e} after {EXACT_STEPS} steps (floor {floor:.2e}), worst ratio \
                     to {factor:.0} x floor {ratio:.3} (passes at <= 1; the factor is {} x the engine's drift \
                     from itself with every disc moved one ulp, {every_disc:.2} floors){}",
                    case.label,
                    r.engine,
                    r.last(),
                    exactness::MARGIN,
                    case.bound.map_or(String::new(), |b| format!(", bound {b:.0e}"))
                ),
            });
            for k in 0..r.steps.len() {
                let _ = writeln!(
                    exact_csv,
                    "{},{},{},{:e},{:e},{:e},{:e},{:e},{:e}",
                    case.label.replace(',', ";"),
                    r.engine,
                    r.steps[k],
                    r.native_vs_engine[k],
                    r.floor[k],
                    r.velocities[k],
                    r.velocity_floor[k],
                    r.calibration[k],
                    r.calibration_velocities[k]
                );
            }
            curves.push((format!("{} vs {}", case.label, r.engine), r));
        }
    }
    std::fs::write(out.join("exactness.csv"), &exact_csv)?;
    std::fs::write(out.join("exactness.svg"), difference_curves(&curves))?;
    let _ =
        writeln!(md, "\n![difference against step](exactness.svg)\n\nCSV: [exactness.csv](exactness.csv)\n");
    if let Some(control) = &plan.control {
        // The control's law in LAMMPS: the factor its eight starts must stay within.
        let factor = factors
            .iter()
            .find(|f| f.0 == control.model.name() && f.1 == Engine::Lammps.name())
            .map_or(f64::NAN, |f| f.2);
        engines_section(&mut md, &mut table, &mut found, control, factor, out)?;
    }

    // 2. Statistics.
    let alpha = plan.alpha_per_comparison();
    let cases: Vec<serde_json::Value> = plan
        .cases
        .iter()
        .filter(|c| !c.metrics.is_empty())
        .map(|c| {
            let sc = &c.scene;
            json!({
                "label": c.label, "n": sc.n, "width": sc.width, "cycles": sc.steps / sc.steps_per_cycle,
                "transient": sc.output.transient_cycles, "seeds": c.seeds,
                "engines": c.engines.iter().map(|e| e.name()).collect::<Vec<_>>().join(", "),
                "metrics": c.metrics.iter().map(|m| format!("{m:?}")).collect::<Vec<_>>().join(", "),
            })
        })
        .collect();
    let intro = json!({
        "cases": cases, "suite_alpha": plan.alpha,
        "comparisons": plan.statistical_comparisons(), "alpha": format!("{alpha:.1e}"),
    });
    md.push_str(&template::render("xcheck/statistics.md", intro)?);
    let mut stats_csv = String::from("bed,engine,metric,bin,native_mean,native_se,engine_mean,engine_se\n");
    for (i, case) in plan.cases.iter().enumerate().filter(|(_, c)| !c.metrics.is_empty()) {
        let sc = &case.scene;
        let dir = out.join("runs").join(format!("stats-{}", i + 1));
        let wants = Wants {
            cooling: case.metrics.contains(&Metric::FreeCooling),
            heaps: case.metrics.contains(&Metric::Heaps),
        };
        let native = ensemble_runs(None, sc, case.seeds, wants, &dir)?;
        for &engine in &case.engines {
            let theirs = ensemble_runs(Some(engine), &case.engine_scene, case.seeds, wants, &dir)?;
            let compared = comparisons(&case.metrics, &native, &theirs, alpha);
            let _ = write!(md, "\n#### {}, {}\n\n{STATS_HEAD}", case.label, engine.name());
            for c in compared {
                record(&mut md, &mut table, &mut found, &mut stats_csv, &case.label, engine, &c);
            }
            if case.metrics.contains(&Metric::Density) {
                let bins = height_bins(&native.0, &theirs.0);
                let (a, b) = (
                    ensembles::ensemble(&native.0, &native.1, bins),
                    ensembles::ensemble(&theirs.0, &theirs.1, bins),
                );
                let name = format!("density-{}-{}.svg", i + 1, engine.slug());
                std::fs::write(
                    out.join(&name),
                    density_overlay(&a, &b, sc.output.density_bin, engine.name()),
                )?;
                let _ = writeln!(md, "\n![rho(y, phase), {} vs native]({name})", case.label);
            }
        }
    }
    std::fs::write(out.join("statistics.csv"), &stats_csv)?;
    let _ = writeln!(md, "\nCSV: [statistics.csv](statistics.csv) (every bin of every metric).\n");
    let failures: Vec<String> = found.iter().filter(|v| !v.ok).map(|v| v.message.clone()).collect();
    let verdict =
        json!({ "failures": failures, "seconds": format!("{:.0}", started.elapsed().as_secs_f64()) });
    md.push_str(&template::render("xcheck/verdict.md", verdict)?);
    let report = out.join("REPORT.md");
    std::fs::write(&report, md)?;
    Ok(Outcome { report, failures, table, verdicts: found })
}

const STATS_HEAD: &str = "| metric | native | engine | worst z | bound | change detected with 80 % | verdict \
                          |\n|---|---|---|---|---|---|---|\n";

fn height_bins(a: &[RunObservables], b: &[RunObservables]) -> usize {
    a.iter().chain(b).map(|r| r.density.height_bins()).max().unwrap_or(0)
}

fn header(md: &mut String, plan: &Plan) -> anyhow::Result<()> {
    let engines = plan
        .engines()
        .iter()
        .map(|e| {
            Ok(json!({
                "name": e.name(), "version": e.version()?, "binary": e.binary()?.display().to_string(),
            }))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let cannot: Vec<String> = plan
        .cases
        .iter()
        .flat_map(|c| c.cannot.iter().map(move |(e, why)| format!("{} on {}: {why}", e.name(), c.label)))
        .collect();
    let context = json!({
        "suite": plan.name, "command": plan.command, "about": plan.about, "cannot": cannot,
        "date": chrono::Local::now().format("%Y-%m-%d %H:%M %Z").to_string(),
        "version": env!("CARGO_PKG_VERSION"), "commit": env!("VIBROBED_GIT_COMMIT"), "engines": engines,
        "cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    });
    md.push_str(&template::render("xcheck/header.md", context)?);
    Ok(())
}

/// LAMMPS against LIGGGHTS on the hooke bed: why two engines running the same law
/// drift apart faster than a one-ulp kick, and where native stands between them.
fn engines_section(
    md: &mut String,
    table: &mut String,
    found: &mut Vec<Verdict>,
    sc: &Scene,
    factor: f64,
    out: &Path,
) -> anyhow::Result<()> {
    let _ = writeln!(md, "### LAMMPS against LIGGGHTS ({}, {} frame)\n", sc.model.name(), sc.frame.name());
    let settings =
        DeckSettings { steps: EXACT_STEPS, skin: SKIN, dump_every: 500, thermo_every: 500, sort_atoms: true };
    let mut csv = String::from(
        "start,step,lammps_vs_liggghts,native_vs_liggghts,native_vs_lammps,one_ulp_floor_lammps,\
         one_ulp_floor_liggghts,all_atoms_ulp_floor_lammps,skin_floor_lammps\n",
    );
    let _ = writeln!(
        md,
        "| start | step | LAMMPS vs LIGGGHTS | native vs LIGGGHTS | native vs LAMMPS | one-ulp floor \
         (LAMMPS, LIGGGHTS) | every disc moved one ulp (LAMMPS) | skin 0.3 vs 0.5 (LAMMPS) \
         |\n|---|---|---|---|---|---|---|---|"
    );
    for (start, lab) in
        [("falling lattice", initial_state(sc)?), ("equilibrated", equilibrated(sc, EQUILIBRATE_CYCLES)?)]
    {
        let dir = out.join("runs").join(format!("engines-{}", start.replace(' ', "-")));
        let runs: Vec<(&str, Option<Engine>, State, f64)> = vec![
            ("lammps", Some(Engine::Lammps), lab.clone(), SKIN),
            ("liggghts", Some(Engine::Liggghts), lab.clone(), SKIN),
            ("native", None, lab.clone(), SKIN),
            ("lammps_ulp", Some(Engine::Lammps), exactness::one_ulp_moved(&lab, sc.range()), SKIN),
            ("liggghts_ulp", Some(Engine::Liggghts), exactness::one_ulp_moved(&lab, sc.range()), SKIN),
            ("lammps_all_ulp", Some(Engine::Lammps), exactness::every_disc_moved(&lab), SKIN),
            ("lammps_skin", Some(Engine::Lammps), lab.clone(), 0.5),
        ];
        let results: Vec<EngineRun> = runs
            .par_iter()
            .map(|(name, engine, state, skin)| {
                let s = DeckSettings { skin: *skin, ..settings.clone() };
                run_code(*engine, sc, state, &s, &dir.join(name))
            })
            .collect::<anyhow::Result<_>>()?;
        let d = |a: usize, b: usize, k: usize| max_distance(&results[a].frames[k], &results[b].frames[k]);
        for k in 1..results[0].frames.len() {
            let row =
                [d(0, 1, k)?, d(2, 1, k)?, d(2, 0, k)?, d(0, 3, k)?, d(1, 4, k)?, d(0, 5, k)?, d(0, 6, k)?];
            let step = results[0].frames[k].step;
            let _ = writeln!(
                md,
                "| {start} | {step} | {:.2e} | {:.2e} | {:.2e} | {:.2e}, {:.2e} | {:.2e} | {:.2e} |",
                row[0], row[1], row[2], row[3], row[4], row[5], row[6]
            );
            let _ = writeln!(
                csv,
                "{start},{step},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
                row[0], row[1], row[2], row[3], row[4], row[5], row[6]
            );
        }
    }
    // Verdict over independent starts: is native farther from LIGGGHTS than LAMMPS is?
    // Control: LAMMPS with its atoms left in the data file's order (the same
    // physics, every force summed in another order, as native's own order is),
    // against LIGGGHTS. A skin change is too weak a control: it keeps LAMMPS's
    // atom order and reorders only within the lists (measured: over 24 starts
    // native is 1.3-1.6x farther from LIGGGHTS than LAMMPS at skin 0.5 in every
    // version of the code, and 1.11x farther than unsorted LAMMPS).
    let starts = 8u64;
    let (mut plain, mut control, mut versus) = (Vec::new(), Vec::new(), Vec::new());
    // Unsorted LAMMPS against LAMMPS, in LAMMPS's one-ulp floors, at every dump.
    let mut reordered = Vec::new();
    for seed in 1..=starts {
        let mut s = sc.clone();
        s.seed = seed;
        let lab = equilibrated(&s, EQUILIBRATE_CYCLES)?;
        let dir = out.join("runs").join(format!("engines-seed{seed}"));
        let runs: Vec<EngineRun> = [
            (Some(Engine::Lammps), true),
            (Some(Engine::Liggghts), true),
            (None, true),
            (Some(Engine::Lammps), false),
            (Some(Engine::Lammps), true),
        ]
        .par_iter()
        .enumerate()
        .map(|(k, (e, sort_atoms))| {
            let st = DeckSettings { sort_atoms: *sort_atoms, ..settings.clone() };
            // The last run is LAMMPS's one-ulp floor at this start.
            let start = if k == 4 { exactness::one_ulp_moved(&lab, s.range()) } else { lab.clone() };
            run_code(*e, &s, &start, &st, &dir.join(format!("run-{k}")))
        })
        .collect::<anyhow::Result<_>>()?;
        for k in 1..runs[0].frames.len() {
            let floor = max_distance(&runs[0].frames[k], &runs[4].frames[k])?;
            reordered.push(max_distance(&runs[0].frames[k], &runs[3].frames[k])? / floor);
        }
        let mean_log = |a: usize, b: usize| -> anyhow::Result<f64> {
            let mut sum = 0.0;
            for k in 1..runs[0].frames.len() {
                let reference = max_distance(&runs[0].frames[k], &runs[1].frames[k])?;
                let other = max_distance(&runs[a].frames[k], &runs[b].frames[k])?;
                sum += (other / reference.max(f64::MIN_POSITIVE)).ln();
            }
            Ok(sum / (runs[0].frames.len() - 1) as f64)
        };
        plain.push(mean_log(2, 1)?);
        control.push(mean_log(3, 1)?);
        versus.push(plain.last().unwrap() - control.last().unwrap());
    }
    let (p, c, v) = (estimate(&plain), estimate(&control), estimate(&versus));
    let (t, t_crit, ok) = control_verdict(&versus)?;
    let verdict = if ok { "agrees" } else { "DISAGREES" };
    let show = |l: &[f64]| l.iter().map(|l| format!("{:.2}", l.exp())).collect::<Vec<_>>().join(", ");
    let context = json!({
        "starts": starts, "skin": SKIN, "native": format!("{:.2}", p.mean.exp()),
        "native_per_start": show(&plain),
        "control": format!("{:.2}", c.mean.exp()), "control_per_start": show(&control),
        "ratio": format!("{:.2}", v.mean.exp()), "t": format!("{t:.2}"), "t_crit": format!("{t_crit:.2}"),
        "significance": if ok { "not significantly" } else { "significantly" }, "verdict": verdict,
    });
    md.push_str(&template::render("xcheck/engines_verdict.md", context)?);
    let _ = writeln!(
        table,
        "engines    hooke, {starts} starts: native-vs-LIGGGHTS {:.2}x, LAMMPS(unsorted)-vs-LIGGGHTS {:.2}x \
         of LAMMPS-vs-LIGGGHTS; native/control {:.2} (t {t:.2} <= {t_crit:.2})  {verdict}",
        p.mean.exp(),
        c.mean.exp(),
        v.mean.exp()
    );
    found.push(Verdict {
        group: "engines",
        name: "native vs LIGGGHTS against LAMMPS vs LIGGGHTS (hooke)".to_string(),
        ok,
        message: format!(
            "native vs LIGGGHTS is {:.2} x the control LAMMPS(unsorted) vs LIGGGHTS over {starts} starts (t \
             = {t:.2}, bound {t_crit:.2})",
            v.mean.exp()
        ),
    });
    let (worst, median, covered) = floor_factor_verdict(&reordered, factor);
    let verdict = if covered { "agrees" } else { "DISAGREES" };
    let context = json!({
        "factor": format!("{factor:.0}"), "dumps": reordered.len(), "starts": starts, "margin": exactness::MARGIN,
        "law": sc.model.name(), "median": format!("{median:.2}"), "worst": format!("{worst:.2}"),
        "left": format!("{:.1}", factor / worst), "verdict": verdict,
    });
    md.push_str(&template::render("xcheck/floor_factor.md", context)?);
    let _ = writeln!(
        table,
        "engines    floor factor: unsorted LAMMPS vs LAMMPS at most {worst:.2} floors (median {median:.2}) \
         over {} dumps, within the {} LAMMPS factor {factor:.0}  {verdict}",
        reordered.len(),
        sc.model.name()
    );
    found.push(Verdict {
        group: "engines",
        name: "the floor factor covers a reordered engine at other starts".to_string(),
        ok: covered,
        message: format!(
            "LAMMPS with its atoms unsorted drifts from LAMMPS by at most {worst:.2} one-ulp floors (median \
             {median:.2}) over {} dumps of {starts} starts; the {} LAMMPS exactness verdict allows {factor:.0}",
            reordered.len(),
            sc.model.name()
        ),
    });
    std::fs::write(out.join("engines.csv"), csv)?;
    md.push_str(&template::render("xcheck/engines_why.md", json!({}))?);
    Ok(())
}

/// What an ensemble's runs are read for beyond the defaults.
#[derive(Clone, Copy)]
struct Wants {
    /// The free-cooling run that follows each.
    cooling: bool,
    /// The heap count of each run's wave pattern.
    heaps: bool,
}

/// Runs of one scene over seeds, native (engine None) or in an engine, with the
/// free-cooling run that follows each when asked: observables and free-cooling
/// losses.
fn ensemble_runs(
    engine: Option<Engine>,
    sc: &Scene,
    seeds: u64,
    wants: Wants,
    dir: &Path,
) -> anyhow::Result<(Vec<RunObservables>, Vec<f64>)> {
    let settings =
        DeckSettings { steps: sc.steps, skin: SKIN, dump_every: 125, thermo_every: 25, sort_atoms: true };
    let cooling_scene = ensembles::free_cooling_scene(sc);
    let cooling_settings = DeckSettings {
        steps: cooling_scene.steps,
        skin: SKIN,
        dump_every: cooling_scene.steps,
        thermo_every: cooling_scene.steps,
        sort_atoms: true,
    };
    let name = engine.map_or("native", |e| e.slug());
    let results: Vec<(RunObservables, Option<f64>)> = (1..=seeds)
        .into_par_iter()
        .map(|seed| {
            let mut s = sc.clone();
            s.seed = seed;
            let lab = initial_state(&s)?;
            let seed_dir = dir.join(format!("{name}-seed{seed}"));
            let run = run_code(engine, &s, &lab, &settings, &seed_dir.join("driven"))?;
            let obs = ensembles::observe(&s, &run, wants.heaps)?;
            if !wants.cooling {
                return Ok((obs, None));
            }
            let start = ensembles::free_cooling_start(&s, &run)?;
            let cool =
                run_code(engine, &cooling_scene, &start, &cooling_settings, &seed_dir.join("cooling"))?;
            Ok((obs, Some(ensembles::free_cooling_loss(&cooling_scene, &cool)?)))
        })
        .collect::<anyhow::Result<_>>()?;
    let (obs, losses): (Vec<_>, Vec<_>) = results.into_iter().unzip();
    Ok((obs, losses.into_iter().flatten().collect()))
}

/// The comparisons of `metrics` between the native ensemble and an engine's.
fn comparisons(
    metrics: &[Metric],
    native: &(Vec<RunObservables>, Vec<f64>),
    theirs: &(Vec<RunObservables>, Vec<f64>),
    alpha: f64,
) -> Vec<Comparison> {
    let bins = height_bins(&native.0, &theirs.0);
    let (a, b) =
        (ensembles::ensemble(&native.0, &native.1, bins), ensembles::ensemble(&theirs.0, &theirs.1, bins));
    metrics
        .iter()
        .map(|m| match m {
            Metric::Density => ensembles::compare_density(&native.0, &theirs.0, bins, alpha),
            Metric::KineticEnergy => {
                compare("kinetic energy per disc, per phase", a.kinetic.clone(), b.kinetic.clone(), alpha)
            }
            Metric::Temperature => compare(
                "granular temperature, per phase",
                a.temperature.clone(),
                b.temperature.clone(),
                alpha,
            ),
            Metric::Dissipation => {
                compare("dissipation per cycle (W_in - dE)", vec![a.dissipated], vec![b.dissipated], alpha)
            }
            Metric::FreeCooling => {
                compare("free-cooling loss in one cycle", vec![a.free_cooling], vec![b.free_cooling], alpha)
            }
            // In one ensemble only: a disagreement (a NaN); in neither: both say none.
            Metric::Heaps => match (a.heaps, b.heaps) {
                (None, None) => Comparison {
                    metric: "heap count W / lambda".into(),
                    tolerance: "no run of either ensemble has a significant wave pattern: no heaps in \
                                either, nothing to compare"
                        .into(),
                    native: Vec::new(),
                    engine: Vec::new(),
                    worst_z: 0.0,
                    threshold: 0.0,
                    agree: true,
                    detectable: Vec::new(),
                },
                (x, y) => compare(
                    "heap count W / lambda",
                    vec![x.unwrap_or(Estimate::ABSENT)],
                    vec![y.unwrap_or(Estimate::ABSENT)],
                    alpha,
                ),
            },
        })
        .collect()
}

fn record(
    md: &mut String,
    table: &mut String,
    found: &mut Vec<Verdict>,
    csv: &mut String,
    label: &str,
    engine: Engine,
    c: &Comparison,
) {
    let show = |e: &[Estimate]| {
        if e.len() == 1 {
            format!("{:.4e} ± {:.1e}", e[0].mean, e[0].se)
        } else {
            format!("{} bins", e.len())
        }
    };
    let verdict = if c.agree { "agrees" } else { "DISAGREES" };
    let power = c.power_text();
    let _ = writeln!(
        md,
        "| {} | {} | {} | {:.2} | {:.2} | {power} | {verdict} |",
        c.metric,
        show(&c.native),
        show(&c.engine),
        c.worst_z,
        c.threshold
    );
    let _ = writeln!(
        table,
        "statistics {label:<30} {:<8} {:<36} z {:.2} <= {:.2}, 80 % power at {power}  {verdict}",
        engine.name(),
        c.metric,
        c.worst_z,
        c.threshold
    );
    for (i, (a, b)) in c.native.iter().zip(&c.engine).enumerate() {
        let _ = writeln!(
            csv,
            "{},{},{},{i},{:e},{:e},{:e},{:e}",
            label.replace(',', ";"),
            engine.name(),
            c.metric.replace(',', ";"),
            a.mean,
            a.se,
            b.mean,
            b.se
        );
    }
    found.push(Verdict {
        group: "statistics",
        name: format!("{label}, {}: {}", engine.name(), c.metric),
        ok: c.agree,
        message: format!(
            "{label}, {}: {} differs by {:.2} standard errors (bound {:.2}; {}); a change of {power} is \
             detected with 80 % probability",
            engine.name(),
            c.metric,
            c.worst_z,
            c.threshold,
            c.tolerance
        ),
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_earlier_report_is_cleared_and_nothing_else() {
        let dir = tempfile::tempdir().unwrap();
        let report = ["REPORT.md", "exactness.csv", "density-wca-lammps.svg", "statistics.csv"];
        let mine = ["notes.md", "density.csv", "my.svg"];
        for f in report.iter().chain(&mine) {
            std::fs::write(dir.path().join(f), "x").unwrap();
        }
        std::fs::create_dir(dir.path().join("runs")).unwrap();
        clear_report(dir.path()).unwrap();
        assert!(report.iter().all(|f| !dir.path().join(f).exists()));
        assert!(mine.iter().all(|f| dir.path().join(f).exists()) && dir.path().join("runs").is_dir());
    }

    #[test]
    fn junit_holds_one_case_per_comparison_and_a_failure_for_each_disagreement() {
        let v = |group, name: &str, ok| Verdict {
            group,
            name: name.to_string(),
            ok,
            message: format!("{name}: z 9.1 <= 4.6 & <bound>"),
        };
        let outcome = Outcome {
            report: PathBuf::from("REPORT.md"),
            failures: vec!["b".into()],
            table: String::new(),
            verdicts: vec![
                v("exactness", "a", true),
                v("statistics", "b", false),
                v("statistics", "c", true),
            ],
        };
        let xml = outcome.junit("quick").unwrap();
        let read = quick_junit::Report::deserialize_from_str(&xml).unwrap();
        let cases: Vec<_> = read.test_suites.iter().flat_map(|s| &s.test_cases).collect();
        assert_eq!(cases.len(), 3);
        let failed: Vec<_> = cases
            .iter()
            .filter(|c| !matches!(c.status, quick_junit::TestCaseStatus::Success { .. }))
            .map(|c| c.name.as_str())
            .collect();
        assert_eq!(failed, ["b"]);
        assert!(xml.contains("b: z 9.1 &lt;= 4.6 &amp; &lt;bound&gt;"), "{xml}");
        let md = outcome.summary("quick").unwrap();
        assert!(md.contains("1 of 3 comparisons disagree") && md.contains("**DISAGREES**"), "{md}");
    }
}
