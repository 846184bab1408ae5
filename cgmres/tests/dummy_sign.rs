//! Dummy inputs and their multipliers stay positive. A dummy s and its multiplier μ (μ = r/(2s)
//! at a solution) that cross zero together reach the mirror branch s < 0, μ < 0: roots of F at
//! which the bound attracts the input instead of holding it, and which Newton does not leave.
//! The cart-pole upright, pushed (θ̇ += 1 rad/s in single shooting, 2.5 rad/s in multiple
//! shooting): its force saturates at once, and without the guard the continuation step drives
//! the force bound's dummy and multiplier through zero in the first updates after the push (to
//! −15 in single shooting), after which the force stayed at its bound while the pole fell
//! (θ = 4.27, θ̇ = 7 rad/s 0.3 s after the push, ‖F‖ 0.5; without it, multiple shooting does
//! not catch the pole either). With it no dummy or multiplier leaves (0, ∞), in either solver,
//! and the pole is caught.

use cgmres::sim::rk4_step;
use cgmres::{
    HeldInput, InitSettings, Integrator, MultipleShooting, Ocp, Prediction, Recovery, Settings,
    SingleShooting, Solver,
};
use cgmres_testkit::fixtures::CartPole;

fn settings() -> Settings {
    Settings {
        stages: 50,
        kmax: 10,
        horizon: cgmres::Horizon::fixed(1.0),
        prediction: Prediction {
            integrator: Integrator::Rk4 { substeps: 1 },
            input: HeldInput::Updated,
        },
        recovery: Recovery {
            threshold: 1e-3,
            budget: cgmres::Budget::Evaluations(50),
            krylov: 40,
            // The guard under test: without the state path the push saturates the force.
            follow_path: false,
        },
        ..Settings::default()
    }
}

/// The smallest dummy input or dummy multiplier over the stages of `solver`'s solution.
fn smallest<S: Solver>(solver: &S) -> f64 {
    let layout = solver.layout();
    let u = solver.solution();
    (0..layout.stages)
        .flat_map(|i| {
            u[layout.dummy(i)]
                .iter()
                .chain(&u[layout.mu_d(i)])
                .copied()
                .collect::<Vec<_>>()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The closed loop: upright at rest, pushed at 0.1 s, 0.4 s in all; asserts that the pole is
/// caught and returns the smallest dummy or multiplier after any update and the largest
/// applied |force|.
fn pushed<S: Solver<Problem = CartPole>>(mut solver: S, push: f64) -> (f64, f64) {
    let x0 = [0.0, std::f64::consts::PI, 0.0, 0.0];
    let init = InitSettings {
        tolerance: 1e-10,
        ..InitSettings::default()
    };
    solver.init_dense_newton(0.0, &x0, &[0.0], &init).unwrap();
    let plant = CartPole::new();
    let dt = solver.settings().sampling_time;
    let (mut x, mut work, mut w) = (x0.to_vec(), vec![0.0; 20], vec![0.0; CartPole::NW]);
    let (mut low, mut force) = (f64::INFINITY, 0.0f64);
    for k in 0..400 {
        let t = k as f64 * dt;
        if k == 100 {
            x[3] += push;
        }
        if solver.update(t, &x).is_ok() {
            low = low.min(smallest(&solver));
        }
        let u = solver.projected_input().to_vec();
        force = force.max(u[0].abs());
        let mut f = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| {
            plant.signals(t, &mut w);
            plant.f(t, x, u, &w, dx);
        };
        rk4_step(&mut f, t, dt, &mut x, &u, &mut work);
    }
    // Caught: near upright, turning slowly, tracking again.
    let error = solver.optimality_error(0.4, &x).unwrap();
    assert!(
        (x[1] - std::f64::consts::PI).abs() < 0.3 && x[3].abs() < 0.5 && error < 1e-2,
        "the pole is not caught: x = {x:?}, ‖F‖ = {error}"
    );
    (low, force)
}

#[test]
fn single_shooting_keeps_dummies_positive() {
    let (low, force) = pushed(
        SingleShooting::new(CartPole::new(), settings()).unwrap(),
        1.0,
    );
    assert!(force > 14.9, "the push saturates the force: {force}");
    assert!(low > 0.0, "a dummy or its multiplier reached {low}");
}

#[test]
fn multiple_shooting_keeps_dummies_positive() {
    // Multiple shooting takes the push into its first defect, which its continuation takes
    // away: 1 rad/s does not saturate the force there (at most 9.4 N), 2.5 rad/s does.
    let ms = MultipleShooting::new(CartPole::new(), settings()).unwrap();
    let (low, force) = pushed(ms, 2.5);
    assert!(force > 14.9, "the push saturates the force: {force}");
    assert!(low > 0.0, "a dummy or its multiplier reached {low}");
}
