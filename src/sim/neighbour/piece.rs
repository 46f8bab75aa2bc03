//! The pieces a step's particles are split into: which particles each holds,
//! their lists, and the pairs that cross from one piece to the next.

use crate::Vec2;

/// The pieces a step's particles are split into (see [`Piece`]),
/// each summed in its own order by whichever member takes it: results are the
/// same for any team. The force pass, most of a step, takes pieces as they come
/// free ([`Member::claim`]); the lighter phases give each member its own
/// ([`Member::pieces`]).
pub const PIECES: usize = 4;

/// The pieces' shares of a step's estimated work: large at the two ends, where
/// the members start, small in the middle, where they meet. A member whose core
/// is slower for the moment (this machine's two cores each vary by half, for
/// seconds at a time) takes fewer pieces, and the other waits at most a small
/// piece for it.
pub const SHARES: [usize; PIECES] = [3, 1, 1, 3];

/// One of the pieces a step is split into (see [`PIECES`]): a contiguous
/// range of particles whose lists, pair sums, finish and drift one team member
/// does, touching no other particle's sums. Contacts within the piece are
/// evaluated once (Newton's third law); a contact that crosses to another piece
/// is evaluated in both, each piece adding it to its own particle only, so no
/// piece waits for another's sums. List builds keep the particles in space
/// order, column by column, so only the columns at the splits cross. The splits
/// fall where the estimated work reaches the pieces' shares ([`SHARES`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Piece {
    pub particles: std::ops::Range<usize>,
    /// Neighbours of particle i are `neighbours[start[k]..start[k + 1]]`, k = i - particles.start.
    pub(super) start: Vec<u32>,
    pub(super) neighbours: Vec<u32>,
    /// The particle whose list each entry of `neighbours` is in.
    pub(super) owner: Vec<u32>,
    /// The largest j - i listed.
    pub(super) reach: usize,
    /// Positions of the piece's particles at the last build.
    pub(super) x_ref: Vec<Vec2>,
}

impl Piece {
    #[inline(always)]
    pub fn of(&self, i: usize) -> &[u32] {
        let k = i - self.particles.start;
        &self.neighbours[self.start[k] as usize..self.start[k + 1] as usize]
    }
    /// The entries listed by the particles i in `rows` (a part of the piece's):
    /// each entry's i and its j, i's list after i - 1's, each j above its i.
    #[inline(always)]
    pub fn entries_of(&self, rows: std::ops::Range<usize>) -> (&[u32], &[u32]) {
        let entry = |i: usize| self.start[i - self.particles.start] as usize;
        let entries = entry(rows.start)..entry(rows.end);
        (&self.owner[entries.clone()], &self.neighbours[entries])
    }
    /// The positions at the last build of the particles in `rows`.
    #[inline(always)]
    pub fn references(&self, rows: std::ops::Range<usize>) -> &[Vec2] {
        &self.x_ref[rows.start - self.particles.start..rows.end - self.particles.start]
    }
    /// Particle i's position at the last build.
    #[inline(always)]
    pub fn reference(&self, i: usize) -> Vec2 {
        self.x_ref[i - self.particles.start]
    }
}

/// Add the pairs (i, j) of `other`'s lists with j among `mine`, in list order.
pub(super) fn find_crossing(other: &Piece, mine: &std::ops::Range<usize>, crossing: &mut Vec<(u32, u32)>) {
    // A listed j is above its i by at most the reach, so only these rows can
    // reach into `mine`: the last few columns of the pieces below it, no row of
    // a piece above.
    let first = other.particles.start.max(mine.start.saturating_sub(other.reach));
    let rows = first..other.particles.end.min(mine.end);
    if rows.is_empty() {
        return;
    }
    let (i, j) = other.entries_of(rows);
    crossing.extend(i.iter().copied().zip(j.iter().copied()).filter(|&(_, j)| mine.contains(&(j as usize))));
}
