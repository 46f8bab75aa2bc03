//! Forces on every particle: pairs (Eqs. 1-4 or 10), the three walls (the same
//! laws with r the centre-to-wall distance and the velocity relative to the
//! wall), and the uniform body force of the frame.
//!
//! Each particle's force is kept split by cause, because the energy ledger needs
//! the work of each cause separately (see `observe::energy`). A step is split
//! into four pieces of the particles (see `neighbour::Piece`), each summed in
//! list order whichever thread takes it, so the result does not depend on the
//! number of threads.

use crate::Vec2;
use crate::physics::M;
use crate::physics::container::{Wall, WallsAt};
use crate::physics::dissipation::Dissipation;
use crate::physics::law::{Contact, ContactLaw};
use crate::physics::real::V2;
use crate::sim::neighbour::{NeighbourList, Piece};
use crate::sim::team::{Disjoint, Member, PIECES, Team};
use crate::sim::touching::{self, Pair};

#[cfg(target_arch = "x86_64")]
mod lanes;
#[cfg(target_arch = "x86_64")]
pub use lanes::Width;

/// The force on one particle, and its parts by cause.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParticleForce {
    pub total: Vec2,
    /// Eq. (3) summed over contacts.
    pub pair_normal: Vec2,
    /// Eq. (4) summed over contacts.
    pub pair_shear: Vec2,
    /// Everything the walls exert.
    pub wall_total: Vec2,
    /// Its dissipative part, Eqs. (3), (4) against the walls.
    pub wall_dissipation: Vec2,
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
}

impl<L: ContactLaw> ForceField<L> {
    /// One piece's step: its pair sums, then each particle's force, its kicks and
    /// drift into `next` (and its force into `out` at the end of a block), booked
    /// into the piece's sums. The contacts that cross from the pieces before it
    /// (see [`Piece`]) come first, then the piece's own, a stretch of [`STRETCH`]
    /// particles at a time: their contacts are gathered and added to both discs
    /// (Newton's third law), and then the stretch is finished, since every listed
    /// j is above its i and no later stretch adds to it. The pair sums live in a
    /// ring only as long as a stretch and the lists' reach beyond it (see
    /// [`ContactWork`]), so a stretch's data stay in the cache between these
    /// passes at any N and no step streams an array of sums through memory.
    /// Everything goes in list order whichever thread does it, so the sums do
    /// not depend on the number of threads.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn piece_step(
        &self,
        x: &[Vec2],
        v: &[Vec2],
        piece: &Piece,
        crossing: &[(u32, u32)],
        reach: usize,
        work: &mut ContactWork,
        next: [&mut [Vec2]; 2],
        out: &mut [ParticleForce],
        fast: &mut Vec<u32>,
        step: &PieceStep,
    ) -> Result<PieceSums, Fault> {
        let own = piece.particles.clone();
        // The contact kernels gather velocities at the indices `touching` checked against x.
        assert_eq!(x.len(), v.len());
        // The live sums span a stretch and the reach beyond it, or the whole piece.
        let (contacts, mut ring) = work.parts((STRETCH + reach).min(own.len()));
        fast.clear();
        let range2 = self.law.range() * self.law.range();
        contacts.keep_touching(x, crossing, range2);
        // Their i are earlier pieces'.
        self.add_contacts(v, contacts, &mut ring, &own, false);
        let [x_next, v_next] = next;
        let mut fin = Finishing { x, v, piece, ring, x_next, v_next, out, fast, sums: PieceSums::default() };
        let fused = self.fused(step);
        for first in own.clone().step_by(STRETCH) {
            let stretch = first..(first + STRETCH).min(own.end);
            let (i, j) = piece.entries_of(stretch.clone());
            contacts.keep_touching_listed(x, i, j, range2);
            self.add_contacts(v, contacts, &mut fin.ring, &own, true);
            for group in stretch.clone().step_by(LANES) {
                let group = group..(group + LANES).min(stretch.end);
                match &fused {
                    #[cfg(target_arch = "x86_64")]
                    Some(c) if group.len() == LANES => self.finish_lanes(&mut fin, group, c, step)?,
                    _ => self.finish_each(&mut fin, group, step)?,
                }
            }
        }
        let sums = fin.sums;
        // Every particle's sum was taken as it was finished.
        work.clean = true;
        Ok(sums)
    }

    /// Finish a group of [`LANES`] particles in vector lanes ([`lanes::finish`]),
    /// each booked into its own part, so the sums are the same as
    /// [`ForceField::finish_each`]'s; the rest of a group from a vector with a
    /// fault on is left to that.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn finish_lanes(
        &self,
        fin: &mut Finishing,
        group: std::ops::Range<usize>,
        c: &lanes::Fused,
        step: &PieceStep,
    ) -> Result<(), Fault> {
        let k = group.start - fin.piece.particles.start;
        let Some(sums) = fin.ring.group(k) else { return self.finish_each(fin, group, step) };
        let g = lanes::Group {
            sums,
            x: &fin.x[group.clone()],
            v: &fin.v[group.clone()],
            x_ref: fin.piece.references(group.clone()),
            x_next: &mut fin.x_next[k..k + LANES],
            v_next: &mut fin.v_next[k..k + LANES],
            parts: [&mut fin.sums.powers, &mut fin.sums.next],
        };
        // SAFETY: `fused` makes its constants only where the processor has their width's units.
        let done = unsafe { lanes::finish(&self.law, &self.dissipation, c, g) };
        fin.sums.moved = fin.sums.moved.max(done.moved);
        // Few particles are fast: most groups have none.
        if done.fast != 0 {
            for (l, i) in group.clone().take(done.done).enumerate() {
                if done.fast >> l & 1 == 1 {
                    fin.fast.push(i as u32);
                }
            }
        }
        fin.ring.clear_group(k, done.done);
        // From a fault on, the scalar path finds it.
        self.finish_each(fin, group.start + done.done..group.end, step)
    }

    /// Finish the particles of `group` one at a time (see [`ForceField::piece_step`]).
    #[inline(always)]
    fn finish_each(
        &self,
        fin: &mut Finishing,
        group: std::ops::Range<usize>,
        step: &PieceStep,
    ) -> Result<(), Fault> {
        let own = fin.piece.particles.clone();
        for i in group {
            let k = i - own.start;
            let (mut xi, mut vi) = (fin.x[i], fin.v[i]);
            let f = self.finish(i, &fin.ring.take(k), xi, vi, step.walls)?;
            fin.sums.powers.add(k, &Powers::of(&f, vi, step.ledger.wall, step.ledger.container));
            if let Some(h) = step.kick {
                vi += (h / M) * f.total;
            }
            if let Some(d) = &step.drift {
                let (moved, p) = d.kick_and_drift(i, &f, &mut vi, &mut xi, fin.piece.reference(i))?;
                fin.sums.next.add(k, &p);
                fin.sums.moved = fin.sums.moved.max(moved);
                if moved > d.fast_beyond {
                    fin.fast.push(i as u32);
                }
            }
            (fin.x_next[k], fin.v_next[k]) = (xi, vi);
            // A fused step has used its forces already; only the last step of a
            // block leaves them, for the next block's first half kick.
            if step.drift.is_none() {
                fin.out[k] = f;
            }
        }
        Ok(())
    }

    /// A fused step's constants for [`lanes::finish`], where the processor has
    /// vector units for it; None for a step that is not fused, or another processor.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn fused(&self, step: &PieceStep) -> Option<lanes::Fused> {
        let (Some(h), Some(d)) = (step.kick, step.drift) else { return None };
        vector_lanes().map(|width| lanes::Fused {
            width,
            kick: h / M,
            next_kick: d.half / M,
            dt: d.dt,
            body: M * step.walls.body_accel,
            ledger: [step.ledger.wall, step.ledger.container],
            booked: [d.booked_at.wall, d.booked_at.container],
            walls: *step.walls,
            fast_beyond: d.fast_beyond,
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    #[inline(always)]
    fn fused(&self, _step: &PieceStep) -> Option<()> {
        None
    }

    /// Each gathered contact's force on its i, added to its i's sum (where
    /// `to_i`) and taken from its j's (where j is the piece's `own`), in order. In
    /// vector lanes where the processor has them (see [`lanes`]): the law's
    /// formula a vector of contacts at a time, its operations lane by lane, and
    /// each sum's eight f64 added at once, so the same bits as one contact and
    /// one f64 at a time.
    #[inline(always)]
    fn add_contacts(
        &self,
        v: &[Vec2],
        work: &mut Contacts,
        ring: &mut Ring,
        own: &std::ops::Range<usize>,
        to_i: bool,
    ) {
        #[cfg(target_arch = "x86_64")]
        if let Some(width) = vector_lanes() {
            // SAFETY: `vector_lanes` found the units; `touching` checked the pairs'
            // indices against x, which `piece_step` asserts is as long as v.
            let adding = lanes::Adding { v, g: work, ring, own, to_i };
            return unsafe { lanes::contacts(width, &self.law, &self.dissipation, adding) };
        }
        self.contacts_one_at_a_time(v, work);
        ring.each(work, own, to_i);
    }

    /// Each gathered contact's force on its i, one contact at a time.
    #[inline(always)]
    fn contacts_one_at_a_time(&self, v: &[Vec2], work: &mut Contacts) {
        // Only this path keeps each contact's force.
        if work.forces.len() < work.len {
            work.forces.resize(work.len, PairSum::default());
        }
        for k in 0..work.len {
            let [i, j] = work.pairs[k];
            let r = V2::new(work.dx[k], work.dy[k]);
            let dv = V2::from(v[i as usize] - v[j as usize]);
            work.forces[k] = PairSum::of(&self.law.contact(r, work.r2[k], dv, &self.dissipation));
        }
    }

    /// Force on particle i from its pair sum, the three walls and the body force.
    /// `v` are the velocities the dissipation sees (the half-step velocities, as in
    /// LAMMPS's velocity Verlet).
    #[inline(always)]
    pub fn finish(
        &self,
        i: usize,
        pair: &PairSum,
        xi: Vec2,
        vi: Vec2,
        walls: &WallsAt,
    ) -> Result<ParticleForce, Fault> {
        let mut f = ParticleForce {
            pair_normal: pair.normal(),
            pair_shear: pair.shear(),
            ..ParticleForce::default()
        };

        // Walls: the same law at the centre-to-wall distance, with the velocity
        // relative to the walls (which all move with the bottom).
        let rel = vi - Vec2::new(0.0, walls.velocity);
        let distances = walls.distances(xi);
        for (wall, distance, _) in distances {
            if !(distance > 0.0) {
                return Err(if distance.is_finite() {
                    Fault::ThroughWall { index: i, wall, distance }
                } else {
                    Fault::NotFinite { index: i }
                });
            }
        }
        let w = self.law.walls(distances.map(|(_, d, e)| (d, e)), V2::from(rel), &self.dissipation);
        (f.wall_total, f.wall_dissipation) = (w.total.into(), w.dissipation.into());
        f.total = pair.total() + f.wall_total + Vec2::new(0.0, M * walls.body_accel);
        if !(f.total.x.is_finite() && f.total.y.is_finite()) {
            return Err(Fault::NotFinite { index: i });
        }
        Ok(f)
    }

    /// Forces on all particles, shared by `team` (see [`ForceField::compute_shared`]);
    /// x and v come back advanced as `kick` and `drift` ask.
    #[allow(clippy::too_many_arguments)]
    pub fn compute(
        &self,
        team: &Team,
        x: &mut [Vec2],
        v: &mut [Vec2],
        nl: &NeighbourList,
        walls: &WallsAt,
        ledger: LedgerVelocities,
        kick: Option<f64>,
        drift: Option<Drift>,
        out: &mut [ParticleForce],
        scratch: &mut Scratch,
    ) -> Result<(Powers, Option<(Powers, f64)>), Fault> {
        let views = scratch.views(x, v, out);
        team.run(|m| {
            let result = self.compute_shared(&views, 0, nl, walls, ledger, kick, drift, m);
            views.settle(1, nl, m);
            result
        })
    }

    /// Each member's part of the forces on all particles into `views.out`, from the
    /// state in `views.x[cur]`, `views.v[cur]`; the advanced state goes to the
    /// other copy (so a member never writes what another may still be reading, and
    /// one barrier per step suffices). Returns the ledger powers with the new
    /// forces and the current velocities. With `kick = Some(h)`, each particle's
    /// velocity then takes its half kick v += h f / m in the same pass.
    ///
    /// With `drift = Some(..)` the next step's first half kick and drift follow in
    /// the same pass too (the pair sums are complete, and finishing a particle reads
    /// only its own position): the same arithmetic as a separate pass, one pass fewer.
    /// Returns the powers of this step's second half kick and, when drifting, those
    /// of the next step's first half kick with the largest squared displacement
    /// from the neighbour list's reference. Every member returns the same.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn compute_shared(
        &self,
        views: &StepViews,
        cur: usize,
        nl: &NeighbourList,
        walls: &WallsAt,
        ledger: LedgerVelocities,
        kick: Option<f64>,
        drift: Option<Drift>,
        m: &Member,
    ) -> Result<(Powers, Option<(Powers, f64)>), Fault> {
        for h in m.claim() {
            let piece = &nl.pieces()[h];
            let own = piece.particles.clone();
            // SAFETY: the current state is only read this step; the next state, the
            // forces and the pair sums of a piece's particles, and the piece's sums
            // slot, are written by the member doing the piece alone.
            let (x, v) = unsafe { (views.x[cur].whole(), views.v[cur].whole()) };
            let (x_next, v_next, out) = unsafe {
                (
                    views.x[1 - cur].part(own.clone()),
                    views.v[1 - cur].part(own.clone()),
                    views.out.part(own.clone()),
                )
            };
            let work = unsafe { &mut views.work.part(h..h + 1)[0] };
            // SAFETY: as above; the drift takes the state to the other copy and notes
            // its fast particles there, which no member reads until the next step.
            let fast = unsafe { views.fast_of(1 - cur, h) };
            let step = PieceStep { walls, ledger, kick, drift };
            let sums = self.piece_step(
                x,
                v,
                piece,
                nl.crossing(h),
                nl.reach(),
                work,
                [x_next, v_next],
                out,
                fast,
                &step,
            );
            unsafe { views.sums.set(slot(cur, h), sums.map(|s| s.totals())) };
        }
        m.sync();
        let sums = views.reduce(cur)?;
        Ok((sums.powers, drift.map(|_| (sums.next, sums.moved))))
    }

    /// Potential energy of the contacts: pairs (each once, from the half list) and walls.
    pub fn potential(&self, x: &[Vec2], nl: &NeighbourList, at: &WallsAt) -> (f64, f64) {
        let range = self.law.range();
        let mut pairs = 0.0;
        let mut walls = 0.0;
        for (i, xi) in x.iter().enumerate() {
            for &j in nl.of(i) {
                let r = (xi - x[j as usize]).norm();
                if r < range {
                    pairs += self.law.energy(r);
                }
            }
            for (_, distance, _) in at.distances(*xi) {
                walls += self.law.energy(distance);
            }
        }
        (pairs, walls)
    }
}

/// The pair forces on one particle summed, or one contact's force on its i:
/// total, normal (Eq. 3) and shear (Eq. 4), x then y, and two zeros that make
/// it one 64-byte line, which a vector adds at once and the vector lanes read.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
pub struct PairSum(pub [f64; 8]);

impl PairSum {
    #[inline(always)]
    fn of(c: &Contact) -> PairSum {
        let [t, n, s] = [c.total, c.normal, c.shear];
        PairSum([t.x, t.y, n.x, n.y, s.x, s.y, 0.0, 0.0])
    }
    #[inline(always)]
    fn part(&self, f: usize) -> Vec2 {
        Vec2::new(self.0[2 * f], self.0[2 * f + 1])
    }
    #[inline(always)]
    pub fn total(&self) -> Vec2 {
        self.part(0)
    }
    #[inline(always)]
    pub fn normal(&self) -> Vec2 {
        self.part(1)
    }
    #[inline(always)]
    pub fn shear(&self) -> Vec2 {
        self.part(2)
    }
    #[inline(always)]
    fn add(&mut self, c: &PairSum) {
        for (a, b) in self.0.iter_mut().zip(&c.0) {
            *a += b;
        }
    }
    /// The reaction (Newton's third law): the same bits as adding -c.
    #[inline(always)]
    fn sub(&mut self, c: &PairSum) {
        for (a, b) in self.0.iter_mut().zip(&c.0) {
            *a -= b;
        }
    }
}

/// What a step does to each particle after its force (see [`ForceField::compute_shared`]).
struct PieceStep<'w> {
    walls: &'w WallsAt,
    ledger: LedgerVelocities,
    kick: Option<f64>,
    drift: Option<Drift>,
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

/// What finishing a piece's particles reads and writes (see [`ForceField::piece_step`]):
/// the state, the piece's pair sums, its part of the next state and of the
/// forces, its fast particles and its sums.
struct Finishing<'a, 'r> {
    x: &'a [Vec2],
    v: &'a [Vec2],
    piece: &'a Piece,
    ring: Ring<'r>,
    x_next: &'a mut [Vec2],
    v_next: &'a mut [Vec2],
    out: &'a mut [ParticleForce],
    fast: &'a mut Vec<u32>,
    sums: PieceSums,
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

/// Working memory of a step, kept between steps.
#[derive(Default)]
pub struct Scratch {
    /// The second copy of the state (see [`ForceField::compute_shared`]).
    x: Vec<Vec2>,
    v: Vec<Vec2>,
    /// Per state copy and piece: its sums or its fault.
    sums: Vec<Result<StepSums, Fault>>,
    /// Per piece: its contacts and pair sums.
    work: Vec<ContactWork>,
    /// Per state copy and piece: the particles its last drift took beyond
    /// [`Drift::fast_beyond`] from their list positions, in order.
    fast: Vec<Vec<u32>>,
}

/// Particles a piece's step takes at a time (see [`ForceField::piece_step`]): with
/// their lists, contacts and pair sums, ~1 MB, inside a 2 MB L2 cache (512 and
/// 1024 ran at the same speed on a bed of 10^5).
const STRETCH: usize = 2048;

/// A piece's working memory in a step (see [`ForceField::piece_step`]).
#[derive(Default)]
pub struct ContactWork {
    contacts: Contacts,
    /// The pair sums of the particles from the current stretch's first to as far
    /// as its lists reach, particle k of the piece at k mod the ring's length.
    ring: Vec<PairSum>,
    /// Whether every sum in the ring is zero: a step takes each particle's sum
    /// as it finishes it, so that is so after every step but one that failed.
    clean: bool,
}

impl ContactWork {
    /// The contacts, and the ring long enough for `span` particles (a power of
    /// two at least that).
    fn parts(&mut self, span: usize) -> (&mut Contacts, Ring<'_>) {
        let len = span.next_power_of_two();
        if !self.clean {
            self.ring.fill(PairSum::default());
        }
        if self.ring.len() < len {
            self.ring.resize(len, PairSum::default());
        }
        self.clean = false;
        (&mut self.contacts, Ring { sums: &mut self.ring[..len], mask: len - 1 })
    }

    fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        let c = &self.contacts;
        c.pairs.capacity() * size_of::<Pair>()
            + (c.dx.capacity() + c.dy.capacity() + c.r2.capacity()) * size_of::<f64>()
            + c.forces.capacity() * size_of::<PairSum>()
            + self.ring.capacity() * size_of::<PairSum>()
    }
}

/// The pair sums of a piece's particles in a ring (see [`ContactWork`]), zero
/// but where a contact has added to them.
struct Ring<'a> {
    sums: &'a mut [PairSum],
    mask: usize,
}

impl Ring<'_> {
    #[inline(always)]
    fn at(&mut self, k: usize) -> &mut PairSum {
        &mut self.sums[k & self.mask]
    }
    /// The sums of the piece's particles k..k + LANES, where k is a multiple of
    /// LANES and the ring holds them in one piece.
    #[inline(always)]
    fn group(&self, k: usize) -> Option<&[PairSum]> {
        let at = k & self.mask;
        self.sums.get(at..at + LANES)
    }
    /// Particle k's sum, leaving zero in its slot for the particle that comes
    /// to it next.
    #[inline(always)]
    fn take(&mut self, k: usize) -> PairSum {
        std::mem::take(self.at(k))
    }
    /// Each contact of `c` (its force in `c.forces`) added to its i's sum (where
    /// `to_i`) and taken from its j's (where j is the piece's `own`), in order.
    #[inline(always)]
    fn each(&mut self, c: &Contacts, own: &std::ops::Range<usize>, to_i: bool) {
        for (&pair, f) in c.pairs[..c.len].iter().zip(&c.forces) {
            self.add(pair, f, own, to_i, PairSum::add, PairSum::sub);
        }
    }
    /// One contact's force `f` added as [`Ring::each`] adds it, with the given
    /// ways to add and to subtract.
    #[inline(always)]
    fn add<F>(
        &mut self,
        [i, j]: Pair,
        f: F,
        own: &std::ops::Range<usize>,
        to_i: bool,
        add: impl Fn(&mut PairSum, F),
        sub: impl Fn(&mut PairSum, F),
    ) where
        F: Copy,
    {
        if to_i {
            add(self.at(i as usize - own.start), f);
        }
        if (j as usize) < own.end {
            sub(self.at(j as usize - own.start), f);
        }
    }
    /// [`Ring::take`] for the first `done` of the group of [`Ring::group`],
    /// whose sums have been read.
    #[inline(always)]
    fn clear_group(&mut self, k: usize, done: usize) {
        let at = k & self.mask;
        self.sums[at..at + done].fill(PairSum::default());
    }
}

/// The touching pairs of a stretch of a piece (see [`touching`]): the first
/// `len` of each part.
#[derive(Default)]
pub struct Contacts {
    pairs: Vec<Pair>,
    /// Each pair's separation x_i - x_j and its square.
    dx: Vec<f64>,
    dy: Vec<f64>,
    r2: Vec<f64>,
    len: usize,
    /// Each pair's force on its i, where the contacts are done one at a time.
    forces: Vec<PairSum>,
}

impl Contacts {
    /// The list entries (i[k], j[k]) that touch (see [`touching`]).
    #[inline(always)]
    fn keep_touching_listed(&mut self, x: &[Vec2], i: &[u32], j: &[u32], range2: f64) {
        self.room(i.len());
        self.len = touching::touching(x, i, j, range2, self.out());
    }
    /// The given pairs that touch (those that cross from earlier pieces).
    #[inline(always)]
    fn keep_touching(&mut self, x: &[Vec2], pairs: &[(u32, u32)], range2: f64) {
        self.room(pairs.len());
        self.len = touching::plain(x, pairs.iter().copied(), range2, self.out());
    }
    #[inline(always)]
    fn out(&mut self) -> touching::Out<'_> {
        touching::Out { pairs: &mut self.pairs, dx: &mut self.dx, dy: &mut self.dy, r2: &mut self.r2 }
    }
    /// Room for `count` candidates and the vector kernels' slack: grown, never
    /// cleared, since every slot read was written by the pass that reads it
    /// (the vector kernels read past the last pair, into the slack, but use
    /// nothing they read there).
    #[inline(always)]
    fn room(&mut self, count: usize) {
        let len = (count + touching::SLACK).next_multiple_of(LANES);
        if self.pairs.len() < len {
            self.pairs.resize(len, [0, 0]);
            for part in [&mut self.dx, &mut self.dy, &mut self.r2] {
                part.resize(len, 0.0);
            }
        }
    }
}

/// The vector lanes the force pass runs: the widest the processor has, unless a
/// test has chosen the path on its thread (`tests::PATH`).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn vector_lanes() -> Option<lanes::Width> {
    #[cfg(test)]
    if let Some(path) = tests::PATH.get() {
        return path;
    }
    lanes::Width::widest()
}

/// The vector units the force pass runs its lanes on here, by name.
pub fn vector_units() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    match vector_lanes() {
        Some(lanes::Width::Avx512) => return "AVX-512",
        Some(lanes::Width::Avx2) => return "AVX2",
        None => {}
    }
    "none (scalar)"
}

/// Where piece h's sums go when the state is read from copy `cur`.
#[inline]
pub fn slot(cur: usize, h: usize) -> usize {
    cur * PIECES + h
}

/// The arrays of a step as a team shares them (see [`crate::sim::team`]): two copies
/// of the state, the forces, the pieces' working memory and their sums.
pub struct StepViews<'a> {
    pub x: [Disjoint<'a, Vec2>; 2],
    pub v: [Disjoint<'a, Vec2>; 2],
    pub out: Disjoint<'a, ParticleForce>,
    pub sums: Disjoint<'a, Result<StepSums, Fault>>,
    work: Disjoint<'a, ContactWork>,
    fast: Disjoint<'a, Vec<u32>>,
}

impl StepViews<'_> {
    /// Piece h's fast particles in state copy `copy`, for its drift to note.
    ///
    /// # Safety
    /// The caller is the member doing piece h, drifting into copy `copy`.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn fast_of(&self, copy: usize, h: usize) -> &mut Vec<u32> {
        let s = slot(copy, h);
        unsafe { &mut self.fast.part(s..s + 1)[0] }
    }

    /// All pieces' fast particles in state copy `copy` (see [`Scratch`]).
    ///
    /// # Safety
    /// Call after a barrier that follows the drift into `copy`, until the next
    /// drift into it (a step later: the drift between writes the other copy's).
    pub unsafe fn fast(&self, copy: usize) -> [&[u32]; PIECES] {
        let fast = unsafe { self.fast.whole() };
        std::array::from_fn(|h| fast[slot(copy, h)].as_slice())
    }

    /// The pieces' sums added in order (so the same for any team), or the first
    /// piece's fault. Call after a barrier that follows their writing.
    pub fn reduce(&self, cur: usize) -> Result<StepSums, Fault> {
        let mut total = StepSums::default();
        for h in 0..PIECES {
            // SAFETY: the slots of `cur` are only read until a later step writes them.
            let s = unsafe { self.sums.whole() }[slot(cur, h)].as_ref().map_err(|f| *f)?;
            total.powers.add(&s.powers);
            total.next.add(&s.next);
            total.moved = total.moved.max(s.moved);
        }
        Ok(total)
    }

    /// Leave the state in copy 0 (the simulation's own arrays) if it is in copy
    /// `cur`: each member copies its pieces. The last thing a team does.
    pub fn settle(&self, cur: usize, nl: &NeighbourList, m: &Member) {
        if cur == 1 {
            for h in m.pieces() {
                let own = nl.pieces()[h].particles.clone();
                // SAFETY: after the last barrier no one reads copy 0, and each piece is its member's.
                unsafe {
                    views_copy(&self.x, own.clone());
                    views_copy(&self.v, own);
                }
            }
        }
    }
}

/// Copy `range` of copy 1 into copy 0.
///
/// # Safety
/// The caller alone touches `range` of both copies.
unsafe fn views_copy<T: Copy>(copies: &[Disjoint<T>; 2], range: std::ops::Range<usize>) {
    unsafe { copies[0].part(range.clone()).copy_from_slice(copies[1].part(range)) };
}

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
    pub fn kick_and_drift(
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
}

impl Scratch {
    /// The step's arrays, with the state's second copy, the pair sums and the
    /// pieces' sums sized for them.
    pub fn views<'a>(
        &'a mut self,
        x: &'a mut [Vec2],
        v: &'a mut [Vec2],
        out: &'a mut [ParticleForce],
    ) -> StepViews<'a> {
        let n = x.len();
        self.x.resize(n, Vec2::zeros());
        self.v.resize(n, Vec2::zeros());
        self.sums.resize(2 * PIECES, Ok(StepSums::default()));
        self.work.resize_with(PIECES, ContactWork::default);
        self.fast.resize_with(2 * PIECES, Vec::new);
        StepViews {
            x: [Disjoint::new(x), Disjoint::new(&mut self.x)],
            v: [Disjoint::new(v), Disjoint::new(&mut self.v)],
            out: Disjoint::new(out),
            sums: Disjoint::new(&mut self.sums),
            work: Disjoint::new(&mut self.work),
            fast: Disjoint::new(&mut self.fast),
        }
    }

    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        (self.x.capacity() + self.v.capacity()) * size_of::<Vec2>()
            + self.work.iter().map(ContactWork::memory_bytes).sum::<usize>()
            + self.fast.iter().map(|f| f.capacity() * size_of::<u32>()).sum::<usize>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::law::{Hertz, Hooke, Wca};
    use approx::assert_relative_eq;

    #[cfg(target_arch = "x86_64")]
    thread_local! {
        /// The path the force pass takes on this thread (see `vector_lanes`):
        /// the scalar one (`Some(None)`) or lanes of one width; by default the
        /// widest, which gives the same bits.
        pub static PATH: std::cell::Cell<Option<Option<lanes::Width>>> = const { std::cell::Cell::new(None) };
    }

    /// Every path this processor can take: the scalar one first, then each width
    /// of lanes it has. It says which widths it cannot test.
    #[cfg(target_arch = "x86_64")]
    fn paths() -> Vec<Option<lanes::Width>> {
        let mut paths = vec![None];
        for width in [lanes::Width::Avx512, lanes::Width::Avx2] {
            if width.here() {
                paths.push(Some(width));
            } else {
                eprintln!("this processor has no {width:?}: its vector lanes are not tested here");
            }
        }
        paths
    }

    /// `f` on path `path` (on this thread, which a team of one runs on).
    #[cfg(target_arch = "x86_64")]
    fn on<R>(path: Option<lanes::Width>, f: impl FnOnce() -> R) -> R {
        PATH.set(Some(path));
        let r = f();
        PATH.set(None);
        r
    }

    /// What a step returned, and the state it left.
    type Stepped = (Result<(Powers, Option<(Powers, f64)>), Fault>, Vec<Vec2>, Vec<Vec2>);

    /// A fused step (force, both half kicks and the drift) of a bed of random
    /// discs, some in contact, some near each wall, and the state it leaves.
    fn fused_step<L: ContactLaw>(
        field: &ForceField<L>,
        x: &[Vec2],
        v: &[Vec2],
        w: &WallsAt,
        scratch: &mut Scratch,
    ) -> Stepped {
        let mut nl = NeighbourList::new(field.law.range(), 0.3);
        nl.build(x).unwrap();
        let (mut x, mut v) = (x.to_vec(), v.to_vec());
        let ledger = LedgerVelocities { wall: 0.3, container: -0.7 };
        let booked_at = LedgerVelocities { wall: 0.4, container: -0.6 };
        let drift = Drift { half: 2e-4, dt: 4e-4, booked_at, fast_beyond: 1e-6 };
        let mut out = vec![ParticleForce::default(); x.len()];
        let team = Team::new(1);
        // Unequal kicks, so that a kick taken for the other shows.
        let r = field.compute(
            &team,
            &mut x,
            &mut v,
            &nl,
            w,
            ledger,
            Some(1.5e-4),
            Some(drift),
            &mut out,
            scratch,
        );
        (r, x, v)
    }

    /// The vector finish (src/sim/force/lanes.rs) gives the scalar finish's bits:
    /// positions, velocities, the ledger's powers, the largest displacement, and
    /// the same fault where a velocity is not finite or a disc is past the
    /// bottom, at every width of lanes the processor has.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_vector_finish_gives_the_scalar_finishs_bits() {
        let (x, v, w) = lattice();
        let field = ForceField { law: Hooke { k: 2e4 }, dissipation: Dissipation::new(2.0, 1.0) };
        let wca = ForceField { law: Wca, dissipation: Dissipation::new(2.0, 1.0) };
        // Faults in the first and in the last four of a group of eight (piece 0
        // starts at particle 0), so also in a piece of four lanes after one that
        // is done.
        let bad = |i: usize| {
            let mut bad = v.clone();
            bad[i] = Vec2::new(f64::NAN, 0.0);
            bad
        };
        // A disc of the bottom row (every 20th) a little below the bottom.
        let through = |i: usize| {
            let mut through = x.clone();
            through[i].y = w.bottom - 0.01;
            through
        };
        let run = |path| {
            on(path, || {
                let r = [
                    fused_step(&field, &x, &v, &w, &mut Scratch::default()),
                    fused_step(&wca, &x, &v, &w, &mut Scratch::default()),
                ];
                let fault = [
                    fused_step(&field, &x, &bad(83), &w, &mut Scratch::default()).0,
                    fused_step(&field, &x, &bad(86), &w, &mut Scratch::default()).0,
                    fused_step(&field, &through(40), &v, &w, &mut Scratch::default()).0,
                    fused_step(&field, &through(100), &v, &w, &mut Scratch::default()).0,
                ];
                (r, fault)
            })
        };
        let paths = paths();
        let (scalar, scalar_fault) = run(paths[0]);
        // A velocity's NaN makes its neighbours' forces NaN: the first in order is
        // its neighbour in the column before (20 before), the last of a group of
        // eight for 83, the third for 86.
        assert!(matches!(scalar_fault[0], Err(Fault::NotFinite { index: 63 })), "{scalar_fault:?}");
        assert!(matches!(scalar_fault[1], Err(Fault::NotFinite { index: 66 })), "{scalar_fault:?}");
        assert!(matches!(scalar_fault[2], Err(Fault::ThroughWall { index: 40, .. })), "{scalar_fault:?}");
        assert!(matches!(scalar_fault[3], Err(Fault::ThroughWall { index: 100, .. })), "{scalar_fault:?}");
        for &path in &paths[1..] {
            let (lanes, lanes_fault) = run(path);
            for (a, b) in lanes.iter().zip(&scalar) {
                assert!(a.0.is_ok());
                assert_eq!(format!("{:?}", a.0), format!("{:?}", b.0), "{path:?}");
                assert_eq!((&a.1, &a.2), (&b.1, &b.2), "{path:?}");
            }
            assert_eq!(lanes_fault, scalar_fault, "{path:?}");
        }
    }

    /// The contact forces in vector lanes, added into the pair sums, are the
    /// scalar formula's and the scalar sums' bits, for every law and every way
    /// of limiting the damping, in a stretch whose last block is part full, with
    /// contacts whose damping the limit cuts, at every width of lanes the
    /// processor has.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_vector_contacts_give_the_scalar_contacts_bits() {
        use crate::physics::dissipation::LimitDamping;
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let n = 61;
        let x: Vec<Vec2> =
            (0..n).map(|k| Vec2::new(0.9 * k as f64 + rng.random_range(-0.1..0.1), 0.0)).collect();
        let v: Vec<Vec2> =
            x.iter().map(|_| Vec2::new(rng.random_range(-9.0..9.0), rng.random_range(-9.0..9.0))).collect();
        let pairs: Vec<(u32, u32)> = (0..n as u32 - 1).map(|i| (i, i + 1)).collect();
        // `limits`: whether the law takes the limit (the granular laws do).
        fn both<L: ContactLaw>(law: L, limits: bool, x: &[Vec2], v: &[Vec2], pairs: &[(u32, u32)]) {
            for limit_damping in [LimitDamping::Off, LimitDamping::Contact, LimitDamping::Normal] {
                let dissipation = Dissipation { limit_damping, ..Dissipation::new(400.0, 5.0) };
                let field = ForceField { law, dissipation };
                let mut work = Contacts::default();
                work.keep_touching(x, pairs, law.range() * law.range());
                assert!(work.len > 40 && work.len % LANES != 0, "{} touching", work.len);
                // The sums of a piece holding the first 40 discs: the contacts added
                // to their i and taken from their j, then taken from their j alone.
                let run = |path, work: &mut Contacts| {
                    on(path, || {
                        let mut sums = vec![PairSum::default(); 64];
                        let mut ring = Ring { sums: &mut sums, mask: 63 };
                        for to_i in [true, false] {
                            field.add_contacts(v, work, &mut ring, &(0..40), to_i);
                        }
                        sums.iter().map(|f| format!("{f:?}")).collect::<Vec<_>>()
                    })
                };
                let paths = paths();
                let scalar = run(paths[0], &mut work);
                assert!(scalar.iter().filter(|s| **s != format!("{:?}", PairSum::default())).count() >= 40);
                for &path in &paths[1..] {
                    assert_eq!(run(path, &mut work), scalar, "{limit_damping:?} {path:?}");
                }
                // The limit cuts some contacts whole, and not all (the scalar
                // path's forces are in `work`: the lanes write none).
                let mut cut = work.forces[..work.len].iter().map(|f| f.total() == Vec2::zeros());
                if limits && limit_damping == LimitDamping::Contact {
                    assert!(cut.clone().any(|c| c) && !cut.all(|c| c));
                }
            }
        }
        both(Hooke { k: 2e4 }, true, &x, &v, &pairs);
        both(Hertz { k: 1.82e4 }, true, &x, &v, &pairs);
        both(Wca, false, &x, &v, &pairs);
    }

    /// A step that fails midway leaves pair sums in the ring, which must not leak
    /// into the next step's (the ring is otherwise left zero by each step).
    #[test]
    fn a_failed_step_leaves_no_pair_sum_to_the_next() {
        let (x, v, w) = lattice();
        let field = ForceField { law: Hooke { k: 2e4 }, dissipation: Dissipation::new(2.0, 1.0) };
        let mut bad = v.clone();
        bad[x.len() / 2 + 3] = Vec2::new(f64::NAN, 0.0);
        let mut scratch = Scratch::default();
        assert!(fused_step(&field, &x, &bad, &w, &mut scratch).0.is_err());
        let after = fused_step(&field, &x, &v, &w, &mut scratch);
        let fresh = fused_step(&field, &x, &v, &w, &mut Scratch::default());
        assert_eq!((&after.1, &after.2), (&fresh.1, &fresh.2));
    }

    /// A jittered lattice at spacing 0.95 (every disc in contact) over the whole
    /// container, so that the walls' neighbours are mixed into most groups of
    /// eight, with random velocities.
    fn lattice() -> (Vec<Vec2>, Vec<Vec2>, WallsAt) {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let w = walls(0.4, 0.3, 30.0);
        let mut x = Vec::new();
        for i in 0..30 {
            for j in 0..20 {
                let jitter = Vec2::new(rng.random_range(-0.05..0.05), rng.random_range(-0.05..0.05));
                x.push(Vec2::new(0.6 + 0.95 * i as f64, 0.4 + 0.6 + 0.95 * j as f64) + jitter);
            }
        }
        let v =
            x.iter().map(|_| Vec2::new(rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0))).collect();
        (x, v, w)
    }

    fn walls(bottom: f64, velocity: f64, width: f64) -> WallsAt {
        WallsAt { bottom, width, velocity, body_accel: -3.0 }
    }

    /// Forces on every particle, through the full computation.
    fn forces<L: ContactLaw>(
        field: &ForceField<L>,
        x: &[Vec2],
        v: &[Vec2],
        w: &WallsAt,
    ) -> Result<Vec<ParticleForce>, Fault> {
        let mut nl = NeighbourList::new(field.law.range(), 0.3);
        nl.build(x).unwrap();
        let mut out = vec![ParticleForce::default(); x.len()];
        field.compute(
            &Team::new(1),
            &mut x.to_vec(),
            &mut v.to_vec(),
            &nl,
            w,
            LedgerVelocities { wall: 0.0, container: 0.0 },
            None,
            None,
            &mut out,
            &mut Scratch::default(),
        )?;
        Ok(out)
    }

    #[test]
    fn wall_forces_follow_the_pair_law_with_wall_distance_and_relative_velocity() {
        let diss = Dissipation::new(2.0, 5.0);
        let field = ForceField { law: Wca, dissipation: diss };
        // Near the bottom (distance 0.95) and the left wall (distance 1.05), moving.
        let x = vec![Vec2::new(1.05, 0.5 + 0.95)];
        let v = vec![Vec2::new(0.7, -0.4)];
        let w = walls(0.5, 1.5, 10.0);
        let f = forces(&field, &x, &v, &w).unwrap()[0];
        assert_relative_eq!(f.wall_total.y - f.wall_dissipation.y, Wca.force(0.95), max_relative = 1e-14);
        assert_relative_eq!(f.wall_total.x - f.wall_dissipation.x, Wca.force(1.05), max_relative = 1e-14);
        // Relative velocity (0.7, -1.9): bottom normal is y, left-wall normal is x.
        assert_relative_eq!(f.wall_dissipation.x, -5.0 * 0.7 - 2.0 * 0.7, max_relative = 1e-15);
        assert_relative_eq!(f.wall_dissipation.y, -2.0 * -1.9 - 5.0 * -1.9, max_relative = 1e-15);
        assert_relative_eq!(f.total.y, f.wall_total.y - 3.0, max_relative = 1e-15);
        // Right wall pushes towards -x.
        let x = vec![Vec2::new(9.2, 5.0)];
        let f = forces(&field, &x, &v, &w).unwrap()[0];
        assert_relative_eq!(
            f.wall_total.x - f.wall_dissipation.x,
            -Wca.force(10.0 - 9.2),
            max_relative = 1e-14
        );
        assert_eq!(f.wall_total.y - f.wall_dissipation.y, 0.0);
    }

    #[test]
    fn pair_forces_are_equal_and_opposite_and_match_the_equations() {
        let diss = Dissipation::new(2.0, 3.0);
        let law = Hooke { k: 1000.0 };
        let field = ForceField { law, dissipation: diss };
        let x = vec![Vec2::new(50.0, 50.0), Vec2::new(50.6, 50.72)];
        let v = vec![Vec2::new(1.0, 0.0), Vec2::new(-0.5, 0.3)];
        let w = walls(0.0, 0.0, 100.0);
        let f = forces(&field, &x, &v, &w).unwrap();
        let (f0, f1) = (f[0], f[1]);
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
        assert_relative_eq!(
            f0.total,
            spring + f0.pair_normal + f0.pair_shear + Vec2::new(0.0, -3.0),
            max_relative = 1e-13
        );
    }

    #[test]
    fn granular_walls_are_the_paper_wall_in_the_engines_arithmetic() {
        fn check<L: ContactLaw>(law: L) {
            let diss = Dissipation::new(2.0, 5.0);
            // Bottom at 0.5, distance 0.96; left wall distance 0.93; walls moving at 1.5.
            let x = vec![Vec2::new(0.93, 0.5 + 0.96)];
            let v = vec![Vec2::new(0.7, -0.4)];
            let f =
                forces(&ForceField { law, dissipation: diss }, &x, &v, &walls(0.5, 1.5, 10.0)).unwrap()[0];
            let rel = Vec2::new(0.7, -1.9);
            let expect = Vec2::new(law.force(0.93), law.force(0.96)) - 7.0 * rel;
            assert_relative_eq!(f.wall_total, expect, max_relative = 1e-12);
            assert_relative_eq!(f.wall_dissipation, -7.0 * rel, max_relative = 1e-12);
        }
        check(Hooke { k: 2e4 });
        check(Hertz { k: 2e4 });
        check(Wca);
    }

    /// Walls are half-spaces: the push grows monotonically with the overlap all
    /// the way to the wall, past the engines' granular plane at d/2 too, and it
    /// always points inward.
    #[test]
    fn every_wall_pushes_inward_harder_the_deeper_the_disc() {
        fn check<L: ContactLaw + std::fmt::Debug>(law: L) {
            let field = ForceField { law, dissipation: Dissipation::NONE };
            let mut last = 0.0;
            for k in 1..200 {
                let distance = law.range() * (1.0 - k as f64 / 200.0);
                let x = vec![Vec2::new(5.0, distance)];
                let f = forces(&field, &x, &[Vec2::zeros()], &walls(0.0, 0.0, 10.0)).unwrap()[0];
                let push = f.wall_total.y;
                assert!(push > last, "{law:?}: at distance {distance} the push {push} is not above {last}");
                assert_eq!(f.wall_total.x, 0.0);
                last = push;
            }
            // At the wall itself, the law's full force (Eq. 10: (5/2) k d^(3/2) for hertz).
            let x = vec![Vec2::new(5.0, 1e-9)];
            let f = forces(&field, &x, &[Vec2::zeros()], &walls(0.0, 0.0, 10.0)).unwrap()[0];
            assert_relative_eq!(f.wall_total.y, law.force(1e-9), max_relative = 1e-6);
        }
        check(Hooke { k: 2e4 });
        check(Hertz { k: 1.82e4 });
        check(Wca);
    }

    /// A bed of many stretches (see [`STRETCH`]), whose pair sums wrap around
    /// their ring: every particle's pair force is the direct sum of its contacts,
    /// in the grid's order and in a scrambled one (as a state read from a file
    /// may come, before its first build sorts it), whose lists are not ascending.
    #[test]
    fn a_bed_of_many_stretches_sums_every_contact_once() {
        fn check<L: ContactLaw + std::fmt::Debug>(law: L, scrambled: bool) {
            let diss = Dissipation::new(2.0, 5.0);
            let field = ForceField { law, dissipation: diss };
            // A jittered square lattice at spacing 0.97, column by column (as the
            // grid orders it), so the lists reach a couple of columns up.
            let (cols, rows) = (200, 50);
            let n = cols * rows;
            assert!(n > 4 * STRETCH);
            let jitter = |k: usize, by: f64| by * ((k * 7919 % 1000) as f64 / 1000.0 - 0.5);
            // Disc k sits at lattice site at[k] (7919 is prime to n).
            let at: Vec<usize> = (0..n).map(|k| if scrambled { k * 7919 % n } else { k }).collect();
            let mut disc = vec![0; n];
            for (k, &site) in at.iter().enumerate() {
                disc[site] = k;
            }
            let site = |s: usize| {
                Vec2::new(1.0 + 0.97 * (s / rows) as f64, 1.0 + 0.97 * (s % rows) as f64 + jitter(s, 0.04))
            };
            let x: Vec<Vec2> = at.iter().map(|&s| site(s)).collect();
            let v: Vec<Vec2> = at.iter().map(|&s| Vec2::new(jitter(s, 2.0), jitter(s + 3, 2.0))).collect();
            let w = walls(-100.0, 0.0, 1e4);
            let f = forces(&field, &x, &v, &w).unwrap();
            let range2 = law.range() * law.range();
            for i in 0..n {
                // Two columns away a disc is out of reach.
                let near = at[i].saturating_sub(2 * rows)..(at[i] + 2 * rows).min(n);
                let (mut sum, mut scale) = (PairSum::default(), 0.0);
                for j in near.map(|s| disc[s]).filter(|&j| j != i) {
                    let r = x[i] - x[j];
                    if r.norm_squared() < range2 {
                        let c = law.contact(V2::from(r), r.norm_squared(), V2::from(v[i] - v[j]), &diss);
                        sum.add(&PairSum::of(&c));
                        scale +=
                            [c.total, c.normal, c.shear].map(|p| Vec2::from(p).norm()).iter().sum::<f64>();
                    }
                }
                let pair_total = f[i].total - f[i].wall_total - Vec2::new(0.0, M * w.body_accel);
                for (got, want) in [
                    (pair_total, sum.total()),
                    (f[i].pair_normal, sum.normal()),
                    (f[i].pair_shear, sum.shear()),
                ] {
                    assert!(
                        (got - want).norm() <= 1e-12 * scale,
                        "{law:?} (scrambled: {scrambled}): disc {i} has {got} instead of {want}"
                    );
                }
            }
        }
        for scrambled in [false, true] {
            check(Hooke { k: 2e4 }, scrambled);
            check(Hertz { k: 1.82e4 }, scrambled);
            check(Wca, scrambled);
        }
    }

    #[test]
    fn a_particle_through_a_wall_is_a_fault() {
        let field = ForceField { law: Hooke { k: 10.0 }, dissipation: Dissipation::NONE };
        let x = vec![Vec2::new(5.0, -0.1)];
        let v = vec![Vec2::zeros()];
        let err = forces(&field, &x, &v, &walls(0.0, 0.0, 10.0)).unwrap_err();
        assert!(matches!(err, Fault::ThroughWall { index: 0, wall: Wall::Bottom, .. }));
    }
}
