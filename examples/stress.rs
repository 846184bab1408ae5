//! The stress suite: every standard fault under every way of imposing the bounds, in both
//! solvers, with bounded recovery on. Writes `summary.csv`, one CSV per run and `stress.png`
//! (‖F‖ around each event), prints the summary table, and exits with 1 unless every run meets
//! the acceptance criteria.
//!
//! Run: `cargo run --release --example stress -- --help`.

use std::path::PathBuf;
use std::process::ExitCode;

use cgmres_examples::report::exit_code;
use cgmres_examples::stress::{self, Outcome};
use clap::Parser;

#[derive(Parser, Debug)]
#[command(about = "Closed loops that lose tracking on purpose, under every bounding method")]
struct Args {
    /// Directory for the CSVs and the figure.
    #[arg(long, default_value = "target/stress")]
    out: PathBuf,
    /// The problems to run.
    #[arg(long, value_delimiter = ',', default_values_t = stress::MODELS.map(String::from))]
    models: Vec<String>,
    /// Run with only each problem's sampling time, stages, horizon and kmax set (everything
    /// else default), as a new user starts.
    #[arg(long)]
    defaults: bool,
    /// With `--defaults`: recovery off (`Recovery::OFF`), to see what the default recovery
    /// does.
    #[arg(long)]
    recovery_off: bool,
    /// With `--defaults`: the dummy rows never preconditioned (`precondition_dummies:
    /// Some(false)`), to see what the default's preconditioning of RK4 stages does.
    #[arg(long)]
    no_precondition: bool,
}

fn main() -> ExitCode {
    exit_code(run(&Args::parse()))
}

fn run(args: &Args) -> Result<bool, String> {
    let models: Vec<&str> = args.models.iter().map(String::as_str).collect();
    let tuning = if args.defaults && args.recovery_off {
        stress::Tuning::DefaultsWithoutRecovery
    } else if args.defaults && args.no_precondition {
        stress::Tuning::DefaultsUnpreconditioned
    } else if args.defaults {
        stress::Tuning::Defaults
    } else {
        stress::Tuning::Tuned
    };
    let outcomes = stress::suite_with(&models, tuning);
    print_table(&outcomes);
    let runs = args.out.join("runs");
    std::fs::create_dir_all(&runs).map_err(|e| format!("{}: {e}", runs.display()))?;
    for o in &outcomes {
        if let Ok(trace) = &o.trace {
            let path = runs.join(format!("{}.csv", o.label()));
            trace
                .save_csv(&path)
                .map_err(|e| format!("{}: {e}", path.display()))?;
        }
    }
    write_summary(&args.out.join("summary.csv"), &outcomes)?;
    write_figure(&args.out.join("stress.png"), &outcomes)?;
    let held = outcomes.iter().filter(|o| o.holds()).count();
    println!(
        "{held} of {} runs meet every acceptance criterion; wrote {}",
        outcomes.len(),
        args.out.display()
    );
    Ok(held == outcomes.len())
}

/// One row per run: the verdict's figures.
fn write_summary(path: &std::path::Path, outcomes: &[Outcome]) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let mut w = csv::Writer::from_path(path).map_err(|e| err(&e))?;
    w.write_record([
        "model",
        "scenario",
        "bounding",
        "shooting",
        "input_violation",
        "state_violation",
        "failures",
        "longest_failure",
        "worst_back_after_ms",
        "peak_error",
        "recovery_peak",
        "resets",
        "filter_moves",
        "holds",
    ])
    .map_err(|e| err(&e))?;
    for o in outcomes {
        let Some(v) = &o.verdict else { continue };
        let back = v
            .events
            .iter()
            .map(|e| e.back_after.map_or(f64::INFINITY, |d| d * 1e3))
            .fold(0.0, f64::max);
        let peak = v.events.iter().map(|e| e.peak).fold(0.0, f64::max);
        w.write_record([
            o.model.to_string(),
            o.scenario.name.to_string(),
            o.bounding.name().to_string(),
            o.shooting.name().to_string(),
            v.input_violation.to_string(),
            v.state_violation.to_string(),
            v.failures.to_string(),
            v.longest_failure.to_string(),
            back.to_string(),
            peak.to_string(),
            v.recovery_peak.to_string(),
            v.resets.to_string(),
            v.moves.to_string(),
            v.holds().to_string(),
        ])
        .map_err(|e| err(&e))?;
    }
    w.flush().map_err(|e| err(&e))
}

/// One panel per problem and scenario: log10 ‖F‖ of every run (failed updates left out), the
/// 200 ms after each event shaded.
fn write_figure(path: &std::path::Path, outcomes: &[Outcome]) -> Result<(), String> {
    use cgmres_examples::plot::{figure, Panel, PALETTE};
    let mut panels: Vec<Panel> = Vec::new();
    let mut keys: Vec<(&str, &str)> = Vec::new();
    for o in outcomes {
        if !keys.contains(&(o.model, o.scenario.name)) {
            keys.push((o.model, o.scenario.name));
        }
    }
    let mut t_end = 0.0f64;
    for (model, scenario) in keys {
        let runs: Vec<&Outcome> = outcomes
            .iter()
            .filter(|o| o.model == model && o.scenario.name == scenario)
            .collect();
        let mut series = Vec::new();
        for (j, o) in runs.iter().enumerate() {
            let Ok(trace) = &o.trace else { continue };
            let pts = (0..trace.t.len())
                .filter(|&k| !trace.delivered(k).is_nan())
                .map(|k| (trace.t[k], trace.delivered(k).max(1e-16).log10()))
                .collect();
            let name = format!("{} {}", o.bounding.name(), o.shooting.name());
            series.push((name, PALETTE[j % PALETTE.len()], pts));
        }
        let first = runs[0];
        t_end = t_end.max(first.scenario.duration);
        let shading = first
            .scenario
            .events
            .iter()
            .map(|(t, _)| {
                (
                    *t,
                    t + stress::WINDOW,
                    plotters::style::RGBColor(230, 230, 230),
                )
            })
            .collect();
        panels.push(Panel {
            caption: format!("{model}: {scenario}"),
            unit: "log10 ‖F‖",
            series,
            shading,
            markers: Vec::new(),
        });
    }
    let rows = panels.len().div_ceil(3) as u32;
    figure(
        path,
        (2100, 420 * rows.max(1)),
        "Stress suite: the delivered solution's optimality error through each event (grey: the 200 ms it has to come back)",
        3,
        panels,
        t_end,
    )
}

fn print_table(outcomes: &[Outcome]) {
    println!(
        "{:<44} {:>9} {:>9} {:>5} {:>5} {:>9} {:>9} {:>9} {:>6} {:>6} {:>6}  verdict",
        "run",
        "u out",
        "x out",
        "fail",
        "row",
        "‖F‖ pre",
        "‖F‖ peak",
        "back (ms)",
        "rec",
        "resets",
        "moved"
    );
    for o in outcomes {
        let Some(v) = &o.verdict else {
            println!(
                "{:<44} could not start: {}",
                o.label(),
                o.trace.as_ref().err().unwrap()
            );
            continue;
        };
        let worst = v
            .events
            .iter()
            .max_by(|a, b| {
                let d = |e: &stress::Recovered| e.back_after.unwrap_or(f64::INFINITY);
                d(a).total_cmp(&d(b))
            })
            .cloned();
        let (pre, peak, back) = worst.map_or((0.0, 0.0, f64::NAN), |e| {
            (
                e.before,
                e.peak,
                e.back_after.map_or(f64::INFINITY, |d| d * 1e3),
            )
        });
        println!(
            "{:<44} {:>9.1e} {:>9.1e} {:>5} {:>5} {:>9.1e} {:>9.1e} {:>9.0} {:>6} {:>6} {:>6}  {}",
            o.label(),
            v.input_violation,
            v.state_violation,
            v.failures,
            v.longest_failure,
            pre,
            peak,
            back,
            v.recovery_peak,
            v.resets,
            v.moves,
            if v.holds() { "holds" } else { "FAILS" }
        );
        if let Ok(Some((t, e))) = o.trace.as_ref().map(|t| t.failure.as_ref()) {
            if v.longest_failure > 1 {
                println!("    first failure at t = {t:.3}: {e}");
            }
        }
    }
}
