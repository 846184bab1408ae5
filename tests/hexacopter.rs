//! The hexacopter tracks its time-varying reference by multiple shooting.

mod common;

use cgmres::{Horizon, Settings};
use cgmres_examples::problems::hexacopter::hexacopter;

#[test]
fn tracks_the_reference_by_multiple_shooting() {
    let model = hexacopter();
    let settings = Settings {
        sampling_time: 1e-3,
        zeta: 1000.0,
        fd_step: 1e-8,
        kmax: 5,
        stages: 50,
        horizon: Horizon::growing(1.0, 1.0),
        ..Settings::default()
    };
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
