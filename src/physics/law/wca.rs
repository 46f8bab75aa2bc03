//! The paper's model, Eq. (2).

use super::engine::{AtomStyle, EngineLaw, engine_number};
use super::{Contact, ContactLaw, WallContact, paper_wall};
use crate::physics::dissipation::Dissipation;
use crate::physics::real::{Real, V2};
use crate::physics::{D, EPS, M};

/// Eq. (2): phi = eps[(d/r)^12 - (d/r)^6 + 1/4] for r < r0 = 2^(1/6) d.
/// This is the WCA potential of an LJ fluid with epsilon = eps/4 and sigma = d.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wca;

/// r0 = 2^(1/6) d, the range of Eq. (2).
pub const WCA_R0: f64 = 1.122_462_048_309_373; // 2^(1/6)

// The WCA arithmetic below takes d = eps = 1 (the reduced units) to save divisions.
const _: () = assert!(D == 1.0 && EPS == 1.0);

impl ContactLaw for Wca {
    fn with_stiffness(_k: f64) -> Wca {
        Wca
    }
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
    /// `lj/cut` with epsilon = eps/4, sigma = d, cut and shifted at r0, plus
    /// `dpd/ext/tstat` at T = 0 for Eqs. (3), (4); `wall/lj126` walls.
    fn lammps(&self, d: &Dissipation) -> Result<EngineLaw, String> {
        let n = engine_number;
        Ok(EngineLaw {
            atom_style: AtomStyle::Atomic,
            moving_walls: true,
            walls_hold_to: None,
            values: vec![
                ("r0", n(WCA_R0)),
                ("lj_epsilon", n(EPS / 4.0)),
                ("gamma_n", n(d.gamma_n * M)),
                ("gamma_s", n(d.gamma_s * M)),
            ],
        })
    }
    /// Eq. (2) at the wall distance as LAMMPS's wall/lj126 computes it, Eqs. (3), (4)
    /// as the paper writes them (as the deck's addforce does).
    #[inline(always)]
    fn wall<T: Real>(&self, distance: T, e: V2<T>, rel: V2<T>, d: &Dissipation) -> WallContact<T> {
        let rinv = T::splat(1.0) / distance;
        let r2inv = rinv * rinv;
        let r6inv = r2inv * r2inv * r2inv;
        paper_wall(r6inv * (r6inv * 12.0 - T::splat(6.0)) * rinv, e, rel, d)
    }
    /// Eqs. (2)-(4) with the one reciprocal 1/r^2 they all need.
    #[inline(always)]
    fn contact<T: Real>(&self, r: V2<T>, r2: T, dv: V2<T>, d: &Dissipation) -> Contact<T> {
        let s2 = T::splat(1.0) / r2;
        let s6 = s2 * s2 * s2;
        let (normal, shear) = (d.normal(r, s2, dv), d.shear(r, s2, dv));
        Contact { total: r * (s6 * (s6 * 12.0 - T::splat(6.0)) * s2) + normal + shear, normal, shear }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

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
}
