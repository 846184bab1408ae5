//! The prediction of the next state in closed loop: single shooting over the horizon of an
//! unstable plant amplifies its error. On the cart-pole balancing after a 1 m setpoint step
//! (T = 1 s, N = 50, kmax = 10), the plant receiving the updated, projected input: with the
//! reference implementation's prediction (Euler, current input) ‖F‖ at the start of each update
//! is far above the `error_after` the update before measured at its predicted state; with RK4
//! and the updated input the two are close, and the measured state is close to where the update
//! predicted it.

use cgmres::sim::rk4_step;
use cgmres::{
    HeldInput, InitSettings, Integrator, Ocp, Prediction, Settings, SingleShooting, Solver,
};
use cgmres_examples::stress::cartpole_settings;
use cgmres_examples::stress::models::{CartPoleDummy, StressModel};

/// Per update after the step: (‖F‖ at its start / `error_after` of the update before, distance of
/// the measured state from the predicted one).
fn closed_loop(prediction: Prediction) -> Vec<(f64, f64)> {
    let settings = Settings {
        prediction,
        measure_error_after: true,
        // The setpoint jumps: the ratios compare each update's start with the error after the
        // one before at the same parameters.
        follow_parameters: false,
        ..cartpole_settings()
    };
    let mut solver = SingleShooting::new(CartPoleDummy::default(), settings).unwrap();
    let mut x = vec![0.0, std::f64::consts::PI, 0.0, 0.0];
    let init = InitSettings {
        tolerance: 1e-10,
        ..InitSettings::default()
    };
    solver.init_dense_newton(0.0, &x, &[0.0], &init).unwrap();
    solver.ocp_mut().set_setpoint(&[1.0]);
    let plant = solver.ocp().clone();
    let dt = settings.sampling_time;
    let mut work = vec![0.0; 5 * CartPoleDummy::NX];
    let mut out = Vec::new();
    let mut last: Option<(f64, Vec<f64>)> = None;
    for k in 0..300 {
        let t = k as f64 * dt;
        let info = solver.update(t, &x).unwrap();
        if let Some((after, predicted)) = last.take() {
            let gap = x
                .iter()
                .zip(&predicted)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            out.push((info.error_before / after, gap));
        }
        last = Some((
            info.error_after.unwrap(),
            solver.predicted_next_state().to_vec(),
        ));
        let u = solver.projected_input().to_vec();
        let mut f = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| plant.f(t, x, u, &[], dx);
        for j in 0..10 {
            rk4_step(
                &mut f,
                t + j as f64 * dt / 10.0,
                dt / 10.0,
                &mut x,
                &u,
                &mut work,
            );
        }
    }
    // After the step's first 50 ms, which recovery handles.
    out.split_off(50)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn single_shooting_needs_the_prediction_of_the_input_the_plant_receives() {
    let default = closed_loop(Prediction::EULER);
    let exact = closed_loop(Prediction {
        integrator: Integrator::Rk4 { substeps: 1 },
        input: HeldInput::Updated,
    });
    let ratio = |v: &[(f64, f64)]| median(v.iter().map(|p| p.0).collect());
    let gap = |v: &[(f64, f64)]| median(v.iter().map(|p| p.1).collect());
    let (rd, re) = (ratio(&default), ratio(&exact));
    let (gd, ge) = (gap(&default), gap(&exact));
    // Measured: medians 344 and 2.27; state gaps 2.1e-6 and 1.2e-8 (what is left is the first
    // order of the updated input's prediction, u₀ + Δt·u̇₀ with the direction before the update).
    assert!(
        rd > 100.0,
        "default: ‖F‖ before / after the update before {rd}"
    );
    assert!(re < 4.0, "RK4, updated input: {re}");
    assert!(ge < 2e-2 * gd, "state gaps {gd:e} and {ge:e}");
}
