//! Contact laws: the repulsive pair potential of a scene's `model`, combined with
//! the dissipation of Eqs. (3), (4), between two discs at centre distance `r` and
//! between a disc and a container wall at centre-to-wall distance `r` (the paper
//! applies "the same repulsive force" to the container). Every law is repulsive
//! only and acts for `r < range()`.
//!
//! Each law is one type implementing [`ContactLaw`]: its force, energy and
//! stiffness, and its keywords in the reference engines. The list at the bottom
//! of this file (`laws!`, keyword => type) makes everything else from those types: the scene's
//! `model` names, the [`Model`] enum, and the dispatch to the generic force loop.
//! Adding a law is one new type and one line in that list.
//!
//! Forces are returned as `f/r`, the factor that multiplies the separation
//! vector, so that the WCA law needs no square root in the hot loop.

mod engine;
mod hertz;
mod hooke;
mod wca;

pub use engine::{AtomStyle, EngineLaw, GRANULAR_PLANE, NEVER_BINDING_MU, engine_number};
pub use hertz::Hertz;
pub use hooke::Hooke;
pub use wca::{WCA_R0, Wca};

use super::dissipation::{Dissipation, LimitDamping};
use super::real::{Real, V2};
use super::{D, M};
use crate::Vec2;
use serde::{Deserialize, Serialize};

/// What every contact law provides: force, energy and stiffness as functions of
/// the centre distance, its range, and how the reference engines run it.
pub trait ContactLaw: Copy + Send + Sync + 'static {
    /// Whether LIGGGHTS runs this law exactly ([`ContactLaw::liggghts`]).
    const IN_LIGGGHTS: bool = false;
    /// Whether Yade runs this law exactly ([`ContactLaw::yade`]).
    const IN_YADE: bool = false;

    /// The law with the scene's stiffness `k` (a law without one ignores it).
    fn with_stiffness(k: f64) -> Self;
    /// Distance below which the law (and the dissipation) acts.
    fn range(&self) -> f64;
    /// Magnitude of the repulsive force divided by r, given r^2 < range^2.
    /// The force on i from j is `force_over_r(r2) * (x_i - x_j)`.
    fn force_over_r(&self, r2: f64) -> f64;
    /// Potential energy at distance r (zero at and beyond the range).
    fn energy(&self, r: f64) -> f64;
    /// Stiffness d^2V/dr^2 at distance r, for time-step limits.
    fn stiffness(&self, r: f64) -> f64;
    /// LAMMPS keywords for this law with the dissipation of Eqs. (3), (4).
    fn lammps(&self, d: &Dissipation) -> Result<EngineLaw, String>;
    /// LIGGGHTS keywords; called only when `IN_LIGGGHTS`.
    fn liggghts(&self, _d: &Dissipation) -> EngineLaw {
        unreachable!("{} has no LIGGGHTS form", std::any::type_name::<Self>())
    }
    /// Yade's materials and laws; called only when `IN_YADE`.
    fn yade(&self, _d: &Dissipation) -> EngineLaw {
        unreachable!("{} has no Yade form", std::any::type_name::<Self>())
    }

    /// Force magnitude at distance r (positive = repulsive).
    fn force(&self, r: f64) -> f64 {
        self.force_over_r(r * r) * r
    }

    /// A wall at centre-to-wall `distance` (< range) with inward normal `e`, for a
    /// particle moving at `rel` relative to it; for one particle or several in
    /// vector lanes, as [`ContactLaw::contact`].
    fn wall<T: Real>(&self, distance: T, e: V2<T>, rel: V2<T>, d: &Dissipation) -> WallContact<T>;

    /// The walls' force on a particle moving at `rel` relative to them, given
    /// each wall's centre-to-wall distance and inward normal: the sum of
    /// [`ContactLaw::wall`] over the walls in range, in their order (in lanes,
    /// each lane's own walls; a wall no lane is near is not computed).
    #[inline(always)]
    fn walls<T: Real>(&self, walls: [(T, Vec2); 3], rel: V2<T>, d: &Dissipation) -> WallContact<T> {
        let zero = V2::new(T::splat(0.0), T::splat(0.0));
        let mut sum = WallContact { total: zero, dissipation: zero };
        for (distance, e) in walls {
            let near = distance.lt(T::splat(self.range()));
            if T::any(near) {
                let w = self.wall(distance, V2::splat(e), rel, d);
                sum.total = V2::select(near, sum.total + w.total, sum.total);
                sum.dissipation = V2::select(near, sum.dissipation + w.dissipation, sum.dissipation);
            }
        }
        sum
    }

    /// Everything one contact exerts on i: separation `r` = x_i - x_j (|r|^2 = r2 <
    /// range^2), relative velocity `dv` = v_i - v_j; for one contact (`f64`) or
    /// several in vector lanes, with the same bits (see [`Real`]).
    fn contact<T: Real>(&self, r: V2<T>, r2: T, dv: V2<T>, d: &Dissipation) -> Contact<T>;
}

/// A law whose discs touch: its repulsion at an overlap, between two discs and
/// on a wall, which friction limits and adds its tangential spring to.
pub trait Granular: ContactLaw {
    /// The normal repulsion of two discs overlapping by `overlap`.
    fn pair_push(&self, overlap: f64) -> f64;
    /// The normal repulsion of a wall's plane overlapping a disc by `overlap`.
    fn wall_push(&self, overlap: f64) -> f64;
}

/// The force of a wall on a particle (or on several, side by side), and its
/// dissipative part (Eqs. 3, 4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallContact<T = f64> {
    pub total: V2<T>,
    pub dissipation: V2<T>,
}

/// The force of one contact on a particle (or of several, side by side), with
/// its dissipative parts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Contact<T = f64> {
    pub total: V2<T>,
    /// Eq. (3)
    pub normal: V2<T>,
    /// Eq. (4)
    pub shear: V2<T>,
}

/// The paper's wall: the law at the centre-to-wall distance along the wall's
/// inward normal `e` (an axis), and Eqs. (3), (4) with the velocity `rel`
/// relative to the wall, whose normal part is `vn = rel.e`.
#[inline(always)]
fn paper_wall<T: Real>(push: T, e: V2<T>, rel: V2<T>, d: &Dissipation) -> WallContact<T> {
    let vn = rel.dot(e);
    let dissipation = e * (vn * (-d.gamma_n * M)) - (rel - e * vn) * T::splat(d.gamma_s * M);
    WallContact { total: e * push + dissipation, dissipation }
}

/// A wall in the arithmetic of LAMMPS's and LIGGGHTS's granular walls: a plane
/// d/2 inside the container wall touching a disc of radius R = d/2, so
/// dy = distance - R, r = |dy|, delta = R - r = d - distance, n = dy / r, and
/// f = (F(delta) - gamma_n m v_n) n e - gamma_s m v_t.
///
/// The paper's wall is a half-space: once the centre passes the engines' plane
/// (distance <= d/2), their |dy| would turn the normal around and pull the disc
/// through, with a barrier of k (d/2)^(5/2) instead of Eq. (10)'s k d^(5/2). Here
/// the normal stays the wall's and the overlap d - distance keeps growing, so the
/// force is monotone in the overlap; before the plane the arithmetic is the engines'.
#[inline(always)]
fn granular_wall<T: Real>(
    push: impl Fn(T) -> T,
    distance: T,
    e: V2<T>,
    rel: V2<T>,
    d: &Dissipation,
) -> WallContact<T> {
    let (zero, one) = (T::splat(0.0), T::splat(1.0));
    let dy = distance - T::splat(0.5 * D);
    // Both sides of the plane are computed; each lane keeps its own.
    let before = zero.lt(dy);
    let r = T::select(before, (dy * dy).sqrt(), dy);
    let n = T::select(before, dy * (one / r), one);
    let v_n = rel.dot(e) * n;
    let (normal, damp, keep) = d.normal_force(push(T::splat(0.5 * D) - r), v_n * (-d.gamma_n * M));
    let shear = (rel - e * (v_n * n)) * T::splat(-d.gamma_s * M) * keep;
    WallContact { total: e * (normal * n) + shear, dissipation: e * (damp * n) + shear }
}

/// Eqs. (3), (4) for laws that need |r| anyway, in the arithmetic LAMMPS's pair
/// granular uses: n = r/|r|, v_n = dv.n, v_t = dv - v_n n, and
/// f = (F - gamma_n m v_n) n - gamma_s m v_t. The same formula, rounded the way the
/// reference engine rounds it, so that the two trajectories drift apart more slowly.
#[inline(always)]
fn projected_contact<T: Real>(
    push: impl Fn(T) -> T,
    r: V2<T>,
    r2: T,
    dv: V2<T>,
    d: &Dissipation,
) -> Contact<T> {
    let dist = r2.sqrt();
    let n = r * (T::splat(1.0) / dist);
    let vn = dv.dot(n);
    let (normal, damp, keep) = d.normal_force(push(T::splat(D) - dist), vn * (-d.gamma_n * M));
    let shear = (dv - n * vn) * T::splat(-d.gamma_s * M) * keep;
    Contact { total: n * normal + shear, normal: n * damp, shear }
}

/// Why `engine` cannot run `model`: it runs exactly the laws marked in `laws`.
fn runs_only(engine: &str, laws: &[(&str, bool)], model: ModelKind) -> String {
    let exact: Vec<&str> = laws.iter().filter(|l| l.1).map(|l| l.0).collect();
    format!("{engine} runs only the {} law exactly; this scene's model is {}", exact.join(", "), model.name())
}

/// Makes, from the one list of law types, the scene's `model` names
/// ([`ModelKind`]), the law with its parameters ([`Model`]), and `with_law!`,
/// which runs generic code with the concrete law so that the force loop is
/// compiled once per law and the enum is matched once per step, not per pair.
macro_rules! laws {
    ($d:tt $($name:literal => $law:ident),+ $(,)?) => {
        /// The contact law a scene selects with `model`.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
        pub enum ModelKind {
            $(#[serde(rename = $name)] $law,)+
        }

        impl ModelKind {
            /// Every law, in the list's order.
            pub const ALL: &[ModelKind] = &[$(ModelKind::$law),+];

            pub fn name(self) -> &'static str {
                match self {
                    $(ModelKind::$law => $name,)+
                }
            }
        }

        /// A contact law with its parameters, chosen once per run.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub enum Model {
            $($law($law),)+
        }

        impl Model {
            pub fn new(kind: ModelKind, k: f64) -> Model {
                match kind {
                    $(ModelKind::$law => Model::$law($law::with_stiffness(k)),)+
                }
            }
            pub fn kind(&self) -> ModelKind {
                match self {
                    $(Model::$law(_) => ModelKind::$law,)+
                }
            }
            pub fn range(&self) -> f64 {
                with_law!(self, l => l.range())
            }
            pub fn energy(&self, r: f64) -> f64 {
                with_law!(self, l => l.energy(r))
            }
            pub fn stiffness(&self, r: f64) -> f64 {
                with_law!(self, l => l.stiffness(r))
            }
            pub fn force(&self, r: f64) -> f64 {
                with_law!(self, l => l.force(r))
            }
            /// LAMMPS keywords for this law with the dissipation of Eqs. (3), (4).
            pub fn lammps(&self, d: &Dissipation) -> Result<EngineLaw, String> {
                with_law!(self, l => l.lammps(d))
            }
            /// LIGGGHTS keywords, where LIGGGHTS runs the law exactly.
            pub fn liggghts(&self, d: &Dissipation) -> Result<EngineLaw, String> {
                if d.limit_damping != LimitDamping::Off {
                    return Err("the LIGGGHTS deck has no limit_damping form (LIGGGHTS's limitForce \
                                was not checked against it)".into());
                }
                match self {
                    $(Model::$law(l) if $law::IN_LIGGGHTS => Ok(l.liggghts(d)),)+
                    other => Err(runs_only("LIGGGHTS", &[$(($name, $law::IN_LIGGGHTS)),+], other.kind())),
                }
            }
        }

        impl Model {
            /// Yade's materials and laws, where Yade runs the law exactly.
            pub fn yade(&self, d: &Dissipation) -> Result<EngineLaw, String> {
                match self {
                    $(Model::$law(l) if $law::IN_YADE && d.limit_damping == LimitDamping::Normal => {
                        Ok(l.yade(d))
                    })+
                    $(Model::$law(_) if $law::IN_YADE => Err(
                        "Yade's ViscElPhys cuts an attractive normal force at zero and keeps the shear, \
                         where the paper's Eq. (3) lets it attract: run it with limit_damping = \"normal\" \
                         (--set limit_damping=normal)".to_string()
                    ),)+
                    other => Err(runs_only("Yade", &[$(($name, $law::IN_YADE)),+], other.kind())),
                }
            }
        }

        /// Runs `$body` with `$law` bound to the concrete contact law of a `Model`.
        macro_rules! with_law {
            ($d model:expr, $d l:ident => $d body:expr) => {
                match $d model {
                    $($crate::physics::law::Model::$law($d l) => $d body,)+
                }
            };
        }
        pub(crate) use with_law;
    };
}

// The scene's `model` keyword of each law, and its type.
laws!($ "wca" => Wca, "hertz" => Hertz, "hooke" => Hooke);

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn laws() -> Vec<Model> {
        vec![Model::Wca(Wca), Model::Hertz(Hertz { k: 1.82e4 }), Model::Hooke(Hooke { k: 2e4 })]
    }

    #[test]
    fn every_law_is_named_and_made_from_its_kind() {
        for &kind in ModelKind::ALL {
            assert_eq!(Model::new(kind, 3.0).kind(), kind);
            let toml = format!("m = \"{}\"", kind.name());
            let back: std::collections::BTreeMap<String, ModelKind> = toml::from_str(&toml).unwrap();
            assert_eq!(back["m"], kind);
        }
    }

    #[test]
    fn force_is_minus_gradient_of_energy() {
        for law in laws() {
            let lo = if matches!(law, Model::Wca(_)) { 0.8 } else { 0.9 };
            for i in 0..40 {
                let r = lo + (law.range() - lo) * (i as f64 + 0.5) / 40.0;
                let h = 1e-6;
                let fd = -(law.energy(r + h) - law.energy(r - h)) / (2.0 * h);
                assert_relative_eq!(law.force(r), fd, max_relative = 1e-6, epsilon = 1e-7);
                let kd = -(law.force(r + h) - law.force(r - h)) / (2.0 * h);
                assert_relative_eq!(law.stiffness(r), kd, max_relative = 1e-5, epsilon = 1e-5);
            }
        }
    }

    #[test]
    fn energy_vanishes_at_and_beyond_the_range() {
        for law in laws() {
            assert_eq!(law.energy(law.range()), 0.0);
            assert_eq!(law.energy(law.range() + 0.1), 0.0);
        }
    }
}
