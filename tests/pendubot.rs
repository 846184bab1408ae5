//! The pendubot: its derived equations of motion against energy conservation, and the swing-up
//! by multiple shooting.

mod common;

use cgmres::sim::rk4_step;
use cgmres::Ocp;
use cgmres_examples::problems::pendubot::{swing_up_settings, Pendubot};
use cgmres_testkit::fixtures::Lcg;

/// dE/dt along the dynamics, by central differences of the energy computed from positions and
/// velocities, is the input's power u·θ̇₁ (zero with u = 0).
#[test]
fn energy_changes_at_the_input_power() {
    let p = Pendubot::default();
    let mut rng = Lcg(7);
    for _ in 0..200 {
        let x: Vec<f64> = (0..4).map(|_| rng.uniform(-4.0, 4.0)).collect();
        for u in [0.0, rng.uniform(-5.0, 5.0)] {
            let mut dx = [0.0; 4];
            p.f(0.0, &x, &[u], &[], &mut dx);
            let e = 1e-6;
            let along =
                |s: f64| -> Vec<f64> { x.iter().zip(&dx).map(|(a, b)| a + s * b).collect() };
            let rate = (p.energy(&along(e)) - p.energy(&along(-e))) / (2.0 * e);
            let power = u * x[2];
            let scale = 1.0 + dx.iter().map(|v| v.abs()).fold(0.0, f64::max);
            assert!(
                (rate - power).abs() < 1e-6 * scale,
                "x = {x:?}, u = {u}: dE/dt = {rate}, u·θ̇₁ = {power}"
            );
        }
    }
}

/// Unforced, from a large swing, the energy stays constant over 5 s of fine RK4.
#[test]
fn unforced_motion_conserves_energy() {
    let p = Pendubot::default();
    let mut x = [2.0, -1.0, 3.0, -2.0];
    let e0 = p.energy(&x);
    let mut work = [0.0; 20];
    let mut f = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| p.f(t, x, u, &[], dx);
    let dt = 1e-4;
    let mut drift: f64 = 0.0;
    for k in 0..50_000 {
        rk4_step(&mut f, k as f64 * dt, dt, &mut x, &[0.0], &mut work);
        drift = drift.max((p.energy(&x) - e0).abs());
    }
    assert!(
        drift < 1e-9 * (1.0 + e0.abs()),
        "energy drift {drift} from {e0}"
    );
}

/// The swing-up from rest over 10 s, both links upright within 0.01 rad at the end; its log.
fn swing_up(dummies: cgmres::Dummies) -> cgmres::sim::Log {
    swing_up_with(swing_up_settings(), dummies)
}

/// [`swing_up`] with the given settings.
fn swing_up_with(settings: cgmres::Settings, dummies: cgmres::Dummies) -> cgmres::sim::Log {
    let log = common::multiple_shooting_run(
        &Pendubot::default(),
        settings,
        dummies,
        &[0.0; 4],
        &[0.01],
        10.0,
    );
    let last = log.state(log.len() - 1);
    assert!(
        (last[0] - std::f64::consts::PI).abs() < 0.01 && last[1].abs() < 0.01,
        "x(10 s) = {last:?}"
    );
    log
}

/// The largest |u| from step `from` on.
fn umax(log: &cgmres::sim::Log, from: usize) -> f64 {
    log.u[from..].iter().fold(0.0f64, |m, u| m.max(u.abs()))
}

#[test]
fn swings_up_both_links() {
    let log = swing_up(cgmres::Dummies::Unknowns);
    // Up by 3 s (measured over 40 perturbed initial guesses: settled by 2.2 s, ‖F‖ after 3 s at
    // most 4.5e-5, defects included); the input then stays far inside its bound (≤ 0.17).
    let settled = log.error[3000..].iter().cloned().fold(0.0, f64::max);
    assert!(settled < 1e-3, "‖F‖ after the swing-up reached {settled}");
    assert!(
        umax(&log, 3000) <= 1.0,
        "max |u| after 3 s = {}",
        umax(&log, 3000)
    );
    // The dummy-input bound is tracked at the rate ζ, not enforced: measured overshoot 0.08 %
    // (5.004) over those 40 runs.
    assert!(umax(&log, 0) <= 5.0 * 1.01, "max |u| = {}", umax(&log, 0));
}

/// At ζ = 300 the closed-form dummies swing it up too (measured over 30 perturbed initial
/// guesses: all upright, the input within its bound, at most 4.92).
#[test]
fn swings_up_with_closed_form_dummies() {
    let log = swing_up(cgmres::Dummies::ClosedForm);
    assert!(umax(&log, 0) <= 5.0, "max |u| = {}", umax(&log, 0));
}

/// With bounded recovery on (above ‖F‖ = 1e-3, 50 evaluations), the swing-up, whose ‖F‖ sits
/// between 1e-3 and 0.2 for 1.6 s by design (ζΔt = 0.3), still swings both links up: recovery's
/// state path engages only where the measured state has jumped from the state the solution was
/// made for (farther than that state's own motion over a sample), not at every update of a
/// solution converging slowly; engaging there, it planned for states short of the measured
/// ones and the pendubot ended at x = [2.14, 2.25, …].
#[test]
fn swings_up_with_recovery_on() {
    let settings = cgmres::Settings {
        recovery: cgmres::Recovery {
            threshold: 1e-3,
            budget: cgmres::Budget::Evaluations(50),
            krylov: 40,
            follow_path: true,
        },
        ..swing_up_settings()
    };
    for dummies in [cgmres::Dummies::Unknowns, cgmres::Dummies::ClosedForm] {
        swing_up_with(settings, dummies);
    }
}
