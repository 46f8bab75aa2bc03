//! Normal and shear dissipation, Eqs. (3) and (4).

use super::M;
use crate::Vec2;
use serde::{Deserialize, Serialize};

/// Normal and shear dissipation, Eqs. (3) and (4), acting within the law's range:
/// f_i = -gamma_n m (v_ij . rhat) rhat - gamma_s m (v_ij . that) that,
/// with v_ij = v_i - v_j (or v_i - v_wall) and that = (-rhat_y, rhat_x).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dissipation {
    pub gamma_n: f64,
    pub gamma_s: f64,
}

impl Dissipation {
    /// No dissipation at all (energies of a state need none).
    pub const NONE: Dissipation = Dissipation { gamma_n: 0.0, gamma_s: 0.0 };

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

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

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
