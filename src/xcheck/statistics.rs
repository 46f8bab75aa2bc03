//! Statistics where chaos makes trajectories diverge: ensembles over seeds of
//! what a run shows, computed from dumps and thermo by the native observables.
//!
//! Per run: rho(y, phase) and the kinetic energy per phase after the transient;
//! the energy dissipated per cycle from the budget, D = W_in - dE, where the
//! container's work comes from a momentum balance (below) and E from the dumped
//! states at the cycle boundaries; the heap wavelength from h(x) at phase 0; and,
//! in a separate free-cooling run with the drive off, the energy lost in a cycle.

use crate::Vec2;
use crate::contact::M;
use crate::container::Frame as RefFrame;
use crate::engine::EngineRun;
use crate::integrator::{LabState, energies_of};
use crate::io::dump::Frame;
use crate::observe::density::DensityProfile;
use crate::observe::surface;
use crate::scene::{Drive, Scene};
use anyhow::{Context, bail};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// What one run (native or engine) shows.
#[derive(Debug, Clone)]
pub struct RunObservables {
    pub density: DensityProfile,
    /// Mean kinetic energy per disc (lab frame) in each phase bin.
    pub kinetic_per_phase: Vec<f64>,
    /// Mean over the cycles after the transient of W_in - dE.
    pub dissipated_per_cycle: f64,
    /// Heap count W / lambda from h(x) at phase 0 after the transient.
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
    let integral: f64 = (i0..i1).map(|i| 0.5 * (t[i + 1] - t[i]) * (vy[i] * c.a_b(t[i]) + vy[i + 1] * c.a_b(t[i + 1]))).sum();
    let mut w = mass * (vy[i1] * c.v_b(t1) - vy[i0] * c.v_b(t0) - integral + scene.g_s * (c.y_b(t1) - c.y_b(t0)));
    if scene.frame == RefFrame::Container {
        w += mass * 0.5 * (c.v_b(t1).powi(2) - c.v_b(t0).powi(2));
    }
    w
}

fn lab_velocity_shift(scene: &Scene, t: f64) -> f64 {
    scene.container().to_lab(scene.frame, t).1
}

/// The observables of one run of `scene`.
pub fn observe(scene: &Scene, run: &EngineRun) -> anyhow::Result<RunObservables> {
    let spc = scene.steps_per_cycle;
    let dt = scene.dt();
    let from = scene.output.transient_cycles * spc;
    let container = scene.container();
    let o = &scene.output;
    let mut density = DensityProfile::new(o.density_bin, o.phase_bins as usize, scene.width);
    let mut ke = vec![(0.0, 0u64); o.phase_bins as usize];
    let mut energy_at: Vec<(u64, f64)> = Vec::new();
    let mut profiles = Vec::new();
    for f in &run.frames {
        let t = f.step as f64 * dt;
        if f.step > from {
            let bottom = container.walls_at(scene.frame, t).bottom;
            density.sample(t, &f.x, bottom);
            let dv = lab_velocity_shift(scene, t);
            let k: f64 = f.v.iter().map(|v| 0.5 * M * (v.x * v.x + (v.y + dv) * (v.y + dv))).sum::<f64>() / f.x.len() as f64;
            let p = density.phase_bin(t);
            ke[p].0 += k;
            ke[p].1 += 1;
        }
        if f.step >= from && f.step % spc == 0 {
            let e = energies_of(scene.law(), container, scene.frame, t, &f.x, &f.v)?;
            energy_at.push((f.step, e.total()));
            if f.step > from {
                profiles.push(surface::height_profile(&f.x, container.walls_at(scene.frame, t).bottom, scene.width, o.surface_bin));
            }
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
    let xs = surface::columns(scene.width, o.surface_bin);
    Ok(RunObservables {
        density,
        kinetic_per_phase: ke.iter().map(|(s, n)| if *n > 0 { s / *n as f64 } else { f64::NAN }).collect(),
        dissipated_per_cycle: losses.iter().sum::<f64>() / losses.len() as f64,
        heaps: surface::dominant_wave(&profiles, &xs, scene.width).map(|w| w.heaps),
    })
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
pub fn free_cooling_start(scene: &Scene, run: &EngineRun) -> anyhow::Result<LabState> {
    let spc = scene.steps_per_cycle;
    let f: &Frame = run.frames.iter().rev().find(|f| f.step % spc == spc / 4).context("no frame at a quarter-cycle phase")?;
    let t = f.step as f64 * scene.dt();
    let c = scene.container();
    let (dy, dv) = match scene.frame {
        RefFrame::Lab => (c.y_b(t), c.v_b(t)),
        RefFrame::Container => (0.0, 0.0),
    };
    Ok(LabState {
        id: f.id.clone(),
        x: f.x.iter().map(|p| p - Vec2::new(0.0, dy)).collect(),
        v: f.v.iter().map(|v| v - Vec2::new(0.0, dv)).collect(),
    })
}

/// Energy lost over a free-cooling run (no work is done on the bed).
pub fn free_cooling_loss(cooling: &Scene, run: &EngineRun) -> anyhow::Result<f64> {
    let (a, b) = (run.frames.first().context("no frames")?, run.frames.last().context("no frames")?);
    let e = |f: &Frame| energies_of(cooling.law(), cooling.container(), cooling.frame, f.step as f64 * cooling.dt(), &f.x, &f.v).map(|e| e.total());
    Ok(e(a)? - e(b)?)
}

/// Mean and standard error over independent samples (seeds).
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Estimate {
    pub mean: f64,
    pub se: f64,
    /// Number of samples (seeds).
    pub n: usize,
}

pub fn estimate(xs: &[f64]) -> Estimate {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = if xs.len() > 1 { xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { f64::NAN };
    Estimate { mean, se: (var / n).sqrt(), n: xs.len() }
}

/// One metric compared between two ensembles.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Comparison {
    pub metric: String,
    /// How the tolerance is set.
    pub tolerance: String,
    pub native: Vec<Estimate>,
    pub engine: Vec<Estimate>,
    /// Largest |difference| / (combined standard error) over the bins.
    pub worst_z: f64,
    pub threshold: f64,
    pub agree: bool,
}

/// Welch's t of a difference of two estimates and its degrees of freedom
/// (Welch-Satterthwaite); bins both ensembles never reach are skipped.
fn welch(a: &Estimate, b: &Estimate) -> Option<(f64, f64)> {
    let (va, vb) = (a.se * a.se, b.se * b.se);
    let se = (va + vb).sqrt();
    if !(a.mean.is_finite() && b.mean.is_finite()) {
        return None;
    }
    if se > 0.0 {
        let dof = (va + vb).powi(2) / (va * va / (a.n as f64 - 1.0) + vb * vb / (b.n as f64 - 1.0));
        Some(((a.mean - b.mean).abs() / se, dof))
    } else if a.mean == b.mean {
        None
    } else {
        Some((f64::INFINITY, 1e6))
    }
}

/// The quantile of Student's t at probability `p` > 1/2, by bisection on its CDF
/// (statrs's own inverse does not always converge for fractional dof).
pub fn student_t_quantile(p: f64, dof: f64) -> f64 {
    let Ok(t) = StudentsT::new(0.0, 1.0, dof.clamp(1.0, 1e6)) else { return f64::INFINITY };
    let (mut lo, mut hi) = (0.0, 1e6);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t.cdf(mid) < p { lo = mid } else { hi = mid }
    }
    hi
}

/// Compare per-bin estimates. Each bin's difference is a Welch t-test (the
/// standard errors come from few seeds, so the statistic has Student's tails);
/// the family passes when no bin is beyond the two-sided Bonferroni bound for
/// false-alarm rate `alpha` shared by all its bins. The reported bound is that of
/// the worst bin.
pub fn compare(metric: &str, native: Vec<Estimate>, engine: Vec<Estimate>, alpha: f64) -> Comparison {
    let tests: Vec<(f64, f64)> = native.iter().zip(&engine).filter_map(|(a, b)| welch(a, b)).collect();
    let k = tests.len().max(1) as f64;
    // The two-sided quantile of Student's t at 1 - alpha/(2k).
    let bound = |dof: f64| student_t_quantile(1.0 - alpha / (2.0 * k), dof);
    // The worst bin is the one furthest beyond its own bound.
    let (worst_z, threshold) =
        tests.iter().map(|&(t, dof)| (t, bound(dof))).max_by(|a, b| (a.0 / a.1).total_cmp(&(b.0 / b.1))).unwrap_or((0.0, bound(1e6)));
    let tolerance = format!("Welch t per bin within the two-sided Bonferroni bound over {k} bin(s) at false-alarm rate {alpha:.1e}");
    Comparison { metric: metric.to_string(), tolerance, native, engine, worst_z, threshold, agree: worst_z <= threshold }
}

/// Counts per seed below which a density bin is pooled: the normal approximation
/// of a Poisson count, which the z-test relies on, needs about 10.
pub const MIN_COUNTS_PER_SEED: f64 = 10.0;

/// rho(y, phase) compared bin by bin where every seed of both ensembles expects at
/// least [`MIN_COUNTS_PER_SEED`] discs in the bin; per phase, the sparser bins (the
/// tail above the bed, the air gap below it) are pooled into one bin, so they are
/// compared too, with counts large enough for the test to mean something.
pub fn compare_density(a: &[RunObservables], b: &[RunObservables], height_bins: usize, alpha: f64) -> Comparison {
    let d0 = &a[0].density;
    let per_bin = |r: &RunObservables, p: usize, bin: usize| r.density.rho(p, bin);
    let counts = |runs: &[RunObservables], p: usize, bin: usize| {
        runs.iter().map(|r| per_bin(r, p, bin) * r.density.width * r.density.bin * r.density.samples(p) as f64).fold(f64::INFINITY, f64::min)
    };
    let (mut na, mut nb) = (Vec::new(), Vec::new());
    for p in 0..d0.phase_bins() {
        let populated: Vec<bool> =
            (0..height_bins).map(|bin| counts(a, p, bin) >= MIN_COUNTS_PER_SEED && counts(b, p, bin) >= MIN_COUNTS_PER_SEED).collect();
        for bin in (0..height_bins).filter(|&bin| populated[bin]) {
            na.push(estimate(&a.iter().map(|r| per_bin(r, p, bin)).collect::<Vec<_>>()));
            nb.push(estimate(&b.iter().map(|r| per_bin(r, p, bin)).collect::<Vec<_>>()));
        }
        let pooled = |r: &RunObservables| (0..height_bins).filter(|&bin| !populated[bin]).map(|bin| per_bin(r, p, bin)).sum::<f64>();
        na.push(estimate(&a.iter().map(pooled).collect::<Vec<_>>()));
        nb.push(estimate(&b.iter().map(pooled).collect::<Vec<_>>()));
    }
    let mut c = compare("rho(y, phase)", na, nb, alpha);
    c.tolerance = format!("{}; bins a seed expects fewer than {MIN_COUNTS_PER_SEED} discs in are pooled per phase", c.tolerance);
    c
}

/// Ensemble estimates of each metric from the runs of many seeds.
pub struct Ensemble {
    pub density: Vec<Estimate>,
    pub density_bins: (usize, usize),
    pub kinetic: Vec<Estimate>,
    pub dissipated: Estimate,
    pub free_cooling: Estimate,
    pub heaps: Option<Estimate>,
}

pub fn ensemble(runs: &[RunObservables], cooling: &[f64], height_bins: usize) -> Ensemble {
    let phases = runs[0].density.phase_bins();
    let mut density = Vec::new();
    for p in 0..phases {
        for b in 0..height_bins {
            density.push(estimate(&runs.iter().map(|r| r.density.rho(p, b)).collect::<Vec<_>>()));
        }
    }
    let kinetic = (0..phases).map(|p| estimate(&runs.iter().map(|r| r.kinetic_per_phase[p]).collect::<Vec<_>>())).collect();
    let heaps: Vec<f64> = runs.iter().filter_map(|r| r.heaps).collect();
    Ensemble {
        density,
        density_bins: (phases, height_bins),
        kinetic,
        dissipated: estimate(&runs.iter().map(|r| r.dissipated_per_cycle).collect::<Vec<_>>()),
        free_cooling: estimate(cooling),
        heaps: (heaps.len() == runs.len()).then(|| estimate(&heaps)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimates_and_comparisons() {
        let a = estimate(&[1.0, 2.0, 3.0, 4.0]);
        assert!((a.mean - 2.5).abs() < 1e-15);
        assert!((a.se - (5.0f64 / 3.0 / 4.0).sqrt()).abs() < 1e-15);
        let same = compare("x", vec![a], vec![estimate(&[1.5, 2.5, 3.5, 2.5])], 0.01);
        assert!(same.agree);
        let far = compare("x", vec![a], vec![estimate(&[11.0, 12.0, 13.0, 14.0])], 0.01);
        assert!(!far.agree);
        // Two ensembles of 8 with equal spread: Welch's dof is 14, and the bound for
        // one bin at 1 % is Student's 0.995 quantile, 2.98 (a normal would say 2.58).
        let e8 = estimate(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]);
        let one = compare("x", vec![e8], vec![e8], 0.01);
        assert!((one.threshold - 2.977).abs() < 0.01, "{}", one.threshold);
        // 200 bins share the rate: the bound rises.
        let many = compare("p", vec![e8; 200], vec![e8; 200], 0.01);
        assert!(many.threshold > 5.0, "{}", many.threshold);
    }
}
