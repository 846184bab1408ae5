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
