//! Recovery re-seats a collapsed dummy input. With the dummy s of an inactive bound near zero and
//! its multiplier μ = r/(2s) huge, the bound's row ψ(z) + s² of F is far from zero but has no
//! derivative in s or μ, so Newton cannot leave the point; recovery first sets such a dummy to
//! its consistent value √(−ψ) (and μ to r/(2s)) and keeps it where that lowers ‖F‖. Without the
//! re-seat the same budget leaves ‖F‖ at 8e5 from 7e6 (checked by disabling it); with it, 8e-14.

use cgmres::{InitSettings, Ocp, Recovery, Settings, SingleShooting, Solver};
use cgmres_testkit::fixtures::CartPole;

const X: [f64; 4] = [0.0, 0.5, 0.0, 0.0];

/// The error after is not measured, so that the corrector (which spends what recovery leaves on
/// the error after) does not run: `recovery_evaluations` counts what recovery did at the start.
fn settings(recovery: Recovery) -> Settings {
    Settings {
        stages: 20,
        horizon: cgmres::Horizon::fixed(0.5),
        recovery,
        measure_error_after: false,
        ..Settings::default()
    }
}

/// A converged solver whose dummy at `stage` is collapsed to 1e-7 (μ as ∂H/∂s = 0 makes it).
fn collapsed(recovery: Recovery, stage: usize) -> (SingleShooting<CartPole>, f64) {
    let mut solver = SingleShooting::new(CartPole::new(), settings(recovery)).unwrap();
    let init = InitSettings {
        tolerance: 1e-12,
        ..InitSettings::default()
    };
    solver.init_dense_newton(0.0, &X, &[0.0], &init).unwrap();
    let layout = solver.layout();
    let mut u = solver.solution().to_vec();
    let (d, m) = (layout.dummy(stage).start, layout.mu_d(stage).start);
    let consistent = u[d];
    let r = u[m] * 2.0 * u[d];
    u[d] = 1e-7;
    u[m] = r / (2.0 * 1e-7);
    solver.init_with_solution(0.0, &u).unwrap();
    (solver, consistent)
}

#[test]
fn recovery_reseats_a_collapsed_dummy() {
    const { assert!(CartPole::NI > 0) };
    let recovery = Recovery {
        threshold: 1e-6,
        budget: cgmres::Budget::Evaluations(60),
        krylov: 25,
        follow_path: true,
    };
    let (mut solver, consistent) = collapsed(recovery, 7);
    assert!(consistent > 1.0, "the bound is inactive: s = {consistent}");
    let before = solver.optimality_error(0.0, &X).unwrap();
    assert!(before > 1.0, "‖F‖ = {before}");
    let info = solver.update(0.0, &X).unwrap();
    let recovered = info.error_recovered.unwrap();
    assert!(
        recovered < 1e-10,
        "‖F‖ {before:e} → {recovered:e} in {} evaluations",
        info.recovery_evaluations
    );

    // The dummy is back at its consistent value, s² = −ψ(z) on the converged trajectory.
    let layout = solver.layout();
    let s = solver.solution()[layout.dummy(7).start];
    assert!(
        (s - consistent).abs() < 1e-3 * consistent,
        "{s} against {consistent}"
    );
}

/// Only dummies of inactive bounds are re-seated: a dummy that is small because its bound is
/// active or violated on the rollout is where it may be (its consistent value is floored at
/// s_min there, and setting it there, with μ = r/(2·s_min), only moved the multiplier).
/// With a budget of two evaluations recovery can pay for the re-seat and nothing else, so
/// `recovery_evaluations` says whether it found a dummy to re-seat.
#[test]
fn only_the_dummies_of_inactive_bounds_are_reseated() {
    let recovery = Recovery {
        threshold: 1e-6,
        budget: cgmres::Budget::Evaluations(2),
        krylov: 25,
        follow_path: true,
    };
    // Inactive: re-seated.
    let (mut solver, _) = collapsed(recovery, 7);
    let info = solver.update(0.0, &X).unwrap();
    assert_eq!(info.recovery_evaluations, 2);
    // Violated: stage 7's force past its bound of 15, its dummy at 1e-7.
    let (mut solver, _) = collapsed(recovery, 7);
    let layout = solver.layout();
    let mut u = solver.solution().to_vec();
    u[layout.u(7).start] = 20.0;
    solver.init_with_solution(0.0, &u).unwrap();
    let info = solver.update(0.0, &X).unwrap();
    assert!(info.error_before > recovery.threshold);
    assert_eq!(
        info.recovery_evaluations, 0,
        "a dummy of a violated bound was re-seated"
    );
}
