//! Recovery along the state path (`Recovery::follow_path`, `UpdateInfo::state_fraction`).
//!
//! The stress suite's cart-pole with dummy-input bounds (|u| ≤ 15, |y| ≤ 1.8), with the suite's
//! settings (T = 1 s, N = 50, kmax = 10, a recovery budget of 50): upright at rest, then pushed
//! (θ̇ += 1 rad/s). At the push, ‖F‖ at the measured state is about 240. Newton from the
//! solution there is checked first, as the independent reference: dense Newton (LU on the
//! finite-difference Jacobian, halved steps) does not converge at the pushed state, while dense
//! Newton along the straight path from the pre-push state in tenths converges at each point, to
//! a force of about −9.4 N (the cart moves under the pole). Then the closed loop in single
//! shooting: with the path, the updates follow it within a few samples, reach the same branch,
//! and catch the pole; without it, recovery at the pushed state stalls with the force on the
//! wrong side. Multiple shooting needs no path: the push enters its first defect, which its
//! continuation takes away at the rate ζ, and it reaches the same branch at once.

use cgmres::sim::rk4_step;
use cgmres::{
    HeldInput, InitSettings, Integrator, MultipleShooting, Ocp, Prediction, Settings,
    SingleShooting, Solver,
};
use cgmres_examples::stress::{cartpole_settings, models::CartPoleDummy as CartPole, RECOVERY};
use std::f64::consts::PI;

fn settings(follow_path: bool) -> Settings {
    Settings {
        prediction: Prediction {
            integrator: Integrator::Rk4 { substeps: 1 },
            input: HeldInput::Updated,
        },
        recovery: cgmres::Recovery {
            follow_path,
            ..RECOVERY
        },
        precondition_dummies: Some(true),
        ..cartpole_settings()
    }
}

const UPRIGHT: [f64; 4] = [0.0, PI, 0.0, 0.0];
const PUSH: f64 = 0.5;

fn started(follow_path: bool) -> SingleShooting<CartPole> {
    ready(SingleShooting::new(CartPole::default(), settings(follow_path)).unwrap())
}

fn ready<S: Solver<Problem = CartPole>>(mut solver: S) -> S {
    let init = InitSettings {
        tolerance: 1e-10,
        ..InitSettings::default()
    };
    solver
        .init_dense_newton(0.0, &UPRIGHT, &[0.0], &init)
        .unwrap();
    solver
}

fn refine() -> InitSettings {
    InitSettings {
        tolerance: 1e-8,
        max_iterations: 60,
        ..InitSettings::default()
    }
}

/// What a closed loop to 1.5 s saw: the state at the end, ‖F‖ there, the first applied force
/// after the push, and the updates that worked short of the measured state.
struct Loop {
    x: Vec<f64>,
    error: f64,
    first_force: f64,
    short: usize,
    last_short: f64,
    /// ‖F‖ after recovery at the push (at the path's point where it followed the path).
    recovered: f64,
}

fn closed_loop<S: Solver<Problem = CartPole>>(mut solver: S) -> Loop {
    let plant = CartPole::default();
    let dt = solver.settings().sampling_time;
    let (mut x, mut work, mut w) = (UPRIGHT.to_vec(), vec![0.0; 20], vec![0.0; CartPole::NW]);
    let (mut first_force, mut short, mut last_short) = (f64::NAN, 0, 0.0);
    let mut recovered = f64::NAN;
    for k in 0..1500 {
        let t = k as f64 * dt;
        if k == (PUSH / dt) as usize {
            x[3] += 1.0;
        }
        if let Ok(info) = solver.update(t, &x) {
            if k == (PUSH / dt) as usize {
                recovered = info.error_recovered.unwrap_or(f64::NAN);
            }
            if info.state_fraction.is_some_and(|f| f < 1.0) {
                short += 1;
                last_short = t;
            }
        }
        let u = solver.projected_input().to_vec();
        if k == (PUSH / dt) as usize {
            first_force = u[0];
        }
        let mut f = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| {
            plant.signals(t, &mut w);
            plant.f(t, x, u, &w, dx);
        };
        rk4_step(&mut f, t, dt, &mut x, &u, &mut work);
    }
    let error = solver.optimality_error(1.5, &x).unwrap();
    Loop {
        x,
        error,
        first_force,
        short,
        last_short,
        recovered,
    }
}

#[test]
fn dense_newton_needs_the_path_to_reach_the_pushed_solution() {
    let solver = started(true);
    let mut pushed = UPRIGHT;
    pushed[3] += 1.0;
    // The solution at the push time for the upright state, by the solver's own updates.
    let mut at_push = solver.clone();
    let dt = at_push.settings().sampling_time;
    for k in 0..(PUSH / dt) as usize {
        at_push.update(k as f64 * dt, &UPRIGHT).unwrap();
    }
    // Straight at the pushed state: no convergence.
    let mut direct = at_push.clone();
    let info = direct
        .refine_dense_newton(PUSH, &pushed, &refine())
        .unwrap();
    assert!(!info.converged && info.error > 10.0, "{info:?}");
    // Along the path in tenths: each point converges, to a force below −9 N.
    let mut along = at_push.clone();
    for j in 1..=10 {
        let s = j as f64 / 10.0;
        let point: Vec<f64> = UPRIGHT
            .iter()
            .zip(&pushed)
            .map(|(a, b)| a + s * (b - a))
            .collect();
        let info = along.refine_dense_newton(PUSH, &point, &refine()).unwrap();
        assert!(info.converged && info.iterations <= 8, "s = {s}: {info:?}");
    }
    let force = along.input()[0];
    assert!((-10.0..-9.0).contains(&force), "{force}");
}

#[test]
fn the_path_catches_the_pushed_pole_on_the_branch_newton_alone_misses() {
    let with = closed_loop(started(true));
    followed_and_caught(&with);
    assert!(with.last_short < PUSH + 0.05, "{}", with.last_short);
    // Without the path, Newton at the pushed state stalls (‖F‖ above 100, of about 240) with
    // the force on the wrong side: a state an application would take for lost (the stress
    // suite's rule re-initialises above ‖F‖ = 1 after recovery, and its pole then fell).
    let without = closed_loop(started(false));
    assert!(without.short == 0);
    assert!(without.first_force > 0.0, "{}", without.first_force);
    assert!(without.recovered > 100.0, "{}", without.recovered);
}

/// Multiple shooting does not follow the state path (`Recovery::follow_path` is single
/// shooting's), and catches the pole on the dense path's branch from the first update.
#[test]
fn multiple_shooting_takes_the_push_in_its_first_defect() {
    let ms = MultipleShooting::new(CartPole::default(), settings(true)).unwrap();
    let run = closed_loop(ready(ms));
    // No update works short of the measured state, and the first force is already on the
    // dense path's branch.
    assert_eq!(run.short, 0);
    assert!(run.first_force < 0.0, "{}", run.first_force);
    caught(&run);
}

/// The updates worked short of the measured state for a few samples after the push, on the
/// branch the dense path reaches (the first force pushes the cart under the pole), and the pole
/// is caught.
fn followed_and_caught(run: &Loop) {
    assert!(run.short >= 1 && run.short <= 30, "{}", run.short);
    assert!(run.first_force < 0.0, "{}", run.first_force);
    caught(run);
}

/// The pole is caught: upright, nearly at rest, tracking.
fn caught(run: &Loop) {
    let x = &run.x;
    assert!(
        (x[1] - PI).abs() < 0.05 && x[3].abs() < 0.1 && run.error < 1e-3,
        "x = {x:?}, ‖F‖ = {}",
        run.error
    );
}
