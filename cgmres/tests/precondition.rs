//! The dummy rows' right preconditioner (`Settings::precondition_dummies`): GMRES on A·P⁻¹
//! reaches a far smaller residual in the same iterations where a dummy bound is active, and the
//! preconditioned updates converge to the solution dense Newton finds, in both solvers.

use cgmres::{Horizon, InitSettings, MultipleShooting, Ocp, Settings, SingleShooting, Solver};

/// A double integrator driven hard from (1, 0) with |a| ≤ 1, so that the bound is active over
/// the first part of the horizon.
#[derive(Ocp, Clone)]
#[ocp(states(p, v), inputs(a))]
#[ocp(
    dynamics(p = v, v = a),
    stage_cost = 5.0 * p.powi(2) + v.powi(2) + 0.05 * a.powi(2),
    terminal_cost = 5.0 * p.powi(2) + v.powi(2),
    inequality(a, lower = -1.0, upper = 1.0, dummy = 0.01),
)]
struct Bounded {}

fn settings(precondition_dummies: bool) -> Settings {
    Settings {
        stages: 30,
        kmax: 5,
        horizon: Horizon::fixed(1.5),
        precondition_dummies,
        ..Settings::default()
    }
}

fn init() -> InitSettings {
    InitSettings {
        tolerance: 1e-12,
        max_iterations: 100,
        ..InitSettings::default()
    }
}

/// GMRES' relative residual in the first update from the solution at (1, 0), measured at
/// (1.2, 0).
fn first_residual<S: Solver>(mut solver: S) -> f64 {
    let info = solver
        .init_dense_newton(0.0, &[1.0, 0.0], &[0.0], &init())
        .unwrap();
    assert!(info.converged, "{info:?}");
    let u = solver.solution();
    let layout = solver.layout();
    // The bound is active at the first stages: the dummy input is near 0.
    assert!(
        u[layout.dummy(0)][0].abs() < 0.05,
        "{:?}",
        &u[layout.stage(0)]
    );
    let info = solver.update(0.0, &[1.2, 0.0]).unwrap();
    info.gmres.relative_residual
}

#[test]
fn gmres_converges_further_on_the_preconditioned_operator() {
    let single = |on| SingleShooting::new(Bounded {}, settings(on)).unwrap();
    let multiple = |on| MultipleShooting::new(Bounded {}, settings(on)).unwrap();
    for (name, off, on) in [
        (
            "single",
            first_residual(single(false)),
            first_residual(single(true)),
        ),
        (
            "multiple",
            first_residual(multiple(false)),
            first_residual(multiple(true)),
        ),
    ] {
        eprintln!("{name}: relative GMRES residual after 5 iterations {off:.3e} -> {on:.3e}");
        assert!(on < 0.1 * off, "{name}: {off:e} -> {on:e}");
    }
}

/// Updates measured at a fixed state from the solution at another one: F decays, and U reaches
/// the dense Newton solution at the state the last update aimed at (its prediction of the next
/// state).
fn converged<S: Solver>(mut solver: S) -> (f64, f64) {
    let x = [1.0, 0.0];
    solver
        .init_dense_newton(0.0, &[0.7, 0.3], &[0.0], &init())
        .unwrap();
    let mut info = None;
    for k in 0..300 {
        info = Some(solver.update(k as f64 * 1e-3, &x).unwrap());
    }
    let error = info.unwrap().error_after.unwrap();
    let ours = solver.solution().to_vec();
    let next = solver.predicted_next_state().to_vec();
    solver
        .init_dense_newton(0.3, &next, &[0.0], &init())
        .unwrap();
    let gap = ours
        .iter()
        .zip(solver.solution())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);

    (error, gap)
}

#[test]
fn preconditioned_updates_converge_to_the_dense_newton_solution() {
    let single = converged(SingleShooting::new(Bounded {}, settings(true)).unwrap());
    let multiple = converged(MultipleShooting::new(Bounded {}, settings(true)).unwrap());
    for (name, (error, gap)) in [("single", single), ("multiple", multiple)] {
        eprintln!("{name}: ‖F‖ {error:.2e}, largest gap to dense Newton {gap:.2e}");
        assert!(error < 1e-8, "{name}: ‖F‖ = {error:e}");
        assert!(gap < 1e-7, "{name}: gap {gap:e}");
    }
}
