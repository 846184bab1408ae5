//! What the standard examples write and print: a CSV per run, a figure of states, inputs and
//! optimality error, and a one-line summary per run.

use std::path::Path;

use cgmres::sim::Log;
use cgmres::Solver;

use crate::plot::{figure, Panel, Series, PALETTE};

/// One closed-loop run to report: its label (also the CSV's name) and log.
pub struct Labelled<'a> {
    /// Short name, used in file names and legends.
    pub label: &'a str,
    /// The run.
    pub log: &'a Log,
}

/// Median, 99th percentile and maximum of the update times of a log, in µs.
pub fn update_times(log: &Log) -> (f64, f64, f64) {
    let mut v: Vec<f64> = log.update_time.iter().map(|s| s * 1e6).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99), v[v.len() - 1])
}

/// Prints a summary line of a run: final state, peak |u|, error and update times.
pub fn print_summary(run: &Labelled<'_>) {
    let log = run.log;
    let n = log.len();
    let (med, p99, max) = update_times(log);
    let umax = log.u.iter().fold(0.0f64, |m, u| m.max(u.abs()));
    let emax = log.error.iter().cloned().fold(0.0, f64::max);
    let elast = log.error.last().copied().unwrap_or(f64::NAN);
    let last = if n > 0 { log.state(n - 1) } else { &[] };
    println!(
        "{:<24} {} steps, x(end) = {:?}, max |u| = {umax:.3}, max ‖F‖ = {emax:.2e}, ‖F‖(end) = {elast:.2e}, update median {med:.1} µs (p99 {p99:.1}, max {max:.1})",
        run.label,
        n,
        last.iter().map(|v| (v * 1e4).round() / 1e4).collect::<Vec<_>>(),
    );
    if let Some((t, e)) = &log.failure {
        println!("{:<24} stopped at t = {t:.3}: {e}", "");
    }
}

/// The colour of reference lines: bounds, setpoints, references.
pub const REFERENCE: plotters::style::RGBColor = plotters::style::RGBColor(150, 150, 150);

/// A curve of a log: `value(k)` at row k.
pub fn curve(
    log: &Log,
    name: &str,
    colour: plotters::style::RGBColor,
    value: impl Fn(usize) -> f64,
) -> Series {
    let pts = (0..log.len()).map(|k| (log.t[k], value(k))).collect();
    (name.to_string(), colour, pts)
}

/// A horizontal reference line at `value` over [0, t_end] (a bound, a setpoint).
pub fn level(name: &str, value: f64, t_end: f64) -> Series {
    (
        name.to_string(),
        REFERENCE,
        vec![(0.0, value), (t_end, value)],
    )
}

/// The finite bounds of a problem's inputs, as `Ocp::input_bounds` gives them.
pub fn input_bounds<O: cgmres::Ocp>(model: &O) -> Vec<(f64, f64)> {
    (0..model.dims().nu)
        .map(|k| model.input_bounds(k))
        .collect()
}

/// The panel of a run's optimality error, log10 ‖F‖.
pub fn error_panel<'a>(run: &Labelled<'_>) -> Panel<'a> {
    let log = run.log;
    Panel {
        caption: format!("{}: optimality error", run.label),
        unit: "log10 ‖F‖",
        series: vec![curve(log, "log10 ‖F‖", PALETTE[0], |k| {
            log.error[k].max(1e-16).log10()
        })],
        shading: Vec::new(),
        markers: Vec::new(),
    }
}

/// Writes `<label>.csv` for every run into `dir` (created if needed).
pub fn write_csvs(dir: &Path, runs: &[Labelled<'_>]) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    for run in runs {
        let path = dir.join(format!("{}.csv", run.label));
        run.log.save_csv(&path).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Writes `<label>.csv` for every run and `<name>.png`: one column per run, rows for the states
/// (named `states`), the inputs (`inputs`, with their finite `bounds` as grey lines) and
/// log10 ‖F‖.
pub fn write(
    dir: &Path,
    name: &str,
    title: &str,
    runs: &[Labelled<'_>],
    states: &[&str],
    inputs: &[&str],
    bounds: &[(f64, f64)],
) -> Result<(), String> {
    write_csvs(dir, runs)?;
    let t_end = runs
        .iter()
        .filter_map(|r| r.log.t.last().copied())
        .fold(0.0, f64::max);
    let series = |log: &Log, names: &[&str], value: &dyn Fn(usize, usize) -> f64| {
        names
            .iter()
            .enumerate()
            .map(|(j, n)| {
                let pts = (0..log.len()).map(|k| (log.t[k], value(k, j))).collect();
                (n.to_string(), PALETTE[j % PALETTE.len()], pts)
            })
            .collect::<Vec<Series>>()
    };
    let mut rows: [Vec<Panel>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    for run in runs {
        let log = run.log;
        rows[0].push(Panel {
            caption: format!("{}: states", run.label),
            unit: "",
            series: series(log, states, &|k, j| log.state(k)[j]),
            shading: Vec::new(),
            markers: Vec::new(),
        });
        let mut input_series = series(log, inputs, &|k, j| log.input(k)[j]);
        let mut drawn: Vec<f64> = Vec::new();
        for &(lo, hi) in bounds {
            for b in [lo, hi].into_iter().filter(|b| b.is_finite()) {
                if !drawn.contains(&b) {
                    let name = if drawn.is_empty() { "bounds" } else { "" };
                    drawn.push(b);
                    input_series.push(level(name, b, t_end));
                }
            }
        }
        rows[1].push(Panel {
            caption: format!("{}: inputs", run.label),
            unit: "",
            series: input_series,
            shading: Vec::new(),
            markers: Vec::new(),
        });
        rows[2].push(error_panel(run));
    }
    let panels = rows.into_iter().flatten().collect();
    let cols = runs.len().max(1);
    figure(
        &dir.join(format!("{name}.png")),
        (700 * cols as u32, 1200),
        title,
        cols,
        panels,
        t_end,
    )
}

/// The exit code of an example: 0 when every claim holds, 1 when one fails, 2 on an error.
pub fn exit_code(outcome: Result<bool, String>) -> std::process::ExitCode {
    match outcome {
        Ok(true) => std::process::ExitCode::SUCCESS,
        Ok(false) => std::process::ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::from(2)
        }
    }
}

/// Prints a claim with its measured value and whether it holds; returns whether it does.
pub fn claim(what: &str, measured: f64, holds: bool) -> bool {
    println!(
        "  claim: {what}: measured {measured:.3e}: {}",
        if holds { "holds" } else { "FAILS" }
    );
    holds
}

/// Multiple shooting on `model` in closed loop for `duration` seconds, with the model itself as
/// the plant (RK4 × 10 per sample), from the zero-horizon solution at (0, x0) with every input
/// `guess`; `dummies` says how the dummy inputs are found. The closed loop the hexacopter,
/// mobile robot and pendubot examples write out, for the tests of their claims and the latency
/// benchmark.
pub fn multiple_shooting_run<O: cgmres::Ocp + Clone>(
    model: &O,
    settings: cgmres::Settings,
    dummies: cgmres::Dummies,
    x0: &[f64],
    guess: &[f64],
    duration: f64,
) -> Result<Log, String> {
    let e = |e: cgmres::Error| e.to_string();
    let mut solver = cgmres::MultipleShooting::new(model.clone(), settings).map_err(e)?;
    solver.set_dummies(dummies);
    let init = solver
        .init_zero_horizon(0.0, x0, guess, &cgmres::InitSettings::default())
        .map_err(e)?;
    if !init.converged {
        return Err(format!(
            "the zero-horizon initialisation did not converge: {init:?}"
        ));
    }
    let config = cgmres::sim::ClosedLoop {
        duration,
        plant_substeps: 10,
        ..cgmres::sim::ClosedLoop::default()
    };
    let plant = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| model.f(t, x, u, &[], dx);
    Ok(cgmres::sim::simulate(
        &mut solver,
        plant,
        0.0,
        x0,
        &config,
        |_, _, _| {},
    ))
}
