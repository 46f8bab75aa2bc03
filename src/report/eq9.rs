//! Eq. (9): the particle sizes the fitted slopes imply.

use super::fig2::{PAPER_FITS, PAPER_ONSET, Reading};
use super::fixed_gamma::{FIXED, Fixed, SLOPE_OFF, Tested};
use super::{render, write_csv};
use serde::Serialize;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

/// Eq. (7)-(9): g_eff = 310 cm/s^2 (in mm/s^2) and f0 = 28 Hz of Melo et al.
const G_EFF_MM: f64 = 3100.0;
const F0: f64 = 28.0;

/// D = g_eff / (alpha g_s,c f0^2), in mm.
fn size(alpha: f64, onset: f64) -> f64 {
    G_EFF_MM / (alpha * onset * F0 * F0)
}

#[derive(Serialize)]
struct Row {
    name: String,
    alpha: String,
    at_paper_onset: String,
    low: String,
    high: String,
    measured: String,
    paper: String,
    verdict: String,
}

/// Eq. (9)'s sizes from one reading's slopes, with the CSV's lines; the
/// verdict on D is the verdict on its alpha (D is a decreasing function of
/// alpha alone): a t-test against the paper's alpha with its power against a
/// slope 20 % off, inconclusive below 80 %.
fn rows_of(r: &Reading, onset: Option<f64>, csv: &mut String, reading: &str) -> Vec<Row> {
    let mut rows = Vec::new();
    for (name, _, fit) in &r.fits {
        let (Some(f), Some(p)) = (fit, PAPER_FITS.iter().find(|p| p.0 == name)) else { continue };
        let half = f.ci(f.se_slope);
        let lo = size(f.slope + half, PAPER_ONSET);
        let hi = if f.slope > half { size(f.slope - half, PAPER_ONSET) } else { f64::INFINITY };
        let measured = onset.map_or("-".into(), |o| format!("{:.2} (g_s,c = {o})", size(f.slope, o)));
        let t = Tested::of(f.slope, f.se_slope, (f.n - 2) as f64, p.3, SLOPE_OFF * p.3);
        rows.push(Row {
            name: name.clone(),
            alpha: format!("{:.1} ± {:.1}", f.slope, f.se_slope),
            at_paper_onset: format!("{:.2}", size(f.slope, PAPER_ONSET)),
            low: format!("{lo:.2}"),
            high: format!("{hi:.2}"),
            measured,
            paper: p.4.to_string(),
            verdict: t.text(),
        });
        let at_measured = onset.map_or(f64::NAN, |o| size(f.slope, o));
        let _ = writeln!(
            csv,
            "{reading},{name},{},{half},{},{lo},{hi},{at_measured},{}",
            f.slope,
            size(f.slope, PAPER_ONSET),
            p.4
        );
    }
    rows
}

pub fn section(out: &Path, accel: Option<&Reading>, fixed: Option<&Fixed>) -> anyhow::Result<String> {
    let paper_onset = PAPER_ONSET.to_string();
    if accel.is_none() && fixed.is_none() {
        return render("eq9", json!({ "found": false, "paper_onset": paper_onset }));
    }
    let mut csv = String::from(
        "reading,case,alpha,alpha_ci95,D_mm_paper_onset,D_mm_ci_low,D_mm_ci_high,D_mm_measured_onset,D_mm_paper\n",
    );
    let mut readings = Vec::new();
    if let Some(f) = fixed {
        let rows = rows_of(&f.reading, None, &mut csv, FIXED);
        let title = format!("at one fixed Gamma = 2.0 (`{FIXED}`, the reading the README leads with)");
        readings.push(json!({ "title": title, "rows": rows }));
    }
    if let Some(r) = accel {
        let onset = r.span.iter().find(|p| p.0 == 2.0).and_then(|p| p.1).map(|p| p.0);
        let rows = rows_of(r, onset, &mut csv, "fig2-accel");
        readings.push(json!({ "title": "with Gamma held at 1.2 (`fig2-accel`)", "rows": rows }));
    }
    write_csv(out, "eq9.csv", &csv)?;
    render("eq9", json!({ "found": true, "readings": readings, "paper_onset": paper_onset }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_eq9_sizes_come_back_from_its_own_numbers() {
        // Eq. (9) with the paper's alpha and g_s,c = 0.75 gives the paper's D.
        for p in PAPER_FITS {
            let d = size(p.3, PAPER_ONSET);
            assert!((d - p.4).abs() < 0.006, "{}: {d}", p.0);
        }
    }
}
