//! Contact laws: the repulsive pair potential and the two dissipation forces of
//! Aoki & Akiyama (1996), in reduced units (eps = d = m = 1).
//!
//! A law acts between two discs at centre distance `r`, and between a disc and a
//! container wall at centre-to-wall distance `r` (the paper applies "the same
//! repulsive force" to the container). Every law is repulsive only, acts for
//! `r < range()`, and is combined with the same dissipation, [`Dissipation`].
//!
//! Forces are returned as `f/r`, the factor that multiplies the separation
//! vector, so that the WCA law needs no square root in the hot loop.

use crate::Vec2;
use serde::{Deserialize, Serialize};

/// Particle diameter d, the unit of length.
pub const D: f64 = 1.0;
/// Particle mass m, the unit of mass. It multiplies gamma in Eqs. (3), (4).
pub const M: f64 = 1.0;
/// Energy scale eps of Eq. (2), the unit of energy.
pub const EPS: f64 = 1.0;

/// What every contact law provides: force, energy and stiffness as functions
/// of the centre distance, plus its range.
pub trait ContactLaw: Copy + Send + Sync + 'static {
    /// Distance below which the law (and the dissipation) acts.
    fn range(&self) -> f64;
    /// Magnitude of the repulsive force divided by r, given r^2 < range^2.
    /// The force on i from j is `force_over_r(r2) * (x_i - x_j)`.
    fn force_over_r(&self, r2: f64) -> f64;
    /// Potential energy at distance r (zero at and beyond the range).
    fn energy(&self, r: f64) -> f64;
    /// Stiffness d^2V/dr^2 at distance r, for time-step limits.
    fn stiffness(&self, r: f64) -> f64;

    /// Force magnitude at distance r (positive = repulsive).
    fn force(&self, r: f64) -> f64 {
        self.force_over_r(r * r) * r
    }

    /// A wall at centre-to-wall `distance` (< range) with inward normal `e`, for a
    /// particle moving at `rel` relative to it. By default the paper's form.
    #[inline(always)]
    fn wall(&self, distance: f64, e: Vec2, rel: Vec2, d: &Dissipation) -> WallContact {
        paper_wall(self.force(distance), e, rel.dot(&e), rel, d)
    }

    /// Everything one contact exerts on i: separation `r` = x_i - x_j (|r|^2 = r2 <
    /// range^2), relative velocity `dv` = v_i - v_j. By default Eqs. (3), (4) as the
    /// paper writes them, with |r|^2 only (no square root).
    #[inline(always)]
    fn contact(&self, r: Vec2, r2: f64, dv: Vec2, d: &Dissipation) -> Contact {
        let repulsion = self.force_over_r(r2) * r;
        let normal = d.normal(r, r2, dv);
        let shear = d.shear(r, r2, dv);
        Contact { total: repulsion + normal + shear, normal, shear }
    }
}

/// The force of a wall on a particle, and its dissipative part (Eqs. 3, 4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallContact {
    pub total: Vec2,
    pub dissipation: Vec2,
}

/// The paper's wall: the law at the centre-to-wall distance along the wall's
/// inward normal `e` (an axis), and Eqs. (3), (4) with the velocity `rel`
/// relative to the wall, whose normal part is `vn = rel.e`.
#[inline(always)]
fn paper_wall(push: f64, e: Vec2, vn: f64, rel: Vec2, d: &Dissipation) -> WallContact {
    let dissipation = (-d.gamma_n * M * vn) * e - d.gamma_s * M * (rel - vn * e);
    WallContact { total: push * e + dissipation, dissipation }
}

/// A wall in the arithmetic of LAMMPS's and LIGGGHTS's granular walls: a plane
/// d/2 inside the container wall touching a disc of radius R = d/2, so
/// dy = distance - R, r = |dy|, delta = R - r = d - distance, n = dy / r, and
/// f = (F(delta) - gamma_n m v_n) n e - gamma_s m v_t.
#[inline(always)]
fn granular_wall(push: impl Fn(f64) -> f64, distance: f64, e: Vec2, vn: f64, rel: Vec2, d: &Dissipation) -> WallContact {
    let radius = 0.5 * D;
    let dy = distance - radius;
    let r = (dy * dy).sqrt();
    let n = dy * (1.0 / r);
    let v_n = vn * n;
    let damp = -d.gamma_n * M * v_n;
    let shear = -d.gamma_s * M * (rel - (v_n * n) * e);
    WallContact { total: ((push(radius - r) + damp) * n) * e + shear, dissipation: (damp * n) * e + shear }
}

/// The force of one contact on a particle, with its dissipative parts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub total: Vec2,
    /// Eq. (3)
    pub normal: Vec2,
    /// Eq. (4)
    pub shear: Vec2,
}

/// Eqs. (3), (4) for laws that need |r| anyway, in the arithmetic LAMMPS's pair
/// granular uses: n = r/|r|, v_n = dv.n, v_t = dv - v_n n, and
/// f = (F - gamma_n m v_n) n - gamma_s m v_t. The same formula, rounded the way the
/// reference engine rounds it, so that the two trajectories drift apart more slowly.
#[inline(always)]
fn projected_contact(push: impl Fn(f64) -> f64, r: Vec2, r2: f64, dv: Vec2, d: &Dissipation) -> Contact {
    let dist = r2.sqrt();
    let n = r * (1.0 / dist);
    let vn = dv.dot(&n);
    let damp = -d.gamma_n * M * vn;
    let shear = -d.gamma_s * M * (dv - vn * n);
    Contact { total: (push(D - dist) + damp) * n + shear, normal: damp * n, shear }
}

/// The paper's model, Eq. (2): phi = eps[(d/r)^12 - (d/r)^6 + 1/4] for r < r0 = 2^(1/6) d.
/// This is the WCA potential of an LJ fluid with epsilon = eps/4 and sigma = d.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wca;

/// r0 = 2^(1/6) d, the range of Eq. (2).
pub const WCA_R0: f64 = 1.122_462_048_309_373; // 2^(1/6)

// The WCA arithmetic below takes d = eps = 1 (the reduced units) to save divisions.
const _: () = assert!(D == 1.0 && EPS == 1.0);

impl ContactLaw for Wca {
    fn range(&self) -> f64 {
        WCA_R0 * D
    }
    /// Eq. (1) applied to Eq. (2): f = eps (12 (d/r)^12 - 6 (d/r)^6) / r^2 * r_vec,
    /// with d = eps = 1 as LAMMPS's lj/cut computes it (one reciprocal).
    #[inline(always)]
    fn force_over_r(&self, r2: f64) -> f64 {
        let s2 = 1.0 / r2;
        let s6 = s2 * s2 * s2;
        s6 * (12.0 * s6 - 6.0) * s2
    }
    fn energy(&self, r: f64) -> f64 {
        if r >= self.range() {
            return 0.0;
        }
        let s6 = (D / r).powi(6);
        EPS * (s6 * s6 - s6 + 0.25)
    }
    fn stiffness(&self, r: f64) -> f64 {
        if r >= self.range() {
            return 0.0;
        }
        let s6 = (D / r).powi(6);
        EPS * (156.0 * s6 * s6 - 42.0 * s6) / (r * r)
    }
    /// Eq. (2) at the wall distance as LAMMPS's wall/lj126 computes it, Eqs. (3), (4)
    /// as the paper writes them (as the deck's addforce does).
    #[inline(always)]
    fn wall(&self, distance: f64, e: Vec2, rel: Vec2, d: &Dissipation) -> WallContact {
        let rinv = 1.0 / distance;
        let r2inv = rinv * rinv;
        let r6inv = r2inv * r2inv * r2inv;
        paper_wall(r6inv * (12.0 * r6inv - 6.0) * rinv, e, rel.dot(&e), rel, d)
    }
    /// Eqs. (2)-(4) with the one reciprocal 1/r^2 they all need.
    #[inline(always)]
    fn contact(&self, r: Vec2, r2: f64, dv: Vec2, d: &Dissipation) -> Contact {
        let s2 = 1.0 / r2;
        let s6 = s2 * s2 * s2;
        let t = Vec2::new(-r.y, r.x);
        let normal = (-d.gamma_n * M * dv.dot(&r) * s2) * r;
        let shear = (-d.gamma_s * M * dv.dot(&t) * s2) * t;
        Contact { total: (s6 * (12.0 * s6 - 6.0) * s2) * r + normal + shear, normal, shear }
    }
}

/// The paper's "standard model", Eq. (10): V = k (d - r)^(5/2) for r < d.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hertz {
    pub k: f64,
}

impl ContactLaw for Hertz {
    fn range(&self) -> f64 {
        D
    }
    /// -dV/dr = (5/2) k (d - r)^(3/2), divided by r.
    #[inline(always)]
    fn force_over_r(&self, r2: f64) -> f64 {
        let r = r2.sqrt();
        let overlap = D - r;
        2.5 * self.k * overlap * overlap.sqrt() / r
    }
    fn energy(&self, r: f64) -> f64 {
        if r >= D {
            return 0.0;
        }
        self.k * (D - r).powf(2.5)
    }
    fn stiffness(&self, r: f64) -> f64 {
        if r >= D {
            return 0.0;
        }
        3.75 * self.k * (D - r).sqrt()
    }
    /// Eq. (10) written as k_N sqrt(R_eff delta) delta with R_eff = d/4, k_N = 5 k.
    #[inline(always)]
    fn contact(&self, r: Vec2, r2: f64, dv: Vec2, d: &Dissipation) -> Contact {
        let kn = 2.5 * self.k / (0.25 * D).sqrt();
        projected_contact(|overlap| kn * (overlap * (0.25 * D)).sqrt() * overlap, r, r2, dv, d)
    }
    /// On a wall R_eff = d/2: k_N = (5/2) k / sqrt(d/2).
    #[inline(always)]
    fn wall(&self, distance: f64, e: Vec2, rel: Vec2, d: &Dissipation) -> WallContact {
        let kn = 2.5 * self.k / (0.5 * D).sqrt();
        granular_wall(|overlap| kn * (overlap * (0.5 * D)).sqrt() * overlap, distance, e, rel.dot(&e), rel, d)
    }
}

/// Linear spring: force k (d - r) for r < d, V = k (d - r)^2 / 2. With the same
/// dissipation this is the linear spring-dashpot that LIGGGHTS runs exactly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hooke {
    pub k: f64,
}

impl ContactLaw for Hooke {
    fn range(&self) -> f64 {
        D
    }
    #[inline(always)]
    fn force_over_r(&self, r2: f64) -> f64 {
        let r = r2.sqrt();
        self.k * (D - r) / r
    }
    fn energy(&self, r: f64) -> f64 {
        if r >= D {
            return 0.0;
        }
        0.5 * self.k * (D - r) * (D - r)
    }
    fn stiffness(&self, r: f64) -> f64 {
        if r >= D { 0.0 } else { self.k }
    }
    #[inline(always)]
    fn contact(&self, r: Vec2, r2: f64, dv: Vec2, d: &Dissipation) -> Contact {
        projected_contact(|overlap| self.k * overlap, r, r2, dv, d)
    }
    #[inline(always)]
    fn wall(&self, distance: f64, e: Vec2, rel: Vec2, d: &Dissipation) -> WallContact {
        granular_wall(|overlap| self.k * overlap, distance, e, rel.dot(&e), rel, d)
    }
}

/// Normal and shear dissipation, Eqs. (3) and (4), acting within the law's range:
/// f_i = -gamma_n m (v_ij . rhat) rhat - gamma_s m (v_ij . that) that,
/// with v_ij = v_i - v_j (or v_i - v_wall) and that = (-rhat_y, rhat_x).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dissipation {
    pub gamma_n: f64,
    pub gamma_s: f64,
}

impl Dissipation {
    /// Eq. (3): normal dissipation force on i, for separation `r` (x_i - x_j) and
    /// relative velocity `v` (v_i - v_j). Uses |r|^2 only, as the paper writes it.
    #[inline(always)]
    pub fn normal(&self, r: Vec2, r2: f64, v: Vec2) -> Vec2 {
        (-self.gamma_n * M * v.dot(&r) / r2) * r
    }
    /// Eq. (4): shear dissipation force on i, with t = (-r_y, r_x).
    #[inline(always)]
    pub fn shear(&self, r: Vec2, r2: f64, v: Vec2) -> Vec2 {
        let t = Vec2::new(-r.y, r.x);
        (-self.gamma_s * M * v.dot(&t) / r2) * t
    }
}

/// The contact law a scene selects with `model`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    Wca,
    Hertz,
    Hooke,
}

impl ModelKind {
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Wca => "wca",
            ModelKind::Hertz => "hertz",
            ModelKind::Hooke => "hooke",
        }
    }
}

/// A contact law with its parameters, chosen once per run; the force loop is
/// generic over the law, so this enum is matched once per step, not per pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Model {
    Wca(Wca),
    Hertz(Hertz),
    Hooke(Hooke),
}

impl Model {
    pub fn new(kind: ModelKind, k: f64) -> Model {
        match kind {
            ModelKind::Wca => Model::Wca(Wca),
            ModelKind::Hertz => Model::Hertz(Hertz { k }),
            ModelKind::Hooke => Model::Hooke(Hooke { k }),
        }
    }
    pub fn range(&self) -> f64 {
        match self {
            Model::Wca(l) => l.range(),
            Model::Hertz(l) => l.range(),
            Model::Hooke(l) => l.range(),
        }
    }
    pub fn energy(&self, r: f64) -> f64 {
        match self {
            Model::Wca(l) => l.energy(r),
            Model::Hertz(l) => l.energy(r),
            Model::Hooke(l) => l.energy(r),
        }
    }
    pub fn stiffness(&self, r: f64) -> f64 {
        match self {
            Model::Wca(l) => l.stiffness(r),
            Model::Hertz(l) => l.stiffness(r),
            Model::Hooke(l) => l.stiffness(r),
        }
    }
    pub fn force(&self, r: f64) -> f64 {
        match self {
            Model::Wca(l) => l.force(r),
            Model::Hertz(l) => l.force(r),
            Model::Hooke(l) => l.force(r),
        }
    }
}

/// Atom style of an engine's data file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AtomStyle {
    /// id type x y z: point particles with a per-type mass.
    Atomic,
    /// id type diameter density x y z: finite discs (LAMMPS sphere, LIGGGHTS granular).
    Sphere,
}

/// How a reference engine runs a contact law: the template fragment of the deck
/// (in `lammps_inputs/`), its data style, and the values the fragment needs.
#[derive(Clone, Debug, PartialEq)]
pub struct EngineLaw {
    pub fragment: &'static str,
    pub atom_style: AtomStyle,
    /// Whether the engine's walls can move as A sin(2 pi t); if not, the deck
    /// needs the container frame.
    pub moving_walls: bool,
    pub values: Vec<(&'static str, String)>,
}

/// A friction coefficient far beyond any force ratio in a bed, so the engines'
/// Coulomb limit on the tangential damping force never binds.
pub const NEVER_BINDING_MU: f64 = 1e12;

/// A number as the engines read it back bit for bit (shortest round-trip form).
pub fn engine_number(x: f64) -> String {
    format!("{x:e}")
}

impl Model {
    pub fn kind(&self) -> ModelKind {
        match self {
            Model::Wca(_) => ModelKind::Wca,
            Model::Hertz(_) => ModelKind::Hertz,
            Model::Hooke(_) => ModelKind::Hooke,
        }
    }

    /// LAMMPS keywords for this law with the dissipation of Eqs. (3), (4).
    pub fn lammps(&self, d: &Dissipation) -> Result<EngineLaw, String> {
        let n = engine_number;
        match self {
            Model::Wca(_) => Ok(EngineLaw {
                fragment: "lammps/law_wca.in",
                atom_style: AtomStyle::Atomic,
                moving_walls: true,
                values: vec![("r0", n(WCA_R0)), ("lj_epsilon", n(EPS / 4.0)), ("gamma_n", n(d.gamma_n * M)), ("gamma_s", n(d.gamma_s * M))],
            }),
            Model::Hertz(Hertz { k }) => {
                // LAMMPS: F = k_N sqrt(R_eff delta) delta. Eq. (10): F = (5/2) k delta^(3/2).
                // R_eff = d/4 for two discs, d/2 for a disc on a flat wall.
                let note = format!(
                    "hertz: F = k_N sqrt(R_eff delta) delta = (5/2) k delta^(3/2) with k = {k}: k_N = (5/2) k / sqrt(d/4) for pairs, (5/2) k / sqrt(d/2) on walls."
                );
                granular("hertz", 2.5 * k / (0.25 * D).sqrt(), 2.5 * k / (0.5 * D).sqrt(), note, d)
            }
            Model::Hooke(Hooke { k }) => granular("hooke", *k, *k, format!("hooke: F = k_N delta with k_N = k = {k} for pairs and walls."), d),
        }
    }

    /// LIGGGHTS keywords: only the linear spring-dashpot runs there exactly.
    pub fn liggghts(&self, d: &Dissipation) -> Result<EngineLaw, String> {
        match self {
            Model::Hooke(Hooke { k }) => Ok(EngineLaw {
                fragment: "liggghts/bed.in",
                atom_style: AtomStyle::Sphere,
                moving_walls: false,
                values: vec![
                    ("k", engine_number(*k)),
                    ("gamma_n", engine_number(d.gamma_n * M)),
                    ("gamma_s", engine_number(d.gamma_s * M)),
                    ("mu", engine_number(NEVER_BINDING_MU)),
                ],
            }),
            other => Err(format!("LIGGGHTS runs only the hooke law exactly (hooke/stiffness); this scene's model is {}", other.kind().name())),
        }
    }
}

/// LAMMPS pair granular with constant damping: eta_n = gamma_n m, eta_t = x_t eta_n.
fn granular(normal: &str, kn_pair: f64, kn_wall: f64, note: String, d: &Dissipation) -> Result<EngineLaw, String> {
    let x_t = if d.gamma_n > 0.0 {
        d.gamma_s / d.gamma_n
    } else if d.gamma_s == 0.0 {
        0.0
    } else {
        return Err("LAMMPS pair granular scales the tangential damping by the normal one (x_t = gamma_s/gamma_n): gamma_n = 0 with gamma_s > 0 cannot be written".into());
    };
    let n = engine_number;
    Ok(EngineLaw {
        fragment: "lammps/law_granular.in",
        atom_style: AtomStyle::Sphere,
        moving_walls: false,
        values: vec![
            ("normal", normal.to_string()),
            ("normal_note", note),
            ("kn_pair", n(kn_pair)),
            ("kn_wall", n(kn_wall)),
            ("gamma_n", n(d.gamma_n * M)),
            ("x_t", n(x_t)),
            ("mu", n(NEVER_BINDING_MU)),
        ],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn laws() -> Vec<Model> {
        vec![Model::Wca(Wca), Model::Hertz(Hertz { k: 1.82e4 }), Model::Hooke(Hooke { k: 2e4 })]
    }

    #[test]
    fn wca_values_worked_by_hand() {
        // r = 1: phi = 1 - 1 + 1/4; f = 12 - 6 = 6.
        assert_relative_eq!(Wca.energy(1.0), 0.25, max_relative = 1e-15);
        assert_relative_eq!(Wca.force(1.0), 6.0, max_relative = 1e-15);
        // r = r0: the minimum of the LJ part, so force and energy vanish.
        assert!(Wca.energy(WCA_R0).abs() < 1e-15);
        assert!(Wca.force(WCA_R0).abs() < 1e-13);
        // r = 0.9: s6 = 1/0.9^6 = 1.881676423...
        let s6 = 1.0 / 0.531441;
        assert_relative_eq!(Wca.energy(0.9), s6 * s6 - s6 + 0.25, max_relative = 1e-14);
        assert_relative_eq!(Wca.force(0.9), (12.0 * s6 * s6 - 6.0 * s6) / 0.9, max_relative = 1e-14);
        // The paper's k = 1.82e4 is d2phi/dr2 at d_eff = 0.71 (Fig. 3 caption).
        assert_relative_eq!(Wca.stiffness(0.71), 1.82e4, max_relative = 5e-3);
    }

    #[test]
    fn hertz_and_hooke_values_worked_by_hand() {
        let h = Hertz { k: 100.0 };
        // overlap 0.04: V = 100 * 0.04^2.5 = 100 * 3.2e-4 = 0.032, F = 250 * 0.008 = 2.
        assert_relative_eq!(h.energy(0.96), 0.032, max_relative = 1e-12);
        assert_relative_eq!(h.force(0.96), 2.0, max_relative = 1e-12);
        assert_relative_eq!(h.stiffness(0.96), 375.0 * 0.2, max_relative = 1e-12);
        let k = Hooke { k: 100.0 };
        assert_relative_eq!(k.energy(0.9), 0.5, max_relative = 1e-12);
        assert_relative_eq!(k.force(0.9), 10.0, max_relative = 1e-12);
        for law in laws() {
            assert_eq!(law.energy(law.range()), 0.0);
            assert_eq!(law.energy(law.range() + 0.1), 0.0);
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
    fn dissipation_matches_equations_3_and_4() {
        let diss = Dissipation { gamma_n: 2.0, gamma_s: 3.0 };
        let r = Vec2::new(0.6, 0.8);
        let v = Vec2::new(1.0, -2.0);
        // rhat = (0.6, 0.8): v.rhat = -1.0; that = (-0.8, 0.6): v.that = -2.0.
        let fnorm = diss.normal(r, 1.0, v);
        assert_relative_eq!(fnorm, Vec2::new(2.0 * 0.6, 2.0 * 0.8), max_relative = 1e-15);
        let fs = diss.shear(r, 1.0, v);
        assert_relative_eq!(fs, Vec2::new(3.0 * 2.0 * -0.8, 3.0 * 2.0 * 0.6), max_relative = 1e-15);
        // Scaling r must not change the forces: they depend on the direction only.
        assert_relative_eq!(diss.normal(2.0 * r, 4.0, v), fnorm, max_relative = 1e-15);
        // Dissipation never adds energy: f . v <= 0.
        assert!((fnorm + fs).dot(&v) < 0.0);
    }
}
