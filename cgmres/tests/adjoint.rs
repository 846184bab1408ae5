//! The backward recursion's residual is the exact gradient of the discretised Lagrangian:
//! ∇_U J = Δτ·F, checked against central finite differences of J, for Euler and RK4 with
//! sub-steps, on a problem with signals, an equality, a dummy-method box and a barrier.

use cgmres::{Horizon, InitSettings, Integrator, Settings, SingleShooting, Solver};
use cgmres_testkit::dual::Auto;
use cgmres_testkit::fixtures::{Lcg, Rich};

fn check(integrator: Integrator, horizon: Horizon, t: f64, seed: u64) {
    check_problem(Rich::default(), integrator, horizon, t, seed);
}

/// F against the finite-difference gradient of the discretised Lagrangian; a semi-smooth
/// multiplier's row is no gradient, but ν + g − √(ν² + g² + ε) at the predicted state.
fn check_problem(rich: Rich, integrator: Integrator, horizon: Horizon, t: f64, seed: u64) {
    let n = 8;
    let settings = Settings {
        stages: n,
        horizon,
        integrator,
        ..Settings::default()
    };
    let eps = rich.barrier_weight;
    let mut solver = SingleShooting::new(Auto(rich), settings).unwrap();
    let x = [0.3, -0.2, 0.1];
    // Initialise at t0 = 0 so a growing horizon has a nonzero length at t.
    solver
        .init_with_solution(0.0, &vec![0.0; solver.layout().dim()])
        .unwrap();
    let layout = solver.layout();
    let mut rng = Lcg(seed);
    let mut u = vec![0.0; layout.dim()];
    for i in 0..n {
        for k in layout.u(i) {
            u[k] = rng.uniform(-1.0, 1.0);
        }
        for k in layout.dummy(i) {
            u[k] = rng.uniform(0.5, 1.0);
        }
        for k in layout.mu_c(i).chain(layout.mu_d(i)) {
            u[k] = rng.uniform(-1.0, 1.0);
        }
        for k in layout.semismooth(i) {
            u[k] = rng.uniform(0.0, 1.0);
        }
    }
    let mut f = vec![0.0; u.len()];
    solver.evaluate_residual(t, &x, &u, &mut f).unwrap();
    let dtau = solver.stage_length(t);
    assert!(dtau > 0.0);
    let h = 1e-5;
    let mut worst: f64 = 0.0;
    let scale = f.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let semismooth: Vec<usize> = (0..n).flat_map(|i| layout.semismooth(i)).collect();
    for (i, k) in (0..n).flat_map(|i| layout.semismooth(i).map(move |k| (i, k))) {
        let xi = &solver.predicted_states()[i * 3..(i + 1) * 3];
        let g = xi[0] + xi[1] + 3.0;
        let fb = u[k] + g - (u[k] * u[k] + g * g + eps).sqrt();
        assert!((f[k] - fb).abs() < 1e-14, "stage {i}: {} vs {fb}", f[k]);
    }
    for k in (0..u.len()).filter(|k| !semismooth.contains(k)) {
        let mut up = u.clone();
        up[k] += h;
        let jp = solver.evaluate_lagrangian(t, &x, &up).unwrap();
        up[k] -= 2.0 * h;
        let jm = solver.evaluate_lagrangian(t, &x, &up).unwrap();
        let fd = (jp - jm) / (2.0 * h) / dtau;
        worst = worst.max((fd - f[k]).abs() / scale);
    }
    assert!(
        worst < 1e-7,
        "{integrator:?} {horizon:?}: relative gap {worst}"
    );
}

#[test]
fn euler_residual_is_the_discrete_gradient() {
    check(Integrator::Euler, Horizon::fixed(0.8), 0.2, 1);
    check(Integrator::Euler, Horizon::growing(1.0, 2.0), 0.7, 2);
}

#[test]
fn semismooth_residual_is_the_gradient_and_the_complementarity() {
    let rich = Rich {
        state_bound_semismooth: true,
        ..Rich::default()
    };
    check_problem(
        rich.clone(),
        Integrator::Euler,
        Horizon::fixed(0.8),
        0.2,
        21,
    );
    check_problem(
        rich,
        Integrator::Rk4 { substeps: 2 },
        Horizon::fixed(0.8),
        0.2,
        22,
    );
}

#[test]
fn rk4_residual_is_the_discrete_gradient() {
    for m in [1, 2, 4] {
        check(
            Integrator::Rk4 { substeps: m },
            Horizon::fixed(0.8),
            0.2,
            3 + m as u64,
        );
        check(
            Integrator::Rk4 { substeps: m },
            Horizon::growing(1.0, 2.0),
            0.7,
            9 + m as u64,
        );
    }
}

#[test]
fn rich_problem_converges_and_tracks_with_every_feature() {
    for integrator in [Integrator::Euler, Integrator::Rk4 { substeps: 2 }] {
        let settings = Settings {
            stages: 20,
            horizon: Horizon::fixed(1.0),
            integrator,
            sampling_time: 1e-3,
            ..Settings::default()
        };
        let mut solver = SingleShooting::new(Auto(Rich::default()), settings).unwrap();
        let mut x = vec![0.3, -0.2, 0.1];
        let info = solver
            .init_dense_newton(0.0, &x, &[0.1, 0.1], &InitSettings::default())
            .unwrap();
        assert!(info.converged, "{info:?}");
        let mut worst: f64 = 0.0;
        let ocp = Auto(Rich::default());
        for k in 0..500 {
            let t = k as f64 * 1e-3;
            let info = solver.update(t, &x).unwrap();
            worst = worst.max(info.error_before);
            let mut w = [0.0; 2];
            cgmres::Ocp::signals(&ocp, t, &mut w);
            let mut dx = [0.0; 3];
            cgmres::Ocp::f(&ocp, t, &x, solver.input(), &w, &mut dx);
            for i in 0..3 {
                x[i] += 1e-3 * dx[i];
            }
            // The box |u1| ≤ 2 holds along the horizon.
            for i in 0..20 {
                assert!(solver.stage_input(i).unwrap()[1].abs() <= 2.0);
            }
        }
        assert!(worst < 1e-3, "{integrator:?}: ‖F‖ reached {worst}");
    }
}
