//! Forces on every particle: pairs (Eqs. 1-4 or 10), the three walls (the same
//! laws with r the centre-to-wall distance and the velocity relative to the
//! wall), and the uniform body force of the frame.
//!
//! Each particle's force is kept split by cause, because the energy ledger needs
//! the work of each cause separately (see `observe::energy`). The split costs
//! register accumulators only; each particle sums its own neighbours in list
//! order, so the result does not depend on how particles are spread over threads.

use crate::Vec2;
use crate::contact::{ContactLaw, Dissipation, M};
use crate::container::WallsAt;
use crate::neighbour::NeighbourList;
use rayon::prelude::*;

/// Particles per parallel work item. Fixed, so that partial sums combine in the
/// same order whatever the number of threads.
pub const CHUNK: usize = 256;

/// The force on one particle, and its parts by cause.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ParticleForce {
    pub total: Vec2,
    /// Eq. (3) summed over contacts.
    pub pair_normal: Vec2,
    /// Eq. (4) summed over contacts.
    pub pair_shear: Vec2,
    /// Repulsion of the walls.
    pub wall_repulsion: Vec2,
    /// Eqs. (3), (4) against the walls.
    pub wall_dissipation: Vec2,
}

/// Which wall a particle reached.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wall {
    Bottom,
    Left,
    Right,
}

/// Why a force could not be computed: the state is no longer physical.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// The particle's centre is on or beyond a wall (distance <= 0).
    ThroughWall { index: usize, wall: Wall, distance: f64 },
    /// A position, velocity or force is NaN or infinite.
    NotFinite { index: usize },
}

impl Fault {
    pub fn index(&self) -> usize {
        match *self {
            Fault::ThroughWall { index, .. } | Fault::NotFinite { index } => index,
        }
    }
}

/// Sums over particles of f_cause . v for the ledger, with v the velocity the
/// ledger pairs with that cause (relative to the walls for wall dissipation; the
/// wall velocity itself for the work of the container).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Powers {
    pub pair_normal: f64,
    pub pair_shear: f64,
    pub wall_dissipation: f64,
    pub container: f64,
}

impl Powers {
    /// f . v of each cause on one particle. `wall_velocity` is the wall's velocity in
    /// the frame of integration, `container_velocity` its lab-frame velocity.
    #[inline(always)]
    pub fn of(f: &ParticleForce, v: Vec2, wall_velocity: f64, container_velocity: f64) -> Powers {
        let rel = v - Vec2::new(0.0, wall_velocity);
        Powers {
            pair_normal: f.pair_normal.dot(&v),
            pair_shear: f.pair_shear.dot(&v),
            wall_dissipation: f.wall_dissipation.dot(&rel),
            container: (f.wall_repulsion.y + f.wall_dissipation.y) * container_velocity,
        }
    }
    #[inline(always)]
    pub fn add(&mut self, o: &Powers) {
        self.pair_normal += o.pair_normal;
        self.pair_shear += o.pair_shear;
        self.wall_dissipation += o.wall_dissipation;
        self.container += o.container;
    }
}

/// Velocities at which the ledger evaluates the walls over the current step
/// (at mid-step, see `observe::energy`).
#[derive(Clone, Copy, Debug)]
pub struct LedgerVelocities {
    pub wall: f64,
    pub container: f64,
}

/// Everything the force depends on besides the state.
#[derive(Clone, Copy, Debug)]
pub struct ForceField<L: ContactLaw> {
    pub law: L,
    pub dissipation: Dissipation,
    pub width: f64,
}

impl<L: ContactLaw> ForceField<L> {
    /// Force on particle i. `v` are the velocities the dissipation sees (the
    /// half-step velocities, as in LAMMPS's velocity Verlet).
    #[inline(always)]
    pub fn on(&self, i: usize, x: &[Vec2], v: &[Vec2], nl: &NeighbourList, walls: &WallsAt) -> Result<ParticleForce, Fault> {
        let (xi, vi) = (x[i], v[i]);
        let range = self.law.range();
        let rc2 = range * range;
        let diss = self.dissipation;
        let mut f = ParticleForce::default();
        let mut pairs = Vec2::zeros();
        for &j in nl.of(i) {
            let j = j as usize;
            let r = xi - x[j];
            let r2 = r.norm_squared();
            if r2 < rc2 {
                let c = self.law.contact(r, r2, vi - v[j], &diss);
                pairs += c.total;
                f.pair_normal += c.normal;
                f.pair_shear += c.shear;
            }
        }

        // Walls: the wall normal is along an axis, so Eqs. (3) and (4) reduce to the
        // normal and tangential components of the velocity relative to the wall.
        let rel = vi - Vec2::new(0.0, walls.velocity);
        let distances = [(Wall::Bottom, xi.y - walls.bottom), (Wall::Left, xi.x), (Wall::Right, self.width - xi.x)];
        for (wall, distance) in distances {
            if !(distance > 0.0) {
                return Err(if distance.is_finite() { Fault::ThroughWall { index: i, wall, distance } } else { Fault::NotFinite { index: i } });
            }
            if distance < range {
                let push = self.law.force(distance);
                match wall {
                    Wall::Bottom => {
                        f.wall_repulsion.y += push;
                        f.wall_dissipation += Vec2::new(-diss.gamma_s * M * rel.x, -diss.gamma_n * M * rel.y);
                    }
                    Wall::Left | Wall::Right => {
                        f.wall_repulsion.x += if wall == Wall::Left { push } else { -push };
                        f.wall_dissipation += Vec2::new(-diss.gamma_n * M * rel.x, -diss.gamma_s * M * rel.y);
                    }
                }
            }
        }
        f.total = pairs + f.wall_repulsion + f.wall_dissipation + Vec2::new(0.0, M * walls.body_accel);
        if !(f.total.x.is_finite() && f.total.y.is_finite()) {
            return Err(Fault::NotFinite { index: i });
        }
        Ok(f)
    }

    /// Forces on all particles into `out`; returns the ledger powers with the new
    /// forces and the current velocities.
    pub fn compute(
        &self,
        x: &[Vec2],
        v: &[Vec2],
        nl: &NeighbourList,
        walls: &WallsAt,
        ledger: LedgerVelocities,
        out: &mut [ParticleForce],
        partial: &mut Vec<Result<Powers, Fault>>,
    ) -> Result<Powers, Fault> {
        out.par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, chunk)| {
                let mut p = Powers::default();
                for (k, slot) in chunk.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    *slot = self.on(i, x, v, nl, walls)?;
                    p.add(&Powers::of(slot, v[i], ledger.wall, ledger.container));
                }
                Ok(p)
            })
            .collect_into_vec(partial);
        sum_in_order(partial)
    }

    /// Potential energy of the contacts: pairs (each counted once) and walls.
    pub fn potential(&self, x: &[Vec2], nl: &NeighbourList, bottom: f64) -> (f64, f64) {
        let range = self.law.range();
        let mut pairs = 0.0;
        let mut walls = 0.0;
        for (i, xi) in x.iter().enumerate() {
            for &j in nl.of(i) {
                let r = (xi - x[j as usize]).norm();
                if r < range {
                    pairs += 0.5 * self.law.energy(r);
                }
            }
            for distance in [xi.y - bottom, xi.x, self.width - xi.x] {
                walls += self.law.energy(distance);
            }
        }
        (pairs, walls)
    }
}

/// Combine per-chunk results in chunk order: the first fault wins, sums are
/// taken in a fixed order.
pub fn sum_in_order(partial: &[Result<Powers, Fault>]) -> Result<Powers, Fault> {
    let mut total = Powers::default();
    for p in partial {
        total.add(p.as_ref().map_err(|f| *f)?);
    }
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{Hooke, Wca};
    use approx::assert_relative_eq;

    fn walls(bottom: f64, velocity: f64) -> WallsAt {
        WallsAt { bottom, velocity, body_accel: -3.0 }
    }

    #[test]
    fn wall_forces_follow_the_pair_law_with_wall_distance_and_relative_velocity() {
        let diss = Dissipation { gamma_n: 2.0, gamma_s: 5.0 };
        let field = ForceField { law: Wca, dissipation: diss, width: 10.0 };
        let mut nl = NeighbourList::new(Wca.range(), 0.3);
        // Near the bottom (distance 0.95) and the left wall (distance 1.05), moving.
        let x = vec![Vec2::new(1.05, 0.5 + 0.95)];
        let v = vec![Vec2::new(0.7, -0.4)];
        nl.build(&x).unwrap();
        let w = walls(0.5, 1.5);
        let f = field.on(0, &x, &v, &nl, &w).unwrap();
        assert_relative_eq!(f.wall_repulsion.y, Wca.force(0.95), max_relative = 1e-15);
        assert_relative_eq!(f.wall_repulsion.x, Wca.force(1.05), max_relative = 1e-15);
        // Relative velocity (0.7, -1.9): bottom normal is y, left-wall normal is x.
        assert_relative_eq!(f.wall_dissipation.x, -5.0 * 0.7 - 2.0 * 0.7, max_relative = 1e-15);
        assert_relative_eq!(f.wall_dissipation.y, -2.0 * -1.9 - 5.0 * -1.9, max_relative = 1e-15);
        assert_relative_eq!(f.total.y, f.wall_repulsion.y + f.wall_dissipation.y - 3.0, max_relative = 1e-15);
        // Right wall pushes towards -x.
        let x = vec![Vec2::new(9.2, 5.0)];
        nl.build(&x).unwrap();
        let f = field.on(0, &x, &v, &nl, &w).unwrap();
        assert_relative_eq!(f.wall_repulsion.x, -Wca.force(10.0 - 9.2), max_relative = 1e-15);
        assert_eq!(f.wall_repulsion.y, 0.0);
    }

    #[test]
    fn pair_forces_are_equal_and_opposite_and_match_the_equations() {
        let diss = Dissipation { gamma_n: 2.0, gamma_s: 3.0 };
        let law = Hooke { k: 1000.0 };
        let field = ForceField { law, dissipation: diss, width: 100.0 };
        let x = vec![Vec2::new(50.0, 50.0), Vec2::new(50.6, 50.72)];
        let v = vec![Vec2::new(1.0, 0.0), Vec2::new(-0.5, 0.3)];
        let mut nl = NeighbourList::new(law.range(), 0.3);
        nl.build(&x).unwrap();
        let w = walls(0.0, 0.0);
        let (f0, f1) = (field.on(0, &x, &v, &nl, &w).unwrap(), field.on(1, &x, &v, &nl, &w).unwrap());
        assert_eq!(f0.pair_normal, -f1.pair_normal);
        assert_eq!(f0.pair_shear, -f1.pair_shear);
        // By hand: r_01 = (-0.6, -0.72), |r| = 0.937230..., v_01 = (1.5, -0.3).
        let r = Vec2::new(-0.6, -0.72);
        let rhat = r / r.norm();
        let that = Vec2::new(-rhat.y, rhat.x);
        let dv = Vec2::new(1.5, -0.3);
        assert_relative_eq!(f0.pair_normal, -2.0 * dv.dot(&rhat) * rhat, max_relative = 1e-14);
        assert_relative_eq!(f0.pair_shear, -3.0 * dv.dot(&that) * that, max_relative = 1e-14);
        let spring = law.force(r.norm()) * rhat;
        assert_relative_eq!(f0.total, spring + f0.pair_normal + f0.pair_shear + Vec2::new(0.0, -3.0), max_relative = 1e-13);
    }

    #[test]
    fn a_particle_through_a_wall_is_a_fault() {
        let field = ForceField { law: Hooke { k: 10.0 }, dissipation: Dissipation { gamma_n: 0.0, gamma_s: 0.0 }, width: 10.0 };
        let x = vec![Vec2::new(5.0, -0.1)];
        let v = vec![Vec2::zeros()];
        let mut nl = NeighbourList::new(1.0, 0.3);
        nl.build(&x).unwrap();
        let err = field.on(0, &x, &v, &nl, &walls(0.0, 0.0)).unwrap_err();
        assert!(matches!(err, Fault::ThroughWall { index: 0, wall: Wall::Bottom, .. }));
    }
}
