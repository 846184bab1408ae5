//! The mobile robot passes two obstacles, kept out of them by the semi-smooth method, with the
//! reference configuration (multiple shooting, T growing to 1.5 s, N = 50, kmax = 10).

mod common;

use cgmres::{Dummies, Horizon, Settings, Solver};
use cgmres_examples::problems::mobile_robot::MobileRobot;

fn settings(kmax: usize) -> Settings {
    Settings {
        sampling_time: 1e-3,
        zeta: Some(1000.0),
        fd_step: 1e-8,
        kmax,
        stages: 50,
        horizon: Horizon::growing(1.5, 1.0),
        ..Settings::default()
    }
}

/// Every simulated step outside both obstacles, and x₀ ≥ 3.9 at 10 s.
fn passes(dummies: Dummies, kmax: usize) {
    let model = MobileRobot::default();
    let log = common::multiple_shooting_run(
        &model,
        settings(kmax),
        dummies,
        &[0.0; 3],
        &[0.1, 0.1],
        10.0,
    );
    let closest = (0..log.len())
        .map(|k| model.clearance(log.state(k)))
        .fold(f64::INFINITY, f64::min);
    let last = log.state(log.len() - 1);
    assert!(closest > 0.0, "entered an obstacle: clearance {closest}");
    assert!(last[0] >= 3.9, "x₀(10 s) = {}", last[0]);
}

/// The input bounds' dummies in closed form, as the reference solver treats them. (Measured:
/// the closest approach is 2e-4 m: the path hugs the first obstacle, held off it by the
/// smoothed complementarity 2νg = ε. With the dummies as GMRES
/// unknowns the same run stalls at the first obstacle and diverges at kmax = 10, and passes
/// from kmax = 15.)
#[test]
fn passes_the_obstacles_with_closed_form_dummies() {
    passes(Dummies::ClosedForm, 10);
}

#[test]
fn passes_the_obstacles_with_dummy_unknowns_and_kmax_15() {
    passes(Dummies::Unknowns, 15);
}

/// Bounds and weights changed between updates are the ones the residual uses: after
/// `ocp_mut`, F is exactly that of a solver built with the new parameters (and not the old F).
#[test]
fn changed_bounds_and_weights_reach_the_residual() {
    let x = [0.5, -0.2, 0.1];
    let changed = MobileRobot {
        v_max: 0.4,
        w_max: 0.3,
        fb_epsilon: 0.02,
        obstacle1: [1.0, 0.25, 0.6],
        ..MobileRobot::default()
    };
    let mut solver = cgmres::SingleShooting::new(MobileRobot::default(), settings(10)).unwrap();
    let mut fresh = cgmres::SingleShooting::new(changed.clone(), settings(10)).unwrap();
    let dim = solver.solution().len();
    // A point with every dummy, dummy multiplier and semi-smooth multiplier non-zero.
    let u: Vec<f64> = (0..dim).map(|k| 0.1 + 0.01 * (k % 7) as f64).collect();
    let residual = |s: &mut cgmres::SingleShooting<MobileRobot>| {
        let mut f = vec![0.0; dim];
        s.evaluate_residual(1.0, &x, &u, &mut f).unwrap();
        f
    };
    let before = residual(&mut solver);
    *solver.ocp_mut() = changed;
    let after = residual(&mut solver);
    assert_eq!(after, residual(&mut fresh));
    // Each stage's rows are [H_u (2) | 2μs − r (2) | ψ(z) + s² (2) | Fischer–Burmeister (2)]:
    // the last four read the bounds, the smoothing and the first obstacle's radius, and so
    // change at every stage. (H_u reads ψ'(z) = 2z, the same for any symmetric box.)
    assert_eq!(dim % 8, 0);
    for (i, (b, a)) in before
        .chunks_exact(8)
        .zip(after.chunks_exact(8))
        .enumerate()
    {
        assert!(
            b[4..].iter().zip(&a[4..]).all(|(b, a)| b != a),
            "stage {i}: {b:?} {a:?}"
        );
    }
}
