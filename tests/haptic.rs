//! The flagship scenarios: every claim of the paper (HAPTIC_SPEC.md) holds for every mode, the
//! figures agree with the spec's exact-NLP reference where the formulations match, and nothing
//! diverges. The closed loop is the example's own file.

use cgmres_examples::haptic::metrics::{claims, summarize, Summary};
use cgmres_examples::haptic::model::{HapticBarrier, Mode};
use cgmres_examples::haptic::scenario::{driver_alone, Bounds, Controller, Run, Scenario};

/// The example's own closed loop.
#[path = "../examples/haptic_steering/closed_loop.rs"]
mod closed_loop;
use closed_loop::run_pair;

/// The adaptive run of `scenario` with its gains bounded by `bounds`, and the summaries over
/// [from, to] of it and of the non-adaptive baseline.
fn summaries(bounds: Bounds, scenario: &Scenario, from: f64, to: f64) -> (Run, Summary, Summary) {
    let (adaptive, fixed) = run_pair(bounds, scenario, &Controller::default());
    let adaptive = adaptive.unwrap();
    assert!(
        adaptive.failure.is_none(),
        "{}: {:?}",
        scenario.name,
        adaptive.failure
    );
    let m = HapticBarrier::new();
    let a = summarize(&adaptive, m.k_t, m.rho, from, to);
    let f = summarize(&fixed, m.k_t, m.rho, from, to);
    (adaptive, a, f)
}

/// Within `rel` of the reference value.
fn near(value: f64, reference: f64, rel: f64) -> bool {
    (value - reference).abs() <= rel * reference.abs()
}

fn solver_health(run: &Run, name: &str) {
    let m = HapticBarrier::new();
    for (k, x) in run.x.iter().enumerate() {
        assert!(
            x.iter().all(|v| v.is_finite()),
            "{name}: non-finite state at row {k}"
        );
        assert!(
            x[6] > 0.0 && x[6] < m.b_max,
            "{name}: B_A = {} outside (0, {})",
            x[6],
            m.b_max
        );
        assert!(
            x[7] > 0.0 && x[7] < m.k_max,
            "{name}: K_A = {} outside (0, {})",
            x[7],
            m.k_max
        );
    }
    let worst = run.error.iter().cloned().fold(0.0, f64::max);
    assert!(worst < 1e-4, "{name}: optimality error reached {worst}");
}

#[test]
fn driver_alone_error_falls_as_the_driver_stiffens() {
    let ctl = Controller::default();
    let e: Vec<(f64, f64)> = [[0.1, 0.1], [0.3, 0.5], [0.5, 1.0]]
        .iter()
        .map(|z| driver_alone(HapticBarrier::new(), *z, &ctl))
        .collect();
    assert!(e[0].0 > e[1].0 && e[1].0 > e[2].0, "{e:?}");
    assert!(e[0].1 > e[1].1 && e[1].1 > e[2].1, "{e:?}");
    // An order of magnitude below the paper's Table 2 (0.2327, 0.0777, 0.0426), as the spec
    // measured with an accurate integration of the paper's own equations.
    assert!(e[0].0 < 0.05 && e[2].0 < 0.005, "{e:?}");
}

#[test]
fn every_claim_holds_in_every_mode() {
    for scenario in Scenario::four_modes() {
        let (run, a, f) = summaries(Bounds::Barrier, &scenario, 0.0, scenario.duration);
        solver_health(&run, &scenario.name);
        let p = scenario.phases[0];
        for c in claims(p.mode, p.cooperation, &a, &f) {
            assert!(c.holds, "{}: {}", scenario.name, c.text);
        }
    }
}

#[test]
fn figures_agree_with_the_exact_nlp_reference() {
    // Reference values: HAPTIC_SPEC.md, an interior-point NLP solved at every step.
    let by_name = |n: &str| {
        Scenario::four_modes()
            .into_iter()
            .find(|s| s.name == n)
            .unwrap()
    };
    let (_, a, f) = summaries(
        Bounds::Barrier,
        &by_name("autopilot-cooperative"),
        0.0,
        15.0,
    );
    assert!(
        near(f.rms_tau_t, 0.031, 0.05) && near(a.rms_tau_t, 0.0014, 0.15),
        "{a:?} {f:?}"
    );
    let (_, a, f) = summaries(
        Bounds::Barrier,
        &by_name("autopilot-uncooperative"),
        0.0,
        15.0,
    );
    assert!(
        near(f.rms_tau_t, 0.59, 0.05) && a.rms_tau_t < 0.005,
        "{a:?} {f:?}"
    );
    assert!(
        near(f.mean_driver_error, 0.44, 0.05) && a.mean_driver_error < 0.003,
        "{a:?} {f:?}"
    );
    let (_, a, f) = summaries(
        Bounds::Barrier,
        &by_name("active-safety-cooperative"),
        0.0,
        15.0,
    );
    assert!(near(f.mean_automation_error, 0.028, 0.05), "{f:?}");
    assert!(near(a.mean_automation_error, 0.016, 0.10), "{a:?}");
    let (_, a, f) = summaries(
        Bounds::Barrier,
        &by_name("active-safety-uncooperative"),
        0.0,
        15.0,
    );
    assert!(
        near(f.mean_automation_error, 0.44, 0.05) && near(a.mean_automation_error, 0.12, 0.20),
        "{a:?}"
    );
    assert!(
        near(f.rms_tau_t, 0.061, 0.05) && near(a.rms_tau_t, 0.107, 0.05),
        "{a:?} {f:?}"
    );
}

#[test]
fn combined_scenario_switches_modes_live_and_every_phase_holds_its_claims() {
    let scenario = Scenario::combined();
    let (adaptive, fixed) = run_pair(Bounds::Barrier, &scenario, &Controller::default());
    let adaptive = adaptive.unwrap();
    assert!(adaptive.failure.is_none(), "{:?}", adaptive.failure);
    solver_health(&adaptive, "combined");
    let m = HapticBarrier::new();
    for (i, p) in scenario.phases.iter().enumerate() {
        let end = p.start + 15.0;
        let a = summarize(&adaptive, m.k_t, m.rho, p.start, end);
        let f = summarize(&fixed, m.k_t, m.rho, p.start, end);
        for c in claims(p.mode, p.cooperation, &a, &f) {
            assert!(
                c.holds,
                "phase {i} ({:?} {:?}): {}",
                p.mode, p.cooperation, c.text
            );
        }
        // The driver's gains switched with the mode.
        let k = adaptive.t.iter().position(|t| *t >= p.start + 1.0).unwrap();
        assert_eq!([adaptive.x[k][4], adaptive.x[k][5]], p.mode.driver_gains());
    }
    assert_eq!(scenario.phase_at(20.0).mode, Mode::Autopilot);
}

/// The paper's slack form (dummy inputs, penalty 1e-3), with its dummy rows preconditioned as
/// the default does with the flagship's RK4 stages: every claim holds in every mode, the run
/// completes, and in the autopilot modes ‖F‖ stays below 1e-3 (as the example's doc says).
#[test]
fn the_slack_formulation_holds_every_claim_with_its_dummies_preconditioned() {
    for scenario in Scenario::four_modes() {
        let (run, a, f) = summaries(Bounds::Slack, &scenario, 0.0, scenario.duration);
        let p = scenario.phases[0];
        for c in claims(p.mode, p.cooperation, &a, &f) {
            assert!(c.holds, "slack, {}: {}", scenario.name, c.text);
        }
        if p.mode == Mode::Autopilot {
            let peak = run.error.iter().fold(0.0f64, |m, e| m.max(*e));
            assert!(peak < 1e-3, "slack, {}: ‖F‖ up to {peak}", scenario.name);
        }
    }
}

#[test]
fn csv_has_the_trajectory_columns() {
    let scenario = Scenario::single(
        Mode::ActiveSafety,
        cgmres_examples::haptic::model::Cooperation::Cooperative,
    );
    let (adaptive, _) = run_pair(Bounds::Barrier, &scenario, &Controller::default());
    let run = adaptive.unwrap();
    let mut buf = Vec::new();
    run.write_csv(&mut buf, 1000.0, 1.0).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,theta_h,theta_a,theta_s,tau_h,tau_a,tau_t,b_h,k_h,b_a,k_a,gamma_ba,gamma_ka,optimality_error,update_us"
    );
    assert_eq!(lines.count(), run.t.len());
}

#[test]
fn cross_check_replays_the_run_exactly_and_the_qp_of_the_same_problem_agrees() {
    use cgmres_examples::haptic::model::Cooperation;
    use cgmres_examples::haptic::scenario::cross_check;
    let ctl = Controller::default();
    let scenario = Scenario::single(Mode::ActiveSafety, Cooperation::Cooperative);
    let (adaptive, _) = run_pair(Bounds::Barrier, &scenario, &ctl);
    let run = adaptive.unwrap();
    let checks = cross_check(HapticBarrier::new(), &scenario, &ctl, &run, 1.5).unwrap();
    assert_eq!(checks.len(), 9);
    for c in &checks {
        // The replay sees the same states from the same start: the same inputs, bit for bit.
        let k = run.t.iter().position(|t| *t == c.t).unwrap();
        assert_eq!(c.controller, run.u[k]);
        // Refined to F = 0, the solution is the QP's of the same problem.
        assert!(c.error < 1e-10 && c.controller_error < 1e-5, "{c:?}");
        let qp = c.qp.as_ref().unwrap();
        assert!((0..2).all(|j| (qp[j] - c.cgmres[j]).abs() < 1e-6), "{c:?}");
    }
}

/// The whole horizon is costed (terminal cost Δτ·ℓ(x_N) and the gain barriers at x_N): the
/// active-safety figures equal the exact NLP solution of that problem (HAPTIC_SPEC.md:
/// uncooperative 0.1176 / 0.1069 / 0.735, cooperative 0.0148 / K_A peak 0.380) to the reference's
/// own three or four digits (measured 0.11762 / 0.10686 / 0.73510 and 0.01482 / 0.37982).
#[test]
fn the_whole_horizon_is_costed_as_in_the_exact_reference() {
    let by_name = |n: &str| {
        Scenario::four_modes()
            .into_iter()
            .find(|s| s.name == n)
            .unwrap()
    };
    // 1e-3 relative, plus half a unit of the reference's last printed digit.
    let close = |got: f64, want: f64, unit: f64| (got - want).abs() <= 1e-3 * want + 0.5 * unit;
    let (_, a, _) = summaries(
        Bounds::Barrier,
        &by_name("active-safety-uncooperative"),
        0.0,
        15.0,
    );
    assert!(close(a.mean_automation_error, 0.1176, 1e-4), "{a:?}");
    assert!(close(a.rms_tau_t, 0.1069, 1e-4), "{a:?}");
    assert!(close(a.k_a[3], 0.735, 1e-3), "{a:?}");
    let (_, a, _) = summaries(
        Bounds::Barrier,
        &by_name("active-safety-cooperative"),
        0.0,
        15.0,
    );
    assert!(close(a.mean_automation_error, 0.0148, 1e-4), "{a:?}");
    assert!(close(a.k_a[3], 0.380, 1e-3), "{a:?}");
}
