//! A setpoint changed at run time: stepped, F jumps and the dummy-bounded input leaves its box
//! for a while; moved through a `RateLimited` value, F stays near its tracking level and the
//! input inside its box.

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
fn run(mut shaping: Option<RateLimited>) -> (f64, f64, f64) {
    let settings = Settings {
        stages: 40,
        horizon: Horizon::fixed(1.0),
        ..Settings::default()
    };
    let mut solver = MultipleShooting::new(Tracker { p_ref: 0.0 }, settings).unwrap();
    let mut x = [0.0, 0.0];
    solver
        .init_dense_newton(0.0, &x, &[0.0], &InitSettings::default())
        .unwrap();
    let (mut before, mut after, mut input) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..4000 {
        let t = k as f64 * 1e-3;
        let target = if t >= 1.0 { 1.0 } else { 0.0 };
        solver.ocp_mut().p_ref = match shaping.as_mut() {
            Some(s) => s.step(target, 1e-3),
            None => target,
        };
        let info = solver.update(t, &x).unwrap();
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
    assert!((x[0] - 1.0).abs() < 0.05, "settles at the setpoint: {x:?}");
    (before, after, input)
}

#[test]
fn a_rate_limited_setpoint_keeps_the_optimality_error_bounded() {
    let (before, stepped, stepped_input) = run(None);
    let (_, shaped, shaped_input) = run(Some(RateLimited::new(0.0, 0.5)));
    eprintln!(
        "‖F‖ before {before:.1e}; after a step {stepped:.1e} (|u| up to {stepped_input:.3}), \
         rate-limited {shaped:.1e} (|u| up to {shaped_input:.3})"
    );
    assert!(stepped > 100.0 * shaped, "{stepped} vs {shaped}");
    assert!(shaped < 1e-1, "{shaped}");
    assert!(shaped_input <= 1.0 + 1e-3, "{shaped_input}");
}
