//! Hard cases: scenes that must stay stable at the paper's dt = 1/2500, the time-step
//! bound against the real integrator, deep initial overlaps, and runs that do go
//! unstable.
//!
//! Stable means: the run finishes (no NaN, no centre on or through a wall: the
//! simulator stops on either), every disc ends inside the container, and the
//! energy budget closes. Closes means two things. Every cycle's budget error
//! stays below `BUDGET_PER_CYCLE` of the energy that passes through the contacts
//! in that cycle (the dissipation plus the kinetic energy at the cycle's start
//! and end): a ceiling that only a run gone wrong reaches (relative to the
//! dissipation alone, as thermo.csv reports it, a weakly damped disc bouncing at
//! 50 d/cycle shows 1e-2: its ledger error is set by the impact energy, ~100
//! times the little it dissipates). And the error converges: the same scene at
//! dt/2 shows less of it, where the scheme's second order predicts a quarter
//! (measured: 3.9-4.4 on most scenes here, 12.8 on the thrown hertz disc, 2.3 on
//! hooke at the stiffest accurate k, where omega dt = 0.6 is not yet small),
//! while a ledger that drops or doubles a term makes an error that does not
//! shrink with dt, however small it is (`assert_converges` says how it is judged).

use std::path::Path;
use vibrobed::Vec2;
use vibrobed::io::{dump, lammps_data};
use vibrobed::physics::container::{Container, Frame, OMEGA};
use vibrobed::physics::dissipation::Dissipation;
use vibrobed::physics::law::{Hooke, Model};
use vibrobed::physics::setup::Setup;
use vibrobed::physics::state::State;
use vibrobed::run::{RunOptions, run};
use vibrobed::scene::Scene;
use vibrobed::scene::stability::{bound_for, mode_bound};
use vibrobed::sim::integrator::Simulation;

const BUDGET_PER_CYCLE: f64 = 1e-2;

fn scene(sets: &[&str]) -> Scene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::load(None, &sets).unwrap()
}

/// Seeds of a bed's convergence check: each halved run is another realisation
/// of a chaotic bed, so the ratio is judged over several.
const SEEDS: [u64; 4] = [1, 2, 3, 4];

/// Run `scene` at dt and at dt/2 and check that both stay stable; returns the
/// worst cycle's budget error of each.
fn budgets(scene: &Scene, dir: &Path) -> (f64, f64) {
    let worst = stable_budget(scene, &dir.join("run"));
    let mut fine = scene.clone();
    fine.steps_per_cycle *= 2;
    fine.steps *= 2;
    fine.output.density_every *= 2;
    fine.output.dump_every *= 2;
    let finer = stable_budget(&fine, &dir.join("half-dt"));
    println!(
        "{}: budget error {worst:.2e} at dt, {finer:.2e} at dt/2 (ratio {:.1})",
        scene.name,
        worst / finer
    );
    (worst, finer)
}

/// The budget error must shrink with dt: the ledger is second order (`vibrobed
/// convergence`), so dt/2 should show about a quarter of it, while a ledger that
/// drops or doubles a term makes an error that does not shrink (ratio 1). From
/// one start that is not chaotic (a thrown disc, a data file), the ratio must be
/// at least 2, the geometric middle of orders 0 and 2. Over the seeds of a bed,
/// whose halved runs are other realisations (one measured 2.3, where omega dt =
/// 0.6 is not yet small), the mean log ratio must exceed 0 by a one-sided
/// t-test at 1 %.
fn assert_converges(name: &str, budgets: &[(f64, f64)]) {
    let logs: Vec<f64> = budgets.iter().map(|(coarse, fine)| (coarse / fine).ln()).collect();
    assert!(logs.iter().all(|l| l.is_finite()), "{name}: a budget error that is not a number: {budgets:?}");
    if let [one] = logs[..] {
        assert!(one >= 2f64.ln(), "{name}: the budget error does not converge: {budgets:?}");
        return;
    }
    let n = logs.len() as f64;
    let mean = logs.iter().sum::<f64>() / n;
    let se = (logs.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
    let t_crit = vibrobed::observe::statistics::student_t_quantile(0.99, n - 1.0);
    println!("{name}: mean ratio {:.2} over {n} seeds (t = {:.1}, bound {t_crit:.2})", mean.exp(), mean / se);
    assert!(
        mean / se > t_crit,
        "{name}: the budget error does not shrink with dt: ratios {:?} (t = {:.2} <= {t_crit:.2})",
        logs.iter().map(|l| l.exp()).collect::<Vec<_>>(),
        mean / se
    );
}

/// One start, stable at dt and dt/2 and converging; returns the worst budget error at dt.
fn assert_stable(scene: &Scene, dir: &Path) -> f64 {
    let b = budgets(scene, dir);
    assert_converges(&scene.name, &[b]);
    b.0
}

/// A seeded bed, stable at dt and dt/2 for every seed of `SEEDS` and converging
/// over them; returns its worst budget error at dt.
fn assert_stable_seeds(scene: &Scene, dir: &Path) -> f64 {
    let all: Vec<(f64, f64)> = SEEDS
        .iter()
        .map(|&seed| budgets(&Scene { seed, ..scene.clone() }, &dir.join(format!("seed{seed}"))))
        .collect();
    assert_converges(&scene.name, &all);
    all.iter().map(|b| b.0).fold(0.0, f64::max)
}

/// The convergence check, shown failing: an error that does not shrink, a NaN,
/// or a single start short of the middle ratio; passing at the ratios measured.
#[test]
fn the_convergence_check_fails_on_an_error_that_does_not_shrink() {
    assert_converges("ok", &[(4e-3, 1e-3), (2.3e-3, 1e-3), (3.9e-3, 1e-3), (4.4e-3, 1e-3)]);
    assert_converges("one", &[(2.1e-3, 1e-3)]);
    for bad in [
        vec![(1e-3, 1e-3), (1.1e-3, 1e-3), (0.9e-3, 1e-3), (1.05e-3, 1e-3)],
        vec![(1.9e-3, 1e-3)],
        vec![(f64::NAN, 1e-3), (4e-3, 1e-3)],
        vec![(8e-3, 1e-3), (0.5e-3, 1e-3), (4e-3, 1e-3), (1e-3, 1e-3)],
    ] {
        assert!(std::panic::catch_unwind(|| assert_converges("bad", &bad)).is_err(), "{bad:?} passed");
    }
}

/// Run `scene` into `out`, check that it stays stable (finishes, every disc
/// inside), and return its worst cycle's budget error.
fn stable_budget(scene: &Scene, out: &Path) -> f64 {
    let summary = run(scene, &RunOptions::new(out)).unwrap_or_else(|e| panic!("{}: {e:#}", scene.name));
    let last = dump::read(&out.join("final.lammpstrj")).unwrap().pop().unwrap();
    let bottom = scene.container().y_b(last.time.unwrap());
    for (id, p) in last.id.iter().zip(&last.x) {
        assert!(
            p.x > 0.0 && p.x < scene.width && p.y > bottom,
            "{}: disc {id} ends outside the container at {p:?}",
            scene.name
        );
    }
    let mut reader = csv::Reader::from_path(out.join("thermo.csv")).unwrap();
    let head = reader.headers().unwrap().clone();
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    let value = |r: &csv::StringRecord, name: &str| r[col(name)].parse::<f64>().unwrap();
    let worst = rows
        .windows(2)
        .map(|w| {
            let dissipated: f64 = ["dissipated_pair_normal", "dissipated_pair_shear", "dissipated_wall"]
                .iter()
                .map(|c| value(&w[1], c))
                .sum();
            let through = dissipated + value(&w[0], "kinetic") + value(&w[1], "kinetic");
            value(&w[1], "budget_error").abs() / through
        })
        .fold(0.0, f64::max);
    assert!(worst < BUDGET_PER_CYCLE, "{}: budget error {worst:.2e} in a cycle ({summary:?})", scene.name);
    worst
}

#[test]
fn a_disc_thrown_at_the_bottom_at_50_d_per_cycle_bounces_back() {
    let dir = tempfile::tempdir().unwrap();
    let state = State {
        id: vec![1, 2],
        x: vec![Vec2::new(5.0, 6.0), Vec2::new(8.0, 0.9)],
        v: vec![Vec2::new(3.0, -50.0), Vec2::zeros()],
    };
    std::fs::write(
        dir.path().join("thrown.data"),
        lammps_data::render(&state, (0.0, 10.0), (-2.0, 20.0), "thrown"),
    )
    .unwrap();
    for model in ["wca", "hertz", "hooke"] {
        let data = format!("initial.lammps_data={}", dir.path().join("thrown.data").display());
        let s = scene(&[
            "width=10",
            "cycles=2",
            "gamma_n=0.5",
            "gamma_s=0.5",
            "output.dump_every=5",
            &format!("model={model}"),
            &data,
        ]);
        let sub = dir.path().join(model);
        let worst = assert_stable(&s, &sub);
        println!("thrown disc, {model}: worst budget error {worst:.2e}");
        // It bounces: falling at first, then rising from near the bottom, slower
        // than it came in (relative to the bottom, which moves at most A omega).
        let frames = dump::read(&sub.join("run/trajectory.lammpstrj")).unwrap();
        let disc = |f: &vibrobed::physics::state::Snapshot| {
            let i = f.id.iter().position(|&id| id == 1).unwrap();
            (f.x[i], f.v[i], s.container().y_b(f.time.unwrap()))
        };
        let rebound = frames.iter().map(disc).find(|(_, v, _)| v.y > 0.0);
        let (x, v, bottom) = rebound.unwrap_or_else(|| panic!("{model}: the thrown disc never rose"));
        assert!(
            x.y - bottom < 2.0,
            "{model}: it rose at {} d above the bottom, far from any bounce",
            x.y - bottom
        );
        let wall_speed = s.amplitude() * OMEGA;
        assert!(v.y <= 50.0 + 2.0 * wall_speed, "{model}: it came back faster ({}) than it came in", v.y);
    }
}

#[test]
fn a_bed_driven_at_gamma_6_stays_stable() {
    let dir = tempfile::tempdir().unwrap();
    let worst = assert_stable_seeds(&scene(&["n=300", "width=40", "accel=6", "cycles=5"]), dir.path());
    println!("Gamma = 6: worst budget error {worst:.2e}");
}

#[test]
fn twenty_layers_under_three_g_with_gamma_20_stay_stable() {
    let dir = tempfile::tempdir().unwrap();
    let g = format!("g_s={}", 3.0 * OMEGA * OMEGA);
    let worst = assert_stable_seeds(
        &scene(&["n=800", "width=40", &g, "gamma_n=20", "gamma_s=20", "cycles=5"]),
        dir.path(),
    );
    println!("20 layers at 3 g, gamma 20: worst budget error {worst:.2e}");
}

/// The stiffest k at which `admits` holds for this bed's bound at dt = 1/2500.
fn stiffest_k(model: &str, admits: impl Fn(&vibrobed::scene::stability::StepBound, f64) -> bool) -> f64 {
    let (mut lo, mut hi) = (1e2f64, 1e10f64);
    for _ in 0..60 {
        let k = (lo * hi).sqrt();
        let s = scene(&["n=300", "width=40", &format!("model={model}"), &format!("k={k}")]);
        let b = bound_for(&s.setup(), &vibrobed::scene::initial::initial_state(&s).unwrap()).unwrap();
        if admits(&b, s.dt()) { lo = k } else { hi = k }
    }
    lo
}

fn bed(model: &str, k: f64) -> Scene {
    scene(&["n=300", "width=40", "cycles=3", &format!("model={model}"), &format!("k={k}")])
}

/// The stiffest scene each law may run without a warning (omega dt <= 0.6) meets
/// every condition, budget included.
#[test]
fn hertz_and_hooke_at_the_stiffest_accurate_k_stay_stable() {
    let dir = tempfile::tempdir().unwrap();
    for model in ["hertz", "hooke"] {
        let k = stiffest_k(model, |b, dt| {
            b.omega * dt <= vibrobed::scene::stability::ACCURATE_OMEGA_DT && b.dt_max > dt
        });
        let worst = assert_stable_seeds(&bed(model, k), &dir.path().join(model));
        println!("{model} at k = {k:.3e}: worst budget error {worst:.2e}");
    }
}

/// At the edge of the stability bound a run is inaccurate but must not blow up;
/// one step beyond it is refused.
#[test]
fn hertz_and_hooke_at_the_edge_of_the_bound_do_not_blow_up_and_beyond_it_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for model in ["hertz", "hooke"] {
        let k = stiffest_k(model, |b, dt| b.dt_max > dt);
        let s = bed(model, k);
        let out = dir.path().join(model);
        let summary =
            run(&s, &RunOptions::new(&out)).unwrap_or_else(|e| panic!("{model} at k = {k:.3e}: {e:#}"));
        println!(
            "{model} at the edge, k = {k:.3e}: budget error {:?} of the dissipation",
            summary.budget_error_rel
        );
        let e = run(&bed(model, 1.1 * k), &RunOptions::new(dir.path().join(format!("{model}-over"))))
            .unwrap_err();
        assert!(e.to_string().contains("--allow-unstable-dt"), "{e}");
    }
}

/// The edge the bound sets for hooke, worked out here by hand rather than by the
/// function that set it: V'' = k at any depth, so the loaded packed disc (13 k,
/// 13 gamma_n) is the stiffest mode, and x' = x + dt u, u' = u + dt(-w^2 x - g u)
/// is stable iff w^2 dt^2 + 2 g dt < 4: k < (4 - 26 gamma_n dt) / (13 dt^2).
#[test]
fn the_hooke_bound_is_the_hand_worked_one() {
    let s = bed("hooke", 1e4);
    let (dt, gamma_n) = (s.dt(), s.gamma_n);
    let by_hand = (4.0 - 26.0 * gamma_n * dt) / (13.0 * dt * dt);
    let k = stiffest_k("hooke", |b, dt| b.dt_max > dt);
    assert!((k / by_hand - 1.0).abs() < 1e-6, "the bound's edge {k:.6e}, by hand {by_hand:.6e}");
    let dir = tempfile::tempdir().unwrap();
    let below = run(&bed("hooke", 0.99 * by_hand), &RunOptions::new(dir.path().join("below")));
    assert!(below.is_ok(), "1 % inside the edge: {:#}", below.unwrap_err());
    let over = run(&bed("hooke", 1.01 * by_hand), &RunOptions::new(dir.path().join("over"))).unwrap_err();
    assert!(over.to_string().contains("stability bound"), "{over}");
}

/// A disc resting on the bottom wall is the wall's normal mode alone: the bound of
/// `stability` must be where the real integrator turns unstable.
#[test]
fn the_time_step_bound_is_where_the_integrator_turns_unstable() {
    let k = 1e6;
    for gamma_n in [0.0, 100.0] {
        let dt_max = mode_bound(k, gamma_n);
        // Largest displacement from rest over the last 500 of 3000 steps, over the
        // start's; beyond 4 the disc has left the contact and bounces.
        let growth = |dt: f64| {
            let container = Container { width: 10.0, amplitude: 0.0, g_s: OMEGA * OMEGA };
            // Rest overlap g/k = 4e-5 d; a 1e-5 d start keeps the contact closed (linear).
            let rest = 1.0 - container.g_s / k;
            let state = State { id: vec![1], x: vec![Vec2::new(5.0, rest - 1e-5)], v: vec![Vec2::zeros()] };
            let d = Dissipation::new(gamma_n, 0.0);
            let mut sim = Simulation::new(
                Setup {
                    law: Model::Hooke(Hooke { k }),
                    dissipation: d,
                    container,
                    frame: Frame::Lab,
                    dt,
                    friction: None,
                },
                &state,
            )
            .unwrap();
            let mut peak = 0.0f64;
            for i in 0..3000 {
                if sim.step().is_err() {
                    return f64::INFINITY;
                }
                if i >= 2500 {
                    peak = peak.max((sim.x[0].y - rest).abs());
                }
            }
            peak / 1e-5
        };
        let (below, above) = (growth(0.95 * dt_max), growth(1.05 * dt_max));
        println!(
            "gamma_n = {gamma_n}: displacement grows {below:.2e} times at 0.95 dt_max, {above:.2e} at 1.05 \
             dt_max"
        );
        assert!(below <= 1.01, "stable below the bound: {below}");
        assert!(above > 4.0, "unstable above the bound: {above}");
    }
}

#[test]
fn a_deeply_overlapping_data_file_is_refused_with_the_atoms_named() {
    let dir = tempfile::tempdir().unwrap();
    let state = State {
        id: vec![2, 1],
        x: vec![Vec2::new(5.0, 3.0), Vec2::new(5.3, 3.0)],
        v: vec![Vec2::zeros(); 2],
    };
    let data = dir.path().join("squashed.data");
    std::fs::write(&data, lammps_data::render(&state, (0.0, 10.0), (-2.0, 20.0), "squashed")).unwrap();
    let s = scene(&["width=10", "cycles=1", &format!("initial.lammps_data={}", data.display())]);
    let e = run(&s, &RunOptions::new(dir.path().join("r"))).unwrap_err().to_string();
    assert!(
        e.contains("squashed.data")
            && (e.contains("atoms 2 and 1") || e.contains("atoms 1 and 2"))
            && e.contains("start 0.3000 d apart")
            && e.contains("relax"),
        "{e}"
    );
    // The same pair 0.9 d apart is an ordinary start.
    let state = State { x: vec![Vec2::new(5.0, 3.0), Vec2::new(5.9, 3.0)], ..state };
    std::fs::write(&data, lammps_data::render(&state, (0.0, 10.0), (-2.0, 20.0), "fine")).unwrap();
    assert_stable(&s, &dir.path().join("fine"));
}

/// The paper's walls are half-spaces. LAMMPS's granular wall (and the native wall
/// before it was made one) flips its normal once a centre passes d/2 from the
/// wall, so its barrier is k (d/2)^(5/2) ~ 3.2e3 instead of Eq. (10)'s k d^(5/2):
/// on the Fig. 2 bed with the Hertz law, gamma = 5 and Gamma = 4, a landing column
/// then pushed a disc through the bottom within 25 cycles in each of these seeds.
#[test]
fn a_hertz_bed_at_gamma_4_keeps_every_disc_inside() {
    let dir = tempfile::tempdir().unwrap();
    let sets = ["n=1960", "width=200", "model=hertz", "k=1.82e4", "gamma_n=5", "gamma_s=5", "accel=4"];
    let all: Vec<(f64, f64)> = (1..=3)
        .map(|seed| {
            let s = scene(&[&sets[..], &["cycles=25", &format!("seed={seed}")]].concat());
            budgets(&s, &dir.path().join(format!("seed{seed}")))
        })
        .collect();
    assert_converges("hertz bed at Gamma = 4", &all);
}

/// An impact harder than a finite law's barrier can stop is not refused: the run
/// goes on under the guard (`stability::GUARD`) and, when two centres come
/// within half the law's range, stops as unstable naming both discs. With the
/// barrier high enough the same throw runs to its end, unguarded.
#[test]
fn an_impact_beyond_a_finite_barrier_runs_under_the_guard_and_stops_there() {
    let dir = tempfile::tempdir().unwrap();
    // Disc 1 at 30 d/cycle into disc 2 at rest: 0.25 m v^2 = 225 against the
    // Hertz barrier k d^(5/2) = k.
    let state = State {
        id: vec![1, 2],
        x: vec![Vec2::new(2.0, 5.0), Vec2::new(6.0, 5.0)],
        v: vec![Vec2::new(30.0, 0.0), Vec2::zeros()],
    };
    let data = dir.path().join("head-on.data");
    std::fs::write(&data, lammps_data::render(&state, (0.0, 10.0), (-2.0, 20.0), "head-on")).unwrap();
    let throw = |k: f64| {
        scene(&[
            "width=10",
            "cycles=1",
            "model=hertz",
            &format!("k={k}"),
            "gamma_n=0",
            "gamma_s=0",
            &format!("initial.lammps_data={}", data.display()),
        ])
    };
    let soft = throw(100.0);
    let b = bound_for(&soft.setup(), &state).unwrap();
    assert_eq!(b.pair_guard, Some(0.5), "{b:?}");
    let err = run(&soft, &RunOptions::new(&dir.path().join("soft"))).unwrap_err();
    let text = format!("{err:#}");
    assert!(text.contains("unstable") && text.contains("closer than the guard's 0.5 d"), "{text}");
    assert!(text.contains("particle 1") || text.contains("particle 2"), "{text}");
    let hard = throw(1e4);
    assert_eq!(bound_for(&hard.setup(), &state).unwrap().pair_guard, None);
    run(&hard, &RunOptions::new(&dir.path().join("hard"))).unwrap();
}
