//! Hexacopter tracking a time-varying reference (`BENCH_PROBLEMS.md`) by multiple-shooting
//! C/GMRES: T growing to 1 s, N = 50, kmax = 5, six thrust bounds by dummy inputs. Writes
//! `hexacopter.csv` and `hexacopter.png`, prints a summary, and exits with 1 unless the position
//! error stays below 0.5 m after 5 s with every value finite.
//!
//! With weights of 0.01 on roll and pitch and none on yaw, the optimum climbs to the reference
//! through a double flip: it settles at (φ, θ) ≈ (−π, π), the same attitude as level with yaw
//! turned by π (the same with kmax = 6 and 10, so it is the problem's optimum, not GMRES').
//!
//! Run: `cargo run --release --example hexacopter -- --help`.

use std::path::PathBuf;
use std::process::ExitCode;

use cgmres::{Dummies, Horizon, Settings};
use cgmres_examples::problems::hexacopter::hexacopter;
use cgmres_examples::report::{
    claim, exit_code, multiple_shooting_run, print_summary, write, Labelled,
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
    let settings = Settings {
        sampling_time: 1e-3,
        zeta: 1000.0,
        fd_step: 1e-8,
        kmax: 5,
        stages: 50,
        horizon: Horizon::growing(1.0, 1.0),
        ..Settings::default()
    };
    let hover = model.m * model.g / 6.0;
    let log = multiple_shooting_run(
        &model,
        settings,
        Dummies::Unknowns,
        &[0.0; 12],
        &[hover; 6],
        args.duration,
    )?;
    let run = Labelled {
        label: "hexacopter",
        log: &log,
    };
    write(
        &args.out,
        "hexacopter",
        "Hexacopter tracking a moving reference: multiple shooting, N = 50, kmax = 5",
        std::slice::from_ref(&run),
        &[
            "X", "Y", "Z", "φ", "θ", "ψ", "dX/dt", "dY/dt", "dZ/dt", "dφ/dt", "dθ/dt", "dψ/dt",
        ],
        &["u₀", "u₁", "u₂", "u₃", "u₄", "u₅"],
    )?;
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
