//! The paper's four-panel figure: angles, torques, damping, stiffness; adaptive and non-adaptive
//! side by side; mode phases shaded.

use std::path::Path;

use plotters::prelude::*;

use super::scenario::{Run, Scenario};
use crate::plot::{Panel, Series};

/// Shading colours of the phases, in order.
const PHASE_COLOURS: [RGBColor; 4] = [
    RGBColor(80, 120, 230),
    RGBColor(240, 150, 40),
    RGBColor(230, 210, 40),
    RGBColor(60, 180, 90),
];

/// Writes `path` (PNG). `adaptive` and `fixed` are runs of `scenario`.
pub fn figure(
    path: &Path,
    scenario: &Scenario,
    adaptive: &Run,
    fixed: &Run,
    k_t: f64,
    rho: f64,
) -> Result<(), String> {
    let shading: Vec<(f64, f64, RGBColor)> = if scenario.phases.len() > 1 {
        scenario
            .phases
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let end = scenario
                    .phases
                    .get(i + 1)
                    .map_or(scenario.duration, |n| n.start);
                (p.start, end, PHASE_COLOURS[i % 4])
            })
            .collect()
    } else {
        Vec::new()
    };
    let mut left = Vec::new();
    let mut right = Vec::new();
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
                    ("θ_H".into(), RED, col_series(&|k| run.w[k][0])),
                    ("θ_A".into(), BLUE, col_series(&|k| run.w[k][2])),
                    ("θ_S".into(), BLACK, col_series(&|k| run.x[k][2])),
                ],
            ),
            (
                "(B) torques",
                "N·m",
                vec![
                    ("τ_H".into(), RED, col_series(&|k| tq[k][0])),
                    ("τ_A".into(), BLUE, col_series(&|k| tq[k][1])),
                    ("τ_T".into(), BLACK, col_series(&|k| tq[k][2])),
                ],
            ),
            (
                "(C) damping",
                "N·m·s/rad",
                vec![
                    ("B_H".into(), RED, col_series(&|k| run.x[k][4])),
                    ("B_A".into(), BLUE, col_series(&|k| run.x[k][6])),
                ],
            ),
            (
                "(D) stiffness",
                "N·m/rad",
                vec![
                    ("K_H".into(), RED, col_series(&|k| run.x[k][5])),
                    ("K_A".into(), BLUE, col_series(&|k| run.x[k][7])),
                ],
            ),
        ];
        for (caption, unit, series) in rows {
            let panel = Panel {
                caption: caption.into(),
                unit,
                series,
                shading: shading.clone(),
                markers: Vec::new(),
            };
            if col == 0 {
                left.push(panel);
            } else {
                right.push(panel);
            }
        }
    }
    let panels = left
        .into_iter()
        .zip(right)
        .flat_map(|(a, b)| [a, b])
        .collect();
    let t_end = adaptive.t.last().copied().unwrap_or(1.0);
    crate::plot::figure(
        path,
        (1500, 1500),
        &format!(
            "{}: adaptive (left) and non-adaptive (right)",
            scenario.name
        ),
        2,
        panels,
        t_end,
    )
}
