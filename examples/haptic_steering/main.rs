//! The flagship example: adaptive haptic shared steering control (Izadi & Ghasemi), specified in
//! `HAPTIC_SPEC.md`.
//!
//! A driver and an automation system turn one motorised steering wheel. C/GMRES modulates the
//! automation's impedance gains Z_A = [B_A, K_A] through their rates Γ_A so that authority moves
//! to the driver (autopilot) or to the automation (active safety). The model and the cost are
//! written as math with `#[derive(Ocp)]` in `src/haptic/model.rs`; no derivative is written by hand.
//!
//! Choices the paper leaves open, and why (named parameters in `src/haptic/`):
//! - input penalty ½·1e-5·|Γ_A|²: the cost is linear in Γ_A, so without it F_U is singular;
//! - upper bounds B_A ≤ 2, K_A ≤ 5: without them the uncooperative active-safety case drives K_A
//!   past 1e7 and diverges;
//! - the bounds as log barriers, ε = 1e-6 (`--bounds barrier`, the default): every claim holds,
//!   ‖F‖ stays below 1e-4, and the figures agree with the spec's exact-NLP reference (the K_A
//!   peaks come out lower: 0.33 and 0.62 against 0.37 and 0.74). The paper's slack form
//!   (`--bounds slack`, dummy penalty 1e-3) is offered and reported as it is: with its dummy
//!   rows preconditioned (the default with RK4 stages) every claim holds in every mode too,
//!   with ‖F‖ below 1e-3 all along in the autopilot modes. The solver
//!   halves a continuation step whose prediction would leave a barrier's domain (fraction to
//!   the boundary);
//! - horizon 0.1 s in N = 10 stages, kmax = 12, ζ = 1/Δt, h = 1e-8 (the paper's);
//! - RK4 with 2 sub-steps per 10 ms stage: Euler amplifies the 426 rad/s torque-sensor mode 4.4×
//!   per step and RK4 needs steps below 6.6 ms; the plant is integrated separately by RK4 at 1 ms;
//! - the plant receives the input of the solution at t (before the update), the input the
//!   continuation's prediction assumes: applying the updated input instead leaves the barrier's
//!   domain in the uncooperative modes;
//! - initial Z_A = Z_H (the non-adaptive baseline holds Z_A = Z_H), initial U by dense Newton to
//!   ‖F‖ < 1e-10.
//!
//! The closed loop (the solver, its initialisation, the plant and the mode switches) is in
//! `closed_loop.rs` beside this file; this one runs the scenarios, checks the claims, and
//! writes the CSVs and figures.
//!
//! Run: `cargo run --release --example haptic_steering -- --help`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use cgmres::Integrator;
use cgmres_examples::haptic::metrics::{claims, summarize, Claim, Summary};
use cgmres_examples::haptic::model::HapticBarrier;
use cgmres_examples::haptic::plot::figure;
use cgmres_examples::haptic::scenario::{
    cross_check, driver_alone, Bounds, Controller, CrossCheck, Run, Scenario,
};
use cgmres_examples::plot::{self, Panel, PALETTE};
use clap::{Parser, ValueEnum};

mod closed_loop;
use closed_loop::run_pair;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Which {
    DriverAlone,
    AutopilotCooperative,
    AutopilotUncooperative,
    ActiveSafetyCooperative,
    ActiveSafetyUncooperative,
    Combined,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum BoundsArg {
    Barrier,
    Slack,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum IntegratorArg {
    Euler,
    Rk4,
}

/// Adaptive haptic shared steering control by C/GMRES: reproduces the paper's scenarios.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// Scenarios to run (all by default).
    #[arg(long, value_enum, value_delimiter = ',')]
    scenarios: Vec<Which>,
    /// Output folder for CSVs and figures.
    #[arg(long, default_value = "target/haptic_steering")]
    out: PathBuf,
    /// Prediction horizon (s).
    #[arg(long, default_value_t = 0.1)]
    horizon: f64,
    /// Stages N.
    #[arg(long, default_value_t = 10)]
    stages: usize,
    /// GMRES iterations per update.
    #[arg(long, default_value_t = 12)]
    kmax: usize,
    /// Prediction integrator.
    #[arg(long, value_enum, default_value_t = IntegratorArg::Rk4)]
    integrator: IntegratorArg,
    /// RK4 sub-steps per stage.
    #[arg(long, default_value_t = 2)]
    substeps: usize,
    /// How the gain bounds are posed.
    #[arg(long, value_enum, default_value_t = BoundsArg::Barrier)]
    bounds: BoundsArg,
    /// Print only the claims' verdicts and failures.
    #[arg(long)]
    quiet: bool,
    /// Also solve, every 1.5 s, the problem's quadratic model at the current state (its gain
    /// barriers' quadratic model in the cost) by C/GMRES and by the Clarabel QP, print both first
    /// inputs, their difference and ‖F‖, and overlay them on the controller's inputs in
    /// `<scenario>-cross-check.png`.
    #[arg(long)]
    cross_check: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("haptic_steering: {e}");
            ExitCode::from(2)
        }
    }
}

/// Runs the scenarios; Ok(false) when a claim fails.
fn run(args: &Args) -> Result<bool, String> {
    let start = Instant::now();
    let ctl = Controller {
        horizon: args.horizon,
        stages: args.stages,
        kmax: args.kmax,
        integrator: match args.integrator {
            IntegratorArg::Euler => Integrator::Euler,
            IntegratorArg::Rk4 => Integrator::Rk4 {
                substeps: args.substeps,
            },
        },
        ..Controller::default()
    };
    let bounds = match args.bounds {
        BoundsArg::Barrier => Bounds::Barrier,
        BoundsArg::Slack => Bounds::Slack,
    };
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let which = if args.scenarios.is_empty() {
        vec![
            Which::DriverAlone,
            Which::AutopilotCooperative,
            Which::AutopilotUncooperative,
            Which::ActiveSafetyCooperative,
            Which::ActiveSafetyUncooperative,
            Which::Combined,
        ]
    } else {
        args.scenarios.clone()
    };
    let model = HapticBarrier::new();
    let (k_t, rho) = (model.k_t, model.rho);
    let mut all_hold = true;
    for w in which {
        let scenario = match w {
            Which::DriverAlone => {
                all_hold &= report_driver_alone(&ctl, args.quiet);
                continue;
            }
            Which::Combined => Scenario::combined(),
            Which::AutopilotCooperative => Scenario::four_modes().swap_remove(0),
            Which::AutopilotUncooperative => Scenario::four_modes().swap_remove(1),
            Which::ActiveSafetyCooperative => Scenario::four_modes().swap_remove(2),
            Which::ActiveSafetyUncooperative => Scenario::four_modes().swap_remove(3),
        };
        let (adaptive, fixed) = run_pair(bounds, &scenario, &ctl);
        let adaptive = adaptive
            .map_err(|e| format!("{}: the controller could not start: {e}", scenario.name))?;
        write_outputs(args, &scenario, &adaptive, &fixed, k_t, rho)?;
        all_hold &= report(&scenario, &adaptive, &fixed, k_t, rho, args.quiet);
        if args.cross_check && adaptive.failure.is_none() && bounds == Bounds::Barrier {
            all_hold &= report_cross_check(args, &scenario, &ctl, &adaptive)?;
        }
    }
    if !args.quiet {
        println!(
            "\noutputs in {}; total {:.2} s",
            args.out.display(),
            start.elapsed().as_secs_f64()
        );
    }
    Ok(all_hold)
}

fn write_outputs(
    args: &Args,
    scenario: &Scenario,
    adaptive: &Run,
    fixed: &Run,
    k_t: f64,
    rho: f64,
) -> Result<(), String> {
    for (run, tag) in [(adaptive, "adaptive"), (fixed, "non-adaptive")] {
        let path = args.out.join(format!("{}-{tag}.csv", scenario.name));
        let file = std::fs::File::create(&path)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        run.write_csv(std::io::BufWriter::new(file), k_t, rho)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    figure(
        &args.out.join(format!("{}.png", scenario.name)),
        scenario,
        adaptive,
        fixed,
        k_t,
        rho,
    )
}

/// Prints the cross-check and writes `<scenario>-cross-check.png`: the controller's first inputs
/// over the run, with C/GMRES and the QP on the same quadratic model at each check time. Returns
/// whether the two agree to 1e-6 at every check time.
fn report_cross_check(
    args: &Args,
    scenario: &Scenario,
    ctl: &Controller,
    run: &Run,
) -> Result<bool, String> {
    let checks =
        cross_check(HapticBarrier::new(), scenario, ctl, run, 1.5).map_err(|e| e.to_string())?;
    let at = |f: &dyn Fn(&CrossCheck) -> Option<f64>| -> Vec<(f64, f64)> {
        checks
            .iter()
            .filter_map(|c| f(c).map(|v| (c.t, v)))
            .collect()
    };
    let panels = ["Γ_bA (damping rate)", "Γ_kA (stiffness rate)"]
        .into_iter()
        .enumerate()
        .map(|(j, caption)| Panel {
            caption: caption.to_string(),
            unit: "per s",
            series: vec![(
                "controller (C/GMRES, nonlinear)".to_string(),
                PALETTE[2],
                (0..run.t.len()).map(|k| (run.t[k], run.u[k][j])).collect(),
            )],
            shading: Vec::new(),
            markers: vec![
                (
                    "C/GMRES refined to F = 0".to_string(),
                    PALETTE[1],
                    at(&|c| Some(c.cgmres[j])),
                ),
                (
                    "Clarabel QP of the same problem".to_string(),
                    PALETTE[0],
                    at(&|c| c.qp.as_ref().ok().map(|q| q[j])),
                ),
            ],
        })
        .collect();
    plot::figure(
        &args.out.join(format!("{}-cross-check.png", scenario.name)),
        (1500, 900),
        &format!(
            "{}: first inputs; C/GMRES and the QP of the same problem at each check time",
            scenario.name
        ),
        1,
        panels,
        run.t.last().copied().unwrap_or(1.0),
    )?;
    let gap = |c: &CrossCheck| {
        c.qp.as_ref().map_or(f64::INFINITY, |q| {
            (c.cgmres[0] - q[0]).abs().max((c.cgmres[1] - q[1]).abs())
        })
    };
    if !args.quiet {
        println!("  cross-check: first input Γ_A = [Γ_bA, Γ_kA] at each check time: the controller's solution refined to");
        println!("  F = 0 by Newton steps beside the Clarabel QP of the same problem around it (linearised along its");
        println!("  trajectory, the gain barriers' quadratic model in the cost), their difference, ‖F‖ before and after");
        println!("  refining; last, the QP with the gain bounds hard instead (a different problem, for reference)");
        let pair = |v: [f64; 2]| format!("[{:+.6e}, {:+.6e}]", v[0], v[1]);
        for c in &checks {
            let qp = c.qp.as_ref().map_or_else(|e| e.clone(), |q| pair(*q));
            let hard = c.hard_qp.as_ref().map_or_else(|e| e.clone(), |q| pair(*q));
            println!(
                "    t = {:5.2} s   C/GMRES {}   QP {qp}   |difference| {:.1e}   ‖F‖ {:.1e} → {:.1e}   hard-bound QP {hard}",
                c.t,
                pair(c.cgmres),
                gap(c),
                c.controller_error,
                c.error,
            );
        }
    }
    let worst = checks.iter().map(gap).fold(0.0, f64::max);
    Ok(print_claims(&[Claim {
        text: format!(
            "cross-check: C/GMRES and the QP on the same problem agree to 1e-6 at all {} check times (largest difference {worst:.1e})",
            checks.len()
        ),
        holds: !checks.is_empty() && worst <= 1e-6,
    }]))
}

fn print_claims(claims: &[Claim]) -> bool {
    for c in claims {
        println!("  [{}] {}", if c.holds { "holds" } else { "FAILS" }, c.text);
    }
    claims.iter().all(|c| c.holds)
}

fn report_driver_alone(ctl: &Controller, quiet: bool) -> bool {
    println!("\n== driver alone: e = |θ_H − θ_S| over 0–15 s, every 10 ms");
    let mut last = f64::INFINITY;
    let mut falls = true;
    for z in [[0.1, 0.1], [0.3, 0.5], [0.5, 1.0]] {
        let (mean, std) = driver_alone(HapticBarrier::new(), z, ctl);
        if !quiet {
            println!(
                "  Z_H = [{:.1}, {:.1}]: mean {mean:.4} rad, std {std:.4} rad",
                z[0], z[1]
            );
        }
        falls &= mean < last;
        last = mean;
    }
    if !quiet {
        println!("  (the paper's Table 2 reports 0.2327/0.1949, 0.0777/0.0651, 0.0426/0.0358; its own equations and parameters, integrated accurately, give the errors above)");
    }
    print_claims(&[Claim {
        text: "the error falls as Z_H grows".into(),
        holds: falls,
    }])
}

fn row(name: &str, s: &Summary) {
    println!(
        "  {name:<13} {:>9.4} {:>9.4} {:>9.4}   {:>6.3} {:>6.3} {:>6.3} {:>6.3}   {:>6.3} {:>6.3} {:>6.3} {:>6.3}",
        s.mean_driver_error, s.mean_automation_error, s.rms_tau_t, s.b_a[0], s.b_a[1], s.b_a[2], s.b_a[3], s.k_a[0], s.k_a[1], s.k_a[2], s.k_a[3]
    );
}

fn report(
    scenario: &Scenario,
    adaptive: &Run,
    fixed: &Run,
    k_t: f64,
    rho: f64,
    quiet: bool,
) -> bool {
    println!("\n== {}", scenario.name);
    if let Some((t, e)) = &adaptive.failure {
        let all = summarize(adaptive, k_t, rho, 0.0, *t);
        println!("  DIVERGED: the adaptive run stopped at t = {t:.2} s: {e}");
        println!(
            "  before that: max ‖F‖ {:.2e}, B_A in [{:.3}, {:.3}], K_A in [{:.3}, {:.3}]; the claims are not evaluated",
            all.max_error, all.b_a[2], all.b_a[3], all.k_a[2], all.k_a[3]
        );
        return false;
    }
    let mut ok = true;
    for (i, p) in scenario.phases.iter().enumerate() {
        let end = scenario
            .phases
            .get(i + 1)
            .map_or(scenario.duration, |n| n.start);
        let a = summarize(adaptive, k_t, rho, p.start, end);
        let f = summarize(fixed, k_t, rho, p.start, end);
        if !quiet {
            if scenario.phases.len() > 1 {
                println!(
                    "  phase {}: {} {} ({:.0}–{:.0} s)",
                    i + 1,
                    p.mode.name(),
                    p.cooperation.name(),
                    p.start,
                    end
                );
            }
            println!(
                "  {:<13} {:>9} {:>9} {:>9}   {:>27}   {:>27}",
                "",
                "|θH−θS|",
                "|θA−θS|",
                "RMS τT",
                "B_A start end min max",
                "K_A start end min max"
            );
            row("adaptive", &a);
            row("non-adaptive", &f);
        }
        ok &= print_claims(&claims(p.mode, p.cooperation, &a, &f));
    }
    let all = summarize(adaptive, k_t, rho, 0.0, scenario.duration);
    let steps_cut = adaptive.step.iter().filter(|s| **s < 1.0).count();
    if !quiet {
        println!(
            "  solver: max ‖F‖ {:.2e}, update median {:.1} µs, max {:.1} µs, {} of {} steps shortened at a barrier",
            all.max_error,
            all.update_time[0] * 1e6,
            all.update_time[1] * 1e6,
            steps_cut,
            adaptive.step.len()
        );
    }
    ok
}
