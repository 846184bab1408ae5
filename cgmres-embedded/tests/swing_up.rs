//! The no-std controller, run by a std test: the cart-pole swings up and holds, the applied force
//! stays in its bound, and every update succeeds. (`cargo test -p cgmres-embedded` builds cgmres
//! without std for it; in the workspace's test run, features unify and cgmres has std.)

use cgmres::{Ocp, Solver};
use cgmres_embedded::{settings, CartPole, Controller};

/// One sample of the plant: the model's dynamics by RK4 in `n` substeps. (Not
/// `cgmres::sim::rk4_step`: the `sim` feature would bring std into the build this test is for.)
fn plant(model: &CartPole, x: &mut [f64; 4], u: f64, dt: f64, n: usize) {
    let f = |x: &[f64; 4]| {
        let mut d = [0.0; 4];
        model.f(0.0, x, &[u], &[], &mut d);
        d
    };
    let h = dt / n as f64;
    for _ in 0..n {
        let k1 = f(x);
        let k2 = f(&std::array::from_fn(|i| x[i] + 0.5 * h * k1[i]));
        let k3 = f(&std::array::from_fn(|i| x[i] + 0.5 * h * k2[i]));
        let k4 = f(&std::array::from_fn(|i| x[i] + h * k3[i]));
        for i in 0..4 {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

#[test]
fn swings_up_and_holds() {
    let mut ctl = Controller::new().unwrap();
    let model = CartPole::new();
    let dt = settings().sampling_time;
    let mut x = [0.0; 4];
    let init = ctl.start(0.0, &x).unwrap();
    assert!(init.converged, "{init:?}");
    // The zero-horizon solution satisfies its optimality conditions: ‖F‖ at the start is
    // at the initialiser's tolerance (the horizon has zero length at t = 0).
    let start_error = ctl.solver_mut().optimality_error(0.0, &x).unwrap();
    assert!(start_error < 1e-6, "‖F‖ = {start_error}");
    let mut umax = 0.0f64;
    for k in 0..10_000 {
        let u = ctl.update(k as f64 * dt, &x).unwrap();
        umax = umax.max(u.abs());
        plant(&model, &mut x, u, dt, 10);
    }
    assert!(
        (x[1] - std::f64::consts::PI).abs() < 0.01 && x[0].abs() < 0.05,
        "x(10 s) = {x:?}"
    );
    assert!(umax <= 15.0, "max |u| = {umax}");
    // The update does not panic or corrupt its state on a non-finite measurement.
    assert!(ctl.update(10.0, &[f64::NAN, 0.0, 0.0, 0.0]).is_err());
    assert!(ctl.update(10.0, &x).is_ok());
}
