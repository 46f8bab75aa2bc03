//! Initial states: a seeded, jittered lattice resting on the bottom, a state
//! read from a LAMMPS data file, or either of them run to a fluidised bed.

use crate::Vec2;
use crate::physics::law::{Model, ModelKind};
use crate::physics::state::State;
use crate::scene::{Initial, Scene};
use crate::sim::integrator::Simulation;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A square lattice with spacing 1.1 times the law's range, each site moved at
/// random by up to `jitter` in x and y: no two particles and no particle and wall
/// are in contact at t = 0.
#[derive(Debug, Clone, Copy)]
pub struct Lattice {
    pub spacing: f64,
    pub jitter: f64,
    pub columns: usize,
    /// x of the first column.
    pub x0: f64,
    pub range: f64,
}

impl Lattice {
    pub fn new(model: ModelKind, width: f64) -> Result<Lattice, String> {
        // The range does not depend on the stiffness.
        let range = Model::new(model, 1.0).range();
        let spacing = 1.1 * range;
        let jitter = 0.04 * range;
        let usable = width - 2.0 * (range + jitter);
        if !(usable >= 0.0) {
            return Err(format!(
                "is too narrow for a lattice of {} discs: it must be at least {:.4} d (got {width})",
                model.name(),
                2.0 * (range + jitter)
            ));
        }
        let columns = (usable / spacing).floor() as usize + 1;
        let x0 = 0.5 * (width - (columns - 1) as f64 * spacing);
        Ok(Lattice { spacing, jitter, columns, x0, range })
    }

    pub fn generate(&self, n: usize, seed: u64) -> State {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let y0 = self.range + self.jitter;
        let x = (0..n)
            .map(|i| {
                let (row, col) = (i / self.columns, i % self.columns);
                let jx = self.jitter * (2.0 * rng.random::<f64>() - 1.0);
                let jy = self.jitter * (2.0 * rng.random::<f64>() - 1.0);
                Vec2::new(self.x0 + col as f64 * self.spacing + jx, y0 + row as f64 * self.spacing + jy)
            })
            .collect();
        State { id: (1..=n as u64).collect(), x, v: vec![Vec2::zeros(); n] }
    }
}

/// The scene's initial state, lab frame at t = 0.
pub fn initial_state(scene: &Scene) -> anyhow::Result<State> {
    match &scene.initial {
        Initial::Lattice => Ok(Lattice::new(scene.model, scene.width)
            .map_err(anyhow::Error::msg)?
            .generate(scene.n, scene.seed)),
        Initial::LammpsData(path) => Ok(crate::io::lammps_data::read(path)?.state),
    }
}

/// An equilibrated bed: the scene's initial state run natively for `cycles`
/// whole cycles, then taken as a new t = 0 state (the drive's phase is the same).
pub fn equilibrated(scene: &Scene, cycles: u64) -> anyhow::Result<State> {
    let lab = initial_state(scene)?;
    let mut sim = Simulation::new(scene.setup(), &lab)?;
    sim.advance(cycles * scene.steps_per_cycle)?;
    Ok(sim.lab_state())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_has_no_contacts_and_fits_the_container() {
        for model in [ModelKind::Wca, ModelKind::Hooke] {
            let lat = Lattice::new(model, 30.0).unwrap();
            let s = lat.generate(200, 9);
            let range = lat.range;
            for (i, a) in s.x.iter().enumerate() {
                assert!(a.x > range && a.x < 30.0 - range && a.y > range, "{a:?}");
                for b in &s.x[i + 1..] {
                    assert!((a - b).norm() > range);
                }
            }
            // The seed decides the jitter.
            assert_eq!(s, lat.generate(200, 9));
            assert_ne!(s, lat.generate(200, 10));
        }
        assert!(Lattice::new(ModelKind::Wca, 2.0).is_err());
    }
}
