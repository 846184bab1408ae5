//! A stage discretisation that is unstable for the model is refused where an initialiser
//! starts, with the fix in the error; a stable one is not.

use cgmres::{Error, Horizon, InitSettings, Integrator, Ocp, Settings, SingleShooting, Solver};

/// An undamped oscillator of ω = 20 rad/s under a force: explicit Euler over a stage of τ
/// grows it by √(1 + (ωτ)²) a stage.
#[derive(Ocp, Clone)]
#[ocp(states(p, v), inputs(u))]
#[ocp(
    dynamics(p = v, v = -w2 * p + u),
    stage_cost = 0.5 * (p.powi(2) + v.powi(2) + u.powi(2)),
    terminal_cost = 0.5 * (p.powi(2) + v.powi(2)),
)]
struct Oscillator {
    w2: f64,
}

fn settings(stages: usize, integrator: Integrator) -> Settings {
    Settings {
        stages,
        horizon: Horizon::growing(1.5, 1.0),
        integrator,
        ..Settings::default()
    }
}

#[test]
fn explicit_euler_over_stages_too_long_for_the_fastest_mode_is_refused_with_the_fix() {
    let model = Oscillator { w2: 400.0 };
    let init = InitSettings::default();
    let x0 = [0.1, 0.0];
    // τ = 1.5/50 s, ωτ = 0.6: Euler grows the mode by 1.166 a stage, 2.2e3 over the horizon
    // (e^7.7), where the model neither grows nor decays.
    let mut solver = SingleShooting::new(model.clone(), settings(50, Integrator::Euler)).unwrap();
    let e = solver
        .init_zero_horizon(0.0, &x0, &[0.0], &init)
        .unwrap_err();
    let Error::UnstableDiscretisation {
        integrator,
        substeps,
        stage_length,
        growth,
        model: flow,
        rk4_substeps,
    } = e.clone()
    else {
        panic!("{e:?}");
    };
    assert_eq!((integrator, substeps), ("Euler", 1));
    assert!((stage_length - 0.03).abs() < 1e-15);
    // Both are norms of matrix powers in the states' own units (p and ω·p differ by ω = 20 in
    // scale), so their difference is what the mode's growth is.
    let exact = 25.0 * (1.0f64 + 0.36).ln();
    assert!(
        (growth - flow - exact).abs() < 0.5,
        "{growth} - {flow} vs {exact}"
    );
    assert_eq!(rk4_substeps, Some(1));
    assert!(
        e.to_string().contains("Integrator::Rk4 { substeps: 1 }"),
        "{e}"
    );
    // Every initialiser refuses it, and the solver stays uninitialised.
    assert!(matches!(
        solver.init_dense_newton(0.0, &x0, &[0.0], &init),
        Err(Error::UnstableDiscretisation { .. })
    ));
    assert_eq!(solver.update(0.0, &x0), Err(Error::NotInitialized));
    // What the error says works: RK4 with one sub-step initialises and tracks.
    let mut rk4 =
        SingleShooting::new(model.clone(), settings(50, Integrator::Rk4 { substeps: 1 })).unwrap();
    rk4.init_zero_horizon(0.0, &x0, &[0.0], &init).unwrap();
    for k in 0..100 {
        rk4.update(k as f64 * 1e-3, &x0).unwrap();
    }
    // So do more stages: at N = 500 Euler grows the mode by e^0.9 over the horizon.
    let mut fine = SingleShooting::new(model, settings(500, Integrator::Euler)).unwrap();
    fine.init_zero_horizon(0.0, &x0, &[0.0], &init).unwrap();
}

#[test]
fn the_default_integrator_chooses_euler_where_it_is_stable_and_rk4_where_not() {
    let init = InitSettings::default();
    let auto = |stages: usize| Settings {
        stages,
        horizon: Horizon::growing(1.5, 1.0),
        ..Settings::default()
    };
    assert_eq!(Settings::default().integrator, Integrator::Auto);
    // The oscillator Euler cannot integrate over 30 ms stages: RK4 with one sub-step.
    let mut solver = SingleShooting::new(Oscillator { w2: 400.0 }, auto(50)).unwrap();
    assert_eq!(
        solver.integrator(),
        Integrator::Euler,
        "before an initialiser"
    );
    solver
        .init_zero_horizon(0.0, &[0.1, 0.0], &[0.0], &init)
        .unwrap();
    assert_eq!(solver.integrator(), Integrator::Rk4 { substeps: 1 });
    for k in 0..100 {
        solver.update(k as f64 * 1e-3, &[0.1, 0.0]).unwrap();
    }
    // Over 500 stages Euler is stable, and kept; a slow oscillator too.
    let mut fine = SingleShooting::new(Oscillator { w2: 400.0 }, auto(500)).unwrap();
    fine.init_zero_horizon(0.0, &[0.1, 0.0], &[0.0], &init)
        .unwrap();
    assert_eq!(fine.integrator(), Integrator::Euler);
    let mut slow = SingleShooting::new(Oscillator { w2: 1.0 }, auto(50)).unwrap();
    slow.init_dense_newton(0.0, &[0.1, 0.0], &[0.0], &init)
        .unwrap();
    assert_eq!(slow.integrator(), Integrator::Euler);
    // Its RK4 solution is RK4's: the residual an explicitly RK4 solver evaluates.
    let explicit = Settings {
        integrator: Integrator::Rk4 { substeps: 1 },
        ..auto(50)
    };
    let mut rk4 = SingleShooting::new(Oscillator { w2: 400.0 }, explicit).unwrap();
    rk4.init_zero_horizon(0.0, &[0.1, 0.0], &[0.0], &init)
        .unwrap();
    let mut a = SingleShooting::new(Oscillator { w2: 400.0 }, auto(50)).unwrap();
    a.init_zero_horizon(0.0, &[0.1, 0.0], &[0.0], &init)
        .unwrap();
    let x = [0.05, 0.3];
    assert_eq!(a.optimality_error(0.5, &x), rk4.optimality_error(0.5, &x));
}

#[test]
fn an_unstable_model_is_not_the_discretisation_s_fault() {
    // ẍ = +400·x: the model itself grows by e^30 over the horizon, and Euler by less.
    let model = Oscillator { w2: -400.0 };
    let mut solver = SingleShooting::new(model, settings(50, Integrator::Euler)).unwrap();
    solver
        .init_zero_horizon(0.0, &[0.0, 0.0], &[0.0], &InitSettings::default())
        .unwrap();
}
