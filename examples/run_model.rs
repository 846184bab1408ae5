//! Runs the closed loop a model file describes (`cgmres::runtime::ModelFile`: the model as text,
//! its parameters, the solver and its settings, the initial state and the duration), with the
//! model compiled at run time and the plant the same model integrated by RK4. Writes
//! `<name>.csv` and `<name>.png` (the states, the inputs against their bounds, ‖F‖), prints a
//! summary, and exits with 1 if an update failed or a value went non-finite.
//!
//! Run: `cargo run --release --example run_model -- models/cartpole.toml` (the hexacopter:
//! `models/hexacopter.toml`).

use std::path::PathBuf;

use cgmres::runtime::{Model, ModelFile, SolverKind};
use cgmres::sim::{simulate, ClosedLoop, Log};
use cgmres::{InitSettings, MultipleShooting, Ocp, SingleShooting, Solver};
use cgmres_examples::report::{claim, exit_code, input_bounds, print_summary, write, Labelled};
use clap::Parser;

#[derive(Parser, Debug)]
#[command(about = "Runs the closed loop of a model file (TOML)")]
struct Args {
    /// The model file.
    file: PathBuf,
    /// Directory for the CSV and the figure (default: target/<file's stem>).
    #[arg(long)]
    out: Option<PathBuf>,
}

fn main() -> std::process::ExitCode {
    exit_code(run(&Args::parse()))
}

/// Initialises `solver` at the file's initial state and runs its closed loop.
fn closed_loop<S: Solver<Problem = Model>>(
    mut solver: S,
    file: &ModelFile,
    plant: &Model,
) -> Result<Log, String> {
    let spec = &file.closed_loop;
    let nu = plant.dims().nu;
    let guess = match spec.u_guess.len() {
        0 => vec![0.0; nu],
        _ => spec.u_guess.clone(),
    };
    let init = InitSettings::default();
    let started = match file.settings.horizon.rate > 0.0 {
        true => solver.init_zero_horizon(0.0, &spec.x0, &guess, &init),
        false => solver.init_newton_gmres(0.0, &spec.x0, &guess, &init),
    };
    started.map_err(|e| format!("initialisation: {e}"))?;
    let config = ClosedLoop {
        duration: spec.duration,
        plant_substeps: spec.plant_substeps,
        ..ClosedLoop::default()
    };
    let f = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| plant.f(t, x, u, &[], dx);
    Ok(simulate(
        &mut solver,
        f,
        0.0,
        &spec.x0,
        &config,
        |_, _, _| {},
    ))
}

fn run(args: &Args) -> Result<bool, String> {
    let text = std::fs::read_to_string(&args.file)
        .map_err(|e| format!("cannot read {}: {e}", args.file.display()))?;
    let file: ModelFile =
        toml::from_str(&text).map_err(|e| format!("{}: {e}", args.file.display()))?;
    let model = file.model().map_err(|e| e.to_string())?;
    if !model.signal_names().is_empty() {
        return Err(format!(
            "{}: the model declares signals ({}), which a model file cannot give: a program \
             that reads it gives them with `Model::set_signals`",
            args.file.display(),
            model.signal_names().join(", ")
        ));
    }
    let plant = model.clone();
    let e = |e: cgmres::Error| e.to_string();
    let log = match file.solver {
        SolverKind::SingleShooting => closed_loop(
            SingleShooting::new(model, file.settings).map_err(e)?,
            &file,
            &plant,
        )?,
        SolverKind::MultipleShooting => closed_loop(
            MultipleShooting::new(model, file.settings).map_err(e)?,
            &file,
            &plant,
        )?,
    };
    let name = args
        .file
        .file_stem()
        .map_or("model".into(), |s| s.to_string_lossy().into_owned());
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("target").join(&name));
    let run = Labelled {
        label: &name,
        log: &log,
    };
    let states: Vec<&str> = plant.state_names().iter().map(String::as_str).collect();
    let inputs: Vec<&str> = plant.input_names().iter().map(String::as_str).collect();
    let title = format!(
        "{} ({:?}) from {}",
        plant.name(),
        plant.backend(),
        args.file.display()
    );
    write(
        &out,
        &name,
        &title,
        &[run],
        &states,
        &inputs,
        &input_bounds(&plant),
    )?;
    let run = Labelled {
        label: &name,
        log: &log,
    };
    print_summary(&run);
    let finite =
        log.failure.is_none() && (0..log.len()).all(|k| log.state(k).iter().all(|v| v.is_finite()));
    let ok = claim(
        "every update succeeded, every state finite",
        f64::from(u8::from(!finite)),
        finite,
    );
    println!("wrote {}", out.display());
    Ok(ok)
}
