//! The chain of masses (M = 10, nx = 51; `src/problems/chain.rs`, written with the derive's
//! arrays and loops) brought to rest after a push by multiple-shooting C/GMRES: it starts
//! hanging at rest with its end at (1, 0, 0); at 0.5 s a push sets the middle masses moving
//! towards the wall y = −0.1, which relaxed barriers keep every free mass off. Writes
//! `chain.csv` and `chain.png`, prints a summary, and exits with 1 unless the chain is at rest
//! again (kinetic energy below 1e-3 of its peak) with no mass past the wall.
//!
//! Run: `cargo run --release --example chain -- --help`.

use std::path::PathBuf;
use std::process::ExitCode;

use cgmres::sim::{simulate, ClosedLoop, Log};
use cgmres::{InitSettings, MultipleShooting, Ocp, Solver};
use cgmres_examples::plot::{self, Panel, PALETTE};
use cgmres_examples::problems::chain::{rest_state, settings, Chain10};
use cgmres_examples::report::{
    claim, curve, error_panel, exit_code, level, print_summary, write_csvs, Labelled,
};
use clap::Parser;

#[derive(Parser, Debug)]
#[command(about = "The chain of masses brought to rest after a push by multiple-shooting C/GMRES")]
struct Args {
    /// Directory for the CSV and the figure.
    #[arg(long, default_value = "target/chain")]
    out: PathBuf,
    /// Simulated time, s.
    #[arg(long, default_value_t = 8.0)]
    duration: f64,
}

/// The free masses.
const FREE: usize = 9;
/// When the push comes (s).
const PUSH: f64 = 0.5;

fn main() -> ExitCode {
    exit_code(run(&Args::parse()))
}

fn run(args: &Args) -> Result<bool, String> {
    let e = |e: cgmres::Error| e.to_string();
    let model = Chain10::default();
    let x0 = rest_state(&model);

    let mut solver = MultipleShooting::new(model.clone(), settings()).map_err(e)?;
    let init = solver
        .init_dense_newton(0.0, &x0, &[0.0; 3], &InitSettings::default())
        .map_err(e)?;
    if !init.converged {
        return Err(format!("the initialisation did not converge: {init:?}"));
    }
    let config = ClosedLoop {
        duration: args.duration,
        plant_substeps: 10,
        ..ClosedLoop::default()
    };
    let plant = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| model.f(t, x, u, &[], dx);
    let np = 3 * FREE;
    let log = simulate(&mut solver, plant, 0.0, &x0, &config, |t, x, _| {
        if (t - PUSH).abs() < 1e-9 {
            // The middle masses (3..6) pushed towards the wall at 0.6 m/s.
            for k in 2..6 {
                x[np + 3 * k + 1] -= 0.6;
            }
        }
    });
    let run = Labelled {
        label: "chain",
        log: &log,
    };
    write_csvs(&args.out, std::slice::from_ref(&run))?;
    figure(&args.out.join("chain.png"), &model, &log)?;
    print_summary(&run);
    let energy = |k: usize| -> f64 {
        let x = log.state(k);
        0.5 * model.m * x[np..].iter().map(|v| v * v).sum::<f64>()
    };
    let n = log.len();
    let peak = (0..n).map(energy).fold(0.0, f64::max);
    let last = if n > 0 { energy(n - 1) } else { f64::INFINITY };
    let closest = (0..n)
        .flat_map(|k| (0..FREE).map(move |j| (k, j)))
        .map(|(k, j)| log.state(k)[3 * j + 1])
        .fold(f64::INFINITY, f64::min);
    let finite = log.failure.is_none() && log.x.iter().all(|v| v.is_finite());
    let mut ok = claim(
        "at rest again: kinetic energy at the end below 1e-3 of its peak",
        last / peak,
        finite && last < 1e-3 * peak,
    );
    ok &= claim(
        "no mass past the wall y = −0.1 (closest y)",
        closest,
        finite && closest >= model.wall,
    );
    println!("wrote {}", args.out.display());
    Ok(ok)
}

/// The masses' y (towards the wall, with the wall) and z, the kinetic energy, the inputs, ‖F‖.
fn figure(path: &std::path::Path, model: &Chain10, log: &Log) -> Result<(), String> {
    let t_end = log.t.last().copied().unwrap_or(1.0);
    let np = 3 * FREE;
    let coordinate = |a: usize, caption: &str, wall: Option<f64>| {
        let mut series: Vec<_> = (0..FREE)
            .map(|j| {
                curve(
                    log,
                    &format!("mass {}", j + 1),
                    PALETTE[j % PALETTE.len()],
                    move |k| log.state(k)[3 * j + a],
                )
            })
            .collect();
        if let Some(w) = wall {
            series.push(level("wall", w, t_end));
        }
        Panel {
            caption: caption.into(),
            unit: "m",
            series,
            shading: vec![(PUSH, PUSH + 0.05, PALETTE[0])],
            markers: Vec::new(),
        }
    };
    let panels = vec![
        coordinate(1, "y of each mass (the wall at −0.1)", Some(model.wall)),
        coordinate(2, "z of each mass", None),
        Panel {
            caption: "kinetic energy".into(),
            unit: "J",
            series: vec![curve(log, "½m|v|²", PALETTE[1], |k| {
                0.5 * model.m * log.state(k)[np..].iter().map(|v| v * v).sum::<f64>()
            })],
            shading: Vec::new(),
            markers: Vec::new(),
        },
        Panel {
            caption: "end velocity (the inputs)".into(),
            unit: "m/s",
            series: (0..3)
                .map(|a| {
                    curve(log, ["u_x", "u_y", "u_z"][a], PALETTE[a], move |k| {
                        log.input(k)[a]
                    })
                })
                .collect(),
            shading: Vec::new(),
            markers: Vec::new(),
        },
        error_panel(&Labelled {
            label: "chain",
            log,
        }),
    ];
    plot::figure(
        path,
        (1400, 1300),
        "The chain of 10 masses brought to rest after a push: multiple shooting, N = 20, kmax = 10",
        2,
        panels,
        t_end,
    )
}
