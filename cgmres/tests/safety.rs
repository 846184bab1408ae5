//! The safety filter on the applied input (`Solver::safe_input`), against moves solved by hand:
//! a gain driven by its rate (the flagship's shape), a bound on the sum of two states (the
//! least-norm move splits evenly, or the box takes its share), and the cases it must leave
//! alone.

use cgmres::{
    Error, HeldInput, Integrator, MultipleShooting, Ocp, Prediction, Settings, SingleShooting,
    Solver,
};

/// A gain k driven by its rate: k̇ = −k + u, with 0 ≤ k ≤ 2 by a log barrier.
#[derive(Ocp, Clone)]
#[ocp(states(k), inputs(u), dynamics(k = -k + u), stage_cost = 0.5 * (k.powi(2) + u.powi(2)),
      inequality(k, lower = 0.0, upper = 2.0, barrier = 1e-6))]
struct Gain {}

/// Two integrators with x + y ≤ 1 (relaxed barrier) and a box on v, a penalty on x ≥ −1.
#[derive(Ocp, Clone)]
#[ocp(states(x, y), inputs(u, v), dynamics(x = u, y = v),
      stage_cost = 0.5 * (u.powi(2) + v.powi(2)),
      inequality(x + y, upper = 1.0, relaxed = 1e-3, delta = 0.01),
      inequality(v, lower = lo, upper = 100.0, barrier = 1e-3),
      inequality(x, lower = -1.0, penalty = 10.0))]
struct Pair {
    lo: f64,
}

/// A position under a force: p̈ = a, p ≤ 1 by a barrier, |a| ≤ 1 by a dummy input.
#[derive(Ocp, Clone)]
#[ocp(states(p, w), inputs(a), dynamics(p = w, w = a), stage_cost = 0.5 * a.powi(2),
      inequality(p, upper = 1.0, barrier = 1e-3),
      inequality(a, lower = -1.0, upper = 1.0, dummy = 0.1))]
struct Cart {}

const DT: f64 = 0.01;

fn settings(integrator: Integrator) -> Settings {
    Settings {
        sampling_time: DT,
        stages: 5,
        prediction: Prediction {
            integrator,
            input: HeldInput::Current,
        },
        // The plain continuation step this test checks (recovery is on by default).
        recovery: cgmres::Recovery::OFF,
        ..Settings::default()
    }
}

#[test]
fn a_rate_that_would_take_the_gain_negative_stops_at_the_target() {
    // Exactly, k(Δt) = k·e^(−Δt) + u·(1 − e^(−Δt)); the filter aims at 0.5 % of the slack k.
    let (k, e) = (0.1, (-DT).exp());
    let exact = (0.005 * k - k * e) / (1.0 - e);
    let rk4 = settings(Integrator::Rk4 { substeps: 4 });
    let mut single = SingleShooting::new(Gain {}, rk4).unwrap();
    let mut multiple = MultipleShooting::new(Gain {}, rk4).unwrap();
    for (name, result) in [
        ("single", {
            let mut u = [-50.0];
            single.safe_input(3.0, &[k], &mut u).map(|s| (s, u))
        }),
        ("multiple", {
            let mut u = [-50.0];
            multiple.safe_input(3.0, &[k], &mut u).map(|s| (s, u))
        }),
    ] {
        let (safety, u) = result.unwrap();
        assert!(safety.moved && safety.inside, "{name}: {safety:?}");
        // One check, one forward difference, one trial: the model is linear in u.
        assert_eq!(safety.predictions, 3, "{name}");
        assert!(
            (u[0] - exact).abs() < 1e-6 * exact.abs(),
            "{name}: {} against {exact}",
            u[0]
        );
    }
    // A rate that keeps the gain inside is left as it is, after one prediction.
    let mut u = [-5.0];
    let safety = single.safe_input(3.0, &[k], &mut u).unwrap();
    assert_eq!(
        (safety.moved, safety.inside, safety.predictions),
        (false, true, 1)
    );
    assert_eq!(u, [-5.0]);
    // So is one toward the upper bound that stays below it; past it, it stops at its target.
    let mut u = [150.0];
    let safety = single.safe_input(3.0, &[1.9], &mut u).unwrap();
    let exact = (2.0 - 0.005 * 0.1 - 1.9 * e) / (1.0 - e);
    assert!(safety.moved && safety.inside, "{safety:?}");
    assert!(
        (u[0] - exact).abs() < 1e-6 * exact,
        "{} against {exact}",
        u[0]
    );
}

#[test]
fn a_bound_on_two_states_moves_both_inputs_by_the_least_norm() {
    let euler = settings(Integrator::Euler);
    let mut solver = SingleShooting::new(Pair { lo: -100.0 }, euler).unwrap();
    // x + y = 0.5 now; Euler predicts 0.5 + Δt·(u + v) = 1.1. The target keeps 0.5 % of the
    // slack 0.5: u + v = (0.9975 − 0.5)/Δt = 49.75, reached by the least-norm move, which
    // takes the same from each.
    let mut u = [40.0, 20.0];
    let safety = solver.safe_input(0.0, &[0.2, 0.3], &mut u).unwrap();
    assert!(safety.moved && safety.inside, "{safety:?}");
    let cut = (60.0 - 49.75) / 2.0;
    assert!((u[0] - (40.0 - cut)).abs() < 1e-6, "{u:?}");
    assert!((u[1] - (20.0 - cut)).abs() < 1e-6, "{u:?}");
    // With v ≥ 18 (a barrier on the input itself, its box too), v keeps 0.5 % of its slack 2
    // and u takes the rest.
    let mut solver = SingleShooting::new(Pair { lo: 18.0 }, euler).unwrap();
    let mut u = [40.0, 20.0];
    let safety = solver.safe_input(0.0, &[0.2, 0.3], &mut u).unwrap();
    assert!(safety.moved && safety.inside, "{safety:?}");
    assert!((u[1] - 18.01).abs() < 1e-6, "{u:?}");
    assert!((u[0] - (49.75 - 18.01)).abs() < 1e-6, "{u:?}");
}

#[test]
fn soft_and_broken_bounds_are_left_to_the_solution() {
    let euler = settings(Integrator::Euler);
    let mut solver = SingleShooting::new(Pair { lo: -100.0 }, euler).unwrap();
    // The penalty on x ≥ −1 is soft: x = −0.5 heading to −1.5 is not the filter's.
    let mut u = [-100.0, 0.0];
    let safety = solver.safe_input(0.0, &[-0.5, 0.0], &mut u).unwrap();
    assert_eq!((safety.moved, safety.inside), (false, true));
    assert_eq!(u, [-100.0, 0.0]);
    // x + y = 1.2 is past its bound already: the solution brings it back, not the filter.
    let mut u = [50.0, 0.0];
    let safety = solver.safe_input(0.0, &[0.6, 0.6], &mut u).unwrap();
    assert!(!safety.moved, "{safety:?}");
    assert_eq!(u, [50.0, 0.0]);
}

#[test]
fn a_bound_out_of_the_inputs_reach_is_pushed_against_and_reported() {
    let mut solver = SingleShooting::new(Cart {}, settings(Integrator::Euler)).unwrap();
    // p = 0.995 at w = 1: Euler predicts p = 1.005 whatever the force (it acts on w only), so
    // no input keeps p inside; the input is projected onto its box (1.5 → 1) and not moved.
    let mut u = [1.5];
    let safety = solver.safe_input(0.0, &[0.995, 1.0], &mut u).unwrap();
    assert_eq!((safety.moved, safety.inside), (false, false), "{safety:?}");
    assert_eq!(u, [1.0]);
    // With RK4 the force reaches p within the sample (Δt²/2 a), not far enough: the filter
    // pushes it to the far end of its box, as far as the force's own bound lets it (0.5 % of
    // its slack 2 kept: −0.99), and says so.
    let mut solver =
        SingleShooting::new(Cart {}, settings(Integrator::Rk4 { substeps: 2 })).unwrap();
    let mut u = [1.0];
    let safety = solver.safe_input(0.0, &[0.995, 1.0], &mut u).unwrap();
    assert!(safety.moved && !safety.inside, "{safety:?}");
    assert!((u[0] + 0.99).abs() < 1e-9, "{u:?}");
}

#[test]
fn bad_arguments_are_errors_and_change_nothing() {
    let mut solver = SingleShooting::new(Gain {}, settings(Integrator::Euler)).unwrap();
    let mut u = [f64::NAN];
    assert!(matches!(
        solver.safe_input(0.0, &[0.1], &mut u),
        Err(Error::NonFiniteInput { index: 0, .. })
    ));
    let mut u = [1.0, 2.0];
    assert!(matches!(
        solver.safe_input(0.0, &[0.1], &mut u),
        Err(Error::Dimension { .. })
    ));
    assert_eq!(u, [1.0, 2.0]);
    let mut u = [-50.0];
    assert!(matches!(
        solver.safe_input(0.0, &[f64::INFINITY], &mut u),
        Err(Error::NonFiniteState { .. })
    ));
    assert!(solver.safe_input(f64::NAN, &[0.1], &mut u).is_err());
    assert_eq!(u, [-50.0]);
    // And the filter works afterwards.
    assert!(solver.safe_input(0.0, &[0.1], &mut u).unwrap().moved);
}

#[test]
fn a_closed_loop_with_the_filter_keeps_the_plant_inside() {
    use cgmres::sim::{simulate, ClosedLoop, OnFailure};
    // A solution whose first rate, −50, empties the gain within a sample: the update tracks it
    // from there (its prediction leaves the barrier's domain, so it runs relaxed) and the plant
    // receives the current input.
    let run = |safety_filter: bool| {
        let settings = settings(Integrator::Rk4 { substeps: 2 });
        let mut solver = SingleShooting::new(Gain {}, settings).unwrap();
        solver.init_with_solution(0.0, &[-50.0; 5]).unwrap();
        let config = ClosedLoop {
            duration: 0.05,
            plant_substeps: 10,
            on_failure: OnFailure::Hold,
            safety_filter,
            ..ClosedLoop::default()
        };
        let plant = |_: f64, x: &[f64], u: &[f64], dx: &mut [f64]| dx[0] = -x[0] + u[0];
        simulate(&mut solver, plant, 0.0, &[0.1], &config, |_, _, _| {})
    };
    let unfiltered = run(false);
    assert!(
        unfiltered.x.iter().any(|k| *k < 0.0) || unfiltered.failed_updates > 0,
        "the setup must drive the unfiltered gain out: {:?}",
        unfiltered.x
    );
    let filtered = run(true);
    assert!(filtered.moved_inputs() >= 1, "{}", filtered.moved_inputs());
    assert_eq!(filtered.failed_updates, 0);
    assert_eq!(filtered.x.len(), 5);
    assert!(
        filtered.x.iter().all(|k| *k > 0.0 && *k < 2.0),
        "{:?}",
        filtered.x
    );
}
