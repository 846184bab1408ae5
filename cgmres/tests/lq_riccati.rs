//! Linear-quadratic problems: the converged C/GMRES solution equals the discrete-time Riccati
//! solution of the same Euler- or RK4-discretised problem, and continuation tracks it in closed loop.

use cgmres::{Horizon, InitSettings, Integrator, Settings, SingleShooting, Solver};
use cgmres_testkit::lq::Lq;
use nalgebra::{DMatrix, DVector};

fn dm<const R: usize, const C: usize>(m: &[[f64; C]; R]) -> DMatrix<f64> {
    DMatrix::from_fn(R, C, |i, j| m[i][j])
}

/// The stage map x⁺ = A_d·x + B_d·u of the integrator, in closed form for a linear ODE.
fn discretise(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    dtau: f64,
    integ: Integrator,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let id = DMatrix::<f64>::identity(n, n);
    match integ {
        Integrator::Euler => (&id + a * dtau, b * dtau),
        Integrator::Auto => unreachable!("the tests name Euler or RK4"),
        Integrator::Rk4 { substeps } => {
            let h = dtau / substeps as f64;
            let ha = a * h;
            let ha2 = &ha * &ha;
            let ha3 = &ha2 * &ha;
            let ha4 = &ha3 * &ha;
            let m = &id + &ha + &ha2 / 2.0 + &ha3 / 6.0 + &ha4 / 24.0;
            let nb = (&id + &ha / 2.0 + &ha2 / 6.0 + &ha3 / 24.0) * b * h;
            let mut ad = id.clone();
            let mut bd = DMatrix::<f64>::zeros(n, b.ncols());
            for _ in 0..substeps {
                bd = &m * bd + &nb;
                ad = &m * ad;
            }
            (ad, bd)
        }
    }
}

/// The optimal inputs of `Σ Δτ(½xᵀQx + ½uᵀRu) + ½x_Nᵀ Q_f x_N` from x0, by the Riccati recursion.
fn riccati<const X: usize, const U: usize>(
    p: &Lq<X, U>,
    x0: &[f64],
    t_len: f64,
    n: usize,
    integ: Integrator,
) -> Vec<f64> {
    let dtau = t_len / n as f64;
    let (ad, bd) = discretise(&dm(&p.a), &dm(&p.b), dtau, integ);
    let (q, r) = (dm(&p.q) * dtau, dm(&p.r) * dtau);
    let mut pk = dm(&p.qf);
    let mut gains = Vec::new();
    for _ in 0..n {
        let s = &r + bd.transpose() * &pk * &bd;
        let k = s.lu().solve(&(bd.transpose() * &pk * &ad)).unwrap();
        pk = &q + ad.transpose() * &pk * (&ad - &bd * &k);
        pk = (&pk + pk.transpose()) / 2.0;
        gains.push(k);
    }
    gains.reverse();
    let mut x = DVector::from_column_slice(x0);
    let mut us = Vec::new();
    for k in &gains {
        let u = -(k * &x);
        us.extend(u.iter());
        x = &ad * &x + &bd * &u;
    }
    us
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let n: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    d / n
}

fn double_integrator() -> Lq<2, 1> {
    Lq {
        a: [[0.0, 1.0], [0.0, 0.0]],
        b: [[0.0], [1.0]],
        q: [[1.0, 0.0], [0.0, 0.5]],
        r: [[0.1]],
        qf: [[2.0, 0.0], [0.0, 1.0]],
    }
}

fn unstable() -> Lq<2, 1> {
    // eigenvalues 1 and −2
    Lq {
        a: [[0.0, 1.0], [2.0, -1.0]],
        b: [[0.0], [1.0]],
        q: [[1.0, 0.2], [0.2, 1.0]],
        r: [[0.5]],
        qf: [[1.0, 0.0], [0.0, 1.0]],
    }
}

fn three_by_two() -> Lq<3, 2> {
    Lq {
        a: [[0.1, 1.0, 0.0], [-0.5, 0.2, 1.0], [0.3, 0.0, -0.4]],
        b: [[0.0, 1.0], [1.0, 0.0], [0.5, 0.5]],
        q: [[2.0, 0.1, 0.0], [0.1, 1.0, 0.0], [0.0, 0.0, 0.5]],
        r: [[0.2, 0.05], [0.05, 0.3]],
        qf: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    }
}

fn converged<const X: usize, const U: usize>(
    p: Lq<X, U>,
    x0: &[f64],
    integ: Integrator,
    n: usize,
) -> (Vec<f64>, Vec<f64>) {
    let t_len = 1.5;
    let reference = riccati(&p, x0, t_len, n, integ);
    let settings = Settings {
        stages: n,
        horizon: Horizon::fixed(t_len),
        integrator: integ,
        ..Settings::default()
    };
    let mut solver = SingleShooting::new(p, settings).unwrap();
    let init = InitSettings {
        tolerance: 1e-11,
        ..InitSettings::default()
    };
    let info = solver.init_dense_newton(0.0, x0, &[0.0; U], &init).unwrap();
    assert!(info.converged, "{info:?}");
    (solver.solution().to_vec(), reference)
}

#[test]
fn converged_solution_equals_riccati() {
    let integrators = [
        Integrator::Euler,
        Integrator::Rk4 { substeps: 1 },
        Integrator::Rk4 { substeps: 3 },
    ];
    for integ in integrators {
        for n in [5, 20, 40] {
            let (u, r) = converged(double_integrator(), &[1.0, -0.5], integ, n);
            assert!(
                rel(&u, &r) < 1e-6,
                "double integrator {integ:?} N={n}: {}",
                rel(&u, &r)
            );
            let (u, r) = converged(unstable(), &[0.3, 0.2], integ, n);
            assert!(
                rel(&u, &r) < 1e-6,
                "unstable {integ:?} N={n}: {}",
                rel(&u, &r)
            );
            let (u, r) = converged(three_by_two(), &[0.5, -1.0, 0.25], integ, n);
            assert!(rel(&u, &r) < 1e-6, "3x2 {integ:?} N={n}: {}", rel(&u, &r));
        }
    }
}

#[test]
fn newton_gmres_and_dense_newton_agree_with_riccati() {
    let p = three_by_two();
    let x0 = [0.5, -1.0, 0.25];
    let integ = Integrator::Rk4 { substeps: 2 };
    let reference = riccati(&p, &x0, 1.5, 30, integ);
    let settings = Settings {
        stages: 30,
        horizon: Horizon::fixed(1.5),
        integrator: integ,
        ..Settings::default()
    };
    let mut solver = SingleShooting::new(p, settings).unwrap();
    let init = InitSettings {
        tolerance: 1e-10,
        kmax: 60,
        ..InitSettings::default()
    };
    let info = solver
        .init_newton_gmres(0.0, &x0, &[0.0, 0.0], &init)
        .unwrap();
    assert!(info.converged, "{info:?}");
    assert!(rel(solver.solution(), &reference) < 1e-6);
}

#[test]
fn continuation_tracks_riccati_in_closed_loop() {
    for (integ, p) in [
        (Integrator::Euler, unstable()),
        (Integrator::Rk4 { substeps: 2 }, unstable()),
    ] {
        let (t_len, n, dt) = (1.0, 20, 1e-3);
        let settings = Settings {
            stages: n,
            horizon: Horizon::fixed(t_len),
            integrator: integ,
            sampling_time: dt,
            zeta: Some(1000.0),
            kmax: 10,
            ..Settings::default()
        };
        let mut solver = SingleShooting::new(p.clone(), settings).unwrap();
        let mut x = vec![0.8, -0.3];
        solver
            .init_dense_newton(0.0, &x, &[0.0], &InitSettings::default())
            .unwrap();
        let mut worst_error: f64 = 0.0;
        let mut worst_gap: f64 = 0.0;
        for k in 0..2000 {
            let t = k as f64 * dt;
            let info = solver.update(t, &x).unwrap();
            worst_error = worst_error.max(info.error_before);
            // The updated solution is meant for the next sample; compare at the current state's
            // successor under the same input.
            let u = solver.input()[0];
            let mut dx = [0.0; 2];
            cgmres::Ocp::f(&p, t, &x, &[u], &[], &mut dx);
            x = vec![x[0] + dt * dx[0], x[1] + dt * dx[1]];
            let r = riccati(&p, &x, t_len, n, integ);
            worst_gap = worst_gap.max((u - r[0]).abs() / r[0].abs().max(1e-2));
        }
        assert!(worst_error < 1e-3, "{integ:?}: ‖F‖ reached {worst_error}");
        assert!(
            worst_gap < 1e-2,
            "{integ:?}: input off Riccati by {worst_gap}"
        );
        // The unstable plant is being stabilised: the state has more than halved in 2 s.
        assert!(x[0].hypot(x[1]) < 0.5 * 0.8f64.hypot(0.3), "{x:?}");
    }
}

#[test]
fn closed_loop_applies_the_input_the_prediction_assumes() {
    use cgmres::sim::{simulate, ClosedLoop};
    use cgmres::{HeldInput, Prediction};
    let p = unstable();
    let run = |input: HeldInput| {
        let settings = Settings {
            stages: 20,
            horizon: Horizon::fixed(1.0),
            prediction: Prediction {
                input,
                ..Prediction::default()
            },
            ..Settings::default()
        };
        let mut solver = SingleShooting::new(p.clone(), settings).unwrap();
        let x0 = [0.8, -0.3];
        solver
            .init_dense_newton(0.0, &x0, &[0.0], &InitSettings::default())
            .unwrap();
        let initial = solver.input()[0];
        let mut manual = solver.clone();
        let plant =
            |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| cgmres::Ocp::f(&p, t, x, u, &[], dx);
        let config = ClosedLoop {
            duration: 1e-3,
            plant_substeps: 1,
            ..ClosedLoop::default()
        };
        let log = simulate(&mut solver, plant, 0.0, &x0, &config, |_, _, _| {});
        manual.update(0.0, &x0).unwrap();
        (log.u[0], initial, manual.input()[0], log.solution_u[0])
    };
    // The current input (the default): the solution the update stepped from.
    let (applied, before, after, solution) = run(HeldInput::Current);
    assert_eq!(applied, before);
    assert_eq!(solution, after);
    // The updated one (no box here, so projected is the same).
    let (applied, before, after, _) = run(HeldInput::Updated);
    assert_eq!(applied, after);
    assert_ne!(after, before);
}
