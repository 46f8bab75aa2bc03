//! Time integration: velocity Verlet with velocity-dependent forces, in exactly
//! the order LAMMPS's `fix nve` applies it with forces computed in between:
//!
//!   v += dt/2 f/m;  x += dt v;  t += dt;
//!   f = F(x, v, t)   (v is the half-step velocity; walls at y_b(t), v_b(t))
//!   v += dt/2 f/m
//!
//! The cross-check against LAMMPS depends on this order.

use crate::Vec2;
use crate::contact::{Dissipation, M, Model};
use crate::container::{Container, Frame, WallsAt};
use crate::force::{CHUNK, Drift, Fault, ForceField, LedgerVelocities, ParticleForce, Powers, Scratch, Wall};
use crate::neighbour::{GridTooLarge, NeighbourList};
use crate::observe::energy::{Energies, Ledger};
use rayon::prelude::*;

/// Verlet skin, in d. Particles move ~0.01 d per step at the paper's speeds, so
/// the list lasts tens of steps.
pub const SKIN: f64 = 0.3;

/// Positions and velocities with particle ids, in the lab frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LabState {
    pub id: Vec<u64>,
    pub x: Vec<Vec2>,
    pub v: Vec<Vec2>,
}

/// A run that can no longer go on: where and why.
#[derive(Debug, Clone, thiserror::Error)]
#[error("unstable at step {step} (t = {time:.6} cycles): particle {id} at ({x:.6}, {y:.6}) with velocity ({vx:.6}, {vy:.6}) (lab frame): {why}")]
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
    pub model: Model,
    pub dissipation: Dissipation,
    pub container: Container,
    pub frame: Frame,
    pub dt: f64,
    pub step: u64,
    pub id: Vec<u64>,
    /// Positions and velocities in the frame of integration.
    pub x: Vec<Vec2>,
    pub v: Vec<Vec2>,
    forces: Vec<ParticleForce>,
    nl: NeighbourList,
    pub ledger: Ledger,
    scratch: Scratch,
    kick_partial: Vec<Result<(Powers, f64), Fault>>,
    /// Where the time goes, when asked for (`profile = Some(..)`).
    pub profile: Option<Timings>,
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

/// Time spent in each part of the step.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Timings {
    pub kick_drift: std::time::Duration,
    pub neighbours: std::time::Duration,
    /// Forces, the second half kick and its booking.
    pub forces: std::time::Duration,
}

/// Runs `$body` with `$law` bound to the concrete contact law of `$model`, so the
/// force loop is compiled once per law.
macro_rules! with_law {
    ($model:expr, $law:ident => $body:expr) => {
        match $model {
            Model::Wca($law) => $body,
            Model::Hertz($law) => $body,
            Model::Hooke($law) => $body,
        }
    };
}

impl Simulation {
    /// A simulation at t = 0 from a lab-frame state.
    pub fn new(model: Model, dissipation: Dissipation, container: Container, frame: Frame, dt: f64, state: LabState) -> Result<Simulation, Unstable> {
        let (dy, dvy) = container.to_lab(frame, 0.0);
        let n = state.x.len();
        let x: Vec<Vec2> = state.x.iter().map(|p| p - Vec2::new(0.0, dy)).collect();
        let v = state.v.iter().map(|p| p - Vec2::new(0.0, dvy)).collect();
        let start = SimState {
            step: 0,
            id: state.id,
            x,
            v,
            forces: vec![ParticleForce::default(); n],
            nl_reference: Vec::new(),
            nl_builds: 0,
            ledger: Ledger::default(),
        };
        let mut sim = Simulation::assemble(model, dissipation, container, frame, dt, start);
        sim.nl.build(&sim.x).map_err(|e| sim.grid_error(e))?;
        // LAMMPS's setup: forces at t = 0 from the initial velocities; nothing booked.
        sim.compute_forces(0.0, LedgerVelocities { wall: 0.0, container: 0.0 }, None, None)?;
        Ok(sim)
    }

    /// The simulation holding `state`, with an empty neighbour list.
    fn assemble(model: Model, dissipation: Dissipation, container: Container, frame: Frame, dt: f64, state: SimState) -> Simulation {
        Simulation {
            model,
            dissipation,
            container,
            frame,
            dt,
            step: state.step,
            id: state.id,
            x: state.x,
            v: state.v,
            forces: state.forces,
            nl: NeighbourList::new(model.range(), SKIN),
            ledger: state.ledger,
            scratch: Scratch::default(),
            kick_partial: Vec::new(),
            profile: None,
        }
    }

    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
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
        self.container.walls_at(self.frame, self.time())
    }

    /// Advance one step.
    pub fn step(&mut self) -> Result<(), Unstable> {
        self.advance(1)
    }

    /// Advance `steps` steps. Between two of them (not after the last) the next
    /// step's first half kick and drift ride in this step's force pass: the same
    /// arithmetic in the same order, so the same bits as single steps, with one
    /// pass over the particles fewer. Observe the state only between calls.
    pub fn advance(&mut self, steps: u64) -> Result<(), Unstable> {
        let mut pending = None;
        for k in 0..steps {
            pending = self.step_fused(pending, k + 1 < steps)?;
        }
        Ok(())
    }

    /// The mid-step wall and container velocities of the step starting now.
    fn booked_at(&self) -> LedgerVelocities {
        let t_mid = (self.step as f64 + 0.5) * self.dt;
        LedgerVelocities { wall: self.container.walls_at(self.frame, t_mid).velocity, container: self.container.v_b(t_mid) }
    }

    /// One step; `pending` is its first half kick and drift if the previous step
    /// already did them. With `fuse`, returns this step's successor's.
    fn step_fused(&mut self, pending: Option<(Powers, f64)>, fuse: bool) -> Result<Option<(Powers, f64)>, Unstable> {
        let half = 0.5 * self.dt;
        let dt = self.dt;
        let booked_at = self.booked_at();

        let clock = std::time::Instant::now();
        let (first_half, moved) = match pending {
            Some(done) => done,
            None => self.kick_and_drift(Drift { half, dt, booked_at })?,
        };
        self.step += 1;
        let t1 = std::time::Instant::now();

        if moved > self.nl.displacement_limit2() {
            self.nl.build(&self.x).map_err(|e| self.grid_error(e))?;
        }
        let t2 = std::time::Instant::now();
        // f = F(x, v_{n+1/2}, t), booked with v_{n+1/2}, then v += dt/2 f/m.
        let next = fuse.then(|| Drift { half, dt, booked_at: self.booked_at() });
        let (second_half, next) = self.compute_forces(self.time(), booked_at, Some(half), next)?;
        let t3 = std::time::Instant::now();
        self.ledger.book(half, &first_half);
        self.ledger.book(half, &second_half);

        if let Some(p) = &mut self.profile {
            p.kick_drift += t1 - clock;
            p.neighbours += t2 - t1;
            p.forces += t3 - t2;
        }
        Ok(next)
    }

    /// v += dt/2 f/m; x += dt v for every particle, booked with v_{n+1/2}; the
    /// powers and the largest squared displacement since the last list build.
    fn kick_and_drift(&mut self, d: Drift) -> Result<(Powers, f64), Unstable> {
        let x_ref = self.nl.reference();
        self.x
            .par_chunks_mut(CHUNK)
            .zip(self.v.par_chunks_mut(CHUNK))
            .zip(self.forces.par_chunks(CHUNK))
            .enumerate()
            .map(|(c, ((x, v), f))| {
                let (mut p, mut moved) = (Powers::default(), 0.0f64);
                for k in 0..x.len() {
                    moved = moved.max(d.kick_and_drift(c * CHUNK + k, &f[k], &mut v[k], &mut x[k], x_ref, &mut p)?);
                }
                Ok((p, moved))
            })
            .collect_into_vec(&mut self.kick_partial);
        let (mut first_half, mut moved) = (Powers::default(), 0.0f64);
        for part in &self.kick_partial {
            let (p, m) = part.map_err(|f| self.fault(f))?;
            first_half.add(&p);
            moved = moved.max(m);
        }
        Ok((first_half, moved))
    }

    /// The state to continue from, bit for bit.
    pub fn state(&self) -> SimState {
        SimState {
            step: self.step,
            id: self.id.clone(),
            x: self.x.clone(),
            v: self.v.clone(),
            forces: self.forces.clone(),
            nl_reference: self.nl.reference().to_vec(),
            nl_builds: self.nl.builds(),
            ledger: self.ledger,
        }
    }

    /// A simulation continuing from `state` exactly as it would have gone on.
    pub fn resume(
        model: Model,
        dissipation: Dissipation,
        container: Container,
        frame: Frame,
        dt: f64,
        state: SimState,
    ) -> Result<Simulation, Unstable> {
        let n = state.x.len();
        let (reference, builds) = (state.nl_reference.clone(), state.nl_builds);
        let mut sim = Simulation::assemble(model, dissipation, container, frame, dt, state);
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

    fn compute_forces(
        &mut self,
        t: f64,
        booked_at: LedgerVelocities,
        kick: Option<f64>,
        drift: Option<Drift>,
    ) -> Result<(Powers, Option<(Powers, f64)>), Unstable> {
        let walls = self.container.walls_at(self.frame, t);
        let (dissipation, width) = (self.dissipation, self.container.width);
        let result = with_law!(self.model, law => ForceField { law, dissipation, width }.compute(
            &mut self.x, &mut self.v, &self.nl, &walls, booked_at, kick, drift, &mut self.forces, &mut self.scratch));
        result.map_err(|f| self.fault(f))
    }

    /// Energies of the current state, lab frame.
    pub fn energies(&self) -> Energies {
        energies_with(self.model, self.dissipation, self.container, self.frame, self.time(), &self.x, &self.v, &self.nl)
    }

    /// The current state in the lab frame.
    pub fn lab_state(&self) -> LabState {
        let (dy, dvy) = self.container.to_lab(self.frame, self.time());
        LabState {
            id: self.id.clone(),
            x: self.x.iter().map(|p| p + Vec2::new(0.0, dy)).collect(),
            v: self.v.iter().map(|p| p + Vec2::new(0.0, dvy)).collect(),
        }
    }

    fn grid_error(&self, e: GridTooLarge) -> Unstable {
        self.unstable(e.index, e.to_string())
    }

    fn fault(&self, f: Fault) -> Unstable {
        let why = match f {
            Fault::ThroughWall { wall, distance, .. } => {
                let name = match wall {
                    Wall::Bottom => "bottom",
                    Wall::Left => "left wall",
                    Wall::Right => "right wall",
                };
                format!("its centre reached the {name} (distance {distance:.3e} d; the law's range is {:.4} d)", self.model.range())
            }
            Fault::NotFinite { .. } => "its position, velocity or force is not finite".to_string(),
        };
        self.unstable(f.index(), why)
    }

    /// Describe particle i's trouble, with its closest contact.
    fn unstable(&self, i: usize, why: String) -> Unstable {
        let (dy, dvy) = self.container.to_lab(self.frame, self.time());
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
                self.model.range() - closest,
                self.model.stiffness(closest)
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

/// Energies (lab frame) of a state given in `frame` at time t, e.g. one read from an
/// engine's dump: the same code the native run books its energies with.
pub fn energies_of(model: Model, container: Container, frame: Frame, t: f64, x: &[Vec2], v: &[Vec2]) -> Result<Energies, GridTooLarge> {
    let mut nl = NeighbourList::new(model.range(), 0.0);
    nl.build(x)?;
    Ok(energies_with(model, Dissipation { gamma_n: 0.0, gamma_s: 0.0 }, container, frame, t, x, v, &nl))
}

#[allow(clippy::too_many_arguments)]
fn energies_with(
    model: Model,
    dissipation: Dissipation,
    container: Container,
    frame: Frame,
    t: f64,
    x: &[Vec2],
    v: &[Vec2],
    nl: &NeighbourList,
) -> Energies {
    let (dy, dvy) = container.to_lab(frame, t);
    let bottom = container.walls_at(frame, t).bottom;
    let width = container.width;
    let (pair, wall) = with_law!(model, law => ForceField { law, dissipation, width }.potential(x, nl, bottom));
    let kinetic = v.iter().map(|v| 0.5 * M * (v.x * v.x + (v.y + dvy) * (v.y + dvy))).sum();
    let gravity = x.iter().map(|x| M * container.g_s * (x.y + dy)).sum();
    Energies { kinetic, pair, wall, gravity }
}
