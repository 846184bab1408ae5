//! The fraction-to-the-boundary rule: an update whose full step would carry the prediction out
//! of a barrier's domain is shortened, and the solution stays strictly inside.

use cgmres::{Horizon, Inequality, Method, MultipleShooting, Settings, SingleShooting, Solver};
use cgmres_testkit::dual::{Auto, Model, Scalar};

/// ẋ = u, L = ½u² + a·x (pushes x down), x ≥ 0 by a barrier: the optimum sits near x = ε/a.
struct Push {
    a: f64,
    eps: f64,
}

impl Model for Push {
    const NX: usize = 1;
    const NU: usize = 1;
    const NI: usize = 1;
    fn f<S: Scalar>(&self, _t: f64, _x: &[S], u: &[S], _w: &[f64], dx: &mut [S]) {
        dx[0] = u[0];
    }
    fn l<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64]) -> S {
        S::from(0.5) * u[0] * u[0] + S::from(self.a) * x[0]
    }
    fn phi<S: Scalar>(&self, _t: f64, _x: &[S], _w: &[f64]) -> S {
        S::from(0.0)
    }
    fn z<S: Scalar>(&self, _t: f64, x: &[S], _u: &[S], _w: &[f64], z: &mut [S]) {
        z[0] = x[0];
    }
    fn inequality(&self, _i: usize) -> Option<Inequality> {
        Some(Inequality::at_least(
            0.0,
            Method::Barrier { weight: self.eps },
        ))
    }
}

/// 100 updates of `solver` (built with ζ·Δt large enough that each continuation step
/// overshoots its target) after the pull towards the boundary triples, the plant ẋ = u with the
/// input the update's prediction assumed; `inside` checks the solver's trajectory after each.
/// Returns how many updates shortened their step. Each update's kept direction is the rate U
/// moved at, (U_new − U)/Δt, shortened steps included.
fn pushed<S: Solver<Problem = Auto<Push>>>(
    mut solver: S,
    inside: impl Fn(&mut S, f64, &[f64]) -> bool,
) -> usize {
    let mut x = [0.05];
    let init = solver
        .init_dense_newton(0.0, &x, &[0.0], &cgmres::InitSettings::default())
        .unwrap();
    assert!(init.converged);
    // The pull towards the boundary triples: the solution must move towards it quickly.
    solver.ocp_mut().0.a = 1.0;
    let mut shortened = 0;
    for k in 0..100 {
        let u_now = solver.input()[0];
        let u_before = solver.solution().to_vec();
        let info = solver
            .update(k as f64 * 1e-2, &x)
            .unwrap_or_else(|e| panic!("k = {k}, x = {x:?}: {e}"));
        assert!(info.step > 0.0 && info.step <= 1.0);
        for ((new, old), d) in solver
            .solution()
            .iter()
            .zip(&u_before)
            .zip(solver.direction())
        {
            let moved = (new - old) / 1e-2;
            assert!(
                (moved - d).abs() <= 1e-9 * (1.0 + d.abs()),
                "k = {k}, step {}: moved at {moved}, direction {d}",
                info.step
            );
        }
        if info.step < 1.0 {
            shortened += 1;
        }
        x[0] += 1e-2 * u_now;
        assert!(inside(&mut solver, (k + 1) as f64 * 1e-2, &x), "k = {k}");
    }
    shortened
}

fn settings(zeta: f64) -> Settings {
    Settings {
        stages: 10,
        horizon: Horizon::fixed(1.0),
        sampling_time: 1e-2,
        zeta: Some(zeta),
        // The plain continuation step this test checks (recovery is on by default).
        recovery: cgmres::Recovery::OFF,
        ..Settings::default()
    }
}

#[test]
fn a_step_that_would_leave_the_domain_is_shortened() {
    // ζ·Δt = 3: each continuation step overshoots its target threefold, which near the
    // boundary would carry the prediction below x = 0. The new solution's prediction from the
    // next state stays inside the domain.
    let solver = SingleShooting::new(Auto(Push { a: 0.3, eps: 1e-2 }), settings(300.0)).unwrap();
    let shortened = pushed(solver, |s, t, x| {
        s.rollout(t, x).is_ok_and(|xs| xs.iter().all(|v| *v > 0.0))
    });
    assert!(
        shortened > 0,
        "no full step left the domain: the test does not test the rule"
    );
}

/// The same rule under multiple shooting, on its stored trajectory: at ζ·Δt = 1.5 the full step
/// would carry it below x = 0 (without the rule the very first update fails); shortened,
/// every update succeeds and the stored states stay inside. (At ζ·Δt ≥ 2.5 the Krylov probes
/// along the offset recursions leave the domain even from a stored trajectory inside it: there
/// the relaxed barrier is the method to use.)
#[test]
fn a_multiple_shooting_step_that_would_leave_the_domain_is_shortened() {
    let solver = MultipleShooting::new(Auto(Push { a: 0.3, eps: 1e-2 }), settings(150.0)).unwrap();
    let shortened = pushed(solver, |s, _, _| s.states().iter().all(|v| *v > 0.0));
    assert!(
        shortened > 0,
        "no full step left the domain: the test does not test the rule"
    );
}

/// A disturbance carries the measured state out of the barrier's domain (x = −0.02 < 0): the
/// update does not fail but runs with the barrier relaxed (and says so); the relaxed barrier's
/// pull brings the plant back inside, after which the updates use the exact barrier again. Every
/// update succeeds, in both solvers.
fn disturbed_out_of_the_domain<S: Solver<Problem = Auto<Push>>>(mut solver: S) {
    let mut x = [0.05];
    solver
        .init_dense_newton(0.0, &x, &[0.0], &cgmres::InitSettings::default())
        .unwrap();
    let (mut relaxed, mut exact_after) = (0, 0);
    for k in 0..200 {
        if k == 20 {
            x[0] = -0.02;
        }
        let info = solver
            .update(k as f64 * 1e-2, &x)
            .unwrap_or_else(|e| panic!("k = {k}, x = {x:?}: {e}"));
        if info.relaxed {
            relaxed += 1;
            assert!(x[0] <= 0.0 || k > 20, "relaxed while inside at k = {k}");
        } else if relaxed > 0 {
            exact_after += 1;
        }
        assert!(solver.input()[0].is_finite());
        x[0] += 1e-2 * solver.input()[0];
    }
    assert!(relaxed > 0, "the disturbance did not leave the domain");
    assert!(
        exact_after > 100,
        "the exact barrier did not return: {exact_after}"
    );
    assert!(
        x[0] > 0.0 && x[0] < 0.1,
        "back inside, near its optimum: {}",
        x[0]
    );
}

#[test]
fn a_state_outside_the_domain_relaxes_the_barrier_for_that_update() {
    let model = || Auto(Push { a: 0.3, eps: 1e-2 });
    disturbed_out_of_the_domain(SingleShooting::new(model(), settings(100.0)).unwrap());
    disturbed_out_of_the_domain(MultipleShooting::new(model(), settings(100.0)).unwrap());
}

/// ẍ = u, L = ½(x² + v² + u²), x ≤ 1 by a barrier: a double integrator held at the origin.
struct Wall {
    eps: f64,
}

impl Model for Wall {
    const NX: usize = 2;
    const NU: usize = 1;
    const NI: usize = 1;
    fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], dx: &mut [S]) {
        dx[0] = x[1];
        dx[1] = u[0];
    }
    fn l<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64]) -> S {
        S::from(0.5) * (x[0] * x[0] + x[1] * x[1] + u[0] * u[0])
    }
    fn phi<S: Scalar>(&self, _t: f64, _x: &[S], _w: &[f64]) -> S {
        S::from(0.0)
    }
    fn z<S: Scalar>(&self, _t: f64, x: &[S], _u: &[S], _w: &[f64], z: &mut [S]) {
        z[0] = x[0];
    }
    fn inequality(&self, _i: usize) -> Option<Inequality> {
        Some(Inequality::at_most(
            1.0,
            Method::Barrier { weight: self.eps },
        ))
    }
}

/// A kick towards the wall (v += 3 m/s at 0.1 s) under multiple shooting: its stored trajectory
/// soon sits where no fraction of the step stays inside the barrier's domain. Keeping the
/// solution there kept it at every later update from the same trajectory: 111 of the first 300
/// updates took no step, and the plant reached x = 1.36. Those updates run relaxed instead:
/// none takes no step, the plant's overshoot stays below 0.1 (x = 1.075), and it is back at
/// rest within 8 s.
#[test]
fn a_multiple_shooting_update_that_no_fraction_keeps_inside_runs_relaxed() {
    let settings = Settings {
        stages: 20,
        horizon: Horizon::fixed(1.0),
        sampling_time: 1e-2,
        zeta: Some(100.0),
        ..Settings::default()
    };
    let mut solver = MultipleShooting::new(Auto(Wall { eps: 1e-2 }), settings).unwrap();
    let mut x = [0.0, 0.0];
    solver
        .init_dense_newton(0.0, &x, &[0.0], &cgmres::InitSettings::default())
        .unwrap();
    let (mut top, mut relaxed) = (0.0f64, 0);
    for k in 0..800 {
        if k == 10 {
            x[1] += 3.0;
        }
        let info = solver
            .update(k as f64 * 1e-2, &x)
            .unwrap_or_else(|e| panic!("k = {k}, x = {x:?}: {e}"));
        assert!(info.step > 0.0, "k = {k}: no step taken, x = {x:?}");
        relaxed += usize::from(info.relaxed);
        // The exact plant for the input held over the sample.
        let u = solver.input()[0];
        x[0] += 1e-2 * x[1] + 0.5e-4 * u;
        x[1] += 1e-2 * u;
        top = top.max(x[0]);
    }
    assert!(
        relaxed > 0,
        "no update ran relaxed: the test does not test it"
    );
    assert!(top < 1.1, "the plant reached x = {top}");
    assert!(
        x[0].abs() < 0.05 && x[1].abs() < 0.05,
        "back at rest: {x:?}"
    );
}
