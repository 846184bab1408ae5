//! The mobile robot passes two obstacles, kept out of them by the semi-smooth method.

mod common;

use cgmres::{Horizon, Settings};
use cgmres_examples::problems::mobile_robot::MobileRobot;

pub fn settings() -> Settings {
    Settings {
        sampling_time: 1e-3,
        zeta: 1000.0,
        fd_step: 1e-8,
        kmax: 10,
        stages: 50,
        horizon: Horizon::growing(1.5, 1.0),
        ..Settings::default()
    }
}

#[test]
fn passes_the_obstacles_without_touching_them() {
    let model = MobileRobot::default();
    let log = common::multiple_shooting_run(&model, settings(), &[0.0; 3], &[0.1, 0.1], 10.0);
    let closest = (0..log.len())
        .map(|k| model.clearance(log.state(k)))
        .fold(f64::INFINITY, f64::min);
    let last = log.state(log.len() - 1);
    for k in (0..log.len()).step_by(1000) {
        eprintln!("{} {:?} {:?} {:.2e} {:.3}", log.t[k], log.state(k), log.input(k), log.error[k], model.clearance(log.state(k)));
    }
    eprintln!("closest {closest} last {last:?}");
    assert!(closest > 0.0, "entered an obstacle: clearance {closest}");
    assert!(last[0] >= 3.9, "x₀(10 s) = {}", last[0]);
}
