//! One piece's step (see [`crate::sim::neighbour::Piece`]): its pair sums a
//! stretch at a time, then each particle's force, its kicks and its drift,
//! booked into the piece's sums, in vector lanes where the processor has them.

use super::pairs::{ContactWork, Ring, STRETCH};
use super::{Drift, Fault, ForceField, LANES, LedgerVelocities, ParticleForce, PieceSums, Powers};
#[cfg(target_arch = "x86_64")]
use super::{lanes, vector_lanes};
use crate::Vec2;
use crate::physics::M;
use crate::physics::container::WallsAt;
use crate::physics::law::ContactLaw;
use crate::sim::neighbour::Piece;

/// What a step does to each particle after its force (see [`ForceField::compute_shared`]).
pub(super) struct PieceStep<'w> {
    pub(super) walls: &'w WallsAt,
    pub(super) ledger: LedgerVelocities,
    pub(super) kick: Option<f64>,
    pub(super) drift: Option<Drift>,
}

/// What finishing a piece's particles reads and writes (see [`ForceField::piece_step`]):
/// the state, the piece's pair sums, its part of the next state and of the
/// forces, its fast particles and its sums.
pub(super) struct Finishing<'a, 'r> {
    pub(super) x: &'a [Vec2],
    pub(super) v: &'a [Vec2],
    pub(super) piece: &'a Piece,
    pub(super) ring: Ring<'r>,
    pub(super) x_next: &'a mut [Vec2],
    pub(super) v_next: &'a mut [Vec2],
    pub(super) out: &'a mut [ParticleForce],
    pub(super) fast: &'a mut Vec<u32>,
    pub(super) sums: PieceSums,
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
    pub(super) fn piece_step(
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
    pub(super) fn finish_lanes(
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
    pub(super) fn finish_each(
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
                d.book((i, k), &f, &mut vi, &mut xi, fin.piece.reference(i), &mut fin.sums, fin.fast)?;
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
    pub(super) fn fused(&self, step: &PieceStep) -> Option<lanes::Fused> {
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
    pub(super) fn fused(&self, _step: &PieceStep) -> Option<()> {
        None
    }
}
