//! Speed against error: time-step convergence per contact law, the largest
//! stable dt against the bound of `stability`, and the wall time each code needs
//! for a given error (native and LAMMPS on the same axes).
//!
//! For each law, from one equilibrated bed (N = 300, W = 40, 3 cycles):
//! - positions after a short horizon (0.02 cycle, short enough that chaos does not
//!   amplify the error) against a run at dt / 16 of the finest dt;
//! - the energy budget |dE - (W_in - D)| / D over one cycle;
//! - rho(y, phase) over cycles 12 to 24 of the Fig. 1 bed (N = 1470, W = 150)
//!   against the finest dt, beside the same distance between two seeds at the
//!   finest dt (the statistical floor: below it, dt is not what limits);
//! - the observables users choose dt by, over seeds ([`observables`]);
//! - the largest dt that runs 2 cycles without blowing up (bisection on
//!   steps_per_cycle), beside the bound the simulator refuses beyond.
//!
//! The wall time per cycle of the Fig. 1 bed at each dt is the measured throughput
//! of each code at dt = 1/2500 scaled by the step count; LAMMPS's error is that of
//! its own run of the same horizon from the same state.

use crate::engine::deck::DeckSettings;
use crate::engine::log::loop_time;
use crate::engine::{Engine, run_engine};
use crate::io::plot::{self, Series};
use crate::io::template;
use crate::observe::density::DensityProfile;
use crate::observe::distance::max_distance;
use crate::physics::state::State;
use crate::scene::Scene;
use crate::scene::initial::equilibrated;
use crate::sim::integrator::{SKIN, Simulation};
use crate::sim::ledger::budget_error;
use anyhow::Context;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

pub mod observables;

/// One dt of the study: dt, native and LAMMPS position errors, budget error,
/// native and LAMMPS seconds per cycle.
type Row = (f64, f64, Option<f64>, f64, f64, Option<f64>);

/// Steps per cycle compared (dt = 1/500 ... 1/20000).
pub const STEPS_PER_CYCLE: &[u64] = &[500, 1000, 2500, 5000, 10000, 20000];
/// The position reference runs at the finest dt / 16.
const REFERENCE_FACTOR: u64 = 16;
const HORIZON: f64 = 0.02;
const PROFILE_CYCLES: u64 = 24;
const PROFILE_TRANSIENT: u64 = 12;
/// Repeats of each throughput measurement (the fastest is the least disturbed).
const REPEATS: usize = 3;

/// The laws, each with the scene keys that set it up and the frame LAMMPS runs it in.
const LAWS: &[(&str, &[&str])] = &[
    ("wca", &["model=wca", "frame=lab"]),
    (
        "hertz (k = 1.82e4, gamma = 5)",
        &["model=hertz", "k=1.82e4", "gamma_n=5", "gamma_s=5", "frame=container"],
    ),
    ("hooke (k = 1.82e4)", &["model=hooke", "k=1.82e4", "frame=container"]),
];

fn scene(base: &[&str], more: &[String]) -> anyhow::Result<Scene> {
    let sets: Vec<String> = base.iter().map(|s| s.to_string()).chain(more.iter().cloned()).collect();
    Ok(Scene::load(None, &sets)?)
}

fn with_dt(s: &Scene, spc: u64) -> Scene {
    let mut s = s.clone();
    s.steps = s.steps / s.steps_per_cycle * spc;
    s.steps_per_cycle = spc;
    s
}

fn simulate(s: &Scene, lab: &State, steps: u64) -> anyhow::Result<Simulation> {
    let mut sim = Simulation::new(s.setup(), lab)?;
    sim.advance(steps)?;
    Ok(sim)
}

/// rho(y, phase) of a run of `PROFILE_CYCLES` cycles.
fn profiles(s: &Scene) -> anyhow::Result<DensityProfile> {
    let lab = crate::scene::initial::initial_state(s)?;
    let mut sim = Simulation::new(s.setup(), &lab)?;
    let spc = s.steps_per_cycle;
    let mut rho = DensityProfile::new(s.output.density_bin, s.output.phase_bins as usize, s.width);
    // Sample at the same 100 phases of the cycle whatever dt is.
    let every = spc / 100;
    while sim.step < PROFILE_CYCLES * spc {
        sim.advance(
            crate::sim::integrator::next_multiple(sim.step, every)
                .min(crate::sim::integrator::next_multiple(sim.step, spc))
                - sim.step,
        )?;
        if sim.step > PROFILE_TRANSIENT * spc && sim.step % every == 0 {
            rho.sample(sim.time(), &sim.x, sim.walls().bottom);
        }
    }
    Ok(rho)
}

/// Sum |rho_a - rho_b| over all bins, over the sum of rho_b.
fn density_distance(a: &DensityProfile, b: &DensityProfile) -> f64 {
    let bins = a.height_bins().max(b.height_bins());
    let (mut diff, mut total) = (0.0, 0.0);
    for p in 0..a.phase_bins() {
        for k in 0..bins {
            diff += (a.rho(p, k) - b.rho(p, k)).abs();
            total += b.rho(p, k);
        }
    }
    diff / total
}

/// Does the bed run `cycles` cycles at this dt without blowing up?
fn stable(s: &Scene, lab: &State, spc: u64, cycles: u64) -> bool {
    let s = with_dt(s, spc);
    simulate(&s, lab, cycles * spc).is_ok()
}

/// Least-squares slope of log(error) against log(dt): the order of convergence.
fn order(points: &[(f64, f64)]) -> f64 {
    let pts: Vec<(f64, f64)> =
        points.iter().filter(|p| p.1 > 0.0 && p.1.is_finite()).map(|p| (p.0.ln(), p.1.ln())).collect();
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return f64::NAN;
    }
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>()
}

/// The whole report into `out` (REPORT.md, convergence.csv, observables.csv, pareto.png, observables.png).
pub fn convergence(out: &Path, lammps: bool) -> anyhow::Result<String> {
    std::fs::create_dir_all(out)?;
    let mut sections = Vec::new();
    let mut csv = String::from(
        "law,steps_per_cycle,dt,position_error,lammps_position_error,budget_error,density_distance,\
         native_s_per_cycle,lammps_s_per_cycle\n",
    );
    let work = tempfile::tempdir()?;
    let mut pareto = Vec::new();
    let (mut observed, mut obs_csv) = (Vec::new(), String::from(observables::CSV_HEADER));
    let mut obs_series: [Vec<Series>; 3] = Default::default();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    for (k, (law, sets)) in LAWS.iter().enumerate() {
        let small = scene(sets, &["n=300".into(), "width=40".into(), "cycles=1".into()])?;
        let start = equilibrated(&small, 3)?;
        // Positions: reference at dt / 16 of the finest.
        let fine = STEPS_PER_CYCLE.last().unwrap() * REFERENCE_FACTOR;
        let reference = Simulation::snapshot(&simulate(
            &with_dt(&small, fine),
            &start,
            (HORIZON * fine as f64).round() as u64,
        )?);
        // Throughputs of the Fig. 1 bed at 1/2500 on one thread, native and LAMMPS.
        let fig1 = scene(sets, &["cycles=1".into()])?;
        let fig1_start = equilibrated(&fig1, 1)?;
        let timed = fig1.steps_per_cycle;
        let (mut native_rate, mut lammps_rate) = (0.0f64, lammps.then_some(0.0f64));
        for _ in 0..REPEATS {
            let rate = pool.install(|| -> anyhow::Result<f64> {
                let mut sim = Simulation::new(fig1.setup(), &fig1_start)?;
                let t = Instant::now();
                // As a run goes: uninterrupted between density samples.
                let block = fig1.output.density_every.max(1);
                for _ in 0..timed / block {
                    sim.advance(block)?;
                }
                sim.advance(timed % block)?;
                Ok(fig1.n as f64 * timed as f64 / t.elapsed().as_secs_f64())
            })?;
            native_rate = native_rate.max(rate);
            if let Some(best) = lammps_rate.as_mut() {
                let settings = DeckSettings {
                    steps: timed,
                    skin: SKIN,
                    dump_every: timed,
                    thermo_every: timed,
                    sort_atoms: true,
                };
                let dir = work.path().join(format!("rate{k}"));
                run_engine(Engine::Lammps, &fig1, &fig1_start, &settings, &dir)?;
                let log = std::fs::read_to_string(dir.join("log.txt"))?;
                *best = best.max(
                    fig1.n as f64 * timed as f64
                        / loop_time(&log).context("no Loop time in the LAMMPS log")?,
                );
            }
        }
        // Profiles: every dt, plus a second seed at the finest for the floor.
        let wide = |spc: u64, seed: u64| {
            scene(
                sets,
                &[
                    format!("cycles={PROFILE_CYCLES}"),
                    format!("steps_per_cycle={spc}"),
                    format!("seed={seed}"),
                ],
            )
        };
        let finest = *STEPS_PER_CYCLE.last().unwrap();
        let rho_ref = profiles(&wide(finest, 1)?)?;
        let rho_other = profiles(&wide(finest, 2)?)?;
        let floor_rho = density_distance(&rho_other, &rho_ref);

        let mut rows = Vec::new();
        let mut table = Vec::new();
        for &spc in STEPS_PER_CYCLE {
            let s = with_dt(&small, spc);
            let steps = (HORIZON * spc as f64).round() as u64;
            let native_err = max_distance(&Simulation::snapshot(&simulate(&s, &start, steps)?), &reference)?;
            let lammps_err = if lammps {
                let settings = DeckSettings {
                    steps,
                    skin: SKIN,
                    dump_every: steps,
                    thermo_every: steps,
                    sort_atoms: true,
                };
                let run = run_engine(
                    Engine::Lammps,
                    &s,
                    &start,
                    &settings,
                    &work.path().join(format!("{k}-{spc}")),
                )?;
                Some(max_distance(run.frames.last().context("no frames")?, &reference)?)
            } else {
                None
            };
            // Budget over one cycle.
            let sim0 = Simulation::new(s.setup(), &start)?;
            let e0 = sim0.energies();
            let sim1 = simulate(&s, &start, spc)?;
            let (_, budget) = budget_error(&e0, &sim1.energies(), &sim1.ledger);
            let rho = if spc == finest { rho_ref.clone() } else { profiles(&wide(spc, 1)?)? };
            let dist = density_distance(&rho, &rho_ref);
            let s_native = fig1.n as f64 * spc as f64 / native_rate;
            let s_lammps = lammps_rate.map(|r| fig1.n as f64 * spc as f64 / r);
            let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("-".to_string(), f);
            table.push(json!({
                "spc": spc, "native": format!("{native_err:.2e}"),
                "lammps": opt(lammps_err, &|e| format!("{e:.2e}")),
                "budget": format!("{budget:.2e}"), "rho": format!("{dist:.3}"),
                "s_native": format!("{s_native:.2}"), "s_lammps": opt(s_lammps, &|t| format!("{t:.2}")),
            }));
            let _ = writeln!(
                csv,
                "\"{law}\",{spc},{},{native_err},{},{budget},{dist},{s_native},{}",
                1.0 / spc as f64,
                lammps_err.unwrap_or(f64::NAN),
                s_lammps.unwrap_or(f64::NAN)
            );
            rows.push((1.0 / spc as f64, native_err, lammps_err, budget, s_native, s_lammps));
        }
        let positions = order(&rows.iter().map(|r| (r.0, r.1)).collect::<Vec<_>>());
        let budget_order = order(&rows.iter().map(|r| (r.0, r.3)).collect::<Vec<_>>());
        // For a target error: the cheapest dt of each code that reaches it.
        let mut targets = Vec::new();
        for target in [1e-2, 1e-3, 1e-4, 1e-5] {
            let need = |err: &dyn Fn(&Row) -> Option<f64>, time: &dyn Fn(&Row) -> Option<f64>| {
                let reached = rows.iter().filter(|r| err(r).is_some_and(|e| e <= target));
                reached.filter_map(time).fold(f64::INFINITY, f64::min)
            };
            let show = |t: f64| if t.is_finite() { format!("{t:.2}") } else { "not reached".into() };
            targets.push(json!({
                "target": format!("{target:.0e}"),
                "native": show(need(&|r| Some(r.1), &|r| Some(r.4))),
                "lammps": show(need(&|r| r.2, &|r| r.5)),
            }));
        }
        // The largest dt that does not blow up, against the refusal bound.
        // lo: a coarse step that blows up, hi: a fine one that does not.
        let (mut lo, mut hi) = (10u64, 2500u64);
        let edge = if stable(&small, &start, lo, 2) {
            format!("stable even at dt = 1/{lo}")
        } else if !stable(&small, &start, hi, 2) {
            format!("unstable even at dt = 1/{hi}")
        } else {
            while hi as f64 / lo as f64 > 1.02 {
                let mid = ((lo as f64 * hi as f64).sqrt()) as u64;
                if stable(&small, &start, mid, 2) { hi = mid } else { lo = mid }
            }
            format!("about 1/{hi} (unstable at 1/{lo})")
        };
        let bound = crate::scene::stability::bound_for(&small.setup(), &start).map_err(anyhow::Error::msg)?;
        sections.push(json!({
            "law": law, "rows": table, "positions": format!("{positions:.2}"),
            "budget": format!("{budget_order:.2}"),
            "finest": finest, "floor_rho": format!("{floor_rho:.3}"),
            "targets": targets,
            "edge": edge, "bound": format!("{:.2e}", bound.dt_max),
            "bound_spc": format!("{:.0}", 1.0 / bound.dt_max),
            "bound_mode": bound.mode.describe(),
            "margin": format!("{:.1}", (1.0 / hi as f64) / bound.dt_max), "hi": hi,
        }));
        let pick = |f: &dyn Fn(&Row) -> Option<(f64, f64)>| {
            rows.iter().filter_map(f).map(|(x, y)| (x.log10(), y.log10(), 0.0)).collect()
        };
        pareto.push(Series {
            label: format!("{law}: native"),
            colour: plot::palette(k),
            points: pick(&|r| Some((r.4, r.1))),
            line: true,
            thin: false,
            marked: true,
        });
        if lammps {
            pareto.push(Series {
                label: format!("{law}: LAMMPS"),
                colour: plot::palette(k),
                points: pick(&|r| r.5.zip(r.2)),
                line: true,
                thin: true,
                marked: true,
            });
        }
        let obs = observables::section(law, k, sets, (native_rate, lammps_rate), work.path())?;
        observed.push(obs.json);
        obs_csv.push_str(&obs.csv);
        for (all, mine) in obs_series.iter_mut().zip(obs.series) {
            all.extend(mine);
        }
    }
    crate::io::write_atomic(&out.join("convergence.csv"), csv.as_bytes())?;
    crate::io::write_atomic(&out.join("observables.csv"), obs_csv.as_bytes())?;
    plot::png(&out.join("pareto.png"), (1100, 650), |a| {
        plot::xy_chart(
            a,
            "wall time per cycle of the Fig. 1 bed against position error (log10; thin: LAMMPS)",
            ("log10 seconds per cycle (one thread)", "log10 max position error / d"),
            plot::x_span(&pareto),
            plot::y_span(&pareto),
            &pareto,
        )
    })?;
    observables::plot(&out.join("observables.png"), &obs_series)?;
    let context = json!({
        "version": env!("CARGO_PKG_VERSION"), "commit": env!("VIBROBED_GIT_COMMIT"), "repeats": REPEATS,
        "sections": sections, "observed": observed, "obs_seeds": observables::SEEDS,
        "obs_spc": observables::STEPS_PER_CYCLE.iter().map(|s| format!("1/{s}")).collect::<Vec<_>>().join(", "),
    });
    let md = template::render("convergence/report.md", context)?;
    crate::io::write_atomic(&out.join("REPORT.md"), md.as_bytes())?;
    Ok(md)
}
