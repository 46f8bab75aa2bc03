//! What a run samples along the way, as observers (`sim::observer`, after
//! lumol's outputs): each says at which steps it looks at the state, looks
//! (`sample`), and writes its files once the run is over (`finish`).
//!
//! Observers are plain data (serde), so a checkpoint carries them bit for bit.

use super::write;
use crate::Vec2;
use crate::io::{dump, plot};
use crate::observe::density::DensityProfile;
use crate::observe::surface::{self, WaveReading};
use crate::physics::M;
use crate::physics::container::Frame;
use crate::physics::state::{Snapshot, State};
use crate::scene::Scene;
use crate::sim::integrator::Simulation;
use crate::sim::ledger::{Energies, Ledger, budget_error};
use crate::sim::observer::{self, Every, Observer};
use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// An observer of a run, which writes what it saw into the run's folder when
/// the run is over.
pub trait Output: Observer {
    fn finish(&mut self, dir: &Path) -> anyhow::Result<()>;
}

/// rho(y, phase) and the kinetic energy per disc, every `density_every` steps
/// after the transient.
#[derive(Serialize, Deserialize)]
pub struct Density {
    pub at: Every,
    pub profile: DensityProfile,
    /// Sums over the samples of the kinetic energy per disc (lab frame, and
    /// relative to the centre of mass), and the sample count.
    pub kinetic: (f64, f64, u64),
}

impl Output for Density {
    fn finish(&mut self, dir: &Path) -> anyhow::Result<()> {
        write(dir, "density.csv", &self.profile.to_csv())
    }
}

impl Observer for Density {
    fn due(&self, step: u64) -> bool {
        self.at.due(step)
    }
    fn sample(&mut self, sim: &Simulation) {
        self.profile.sample(sim.time(), &sim.x, sim.walls().bottom);
        let (lab, relative) = kinetic_per_disc(sim);
        self.kinetic = (self.kinetic.0 + lab, self.kinetic.1 + relative, self.kinetic.2 + 1);
    }
}

impl Density {
    /// Mean kinetic energy per disc, lab frame and relative to the centre of mass.
    pub fn kinetic_per_disc(&self) -> (f64, f64) {
        let samples = self.kinetic.2.max(1) as f64;
        (self.kinetic.0 / samples, self.kinetic.1 / samples)
    }
}

/// Kinetic energy per disc in the lab frame, and relative to the centre of mass.
fn kinetic_per_disc(sim: &Simulation) -> (f64, f64) {
    let shift = Vec2::new(0.0, sim.setup.container.offset(sim.setup.frame, Frame::Lab, sim.time()).1);
    let n = sim.len() as f64;
    let vcm = sim.v.iter().fold(Vec2::zeros(), |a, v| a + v) / n;
    let (lab, relative) = sim
        .v
        .iter()
        .fold((0.0, 0.0), |(l, r), v| (l + (v + shift).norm_squared(), r + (v - vcm).norm_squared()));
    (0.5 * M * lab / n, 0.5 * M * relative / n)
}

/// h(x) at the sampled phases of every cycle after the transient.
#[derive(Serialize, Deserialize)]
pub struct Surface {
    pub at: surface::Sampling,
    pub xs: Vec<f64>,
    /// Per phase (0 first), one profile per cycle.
    pub profiles: Vec<Vec<Vec<f64>>>,
}

impl Output for Surface {
    fn finish(&mut self, dir: &Path) -> anyhow::Result<()> {
        write(dir, "surface.csv", &self.csv())
    }
}

impl Observer for Surface {
    fn due(&self, step: u64) -> bool {
        self.at.due(step)
    }
    fn sample(&mut self, sim: &Simulation) {
        let profile = self.at.profile(&sim.x, sim.walls().bottom);
        self.profiles[self.at.phase_of(sim.step)].push(profile);
    }
}

impl Surface {
    pub fn new(at: surface::Sampling) -> Surface {
        Surface { at, xs: at.columns(), profiles: vec![Vec::new(); at.phases as usize] }
    }

    /// The reading at each sampled phase, phase 0 first.
    pub fn readings(&self) -> Vec<WaveReading> {
        self.profiles.iter().map(|p| WaveReading::of(p, &self.xs, self.at.width)).collect()
    }

    /// The phase-0 profiles, one per cycle.
    pub fn phase0(&self) -> &[Vec<f64>] {
        &self.profiles[0]
    }

    /// surface.csv: h(x) per sampled cycle and phase (as a fraction of the cycle).
    pub fn csv(&self) -> String {
        let mut s = String::from("cycle,phase,x,h\n");
        let first_cycle = self.at.after / self.at.steps_per_cycle;
        for (p, profiles) in self.profiles.iter().enumerate() {
            let phase = p as f64 / self.at.phases as f64;
            // Phase 0 closes a cycle; the other phases fall inside the next one.
            let start = if p == 0 { first_cycle + 1 } else { first_cycle };
            for (c, h) in profiles.iter().enumerate() {
                for (x, h) in self.xs.iter().zip(h) {
                    let _ = writeln!(s, "{},{phase},{x},{h}", start + c as u64);
                }
            }
        }
        s
    }
}

/// One row of thermo.csv: the state at the end of a cycle and what the cycle booked.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ThermoRow {
    pub cycle: f64,
    pub step: u64,
    pub kinetic: f64,
    pub pair: f64,
    pub wall: f64,
    pub gravity: f64,
    pub total: f64,
    pub work_container: f64,
    pub dissipated_pair_normal: f64,
    pub dissipated_pair_shear: f64,
    pub dissipated_wall: f64,
    pub budget_error: f64,
    pub budget_error_rel: f64,
}

/// The energies and the ledger at the end of every cycle (and at the last step),
/// the budget over the cycles after the transient, and the last whole cycle's
/// state (what an unstable run leaves behind).
#[derive(Serialize, Deserialize)]
pub struct Thermo {
    pub spc: u64,
    pub last_step: u64,
    /// Where the budget window opens: the end of the transient.
    pub window_from: u64,
    pub rows: Vec<ThermoRow>,
    pub last_energies: Energies,
    pub last_ledger: Ledger,
    pub window_start: Option<(Energies, Ledger, u64)>,
    pub last_good: State,
}

impl Thermo {
    pub fn new(sim: &Simulation, spc: u64, last_step: u64, window_from: u64) -> Thermo {
        let e = sim.energies();
        let mut t = Thermo {
            spc,
            last_step,
            window_from,
            rows: Vec::new(),
            last_energies: e,
            last_ledger: Ledger::default(),
            window_start: (window_from == 0).then_some((e, Ledger::default(), 0)),
            last_good: sim.lab_state(),
        };
        t.rows.push(thermo_row(sim, &e, &e, &Ledger::default()));
        t
    }

    /// |dE - (W_in - D)| / D over the window, and the energy dissipated per cycle
    /// there: NaN when the window holds no step.
    pub fn budget(&self, sim: &Simulation) -> (f64, f64) {
        match self.window_start {
            Some((e0, l0, s0)) if sim.step > s0 => {
                let booked = sim.ledger.since(&l0);
                let (_, rel) = budget_error(&e0, &sim.energies(), &booked);
                (rel, booked.dissipated() / ((sim.step - s0) as f64 / self.spc as f64))
            }
            _ => (f64::NAN, f64::NAN),
        }
    }

    pub fn csv(&self) -> anyhow::Result<String> {
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in &self.rows {
            w.serialize(r)?;
        }
        Ok(String::from_utf8(w.into_inner()?)?)
    }
}

impl Output for Thermo {
    fn finish(&mut self, dir: &Path) -> anyhow::Result<()> {
        write(dir, "thermo.csv", &self.csv()?)
    }
}

impl Observer for Thermo {
    fn due(&self, step: u64) -> bool {
        step.is_multiple_of(self.spc) || step == self.last_step
    }
    fn sample(&mut self, sim: &Simulation) {
        let e = sim.energies();
        self.rows.push(thermo_row(sim, &self.last_energies, &e, &sim.ledger.since(&self.last_ledger)));
        self.last_energies = e;
        self.last_ledger = sim.ledger;
        self.last_good = sim.lab_state();
        if sim.step == self.window_from && self.window_start.is_none() {
            self.window_start = Some((e, sim.ledger, sim.step));
        }
    }
}

fn thermo_row(sim: &Simulation, before: &Energies, e: &Energies, booked: &Ledger) -> ThermoRow {
    let (miss, rel) = budget_error(before, e, booked);
    ThermoRow {
        cycle: sim.time(),
        step: sim.step,
        kinetic: e.kinetic,
        pair: e.pair,
        wall: e.wall,
        gravity: e.gravity,
        total: e.total(),
        work_container: booked.work_container,
        dissipated_pair_normal: booked.dissipated_pair_normal,
        dissipated_pair_shear: booked.dissipated_pair_shear,
        dissipated_wall: booked.dissipated_wall,
        budget_error: miss,
        budget_error_rel: rel,
    }
}

/// States dumped as LAMMPS text (trajectory.lammpstrj, snapshots.lammpstrj),
/// appended to their file in the run's folder at each checkpoint, so that a
/// checkpoint carries only the frames since the last one.
#[derive(Serialize, Deserialize)]
pub struct Dump {
    pub at: Every,
    /// The frame the positions and velocities are written in.
    pub frame: Frame,
    pub width: f64,
    /// Its file in the run's folder.
    pub file: String,
    /// Frames not yet in the file.
    pub pending: String,
    /// Bytes in the file so far: a resume cuts the file back to this length.
    pub flushed: u64,
}

/// Pending dump text beyond which it goes to its file between checkpoints.
const PENDING_LIMIT: usize = 1 << 24;

impl Output for Dump {
    fn finish(&mut self, dir: &Path) -> anyhow::Result<()> {
        self.flush(dir)
    }
}

impl Observer for Dump {
    fn due(&self, step: u64) -> bool {
        self.at.due(step)
    }
    fn sample(&mut self, sim: &Simulation) {
        dump_state(&mut self.pending, sim, self.frame, self.width);
    }
}

impl Dump {
    fn new(at: Every, file: &str, scene: &Scene) -> Dump {
        Dump {
            at,
            frame: scene.output.frame,
            width: scene.width,
            file: file.to_string(),
            pending: String::new(),
            flushed: 0,
        }
    }

    /// Append the pending frames to the file in `dir`.
    fn flush(&mut self, dir: &Path) -> anyhow::Result<()> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let path = dir.join(&self.file);
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        f.write_all(self.pending.as_bytes())
            .and_then(|_| f.sync_data())
            .with_context(|| format!("cannot write {}", path.display()))?;
        self.flushed += self.pending.len() as u64;
        self.pending.clear();
        Ok(())
    }

    /// Cut the file in `dir` back to what the checkpoint saw flushed (frames
    /// written after it are written again).
    fn restore(&self, dir: &Path) -> anyhow::Result<()> {
        let path = dir.join(&self.file);
        let on_disk = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        if on_disk < self.flushed {
            bail!(
                "{}: damaged: {on_disk} bytes, the checkpoint saw {} written",
                path.display(),
                self.flushed
            );
        }
        if self.flushed == 0 {
            let _ = std::fs::remove_file(&path);
            return Ok(());
        }
        let f = std::fs::OpenOptions::new().write(true).open(&path)?;
        f.set_len(self.flushed).with_context(|| format!("cannot cut {} back", path.display()))
    }
}

/// Append the simulation's state, seen from `frame`, as one dump frame.
pub fn dump_state(out: &mut String, sim: &Simulation, frame: Frame, width: f64) {
    let s = sim.state_in(frame);
    let (lo, hi) = s.y_range();
    let bottom = sim.setup.container.walls_at(frame, sim.time()).bottom;
    let snapshot = Snapshot { step: sim.step, time: Some(sim.time()), id: s.id, x: s.x, v: s.v };
    dump::render(out, &snapshot, width, (lo.min(bottom), hi + 0.5));
}

/// Everything a run samples, in the order it looks at a step.
#[derive(Serialize, Deserialize)]
pub struct Observers {
    pub density: Density,
    pub trajectory: Dump,
    pub snapshots: Dump,
    pub thermo: Thermo,
    pub surface: Surface,
}

impl Observers {
    /// The observers of `scene`, with the samples of t = 0 taken from `sim`.
    pub fn new(scene: &Scene, sim: &Simulation) -> Observers {
        let o = &scene.output;
        let spc = scene.steps_per_cycle;
        let transient = o.transient_cycles * spc;
        let snapshot_from = scene.steps.saturating_sub(o.snapshot_cycles * spc);
        let snapshot_every = if o.snapshot_cycles > 0 { spc / o.snapshots_per_cycle } else { 0 };
        let mut obs = Observers {
            density: Density {
                at: Every { every: o.density_every, from: 0, after: Some(transient) },
                profile: DensityProfile::new(o.density_bin, o.phase_bins as usize, scene.width),
                kinetic: (0.0, 0.0, 0),
            },
            trajectory: Dump::new(
                Every { every: o.dump_every, from: 0, after: None },
                "trajectory.lammpstrj",
                scene,
            ),
            snapshots: Dump::new(
                Every { every: snapshot_every, from: snapshot_from, after: None },
                "snapshots.lammpstrj",
                scene,
            ),
            thermo: Thermo::new(sim, spc, scene.steps, transient),
            surface: Surface::new(scene.surface_sampling()),
        };
        if o.dump_every > 0 {
            obs.trajectory.sample(sim);
        }
        obs
    }

    fn all(&mut self) -> [&mut dyn Output; 5] {
        [&mut self.density, &mut self.trajectory, &mut self.snapshots, &mut self.thermo, &mut self.surface]
    }

    /// Steps from `step` to the next one any observer is due at, at most
    /// `limit` (the thermo observer is due at the run's last step).
    pub fn ahead(&mut self, step: u64, limit: u64) -> u64 {
        observer::ahead(&self.all().map(|o| o as &mut dyn Observer), step, limit)
    }

    /// Every observer due at the simulation's step looks at it.
    pub fn sample(&mut self, sim: &Simulation) {
        observer::sample_due(&mut self.all().map(|o| o as &mut dyn Observer), sim);
    }

    /// Each observer's files into `dir`: thermo.csv, density.csv, surface.csv,
    /// and the dumps' frames not yet on disk.
    pub fn finish(&mut self, dir: &Path) -> anyhow::Result<()> {
        for o in self.all() {
            o.finish(dir)?;
        }
        Ok(())
    }

    /// Append the dumps' pending frames to their files in `dir`.
    pub fn flush(&mut self, dir: &Path) -> anyhow::Result<()> {
        self.trajectory.flush(dir)?;
        self.snapshots.flush(dir)
    }

    /// Flush the dumps once their pending text grows large (memory stays bounded
    /// between checkpoints).
    pub fn flush_if_large(&mut self, dir: &Path) -> anyhow::Result<()> {
        if self.trajectory.pending.len() + self.snapshots.pending.len() > PENDING_LIMIT {
            self.flush(dir)?;
        }
        Ok(())
    }

    /// Make the dump files in `dir` what they were when the checkpoint was saved.
    pub fn restore(&self, dir: &Path) -> anyhow::Result<()> {
        self.trajectory.restore(dir)?;
        self.snapshots.restore(dir)
    }

    /// Whether any snapshot was dumped.
    pub fn has_snapshots(&self) -> bool {
        self.snapshots.flushed > 0 || !self.snapshots.pending.is_empty()
    }

    /// bed.svg: the snapshots (flushed into `dir`) stacked like the paper's Fig. 1.
    pub fn bed_figure(&self, dir: &Path, scene: &Scene, sim: &Simulation) -> anyhow::Result<String> {
        let path = dir.join(&self.snapshots.file);
        let text =
            std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let frames = dump::parse(&path.display().to_string(), &text)?;
        let bottom_at = |t: f64| sim.setup.container.walls_at(scene.output.frame, t).bottom;
        Ok(plot::bed_snapshots(&frames, scene.width, &bottom_at, &scene.name))
    }
}
