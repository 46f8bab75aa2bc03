//! What a step books for the energy ledger: each particle's powers by cause,
//! in interleaved parts so the vector and scalar paths give the same sums, and
//! the faults that stop a force pass.

use super::ParticleForce;
use crate::Vec2;
use crate::physics::container::Wall;

/// Why a force could not be computed: the state is no longer physical.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// The particle's centre is on or beyond a wall (distance <= 0).
    ThroughWall { index: usize, wall: Wall, distance: f64 },
    /// A position, velocity or force is NaN or infinite.
    NotFinite { index: usize },
}

impl Fault {
    /// Where particle `index` stands at centre-to-wall `distance` of `wall`:
    /// no fault while the distance is positive.
    #[inline(always)]
    pub fn at_wall(index: usize, wall: Wall, distance: f64) -> Option<Fault> {
        match distance {
            d if d > 0.0 => None,
            d if d.is_finite() => Some(Fault::ThroughWall { index, wall, distance }),
            _ => Some(Fault::NotFinite { index }),
        }
    }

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
            container: f.wall_total.y * container_velocity,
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
/// (at mid-step, see `sim::ledger`).
#[derive(Clone, Copy, Debug)]
pub struct LedgerVelocities {
    pub wall: f64,
    pub container: f64,
}

/// A piece's particles are booked in this many interleaved parts, particle k of
/// the piece in part k mod [`LANES`], which are added up in order at the end: the
/// vector finish (see [`lanes`]) books eight particles at once into their own
/// parts, and every other path books each particle into the same part, so the
/// sums do not depend on which path finished a particle.
pub const LANES: usize = 8;

/// The powers of a piece's particles in [`LANES`] interleaved parts.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug, Default)]
pub struct PowerParts {
    pub pair_normal: [f64; LANES],
    pub pair_shear: [f64; LANES],
    pub wall_dissipation: [f64; LANES],
    pub container: [f64; LANES],
}

impl PowerParts {
    /// Book the powers of the piece's particle k.
    #[inline(always)]
    pub fn add(&mut self, k: usize, p: &Powers) {
        let l = k % LANES;
        self.pair_normal[l] += p.pair_normal;
        self.pair_shear[l] += p.pair_shear;
        self.wall_dissipation[l] += p.wall_dissipation;
        self.container[l] += p.container;
    }
    /// The parts added up in order.
    pub fn total(&self) -> Powers {
        let mut t = Powers::default();
        for l in 0..LANES {
            t.add(&Powers {
                pair_normal: self.pair_normal[l],
                pair_shear: self.pair_shear[l],
                wall_dissipation: self.wall_dissipation[l],
                container: self.container[l],
            });
        }
        t
    }
}

/// What one piece of the particles adds to the step's totals.
#[derive(Clone, Copy, Debug, Default)]
pub struct PieceSums {
    /// The powers of the forces just computed (the second half kick).
    pub powers: PowerParts,
    /// The powers of the next first half kick, when it rode along.
    pub next: PowerParts,
    /// The largest squared displacement from the neighbour list's reference.
    pub moved: f64,
}

impl PieceSums {
    /// The parts added up, by the member that did the piece: what crosses to
    /// the other member's core is then two lines, not the parts' ten.
    pub fn totals(&self) -> StepSums {
        StepSums { powers: self.powers.total(), next: self.next.total(), moved: self.moved }
    }
}

/// A piece's sums added up, or the pieces' (see [`StepViews::reduce`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct StepSums {
    pub powers: Powers,
    pub next: Powers,
    pub moved: f64,
}
