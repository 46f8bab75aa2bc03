//! Fig. 1: f/2 waves, 5.5 heaps in W = 150; and the effective core diameter.

use super::fixed_gamma::Tested;
use super::{ok, pm, read_rows, render, write_csv};
use crate::io::{dump, plot};
use crate::observe::statistics::{compare, estimate};
use crate::physics::law::{ContactLaw, Wca};
use crate::scene::Scene;
use serde::Serialize;
use serde_json::json;
use std::path::Path;

const PAPER_HEAPS: f64 = 5.5;
const PAPER_D_EFF: f64 = 0.71;
/// d_eff agrees with the paper's within this many d.
const D_EFF_TOLERANCE: f64 = 0.01;

#[derive(Serialize)]
struct Row {
    label: &'static str,
    seeds: usize,
    heaps: String,
    sd: String,
    doubled: usize,
    runs: usize,
    corr1: String,
    corr2: String,
    verdict: String,
}

/// A row of fig1.csv.
#[derive(Serialize)]
struct CsvRow<'a> {
    engine: &'a str,
    seed: &'a str,
    heaps: Option<f64>,
    wavelength: Option<f64>,
    contrast: Option<f64>,
    corr_lag1: Option<f64>,
    corr_lag2: Option<f64>,
    period_doubled: Option<bool>,
}

#[derive(Serialize)]
struct DEff {
    ek: String,
    d_eff: String,
    verdict: String,
}

pub fn section(out: &Path) -> anyhow::Result<String> {
    let native = read_rows(out, "fig1-native");
    let lammps = read_rows(out, "fig1-lammps");
    let mut csv = csv::Writer::from_writer(Vec::new());
    let mut ests = Vec::new();
    let mut rows = Vec::new();
    for (label, results) in [("native", &native), ("LAMMPS", &lammps)] {
        let Some(results) = results else { continue };
        let heaps: Vec<f64> = results.iter().filter(|r| ok(r)).filter_map(|r| r.row.heaps).collect();
        if heaps.is_empty() {
            continue;
        }
        for r in results {
            let w = &r.row;
            csv.serialize(CsvRow {
                engine: label,
                seed: r.label("seed").unwrap_or_default(),
                heaps: w.heaps,
                wavelength: w.wavelength,
                contrast: w.contrast,
                corr_lag1: w.corr_lag1,
                corr_lag2: w.corr_lag2,
                period_doubled: w.period_doubled,
            })?;
        }
        let e = estimate(&heaps);
        let sd = e.se * (e.n as f64).sqrt();
        let doubled = results.iter().filter(|r| r.row.period_doubled == Some(true)).count();
        let mean = |v: &dyn Fn(&crate::study::sweep::ResultRow) -> Option<f64>| {
            results.iter().filter_map(|r| v(&r.row)).sum::<f64>() / results.len() as f64
        };
        // The mean over seeds against the paper's count, with the power to
        // tell a count one heap off (the smallest change in whole heaps).
        let verdict = Tested::of(e.mean, e.se, (e.n - 1) as f64, PAPER_HEAPS, 1.0).text();
        rows.push(Row {
            label,
            seeds: e.n,
            heaps: pm(&e),
            sd: format!("{sd:.2}"),
            doubled,
            runs: results.len(),
            corr1: format!("{:+.2}", mean(&|w| w.corr_lag1)),
            corr2: format!("{:+.2}", mean(&|w| w.corr_lag2)),
            verdict,
        });
        ests.push(e);
    }
    write_csv(out, "fig1.csv", &String::from_utf8(csv.into_inner()?)?)?;
    let versus = (ests.len() == 2).then(|| compare("heaps", vec![ests[0]], vec![ests[1]], 0.01)).map(|c| {
        json!({
            "t": format!("{:.2}", c.worst_z), "bound": format!("{:.2}", c.threshold),
            "verdict": if c.agree { "**agree**" } else { "**disagree**" }, "power": c.power_text(),
        })
    });
    // d_eff from the mean kinetic energy per disc (paper, ref. 10).
    let d_eff = native.as_ref().map(|rows| {
        let ek = |v: &dyn Fn(&crate::study::sweep::ResultRow) -> Option<f64>| {
            estimate(&rows.iter().filter_map(|r| v(&r.row)).collect::<Vec<_>>())
        };
        [ek(&|w| w.kinetic_per_disc), ek(&|w| w.kinetic_per_disc_relative)].map(|e| {
            let d = d_eff(e.mean);
            let verdict = if (d - PAPER_D_EFF).abs() <= D_EFF_TOLERANCE {
                "**agrees**".to_string()
            } else {
                format!("**disagrees** by {:+.3}", d - PAPER_D_EFF)
            };
            DEff { ek: pm(&e), d_eff: format!("{d:.3}"), verdict }
        })
    });
    // The nine phases 0 ... 4 pi of the first seed.
    let run = out.join("fig1-native/runs/seed=1");
    // Run folders are not committed: from a clone, the panel drawn before stays.
    let mut panel = out.join("fig1_panel.png").is_file();
    if let (Ok(frames), Ok(scene)) =
        (dump::read(&run.join("snapshots.lammpstrj")), Scene::load(Some(&run.join("scene.toml")), &[]))
    {
        let c = scene.container();
        let title = "Fig. 1 bed, seed 1, after 48 cycles";
        plot::png(&out.join("fig1_panel.png"), plot::bed_size(frames.len()), |a| {
            plot::draw_bed(a, &frames, scene.width, &|t| c.walls_at(scene.output.frame, t).bottom, title)
        })?;
        panel = true;
    }
    render(
        "fig1",
        json!({
            "rows": rows, "versus": versus, "d_eff": d_eff, "panel": panel,
            "paper_heaps": PAPER_HEAPS.to_string(), "paper_d_eff": PAPER_D_EFF.to_string(),
            "d_eff_tolerance": D_EFF_TOLERANCE.to_string(),
        }),
    )
}

/// The effective core diameter: phi(d_eff) = E_k with Eq. (2), by bisection.
fn d_eff(ek: f64) -> f64 {
    let (mut lo, mut hi) = (0.3, Wca.range());
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if Wca.energy(mid) > ek { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_d_eff_comes_back_from_its_own_energy() {
        // phi(0.71) = E_k: the inverse returns the diameter.
        assert!((d_eff(Wca.energy(0.71)) - 0.71).abs() < 1e-9);
    }
}
