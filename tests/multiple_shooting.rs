//! Multiple-shooting C/GMRES: the cart-pole swing-up over a fixed horizon (the condensed
//! direction against the dense system is a contract test of `cgmres`, `cgmres/tests/condensed.rs`).

mod common;

use cgmres::{Horizon, Integrator, Settings};
use cgmres_examples::problems::cartpole::CartPole;

/// The reference multiple-shooting configuration: fixed T = 2 s, N = 100, kmax = 5, Δt = 1 ms,
/// ζ = 1000, h = 1e-8, Euler, u = 0.01 initially, 10 s from rest.
fn reference_settings() -> Settings {
    Settings {
        sampling_time: 1e-3,
        zeta: Some(1000.0),
        fd_step: 1e-8,
        kmax: 5,
        stages: 100,
        horizon: Horizon::fixed(2.0),
        integrator: Integrator::Euler,
        ..Settings::default()
    }
}

#[test]
fn cartpole_swings_up_and_holds_over_a_fixed_horizon() {
    let log = common::multiple_shooting_run(
        &CartPole::default(),
        reference_settings(),
        cgmres::Dummies::Unknowns,
        &[0.0; 4],
        &[0.01],
        10.0,
    );
    let last = log.state(log.len() - 1);
    assert!(
        (last[1] - std::f64::consts::PI).abs() < 0.01,
        "θ(10 s) = {}",
        last[1]
    );
    // The zero-horizon start is far from optimal over a 2 s horizon (‖F‖ ≈ 70 at t = 0) and the
    // swing-up is a large transient; once the pole is up (2.5 s) the full optimality error,
    // defects included, stays small. The swing-up is chaotic in the solver's rounding: over 40
    // initial guesses 0.01·(1 + k·10⁻⁷), 39 ended within 0.01 rad of upright (one at 0.16), ‖F‖
    // peaked at up to 889, and the input overshot its bound by up to 15 % (17.2).
    let swing = log.error.iter().cloned().fold(0.0, f64::max);
    assert!(swing < 1e4, "‖F‖ peaked at {swing}");
    let settled = log.error[2500..].iter().cloned().fold(0.0, f64::max);
    assert!(settled < 0.05, "‖F‖ after the swing-up reached {settled}");
    // The dummy-input bound is tracked at the rate ζ, not enforced; once up, the input stays
    // inside it (at most 4.8 after 2.5 s in the 39 runs that came up).
    let umax = log.u.iter().fold(0.0f64, |m, u| m.max(u.abs()));
    assert!(umax <= 15.0 * 1.2, "max |u| = {umax}");
    let umax_up = log.u[2500..].iter().fold(0.0f64, |m, u| m.max(u.abs()));
    assert!(umax_up <= 15.0, "max |u| after 2.5 s = {umax_up}");
}
