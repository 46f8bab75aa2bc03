//! The largest stable time step of a scene.
//!
//! The integrator (LAMMPS's velocity Verlet, forces from the half-step velocity
//! u) applied to one contact mode x'' = -omega^2 x - gamma x' is the map
//!   x' = x + dt u,  u' = u + dt (-omega^2 x' - gamma u),
//! with trace 2 - gamma dt - omega^2 dt^2 and determinant 1 - gamma dt. Its
//! eigenvalues stay inside the unit circle exactly when
//!   omega^2 dt^2 + 2 gamma dt < 4,  i.e.  dt < (2 / omega) (sqrt(1 + zeta^2) - zeta),
//! zeta = gamma / (2 omega), which is dt < 2 / gamma for an undamped-free mode
//! such as the shear dissipation (omega = 0).
//!
//! Four kinds of mode are bounded, and the smallest bound wins:
//! - Impact: a lone pair (omega^2 = 2 V''/m, gamma = 2 gamma_n) or a disc on a wall
//!   (V''/m, gamma_n), with V'' at the deepest approach of an impact, V(r) = m_eff v^2/2.
//!   The impact speed v is bounded by the fastest initial disc plus 2 A omega_drive
//!   (disc and container meeting head on at their peak speeds), plus, when the bed
//!   can leave the bottom (Gamma > 1), g_s times one cycle (a fall lasting a cycle).
//! - Chain: a column landing on the bottom compresses a vertical force chain, each
//!   contact to about the depth of a lone impact (a chain hitting a wall at v
//!   compresses its contacts by v sqrt(m / V''), as one disc does); the chain's row
//!   sums give omega^2 = max(4 V''_pair, 2 V''_pair + V''_wall)/m, gamma = 4 gamma_n.
//! - Packed: in a bed the contacts couple; the largest eigenvalue of the stiffness
//!   matrix is at most its largest row sum (Gershgorin), 2 z V''_pair + V''_wall for a
//!   disc with z = 6 neighbours (the most equal discs touch at small overlap) and a
//!   wall: omega^2 = (12 V''_pair + V''_wall)/m, gamma = 13 gamma_n, with V'' at the
//!   depth where the law carries the bed's load F = m (g_s + A omega_drive^2) n / W
//!   (the column above a bottom disc at the container's peak acceleration). A lone
//!   pair's bound would be sqrt(6) times larger, and Hertz beds driven near it explode.
//! - Shear: the shear dissipation (Eq. 4) has no stiffness: gamma = 13 gamma_s.
//! - Tangential (friction only): a contact point's slip s moves as
//!   s'' = -kt s (1/m_i + 1/m_j + R^2/I_i + R^2/I_j) - ..., so for a packed disc's
//!   row sum omega^2 = 13 (1 + m R^2/I) kt/m and gamma = 13 (1 + m R^2/I) gamma_s.
//!
//! The deepest contact of the initial state (a data file may start overlapped)
//! deepens the impact depth when it is deeper.
//!
//! Stability is not accuracy: the energy budget of a bed closes to about
//! 0.025 (omega dt)^2 of the dissipation (measured on hertz beds from k = 1e5 to 1e6),
//! so a run warns beyond `ACCURATE_OMEGA_DT`, where that passes 1 %.

use crate::physics::M;
use crate::physics::container::{Frame, OMEGA};
use crate::physics::dissipation::Dissipation;
use crate::physics::friction::Friction;
use crate::physics::law::Model;
use crate::physics::setup::Setup;
use crate::physics::state::State;
use crate::sim::neighbour::NeighbourList;

/// Most neighbours a disc is assumed to touch at once.
pub const NEIGHBOURS: f64 = 6.0;

/// omega dt beyond which the energy budget is expected to close worse than 1 %.
pub const ACCURATE_OMEGA_DT: f64 = 0.6;

/// Which dissipation and stiffness set the bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Mode {
    PairImpact,
    WallImpact,
    Chain,
    Packed,
    Shear,
    Tangential,
}

impl Mode {
    pub fn describe(self) -> &'static str {
        match self {
            Mode::PairImpact => "impact of two discs (stiffness and gamma_n)",
            Mode::WallImpact => "impact of a disc on a wall (stiffness and gamma_n)",
            Mode::Chain => "force chain of a column landing on the bottom (stiffness and gamma_n)",
            Mode::Packed => "loaded contacts of a packed disc (stiffness and gamma_n)",
            Mode::Shear => "shear dissipation of a packed disc (gamma_s)",
            Mode::Tangential => "tangential springs of a packed, turning disc (kt, gamma_s and the inertia)",
        }
    }
}

/// The bound and what it was computed from.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepBound {
    pub dt_max: f64,
    pub mode: Mode,
    /// Frequency of the limiting mode (0 for shear): omega dt measures accuracy.
    pub omega: f64,
    /// Impact speed assumed, in d per cycle.
    pub impact_speed: f64,
    /// Load on a bottom disc assumed.
    pub load: f64,
    /// Deepest centre distance an impact reaches (pair).
    pub closest_pair: f64,
    /// ... and centre-to-wall distance.
    pub closest_wall: f64,
    /// Centre distance at which a contact carries the load.
    pub loaded: f64,
    /// V'' at the deepest approach (pair, wall) and under the load.
    pub stiffness_pair: f64,
    pub stiffness_wall: f64,
    pub stiffness_loaded: f64,
    /// The initial state's deepest contact, when it is deeper than impact and load.
    pub initial: Option<Deepest>,
    /// Where the law cannot stop a pair impact: the closest centre distance a
    /// run allows ([`GUARD`] of the law's range) before it stops as unstable.
    pub pair_guard: Option<f64>,
}

/// The fraction of the law's range closer than which two discs' centres stop a
/// run whose law cannot stop the impacts assumed: half a disc inside another,
/// far outside any contact law's small-overlap validity.
pub const GUARD: f64 = 0.5;
/// The deepest wall approach bounded when the law cannot stop a wall impact:
/// the run stops at the wall itself, and the law is stiffest just before it.
const WALL_REACHED: f64 = 1e-9;

/// The deepest contact of a state.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Deepest {
    pub distance: f64,
    /// Particle ids; `b` is None for a wall contact.
    pub a: u64,
    pub b: Option<u64>,
}

/// The deepest pair and wall contacts of a lab-frame state at t = 0.
pub fn deepest_contacts(setup: &Setup, state: &State) -> Result<(Option<Deepest>, Option<Deepest>), String> {
    let range = setup.law.range();
    let mut nl = NeighbourList::new(range, 0.0).within(setup.container.width);
    nl.build(&state.x).map_err(|e| {
        let p = state.x[e.index];
        format!("atom {} at ({:.6e}, {:.6e}): {e}", state.id[e.index], p.x, p.y)
    })?;
    let mut pair: Option<Deepest> = None;
    for i in 0..state.x.len() {
        for &j in nl.of(i) {
            let r = (state.x[i] - state.x[j as usize]).norm();
            if r < range && pair.is_none_or(|p| r < p.distance) {
                pair = Some(Deepest { distance: r, a: state.id[i], b: Some(state.id[j as usize]) });
            }
        }
    }
    let walls = setup.container.walls_at(Frame::Lab, 0.0);
    let mut wall: Option<Deepest> = None;
    for (i, p) in state.x.iter().enumerate() {
        let r = walls.closest(*p).1;
        if r < range && wall.is_none_or(|w| r < w.distance) {
            wall = Some(Deepest { distance: r, a: state.id[i], b: None });
        }
    }
    Ok((pair, wall))
}

/// The largest dt of the map above for one mode.
pub fn mode_bound(omega2: f64, gamma: f64) -> f64 {
    if omega2 <= 0.0 {
        return if gamma > 0.0 { 2.0 / gamma } else { f64::INFINITY };
    }
    let omega = omega2.sqrt();
    let zeta = gamma / (2.0 * omega);
    // sqrt(1 + zeta^2) - zeta, written without the cancellation at large zeta.
    2.0 / omega / ((1.0 + zeta * zeta).sqrt() + zeta)
}

/// Where the law's energy reaches `energy` (or its force reaches `force`), by
/// bisection: V and F fall monotonically with r inside the range.
fn depth(law: &Model, energy: f64, force: f64) -> Result<f64, String> {
    let range = law.range();
    let (mut lo, mut hi) = (0.0, range);
    if law.energy(1e-9 * range) < energy || law.force(1e-9 * range) < force {
        return Err(format!(
            "the {} law cannot stop an impact of energy {energy:.4e} or hold a load of {force:.4e}: discs \
             would pass through each other",
            law.kind().name()
        ));
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if law.energy(mid) > energy && law.force(mid) > force { lo = mid } else { hi = mid }
    }
    Ok(lo)
}

/// The bound for a law, dissipation, impact speed and load.
pub fn bound(law: &Model, d: &Dissipation, impact_speed: f64, load: f64) -> Result<StepBound, String> {
    bound_from(law, d, None, impact_speed, load, (None, None))
}

fn bound_from(
    law: &Model,
    d: &Dissipation,
    friction: Option<Friction>,
    impact_speed: f64,
    load: f64,
    initial: (Option<Deepest>, Option<Deepest>),
) -> Result<StepBound, String> {
    // Impacts: a disc on a disc (reduced mass m/2) and a disc on a wall (m). An
    // impact the law cannot stop (a finite law's barrier is lower than the impact
    // assumed, which is a bound, not a forecast) is bounded at the deepest
    // approach the run's guard allows: the run goes on, and stops as unstable if
    // one comes that deep.
    let (m_pair, m_wall) = (0.5 * M, M);
    let energy = |m: f64| 0.5 * m * impact_speed * impact_speed;
    let (mut closest_pair, pair_guard) = match depth(law, energy(m_pair), 0.0) {
        Ok(r) => (r, None),
        Err(_) => (GUARD * law.range(), Some(GUARD * law.range())),
    };
    // A disc reaching a wall always stops a run (`Fault::ThroughWall`).
    let mut closest_wall = depth(law, energy(m_wall), 0.0).unwrap_or(WALL_REACHED * law.range());
    let loaded = depth(law, 0.0, load)?;
    let mut deeper = None;
    if let Some(p) = initial.0.filter(|p| p.distance < closest_pair) {
        closest_pair = p.distance;
        deeper = Some(p);
    }
    if let Some(w) = initial.1.filter(|w| w.distance < closest_wall) {
        closest_wall = w.distance;
        if deeper.is_none_or(|p| w.distance < p.distance) {
            deeper = Some(w);
        }
    }
    let (k_pair, k_wall, k_loaded) =
        (law.stiffness(closest_pair), law.stiffness(closest_wall), law.stiffness(loaded));
    let rows = 2.0 * NEIGHBOURS + 1.0;
    let (gamma_n, gamma_s) = (d.gamma_n, d.gamma_s);
    let modes = [
        (Mode::PairImpact, k_pair / m_pair, gamma_n * M / m_pair),
        (Mode::WallImpact, k_wall / m_wall, gamma_n * M / m_wall),
        (Mode::Chain, (4.0 * k_pair).max(2.0 * k_pair + k_wall) / M, 4.0 * gamma_n),
        (Mode::Packed, rows * k_loaded / M, rows * gamma_n),
        (Mode::Shear, 0.0, rows * gamma_s),
    ];
    let tangential = friction.map(|f| {
        let turning = 1.0 + 1.0 / f.inertia.factor();
        (Mode::Tangential, rows * turning * f.kt / M, rows * turning * gamma_s)
    });
    let (mode, omega2, dt_max) = modes
        .into_iter()
        .chain(tangential)
        .map(|(m, w2, g)| (m, w2, mode_bound(w2, g)))
        .fold((Mode::Shear, 0.0, f64::INFINITY), |best, m| if m.2 < best.2 { m } else { best });
    Ok(StepBound {
        dt_max,
        mode,
        omega: omega2.sqrt(),
        impact_speed,
        load,
        closest_pair,
        closest_wall,
        loaded,
        stiffness_pair: k_pair,
        stiffness_wall: k_wall,
        stiffness_loaded: k_loaded,
        initial: deeper,
        pair_guard,
    })
}

/// The bound for a setup starting from `state` (lab frame, t = 0).
pub fn bound_for(setup: &Setup, state: &State) -> Result<StepBound, String> {
    let c = &setup.container;
    let a = c.amplitude;
    let fastest = state.v.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let falls = c.g_s > 0.0 && c.accel() > 1.0;
    let impact_speed = fastest + 2.0 * a * OMEGA + if falls { c.g_s } else { 0.0 };
    let load = M * (c.g_s + a * OMEGA * OMEGA) * state.x.len() as f64 / c.width;
    bound_from(
        &setup.law,
        &setup.dissipation,
        setup.friction,
        impact_speed,
        load,
        deepest_contacts(setup, state)?,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::law::ModelKind;

    fn diss(gamma_n: f64, gamma_s: f64) -> Dissipation {
        Dissipation::new(gamma_n, gamma_s)
    }

    /// The map of the module's doc, iterated: is |x| at the end far above its
    /// size at the start?
    fn grows(omega2: f64, gamma: f64, dt: f64) -> bool {
        let (mut x, mut u) = (1.0f64, 1.0f64);
        let mut peaks = [0.0f64; 2];
        for i in 0..20_000 {
            x += dt * u;
            u += dt * (-omega2 * x - gamma * u);
            let at = usize::from(i >= 18_000);
            if !(2000..18_000).contains(&i) {
                peaks[at] = peaks[at].max(x.abs());
            }
        }
        !x.is_finite() || peaks[1] > 100.0 * peaks[0]
    }

    #[test]
    fn the_bound_is_where_the_map_turns_unstable() {
        for (omega2, gamma) in [(1e6, 0.0), (1e6, 500.0), (4e4, 40.0), (0.0, 50.0), (1e8, 1e3)] {
            let b = mode_bound(omega2, gamma);
            assert!(!grows(omega2, gamma, 0.99 * b), "omega^2 {omega2}, gamma {gamma}: stable below {b}");
            assert!(grows(omega2, gamma, 1.01 * b), "omega^2 {omega2}, gamma {gamma}: unstable above {b}");
        }
    }

    #[test]
    fn stiffer_faster_and_more_damped_scenes_need_smaller_steps() {
        let wca = Model::new(ModelKind::Wca, 1.0);
        let slow = bound(&wca, &diss(2.0, 2.0), 10.0, 0.0).unwrap();
        let fast = bound(&wca, &diss(2.0, 2.0), 100.0, 0.0).unwrap();
        assert!(fast.dt_max < slow.dt_max && fast.closest_pair < slow.closest_pair);
        let light = bound(&wca, &diss(2.0, 2.0), 1.0, 10.0).unwrap();
        let heavy = bound(&wca, &diss(2.0, 2.0), 1.0, 1e4).unwrap();
        assert!(heavy.dt_max < light.dt_max && heavy.mode == Mode::Packed && heavy.loaded < light.loaded);
        assert!(
            bound(&wca, &diss(2.0, 2.0), 10.0, 0.0).unwrap().dt_max
                > bound(&wca, &diss(200.0, 2.0), 10.0, 0.0).unwrap().dt_max
        );
        let soft = bound(&Model::new(ModelKind::Hooke, 1e4), &diss(0.0, 0.0), 10.0, 0.0).unwrap();
        let stiff = bound(&Model::new(ModelKind::Hooke, 1e6), &diss(0.0, 0.0), 10.0, 0.0).unwrap();
        assert!((soft.dt_max / stiff.dt_max - 10.0).abs() < 1e-9, "hooke: dt_max ~ 1/sqrt(k)");
        assert_eq!(soft.mode, Mode::Packed, "a linear spring is as stiff under any load");
        assert_eq!(bound(&wca, &diss(2.0, 5000.0), 10.0, 0.0).unwrap().mode, Mode::Shear);
    }

    #[test]
    fn an_impact_too_hard_for_a_finite_law_is_guarded_and_a_load_too_heavy_refused() {
        let hertz = Model::new(ModelKind::Hertz, 10.0);
        // Barrier V(0) = k = 10; a pair at v = 1e3 brings 2.5e5.
        let b = bound(&hertz, &diss(1.0, 1.0), 1e3, 0.0).unwrap();
        assert_eq!((b.pair_guard, b.closest_pair), (Some(GUARD), GUARD));
        assert_eq!(b.closest_wall, WALL_REACHED);
        // The bound is that of the deepest approach allowed: stiffer than a soft impact's.
        let soft = bound(&hertz, &diss(1.0, 1.0), 1.0, 0.0).unwrap();
        assert_eq!(soft.pair_guard, None);
        assert!(b.dt_max <= soft.dt_max && b.stiffness_pair > soft.stiffness_pair);
        // A load the law cannot hold is still refused: no guard makes that a bed.
        let e = bound(&hertz, &diss(1.0, 1.0), 1.0, 1e3).unwrap_err();
        assert!(e.contains("pass through"), "{e}");
        // WCA stops every impact.
        assert_eq!(
            bound(&Model::new(ModelKind::Wca, 0.0), &diss(1.0, 1.0), 1e3, 0.0).unwrap().pair_guard,
            None
        );
    }

    #[test]
    fn a_stiff_tangential_spring_or_a_light_inertia_bounds_the_step() {
        use crate::physics::friction::Inertia;
        let law = Model::new(ModelKind::Hooke, 1e4);
        let d = diss(2.0, 2.0);
        let with = |kt, inertia| Some(Friction { mu: 0.5, kt, inertia });
        let plain = bound_from(&law, &d, None, 10.0, 0.0, (None, None)).unwrap();
        // The default kt (k/3 for a disc) oscillates as the normal spring does; its
        // dashpot acts on the contact point, three times as mobile as the centre.
        let default = bound_from(&law, &d, with(1e4 / 3.0, Inertia::Disc), 10.0, 0.0, (None, None)).unwrap();
        assert!((default.omega - plain.omega).abs() < 1e-9 * plain.omega, "{default:?} against {plain:?}");
        assert!(default.dt_max < plain.dt_max && default.mode == Mode::Tangential);
        let stiff = bound_from(&law, &d, with(1e6, Inertia::Disc), 10.0, 0.0, (None, None)).unwrap();
        assert_eq!(stiff.mode, Mode::Tangential);
        assert!(stiff.dt_max < 0.2 * plain.dt_max, "{stiff:?}");
        // A sphere turns more easily than a disc (1 + m R^2 / I = 7/2 against 3).
        let sphere = bound_from(&law, &d, with(1e6, Inertia::Sphere), 10.0, 0.0, (None, None)).unwrap();
        assert!(sphere.dt_max < stiff.dt_max);
    }
}
