//! `sim::simulate` with a failing update: `OnFailure::Stop` ends the run there, `OnFailure::Hold`
//! holds the last input over that sample and goes on, and the loop recovers.

use cgmres::sim::{simulate, Applied, ClosedLoop, OnFailure};
use cgmres::{Error, Horizon, InitSettings, Ocp, Settings, SingleShooting, Solver};
use cgmres_testkit::fixtures::CartPole;

const UPRIGHT: [f64; 4] = [0.0, std::f64::consts::PI, 0.0, 0.0];
const FAULT: f64 = 0.2;

fn run(on_failure: OnFailure) -> cgmres::sim::Log {
    let settings = Settings {
        stages: 30,
        horizon: Horizon::fixed(1.0),
        prediction: Applied::Projected.prediction(),
        ..Settings::default()
    };
    let model = CartPole::new();
    let mut solver = SingleShooting::new(model.clone(), settings).unwrap();
    solver
        .init_dense_newton(
            0.0,
            &[0.1, UPRIGHT[1] + 0.05, 0.0, 0.0],
            &[0.0],
            &InitSettings::default(),
        )
        .unwrap();
    let config = ClosedLoop {
        duration: 0.5,
        plant_substeps: 4,
        applied: Applied::Projected,
        on_failure,
        safety_filter: false,
    };
    let plant = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| model.f(t, x, u, &[], dx);
    // Balancing upright, slightly off; one sample with a NaN parameter (the update at FAULT
    // fails).
    let x0 = [0.1, UPRIGHT[1] + 0.05, 0.0, 0.0];
    simulate(&mut solver, plant, 0.0, &x0, &config, |t, _, s| {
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
