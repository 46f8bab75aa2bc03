//! Figures: the bed at its dumped phases (like the paper's Fig. 1), the surface
//! profile h(x) with the fitted wave, the cross-check curves (SVG), and the
//! report's charts (PNG).
//!
//! Text needs a font: plotters lays text out with a TrueType font registered at
//! run time, `VIBROBED_FONT` or DejaVu Sans from the system (Debian's
//! fonts-dejavu-core). Without one, figures are skipped with a warning.

use crate::io::dump::Frame;
use crate::observe::surface::Wave;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

/// Register the font text is drawn with, once; Err says why figures cannot be drawn.
pub fn ready() -> Result<(), String> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let from_env = std::env::var_os("VIBROBED_FONT").map(std::path::PathBuf::from);
        let path = from_env
            .clone()
            .or_else(|| FONT_PATHS.iter().map(std::path::PathBuf::from).find(|p| p.is_file()))
            .ok_or_else(|| format!("no TrueType font found (looked in {}); set VIBROBED_FONT to a .ttf file", FONT_PATHS.join(", ")))?;
        let bytes = std::fs::read(&path).map_err(|e| format!("cannot read the font {}: {e}", path.display()))?;
        // plotters keeps fonts for the life of the process.
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        for style in [FontStyle::Normal, FontStyle::Bold] {
            plotters::style::register_font("sans-serif", style, bytes).map_err(|_| format!("{} is not a TrueType font", path.display()))?;
        }
        Ok(())
    })
    .clone()
}

/// Draw into a PNG file.
pub fn png(path: &Path, size: (u32, u32), draw: impl FnOnce(&DrawingArea<BitMapBackend, Shift>)) -> anyhow::Result<()> {
    ready().map_err(anyhow::Error::msg)?;
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    draw(&root);
    root.present().map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
    Ok(())
}

/// One set of points (with error bars) or a line on an x-y chart.
pub struct Series {
    pub label: String,
    pub colour: RGBColor,
    /// (x, y, half-width of the error bar)
    pub points: Vec<(f64, f64, f64)>,
    /// Drawn as a line (thin when `thin`) rather than as points.
    pub line: bool,
    pub thin: bool,
}

/// An x-y chart of series, with a legend.
pub fn xy_chart<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, title: &str, axes: (&str, &str), x: (f64, f64), y: (f64, f64), series: &[Series]) {
    let Ok(mut chart) = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
    else {
        return;
    };
    chart.configure_mesh().x_desc(axes.0).y_desc(axes.1).draw().ok();
    for s in series {
        let c = s.colour;
        let drawn = if s.line {
            let style = if s.thin { c.stroke_width(1) } else { c.stroke_width(2) };
            chart.draw_series(LineSeries::new(s.points.iter().map(|p| (p.0, p.1)), style)).ok()
        } else {
            chart.draw_series(s.points.iter().map(|p| PathElement::new(vec![(p.0, p.1 - p.2), (p.0, p.1 + p.2)], c.stroke_width(1)))).ok();
            chart.draw_series(s.points.iter().map(|p| Circle::new((p.0, p.1), 4, c.filled()))).ok()
        };
        if let Some(a) = drawn {
            a.label(s.label.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3)));
        }
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).position(SeriesLabelPosition::UpperLeft).draw().ok();
}

const PANEL_H: u32 = 150;
const WIDTH_PX: u32 = 1200;

/// Size of the bed figure for this many frames.
pub fn bed_size(frames: usize) -> (u32, u32) {
    (WIDTH_PX, PANEL_H * frames as u32 + 40)
}

/// The bed figure as SVG.
pub fn bed_snapshots(frames: &[Frame], width: f64, bottom_at: &dyn Fn(f64) -> f64, title: &str) -> String {
    // Without a font the text is left out (ready() has said why).
    ready().ok();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, bed_size(frames.len())).into_drawing_area();
        root.fill(&WHITE).ok();
        draw_bed(&root, frames, width, bottom_at, title);
        root.present().ok();
    }
    svg
}

/// One panel per frame, stacked, each labelled with its phase in units of pi.
pub fn draw_bed<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, frames: &[Frame], width: f64, bottom_at: &dyn Fn(f64) -> f64, title: &str) {
    {
        let (head, body) = root.split_vertically(40);
        head.titled(&format!("{title}: bed at the last dumped phases"), ("sans-serif", 20)).ok();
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
            chart.configure_mesh().disable_mesh().y_labels(3).x_labels(0).y_desc(format!("{phase:.1} pi")).draw().ok();
            let px_per_d = (WIDTH_PX - 80) as f64 / width;
            let r = (0.5 * px_per_d).max(1.0) as i32;
            chart.draw_series(f.x.iter().map(|p| Circle::new((p.x, p.y), r, BLUE.mix(0.7).filled()))).ok();
            chart.draw_series(LineSeries::new([(0.0, bottom), (width, bottom)], BLACK.stroke_width(2))).ok();
        }
    }
}

/// h(x) of the last sampled cycle (and the one before, dashed), with the fitted
/// wavelength in the caption.
pub fn surface_profile(xs: &[f64], last: &[f64], previous: Option<&[f64]>, wave: Option<Wave>, width: f64) -> String {
    // Without a font the text is left out (ready() has said why).
    ready().ok();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH_PX, 400)).into_drawing_area();
        root.fill(&WHITE).ok();
        let all = last.iter().chain(previous.unwrap_or(&[]));
        let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &h| (lo.min(h), hi.max(h)));
        let caption = match wave {
            Some(w) => format!("surface h(x): lambda = {:.2} d, {:.2} heaps, contrast {:.2}", w.wavelength, w.heaps, w.contrast),
            None => "surface h(x)".to_string(),
        };
        if let Ok(mut chart) = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..width, (lo - 1.0)..(hi + 1.0))
        {
            chart.configure_mesh().x_desc("x / d").y_desc("h / d").draw().ok();
            chart
                .draw_series(LineSeries::new(xs.iter().copied().zip(last.iter().copied()), BLUE.stroke_width(2)))
                .ok()
                .map(|a| a.label("last cycle"));
            if let Some(p) = previous {
                chart
                    .draw_series(LineSeries::new(xs.iter().copied().zip(p.iter().copied()), RED.stroke_width(1)))
                    .ok()
                    .map(|a| a.label("cycle before"));
            }
        }
        root.present().ok();
    }
    svg
}

const COLOURS: [RGBColor; 6] = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];

/// The k-th colour of the figures' palette.
pub fn palette(k: usize) -> RGBColor {
    COLOURS[k % COLOURS.len()]
}

/// Distance against step on a log scale: native vs engine (solid) and the
/// one-ulp floor (dashed look: thin) for each comparison.
pub fn difference_curves(curves: &[crate::xcheck::suite::Curve]) -> String {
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
            chart.configure_mesh().x_desc("step").y_desc("distance / d").y_label_formatter(&|v| format!("{v:.0e}")).draw().ok();
            for (k, (label, c)) in curves.iter().enumerate() {
                let colour = COLOURS[k % COLOURS.len()];
                let pts = |ys: &[f64]| c.steps.iter().zip(ys).filter(|(_, y)| **y > 0.0).map(|(s, y)| (*s as f64, *y)).collect::<Vec<_>>();
                if let Ok(a) = chart.draw_series(LineSeries::new(pts(&c.native_vs_engine), colour.stroke_width(3))) {
                    a.label(label.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3)));
                }
                chart.draw_series(LineSeries::new(pts(&c.floor), colour.stroke_width(1))).ok();
            }
            chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).position(SeriesLabelPosition::UpperLeft).draw().ok();
        }
        root.present().ok();
    }
    svg
}

/// rho(y) at four phases, native and engine means with +-2 SE bands.
pub fn density_overlay(
    native: &crate::xcheck::statistics::Ensemble,
    engine: &crate::xcheck::statistics::Ensemble,
    bin: f64,
    engine_name: &str,
) -> String {
    // Without a font the text is left out (ready() has said why).
    ready().ok();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH_PX, 700)).into_drawing_area();
        root.fill(&WHITE).ok();
        let (phases, bins) = native.density_bins;
        let panels = root.split_evenly((2, 2));
        for (panel, p) in panels.iter().zip((0..phases).step_by((phases / 4).max(1))) {
            let at = |e: &crate::xcheck::statistics::Ensemble, b: usize| e.density[p * bins + b];
            let top = (0..bins).flat_map(|b| [at(native, b).mean, at(engine, b).mean]).filter(|v| v.is_finite()).fold(0.0, f64::max);
            let Ok(mut chart) = ChartBuilder::on(panel)
                .caption(format!("phase {p}/{phases}: native (blue) and {engine_name} (red), +-2 SE"), ("sans-serif", 16))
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
                    .chain((0..bins).rev().map(|b| ((b as f64 + 0.5) * bin, at(e, b).mean - 2.0 * at(e, b).se)))
                    .filter(|(_, y)| y.is_finite())
                    .collect();
                chart.draw_series(std::iter::once(Polygon::new(band, colour.mix(0.2).filled()))).ok();
                chart
                    .draw_series(LineSeries::new(
                        (0..bins).map(|b| ((b as f64 + 0.5) * bin, at(e, b).mean)).filter(|(_, y)| y.is_finite()),
                        colour.stroke_width(2),
                    ))
                    .ok();
            }
        }
        root.present().ok();
    }
    svg
}
