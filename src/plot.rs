//! Figures as SVG: the bed at its dumped phases (like the paper's Fig. 1) and the
//! surface profile h(x) with the fitted wave.

use crate::io::dump::Frame;
use crate::observe::surface::Wave;
use plotters::prelude::*;

const PANEL_H: u32 = 150;
const WIDTH_PX: u32 = 1200;

/// One panel per frame, stacked, each labelled with its phase in units of pi.
pub fn bed_snapshots(
    frames: &[Frame],
    width: f64,
    bottom_at: &dyn Fn(f64) -> f64,
    title: &str,
) -> String {
    let mut svg = String::new();
    {
        let h = PANEL_H * frames.len() as u32 + 40;
        let root = SVGBackend::with_string(&mut svg, (WIDTH_PX, h)).into_drawing_area();
        root.fill(&WHITE).ok();
        let (head, body) = root.split_vertically(40);
        head.titled(
            &format!("{title}: bed at the last dumped phases"),
            ("sans-serif", 20),
        )
        .ok();
        let panels = body.split_evenly((frames.len().max(1), 1));
        let t0 = frames.first().and_then(|f| f.time).unwrap_or(0.0).floor();
        let height = 22.0;
        for (panel, f) in panels.iter().zip(frames) {
            let t = f.time.unwrap_or(0.0);
            let bottom = bottom_at(t);
            let mut chart = match ChartBuilder::on(panel)
                .margin(4)
                .set_label_area_size(LabelAreaPosition::Left, 70)
                .build_cartesian_2d(0.0..width, (bottom - 1.0)..(bottom + height))
            {
                Ok(c) => c,
                Err(_) => continue,
            };
            let phase = 2.0 * (t - t0);
            chart
                .configure_mesh()
                .disable_mesh()
                .y_labels(3)
                .x_labels(0)
                .y_desc(format!("{phase:.1} pi"))
                .draw()
                .ok();
            let px_per_d = (WIDTH_PX - 80) as f64 / width;
            let r = (0.5 * px_per_d).max(1.0) as i32;
            chart
                .draw_series(
                    f.x.iter()
                        .map(|p| Circle::new((p.x, p.y), r, BLUE.mix(0.7).filled())),
                )
                .ok();
            chart
                .draw_series(LineSeries::new(
                    [(0.0, bottom), (width, bottom)],
                    BLACK.stroke_width(2),
                ))
                .ok();
        }
        root.present().ok();
    }
    svg
}

/// h(x) of the last sampled cycle (and the one before, dashed), with the fitted
/// wavelength in the caption.
pub fn surface_profile(
    xs: &[f64],
    last: &[f64],
    previous: Option<&[f64]>,
    wave: Option<Wave>,
    width: f64,
) -> String {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH_PX, 400)).into_drawing_area();
        root.fill(&WHITE).ok();
        let all = last.iter().chain(previous.unwrap_or(&[]));
        let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &h| {
            (lo.min(h), hi.max(h))
        });
        let caption = match wave {
            Some(w) => format!(
                "surface h(x): lambda = {:.2} d, {:.2} heaps, contrast {:.2}",
                w.wavelength, w.heaps, w.contrast
            ),
            None => "surface h(x)".to_string(),
        };
        if let Ok(mut chart) = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..width, (lo - 1.0)..(hi + 1.0))
        {
            chart
                .configure_mesh()
                .x_desc("x / d")
                .y_desc("h / d")
                .draw()
                .ok();
            chart
                .draw_series(LineSeries::new(
                    xs.iter().copied().zip(last.iter().copied()),
                    BLUE.stroke_width(2),
                ))
                .ok()
                .map(|a| a.label("last cycle"));
            if let Some(p) = previous {
                chart
                    .draw_series(LineSeries::new(
                        xs.iter().copied().zip(p.iter().copied()),
                        RED.stroke_width(1),
                    ))
                    .ok()
                    .map(|a| a.label("cycle before"));
            }
        }
        root.present().ok();
    }
    svg
}
