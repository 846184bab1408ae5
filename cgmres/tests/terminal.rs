//! Terminal constraints on x(t + T): equalities Ψ(x_N) = 0 with multipliers at the end of U, and
//! cost-term inequalities. An LQ problem with a terminal equality against the Clarabel QP of the
//! same problem, under both solvers; the residual against finite differences of the discretised
//! Lagrangian with every terminal term; and the checks of a terminal inequality's method.

use cgmres::qp::{solve_linearised, Discretisation};
use cgmres::{
    Error, Horizon, Inequality, InitSettings, Method, MultipleShooting, Ocp, QuadraticModel,
    Settings, SingleShooting, Solver,
};

/// ẋ₀ = x₁, ẋ₁ = u, L = ½(q·|x|² + r·u²), φ = ½·w_f·x₁², driven to Ψ = (x₀ − 1, x₁) = 0, with
/// x₀ + x₁ ≤ `cap` at the end by `method`, if any.
#[derive(Clone)]
struct Park {
    q: f64,
    r: f64,
    wf: f64,
    cap: Option<(f64, Method)>,
}

impl Ocp for Park {
    const NX: usize = 2;
    const NU: usize = 1;
    const NTC: usize = 2;
    const NTI: usize = 1;
    fn f(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64], xdot: &mut [f64]) {
        xdot[0] = x[1];
        xdot[1] = u[0];
    }
    fn l_grad(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64], lx: &mut [f64], lu: &mut [f64]) {
        lx[0] += self.q * x[0];
        lx[1] += self.q * x[1];
        lu[0] += self.r * u[0];
    }
    fn phi_x(&self, _t: f64, x: &[f64], _w: &[f64], out: &mut [f64]) {
        out[1] += self.wf * x[1];
    }
    fn f_vjp(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _w: &[f64],
        v: &[f64],
        ox: &mut [f64],
        ou: &mut [f64],
    ) {
        ox[1] += v[0];
        ou[0] += v[1];
    }
    fn terminal_constraints(&self, _t: f64, x: &[f64], _w: &[f64], psi: &mut [f64]) {
        psi[0] = x[0] - 1.0;
        psi[1] = x[1];
    }
    fn terminal_constraints_vjp(
        &self,
        _t: f64,
        _x: &[f64],
        _w: &[f64],
        v: &[f64],
        out: &mut [f64],
    ) {
        out[0] += v[0];
        out[1] += v[1];
    }
    fn terminal_inequality(&self, _i: usize) -> Option<Inequality> {
        // Without a cap, a bound far away (its penalty is zero).
        let (cap, method) = self.cap.unwrap_or((1e6, Method::Penalty { weight: 1.0 }));
        Some(Inequality::at_most(cap, method))
    }
    fn terminal_inequalities(&self, _t: f64, x: &[f64], _w: &[f64], z: &mut [f64]) {
        z[0] = x[0] + x[1];
    }
    fn terminal_inequalities_vjp(
        &self,
        _t: f64,
        _x: &[f64],
        _w: &[f64],
        v: &[f64],
        out: &mut [f64],
    ) {
        out[0] += v[0];
        out[1] += v[0];
    }
}

impl QuadraticModel for Park {
    fn stage_cost(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64]) -> f64 {
        0.5 * (self.q * (x[0] * x[0] + x[1] * x[1]) + self.r * u[0] * u[0])
    }
    fn terminal_cost(&self, _t: f64, x: &[f64], _w: &[f64]) -> f64 {
        0.5 * self.wf * x[1] * x[1]
    }
    fn f_x(&self, _t: f64, _x: &[f64], _u: &[f64], _w: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&[0.0, 1.0, 0.0, 0.0]);
    }
    fn f_u(&self, _t: f64, _x: &[f64], _u: &[f64], _w: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&[0.0, 1.0]);
    }
    fn phi_xx(&self, _t: f64, _x: &[f64], _w: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&[0.0, 0.0, 0.0, self.wf]);
    }
    fn l_hessians(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _w: &[f64],
        lxx: &mut [f64],
        lxu: &mut [f64],
        luu: &mut [f64],
    ) {
        lxx.copy_from_slice(&[self.q, 0.0, 0.0, self.q]);
        lxu.fill(0.0);
        luu[0] = self.r;
    }
}

fn park() -> Park {
    Park {
        q: 0.5,
        r: 0.2,
        wf: 1.0,
        cap: None,
    }
}

fn settings() -> Settings {
    Settings {
        stages: 25,
        horizon: Horizon::fixed(2.0),
        ..Settings::default()
    }
}

#[test]
fn a_terminal_equality_matches_the_qp_of_the_same_problem() {
    let x0 = [0.0, 0.0];
    let d = Discretisation::of(&settings(), 0.0);
    let qp = solve_linearised(&park(), &d, 0.0, &x0, &[0.0; 25]).unwrap();
    // The QP meets the terminal constraint.
    let xn = &qp.x[25 * 2..];
    assert!((xn[0] - 1.0).abs() < 1e-9 && xn[1].abs() < 1e-9, "{xn:?}");
    let init = InitSettings {
        tolerance: 1e-12,
        ..InitSettings::default()
    };
    let mut single = SingleShooting::new(park(), settings()).unwrap();
    assert_eq!(single.layout().terminal().len(), 2);
    assert!(
        single
            .init_dense_newton(0.0, &x0, &[0.0], &init)
            .unwrap()
            .converged
    );
    let states = single.rollout(0.0, &x0).unwrap().to_vec();
    for (i, want) in qp.u.iter().enumerate() {
        let got = single.stage_input(i).unwrap()[0];
        assert!((got - want).abs() < 1e-6, "stage {i}: {got} vs {want}");
    }
    for (k, (a, b)) in states.iter().zip(&qp.x).enumerate() {
        assert!((a - b).abs() < 1e-6, "state {k}: {a} vs {b}");
    }
    // Multiple shooting from the same start keeps it: every update Ok, the terminal state held.
    let mut multiple = MultipleShooting::new(park(), settings()).unwrap();
    multiple.init_dense_newton(0.0, &x0, &[0.0], &init).unwrap();
    let mut x = x0;
    for k in 0..300 {
        let info = multiple.update(k as f64 * 1e-3, &x).unwrap();
        assert!(info.error_before < 1e-3, "{k}: {info:?}");
        let u = multiple.input()[0];
        x = [x[0] + 1e-3 * x[1], x[1] + 1e-3 * u];
    }
    let end = &multiple.states()[(25 - 1) * 2..];
    assert!(
        (end[0] - 1.0).abs() < 1e-3 && end[1].abs() < 1e-3,
        "{end:?}"
    );
}

#[test]
fn the_residual_is_the_gradient_with_every_terminal_term() {
    for method in [
        Method::Penalty { weight: 5.0 },
        Method::RelaxedBarrier {
            weight: 0.1,
            delta: 0.3,
        },
        Method::Barrier { weight: 0.1 },
    ] {
        let p = Park {
            cap: Some((1.2, method)),
            ..park()
        };
        let mut solver = SingleShooting::new(p, settings()).unwrap();
        solver.init_with_solution(0.0, &vec![0.0; 27]).unwrap();
        let x = [0.2, -0.1];
        let u: Vec<f64> = (0..27).map(|k| 0.3 * ((k as f64) * 0.7).sin()).collect();
        let mut f = vec![0.0; 27];
        solver.evaluate_residual(0.0, &x, &u, &mut f).unwrap();
        let dtau = solver.stage_length(0.0);
        let h = 1e-6;
        for k in 0..27 {
            let mut up = u.clone();
            up[k] += h;
            let jp = solver.evaluate_lagrangian(0.0, &x, &up).unwrap();
            up[k] -= 2.0 * h;
            let jm = solver.evaluate_lagrangian(0.0, &x, &up).unwrap();
            // Stage rows are ∇J/Δτ, the terminal multipliers' rows ∇J = Ψ(x_N).
            let scale = if k < 25 { dtau } else { 1.0 };
            let fd = (jp - jm) / (2.0 * h) / scale;
            assert!(
                (fd - f[k]).abs() < 1e-6,
                "{method:?} F[{k}]: {} vs {fd}",
                f[k]
            );
        }
    }
}

#[test]
fn a_terminal_inequality_takes_a_cost_term_method() {
    let p = Park {
        cap: Some((1.2, Method::Dummy { weight: 0.1 })),
        ..park()
    };
    assert!(matches!(
        SingleShooting::new(p, settings()),
        Err(Error::InvalidInequality { index: 0, .. })
    ));
}

/// [`Park`] with its penalty cap, written as math.
#[derive(Ocp, Clone)]
#[ocp(states(p, v), inputs(u))]
#[ocp(
    dynamics(p = v, v = u),
    stage_cost = 0.5 * (q * (p.powi(2) + v.powi(2)) + r * u.powi(2)),
    terminal_cost = 0.5 * wf * v.powi(2),
    terminal_equality(p - 1.0),
    terminal_equality(v),
    terminal_inequality(p + v, upper = cap, penalty = rho),
)]
struct DerivedPark {
    q: f64,
    r: f64,
    wf: f64,
    cap: f64,
    rho: f64,
}

#[test]
fn derived_terminal_constraints_match_the_hand_written_ones() {
    assert_eq!((DerivedPark::NTC, DerivedPark::NTI), (2, 1));
    let hand = Park {
        cap: Some((1.2, Method::Penalty { weight: 5.0 })),
        ..park()
    };
    let derived = DerivedPark {
        q: 0.5,
        r: 0.2,
        wf: 1.0,
        cap: 1.2,
        rho: 5.0,
    };
    assert_eq!(derived.terminal_inequality(0), hand.terminal_inequality(0));
    let mut a = SingleShooting::new(hand, settings()).unwrap();
    let mut b = SingleShooting::new(derived, settings()).unwrap();
    for seed in 0..5 {
        let u: Vec<f64> = (0..27)
            .map(|k| 0.8 * ((k * 7 + seed * 3) as f64 * 0.37).sin())
            .collect();
        let x = [0.1 * seed as f64, -0.2];
        let (mut fa, mut fb) = (vec![0.0; 27], vec![0.0; 27]);
        a.evaluate_residual(0.0, &x, &u, &mut fa).unwrap();
        b.evaluate_residual(0.0, &x, &u, &mut fb).unwrap();
        for k in 0..27 {
            assert!(
                (fa[k] - fb[k]).abs() < 1e-12,
                "F[{k}]: {} vs {}",
                fa[k],
                fb[k]
            );
        }
        let (ja, jb) = (
            a.evaluate_lagrangian(0.0, &x, &u).unwrap(),
            b.evaluate_lagrangian(0.0, &x, &u).unwrap(),
        );
        assert!((ja - jb).abs() < 1e-12, "{ja} vs {jb}");
    }
}

#[test]
fn a_terminal_equality_over_a_zero_horizon_is_refused_with_what_to_do() {
    let init = InitSettings::default();
    let x0 = [0.0, 0.0];
    // The zero-horizon initialiser.
    let mut single = SingleShooting::new(park(), settings()).unwrap();
    let e = single
        .init_zero_horizon(0.0, &x0, &[0.0], &init)
        .unwrap_err();
    assert_eq!(
        e,
        Error::TerminalEqualityWithoutHorizon("the zero-horizon initialiser")
    );
    assert!(e.to_string().contains("init_newton_gmres"), "{e}");
    // A growing horizon, at the time it starts from, with either Newton initialiser.
    let growing = Settings {
        horizon: Horizon::growing(2.0, 1.0),
        ..settings()
    };
    let mut single = SingleShooting::new(park(), growing).unwrap();
    let why = Error::TerminalEqualityWithoutHorizon("a growing horizon at the initial time");
    assert_eq!(
        single.init_dense_newton(0.0, &x0, &[0.0], &init),
        Err(why.clone())
    );
    assert_eq!(single.init_newton_gmres(0.0, &x0, &[0.0], &init), Err(why));
    // Over the fixed horizon it initialises.
    let mut single = SingleShooting::new(park(), settings()).unwrap();
    assert!(single.init_dense_newton(0.0, &x0, &[0.0], &init).is_ok());
}
