//! The paper's "standard model", Eq. (10).

use super::engine::{EngineLaw, granular};
use super::{Contact, ContactLaw, Granular, WallContact, granular_wall, projected_contact};
use crate::physics::D;
use crate::physics::dissipation::Dissipation;
use crate::physics::real::{Real, V2};

/// Eq. (10): V = k (d - r)^(5/2) for r < d.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hertz {
    pub k: f64,
}

impl Hertz {
    /// LAMMPS's Hertz force is k_N sqrt(R_eff delta) delta; Eq. (10)'s is
    /// (5/2) k delta^(3/2): k_N = (5/2) k / sqrt(R_eff).
    fn k_n(&self, r_eff: f64) -> f64 {
        2.5 * self.k / r_eff.sqrt()
    }
}

/// R_eff of two discs of diameter d, and of a disc on a flat wall.
const R_PAIR: f64 = 0.25 * D;
const R_WALL: f64 = 0.5 * D;

impl ContactLaw for Hertz {
    fn with_stiffness(k: f64) -> Hertz {
        Hertz { k }
    }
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
    /// `pair granular hertz` with k_N = (5/2) k / sqrt(d/4), walls with (5/2) k / sqrt(d/2).
    fn lammps(&self, d: &Dissipation) -> Result<EngineLaw, String> {
        let k = self.k;
        let note = format!(
            "hertz: F = k_N sqrt(R_eff delta) delta = (5/2) k delta^(3/2) with k = {k}: \
             k_N = (5/2) k / sqrt(d/4) for pairs, (5/2) k / sqrt(d/2) on walls."
        );
        granular("hertz", self.k_n(R_PAIR), self.k_n(R_WALL), note, d)
    }
    /// Eq. (10) written as k_N sqrt(R_eff delta) delta with R_eff = d/4, k_N = 5 k.
    #[inline(always)]
    fn contact<T: Real>(&self, r: V2<T>, r2: T, dv: V2<T>, d: &Dissipation) -> Contact<T> {
        let kn = self.k_n(R_PAIR);
        projected_contact(|overlap| push(kn, R_PAIR, overlap), r, r2, dv, d)
    }
    /// On a wall R_eff = d/2: k_N = (5/2) k / sqrt(d/2).
    #[inline(always)]
    fn wall<T: Real>(&self, distance: T, e: V2<T>, rel: V2<T>, d: &Dissipation) -> WallContact<T> {
        let kn = self.k_n(R_WALL);
        granular_wall(|overlap| push(kn, R_WALL, overlap), distance, e, rel, d)
    }
}

/// Eq. (10)'s repulsion with R_eff = d/4 between discs and d/2 on a wall.
impl Granular for Hertz {
    #[inline(always)]
    fn pair_push(&self, overlap: f64) -> f64 {
        push(self.k_n(R_PAIR), R_PAIR, overlap)
    }
    #[inline(always)]
    fn wall_push(&self, overlap: f64) -> f64 {
        push(self.k_n(R_WALL), R_WALL, overlap)
    }
}

/// LAMMPS's Hertz force k_N sqrt(R_eff delta) delta at overlap delta.
#[inline(always)]
fn push<T: Real>(k_n: f64, r_eff: f64, overlap: T) -> T {
    (overlap * r_eff).sqrt() * k_n * overlap
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn hertz_values_worked_by_hand() {
        let h = Hertz { k: 100.0 };
        // overlap 0.04: V = 100 * 0.04^2.5 = 100 * 3.2e-4 = 0.032, F = 250 * 0.008 = 2.
        assert_relative_eq!(h.energy(0.96), 0.032, max_relative = 1e-12);
        assert_relative_eq!(h.force(0.96), 2.0, max_relative = 1e-12);
        assert_relative_eq!(h.stiffness(0.96), 375.0 * 0.2, max_relative = 1e-12);
    }
}
