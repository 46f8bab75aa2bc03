//! Speed against the error users choose dt by: the dissipation per cycle, the
//! granular temperature and the heap wavelength of the Fig. 1 bed at each dt,
//! native and LAMMPS, each against its own dt -> 0 extrapolation, with one run's
//! spread over seeds beside it.
//!
//! Each code runs [`SEEDS`] seeds at every dt (cycles [`TRANSIENT`] to [`CYCLES`]
//! observed, read by the cross-check's observables, so both codes are read by one
//! piece of code). The seeds' mean at each dt is fitted by weighted least squares
//! to m0 + c dt, first order as the scheme is in gamma dt: m0 is the extrapolation,
//! c dt the dt error at dt. The fit's chi^2 says whether first order describes the
//! means. A dt error below one run's spread (the seeds' standard deviation) is
//! smaller than what a user's single run scatters by anyway.

use crate::engine::deck::DeckSettings;
use crate::engine::{Engine, run_engine};
use crate::io::plot::{self, Series};
use crate::observe::statistics::{Estimate, estimate, student_t_quantile};
use crate::scene::Scene;
use crate::scene::initial::initial_state;
use crate::sim::integrator::SKIN;
use crate::xcheck::ensembles::{RunObservables, observe};
use crate::xcheck::native_run;
use rayon::prelude::*;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

/// Steps per cycle of the observable study (dt = 1/500 ... 1/10000).
pub const STEPS_PER_CYCLE: &[u64] = &[500, 1000, 2500, 5000, 10000];
/// LAMMPS's WCA deck carries its wall dissipation in atom-style variables and runs
/// ~7x slower than its granular styles (1.97 against 0.29 s a cycle at dt = 1/2500): its
/// finest dt would add ~13 CPU-minutes, a third of the whole study again.
const WCA_LAMMPS_FINEST: u64 = 5000;
pub const SEEDS: u64 = 4;
const CYCLES: u64 = 24;
const TRANSIENT: u64 = 12;
/// Dumped frames per cycle (the cross-check's 125 steps at dt = 1/2500).
const FRAMES_PER_CYCLE: u64 = 20;
/// Thermo rows per cycle (the cross-check's 25 steps at dt = 1/2500).
const THERMO_PER_CYCLE: u64 = 100;

/// One observable: its name, its unit and how a run gives it (None: the run has
/// none, as a bed without a significant wave has no wavelength).
struct Quantity {
    name: &'static str,
    unit: &'static str,
    of: fn(&RunObservables, f64) -> Option<f64>,
}

const QUANTITIES: [Quantity; 3] = [
    Quantity { name: "dissipation per cycle", unit: "eps", of: |r, _| Some(r.dissipated_per_cycle) },
    Quantity {
        name: "granular temperature",
        unit: "eps",
        of: |r, _| {
            let t: Vec<f64> = r.temperature_per_phase.iter().copied().filter(|t| t.is_finite()).collect();
            (!t.is_empty()).then(|| t.iter().sum::<f64>() / t.len() as f64)
        },
    },
    Quantity { name: "heap wavelength", unit: "d", of: |r, width| r.heaps.map(|h| width / h) },
];

/// m0 + c dt fitted to the seeds' means at each dt: the extrapolation m0 and the
/// dt error's coefficient c with their standard errors, the fit's chi^2 on `dof`
/// points beyond two, and the Student t a resolved c must exceed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extrapolation {
    pub m0: f64,
    pub se_m0: f64,
    pub c: f64,
    pub se_c: f64,
    pub chi2: f64,
    pub dof: usize,
    /// t at 97.5 % on the pooled variance's degrees of freedom: |c| / se_c beyond it
    /// rejects c = 0 at 5 %.
    pub t_crit: f64,
}

impl Extrapolation {
    /// Whether the data reject "no dt dependence" at 5 %.
    pub fn resolved(&self) -> bool {
        self.c.abs() > self.t_crit * self.se_c
    }
}

/// Least squares of `(dt, estimate)` to m0 + c dt, each mean weighted by its seed
/// count, with the seeds' variance pooled over every dt: the spread of a run
/// hardly depends on dt, and four seeds' own standard errors (3 degrees of
/// freedom each) would weight the fit by their noise and make a 2-sigma test
/// reject far more often than 5 %. None with fewer than three dt, a dt without
/// two seeds, or no spread.
pub fn extrapolate(points: &[(f64, Estimate)]) -> Option<Extrapolation> {
    if points.len() < 3 || points.iter().any(|(_, e)| e.n < 2 || !(e.se.is_finite() && e.mean.is_finite())) {
        return None;
    }
    let dof_pool: usize = points.iter().map(|(_, e)| e.n - 1).sum();
    // Each estimate's variance of one run is se^2 n.
    let pooled = points.iter().map(|(_, e)| (e.n - 1) as f64 * e.se * e.se * e.n as f64).sum::<f64>()
        / dof_pool as f64;
    if !(pooled > 0.0) {
        return None;
    }
    let (mut s, mut sx, mut sxx, mut sy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (x, e) in points {
        let w = e.n as f64 / pooled;
        s += w;
        sx += w * x;
        sxx += w * x * x;
        sy += w * e.mean;
        sxy += w * x * e.mean;
    }
    let det = s * sxx - sx * sx;
    let m0 = (sxx * sy - sx * sxy) / det;
    let c = (s * sxy - sx * sy) / det;
    let chi2 = points.iter().map(|(x, e)| (e.mean - m0 - c * x).powi(2) * e.n as f64 / pooled).sum();
    Some(Extrapolation {
        m0,
        se_m0: (sxx / det).sqrt(),
        c,
        se_c: (s / det).sqrt(),
        chi2,
        dof: points.len() - 2,
        t_crit: student_t_quantile(0.975, dof_pool as f64),
    })
}

/// Decimals that show `se` to its second significant digit (four when it has none).
fn decimals(se: f64) -> usize {
    if se > 0.0 && se.is_finite() { (1.0 - se.log10().floor()).max(0.0) as usize } else { 4 }
}

/// The granular laws' Fig. 1 bed has no heaps at the paper's Gamma = 1.2, far below
/// their onset (as the cross-check's hertz case found): they are read at Gamma = 2.
const GRANULAR_DRIVE: &str = "amplitude=2";

/// `v` to `p` decimals, or "-" where a dt has too few seeds to give it.
fn show(v: f64, p: usize) -> String {
    if v.is_finite() { format!("{v:.p$}") } else { "-".to_string() }
}

/// The scene of one run: the law's Fig. 1 bed at `spc` steps per cycle.
fn run_scene(sets: &[&str], spc: u64, seed: u64) -> anyhow::Result<Scene> {
    let mut more = vec![
        format!("cycles={CYCLES}"),
        format!("steps_per_cycle={spc}"),
        format!("seed={seed}"),
        format!("output.transient_cycles={TRANSIENT}"),
    ];
    if !sets.contains(&"model=wca") {
        more.push(GRANULAR_DRIVE.to_string());
    }
    super::scene(sets, &more)
}

/// Every seed's observables of one code at one dt.
fn runs(engine: Option<Engine>, sets: &[&str], spc: u64, dir: &Path) -> anyhow::Result<Vec<RunObservables>> {
    let settings = DeckSettings {
        steps: CYCLES * spc,
        skin: SKIN,
        dump_every: spc / FRAMES_PER_CYCLE,
        thermo_every: spc / THERMO_PER_CYCLE,
        sort_atoms: true,
    };
    (1..=SEEDS)
        .into_par_iter()
        .map(|seed| {
            let s = run_scene(sets, spc, seed)?;
            let lab = initial_state(&s)?;
            let run = match engine {
                Some(e) => {
                    // Each run's dump (~40 MB of text) is read and dropped, not kept for the study.
                    let at = dir.join(format!("{}-{spc}-{seed}", e.slug()));
                    let run = run_engine(e, &s, &lab, &settings, &at)?;
                    std::fs::remove_dir_all(&at)?;
                    run
                }
                None => native_run(&s, &lab, &settings)?,
            };
            observe(&s, &run, true)
        })
        .collect()
}

/// One code's readings of one quantity: per dt, the seeds' estimate and how many
/// seeds gave a value.
struct Readings {
    points: Vec<(u64, Estimate)>,
    fit: Option<Extrapolation>,
}

impl Readings {
    fn of(by_dt: &[(u64, Vec<RunObservables>)], q: &Quantity, width: f64) -> Readings {
        let points: Vec<(u64, Estimate)> = by_dt
            .iter()
            .map(|(spc, runs)| {
                (*spc, estimate(&runs.iter().filter_map(|r| (q.of)(r, width)).collect::<Vec<_>>()))
            })
            .collect();
        let fit = extrapolate(&points.iter().map(|(spc, e)| (1.0 / *spc as f64, *e)).collect::<Vec<_>>());
        Readings { points, fit }
    }
}

/// The section of one law: its table rows, CSV rows and the plot series of each
/// quantity (dt error against wall time, one run's spread beside it, thin).
pub struct Section {
    pub json: Value,
    pub csv: String,
    pub series: [Vec<Series>; 3],
}

/// Header of `observables.csv`.
pub const CSV_HEADER: &str = "law,code,quantity,steps_per_cycle,dt,seeds_with_value,mean,se,spread,\
                              extrapolation,extrapolation_se,dt_error_fitted,dt_error_fitted_se,s_per_cycle\n";

/// Runs and reads one law. `rates` are the measured atom-steps per second of native
/// and (when it runs) LAMMPS on the Fig. 1 bed at dt = 1/2500, one thread, from which
/// the wall time per cycle at each dt follows.
pub fn section(
    law: &str,
    k: usize,
    sets: &[&str],
    rates: (f64, Option<f64>),
    work: &Path,
) -> anyhow::Result<Section> {
    let probe = run_scene(sets, STEPS_PER_CYCLE[0], 1)?;
    let (width, n) = (probe.width, probe.n as f64);
    let wca = sets.contains(&"model=wca");
    let mut codes: Vec<(&str, Option<Engine>, f64)> = vec![("native", None, rates.0)];
    if let Some(r) = rates.1 {
        codes.push(("LAMMPS", Some(Engine::Lammps), r));
    }
    let (mut json_codes, mut summary) = (Vec::new(), Vec::new());
    let mut csv = String::new();
    let mut series: [Vec<Series>; 3] = Default::default();
    for (c, (code, engine, rate)) in codes.iter().enumerate() {
        let finest = if wca && engine.is_some() { WCA_LAMMPS_FINEST } else { u64::MAX };
        // A dt where a run fails (a coarse dt the harder drive makes unstable: LAMMPS
        // lost a hooke disc through its wall plane at 1/500 and Gamma = 2) is left out
        // of the fit and named; a code that fails at every dt stops the study.
        let (mut by_dt, mut failed): (Vec<(u64, Vec<RunObservables>)>, Vec<String>) =
            (Vec::new(), Vec::new());
        let mut first_error = None;
        for &spc in STEPS_PER_CYCLE.iter().filter(|&&spc| spc <= finest) {
            match runs(*engine, sets, spc, &work.join(format!("obs-{k}"))) {
                Ok(r) => by_dt.push((spc, r)),
                Err(e) => {
                    failed.push(format!("dt = 1/{spc}: {e:#}"));
                    first_error.get_or_insert(e);
                }
            }
        }
        if let (true, Some(e)) = (by_dt.is_empty(), first_error) {
            return Err(e.context(format!("{law}, {code}: a run failed at every dt")));
        }
        let seconds = |spc: u64| n * spc as f64 / rate;
        let mut quantities = Vec::new();
        for (qi, q) in QUANTITIES.iter().enumerate() {
            let r = Readings::of(&by_dt, q, width);
            let mut rows = Vec::new();
            let mut below_from = None;
            let f = r.fit;
            for (spc, e) in &r.points {
                let dt = 1.0 / *spc as f64;
                let spread = e.se * (e.n as f64).sqrt();
                let fitted = r.fit.map(|f| (f.c * dt, f.se_c * dt));
                // The coarsest dt whose fitted error is below one run's spread.
                if below_from.is_none() && fitted.is_some_and(|(err, _)| err.abs() < spread) {
                    below_from = Some(*spc);
                }
                let _ = writeln!(
                    csv,
                    "\"{law}\",{code},{},{spc},{dt},{},{},{},{spread},{},{},{},{},{}",
                    q.name,
                    e.n,
                    e.mean,
                    e.se,
                    f.map_or(f64::NAN, |f| f.m0),
                    f.map_or(f64::NAN, |f| f.se_m0),
                    fitted.map_or(f64::NAN, |f| f.0),
                    fitted.map_or(f64::NAN, |f| f.1),
                    seconds(*spc)
                );
                // Every figure of a row to the standard error's second significant digit.
                let p = decimals(e.se);
                rows.push(json!({
                    "spc": spc, "seeds": e.n, "mean": show(e.mean, p), "se": show(e.se, p), "spread": show(spread, p),
                    "error": fitted.map_or("-".into(), |(v, s)| format!("{v:+.p$} ± {s:.p$}")),
                    "raw": f.map_or("-".into(), |f| format!("{:+.p$}", e.mean - f.m0)),
                    "seconds": format!("{:.2}", seconds(*spc)),
                }));
            }
            let relative = |v: f64| f.map_or(f64::NAN, |f| (v / f.m0).abs().log10());
            let pts = |value: &dyn Fn(&(u64, Estimate)) -> f64| -> Vec<(f64, f64, f64)> {
                r.points
                    .iter()
                    .map(|p| (seconds(p.0).log10(), relative(value(p)), 0.0))
                    .filter(|p| p.1.is_finite())
                    .collect()
            };
            let colour = plot::palette(2 * k + c);
            series[qi].push(Series {
                label: format!("{law}: {code}"),
                colour,
                points: pts(&|p| f.map_or(f64::NAN, |f| p.1.mean - f.m0)),
                line: true,
                thin: false,
                marked: true,
            });
            series[qi].push(Series {
                label: String::new(),
                colour,
                points: pts(&|p| p.1.se * (p.1.n as f64).sqrt()),
                line: true,
                thin: true,
                marked: false,
            });
            quantities.push(json!({
                "name": q.name, "unit": q.unit, "rows": rows,
                "fit": f.map_or("no fit (fewer than three dt with a spread)".to_string(), |f| {
                    let p = decimals(f.se_m0);
                    format!(
                        "m0 = {:.p$} ± {:.p$} {}, dt error c dt with c = {:.2e} ± {:.1e}, |c| / se {:.1} \
                         against t = {:.2} (chi^2 {:.1} on {} dof)",
                        f.m0, f.se_m0, q.unit, f.c, f.se_c, f.c.abs() / f.se_c, f.t_crit, f.chi2, f.dof
                    )
                }),
                "resolved": f.is_some_and(|f| f.resolved()),
                "below": below_from.map_or("at no dt tried".to_string(), |spc| format!("from dt = 1/{spc}")),
            }));
            // One line of the section's summary table.
            summary.push(json!({
                "law": law, "code": code, "name": q.name,
                "m0": f.map_or("no fit".to_string(), |f| {
                    let p = decimals(f.se_m0);
                    format!("{:.p$} ± {:.p$} {}", f.m0, f.se_m0, q.unit)
                }),
                "dependence": match f {
                    None => "-".to_string(),
                    Some(f) if f.resolved() => format!(
                        "resolved: c dt = {:+.1e} {} at dt = 1/2500, below one run's spread {}",
                        f.c / 2500.0,
                        q.unit,
                        below_from.map_or("at no dt tried".to_string(), |spc| format!("from dt = 1/{spc}"))
                    ),
                    Some(f) => format!("not resolved (|c| / se {:.1} < t {:.2})", f.c.abs() / f.se_c, f.t_crit),
                },
            }));
        }
        json_codes.push(json!({ "code": code, "quantities": quantities, "failed": failed }));
    }
    Ok(Section { json: json!({ "law": law, "codes": json_codes, "summary": summary }), csv, series })
}

/// The three panels of `observables.png`: per quantity, the dt error (relative to
/// its extrapolation) against the wall time per cycle.
pub fn plot(path: &Path, series: &[Vec<Series>; 3]) -> anyhow::Result<()> {
    plot::png(path, (1100, 1500), |root| {
        for (area, (q, s)) in root.split_evenly((3, 1)).iter().zip(QUANTITIES.iter().zip(series)) {
            plot::xy_chart(
                area,
                &format!("{}: dt error (marked) and one run's spread (thin), relative", q.name),
                ("log10 seconds per cycle (Fig. 1 bed, one thread)", "log10 |error| / value"),
                plot::x_span(s),
                plot::y_span(s),
                s,
            );
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn e(mean: f64, se: f64) -> Estimate {
        Estimate { mean, se, n: 4 }
    }

    #[test]
    fn a_straight_line_extrapolates_to_its_intercept() {
        let pts: Vec<(f64, Estimate)> =
            [0.002, 0.001, 0.0004].iter().map(|&x| (x, e(3.0 + 50.0 * x, 0.01))).collect();
        let f = extrapolate(&pts).unwrap();
        assert!((f.m0 - 3.0).abs() < 1e-12 && (f.c - 50.0).abs() < 1e-9 && f.chi2 < 1e-18, "{f:?}");
        // Its uncertainty is that of a line through three points of se 0.01.
        assert!(f.se_m0 > 0.01 && f.se_m0 < 0.03, "{f:?}");
    }

    #[test]
    fn a_slope_is_resolved_only_beyond_its_t() {
        let line = |c: f64| -> Vec<(f64, Estimate)> {
            [0.002, 0.001, 0.0004].iter().map(|&x| (x, e(3.0 + c * x, 0.01))).collect()
        };
        // se 0.01 of four seeds pools to 0.02 a run on 9 dof: se_c ~ 9.
        assert!(extrapolate(&line(100.0)).unwrap().resolved());
        assert!(!extrapolate(&line(10.0)).unwrap().resolved());
        let f = extrapolate(&line(0.0)).unwrap();
        assert!((f.t_crit - 2.262).abs() < 1e-3, "{f:?}");
    }

    #[test]
    fn a_curved_set_of_means_shows_in_chi2() {
        let pts: Vec<(f64, Estimate)> =
            [0.004, 0.002, 0.001, 0.0004].iter().map(|&x| (x, e(3.0 + 1e5 * x * x, 0.01))).collect();
        let f = extrapolate(&pts).unwrap();
        assert!(f.chi2 > 100.0, "{f:?}");
    }

    #[test]
    fn figures_are_shown_to_the_second_digit_of_their_error() {
        assert_eq!((decimals(465.1), decimals(0.96), decimals(0.0289), decimals(f64::NAN)), (0, 2, 3, 4));
    }

    #[test]
    fn no_fit_from_two_points_one_seed_or_without_a_spread() {
        assert!(extrapolate(&[(0.002, e(1.0, 0.1)), (0.001, e(1.0, 0.1))]).is_none());
        let nan = [(0.002, e(1.0, 0.1)), (0.001, e(1.0, f64::NAN)), (0.0004, e(1.0, 0.1))];
        assert!(extrapolate(&nan).is_none());
        let zero = [(0.002, e(1.0, 0.0)), (0.001, e(1.0, 0.0)), (0.0004, e(1.0, 0.0))];
        assert!(extrapolate(&zero).is_none());
        let one = [
            (0.002, e(1.0, 0.1)),
            (0.001, Estimate { mean: 1.0, se: f64::NAN, n: 1 }),
            (0.0004, e(1.0, 0.1)),
        ];
        assert!(extrapolate(&one).is_none());
    }
}
