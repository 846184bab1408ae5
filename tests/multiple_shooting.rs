//! Multiple-shooting C/GMRES: the cart-pole swing-up over a fixed horizon, and the condensed
//! direction against the uncondensed dense continuation system.

mod common;

use cgmres::sim::{simulate, ClosedLoop};
use cgmres::{Horizon, InitSettings, Integrator, MultipleShooting, Ocp, Settings};
use cgmres_examples::problems::cartpole::CartPole;

/// The reference multiple-shooting configuration: fixed T = 2 s, N = 100, kmax = 5, Δt = 1 ms,
/// ζ = 1000, h = 1e-8, Euler, u = 0.01 initially, 10 s from rest.
fn reference_settings() -> Settings {
    Settings {
        sampling_time: 1e-3,
        zeta: 1000.0,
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
    let model = CartPole::default();
    let mut solver = MultipleShooting::new(model.clone(), reference_settings()).unwrap();
    let x0 = [0.0; 4];
    let init = solver
        .init_zero_horizon(0.0, &x0, &[0.01], &InitSettings::default())
        .unwrap();
    assert!(init.converged, "{init:?}");
    let config = ClosedLoop {
        duration: 10.0,
        plant_substeps: 10,
        ..ClosedLoop::default()
    };
    let plant = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| model.f(t, x, u, &[], dx);
    let log = simulate(&mut solver, plant, 0.0, &x0, &config, |_, _, _| {});
    assert!(log.failure.is_none(), "{:?}", log.failure);
    assert_eq!(log.len(), 10_000);
    let last = log.state(log.len() - 1);
    assert!(
        (last[1] - std::f64::consts::PI).abs() < 0.01,
        "θ(10 s) = {}",
        last[1]
    );
    // The zero-horizon start is far from optimal over a 2 s horizon (‖F‖ ≈ 70 at t = 0) and the
    // swing-up is a large transient; once the pole is up (2.5 s) the full optimality error,
    // defects included, stays small.
    let swing = log.error.iter().cloned().fold(0.0, f64::max);
    assert!(swing < 1e3, "‖F‖ peaked at {swing}");
    let settled = log.error[2500..].iter().cloned().fold(0.0, f64::max);
    assert!(settled < 0.05, "‖F‖ after the swing-up reached {settled}");
    // The dummy-input bound is tracked at the rate ζ, not enforced: during the swing-up the input
    // overshoots it by up to 2.3 % (15.34).
    let umax = log.u.iter().fold(0.0f64, |m, u| m.max(u.abs()));
    assert!(umax <= 15.0 * 1.03, "max |u| = {umax}");
}
