//! Figures: panels of time series drawn with plotters into a PNG, with the bundled DejaVu Sans.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

static FONT: Once = Once::new();

/// Registers the bundled DejaVu Sans as "sans-serif" (the bitmap backend has no system fonts).
fn register_font() {
    FONT.call_once(|| {
        // The bytes are a valid TTF shipped by the `dejavu` crate.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// One named curve: (label, colour, points (t, y)).
pub type Series = (String, RGBColor, Vec<(f64, f64)>);

/// One chart: a caption, the y unit, its curves and shaded time intervals (start, end, colour).
pub struct Panel<'a> {
    /// The chart's caption.
    pub caption: String,
    /// The y axis' unit.
    pub unit: &'a str,
    /// The curves.
    pub series: Vec<Series>,
    /// Shaded intervals of t.
    pub shading: Vec<(f64, f64, RGBColor)>,
    /// Points drawn as circles (for values known at a few times only).
    pub markers: Vec<Series>,
}

/// Colours for up to twelve curves of a panel (the hexacopter's states).
pub const PALETTE: [RGBColor; 12] = [
    RGBColor(200, 40, 40),
    RGBColor(40, 80, 200),
    RGBColor(20, 20, 20),
    RGBColor(40, 160, 70),
    RGBColor(230, 140, 20),
    RGBColor(140, 60, 180),
    RGBColor(20, 160, 170),
    RGBColor(150, 110, 60),
    RGBColor(230, 90, 170),
    RGBColor(130, 130, 130),
    RGBColor(160, 160, 20),
    RGBColor(0, 0, 120),
];

/// Writes `path` (PNG, `size` pixels): `title` above `panels` laid out row-major in `cols`
/// columns, every chart over t ∈ [0, t_end].
pub fn figure(
    path: &Path,
    size: (u32, u32),
    title: &str,
    cols: usize,
    panels: Vec<Panel<'_>>,
    t_end: f64,
) -> Result<(), String> {
    register_font();
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (head, body) = root.split_vertically(40);
    // The title at 22 px, or smaller until it fits the width.
    let mut px = 22.0;
    while px > 10.0 {
        let style: TextStyle = ("sans-serif", px).into();
        let (w, _) = head
            .estimate_text_size(title, &style)
            .map_err(|e| err(&e))?;
        if w + 20 <= size.0 {
            break;
        }
        px -= 1.0;
    }
    head.titled(title, ("sans-serif", px))
        .map_err(|e| err(&e))?;
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols).max(1);
    let areas = body.split_evenly((rows, cols));
    for (panel, area) in panels.into_iter().zip(&areas) {
        draw(area, panel, t_end.max(1e-3)).map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

fn draw<'a>(
    area: &DrawingArea<BitMapBackend<'a>, Shift>,
    panel: Panel<'_>,
    t_end: f64,
) -> Result<(), Box<dyn std::error::Error + 'a>> {
    let all: Vec<Series> = panel.series.iter().chain(&panel.markers).cloned().collect();
    let (lo, hi) = bounds(&all);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.caption, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(panel.unit)
        .label_style(("sans-serif", 13))
        .draw()?;
    for (start, end, c) in panel.shading {
        chart.draw_series(std::iter::once(Rectangle::new(
            [(start, lo), (end, hi)],
            c.mix(0.15).filled(),
        )))?;
    }
    // A series named "" is drawn without a legend entry (the second of a pair of bounds).
    for (name, colour, points) in panel.series {
        let drawn = chart.draw_series(LineSeries::new(points, colour.stroke_width(2)))?;
        if !name.is_empty() {
            drawn.label(name).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        }
    }
    for (name, colour, points) in panel.markers {
        chart
            .draw_series(
                points
                    .into_iter()
                    .map(move |p| Circle::new(p, 5, colour.stroke_width(2))),
            )?
            .label(name)
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, colour.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

/// A y-range that holds every finite point of every series, with a margin.
fn bounds(series: &[Series]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (_, _, pts) in series {
        for &(_, y) in pts {
            if y.is_finite() {
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-3);
    (lo - pad, hi + pad)
}

/// Writes `path` (PNG): a trajectory in the plane with circular obstacles (x, y, r), equal
/// scales on both axes.
pub fn plane_figure(
    path: &Path,
    title: &str,
    trajectory: &[(f64, f64)],
    circles: &[(f64, f64, f64)],
) -> Result<(), String> {
    register_font();
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let root = BitMapBackend::new(path, (1400, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let finite = trajectory
        .iter()
        .filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for &(x, y) in finite.clone() {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    for &(x, y, r) in circles {
        (x0, x1, y0, y1) = (x0.min(x - r), x1.max(x + r), y0.min(y - r), y1.max(y + r));
    }
    // Equal scales: widen the narrower range to the plot's aspect ratio.
    let (w, h) = ((x1 - x0).max(1e-3) * 1.1, (y1 - y0).max(1e-3) * 1.1);
    let aspect = 1300.0 / 480.0;
    let (w, h) = if w / h > aspect {
        (w, w / aspect)
    } else {
        (h * aspect, h)
    };
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(cx - w / 2.0..cx + w / 2.0, cy - h / 2.0..cy + h / 2.0)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("x₀")
        .y_desc("x₁")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|e| err(&e))?;
    for &(x, y, r) in circles {
        let ring: Vec<(f64, f64)> = (0..=120)
            .map(|k| {
                let a = k as f64 / 120.0 * std::f64::consts::TAU;
                (x + r * a.cos(), y + r * a.sin())
            })
            .collect();
        chart
            .draw_series(std::iter::once(Polygon::new(
                ring,
                PALETTE[0].mix(0.25).filled(),
            )))
            .map_err(|e| err(&e))?;
    }
    chart
        .draw_series(LineSeries::new(finite.copied(), PALETTE[1].stroke_width(2)))
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
