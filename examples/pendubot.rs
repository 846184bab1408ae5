//! Pendubot swing-up (a double pendulum actuated at the shoulder) by multiple-shooting C/GMRES:
//! T = 1 s, N = 50, kmax = 5, ζ = 300, |u| ≤ 5 by a dummy input. The equations of motion are derived in
//! `src/problems/pendubot.rs` and written with `#[derive(Ocp)]`. Writes `pendubot.csv` and
//! `pendubot.png`, prints a summary, and exits with 1 unless both links are upright within
//! 0.01 rad at the end.
//!
//! Run: `cargo run --release --example pendubot -- --help`.

use std::f64::consts::PI;
use std::path::PathBuf;
use std::process::ExitCode;

use cgmres::sim::{simulate, ClosedLoop};
use cgmres::{Dummies, InitSettings, MultipleShooting, Ocp, Solver};
use cgmres_examples::problems::pendubot::{swing_up_settings, Pendubot};
use cgmres_examples::report::{claim, exit_code, input_bounds, print_summary, write, Labelled};
use clap::Parser;

#[derive(Parser, Debug)]
#[command(about = "Pendubot swing-up by multiple-shooting C/GMRES")]
struct Args {
    /// Directory for the CSV and the figure.
    #[arg(long, default_value = "target/pendubot")]
    out: PathBuf,
    /// Simulated time, s.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
}

fn main() -> ExitCode {
    exit_code(run(&Args::parse()))
}

fn run(args: &Args) -> Result<bool, String> {
    let model = Pendubot::default();
    let settings = swing_up_settings();
    // The controller: multiple shooting, initialised by the zero-horizon solution at (0, x0),
    // in closed loop with the model itself as the plant (RK4 × 10 per sample).
    let x0 = [0.0; 4];
    let e = |e: cgmres::Error| e.to_string();
    let mut solver = MultipleShooting::new(model.clone(), settings).map_err(e)?;
    solver.set_dummies(Dummies::Unknowns);
    let init = solver
        .init_zero_horizon(0.0, &x0, &[0.01], &InitSettings::default())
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
        label: "pendubot",
        log: &log,
    };
    write(
        &args.out,
        "pendubot",
        "Pendubot swing-up: multiple shooting, T = 1 s, N = 50, kmax = 5",
        std::slice::from_ref(&run),
        &["θ₁", "θ₂", "dθ₁/dt", "dθ₂/dt"],
        &["u"],
        &input_bounds(&model),
    )?;
    print_summary(&run);
    let off = match (log.failure.is_none(), log.len()) {
        (true, n) if n > 0 => {
            let x = log.state(n - 1);
            (x[0] - PI).abs().max(x[1].abs())
        }
        _ => f64::INFINITY,
    };
    let ok = claim(
        "both links upright within 0.01 rad at the end",
        off,
        off < 0.01,
    );
    println!("wrote {}", args.out.display());
    Ok(ok)
}
