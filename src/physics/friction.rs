//! Friction: a tangential spring with history, capped by Coulomb's limit
//! (Cundall and Strack 1979), and the disc rotation it drives. Nothing in the
//! paper needs it; only scenes that set `friction` use it.
//!
//! The rule is LAMMPS's `tangential linear_history` (its `calculate_forces`),
//! step by step, so that a deck reproduces it:
//! 1. before the increment, a stored spring `s` with a part along the current
//!    normal n (|s.n| kt > 1e-10 mu |F_n|) is projected into the contact plane
//!    and rescaled to its old length (the contact plane turned);
//! 2. s += dt v_t, with v_t the contact point's relative tangential velocity
//!    (the centres' tangential velocity minus (R_i w_i + R_j w_j) z x n);
//! 3. F_t = -kt s - eta_t v_t (eta_t = gamma_s m, Eq. 4's dashpot);
//! 4. where |F_t| > mu |F_n| (F_n the normal force with its damping), F_t is
//!    scaled to mu |F_n| and the spring set to what gives that force with the
//!    same damping: s = -(F_t - (-eta_t v_t)) / kt, the sliding spring
//!    truncated, not rescaled; a spring that is still zero gives F_t = 0 there.
//!
//! A force computed before the first step (the engines' setup) does not move
//! the springs. The torque on a disc is -R (n x F_t) with R its radius less half
//! the overlap for a pair (LAMMPS's contact point), its radius on a wall.

use crate::Vec2;
use serde::{Deserialize, Serialize};

/// How heavy a disc is to turn: I = factor m R^2.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Inertia {
    /// A flat disc: I = m R^2 / 2.
    #[default]
    Disc,
    /// A sphere confined to the plane: I = 2/5 m R^2 (what engines without a
    /// disc model can run).
    Sphere,
}

impl Inertia {
    pub fn factor(self) -> f64 {
        match self {
            Inertia::Disc => 0.5,
            Inertia::Sphere => 0.4,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Inertia::Disc => "disc",
            Inertia::Sphere => "sphere",
        }
    }
    /// The default tangential stiffness as a share of the normal one: kt / k =
    /// m_t / m, with m_t = m / (1 + m R^2 / I) the contact point's tangential
    /// mass, so the tangential spring oscillates with the normal one's period
    /// and the step that resolves one resolves the other (1/3 for a disc, 2/7
    /// for a sphere, LAMMPS's classic default).
    pub fn kt_share(self) -> f64 {
        1.0 / (1.0 + 1.0 / self.factor())
    }
}

/// Where the stored spring counts as in the contact plane already (LAMMPS's EPSILON).
const IN_PLANE: f64 = 1e-10;

/// A scene's friction: Coulomb's coefficient between discs and with the
/// container, the tangential spring's stiffness, and the discs' inertia.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Friction {
    pub mu: f64,
    pub kt: f64,
    pub inertia: Inertia,
}

/// What one contact's tangential law gives: its force on i and its spring after the step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tangential {
    pub force: Vec2,
    pub spring: Vec2,
}

/// |v| as LAMMPS's len3 rounds it.
#[inline(always)]
fn length(v: Vec2) -> f64 {
    (v.x * v.x + v.y * v.y).sqrt()
}

impl Friction {
    /// The tangential force of one contact (steps 1-4 above) with unit normal
    /// `n` (towards i), stored spring `spring`, contact-point velocity `v_t`,
    /// normal force `f_n` and dashpot `eta_t`; `dt` is the step's, or None
    /// for a force before the first step.
    #[inline(always)]
    pub fn tangential(
        &self,
        spring: Vec2,
        n: Vec2,
        v_t: Vec2,
        f_n: f64,
        eta_t: f64,
        dt: Option<f64>,
    ) -> Tangential {
        let limit = f_n.abs() * self.mu;
        let mut s = spring;
        if let Some(dt) = dt {
            let along = s.dot(&n);
            if along.abs() * self.kt > IN_PLANE * limit {
                let before = length(s);
                s -= n * along;
                let after = length(s);
                s *= if after > 0.0 { before / after } else { 0.0 };
            }
            s += v_t * dt;
        }
        let damping = v_t * -eta_t;
        let mut force = s * -self.kt + damping;
        let magnitude = length(force);
        if magnitude > limit {
            if length(s) != 0.0 {
                force *= limit / magnitude;
                s = (force - damping) * (-1.0 / self.kt);
            } else {
                force = Vec2::zeros();
            }
        }
        Tangential { force, spring: s }
    }

    /// The velocity of the contact point on i relative to j's (or the wall's)
    /// in the contact plane: the centres' relative velocity `dv` less its part
    /// along `n`, less (R_i w_i + R_j w_j) z x n, as LAMMPS rounds it.
    #[inline(always)]
    pub fn contact_velocity(dv: Vec2, n: Vec2, spin: f64) -> Vec2 {
        let v_n = dv.dot(&n);
        let v_t = dv - n * v_n;
        Vec2::new(v_t.x + spin * n.y, v_t.y - spin * n.x)
    }

    /// The torque on a disc from tangential force `f_t` at lever `arm` along -n.
    #[inline(always)]
    pub fn torque(n: Vec2, f_t: Vec2, arm: f64) -> f64 {
        -(n.x * f_t.y - n.y * f_t.x) * arm
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const F: Friction = Friction { mu: 0.5, kt: 100.0, inertia: Inertia::Disc };

    #[test]
    fn a_sticking_spring_grows_by_the_slip_and_pushes_back() {
        let n = Vec2::new(0.0, 1.0);
        let t = F.tangential(Vec2::new(0.01, 0.0), n, Vec2::new(2.0, 0.0), 10.0, 1.0, Some(1e-3));
        assert_relative_eq!(t.spring.x, 0.012, max_relative = 1e-14);
        // -kt s - eta v = -1.2 - 2.0, within mu F_n = 5.
        assert_relative_eq!(t.force.x, -3.2, max_relative = 1e-14);
        assert_eq!((t.force.y, t.spring.y), (0.0, 0.0));
    }

    #[test]
    fn a_sliding_spring_is_truncated_to_the_coulomb_limit() {
        let n = Vec2::new(0.0, 1.0);
        let t = F.tangential(Vec2::new(0.1, 0.0), n, Vec2::new(1.0, 0.0), -4.0, 1.0, Some(1e-3));
        // |F_n| = 4: the force is mu |F_n| = 2 against the slip ...
        assert_relative_eq!(t.force.x, -2.0, max_relative = 1e-14);
        // ... and the spring what gives it with the same damping: (2 - 1) / kt.
        assert_relative_eq!(t.spring.x, 0.01, max_relative = 1e-12);
        // A zero spring beyond the limit (the setup force) gives no force.
        let t = F.tangential(Vec2::zeros(), n, Vec2::new(100.0, 0.0), 1.0, 1.0, None);
        assert_eq!(t.force, Vec2::zeros());
    }

    #[test]
    fn a_turned_contact_plane_turns_the_spring_and_keeps_its_length() {
        let n = Vec2::new(0.6, 0.8);
        let t = F.tangential(Vec2::new(0.0, 0.05), n, Vec2::zeros(), 100.0, 0.0, Some(1e-3));
        assert_relative_eq!(t.spring.dot(&n), 0.0, epsilon = 1e-17);
        assert_relative_eq!(length(t.spring), 0.05, max_relative = 1e-14);
    }

    #[test]
    fn the_contact_point_moves_with_the_spin() {
        // A disc of radius 1/2 spinning at w = 2 on a floor below it (n = +y): its
        // lowest point, at -R n, moves at w z x (-R n) = +R w x.
        let v = Friction::contact_velocity(Vec2::zeros(), Vec2::new(0.0, 1.0), 0.5 * 2.0);
        assert_eq!(v, Vec2::new(1.0, 0.0));
        assert_eq!(Friction::torque(Vec2::new(0.0, 1.0), Vec2::new(-1.0, 0.0), 0.5), -0.5);
    }

    #[test]
    fn the_default_kt_shares_are_the_oscillation_matches() {
        assert_relative_eq!(Inertia::Disc.kt_share(), 1.0 / 3.0, max_relative = 1e-15);
        assert_relative_eq!(Inertia::Sphere.kt_share(), 2.0 / 7.0, max_relative = 1e-15);
    }
}
