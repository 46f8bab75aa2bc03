//! Beyond the paper: lambda against the layer's depth.

use super::{distinct, pm, read_rows, render, wave_length, write_csv};
use crate::observe::statistics::estimate;
use crate::study::sweep::SweepResult;
use serde::Serialize;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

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

pub fn section(out: &Path) -> anyhow::Result<String> {
    let Some(rows) = read_rows(out, "depth") else {
        return render("depth", json!({ "found": false }));
    };
    let mut csv = String::from("n,n_over_w,seeds_with_waves,seeds,lambda_mean,lambda_se\n");
    let mut table = Vec::new();
    for n in distinct(&rows, "n") {
        let rs: Vec<&SweepResult> = rows.iter().filter(|r| r.axis("n") == Some(n)).collect();
        let l: Vec<f64> = rs.iter().filter_map(|r| wave_length(r)).collect();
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
