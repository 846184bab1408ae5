//! A model nobody tuned the integrator for: a 1-D chain of 25 masses (50 states) on springs,
//! lightly damped, fixed to a wall at one end and pulled by a force at the other, whose ~20
//! rad/s modes explicit Euler cannot integrate over the 30 ms stages of a 1.5 s horizon of 50
//! stages (it grows them by √(1 + 0.6²) a stage). With default settings the initialiser picks
//! RK4 and the closed loop never fails an update (‖F‖ at most 0.63) while it brings the last
//! mass toward its target; with Euler set explicitly the initialiser refuses, naming RK4 with
//! one sub-step.

use cgmres::sim::{simulate, ClosedLoop, OnFailure};
use cgmres::{Error, Horizon, InitSettings, Integrator, Ocp, Settings, SingleShooting, Solver};
use cgmres_testkit::alloc::{allocations_in, Counting};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[derive(Ocp, Clone, Debug)]
#[ocp(const M = 25, states(x[M], v[M]), inputs(f))]
#[ocp(
    dynamics(
        x[i] = v[i] for i in 0..M,
        v[0] = (k * (x[1] - 2.0 * x[0]) - c * v[0]) / m,
        v[i] = (k * (x[i - 1] - 2.0 * x[i] + x[i + 1]) - c * v[i]) / m for i in 1..M - 1,
        v[M - 1] = (k * (x[M - 2] - x[M - 1]) - c * v[M - 1] + f) / m,
    ),
    stage_cost = 0.5 * (q * (x[M - 1] - target).powi(2) + q_v * sum(0..M, |i| v[i].powi(2))
        + r * f.powi(2)),
    terminal_cost = 0.5 * (q * (x[M - 1] - target).powi(2) + q_v * sum(0..M, |i| v[i].powi(2))),
)]
struct Springs {
    k: f64,
    m: f64,
    c: f64,
    q: f64,
    q_v: f64,
    r: f64,
    target: f64,
}

fn springs() -> Springs {
    Springs {
        k: 10.0,
        m: 0.1,
        c: 0.01,
        q: 10.0,
        q_v: 0.1,
        r: 0.01,
        target: 0.5,
    }
}

fn settings() -> Settings {
    Settings {
        sampling_time: 1e-3,
        stages: 50,
        horizon: Horizon::growing(1.5, 1.0),
        kmax: 10,
        ..Settings::default()
    }
}

#[test]
fn the_default_integrator_keeps_a_chain_euler_cannot_integrate() {
    let x0 = [0.0; 50];
    let init = InitSettings::default();
    // Euler set by hand: refused, with the fix.
    let euler = Settings {
        integrator: Integrator::Euler,
        ..settings()
    };
    let mut solver = SingleShooting::new(springs(), euler).unwrap();
    assert!(matches!(
        solver.init_zero_horizon(0.0, &x0, &[0.0], &init),
        Err(Error::UnstableDiscretisation {
            rk4_substeps: Some(1),
            ..
        })
    ));
    // The defaults: RK4 with one sub-step, and a closed loop that never fails.
    let mut solver = SingleShooting::new(springs(), settings()).unwrap();
    solver.init_zero_horizon(0.0, &x0, &[0.0], &init).unwrap();
    assert_eq!(solver.integrator(), Integrator::Rk4 { substeps: 1 });
    // Rebuilt for RK4 by the initialiser, its update allocates nothing.
    let mut first = None;
    let n = allocations_in(|| first = Some(solver.update(0.0, &x0)));
    assert!(first.unwrap().is_ok());
    assert_eq!(n, 0);
    let model = springs();
    let plant = move |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| model.f(t, x, u, &[], dx);
    let config = ClosedLoop {
        duration: 5.0,
        on_failure: OnFailure::Hold,
        ..ClosedLoop::default()
    };
    let log = simulate(&mut solver, plant, 0.0, &x0, &config, |_, _, _| {});
    let worst = log.error.iter().fold(0.0f64, |m, e| m.max(*e));
    let last = log.state(log.len() - 1)[24];
    eprintln!(
        "failed {}, max ‖F‖ {worst:.2e}, last mass at {last:.4}",
        log.failed_updates
    );
    assert_eq!(log.failed_updates, 0);
    assert!(log.failure.is_none(), "{:?}", log.failure);
    // Near its target after 5 s (measured 0.556 for 0.5): the chain's slowest mode, about
    // 0.6 rad/s, has not settled.
    assert!((last - 0.5).abs() < 0.1, "the last mass at {last}");
    assert!(worst < 10.0, "max ‖F‖ {worst}");
}
