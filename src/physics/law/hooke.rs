//! The linear spring-dashpot.

use super::engine::{AtomStyle, EngineLaw, GRANULAR_PLANE, NEVER_BINDING_MU, engine_number, granular};
use super::{Contact, ContactLaw, Granular, WallContact, granular_wall, projected_contact};
use crate::physics::dissipation::Dissipation;
use crate::physics::real::{Real, V2};
use crate::physics::{D, M};

/// Linear spring: force k (d - r) for r < d, V = k (d - r)^2 / 2. With the same
/// dissipation this is the linear spring-dashpot that LIGGGHTS runs exactly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hooke {
    pub k: f64,
}

impl ContactLaw for Hooke {
    const IN_LIGGGHTS: bool = true;
    const IN_YADE: bool = true;

    fn with_stiffness(k: f64) -> Hooke {
        Hooke { k }
    }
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
    /// `pair granular hooke` with k_N = k for pairs and walls.
    fn lammps(&self, d: &Dissipation) -> Result<EngineLaw, String> {
        let k = self.k;
        granular("hooke", k, k, format!("hooke: F = k_N delta with k_N = k = {k} for pairs and walls."), d)
    }
    /// `hooke/stiffness` with absolute damping and no tangential history.
    fn liggghts(&self, d: &Dissipation) -> EngineLaw {
        let n = engine_number;
        EngineLaw {
            atom_style: AtomStyle::Sphere,
            moving_walls: false,
            walls_hold_to: Some(GRANULAR_PLANE),
            values: vec![
                ("k", n(self.k)),
                ("gamma_n", n(d.gamma_n * M)),
                ("gamma_s", n(d.gamma_s * M)),
                ("mu", n(NEVER_BINDING_MU)),
            ],
        }
    }
    /// ViscElMat with ks = 0 and Law2_ScGeom_ViscElPhys_Basic: the contact's kn, cn,
    /// cs are two materials' values in series, so each material carries twice
    /// k, gamma_n m and gamma_s m (measured: material kn = 2e4, cn = cs = 2 give a
    /// contact of 1e4, 1, 1, at a wall too).
    fn yade(&self, d: &Dissipation) -> EngineLaw {
        let n = engine_number;
        EngineLaw {
            atom_style: AtomStyle::Sphere,
            moving_walls: true,
            walls_hold_to: Some(GRANULAR_PLANE),
            values: vec![
                ("kn_material", n(2.0 * self.k)),
                ("cn_material", n(2.0 * d.gamma_n * M)),
                ("cs_material", n(2.0 * d.gamma_s * M)),
            ],
        }
    }
    #[inline(always)]
    fn contact<T: Real>(&self, r: V2<T>, r2: T, dv: V2<T>, d: &Dissipation) -> Contact<T> {
        projected_contact(|overlap| overlap * self.k, r, r2, dv, d)
    }
    #[inline(always)]
    fn wall<T: Real>(&self, distance: T, e: V2<T>, rel: V2<T>, d: &Dissipation) -> WallContact<T> {
        granular_wall(|overlap| overlap * self.k, distance, e, rel, d)
    }
}

/// The same spring k (d - r) for pairs and walls, as its force pass rounds it.
impl Granular for Hooke {
    #[inline(always)]
    fn pair_push(&self, overlap: f64) -> f64 {
        overlap * self.k
    }
    #[inline(always)]
    fn wall_push(&self, overlap: f64) -> f64 {
        overlap * self.k
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn hooke_values_worked_by_hand() {
        let k = Hooke { k: 100.0 };
        assert_relative_eq!(k.energy(0.9), 0.5, max_relative = 1e-12);
        assert_relative_eq!(k.force(0.9), 10.0, max_relative = 1e-12);
    }
}
