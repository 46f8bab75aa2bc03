//! Normal and shear dissipation, Eqs. (3) and (4).

use super::M;
use super::real::{Real, V2};
use serde::{Deserialize, Serialize};

/// Where a granular contact's damping would make its normal force attract.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LimitDamping {
    /// Eq. (3) as the paper writes it: the force may attract.
    #[default]
    Off,
    /// No force at all from that contact: LAMMPS's `limit_damping` (the normal
    /// force is cut at zero, and the Coulomb limit mu F_n then cuts the shear).
    Contact,
    /// Only the normal force is cut at zero; Eq. (4)'s shear stays (Yade's
    /// ViscElPhys, after Schwager and Poeschel 2007).
    Normal,
}

/// Normal and shear dissipation, Eqs. (3) and (4), acting within the law's range:
/// f_i = -gamma_n m (v_ij . rhat) rhat - gamma_s m (v_ij . that) that,
/// with v_ij = v_i - v_j (or v_i - v_wall) and that = (-rhat_y, rhat_x).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dissipation {
    pub gamma_n: f64,
    pub gamma_s: f64,
    /// The granular laws only (Scene::limit_damping).
    #[serde(default)]
    pub limit_damping: LimitDamping,
}

impl Dissipation {
    /// No dissipation at all (energies of a state need none).
    pub const NONE: Dissipation = Dissipation::new(0.0, 0.0);

    /// Eqs. (3), (4) with the given coefficients, the paper's (unlimited) form.
    pub const fn new(gamma_n: f64, gamma_s: f64) -> Dissipation {
        Dissipation { gamma_n, gamma_s, limit_damping: LimitDamping::Off }
    }

    /// A granular contact's normal force `repulsion + damp` with its damping
    /// part, and the factor its shear takes (1, or 0 where the whole contact is
    /// cut); a NaN stays a NaN.
    #[inline(always)]
    pub fn normal_force<T: Real>(&self, repulsion: T, damp: T) -> (T, T, T) {
        let total = repulsion + damp;
        let (zero, one) = (T::splat(0.0), T::splat(1.0));
        let cut = total.lt(zero);
        let limited = (T::select(cut, zero, total), T::select(cut, -repulsion, damp));
        match self.limit_damping {
            LimitDamping::Off => (total, damp, one),
            LimitDamping::Contact => (limited.0, limited.1, T::select(cut, zero, one)),
            LimitDamping::Normal => (limited.0, limited.1, one),
        }
    }

    /// Eq. (3): normal dissipation force on i, for separation `r` (x_i - x_j),
    /// `s2` = 1/|r|^2 and relative velocity `v` (v_i - v_j). Uses |r|^2 only, as
    /// the paper writes it; for one contact or several in vector lanes.
    #[inline(always)]
    pub fn normal<T: Real>(&self, r: V2<T>, s2: T, v: V2<T>) -> V2<T> {
        r * (v.dot(r) * (-self.gamma_n * M) * s2)
    }
    /// Eq. (4): shear dissipation force on i, with t = (-r_y, r_x).
    #[inline(always)]
    pub fn shear<T: Real>(&self, r: V2<T>, s2: T, v: V2<T>) -> V2<T> {
        let t = r.perp();
        t * (v.dot(t) * (-self.gamma_s * M) * s2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vec2;
    use approx::assert_relative_eq;

    #[test]
    fn a_cut_normal_force_is_zero_and_books_its_damping_as_minus_the_repulsion() {
        let with = |limit_damping| Dissipation { limit_damping, ..Dissipation::new(2.0, 1.0) };
        // Repulsion 1, damping -3: attractive -2 unless cut.
        assert_eq!(with(LimitDamping::Off).normal_force(1.0, -3.0), (-2.0, -3.0, 1.0));
        assert_eq!(with(LimitDamping::Contact).normal_force(1.0, -3.0), (0.0, -1.0, 0.0));
        assert_eq!(with(LimitDamping::Normal).normal_force(1.0, -3.0), (0.0, -1.0, 1.0));
        // A repulsive force is never touched, and a NaN is never hidden.
        for mode in [LimitDamping::Off, LimitDamping::Contact, LimitDamping::Normal] {
            assert_eq!(with(mode).normal_force(1.0, 0.5), (1.5, 0.5, 1.0));
            assert!(with(mode).normal_force(f64::NAN, 0.5).0.is_nan());
        }
    }

    #[test]
    fn dissipation_matches_equations_3_and_4() {
        let diss = Dissipation::new(2.0, 3.0);
        let r = Vec2::new(0.6, 0.8);
        let v = Vec2::new(1.0, -2.0);
        let (rr, vv) = (V2::from(r), V2::from(v));
        // rhat = (0.6, 0.8): v.rhat = -1.0; that = (-0.8, 0.6): v.that = -2.0.
        let fnorm = Vec2::from(diss.normal(rr, 1.0, vv));
        assert_relative_eq!(fnorm, Vec2::new(2.0 * 0.6, 2.0 * 0.8), max_relative = 1e-15);
        let fs = Vec2::from(diss.shear(rr, 1.0, vv));
        assert_relative_eq!(fs, Vec2::new(3.0 * 2.0 * -0.8, 3.0 * 2.0 * 0.6), max_relative = 1e-15);
        // Scaling r must not change the forces: they depend on the direction only.
        assert_relative_eq!(
            Vec2::from(diss.normal(V2::from(2.0 * r), 0.25, vv)),
            fnorm,
            max_relative = 1e-15
        );
        // Dissipation never adds energy: f . v <= 0.
        assert!((fnorm + fs).dot(&v) < 0.0);
    }
}
