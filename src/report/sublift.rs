//! The heaps below lift-off: the Fig. 2 onset search finds heaps at Gamma =
//! 0.8, where a rigid bed never leaves the bottom, 8 of them in W = 200 at every
//! g_s. Three measurements tell what they are: the same bed at W = 150, 200 and
//! 250 with the same discs per width (a mode the box quantises keeps its heap
//! count, a mode of the bed its wavelength), at dt/2 (an integrator's artefact
//! moves), and the bottom layer through the cycle (does the bed leave it?).

use super::fit::Fit;
use super::fixed_gamma::Tested;
use super::{GAMMA, case_name, detector, kept, read_rows, render};
use crate::observe::statistics::estimate;
use crate::study::sweep::SweepResult;
use serde_json::json;
use std::path::Path;

pub const WIDTHS: &str = "sublift-width";
pub const HALF_DT: &str = "sublift-dt";
/// Above lift-off, for the bottom layer's contrast: the fixed-Gamma reading.
const LIFTED: &str = super::fixed_gamma::FIXED;
const CONTACT_CSV: &str = "sublift_contact.csv";
/// The bottom layer: centres within one diameter of the bottom.
const LAYER: f64 = 1.0;
/// The heap count of the W = 200 bed, which a box-quantised mode would keep.
const COUNT_AT_200: f64 = 8.0;
/// The change at dt/2 the paired test states its power against (d).
const DT_SHIFT: f64 = 5.0;

/// A run's bottom layer through the cycle: its fewest and most discs per unit
/// width over the phase bins of density.csv.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct Contact {
    sweep: String,
    id: String,
    #[serde(rename = "bottom_layer_least")]
    least: f64,
    #[serde(rename = "bottom_layer_most")]
    most: f64,
}

/// The bottom layer of each run of `sweep` whose folder holds its density.csv.
fn contacts_of(out: &Path, sweep: &str, keep: impl Fn(&SweepResult) -> bool) -> Vec<Contact> {
    let Some(rows) = read_rows(out, sweep) else { return Vec::new() };
    let mut found = Vec::new();
    for r in rows.iter().filter(|r| keep(r)) {
        let path = out.join(sweep).join("runs").join(&r.row.id).join("density.csv");
        let Ok(mut reader) = csv::Reader::from_path(&path) else { continue };
        let mut layer = std::collections::BTreeMap::<u64, f64>::new();
        // y is a bin's centre: the first is half the bin's height.
        let mut bin = f64::INFINITY;
        for rec in reader.records().map_while(Result::ok) {
            let (Ok(phase), Ok(y), Ok(rho)) =
                (rec[0].parse::<u64>(), rec[2].parse::<f64>(), rec[3].parse::<f64>())
            else {
                continue;
            };
            bin = bin.min(2.0 * y);
            if y < LAYER {
                *layer.entry(phase).or_default() += rho;
            }
        }
        if layer.is_empty() || !bin.is_finite() {
            continue;
        }
        // Discs per unit width in the layer: rho (per d^2) times the bin's height.
        layer.values_mut().for_each(|v| *v *= bin);
        let values: Vec<f64> = layer.values().copied().collect();
        found.push(Contact {
            sweep: sweep.to_string(),
            id: r.row.id.clone(),
            least: values.iter().copied().fold(f64::INFINITY, f64::min),
            most: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        });
    }
    found
}

/// The bottom layers measured from the runs' files where they are here (and
/// written to the CSV), else as the CSV kept them.
fn contacts(out: &Path) -> Vec<Contact> {
    let lifted = |r: &SweepResult| r.axis(GAMMA) == Some(6.0) && r.axis(super::G) == Some(2.0);
    let mut found = contacts_of(out, WIDTHS, |_| true);
    found.extend(contacts_of(out, LIFTED, lifted));
    kept(out, CONTACT_CSV, found)
}

/// The width of a run of the width sweep, from its tied `width+n` label.
fn width_of(r: &SweepResult) -> Option<f64> {
    r.label("width+n")?.split('+').next()?.parse().ok()
}

/// A run's wavelength at the detector's phase, where it shows waves.
fn lambda(r: &SweepResult) -> Option<f64> {
    detector::waves(r).then_some(r.row.wave_wavelength).flatten()
}

pub fn section(out: &Path) -> anyhow::Result<String> {
    let Some(rows) = read_rows(out, WIDTHS) else {
        return render("sublift", json!({ "found": false, "sweep": WIDTHS }));
    };
    let mut cases = Vec::new();
    // Whether every case's wavelength stays with the bed and not the box.
    let mut of_bed = true;
    for gamma in [4.0, 6.0] {
        let of_case: Vec<&SweepResult> = rows.iter().filter(|r| r.axis(GAMMA) == Some(gamma)).collect();
        let mut widths: Vec<f64> = of_case.iter().filter_map(|r| width_of(r)).collect();
        widths.sort_by(f64::total_cmp);
        widths.dedup();
        let mut table = Vec::new();
        let mut points = Vec::new();
        for w in &widths {
            let at: Vec<&&SweepResult> = of_case.iter().filter(|r| width_of(r) == Some(*w)).collect();
            let lambdas: Vec<f64> = at.iter().filter_map(|r| lambda(r)).collect();
            points.extend(lambdas.iter().map(|l| (*w, *l)));
            let e = (!lambdas.is_empty()).then(|| estimate(&lambdas));
            table.push(json!({
                "width": w,
                "waves": lambdas.len(),
                "seeds": at.len(),
                "lambda": e.as_ref().map(super::pm).unwrap_or("-".into()),
                "heaps": e.as_ref().map(|e| format!("{:.2}", w / e.mean)).unwrap_or("-".into()),
                "box": format!("{:.2}", w / COUNT_AT_200),
            }));
        }
        // lambda against W: a mode of the bed has slope 0, a box-quantised
        // mode with the W = 200 bed's count has slope 1 / 8.
        let fit = Fit::of(&points);
        let tests = fit.map(|f| {
            let df = (f.n - 2) as f64;
            let bed = Tested::of(f.slope, f.se_slope, df, 0.0, 1.0 / COUNT_AT_200);
            let boxed = Tested::of(f.slope, f.se_slope, df, 1.0 / COUNT_AT_200, 1.0 / COUNT_AT_200);
            of_bed &= !bed.rejects && boxed.rejects;
            json!({
                "slope": format!("{:.4} ± {:.4}", f.slope, f.se_slope),
                "bed": bed.text(),
                "box": boxed.text(),
                "runs": f.n,
            })
        });
        of_bed &= tests.is_some();
        cases.push(json!({ "case": case_name(gamma), "gamma": gamma, "table": table, "test": tests }));
    }
    // dt/2: paired by seed, the change of lambda.
    let mut dt_moves = None;
    let half = read_rows(out, HALF_DT).map(|rows| {
        let spc = |r: &SweepResult| r.axis("steps_per_cycle");
        let mut pairs = Vec::new();
        let mut table = Vec::new();
        for seed in 1..=8 {
            let at = |s: f64| rows.iter().find(|r| r.axis("seed") == Some(seed as f64) && spc(r) == Some(s));
            let (Some(a), Some(b)) = (at(2500.0), at(5000.0)) else { continue };
            let (la, lb) = (lambda(a), lambda(b));
            if let (Some(x), Some(y)) = (la, lb) {
                pairs.push(y - x);
            }
            let show = |l: Option<f64>| l.map_or("no waves".into(), |l| format!("{l:.2}"));
            table.push(json!({ "seed": seed, "full": show(la), "half": show(lb) }));
        }
        let test = (pairs.len() >= 2).then(|| {
            let e = estimate(&pairs);
            let t = Tested::of(e.mean, e.se, (e.n - 1) as f64, 0.0, DT_SHIFT);
            dt_moves = Some(t.rejects);
            json!({ "change": super::pm(&e), "test": t.text(), "pairs": e.n })
        });
        json!({ "table": table, "test": test, "shift": DT_SHIFT })
    });
    let contact = contacts(out);
    // The bottom layer never empties: at every phase it holds at least this
    // share of its most (a bed in flight leaves it nearly empty).
    const STAYS: f64 = 0.9;
    let stays = {
        let below: Vec<&Contact> = contact.iter().filter(|c| c.sweep == WIDTHS).collect();
        (!below.is_empty()).then(|| below.iter().all(|c| c.least >= STAYS * c.most))
    };
    let doubled = rows.iter().filter(|r| r.row.period_doubled == Some(true)).count();
    let diagnosis = match (of_bed, dt_moves, stays) {
        (true, Some(false), Some(true)) => format!(
            "a surface mode of the soft bed itself: its wavelength stays while the box changes and the time \
             step halves, and the bottom layer stays in contact through the whole cycle. It is not the paper's \
             f/2 wave, which needs the bed to leave the bottom ({doubled} of these {} runs doubles its period)",
            rows.len()
        ),
        _ => "not settled by these runs: see which of the three tests above does not say what a mode of the bed \
              would (wavelength fixed against W, unmoved at dt/2, bottom layer never empty)"
            .to_string(),
    };
    let range = |sweep: &str| {
        let of: Vec<&Contact> = contact.iter().filter(|c| c.sweep == sweep).collect();
        (!of.is_empty()).then(|| {
            let least = of.iter().map(|c| c.least / c.most).fold(f64::INFINITY, f64::min);
            json!({ "runs": of.len(), "least_share": format!("{:.3}", least),
                    "most": format!("{:.2}", of.iter().map(|c| c.most).fold(0.0, f64::max)) })
        })
    };
    render(
        "sublift",
        json!({
            "found": true,
            "sweep": WIDTHS,
            "half_sweep": HALF_DT,
            "lifted_sweep": LIFTED,
            "cases": cases,
            "half": half,
            "below": range(WIDTHS),
            "lifted": range(LIFTED),
            "layer": LAYER,
            "csv": CONTACT_CSV,
            "stays": STAYS,
            "diagnosis": diagnosis,
        }),
    )
}
