//! What a control loop reads from the solver: the input projected onto its box, and the rollout
//! of the current solution.

use cgmres::{Horizon, InitSettings, MultipleShooting, Ocp, Settings, SingleShooting, Solver};

/// Two bounds on `a` (their intersection is [−1, 0.5]), a soft one on `a` (a penalty: not a
/// box), one on `b` from below only, and one on the state (not an input's).
#[derive(Ocp)]
#[ocp(states(p, v), inputs(a, b))]
#[ocp(
    dynamics(p = v, v = a - 0.5 * v + 0.1 * b),
    stage_cost = 0.5 * (p.powi(2) + v.powi(2) + a.powi(2) + b.powi(2)),
    terminal_cost = 0.5 * (p.powi(2) + v.powi(2)),
    inequality(a, lower = -2.0, upper = a_max, dummy = 0.1),
    inequality(a, lower = -1.0, semismooth = 0.01),
    inequality(a, upper = 0.1, penalty = 10.0),
    inequality(b, lower = 0.2, barrier = 0.01),
    inequality(p, lower = -5.0, upper = 5.0, relaxed = 0.01, delta = 0.1),
)]
struct Boxed {
    a_max: f64,
}

#[test]
fn input_bounds_are_the_intersection_of_the_hard_bounds_on_each_input() {
    let m = Boxed { a_max: 0.5 };
    assert_eq!(m.input_bounds(0), (-1.0, 0.5));
    assert_eq!(m.input_bounds(1), (0.2, f64::INFINITY));
    assert_eq!(m.input_bounds(2), (f64::NEG_INFINITY, f64::INFINITY));
}

#[test]
fn the_projected_input_is_the_input_clipped_to_its_box() {
    let settings = Settings {
        stages: 2,
        ..Settings::default()
    };
    let mut solver = SingleShooting::new(Boxed { a_max: 0.5 }, settings).unwrap();
    let dim = solver.layout().dim();
    for (a, b, want) in [
        (0.7, 1.0, [0.5, 1.0]),
        (-1.5, 0.1, [-1.0, 0.2]),
        (0.3, 0.4, [0.3, 0.4]),
    ] {
        let mut u = vec![0.5; dim];
        u[0] = a;
        u[1] = b;
        solver.init_with_solution(0.0, &u).unwrap();
        assert_eq!(solver.input(), &[a, b]);
        assert_eq!(solver.projected_input(), &want);
    }
    // A parameter changed between updates moves the box.
    solver.ocp_mut().a_max = 0.25;
    assert_eq!(solver.projected_input(), &[0.25, 0.4]);
}

/// ẋ = −x + u: the rollout of stage inputs uᵢ is x_{i+1} = xᵢ + Δτ(−xᵢ + uᵢ).
#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = -x + u),
      stage_cost = 0.5 * (x.powi(2) + u.powi(2)), terminal_cost = 0.5 * x.powi(2))]
struct Decay {}

fn check_rollout<S: Solver>(mut solver: S) {
    let mut x = [1.0];
    solver
        .init_dense_newton(0.0, &x, &[0.0], &InitSettings::default())
        .unwrap();
    for k in 0..20 {
        solver.update(k as f64 * 1e-3, &x).unwrap();
        x[0] += 1e-3 * (-x[0] + solver.input()[0]);
    }
    let t = 0.02;
    let dtau = solver.stage_length(t);
    let n = solver.layout().stages;
    let inputs: Vec<f64> = (0..n).map(|i| solver.stage_input(i).unwrap()[0]).collect();
    let mut want = vec![x[0]];
    for u in &inputs {
        let last = *want.last().unwrap();
        want.push(last + dtau * (-last + u));
    }
    let got = solver.rollout(t, &x).unwrap();
    assert_eq!(got.len(), n + 1);
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        assert!((g - w).abs() < 1e-14, "stage {i}: {g} vs {w}");
    }
    assert!(solver.rollout(t, &[f64::NAN]).is_err());
}

#[test]
fn the_rollout_is_the_current_inputs_simulated() {
    let settings = Settings {
        stages: 10,
        horizon: Horizon::fixed(0.5),
        ..Settings::default()
    };
    check_rollout(SingleShooting::new(Decay {}, settings).unwrap());
    check_rollout(MultipleShooting::new(Decay {}, settings).unwrap());
}

/// The current input is the first input the update's prediction assumed: with the plant equal to
/// that prediction (one Euler step of the model under `current_input()`), the next update starts
/// from exactly the optimality error the last one predicted (`error_after`), also when recovery
/// moved the solution first; with the updated input the next error differs. Both solvers.
fn check_current<S: Solver<Problem = Boxed>>(mut solver: S) {
    let mut x = [1.0, 0.0];
    solver
        .init_dense_newton(0.0, &x, &[0.0, 0.5], &InitSettings::default())
        .unwrap();
    let (mut recovered, mut worst) = (0, 0.0f64);
    for k in 0..200 {
        if k == 50 {
            // A setpoint-like jump: the bound moves, ‖F‖ jumps, recovery acts.
            solver.ocp_mut().a_max = 0.2;
        }
        let info = solver.update(k as f64 * 1e-3, &x).unwrap();
        if info.recovery_evaluations > 0 {
            recovered += 1;
        }
        let u = solver.current_input().to_vec();
        let mut dx = [0.0; 2];
        solver.ocp().f(0.0, &x, &u, &[], &mut dx);
        x = [x[0] + 1e-3 * dx[0], x[1] + 1e-3 * dx[1]];
        let predicted = info.error_after.unwrap();
        if k + 1 < 200 {
            let next = solver.optimality_error((k + 1) as f64 * 1e-3, &x).unwrap();
            worst = worst.max((next - predicted).abs() / predicted.max(1e-12));
        }
        // Projected onto its box, like projected_input.
        assert!(u[0] >= -1.0 && u[0] <= solver.ocp().a_max, "{u:?}");
    }
    assert!(recovered > 0, "the jump did not trigger recovery");
    assert!(worst < 1e-9, "relative mismatch {worst:e}");
}

#[test]
fn the_current_input_is_the_one_the_prediction_assumed() {
    let settings = Settings {
        stages: 10,
        horizon: Horizon::fixed(0.5),
        recovery: cgmres::Recovery {
            threshold: 1e-3,
            budget: cgmres::Budget::Evaluations(30),
            krylov: 20,
            follow_path: true,
        },
        // The bound jumps (its path would measure each error after at a point of it, not at
        // the bound the next update starts from).
        follow_parameters: false,
        // The plant below is that prediction: one Euler step.
        prediction: cgmres::Prediction::EULER,
        ..Settings::default()
    };
    check_current(SingleShooting::new(Boxed { a_max: 0.5 }, settings).unwrap());
    check_current(MultipleShooting::new(Boxed { a_max: 0.5 }, settings).unwrap());
}
