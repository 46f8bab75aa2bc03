//! A scene resolved from its layers: each key from the last layer that gives
//! it, checked against what it may be, with the file and key named in every error.

use super::{
    Drive, Initial, Layer, MAX_STEPS_PER_CYCLE, MAX_SURFACE_COLUMNS, MAX_WIDTH, Output, RawOutput, RawScene,
    Scene, SceneError, budget, err, initial,
};
use crate::io::{MAX_N, MAX_STEPS};
use crate::observe::density::MAX_BINS;
use crate::physics::container::Frame;
use crate::physics::dissipation::LimitDamping;
use crate::physics::friction::Friction;
use crate::physics::law::ModelKind;

/// The largest divisor of `steps` that is at most `at_most` (>= 1).
pub(super) fn largest_divisor(steps: u64, at_most: u64) -> u64 {
    (1..=at_most).rev().find(|p| steps.is_multiple_of(*p)).unwrap_or(1)
}

/// The last layer that sets a field, with that layer's name.
pub(super) fn pick<T: Clone>(layers: &[Layer], get: impl Fn(&RawScene) -> Option<T>) -> Option<(T, &str)> {
    layers.iter().rev().find_map(|l| get(&l.raw).map(|v| (v, l.source_name.as_str())))
}

pub(super) fn require<'a, T: Clone>(
    layers: &'a [Layer],
    key: &str,
    get: impl Fn(&RawScene) -> Option<T>,
) -> Result<(T, &'a str), SceneError> {
    pick(layers, get).ok_or_else(|| err("scene", key, "is missing"))
}

pub(super) fn finite(source: &str, key: &str, v: f64) -> Result<f64, SceneError> {
    if v.is_finite() { Ok(v) } else { Err(err(source, key, format!("must be a finite number (got {v})"))) }
}

pub(super) fn non_negative(source: &str, key: &str, v: f64) -> Result<f64, SceneError> {
    if finite(source, key, v)? >= 0.0 {
        Ok(v)
    } else {
        Err(err(source, key, format!("must be >= 0 (got {v})")))
    }
}

pub(super) fn positive(source: &str, key: &str, v: f64) -> Result<f64, SceneError> {
    if finite(source, key, v)? > 0.0 {
        Ok(v)
    } else {
        Err(err(source, key, format!("must be > 0 (got {v})")))
    }
}

pub(super) fn in_range(source: &str, key: &str, v: u64, lo: u64, hi: u64) -> Result<u64, SceneError> {
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(err(source, key, format!("must be between {lo} and {hi} (got {v})")))
    }
}

/// An output key as resolved: its value, the layer that gave it, and whether
/// that is the embedded default, whose values shrink to fit the scene where a
/// user's are checked against it.
struct Picked<'a, T> {
    value: T,
    source: &'a str,
    from_default: bool,
}

/// The last layer's `output.KEY`, if any layer gives it.
fn output_pick<T>(layers: &[Layer], get: impl Fn(&RawOutput) -> Option<T>) -> Option<Picked<'_, T>> {
    layers.iter().rev().find_map(|l| {
        let value = l.raw.output.as_ref().and_then(&get)?;
        Some(Picked { value, source: &l.source_name, from_default: l.is_default })
    })
}

/// The last layer's `output.KEY`, which some layer must give.
fn output_key<'a, T>(
    layers: &'a [Layer],
    key: &str,
    get: impl Fn(&RawOutput) -> Option<T>,
) -> Result<Picked<'a, T>, SceneError> {
    output_pick(layers, get).ok_or_else(|| err("scene", &format!("output.{key}"), "is missing"))
}

/// The parts of a scene that are not its output, resolved in the order their
/// errors are reported.
struct Bed {
    model: ModelKind,
    k: f64,
    width: f64,
    g_s: f64,
    gamma_n: f64,
    gamma_s: f64,
    limit_damping: LimitDamping,
    friction: Option<Friction>,
    seed: u64,
    frame: Frame,
}

impl Scene {
    /// The scene the layers give, each key from the last layer that gives it.
    pub fn resolve(layers: &[Layer]) -> Result<Scene, SceneError> {
        let name = name(layers)?;
        let bed = bed(layers)?;
        let drive = drive(layers, bed.g_s)?;
        let (steps_per_cycle, steps) = run_length(layers)?;
        let initial = initial(layers)?;
        let n = particles(layers, &initial, &bed)?;
        let output = output(layers, n, &bed, drive.amplitude(bed.g_s), steps_per_cycle, steps)?;
        let Bed { model, k, width, g_s, gamma_n, gamma_s, limit_damping, friction, seed, frame } = bed;
        Ok(Scene {
            name,
            model,
            n,
            width,
            g_s,
            drive,
            gamma_n,
            gamma_s,
            limit_damping,
            k,
            friction,
            steps_per_cycle,
            steps,
            seed,
            frame,
            initial,
            output,
        })
    }
}

/// The name becomes a folder under runs/: one plain path component.
fn name(layers: &[Layer]) -> Result<String, SceneError> {
    let (name, src) = require(layers, "name", |r| r.name.clone())?;
    plain_name(&name).map_err(|m| err(src, "name", m))?;
    Ok(name)
}

/// Whether a name (of a scene or a sweep) is one plain path component, safe in
/// a folder's name and a script: 1 to 100 ASCII letters, digits or `. _ - + =`,
/// not starting with a dot.
pub fn plain_name(name: &str) -> Result<(), String> {
    let plain = |c: char| c.is_ascii_alphanumeric() || "._-+=".contains(c);
    if name.is_empty() || name.len() > 100 || name.starts_with('.') || !name.chars().all(plain) {
        return Err(format!(
            "must be 1 to 100 ASCII letters, digits or . _ - + = and not start with a dot (got {name:?})"
        ));
    }
    Ok(())
}

/// The law, the container's width and gravity, the dissipation, the seed and the frame.
fn bed(layers: &[Layer]) -> Result<Bed, SceneError> {
    let (model, _) = require(layers, "model", |r| r.model)?;
    let (k, src) = require(layers, "k", |r| r.k)?;
    let k = positive(src, "k", k)?;
    let (width, src) = require(layers, "width", |r| r.width)?;
    let width = positive(src, "width", width)?;
    if width > MAX_WIDTH {
        return Err(err(src, "width", format!("must be at most {MAX_WIDTH:e} d (got {width:e})")));
    }
    let (g_s, src) = require(layers, "g_s", |r| r.g_s)?;
    let g_s = non_negative(src, "g_s", g_s)?;
    let (gamma_n, src) = require(layers, "gamma_n", |r| r.gamma_n)?;
    let gamma_n = non_negative(src, "gamma_n", gamma_n)?;
    let (gamma_s, src) = require(layers, "gamma_s", |r| r.gamma_s)?;
    let gamma_s = non_negative(src, "gamma_s", gamma_s)?;
    let (limit_damping, src) = require(layers, "limit_damping", |r| r.limit_damping)?;
    if limit_damping != LimitDamping::Off && model == ModelKind::Wca {
        return Err(err(
            src,
            "limit_damping",
            "applies to the granular laws (hertz, hooke), whose repulsion is a contact's: WCA's \
             dissipation acts beyond its repulsive core",
        ));
    }
    let friction = friction(layers, model, k, limit_damping)?;
    let (seed, _) = require(layers, "seed", |r| r.seed)?;
    let (frame, _) = require(layers, "frame", |r| r.frame)?;
    Ok(Bed { model, k, width, g_s, gamma_n, gamma_s, limit_damping, friction, seed, frame })
}

/// Friction, where `friction` is given: mu, the tangential spring (by default
/// the share of the linear law's k that matches its period, see
/// [`crate::physics::friction::Inertia::kt_share`]) and the inertia. `kt` and `inertia` alone are refused,
/// as is friction on a law without a contact.
fn friction(
    layers: &[Layer],
    model: ModelKind,
    k: f64,
    limit_damping: LimitDamping,
) -> Result<Option<Friction>, SceneError> {
    let inertia = pick(layers, |r| r.inertia);
    let kt = pick(layers, |r| r.kt);
    let Some((mu, src)) = pick(layers, |r| r.friction) else {
        if let Some((_, src)) = kt {
            return Err(err(src, "kt", "is the tangential spring of friction: set `friction` (mu) too"));
        }
        if let Some((_, src)) = inertia {
            return Err(err(
                src,
                "inertia",
                "matters only with friction, which turns the discs: set `friction` too",
            ));
        }
        return Ok(None);
    };
    let mu = non_negative(src, "friction", mu)?;
    if model == ModelKind::Wca {
        return Err(err(
            src,
            "friction",
            "applies to the granular laws (hertz, hooke), whose contacts have a normal force to limit it: \
             WCA's discs never touch",
        ));
    }
    if limit_damping == LimitDamping::Normal {
        return Err(err(
            src,
            "friction",
            "with limit_damping = \"normal\" is not built (Yade's cut keeps Eq. (4)'s shear, which the \
             tangential spring replaces): use \"off\" or \"contact\"",
        ));
    }
    let inertia = inertia.map(|i| i.0).unwrap_or_default();
    let kt = match (kt, model) {
        (Some((kt, src)), _) => positive(src, "kt", kt)?,
        (None, ModelKind::Hooke) => inertia.kt_share() * k,
        (None, _) => {
            return Err(err(
                src,
                "friction",
                "needs `kt` with the hertz law: its normal stiffness grows with the overlap, so no one share \
                 of k matches the tangential spring's period (with hooke, kt defaults to k/3 for discs, \
                 2k/7 for spheres)",
            ));
        }
    };
    Ok(Some(Friction { mu, kt, inertia }))
}

/// The drive: the last layer that gives either amplitude or accel decides.
fn drive(layers: &[Layer], g_s: f64) -> Result<Drive, SceneError> {
    let drive_layer = layers
        .iter()
        .rev()
        .find(|l| l.raw.amplitude.is_some() || l.raw.accel.is_some())
        .ok_or_else(|| err("scene", "amplitude", "is missing"))?;
    let src = drive_layer.source_name.as_str();
    match (drive_layer.raw.amplitude, drive_layer.raw.accel) {
        (Some(_), Some(_)) => Err(err(
            src,
            "amplitude",
            "and `accel` are both given: give exactly one (accel = A (2 pi)^2 / g_s)",
        )),
        (Some(a), None) => Ok(Drive::Amplitude(non_negative(src, "amplitude", a)?)),
        (None, Some(g)) => {
            if g_s == 0.0 {
                return Err(err(
                    src,
                    "accel",
                    "needs g_s > 0 (accel = A (2 pi)^2 / g_s); give `amplitude` instead",
                ));
            }
            let accel = non_negative(src, "accel", g)?;
            if !Drive::Accel(accel).amplitude(g_s).is_finite() {
                return Err(err(
                    src,
                    "accel",
                    format!("gives an infinite amplitude A = accel g_s / (2 pi)^2 (got accel = {g})"),
                ));
            }
            Ok(Drive::Accel(accel))
        }
        (None, None) => unreachable!(),
    }
}

/// Steps per cycle and steps in all, from `steps` or else `cycles`.
fn run_length(layers: &[Layer]) -> Result<(u64, u64), SceneError> {
    let (spc, src) = require(layers, "steps_per_cycle", |r| r.steps_per_cycle)?;
    let steps_per_cycle = in_range(src, "steps_per_cycle", spc, 10, MAX_STEPS_PER_CYCLE)?;
    let steps = match pick(layers, |r| r.steps) {
        Some((s, src)) => in_range(src, "steps", s, 1, MAX_STEPS)?,
        None => {
            let (c, src) = require(layers, "cycles", |r| r.cycles)?;
            let c = in_range(src, "cycles", c, 1, MAX_STEPS / steps_per_cycle)?;
            c * steps_per_cycle
        }
    };
    Ok((steps_per_cycle, steps))
}

/// The initial state: the last layer that says anything about it decides.
fn initial(layers: &[Layer]) -> Result<Initial, SceneError> {
    let init_layer = layers
        .iter()
        .rev()
        .find(|l| l.raw.initial.as_ref().is_some_and(|i| i.lattice.is_some() || i.lammps_data.is_some()))
        .ok_or_else(|| {
            err("scene", "initial", "is missing: set `lattice = true` or `lammps_data = \"FILE\"`")
        })?;
    let raw_init = init_layer.raw.initial.clone().unwrap();
    let src = init_layer.source_name.as_str();
    match (raw_init.lattice, raw_init.lammps_data) {
        (Some(true), Some(_)) => {
            Err(err(src, "initial.lattice", "and `initial.lammps_data` are both given: choose one"))
        }
        (_, Some(p)) => {
            let path = init_layer.base.join(&p);
            let what = match std::fs::metadata(&path) {
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => Some("no such file"),
                Err(_) => Some("cannot be read"),
                Ok(m) if m.is_dir() => Some("is a folder, not a data file"),
                Ok(m) if !m.is_file() => {
                    Some("is not a regular file (a device or a pipe), so it has no end to read to")
                }
                Ok(_) => None,
            };
            if let Some(what) = what {
                return Err(err(src, "initial.lammps_data", format!("{what}: {}", path.display())));
            }
            Ok(Initial::LammpsData(std::path::absolute(&path).unwrap_or(path)))
        }
        (Some(true), None) => Ok(Initial::Lattice),
        (Some(false), None) => {
            Err(err(src, "initial.lattice", "is false but no `initial.lammps_data` is given"))
        }
        (None, None) => unreachable!(),
    }
}

/// n: from the data file when it is the initial state and no layer above the
/// default gives n; otherwise as given, and then it must match the file.
fn particles(layers: &[Layer], initial: &Initial, bed: &Bed) -> Result<usize, SceneError> {
    let (n_given, n_src) = require(layers, "n", |r| r.n)?;
    let n_explicit = layers.iter().any(|l| !l.is_default && l.raw.n.is_some());
    let n = match initial {
        Initial::LammpsData(path) => {
            let source = &layer_of_initial(layers).source_name;
            let data = crate::io::lammps_data::read(path)
                .map_err(|e| err(source, "initial.lammps_data", e.to_string()))?;
            let atoms = data.state.x.len() as u64;
            // The walls stand at x = 0 and W, and image flags unwrap by the
            // box: a box of another width is another container.
            let (xlo, xhi) = data.xlo_xhi;
            if (xlo, xhi) != (0.0, bed.width) {
                let (_, width_src) = require(layers, "width", |r| r.width)?;
                return Err(err(
                    source,
                    "initial.lammps_data",
                    format!(
                        "{}: its box is {xlo} ... {xhi} in x, but the container is 0 ... W = {} (`width` \
                         from {width_src}); the walls stand at x = 0 and x = W: set width = {} and write \
                         the box as `0 {} xlo xhi`",
                        path.display(),
                        bed.width,
                        xhi - xlo,
                        xhi - xlo
                    ),
                ));
            }
            if n_explicit && atoms != n_given {
                return Err(err(
                    n_src,
                    "n",
                    format!("is {n_given} but {} holds {atoms} atoms", path.display()),
                ));
            }
            atoms
        }
        Initial::Lattice => n_given,
    };
    let n = in_range(n_src, "n", n, 1, MAX_N)? as usize;
    if *initial == Initial::Lattice {
        initial::Lattice::new(bed.model, bed.width)
            .map_err(|m| err(pick(layers, |r| r.width).unwrap().1, "width", m))?;
    }
    Ok(n)
}

/// The layer whose `[initial]` decides the initial state (see [`initial`]).
fn layer_of_initial(layers: &[Layer]) -> &Layer {
    layers
        .iter()
        .rev()
        .find(|l| l.raw.initial.as_ref().is_some_and(|i| i.lattice.is_some() || i.lammps_data.is_some()))
        .expect("`initial` found it")
}

/// What the run observes and writes. The default scene's values shrink to fit
/// the scene (a taller bed, a coarser time step, a shorter run); a user's are
/// checked and refused where they do not fit.
fn output(
    layers: &[Layer],
    n: usize,
    bed: &Bed,
    amplitude: f64,
    steps_per_cycle: u64,
    steps: u64,
) -> Result<Output, SceneError> {
    let width = bed.width;
    let cycles_total = steps / steps_per_cycle;
    let transient_cycles = match output_pick(layers, |o| o.transient_cycles) {
        Some(t) => in_range(t.source, "output.transient_cycles", t.value, 0, cycles_total.saturating_sub(1))?,
        None => cycles_total / 2,
    };
    let bin = output_key(layers, "density_bin", |o| o.density_bin)?;
    let density_bin = positive(bin.source, "output.density_bin", bin.value)?;
    let height = budget::profile_height(n as u64, width, amplitude, bed.g_s);
    let finest = budget::finest_density_bin(height);
    let density_bin = if bin.from_default { density_bin.max(finest) } else { density_bin };
    if density_bin < finest {
        return Err(err(
            bin.source,
            "output.density_bin",
            format!(
                "{density_bin:e} d bins reach only {:.3} d in the profile's {} bins, short of the \
                 {height:.1} d the bed may reach (4 x its packed height, drive travel and flight): \
                 set it to at least {finest:.2e}",
                density_bin * MAX_BINS as f64,
                MAX_BINS,
            ),
        ));
    }
    let p = output_key(layers, "phase_bins", |o| o.phase_bins)?;
    let phase_bins = in_range(p.source, "output.phase_bins", p.value, 1, 1000)?;
    let density_every = fitted(
        output_key(layers, "density_every", |o| o.density_every)?,
        "density_every",
        1,
        steps_per_cycle,
    )?;
    let s = output_key(layers, "surface_bin", |o| o.surface_bin)?;
    let surface_bin = positive(s.source, "output.surface_bin", s.value)?;
    let columns = width / surface_bin;
    if columns > MAX_SURFACE_COLUMNS {
        return Err(err(
            s.source,
            "output.surface_bin",
            format!(
                "gives {columns:.3e} columns of h(x) over the width {width}; at most \
                 {MAX_SURFACE_COLUMNS:e}: set it to at least {:.3e}",
                width / MAX_SURFACE_COLUMNS
            ),
        ));
    }
    if surface_bin > width {
        return Err(err(
            s.source,
            "output.surface_bin",
            format!("must not exceed the width {width} (got {surface_bin})"),
        ));
    }
    let surface_phases = per_cycle(
        output_key(layers, "surface_phases", |o| o.surface_phases)?,
        "surface_phases",
        steps_per_cycle,
    )?;
    let snapshot_cycles = fitted(
        output_key(layers, "snapshot_cycles", |o| o.snapshot_cycles)?,
        "snapshot_cycles",
        0,
        cycles_total,
    )?;
    let snapshots_per_cycle = per_cycle(
        output_key(layers, "snapshots_per_cycle", |o| o.snapshots_per_cycle)?,
        "snapshots_per_cycle",
        steps_per_cycle,
    )?;
    let d = output_key(layers, "dump_every", |o| o.dump_every)?;
    let dump_every = in_range(d.source, "output.dump_every", d.value, 0, MAX_STEPS)?;
    let frame = output_key(layers, "frame", |o| o.frame)?.value;
    Ok(Output {
        transient_cycles,
        density_bin,
        phase_bins,
        density_every,
        surface_bin,
        surface_phases,
        snapshot_cycles,
        snapshots_per_cycle,
        dump_every,
        frame,
    })
}

/// An output count in lo..=hi; the default scene's shrinks to hi instead.
fn fitted(p: Picked<u64>, key: &str, lo: u64, hi: u64) -> Result<u64, SceneError> {
    if p.from_default {
        Ok(p.value.min(hi))
    } else {
        in_range(p.source, &format!("output.{key}"), p.value, lo, hi)
    }
}

/// Samples per cycle (1 to 64), which must divide the cycle's steps; the
/// default scene's shrink to what a coarse time step can place.
fn per_cycle(p: Picked<u64>, key: &str, steps_per_cycle: u64) -> Result<u64, SceneError> {
    let key = format!("output.{key}");
    let value = in_range(p.source, &key, p.value, 1, 64)?;
    let value = if p.from_default { largest_divisor(steps_per_cycle, value) } else { value };
    if !steps_per_cycle.is_multiple_of(value) {
        return Err(err(
            p.source,
            &key,
            format!("must divide steps_per_cycle = {steps_per_cycle} (got {value})"),
        ));
    }
    Ok(value)
}
