//! The prediction of the next measured state, against the exact zero-order-hold solution of a
//! linear plant (the matrix exponential): Euler is x + Δt·(A·x + B·u), RK4 matches the exact
//! state to its truncation error, and the held input is the current one or the updated one as
//! set.

use cgmres::{
    HeldInput, Horizon, InitSettings, Integrator, MultipleShooting, Prediction, Settings,
    SingleShooting, Solver,
};
use cgmres_testkit::lq::Lq;
use nalgebra::DMatrix;

fn plant() -> Lq<2, 1> {
    Lq {
        a: [[0.0, 1.0], [2.0, -0.5]],
        b: [[0.0], [1.0]],
        q: [[1.0, 0.0], [0.0, 0.5]],
        r: [[0.1]],
        qf: [[2.0, 0.0], [0.0, 1.0]],
    }
}

const DT: f64 = 1e-2;

/// x(t + Δt) of ẋ = A·x + B·u with u held: the last column of exp([[A, B·u], [0, 0]]·Δt).
fn exact(x: &[f64], u: f64) -> [f64; 2] {
    exact_of(&plant(), x, u)
}

fn exact_of(p: &Lq<2, 1>, x: &[f64], u: f64) -> [f64; 2] {
    let mut m = DMatrix::<f64>::zeros(3, 3);
    for i in 0..2 {
        for j in 0..2 {
            m[(i, j)] = p.a[i][j] * DT;
        }
        m[(i, 2)] = p.b[i][0] * u * DT;
    }
    let e = m.exp();
    let y = nalgebra::DVector::from_vec(vec![x[0], x[1], 1.0]);
    let z = e * y;
    [z[0], z[1]]
}

fn euler(x: &[f64], u: f64) -> [f64; 2] {
    let p = plant();
    let f = |i: usize| p.a[i][0] * x[0] + p.a[i][1] * x[1] + p.b[i][0] * u;
    [x[0] + DT * f(0), x[1] + DT * f(1)]
}

fn settings(prediction: Prediction) -> Settings {
    Settings {
        sampling_time: DT,
        zeta: Some(50.0),
        stages: 10,
        horizon: Horizon::fixed(0.5),
        prediction,
        // The plain continuation step this test checks (recovery is on by default).
        recovery: cgmres::Recovery::OFF,
        ..Settings::default()
    }
}

/// Runs three updates from x0 and returns, for the last, (x, u₀, u̇₀ before it, the predicted
/// next state).
fn last_prediction<S: Solver>(mut solver: S) -> (Vec<f64>, f64, f64, Vec<f64>) {
    let x0 = [1.0, -0.5];
    solver
        .init_dense_newton(0.0, &x0, &[0.0], &InitSettings::default())
        .unwrap();
    let mut x = x0.to_vec();
    for k in 0..2 {
        solver.update(k as f64 * DT, &x).unwrap();
        x = exact(&x, solver.input()[0]).to_vec();
    }
    let (u0, udot0) = (solver.solution()[0], solver.direction()[0]);
    assert!(udot0.abs() > 1e-3, "the direction matters here: {udot0}");
    solver.update(2.0 * DT, &x).unwrap();
    (x, u0, udot0, solver.predicted_next_state().to_vec())
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter().zip(b).all(|(p, q)| (p - q).abs() <= tol)
}

fn check<S: Solver>(make: impl Fn(Settings) -> S) {
    let euler_current = Prediction::EULER;
    let (x, u0, _, p) = last_prediction(make(settings(euler_current)));
    assert!(close(&p, &euler(&x, u0), 1e-14), "{p:?}");
    // Euler is visibly not the exact state here, so the comparisons below can fail.
    assert!(!close(&euler(&x, u0), &exact(&x, u0), 1e-6));

    for substeps in [1, 4] {
        let rk4 = Integrator::Rk4 { substeps };
        let current = Prediction {
            integrator: rk4,
            input: HeldInput::Current,
        };
        let (x, u0, udot0, p) = last_prediction(make(settings(current)));
        let tol = 1e-10 / (substeps as f64).powi(4);
        assert!(close(&p, &exact(&x, u0), tol), "{p:?} {:?}", exact(&x, u0));
        let updated = u0 + DT * udot0;
        assert!(!close(&p, &exact(&x, updated), 1e-6));

        let updated_held = Prediction {
            integrator: rk4,
            input: HeldInput::Updated,
        };
        let (x, u0, udot0, p) = last_prediction(make(settings(updated_held)));
        let updated = u0 + DT * udot0;
        assert!(close(&p, &exact(&x, updated), tol), "{p:?}");
        assert!(!close(&p, &exact(&x, u0), 1e-6));
    }
}

#[test]
fn single_shooting_predicts_as_set() {
    check(|s| SingleShooting::new(plant(), s).unwrap());
}

#[test]
fn multiple_shooting_predicts_as_set() {
    check(|s| MultipleShooting::new(plant(), s).unwrap());
}

/// An oscillator of 300 rad/s, lightly damped: 3 rad over the 10 ms sample.
fn fast() -> Lq<2, 1> {
    Lq {
        a: [[0.0, 1.0], [-9e4, -10.0]],
        ..plant()
    }
}

/// The predicted next state's error against the exact one, relative to it, after two updates
/// from a state that excites the fast mode.
fn fast_prediction_error<S: Solver<Problem = Lq<2, 1>>>(mut solver: S) -> f64 {
    let mut x = vec![0.01, 1.0];
    solver
        .init_dense_newton(0.0, &x, &[0.0], &InitSettings::default())
        .unwrap();
    let mut error = 0.0;
    for k in 0..2 {
        let held = solver.current_input()[0];
        solver.update(k as f64 * DT, &x).unwrap();
        let next = exact_of(&fast(), &x, held);
        let p = solver.predicted_next_state();
        let norm = next.iter().map(|v| v * v).sum::<f64>().sqrt();
        let diff = p
            .iter()
            .zip(next)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>();
        error = diff.sqrt() / norm;
        x = next.to_vec();
    }
    error
}

/// The default prediction (`Integrator::Auto`) takes as many RK4 sub-steps over the sample as
/// the model's fastest mode needs (chosen by the initialiser from f's Jacobian): on the fast
/// oscillator it predicts within 2 % where one RK4 step over the sample is off by more than
/// 30 %. Both solvers.
#[test]
fn the_default_prediction_follows_a_fast_mode() {
    let settings = settings(Prediction::default());
    let one_step = Settings {
        prediction: Prediction::holding(HeldInput::Current),
        ..settings
    };
    let ss = |s| SingleShooting::new(fast(), s).unwrap();
    let ms = |s| MultipleShooting::new(fast(), s).unwrap();
    for (auto, one) in [
        (
            fast_prediction_error(ss(settings)),
            fast_prediction_error(ss(one_step)),
        ),
        (
            fast_prediction_error(ms(settings)),
            fast_prediction_error(ms(one_step)),
        ),
    ] {
        assert!(auto < 2e-2, "Auto: {auto:e}");
        assert!(one > 0.3, "one RK4 step: {one:e}");
    }
}
