//! The flagship's control loop: C/GMRES modulating the automation's gains against a plant that
//! switches interaction mode at each phase of the scenario.
//!
//! The integration tests and the benchmarks include this file (`#[path]`), so what they check
//! is the loop the example runs.

use std::cell::RefCell;

use cgmres::sim::{simulate, ClosedLoop};
use cgmres::{Error, InitSettings, SingleShooting, Solver};
use cgmres_examples::haptic::model::{HapticBarrier, HapticModel, HapticSlack};
use cgmres_examples::haptic::scenario::{
    run_fixed, set_gains, signals, Bounds, Controller, Run, Scenario,
};

/// The adaptive run: C/GMRES modulates Γ_A, initialised by dense Newton at t = 0 to
/// ‖F‖ < 1e-10; the plant is a copy of the model, integrated by RK4 at 1 ms, and receives the
/// input of the solution at t (the default, the input the continuation's prediction assumes).
pub fn run_adaptive<M: HapticModel>(
    model: M,
    scenario: &Scenario,
    ctl: &Controller,
) -> Result<Run, Error> {
    let first = scenario.phases[0];
    let ocp = scenario.adaptive_model(model, ctl);
    let plant = RefCell::new(ocp.clone());
    let mut x0 = [0.0; 8];
    set_gains(&mut x0, first.mode, true);

    let mut solver = SingleShooting::new(ocp, ctl.settings())?;
    let init = InitSettings {
        tolerance: 1e-10,
        ..InitSettings::default()
    };
    solver.init_dense_newton(0.0, &x0, &[0.0, 0.0], &init)?;

    // At each new phase the controller's model and the plant switch mode, and the driver's
    // gains in the state jump to the mode's.
    let mut current = first;
    let hook = |t: f64, x: &mut [f64], solver: &mut SingleShooting<M>| {
        let p = scenario.phase_at(t);
        if p != current {
            current = p;
            solver.ocp_mut().set_mode(p.mode, p.cooperation);
            plant.borrow_mut().set_mode(p.mode, p.cooperation);
            set_gains(x, p.mode, false);
        }
    };
    let dynamics = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| {
        let p = plant.borrow();
        p.f(t, x, u, &signals(&*p, t), dx);
    };
    let config = ClosedLoop {
        duration: scenario.duration,
        plant_substeps: ctl.plant_substeps,
        ..ClosedLoop::default()
    };
    let log = simulate(&mut solver, dynamics, 0.0, &x0, &config, hook);
    Ok(Run::from_log(&log, plant.into_inner(), scenario))
}

/// The adaptive run with the gain bounds posed as `bounds`, and the non-adaptive baseline
/// (Z_A held at Z_H, no optimisation), with the default parameters.
pub fn run_pair(
    bounds: Bounds,
    scenario: &Scenario,
    ctl: &Controller,
) -> (Result<Run, Error>, Run) {
    let fixed = run_fixed(HapticBarrier::new(), scenario, ctl);
    let adaptive = match bounds {
        Bounds::Barrier => run_adaptive(HapticBarrier::new(), scenario, ctl),
        Bounds::Slack => run_adaptive(HapticSlack::new(), scenario, ctl),
    };
    (adaptive, fixed)
}
