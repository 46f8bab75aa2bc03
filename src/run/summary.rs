//! What a run reports when it ends: `summary.json`, and the lines it prints.

use crate::observe::surface::WaveReading;
use crate::scene::stability::StepBound;
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub name: String,
    pub model: String,
    pub n: usize,
    pub steps: u64,
    pub cycles: f64,
    pub seed: u64,
    /// Heaps, wavelength and period doubling from h(x) at phase 0 after the transient.
    #[serde(flatten)]
    pub waves: WaveReading,
    /// The same at each sampled phase (phase k of P at k/P of the cycle), phase 0 first.
    pub phases: Vec<WaveReading>,
    pub sampled_cycles: usize,
    /// The scene's stability bound on dt (see `stability`).
    pub dt_bound: StepBound,
    /// Why the scene has no waves to measure (no drive; fewer discs than
    /// columns of h(x)): then every reading is absent.
    pub waves_absent: Option<String>,
    /// |dE - (W_in - D)| / D over the cycles after the transient; absent when
    /// nothing was dissipated there.
    pub budget_error_rel: Option<f64>,
    /// Mean energy dissipated per cycle after the transient.
    pub dissipated_per_cycle: f64,
    /// Mean kinetic energy per disc after the transient (lab frame, all phases),
    /// the E_k of the effective core diameter phi(d_eff) = E_k (paper, ref. 10).
    pub kinetic_per_disc: f64,
    /// ... and of the velocities relative to the bed's centre of mass.
    pub kinetic_per_disc_relative: f64,
    pub wall_seconds: f64,
    pub atom_steps_per_second: f64,
    pub neighbour_builds: u64,
    /// Threads that share the steps (at most two).
    pub threads: usize,
    /// Share of the steps both of them ran (the rest ran on one while the
    /// second core was slower, see `sim::pace::Pace`).
    pub steps_on_both_threads: f64,
    pub version: String,
    pub git_commit: String,
}

impl std::fmt::Display for Summary {
    /// The lines `vibrobed run` prints: the bed, its heaps and period doubling,
    /// the energy budget and the speed.
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let s = self;
        writeln!(
            f,
            "{}: {} discs, {} model, {} steps ({:.1} cycles)",
            s.name, s.n, s.model, s.steps, s.cycles
        )?;
        match (&s.waves_absent, s.waves.wave) {
            (Some(why), _) => writeln!(f, "heaps: absent ({why})")?,
            (None, Some(w)) => {
                writeln!(
                    f,
                    "heaps: {:.2} (wavelength {:.2} d, contrast {:.2}) over {} cycles",
                    w.heaps, w.wavelength, w.contrast, s.sampled_cycles
                )?;
                let c = |c: Option<f64>| c.map_or("n/a".to_string(), |c| format!("{c:+.2}"));
                writeln!(
                    f,
                    "period doubling: {} (h(x) correlation {} at one cycle, {} at two)",
                    if s.waves.period_doubled { "yes, f/2" } else { "no" },
                    c(s.waves.corr_lag1),
                    c(s.waves.corr_lag2)
                )?;
            }
            (None, None) => writeln!(f, "heaps: none measured (no cycles sampled after the transient)")?,
        }
        match s.budget_error_rel {
            Some(e) => {
                writeln!(f, "energy budget error: {e:.2e} of the energy dissipated after the transient")?
            }
            None => writeln!(f, "energy budget error: absent (nothing was dissipated after the transient)")?,
        }
        let both = if s.threads > 1 {
            format!(", both on {:.0} % of the steps", 100.0 * s.steps_on_both_threads)
        } else {
            String::new()
        };
        let threads = if s.threads == 1 { "1 thread".to_string() } else { format!("{} threads", s.threads) };
        write!(
            f,
            "speed: {:.3e} atom-steps/s on {threads}{both} ({:.1} s)",
            s.atom_steps_per_second, s.wall_seconds
        )
    }
}
