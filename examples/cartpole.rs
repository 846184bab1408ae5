//! Cart-pole swing-up (`BENCH_PROBLEMS.md`) by both solvers, with the reference implementation's
//! configurations: single shooting over a horizon growing to 2 s (N = 100, kmax = 10) and
//! multiple shooting over a fixed 2 s horizon (N = 100, kmax = 5). Writes a CSV per solver and
//! `cartpole.png`, prints a summary, and exits with 1 unless both hold the pole within 0.01 rad
//! of upright at the end.
//!
//! Run: `cargo run --release --example cartpole -- --help`.

use std::f64::consts::PI;
use std::path::PathBuf;
use std::process::ExitCode;

use cgmres::sim::{simulate, ClosedLoop, Log};
use cgmres::{InitSettings, MultipleShooting, Ocp, SingleShooting, Solver};
use cgmres_examples::plot::{self, Panel, PALETTE};
use cgmres_examples::problems::cartpole::{
    multiple_shooting_settings, single_shooting_settings, CartPole, DerivedCartPole,
};
use cgmres_examples::report::{
    claim, curve, error_panel, exit_code, level, print_summary, write_csvs, Labelled,
};
use clap::Parser;

#[derive(Parser, Debug)]
#[command(about = "Cart-pole swing-up by single- and multiple-shooting C/GMRES")]
struct Args {
    /// Directory for the CSVs and the figure.
    #[arg(long, default_value = "target/cartpole")]
    out: PathBuf,
    /// Simulated time, s.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    /// Run both solvers with the prediction and recovery at their defaults (RK4 over the
    /// sample, `Recovery::ON`) instead of the reference implementation's (Euler, none): what
    /// they cost, and give, a loop whose plain step leaves ‖F‖ above the recovery threshold.
    #[arg(long)]
    defaults: bool,
    /// Control (and simulate) the cart-pole written as math with `#[derive(Ocp)]`
    /// (`DerivedCartPole`) instead of the hand-written model with its hand-written derivatives.
    #[arg(long)]
    derived: bool,
}

fn main() -> ExitCode {
    exit_code(run(&Args::parse()))
}

fn run(args: &Args) -> Result<bool, String> {
    let model = CartPole::default();
    let (single_log, multiple_log) = match args.derived {
        true => closed_loops(&DerivedCartPole::default(), args)?,
        false => closed_loops(&model, args)?,
    };
    let runs = [
        Labelled {
            label: "single_shooting",
            log: &single_log,
        },
        Labelled {
            label: "multiple_shooting",
            log: &multiple_log,
        },
    ];
    write_csvs(&args.out, &runs)?;
    figure(&args.out.join("cartpole.png"), &model, &runs)?;
    let mut ok = true;
    for run in &runs {
        print_summary(run);
        let up = upright(run.log);
        ok &= claim("|θ − π| < 0.01 at the end", up, up < 0.01);
    }
    println!("wrote {}", args.out.display());
    Ok(ok)
}

/// The single- and multiple-shooting closed loops of `model` (the plant the same model).
fn closed_loops<O: Ocp + Clone>(model: &O, args: &Args) -> Result<(Log, Log), String> {
    let x0 = [0.0; 4];
    let config = ClosedLoop {
        duration: args.duration,
        plant_substeps: 10,
        ..ClosedLoop::default()
    };
    let plant = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| model.f(t, x, u, &[], dx);
    let init = InitSettings::default();
    let e = |e: cgmres::Error| e.to_string();

    let with_defaults = |s: cgmres::Settings| match args.defaults {
        true => cgmres::Settings {
            prediction: cgmres::Prediction::default(),
            recovery: cgmres::Recovery::default(),
            ..s
        },
        false => s,
    };
    let single_settings = with_defaults(single_shooting_settings());
    let mut single = SingleShooting::new(model.clone(), single_settings).map_err(e)?;
    single
        .init_zero_horizon(0.0, &x0, &[0.01], &init)
        .map_err(e)?;
    let single_log = simulate(&mut single, plant, 0.0, &x0, &config, |_, _, _| {});

    let multiple_settings = with_defaults(multiple_shooting_settings());
    let mut multiple = MultipleShooting::new(model.clone(), multiple_settings).map_err(e)?;
    multiple
        .init_zero_horizon(0.0, &x0, &[0.01], &init)
        .map_err(e)?;
    let multiple_log = simulate(&mut multiple, plant, 0.0, &x0, &config, |_, _, _| {});
    Ok((single_log, multiple_log))
}

fn upright(log: &Log) -> f64 {
    if log.failure.is_some() || log.is_empty() {
        return f64::INFINITY;
    }
    (log.state(log.len() - 1)[1] - PI).abs()
}

/// Per run: the angle against π, the cart position, the force against its bounds, ‖F‖.
fn figure(path: &std::path::Path, model: &CartPole, runs: &[Labelled<'_>]) -> Result<(), String> {
    let t_end = runs
        .iter()
        .filter_map(|r| r.log.t.last().copied())
        .fold(0.0, f64::max);
    let mut rows: [Vec<Panel>; 4] = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    for run in runs {
        let log = run.log;
        let panel = |caption: String, unit, series| Panel {
            caption,
            unit,
            series,
            shading: Vec::new(),
            markers: Vec::new(),
        };
        rows[0].push(panel(
            format!("{}: pole angle", run.label),
            "rad",
            vec![
                level("π (upright)", PI, t_end),
                curve(log, "θ", PALETTE[1], |k| log.state(k)[1]),
            ],
        ));
        rows[1].push(panel(
            format!("{}: cart position", run.label),
            "m",
            vec![curve(log, "y", PALETTE[1], |k| log.state(k)[0])],
        ));
        rows[2].push(panel(
            format!("{}: force and its bounds", run.label),
            "N",
            vec![
                level("±u_max", model.u_max, t_end),
                level("", -model.u_max, t_end),
                curve(log, "u", PALETTE[0], |k| log.input(k)[0]),
            ],
        ));
        rows[3].push(error_panel(run));
    }
    plot::figure(
        path,
        (1400, 1400),
        "Cart-pole swing-up: single shooting (T growing to 2 s, kmax 10) and multiple shooting (T = 2 s, kmax 5)",
        runs.len(),
        rows.into_iter().flatten().collect(),
        t_end,
    )
}
