//! The relaxed log barrier and the soft (exterior-penalty) constraint: the residual against the
//! dual-number oracle of the same cost written into the stage cost by hand, the derive's
//! declarations against it too, and a converged LQ problem with an active soft bound against the
//! Clarabel QP with the same penalty.

use cgmres::{
    Horizon, Inequality, InitSettings, Integrator, Method, MultipleShooting, Ocp, Settings,
    SingleShooting, Solver,
};
use cgmres_testkit::dual::{Auto, Model, Scalar};
use cgmres_testkit::fixtures::Lcg;

/// ẋ₀ = x₁, ẋ₁ = −sin x₀ + u, L = ½(x·x + u²), with z = x₀ + ½u bounded to [−0.3, 0.4] by
/// `method` (or, with `inline`, the same cost term written into L).
#[derive(Clone)]
struct Pendulum {
    method: Method,
    inline: bool,
}

const LOWER: f64 = -0.3;
const UPPER: f64 = 0.4;

/// The cost term of one slack d, written independently of the library.
fn term<S: Scalar>(method: Method, d: S) -> S {
    match method {
        Method::RelaxedBarrier { weight, delta } => {
            if d.value() > delta {
                S::from(-weight) * d.ln()
            } else {
                let r = (d - S::from(2.0 * delta)) / S::from(delta);
                S::from(weight) * (S::from(0.5) * (r * r - S::from(1.0)) - S::from(delta.ln()))
            }
        }
        Method::Penalty { weight } => {
            if d.value() < 0.0 {
                S::from(0.5 * weight) * d * d
            } else {
                S::from(0.0)
            }
        }
        _ => unreachable!("only the cost-term methods"),
    }
}

impl Model for Pendulum {
    const NX: usize = 2;
    const NU: usize = 1;
    const NI: usize = 1;
    fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], dx: &mut [S]) {
        dx[0] = x[1];
        dx[1] = -x[0].sin() + u[0];
    }
    fn l<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64]) -> S {
        let base = S::from(0.5) * (x[0] * x[0] + x[1] * x[1] + u[0] * u[0]);
        if self.inline {
            let z = x[0] + S::from(0.5) * u[0];
            base + term(self.method, z - S::from(LOWER)) + term(self.method, S::from(UPPER) - z)
        } else {
            base
        }
    }
    fn phi<S: Scalar>(&self, _t: f64, x: &[S], _w: &[f64]) -> S {
        S::from(0.5) * (x[0] * x[0] + x[1] * x[1])
    }
    fn z<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], z: &mut [S]) {
        z[0] = x[0] + S::from(0.5) * u[0];
    }
    fn inequality(&self, _i: usize) -> Option<Inequality> {
        Some(Inequality::new(LOWER, UPPER, self.method))
    }
}

/// The model as the solver sees it: with the method as an inequality, or with its cost in L and
/// no inequality (NI = 0).
struct Inline(Pendulum);

impl Model for Inline {
    const NX: usize = 2;
    const NU: usize = 1;
    fn f<S: Scalar>(&self, t: f64, x: &[S], u: &[S], w: &[f64], dx: &mut [S]) {
        self.0.f(t, x, u, w, dx)
    }
    fn l<S: Scalar>(&self, t: f64, x: &[S], u: &[S], w: &[f64]) -> S {
        self.0.l(t, x, u, w)
    }
    fn phi<S: Scalar>(&self, t: f64, x: &[S], w: &[f64]) -> S {
        self.0.phi(t, x, w)
    }
}

#[derive(Ocp)]
#[ocp(states(p, v), inputs(u))]
#[ocp(
    dynamics(p = v, v = -p.sin() + u),
    stage_cost = 0.5 * (p.powi(2) + v.powi(2) + u.powi(2)),
    terminal_cost = 0.5 * (p.powi(2) + v.powi(2)),
    inequality(p + 0.5 * u, lower = -0.3, upper = 0.4, relaxed = eps, delta = delta),
)]
struct DerivedRelaxed {
    eps: f64,
    delta: f64,
}

#[derive(Ocp)]
#[ocp(states(p, v), inputs(u))]
#[ocp(
    dynamics(p = v, v = -p.sin() + u),
    stage_cost = 0.5 * (p.powi(2) + v.powi(2) + u.powi(2)),
    terminal_cost = 0.5 * (p.powi(2) + v.powi(2)),
    inequality(p + 0.5 * u, lower = -0.3, upper = 0.4, penalty = rho),
)]
struct DerivedPenalty {
    rho: f64,
}

fn settings(integrator: Integrator) -> Settings {
    Settings {
        stages: 12,
        horizon: Horizon::fixed(1.2),
        integrator,
        ..Settings::default()
    }
}

/// F of `ocp` at random inputs around the bounds (so that some stages are past them, some
/// inside the relaxation, some in the log region) from x.
fn residual<O: Ocp>(ocp: O, integrator: Integrator, u: &[f64], x: &[f64]) -> Vec<f64> {
    let mut solver = SingleShooting::new(ocp, settings(integrator)).unwrap();
    let mut f = vec![0.0; u.len()];
    solver.evaluate_residual(0.0, x, u, &mut f).unwrap();
    f
}

fn methods() -> [Method; 2] {
    [
        Method::RelaxedBarrier {
            weight: 0.05,
            delta: 0.08,
        },
        Method::Penalty { weight: 30.0 },
    ]
}

#[test]
fn cost_terms_match_the_dual_numbers_of_the_same_cost() {
    let mut rng = Lcg(7);
    for method in methods() {
        for integrator in [Integrator::Euler, Integrator::Rk4 { substeps: 2 }] {
            for _ in 0..20 {
                let u: Vec<f64> = (0..12).map(|_| rng.uniform(-1.5, 1.5)).collect();
                let x = [rng.uniform(-0.6, 0.6), rng.uniform(-1.0, 1.0)];
                let p = Pendulum {
                    method,
                    inline: false,
                };
                let ours = residual(Auto(p.clone()), integrator, &u, &x);
                let oracle = residual(
                    Auto(Inline(Pendulum { inline: true, ..p })),
                    integrator,
                    &u,
                    &x,
                );
                let derived = match method {
                    Method::RelaxedBarrier { weight, delta } => {
                        residual(DerivedRelaxed { eps: weight, delta }, integrator, &u, &x)
                    }
                    Method::Penalty { weight } => {
                        residual(DerivedPenalty { rho: weight }, integrator, &u, &x)
                    }
                    _ => unreachable!(),
                };
                let scale = oracle.iter().map(|v| v.abs()).fold(1.0, f64::max);
                for k in 0..u.len() {
                    assert!(
                        (ours[k] - oracle[k]).abs() <= 1e-10 * scale,
                        "{method:?} {integrator:?} F[{k}]: {} vs {}",
                        ours[k],
                        oracle[k]
                    );
                    assert!(
                        (derived[k] - oracle[k]).abs() <= 1e-10 * scale,
                        "derived {method:?} {integrator:?} F[{k}]: {} vs {}",
                        derived[k],
                        oracle[k]
                    );
                }
            }
        }
    }
}

#[test]
fn a_relaxed_barrier_prediction_never_leaves_its_domain() {
    // Far outside the bounds, where a log barrier's prediction has no value at all.
    let method = methods()[0];
    let p = Pendulum {
        method,
        inline: false,
    };
    let x = [3.0, 0.0];
    for integrator in [Integrator::Euler, Integrator::Rk4 { substeps: 2 }] {
        let f = residual(Auto(p.clone()), integrator, &[2.0; 12], &x);
        assert!(f.iter().all(|v| v.is_finite()));
        let mut solver = MultipleShooting::new(Auto(p.clone()), settings(integrator)).unwrap();
        solver
            .init_dense_newton(0.0, &x, &[0.0], &InitSettings::default())
            .unwrap();
        for k in 0..50 {
            solver.update(k as f64 * 1e-3, &x).unwrap();
        }
    }
}

/// ẋ = a·x + b·u with L = ½(q x² + r u²), φ = ½ q_f x², and u ≤ ū soft by the penalty ½ρ·v².
#[derive(Ocp)]
#[ocp(states(x), inputs(u))]
#[ocp(
    dynamics(x = a * x + b * u),
    stage_cost = 0.5 * (q * x.powi(2) + r * u.powi(2)),
    terminal_cost = 0.5 * qf * x.powi(2),
    inequality(u, upper = ubar, penalty = rho),
)]
struct SoftLq {
    a: f64,
    b: f64,
    q: f64,
    r: f64,
    qf: f64,
    ubar: f64,
    rho: f64,
}

/// The same discretised problem as a QP for Clarabel, the penalty through slacks σᵢ ≥ 0 with
/// uᵢ − σᵢ ≤ ū and ½ρσᵢ² in the cost: variables (x₀..x_N, u₀..u_{N−1}, σ₀..σ_{N−1}).
fn soft_lq_qp(p: &SoftLq, n: usize, dtau: f64, x0: f64) -> Vec<f64> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SupportedConeT};
    let nv = (n + 1) + 2 * n;
    let (xi, ui, si) = (|i: usize| i, |i: usize| n + 1 + i, |i: usize| 2 * n + 1 + i);
    let mut diag = vec![0.0; nv];
    for i in 0..n {
        diag[xi(i)] = dtau * p.q;
        diag[ui(i)] = dtau * p.r;
        diag[si(i)] = dtau * p.rho;
    }
    diag[xi(n)] = p.qf;
    let pm = CscMatrix::new_from_triplets(nv, nv, (0..nv).collect(), (0..nv).collect(), diag);
    let q = vec![0.0; nv];
    let (mut ai, mut aj, mut av, mut b) = (vec![], vec![], vec![], vec![]);
    let mut row = 0;
    let mut push = |r: usize, c: usize, v: f64| {
        ai.push(r);
        aj.push(c);
        av.push(v);
    };
    // x₀ = x0; x_{i+1} − (1 + Δτ a) xᵢ − Δτ b uᵢ = 0.
    push(row, xi(0), 1.0);
    b.push(x0);
    row += 1;
    for i in 0..n {
        push(row, xi(i + 1), 1.0);
        push(row, xi(i), -(1.0 + dtau * p.a));
        push(row, ui(i), -dtau * p.b);
        b.push(0.0);
        row += 1;
    }
    let n_eq = row;
    // uᵢ − σᵢ ≤ ū and −σᵢ ≤ 0.
    for i in 0..n {
        push(row, ui(i), 1.0);
        push(row, si(i), -1.0);
        b.push(p.ubar);
        row += 1;
        push(row, si(i), -1.0);
        b.push(0.0);
        row += 1;
    }
    let a = CscMatrix::new_from_triplets(row, nv, ai, aj, av);
    let cones = [
        SupportedConeT::ZeroConeT(n_eq),
        SupportedConeT::NonnegativeConeT(row - n_eq),
    ];
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&pm, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    solver.solution.x[ui(0)..ui(n)].to_vec()
}

#[test]
fn an_active_soft_bound_matches_the_qp_with_the_same_penalty() {
    let p = SoftLq {
        a: 0.5,
        b: 1.0,
        q: 2.0,
        r: 0.1,
        qf: 1.0,
        ubar: -0.5,
        rho: 4.0,
    };
    let (n, length, x0) = (20, 1.0, -1.2);
    let settings = Settings {
        stages: n,
        horizon: Horizon::fixed(length),
        ..Settings::default()
    };
    let qp = soft_lq_qp(&p, n, length / n as f64, x0);
    // The bound is active: the unconstrained optimum would push u above ū.
    assert!(
        qp.iter().filter(|&&u| u > p.ubar + 1e-3).count() >= 3,
        "{qp:?}"
    );
    let mut solver = SingleShooting::new(p, settings).unwrap();
    let init = InitSettings {
        tolerance: 1e-11,
        ..InitSettings::default()
    };
    let info = solver.init_dense_newton(0.0, &[x0], &[0.0], &init).unwrap();
    assert!(info.converged, "{info:?}");
    for (i, want) in qp.iter().enumerate() {
        let got = solver.stage_input(i).unwrap()[0];
        assert!((got - want).abs() < 1e-6, "stage {i}: {got} vs {want}");
    }
}
