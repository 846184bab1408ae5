//! The multiple-shooting update's condensed direction (U̇, and Ẋ, Λ̇ from its expansion)
//! against a dense solution of the whole continuation system in (U, X, Λ), with the dummies as
//! unknowns and in closed form.

use cgmres::{Dummies, Horizon, InitSettings, Integrator, MultipleShooting, Ocp, Settings, Solver};
use cgmres_testkit::dual::Auto;
use cgmres_testkit::fixtures::{CartPole, Lcg, Rich};
use faer::linalg::solvers::Solve;

/// The full residual R(Z) = (F_U, dx, dλ) of Z = (U, X, Λ) at (t, x0).
struct Full<'a, O: Ocp> {
    solver: &'a mut MultipleShooting<O>,
    nu: usize,
    nx: usize,
}

impl<O: Ocp> Full<'_, O> {
    fn dim(&self) -> usize {
        self.nu + 2 * self.nx
    }

    fn eval(&mut self, t: f64, x0: &[f64], z: &[f64]) -> Vec<f64> {
        let (nu, nx) = (self.nu, self.nx);
        let mut r = vec![0.0; self.dim()];
        let (ru, rest) = r.split_at_mut(nu);
        let (rx, rl) = rest.split_at_mut(nx);
        self.solver
            .evaluate_residual(t, x0, &z[..nu], &z[nu..nu + nx], &z[nu + nx..], ru, rx, rl)
            .unwrap();
        r
    }

    /// Ż of the uncondensed continuation system R_Z·Ż = −ζR − R_t − R_x0·ẋ0, with R_Z and the
    /// time derivative by central differences, solved by faer's full-pivoting LU.
    fn direction(&mut self, t: f64, x0: &[f64], z: &[f64], xdot: &[f64], zeta: f64) -> Vec<f64> {
        let n = self.dim();
        let r = self.eval(t, x0, z);
        let mut jac = faer::Mat::<f64>::zeros(n, n);
        let mut zp = z.to_vec();
        for j in 0..n {
            let d = 1e-6 * (1.0 + z[j].abs());
            zp[j] = z[j] + d;
            let a = self.eval(t, x0, &zp);
            zp[j] = z[j] - d;
            let b = self.eval(t, x0, &zp);
            zp[j] = z[j];
            for i in 0..n {
                jac[(i, j)] = (a[i] - b[i]) / (2.0 * d);
            }
        }
        let e = 1e-6;
        let shift = |s: f64| -> Vec<f64> { x0.iter().zip(xdot).map(|(x, v)| x + s * v).collect() };
        let a = self.eval(t + e, &shift(e), z);
        let b = self.eval(t - e, &shift(-e), z);
        let rhs = faer::Mat::<f64>::from_fn(n, 1, |i, _| -zeta * r[i] - (a[i] - b[i]) / (2.0 * e));
        let sol = jac.full_piv_lu().solve(&rhs);
        (0..n).map(|i| sol[(i, 0)]).collect()
    }
}

fn relative(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    d / b.iter().map(|y| y * y).sum::<f64>().sqrt()
}

/// With the dummies as unknowns and in closed form: from a random point (U, X, Λ) near the optimum (U off it by up to 0.05, X and Λ off the
/// simulated ones by up to 5e-3, so the defects are not zero), one update's U̇, Ẋ and Λ̇ with
/// full GMRES against the dense solution of the whole continuation system.
///
/// What separates them is the forward differences at h = 1e-8: measured, the gap scales
/// linearly with h from 1e-6 down to 1e-8 (truncation) and stops falling below (rounding):
/// U̇ within 1e-7–9e-7 for the cart-pole and about 1e-7 for `Rich`. Ẋ and Λ̇ are summed from
/// the responses of the Krylov vectors, each with rounding ε/h, weighted by GMRES'
/// coefficients: for the cart-pole, whose Krylov coefficients are large, Λ̇ agrees to
/// 1e-6–5e-6 (hence its 1e-5 bound); for `Rich` to 2e-7.
fn check_direction<O: Ocp + Clone>(ocp: O, integrator: Integrator, seed: u64, tol: [f64; 2]) {
    for dummies in [Dummies::Unknowns, Dummies::ClosedForm] {
        check_direction_with(ocp.clone(), dummies, integrator, seed, tol);
    }
}

fn check_direction_with<O: Ocp + Clone>(
    ocp: O,
    dummies: Dummies,
    integrator: Integrator,
    seed: u64,
    tol: [f64; 2],
) {
    let stages = 8;
    let settings = Settings {
        stages,
        horizon: Horizon::fixed(0.8),
        integrator,
        fd_step: 1e-8,
        // The plain continuation step this test checks (recovery is on by default).
        recovery: cgmres::Recovery::OFF,
        // The dense system below takes ẋ = f(t, x, u₀), Euler's prediction.
        prediction: cgmres::Prediction::EULER,
        // The operator itself, unpreconditioned (RK4 stages precondition the dummy rows by
        // default; `tests/precondition.rs` checks that).
        precondition_dummies: Some(false),
        ..Settings::default()
    };
    let dim = cgmres::SingleShooting::new(ocp.clone(), settings)
        .unwrap()
        .layout()
        .dim();
    let settings = Settings {
        kmax: dim,
        ..settings
    };
    let mut rng = Lcg(seed);
    let mut solver = MultipleShooting::new(ocp.clone(), settings).unwrap();
    solver.set_dummies(dummies);
    let t = rng.uniform(0.0, 1.0);
    let x0: Vec<f64> = (0..O::NX).map(|_| rng.uniform(-0.5, 0.5)).collect();
    let guess: Vec<f64> = (0..O::NU).map(|_| rng.uniform(-0.5, 0.5)).collect();
    solver
        .init_dense_newton(t, &x0, &guess, &InitSettings::default())
        .unwrap();
    let mut u = solver.solution().to_vec();
    let layout = solver.layout();
    for i in 0..stages {
        for k in layout.u(i) {
            u[k] += rng.uniform(-0.05, 0.05);
        }
    }
    solver.init_with_solution(t, &u).unwrap();
    solver.optimality_error(t, &x0).unwrap();
    let mut xs = solver.states().to_vec();
    let mut ls = solver.costates().to_vec();
    for v in xs.iter_mut().chain(ls.iter_mut()) {
        *v += rng.uniform(-5e-3, 5e-3);
    }
    solver.set_trajectories(&xs, &ls).unwrap();
    let z: Vec<f64> = u.iter().chain(&xs).chain(&ls).copied().collect();

    let mut xdot = vec![0.0; O::NX];
    let mut w = vec![0.0; O::NW];
    ocp.signals(t, &mut w);
    ocp.f(t, &x0, &u[..O::NU], &w, &mut xdot);
    let nx = xs.len();
    let mut dense_solver = MultipleShooting::new(ocp, settings).unwrap();
    let mut full = Full {
        solver: &mut dense_solver,
        nu: dim,
        nx,
    };
    let dense = full.direction(t, &x0, &z, &xdot, settings.zeta());

    let info = solver.update(t, &x0).unwrap();
    let unknowns = match dummies {
        Dummies::Unknowns => dim,
        Dummies::ClosedForm => dim - 2 * stages * layout.nd,
    };
    assert_eq!(info.gmres.iterations, unknowns);
    let (du, dx, dl) = (&dense[..dim], &dense[dim..dim + nx], &dense[dim + nx..]);
    let eu = relative(solver.direction(), du);
    let ex = relative(solver.state_direction(), dx);
    let el = relative(solver.costate_direction(), dl);
    eprintln!("{dummies:?} {integrator:?} seed {seed}: U̇ {eu:.1e}, Ẋ {ex:.1e}, Λ̇ {el:.1e}");
    assert!(
        eu < tol[0] && ex < tol[1] && el < tol[1],
        "U̇ {eu}, Ẋ {ex}, Λ̇ {el}"
    );
}

#[test]
fn condensed_direction_matches_the_dense_system_cartpole() {
    for seed in 1..4 {
        check_direction(CartPole::new(), Integrator::Euler, seed, [1e-6, 1e-5]);
        check_direction(
            CartPole::new(),
            Integrator::Rk4 { substeps: 2 },
            seed,
            [1e-6, 1e-5],
        );
    }
}

/// [`check_direction`] on `rich` with Euler and RK4 × 2, three random states each.
fn check_rich_directions(rich: Rich) {
    let rich = Auto(rich);
    for seed in 1..4 {
        for integrator in [Integrator::Euler, Integrator::Rk4 { substeps: 2 }] {
            check_direction(rich.clone(), integrator, seed, [1e-6; 2]);
        }
    }
}

#[test]
fn condensed_direction_matches_the_dense_system_rich() {
    check_rich_directions(Rich::default());
}

#[test]
fn condensed_direction_matches_the_dense_system_semismooth() {
    check_rich_directions(Rich {
        state_bound_semismooth: true,
        ..Rich::default()
    });
}
