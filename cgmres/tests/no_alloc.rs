//! `update` allocates nothing after construction: counted by a global allocator, for both
//! solvers, every inequality method, Euler and RK4 (stages and prediction), signals, time values and the
//! fraction-to-the-boundary check, the shortened step of a recovery budget and the dummy rows'
//! preconditioner, and recovery along the state path; nor does the safety filter on the applied
//! input.

use cgmres::{HeldInput, Horizon, Integrator, Ocp, Prediction, Settings};
use cgmres_testkit::alloc::{allocations_in, update_allocations as count, Counting};
use cgmres_testkit::dual::Auto;
use cgmres_testkit::fixtures::{CartPole, Rich};

#[global_allocator]
static GLOBAL: Counting = Counting;

/// A tracking problem whose reference moves with time (so the derive makes time values) with a
/// barrier on the state and a dummy bound on the input.
#[derive(Ocp, Clone)]
#[ocp(states(p, v), inputs(a))]
#[ocp(
    dynamics(p = v, v = a - c * v),
    stage_cost = 0.5 * (q * (p - (w * t).sin()).powi(2) + v.powi(2) + a.powi(2)),
    terminal_cost = 0.5 * q * (p - (w * t).sin()).powi(2),
    inequality(v, lower = -2.0, upper = 2.0, barrier = 1e-3),
    inequality(a, lower = -5.0, upper = 5.0, dummy = 0.1),
)]
struct Tracking {
    c: f64,
    q: f64,
    w: f64,
}

/// The tracking problem of these tests.
fn tracking() -> Tracking {
    Tracking {
        c: 0.5,
        q: 10.0,
        w: 2.0,
    }
}

/// A fixed horizon of 1 s over 20 stages, the tracking problem's settings.
fn twenty_stages() -> Settings {
    Settings {
        stages: 20,
        horizon: Horizon::fixed(1.0),
        ..Settings::default()
    }
}

#[test]
fn update_allocates_nothing() {
    // The defaults: Euler stages (`Integrator::Auto`'s choice here), the RK4 prediction and
    // recovery on.
    let euler = Settings {
        stages: 50,
        horizon: Horizon::growing(2.0, 1.0),
        ..Settings::default()
    };
    assert_eq!(count(CartPole::new(), euler, &[0.0; 4], &[0.01]), 0);
    // RK4 on the stages and on the prediction of the next state, which holds the updated input.
    let rk4 = Settings {
        stages: 10,
        horizon: Horizon::fixed(0.5),
        integrator: Integrator::Rk4 { substeps: 2 },
        prediction: Prediction {
            integrator: Integrator::Rk4 { substeps: 3 },
            input: HeldInput::Updated,
        },
        ..Settings::default()
    };
    assert_eq!(
        count(Auto(Rich::default()), rk4, &[0.3, -0.2, 0.1], &[0.1, 0.1]),
        0
    );
    // Recovery on at every update (threshold 0): its Newton–GMRES steps allocate nothing either.
    let recovering = Settings {
        stages: 10,
        horizon: Horizon::fixed(0.5),
        recovery: cgmres::Recovery {
            threshold: 0.0,
            budget: cgmres::Budget::Evaluations(25),
            krylov: 10,
            follow_path: true,
        },
        ..Settings::default()
    };
    assert_eq!(
        count(
            Auto(Rich::default()),
            recovering,
            &[0.3, -0.2, 0.1],
            &[0.1, 0.1]
        ),
        0
    );
    // Derived code with time values, a barrier (and its step shortening) and a dummy bound.
    let tracking = tracking();
    const { assert!(Tracking::NTIME > 0) };
    let fixed = twenty_stages();
    assert_eq!(count(tracking.clone(), fixed, &[0.0, 0.0], &[0.0]), 0);
    // The dummy rows preconditioned, with recovery on at every update.
    let preconditioned = Settings {
        precondition_dummies: Some(true),
        recovery: cgmres::Recovery {
            threshold: 0.0,
            budget: cgmres::Budget::Evaluations(25),
            krylov: 10,
            follow_path: true,
        },
        ..fixed
    };
    assert_eq!(count(tracking, preconditioned, &[0.0, 0.0], &[0.0]), 0);
}

/// An update whose measured state is outside a barrier's domain runs again with the barriers
/// relaxed: that path allocates nothing either, in both solvers.
#[test]
fn a_relaxed_update_allocates_nothing() {
    use cgmres::{InitSettings, MultipleShooting, SingleShooting, Solver};
    let tracking = tracking();
    let settings = twenty_stages();
    fn outside<S: Solver>(mut solver: S) {
        let init = InitSettings::default();
        solver
            .init_dense_newton(0.0, &[0.0, 0.0], &[0.0], &init)
            .unwrap();
        solver.update(0.0, &[0.0, 0.0]).unwrap();
        // v = 2.5 is past the barrier's bound 2.
        let mut info = None;
        let n = allocations_in(|| info = Some(solver.update(1e-3, &[0.0, 2.5])));
        let info = info.unwrap().unwrap();
        assert!(info.relaxed, "{info:?}");
        assert_eq!(n, 0);
    }
    outside(SingleShooting::new(tracking.clone(), settings).unwrap());
    outside(MultipleShooting::new(tracking, settings).unwrap());
}

/// The safety filter allocates nothing, where it moves the input (Euler and RK4 predictions).
#[test]
fn the_safety_filter_allocates_nothing() {
    use cgmres::{SingleShooting, Solver};
    let tracking = tracking();
    for integrator in [Integrator::Euler, Integrator::Rk4 { substeps: 2 }] {
        let settings = Settings {
            sampling_time: 0.01,
            stages: 20,
            horizon: Horizon::fixed(1.0),
            prediction: Prediction {
                integrator,
                input: HeldInput::Current,
            },
            ..Settings::default()
        };
        let mut solver = SingleShooting::new(tracking.clone(), settings).unwrap();
        // v = 1.99 with a = 5 would pass the barrier's bound 2 within the sample.
        let mut u = [5.0];
        let mut out = None;
        let n = allocations_in(|| out = Some(solver.safe_input(0.0, &[0.0, 1.99], &mut u)));
        let safety = out.unwrap().unwrap();
        assert!(safety.moved && safety.inside, "{safety:?}");
        assert_eq!(n, 0);
    }
}

/// The first update from U = 0 at x = (1, 0), and the allocations it made.
fn first_update<S: cgmres::Solver>(mut solver: S) -> (cgmres::UpdateInfo, usize) {
    let zeros = vec![0.0; solver.solution().len()];
    solver.init_with_solution(0.0, &zeros).unwrap();
    let mut info = None;
    let n = allocations_in(|| info = Some(solver.update(0.0, &[1.0, 0.0])));
    (info.unwrap().unwrap(), n)
}

/// An update that shortens its step for a lower error after (recovery's budget, see
/// `tests/shorter_step.rs`) allocates nothing, in both solvers.
#[test]
fn a_shortened_step_allocates_nothing() {
    use cgmres::{MultipleShooting, Recovery, SingleShooting};
    use cgmres_testkit::lq::Lq;
    let lq = Lq::double_integrator();
    let settings = |threshold| Settings {
        stages: 10,
        horizon: Horizon::fixed(1.0),
        zeta: Some(5000.0),
        recovery: Recovery {
            threshold,
            budget: cgmres::Budget::Evaluations(3),
            ..Recovery::default()
        },
        ..Settings::default()
    };
    let (full, _) = first_update(SingleShooting::new(lq.clone(), settings(f64::INFINITY)).unwrap());
    let threshold = 1.5 * full.error_before;
    for (info, n) in [
        first_update(SingleShooting::new(lq.clone(), settings(threshold)).unwrap()),
        first_update(MultipleShooting::new(lq, settings(threshold)).unwrap()),
    ] {
        assert!(info.step < 1.0 && info.recovery_evaluations > 0, "{info:?}");
        assert_eq!(n, 0);
    }
}

/// An update whose continuation GMRES goes on beyond kmax within the recovery budget (see
/// `tests/extended_continuation.rs`) allocates nothing, in both solvers.
#[test]
fn an_extended_continuation_allocates_nothing() {
    use cgmres::{MultipleShooting, Recovery, SingleShooting};
    use cgmres_testkit::lq::Lq;
    let lq = Lq::double_integrator();
    let settings = |threshold| Settings {
        stages: 20,
        kmax: 2,
        horizon: Horizon::fixed(1.0),
        recovery: Recovery {
            threshold,
            budget: cgmres::Budget::Evaluations(20),
            krylov: 40,
            follow_path: true,
        },
        ..Settings::default()
    };
    let (plain, _) =
        first_update(SingleShooting::new(lq.clone(), settings(f64::INFINITY)).unwrap());
    let threshold = plain.error_before / 50.0;
    for (info, n) in [
        first_update(SingleShooting::new(lq.clone(), settings(threshold)).unwrap()),
        first_update(MultipleShooting::new(lq, settings(threshold)).unwrap()),
    ] {
        assert!(info.gmres.iterations > 2, "{info:?}");
        assert_eq!(n, 0);
    }
}

/// An update whose corrector runs (see `tests/corrector.rs`), re-predicting the next state from
/// each trial's first input, allocates nothing.
#[test]
fn a_corrected_update_allocates_nothing() {
    use cgmres::{HeldInput, Integrator, Prediction, Recovery, SingleShooting};
    use cgmres_testkit::lq::Lq;
    let settings = |threshold| Settings {
        stages: 20,
        kmax: 2,
        horizon: Horizon::fixed(1.0),
        prediction: Prediction {
            integrator: Integrator::Rk4 { substeps: 2 },
            input: HeldInput::Updated,
        },
        recovery: Recovery {
            threshold,
            budget: cgmres::Budget::Evaluations(20),
            krylov: 40,
            follow_path: true,
        },
        ..Settings::default()
    };
    let lq = Lq::double_integrator();
    let (plain, _) =
        first_update(SingleShooting::new(lq.clone(), settings(f64::INFINITY)).unwrap());
    let threshold = plain.error_before / 2000.0;
    let (info, n) = first_update(SingleShooting::new(lq, settings(threshold)).unwrap());
    assert!(info.error_stepped.is_some(), "{info:?}");
    assert_eq!(n, 0);
}

/// An update that follows the state path (recovery at the pushed state does not halve ‖F‖, so
/// U is restored and the update works a quarter of the way there, see `tests/state_path.rs`)
/// allocates nothing: the pushed cart-pole with a dummy-input force bound in single shooting.
/// Nor does an update whose recovery is put back (the same push in multiple shooting), or
/// weighed against the plain step run beside it (single shooting without the path, the plant
/// receiving the updated input).
#[test]
fn an_update_along_the_state_path_or_undone_allocates_nothing() {
    use cgmres::{InitSettings, MultipleShooting, Recovery, SingleShooting, Solver, UpdateInfo};
    fn pushed<S: Solver>(mut solver: S, expected: fn(&UpdateInfo) -> bool) {
        let upright = [0.0, std::f64::consts::PI, 0.0, 0.0];
        let init = InitSettings {
            tolerance: 1e-10,
            ..InitSettings::default()
        };
        solver
            .init_dense_newton(0.0, &upright, &[0.0], &init)
            .unwrap();
        solver.update(0.0, &upright).unwrap();
        let mut x = upright;
        x[3] += 1.0;
        let mut info = None;
        let n = allocations_in(|| info = Some(solver.update(1e-3, &x)));
        let info = info.unwrap().unwrap();
        assert!(expected(&info), "{info:?}");
        assert_eq!(n, 0);
    }
    let settings = Settings {
        stages: 50,
        horizon: Horizon::fixed(1.0),
        recovery: Recovery {
            threshold: 1e-3,
            budget: cgmres::Budget::Evaluations(50),
            krylov: 40,
            follow_path: true,
        },
        ..Settings::default()
    };
    let along = |info: &UpdateInfo| info.state_fraction.is_some_and(|f| f < 1.0);
    pushed(
        SingleShooting::new(CartPole::new(), settings).unwrap(),
        along,
    );
    let updated = Settings {
        prediction: Prediction::holding(HeldInput::Updated),
        ..settings
    };
    // Multiple shooting's recovery, which does not lower its own residual here (the push is in
    // its first defect), is put back.
    let put_back =
        |info: &UpdateInfo| info.recovery_evaluations > 0 && info.error_recovered.is_none();
    pushed(
        MultipleShooting::new(CartPole::new(), updated).unwrap(),
        put_back,
    );
    let direct = Settings {
        recovery: Recovery {
            follow_path: false,
            ..settings.recovery
        },
        ..updated
    };
    // Without the path, single shooting's recovery at the pushed state ends far above the
    // threshold: the plain step runs beside it from the same start, and the lower stands.
    let weighed = |info: &UpdateInfo| {
        info.error_recovered.is_some() && info.error_after.is_some_and(|e| e > 1e-3)
    };
    pushed(
        SingleShooting::new(CartPole::new(), direct).unwrap(),
        weighed,
    );
}

#[test]
fn the_counter_sees_allocations() {
    let n = allocations_in(|| drop(std::hint::black_box(vec![1.0f64; 16])));
    assert_eq!(n, 1);
}

/// Each thread counts its own allocations: another thread counting (and allocating) inside this
/// thread's window does not show in this thread's count.
#[test]
fn another_threads_counted_allocations_are_not_this_threads() {
    use std::sync::Barrier;
    // Both windows are open when the other thread allocates, and both close after it.
    let (open, allocated) = (Barrier::new(2), Barrier::new(2));
    std::thread::scope(|scope| {
        let other = scope.spawn(|| {
            allocations_in(|| {
                open.wait();
                drop(std::hint::black_box(vec![1.0f64; 16]));
                allocated.wait();
            })
        });
        let here = allocations_in(|| {
            open.wait();
            allocated.wait();
        });
        assert_eq!(other.join().unwrap(), 1);
        assert_eq!(here, 0);
    });
}

/// An update that follows a changed parameter (`Settings::follow_parameters`) allocates
/// nothing, in both solvers.
#[test]
fn an_update_along_the_parameter_path_allocates_nothing() {
    use cgmres::{InitSettings, MultipleShooting, SingleShooting, Solver};
    fn changed<S: Solver<Problem = Tracking>>(mut solver: S) {
        let x = [0.0, 0.0];
        solver
            .init_dense_newton(0.0, &x, &[0.0], &InitSettings::default())
            .unwrap();
        for k in 0..20 {
            solver.update(k as f64 * 1e-3, &x).unwrap();
        }
        solver.ocp_mut().q = 1e3;
        let mut info = None;
        let n = allocations_in(|| info = Some(solver.update(0.02, &x)));
        let info = info.unwrap().unwrap();
        assert!(info.parameter_fraction.is_some_and(|s| s < 1.0), "{info:?}");
        assert_eq!(n, 0);
    }
    let tracking = tracking();
    let settings = twenty_stages();
    // Without the error after measured, the path measures it itself.
    let unmeasured = Settings {
        measure_error_after: false,
        ..settings
    };
    for s in [settings, unmeasured] {
        changed(SingleShooting::new(tracking.clone(), s).unwrap());
        changed(MultipleShooting::new(tracking.clone(), s).unwrap());
    }
}
