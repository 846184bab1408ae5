//! A setpoint changed at run time: jumped to (`Settings::follow_parameters` off), F jumps and
//! the dummy-bounded input leaves its box for a while; moved through a `RateLimited` value, or
//! followed as a path by the solver (the default), F stays near its tracking level and the input
//! inside its box.

use cgmres::{Horizon, InitSettings, MultipleShooting, Ocp, RateLimited, Settings, Solver};

/// A double integrator tracking a position setpoint, its force bounded by a dummy input.
#[derive(Ocp, Clone)]
#[ocp(states(p, v), inputs(a))]
#[ocp(
    dynamics(p = v, v = a),
    stage_cost = 0.5 * (10.0 * (p - p_ref).powi(2) + v.powi(2) + 0.1 * a.powi(2)),
    terminal_cost = 0.5 * (10.0 * (p - p_ref).powi(2) + v.powi(2)),
    inequality(a, lower = -1.0, upper = 1.0, dummy = 0.05),
)]
struct Tracker {
    p_ref: f64,
}

/// Runs 4 s at Δt = 1 ms with the setpoint stepped from 0 to 1 at t = 1 s (through `shaping`,
/// if given); returns the largest ‖F‖ before and after the step, and the largest |input| after.
fn run(shaping: Option<RateLimited>, follow_parameters: bool) -> (f64, f64, f64) {
    let settings = Settings {
        stages: 40,
        horizon: Horizon::fixed(1.0),
        follow_parameters,
        ..Settings::default()
    };
    let (before, after, input, _, p) = run_with(
        MultipleShooting::new(Tracker { p_ref: 0.0 }, settings).unwrap(),
        shaping,
    );
    assert!((p - 1.0).abs() < 0.05, "settles at the setpoint: {p}");
    (before, after, input)
}

/// [`run`] with a given solver; also returns ‖F‖ 200 ms after the step and the final position.
fn run_with<S: Solver<Problem = Tracker>>(
    mut solver: S,
    mut shaping: Option<RateLimited>,
) -> (f64, f64, f64, f64, f64) {
    let mut x = [0.0, 0.0];
    solver
        .init_dense_newton(0.0, &x, &[0.0], &InitSettings::default())
        .unwrap();
    let (mut before, mut after, mut input, mut later) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let budget = solver.settings().recovery_evaluations();
    for k in 0..4000 {
        let t = k as f64 * 1e-3;
        let target = if t >= 1.0 { 1.0 } else { 0.0 };
        solver.ocp_mut().p_ref = match shaping.as_mut() {
            Some(s) => s.step(target, 1e-3),
            None => target,
        };
        let info = solver.update(t, &x).unwrap();
        assert!(info.recovery_evaluations <= budget + 3, "{info:?}");
        if k == 1200 {
            later = info.error_before;
        }
        if t < 1.0 {
            before = before.max(info.error_before);
        } else {
            after = after.max(info.error_before);
            input = input.max(solver.input()[0].abs());
        }
        assert!(solver.projected_input()[0].abs() <= 1.0);
        let a = solver.projected_input()[0];
        x = [x[0] + 1e-3 * x[1], x[1] + 1e-3 * a];
    }
    (before, after, input, later, x[0])
}

#[test]
fn a_rate_limited_setpoint_keeps_the_optimality_error_bounded() {
    let (before, stepped, stepped_input) = run(None, false);
    let (_, shaped, shaped_input) = run(Some(RateLimited::new(0.0, 0.5)), false);
    let (_, followed, followed_input) = run(None, true);
    eprintln!(
        "‖F‖ before {before:.1e}; after a step {stepped:.1e} (|u| up to {stepped_input:.3}), \
         rate-limited {shaped:.1e} (|u| up to {shaped_input:.3}), followed as a path \
         {followed:.1e} (|u| up to {followed_input:.3})"
    );
    assert!(stepped > 100.0 * shaped, "{stepped} vs {shaped}");
    assert!(shaped < 1e-1, "{shaped}");
    assert!(shaped_input <= 1.0 + 1e-3, "{shaped_input}");
    // The parameter path keeps ‖F‖ as low as the rate limit does, without one.
    assert!(stepped > 100.0 * followed, "{stepped} vs {followed}");
    assert!(followed_input <= 1.0 + 1e-2, "{followed_input}");
}

/// With recovery on, the setpoint jumped to (the parameter path off) is pulled back within a few updates: 200 ms after the
/// step ‖F‖ is back below the threshold, a hundredth of what the continuation alone leaves, and
/// the plant settles at the new setpoint (at kmax = 5 it does not without recovery), for both
/// solvers; no update spends more than its budget.
#[test]
fn bounded_recovery_pulls_a_stepped_setpoint_back() {
    use cgmres::{Recovery, SingleShooting};
    let plain = Settings {
        stages: 40,
        horizon: Horizon::fixed(1.0),
        kmax: 5,
        follow_parameters: false,
        recovery: Recovery::OFF,
        ..Settings::default()
    };
    let recovering = Settings {
        recovery: Recovery {
            threshold: 1e-2,
            budget: cgmres::Budget::Evaluations(50),
            krylov: 40,
            follow_path: true,
        },
        ..plain
    };
    let model = Tracker { p_ref: 0.0 };
    for (name, without, with) in [
        (
            "single shooting",
            run_with(SingleShooting::new(model.clone(), plain).unwrap(), None),
            run_with(
                SingleShooting::new(model.clone(), recovering).unwrap(),
                None,
            ),
        ),
        (
            "multiple shooting",
            run_with(MultipleShooting::new(model.clone(), plain).unwrap(), None),
            run_with(
                MultipleShooting::new(model.clone(), recovering).unwrap(),
                None,
            ),
        ),
    ] {
        eprintln!(
            "{name}: ‖F‖ peak {:.1e} / {:.1e}, 200 ms after the step {:.1e} / {:.1e}, \
             |u| up to {:.2} / {:.2}, final position {:.3} / {:.3} (without / with recovery)",
            without.1, with.1, without.3, with.3, without.2, with.2, without.4, with.4
        );
        assert!(
            with.3 < 1e-2 && with.3 < without.3 / 100.0,
            "{name}: {without:?} {with:?}"
        );
        assert!((with.4 - 1.0).abs() < 0.01, "{name}: {with:?}");
        // Without recovery the plant has not settled by the end.
        assert!((without.4 - 1.0).abs() > 0.05, "{name}: {without:?}");
    }
}

/// The closed loop of `sim` with the projected input: the plant never receives an input outside
/// its box, even through an unshaped step (where the solution's own input reaches 8.2).
#[test]
fn the_simulated_plant_receives_the_projected_input() {
    use cgmres::sim::{simulate, ClosedLoop};
    use cgmres::{HeldInput, Prediction};
    // The plant receives the updated input, projected (the input the prediction assumes); the
    // setpoint is jumped to.
    let settings = Settings {
        stages: 40,
        horizon: Horizon::fixed(1.0),
        prediction: Prediction::holding(HeldInput::Updated),
        follow_parameters: false,
        ..Settings::default()
    };
    let mut solver = MultipleShooting::new(Tracker { p_ref: 0.0 }, settings).unwrap();
    solver
        .init_dense_newton(0.0, &[0.0, 0.0], &[0.0], &InitSettings::default())
        .unwrap();
    let config = ClosedLoop {
        duration: 3.0,
        plant_substeps: 1,
        ..ClosedLoop::default()
    };
    let plant = |_t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| {
        dx[0] = x[1];
        dx[1] = u[0];
    };
    let log = simulate(&mut solver, plant, 0.0, &[0.0, 0.0], &config, |t, _x, s| {
        if t >= 1.0 {
            s.ocp_mut().p_ref = 1.0;
        }
    });
    assert!(log.failure.is_none(), "{:?}", log.failure);
    let peak = log.u.iter().fold(0.0f64, |m, u| m.max(u.abs()));
    assert!(peak <= 1.0, "{peak}");
    assert!(peak > 0.99, "the bound is reached: {peak}");
}
