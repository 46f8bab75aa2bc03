//! Normal impacts against their closed forms (after Chung & Ooi, Granular Matter
//! 13, 643 (2011), for 2D discs): two equal discs head on, and a disc on the
//! still bottom, no gravity, for the linear spring-dashpot and for Hertz.
//!
//! With F = k delta - gamma_n m v_n (the paper's Eq. 3 with the particle's mass m,
//! limit_damping off), the overlap of a pair obeys m_eff delta'' = -k delta -
//! gamma_n m delta', m_eff = m/2 for two discs and m for a disc on a wall: a
//! damped oscillator with w0^2 = k / m_eff and beta = gamma_n m / (2 m_eff). It
//! leaves contact at t_c = pi / w_d, w_d = sqrt(w0^2 - beta^2), with restitution
//! e = exp(-beta t_c); its largest overlap is v0 / w0 exp(-beta t_m) at
//! t_m = atan(w_d / beta) / w_d. Hertz without damping, F = (5/2) k delta^(3/2)
//! (Eq. 10): delta_max = (m_eff v0^2 / (2 k))^(2/5), t_c = 2 I delta_max / v0 with
//! I = int_0^1 dx / sqrt(1 - x^(5/2)) = sqrt(pi) Gamma(7/5) / Gamma(9/10), e = 1.
//!
//! Each quantity is measured at dt = 1/2500, 1/5000 and 1/10000, and its
//! tolerance comes from the scheme's orders: its error is c_p h^p + c_(p+1) h^(p+1)
//! + ..., with p = 2 without damping (velocity Verlet) and p = 1 with it (the
//! dissipation sees half-step velocities). The finest run's error is estimated
//! from the runs alone, twice: by Richardson's table over the three, which
//! removes both terms and leaves the exact value where the error is those two
//! terms; and as a third of the change over the factor 4 in dt, an upper bound
//! wherever the error shrinks monotonically and at least linearly. The check
//! allows twice the larger, for the next order's share, plus a roundoff floor.
//! Both, because each premise fails somewhere: with damping the first- and
//! second-order errors of the largest overlap cancel near dt = 1/2500 (4.921895e-3
//! at both 1/2500 and 1/5000, against 4.922562e-3), so the change says nothing
//! there while Richardson's table finds 4.9225622e-3; the undamped linear law's
//! kink at contact leaves a restitution that does not shrink smoothly at the
//! 10^-8 level, where the change does. A law whose error does not shrink as the
//! scheme says (a wrong mass, a dropped term) fails the check, as the last test
//! shows; so did this file's first value of the Hertz integral I below, wrong in
//! its sixth digit.
//!
//! Where in a step a contact starts and ends changes the error too (the damped
//! force jumps by gamma_n m v_n at both ends): from one start, the largest overlap
//! came out 4.92455e-3, 4.92452e-3 and 4.92132e-3 at the three dt. So each
//! quantity is the mean over [`PHASES`] starts spread evenly over a step, which
//! leaves an error that is a smooth power series in dt.
//!
//! With friction (the linear law, gamma_n = gamma_s = 0, mu = 0.5, kt at its
//! default k/3 for a disc, no gravity), a disc meets the bottom at normal speed 1
//! with tangential speed v_t and spin w0, so its contact point slips at u = v_t +
//! R w0. Its slip s obeys m_t s'' = -kt s with m_t = m / (1 + m R^2 / I) = m/3,
//! the same frequency as the normal m delta'' = -k delta: while it sticks, F_t /
//! F_n = |u| / (3 v_n) for the whole contact, so it sticks throughout when that is
//! at most mu (incidence tan(theta) <= 3 mu without spin), and leaves with u
//! reversed: v_t gains -2 m_t u / m and w gains -2 m_t u R / I. Where |u| exceeds
//! 3 mu (1 + e) v_n = 3 the contact slides throughout (gross sliding) and the
//! tangential impulse is mu times the normal one, 2 m v_n. Without friction only
//! the normal velocity turns. Between the two limits the slip is partial and no
//! closed form holds. Each is checked as the normal impacts are, at first order
//! (the spring starts within a step), on the disc's v_t, v_n and w after contact.

use vibrobed::Vec2;
use vibrobed::physics::state::State;
use vibrobed::scene::Scene;
use vibrobed::sim::integrator::Simulation;

/// Approach speed and the bed's contact stiffness (k = 2e4: ~40 steps a contact at dt = 1/2500).
const V0: f64 = 1.0;
const K: f64 = 2e4;
/// Relative roundoff allowed beside the scheme's error: 10^4 ulps of the quantity.
const FLOOR: f64 = 1e4 * f64::EPSILON;
/// Starts per step each quantity is averaged over (see the header).
const PHASES: usize = 32;
/// I = sqrt(pi) Gamma(7/5) / Gamma(9/10) (Gamma(7/5) = 0.8872638175, Gamma(9/10) = 1.0686287021).
const HERTZ_I: f64 = 1.471_637_592;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Target {
    /// Two equal discs head on.
    Pair,
    /// One disc on the still bottom.
    Bottom,
}

/// What one impact measured: contact time, largest overlap, restitution.
#[derive(Clone, Copy, Debug)]
struct Impact {
    contact_time: f64,
    overlap: f64,
    restitution: f64,
}

fn scene(model: &str, gamma_n: f64, steps_per_cycle: u64) -> Scene {
    scene_with(model, gamma_n, steps_per_cycle, &[])
}

fn scene_with(model: &str, gamma_n: f64, steps_per_cycle: u64, extra: &[String]) -> Scene {
    let mut sets: Vec<String> = [
        format!("model={model}"),
        format!("k={K}"),
        format!("gamma_n={gamma_n}"),
        "gamma_s=0".into(),
        "g_s=0".into(),
        "amplitude=0".into(),
        "frame=lab".into(),
        "width=40".into(),
        format!("steps_per_cycle={steps_per_cycle}"),
    ]
    .into();
    sets.extend(extra.iter().cloned());
    Scene::load(None, &sets).unwrap()
}

/// The gap along the line of impact (r - d for the pair, distance - d for the bottom)
/// and the approach speed along it.
fn gap(sim: &Simulation, target: Target) -> (f64, f64) {
    match target {
        Target::Pair => {
            let (r, dv) = (sim.x[1] - sim.x[0], sim.v[1] - sim.v[0]);
            (r.norm() - 1.0, -dv.dot(&r) / r.norm())
        }
        Target::Bottom => (sim.x[0].y - sim.walls().bottom - 1.0, -sim.v[0].y),
    }
}

/// One impact at `steps_per_cycle`, from a gap of a tenth of d and `phase` of a
/// step, so that contact starts that far into a step: contact from the gap's zero
/// crossing on the way in to the one on the way out (each interpolated linearly
/// between steps), the largest overlap (the peak of the parabola through the
/// deepest step and its neighbours), and the separation speed over the approach
/// speed once apart.
fn impact_from(model: &str, gamma_n: f64, target: Target, steps_per_cycle: u64, phase: f64) -> Impact {
    let s = scene(model, gamma_n, steps_per_cycle);
    let gap0 = 0.1 + phase * s.dt();
    let lab = match target {
        Target::Pair => State {
            id: vec![1, 2],
            x: vec![Vec2::new(20.0 - 0.5 * (1.0 + gap0), 5.0), Vec2::new(20.0 + 0.5 * (1.0 + gap0), 5.0)],
            v: vec![Vec2::new(0.5 * V0, 0.0), Vec2::new(-0.5 * V0, 0.0)],
        },
        Target::Bottom => {
            State { id: vec![1], x: vec![Vec2::new(20.0, 1.0 + gap0)], v: vec![Vec2::new(0.0, -V0)] }
        }
    };
    // One thread: a team's barrier would cost more than two discs' forces.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let mut sim = pool.install(|| Simulation::new(s.setup(), &lab)).unwrap();
    let dt = s.dt();
    let (mut entered, mut left, mut deepest) = (None, None, 0.0f64);
    let mut before = gap(&sim, target).0;
    let mut t_before = sim.time();
    // The overlaps of the last three steps, for the peak between them.
    let mut last = [f64::NEG_INFINITY; 3];
    for _ in 0..(1.0 / dt) as u64 {
        pool.install(|| sim.step()).unwrap();
        let (g, _) = gap(&sim, target);
        let t = sim.time();
        let crossing = || t_before + (t - t_before) * before / (before - g);
        if entered.is_none() && g < 0.0 {
            entered = Some(crossing());
        }
        if entered.is_some() && g >= 0.0 {
            left = Some(crossing());
            break;
        }
        last = [last[1], last[2], -g];
        let [a, b, c] = last;
        if b >= a && b >= c && a.is_finite() {
            // The parabola through the three steps: its peak, not the highest
            // step, whose shortfall would depend on where the steps fall.
            deepest = deepest.max(b + (a - c).powi(2) / (8.0 * (2.0 * b - a - c)));
        }
        (before, t_before) = (g, t);
    }
    let (entered, left) = (entered.expect("no contact"), left.expect("the contact never ended"));
    Impact { contact_time: left - entered, overlap: deepest, restitution: -gap(&sim, target).1 / V0 }
}

/// The mean of each quantity over [`PHASES`] starts spread evenly over a step.
fn impact(model: &str, gamma_n: f64, target: Target, steps_per_cycle: u64) -> Impact {
    let runs: Vec<Impact> = (0..PHASES)
        .map(|k| impact_from(model, gamma_n, target, steps_per_cycle, (k as f64 + 0.5) / PHASES as f64))
        .collect();
    let mean = |f: fn(&Impact) -> f64| runs.iter().map(f).sum::<f64>() / PHASES as f64;
    Impact {
        contact_time: mean(|i| i.contact_time),
        overlap: mean(|i| i.overlap),
        restitution: mean(|i| i.restitution),
    }
}

/// The closed form of each quantity for the linear law.
fn linear_closed_form(gamma_n: f64, m_eff: f64) -> Impact {
    let w0 = (K / m_eff).sqrt();
    let beta = gamma_n / (2.0 * m_eff);
    let wd = (w0 * w0 - beta * beta).sqrt();
    let contact_time = std::f64::consts::PI / wd;
    let t_max = if beta > 0.0 { (wd / beta).atan() / wd } else { 0.5 * contact_time };
    Impact {
        contact_time,
        overlap: V0 / wd * (-beta * t_max).exp() * (wd * t_max).sin(),
        restitution: (-beta * contact_time).exp(),
    }
}

/// The closed form of each quantity for undamped Hertz.
fn hertz_closed_form(m_eff: f64) -> Impact {
    let overlap = (m_eff * V0 * V0 / (2.0 * K)).powf(0.4);
    Impact { contact_time: 2.0 * HERTZ_I * overlap / V0, overlap, restitution: 1.0 }
}

/// Whether the finest of `q` (at h, h/2, h/4) is as close to `exact` as its
/// errors of orders `order` and `order + 1` allow (see the header); Err says by
/// how much it is not.
fn converges(name: &str, q: [f64; 3], exact: f64, order: i32) -> Result<(), String> {
    // Richardson's table: each column removes one more order.
    let step = |coarse: f64, fine: f64, p: i32| (2f64.powi(p) * fine - coarse) / (2f64.powi(p) - 1.0);
    let first = [step(q[0], q[1], order), step(q[1], q[2], order)];
    let extrapolated = step(first[0], first[1], order + 1);
    let estimate = (q[2] - extrapolated).abs().max((q[0] - q[2]).abs() / 3.0);
    let allowed = 2.0 * estimate + FLOOR * exact.abs();
    let error = (q[2] - exact).abs();
    if error.is_finite() && error <= allowed {
        Ok(())
    } else {
        Err(format!(
            "{name}: {:.9e} at dt/4 ({:.9e}, {:.9e} at dt, dt/2; extrapolated {extrapolated:.9e}) against \
             {exact:.9e}: error {error:.2e}, allowed {allowed:.2e} (orders {order}, {})",
            q[2],
            q[0],
            q[1],
            order + 1
        ))
    }
}

/// Every quantity of one impact at dt = 1/2500, 1/5000, 1/10000 against `exact`.
fn check(model: &str, gamma_n: f64, target: Target, exact: Impact, order: i32) -> Result<(), String> {
    let runs = [2500, 5000, 10000].map(|spc| impact(model, gamma_n, target, spc));
    let what = format!("{model}, gamma_n = {gamma_n}, {target:?}");
    let of = |f: fn(&Impact) -> f64| runs.map(|r| f(&r));
    let results = [
        converges(&format!("{what}: contact time"), of(|i| i.contact_time), exact.contact_time, order),
        converges(&format!("{what}: largest overlap"), of(|i| i.overlap), exact.overlap, order),
        converges(&format!("{what}: restitution"), of(|i| i.restitution), exact.restitution, order),
    ];
    let failures: Vec<String> = results.into_iter().filter_map(Result::err).collect();
    if failures.is_empty() { Ok(()) } else { Err(failures.join("\n")) }
}

fn m_eff(target: Target) -> f64 {
    match target {
        Target::Pair => 0.5,
        Target::Bottom => 1.0,
    }
}

#[test]
fn linear_impacts_meet_the_damped_oscillator() {
    for target in [Target::Pair, Target::Bottom] {
        for (gamma_n, order) in [(0.0, 2), (2.0, 1), (20.0, 1)] {
            check("hooke", gamma_n, target, linear_closed_form(gamma_n, m_eff(target)), order).unwrap();
        }
    }
}

#[test]
fn hertz_impacts_meet_the_undamped_closed_form() {
    for target in [Target::Pair, Target::Bottom] {
        check("hertz", 0.0, target, hertz_closed_form(m_eff(target)), 2).unwrap();
    }
}

#[test]
fn damping_takes_energy_as_restitution_says() {
    // The check's own premise: with damping, restitution is below 1 by what the
    // closed form says and not by a rounding (gamma_n = 20 on a pair: e = 0.73).
    let e = linear_closed_form(20.0, 0.5).restitution;
    assert!((0.6..0.8).contains(&e), "{e}");
    let measured = impact("hooke", 20.0, Target::Pair, 5000).restitution;
    assert!((measured - e).abs() < 0.01, "{measured} against {e}");
}

#[test]
fn the_check_fails_a_closed_form_with_the_wrong_mass() {
    // The pair's effective mass taken as m, not m/2: a 41 % longer contact, which
    // no refinement of dt closes.
    let wrong = linear_closed_form(2.0, 1.0);
    let err = check("hooke", 2.0, Target::Pair, wrong, 1).unwrap_err();
    assert!(err.contains("contact time") && err.contains("largest overlap"), "{err}");
    assert!(check("hertz", 0.0, Target::Pair, hertz_closed_form(1.0), 2).is_err());
    // And the damping dropped from the closed form of a damped impact.
    let err = check("hooke", 20.0, Target::Pair, linear_closed_form(0.0, 0.5), 1).unwrap_err();
    assert!(err.contains("restitution"), "{err}");
}

/// Coulomb's coefficient of the oblique impacts.
const MU: f64 = 0.5;
/// A disc's radius and moment of inertia (I = m R^2 / 2) and its contact point's
/// tangential mass m_t = m / (1 + m R^2 / I).
const R: f64 = 0.5;
const INERTIA: f64 = 0.5 * R * R;
const M_T: f64 = 1.0 / 3.0;

/// What a disc leaves the bottom with: tangential and normal velocity, spin.
#[derive(Clone, Copy, Debug)]
struct Rebound {
    v_t: f64,
    v_n: f64,
    spin: f64,
}

/// One landing at normal speed 1, tangential speed `v_t` and spin `w0`, contact
/// starting `phase` of a step in, with friction `mu`: the velocities once apart.
fn rebound_from(mu: f64, v_t: f64, w0: f64, steps_per_cycle: u64, phase: f64) -> Rebound {
    let s = scene_with("hooke", 0.0, steps_per_cycle, &[format!("friction={mu}")]);
    let gap0 = 0.1 + phase * s.dt();
    let lab = State { id: vec![1], x: vec![Vec2::new(20.0, 1.0 + gap0)], v: vec![Vec2::new(v_t, -V0)] };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let mut sim = pool.install(|| Simulation::new(s.setup(), &lab)).unwrap();
    // The spin is set before the first step; the setup's force, at a gap, is zero.
    let mut state = sim.spin().unwrap();
    state.omega[0] = w0;
    sim = Simulation::resume(s.setup(), sim.state(), Some(state)).unwrap();
    let mut entered = false;
    for _ in 0..(1.0 / s.dt()) as u64 {
        pool.install(|| sim.step()).unwrap();
        let g = gap(&sim, Target::Bottom).0;
        entered |= g < 0.0;
        if entered && g >= 0.0 {
            return Rebound { v_t: sim.v[0].x, v_n: sim.v[0].y, spin: sim.spin().unwrap().omega[0] };
        }
    }
    panic!("the contact never ended");
}

/// The mean rebound over [`PHASES`] starts spread over a step.
fn rebound(mu: f64, v_t: f64, w0: f64, steps_per_cycle: u64) -> Rebound {
    let runs: Vec<Rebound> = (0..PHASES)
        .map(|k| rebound_from(mu, v_t, w0, steps_per_cycle, (k as f64 + 0.5) / PHASES as f64))
        .collect();
    let mean = |f: fn(&Rebound) -> f64| runs.iter().map(f).sum::<f64>() / PHASES as f64;
    Rebound { v_t: mean(|r| r.v_t), v_n: mean(|r| r.v_n), spin: mean(|r| r.spin) }
}

/// The limits of the header: frictionless, sticking throughout, sliding throughout.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Limit {
    Frictionless,
    Sticking,
    Sliding,
}

fn rebound_closed_form(limit: Limit, v_t: f64, w0: f64) -> Rebound {
    let u = v_t + R * w0;
    let impulse = match limit {
        Limit::Frictionless => 0.0,
        Limit::Sticking => -2.0 * M_T * u,
        Limit::Sliding => -MU * 2.0 * V0 * u.signum(),
    };
    Rebound { v_t: v_t + impulse, v_n: V0, spin: w0 + impulse * R / INERTIA }
}

/// Every velocity of one landing at dt = 1/2500, 1/5000, 1/10000 against its limit.
fn check_rebound(limit: Limit, v_t: f64, w0: f64) -> Result<(), String> {
    let mu = if limit == Limit::Frictionless { 0.0 } else { MU };
    let runs = [2500, 5000, 10000].map(|spc| rebound(mu, v_t, w0, spc));
    let exact = rebound_closed_form(limit, v_t, w0);
    let what = format!("{limit:?}, v_t = {v_t}, w0 = {w0}");
    let of = |f: fn(&Rebound) -> f64| runs.map(|r| f(&r));
    let results = [
        converges(&format!("{what}: v_t"), of(|r| r.v_t), exact.v_t, 1),
        converges(&format!("{what}: v_n"), of(|r| r.v_n), exact.v_n, 1),
        converges(&format!("{what}: spin"), of(|r| r.spin), exact.spin, 1),
    ];
    let failures: Vec<String> = results.into_iter().filter_map(Result::err).collect();
    if failures.is_empty() { Ok(()) } else { Err(failures.join("\n")) }
}

#[test]
fn oblique_impacts_meet_their_frictionless_sticking_and_sliding_limits() {
    // Incidence 45 deg without friction; 26.6 and 45 deg sticking (tan <= 3 mu =
    // 1.5); 78.7 and 84.3 deg sliding (tan > 3 mu (1 + e) = 3).
    check_rebound(Limit::Frictionless, 1.0, 0.0).unwrap();
    for v_t in [0.5, 1.0] {
        check_rebound(Limit::Sticking, v_t, 0.0).unwrap();
    }
    for v_t in [5.0, 10.0] {
        check_rebound(Limit::Sliding, v_t, 0.0).unwrap();
    }
}

#[test]
fn a_spinning_disc_landing_sticks_or_slides_as_its_contact_point_says() {
    // Slip u = R w0: 1 (sticks, 1/3 <= mu) and 10 (slides, > 3).
    check_rebound(Limit::Sticking, 0.0, 2.0).unwrap();
    check_rebound(Limit::Sliding, 0.0, 20.0).unwrap();
    // The other way round, the mirror image; and a torque of the wrong sign fails.
    check_rebound(Limit::Sliding, 0.0, -20.0).unwrap();
    let wrong = Rebound { spin: 20.0 + 4.0, ..rebound_closed_form(Limit::Sliding, 0.0, 20.0) };
    let runs = [2500, 5000, 10000].map(|spc| rebound(MU, 0.0, 20.0, spc).spin);
    assert!(converges("spin with the torque's sign turned", runs, wrong.spin, 1).is_err());
}

#[test]
fn the_rebound_check_fails_the_wrong_limit() {
    // A sticking landing read as sliding, and a sliding one as sticking.
    assert!(check_rebound(Limit::Sliding, 1.0, 0.0).is_err());
    assert!(check_rebound(Limit::Sticking, 5.0, 0.0).is_err());
}
