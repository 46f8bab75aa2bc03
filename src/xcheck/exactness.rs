//! Trajectory exactness: native and engine runs from the same initial data,
//! dumped every few steps, compared atom by atom.
//!
//! Collisions amplify roundoff exponentially, so a difference means nothing
//! without a floor measured in the same run: the engine re-run from the same
//! state with one coordinate moved by one ulp. Two codes that compute the same
//! forces in a different order differ by about that floor; a code that computes
//! something else departs from it.

use crate::engine::deck::DeckSettings;
use crate::engine::{Engine, run_engine};
use crate::observe::distance::{max_distance, max_velocity_difference};
use crate::physics::container::Frame;
use crate::physics::state::{Snapshot, State};
use crate::scene::Scene;
use crate::sim::integrator::SKIN;
use crate::sim::neighbour::NeighbourList;
use anyhow::{Context, bail};
use std::path::Path;

/// Difference against step, for each pair of runs.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Exactness {
    pub engine: String,
    pub model: String,
    pub frame: String,
    pub steps: Vec<u64>,
    /// max |x_native - x_engine|
    pub native_vs_engine: Vec<f64>,
    /// max |x_engine - x_engine(one ulp moved)|
    pub floor: Vec<f64>,
    /// max |v_native - v_engine|, and its floor, as for the positions.
    pub velocities: Vec<f64>,
    pub velocity_floor: Vec<f64>,
}

/// How many one-ulp floors a correct code that sums in another order may drift
/// from an engine. The engines' control checks it each run: LAMMPS with its
/// atoms unsorted (the same physics summed in native's order) against LAMMPS,
/// over the control's starts and dumps, must stay within it.
pub const FLOOR_FACTOR: f64 = 100.0;

impl Exactness {
    /// The worst ratio of native-vs-engine to FLOOR_FACTOR x floor, of the
    /// positions and of the velocities, over the dumps after step 0 (below 1
    /// passes). At step 0 both runs start from one state, so any difference
    /// there (an engine in another frame has other velocities) is infinitely
    /// bad; so is a non-finite distance or floor, or no dump to compare.
    pub fn worst_floor_ratio(&self) -> f64 {
        let n = self.native_vs_engine.len();
        if n < 2 || [self.floor.len(), self.velocities.len(), self.velocity_floor.len()] != [n; 3] {
            return f64::INFINITY;
        }
        if self.native_vs_engine[0] != 0.0 || self.velocities[0] != 0.0 {
            return f64::INFINITY;
        }
        let ratio = |d: &f64, f: &f64| {
            if d.is_finite() && f.is_finite() {
                d / (FLOOR_FACTOR * f.max(f64::MIN_POSITIVE))
            } else {
                f64::INFINITY
            }
        };
        let positions = self.native_vs_engine.iter().zip(&self.floor).skip(1).map(|(d, f)| ratio(d, f));
        let velocities = self.velocities.iter().zip(&self.velocity_floor).skip(1).map(|(d, f)| ratio(d, f));
        positions.chain(velocities).fold(0.0, f64::max)
    }
    pub fn last(&self) -> f64 {
        *self.native_vs_engine.last().unwrap_or(&f64::NAN)
    }
}

/// The atom with the most contacts (lowest index among equals): a one-ulp kick
/// there enters the contact network at once, instead of rounding away or
/// spreading slowly from a corner.
pub fn most_contacted(lab: &State, range: f64) -> usize {
    let mut nl = NeighbourList::new(range, 0.0);
    if nl.build(&lab.x).is_err() {
        return 0;
    }
    let contacts = nl.contact_counts(&lab.x);
    (0..lab.x.len()).max_by_key(|&i| (contacts[i], std::cmp::Reverse(i))).unwrap_or(0)
}

/// The same state with one coordinate of the most contacted atom moved by one ulp.
pub fn one_ulp_moved(lab: &State, range: f64) -> State {
    let mut moved = lab.clone();
    let i = most_contacted(lab, range);
    moved.x[i].x = moved.x[i].x.next_up();
    moved
}

/// Run native, engine and the one-ulp engine run from `lab` for `steps`, dumping every `every`.
pub fn compare(
    engine: Engine,
    scene: &Scene,
    lab: &State,
    steps: u64,
    every: u64,
    dir: &Path,
) -> anyhow::Result<Exactness> {
    compare_scenes(engine, scene, scene, lab, steps, every, dir)
}

/// As [`compare`], with the engine given its own scene (to prove that the check
/// sees a wrong parameter).
pub fn compare_scenes(
    engine: Engine,
    scene: &Scene,
    engine_scene: &Scene,
    lab: &State,
    steps: u64,
    every: u64,
    dir: &Path,
) -> anyhow::Result<Exactness> {
    let settings =
        DeckSettings { steps, skin: SKIN, dump_every: every, thermo_every: every, sort_atoms: true };
    let reference = run_engine(engine, engine_scene, lab, &settings, &dir.join("engine"))
        .with_context(|| format!("{} run", engine.name()))?;
    let moved = run_engine(
        engine,
        engine_scene,
        &one_ulp_moved(lab, scene.range()),
        &settings,
        &dir.join("engine_ulp"),
    )
    .with_context(|| format!("{} one-ulp run", engine.name()))?;
    let native = super::native_run(scene, lab, &settings)?.frames;
    // The engine's first frame must be its deck's initial state, bit for bit
    // (a deck of another scene starts where that scene does: the verdict, not
    // this check, sees it).
    let start = engine_scene.container().shift(lab, Frame::Lab, engine_scene.frame, 0.0);
    if reference.frames.first().is_none_or(|f| f.x != start.x || f.v != start.v) {
        bail!("{} did not read the initial state exactly", engine.name());
    }
    of_frames(engine, scene, &native, &reference.frames, &moved.frames)
}

/// The distances of the native frames from the engine's, and of the engine's
/// from its one-ulp run's, frame by frame. A position that is not a finite
/// number makes its frame's distance NaN (see [`max_distance`]), which no
/// verdict passes.
pub fn of_frames(
    engine: Engine,
    scene: &Scene,
    native: &[Snapshot],
    reference: &[Snapshot],
    moved: &[Snapshot],
) -> anyhow::Result<Exactness> {
    if native.len() != reference.len() || moved.len() != reference.len() {
        bail!("{} dumped {} frames, the native run {}", engine.name(), reference.len(), native.len());
    }
    let mut out = Exactness {
        engine: engine.name().to_string(),
        model: scene.model.name().to_string(),
        frame: scene.frame.name().to_string(),
        steps: Vec::new(),
        native_vs_engine: Vec::new(),
        floor: Vec::new(),
        velocities: Vec::new(),
        velocity_floor: Vec::new(),
    };
    for ((n, e), m) in native.iter().zip(reference).zip(moved) {
        if n.step != e.step {
            bail!("step mismatch: native {} vs {} {}", n.step, engine.name(), e.step);
        }
        out.steps.push(n.step);
        out.native_vs_engine.push(max_distance(n, e)?);
        out.floor.push(max_distance(e, m)?);
        out.velocities.push(max_velocity_difference(n, e)?);
        out.velocity_floor.push(max_velocity_difference(e, m)?);
    }
    Ok(out)
}

/// Same comparison between two engines (no native run): how far apart they are.
pub fn compare_engines(
    a: Engine,
    b: Engine,
    scene: &Scene,
    lab: &State,
    steps: u64,
    every: u64,
    dir: &Path,
) -> anyhow::Result<Vec<(u64, f64)>> {
    let settings =
        DeckSettings { steps, skin: SKIN, dump_every: every, thermo_every: every, sort_atoms: true };
    let ra = run_engine(a, scene, lab, &settings, &dir.join(a.slug()))?;
    let rb = run_engine(b, scene, lab, &settings, &dir.join(b.slug()))?;
    ra.frames.iter().zip(&rb.frames).map(|(x, y)| Ok((x.step, max_distance(x, y)?))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nan_distance_or_nothing_to_compare_never_passes() {
        let at = |d: Vec<f64>, f: Vec<f64>| Exactness {
            engine: "lammps".into(),
            model: "wca".into(),
            frame: "lab".into(),
            steps: (0..d.len() as u64).collect(),
            velocities: d.clone(),
            velocity_floor: f.clone(),
            native_vs_engine: d,
            floor: f,
        };
        assert!(at(vec![0.0, 1e-12, 2e-12], vec![0.0, 1e-13, 1e-13]).worst_floor_ratio() < 1.0);
        assert_eq!(
            at(vec![0.0, f64::NAN, 2e-12], vec![0.0, 1e-13, 1e-13]).worst_floor_ratio(),
            f64::INFINITY
        );
        assert_eq!(at(vec![0.0, 1e-12], vec![0.0, f64::NAN]).worst_floor_ratio(), f64::INFINITY);
        assert_eq!(at(vec![0.0], vec![0.0]).worst_floor_ratio(), f64::INFINITY);
        // Velocities count on their own: positions that agree do not hide them.
        let mut fast = at(vec![0.0, 1e-12, 2e-12], vec![0.0, 1e-13, 1e-13]);
        fast.velocities[2] = 1e-9;
        assert!(fast.worst_floor_ratio() > 50.0, "{}", fast.worst_floor_ratio());
        // A start that differs (in velocity alone, as another frame's does) never passes.
        let mut other_frame = at(vec![0.0, 1e-12, 2e-12], vec![0.0, 1e-13, 1e-13]);
        other_frame.velocities[0] = 7.5;
        assert_eq!(other_frame.worst_floor_ratio(), f64::INFINITY);
    }
}
