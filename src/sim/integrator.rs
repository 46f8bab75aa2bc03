//! Time integration: velocity Verlet with velocity-dependent forces, in exactly
//! the order LAMMPS's `fix nve` applies it with forces computed in between:
//!
//!   v += dt/2 f/m;  x += dt v;  t += dt;
//!   f = F(x, v, t)   (v is the half-step velocity; walls at y_b(t), v_b(t))
//!   v += dt/2 f/m
//!
//! The cross-check against LAMMPS depends on this order.

use crate::Vec2;
use crate::physics::M;
use crate::physics::container::{Frame, WallsAt};
use crate::physics::dissipation::Dissipation;
use crate::physics::law::with_law;
use crate::physics::setup::Setup;
use crate::physics::state::{Snapshot, State};
#[cfg(target_arch = "x86_64")]
use crate::sim::force::Width;
use crate::sim::force::{
    Drift, Fault, ForceField, LedgerVelocities, ParticleForce, PieceSums, Powers, Scratch, StepViews, slot,
};
use crate::sim::ledger::{Energies, Ledger};
use crate::sim::neighbour::{GridTooLarge, NeighbourList, PIECES, Positions, permute};
use crate::sim::pace::Pace;
use crate::sim::shared::{Disjoint, Phased};
use crate::sim::spin::{Spin, Spinning};
use crate::sim::team::{Member, Team};

mod frictional;

/// Verlet skin, in d. Particles move ~0.01 d per step at the paper's speeds, so
/// the list lasts tens of steps.
pub const SKIN: f64 = 0.3;

/// A run that can no longer go on: where and why.
#[derive(Debug, Clone, thiserror::Error)]
#[error(
    "unstable at step {step} (t = {time:.6} cycles): particle {id} at ({x:.6}, {y:.6}) with velocity \
     ({vx:.6}, {vy:.6}) (lab frame): {why}"
)]
pub struct Unstable {
    pub step: u64,
    pub time: f64,
    pub id: u64,
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
    pub why: String,
}

pub struct Simulation {
    /// Law, dissipation, container, frame and dt.
    pub setup: Setup,
    pub step: u64,
    pub id: Vec<u64>,
    /// Positions and velocities in the frame of integration.
    pub x: Vec<Vec2>,
    pub v: Vec<Vec2>,
    forces: Vec<ParticleForce>,
    nl: NeighbourList,
    pub ledger: Ledger,
    scratch: Scratch,
    /// The threads that share each step: as many as the rayon pool the
    /// simulation was made in has (at most two); the result is the same for any.
    team: Team,
    /// How many of them run each block (see [`Pace`]).
    pub pace: Pace,
    /// Where the time goes, when asked for (`profile = Some(..)`).
    pub profile: Option<Timings>,
    /// The closest two centres may come before the run stops as unstable, where
    /// the law cannot stop the impacts the scene allows (see
    /// [`crate::scene::stability::GUARD`]); looked at after every step.
    pub pair_guard: Option<f64>,
    /// Rotation and tangential springs, where the setup has friction.
    spin: Option<Spinning>,
}

/// Everything a simulation carries from one step to the next, for checkpoints.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimState {
    pub step: u64,
    pub id: Vec<u64>,
    pub x: Vec<Vec2>,
    pub v: Vec<Vec2>,
    /// The forces of the last step, which the next half kick applies.
    forces: Vec<ParticleForce>,
    /// The neighbour list's reference positions and build count.
    nl_reference: Vec<Vec2>,
    nl_builds: u64,
    pub ledger: Ledger,
}

impl SimState {
    /// Why this state cannot be one of `n` discs, if it cannot.
    pub fn inconsistency(&self, n: usize) -> Option<String> {
        let sizes = [self.id.len(), self.x.len(), self.v.len(), self.forces.len(), self.nl_reference.len()];
        if sizes.iter().any(|&s| s != n) {
            return Some(format!(
                "it holds {sizes:?} ids, positions, velocities, forces and list positions for {n} discs"
            ));
        }
        let finite = |p: &Vec2| p.x.is_finite() && p.y.is_finite();
        if !self.x.iter().chain(&self.v).chain(&self.nl_reference).all(finite) {
            return Some("it holds a position or velocity that is not finite".to_string());
        }
        None
    }
}

/// Time spent in each part of the step.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Timings {
    pub kick_drift: std::time::Duration,
    pub neighbours: std::time::Duration,
    /// Forces, the second half kick and its booking.
    pub forces: std::time::Duration,
}

impl Timings {
    fn add(&mut self, o: &Timings) {
        self.kick_drift += o.kick_drift;
        self.neighbours += o.neighbours;
        self.forces += o.forces;
    }
}

impl Simulation {
    /// A simulation at t = 0 from a lab-frame state.
    pub fn new(setup: Setup, lab: &State) -> Result<Simulation, Unstable> {
        let state = setup.container.shift(lab, Frame::Lab, setup.frame, 0.0);
        let n = state.x.len();
        let start = SimState {
            step: 0,
            id: state.id,
            x: state.x,
            v: state.v,
            forces: vec![ParticleForce::default(); n],
            nl_reference: Vec::new(),
            nl_builds: 0,
            ledger: Ledger::default(),
        };
        let mut sim = Simulation::assemble(setup, start);
        let (v, id) = (Disjoint::new(&mut sim.v), Disjoint::new(&mut sim.id));
        // SAFETY: the build runs on this thread alone, and nothing else holds v or id.
        let built = sim.nl.build_sorted(&mut sim.x, &unsafe { put_in_order(&v, &id) });
        built.map_err(|e| sim.grid_error(e))?;
        // LAMMPS's setup: forces at t = 0 from the initial velocities; nothing
        // booked, and no spring moved.
        if setup.friction.is_some() {
            sim.spin = Some(Spinning::at_rest(&sim.x));
            sim.frictional_forces(0.0, None).map_err(|f| sim.fault(f))?;
        } else {
            sim.compute_forces(0.0, LedgerVelocities { wall: 0.0, container: 0.0 })?;
        }
        Ok(sim)
    }

    /// The simulation holding `state`, with an empty neighbour list.
    fn assemble(setup: Setup, state: SimState) -> Simulation {
        Simulation {
            setup,
            step: state.step,
            id: state.id,
            x: state.x,
            v: state.v,
            forces: state.forces,
            nl: NeighbourList::new(setup.law.range(), SKIN).within(setup.container.width),
            ledger: state.ledger,
            scratch: Scratch::default(),
            team: Team::for_current_pool(),
            pace: Pace::default(),
            profile: None,
            pair_guard: None,
            spin: None,
        }
    }

    pub fn time(&self) -> f64 {
        self.step as f64 * self.setup.dt
    }
    /// Threads that share the steps: one for a frictional scene, whose step
    /// runs on one thread.
    pub fn threads(&self) -> usize {
        if self.spin.is_some() { 1 } else { self.team.size() }
    }
    pub fn len(&self) -> usize {
        self.x.len()
    }
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    pub fn forces(&self) -> &[ParticleForce] {
        &self.forces
    }
    pub fn neighbours(&self) -> &NeighbourList {
        &self.nl
    }
    /// The walls now, in the frame of integration.
    pub fn walls(&self) -> WallsAt {
        self.setup.walls_at(self.time())
    }

    /// Advance one step.
    pub fn step(&mut self) -> Result<(), Unstable> {
        self.advance(1)
    }

    /// Advance `steps` steps. Between two of them (not after the last) the next
    /// step's first half kick and drift ride in this step's force pass: the same
    /// arithmetic in the same order, so the same bits as single steps, with one
    /// pass over the particles fewer. Observe the state only between calls.
    ///
    /// The whole block runs in one region of the simulation's thread team.
    pub fn advance(&mut self, steps: u64) -> Result<(), Unstable> {
        if self.spin.is_some() {
            // One step at a time under the guard, as below.
            let block = if self.pair_guard.is_some() { 1 } else { steps.max(1) };
            let mut left = steps;
            while left > 0 {
                let now = block.min(left);
                self.advance_frictional(now)?;
                self.within_guard()?;
                left -= now;
            }
            return Ok(());
        }
        let mut left = steps;
        while left > 0 {
            // A block that tries a team size is cut short (see `Pace::plan`);
            // where a block ends changes no bit.
            let (members, block) = self.pace.plan(self.team.size(), left);
            let block = if self.pair_guard.is_some() { 1 } else { block };
            self.advance_block(block, members)?;
            self.within_guard()?;
            left -= block;
        }
        Ok(())
    }

    /// `steps` steps (> 0) by `members` of the team, timed for the pace.
    fn advance_block(&mut self, steps: u64, members: usize) -> Result<(), Unstable> {
        let stepper = Stepper {
            setup: self.setup,
            start: self.step,
            ledger: self.ledger,
            timed: self.profile.is_some(),
        };
        let mut binned = Ok(());
        let mut held = [true; PIECES];
        let clock = std::time::Instant::now();
        let end = {
            let shared = Shared {
                views: self.scratch.views(&mut self.x, &mut self.v, &mut self.forces),
                id: Disjoint::new(&mut self.id),
                list: Phased::new(&mut self.nl),
                binned: Phased::new(&mut binned),
                held: Disjoint::new(&mut held),
            };
            self.team.run_with(members, |m| stepper.run(&shared, steps, m))
        };
        self.pace.book(members, steps, clock.elapsed().as_secs_f64());
        self.step = end.step;
        self.ledger = end.ledger;
        if let Some(p) = &mut self.profile {
            p.add(&end.timings);
        }
        end.outcome.map_err(|failure| match failure {
            Failure::Fault(f) => self.fault(f),
            Failure::Grid(e) => self.grid_error(e),
        })
    }

    /// Whether every listed pair's centres are farther apart than the guard.
    fn within_guard(&self) -> Result<(), Unstable> {
        let Some(guard) = self.pair_guard else { return Ok(()) };
        for i in 0..self.x.len() {
            for &j in self.nl.of(i) {
                let r = (self.x[i] - self.x[j as usize]).norm();
                if r < guard {
                    let why = format!(
                        "its centre came within {r:.4} d of particle {}'s, closer than the guard's {guard} d: the {} \
                         law cannot stop impacts as hard as the scene allows (its barrier is finite)",
                        self.id[j as usize],
                        self.setup.law.kind().name()
                    );
                    return Err(self.unstable(i, why));
                }
            }
        }
        Ok(())
    }

    /// The state to continue from, bit for bit.
    pub fn state(&self) -> SimState {
        SimState {
            step: self.step,
            id: self.id.clone(),
            x: self.x.clone(),
            v: self.v.clone(),
            forces: self.forces.clone(),
            nl_reference: self.nl.reference_positions(),
            nl_builds: self.nl.builds(),
            ledger: self.ledger,
        }
    }

    /// The rotation and tangential springs to continue from, where the setup has friction.
    pub fn spin(&self) -> Option<Spin> {
        self.spin.as_ref().map(|s| s.to_spin(&self.id))
    }

    /// A simulation continuing from `state` and, where the setup has friction,
    /// `spin`, exactly as it would have gone on.
    pub fn resume(setup: Setup, state: SimState, spin: Option<Spin>) -> Result<Simulation, Unstable> {
        let n = state.x.len();
        let (reference, builds) = (state.nl_reference.clone(), state.nl_builds);
        let mut sim = Simulation::assemble(setup, state);
        if n == 0 || sim.forces.len() != n || sim.v.len() != n || sim.id.len() != n || reference.len() != n {
            return Err(Unstable {
                step: sim.step,
                time: sim.time(),
                id: 0,
                x: 0.0,
                y: 0.0,
                vx: 0.0,
                vy: 0.0,
                why: "the checkpoint's arrays disagree in length".into(),
            });
        }
        sim.nl.restore(&reference, builds).map_err(|e| sim.grid_error(e))?;
        let refused = match (&spin, setup.friction) {
            (None, Some(_)) => {
                Some("the scene has friction, the checkpoint no rotation or springs".to_string())
            }
            (Some(_), None) => {
                Some("the checkpoint has rotation and springs, the scene no friction".to_string())
            }
            (Some(s), Some(_)) => s.inconsistency(&sim.id),
            (None, None) => None,
        };
        if let Some(why) = refused {
            return Err(Unstable {
                why: format!("the checkpoint cannot be resumed: {why}"),
                ..sim.unstable(0, String::new())
            });
        }
        sim.spin = spin.map(|s| Spinning::from_spin(s, &sim.id, reference));
        Ok(sim)
    }

    /// Bytes held by the simulation's arrays (state, forces, neighbour list).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.id.capacity() * size_of::<u64>()
            + (self.x.capacity() + self.v.capacity()) * size_of::<Vec2>()
            + self.forces.capacity() * size_of::<ParticleForce>()
            + self.nl.memory_bytes()
            + self.scratch.memory_bytes()
    }

    /// Forces at time t from the current state (the setup before the first step).
    fn compute_forces(&mut self, t: f64, booked_at: LedgerVelocities) -> Result<(), Unstable> {
        let walls = self.setup.walls_at(t);
        let dissipation = self.setup.dissipation;
        let (team, x, v, nl) = (&self.team, &mut self.x, &mut self.v, &self.nl);
        let (forces, scratch) = (&mut self.forces, &mut self.scratch);
        let result = with_law!(self.setup.law, law => ForceField { law, dissipation }
            .compute(team, x, v, nl, &walls, booked_at, None, None, forces, scratch));
        result.map(|_| ()).map_err(|f| self.fault(f))
    }

    /// Energies of the current state, lab frame.
    /// With friction, the kinetic energy includes the discs' turning, I w^2 / 2.
    pub fn energies(&self) -> Energies {
        let mut e = energies_with(&self.setup, self.time(), &self.x, &self.v, &self.nl);
        if let (Some(spin), Some(f)) = (&self.spin, self.setup.friction) {
            let inertia = f.inertia.factor() * M * (0.5 * crate::physics::D).powi(2);
            e.kinetic += spin.omega.iter().map(|w| 0.5 * inertia * w * w).sum::<f64>();
        }
        e
    }

    /// The current state seen from `frame`, in id order.
    pub fn state_in(&self, frame: Frame) -> State {
        self.setup.container.shift(&self.by_id(), self.setup.frame, frame, self.time())
    }

    /// The current state in the frame of integration, in id order (the list
    /// builds keep the particles in space order).
    pub fn by_id(&self) -> State {
        let mut order: Vec<usize> = (0..self.id.len()).collect();
        order.sort_by_key(|&k| self.id[k]);
        let gather = |a: &[Vec2]| order.iter().map(|&k| a[k]).collect();
        State { id: order.iter().map(|&k| self.id[k]).collect(), x: gather(&self.x), v: gather(&self.v) }
    }

    /// The current frame as an engine dumps it: frame of integration, id order.
    pub fn snapshot(&self) -> Snapshot {
        let State { id, x, v } = self.by_id();
        Snapshot { step: self.step, time: Some(self.time()), id, x, v }
    }

    /// The current state in the lab frame.
    pub fn lab_state(&self) -> State {
        self.state_in(Frame::Lab)
    }

    fn grid_error(&self, e: GridTooLarge) -> Unstable {
        self.unstable(e.index, e.to_string())
    }

    fn fault(&self, f: Fault) -> Unstable {
        let why = match f {
            Fault::ThroughWall { wall, distance, .. } => {
                format!(
                    "its centre reached the {} (distance {distance:.3e} d; the law's range is {:.4} d)",
                    wall.name(),
                    self.setup.law.range()
                )
            }
            Fault::NotFinite { .. } => "its position, velocity or force is not finite".to_string(),
        };
        self.unstable(f.index(), why)
    }

    /// Describe particle i's trouble, with its closest contact.
    fn unstable(&self, i: usize, why: String) -> Unstable {
        let (dy, dvy) = self.setup.container.offset(self.setup.frame, Frame::Lab, self.time());
        let closest = self
            .x
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, p)| (p - self.x[i]).norm())
            .filter(|r| r.is_finite())
            .fold(f64::INFINITY, f64::min);
        let overlap = if closest.is_finite() {
            format!(
                "; closest particle at {closest:.4} d (overlap {:.4} d, stiffness there {:.3e})",
                self.setup.law.range() - closest,
                self.setup.law.stiffness(closest)
            )
        } else {
            String::new()
        };
        Unstable {
            step: self.step,
            time: self.time(),
            id: self.id[i],
            x: self.x[i].x,
            y: self.x[i].y + dy,
            vx: self.v[i].x,
            vy: self.v[i].y + dvy,
            why: format!("{why}{overlap}"),
        }
    }
}

/// The first step after `step` that is a multiple of `every` (> 0): where the
/// next observation falls, to advance to in one block.
pub fn next_multiple(step: u64, every: u64) -> u64 {
    (step / every + 1) * every
}

/// Why a block of steps stopped early.
enum Failure {
    Fault(Fault),
    Grid(GridTooLarge),
}

impl From<Fault> for Failure {
    fn from(f: Fault) -> Failure {
        Failure::Fault(f)
    }
}
impl From<GridTooLarge> for Failure {
    fn from(e: GridTooLarge) -> Failure {
        Failure::Grid(e)
    }
}

/// A simulation's arrays as its team shares them over a block of steps.
struct Shared<'a> {
    views: StepViews<'a>,
    id: Disjoint<'a, u64>,
    list: Phased<'a, NeighbourList>,
    binned: Phased<'a, Result<(), GridTooLarge>>,
    /// Per piece: whether the list holds around its fast particles.
    held: Disjoint<'a, bool>,
}

/// Everything a block of steps reads besides the arrays; each member keeps its
/// own step count and ledger, and they stay equal.
struct Stepper {
    setup: Setup,
    start: u64,
    ledger: Ledger,
    timed: bool,
}

/// Where a block of steps ended.
struct BlockEnd {
    step: u64,
    ledger: Ledger,
    timings: Timings,
    outcome: Result<(), Failure>,
}

impl Stepper {
    /// One member's part of `steps` steps, compiled for the widest vector units
    /// the processor has (checked at run time, so one binary runs on any x86-64).
    /// The arithmetic is the same operations in the same order either way (Rust
    /// never fuses a multiply and an add on its own), so the bits are too.
    fn run(&self, shared: &Shared, steps: u64, m: &Member) -> BlockEnd {
        #[cfg(target_arch = "x86_64")]
        match Width::chosen() {
            // SAFETY: `Width::here` found every feature each of these is compiled for.
            Some(Width::Avx512) => return unsafe { self.run_avx512(shared, steps, m) },
            Some(Width::Avx2) => return unsafe { self.run_avx2(shared, steps, m) },
            None => {}
        }
        self.run_any(shared, steps, m)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma")]
    unsafe fn run_avx512(&self, shared: &Shared, steps: u64, m: &Member) -> BlockEnd {
        self.run_any(shared, steps, m)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn run_avx2(&self, shared: &Shared, steps: u64, m: &Member) -> BlockEnd {
        self.run_any(shared, steps, m)
    }

    /// The steps themselves, inlined (with the force pass) into each of the
    /// above. The state alternates between its two copies step by step and is
    /// left in copy 0.
    #[inline(always)]
    fn run_any(&self, shared: &Shared, steps: u64, m: &Member) -> BlockEnd {
        let mut end =
            BlockEnd { step: self.start, ledger: self.ledger, timings: Timings::default(), outcome: Ok(()) };
        let (mut pending, mut cur) = (None, 0);
        for k in 0..steps {
            match self.step(shared, &mut end, pending, cur, k + 1 < steps, m) {
                Ok(next) => (pending, cur) = (next, 1 - cur),
                Err(failure) => {
                    end.outcome = Err(failure);
                    break;
                }
            }
        }
        shared.views.settle(cur, shared.list_ref(), m);
        end
    }

    /// One step; `pending` is its first half kick and drift if the previous step
    /// already did them. With `fuse`, returns this step's successor's.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn step(
        &self,
        s: &Shared,
        end: &mut BlockEnd,
        pending: Option<(Powers, f64)>,
        cur: usize,
        fuse: bool,
        m: &Member,
    ) -> Result<Option<(Powers, f64)>, Failure> {
        let dt = self.setup.dt;
        let half = 0.5 * dt;
        let booked_at = mid_step_velocities(&self.setup, end.step);
        let fast_beyond = s.list_ref().displacement_limit2();
        let clock = self.timed.then(std::time::Instant::now);

        let (first_half, moved) = match pending {
            Some(done) => done,
            None => {
                kick_and_drift(&s.views, cur, s.list_ref(), Drift { half, dt, booked_at, fast_beyond }, m)?
            }
        };
        end.step += 1;
        let t1 = self.timed.then(std::time::Instant::now);

        if !s.list_still_holds(cur, moved, m) {
            // The build puts the particles in space order: positions, velocities
            // and ids of the current copy. The forces need not follow: this step
            // writes them all before anything reads them again.
            // SAFETY: the leader alone reorders them, in the build's phase of its own.
            let others = unsafe { put_in_order(&s.views.v[cur], &s.id) };
            let x = Positions::Sorted { x: &s.views.x[cur], others: &others };
            NeighbourList::build_shared(&s.list, &s.binned, &x, m)?;
        }
        let t2 = self.timed.then(std::time::Instant::now);
        // f = F(x, v_{n+1/2}, t), booked with v_{n+1/2}, then v += dt/2 f/m.
        let walls = self.setup.walls_at(end.step as f64 * dt);
        let next = fuse.then(|| Drift {
            half,
            dt,
            booked_at: mid_step_velocities(&self.setup, end.step),
            fast_beyond,
        });
        let dissipation = self.setup.dissipation;
        let (second_half, next) = with_law!(self.setup.law, law => ForceField { law, dissipation }
            .compute_shared(&s.views, cur, s.list_ref(), &walls, booked_at, Some(half), next, m))?;
        end.ledger.book(half, &first_half);
        end.ledger.book(half, &second_half);

        if let (Some(t0), Some(t1), Some(t2)) = (clock, t1, t2) {
            let t3 = std::time::Instant::now();
            end.timings.add(&Timings { kick_drift: t1 - t0, neighbours: t2 - t1, forces: t3 - t2 });
        }
        Ok(next)
    }
}

impl Shared<'_> {
    /// The neighbour list, in the phases that only read it.
    fn list_ref(&self) -> &NeighbourList {
        // SAFETY: only `build_shared` writes the list, between its own barriers.
        unsafe { self.list.get() }
    }

    /// Whether the list holds every contact at the positions of copy `cur`,
    /// where the farthest particle has moved sqrt(`moved2`) since the build.
    fn list_still_holds(&self, cur: usize, moved2: f64, m: &Member) -> bool {
        // SAFETY: the positions of the current copy and the fast particles are
        // only read until a build, which no member starts before every member is
        // done with them (`still_holds_shared`); the verdicts are written again
        // only after the next step's force barrier.
        let (x, fast) = unsafe { (self.views.x[cur].whole(), self.views.fast(cur)) };
        self.list_ref().still_holds_shared(x, moved2, fast, &self.held, m)
    }
}

/// The mid-step wall and container velocities of the step starting at `step`,
/// at which the ledger books it (the paper's step and the frictional one).
fn mid_step_velocities(setup: &Setup, step: u64) -> LedgerVelocities {
    let t_mid = (step as f64 + 0.5) * setup.dt;
    LedgerVelocities { wall: setup.walls_at(t_mid).velocity, container: setup.container.v_b(t_mid) }
}

/// What puts the particles' velocities and ids in a list build's order (see
/// [`Positions::Sorted`]).
///
/// # Safety
/// The closure is called only in a phase where v and id are its caller's alone.
unsafe fn put_in_order<'s>(v: &'s Disjoint<Vec2>, id: &'s Disjoint<u64>) -> impl Fn(&[u32]) + Sync + 's {
    // SAFETY: as the caller promises.
    move |order| unsafe {
        permute(v.part(0..order.len()), order);
        permute(id.part(0..order.len()), order);
    }
}

/// Each member's part of v += dt/2 f/m; x += dt v on state copy `cur` in place,
/// booked with v_{n+1/2}; the powers and the largest squared displacement since
/// the last list build.
#[inline(always)]
fn kick_and_drift(
    views: &StepViews,
    cur: usize,
    nl: &NeighbourList,
    d: Drift,
    m: &Member,
) -> Result<(Powers, f64), Fault> {
    for h in m.pieces() {
        let piece = &nl.pieces()[h];
        let own = piece.particles.clone();
        // SAFETY: a piece's particles are its member's; the forces are only read,
        // and the sums slot of the other copy is free until the next step's barrier.
        let (x, v, f, fast) = unsafe {
            (
                views.x[cur].part(own.clone()),
                views.v[cur].part(own.clone()),
                &views.out.whole()[own.clone()],
                views.fast_of(cur, h),
            )
        };
        fast.clear();
        let mut half_kick = || -> Result<PieceSums, Fault> {
            let mut sums = PieceSums::default();
            for k in 0..x.len() {
                let i = own.start + k;
                d.book((i, k), &f[k], &mut v[k], &mut x[k], piece.reference(i), &mut sums, fast)?;
            }
            Ok(sums)
        };
        unsafe { views.sums.set(slot(1 - cur, h), half_kick().map(|s| s.totals())) };
    }
    m.sync();
    let sums = views.reduce(1 - cur)?;
    Ok((sums.next, sums.moved))
}

/// Energies (lab frame) of a state given in `setup.frame` at time t, e.g. one read
/// from an engine's dump: the same code the native run books its energies with.
pub fn energies_of(setup: &Setup, t: f64, x: &[Vec2], v: &[Vec2]) -> Result<Energies, GridTooLarge> {
    let mut nl = NeighbourList::new(setup.law.range(), 0.0).within(setup.container.width);
    nl.build(x)?;
    Ok(energies_with(setup, t, x, v, &nl))
}

fn energies_with(setup: &Setup, t: f64, x: &[Vec2], v: &[Vec2], nl: &NeighbourList) -> Energies {
    let c = &setup.container;
    let (dy, dvy) = c.offset(setup.frame, Frame::Lab, t);
    let walls = setup.walls_at(t);
    // Potential energies need no dissipation.
    let none = Dissipation::NONE;
    let (pair, wall) =
        with_law!(setup.law, law => ForceField { law, dissipation: none }.potential(x, nl, &walls));
    let kinetic = v.iter().map(|v| 0.5 * M * (v.x * v.x + (v.y + dvy) * (v.y + dvy))).sum();
    let gravity = x.iter().map(|x| M * c.g_s * (x.y + dy)).sum();
    Energies { kinetic, pair, wall, gravity }
}
