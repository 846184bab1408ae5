//! The stress suite's acceptance criteria, for every run: the applied inputs (projected, then
//! through the safety filter) in their boxes, barrier- and relaxed-bounded states within their
//! bounds, no more than 5 failed updates in a row, the plant finite to the end, and the
//! delivered solution's ‖F‖ back within max(2× its level before each event, 1e-3) within
//! 200 ms (see the summary of `--example stress`).

use cgmres_examples::stress::{suite, MODELS};

#[test]
fn every_stress_run_meets_its_criteria() {
    let outcomes = suite(&MODELS);
    assert_eq!(
        outcomes.len(),
        2 * 5 * 5 * 2 + 2 * 3 + 5 + 5 + 1,
        "every model × scenario × method × solver, and the dummy-bounded runs in multiple \
         shooting with closed-form dummies"
    );
    let failing: Vec<String> = outcomes
        .iter()
        .filter_map(|o| {
            let label = o.label();
            match &o.verdict {
                None => Some(format!(
                    "{label} did not start: {:?}",
                    o.trace.as_ref().err()
                )),
                Some(v) if !v.holds() => Some(format!("{label}: {v:?}")),
                Some(_) => None,
            }
        })
        .collect();
    assert!(
        failing.is_empty(),
        "runs that miss a criterion:\n{}",
        failing.join("\n")
    );
}

/// The suite again with only each problem's sampling time, stages, horizon and kmax set
/// (`Tuning::Defaults`), as a new user starts: every run keeps its plant (finite to the end, the
/// applied inputs in their boxes, at most 5 failed updates in a row). The flagship, whose
/// 426 rad/s torque-sensor mode explicit Euler cannot integrate over 10 ms stages, runs RK4 with
/// two sub-steps there, its own settings' choice, by the default `Integrator::Auto`. (The return
/// within 200 ms is not yet met at defaults: recovery is off by default.)
#[test]
fn default_settings_keep_every_plant() {
    use cgmres_examples::stress::{suite_with, Tuning};
    let outcomes = suite_with(&MODELS, Tuning::Defaults);
    assert_eq!(outcomes.len(), 117);
    let lost: Vec<String> = outcomes
        .iter()
        .filter_map(|o| match &o.verdict {
            Some(v) if v.completed && v.input_violation == 0.0 && v.longest_failure <= 5 => None,
            Some(v) => Some(format!("{}: {v:?}", o.label())),
            None => Some(format!(
                "{} did not start: {:?}",
                o.label(),
                o.trace.as_ref().err()
            )),
        })
        .collect();
    assert!(
        lost.is_empty(),
        "runs that lost their plant:\n{}",
        lost.join("\n")
    );
}
