//! Neighbour search: a Verlet list (range + skin) built from a cell grid, so the
//! cost of a build is linear in N. The list is a half list: each pair appears
//! once, in the list of one of its two particles.
//!
//! The list stays valid while no particle has moved more than skin/2 since the
//! build: then no pair can have closed in by more than the skin.

use crate::Vec2;
use crate::sim::shared::{Disjoint, Phased};
use crate::sim::team::{Member, Team};

mod grid;
pub mod piece;

use grid::Grid;
use piece::find_crossing;
pub use piece::{PIECES, Piece, SHARES};

/// Largest grid a build may allocate, in cells per particle (plus a constant).
/// A grid beyond this means a particle has flown far from the bed.
pub const MAX_CELLS_PER_PARTICLE: usize = 64;

#[derive(Debug, Clone, thiserror::Error)]
#[error("it is far outside the bed or not finite (a cell grid reaching it would need {cells:.3e} cells)")]
pub struct GridTooLarge {
    pub index: usize,
    pub x: f64,
    pub y: f64,
    pub cells: f64,
}

pub struct NeighbourList {
    cutoff: f64,
    skin: f64,
    /// The lists of the pieces a step is split into (see [`Piece`]).
    pieces: [Piece; PIECES],
    /// Per piece: the pairs listed by the pieces before it that reach into it.
    crossing: [Vec<(u32, u32)>; PIECES],
    builds: u64,
    grid: Grid,
    /// The container's width, when known.
    width: Option<f64>,
}

/// The positions a build lists, and whether it may reorder the particles.
pub enum Positions<'s, 'a> {
    /// Listed as they are.
    Fixed(&'s [Vec2]),
    /// First put in the grid's cell order (column by column, bottom to top),
    /// together with the particles' other arrays, which `others` permutes the same
    /// way: neighbours in space become neighbours in memory, a few columns apart
    /// however wide the bed, which keeps the pair loop's reads in few cache lines
    /// at any N; and the pieces are parts of the bed from left to right.
    /// The order depends on the positions alone, so on no thread count.
    Sorted { x: &'s Disjoint<'a, Vec2>, others: &'s (dyn Fn(&[u32]) + Sync) },
}

/// Put `a` in `order`: a[k] becomes the old a[order[k]].
pub fn permute<T: Copy>(a: &mut [T], order: &[u32]) {
    let old = a.to_vec();
    for (slot, &from) in a.iter_mut().zip(order) {
        *slot = old[from as usize];
    }
}

/// What the displacements since a build say of the list (see [`NeighbourList::check`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Check {
    /// No particle has moved more than skin/2: no pair can be missing.
    Holds,
    /// Too many or too far: build again.
    Stale,
    /// It holds if no fast particle has a contact the list lacks.
    SearchAroundFast,
}

/// Beyond one particle in this many moved more than skin/2, the list is built
/// again rather than searched around each of them at every step: this bounds
/// the search's cost per step at a few percent of a build's. On the Fig. 1
/// hooke bed 8, 16 and 32 gave 1212, 1237 and 1353 builds in 10 cycles (2265
/// without the search), and speeds within the machine's noise. Most of these
/// builds come when more than this share is fast, as the bed moves together:
/// allowed a whole skin and more, the bed still built 1164 times, 1118 of them
/// for this share.
const MAX_FAST_SHARE: usize = 16;

/// The cost of finishing one particle, in particles of a cell walked by the pair
/// loop (measured on the Fig. 1 bed; it only sets where the pieces split).
const PARTICLE_WORK: usize = 3;

impl NeighbourList {
    pub fn new(cutoff: f64, skin: f64) -> NeighbourList {
        NeighbourList {
            cutoff,
            skin,
            pieces: Default::default(),
            crossing: Default::default(),
            builds: 0,
            grid: Grid::default(),
            width: None,
        }
    }

    /// For discs in a container `width` wide: a bed as wide as it likes gets its
    /// grid, and a disc beyond a wall's width from the container is far outside.
    pub fn within(mut self, width: f64) -> NeighbourList {
        self.width = Some(width);
        self
    }

    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        let lists: usize = self
            .pieces
            .iter()
            .map(|h| h.start.capacity() + h.neighbours.capacity() + h.owner.capacity())
            .sum::<usize>()
            + self.grid.cell_start.capacity()
            + self.grid.cell_items.capacity()
            + self.grid.fill.capacity();
        lists * size_of::<u32>()
            + self.pieces.iter().map(|h| h.x_ref.capacity()).sum::<usize>() * size_of::<Vec2>()
            + self.crossing.iter().map(|c| c.capacity()).sum::<usize>() * size_of::<(u32, u32)>()
    }

    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// The list as it was: built from its reference positions (the build is
    /// deterministic and depends on nothing else, so the pair order, and with it
    /// every sum, is the same).
    pub fn restore(&mut self, x_ref: &[Vec2], builds: u64) -> Result<(), GridTooLarge> {
        self.build(x_ref)?;
        self.builds = builds;
        Ok(())
    }

    /// The pieces (see [`Piece`]).
    pub fn pieces(&self) -> &[Piece; PIECES] {
        &self.pieces
    }
    /// The largest j - i listed: how far above itself a particle's contacts reach.
    pub fn reach(&self) -> usize {
        self.pieces.iter().map(|h| h.reach).max().unwrap_or(0)
    }
    /// The pairs listed by the pieces before piece h that reach into it.
    pub fn crossing(&self, h: usize) -> &[(u32, u32)] {
        &self.crossing[h]
    }

    /// Particle i's neighbours (not for hot loops, which walk a piece's own lists).
    pub fn of(&self, i: usize) -> &[u32] {
        self.pieces[self.pieces.partition_point(|h| h.particles.end <= i).min(PIECES - 1)].of(i)
    }

    /// Whether the list may miss a pair closer than the cutoff at `x`: once some
    /// particle has moved more than skin/2 since the last build and
    /// [`NeighbourList::none_missed_around`] cannot show that none is missed.
    pub fn needs_rebuild(&self, x: &[Vec2]) -> bool {
        self.needs_rebuild_by(x, &Team::new(1))
    }

    /// The same decided by `team` (see [`NeighbourList::still_holds_shared`]),
    /// whose members must all agree.
    fn needs_rebuild_by(&self, x: &[Vec2], team: &Team) -> bool {
        let limit = self.displacement_limit2();
        if x.len() != self.pieces[PIECES - 1].particles.end {
            return true;
        }
        let moved: [Vec<(usize, f64)>; PIECES] = self
            .pieces
            .each_ref()
            .map(|h| h.particles.clone().map(|i| (i, (x[i] - h.reference(i)).norm_squared())).collect());
        let fast = moved
            .each_ref()
            .map(|m| m.iter().filter(|m| m.1 > limit).map(|m| m.0 as u32).collect::<Vec<_>>());
        let farthest = moved.iter().flatten().map(|m| m.1).fold(0.0, f64::max);
        let mut held = [true; PIECES];
        let held = Disjoint::new(&mut held);
        let fast = fast.each_ref().map(Vec::as_slice);
        let verdicts = std::sync::Mutex::new(Vec::new());
        team.run(|m| {
            let holds = self.still_holds_shared(x, farthest, fast, &held, m);
            verdicts.lock().expect("no member panicked").push(holds);
        });
        let verdicts = verdicts.into_inner().expect("no member panicked");
        assert!(verdicts.iter().all(|&v| v == verdicts[0]), "the members disagree: {verdicts:?}");
        !verdicts[0]
    }

    /// Whether the list still holds every pair closer than the cutoff at `x`, as
    /// far as the cheap tests can tell (see [`NeighbourList::check`]), decided
    /// alike by every member of a team: each searches around its pieces' `fast`
    /// particles (those that moved more than skin/2), whose neighbours are mostly
    /// its own, so the positions it reads stay in its core's cache; `held` takes
    /// each piece's verdict. When the list is stale, no member is still reading it
    /// or the positions once this returns.
    pub fn still_holds_shared(
        &self,
        x: &[Vec2],
        moved2: f64,
        fast: [&[u32]; PIECES],
        held: &Disjoint<bool>,
        m: &Member,
    ) -> bool {
        match self.check(x.len(), moved2, fast.iter().map(|f| f.len()).sum()) {
            Check::Holds => true,
            Check::Stale => {
                m.sync();
                false
            }
            Check::SearchAroundFast => {
                for h in m.pieces() {
                    let holds = self.none_missed_around(x, fast[h]);
                    // SAFETY: each member writes its pieces' verdicts, read by all
                    // after the barrier.
                    unsafe { held.set(h, holds) };
                    // One miss decides: a member with pieces left unsearched (and
                    // their verdicts stale) has written a false.
                    if !holds {
                        break;
                    }
                }
                m.sync();
                unsafe { held.whole() }.iter().all(|&held| held)
            }
        }
    }

    /// What the list's displacements since its build say of it, for `n`
    /// particles of which `fast` moved more than skin/2 and the farthest moved
    /// sqrt(`moved2`).
    ///
    /// A pair the build left out was at least cutoff + skin apart, so it can
    /// have closed in only if one of its two particles moved more than skin/2:
    /// with none, the list holds. Else each such fast particle's surroundings
    /// can be searched (see [`NeighbourList::none_missed_around`]) while no
    /// particle has moved more than the skin, and while few are fast: the gas of
    /// fast discs thrown above a vibrated bed alone then no longer forces a build.
    fn check(&self, n: usize, moved2: f64, fast: usize) -> Check {
        if moved2 <= self.displacement_limit2() {
            Check::Holds
        } else if moved2 > self.skin * self.skin || fast > n / MAX_FAST_SHARE {
            Check::Stale
        } else {
            Check::SearchAroundFast
        }
    }

    /// Largest squared displacement below which no check is needed.
    pub fn displacement_limit2(&self) -> f64 {
        0.25 * self.skin * self.skin
    }

    /// Whether no particle of `fast` is closer than the cutoff at `x` to one the
    /// list lacks, searching around its present position. While no particle has
    /// moved more than the skin (see [`NeighbourList::check`]), every particle
    /// within the cutoff of a fast one was within cutoff + skin, a cell, of it at
    /// the build, so the build's grid finds it in the nine cells around the fast
    /// particle's.
    fn none_missed_around(&self, x: &[Vec2], fast: &[u32]) -> bool {
        let cutoff2 = self.cutoff * self.cutoff;
        let g = &self.grid;
        let start = |cell: usize| g.cell_start[cell] as usize;
        let missed =
            |i: usize, j: usize| j != i && (x[i] - x[j]).norm_squared() < cutoff2 && !self.lists(i, j);
        fast.iter().all(|&i| {
            let i = i as usize;
            let (cx, cy) = g.cell_xy(&x[i]);
            let rows = cy.saturating_sub(1)..(cy + 2).min(g.rows);
            // A column's three cells are one run of the grid's items.
            (cx.saturating_sub(1)..(cx + 2).min(g.cols)).all(|c| {
                let (first, end) = (c * g.rows + rows.start, c * g.rows + rows.end);
                !g.cell_items[start(first)..start(end)].iter().any(|&j| missed(i, j as usize))
            })
        })
    }

    /// Whether the pair (i, j) is listed (in the list of the lower of the two).
    fn lists(&self, i: usize, j: usize) -> bool {
        self.of(i.min(j)).contains(&(i.max(j) as u32))
    }

    /// The positions at the last build.
    pub fn reference_positions(&self) -> Vec<Vec2> {
        self.pieces.iter().flat_map(|h| h.x_ref.iter().copied()).collect()
    }

    /// Build the list at positions x, on this thread: the team build with a team of one.
    pub fn build(&mut self, x: &[Vec2]) -> Result<(), GridTooLarge> {
        self.build_alone(&Positions::Fixed(x))
    }

    /// Build the list at positions x after putting the particles in cell order
    /// (see [`Positions::Sorted`]), `others` putting their other arrays in the same
    /// order: a run's first steps are then as fast as those after its first build.
    pub fn build_sorted(
        &mut self,
        x: &mut [Vec2],
        others: &(dyn Fn(&[u32]) + Sync),
    ) -> Result<(), GridTooLarge> {
        self.build_alone(&Positions::Sorted { x: &Disjoint::new(x), others })
    }

    fn build_alone(&mut self, x: &Positions) -> Result<(), GridTooLarge> {
        let mut binned = Ok(());
        let (list, slot) = (Phased::new(self), Phased::new(&mut binned));
        Team::new(1).run(|m| NeighbourList::build_shared(&list, &slot, x, m))
    }

    /// The same build shared by a team: the leader bins (and reorders, when the
    /// positions may be sorted) and splits, each member lists its pieces, then
    /// finds their crossing pairs in the lists of the pieces before them. `binned` is a slot
    /// for the leader's outcome.
    pub fn build_shared(
        list: &Phased<NeighbourList>,
        binned: &Phased<Result<(), GridTooLarge>>,
        x: &Positions,
        m: &Member,
    ) -> Result<(), GridTooLarge> {
        // SAFETY (all of x's uses): the leader alone writes the positions, in its
        // phase; from the barrier on they are only read until the next step.
        let read = || match x {
            Positions::Fixed(x) => *x,
            Positions::Sorted { x, .. } => unsafe { x.whole() },
        };
        if m.leads() {
            // SAFETY: the leader alone touches the list and the slot in this phase.
            unsafe {
                let l = list.get_mut();
                let outcome = l.bin(read());
                if outcome.is_ok() {
                    if let Positions::Sorted { x, others } = x {
                        let order = l.grid.cell_items.clone();
                        permute(x.part(0..order.len()), &order);
                        others(&order);
                        l.grid.in_cell_order(&order);
                    }
                    l.split();
                    l.builds += 1;
                }
                *binned.get_mut() = outcome;
            }
        }
        m.sync();
        // SAFETY: read by all until the leader's next bin, many barriers on.
        unsafe { binned.get() }.clone()?;
        let x = read();
        let p = list.as_ptr();
        for h in m.pieces() {
            // SAFETY: the grid is only read; piece h's lists are this member's.
            unsafe { (*p).grid.search(x, &mut (*p).pieces[h]) };
        }
        m.sync();
        for h in m.pieces() {
            // SAFETY: the lists are only read from here to the next build; piece h's
            // crossing pairs are this member's.
            unsafe {
                let (pieces, crossing) = (&(*p).pieces, &mut (*p).crossing[h]);
                crossing.clear();
                for before in &pieces[..h] {
                    find_crossing(before, &pieces[h].particles, crossing);
                }
            }
        }
        // The force pass takes pieces as they come free: any member may read any
        // piece's crossing pairs.
        m.sync();
        Ok(())
    }

    /// Sort the particles into the cell grid (a counting sort, stable in index order).
    fn bin(&mut self, x: &[Vec2]) -> Result<(), GridTooLarge> {
        let n = x.len();
        let reach = self.cutoff + self.skin;
        let (mut lo, mut hi) =
            (Vec2::new(f64::INFINITY, f64::INFINITY), Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY));
        for (index, p) in x.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite()) {
                return Err(GridTooLarge { index, x: p.x, y: p.y, cells: f64::INFINITY });
            }
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        if n == 0 {
            lo = Vec2::zeros();
            hi = Vec2::zeros();
        }
        let span = hi - lo;
        let cols_f = (span.x / reach).floor().max(1.0);
        let rows_f = (span.y / reach).floor().max(1.0);
        let cells_f = cols_f * rows_f;
        // A container wider than its discs need gets MAX_CELLS_PER_PARTICLE rows
        // over its width; no disc may be a width beyond its walls.
        let (container_cols, inside) = match self.width {
            Some(w) => ((3.0 * w / reach).floor(), lo.x > -w && hi.x < 2.0 * w),
            None => (0.0, true),
        };
        let max_cells =
            ((MAX_CELLS_PER_PARTICLE * n + 4096) as f64).max(MAX_CELLS_PER_PARTICLE as f64 * container_cols);
        if !(cells_f <= max_cells) || !inside {
            let index = flown_off(x, self.width.map_or(0.0, |w| w / 2.0));
            let p = x[index];
            return Err(GridTooLarge { index, x: p.x, y: p.y, cells: cells_f });
        }
        let g = &mut self.grid;
        g.lo = lo;
        g.cols = cols_f as usize;
        g.rows = rows_f as usize;
        g.inv = Vec2::new(cols_f / span.x.max(f64::MIN_POSITIVE), rows_f / span.y.max(f64::MIN_POSITIVE));
        g.reach2 = reach * reach;
        let cells = g.cols * g.rows;

        // Counting sort of particles into cells.
        g.cell_start.clear();
        g.cell_start.resize(cells + 1, 0);
        g.cell_of.clear();
        for p in x {
            let c = g.cell(p);
            g.cell_of.push(c as u32);
            g.cell_start[c + 1] += 1;
        }
        // The running sum in a register: summed in place, each cell waited on
        // the store of the one before (a fifth of a build's binning).
        let mut total = 0;
        for start in &mut g.cell_start[1..] {
            total += *start;
            *start = total;
        }
        g.cell_items.clear();
        g.cell_items.resize(n, 0);
        g.fill.clear();
        g.fill.extend_from_slice(&g.cell_start);
        for (i, &c) in g.cell_of.iter().enumerate() {
            let c = c as usize;
            g.cell_items[g.fill[c] as usize] = i as u32;
            g.fill[c] += 1;
        }
        g.in_order = g.cell_items.iter().enumerate().all(|(k, &i)| i as usize == k);
        Ok(())
    }

    /// Split the particles, in their order, into pieces of the estimated work's
    /// `SHARES`: a particle's pair work grows with the particles of its cell (`fill` holds
    /// each cell's end after binning, so its count is fill - start), plus a fixed
    /// cost of finishing it.
    fn split(&mut self) {
        let g = &self.grid;
        let n = g.cell_of.len();
        let weight = |c: &u32| (g.fill[*c as usize] - g.cell_start[*c as usize]) as usize + PARTICLE_WORK;
        let total: usize = g.cell_of.iter().map(weight).sum();
        let all: usize = SHARES.iter().sum();
        // Piece h ends at the first particle where the work done reaches the
        // shares of pieces 0..=h.
        let (mut start, mut done, mut i) = (0, 0, 0);
        for h in 0..PIECES {
            let share: usize = SHARES[..=h].iter().sum();
            while i < n && done * all < total * share {
                done += weight(&g.cell_of[i]);
                i += 1;
            }
            let end = if h + 1 == PIECES { n } else { i };
            self.pieces[h].particles = start..end;
            start = end;
        }
    }

    /// Contacts (pairs closer than the cutoff) of every particle.
    pub fn contact_counts(&self, x: &[Vec2]) -> Vec<usize> {
        let c2 = self.cutoff * self.cutoff;
        let mut counts = vec![0; x.len()];
        for i in 0..x.len() {
            for &j in self.of(i) {
                if (x[i] - x[j as usize]).norm_squared() < c2 {
                    counts[i] += 1;
                    counts[j as usize] += 1;
                }
            }
        }
        counts
    }

    /// Brute force check: the first pair closer than the cutoff that the list lacks.
    pub fn missing_pair(&self, x: &[Vec2]) -> Option<(usize, usize)> {
        let c2 = self.cutoff * self.cutoff;
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                if (x[i] - x[j]).norm_squared() < c2
                    && !self.of(i).contains(&(j as u32))
                    && !self.of(j).contains(&(i as u32))
                {
                    return Some((i, j));
                }
            }
        }
        None
    }
}

/// The particle that flew off: of the four extremes (least and greatest x and
/// y), the one standing farthest from the particle next to it in that
/// coordinate. A bed's median point would not do: with two discs it is one of
/// them, and in a bed wider than it is tall a disc flown up is nearer to it
/// than the bed's own edges. Gaps alike (two discs) go to the one farther from
/// the container's middle (`centre_x`) and its bottom line.
fn flown_off(x: &[Vec2], centre_x: f64) -> usize {
    let mut best: Option<(f64, f64, usize)> = None;
    for axis in [0, 1] {
        let at = |i: usize| if axis == 0 { x[i].x } else { x[i].y };
        let mut order: Vec<usize> = (0..x.len()).collect();
        order.sort_by(|&a, &b| at(a).total_cmp(&at(b)));
        let ends =
            [(order[0], order.get(1)), (order[x.len() - 1], x.len().checked_sub(2).map(|k| &order[k]))];
        for (end, next) in ends {
            let gap = next.map_or(0.0, |&k| (at(end) - at(k)).abs());
            let away = if axis == 0 { (at(end) - centre_x).abs() } else { at(end).abs() };
            if best.is_none_or(|(g, a, _)| gap > g || (gap == g && away > a)) {
                best = Some((gap, away, end));
            }
        }
    }
    best.map_or(0, |(_, _, i)| i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_state(n: usize, w: f64, h: f64, seed: u64) -> Vec<Vec2> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| Vec2::new(rng.random::<f64>() * w, rng.random::<f64>() * h)).collect()
    }

    /// Every pair within the cutoff is listed, each pair exactly once, in the list
    /// of its lower particle, and only pairs within cutoff + skin are listed.
    fn assert_exact(nl: &NeighbourList, x: &[Vec2]) {
        assert_eq!(nl.missing_pair(x), None);
        let reach = nl.cutoff + nl.skin;
        let mut seen = std::collections::HashSet::new();
        for i in 0..x.len() {
            for &j in nl.of(i) {
                assert!((x[i] - x[j as usize]).norm() < reach);
                assert!(j as usize > i, "pair ({i}, {j}) in the list of its upper particle");
                assert!(seen.insert((i.min(j as usize), i.max(j as usize))), "pair ({i}, {j}) listed twice");
            }
        }
    }

    /// Positions in cell order take the run-by-run search: it lists exactly what
    /// the cell-by-cell search lists, in the same order.
    #[test]
    fn a_state_in_cell_order_lists_the_same_pairs_in_the_same_order() {
        let x = random_state(1500, 40.0, 25.0, 5);
        let mut sorted = NeighbourList::new(1.122, 0.3);
        let mut xs = x.clone();
        let mut binned = Ok(());
        let (list, slot) = (Phased::new(&mut sorted), Phased::new(&mut binned));
        let view = Disjoint::new(&mut xs);
        let none = |_: &[u32]| {};
        let positions = Positions::Sorted { x: &view, others: &none };
        Team::new(1).run(|m| NeighbourList::build_shared(&list, &slot, &positions, m)).unwrap();
        assert!(sorted.grid.in_order);
        assert_exact(&sorted, &xs);
        let mut general = NeighbourList::new(1.122, 0.3);
        general.bin(&xs).unwrap();
        general.grid.in_order = false;
        general.split();
        for h in 0..PIECES {
            general.grid.search(&xs, &mut general.pieces[h]);
        }
        assert_eq!(general.pieces(), sorted.pieces());
    }

    #[test]
    fn random_states_match_brute_force() {
        for (seed, (n, w, h)) in
            [(400, 30.0, 30.0), (1000, 20.0, 5.0), (50, 3.0, 200.0), (1, 1.0, 1.0)].into_iter().enumerate()
        {
            let x = random_state(n, w, h, seed as u64);
            let mut nl = NeighbourList::new(1.122, 0.3);
            nl.build(&x).unwrap();
            assert_exact(&nl, &x);
        }
    }

    /// The pieces cover every particle once, in order, each with about its share
    /// of the list, and a piece's crossing pairs are exactly the listed pairs of
    /// the particles before it that reach into it.
    #[test]
    fn pieces_split_the_particles_and_list_every_crossing_pair() {
        // Layered like a bed: particle order follows height.
        let mut x = random_state(1500, 40.0, 25.0, 11);
        x.sort_by(|a, b| a.y.total_cmp(&b.y));
        let mut nl = NeighbourList::new(1.122, 0.3);
        nl.build(&x).unwrap();
        let pieces = nl.pieces().clone();
        let ends: Vec<usize> = pieces.iter().map(|p| p.particles.end).collect();
        let starts: Vec<usize> = pieces.iter().map(|p| p.particles.start).collect();
        assert_eq!(starts[0], 0);
        assert_eq!(starts[1..], ends[..PIECES - 1]);
        assert_eq!(ends[PIECES - 1], x.len());
        // The build shared by a team of two makes the same list.
        let mut shared = NeighbourList::new(1.122, 0.3);
        let mut binned = Ok(());
        let (list, slot) = (Phased::new(&mut shared), Phased::new(&mut binned));
        crate::sim::team::Team::new(2)
            .run(|m| NeighbourList::build_shared(&list, &slot, &Positions::Fixed(&x), m))
            .unwrap();
        assert_eq!(shared.pieces(), nl.pieces());
        assert_eq!(shared.crossing, nl.crossing);
        assert_eq!(shared.builds(), 1);
        // Each piece's entries are its share of all, within a tenth of all (the
        // split also counts a fixed cost per particle).
        let entries = |r: &std::ops::Range<usize>| r.clone().map(|i| nl.of(i).len()).sum::<usize>();
        let total = entries(&(0..x.len())) as f64;
        let all: usize = SHARES.iter().sum();
        for (piece, share) in pieces.iter().zip(SHARES) {
            let off = entries(&piece.particles) as f64 / total - share as f64 / all as f64;
            assert!(off.abs() < 0.1, "{:?} holds {off:+.3} of the list beyond its share", piece.particles);
        }
        for (h, me) in pieces.iter().enumerate() {
            let expected: Vec<(u32, u32)> = (0..me.particles.start)
                .flat_map(|i| {
                    nl.of(i)
                        .iter()
                        .filter(|&&j| me.particles.contains(&(j as usize)))
                        .map(move |&j| (i as u32, j))
                })
                .collect();
            // Lists are ascending: only the pieces above the first are reached.
            assert_eq!(expected.is_empty(), h == 0);
            assert_eq!(nl.crossing(h), expected);
        }
    }

    #[test]
    fn packed_states_match_brute_force() {
        // A compressed triangular packing, pairs at 0.9 d, jittered; plus one particle
        // exactly on a cell boundary.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut x = Vec::new();
        for row in 0..20 {
            for col in 0..40 {
                let off = if row % 2 == 0 { 0.0 } else { 0.45 };
                x.push(Vec2::new(
                    col as f64 * 0.9 + off + 1e-3 * rng.random::<f64>(),
                    row as f64 * 0.9 * 0.866 + 1e-3 * rng.random::<f64>(),
                ));
            }
        }
        x.push(Vec2::new(1.422, 1.422));
        let mut nl = NeighbourList::new(1.122, 0.3);
        nl.build(&x).unwrap();
        assert_exact(&nl, &x);
        // Interior particles of a triangular packing at 0.9 d have 6 contacts within 1.122.
        let mut full = NeighbourList::new(1.122, 0.3);
        full.build(&x).unwrap();
        let six = full.contact_counts(&x).iter().filter(|&&c| c == 6).count();
        assert!(six > 600, "{six}");
    }

    /// Particles moved by more than skin/2 (so the skin alone would call for a
    /// build): the list is built again exactly when it misses a pair, by brute
    /// force, and a pair that two moves close from beyond cutoff + skin is caught.
    #[test]
    fn fast_particles_are_searched_around_and_a_missed_pair_forces_a_build() {
        let (cutoff, skin) = (1.0, 0.4);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut kept = 0;
        for seed in 0..100 {
            let x0 = random_state(400, 20.0, 20.0, seed);
            let mut nl = NeighbourList::new(cutoff, skin);
            nl.build(&x0).unwrap();
            // Every particle moves up to skin/2, three of them up to a whole skin.
            let mut x1: Vec<Vec2> = x0
                .iter()
                .map(|p| {
                    let a = rng.random::<f64>() * std::f64::consts::TAU;
                    p + 0.5 * skin * rng.random::<f64>() * Vec2::new(a.cos(), a.sin())
                })
                .collect();
            for _ in 0..3 {
                let (k, a) = (rng.random_range(0..x1.len()), rng.random::<f64>() * std::f64::consts::TAU);
                x1[k] = x0[k] + skin * (0.5 + 0.5 * rng.random::<f64>()) * Vec2::new(a.cos(), a.sin());
            }
            let moved = (0..x1.len()).map(|k| (x1[k] - x0[k]).norm_squared()).fold(0.0, f64::max);
            assert!(moved > nl.displacement_limit2());
            assert_eq!(nl.needs_rebuild(&x1), nl.missing_pair(&x1).is_some(), "seed {seed}");
            assert_eq!(
                nl.needs_rebuild_by(&x1, &Team::new(2)),
                nl.needs_rebuild(&x1),
                "seed {seed}, two threads"
            );
            kept += usize::from(!nl.needs_rebuild(&x1));
        }
        assert!(kept > 50, "only {kept} of 100 lists kept");

        // Two discs just beyond cutoff + skin, one moving 0.9 skin towards the
        // other and that one 0.45 skin back: they touch, unlisted, and must build.
        let mut x0 = random_state(400, 20.0, 20.0, 1);
        let (a, b) = (Vec2::new(8.0, 10.0), Vec2::new(8.0 + cutoff + skin + 0.01, 10.0));
        x0.retain(|p| (p - a).norm() > 2.0 && (p - b).norm() > 2.0);
        x0.extend([a, b]);
        let n = x0.len();
        let mut nl = NeighbourList::new(cutoff, skin);
        nl.build(&x0).unwrap();
        let mut x1 = x0.clone();
        x1[n - 2].x += 0.9 * skin;
        x1[n - 1].x -= 0.45 * skin;
        assert_eq!(nl.missing_pair(&x1), Some((n - 2, n - 1)));
        assert!(nl.needs_rebuild(&x1));
        // They are in the last piece: a team of two finds them too.
        assert!(nl.pieces[PIECES - 1].particles.contains(&(n - 2)));
        assert!(nl.needs_rebuild_by(&x1, &Team::new(2)));
        // A disc moved a whole skin, or too many discs moved more than skin/2, always build.
        let mut far = x0.clone();
        far[0].x += 1.01 * skin;
        assert!(nl.needs_rebuild(&far));
        let step = |k: usize| if k.is_multiple_of(8) { 0.51 * skin } else { 0.0 };
        let many: Vec<Vec2> = x0.iter().enumerate().map(|(k, p)| p + Vec2::new(0.0, step(k))).collect();
        assert!(nl.needs_rebuild(&many));
    }

    #[test]
    fn moving_less_than_half_skin_keeps_the_list_valid() {
        let x0 = random_state(500, 25.0, 25.0, 3);
        let mut nl = NeighbourList::new(1.0, 0.4);
        nl.build(&x0).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        // Random moves of at most skin/2 each: the list must still contain every close pair.
        let x1: Vec<Vec2> = x0
            .iter()
            .map(|p| {
                let a = rng.random::<f64>() * std::f64::consts::TAU;
                p + 0.199 * Vec2::new(a.cos(), a.sin())
            })
            .collect();
        assert!(!nl.needs_rebuild(&x1));
        assert_eq!(nl.missing_pair(&x1), None);
        // One particle moved a little more than skin/2 is searched around: it
        // forces a build only where it closed in on a pair the list lacks.
        let mut x2 = x1.clone();
        x2[17] = x0[17] + Vec2::new(0.201, 0.0);
        assert_eq!(nl.needs_rebuild(&x2), nl.missing_pair(&x2).is_some());
    }

    #[test]
    fn a_particle_far_above_the_bed_is_an_error_not_an_allocation() {
        let mut x = random_state(100, 10.0, 3.0, 5);
        x[42].y = 1e12;
        let err = NeighbourList::new(1.0, 0.3).build(&x).unwrap_err();
        assert_eq!(err.index, 42);
        x[42].y = f64::NAN;
        assert!(NeighbourList::new(1.0, 0.3).build(&x).is_err());
        // Sideways, beyond a wall's width from a container: that disc is named,
        // not the one highest above the median.
        x[42].y = 1.0;
        x[7] = Vec2::new(-4e5, 2.0);
        x[9].y = 4.0;
        let err = NeighbourList::new(1.0, 0.3).within(10.0).build(&x).unwrap_err();
        assert_eq!(err.index, 7);
        // Two discs, one of them far up: the far one, not its companion.
        let two = [Vec2::new(5.0, 1e300), Vec2::new(10.0, 1.0)];
        assert_eq!(NeighbourList::new(1.0, 0.3).within(20.0).build(&two).unwrap_err().index, 0);
        let two = [Vec2::new(5.0, 1.0), Vec2::new(10.0, -1e300)];
        assert_eq!(NeighbourList::new(1.0, 0.3).within(20.0).build(&two).unwrap_err().index, 1);
        // A wide bed with one disc flown up: that disc, not the bed's far edge.
        let mut wide: Vec<Vec2> =
            (0..2000).map(|i| Vec2::new(0.5 + 5.0 * i as f64, 0.5 + (i % 3) as f64)).collect();
        wide[1234].y = 3e3;
        assert_eq!(NeighbourList::new(1.0, 0.3).within(1e4).build(&wide).unwrap_err().index, 1234);
        // A wide, sparse bed inside its container is a bed.
        let wide: Vec<Vec2> = (0..10).map(|i| Vec2::new(0.5 + 2000.0 * i as f64, 0.5)).collect();
        assert!(NeighbourList::new(1.0, 0.3).build(&wide).is_err(), "without the width the grid is capped");
        assert!(NeighbourList::new(1.0, 0.3).within(20000.0).build(&wide).is_ok());
    }

    #[test]
    fn checker_detects_a_missing_pair() {
        // Prove the brute-force check can fail: build, then move two particles together
        // by more than the skin without rebuilding.
        let mut x = vec![Vec2::new(0.0, 0.0), Vec2::new(5.0, 0.0), Vec2::new(10.0, 0.0)];
        let mut nl = NeighbourList::new(1.0, 0.3);
        nl.build(&x).unwrap();
        x[1] = Vec2::new(0.5, 0.0);
        assert_eq!(nl.missing_pair(&x), Some((0, 1)));
        assert!(nl.needs_rebuild(&x));
    }
}
