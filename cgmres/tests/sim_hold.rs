//! `sim::simulate` with a failing update: `OnFailure::Stop` ends the run there, `OnFailure::Hold`
//! holds the last input over that sample and goes on, and the loop recovers.

use cgmres::sim::{simulate, ClosedLoop, OnFailure};
use cgmres::{
    Error, HeldInput, Horizon, InitSettings, Ocp, Prediction, Settings, SingleShooting, Solver,
};
use cgmres_testkit::fixtures::CartPole;

const UPRIGHT: [f64; 4] = [0.0, std::f64::consts::PI, 0.0, 0.0];
const FAULT: f64 = 0.2;

/// Balancing upright, slightly off: where every loop here starts.
const X0: [f64; 4] = [0.1, UPRIGHT[1] + 0.05, 0.0, 0.0];

/// The balancing cart-pole's solver, initialised at [`X0`], the plant receiving the updated
/// input; and the closed loop of 0.5 s that holds the input over a failed update or stops.
fn balancing(on_failure: OnFailure) -> (SingleShooting<CartPole>, ClosedLoop) {
    let settings = Settings {
        stages: 30,
        horizon: Horizon::fixed(1.0),
        prediction: Prediction::holding(HeldInput::Updated),
        ..Settings::default()
    };
    let mut solver = SingleShooting::new(CartPole::new(), settings).unwrap();
    solver
        .init_dense_newton(0.0, &X0, &[0.0], &InitSettings::default())
        .unwrap();
    let config = ClosedLoop {
        duration: 0.5,
        plant_substeps: 4,
        on_failure,
        ..ClosedLoop::default()
    };
    (solver, config)
}

fn run(on_failure: OnFailure) -> cgmres::sim::Log {
    let model = CartPole::new();
    let (mut solver, config) = balancing(on_failure);
    let plant = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| model.f(t, x, u, &[], dx);
    // One sample with a NaN parameter (the update at FAULT fails).
    simulate(&mut solver, plant, 0.0, &X0, &config, |t, _, s| {
        let fault = (t - FAULT).abs() < 1e-9;
        s.ocp_mut().m_c = if fault { f64::NAN } else { model.m_c };
    })
}

#[test]
fn stop_ends_the_run_at_the_failed_update() {
    let log = run(OnFailure::Stop);
    assert_eq!(log.len(), 200, "rows up to the sample before");
    assert_eq!(log.failed_updates, 1);
    let (t, e) = log.failure.clone().unwrap();
    assert!((t - FAULT).abs() < 1e-9 && matches!(e, Error::NonFiniteParameter(_)));
}

#[test]
fn hold_holds_the_last_input_and_goes_on() {
    let log = run(OnFailure::Hold);
    assert_eq!(log.len(), 500, "every sample");
    assert_eq!(log.failed_updates, 1);
    assert!(log.failure.is_some());
    let k = 200;
    assert!((log.t[k] - FAULT).abs() < 1e-9);
    assert!(log.error[k].is_nan());
    assert_eq!(log.input(k), log.input(k - 1), "the input held");
    // Every other update succeeds, and the loop is back on track soon after.
    assert!(log
        .error
        .iter()
        .enumerate()
        .all(|(j, e)| j == k || e.is_finite()));
    let max = |v: &[f64]| v.iter().fold(0.0f64, |m, &e| m.max(e));
    let (before, late) = (max(&log.error[k - 50..k]), max(&log.error[k + 10..]));
    assert!(
        late <= 2.0 * before,
        "‖F‖ {before:e} before the fault, {late:e} after"
    );
    let last = log.state(log.len() - 1);
    assert!(
        (last[1] - UPRIGHT[1]).abs() < 0.2,
        "still upright: {last:?}"
    );
}

/// A NaN measurement, given through the measurement hook, fails that sample's update and
/// leaves the plant as it was: the input is held, the next update succeeds from the true
/// state, and the loop stays on track. The solution's own first input is logged beside the
/// applied one, and the errors after and estimated beside the error before.
#[test]
fn a_nan_measurement_does_not_corrupt_the_plant() {
    use cgmres::sim::simulate_measured;
    let model = CartPole::new();
    let (mut solver, config) = balancing(OnFailure::Hold);
    let plant = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| model.f(t, x, u, &[], dx);
    let log = simulate_measured(
        &mut solver,
        plant,
        0.0,
        &X0,
        &config,
        |_, _, _| {},
        |t, x, y| {
            y.copy_from_slice(x);
            if (t - FAULT).abs() < 1e-9 {
                y[2] = f64::NAN;
            }
        },
    );
    assert_eq!(log.len(), 500);
    assert_eq!(log.failed_updates, 1);
    assert!(matches!(
        log.failure,
        Some((_, Error::NonFiniteState { index: 2, .. }))
    ));
    let k = 200;
    assert!(log.error[k].is_nan() && log.error_after[k].is_nan());
    assert!(log.solution_u[k].is_nan());
    assert_eq!(log.input(k), log.input(k - 1), "the input held");
    // The plant's state stayed finite and its own.
    assert!(log.x.iter().all(|v| v.is_finite()));
    assert!(log.error[k + 1].is_finite());
    // Beside the applied (projected) input, the solution's own, and the errors after.
    for j in [k - 1, k + 1] {
        assert!(log.error_after[j].is_finite());
        let (lo, hi) = model.input_bounds(0);
        assert_eq!(log.u[j], log.solution_u[j].clamp(lo, hi));
    }
    let last = log.state(log.len() - 1);
    assert!(
        (last[1] - UPRIGHT[1]).abs() < 0.2,
        "still upright: {last:?}"
    );
}

/// `ClosedLoop::reset`: where an update has lost track (here a push on the pole leaves ‖F‖
/// after recovery above the level), the loop re-initialises the solver at the measurement and
/// updates again. The logged row is the second update's: the same values a hand-written loop
/// gets from `init_zero_horizon` and `update` at that sample; below the level nothing is reset.
#[test]
fn a_reset_re_initialises_where_an_update_lost_track() {
    use cgmres::sim::Reset;
    const PUSH: f64 = 0.1;
    let model = CartPole::new();
    let (mut solver, mut config) = balancing(OnFailure::Stop);
    let (mut by_hand, _) = balancing(OnFailure::Stop);
    let reset = Reset {
        above: 1.0,
        guess: vec![0.0],
        init: InitSettings::default(),
    };
    config.reset = Some(reset.clone());
    let plant = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| model.f(t, x, u, &[], dx);
    let push = |t: f64, x: &mut [f64]| {
        if (t - PUSH).abs() < 1e-9 {
            x[3] += 1.0;
        }
    };
    let log = simulate(&mut solver, plant, 0.0, &X0, &config, |t, x, _| push(t, x));
    assert!(log.failure.is_none(), "{:?}", log.failure);
    let k = log.t.iter().position(|t| (t - PUSH).abs() < 1e-9).unwrap();
    let resets: Vec<usize> = (0..log.len()).filter(|&j| log.reset[j]).collect();
    assert_eq!(resets.first(), Some(&k), "the first reset at the push");

    // The same loop by hand, up to the push.
    let dt = by_hand.settings().sampling_time;
    let mut x = X0.to_vec();
    let mut work = vec![0.0; 20];
    for j in 0..=k {
        let t = j as f64 * dt;
        push(t, &mut x);
        let mut info = by_hand.update(t, &x).unwrap();
        if j == k {
            let lost = info.error_recovered.unwrap_or(info.error_before);
            assert!(lost > reset.above, "{lost}");
            by_hand
                .init_zero_horizon(t, &x, &reset.guess, &reset.init)
                .unwrap();
            info = by_hand.update(t, &x).unwrap();
            assert_eq!(log.error[k], info.error_before);
            assert_eq!(log.solution_input(k), by_hand.input());
        } else {
            assert!(info.error_recovered.unwrap_or(info.error_before) <= reset.above);
        }
        let u = by_hand.applied_input().to_vec();
        assert_eq!(log.input(j), &u[..], "row {j}");
        let h = dt / config.plant_substeps as f64;
        for i in 0..config.plant_substeps {
            let mut f = plant;
            cgmres::sim::rk4_step(&mut f, t + i as f64 * h, h, &mut x, &u, &mut work);
        }
    }
}

/// Where the plant's state stops being finite the run ends there, `Log::diverged` says when,
/// and `Log::failure` keeps the first failure (here the failed update before).
#[test]
fn divergence_ends_the_run_and_the_first_failure_is_kept() {
    const BLOW_UP: f64 = 0.3;
    let model = CartPole::new();
    let (mut solver, config) = balancing(OnFailure::Hold);
    let plant = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| {
        model.f(t, x, u, &[], dx);
        if t >= BLOW_UP {
            dx[0] = f64::INFINITY;
        }
    };
    let log = simulate(&mut solver, plant, 0.0, &X0, &config, |t, _, s| {
        let fault = (t - FAULT).abs() < 1e-9;
        s.ocp_mut().m_c = if fault { f64::NAN } else { model.m_c };
    });
    let k = log
        .t
        .iter()
        .position(|t| (t - BLOW_UP).abs() < 1e-9)
        .unwrap();
    assert_eq!(
        log.len(),
        k + 1,
        "the row of the sample it diverged over is the last"
    );
    assert!((log.diverged.unwrap() - (BLOW_UP + 1e-3)).abs() < 1e-9);
    let (t, e) = log.failure.clone().unwrap();
    assert!((t - FAULT).abs() < 1e-9 && matches!(e, Error::NonFiniteParameter(_)));
}

/// `Log::delivered` is the error of the solution the plant's input came from: the error after
/// where the plant receives the updated input, the error after recovery (else before) where it
/// receives the current one; and the per-update columns have a row each (`tests/cartpole.rs`
/// reads them back from the CSV).
#[test]
fn the_delivered_error_follows_the_input_the_plant_receives() {
    let log = run(OnFailure::Hold);
    assert_eq!(log.held, HeldInput::Updated);
    for k in 0..log.len() {
        assert!(log.delivered(k).to_bits() == log.error_after[k].to_bits());
    }
    let mut current = log.clone();
    current.held = HeldInput::Current;
    for k in 0..log.len() {
        let want = if log.error_recovered[k].is_nan() {
            log.error[k]
        } else {
            log.error_recovered[k]
        };
        assert_eq!(current.delivered(k).to_bits(), want.to_bits());
    }
    for column in [
        log.error_recovered.len(),
        log.recovery_evaluations.len(),
        log.relaxed.len(),
        log.state_fraction.len(),
        log.moved.len(),
        log.reset.len(),
    ] {
        assert_eq!(column, log.len());
    }
    assert_eq!(log.moved_inputs(), 0, "no filter");
}
