//! The dummy rows' right preconditioner (`Settings::precondition_dummies`): GMRES on A·P⁻¹
//! reaches a far smaller residual in the same iterations where a dummy bound is active, and the
//! preconditioned updates converge to the solution dense Newton finds, in both solvers; without
//! dummy unknowns the setting changes nothing.

use cgmres::{Horizon, InitSettings, MultipleShooting, Ocp, Settings, SingleShooting, Solver};

/// A double integrator driven hard from (1, 0), its input bounded as given.
macro_rules! double_integrator {
    ($(#[$doc:meta])* $name:ident, $($bound:tt)*) => {
        $(#[$doc])*
        #[derive(Ocp, Clone)]
        #[ocp(states(p, v), inputs(a))]
        #[ocp(
            dynamics(p = v, v = a),
            stage_cost = 5.0 * p.powi(2) + v.powi(2) + 0.05 * a.powi(2),
            terminal_cost = 5.0 * p.powi(2) + v.powi(2),
            $($bound)*
        )]
        struct $name {}
    };
}

double_integrator!(
    /// |a| ≤ 1 by a dummy input: the bound is active over the first part of the horizon.
    Bounded,
    inequality(a, lower = -1.0, upper = 1.0, dummy = 0.01),
);
double_integrator!(
    /// A barrier instead: no dummy rows.
    Barrier,
    inequality(a, lower = -1.5, upper = 1.5, barrier = 0.01),
);

fn settings(precondition_dummies: bool) -> Settings {
    Settings {
        stages: 30,
        kmax: 5,
        horizon: Horizon::fixed(1.5),
        precondition_dummies: Some(precondition_dummies),
        // The plain continuation step this test checks (recovery is on by default).
        recovery: cgmres::Recovery::OFF,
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

/// The solutions after 50 updates from (1, 0) against a plant.
fn trajectory<S: Solver>(mut solver: S) -> Vec<f64> {
    let mut x = [1.0, 0.0];
    solver.init_dense_newton(0.0, &x, &[0.0], &init()).unwrap();
    let mut out = Vec::new();
    for k in 0..50 {
        solver.update(k as f64 * 1e-3, &x).unwrap();
        let a = solver.projected_input()[0];
        x = [x[0] + 1e-3 * x[1], x[1] + 1e-3 * a];
        out.extend_from_slice(solver.solution());
    }
    out
}

#[test]
fn without_dummy_unknowns_the_setting_changes_nothing() {
    // No dummy rows: both solvers give the same bits either way.
    let ss = |on| trajectory(SingleShooting::new(Barrier {}, settings(on)).unwrap());
    assert_eq!(ss(false), ss(true));
    let ms = |on| trajectory(MultipleShooting::new(Barrier {}, settings(on)).unwrap());
    assert_eq!(ms(false), ms(true));
    // Closed-form dummies: GMRES sees no dummy unknowns.
    let closed = |on| {
        let mut s = MultipleShooting::new(Bounded {}, settings(on)).unwrap();
        s.set_dummies(cgmres::Dummies::ClosedForm);
        trajectory(s)
    };
    assert_eq!(closed(false), closed(true));
    // Dummies as unknowns: it does change the updates.
    let unknowns = |on| trajectory(SingleShooting::new(Bounded {}, settings(on)).unwrap());
    assert_ne!(unknowns(false), unknowns(true));
}
