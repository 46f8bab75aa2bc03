//! What a scene will cost before it runs: the work (disc-steps, and the wave
//! reading's scans at the end), the memory it holds, and the heights its density
//! profile must reach. Bounds are checked on these, before anything is allocated.

use super::Scene;
use crate::observe::density::MAX_BINS;
use crate::observe::surface::SHUFFLES;
use crate::physics::container::OMEGA;
use crate::sim::neighbour::MAX_CELLS_PER_PARTICLE;

/// One-thread rate of the native code on the paper's beds (measured with
/// `vibrobed bench`, 1.3-3e7 atom-steps/s here): the estimate takes the low end.
pub const ATOM_STEPS_PER_SECOND: f64 = 1.5e7;
/// Column-profile products per second of the wave reading's scans (measured
/// here: 2.1e9 in 36 s for 500 columns, 2 cycles, 4 phases).
pub const SCAN_OPS_PER_SECOND: f64 = 6e7;
/// A run estimated longer than this is refused unless the user allows it: two
/// days on one core.
pub const MAX_SECONDS: f64 = 2.0 * 86_400.0;
/// ... and one that would hold more memory than this.
pub const MAX_BYTES: f64 = 8.0 * (1u64 << 30) as f64;
/// Heap-count steps of the wave scans: the wavelength's (0.01) and the contrast
/// test's (0.05, once for the profiles and once per shuffle).
const SCANS_PER_HEAP: f64 = 1.0 / 0.01 + (1.0 + SHUFFLES as f64) / 0.05;

#[derive(Debug, Clone, Copy)]
pub struct Budget {
    pub atom_steps: f64,
    pub scan_ops: f64,
    pub bytes: f64,
}

impl Budget {
    pub fn of(scene: &Scene) -> Budget {
        let n = scene.n as f64;
        let o = &scene.output;
        let columns = (scene.width / o.surface_bin).ceil();
        let sampled = (scene.cycles() - o.transient_cycles) as f64 * o.surface_phases as f64;
        let heaps = (scene.width / 4.0).min(columns / 2.0).max(1.0);
        let bytes = Budget::simulation_bytes(scene)
            + (scene.cycles() as f64 + 2.0) * 160.0
            + sampled * columns * 8.0
            + o.phase_bins as f64 * MAX_BINS as f64 * 8.0;
        Budget {
            atom_steps: n * scene.steps as f64,
            scan_ops: sampled * columns * heaps * SCANS_PER_HEAP,
            bytes,
        }
    }

    /// The simulation's own arrays (state, forces, lists, working memory) and its
    /// cell grid at the largest size a build allows (see `sim::neighbour`).
    pub fn simulation_bytes(scene: &Scene) -> f64 {
        let n = scene.n as f64;
        let reach = scene.range() + crate::sim::integrator::SKIN;
        let cells = (MAX_CELLS_PER_PARTICLE as f64 * n + 4096.0)
            .max(MAX_CELLS_PER_PARTICLE as f64 * 3.0 * scene.width / reach);
        n * 400.0 + cells * 8.0
    }

    /// Estimated seconds on one core.
    pub fn seconds(&self) -> f64 {
        self.atom_steps / ATOM_STEPS_PER_SECOND + self.scan_ops / SCAN_OPS_PER_SECOND
    }

    pub fn describe(&self) -> String {
        format!(
            "{:.2e} disc-steps and {:.2e} wave-scan products: about {} on one core at {:.1e} disc-steps/s; \
             about {:.0} MB of memory",
            self.atom_steps,
            self.scan_ops,
            human_time(self.seconds()),
            ATOM_STEPS_PER_SECOND,
            self.bytes / 1e6
        )
    }

    /// Why this budget is beyond the stated limits, if it is.
    pub fn beyond_limits(&self) -> Option<String> {
        if self.seconds() > MAX_SECONDS {
            return Some(format!("more than {} of work", human_time(MAX_SECONDS)));
        }
        if self.bytes > MAX_BYTES {
            return Some(format!("more than {:.0} GiB of memory", MAX_BYTES / (1u64 << 30) as f64));
        }
        None
    }
}

fn human_time(s: f64) -> String {
    match s {
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.0} min", s / 60.0),
        s if s < 3.0 * 86400.0 => format!("{:.1} h", s / 3600.0),
        s if s < 730.0 * 86400.0 => format!("{:.1} days", s / 86400.0),
        s => format!("{:.1} years", s / (365.25 * 86400.0)),
    }
}

/// The height the density profile must reach, in d: four times the bed's reach,
/// which is its packed height (hexagonal rows of sqrt(3)/2 d), the drive's
/// travel 2A and the free flight of a bed thrown at the drive's top speed,
/// (A omega)^2 / (2 g_s).
pub fn profile_height(n: u64, width: f64, amplitude: f64, g_s: f64) -> f64 {
    let packed = (n as f64 / width.max(1.0)).ceil() * 3f64.sqrt() / 2.0 + 1.0;
    let flight = if g_s > 0.0 { (amplitude * OMEGA).powi(2) / (2.0 * g_s) } else { 0.0 };
    4.0 * (packed + 2.0 * amplitude + flight)
}

/// The finest density bin whose MAX_BINS bins still reach `height`.
pub fn finest_density_bin(height: f64) -> f64 {
    height / MAX_BINS as f64
}
