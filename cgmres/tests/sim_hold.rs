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
        safety_filter: false,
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
