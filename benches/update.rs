//! One continuation update against the residual evaluations it cannot avoid, on the standard
//! problems; how the update grows with N and kmax; derived against hand-written model functions;
//! the initialisers and the Clarabel cross-check.
//!
//! Besides criterion's estimates, each case prints the medians of interleaved batches of the
//! update and of one residual evaluation, and their ratio `update / ((kmax + 2)·F)`: the
//! overhead above the unavoidable work. (`cargo test --benches` runs every case once, briefly.)

use std::hint::black_box;
use std::time::Instant;

use cgmres::{
    Dummies, HeldInput, Horizon, InitSettings, Integrator, MultipleShooting, Ocp, Prediction,
    Recovery, Settings, SingleShooting, Solver,
};
use cgmres_examples::haptic::model::{Cooperation, HapticBarrier, HapticModel, Mode};
use cgmres_examples::haptic::scenario::{Controller, Run, Scenario};
use cgmres_examples::problems::cartpole::{CartPole, DerivedCartPole};
use cgmres_examples::problems::hexacopter::hexacopter;
use cgmres_examples::problems::mobile_robot::MobileRobot;
use cgmres_examples::problems::pendubot::{swing_up_settings, Pendubot};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};

/// The flagship example's own closed loop (its adaptive run; the pair with the baseline is
/// unused here).
#[allow(dead_code)]
#[path = "../examples/haptic_steering/closed_loop.rs"]
mod closed_loop;
use closed_loop::run_adaptive;

/// Whether criterion is measuring (`cargo bench`) rather than smoke-testing (`cargo test`).
fn measuring() -> bool {
    std::env::args().any(|a| a == "--bench")
}

fn cartpole_settings(stages: usize, kmax: usize) -> Settings {
    Settings {
        sampling_time: 1e-3,
        zeta: Some(1000.0),
        fd_step: 1e-6,
        kmax,
        stages,
        horizon: Horizon::growing(2.0, 1.0),
        integrator: Integrator::Euler,
        measure_error_after: false,
        ..Settings::plain()
    }
}

/// A solver after `warmup` updates at a fixed state (a growing horizon has grown by then),
/// initialised by the zero-horizon problem (growing horizons) or dense Newton (fixed ones).
fn warmed<O: Ocp>(
    ocp: O,
    settings: Settings,
    x: &[f64],
    guess: &[f64],
    warmup: usize,
) -> SingleShooting<O> {
    let mut solver = SingleShooting::new(ocp, settings).unwrap();
    let init = InitSettings::default();
    if settings.horizon.rate > 0.0 {
        solver.init_zero_horizon(0.0, x, guess, &init).unwrap();
    } else {
        solver.init_dense_newton(0.0, x, guess, &init).unwrap();
    }
    let dt = settings.sampling_time;
    for k in 0..warmup {
        solver.update(k as f64 * dt, x).unwrap();
    }
    solver
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Medians (seconds per call) of interleaved batches of `update(t)` and `residual(t)`, with t
/// advancing by `dt` from `t0`.
fn side_by_side(
    dt: f64,
    t0: f64,
    mut update: impl FnMut(f64),
    mut residual: impl FnMut(f64),
) -> (f64, f64) {
    let (batches, batch) = if measuring() { (31, 100) } else { (3, 2) };
    let (mut upd, mut res) = (Vec::new(), Vec::new());
    let mut t = t0;
    for _ in 0..batches {
        let s = Instant::now();
        for _ in 0..batch {
            t += dt;
            update(t);
        }
        upd.push(s.elapsed().as_secs_f64() / batch as f64);
        let s = Instant::now();
        for _ in 0..batch {
            residual(t);
        }
        res.push(s.elapsed().as_secs_f64() / batch as f64);
    }
    (median(upd), median(res))
}

fn print_ratio(name: &str, upd: f64, res: f64, evals: usize) {
    println!(
        "{name}: median update {:.2} µs, F {:.3} µs, update / ({evals}·F) = {:.3}",
        upd * 1e6,
        res * 1e6,
        upd / (evals as f64 * res)
    );
}

fn report<O: Ocp + Clone>(name: &str, solver: &mut SingleShooting<O>, x: &[f64], t0: f64) -> f64 {
    let mut reference = solver.clone();
    let u = solver.solution().to_vec();
    report_against(name, solver, &mut reference, &u, x, t0)
}

/// Medians of `solver`'s update (either solver: both cost kmax + 2 evaluations of F) against
/// one residual evaluation of the same problem at `u` by `reference`; prints their ratio.
fn report_against<C: Solver, O: Ocp>(
    name: &str,
    solver: &mut C,
    reference: &mut SingleShooting<O>,
    u: &[f64],
    x: &[f64],
    t0: f64,
) -> f64 {
    let s = *reference.settings();
    let evals = s.kmax.min(reference.layout().dim()) + 2 + usize::from(s.measure_error_after);
    let mut f = vec![0.0; u.len()];
    let (upd, res) = side_by_side(
        s.sampling_time,
        t0,
        |t| {
            black_box(solver.update(t, x).unwrap());
        },
        |t| {
            reference.evaluate_residual(t, x, u, &mut f).unwrap();
            black_box(&f);
        },
    );
    print_ratio(name, upd, res, evals);
    upd
}

/// Like [`report`], replaying the recorded states from row `from` on.
fn report_replay<O: Ocp>(name: &str, solver: &mut SingleShooting<O>, run: &Run, from: usize) {
    let (batches, batch) = if measuring() { (31, 20) } else { (3, 2) };
    let (mut upd, mut res) = (Vec::new(), Vec::new());
    let mut k = from;
    let mut f = vec![0.0; solver.layout().dim()];
    for _ in 0..batches {
        let s = Instant::now();
        for _ in 0..batch {
            black_box(solver.update(run.t[k], &run.x[k]).unwrap());
            k += 1;
        }
        upd.push(s.elapsed().as_secs_f64() / batch as f64);
        let u = solver.solution().to_vec();
        let s = Instant::now();
        for _ in 0..batch {
            solver
                .evaluate_residual(run.t[k], &run.x[k], &u, &mut f)
                .unwrap();
            black_box(&f);
        }
        res.push(s.elapsed().as_secs_f64() / batch as f64);
    }
    let evals = solver.settings().kmax + 2;
    print_ratio(name, median(upd), median(res), evals);
}

/// One update of each standard problem, with criterion and side by side with F.
fn updates(c: &mut Criterion) {
    let mut group = c.benchmark_group("update");
    let x = [0.1, 0.5, 0.0, 0.0];
    let mut hand = warmed(
        CartPole::default(),
        cartpole_settings(100, 10),
        &x,
        &[0.01],
        3000,
    );
    let mut derived = warmed(
        DerivedCartPole::new(),
        cartpole_settings(100, 10),
        &x,
        &[0.01],
        3000,
    );
    // The haptic problem replays the states of its own closed loop (active safety,
    // uncooperative), so every update sees the manoeuvre as it happens.
    let ctl = Controller::default();
    let scenario = Scenario::single(Mode::ActiveSafety, Cooperation::Uncooperative);
    let trajectory = run_adaptive(HapticBarrier::new(), &scenario, &ctl).unwrap();
    let mut haptic_model = HapticBarrier::new();
    haptic_model.set_mode(Mode::ActiveSafety, Cooperation::Uncooperative);
    let mut haptic = SingleShooting::new(haptic_model, ctl.settings()).unwrap();
    let init = InitSettings {
        tolerance: 1e-10,
        ..InitSettings::default()
    };
    haptic
        .init_dense_newton(0.0, &trajectory.x[0], &[0.0, 0.0], &init)
        .unwrap();
    let start = haptic.clone();
    let hex_settings = Settings {
        stages: 50,
        kmax: 6,
        horizon: Horizon::fixed(1.0),
        sampling_time: 1e-3,
        zeta: Some(1000.0),
        measure_error_after: false,
        ..Settings::plain()
    };
    let xq = [0.0; 12];
    let hover = 1.44 * 9.80665 / 6.0;
    let mut hex = warmed(hexacopter(), hex_settings, &xq, &[hover; 6], 100);
    let mut t = 3.0;
    group.bench_function("cartpole_ss_n100_k10_hand_written", |b| {
        b.iter(|| {
            t += 1e-3;
            black_box(hand.update(t, &x).unwrap())
        })
    });
    group.bench_function("cartpole_ss_n100_k10_derived", |b| {
        b.iter(|| {
            t += 1e-3;
            black_box(derived.update(t, &x).unwrap())
        })
    });
    let mut k = 0;
    group.bench_function("haptic_n10_k12_rk4x2", |b| {
        b.iter(|| {
            if k == trajectory.t.len() {
                k = 0;
                haptic = start.clone();
            }
            let info = haptic.update(trajectory.t[k], &trajectory.x[k]).unwrap();
            k += 1;
            black_box(info)
        })
    });
    let mut tq = 0.1;
    group.bench_function("hexacopter_ss_n50_k6", |b| {
        b.iter(|| {
            tq += 1e-3;
            black_box(hex.update(tq, &xq).unwrap())
        })
    });
    group.finish();
    report(
        "cart-pole SS N=100 kmax=10 (hand-written)",
        &mut hand,
        &x,
        100.0,
    );
    report(
        "cart-pole SS N=100 kmax=10 (derived)",
        &mut derived,
        &x,
        100.0,
    );
    // The same with the next state predicted by RK4 holding the updated input: four evaluations
    // of f per update instead of one.
    let rk4_updated = Settings {
        prediction: Prediction {
            integrator: Integrator::Rk4 { substeps: 1 },
            input: HeldInput::Updated,
        },
        ..cartpole_settings(100, 10)
    };
    let variant = |name: &str, settings: Settings| {
        let mut solver = warmed(DerivedCartPole::new(), settings, &x, &[0.01], 3000);
        report(name, &mut solver, &x, 100.0);
    };
    variant(
        "cart-pole SS N=100 kmax=10 (derived), RK4 prediction of the updated input",
        rk4_updated,
    );
    // RK4 stages (one step each) instead of Euler's: four evaluations of f and of its
    // vector–Jacobian product per stage.
    let rk4_stages = Settings {
        integrator: Integrator::Rk4 { substeps: 1 },
        ..cartpole_settings(100, 10)
    };
    variant(
        "cart-pole SS N=100 kmax=10 (derived), RK4 stages",
        rk4_stages,
    );
    let mut haptic = start.clone();
    for k in 0..500 {
        haptic.update(trajectory.t[k], &trajectory.x[k]).unwrap();
    }
    report_replay(
        "haptic N=10 kmax=12 RK4×2 (derived)",
        &mut haptic,
        &trajectory,
        500,
    );
    report("hexacopter SS N=50 kmax=6 (derived)", &mut hex, &xq, 100.0);
}

/// A multiple-shooting solver after `warmup` updates at a fixed state, U from the zero-horizon
/// problem as the reference implementation starts it.
fn warmed_ms<O: Ocp>(
    ocp: O,
    settings: Settings,
    dummies: Dummies,
    x: &[f64],
    guess: &[f64],
    warmup: usize,
) -> MultipleShooting<O> {
    let mut solver = MultipleShooting::new(ocp, settings).unwrap();
    solver.set_dummies(dummies);
    solver
        .init_zero_horizon(0.0, x, guess, &InitSettings::default())
        .unwrap();
    for k in 0..warmup {
        solver.update(k as f64 * settings.sampling_time, x).unwrap();
    }
    solver
}

/// Like [`report`] for multiple shooting, against a single-shooting residual of the same
/// problem and U.
fn report_ms<O: Ocp + Clone>(name: &str, solver: &mut MultipleShooting<O>, x: &[f64], t0: f64) {
    let mut reference = SingleShooting::new(solver.ocp().clone(), *solver.settings()).unwrap();
    let u = solver.solution().to_vec();
    report_against(name, solver, &mut reference, &u, x, t0);
}

/// Multiple shooting on the reference configurations.
fn multiple_shooting(c: &mut Criterion) {
    let mut group = c.benchmark_group("update_ms");
    let x = [0.1, 0.5, 0.0, 0.0];
    let cartpole = Settings {
        sampling_time: 1e-3,
        zeta: Some(1000.0),
        fd_step: 1e-8,
        kmax: 5,
        stages: 100,
        horizon: Horizon::fixed(2.0),
        measure_error_after: false,
        ..Settings::plain()
    };
    let mut cp = warmed_ms(
        CartPole::default(),
        cartpole,
        Dummies::Unknowns,
        &x,
        &[0.01],
        1000,
    );
    let mut cp_derived = warmed_ms(
        DerivedCartPole::new(),
        cartpole,
        Dummies::Unknowns,
        &x,
        &[0.01],
        1000,
    );
    let mut t = 3.0;
    group.bench_function("cartpole_ms_n100_k5_hand_written", |b| {
        b.iter(|| {
            t += 1e-3;
            black_box(cp.update(t, &x).unwrap())
        })
    });
    group.bench_function("cartpole_ms_n100_k5_derived", |b| {
        b.iter(|| {
            t += 1e-3;
            black_box(cp_derived.update(t, &x).unwrap())
        })
    });
    let hex_settings = Settings {
        stages: 50,
        kmax: 6,
        horizon: Horizon::growing(1.0, 1.0),
        sampling_time: 1e-3,
        zeta: Some(1000.0),
        fd_step: 1e-8,
        measure_error_after: false,
        ..Settings::plain()
    };
    let xq = [0.0; 12];
    let hover = 1.44 * 9.80665 / 6.0;
    let mut hex = warmed_ms(
        hexacopter(),
        hex_settings,
        Dummies::Unknowns,
        &xq,
        &[hover; 6],
        1000,
    );
    let mut hex_closed = warmed_ms(
        hexacopter(),
        hex_settings,
        Dummies::ClosedForm,
        &xq,
        &[hover; 6],
        1000,
    );
    let robot_settings = Settings {
        stages: 50,
        kmax: 10,
        horizon: Horizon::growing(1.5, 1.0),
        sampling_time: 1e-3,
        zeta: Some(1000.0),
        fd_step: 1e-8,
        measure_error_after: false,
        ..Settings::plain()
    };
    // Beside the first obstacle, so its Fischer–Burmeister condition is in play.
    let xr = [0.5, -0.2, -0.5];
    let mut robot = warmed_ms(
        MobileRobot::default(),
        robot_settings,
        Dummies::ClosedForm,
        &xr,
        &[0.1, 0.1],
        1000,
    );
    let mut tq = 1.0;
    group.bench_function("hexacopter_ms_n50_k6", |b| {
        b.iter(|| {
            tq += 1e-3;
            black_box(hex.update(tq, &xq).unwrap())
        })
    });
    let pendubot_settings = Settings {
        measure_error_after: false,
        ..swing_up_settings()
    };
    // Held upright (a fixed state elsewhere is not one the pendulum can hold: its bound
    // saturates and the update diverges).
    let xp = [std::f64::consts::PI, 0.0, 0.0, 0.0];
    let mut pendubot = warmed_ms(
        Pendubot::default(),
        pendubot_settings,
        Dummies::Unknowns,
        &xp,
        &[0.01],
        1000,
    );
    let mut tp = 1.0;
    group.bench_function("pendubot_ms_n50_k5", |b| {
        b.iter(|| {
            tp += 1e-3;
            black_box(pendubot.update(tp, &xp).unwrap())
        })
    });
    // Held at a fixed state for long, the closed-form dummies' bounds become active and their
    // closed form singular: these restart from the warmed solver every 500 updates.
    let (hex_start, robot_start) = (hex_closed.clone(), robot.clone());
    let mut k = 0;
    group.bench_function("hexacopter_ms_n50_k6_closed_form", |b| {
        b.iter(|| {
            k += 1;
            if k % 500 == 0 {
                hex_closed = hex_start.clone();
            }
            black_box(
                hex_closed
                    .update(1.0 + (k % 500) as f64 * 1e-3, &xq)
                    .unwrap(),
            )
        })
    });
    group.bench_function("mobile_robot_ms_n50_k10_closed_form", |b| {
        b.iter(|| {
            k += 1;
            if k % 500 == 0 {
                robot = robot_start.clone();
            }
            black_box(robot.update(1.0 + (k % 500) as f64 * 1e-3, &xr).unwrap())
        })
    });
    hex_closed = hex_start;
    robot = robot_start;
    group.finish();
    report_ms(
        "cart-pole MS N=100 kmax=5 (hand-written)",
        &mut cp,
        &x,
        100.0,
    );
    report_ms(
        "cart-pole MS N=100 kmax=5 (derived)",
        &mut cp_derived,
        &x,
        100.0,
    );
    report_ms("hexacopter MS N=50 kmax=6 (derived)", &mut hex, &xq, 100.0);
    report_ms(
        "hexacopter MS N=50 kmax=6, closed-form dummies (derived)",
        &mut hex_closed,
        &xq,
        1.0,
    );
    report_ms(
        "pendubot MS N=50 kmax=5 (derived)",
        &mut pendubot,
        &xp,
        100.0,
    );
    report_ms(
        "mobile robot MS N=50 kmax=10, closed-form dummies (derived)",
        &mut robot,
        &xr,
        1.0,
    );
}

/// Time per update against N (kmax = 10) and kmax (N = 100) on the derived cart-pole.
fn scaling(c: &mut Criterion) {
    let x = [0.1, 0.5, 0.0, 0.0];
    let mut group = c.benchmark_group("cartpole_scaling");
    let mut by_n = Vec::new();
    for n in [10, 25, 50, 100, 200, 400] {
        let mut solver = warmed(
            DerivedCartPole::new(),
            cartpole_settings(n, 10),
            &x,
            &[0.01],
            3000,
        );
        let mut t = 3.0;
        group.bench_with_input(BenchmarkId::new("stages", n), &n, |b, _| {
            b.iter(|| {
                t += 1e-3;
                black_box(solver.update(t, &x).unwrap())
            })
        });
        by_n.push((
            n as f64,
            report(&format!("cart-pole N={n} kmax=10"), &mut solver, &x, 100.0),
        ));
    }
    for kmax in [2, 5, 10, 20, 30] {
        let mut solver = warmed(
            DerivedCartPole::new(),
            cartpole_settings(100, kmax),
            &x,
            &[0.01],
            3000,
        );
        let mut t = 3.0;
        group.bench_with_input(BenchmarkId::new("kmax", kmax), &kmax, |b, _| {
            b.iter(|| {
                t += 1e-3;
                black_box(solver.update(t, &x).unwrap())
            })
        });
        report(
            &format!("cart-pole N=100 kmax={kmax}"),
            &mut solver,
            &x,
            100.0,
        );
    }
    group.finish();
    // Least-squares slope of log(time) against log(N) for N from 50 to 400.
    let pts: Vec<(f64, f64)> = by_n
        .iter()
        .filter(|p| p.0 >= 50.0)
        .map(|p| (p.0.ln(), p.1.ln()))
        .collect();
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    println!("cart-pole: time per update ∝ N^{slope:.3} for N from 50 to 400");
}

/// Derived against hand-written model functions of the cart-pole.
fn model_functions(c: &mut Criterion) {
    let hand = CartPole::default();
    let derived = DerivedCartPole::new();
    let x = [0.3, 2.0, -0.4, 1.1];
    let u = [3.0];
    let lam = [0.2, -0.7, 1.3, 0.4];
    let mut group = c.benchmark_group("cartpole_model");
    macro_rules! pair {
        ($name:literal, $call:expr) => {{
            group.bench_function(concat!($name, "_hand_written"), |b| b.iter(|| $call(&hand)));
            group.bench_function(concat!($name, "_derived"), |b| b.iter(|| $call(&derived)));
        }};
    }
    fn h_grad<O: Ocp>(o: &O, x: &[f64], u: &[f64], lam: &[f64]) -> f64 {
        let (mut hx, mut hu) = ([0.0; 4], [0.0; 1]);
        o.h_grad(
            0.0,
            black_box(x),
            black_box(u),
            &[],
            black_box(lam),
            &[],
            &mut hx,
            &mut hu,
        );
        hx[1] + hu[0]
    }
    fn f<O: Ocp>(o: &O, x: &[f64], u: &[f64]) -> f64 {
        let mut dx = [0.0; 4];
        o.f(0.0, black_box(x), black_box(u), &[], &mut dx);
        dx[3]
    }
    fn f_vjp<O: Ocp>(o: &O, x: &[f64], u: &[f64], lam: &[f64]) -> f64 {
        let (mut ox, mut ou) = ([0.0; 4], [0.0; 1]);
        o.f_vjp(
            0.0,
            black_box(x),
            black_box(u),
            &[],
            black_box(lam),
            &mut ox,
            &mut ou,
        );
        ox[1] + ou[0]
    }
    pair!("h_grad", |o| black_box(h_grad(o, &x, &u, &lam)));
    pair!("f", |o| black_box(f(o, &x, &u)));
    pair!("f_vjp", |o| black_box(f_vjp(o, &x, &u, &lam)));
    // The sine and cosine each side uses: the system library's (hand-written) and libm's
    // (generated code), at the pendulum angle above.
    group.bench_function("sin_cos_system", |b| {
        b.iter(|| black_box(black_box(x[1]).sin_cos()))
    });
    group.bench_function("sin_cos_libm", |b| {
        b.iter(|| black_box(cgmres::math::sin_cos(black_box(x[1]))))
    });
    group.finish();
}

/// The initialisers, for context: dense Newton on the haptic problem, zero-horizon on the cart-pole.
fn initialisation(c: &mut Criterion) {
    let ctl = Controller::default();
    let xh = [0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 0.5, 1.0];
    let init = InitSettings {
        tolerance: 1e-10,
        ..InitSettings::default()
    };
    let mut group = c.benchmark_group("init");
    let mut haptic = SingleShooting::new(HapticBarrier::new(), ctl.settings()).unwrap();
    group.bench_function("haptic_dense_newton", |b| {
        b.iter(|| {
            black_box(
                haptic
                    .init_dense_newton(0.0, &xh, &[0.0, 0.0], &init)
                    .unwrap(),
            )
        })
    });
    // The Clarabel QP of the linearisation around that solution (the flagship's cross-check).
    haptic
        .init_dense_newton(0.0, &xh, &[0.0, 0.0], &init)
        .unwrap();
    group.bench_function("haptic_clarabel_qp", |b| {
        b.iter(|| black_box(cgmres::qp::cross_check(&haptic, 0.0, &xh).unwrap()))
    });
    // The one-call reset where tracking is lost for good (`init_zero_horizon` at the measured
    // state), side by side with an update of the same solver (the flagship's settings).
    let mut updating = haptic.clone();
    let mut resetting = haptic.clone();
    let (reset, update) = side_by_side(
        ctl.sampling_time,
        0.0,
        |_| {
            black_box(
                resetting
                    .init_zero_horizon(0.0, &xh, &[0.0, 0.0], &init)
                    .unwrap(),
            );
        },
        |t| {
            black_box(updating.update(t, &xh).unwrap());
        },
    );
    println!(
        "haptic N=10: zero-horizon reset {:.2} µs against an update {:.2} µs, ratio {:.3}",
        reset * 1e6,
        update * 1e6,
        reset / update
    );
    // The safety filter on the applied input (`safe_input`), side by side with the same update:
    // where the input is inside (one prediction) and where it moves (gain rates of −500 at
    // B_A = 0.5, K_A = 1 would empty both gains within the sample: one Gauss–Newton round, as
    // the gains are linear in their rates, so 1 + (NU + 1) = 4 predictions).
    let mut filtering = haptic.clone();
    for (name, rate) in [("inside", 0.0), ("moving", -500.0)] {
        let (filter, update) = side_by_side(
            ctl.sampling_time,
            0.0,
            |_| {
                let mut u = [rate, rate];
                black_box(filtering.safe_input(0.0, &xh, &mut u).unwrap());
            },
            |t| {
                black_box(updating.update(t, &xh).unwrap());
            },
        );
        let mut u = [rate, rate];
        let safety = filtering.safe_input(0.0, &xh, &mut u).unwrap();
        println!(
            "haptic N=10: safety filter {name} ({} predictions, moved: {}) {:.3} µs against an \
             update {:.2} µs, ratio {:.4}",
            safety.predictions,
            safety.moved,
            filter * 1e6,
            update * 1e6,
            filter / update
        );
    }
    group.bench_function("haptic_safe_input_moving", |b| {
        b.iter(|| {
            let mut u = [-500.0, -500.0];
            black_box(filtering.safe_input(0.0, &xh, &mut u).unwrap())
        })
    });
    let mut cart = SingleShooting::new(CartPole::default(), cartpole_settings(100, 10)).unwrap();
    group.bench_function("cartpole_zero_horizon", |b| {
        b.iter(|| {
            black_box(
                cart.init_zero_horizon(0.0, &[0.0; 4], &[0.01], &init)
                    .unwrap(),
            )
        })
    });
    group.finish();
}

/// The worst case of bounded recovery: threshold 0, so every update spends its budget (22
/// evaluations: two Newton directions of 10 GMRES products and a trial each), against the same
/// solver without recovery, interleaved; the ratio the budget predicts is (12 + 22)/12. Then
/// the same with the budget spent on the continuation's GMRES beyond kmax instead, where an
/// iteration costs more than an evaluation as they grow (its Gram–Schmidt): against the count of
/// evaluations and against the count with GMRES's own growth, both unit costs timed alongside.
fn recovery(c: &mut Criterion) {
    let mut group = c.benchmark_group("recovery");
    let x = [0.1, 0.5, 0.0, 0.0];
    let nominal = cartpole_settings(100, 10);
    let budget = 22;
    // Without the state path: at the measured state its judgement ends the Newton steps once
    // they stop helping (here at rounding level, after one direction: 11 of the 22 spent,
    // ratio 1.99 against the count's 1.92), which is not the worst case; its own evaluations
    // are inside the same budget.
    let recovering = Settings {
        recovery: cgmres::Recovery {
            threshold: 0.0,
            budget: cgmres::Budget::Evaluations(budget),
            krylov: 10,
            follow_path: false,
        },
        ..nominal
    };
    let mut plain = warmed(DerivedCartPole::new(), nominal, &x, &[0.01], 3000);
    let mut worst = warmed(DerivedCartPole::new(), recovering, &x, &[0.01], 3000);
    let (rec, nom, spent) = against(&mut worst, &mut plain, &x);
    let evals = nominal.kmax + 2;
    println!(
        "cart-pole SS N=100 kmax=10, recovery at every update ({spent} of {budget} evaluations \
         spent): median update {:.2} µs against {:.2} µs without, ratio {:.3}, predicted \
         ({evals} + {spent})/{evals} = {:.3}",
        rec * 1e6,
        nom * 1e6,
        rec / nom,
        (evals + spent) as f64 / evals as f64
    );
    // The default recovery (`Recovery::ON`: 16 plain updates' worth, 192 evaluations here,
    // directions of 40 products) at every update, the state path included.
    let default_budget = Recovery::ON.budget.evaluations(nominal.kmax);
    let on_settings = Settings {
        recovery: Recovery {
            threshold: 0.0,
            ..Recovery::ON
        },
        ..nominal
    };
    let mut on = warmed(DerivedCartPole::new(), on_settings, &x, &[0.01], 3000);
    let (rec_on, nom_on, on_spent) = against(&mut on, &mut plain, &x);
    println!(
        "cart-pole SS N=100 kmax=10, the default recovery at every update ({on_spent} of \
         {default_budget} evaluations spent): median update {:.2} µs against {:.2} µs without, \
         ratio {:.3}, predicted by the count ({evals} + {on_spent})/{evals} = {:.3}",
        rec_on * 1e6,
        nom_on * 1e6,
        rec_on / nom_on,
        (evals + on_spent) as f64 / evals as f64
    );
    // The continuation's extension: a budget of 30 with directions of 40 (so Newton never
    // runs) and a threshold 500 times below the nominal solver's error, so that the first
    // update from its solution extends GMRES while Δt·‖r‖ > threshold/2, up to 30 iterations
    // more. Timed on fresh clones (cloned outside the timing), against the first update of
    // fresh clones of the same solver without recovery.
    let t0 = 3.5;
    let steady = plain.update(t0, &x).unwrap().error_before;
    let extending = Settings {
        recovery: cgmres::Recovery {
            threshold: steady / 500.0,
            budget: cgmres::Budget::Evaluations(30),
            krylov: 40,
            follow_path: true,
        },
        ..nominal
    };
    let from = |settings| {
        let mut solver = SingleShooting::new(DerivedCartPole::new(), settings).unwrap();
        solver.init_with_solution(t0, plain.solution()).unwrap();
        solver
    };
    let (start, start_nominal) = (from(extending), from(nominal));
    let iterations = start.clone().update(t0, &x).unwrap().gmres.iterations;
    // The first update of fresh clones, both sides alike (cold in cache alike).
    let first_updates = |start: &SingleShooting<DerivedCartPole>, batch| {
        let mut fresh: Vec<_> = (0..batch).map(|_| start.clone()).collect();
        let s = Instant::now();
        for solver in &mut fresh {
            black_box(solver.update(t0, &x).unwrap());
        }
        s.elapsed().as_secs_f64() / batch as f64
    };
    let (batches, batch) = if measuring() { (31, 50) } else { (3, 2) };
    let (mut ext, mut nom) = (Vec::new(), Vec::new());
    for _ in 0..batches {
        ext.push(first_updates(&start, batch));
        nom.push(first_updates(&start_nominal, batch));
    }
    let (ext, nom) = (median(ext), median(nom));
    // What the configuration predicts: the nominal update, plus an evaluation per iteration
    // beyond kmax, plus the Krylov basis grown from kmax to that many vectors (Gram–Schmidt
    // against each earlier vector). Both unit costs measured here, interleaved: F at the
    // solution, and GMRES itself at each size on an operator that costs next to nothing.
    let (f_time, gmres_small, gmres_large) = extension_unit_costs(&mut plain, t0, &x, iterations);
    let predicted =
        1.0 + ((iterations - nominal.kmax) as f64 * f_time + gmres_large - gmres_small) / nom;
    println!(
        "cart-pole SS N=100 kmax=10, continuation extended within a budget of 30 ({iterations} \
         GMRES iterations): median update {:.2} µs against {:.2} µs without, ratio {:.3}; \
         predicted by the count of evaluations ({iterations} + 2)/{evals} = {:.3}, by the \
         evaluations and the Krylov basis (F {:.3} µs, GMRES alone {:.2} µs at {} and {:.2} µs \
         at {iterations} iterations) {:.3}",
        ext * 1e6,
        nom * 1e6,
        ext / nom,
        (iterations + 2) as f64 / evals as f64,
        f_time * 1e6,
        gmres_small * 1e6,
        nominal.kmax,
        gmres_large * 1e6,
        predicted
    );
    let mut t = 10.0;
    group.bench_function("cartpole_ss_n100_k10_recovery_worst_case", |b| {
        b.iter(|| {
            t += 1e-3;
            black_box(worst.update(t, &x).unwrap())
        })
    });
    group.finish();
}

/// A solver that recovers at every update against `plain`, both at the fixed state `x`,
/// interleaved: its median update, plain's, and the evaluations its last update spent.
fn against<S: Solver>(recovering: &mut S, plain: &mut S, x: &[f64]) -> (f64, f64, usize) {
    let mut spent = 0;
    let (rec, nom) = side_by_side(
        1e-3,
        3.0,
        |t| {
            spent = recovering.update(t, x).unwrap().recovery_evaluations;
        },
        |t| {
            black_box(plain.update(t, x).unwrap());
        },
    );
    (rec, nom, spent)
}

/// A diagonal operator: what GMRES costs beyond the operator's products.
struct Diagonal(Vec<f64>);

impl cgmres::LinearOperator for Diagonal {
    fn dim(&self) -> usize {
        self.0.len()
    }
    fn apply(&mut self, v: &[f64], out: &mut [f64]) -> Result<(), cgmres::Error> {
        for ((o, vi), d) in out.iter_mut().zip(v).zip(&self.0) {
            *o = d * vi;
        }
        Ok(())
    }
}

/// Medians (seconds) of interleaved batches of one residual evaluation of `solver`'s problem at
/// its solution, and of GMRES on as many unknowns for the solver's kmax and for `iterations`
/// iterations, on a diagonal operator (distinct entries, so that no breakdown stops it early).
/// GMRES is timed as the updates are: the first solve of fresh clones of a workspace, whose
/// basis is then cold in cache.
fn extension_unit_costs(
    solver: &mut SingleShooting<DerivedCartPole>,
    t: f64,
    x: &[f64],
    iterations: usize,
) -> (f64, f64, f64) {
    let u = solver.solution().to_vec();
    let n = u.len();
    let mut f = vec![0.0; n];
    let mut op = Diagonal((0..n).map(|i| 1.0 + i as f64 / n as f64).collect());
    let b: Vec<f64> = (0..n).map(|i| 1.0 + (i % 7) as f64).collect();
    let small = cgmres::MatrixFreeGmres::new(n, solver.settings().kmax);
    let large = cgmres::MatrixFreeGmres::new(n, iterations);
    let mut y = vec![0.0; n];
    let (batches, batch) = if measuring() { (31, 50) } else { (3, 2) };
    let mut first_solves = |start: &cgmres::MatrixFreeGmres, expected: usize| {
        let mut fresh: Vec<_> = (0..batch).map(|_| start.clone()).collect();
        let s = Instant::now();
        for gmres in &mut fresh {
            let info = gmres.solve(&mut op, &b, &mut y, 0.0).unwrap();
            assert_eq!(info.iterations, expected);
        }
        s.elapsed().as_secs_f64() / batch as f64
    };
    let (mut tf, mut ts, mut tl) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..batches {
        let s = Instant::now();
        for _ in 0..batch {
            solver.evaluate_residual(t, x, &u, &mut f).unwrap();
            black_box(&f);
        }
        tf.push(s.elapsed().as_secs_f64() / batch as f64);
        ts.push(first_solves(&small, small.kmax()));
        tl.push(first_solves(&large, iterations));
    }
    (median(tf), median(ts), median(tl))
}

/// The worst case the default parameter path adds: a parameter that changes before every
/// update, so that every update follows a path (one evaluation of F at the application's
/// values, and, with `measure_error_after` off as here, one for the path's own error after),
/// side by side with the same update without a change.
fn parameter_path(c: &mut Criterion) {
    let mut group = c.benchmark_group("parameter_path");
    let x = [0.1, 0.5, 0.0, 0.0];
    let nominal = cartpole_settings(100, 10);
    let mut plain = warmed(DerivedCartPole::new(), nominal, &x, &[0.01], 3000);
    let mut following = warmed(DerivedCartPole::new(), nominal, &x, &[0.01], 3000);
    let mut flip = false;
    // Whether the update followed a path.
    let mut step = move |solver: &mut SingleShooting<DerivedCartPole>, t: f64| {
        flip = !flip;
        solver.ocp_mut().x_ref[0] = if flip { 1.0 } else { 0.0 };
        let info = solver.update(t, &x).unwrap();
        black_box(info).parameter_fraction.is_some()
    };
    let mut followed = 0usize;
    let (path, nom) = side_by_side(
        1e-3,
        3.0,
        |t| followed += usize::from(step(&mut following, t)),
        |t| {
            black_box(plain.update(t, &x).unwrap());
        },
    );
    let evals = nominal.kmax + 2;
    println!(
        "cart-pole SS N=100 kmax=10, a changed parameter before every update ({followed} \
         followed): median update {:.2} µs against {:.2} µs without, ratio {:.3}, predicted by \
         the evaluations {:.3}",
        path * 1e6,
        nom * 1e6,
        path / nom,
        (evals + 2) as f64 / evals as f64
    );
    let mut t = 10.0;
    group.bench_function("cartpole_ss_n100_k10_parameter_changed_every_update", |b| {
        b.iter(|| {
            t += 1e-3;
            step(&mut following, t)
        })
    });
    group.finish();
}

criterion_group!(
    benches,
    updates,
    recovery,
    parameter_path,
    multiple_shooting,
    scaling,
    model_functions,
    initialisation
);
criterion_main!(benches);
