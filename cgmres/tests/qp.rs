//! The Clarabel QP of the linearised problem against converged C/GMRES: on random
//! linear-quadratic problems they are the same problem, so they must give the same numbers.
//! (The flagship's linearisation against the QP is an example test, `tests/haptic_qp.rs`.)

// Index loops read like the matrices they fill.
#![allow(clippy::needless_range_loop)]

use cgmres::qp::{solve_linearised, Discretisation, QpError};
use cgmres::{Horizon, InitSettings, Integrator, Settings, SingleShooting, Solver};
use cgmres_testkit::fixtures::Lcg;
use cgmres_testkit::lq::Lq;

fn random_lq<const X: usize, const U: usize>(rng: &mut Lcg, unstable: bool) -> Lq<X, U> {
    let mut p = Lq {
        a: [[0.0; X]; X],
        b: [[0.0; U]; X],
        q: [[0.0; X]; X],
        r: [[0.0; U]; U],
        qf: [[0.0; X]; X],
    };
    for i in 0..X {
        for j in 0..X {
            p.a[i][j] = rng.uniform(-1.0, 1.0);
        }
        // Shift the spectrum: stable (−2 on the diagonal) or unstable (+1).
        p.a[i][i] += if unstable { 1.0 } else { -2.0 };
        for j in 0..U {
            p.b[i][j] = rng.uniform(-1.0, 1.0);
        }
    }
    // Symmetric positive definite weights: M = G·Gᵀ + c·I.
    let spd = |n: usize, c: f64, rng: &mut Lcg| {
        let g: Vec<Vec<f64>> = (0..n)
            .map(|_| (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect())
            .collect();
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        (0..n).map(|k| g[i][k] * g[j][k]).sum::<f64>()
                            + if i == j { c } else { 0.0 }
                    })
                    .collect::<Vec<f64>>()
            })
            .collect::<Vec<_>>()
    };
    let (q, r, qf) = (spd(X, 0.5, rng), spd(U, 0.2, rng), spd(X, 0.5, rng));
    for i in 0..X {
        for j in 0..X {
            p.q[i][j] = q[i][j];
            p.qf[i][j] = qf[i][j];
        }
    }
    for i in 0..U {
        for j in 0..U {
            p.r[i][j] = r[i][j];
        }
    }
    p
}

fn check<const X: usize, const U: usize>(seed: u64) {
    let mut rng = Lcg(seed);
    for case in 0..3 {
        let unstable = case % 2 == 1;
        let p: Lq<X, U> = random_lq(&mut rng, unstable);
        let n = 5 + (rng.uniform(0.0, 1.0) * 45.0) as usize;
        let integrator = if case == 2 {
            Integrator::Rk4 { substeps: 2 }
        } else {
            Integrator::Euler
        };
        let horizon = Horizon::fixed(1.0);
        let x0: Vec<f64> = (0..X).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let settings = Settings {
            stages: n,
            horizon,
            integrator,
            ..Settings::default()
        };
        let mut solver = SingleShooting::new(p.clone(), settings).unwrap();
        let init = InitSettings {
            tolerance: 1e-11,
            ..InitSettings::default()
        };
        let info = solver
            .init_dense_newton(0.0, &x0, &[0.0; U], &init)
            .unwrap();
        assert!(info.converged, "{info:?}");
        // Linearise around an arbitrary nominal input: the problem is linear-quadratic, so the
        // QP is exact whatever the nominal.
        let nominal: Vec<f64> = (0..n * U).map(|_| rng.uniform(-0.5, 0.5)).collect();
        let d = Discretisation {
            horizon,
            stages: n,
            integrator,
            t0: 0.0,
        };
        let qp = solve_linearised(&p, &d, 0.0, &x0, &nominal).unwrap();
        let ours: Vec<f64> = (0..n)
            .flat_map(|i| solver.stage_input(i).unwrap().to_vec())
            .collect();
        let gap = ours
            .iter()
            .zip(&qp.u)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let size = qp.u.iter().map(|v| v * v).sum::<f64>().sqrt();
        eprintln!(
            "X={X} U={U} N={n} {integrator:?}: gap {gap:.2e}, |u| {size:.2e}, {} iterations",
            qp.iterations
        );
        assert!(
            gap <= 1e-6 * size,
            "X={X} U={U} N={n} {integrator:?} unstable={unstable}: gap {gap:e} of {size:e}"
        );
    }
}

#[test]
fn random_linear_quadratic_problems_agree_with_clarabel() {
    check::<2, 1>(1);
    check::<3, 2>(2);
    check::<5, 3>(3);
    check::<8, 2>(4);
    check::<6, 1>(5);
}

#[test]
fn an_infeasible_qp_is_an_error_value() {
    use cgmres::{Error, Inequality, Method};
    use cgmres_testkit::dual::{Auto, Model, Scalar};
    /// ẋ = u with u ≥ 1 and u ≤ −1 at once: no feasible point.
    struct Contradiction;
    impl Model for Contradiction {
        const NX: usize = 1;
        const NU: usize = 1;
        const NI: usize = 2;
        fn f<S: Scalar>(&self, _t: f64, _x: &[S], u: &[S], _w: &[f64], dx: &mut [S]) {
            dx[0] = u[0];
        }
        fn l<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64]) -> S {
            x[0] * x[0] + u[0] * u[0]
        }
        fn phi<S: Scalar>(&self, _t: f64, _x: &[S], _w: &[f64]) -> S {
            S::from(0.0)
        }
        fn z<S: Scalar>(&self, _t: f64, _x: &[S], u: &[S], _w: &[f64], z: &mut [S]) {
            z[0] = u[0];
            z[1] = u[0];
        }
        fn inequality(&self, i: usize) -> Option<Inequality> {
            Some(if i == 0 {
                Inequality::at_least(1.0, Method::Dummy { weight: 0.1 })
            } else {
                Inequality::at_most(-1.0, Method::Dummy { weight: 0.1 })
            })
        }
    }
    let d = Discretisation {
        horizon: Horizon::fixed(1.0),
        stages: 5,
        integrator: Integrator::Euler,
        t0: 0.0,
    };
    let r = solve_linearised(&Auto(Contradiction), &d, 0.0, &[0.0], &[0.0; 5]);
    assert!(matches!(r, Err(QpError::NotSolved(_))), "{r:?}");
    let r = solve_linearised(&Auto(Contradiction), &d, 0.0, &[0.0], &[0.0; 4]);
    assert!(
        matches!(
            r,
            Err(QpError::Problem(Error::Dimension {
                what: "u_nominal",
                ..
            }))
        ),
        "{r:?}"
    );
}

#[test]
fn the_dummy_input_solution_approaches_the_qp_as_the_penalty_shrinks() {
    use cgmres::{Inequality, Method};
    use cgmres_testkit::dual::{Auto, Model, Scalar};
    /// A double integrator driven hard from x0 with |u| ≤ 1, so the bound is active early on.
    struct Bounded {
        penalty: f64,
    }
    impl Model for Bounded {
        const NX: usize = 2;
        const NU: usize = 1;
        const NI: usize = 1;
        fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], dx: &mut [S]) {
            dx[0] = x[1];
            dx[1] = u[0];
        }
        fn l<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64]) -> S {
            S::from(5.0) * x[0] * x[0] + x[1] * x[1] + S::from(0.05) * u[0] * u[0]
        }
        fn phi<S: Scalar>(&self, _t: f64, x: &[S], _w: &[f64]) -> S {
            S::from(5.0) * x[0] * x[0] + x[1] * x[1]
        }
        fn z<S: Scalar>(&self, _t: f64, _x: &[S], u: &[S], _w: &[f64], z: &mut [S]) {
            z[0] = u[0];
        }
        fn inequality(&self, _i: usize) -> Option<Inequality> {
            Some(Inequality::new(
                -1.0,
                1.0,
                Method::Dummy {
                    weight: self.penalty,
                },
            ))
        }
    }
    let settings = Settings {
        stages: 30,
        horizon: Horizon::fixed(1.5),
        ..Settings::default()
    };
    let x0 = [1.0, 0.0];
    let d = Discretisation::of(&settings, 0.0);
    let qp = solve_linearised(&Auto(Bounded { penalty: 1e-2 }), &d, 0.0, &x0, &[0.0; 30]).unwrap();
    // The bound is active in the QP's solution.
    assert!(
        qp.u.iter().any(|u| (u.abs() - 1.0).abs() < 1e-6),
        "{:?}",
        qp.u
    );
    let mut gaps = Vec::new();
    let init = InitSettings {
        tolerance: 1e-10,
        max_iterations: 200,
        ..InitSettings::default()
    };
    // Follow the penalty down from the solution at 1e-2: started cold at a small penalty,
    // Newton can land on the mirror branch (u = +1 where the optimum has −1, the same s = 0).
    let mut solver = SingleShooting::new(Auto(Bounded { penalty: 1e-2 }), settings).unwrap();
    let info = solver.init_dense_newton(0.0, &x0, &[0.0], &init).unwrap();
    assert!(info.converged, "{info:?}");
    for penalty in [1e-2, 1e-3, 1e-4] {
        solver.ocp_mut().0.penalty = penalty;
        let info = solver.refine_dense_newton(0.0, &x0, &init).unwrap();
        assert!(info.converged, "penalty {penalty}: {info:?}");
        let ours: Vec<f64> = (0..30).map(|i| solver.stage_input(i).unwrap()[0]).collect();
        // The QP's bound is hard; the dummy's is exact too, but its penalty biases the optimum.
        // Re-solve the QP linearised around our own inputs, so the two share the nominal.
        let qp = solve_linearised(solver.ocp(), &d, 0.0, &x0, &ours).unwrap();
        let gap = ours
            .iter()
            .zip(&qp.u)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        gaps.push(gap);
    }
    eprintln!("max input gap to the QP for penalties 1e-2, 1e-3, 1e-4: {gaps:?}");
    assert!(gaps[0] > gaps[1] && gaps[1] > gaps[2], "gaps {gaps:?}");
    assert!(gaps[2] < 0.1 * gaps[0], "gaps {gaps:?}");
}

/// The QP with the cost-term inequalities modelled in its cost is the problem C/GMRES solves:
/// for a nonlinear problem (a pendulum-like ẋ₁ = −sin x₀ + u) with a barrier that matters (on the
/// input, pressed by the cost) and a penalty on the state, the QP linearised along the converged
/// C/GMRES solution returns that solution; with the bounds hard it does not (the barrier keeps
/// C/GMRES off the bound the hard QP sits on).
#[test]
fn the_modelled_qp_around_a_converged_solution_is_that_solution() {
    use cgmres::qp::{cross_check_with, CostInequalities};
    use cgmres::{Inequality, Method};
    use cgmres_testkit::dual::{Auto, Model, Scalar};
    struct Swing;
    impl Model for Swing {
        const NX: usize = 2;
        const NU: usize = 1;
        const NI: usize = 2;
        fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], dx: &mut [S]) {
            dx[0] = x[1];
            dx[1] = -x[0].sin() + u[0];
        }
        fn l<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64]) -> S {
            S::from(5.0) * x[0] * x[0] + x[1] * x[1] + S::from(0.05) * u[0] * u[0]
        }
        fn phi<S: Scalar>(&self, _t: f64, x: &[S], _w: &[f64]) -> S {
            S::from(5.0) * x[0] * x[0] + x[1] * x[1]
        }
        fn z<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], z: &mut [S]) {
            z[0] = u[0];
            z[1] = x[1];
        }
        fn inequality(&self, i: usize) -> Option<Inequality> {
            Some(if i == 0 {
                Inequality::new(-1.0, 1.0, Method::Barrier { weight: 1e-2 })
            } else {
                Inequality::new(-0.5, 0.5, Method::Penalty { weight: 50.0 })
            })
        }
    }
    let settings = Settings {
        stages: 30,
        horizon: Horizon::fixed(1.5),
        integrator: cgmres::Integrator::Rk4 { substeps: 1 },
        ..Settings::default()
    };
    let x0 = [1.0, 0.0];
    let mut solver = SingleShooting::new(Auto(Swing), settings).unwrap();
    let init = InitSettings {
        tolerance: 1e-13,
        max_iterations: 100,
        ..InitSettings::default()
    };
    let info = solver.init_dense_newton(0.0, &x0, &[0.0], &init).unwrap();
    assert!(info.converged, "{info:?}");
    let ours: Vec<f64> = (0..30).map(|i| solver.stage_input(i).unwrap()[0]).collect();
    let gap = |qp: &[f64]| {
        ours.iter()
            .zip(qp)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let modelled = cross_check_with(&solver, 0.0, &x0, CostInequalities::Modelled).unwrap();
    let hard = cross_check_with(&solver, 0.0, &x0, CostInequalities::Hard).unwrap();
    let (m, h) = (gap(&modelled.u), gap(&hard.u));
    eprintln!(
        "max input gap: modelled {m:.1e}, hard {h:.1e}; peak |u| {:.3}",
        ours.iter().fold(0.0f64, |a, u| a.max(u.abs()))
    );
    assert!(m < 1e-7, "modelled {m:e}");
    assert!(h > 1e-3, "the bounds do not matter here: hard {h:e}");
}
