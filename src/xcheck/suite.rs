//! The quick and full cross-check suites: which scenes, which engines, which
//! verdicts, and the report (Markdown beside the CSV behind every number and figure).

use super::exactness;
use super::figures::{density_overlay, difference_curves};
use super::run_code;
use super::statistics::{self, Ensemble, RunObservables};
use crate::engine::deck::DeckSettings;
use crate::engine::{Engine, EngineRun};
use crate::io::template;
use crate::observe::distance::max_distance;
use crate::observe::statistics::{Comparison, Estimate, compare, estimate};
use crate::observe::surface::dominant_wave;
use crate::physics::state::State;
use crate::scene::Scene;
use crate::scene::initial::{equilibrated, initial_state};
use crate::sim::integrator::SKIN;
use anyhow::Context;
use rayon::prelude::*;
use serde_json::json;
use statrs::distribution::{ContinuousCDF, StudentsT};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Suite {
    /// All laws, both engines, exactness and 8-seed ensembles: minutes; part of the tests.
    Quick,
    /// Larger ensembles and the wide Fig. 1 bed: tens of minutes; its report is in reference/.
    Full,
}

/// A trajectory comparison: a scene (as overrides of the default) from an
/// equilibrated state.
struct ExactCase {
    label: &'static str,
    sets: &'static [&'static str],
    engine: Engine,
    /// An absolute bound after 2500 steps, where the issue sets one.
    bound: Option<f64>,
}

/// An ensemble comparison of one scene over seeds, in the given engines.
struct EnsembleCase {
    label: &'static str,
    sets: &'static [&'static str],
    engines: &'static [Engine],
}

const SMALL: &[&str] = &["n=300", "width=40"];

const EXACT: &[ExactCase] = &[
    ExactCase {
        label: "wca, lab frame",
        sets: &["model=wca", "frame=lab"],
        engine: Engine::Lammps,
        bound: Some(1e-8),
    },
    ExactCase {
        label: "wca, container frame",
        sets: &["model=wca", "frame=container"],
        engine: Engine::Lammps,
        bound: Some(1e-8),
    },
    ExactCase {
        label: "hertz (gamma = 5, Fig. 3), container frame",
        sets: &["model=hertz", "frame=container", "gamma_n=5", "gamma_s=5"],
        engine: Engine::Lammps,
        bound: Some(1e-8),
    },
    ExactCase {
        label: "hooke (k = 2e4), container frame",
        sets: &["model=hooke", "k=2e4", "frame=container"],
        engine: Engine::Lammps,
        bound: None,
    },
    ExactCase {
        label: "hooke (k = 2e4), container frame",
        sets: &["model=hooke", "k=2e4", "frame=container"],
        engine: Engine::Liggghts,
        bound: None,
    },
];

const ENSEMBLES: &[EnsembleCase] = &[
    EnsembleCase { label: "wca, lab frame", sets: &["model=wca", "frame=lab"], engines: &[Engine::Lammps] },
    EnsembleCase {
        label: "hertz (gamma = 5), container frame",
        sets: &["model=hertz", "frame=container", "gamma_n=5", "gamma_s=5"],
        engines: &[Engine::Lammps],
    },
    EnsembleCase {
        label: "hooke (k = 2e4), container frame",
        sets: &["model=hooke", "k=2e4", "frame=container"],
        engines: &[Engine::Lammps, Engine::Liggghts],
    },
];

/// The exactness horizon: one cycle, dumped every 100 steps.
const EXACT_STEPS: u64 = 2500;
const EXACT_EVERY: u64 = 100;
const EQUILIBRATE_CYCLES: u64 = 3;

struct Plan {
    /// False-alarm rate of each statistical comparison: the suite's 1 % shared by all of them.
    alpha: f64,
    seeds: u64,
    cycles: u64,
    transient: u64,
    /// The Fig. 1 bed over seeds, for the heap count (full suite only).
    wide: bool,
}

fn plan(suite: Suite) -> Plan {
    match suite {
        Suite::Quick => Plan {
            alpha: 0.01 / statistical_comparisons(false) as f64,
            seeds: 8,
            cycles: 10,
            transient: 4,
            wide: false,
        },
        Suite::Full => Plan {
            alpha: 0.01 / statistical_comparisons(true) as f64,
            seeds: 16,
            cycles: 20,
            transient: 6,
            wide: true,
        },
    }
}

/// Statistical comparisons a suite makes: five metrics per engine and ensemble,
/// plus the wide bed's heap count in the full suite.
fn statistical_comparisons(wide: bool) -> usize {
    5 * ENSEMBLES.iter().map(|e| e.engines.len()).sum::<usize>() + usize::from(wide)
}

fn scene(sets: &[&str], extra: &[String]) -> anyhow::Result<Scene> {
    let mut all: Vec<String> = SMALL.iter().chain(sets).map(|s| s.to_string()).collect();
    all.extend_from_slice(extra);
    Ok(Scene::load(None, &all)?)
}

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
    /// message carries the figures and the bound.
    pub fn junit(&self, suite: &str) -> anyhow::Result<String> {
        use quick_junit::{NonSuccessKind, Report, TestCase, TestCaseStatus, TestSuite};
        let mut report = Report::new(format!("vibrobed xcheck --suite {suite}"));
        for group in ["exactness", "engines", "statistics"] {
            let mut ts = TestSuite::new(format!("xcheck {suite}: {group}"));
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

    /// A Markdown summary for a CI job's page.
    pub fn summary(&self, suite: &str) -> anyhow::Result<String> {
        let context = json!({ "suite": suite, "verdicts": self.verdicts, "failures": self.failures.len() });
        template::render("xcheck/summary.md", context)
    }
}

pub fn run_suite(suite: Suite, out: &Path) -> anyhow::Result<Outcome> {
    std::fs::create_dir_all(out)?;
    let p = plan(suite);
    let started = std::time::Instant::now();
    let mut found = Vec::new();
    let mut md = String::new();
    let mut table = String::new();
    header(&mut md, suite)?;

    // 1. Exactness.
    let intro = json!({ "equilibrate": EQUILIBRATE_CYCLES, "steps": EXACT_STEPS, "every": EXACT_EVERY });
    md.push_str(&template::render("xcheck/exactness.md", intro)?);
    let mut exact_csv = String::from("bed,engine,step,native_vs_engine,floor\n");
    let mut curves = Vec::new();
    for case in EXACT {
        let sc = scene(case.sets, &["cycles=1".into()])?;
        let lab = equilibrated(&sc, EQUILIBRATE_CYCLES)?;
        let dir = out
            .join("runs")
            .join(format!("exact-{}-{}", sc.model.name(), case.engine.name().to_lowercase()))
            .join(format!("{:?}", sc.frame).to_lowercase());
        let r = exactness::compare(case.engine, &sc, &lab, EXACT_STEPS, EXACT_EVERY, &dir)
            .with_context(|| format!("exactness, {}", case.label))?;
        let ratio = r.worst_floor_ratio();
        let bound_ok = case.bound.is_none_or(|b| r.last() < b);
        let ok = ratio <= 1.0 && bound_ok;
        let verdict = if ok { "agrees" } else { "DISAGREES" };
        let _ = writeln!(
            md,
            "| {} | {} | {:.2e} | {:.2e} | {:.3} | {} | {verdict} |",
            case.label,
            r.engine,
            r.last(),
            r.floor.last().unwrap(),
            ratio,
            case.bound.map_or("-".into(), |b| format!("{b:.0e}"))
        );
        let _ = writeln!(
            table,
            "exactness  {:<44} {:<8} {:.2e} (floor {:.2e}, worst/100floor {:.3})  {verdict}",
            case.label,
            r.engine,
            r.last(),
            r.floor.last().unwrap(),
            ratio
        );
        found.push(Verdict {
            group: "exactness",
            name: format!("{} vs {}", case.label, r.engine),
            ok,
            message: format!(
                "exactness {} vs {}: {:.2e} after {EXACT_STEPS} steps (floor {:.2e}), worst ratio to 100 x \
                 floor {ratio:.3} (passes at <= 1){}",
                case.label,
                r.engine,
                r.last(),
                r.floor.last().copied().unwrap_or(f64::NAN),
                case.bound.map_or(String::new(), |b| format!(", bound {b:.0e}"))
            ),
        });
        for i in 0..r.steps.len() {
            let _ = writeln!(
                exact_csv,
                "{},{},{},{:e},{:e}",
                case.label.replace(',', ";"),
                r.engine,
                r.steps[i],
                r.native_vs_engine[i],
                r.floor[i]
            );
        }
        curves.push((format!("{} vs {}", case.label, r.engine), r));
    }
    std::fs::write(out.join("exactness.csv"), &exact_csv)?;
    std::fs::write(out.join("exactness.svg"), difference_curves(&curves))?;
    let _ =
        writeln!(md, "\n![difference against step](exactness.svg)\n\nCSV: [exactness.csv](exactness.csv)\n");
    engines_section(&mut md, &mut table, &mut found, out)?;

    // 2. Statistics.
    let intro = json!({
        "cycles": p.cycles, "seeds": p.seeds, "transient": p.transient,
        "comparisons": statistical_comparisons(p.wide), "alpha": format!("{:.1e}", p.alpha),
    });
    md.push_str(&template::render("xcheck/statistics.md", intro)?);
    let _ = writeln!(
        md,
        "| bed | engine | metric | native | engine | worst z | bound | verdict \
         |\n|---|---|---|---|---|---|---|---|"
    );
    let mut stats_csv = String::from("bed,engine,metric,bin,native_mean,native_se,engine_mean,engine_se\n");
    let extra = vec![format!("cycles={}", p.cycles), format!("output.transient_cycles={}", p.transient)];
    for case in ENSEMBLES {
        let sc = scene(case.sets, &extra)?;
        let dir = out.join("runs").join(format!("stats-{}", sc.model.name()));
        let native = ensemble_runs(None, &sc, p.seeds, &dir)?;
        for &engine in case.engines {
            let theirs = ensemble_runs(Some(engine), &sc, p.seeds, &dir)?;
            let bins = native.0.iter().chain(&theirs.0).map(|r| r.density.height_bins()).max().unwrap_or(0);
            let (a, b) = (
                statistics::ensemble(&native.0, &native.1, bins),
                statistics::ensemble(&theirs.0, &theirs.1, bins),
            );
            let mut compared = vec![statistics::compare_density(&native.0, &theirs.0, bins, p.alpha)];
            compared.extend(comparisons(&a, &b, p.alpha));
            for c in compared {
                record(&mut md, &mut table, &mut found, &mut stats_csv, case.label, engine, &c);
            }
            let name = format!("density-{}-{}.svg", sc.model.name(), engine.name().to_lowercase());
            std::fs::write(out.join(&name), density_overlay(&a, &b, sc.output.density_bin, engine.name()))?;
            let _ = writeln!(md, "\n![rho(y, phase), {} vs native]({name})\n", case.label);
            let _ = write!(
                md,
                "| bed | engine | metric | native | engine | worst z | bound | verdict \
                 |\n|---|---|---|---|---|---|---|---|\n"
            );
        }
    }
    if p.wide {
        wide_bed(&mut md, &mut table, &mut found, &mut stats_csv, p.seeds.min(8), p.alpha, out)?;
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

fn header(md: &mut String, suite: Suite) -> anyhow::Result<()> {
    let name = format!("{suite:?}");
    let engines = [Engine::Lammps, Engine::Liggghts]
        .iter()
        .map(|e| {
            Ok(json!({
                "name": e.name(), "version": e.version()?, "binary": e.binary()?.display().to_string(),
            }))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let context = json!({
        "suite": name, "command": name.to_lowercase(),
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
    out: &Path,
) -> anyhow::Result<()> {
    let _ = writeln!(md, "### LAMMPS against LIGGGHTS (hooke, container frame)\n");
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
    let sc = scene(&["model=hooke", "k=2e4", "frame=container", "cycles=1"], &[])?;
    for (start, lab) in
        [("falling lattice", initial_state(&sc)?), ("equilibrated", equilibrated(&sc, EQUILIBRATE_CYCLES)?)]
    {
        let dir = out.join("runs").join(format!("engines-{}", start.replace(' ', "-")));
        let runs: Vec<(&str, Option<Engine>, State, f64)> = vec![
            ("lammps", Some(Engine::Lammps), lab.clone(), SKIN),
            ("liggghts", Some(Engine::Liggghts), lab.clone(), SKIN),
            ("native", None, lab.clone(), SKIN),
            ("lammps_ulp", Some(Engine::Lammps), exactness::one_ulp_moved(&lab, sc.range()), SKIN),
            ("liggghts_ulp", Some(Engine::Liggghts), exactness::one_ulp_moved(&lab, sc.range()), SKIN),
            ("lammps_all_ulp", Some(Engine::Lammps), every_disc_moved(&lab), SKIN),
            ("lammps_skin", Some(Engine::Lammps), lab.clone(), 0.5),
        ];
        let results: Vec<EngineRun> = runs
            .par_iter()
            .map(|(name, engine, state, skin)| {
                let s = DeckSettings { skin: *skin, ..settings.clone() };
                run_code(*engine, &sc, state, &s, &dir.join(name))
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
    // physics, every force summed in another order, as native sums them),
    // against LIGGGHTS. A skin change is too weak a control: it keeps LAMMPS's
    // atom order and reorders only within the lists (measured: over 24 starts
    // native is 1.3-1.6x farther from LIGGGHTS than LAMMPS at skin 0.5 in every
    // version of the code, and 1.11x farther than unsorted LAMMPS).
    let starts = 8u64;
    let (mut plain, mut control, mut versus) = (Vec::new(), Vec::new(), Vec::new());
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
        ]
        .par_iter()
        .enumerate()
        .map(|(k, (e, sort_atoms))| {
            let st = DeckSettings { sort_atoms: *sort_atoms, ..settings.clone() };
            run_code(*e, &s, &lab, &st, &dir.join(format!("run-{k}")))
        })
        .collect::<anyhow::Result<_>>()?;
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
    let t = v.mean / v.se;
    let t_crit = StudentsT::new(0.0, 1.0, (starts - 1) as f64).map_err(anyhow::Error::msg)?.inverse_cdf(0.99);
    let ok = t <= t_crit;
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
    std::fs::write(out.join("engines.csv"), csv)?;
    md.push_str(&template::render("xcheck/engines_why.md", json!({}))?);
    Ok(())
}

fn every_disc_moved(lab: &State) -> State {
    let mut s = lab.clone();
    for (i, p) in s.x.iter_mut().enumerate() {
        if i % 2 == 0 {
            p.x = p.x.next_up();
            p.y = p.y.next_down();
        } else {
            p.x = p.x.next_down();
            p.y = p.y.next_up();
        }
    }
    s
}

/// Runs of one scene over seeds, native (engine None) or in an engine, with the
/// free-cooling run that follows each: observables and free-cooling losses.
fn ensemble_runs(
    engine: Option<Engine>,
    sc: &Scene,
    seeds: u64,
    dir: &Path,
) -> anyhow::Result<(Vec<RunObservables>, Vec<f64>)> {
    let settings =
        DeckSettings { steps: sc.steps, skin: SKIN, dump_every: 125, thermo_every: 25, sort_atoms: true };
    let cooling = statistics::free_cooling_scene(sc);
    let cooling_settings = DeckSettings {
        steps: cooling.steps,
        skin: SKIN,
        dump_every: cooling.steps,
        thermo_every: cooling.steps,
        sort_atoms: true,
    };
    let name = engine.map_or("native".to_string(), |e| e.name().to_lowercase());
    let results: Vec<(RunObservables, f64)> = (1..=seeds)
        .into_par_iter()
        .map(|seed| {
            let mut s = sc.clone();
            s.seed = seed;
            let lab = initial_state(&s)?;
            let seed_dir = dir.join(format!("{name}-seed{seed}"));
            let run = run_code(engine, &s, &lab, &settings, &seed_dir.join("driven"))?;
            let obs = statistics::observe(&s, &run)?;
            let start = statistics::free_cooling_start(&s, &run)?;
            let cool = run_code(engine, &cooling, &start, &cooling_settings, &seed_dir.join("cooling"))?;
            Ok((obs, statistics::free_cooling_loss(&cooling, &cool)?))
        })
        .collect::<anyhow::Result<_>>()?;
    Ok(results.into_iter().unzip())
}

fn comparisons(a: &Ensemble, b: &Ensemble, alpha: f64) -> Vec<Comparison> {
    let mut out = vec![
        compare("kinetic energy per disc, per phase", a.kinetic.clone(), b.kinetic.clone(), alpha),
        compare("dissipation per cycle (W_in - dE)", vec![a.dissipated], vec![b.dissipated], alpha),
        compare("free-cooling loss in one cycle", vec![a.free_cooling], vec![b.free_cooling], alpha),
    ];
    // Heaps in neither ensemble: nothing to compare; in one only: a disagreement.
    if a.heaps.is_some() || b.heaps.is_some() {
        let (x, y) = (a.heaps.unwrap_or(Estimate::ABSENT), b.heaps.unwrap_or(Estimate::ABSENT));
        out.push(compare("heap count W / lambda", vec![x], vec![y], alpha));
    }
    out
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
    let _ = writeln!(
        md,
        "| {label} | {} | {} | {} | {} | {:.2} | {:.2} | {verdict} |",
        engine.name(),
        c.metric,
        show(&c.native),
        show(&c.engine),
        c.worst_z,
        c.threshold
    );
    let _ = writeln!(
        table,
        "statistics {label:<30} {:<8} {:<40} z {:.2} <= {:.2}  {verdict}",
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
            "{label}, {}: {} differs by {:.2} standard errors (bound {:.2}; {})",
            engine.name(),
            c.metric,
            c.worst_z,
            c.threshold,
            c.tolerance
        ),
    });
}

/// The paper's Fig. 1 bed over seeds, native and LAMMPS: the heap count.
fn wide_bed(
    md: &mut String,
    table: &mut String,
    found: &mut Vec<Verdict>,
    csv: &mut String,
    seeds: u64,
    alpha: f64,
    out: &Path,
) -> anyhow::Result<()> {
    let sc = Scene::default_scene();
    let settings = DeckSettings {
        steps: sc.steps,
        skin: SKIN,
        dump_every: sc.steps_per_cycle,
        thermo_every: sc.steps_per_cycle,
        sort_atoms: true,
    };
    let heaps = |engine: Option<Engine>| -> anyhow::Result<Vec<f64>> {
        (1..=seeds)
            .into_par_iter()
            .map(|seed| {
                let mut s = sc.clone();
                s.seed = seed;
                let lab = initial_state(&s)?;
                let name = engine.map_or("native".to_string(), |e| e.name().to_lowercase());
                let run = run_code(
                    engine,
                    &s,
                    &lab,
                    &settings,
                    &out.join("runs").join(format!("fig1-{name}-seed{seed}")),
                )?;
                let at = s.surface_sampling();
                let profiles = at.profiles(&run.frames, s.dt(), |t| s.bottom_at(t));
                dominant_wave(&profiles, &at.columns(), s.width).map(|w| w.heaps).context("no heaps measured")
            })
            .collect()
    };
    let (a, b) = (heaps(None)?, heaps(Some(Engine::Lammps))?);
    let c = compare(
        "heap count W / lambda (Fig. 1 bed, paper: 5.5)",
        vec![estimate(&a)],
        vec![estimate(&b)],
        alpha,
    );
    let _ = writeln!(
        md,
        "\nThe paper's Fig. 1 bed (N = 1470, W = 150, 50 cycles, {seeds} seeds), heap counts per seed: \
         native {a:.2?}, LAMMPS {b:.2?}.\n\n| bed | engine | metric | native | engine | worst z | bound | \
         verdict |\n|---|---|---|---|---|---|---|---|"
    );
    record(md, table, found, csv, "Fig. 1 bed", Engine::Lammps, &c);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
