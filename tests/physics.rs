//! Physics tests of the native simulator: two-body collisions against an
//! independent high-accuracy integration of the same ODE, energy conservation,
//! energy-budget closure, neighbour search during real dynamics, frames, threads.

use std::f64::consts::TAU;
use vibrobed::Vec2;
use vibrobed::physics::container::{Container, Frame};
use vibrobed::physics::dissipation::Dissipation;
use vibrobed::physics::law::{ContactLaw, Hertz, Hooke, Model, Wca};
use vibrobed::physics::setup::Setup;
use vibrobed::physics::state::State;
use vibrobed::scene::initial::Lattice;
use vibrobed::sim::integrator::Simulation;
use vibrobed::sim::ledger::budget_error;

fn laws() -> [Model; 3] {
    [Model::Wca(Wca), Model::Hertz(Hertz { k: 1.82e4 }), Model::Hooke(Hooke { k: 1.82e4 })]
}

/// What a two-disc collision produces: relative velocity after separation and
/// the time the discs spent within range.
#[derive(Debug, Clone, Copy)]
struct Outcome {
    v_out: Vec2,
    contact_time: f64,
}

/// Relative motion r = x1 - x2 of two unit-mass discs, Eqs. (1)-(4):
/// r'' = 2 (F(|r|) rhat - gamma_n (r'.rhat) rhat - gamma_s (r'.that) that) inside the range.
fn accel(law: &Model, d: &Dissipation, r: Vec2, v: Vec2) -> Vec2 {
    let dist = r.norm();
    if dist >= law.range() {
        return Vec2::zeros();
    }
    let n = r / dist;
    let t = Vec2::new(-n.y, n.x);
    2.0 * (law.force(dist) * n - d.gamma_n * v.dot(&n) * n - d.gamma_s * v.dot(&t) * t)
}

/// Reference: classical RK4 with a step 400 times finer than the simulation's,
/// contact entry and exit located by linear interpolation.
fn reference(law: &Model, d: &Dissipation, r0: Vec2, v0: Vec2, dt: f64) -> Outcome {
    let h = dt / 400.0;
    let (mut r, mut v) = (r0, v0);
    let range = law.range();
    let (mut t, mut t_in, mut t_out) = (0.0, None, None);
    while t_out.is_none() {
        let (k1r, k1v) = (v, accel(law, d, r, v));
        let (k2r, k2v) = (v + 0.5 * h * k1v, accel(law, d, r + 0.5 * h * k1r, v + 0.5 * h * k1v));
        let (k3r, k3v) = (v + 0.5 * h * k2v, accel(law, d, r + 0.5 * h * k2r, v + 0.5 * h * k2v));
        let (k4r, k4v) = (v + h * k3v, accel(law, d, r + h * k3r, v + h * k3v));
        let r_new = r + h / 6.0 * (k1r + 2.0 * k2r + 2.0 * k3r + k4r);
        let v_new = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        let (a, b) = (r.norm() - range, r_new.norm() - range);
        if a >= 0.0 && b < 0.0 {
            t_in = Some(t + h * a / (a - b));
        }
        if a < 0.0 && b >= 0.0 {
            t_out = Some(t + h * a / (a - b));
        }
        r = r_new;
        v = v_new;
        t += h;
        assert!(t < 10.0, "reference collision never ended");
    }
    Outcome { v_out: v, contact_time: t_out.unwrap() - t_in.unwrap() }
}

/// The same collision run by the simulator, far from every wall, without gravity.
fn simulated(law: &Model, d: &Dissipation, r0: Vec2, v0: Vec2, dt: f64) -> Outcome {
    let c = Vec2::new(50.0, 50.0);
    let state = State { id: vec![1, 2], x: vec![c + 0.5 * r0, c - 0.5 * r0], v: vec![0.5 * v0, -0.5 * v0] };
    let container = Container { width: 100.0, amplitude: 0.0, g_s: 0.0 };
    let mut sim = Simulation::new(
        Setup { law: *law, dissipation: *d, container, frame: Frame::Lab, dt, friction: None },
        &state,
    )
    .unwrap();
    let range = law.range();
    let (mut t_in, mut t_out) = (None, None);
    let mut prev = r0.norm() - range;
    while t_out.is_none() {
        sim.step().unwrap();
        let now = (sim.x[0] - sim.x[1]).norm() - range;
        let t = sim.time();
        if prev >= 0.0 && now < 0.0 {
            t_in = Some(t - dt + dt * prev / (prev - now));
        }
        if prev < 0.0 && now >= 0.0 {
            t_out = Some(t - dt + dt * prev / (prev - now));
        }
        prev = now;
        assert!(t < 10.0);
    }
    Outcome { v_out: sim.v[0] - sim.v[1], contact_time: t_out.unwrap() - t_in.unwrap() }
}

/// Errors of the simulated collision at dt, dt/2, dt/4 against the reference.
fn collision_errors(law: &Model, d: &Dissipation, r0: Vec2, v0: Vec2) -> Vec<(f64, f64)> {
    let dt = 1.0 / 2500.0;
    let reference = reference(law, d, r0, v0, dt / 4.0);
    [1.0, 2.0, 4.0]
        .iter()
        .map(|k| {
            let s = simulated(law, d, r0, v0, dt / k);
            (
                (s.v_out - reference.v_out).norm() / v0.norm(),
                (s.contact_time - reference.contact_time).abs() / reference.contact_time,
            )
        })
        .collect()
}

/// The first-order envelope of the collision's error at step dt: the
/// dissipation switches on and off abruptly at the range, so where each of the
/// two crossings falls within a step changes the velocity by up to
/// (gamma_n + gamma_s) dt of it: 2 (gamma_n + gamma_s) dt in all.
fn envelope(d: &Dissipation, dt: f64) -> f64 {
    2.0 * (d.gamma_n + d.gamma_s) * dt
}

fn assert_converges(label: &str, d: &Dissipation, errors: &[(f64, f64)]) {
    println!("{label}: {errors:?}");
    for (k, (dv, dtc)) in errors.iter().enumerate() {
        let bound = envelope(d, 1.0 / 2500.0 / (1 << k) as f64);
        assert!(
            *dv < bound && *dtc < bound,
            "{label}: error beyond {bound:.1e} at dt/{}: {errors:?}",
            1 << k
        );
    }
    // And it falls with dt: the crossings' jitter need not shrink step by step,
    // but over a factor 4 in dt a first-order error must.
    let (first, last) = (errors[0], errors[errors.len() - 1]);
    assert!(last.0 < first.0 && last.1 < first.1, "{label}: the error does not fall with dt: {errors:?}");
}

/// The comparison must be able to fail: at dt/4 a 10 % error in gamma_n (or
/// gamma_s, where there is shear) lands beyond the envelope.
fn assert_sensitive(law: &Model, d: &Dissipation, r0: Vec2, v0: Vec2) {
    let dt = 1.0 / 10000.0;
    let exact = reference(law, d, r0, v0, dt);
    let mut wrongs = vec![Dissipation { gamma_n: 1.1 * d.gamma_n, ..*d }];
    if r0.y != 0.0 {
        wrongs.push(Dissipation { gamma_s: 1.1 * d.gamma_s, ..*d });
    }
    for wrong in wrongs {
        let s = simulated(law, &wrong, r0, v0, dt);
        let dv = (s.v_out - exact.v_out).norm() / v0.norm();
        assert!(dv > envelope(d, dt), "{law:?}: a 10% wrong dissipation {wrong:?} gives only {dv:.2e}");
    }
}

#[test]
fn head_on_collisions_match_a_high_accuracy_integration() {
    let d = Dissipation::new(2.0, 2.0);
    for law in laws() {
        let r0 = Vec2::new(law.range() + 0.05, 0.0);
        let v0 = Vec2::new(-4.0, 0.0);
        let e = collision_errors(&law, &d, r0, v0);
        assert_converges(&format!("head-on {law:?}"), &d, &e);
        assert_sensitive(&law, &d, r0, v0);
        // Restitution is below one and the outgoing velocity is along the line of centres.
        let s = simulated(&law, &d, r0, v0, 1.0 / 2500.0);
        assert!(s.v_out.x > 0.0 && s.v_out.x < 4.0 && s.v_out.y.abs() < 1e-12, "{s:?}");
    }
}

#[test]
fn oblique_collisions_match_a_high_accuracy_integration() {
    let d = Dissipation::new(2.0, 6.0);
    for law in laws() {
        let r0 = Vec2::new(law.range() + 0.05, 0.45);
        let v0 = Vec2::new(-6.0, 0.0);
        let e = collision_errors(&law, &d, r0, v0);
        assert_converges(&format!("oblique {law:?}"), &d, &e);
        assert_sensitive(&law, &d, r0, v0);
        // Shear dissipation (Eq. 4) makes the collision lose tangential momentum:
        // turning gamma_s off changes the outcome.
        let free = simulated(&law, &Dissipation { gamma_s: 0.0, ..d }, r0, v0, 1.0 / 2500.0);
        let damped = simulated(&law, &d, r0, v0, 1.0 / 2500.0);
        assert!((free.v_out - damped.v_out).norm() > 1e-3, "{law:?}");
    }
}

/// A bed from the lattice, in a small container.
fn bed(
    law: Model,
    d: Dissipation,
    amplitude: f64,
    n: usize,
    width: f64,
    dt: f64,
    frame: Frame,
) -> Simulation {
    let kind = match law {
        Model::Wca(_) => vibrobed::physics::law::ModelKind::Wca,
        Model::Hertz(_) => vibrobed::physics::law::ModelKind::Hertz,
        Model::Hooke(_) => vibrobed::physics::law::ModelKind::Hooke,
    };
    let state = Lattice::new(kind, width).unwrap().generate(n, 3);
    let container = Container { width, amplitude, g_s: TAU * TAU };
    Simulation::new(Setup { law, dissipation: d, container, frame, dt, friction: None }, &state).unwrap()
}

#[test]
fn energy_is_conserved_to_second_order_without_dissipation_or_drive() {
    let still = Dissipation::new(0.0, 0.0);
    for law in laws() {
        let drift = |spc: u64| {
            let mut sim = bed(law, still, 0.0, 120, 12.0, 1.0 / spc as f64, Frame::Lab);
            let e0 = sim.energies();
            let mut worst = 0.0f64;
            let mut kinetic = 0.0f64;
            while sim.time() < 0.999_999 {
                sim.step().unwrap();
                let e = sim.energies();
                worst = worst.max((e.total() - e0.total()).abs());
                kinetic = kinetic.max(e.kinetic);
            }
            // Ledger: nothing dissipates and a still container does no work.
            assert_eq!(sim.ledger.dissipated(), 0.0);
            assert_eq!(sim.ledger.work_container, 0.0);
            worst / kinetic
        };
        let (a, b) = (drift(2500), drift(5000));
        println!(
            "{law:?}: max |E - E0| / max KE = {a:.3e} (dt = 1/2500), {b:.3e} (1/5000), ratio {:.2}",
            a / b
        );
        assert!(a < 1e-3, "{law:?}: energy error {a}");
        assert!(a / b > 3.0, "{law:?}: not second order: {a} then {b}");
    }
}

#[test]
fn energy_budget_closes_to_second_order_with_dissipation_and_drive() {
    let d = Dissipation::new(2.0, 2.0);
    for frame in [Frame::Lab, Frame::Container] {
        for law in laws() {
            let closure = |spc: u64| {
                let mut sim = bed(law, d, 1.2, 200, 25.0, 1.0 / spc as f64, frame);
                for _ in 0..spc {
                    sim.step().unwrap();
                }
                let (e0, l0) = (sim.energies(), sim.ledger);
                for _ in 0..2 * spc {
                    sim.step().unwrap();
                }
                let booked = sim.ledger.since(&l0);
                assert!(
                    booked.dissipated_pair_normal > 0.0
                        && booked.dissipated_pair_shear > 0.0
                        && booked.dissipated_wall > 0.0
                );
                assert!(booked.work_container > 0.0, "the drive feeds the bed");
                budget_error(&e0, &sim.energies(), &booked).1
            };
            let (a, b) = (closure(2500), closure(5000));
            println!("{frame:?} {law:?}: budget error {a:.3e} (dt = 1/2500), {b:.3e} (1/5000)");
            assert!(a < 2e-3, "{frame:?} {law:?}: budget error {a}");
            assert!(a / b > 2.5, "{frame:?} {law:?}: budget error is not O(dt^2): {a} then {b}");
        }
    }
}

#[test]
fn the_neighbour_list_never_misses_a_contact_in_a_driven_bed() {
    // A violent, dense bed: every step, the list must hold every pair within range
    // (checked by brute force), through many rebuilds.
    let d = Dissipation::new(2.0, 2.0);
    for law in laws() {
        let mut sim = bed(law, d, 2.0, 150, 12.0, 1.0 / 2500.0, Frame::Lab);
        for step in 0..1500 {
            sim.step().unwrap();
            if let Some((i, j)) = sim.neighbours().missing_pair(&sim.x) {
                panic!(
                    "{law:?}: step {step}: pair ({i}, {j}) at {} is not listed",
                    (sim.x[i] - sim.x[j]).norm()
                );
            }
        }
        assert!(sim.neighbours().builds() > 10, "the test must exercise rebuilds");
    }
}

#[test]
fn lab_and_container_frames_integrate_the_same_motion() {
    // The two frames are different discretisations of the same motion. Without
    // dissipation they differ by O(dt^2). With it, by O(dt): in the lab frame the
    // wall dissipation sees v_{n+1/2} - v_b(t_{n+1}), in the container frame in effect
    // v_{n+1/2} - v_b(t_{n+1/2}), the same half-step lag the dissipation has anyway.
    for (d, order) in [(Dissipation::new(0.0, 0.0), 2.0), (Dissipation::new(2.0, 2.0), 1.0)] {
        for law in laws() {
            let gap = |spc: u64| {
                let mut lab = bed(law, d, 1.2, 60, 10.0, 1.0 / spc as f64, Frame::Lab);
                let mut cf = bed(law, d, 1.2, 60, 10.0, 1.0 / spc as f64, Frame::Container);
                for _ in 0..spc / 10 {
                    lab.step().unwrap();
                    cf.step().unwrap();
                }
                let (a, b) = (lab.lab_state(), cf.lab_state());
                a.x.iter().zip(&b.x).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max)
            };
            let (a, b, c) = (gap(2500), gap(5000), gap(10000));
            let observed = (a / c).log2() / 2.0;
            println!(
                "{law:?} {d:?}: frames differ by {a:.3e}, {b:.3e}, {c:.3e} at dt = 1/2500, 1/5000, 1/10000: \
                 order {observed:.2}"
            );
            assert!(a < 1e-5 && c > 0.0, "{law:?}: frames differ by {a}");
            assert!((observed - order).abs() < 0.35, "{law:?} {d:?}: order {observed}, expected {order}");
        }
    }
}

/// A run puts its discs in space order before its first step, so a bed given
/// row by row (as the lattice lays it) is not walked in that order until the
/// first rebuild; the discs keep their ids, positions and velocities.
#[test]
fn a_run_starts_with_its_discs_in_space_order() {
    let (width, n) = (120.0, 1200);
    let lattice = Lattice::new(vibrobed::physics::law::ModelKind::Wca, width).unwrap().generate(n, 3);
    let container = Container { width, amplitude: 1.2, g_s: TAU * TAU };
    let setup = Setup {
        law: Model::Wca(Wca),
        dissipation: Dissipation::new(2.0, 2.0),
        container,
        frame: Frame::Lab,
        dt: 4e-4,
        friction: None,
    };
    let sim = Simulation::new(setup, &lattice).unwrap();
    // Row by row, a disc's neighbour in the row above is a row of discs away;
    // column by column, a few columns' worth of discs.
    let per_row = lattice.x.iter().filter(|p| p.y < lattice.x[0].y + 0.5).count();
    assert!(per_row > 50, "{per_row} discs a row");
    assert!(sim.neighbours().reach() < per_row / 2, "the list reaches {} discs on", sim.neighbours().reach());
    assert_eq!(sim.lab_state(), lattice);
}

#[test]
fn results_are_bit_identical_for_one_and_two_threads() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            // A bed of many layers, so two threads really split it, with contacts across the
            // split, and halves of more than one stretch of the force pass (2048 discs).
            let mut sim =
                bed(Model::Wca(Wca), Dissipation::new(2.0, 2.0), 1.2, 5000, 120.0, 1.0 / 2500.0, Frame::Lab);
            for _ in 0..2500 {
                sim.step().unwrap();
            }
            (sim.lab_state(), sim.ledger, sim.energies())
        })
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.0, two.0);
    assert_eq!(one.1, two.1);
    assert_eq!(one.2, two.2);
}

/// Runs of several steps fuse each step's kick and drift into the previous force
/// pass; that must change nothing, bit for bit, for any thread count and law.
#[test]
fn fused_steps_give_the_bits_of_single_steps() {
    for (model, frame) in [(Model::Wca(Wca), Frame::Lab), (Model::Hooke(Hooke { k: 2e4 }), Frame::Container)]
    {
        let run = |threads: usize, block: u64| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut sim = bed(model, Dissipation::new(2.0, 2.0), 1.2, 1100, 60.0, 1.0 / 2500.0, frame);
                for _ in 0..(2500 / block) {
                    sim.advance(block).unwrap();
                }
                if threads == 2 && block == 25 {
                    // The team times both of its sizes, so this run mixes blocks
                    // done by one thread and by two.
                    assert!(
                        sim.pace.steps_shared > 0 && sim.pace.steps_shared < sim.pace.steps,
                        "{:?}",
                        sim.pace
                    );
                }
                (sim.lab_state(), sim.ledger, sim.energies(), sim.neighbours().builds())
            })
        };
        let single = run(1, 1);
        for (threads, block) in [(1, 25), (2, 25), (2, 2500)] {
            assert_eq!(run(threads, block), single, "{model:?}: {threads} threads, blocks of {block}");
        }
    }
}

#[test]
fn a_particle_that_reaches_a_wall_stops_the_run_with_where_and_why() {
    // A hooke disc thrown at the bottom far too fast for its stiffness goes through it.
    let state = State { id: vec![7], x: vec![Vec2::new(5.0, 3.0)], v: vec![Vec2::new(0.0, -4000.0)] };
    let container = Container { width: 10.0, amplitude: 0.0, g_s: 1.0 };
    let mut sim = Simulation::new(
        Setup {
            law: Model::Hooke(Hooke { k: 100.0 }),
            dissipation: Dissipation::new(0.0, 0.0),
            container,
            frame: Frame::Lab,
            dt: 1e-4,
            friction: None,
        },
        &state,
    )
    .unwrap();
    let err = (0..1000).find_map(|_| sim.step().err()).expect("the disc must reach the bottom");
    let msg = err.to_string();
    assert_eq!(err.id, 7);
    assert!(msg.contains("particle 7") && msg.contains("bottom") && msg.contains("step"), "{msg}");
}

#[test]
fn wca_wall_force_is_the_pair_law_at_the_wall_distance() {
    // One disc resting on the bottom: at equilibrium the wall's WCA force balances gravity,
    // phi'(r) = g_s, so the rest height solves Wca.force(r) = g_s.
    let state = State { id: vec![1], x: vec![Vec2::new(5.0, 1.0)], v: vec![Vec2::zeros()] };
    let container = Container { width: 10.0, amplitude: 0.0, g_s: TAU * TAU };
    let mut sim = Simulation::new(
        Setup {
            law: Model::Wca(Wca),
            dissipation: Dissipation::new(20.0, 20.0),
            container,
            frame: Frame::Lab,
            dt: 1.0 / 2500.0,
            friction: None,
        },
        &state,
    )
    .unwrap();
    for _ in 0..5000 {
        sim.step().unwrap();
    }
    let r = sim.x[0].y;
    assert!((Wca.force(r) - TAU * TAU).abs() < 1e-6 * TAU * TAU, "rest height {r}");
    assert!(r < 1.0 && r > 0.85, "F(d) = 6 < g_s, so the disc rests at r < d: {r}");
}

/// What a run is refused for is measured before it starts (`scene::budget`):
/// the simulation's arrays, after it has run and its lists have grown, stay
/// within the bytes the budget counts for them.
#[test]
fn a_simulation_holds_no_more_memory_than_its_budget_counts() {
    for (model, n) in [("wca", 100), ("hooke", 300), ("wca", 1470), ("hertz", 12000)] {
        let width = (n as f64 / 9.8).max(10.0);
        let sets = [format!("model={model}"), format!("n={n}"), format!("width={width}")];
        let scene = vibrobed::scene::Scene::load(None, &sets).unwrap();
        let counted = vibrobed::scene::budget::Budget::simulation_bytes(&scene);
        let state = Lattice::new(scene.model, width).unwrap().generate(n, 3);
        let mut sim = Simulation::new(scene.setup(), &state).unwrap();
        sim.advance(500).unwrap();
        let held = sim.memory_bytes() as f64;
        assert!(
            held <= counted,
            "{model}, {n} discs: the simulation holds {held} bytes, its budget {counted}"
        );
    }
}

/// The cross-check's heap count is the detector's evidence: a bed with f/2
/// heaps has a count, a still bed has none (the "no heaps" outcome), rather
/// than a sinusoid fitted to anything.
#[test]
fn the_heap_count_is_absent_without_a_wave_pattern() {
    use vibrobed::engine::deck::DeckSettings;
    let observed = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let sc = vibrobed::scene::Scene::load(None, &sets).unwrap();
        let lab = vibrobed::scene::initial::initial_state(&sc).unwrap();
        let settings = DeckSettings {
            steps: sc.steps,
            skin: vibrobed::sim::integrator::SKIN,
            dump_every: 125,
            thermo_every: 25,
            sort_atoms: true,
        };
        let run = vibrobed::xcheck::native_run(&sc, &lab, &settings).unwrap();
        vibrobed::xcheck::ensembles::observe(&sc, &run, true).unwrap().heaps
    };
    let waves = observed(&["cycles=30", "output.transient_cycles=10"]);
    let min = vibrobed::observe::surface::MIN_HEAPS;
    assert!(waves.is_some_and(|h| h >= min), "the Fig. 1 bed: {waves:?}");
    let still = observed(&["cycles=30", "output.transient_cycles=10", "accel=0.5"]);
    assert_eq!(still, None, "a bed below lift-off has no heaps");
}
