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
    /// The engine against its calibration run ([`calibration`]), positions and
    /// velocities: how far a correct code that differs from it only in
    /// roundoff drifts.
    pub calibration: Vec<f64>,
    pub calibration_velocities: Vec<f64>,
}

/// How many times farther than the engine drifts from its calibration run a
/// correct code may drift from it: an order of magnitude, for the starts and
/// dumps one calibration run does not see. The engines' control checks the
/// margin over eight further starts.
pub const MARGIN: f64 = 10.0;
/// The reordered calibration run's skin, as a multiple of the compared runs'.
const REORDERED_SKIN: f64 = 1.5;

impl Exactness {
    /// The drifts of `d` in floors `f` after step 0, positions then velocities;
    /// a distance or floor that is not finite is infinitely many floors.
    fn in_floors<'a>(&'a self, d: &'a [f64], dv: &'a [f64]) -> impl Iterator<Item = f64> + 'a {
        let ratio = |d: &f64, f: &f64| {
            if d.is_finite() && f.is_finite() { d / f.max(f64::MIN_POSITIVE) } else { f64::INFINITY }
        };
        let positions = d.iter().zip(&self.floor).skip(1).map(move |(d, f)| ratio(d, f));
        positions.chain(dv.iter().zip(&self.velocity_floor).skip(1).map(move |(d, f)| ratio(d, f)))
    }

    /// The largest drift, in one-ulp floors, of the engine from its calibration run.
    pub fn calibration_floors(&self) -> f64 {
        self.in_floors(&self.calibration, &self.calibration_velocities).fold(0.0, f64::max)
    }

    /// The floor factor for this law and engine: [`MARGIN`] times
    /// [`Self::calibration_floors`]. Infinite when that run cannot calibrate:
    /// it did not drift at all (the engine did not read the moved state), or
    /// drifted by a number that is not finite.
    pub fn factor(&self) -> f64 {
        let r = self.calibration_floors();
        if r > 0.0 && r.is_finite() { MARGIN * r } else { f64::INFINITY }
    }

    /// The worst ratio of native-vs-engine to factor x floor, of the positions
    /// and of the velocities, over the dumps after step 0 (below 1 passes). At
    /// step 0 all runs start from one state, so any difference there (an engine
    /// in another frame has other velocities) is infinitely bad; so is a
    /// non-finite distance or floor, a factor that could not be calibrated, or
    /// no dump to compare.
    pub fn worst_floor_ratio(&self) -> f64 {
        let n = self.native_vs_engine.len();
        let lengths = [
            self.floor.len(),
            self.velocities.len(),
            self.velocity_floor.len(),
            self.calibration.len(),
            self.calibration_velocities.len(),
        ];
        if n < 2 || lengths != [n; 5] {
            return f64::INFINITY;
        }
        // Every run starts from the same velocities (Yade's calibration one ulp away in position).
        let at_start = [self.native_vs_engine[0], self.velocities[0], self.calibration_velocities[0]];
        if at_start != [0.0; 3] || !self.factor().is_finite() {
            return f64::INFINITY;
        }
        self.in_floors(&self.native_vs_engine, &self.velocities).fold(0.0, f64::max) / self.factor()
    }
    pub fn last(&self) -> f64 {
        *self.native_vs_engine.last().unwrap_or(&f64::NAN)
    }
}

/// `lab` with every disc moved by one ulp, in x and y, in alternating directions.
pub fn every_disc_moved(lab: &State) -> State {
    let mut s = lab.clone();
    for (i, p) in s.x.iter_mut().enumerate() {
        if i % 2 == 0 {
            p.x = p.x.next_up();
            p.y = p.y.next_down();
        } else {
            p.x = p.x.next_down();
            p.y = p.y.next_up();
        }
    }
    s
}

/// `lab` listed in reverse, each atom keeping its position and velocity but the
/// ids handed out again in the new order.
pub fn reversed(lab: &State) -> State {
    let back = |a: &[crate::Vec2]| a.iter().rev().copied().collect();
    State { id: lab.id.clone(), x: back(&lab.x), v: back(&lab.v) }
}

/// Frames of a run from [`reversed`]`(lab)` given back `lab`'s ids, in id order.
pub fn restored(frames: &[Snapshot], lab: &State) -> anyhow::Result<Vec<Snapshot>> {
    let n = lab.id.len();
    // Reversed atom j (id lab.id[j]) is lab's atom n - 1 - j.
    let original: std::collections::HashMap<u64, u64> =
        (0..n).map(|j| (lab.id[j], lab.id[n - 1 - j])).collect();
    frames
        .iter()
        .map(|f| {
            let mut atoms: Vec<(u64, crate::Vec2, crate::Vec2)> = Vec::with_capacity(f.id.len());
            for (k, id) in f.id.iter().enumerate() {
                let Some(&old) = original.get(id) else {
                    bail!("frame {} holds atom {id}, not in the start", f.step)
                };
                atoms.push((old, f.x[k], f.v[k]));
            }
            atoms.sort_by_key(|a| a.0);
            let (id, x, v) =
                (atoms.iter().map(|a| a.0), atoms.iter().map(|a| a.1), atoms.iter().map(|a| a.2));
            Ok(Snapshot { step: f.step, time: f.time, id: id.collect(), x: x.collect(), v: v.collect() })
        })
        .collect()
}

/// The engine's calibration run, a correct code that differs from the engine
/// only in roundoff: its start and deck settings. LAMMPS and LIGGGHTS
/// reordered, as native is to them (native computes their contacts in their
/// arithmetic): the atoms listed in [`reversed`] order, unsorted so that they
/// sum in file order, with a wider skin. Yade cannot be reordered so (reversed,
/// its run is the same to the bit, its sums following its collider; on two
/// threads it drifts half a floor, where native, whose arithmetic is not
/// Yade's, is 5 to 70 floors away): every disc moved by one ulp, every force
/// rounded otherwise at once. [`calibrated`] reads its frames back.
pub fn calibration(engine: Engine, lab: &State, settings: &DeckSettings) -> (State, DeckSettings) {
    match engine {
        Engine::Yade => (every_disc_moved(lab), settings.clone()),
        Engine::Lammps | Engine::Liggghts => (
            reversed(lab),
            DeckSettings { sort_atoms: false, skin: REORDERED_SKIN * settings.skin, ..settings.clone() },
        ),
    }
}

/// A calibration run's frames in `lab`'s ids.
pub fn calibrated(engine: Engine, frames: &[Snapshot], lab: &State) -> anyhow::Result<Vec<Snapshot>> {
    match engine {
        Engine::Yade => Ok(frames.to_vec()),
        Engine::Lammps | Engine::Liggghts => restored(frames, lab),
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
    let (start, calibrating) = calibration(engine, lab, &settings);
    let calibration = run_engine(engine, engine_scene, &start, &calibrating, &dir.join("engine_calibration"))
        .with_context(|| format!("{} calibration run", engine.name()))?;
    let calibration = calibrated(engine, &calibration.frames, lab)?;
    let native = super::native_run(scene, lab, &settings)?.frames;
    // The engine's first frame must be its deck's initial state, bit for bit
    // (a deck of another scene starts where that scene does: the verdict, not
    // this check, sees it).
    let start = engine_scene.container().shift(lab, Frame::Lab, engine_scene.frame, 0.0);
    if reference.frames.first().is_none_or(|f| f.x != start.x || f.v != start.v) {
        bail!("{} did not read the initial state exactly", engine.name());
    }
    of_frames(engine, scene, &native, &reference.frames, &moved.frames, &calibration)
}

/// The distances of the native frames from the engine's, and of the engine's
/// from its one-ulp run's and its calibration run's, frame by frame. A position that is not a finite
/// number makes its frame's distance NaN (see [`max_distance`]), which no
/// verdict passes.
pub fn of_frames(
    engine: Engine,
    scene: &Scene,
    native: &[Snapshot],
    reference: &[Snapshot],
    moved: &[Snapshot],
    calibration: &[Snapshot],
) -> anyhow::Result<Exactness> {
    if native.len() != reference.len()
        || moved.len() != reference.len()
        || calibration.len() != reference.len()
    {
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
        calibration: Vec::new(),
        calibration_velocities: Vec::new(),
    };
    for (((n, e), m), a) in native.iter().zip(reference).zip(moved).zip(calibration) {
        if n.step != e.step {
            bail!("step mismatch: native {} vs {} {}", n.step, engine.name(), e.step);
        }
        out.steps.push(n.step);
        out.native_vs_engine.push(max_distance(n, e)?);
        out.floor.push(max_distance(e, m)?);
        out.velocities.push(max_velocity_difference(n, e)?);
        out.velocity_floor.push(max_velocity_difference(e, m)?);
        out.calibration.push(max_distance(e, a)?);
        out.calibration_velocities.push(max_velocity_difference(e, a)?);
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

    /// Native drifting by `d`, the engine's floor `f`; the calibration run drifts as native does.
    fn at(d: Vec<f64>, f: Vec<f64>) -> Exactness {
        Exactness {
            engine: "lammps".into(),
            model: "wca".into(),
            frame: "lab".into(),
            steps: (0..d.len() as u64).collect(),
            velocities: d.clone(),
            velocity_floor: f.clone(),
            calibration: d.clone(),
            calibration_velocities: d.clone(),
            native_vs_engine: d,
            floor: f,
        }
    }

    #[test]
    fn a_nan_distance_or_nothing_to_compare_never_passes() {
        let good = at(vec![0.0, 1e-12, 2e-12], vec![0.0, 1e-13, 1e-13]);
        assert_eq!((good.calibration_floors(), good.factor()), (20.0, 200.0));
        assert!((good.worst_floor_ratio() - 0.1).abs() < 1e-12);
        assert_eq!(
            at(vec![0.0, f64::NAN, 2e-12], vec![0.0, 1e-13, 1e-13]).worst_floor_ratio(),
            f64::INFINITY
        );
        assert_eq!(at(vec![0.0, 1e-12], vec![0.0, f64::NAN]).worst_floor_ratio(), f64::INFINITY);
        assert_eq!(at(vec![0.0], vec![0.0]).worst_floor_ratio(), f64::INFINITY);
        // Velocities count on their own: positions that agree do not hide them.
        let mut fast = good.clone();
        fast.velocities[2] = 1e-9;
        assert!(fast.worst_floor_ratio() > 40.0, "{}", fast.worst_floor_ratio());
        // A start that differs (in velocity alone, as another frame's does) never passes.
        let mut other_frame = good.clone();
        other_frame.velocities[0] = 7.5;
        assert_eq!(other_frame.worst_floor_ratio(), f64::INFINITY);
    }

    /// The factor is the margin times the calibration run's drift: native up to
    /// that passes, beyond it fails; a calibration run that did not drift or
    /// drifted by NaN calibrates nothing.
    #[test]
    fn the_factor_is_the_margin_over_the_calibration_run_and_must_calibrate() {
        let mut r = at(vec![0.0, 1e-12, 2e-12], vec![0.0, 1e-13, 1e-13]);
        r.native_vs_engine = vec![0.0, 1e-12, MARGIN * 2e-12];
        assert!((r.worst_floor_ratio() - 1.0).abs() < 1e-12);
        r.native_vs_engine[2] *= 1.1;
        assert!(r.worst_floor_ratio() > 1.0);
        let mut still = at(vec![0.0, 1e-12, 2e-12], vec![0.0, 1e-13, 1e-13]);
        still.calibration = vec![0.0; 3];
        still.calibration_velocities = vec![0.0; 3];
        assert_eq!((still.factor(), still.worst_floor_ratio()), (f64::INFINITY, f64::INFINITY));
        let mut nan = at(vec![0.0, 1e-12, 2e-12], vec![0.0, 1e-13, 1e-13]);
        nan.calibration[1] = f64::NAN;
        assert_eq!(nan.worst_floor_ratio(), f64::INFINITY);
    }

    /// A reversed start's frames come back with the start's ids, in id order.
    #[test]
    fn a_reversed_start_is_restored_atom_for_atom() {
        use crate::Vec2;
        let lab = State {
            id: vec![3, 5, 9],
            x: vec![Vec2::new(1.0, 0.0), Vec2::new(2.0, 0.0), Vec2::new(3.0, 0.0)],
            v: vec![Vec2::new(0.1, 0.0), Vec2::new(0.2, 0.0), Vec2::new(0.3, 0.0)],
        };
        let r = reversed(&lab);
        assert_eq!((r.id.clone(), r.x[0], r.v[2]), (vec![3, 5, 9], lab.x[2], lab.v[0]));
        // An engine dumps in id order: the reversed start as it reads it.
        let dumped = Snapshot { step: 0, time: None, id: r.id.clone(), x: r.x.clone(), v: r.v.clone() };
        let back = restored(std::slice::from_ref(&dumped), &lab).unwrap();
        assert_eq!(
            (back[0].id.clone(), back[0].x.clone(), back[0].v.clone()),
            (lab.id.clone(), lab.x.clone(), lab.v.clone())
        );
        let stranger = Snapshot { id: vec![3, 5, 10], ..dumped };
        assert!(restored(&[stranger], &lab).is_err());
    }
}
