//! Hexacopter tracking a time-varying reference (`BENCH_PROBLEMS.md`) by multiple-shooting
//! C/GMRES: T growing to 1 s, N = 50, kmax = 5, six thrust bounds by dummy inputs. Writes
//! `hexacopter.csv` and `hexacopter.png` (each position axis against its reference, the
//! attitude, the thrusts with their bounds, ‖F‖), prints a summary, and exits with 1 unless the
//! position error stays below 0.5 m after 5 s with every value finite.
//!
//! With weights of 0.01 on roll and pitch and none on yaw, the optimum climbs to the reference
//! through a double flip: it settles at (φ, θ) ≈ (−π, π), the same attitude as level with yaw
//! turned by π (the same with kmax = 6 and 10, so it is the problem's optimum, not GMRES').
//!
//! Run: `cargo run --release --example hexacopter -- --help`.

use std::path::PathBuf;
use std::process::ExitCode;

use cgmres::sim::{simulate, ClosedLoop, Log};
use cgmres::{Dummies, InitSettings, MultipleShooting, Ocp, Solver};
use cgmres_examples::plot::{self, Panel, PALETTE};
use cgmres_examples::problems::hexacopter::{example_settings, hexacopter};
use cgmres_examples::report::{
    claim, curve, error_panel, exit_code, level, print_summary, write_csvs, Labelled,
};
use clap::Parser;

#[derive(Parser, Debug)]
#[command(about = "Hexacopter reference tracking by multiple-shooting C/GMRES")]
struct Args {
    /// Directory for the CSV and the figure.
    #[arg(long, default_value = "target/hexacopter")]
    out: PathBuf,
    /// Simulated time, s.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
}

fn main() -> ExitCode {
    exit_code(run(&Args::parse()))
}

fn run(args: &Args) -> Result<bool, String> {
    let model = hexacopter();
    let settings = example_settings();
    let hover = model.m * model.g / 6.0;
    // The controller: multiple shooting, initialised by the zero-horizon solution at (0, x0),
    // in closed loop with the model itself as the plant (RK4 × 10 per sample).
    let x0 = [0.0; 12];
    let e = |e: cgmres::Error| e.to_string();
    let mut solver = MultipleShooting::new(model.clone(), settings).map_err(e)?;
    solver.set_dummies(Dummies::Unknowns);
    let init = solver
        .init_zero_horizon(0.0, &x0, &[hover; 6], &InitSettings::default())
        .map_err(e)?;
    if !init.converged {
        return Err(format!(
            "the zero-horizon initialisation did not converge: {init:?}"
        ));
    }
    let config = ClosedLoop {
        duration: args.duration,
        plant_substeps: 10,
        ..ClosedLoop::default()
    };
    let plant = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| model.f(t, x, u, &[], dx);
    let log = simulate(&mut solver, plant, 0.0, &x0, &config, |_, _, _| {});
    let run = Labelled {
        label: "hexacopter",
        log: &log,
    };
    write_csvs(&args.out, std::slice::from_ref(&run))?;
    figure(&args.out.join("hexacopter.png"), &model, &log)?;
    print_summary(&run);
    let finite = log.failure.is_none()
        && log
            .x
            .iter()
            .chain(&log.u)
            .chain(&log.error)
            .all(|v| v.is_finite());
    let worst = (0..log.len())
        .filter(|&k| log.t[k] >= 5.0)
        .map(|k| {
            let (t, x) = (log.t[k], log.state(k));
            let r = [(2.0 * t).sin(), 1.0 - (2.0 * t).cos(), 5.0 + 2.0 * t.sin()];
            (0..3).map(|i| (x[i] - r[i]).powi(2)).sum::<f64>().sqrt()
        })
        .fold(0.0, f64::max);
    let ok = claim(
        "position error below 0.5 m after 5 s, every value finite",
        worst,
        finite && worst < 0.5,
    );
    println!("wrote {}", args.out.display());
    Ok(ok)
}

/// The position reference at time t.
fn reference(t: f64, z_ref: f64) -> [f64; 3] {
    [
        (2.0 * t).sin(),
        1.0 - (2.0 * t).cos(),
        z_ref + 2.0 * t.sin(),
    ]
}

/// Each position axis against its reference, the attitude, the thrusts with their bounds, ‖F‖.
fn figure(
    path: &std::path::Path,
    model: &cgmres_examples::problems::hexacopter::Hexacopter,
    log: &Log,
) -> Result<(), String> {
    let t_end = log.t.last().copied().unwrap_or(1.0);
    let mut panels: Vec<Panel> = ["X", "Y", "Z"]
        .iter()
        .enumerate()
        .map(|(i, axis)| Panel {
            caption: format!("{axis}: position and its reference"),
            unit: "m",
            series: vec![
                curve(
                    log,
                    &format!("{axis}_ref"),
                    cgmres_examples::report::REFERENCE,
                    |k| reference(log.t[k], model.z_ref)[i],
                ),
                curve(log, axis, PALETTE[1], |k| log.state(k)[i]),
            ],
            shading: Vec::new(),
            markers: Vec::new(),
        })
        .collect();
    panels.push(Panel {
        caption: "attitude".into(),
        unit: "rad",
        series: ["φ", "θ", "ψ"]
            .iter()
            .enumerate()
            .map(|(j, name)| curve(log, name, PALETTE[j], |k| log.state(k)[3 + j]))
            .collect(),
        shading: Vec::new(),
        markers: Vec::new(),
    });
    let mut thrusts: Vec<_> = (0..6)
        .map(|j| curve(log, &format!("u{j}"), PALETTE[j], |k| log.input(k)[j]))
        .collect();
    thrusts.push(level("bounds", model.u_min, t_end));
    thrusts.push(level("", model.u_max, t_end));
    panels.push(Panel {
        caption: "thrusts and their bounds".into(),
        unit: "N",
        series: thrusts,
        shading: Vec::new(),
        markers: Vec::new(),
    });
    panels.push(error_panel(&Labelled {
        label: "hexacopter",
        log,
    }));
    plot::figure(
        path,
        (1400, 1200),
        "Hexacopter tracking a moving reference: multiple shooting, N = 50, kmax = 5",
        2,
        panels,
        t_end,
    )
}
