//! A step's first half kick and drift, which the force pass of the step
//! before runs in the same pass (a fused step) or the integrator runs alone.

use super::{Fault, LedgerVelocities, ParticleForce, PieceSums, Powers};
use crate::Vec2;
use crate::physics::M;

/// A step's first half kick and drift: v += dt/2 f/m; x += dt v, booked with the
/// new v at the mid-step wall and container velocities.
#[derive(Clone, Copy, Debug)]
pub struct Drift {
    pub half: f64,
    pub dt: f64,
    pub booked_at: LedgerVelocities,
    /// The squared displacement from the list's positions beyond which a
    /// particle is noted as fast (see [`NeighbourList::still_holds`]).
    pub fast_beyond: f64,
}

impl Drift {
    /// Kick and drift particle i; its squared displacement from `x_ref`, its
    /// position at the last list build, and its powers.
    #[inline(always)]
    fn kick_and_drift(
        &self,
        i: usize,
        f: &ParticleForce,
        v: &mut Vec2,
        x: &mut Vec2,
        x_ref: Vec2,
    ) -> Result<(f64, Powers), Fault> {
        *v += (self.half / M) * f.total;
        *x += self.dt * *v;
        if !(x.x.is_finite() && x.y.is_finite()) {
            return Err(Fault::NotFinite { index: i });
        }
        Ok(((*x - x_ref).norm_squared(), Powers::of(f, *v, self.booked_at.wall, self.booked_at.container)))
    }

    /// Kick and drift particle i, the piece's particle k, booking its powers and
    /// displacement into `sums` and noting it in `fast` when it moved beyond
    /// [`Drift::fast_beyond`]: one booking for a fused step and a separate one.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn book(
        &self,
        (i, k): (usize, usize),
        f: &ParticleForce,
        v: &mut Vec2,
        x: &mut Vec2,
        x_ref: Vec2,
        sums: &mut PieceSums,
        fast: &mut Vec<u32>,
    ) -> Result<(), Fault> {
        let (moved, p) = self.kick_and_drift(i, f, v, x, x_ref)?;
        sums.next.add(k, &p);
        sums.moved = sums.moved.max(moved);
        if moved > self.fast_beyond {
            fast.push(i as u32);
        }
        Ok(())
    }
}
