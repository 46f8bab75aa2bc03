//! The cross-check: native against LAMMPS, LIGGGHTS and Yade on the same scenes.
//! - [`exactness`]: trajectories from the same state against the one-ulp floor.
//! - [`ensembles`]: ensembles over seeds of profiles, energies and dissipation.
//! - [`plan`]: what is compared: a suite file (`suites/`) or one scene.
//! - [`suite`]: running a plan, its verdicts and its report.
//! - [`figures`]: their SVG figures.
//!
//! Native runs are turned into the same [`EngineRun`] an engine leaves (dumped
//! frames, a thermo table), so every observable is computed by one piece of code.

pub mod ensembles;
pub mod exactness;
pub mod figures;
pub mod plan;
pub mod suite;
mod verdicts;

use crate::engine::deck::DeckSettings;
use crate::engine::log::ThermoLog;
use crate::engine::{Engine, EngineRun, run_engine};
use crate::physics::state::{Snapshot, State};
use crate::scene::Scene;
use crate::sim::integrator::Simulation;
use crate::sim::observer::{Every, Observer, advance_observed};

/// The native simulator run as a deck would run it: frames every `dump_every`
/// steps (frame of integration), and step, t, vcm_x, vcm_y every `thermo_every`.
pub fn native_run(scene: &Scene, lab: &State, settings: &DeckSettings) -> anyhow::Result<EngineRun> {
    let mut sim = Simulation::new(scene.setup(), lab)?;
    let mut frames = Frames { at: Every::steps(settings.dump_every), frames: vec![sim.snapshot()] };
    let mut centre = CentreOfMass { at: Every::steps(settings.thermo_every), rows: Vec::new() };
    centre.sample(&sim);
    advance_observed(&mut sim, &mut [&mut frames, &mut centre], settings.steps)?;
    let columns = ["Step", "v_t", "v_vcmx", "v_vcmy"].iter().map(|c| c.to_string()).collect();
    Ok(EngineRun { frames: frames.frames, thermo: ThermoLog { columns, rows: centre.rows } })
}

/// The frames a deck dumps.
struct Frames {
    at: Every,
    frames: Vec<Snapshot>,
}

impl Observer for Frames {
    fn due(&self, step: u64) -> bool {
        self.at.due(step)
    }
    fn sample(&mut self, sim: &Simulation) {
        self.frames.push(sim.snapshot());
    }
}

/// The thermo rows a deck prints: step, t and the centre of mass's velocity.
struct CentreOfMass {
    at: Every,
    rows: Vec<Vec<f64>>,
}

impl Observer for CentreOfMass {
    fn due(&self, step: u64) -> bool {
        self.at.due(step)
    }
    fn sample(&mut self, sim: &Simulation) {
        let n = sim.len() as f64;
        let s = sim.v.iter().fold(crate::Vec2::zeros(), |a, v| a + v) / n;
        self.rows.push(vec![sim.step as f64, sim.time(), s.x, s.y]);
    }
}

/// Run a scene in an engine (its deck in `dir`), or natively when `engine` is None.
pub fn run_code(
    engine: Option<Engine>,
    scene: &Scene,
    lab: &State,
    settings: &DeckSettings,
    dir: &std::path::Path,
) -> anyhow::Result<EngineRun> {
    match engine {
        Some(e) => run_engine(e, scene, lab, settings, dir),
        None => native_run(scene, lab, settings),
    }
}
