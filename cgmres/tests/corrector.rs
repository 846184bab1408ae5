//! The corrector: where the continuation step leaves the error after (at the predicted next
//! time and state, where the new solution will be used) above the recovery threshold, single
//! shooting spends what is left of the budget on Newton–GMRES there. Checked on an LQ problem
//! (F affine in U) from U = 0 with kmax = 2, so that the step leaves most of F: the corrected
//! error after is the true ‖F‖ at the predicted next state, below what the step left and down
//! to the goal (half the threshold), within the budget; where the plant holds the updated
//! input, the predicted next state is that of the corrected first input. And recovery's Newton
//! (at the start, and the corrector's) is inexact: its GMRES stops at what the goal needs.

use cgmres::{
    HeldInput, Horizon, Integrator, Ocp, Prediction, Recovery, Settings, SingleShooting, Solver,
    UpdateInfo,
};
use cgmres_testkit::lq::Lq;

const DT: f64 = 1e-3;
const X: [f64; 2] = [1.0, 0.0];

fn settings(threshold: f64, evaluations: usize, input: HeldInput) -> Settings {
    Settings {
        stages: 20,
        kmax: 2,
        horizon: Horizon::fixed(1.0),
        sampling_time: DT,
        zeta: Some(1.0 / DT),
        measure_error_after: true,
        prediction: Prediction {
            integrator: Integrator::Euler,
            input,
        },
        recovery: Recovery {
            threshold,
            budget: cgmres::Budget::Evaluations(evaluations),
            krylov: 40,
            follow_path: true,
        },
        ..Settings::default()
    }
}

/// The first update from U = 0 at X, and the solver after it.
fn first_update(settings: Settings) -> (UpdateInfo, SingleShooting<Lq<2, 1>>) {
    let mut solver = SingleShooting::new(Lq::double_integrator(), settings).unwrap();
    let zeros = vec![0.0; solver.solution().len()];
    solver.init_with_solution(0.0, &zeros).unwrap();
    let info = solver.update(0.0, &X).unwrap();
    (info, solver)
}

fn check(input: HeldInput) {
    let (plain, _) = first_update(settings(f64::INFINITY, 0, input));
    let e0 = plain.error_before;
    let stepped = plain.error_after.unwrap();
    assert!(plain.error_stepped.is_none());
    // A threshold far below the error before (no extension beyond 1000 × it) and a budget of
    // 20 that recovery's Newton at the start cannot use (a direction there is `krylov`,
    // clipped to the 20 unknowns, plus a trial: 21): the budget is the corrector's.
    let threshold = e0 / 2000.0;
    assert!(stepped > threshold, "{e0} → {stepped}");
    let (info, mut solver) = first_update(settings(threshold, 20, input));
    assert_eq!(info.error_recovered, Some(e0), "{info:?}");
    assert_eq!(info.gmres.iterations, 2);
    // The step itself is the plain one; the corrector took its error after down to the goal.
    assert_eq!(info.error_stepped, Some(stepped), "{info:?}");
    let after = info.error_after.unwrap();
    assert!(after <= 0.5 * threshold, "{stepped} → {after} ({info:?})");
    assert!(info.recovery_evaluations <= 20, "{info:?}");
    assert!(info.error_estimate.is_none());

    // The predicted next state is the prediction from the first input the plant receives
    // (Euler, x + Δt·f(x, u₀)), and the error after is ‖F‖ there, evaluated again.
    let ocp = solver.ocp().clone();
    let held = match input {
        HeldInput::Updated => solver.projected_input().to_vec(),
        HeldInput::Current => solver.current_input().to_vec(),
    };
    let mut f = [0.0; 2];
    ocp.f(0.0, &X, &held, &[], &mut f);
    let expected = [X[0] + DT * f[0], X[1] + DT * f[1]];
    let predicted = solver.predicted_next_state().to_vec();
    for (p, e) in predicted.iter().zip(&expected) {
        assert!((p - e).abs() <= 1e-15, "{predicted:?} against {expected:?}");
    }
    let u = solver.solution().to_vec();
    let mut res = vec![0.0; u.len()];
    solver
        .evaluate_residual(DT, &predicted, &u, &mut res)
        .unwrap();
    let norm = res.iter().map(|r| r * r).sum::<f64>().sqrt();
    assert!(
        (norm - after).abs() <= 1e-12 * after,
        "{norm} against {after}"
    );
}

#[test]
fn the_corrector_takes_the_error_after_to_the_goal_holding_the_current_input() {
    check(HeldInput::Current);
}

/// Where the plant holds the updated input, the state the new solution is used at moves with
/// its first input: the corrector predicts it again for each trial.
#[test]
fn the_corrector_takes_the_error_after_to_the_goal_holding_the_updated_input() {
    check(HeldInput::Updated);
}

/// Without a measured error after, or below the threshold, nothing is corrected.
#[test]
fn no_corrector_without_a_measured_error_after_or_below_the_threshold() {
    let (plain, _) = first_update(settings(f64::INFINITY, 0, HeldInput::Current));
    let threshold = plain.error_before / 2000.0;
    let unmeasured = Settings {
        measure_error_after: false,
        ..settings(threshold, 20, HeldInput::Current)
    };
    let (info, _) = first_update(unmeasured);
    assert_eq!((info.error_stepped, info.recovery_evaluations), (None, 0));
    let above = 2.0 * plain.error_after.unwrap();
    let (info, _) = first_update(settings(above, 20, HeldInput::Current));
    assert_eq!(info.error_stepped, None);
    assert_eq!(info.error_after, plain.error_after);
}

/// Recovery's Newton at the start is inexact: its GMRES stops once the linear model's residual
/// is a quarter of the threshold (FORCING × the goal of half the threshold), so near the goal a
/// few products do. On the affine problem the recovered error is that linear residual (to the
/// forward difference's error), reached here with one direction of at most five products where
/// an exact direction takes all 20.
#[test]
fn recoverys_newton_stops_its_gmres_at_what_the_goal_needs() {
    let (plain, _) = first_update(settings(f64::INFINITY, 0, HeldInput::Current));
    for k in [10.0, 100.0, 2000.0] {
        let threshold = plain.error_before / k;
        let unmeasured = Settings {
            measure_error_after: false,
            ..settings(threshold, 60, HeldInput::Current)
        };
        let (info, _) = first_update(unmeasured);
        let recovered = info.error_recovered.unwrap();
        assert!(recovered <= 0.25 * threshold * 1.01, "{k}: {info:?}");
        assert!(info.recovery_evaluations <= 6, "{k}: {info:?}");
    }
}
