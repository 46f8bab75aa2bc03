//! Figures: the bed at its dumped phases (like the paper's Fig. 1), the surface
//! profile h(x) with the fitted wave (SVG), and the line charts of reports (PNG).
//!
//! Text needs a font: plotters lays text out with a TrueType font registered at
//! run time, `VIBROBED_FONT` or DejaVu Sans from the system (Debian's
//! fonts-dejavu-core). Without one, figures are skipped with a warning.

use crate::observe::surface::Wave;
use crate::physics::state::Snapshot;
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
            .ok_or_else(|| {
                format!(
                    "no TrueType font found (looked in {}); set VIBROBED_FONT to a .ttf file",
                    FONT_PATHS.join(", ")
                )
            })?;
        let bytes =
            std::fs::read(&path).map_err(|e| format!("cannot read the font {}: {e}", path.display()))?;
        // plotters keeps fonts for the life of the process.
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        for style in [FontStyle::Normal, FontStyle::Bold] {
            plotters::style::register_font("sans-serif", style, bytes)
                .map_err(|_| format!("{} is not a TrueType font", path.display()))?;
        }
        Ok(())
    })
    .clone()
}

/// Draw into a PNG file.
pub fn png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend, Shift>),
) -> anyhow::Result<()> {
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
    /// A line with a marker at each of its points, so a reader sees where the
    /// measurements are.
    pub marked: bool,
}

/// The span of the series' y values (error bars included) padded by a tenth of
/// itself, for a chart whose axis should fit its data; (0, 1) when there is none.
pub fn y_span(series: &[Series]) -> (f64, f64) {
    padded(series.iter().flat_map(|s| s.points.iter()).flat_map(|p| [p.1 - p.2, p.1 + p.2]))
}

/// The same for the series' x values.
pub fn x_span(series: &[Series]) -> (f64, f64) {
    padded(series.iter().flat_map(|s| s.points.iter().map(|p| p.0)))
}

fn padded(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    // One value (or all alike): a tenth of its size either side, not a sliver.
    let scale = hi.abs().max(lo.abs()).max(1.0);
    let pad = if hi - lo > 1e-9 * scale { 0.1 * (hi - lo) } else { 0.1 * scale };
    (lo - pad, hi + pad)
}

/// Width of the legend strip right of a chart: its longest label, within a share of the area.
fn legend_width(series: &[Series], area_width: u32) -> u32 {
    let longest = series.iter().map(|s| s.label.chars().count()).max().unwrap_or(0) as u32;
    if longest == 0 { 0 } else { (longest * 7 + 45).min(area_width * 2 / 5) }
}

/// An x-y chart of series, with its legend in a strip to the right, where it
/// cannot cover the data.
pub fn xy_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    axes: (&str, &str),
    x: (f64, f64),
    y: (f64, f64),
    series: &[Series],
) {
    let (chart_area, legend_area) =
        area.split_horizontally(area.dim_in_pixel().0 - legend_width(series, area.dim_in_pixel().0));
    let Ok(mut chart) = ChartBuilder::on(&chart_area)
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
        if s.line {
            let style = if s.thin { c.stroke_width(1) } else { c.stroke_width(2) };
            chart.draw_series(LineSeries::new(s.points.iter().map(|p| (p.0, p.1)), style)).ok();
        } else {
            chart
                .draw_series(
                    s.points.iter().map(|p| {
                        PathElement::new(vec![(p.0, p.1 - p.2), (p.0, p.1 + p.2)], c.stroke_width(1))
                    }),
                )
                .ok();
        }
        if !s.line || s.marked {
            chart.draw_series(s.points.iter().map(|p| Circle::new((p.0, p.1), 4, c.filled()))).ok();
        }
    }
    // An unlabelled series (a confidence band) stays out of the legend.
    let font = ("sans-serif", 13).into_font();
    for (row, s) in series.iter().filter(|s| !s.label.is_empty()).enumerate() {
        let y = 50 + 18 * row as i32;
        let c = s.colour;
        let width = if s.line && s.thin { 1 } else { 3 };
        if s.line {
            legend_area.draw(&PathElement::new(vec![(4, y), (26, y)], c.stroke_width(width))).ok();
        }
        if !s.line || s.marked {
            legend_area.draw(&Circle::new((15, y), 4, c.filled())).ok();
        }
        legend_area.draw(&Text::new(s.label.clone(), (32, y - 7), font.clone())).ok();
    }
}

const PANEL_H: u32 = 150;
/// Width of every SVG figure, in pixels.
pub const WIDTH_PX: u32 = 1200;

/// Size of the bed figure for this many frames.
pub fn bed_size(frames: usize) -> (u32, u32) {
    (WIDTH_PX, PANEL_H * frames as u32 + 40)
}

/// The bed figure as SVG.
pub fn bed_snapshots(frames: &[Snapshot], width: f64, bottom_at: &dyn Fn(f64) -> f64, title: &str) -> String {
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
pub fn draw_bed<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    frames: &[Snapshot],
    width: f64,
    bottom_at: &dyn Fn(f64) -> f64,
    title: &str,
) {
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
            chart.draw_series(f.x.iter().map(|p| Circle::new((p.x, p.y), r, BLUE.mix(0.7).filled()))).ok();
            chart.draw_series(LineSeries::new([(0.0, bottom), (width, bottom)], BLACK.stroke_width(2))).ok();
        }
    }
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
    // Without a font the text is left out (ready() has said why).
    ready().ok();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH_PX, 400)).into_drawing_area();
        root.fill(&WHITE).ok();
        let all = last.iter().chain(previous.unwrap_or(&[]));
        let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &h| (lo.min(h), hi.max(h)));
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
            chart.configure_mesh().x_desc("x / d").y_desc("h / d").draw().ok();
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

const COLOURS: [RGBColor; 6] = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];

/// The k-th colour of the figures' palette.
pub fn palette(k: usize) -> RGBColor {
    COLOURS[k % COLOURS.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(points: Vec<(f64, f64, f64)>) -> Vec<Series> {
        vec![Series {
            label: "s".into(),
            colour: palette(0),
            points,
            line: false,
            thin: false,
            marked: false,
        }]
    }

    #[test]
    fn spans_fit_the_data_with_a_tenth_either_side() {
        let s = series(vec![(1.0, -5.0, 0.5), (3.0, -2.0, 0.0), (f64::NAN, f64::INFINITY, 0.0)]);
        let (x, y) = (x_span(&s), y_span(&s));
        assert!((x.0 - 0.8).abs() < 1e-12 && (x.1 - 3.2).abs() < 1e-12, "{x:?}");
        assert!((y.0 + 5.85).abs() < 1e-12 && (y.1 + 1.65).abs() < 1e-12, "{y:?}");
        // One point is shown with room around it; no point gives the unit span.
        let one = x_span(&series(vec![(100.0, 1.0, 0.0)]));
        assert!((one.0 - 90.0).abs() < 1e-9 && (one.1 - 110.0).abs() < 1e-9, "{one:?}");
        assert_eq!(x_span(&series(vec![])), (0.0, 1.0));
    }
}
