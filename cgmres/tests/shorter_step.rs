//! A continuation step that would make ‖F‖ worse: with `measure_error_after` and a recovery
//! budget, where the error after exceeds the threshold and twice the error before, the update
//! tries shorter steps and keeps the lowest error after. At ζ·Δt = 5 the full
//! step overshoots F's linear decay five times over (F after ≈ (1 − ζΔt)·F = −4F on an LQ
//! problem, where the continuation equation is solved exactly); a quarter of it brings
//! F to about −¼F.

use cgmres::{Horizon, MultipleShooting, Recovery, Settings, SingleShooting, Solver, UpdateInfo};
use cgmres_testkit::lq::Lq;

fn lq() -> Lq<2, 1> {
    Lq::double_integrator()
}

fn settings(threshold: f64, evaluations: usize) -> Settings {
    Settings {
        stages: 10,
        kmax: 10,
        horizon: Horizon::fixed(1.0),
        sampling_time: 1e-3,
        zeta: Some(5000.0),
        measure_error_after: true,
        recovery: Recovery {
            threshold,
            budget: cgmres::Budget::Evaluations(evaluations),
            ..Recovery::default()
        },
        ..Settings::default()
    }
}

/// One update from U = 0 at x = (1, 0), far from the solution.
fn first_update<S: Solver>(mut solver: S) -> UpdateInfo {
    let zeros = vec![0.0; solver.solution().len()];
    solver.init_with_solution(0.0, &zeros).unwrap();
    solver.update(0.0, &[1.0, 0.0]).unwrap()
}

fn check(without: UpdateInfo, with: UpdateInfo) {
    let (before, full) = (without.error_before, without.error_after.unwrap());
    // The full step overshoots: F after is about four times F before.
    assert!(
        full > 3.5 * before && full < 4.5 * before,
        "{before} → {full}"
    );
    assert_eq!((without.step, without.recovery_evaluations), (1.0, 0));
    // A quarter of the step, one evaluation more: about a quarter of F before.
    let after = with.error_after.unwrap();
    assert_eq!(with.error_before, before);
    assert_eq!((with.step, with.recovery_evaluations), (0.25, 1));
    assert!(after < 0.35 * before, "{before} → {after}");
    // The free estimate is for the full step only.
    assert!(with.error_estimate.is_none());
}

/// The budget's threshold between the error before (so that recovery itself does not run) and
/// the full step's error after.
fn between(without: &UpdateInfo) -> f64 {
    1.5 * without.error_before
}

#[test]
fn single_shooting_keeps_the_shorter_step() {
    let solver = |t, e| SingleShooting::new(lq(), settings(t, e)).unwrap();
    let without = first_update(solver(f64::INFINITY, 0));
    let with = first_update(solver(between(&without), 3));
    check(without, with);
    // Below the threshold the step is not second-guessed.
    let below = first_update(solver(10.0 * without.error_before, 3));
    assert_eq!((below.step, below.recovery_evaluations), (1.0, 0));
}

#[test]
fn multiple_shooting_keeps_the_shorter_step() {
    let solver = |t, e| MultipleShooting::new(lq(), settings(t, e)).unwrap();
    let without = first_update(solver(f64::INFINITY, 0));
    let with = first_update(solver(between(&without), 3));
    check(without, with);
    let below = first_update(solver(10.0 * without.error_before, 3));
    assert_eq!((below.step, below.recovery_evaluations), (1.0, 0));
}
