//! PNG figures rendered on the CPU: 2x2 log-density panels with one colour bar, and line
//! plots with axes, legends and reference lines. `plotters` draws into an RGB buffer
//! (bitmap backend, font from `epaint_default_fonts`, so no system fonts are needed) and
//! the `png` crate writes the file.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use super::projection::ProjectedMap;
use super::study::StudyError;

/// Font family name registered for all text.
const FONT: &str = "sans-serif";

fn init_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // Hack has Greek letters (delta, Sigma) and the minus sign.
        let _ = plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            epaint_default_fonts::HACK_REGULAR,
        );
    });
}

fn plot_err<E: std::fmt::Debug>(e: E) -> StudyError {
    StudyError::Plot(format!("{e:?}"))
}

/// Writes an RGB8 buffer as PNG.
pub fn save_png(rgb: &[u8], w: u32, h: u32, path: &Path) -> Result<(), StudyError> {
    let io = |e: std::io::Error| StudyError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(plot_err)?;
    writer.write_image_data(rgb).map_err(plot_err)?;
    writer.finish().map_err(plot_err)?;
    Ok(())
}

/// Renders with `draw` into a white `w x h` canvas and saves it as PNG.
pub fn render_png(
    w: u32,
    h: u32,
    path: &Path,
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), StudyError>,
) -> Result<(), StudyError> {
    init_fonts();
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        draw(&root)?;
        root.present().map_err(plot_err)?;
    }
    save_png(&buf, w, h, path)
}

fn colormap(t: f64) -> RGBColor {
    let c = colorous::INFERNO.eval_continuous(t.clamp(0.0, 1.0));
    RGBColor(c.r, c.g, c.b)
}

/// One panel of a density figure.
pub struct DensityPanel<'a> {
    /// The map.
    pub map: &'a ProjectedMap,
    /// Caption, e.g. "δ = 0.1 (a)".
    pub label: String,
}

/// A 2x2 (or fewer) figure of face-on log10 surface density maps on one colour scale
/// `[log_min, log_max]`, cropped to `|x|, |y| <= show`, with a colour bar.
pub fn density_figure(
    panels: &[DensityPanel<'_>],
    title: &str,
    show: f64,
    log_min: f64,
    log_max: f64,
    path: &Path,
) -> Result<(), StudyError> {
    render_png(1180, 1080, path, |root| {
        let root = root
            .titled(title, (FONT, title_font_px(title, 1180, 22.0)).into_font())
            .map_err(plot_err)?;
        let (left, right) = root.split_horizontally(1040);
        // One run fills the figure; two to four share a 2x2 grid (δ = 0.1 (a) … 0.8 (d));
        // more (the δ map) a 3x3 one.
        let grid = match panels.len() {
            1 => (1, 1),
            2..=4 => (2, 2),
            _ => (3, 3),
        };
        let areas = left.split_evenly(grid);
        for (area, panel) in areas.iter().zip(panels) {
            let m = panel.map;
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.label, (FONT, 24).into_font())
                .margin(10)
                .x_label_area_size(45)
                .y_label_area_size(55)
                .build_cartesian_2d(-show..show, -show..show)
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("x - x_cm")
                .y_desc("y - y_cm")
                .label_style((FONT, 15).into_font())
                .axis_desc_style((FONT, 17).into_font())
                .x_labels(7)
                .y_labels(7)
                .draw()
                .map_err(plot_err)?;
            let px = m.pixel_size();
            let n = m.n;
            let floor_colour = colormap(0.0);
            let span = (log_max - log_min).max(1e-12);
            let rects = (0..n * n).filter_map(|k| {
                let (ix, iy) = (k % n, k / n);
                let x0 = -m.half_width + ix as f64 * px;
                let y0 = -m.half_width + iy as f64 * px;
                if x0 + px < -show || x0 > show || y0 + px < -show || y0 > show {
                    return None;
                }
                let s = m.data[k] as f64;
                let c = if s > 0.0 {
                    colormap((s.log10() - log_min) / span)
                } else {
                    floor_colour
                };
                let clip = |v: f64| v.clamp(-show, show);
                Some(Rectangle::new(
                    [(clip(x0), clip(y0)), (clip(x0 + px), clip(y0 + px))],
                    c.filled(),
                ))
            });
            chart.draw_series(rects).map_err(plot_err)?;
        }
        // Colour bar.
        let mut bar = ChartBuilder::on(&right)
            .margin_top(60)
            .margin_bottom(60)
            .margin_right(10)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..1.0, log_min..log_max)
            .map_err(plot_err)?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc("log10 Σ (mass / area)")
            .label_style((FONT, 15).into_font())
            .axis_desc_style((FONT, 17).into_font())
            .draw()
            .map_err(plot_err)?;
        let steps = 256;
        bar.draw_series((0..steps).map(|i| {
            let a = log_min + (log_max - log_min) * i as f64 / steps as f64;
            let b = log_min + (log_max - log_min) * (i + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                colormap((i as f64 + 0.5) / steps as f64).filled(),
            )
        }))
        .map_err(plot_err)?;
        Ok(())
    })
}

/// One line of a line plot.
pub struct Series {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub colour: RGBColor,
    /// Dashed (reference lines such as noise floors).
    pub dashed: bool,
}

/// A line plot.
pub struct LinePlot {
    /// Caption.
    pub title: String,
    /// x axis description.
    pub x_label: String,
    /// y axis description.
    pub y_label: String,
    /// Plot log10(y) (the axis description should say so).
    pub log_y: bool,
    /// The lines.
    pub series: Vec<Series>,
}

/// Distinct colours for up to 8 lines (colour-blind friendly Okabe-Ito order).
pub fn palette(i: usize) -> RGBColor {
    const P: [(u8, u8, u8); 8] = [
        (0, 114, 178),
        (230, 159, 0),
        (0, 158, 115),
        (204, 121, 167),
        (213, 94, 0),
        (86, 180, 233),
        (120, 120, 120),
        (0, 0, 0),
    ];
    let c = P[i % P.len()];
    RGBColor(c.0, c.1, c.2)
}

/// An axis label without a trailing `.0` on whole numbers (`48000`, not `48000.0`), so
/// six labels fit a panel a third of a figure wide.
fn compact_label(v: f64) -> String {
    if v.abs() >= 100.0 {
        return format!("{v:.0}");
    }
    // Three decimals at most (tick values like 0.6000000000000001), trailing zeros cut.
    let t = format!("{v:.3}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" { "0".into() } else { t.into() }
}

/// Draws a line plot into `area`.
pub fn draw_line_plot(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    plot: &LinePlot,
) -> Result<(), StudyError> {
    let tf = |y: f64| if plot.log_y { y.max(1e-30).log10() } else { y };
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for s in &plot.series {
        for &(x, y) in &s.points {
            if !(x.is_finite() && y.is_finite()) || (plot.log_y && y <= 0.0) {
                continue;
            }
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(tf(y));
            y1 = y1.max(tf(y));
        }
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if x1 - x0 < 1e-12 {
        x1 = x0 + 1.0;
    }
    // Room above the data for the legend.
    let pad = ((y1 - y0) * 0.06).max(1e-9);
    let (y0, y1) = (y0 - pad, y1 + 5.0 * pad);
    let mut chart = ChartBuilder::on(area)
        .caption(
            &plot.title,
            (
                FONT,
                title_font_px(&plot.title, area.dim_in_pixel().0, 20.0),
            )
                .into_font(),
        )
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(210, 210, 210))
        .x_labels(6)
        .x_label_formatter(&|v| compact_label(*v))
        .x_desc(&plot.x_label)
        .y_desc(&plot.y_label)
        .label_style((FONT, 15).into_font())
        .axis_desc_style((FONT, 17).into_font())
        .draw()
        .map_err(plot_err)?;
    let mut labelled = false;
    for s in &plot.series {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!plot.log_y || *y > 0.0))
            .map(|&(x, y)| (x, tf(y)))
            .collect();
        let style = s.colour.stroke_width(2);
        let colour = s.colour;
        let anno = if s.dashed {
            chart
                .draw_series(DashedLineSeries::new(pts, 8, 6, style))
                .map_err(plot_err)?
        } else {
            // Two-point segments, not one polyline: plotters joins a wide polyline's
            // segments with unlimited miters, so a one-sample spike (a soak's VmRSS
            // jumping 3 MiB and back) drew a needle far past the axes and the title.
            chart
                .draw_series(
                    pts.windows(2)
                        .map(|w| PathElement::new(vec![w[0], w[1]], style)),
                )
                .map_err(plot_err)?
        };
        if !s.label.is_empty() {
            labelled = true;
            anno.label(&s.label).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(2))
            });
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 15).into_font())
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(plot_err)?;
    }
    Ok(())
}

/// One line plot as a PNG.
pub fn line_plot(plot: &LinePlot, path: &Path) -> Result<(), StudyError> {
    render_png(900, 600, path, |root| draw_line_plot(root, plot))
}

/// The largest font size (pixels, at most `max_px`) at which `title` fits in `width_px`:
/// the figures' font is monospace, a glyph about 0.6 of the size wide; a long run label
/// shrinks instead of being cut at both edges.
fn title_font_px(title: &str, width_px: u32, max_px: f64) -> f64 {
    let chars = title.chars().count().max(1) as f64;
    (0.95 * width_px as f64 / (0.6 * chars)).clamp(10.0, max_px)
}

/// Several line plots in a grid (rows x cols) under one title, as a PNG.
pub fn line_plot_grid(
    plots: &[LinePlot],
    rows: usize,
    cols: usize,
    title: &str,
    path: &Path,
) -> Result<(), StudyError> {
    render_png(560 * cols as u32, 420 * rows as u32 + 40, path, |root| {
        let root = root
            .titled(
                title,
                (FONT, title_font_px(title, 560 * cols as u32, 24.0)).into_font(),
            )
            .map_err(plot_err)?;
        for (area, p) in root.split_evenly((rows, cols)).iter().zip(plots) {
            draw_line_plot(area, p)?;
        }
        Ok(())
    })
}
