//! The steps of a frictional scene: velocity Verlet for the centres and the
//! angular velocities together, in the order of LAMMPS's `fix nve/sphere`
//!
//!   v += dt/2 f/m;  x += dt v;  w += dt/2 tau/I;  t += dt;
//!   f, tau = F(x, v, w, springs, t)   (the springs advance by dt here)
//!   v += dt/2 f/m;  w += dt/2 tau/I
//!
//! with each contact's force from the law, Eq. (3) and the tangential spring of
//! [`Friction::tangential`]. It runs on one thread, in array order, apart from
//! the paper's force pass, which it leaves as it is (bits and speed).

use super::{Simulation, Timings, Unstable, mid_step_velocities};
use crate::Vec2;
use crate::physics::D;
use crate::physics::M;
use crate::physics::container::WallsAt;
use crate::physics::friction::Friction;
use crate::physics::law::{Granular, Model};
use crate::physics::real::V2;
use crate::sim::force::{Fault, LedgerVelocities, ParticleForce, Powers};

/// A disc's radius.
const R: f64 = 0.5 * D;

impl Simulation {
    /// `steps` frictional steps.
    pub(super) fn advance_frictional(&mut self, steps: u64) -> Result<(), Unstable> {
        for _ in 0..steps {
            let dt = self.setup.dt;
            let half = 0.5 * dt;
            let booked_at = mid_step_velocities(&self.setup, self.step);
            let clock = self.profile.is_some().then(std::time::Instant::now);
            let first = self.half_kick(half, booked_at, Some(dt)).map_err(|f| self.fault(f))?;
            self.step += 1;
            let t1 = clock.map(|_| std::time::Instant::now());
            if self.list_is_stale() {
                self.nl.build(&self.x).map_err(|e| self.grid_error(e))?;
                let spin = self.spin.as_mut().expect("a frictional simulation has a spin");
                spin.x_ref.copy_from_slice(&self.x);
            }
            let t2 = clock.map(|_| std::time::Instant::now());
            self.frictional_forces(self.time(), Some(dt)).map_err(|f| self.fault(f))?;
            let second = self.half_kick(half, booked_at, None).map_err(|f| self.fault(f))?;
            self.ledger.book(half, &first);
            self.ledger.book(half, &second);
            if let (Some(t0), Some(t1), Some(t2), Some(p)) = (clock, t1, t2, &mut self.profile) {
                let t3 = std::time::Instant::now();
                p.add(&Timings { kick_drift: t1 - t0, neighbours: t2 - t1, forces: t3 - t2 });
            }
        }
        Ok(())
    }

    /// Whether some disc has moved more than half the skin since the last build
    /// (Verlet's rule, which needs no search: the frictional step is not the
    /// paper's hot loop).
    fn list_is_stale(&self) -> bool {
        let spin = self.spin.as_ref().expect("a frictional simulation has a spin");
        let limit = self.nl.displacement_limit2();
        self.x.iter().zip(&spin.x_ref).any(|(x, r)| (x - r).norm_squared() > limit)
    }

    /// v += h f/m and w += h tau/I, then x += dt v when `drift` is given; the
    /// powers of the forces and torques with the kicked (or, for the second
    /// half kick, the not yet kicked) velocities.
    fn half_kick(&mut self, half: f64, at: LedgerVelocities, drift: Option<f64>) -> Result<Powers, Fault> {
        let friction = self.setup.friction.expect("a frictional step has friction");
        let spin = self.spin.as_mut().expect("a frictional simulation has a spin");
        // LAMMPS's dtirotate: (dt/2 / I-factor) / (R^2 m).
        let turn = (half / friction.inertia.factor()) / (R * R * M);
        let mut powers = Powers::default();
        for i in 0..self.x.len() {
            let f = &self.forces[i];
            let (torque, torque_wall) = (spin.torque[i], spin.torque_wall[i]);
            if drift.is_some() {
                self.v[i] += (half / M) * f.total;
                spin.omega[i] += turn * torque;
            }
            let w = spin.omega[i];
            let mut p = Powers::of(f, self.v[i], at.wall, at.container);
            p.pair_shear += (torque - torque_wall) * w;
            p.wall_dissipation += torque_wall * w;
            powers.add(&p);
            match drift {
                Some(dt) => {
                    self.x[i] += dt * self.v[i];
                    if !(self.x[i].x.is_finite() && self.x[i].y.is_finite() && w.is_finite()) {
                        return Err(Fault::NotFinite { index: i });
                    }
                }
                None => {
                    self.v[i] += (half / M) * f.total;
                    spin.omega[i] += turn * torque;
                }
            }
        }
        Ok(powers)
    }

    /// Forces and torques at time t from the current state; `dt` moves the
    /// springs (None: the setup's force, which leaves them).
    pub(super) fn frictional_forces(&mut self, t: f64, dt: Option<f64>) -> Result<(), Fault> {
        let walls = self.setup.walls_at(t);
        match self.setup.law {
            Model::Hooke(law) => self.contacts(&law, &walls, dt),
            Model::Hertz(law) => self.contacts(&law, &walls, dt),
            Model::Wca(_) => unreachable!("a scene refuses friction on the wca law"),
        }
    }

    fn contacts<L: Granular>(&mut self, law: &L, walls: &WallsAt, dt: Option<f64>) -> Result<(), Fault> {
        let friction = self.setup.friction.expect("a frictional step has friction");
        let d = self.setup.dissipation;
        let (eta_n, eta_t) = (d.gamma_n * M, d.gamma_s * M);
        let spin = self.spin.as_mut().expect("a frictional simulation has a spin");
        let (x, v, id) = (&self.x, &self.v, &self.id);
        let n = x.len();
        let f = &mut self.forces;
        f.iter_mut().for_each(|f| *f = ParticleForce::default());
        let (torque, torque_wall) = (&mut spin.torque, &mut spin.torque_wall);
        torque.iter_mut().chain(torque_wall.iter_mut()).for_each(|t| *t = 0.0);
        let mut springs = std::mem::take(&mut spin.spare);
        let (old, omega) = (&spin.springs, &spin.omega);
        springs.clear();
        let range2 = law.range() * law.range();
        for piece in self.nl.pieces() {
            for i in piece.particles.clone() {
                springs.begin(i);
                for &j in piece.of(i) {
                    let j = j as usize;
                    let dx = x[i] - x[j];
                    let r2 = dx.x * dx.x + dx.y * dx.y;
                    if !(r2 < range2) {
                        continue;
                    }
                    let r = r2.sqrt();
                    let overlap = D - r;
                    let normal = dx * (1.0 / r);
                    let dv = v[i] - v[j];
                    let (f_n, damp, _) = d.normal_force(law.pair_push(overlap), dv.dot(&normal) * -eta_n);
                    let v_t = Friction::contact_velocity(dv, normal, R * omega[i] + R * omega[j]);
                    let spring = old.pair((i, id[i]), (j, id[j]));
                    let t = friction.tangential(spring, normal, v_t, f_n, eta_t, dt);
                    springs.push(id[j], t.spring);
                    let total = normal * f_n + t.force;
                    let tau = Friction::torque(normal, t.force, R - 0.5 * overlap);
                    f[i].total += total;
                    f[j].total -= total;
                    f[i].pair_normal += normal * damp;
                    f[j].pair_normal -= normal * damp;
                    f[i].pair_shear += t.force;
                    f[j].pair_shear -= t.force;
                    torque[i] += tau;
                    torque[j] += tau;
                }
            }
        }
        springs.end();
        let body = Vec2::new(0.0, M * walls.body_accel);
        for i in 0..n {
            let near = walls.distances_of(V2::from(x[i])).iter().any(|d| !(*d >= law.range()));
            if !near {
                f[i].total += body;
                if !(f[i].total.x.is_finite() && f[i].total.y.is_finite() && torque[i].is_finite()) {
                    return Err(Fault::NotFinite { index: i });
                }
                continue;
            }
            let rel = v[i] - Vec2::new(0.0, walls.velocity);
            let mut wall_total = Vec2::zeros();
            for (wall, distance, e) in walls.distances(x[i]) {
                if let Some(fault) = Fault::at_wall(i, wall, distance) {
                    return Err(fault);
                }
                if !(distance < law.range()) {
                    continue;
                }
                // The engines' plane d/2 inside the wall, its normal kept past it
                // (see `physics::law::granular_wall`).
                let dy = distance - R;
                let r = if dy > 0.0 { (dy * dy).sqrt() } else { dy };
                let normal = e * if dy > 0.0 { dy * (1.0 / r) } else { 1.0 };
                let (f_n, damp, _) = d.normal_force(law.wall_push(R - r), rel.dot(&normal) * -eta_n);
                let v_t = Friction::contact_velocity(rel, normal, R * omega[i]);
                let t = friction.tangential(old.wall(i, wall), normal, v_t, f_n, eta_t, dt);
                springs.set_wall(i, wall, t.spring);
                wall_total += normal * f_n + t.force;
                f[i].wall_dissipation += normal * damp + t.force;
                let tau = Friction::torque(normal, t.force, R);
                torque[i] += tau;
                torque_wall[i] += tau;
            }
            f[i].wall_total = wall_total;
            f[i].total = f[i].total + wall_total + body;
            if !(f[i].total.x.is_finite() && f[i].total.y.is_finite() && torque[i].is_finite()) {
                return Err(Fault::NotFinite { index: i });
            }
        }
        spin.spare = std::mem::replace(&mut spin.springs, springs);
        Ok(())
    }
}
