//! The cross-check: native against LAMMPS, LIGGGHTS and Yade on the same scenes.
//! - [`exactness`]: trajectories from the same state against the one-ulp floor.
//! - [`statistics`]: ensembles over seeds of profiles, energies and dissipation.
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

use crate::engine::deck::DeckSettings;
use crate::engine::log::ThermoLog;
use crate::engine::{Engine, EngineRun, run_engine};
use crate::physics::state::State;
use crate::scene::Scene;
use crate::sim::integrator::{Simulation, next_multiple};

/// The native simulator run as a deck would run it: frames every `dump_every`
/// steps (frame of integration), and step, t, vcm_x, vcm_y every `thermo_every`.
pub fn native_run(scene: &Scene, lab: &State, settings: &DeckSettings) -> anyhow::Result<EngineRun> {
    let mut sim = Simulation::new(scene.setup(), lab)?;
    let snap = Simulation::snapshot;
    let vcm = |sim: &Simulation| {
        let n = sim.len() as f64;
        let s = sim.v.iter().fold(crate::Vec2::zeros(), |a, v| a + v) / n;
        vec![sim.step as f64, sim.time(), s.x, s.y]
    };
    let mut frames = vec![snap(&sim)];
    let mut rows = vec![vcm(&sim)];
    while sim.step < settings.steps {
        let next =
            next_multiple(sim.step, settings.dump_every).min(next_multiple(sim.step, settings.thermo_every));
        sim.advance(next.min(settings.steps) - sim.step)?;
        if sim.step % settings.dump_every == 0 {
            frames.push(snap(&sim));
        }
        if sim.step % settings.thermo_every == 0 {
            rows.push(vcm(&sim));
        }
    }
    let columns = ["Step", "v_t", "v_vcmx", "v_vcmy"].iter().map(|c| c.to_string()).collect();
    Ok(EngineRun { frames, thermo: ThermoLog { columns, rows } })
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
