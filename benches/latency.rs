//! Tail latency: each standard problem's own closed loop (its example's settings, the model as
//! the plant), 10,000 updates at 1 ms timed one by one: median, 99th percentile and maximum; and
//! how much of the tail is the machine: the same number of busy-waits of the median's length,
//! timed the same way. Then the reference C++ implementation's own four loops at its settings,
//! with the mean it reports, for `scripts/reference-side-by-side.py`. (`cargo test --benches`
//! runs each loop for 20 updates.)

use std::hint::black_box;
use std::time::{Duration, Instant};

use cgmres::sim::{rk4_step, simulate, ClosedLoop, Log};
use cgmres::{
    Dummies, Horizon, InitSettings, MultipleShooting, Ocp, Settings, SingleShooting, Solver,
};
use cgmres_examples::problems::cartpole::{
    multiple_shooting_settings, single_shooting_settings, CartPole, DerivedCartPole,
};
use cgmres_examples::problems::hexacopter::{self, hexacopter};
use cgmres_examples::problems::mobile_robot::{self, MobileRobot};
use cgmres_examples::problems::pendubot::{swing_up_settings, Pendubot};
use cgmres_examples::report::multiple_shooting_run;

fn measuring() -> bool {
    std::env::args().any(|a| a == "--bench")
}

/// Simulated seconds per loop: 10 s (10,000 updates) when measuring.
fn duration() -> f64 {
    if measuring() {
        10.0
    } else {
        0.02
    }
}

/// Median, p99 and max (µs) of `n` busy-waits of `length`, each timed like an update.
fn spin(n: usize, length: Duration) -> (f64, f64, f64) {
    let mut v: Vec<f64> = (0..n)
        .map(|_| {
            let s = Instant::now();
            while s.elapsed() < length {
                black_box(());
            }
            s.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    v.sort_by(|a, b| a.total_cmp(b));
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99), v[v.len() - 1])
}

fn row(name: &str, log: &Log) {
    row_of(name, &log.update_time);
}

/// Prints one closed loop's update times (`times`, seconds, one per update).
fn row_of(name: &str, times: &[f64]) {
    let mut v: Vec<f64> = times.iter().map(|s| s * 1e6).collect();
    v.sort_by(|a, b| a.total_cmp(b));
    let at = |q: f64| v.get(((v.len().max(1) - 1) as f64 * q).round() as usize);
    let (med, p99, max) = match (at(0.5), at(0.99), v.last()) {
        (Some(&a), Some(&b), Some(&c)) => (a, b, c),
        _ => (f64::NAN, f64::NAN, f64::NAN),
    };
    let mean = times.iter().sum::<f64>() * 1e6 / times.len().max(1) as f64;
    let (smed, sp99, smax) = spin(times.len().max(1), Duration::from_secs_f64(med * 1e-6));
    println!(
        "{name:<38} {:6} updates: median {med:7.1} µs, mean {mean:7.1}, p99 {p99:7.1} ({:.2}×), max {max:8.1} ({:.1}×); spin of the median: p99 {:.2}×, max {:.1}×",
        times.len(),
        p99 / med,
        max / med,
        sp99 / smed,
        smax / smed,
    );
}

fn main() {
    let config = ClosedLoop {
        duration: duration(),
        ..ClosedLoop::default()
    };
    println!("closed loops at 1 ms, each update timed (median, p99, max; × the median)");
    let cart = CartPole::default();
    let x0 = [0.0; 4];
    let plant = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| cart.f(t, x, u, &[], dx);
    let mut single = SingleShooting::new(cart.clone(), single_shooting_settings()).unwrap();
    single
        .init_zero_horizon(0.0, &x0, &[0.01], &InitSettings::default())
        .unwrap();
    row(
        "cart-pole, single shooting",
        &simulate(&mut single, plant, 0.0, &x0, &config, |_, _, _| {}),
    );
    row(
        "cart-pole, multiple shooting",
        &stopped(multiple_shooting_run(
            &cart,
            multiple_shooting_settings(),
            Dummies::Unknowns,
            &x0,
            &[0.01],
            duration(),
        )),
    );
    let hex = hexacopter();
    row(
        "hexacopter, multiple shooting",
        &stopped(multiple_shooting_run(
            &hex,
            hexacopter::example_settings(),
            Dummies::Unknowns,
            &[0.0; 12],
            &[hex.m * hex.g / 6.0; 6],
            duration(),
        )),
    );
    row(
        "pendubot, multiple shooting",
        &stopped(multiple_shooting_run(
            &Pendubot::default(),
            swing_up_settings(),
            Dummies::Unknowns,
            &[0.0; 4],
            &[0.01],
            duration(),
        )),
    );
    row(
        "mobile robot, multiple shooting",
        &stopped(multiple_shooting_run(
            &MobileRobot::default(),
            mobile_robot::example_settings(),
            Dummies::ClosedForm,
            &[0.0; 3],
            &[0.1, 0.1],
            duration(),
        )),
    );
    // The reference C++ implementation's own loops (BENCH_PROBLEMS.md, and its shipped
    // programs' settings): ζ = 1000, no error measured after the update, the dummies in closed
    // form (the reference condenses them too), x0 = 0 and 10 s; the mean is its own figure.
    println!("the reference implementation's loops (its settings; mean as it reports)");
    reference_loop(
        "cart-pole MS",
        &DerivedCartPole::default(),
        (5, 100, Horizon::fixed(2.0)),
        Dummies::ClosedForm,
        (&[0.0; 4], &[0.01]),
    );
    reference_loop(
        "hexacopter MS",
        &hex,
        (6, 50, Horizon::growing(1.0, 1.0)),
        Dummies::ClosedForm,
        (&[0.0; 12], &[hex.m * hex.g / 6.0; 6]),
    );
    // The pendubot's dummies as unknowns: at ζ = 1000 from this start the continuation itself
    // diverges within 10 updates, which the closed form follows (so do the unknowns with GMRES
    // solved out); the truncated GMRES of unknowns at kmax = 5 does not (BENCHMARKS.md,
    // 2026-12-24). The swing-up example runs at ζ = 300 (`swing_up_settings`). The reference's
    // pendubot model has other dynamics than this one: its row compares settings and sizes.
    reference_loop(
        "pendubot MS",
        &Pendubot::default(),
        (5, 50, Horizon::fixed(1.0)),
        Dummies::Unknowns,
        (&[0.0; 4], &[0.01]),
    );
    reference_loop(
        "mobile robot MS",
        &MobileRobot::default(),
        (10, 50, Horizon::fixed(1.5)),
        Dummies::ClosedForm,
        (&[0.0; 3], &[0.1, 0.1]),
    );
}

/// One of the reference implementation's loops, multiple shooting at its settings (kmax, N and
/// the horizon given; ζ = 1000, h = 1e-8, no error measured after the update) from (x0, guess),
/// in the reference's convention: the solver predicts the next state with the input it stepped
/// from (the default prediction), and the plant receives the updated solution's first input
/// (`Solver::input`), as the reference's programs apply it. `sim::simulate` applies the input
/// the prediction assumes (`Solver::applied_input`), which cannot express this mix; under
/// either consistent convention the cart-pole and pendubot loops here stop with a non-finite
/// residual within 1.4 s.
fn reference_loop<O: Ocp + Clone>(
    name: &str,
    model: &O,
    (kmax, stages, horizon): (usize, usize, Horizon),
    dummies: Dummies,
    (x0, guess): (&[f64], &[f64]),
) {
    let settings = Settings {
        sampling_time: 1e-3,
        zeta: Some(1000.0),
        fd_step: 1e-8,
        kmax,
        stages,
        horizon,
        measure_error_after: false,
        ..Settings::plain()
    };
    let mut solver = MultipleShooting::new(model.clone(), settings).unwrap();
    solver.set_dummies(dummies);
    let init = solver
        .init_zero_horizon(0.0, x0, guess, &InitSettings::default())
        .unwrap();
    assert!(init.converged, "{name}: {init:?}");
    let dt = settings.sampling_time;
    let steps = (duration() / dt).round() as usize;
    let (mut x, mut u) = (x0.to_vec(), vec![0.0; O::NU]);
    let mut work = vec![0.0; 5 * O::NX];
    let mut times = Vec::with_capacity(steps);
    let mut f = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| model.f(t, x, u, &[], dx);
    let h = dt / 10.0;
    for k in 0..steps {
        let t = k as f64 * dt;
        match solver.update(t, &x) {
            Ok(info) => times.push(info.elapsed.as_secs_f64()),
            Err(e) => {
                println!("(stopped at t = {t}: {e})");
                break;
            }
        }
        u.copy_from_slice(solver.input());
        for j in 0..10 {
            rk4_step(&mut f, t + j as f64 * h, h, &mut x, &u, &mut work);
        }
    }
    row_of(&format!("{name}, the reference's loop"), &times);
}

/// The log of a run that started, saying where it stopped if it did.
fn stopped(log: Result<Log, String>) -> Log {
    let log = log.unwrap_or_else(|e| panic!("{e}"));
    if let Some((t, e)) = &log.failure {
        println!("(stopped at t = {t}: {e})");
    }
    log
}
