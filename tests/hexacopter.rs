//! The hexacopter tracks its time-varying reference by multiple shooting.

mod common;

use cgmres::{Horizon, Settings, Solver};
use cgmres_examples::problems::hexacopter::{example_settings, hexacopter};

#[test]
fn tracks_the_reference_by_multiple_shooting() {
    let model = hexacopter();
    let settings = example_settings();
    let hover = model.m * model.g / 6.0;
    let log = common::multiple_shooting_run(
        &model,
        settings,
        cgmres::Dummies::ClosedForm,
        &[0.0; 12],
        &[hover; 6],
        10.0,
    );
    assert!(log
        .x
        .iter()
        .chain(&log.u)
        .chain(&log.error)
        .all(|v| v.is_finite()));
    let mut worst: f64 = 0.0;
    for k in 5000..log.len() {
        let (t, x) = (log.t[k], log.state(k));
        let r = [(2.0 * t).sin(), 1.0 - (2.0 * t).cos(), 5.0 + 2.0 * t.sin()];
        let e = (0..3).map(|i| (x[i] - r[i]).powi(2)).sum::<f64>().sqrt();
        worst = worst.max(e);
    }
    assert!(worst < 0.5, "position error after 5 s up to {worst} m");
}

// The reference is computed as time values (checked at compile time).
const _: () =
    assert!(<cgmres_examples::problems::hexacopter::Hexacopter as cgmres::Ocp>::NTIME > 0);

/// The reference's time values are kept per time grid: the residual follows a new time and a
/// changed parameter exactly as a fresh solver's does.
#[test]
fn time_values_follow_the_time_and_the_parameters() {
    let settings = Settings {
        stages: 20,
        horizon: Horizon::fixed(1.0),
        ..Settings::default()
    };
    let x: Vec<f64> = (0..12).map(|i| 0.05 * i as f64 - 0.2).collect();
    let mut solver = cgmres::SingleShooting::new(hexacopter(), settings).unwrap();
    let dim = solver.solution().len();
    let u: Vec<f64> = (0..dim).map(|k| 1.5 + 0.1 * (k % 5) as f64).collect();
    let residual = |s: &mut cgmres::SingleShooting<_>, t: f64| {
        let mut f = vec![0.0; dim];
        s.evaluate_residual(t, &x, &u, &mut f).unwrap();
        f
    };
    let at_1 = residual(&mut solver, 1.0);
    let at_2 = residual(&mut solver, 2.0);
    assert_ne!(at_1, at_2);
    let mut fresh = cgmres::SingleShooting::new(hexacopter(), settings).unwrap();
    assert_eq!(at_2, residual(&mut fresh, 2.0));
    assert_eq!(at_1, residual(&mut fresh, 1.0));
    solver.ocp_mut().z_ref = 3.0;
    let changed = residual(&mut solver, 1.0);
    assert_ne!(changed, at_1);
    let mut fresh = cgmres::SingleShooting::new(
        cgmres_examples::problems::hexacopter::Hexacopter {
            z_ref: 3.0,
            ..hexacopter()
        },
        settings,
    )
    .unwrap();
    assert_eq!(changed, residual(&mut fresh, 1.0));
}
