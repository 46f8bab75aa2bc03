//! Neighbour search: a Verlet list (range + skin) built from a cell grid, so the
//! cost of a build is linear in N. The list is a half list: each pair appears
//! once, in the list of one of its two particles.
//!
//! The list stays valid while no particle has moved more than skin/2 since the
//! build: then no pair can have closed in by more than the skin.

use crate::Vec2;
use crate::force::CHUNK;
use rayon::prelude::*;

/// Largest grid a build may allocate, in cells per particle (plus a constant).
/// A grid beyond this means a particle has flown far from the bed.
const MAX_CELLS_PER_PARTICLE: usize = 64;

#[derive(Debug, thiserror::Error)]
#[error("particle {index} at ({x:.6e}, {y:.6e}) is far outside the bed or not finite (a cell grid over it would need {cells:.3e} cells)")]
pub struct GridTooLarge {
    pub index: usize,
    pub x: f64,
    pub y: f64,
    pub cells: f64,
}

pub struct NeighbourList {
    cutoff: f64,
    skin: f64,
    /// Neighbours of particle i are `neighbours[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    neighbours: Vec<u32>,
    /// Positions at the last build.
    x_ref: Vec<Vec2>,
    builds: u64,
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
    fill: Vec<u32>,
}

impl NeighbourList {
    pub fn new(cutoff: f64, skin: f64) -> NeighbourList {
        NeighbourList {
            cutoff,
            skin,
            start: vec![0],
            neighbours: Vec::new(),
            x_ref: Vec::new(),
            builds: 0,
            cell_start: Vec::new(),
            cell_items: Vec::new(),
            fill: Vec::new(),
        }
    }

    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        (self.start.capacity() + self.neighbours.capacity() + self.cell_start.capacity() + self.cell_items.capacity()) * size_of::<u32>()
            + self.x_ref.capacity() * size_of::<Vec2>()
    }

    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// The list as it was: built from its reference positions (the build is
    /// deterministic, so the pair order, and with it every sum, is the same).
    pub fn restore(&mut self, x_ref: &[Vec2], builds: u64) -> Result<(), GridTooLarge> {
        self.build(x_ref)?;
        self.builds = builds;
        Ok(())
    }

    #[inline(always)]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.neighbours[self.start[i] as usize..self.start[i + 1] as usize]
    }

    /// True once some particle has moved more than skin/2 since the last build.
    pub fn needs_rebuild(&self, x: &[Vec2]) -> bool {
        let limit = 0.25 * self.skin * self.skin;
        x.len() != self.x_ref.len() || x.iter().zip(&self.x_ref).any(|(a, b)| (a - b).norm_squared() > limit)
    }

    /// Largest squared displacement allowed before a rebuild.
    pub fn displacement_limit2(&self) -> f64 {
        0.25 * self.skin * self.skin
    }
    pub fn reference(&self) -> &[Vec2] {
        &self.x_ref
    }

    pub fn build(&mut self, x: &[Vec2]) -> Result<(), GridTooLarge> {
        let n = x.len();
        let reach = self.cutoff + self.skin;
        let reach2 = reach * reach;
        let (mut lo, mut hi) = (Vec2::new(f64::INFINITY, f64::INFINITY), Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY));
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
        let max_cells = (MAX_CELLS_PER_PARTICLE * n + 4096) as f64;
        if !(cells_f <= max_cells) {
            // Name the particle farthest from the median height: the one that flew off.
            let mut ys: Vec<f64> = x.iter().map(|p| p.y).collect();
            ys.sort_by(f64::total_cmp);
            let mid = ys[n / 2];
            let (index, p) = x.iter().enumerate().max_by(|a, b| (a.1.y - mid).abs().total_cmp(&(b.1.y - mid).abs())).unwrap();
            return Err(GridTooLarge { index, x: p.x, y: p.y, cells: cells_f });
        }
        let (cols, rows) = (cols_f as usize, rows_f as usize);
        let inv = Vec2::new(cols_f / span.x.max(f64::MIN_POSITIVE), rows_f / span.y.max(f64::MIN_POSITIVE));
        let cell_of = |p: &Vec2| -> (usize, usize) {
            let cx = (((p.x - lo.x) * inv.x) as usize).min(cols - 1);
            let cy = (((p.y - lo.y) * inv.y) as usize).min(rows - 1);
            (cx, cy)
        };

        // Counting sort of particles into cells.
        self.cell_start.clear();
        self.cell_start.resize(cols * rows + 1, 0);
        for p in x {
            let (cx, cy) = cell_of(p);
            self.cell_start[cy * cols + cx + 1] += 1;
        }
        for c in 0..cols * rows {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.cell_items.clear();
        self.cell_items.resize(n, 0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.cell_start);
        for (i, p) in x.iter().enumerate() {
            let (cx, cy) = cell_of(p);
            let c = cy * cols + cx;
            self.cell_items[self.fill[c] as usize] = i as u32;
            self.fill[c] += 1;
        }

        // Each chunk of particles finds its neighbours on its own; the chunks' lists
        // are joined in order, so the list is the same for any number of threads.
        let (cell_start, cell_items) = (&self.cell_start, &self.cell_items);
        let parts: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let (mut found, mut ends) = (Vec::with_capacity(12 * CHUNK), Vec::with_capacity(CHUNK));
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let p = &x[i];
                    let (cx, cy) = cell_of(p);
                    // Half the stencil: later particles of i's own cell, then the
                    // cells E, NE, N, NW. Each pair is met exactly once.
                    let own = cy * cols + cx;
                    let own_items = &cell_items[cell_start[own] as usize..cell_start[own + 1] as usize];
                    let after = own_items.iter().position(|&j| j as usize == i).map_or(own_items.len(), |k| k + 1);
                    let mut scan = |cell: usize, from: usize| {
                        for &j in &cell_items[cell_start[cell] as usize + from..cell_start[cell + 1] as usize] {
                            if (p - x[j as usize]).norm_squared() < reach2 {
                                found.push(j);
                            }
                        }
                    };
                    scan(own, after);
                    if cx + 1 < cols {
                        scan(own + 1, 0);
                    }
                    if cy + 1 < rows {
                        for nx in cx.saturating_sub(1)..(cx + 2).min(cols) {
                            scan((cy + 1) * cols + nx, 0);
                        }
                    }
                    ends.push(found.len() as u32);
                }
                (found, ends)
            })
            .collect();
        self.start.clear();
        self.start.reserve(n + 1);
        self.start.push(0);
        self.neighbours.clear();
        for (found, ends) in parts {
            let base = self.neighbours.len() as u32;
            self.start.extend(ends.iter().map(|e| base + e));
            self.neighbours.extend_from_slice(&found);
        }
        self.x_ref.clear();
        self.x_ref.extend_from_slice(x);
        self.builds += 1;
        Ok(())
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
                if (x[i] - x[j]).norm_squared() < c2 && !self.of(i).contains(&(j as u32)) && !self.of(j).contains(&(i as u32)) {
                    return Some((i, j));
                }
            }
        }
        None
    }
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

    /// Every pair within the cutoff is listed, each pair exactly once, and only
    /// pairs within cutoff + skin are listed.
    fn assert_exact(nl: &NeighbourList, x: &[Vec2]) {
        assert_eq!(nl.missing_pair(x), None);
        let reach = nl.cutoff + nl.skin;
        let mut seen = std::collections::HashSet::new();
        for i in 0..x.len() {
            for &j in nl.of(i) {
                assert!((x[i] - x[j as usize]).norm() < reach);
                assert!(j as usize != i);
                assert!(seen.insert((i.min(j as usize), i.max(j as usize))), "pair ({i}, {j}) listed twice");
            }
        }
    }

    #[test]
    fn random_states_match_brute_force() {
        for (seed, (n, w, h)) in [(400, 30.0, 30.0), (1000, 20.0, 5.0), (50, 3.0, 200.0), (1, 1.0, 1.0)].into_iter().enumerate() {
            let x = random_state(n, w, h, seed as u64);
            let mut nl = NeighbourList::new(1.122, 0.3);
            nl.build(&x).unwrap();
            assert_exact(&nl, &x);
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
                x.push(Vec2::new(col as f64 * 0.9 + off + 1e-3 * rng.random::<f64>(), row as f64 * 0.9 * 0.866 + 1e-3 * rng.random::<f64>()));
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
        // One particle moved a little more than skin/2 triggers a rebuild.
        let mut x2 = x1.clone();
        x2[17] = x0[17] + Vec2::new(0.201, 0.0);
        assert!(nl.needs_rebuild(&x2));
    }

    #[test]
    fn a_particle_far_above_the_bed_is_an_error_not_an_allocation() {
        let mut x = random_state(100, 10.0, 3.0, 5);
        x[42].y = 1e12;
        let err = NeighbourList::new(1.0, 0.3).build(&x).unwrap_err();
        assert_eq!(err.index, 42);
        x[42].y = f64::NAN;
        assert!(NeighbourList::new(1.0, 0.3).build(&x).is_err());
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
