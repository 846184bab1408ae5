//! With a recovery budget, the continuation's GMRES goes on beyond kmax while its residual r
//! says the error after the step would exceed half the threshold: with ζ·Δt = 1 that error is
//! Δt·‖r‖ to first order, and on an LQ problem (F affine in U) up to the forward difference's
//! error. Checked on a double integrator with 20 inputs and kmax = 2: the plain update's error
//! after is Δt·‖r‖; the extended one stops where Δt·‖r‖ ≤ threshold/2, pays one evaluation per
//! extra iteration out of its budget, and is not extended far from the solution (above 1000 ×
//! the threshold).

use cgmres::{Horizon, MultipleShooting, Recovery, Settings, SingleShooting, Solver, UpdateInfo};
use cgmres_testkit::lq::Lq;

const DT: f64 = 1e-3;

/// Recovery's Newton never runs here: a direction needs `krylov` + 1 = 41 evaluations, more
/// than the budget of 20, so the budget is the extension's.
fn settings(threshold: f64, evaluations: usize) -> Settings {
    Settings {
        stages: 20,
        kmax: 2,
        horizon: Horizon::fixed(1.0),
        sampling_time: DT,
        zeta: Some(1.0 / DT),
        measure_error_after: true,
        recovery: Recovery {
            threshold,
            budget: cgmres::Budget::Evaluations(evaluations),
            krylov: 40,
            follow_path: true,
        },
        ..Settings::default()
    }
}

/// One update from U = 0 at x = (1, 0).
fn first_update<S: Solver>(mut solver: S) -> UpdateInfo {
    let zeros = vec![0.0; solver.solution().len()];
    solver.init_with_solution(0.0, &zeros).unwrap();
    solver.update(0.0, &[1.0, 0.0]).unwrap()
}

/// `resimulated`: the evaluations a solver's recovery spends on its own (multiple shooting
/// simulates its trajectories again, three).
fn check<S: Solver>(solver: impl Fn(f64, usize) -> S, resimulated: usize) {
    let plain = first_update(solver(f64::INFINITY, 0));
    let e0 = plain.error_before;
    let after = plain.error_after.unwrap();
    assert_eq!(plain.gmres.iterations, 2);
    // The first-order model the extension relies on: F after = −Δt·r.
    let model = DT * plain.gmres.residual;
    // (To the forward difference's error, h = 1e-8.)
    assert!(
        (after - model).abs() < 1e-4 * model,
        "{after} against Δt·‖r‖ = {model}"
    );

    // Threshold e0/50, below that error after: the update recovers (with no Newton step
    // affordable) and extends.
    let threshold = e0 / 50.0;
    assert!(after > threshold, "{e0} → {after}");
    let extended = first_update(solver(threshold, 20));
    assert_eq!(extended.error_before, e0);
    assert_eq!(extended.error_recovered, Some(e0));
    let k = extended.gmres.iterations;
    assert!(k > 2, "{extended:?}");
    assert_eq!(extended.recovery_evaluations, resimulated + (k - 2));
    assert!(extended.recovery_evaluations <= 20);
    // It stopped where Δt·‖r‖ fell to half the threshold, and the error after is that.
    assert!(
        DT * extended.gmres.residual <= 0.5 * threshold,
        "{extended:?}"
    );
    let after = extended.error_after.unwrap();
    assert!(
        after <= 0.5 * threshold * (1.0 + 1e-4),
        "{after} > {threshold}/2"
    );
    assert!(after < 0.2 * plain.error_after.unwrap());

    // Far from the solution (e0 above 1000 × the threshold) GMRES stops at kmax (in single
    // shooting the corrector may then spend the budget on the error after: see `corrector.rs`).
    let far = first_update(solver(e0 / 2000.0, 20));
    assert_eq!(far.gmres.iterations, 2);
    assert_eq!(
        far.recovery_evaluations == resimulated,
        far.error_stepped.is_none(),
        "{far:?}"
    );
    assert!(far.recovery_evaluations <= 20);
    // And with no budget left after recovery, at kmax too.
    let spent = first_update(solver(threshold, resimulated));
    assert_eq!(spent.gmres.iterations, 2);
}

#[test]
fn single_shooting_extends_its_continuation_within_the_budget() {
    check(
        |t, e| SingleShooting::new(Lq::double_integrator(), settings(t, e)).unwrap(),
        0,
    );
}

#[test]
fn multiple_shooting_extends_its_continuation_within_the_budget() {
    check(
        |t, e| MultipleShooting::new(Lq::double_integrator(), settings(t, e)).unwrap(),
        3,
    );
}

/// With fewer unknowns than `krylov`, GMRES is sized for the unknowns: the extension stops
/// there (the Krylov space is then exact). (Recovery's Newton is affordable here, its `krylov`
/// clipped to the three unknowns too.)
#[test]
fn an_extension_past_the_number_of_unknowns_stops_at_it() {
    let few = |threshold, evaluations| Settings {
        stages: 3,
        ..settings(threshold, evaluations)
    };
    for multiple in [false, true] {
        let solver = |t, e| -> Box<dyn FnMut() -> UpdateInfo> {
            if multiple {
                let s = MultipleShooting::new(Lq::double_integrator(), few(t, e)).unwrap();
                let mut s = Some(s);
                Box::new(move || first_update(s.take().unwrap()))
            } else {
                let s = SingleShooting::new(Lq::double_integrator(), few(t, e)).unwrap();
                let mut s = Some(s);
                Box::new(move || first_update(s.take().unwrap()))
            }
        };
        let plain = solver(f64::INFINITY, 0)();
        let threshold = plain.error_after.unwrap() / 1e4;
        let extended = solver(threshold, 20)();
        // Three unknowns: at most three iterations, which solve the system exactly.
        assert_eq!(extended.gmres.iterations, 3, "{extended:?}");
        assert!(extended.gmres.relative_residual < 1e-10, "{extended:?}");
        assert!(extended.error_after.unwrap() < 1e-6 * plain.error_after.unwrap());
    }
}
