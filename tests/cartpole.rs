//! The cart-pole swing-up with the reference implementation's parameters and settings, and the
//! hand-written cart-pole derivatives against the dual-number oracle.

mod common;

use cgmres::sim::{simulate, ClosedLoop};
use cgmres::{InitSettings, Ocp, QuadraticModel, Settings, SingleShooting, Solver};
use cgmres_examples::problems::cartpole::{single_shooting_settings, CartPole};
use cgmres_testkit::dual::Auto;
use cgmres_testkit::fixtures::Lcg;

fn close(a: &[f64], b: &[f64], what: &str) {
    for (x, y) in a.iter().zip(b) {
        assert!(
            (x - y).abs() <= 1e-10 * (1.0 + y.abs()),
            "{what}: {a:?} vs {b:?}"
        );
    }
}

#[test]
fn hand_written_derivatives_match_duals() {
    let hand = CartPole::default();
    let auto = Auto(CartPole::default());
    let mut rng = Lcg(42);
    for _ in 0..200 {
        let x: Vec<f64> = (0..4).map(|_| rng.uniform(-4.0, 4.0)).collect();
        let u = [rng.uniform(-15.0, 15.0)];
        let v: Vec<f64> = (0..4).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let (mut ax, mut au, mut bx, mut bu) = ([0.0; 4], [0.0; 1], [0.0; 4], [0.0; 1]);
        hand.f_vjp(0.0, &x, &u, &[], &v, &mut ax, &mut au);
        auto.f_vjp(0.0, &x, &u, &[], &v, &mut bx, &mut bu);
        close(&ax, &bx, "f_x^T v");
        close(&au, &bu, "f_u^T v");
        let (mut a, mut b) = ([0.0; 16], [0.0; 16]);
        hand.f_x(0.0, &x, &u, &[], &mut a);
        auto.f_x(0.0, &x, &u, &[], &mut b);
        close(&a, &b, "f_x");
        let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
        hand.f_u(0.0, &x, &u, &[], &mut a);
        auto.f_u(0.0, &x, &u, &[], &mut b);
        close(&a, &b, "f_u");
        let (mut hx, mut hu, mut ax, mut au) = ([0.0; 4], [0.0; 1], [0.0; 4], [0.0; 1]);
        hand.h_grad(0.0, &x, &u, &[], &v, &[], &mut hx, &mut hu);
        auto.h_grad(0.0, &x, &u, &[], &v, &[], &mut ax, &mut au);
        close(&hx, &ax, "H_x");
        close(&hu, &au, "H_u");
        let (mut a1, mut a2, mut a3) = ([0.0; 16], [0.0; 4], [0.0; 1]);
        let (mut b1, mut b2, mut b3) = ([0.0; 16], [0.0; 4], [0.0; 1]);
        hand.l_hessians(0.0, &x, &u, &[], &mut a1, &mut a2, &mut a3);
        auto.l_hessians(0.0, &x, &u, &[], &mut b1, &mut b2, &mut b3);
        close(&a1, &b1, "L_xx");
        close(&a2, &b2, "L_xu");
        close(&a3, &b3, "L_uu");
    }
}

/// The reference configuration: single shooting, T_f = 2 s growing at α = 1, N = 100, kmax = 10,
/// Δt = 1 ms, ζ = 1000, Euler prediction, u = 0.01 initially, 10 s from rest; but with the
/// forward-difference step h = 1e-6 instead of 1e-8.
///
/// Why h differs: single shooting over 2 s of this unstable plant makes F_U badly conditioned, and
/// at h = 1e-8 the rounding noise of the forward differences decides the outcome. Measured with the
/// correct θ̇² model: at h = 1e-8, merely reordering the sums of GMRES' dot products switches the
/// closed loop between holding the pole at θ = π and settling at θ ≈ 2.86 after a ‖F‖ excursion to
/// 3e4. Every h from 1e-7 to 3e-6 gives the same trajectory (and so do kmax 8–12 and ζ 800–1000),
/// so the test sits in the middle of that range.
fn reference_settings() -> Settings {
    single_shooting_settings()
}

#[test]
fn swings_up_and_holds_with_the_reference_settings() {
    let model = CartPole::default();
    let mut solver = SingleShooting::new(model.clone(), reference_settings()).unwrap();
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
    // The dummy-input bound is an equality that continuation tracks, not enforces: |u| ≤ 15 holds
    // up to the tracking error.
    let umax = log.u.iter().fold(0.0f64, |m, u| m.max(u.abs()));
    assert!(umax <= 15.0 * (1.0 + 2e-3), "max |u| = {umax}");
    // Single shooting over 2 s of an unstable plant makes F extremely sensitive to the state
    // (F_x ~ e^(2·4.6·2) ~ 1e8 near the upright: measured, a 2e-6 rad state mismatch moves ‖F‖
    // from 0.03 to 17), so ‖F‖ before an update is dominated by the O(Δt²) gap between the
    // predicted and the measured state and stays of order 1 after the swing-up. It must stay
    // bounded and settle: no divergence, and below 1 over the last second.
    let peak = log.error.iter().cloned().fold(0.0, f64::max);
    assert!(peak < 100.0, "‖F‖ peaked at {peak}");
    let settled = log.error[9000..].iter().cloned().fold(0.0, f64::max);
    assert!(settled < 1.0, "‖F‖ over the last second reached {settled}");
}

#[test]
fn closed_loop_log_writes_csv() {
    let model = CartPole::default();
    let mut solver = SingleShooting::new(model.clone(), reference_settings()).unwrap();
    let x0 = [0.0; 4];
    solver
        .init_zero_horizon(0.0, &x0, &[0.01], &InitSettings::default())
        .unwrap();
    let config = ClosedLoop {
        duration: 0.05,
        plant_substeps: 4,
        ..ClosedLoop::default()
    };
    let plant = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| model.f(t, x, u, &[], dx);
    let log = simulate(&mut solver, plant, 0.0, &x0, &config, |_, _, _| {});
    assert_eq!(log.len(), 50);
    let mut buf = Vec::new();
    log.write_csv(&mut buf).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "t,x0,x1,x2,x3,u0,error,update_us,gmres_iterations,solution_u0,error_after,\
         error_estimate,error_recovered,delivered,recovery_evaluations,relaxed,state_fraction,\
         moved,reset"
    );
    assert_eq!(lines.len(), 51);
    let row: Vec<f64> = lines[10].split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(row[0], log.t[9]);
    assert_eq!(&row[1..5], log.state(9));
    assert_eq!(row[5], log.input(9)[0]);
    assert_eq!(row[9], log.solution_u[9]);
    assert_eq!(row[10], log.error_after[9]);
    // (NaN where the estimate does not apply: it prints as NaN and parses back.)
    let estimate = log.error_estimate[9];
    assert!(row[11] == estimate || (row[11].is_nan() && estimate.is_nan()));
    let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
    assert!(same(row[12], log.error_recovered[9]));
    assert!(same(row[13], log.delivered(9)));
    assert_eq!(row[14], log.recovery_evaluations[9] as f64);
    assert_eq!(row[15], f64::from(u8::from(log.relaxed[9])));
    assert!(same(row[16], log.state_fraction[9]));
    assert_eq!(row[17], f64::from(u8::from(log.moved[9])));
    assert_eq!(row[18], f64::from(u8::from(log.reset[9])));
    // An unwritable path is an error value.
    assert!(log.save_csv("/nonexistent-dir/log.csv").is_err());
}
