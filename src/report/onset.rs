//! Beyond the paper: where the waves begin in Gamma, and lambda against the
//! layer's depth.

use super::{G, GAMMA, by_point, distinct, pm, read_rows, render, waves, write_csv};
use crate::observe::statistics::estimate;
use crate::study::sweep::SweepResult;
use serde::Serialize;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

#[derive(Serialize)]
struct OnsetRow {
    gamma: String,
    g: String,
    cells: Vec<String>,
    onset: String,
}

/// The onset table of `sweep` (an axis over `accel`); `law` picks the section's heading.
pub fn section(out: &Path, sweep: &str, law: &str) -> anyhow::Result<String> {
    let Some(rows) = read_rows(out, sweep) else {
        return render("onset", json!({ "found": false, "sweep": sweep, "law": law }));
    };
    let accels = distinct(&rows, "accel");
    let mut csv = String::from("gamma,g_s_over_2pi2,accel,waves,contrast,heaps\n");
    let mut table = Vec::new();
    for ((_, _), rs) in by_point(&rows) {
        let (gamma, g) = (rs[0].axis(GAMMA).unwrap_or(f64::NAN), rs[0].axis(G).unwrap_or(f64::NAN));
        let mut cells = Vec::new();
        let mut onset = None;
        for a in &accels {
            let r = rs.iter().find(|r| r.axis("accel") == Some(*a));
            let contrast = |r: &SweepResult| r.row.contrast.unwrap_or(f64::NAN);
            let cell = r.map_or("-".into(), |r| {
                format!("{} ({:.2})", if waves(r) { "**waves**" } else { "none" }, contrast(r))
            });
            if let Some(r) = r {
                let _ = writeln!(
                    csv,
                    "{gamma},{g},{a},{},{},{}",
                    waves(r),
                    contrast(r),
                    r.row.heaps.unwrap_or(f64::NAN)
                );
                if waves(r) && onset.is_none() {
                    onset = Some(*a);
                }
            }
            cells.push(cell);
        }
        table.push(OnsetRow {
            gamma: gamma.to_string(),
            g: if g.is_nan() { "1 (fixed)".to_string() } else { g.to_string() },
            cells,
            onset: onset.map_or("none".into(), |o| o.to_string()),
        });
    }
    write_csv(out, &format!("{sweep}.csv"), &csv)?;
    let accels: Vec<String> = accels.iter().map(f64::to_string).collect();
    render("onset", json!({ "found": true, "sweep": sweep, "law": law, "accels": accels, "rows": table }))
}

#[derive(Serialize)]
struct DepthRow {
    n: String,
    depth: String,
    waves: usize,
    seeds: usize,
    lambda: String,
}

/// Container width of the depth sweep's bed (`scenes/fig2.toml`).
const DEPTH_WIDTH: f64 = 200.0;

pub fn depth_section(out: &Path) -> anyhow::Result<String> {
    let Some(rows) = read_rows(out, "depth") else {
        return render("depth", json!({ "found": false }));
    };
    let mut csv = String::from("n,n_over_w,seeds_with_waves,seeds,lambda_mean,lambda_se\n");
    let mut table = Vec::new();
    for n in distinct(&rows, "n") {
        let rs: Vec<&SweepResult> = rows.iter().filter(|r| r.axis("n") == Some(n)).collect();
        let l: Vec<f64> = rs.iter().filter(|r| waves(r)).filter_map(|r| r.row.wavelength).collect();
        let e = (!l.is_empty()).then(|| estimate(&l));
        let depth = n / DEPTH_WIDTH;
        table.push(DepthRow {
            n: n.to_string(),
            depth: format!("{depth:.2}"),
            waves: l.len(),
            seeds: rs.len(),
            lambda: e.as_ref().map_or("-".into(), pm),
        });
        let (mean, se) = e.map_or((f64::NAN, f64::NAN), |e| (e.mean, e.se));
        let _ = writeln!(csv, "{n},{depth},{},{},{mean},{se}", l.len(), rs.len());
    }
    write_csv(out, "depth.csv", &csv)?;
    render("depth", json!({ "found": true, "rows": table }))
}
