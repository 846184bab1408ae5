//! Runs updates (or residual evaluations) of one standard problem, set up as
//! `benches/update.rs` sets it up, for counting instructions under callgrind: the count, unlike
//! a time, does not depend on what else the machine is doing.
//!
//! ```text
//! scripts/count-instructions.sh mobile-robot      # per update, per F, and their ratio
//! cargo run --release --example instructions -- mobile-robot --updates 1000
//! ```
//!
//! The warm-up (1000 updates, as in the benchmark) is the same with `--updates 0`; the
//! difference between two runs divided by the count is the cost of one call.
//!
//! `--batches N` times N batches of 20 updates in the process instead, and prints the
//! minimum, the 10th percentile and the median time per update in µs: what
//! `scripts/alternate-times.py --batches` compares between builds.

use std::hint::black_box;

use cgmres::runtime::Model;
use cgmres::{
    Dummies, InitSettings, Integrator, MultipleShooting, Ocp, Settings, SingleShooting, Solver,
};
use cgmres_examples::problems::cartpole::{self, DerivedCartPole};
use cgmres_examples::problems::hexacopter::{self, hexacopter};
use cgmres_examples::problems::mobile_robot::{self, MobileRobot};
use cgmres_examples::problems::pendubot::{swing_up_settings, Pendubot};
use cgmres_examples::problems::text;
use clap::{Parser, ValueEnum};

/// The benchmark's cases that this counts.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum Case {
    /// The derived cart-pole, single shooting, N = 100, kmax = 10.
    CartpoleSs,
    /// The derived cart-pole, single shooting, N = 100, kmax = 10, RK4 stages (one step each).
    CartpoleSsRk4,
    /// The derived cart-pole, multiple shooting, N = 100, kmax = 5.
    CartpoleMs,
    /// The cart-pole read as text at run time and compiled (`runtime::Model`), single shooting,
    /// N = 100, kmax = 10.
    CartpoleSsJit,
    /// The cart-pole read as text at run time and compiled, multiple shooting, N = 100, kmax = 5.
    CartpoleMsJit,
    /// The hexacopter, multiple shooting, N = 50, kmax = 6, dummies as unknowns.
    HexacopterMs,
    /// The hexacopter read as text at run time and compiled, as `hexacopter-ms`.
    HexacopterMsJit,
    /// The same with closed-form dummies.
    HexacopterMsClosed,
    /// The pendubot held upright, multiple shooting, N = 50, kmax = 5.
    PendubotMs,
    /// The mobile robot, multiple shooting, N = 50, kmax = 10, closed-form dummies.
    MobileRobot,
}

#[derive(Parser)]
struct Args {
    case: Case,
    /// Updates after the warm-up.
    #[arg(long, default_value_t = 0)]
    updates: usize,
    /// Single-shooting residual evaluations at the warmed solution instead (the benchmark's F).
    #[arg(long, default_value_t = 0)]
    residuals: usize,
    /// Batches of 20 updates to time after the warm-up (each restarted from the warmed
    /// solution as the updates are): prints the minimum, the 10th percentile and the median
    /// time per update, in µs.
    #[arg(long, default_value_t = 0)]
    batches: usize,
    /// With `Settings::precondition_dummies` on.
    #[arg(long)]
    precondition: bool,
    /// With the prediction and recovery at their defaults (RK4 over the sample,
    /// `Recovery::ON`) instead of the reference implementation's (Euler, none).
    #[arg(long)]
    defaults: bool,
}

/// After the warm-up: `updates` updates from t0, then `batches` timed batches, then
/// `residuals` evaluations of F at the solution reached.
fn run<C: Solver + Clone, O: Ocp + Clone>(mut solver: C, ocp: O, x: &[f64], t0: f64, args: &Args) {
    let settings = *solver.settings();
    let dt = settings.sampling_time;
    for k in 0..1000 {
        solver.update(k as f64 * dt, x).unwrap();
    }
    // Held at a fixed state for long, closed-form dummies' bounds become active: the
    // benchmark restarts those cases from the warmed solver every 500 updates; this restarts
    // every case (a clone per 500 updates, in the count).
    let warmed = solver.clone();
    for k in 0..args.updates {
        if k % 500 == 0 {
            solver = warmed.clone();
        }
        black_box(solver.update(t0 + (k % 500) as f64 * dt, x).unwrap());
    }
    if args.batches > 0 {
        const BATCH: usize = 20;
        // 25 batches are the 500 updates after which the updates above restart.
        let mut per = Vec::with_capacity(args.batches);
        for b in 0..args.batches {
            if b % 25 == 0 {
                solver = warmed.clone();
            }
            let start = std::time::Instant::now();
            for k in 0..BATCH {
                let t = t0 + ((b % 25) * BATCH + k) as f64 * dt;
                black_box(solver.update(t, x).unwrap());
            }
            per.push(start.elapsed().as_secs_f64() / BATCH as f64 * 1e6);
        }
        per.sort_by(f64::total_cmp);
        let n = per.len();
        println!("{:.3} {:.3} {:.3}", per[0], per[n / 10], per[n / 2]);
    }
    if args.residuals > 0 {
        let mut reference = SingleShooting::new(ocp, settings).unwrap();
        let u = solver.solution().to_vec();
        let mut f = vec![0.0; u.len()];
        for _ in 0..args.residuals {
            reference.evaluate_residual(t0, x, &u, &mut f).unwrap();
            black_box(&f);
        }
    }
}

/// `text` read at run time and compiled, with the parameters of `derived`.
fn compiled<O: Ocp>(text: &str, derived: &O) -> Model {
    let mut ocp = Model::from_text(text).unwrap();
    let mut p = vec![0.0; derived.dims().np];
    derived.parameters(&mut p);
    ocp.set_parameters(&p);
    ocp
}

/// A cart-pole single-shooting case: `ocp` with settings `s`, initialised at `x`.
fn single<O: Ocp + Clone>(ocp: O, s: Settings, x: &[f64], args: &Args) {
    let mut solver = SingleShooting::new(ocp.clone(), s).unwrap();
    solver
        .init_zero_horizon(0.0, x, &[0.01], &InitSettings::default())
        .unwrap();
    run(solver, ocp, x, 3.0, args);
}

fn multiple<O: Ocp + Clone>(
    ocp: O,
    s: Settings,
    dummies: Dummies,
    x: &[f64],
    guess: &[f64],
    t0: f64,
    args: &Args,
) {
    let mut solver = MultipleShooting::new(ocp.clone(), s).unwrap();
    solver.set_dummies(dummies);
    solver
        .init_zero_horizon(0.0, x, guess, &InitSettings::default())
        .unwrap();
    run(solver, ocp, x, t0, args);
}

fn main() {
    let args = Args::parse();
    let quiet = |s: Settings| {
        let s = Settings {
            measure_error_after: false,
            precondition_dummies: args.precondition.then_some(true),
            ..s
        };
        match args.defaults {
            true => Settings {
                prediction: Default::default(),
                recovery: Default::default(),
                ..s
            },
            false => s,
        }
    };
    let xc = [0.1, 0.5, 0.0, 0.0];
    let xq = [0.0; 12];
    let hover = 1.44 * 9.80665 / 6.0;
    let hex = Settings {
        kmax: 6,
        ..quiet(hexacopter::example_settings())
    };
    match args.case {
        Case::CartpoleSs => single(
            DerivedCartPole::new(),
            quiet(cartpole::single_shooting_settings()),
            &xc,
            &args,
        ),
        Case::CartpoleSsJit => {
            let ocp = compiled(&text::cartpole(), &DerivedCartPole::new());
            single(ocp, quiet(cartpole::single_shooting_settings()), &xc, &args);
        }
        Case::CartpoleMsJit => {
            let ocp = compiled(&text::cartpole(), &DerivedCartPole::new());
            let s = quiet(cartpole::multiple_shooting_settings());
            multiple(ocp, s, Dummies::Unknowns, &xc, &[0.01], 3.0, &args)
        }
        Case::CartpoleSsRk4 => {
            let s = Settings {
                integrator: Integrator::Rk4 { substeps: 1 },
                ..quiet(cartpole::single_shooting_settings())
            };
            single(DerivedCartPole::new(), s, &xc, &args);
        }
        Case::CartpoleMs => {
            let s = quiet(cartpole::multiple_shooting_settings());
            multiple(
                DerivedCartPole::new(),
                s,
                Dummies::Unknowns,
                &xc,
                &[0.01],
                3.0,
                &args,
            )
        }
        Case::HexacopterMs => multiple(
            hexacopter(),
            hex,
            Dummies::Unknowns,
            &xq,
            &[hover; 6],
            1.0,
            &args,
        ),
        Case::HexacopterMsJit => multiple(
            compiled(&text::hexacopter(), &hexacopter()),
            hex,
            Dummies::Unknowns,
            &xq,
            &[hover; 6],
            1.0,
            &args,
        ),
        Case::HexacopterMsClosed => multiple(
            hexacopter(),
            hex,
            Dummies::ClosedForm,
            &xq,
            &[hover; 6],
            1.0,
            &args,
        ),
        Case::PendubotMs => {
            let xp = [std::f64::consts::PI, 0.0, 0.0, 0.0];
            let s = quiet(swing_up_settings());
            multiple(
                Pendubot::default(),
                s,
                Dummies::Unknowns,
                &xp,
                &[0.01],
                1.0,
                &args,
            )
        }
        Case::MobileRobot => {
            let s = quiet(mobile_robot::example_settings());
            let x = [0.5, -0.2, -0.5];
            multiple(
                MobileRobot::default(),
                s,
                Dummies::ClosedForm,
                &x,
                &[0.1, 0.1],
                1.0,
                &args,
            )
        }
    }
}
