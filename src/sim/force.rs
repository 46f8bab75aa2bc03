//! Forces on every particle: pairs (Eqs. 1-4 or 10), the three walls (the same
//! laws with r the centre-to-wall distance and the velocity relative to the
//! wall), and the uniform body force of the frame.
//!
//! Each particle's force is kept split by cause, because the energy ledger needs
//! the work of each cause separately (see `sim::ledger`). A step is split
//! into four pieces of the particles (see `neighbour::Piece`), each summed in
//! list order whichever thread takes it, so the result does not depend on the
//! number of threads.

use crate::Vec2;
use crate::physics::M;
use crate::physics::container::WallsAt;
use crate::physics::dissipation::Dissipation;
use crate::physics::law::ContactLaw;
use crate::physics::real::V2;
use crate::sim::neighbour::NeighbourList;
use crate::sim::team::{Member, Team};

mod drift;
#[cfg(target_arch = "x86_64")]
mod lanes;
mod pairs;
mod piece;
mod powers;
mod touching;
mod views;

pub use drift::Drift;
#[cfg(target_arch = "x86_64")]
pub use lanes::{LANES_VAR, Width};
use pairs::{Contacts, PairSum, Ring};
use piece::PieceStep;
pub use powers::{Fault, LANES, LedgerVelocities, PieceSums, PowerParts, Powers, StepSums};
pub use views::{Scratch, StepViews, slot};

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

/// Everything the force depends on besides the state.
#[derive(Clone, Copy, Debug)]
pub struct ForceField<L: ContactLaw> {
    pub law: L,
    pub dissipation: Dissipation,
}

impl<L: ContactLaw> ForceField<L> {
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
            if let Some(fault) = Fault::at_wall(i, wall, distance) {
                return Err(fault);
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

/// The vector lanes the force pass runs: the process's ([`Width::chosen`]),
/// unless a unit test has chosen the path on its thread (`tests::PATH`).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn vector_lanes() -> Option<lanes::Width> {
    #[cfg(test)]
    if let Some(path) = tests::PATH.get() {
        return path;
    }
    lanes::Width::chosen()
}

/// Whether `VIBROBED_LANES`, if set, names lanes this processor has (on a
/// processor without vector lanes here, only `scalar`).
pub fn check_lanes() -> Result<(), String> {
    #[cfg(target_arch = "x86_64")]
    return lanes::Width::from_env().map(drop);
    #[cfg(not(target_arch = "x86_64"))]
    match std::env::var("VIBROBED_LANES") {
        Ok(name) if name != "scalar" => {
            Err(format!("VIBROBED_LANES={name}: only scalar runs on this processor"))
        }
        _ => Ok(()),
    }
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

#[cfg(test)]
mod tests {
    use super::pairs::STRETCH;
    use super::*;
    use crate::physics::container::Wall;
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
    /// of lanes it has. It says which widths it cannot test, and fails on one
    /// that `VIBROBED_TEST_LANES` names (as scripts/test.sh does).
    #[cfg(target_arch = "x86_64")]
    fn paths() -> Vec<Option<lanes::Width>> {
        let named = std::env::var("VIBROBED_TEST_LANES").unwrap_or_default();
        let mut paths = vec![None];
        for (name, width) in [("avx512", lanes::Width::Avx512), ("avx2", lanes::Width::Avx2)] {
            if width.here() {
                paths.push(Some(width));
            } else {
                assert!(
                    !named.split([' ', ',']).any(|w| w == name),
                    "VIBROBED_TEST_LANES names {name}, absent here"
                );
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
