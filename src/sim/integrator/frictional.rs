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

use super::{Simulation, Unstable};
use crate::Vec2;
use crate::physics::D;
use crate::physics::M;
use crate::physics::container::WallsAt;
use crate::physics::friction::Friction;
use crate::physics::law::{Granular, Model};
use crate::sim::force::{Fault, LedgerVelocities, ParticleForce, Powers};
use crate::sim::spin::{Spin, Springs};

/// A disc's radius.
const R: f64 = 0.5 * D;

impl Simulation {
    /// `steps` frictional steps.
    pub(super) fn advance_frictional(&mut self, steps: u64) -> Result<(), Unstable> {
        for _ in 0..steps {
            let dt = self.setup.dt;
            let half = 0.5 * dt;
            let booked_at = self.booked_at_mid();
            let first = self.half_kick(half, booked_at, Some(dt)).map_err(|f| self.fault(f))?;
            self.step += 1;
            if self.nl.needs_rebuild(&self.x) {
                self.nl.build(&self.x).map_err(|e| self.grid_error(e))?;
            }
            self.frictional_forces(self.time(), Some(dt)).map_err(|f| self.fault(f))?;
            let second = self.half_kick(half, booked_at, None).map_err(|f| self.fault(f))?;
            self.ledger.book(half, &first);
            self.ledger.book(half, &second);
        }
        Ok(())
    }

    /// The wall and container velocities at the middle of the step now starting.
    fn booked_at_mid(&self) -> LedgerVelocities {
        let t_mid = (self.step as f64 + 0.5) * self.setup.dt;
        LedgerVelocities {
            wall: self.setup.walls_at(t_mid).velocity,
            container: self.setup.container.v_b(t_mid),
        }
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
        let mut f = vec![ParticleForce::default(); n];
        let mut torque = vec![0.0; n];
        let mut torque_wall = vec![0.0; n];
        let mut springs = Springs::default();
        let range2 = law.range() * law.range();
        for i in 0..n {
            for &j in self.nl.of(i) {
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
                let v_t = Friction::contact_velocity(dv, normal, R * spin.omega[i] + R * spin.omega[j]);
                let t = friction.tangential(spin.springs.pair(id[i], id[j]), normal, v_t, f_n, eta_t, dt);
                springs.set_pair(id[i], id[j], t.spring);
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
        for i in 0..n {
            let rel = v[i] - Vec2::new(0.0, walls.velocity);
            let mut wall_total = Vec2::zeros();
            for (wall, distance, e) in walls.distances(x[i]) {
                if !(distance > 0.0) {
                    return Err(if distance.is_finite() {
                        Fault::ThroughWall { index: i, wall, distance }
                    } else {
                        Fault::NotFinite { index: i }
                    });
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
                let v_t = Friction::contact_velocity(rel, normal, R * spin.omega[i]);
                let t = friction.tangential(spin.springs.wall(id[i], wall), normal, v_t, f_n, eta_t, dt);
                springs.set_wall(id[i], wall, t.spring);
                wall_total += normal * f_n + t.force;
                f[i].wall_dissipation += normal * damp + t.force;
                let tau = Friction::torque(normal, t.force, R);
                torque[i] += tau;
                torque_wall[i] += tau;
            }
            f[i].wall_total = wall_total;
            f[i].total = f[i].total + wall_total + Vec2::new(0.0, M * walls.body_accel);
            if !(f[i].total.x.is_finite() && f[i].total.y.is_finite() && torque[i].is_finite()) {
                return Err(Fault::NotFinite { index: i });
            }
        }
        self.forces = f;
        *spin = Spin { omega: std::mem::take(&mut spin.omega), torque, torque_wall, springs };
        Ok(())
    }
}
