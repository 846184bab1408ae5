//! The paper's four-panel figure: angles, torques, damping, stiffness; adaptive and non-adaptive
//! side by side; mode phases shaded.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::FontStyle;

use super::scenario::{Run, Scenario};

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

/// Shading colours of the phases, in order.
const PHASE_COLOURS: [RGBColor; 4] = [
    RGBColor(80, 120, 230),
    RGBColor(240, 150, 40),
    RGBColor(230, 210, 40),
    RGBColor(60, 180, 90),
];

type Series<'a> = (&'a str, RGBColor, Vec<(f64, f64)>);

/// Writes `path` (PNG). `adaptive` and `fixed` are runs of `scenario`.
pub fn figure(
    path: &Path,
    scenario: &Scenario,
    adaptive: &Run,
    fixed: &Run,
    k_t: f64,
    rho: f64,
) -> Result<(), String> {
    register_font();
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let root = BitMapBackend::new(path, (1500, 1500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (title, body) = root.split_vertically(40);
    title
        .titled(
            &format!(
                "{}: adaptive (left) and non-adaptive (right)",
                scenario.name
            ),
            ("sans-serif", 22),
        )
        .map_err(|e| err(&e))?;
    let panels = body.split_evenly((4, 2));
    for (col, run) in [adaptive, fixed].into_iter().enumerate() {
        let tq: Vec<[f64; 3]> = (0..run.t.len()).map(|k| run.torques(k, k_t, rho)).collect();
        let col_series = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
            (0..run.t.len()).map(|k| (run.t[k], f(k))).collect()
        };
        let rows: [(&str, &str, Vec<Series>); 4] = [
            (
                "(A) angles",
                "rad",
                vec![
                    ("θ_H", RED, col_series(&|k| run.w[k][0])),
                    ("θ_A", BLUE, col_series(&|k| run.w[k][2])),
                    ("θ_S", BLACK, col_series(&|k| run.x[k][2])),
                ],
            ),
            (
                "(B) torques",
                "N·m",
                vec![
                    ("τ_H", RED, col_series(&|k| tq[k][0])),
                    ("τ_A", BLUE, col_series(&|k| tq[k][1])),
                    ("τ_T", BLACK, col_series(&|k| tq[k][2])),
                ],
            ),
            (
                "(C) damping",
                "N·m·s/rad",
                vec![
                    ("B_H", RED, col_series(&|k| run.x[k][4])),
                    ("B_A", BLUE, col_series(&|k| run.x[k][6])),
                ],
            ),
            (
                "(D) stiffness",
                "N·m/rad",
                vec![
                    ("K_H", RED, col_series(&|k| run.x[k][5])),
                    ("K_A", BLUE, col_series(&|k| run.x[k][7])),
                ],
            ),
        ];
        for (row, (caption, unit, mut series)) in rows.into_iter().enumerate() {
            let area = &panels[row * 2 + col];
            let (lo, hi) = bounds(&series);
            let t_end = run.t.last().copied().unwrap_or(1.0).max(1e-3);
            let mut chart = ChartBuilder::on(area)
                .caption(caption, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..t_end, lo..hi)
                .map_err(|e| err(&e))?;
            chart
                .configure_mesh()
                .x_desc("t [s]")
                .y_desc(unit)
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(|e| err(&e))?;
            if scenario.phases.len() > 1 {
                for (i, p) in scenario.phases.iter().enumerate() {
                    let end = scenario
                        .phases
                        .get(i + 1)
                        .map_or(scenario.duration, |n| n.start);
                    let c = PHASE_COLOURS[i % 4];
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(p.start, lo), (end, hi)],
                            c.mix(0.15).filled(),
                        )))
                        .map_err(|e| err(&e))?;
                }
            }
            for (name, colour, points) in series.drain(..) {
                chart
                    .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                    .map_err(|e| err(&e))?
                    .label(name)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()
                .map_err(|e| err(&e))?;
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// A y-range that holds every series, with a margin.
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
