//! Tail latency: each standard problem's own closed loop (its example's settings, the model as
//! the plant), 10,000 updates at 1 ms timed one by one: median, 99th percentile and maximum; and
//! how much of the tail is the machine: the same number of busy-waits of the median's length,
//! timed the same way. (`cargo test --benches` runs each loop for 20 updates.)

use std::hint::black_box;
use std::time::{Duration, Instant};

use cgmres::sim::{simulate, ClosedLoop, Log};
use cgmres::{Dummies, InitSettings, Ocp, SingleShooting, Solver};
use cgmres_examples::problems::cartpole::{
    multiple_shooting_settings, single_shooting_settings, CartPole,
};
use cgmres_examples::problems::hexacopter::{self, hexacopter};
use cgmres_examples::problems::mobile_robot::{self, MobileRobot};
use cgmres_examples::problems::pendubot::{swing_up_settings, Pendubot};
use cgmres_examples::report::{multiple_shooting_run, update_times};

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
    let (med, p99, max) = update_times(log);
    let (smed, sp99, smax) = spin(log.len().max(1), Duration::from_secs_f64(med * 1e-6));
    println!(
        "{name:<34} {:6} updates: median {med:7.1} µs, p99 {p99:7.1} ({:.2}×), max {max:8.1} ({:.1}×); spin of the median: p99 {:.2}×, max {:.1}×",
        log.len(),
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
    let ms = |log: Result<Log, String>| log.unwrap_or_else(|e| panic!("{e}"));
    row(
        "cart-pole, multiple shooting",
        &ms(multiple_shooting_run(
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
        &ms(multiple_shooting_run(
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
        &ms(multiple_shooting_run(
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
        &ms(multiple_shooting_run(
            &MobileRobot::default(),
            mobile_robot::example_settings(),
            Dummies::ClosedForm,
            &[0.0; 3],
            &[0.1, 0.1],
            duration(),
        )),
    );
}
