//! The cross-check's figures: trajectory distances against their floors, and
//! density profiles of two ensembles.

use super::ensembles::Ensemble;
use super::exactness::Exactness;
use crate::io::plot::{WIDTH_PX, palette, ready};
use plotters::prelude::*;

/// A labelled exactness curve.
pub type Curve = (String, Exactness);

/// Distance against step on a log scale: native vs engine (solid) and the
/// one-ulp floor (dashed look: thin) for each comparison.
pub fn difference_curves(curves: &[Curve]) -> String {
    // Without a font the text is left out (ready() has said why).
    ready().ok();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH_PX, 600)).into_drawing_area();
        root.fill(&WHITE).ok();
        let last = curves.iter().flat_map(|(_, c)| c.steps.last().copied()).max().unwrap_or(1) as f64;
        let positive = |v: &f64| *v > 0.0;
        let (lo, hi) = curves
            .iter()
            .flat_map(|(_, c)| c.native_vs_engine.iter().chain(&c.floor).copied().filter(positive))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        if let Ok(mut chart) = ChartBuilder::on(&root)
            .caption("max |x_native - x_engine| (thick) and one-ulp floor (thin), in d", ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..last, (lo.max(1e-18) / 2.0..hi * 2.0).log_scale())
        {
            chart
                .configure_mesh()
                .x_desc("step")
                .y_desc("distance / d")
                .y_label_formatter(&|v| format!("{v:.0e}"))
                .draw()
                .ok();
            for (k, (label, c)) in curves.iter().enumerate() {
                let colour = palette(k);
                let pts = |ys: &[f64]| {
                    c.steps
                        .iter()
                        .zip(ys)
                        .filter(|(_, y)| **y > 0.0)
                        .map(|(s, y)| (*s as f64, *y))
                        .collect::<Vec<_>>()
                };
                if let Ok(a) =
                    chart.draw_series(LineSeries::new(pts(&c.native_vs_engine), colour.stroke_width(3)))
                {
                    a.label(label.clone()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3))
                    });
                }
                chart.draw_series(LineSeries::new(pts(&c.floor), colour.stroke_width(1))).ok();
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperLeft)
                .draw()
                .ok();
        }
        root.present().ok();
    }
    svg
}

/// rho(y) at four phases, native and engine means with +-2 SE bands.
pub fn density_overlay(native: &Ensemble, engine: &Ensemble, bin: f64, engine_name: &str) -> String {
    // Without a font the text is left out (ready() has said why).
    ready().ok();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH_PX, 700)).into_drawing_area();
        root.fill(&WHITE).ok();
        let (phases, bins) = native.density_bins;
        let panels = root.split_evenly((2, 2));
        for (panel, p) in panels.iter().zip((0..phases).step_by((phases / 4).max(1))) {
            let at = |e: &Ensemble, b: usize| e.density[p * bins + b];
            let top = (0..bins)
                .flat_map(|b| [at(native, b).mean, at(engine, b).mean])
                .filter(|v| v.is_finite())
                .fold(0.0, f64::max);
            let Ok(mut chart) = ChartBuilder::on(panel)
                .caption(
                    format!("phase {p}/{phases}: native (blue) and {engine_name} (red), +-2 SE"),
                    ("sans-serif", 16),
                )
                .margin(8)
                .x_label_area_size(35)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..(bins as f64 * bin), 0.0..top * 1.1 + 1e-9)
            else {
                continue;
            };
            chart.configure_mesh().x_desc("height above the bottom / d").y_desc("rho / d^-2").draw().ok();
            for (e, colour) in [(native, BLUE), (engine, RED)] {
                let band: Vec<(f64, f64)> = (0..bins)
                    .map(|b| ((b as f64 + 0.5) * bin, at(e, b).mean + 2.0 * at(e, b).se))
                    .chain(
                        (0..bins).rev().map(|b| ((b as f64 + 0.5) * bin, at(e, b).mean - 2.0 * at(e, b).se)),
                    )
                    .filter(|(_, y)| y.is_finite())
                    .collect();
                chart.draw_series(std::iter::once(Polygon::new(band, colour.mix(0.2).filled()))).ok();
                chart
                    .draw_series(LineSeries::new(
                        (0..bins)
                            .map(|b| ((b as f64 + 0.5) * bin, at(e, b).mean))
                            .filter(|(_, y)| y.is_finite()),
                        colour.stroke_width(2),
                    ))
                    .ok();
            }
        }
        root.present().ok();
    }
    svg
}
