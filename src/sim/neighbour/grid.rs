//! The cell grid of a build: particles sorted into cells of at least the
//! list's reach, and the search of each piece's lists through it.

use super::permute;
use super::piece::Piece;
use crate::Vec2;

/// The cell grid of a build: particles sorted into square-ish cells of at
/// least the list's reach.
#[derive(Default)]
pub(super) struct Grid {
    pub(super) lo: Vec2,
    pub(super) inv: Vec2,
    pub(super) cols: usize,
    pub(super) rows: usize,
    pub(super) reach2: f64,
    pub(super) cell_start: Vec<u32>,
    pub(super) cell_items: Vec<u32>,
    pub(super) fill: Vec<u32>,
    /// Each particle's cell.
    pub(super) cell_of: Vec<u32>,
    /// Whether the particles are in cell order (`cell_items` is 0, 1, 2, ...):
    /// then a column's cells hold one run of consecutive particles.
    pub(super) in_order: bool,
}

impl Grid {
    /// The grid of the same positions after the particles were put in `order`
    /// (its own cell order): particle k is the old order[k].
    pub(super) fn in_cell_order(&mut self, order: &[u32]) {
        permute(&mut self.cell_of, order);
        for (k, item) in self.cell_items.iter_mut().enumerate() {
            *item = k as u32;
        }
        self.in_order = true;
    }

    #[inline(always)]
    pub(super) fn cell_xy(&self, p: &Vec2) -> (usize, usize) {
        let cx = (((p.x - self.lo.x) * self.inv.x) as usize).min(self.cols - 1);
        let cy = (((p.y - self.lo.y) * self.inv.y) as usize).min(self.rows - 1);
        (cx, cy)
    }
    #[inline(always)]
    pub(super) fn cell(&self, p: &Vec2) -> usize {
        let (cx, cy) = self.cell_xy(p);
        cx * self.rows + cy
    }

    /// The lists of the piece's particles, and their reference positions.
    pub(super) fn search(&self, x: &[Vec2], piece: &mut Piece) {
        let (cols, rows) = (self.cols, self.rows);
        let (cell_start, cell_items) = (&self.cell_start, &self.cell_items);
        let start = |cell: usize| cell_start[cell] as usize;
        let items = |cell: usize| &cell_items[start(cell)..start(cell + 1)];
        // Entries are written by index into lists made roomy enough for each
        // particle's candidates as it comes (growing only when they are not),
        // and cut to their length at the end.
        let mut lists = Entries::take(piece);
        piece.start.clear();
        piece.start.push(0);
        piece.reach = 0;
        for i in piece.particles.clone() {
            let p = &x[i];
            let (cx, cy) = self.cell_xy(p);
            let first = lists.len;
            if self.in_order {
                // The same stencil as below, where the particles are in cell order:
                // i's own cell after i and the N cell are one run of particles, the
                // SE, E and NE cells another, so no cell needs looking up.
                let own = cx * rows + cy;
                let up = i + 1..start(own + 1 + usize::from(cy + 1 < rows));
                let east = if cx + 1 < cols {
                    start((cx + 1) * rows + cy.saturating_sub(1))..start((cx + 1) * rows + (cy + 2).min(rows))
                } else {
                    0..0
                };
                lists.room(up.len() + east.len());
                // Two runs, two loops: one chained loop asks at every step which run it is in.
                for run in [up, east] {
                    for j in run {
                        lists.offer(i, j as u32, (p - x[j]).norm_squared() < self.reach2);
                    }
                }
            } else {
                // The nine cells around i's in index order, keeping only particles
                // above i: each pair is met once, in the list of its lower particle
                // (which the force pass relies on). In space order the cells before
                // i's hold none above it and are skipped whole, leaving i's own cell,
                // N, SE, E and NE: the classic half stencil.
                let (mut cells, mut found, mut candidates) = ([0usize; 9], 0, 0);
                for c in cx.saturating_sub(1)..(cx + 2).min(cols) {
                    for cell in c * rows + cy.saturating_sub(1)..c * rows + (cy + 2).min(rows) {
                        let these = items(cell);
                        if these.last().is_some_and(|&j| j as usize > i) {
                            cells[found] = cell;
                            found += 1;
                            candidates += these.len();
                        }
                    }
                }
                lists.room(candidates);
                for &cell in &cells[..found] {
                    for &j in items(cell) {
                        let near = (j as usize > i) & ((p - x[j as usize]).norm_squared() < self.reach2);
                        lists.offer(i, j, near);
                    }
                }
            }
            piece.start.push(lists.len as u32);
            // In cell order a list is ascending and its last entry reaches farthest;
            // in any other order its cells' particles interleave.
            let far = lists.neighbours[first..lists.len].iter().max();
            piece.reach = piece.reach.max(far.map_or(0, |&j| j as usize - i));
        }
        lists.put(piece);
        piece.x_ref.clear();
        piece.x_ref.extend_from_slice(&x[piece.particles.clone()]);
    }
}

/// A piece's lists while a build writes them (see [`Grid::search`]).
pub(super) struct Entries {
    pub(super) neighbours: Vec<u32>,
    pub(super) owner: Vec<u32>,
    pub(super) len: usize,
}

impl Entries {
    /// The piece's list arrays, at the length of their room.
    pub(super) fn take(piece: &mut Piece) -> Entries {
        let (mut neighbours, mut owner) =
            (std::mem::take(&mut piece.neighbours), std::mem::take(&mut piece.owner));
        neighbours.resize(neighbours.capacity(), 0);
        owner.resize(owner.capacity(), 0);
        Entries { neighbours, owner, len: 0 }
    }
    /// Room for `candidates` more entries.
    #[inline(always)]
    pub(super) fn room(&mut self, candidates: usize) {
        let need = self.len + candidates;
        if self.neighbours.len() < need {
            let grown = need.max(2 * self.neighbours.len());
            self.neighbours.resize(grown, 0);
            self.owner.resize(grown, 0);
        }
    }
    /// Write i's candidate j, and keep it if `near`: no branch on whether it is,
    /// a coin toss the predictor loses.
    #[inline(always)]
    pub(super) fn offer(&mut self, i: usize, j: u32, near: bool) {
        self.neighbours[self.len] = j;
        self.owner[self.len] = i as u32;
        self.len += usize::from(near);
    }
    pub(super) fn put(mut self, piece: &mut Piece) {
        self.neighbours.truncate(self.len);
        self.owner.truncate(self.len);
        (piece.neighbours, piece.owner) = (self.neighbours, self.owner);
    }
}
