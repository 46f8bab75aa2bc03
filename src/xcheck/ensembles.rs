//! Statistics where chaos makes trajectories diverge: ensembles over seeds of
//! what a run shows, computed from dumps and thermo by the native observables.
//!
//! Per run: rho(y, phase), the kinetic energy and the granular temperature per
//! phase after the transient;
//! the energy dissipated per cycle from the budget, D = W_in - dE, where the
//! container's work comes from a momentum balance (below) and E from the dumped
//! states at the cycle boundaries; the heap wavelength from h(x) at phase 0; and,
//! in a separate free-cooling run with the drive off, the energy lost in a cycle.

use crate::engine::EngineRun;
use crate::observe::density::DensityProfile;
use crate::observe::statistics::{Comparison, Estimate, compare, estimate};
use crate::observe::surface;
use crate::physics::M;
use crate::physics::container::Frame;
use crate::physics::setup::Setup;
use crate::physics::state::{Snapshot, State};
use crate::scene::{Drive, Scene};
use crate::sim::integrator::energies_of;
use crate::sim::ledger::Energies;
use anyhow::{Context, bail};

/// What one run (native or engine) shows.
#[derive(Debug, Clone)]
pub struct RunObservables {
    pub density: DensityProfile,
    /// Mean kinetic energy per disc (lab frame) in each phase bin.
    pub kinetic_per_phase: Vec<f64>,
    /// Mean kinetic energy per disc about the centre-of-mass velocity, per phase bin.
    pub temperature_per_phase: Vec<f64>,
    /// Mean over the cycles after the transient of W_in - dE.
    pub dissipated_per_cycle: f64,
    /// Heap count W / lambda of the run's significant wave pattern (the
    /// detector's evidence over its sampled phases); None where it has none,
    /// or where it was not asked for.
    pub heaps: Option<f64>,
}

/// Work of the container on the discs between thermo samples i0 and i1.
///
/// The walls' total force is F_w = M dV/dt - M b(t) (pair forces cancel), with V the
/// centre-of-mass velocity in the frame of integration and b the body acceleration
/// (-g_s in the lab; -g_s - a_b in the container frame). Integrating F_w,y v_b by parts,
///   W_in = M ([V v_b] - int V a_b dt + g_s [y_b]) (+ M [v_b^2 / 2] in the container frame),
/// where only int V a_b dt needs the samples (trapezoid rule).
pub fn work_by_container(scene: &Scene, t: &[f64], vy: &[f64], i0: usize, i1: usize) -> f64 {
    let c = scene.container();
    let mass = M * scene.n as f64;
    let (t0, t1) = (t[i0], t[i1]);
    let integral: f64 =
        (i0..i1).map(|i| 0.5 * (t[i + 1] - t[i]) * (vy[i] * c.a_b(t[i]) + vy[i + 1] * c.a_b(t[i + 1]))).sum();
    let mut w =
        mass * (vy[i1] * c.v_b(t1) - vy[i0] * c.v_b(t0) - integral + scene.g_s * (c.y_b(t1) - c.y_b(t0)));
    if scene.frame == Frame::Container {
        w += mass * 0.5 * (c.v_b(t1).powi(2) - c.v_b(t0).powi(2));
    }
    w
}

/// The observables of one run of `scene`.
/// A run's observables; its heap count only when `heaps` (its tests cost
/// permutations at every sampled phase).
pub fn observe(scene: &Scene, run: &EngineRun, heaps: bool) -> anyhow::Result<RunObservables> {
    let spc = scene.steps_per_cycle;
    let dt = scene.dt();
    let from = scene.output.transient_cycles * spc;
    let setup = scene.setup();
    let container = setup.container;
    let o = &scene.output;
    let mut density = DensityProfile::new(o.density_bin, o.phase_bins as usize, scene.width);
    // Per phase bin: frames, and the sums of kinetic energy and temperature.
    let mut frames = vec![0u64; o.phase_bins as usize];
    let (mut ke, mut temperature) = (vec![0.0; frames.len()], vec![0.0; frames.len()]);
    let mut energy_at: Vec<(u64, f64)> = Vec::new();
    for f in &run.frames {
        let t = f.step as f64 * dt;
        if f.step > from {
            let bottom = setup.walls_at(t).bottom;
            density.sample(t, &f.x, bottom);
            let dv = container.offset(scene.frame, Frame::Lab, t).1;
            let k: f64 = f.v.iter().map(|v| 0.5 * M * (v.x * v.x + (v.y + dv) * (v.y + dv))).sum::<f64>()
                / f.x.len() as f64;
            let p = density.phase_bin(t);
            temperature[p] += granular_temperature(&f.v);
            ke[p] += k;
            frames[p] += 1;
        }
        if f.step >= from && f.step % spc == 0 {
            let e = frame_energies(&setup, t, f)?;
            energy_at.push((f.step, e.total()));
        }
    }
    let steps = run.thermo.column("Step").context("thermo has no Step column")?;
    let vy = run.thermo.column("v_vcmy").context("thermo has no v_vcmy column")?;
    let t: Vec<f64> = steps.iter().map(|s| s * dt).collect();
    let index_of = |step: u64| steps.iter().position(|&s| s as u64 == step);
    let mut losses = Vec::new();
    for w in energy_at.windows(2) {
        let (Some(i0), Some(i1)) = (index_of(w[0].0), index_of(w[1].0)) else {
            bail!("thermo lacks the cycle boundary steps {} or {}", w[0].0, w[1].0);
        };
        losses.push(work_by_container(scene, &t, &vy, i0, i1) - (w[1].1 - w[0].1));
    }
    if losses.is_empty() {
        bail!("no whole cycle after the transient of {} cycles", scene.output.transient_cycles);
    }
    let heaps = heaps.then(|| {
        let at = scene.surface_sampling();
        let xs = at.columns();
        let readings: Vec<surface::WaveReading> = at
            .profiles_by_phase(&run.frames, dt, |t| setup.walls_at(t).bottom)
            .iter()
            .map(|profiles| surface::WaveReading::of(profiles, &xs, scene.width))
            .collect();
        surface::Evidence::of(&readings).heaps
    });
    let per_frame = |sums: Vec<f64>| -> Vec<f64> {
        sums.iter().zip(&frames).map(|(s, &n)| if n > 0 { s / n as f64 } else { f64::NAN }).collect()
    };
    Ok(RunObservables {
        temperature_per_phase: per_frame(temperature),
        density,
        kinetic_per_phase: per_frame(ke),
        dissipated_per_cycle: losses.iter().sum::<f64>() / losses.len() as f64,
        heaps: heaps.flatten(),
    })
}

/// Kinetic energy per disc about the centre-of-mass velocity (the same in every frame).
fn granular_temperature(v: &[crate::Vec2]) -> f64 {
    let n = v.len() as f64;
    let mean = v.iter().sum::<crate::Vec2>() / n;
    v.iter().map(|v| 0.5 * M * (v - mean).norm_squared()).sum::<f64>() / n
}

/// The free-cooling scene: the same bed with the drive off, for one cycle.
pub fn free_cooling_scene(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    s.drive = Drive::Amplitude(0.0);
    s.steps = scene.steps_per_cycle;
    s.output.transient_cycles = 0;
    s
}

/// The start of a free-cooling run: the state relative to the container at the
/// last dumped quarter-cycle phase (container at rest there), as a lab state of
/// the still container.
pub fn free_cooling_start(scene: &Scene, run: &EngineRun) -> anyhow::Result<State> {
    let spc = scene.steps_per_cycle;
    let f: &Snapshot = run
        .frames
        .iter()
        .rev()
        .find(|f| f.step % spc == spc / 4)
        .context("no frame at a quarter-cycle phase")?;
    let t = f.step as f64 * scene.dt();
    Ok(scene.container().shift(&f.state(), scene.frame, Frame::Container, t))
}

/// The energies of an engine's dumped frame, or which atom of which frame makes
/// them unmeasurable.
fn frame_energies(setup: &Setup, t: f64, f: &Snapshot) -> anyhow::Result<Energies> {
    energies_of(setup, t, &f.x, &f.v).map_err(|e| {
        anyhow::anyhow!(
            "{}, frame of step {}: atom {} at ({:.6e}, {:.6e}): {e}",
            crate::engine::TRAJECTORY,
            f.step,
            f.id[e.index],
            e.x,
            e.y
        )
    })
}

/// Energy lost over a free-cooling run (no work is done on the bed).
pub fn free_cooling_loss(cooling: &Scene, run: &EngineRun) -> anyhow::Result<f64> {
    let (a, b) = (run.frames.first().context("no frames")?, run.frames.last().context("no frames")?);
    let setup = cooling.setup();
    let e = |f: &Snapshot| frame_energies(&setup, f.step as f64 * cooling.dt(), f).map(|e| e.total());
    Ok(e(a)? - e(b)?)
}

/// Counts per seed below which a density bin is pooled: the normal approximation
/// of a Poisson count, which the z-test relies on, needs about 10.
pub const MIN_COUNTS_PER_SEED: f64 = 10.0;

/// rho(y, phase) compared bin by bin where every seed of both ensembles expects at
/// least [`MIN_COUNTS_PER_SEED`] discs in the bin; per phase, the sparser bins (the
/// tail above the bed, the air gap below it) are pooled into one bin, so they are
/// compared too, with counts large enough for the test to mean something.
pub fn compare_density(
    a: &[RunObservables],
    b: &[RunObservables],
    height_bins: usize,
    alpha: f64,
) -> Comparison {
    let d0 = &a[0].density;
    let per_bin = |r: &RunObservables, p: usize, bin: usize| r.density.rho(p, bin);
    let counts = |runs: &[RunObservables], p: usize, bin: usize| {
        runs.iter()
            .map(|r| per_bin(r, p, bin) * r.density.width * r.density.bin * r.density.samples(p) as f64)
            .fold(f64::INFINITY, f64::min)
    };
    let (mut na, mut nb) = (Vec::new(), Vec::new());
    for p in 0..d0.phase_bins() {
        let populated: Vec<bool> = (0..height_bins)
            .map(|bin| counts(a, p, bin) >= MIN_COUNTS_PER_SEED && counts(b, p, bin) >= MIN_COUNTS_PER_SEED)
            .collect();
        for bin in (0..height_bins).filter(|&bin| populated[bin]) {
            na.push(estimate(&a.iter().map(|r| per_bin(r, p, bin)).collect::<Vec<_>>()));
            nb.push(estimate(&b.iter().map(|r| per_bin(r, p, bin)).collect::<Vec<_>>()));
        }
        let pooled = |r: &RunObservables| {
            (0..height_bins).filter(|&bin| !populated[bin]).map(|bin| per_bin(r, p, bin)).sum::<f64>()
        };
        na.push(estimate(&a.iter().map(pooled).collect::<Vec<_>>()));
        nb.push(estimate(&b.iter().map(pooled).collect::<Vec<_>>()));
    }
    let mut c = compare("rho(y, phase)", na, nb, alpha);
    c.tolerance = format!(
        "{}; bins a seed expects fewer than {MIN_COUNTS_PER_SEED} discs in are pooled per phase",
        c.tolerance
    );
    c
}

/// Ensemble estimates of each metric from the runs of many seeds.
pub struct Ensemble {
    pub density: Vec<Estimate>,
    pub density_bins: (usize, usize),
    pub kinetic: Vec<Estimate>,
    pub temperature: Vec<Estimate>,
    pub dissipated: Estimate,
    pub free_cooling: Estimate,
    pub heaps: Option<Estimate>,
}

pub fn ensemble(runs: &[RunObservables], cooling: &[f64], height_bins: usize) -> Ensemble {
    let phases = runs[0].density.phase_bins();
    let mut density = Vec::new();
    for p in 0..phases {
        // A phase no run sampled has no bins; one some runs missed is a NaN.
        let sampled = runs.iter().any(|r| r.density.samples(p) > 0);
        for b in 0..height_bins {
            density.push(if sampled {
                estimate(&runs.iter().map(|r| r.density.rho(p, b)).collect::<Vec<_>>())
            } else {
                Estimate::ABSENT
            });
        }
    }
    let per_phase = |of: fn(&RunObservables) -> &[f64]| -> Vec<Estimate> {
        (0..phases).map(|p| estimate(&runs.iter().map(|r| of(r)[p]).collect::<Vec<_>>())).collect()
    };
    let kinetic = per_phase(|r| &r.kinetic_per_phase);
    let temperature = per_phase(|r| &r.temperature_per_phase);
    // A run without heaps is a NaN among the others, not left out.
    let heaps: Vec<f64> = runs.iter().map(|r| r.heaps.unwrap_or(f64::NAN)).collect();
    Ensemble {
        density,
        density_bins: (phases, height_bins),
        kinetic,
        temperature,
        dissipated: estimate(&runs.iter().map(|r| r.dissipated_per_cycle).collect::<Vec<_>>()),
        free_cooling: estimate(cooling),
        heaps: runs.iter().any(|r| r.heaps.is_some()).then(|| estimate(&heaps)),
    }
}
