//! Mobile robot past two circular obstacles (`BENCH_PROBLEMS.md`) by multiple-shooting C/GMRES
//! with the reference configuration: T growing to 1.5 s, N = 50, kmax = 10, obstacles by the
//! semi-smooth Fischer–Burmeister method (ε = 0.01), input bounds by dummy inputs in closed form.
//! Writes `mobile_robot.csv`, `mobile_robot.png` (time series) and `mobile_robot_path.png` (the
//! path among the obstacles), prints a summary, and exits with 1 unless every simulated step is
//! outside both obstacles and x₀ ≥ 3.9 at the end.
//!
//! Run: `cargo run --release --example mobile_robot -- --help`.

use std::path::PathBuf;
use std::process::ExitCode;

use cgmres::sim::{simulate, ClosedLoop};
use cgmres::{Dummies, InitSettings, MultipleShooting, Ocp, Solver};
use cgmres_examples::plot::plane_figure;
use cgmres_examples::problems::mobile_robot::{example_settings, MobileRobot};
use cgmres_examples::report::{claim, exit_code, input_bounds, print_summary, write, Labelled};
use clap::Parser;

#[derive(Parser, Debug)]
#[command(about = "Mobile robot past two obstacles by multiple-shooting C/GMRES")]
struct Args {
    /// Directory for the CSV and the figures.
    #[arg(long, default_value = "target/mobile_robot")]
    out: PathBuf,
    /// Simulated time, s.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
}

fn main() -> ExitCode {
    exit_code(run(&Args::parse()))
}

fn run(args: &Args) -> Result<bool, String> {
    let model = MobileRobot::default();
    let settings = example_settings();
    // The controller: multiple shooting, initialised by the zero-horizon solution at (0, x0),
    // in closed loop with the model itself as the plant (RK4 × 10 per sample).
    let x0 = [0.0; 3];
    let e = |e: cgmres::Error| e.to_string();
    let mut solver = MultipleShooting::new(model.clone(), settings).map_err(e)?;
    solver.set_dummies(Dummies::ClosedForm);
    let init = solver
        .init_zero_horizon(0.0, &x0, &[0.1, 0.1], &InitSettings::default())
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
        label: "mobile_robot",
        log: &log,
    };
    write(
        &args.out,
        "mobile_robot",
        "Mobile robot: multiple shooting, N = 50, kmax = 10, obstacles by semi-smooth FB",
        std::slice::from_ref(&run),
        &["x₀", "x₁", "heading"],
        &["v", "ω"],
        &input_bounds(&model),
    )?;
    let path: Vec<(f64, f64)> = (0..log.len())
        .map(|k| (log.state(k)[0], log.state(k)[1]))
        .collect();
    let circles: Vec<(f64, f64, f64)> = [model.obstacle1, model.obstacle2]
        .iter()
        .map(|o| (o[0], o[1], o[2]))
        .collect();
    plane_figure(
        &args.out.join("mobile_robot_path.png"),
        "Mobile robot path (obstacles shaded)",
        &path,
        &circles,
    )?;
    print_summary(&run);
    let ok = log.failure.is_none() && !log.is_empty();
    let closest = (0..log.len())
        .map(|k| model.clearance(log.state(k)))
        .fold(f64::INFINITY, f64::min);
    let ok = claim(
        "outside both obstacles at every step (closest clearance)",
        closest,
        ok && closest > 0.0,
    ) & {
        let end = if ok {
            log.state(log.len() - 1)[0]
        } else {
            f64::NAN
        };
        claim("x₀ ≥ 3.9 at the end", end, end >= 3.9)
    };
    println!("wrote {}", args.out.display());
    Ok(ok)
}
