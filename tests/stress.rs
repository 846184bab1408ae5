//! The stress suite's acceptance criteria: every run keeps the applied inputs (projected, then
//! through the safety filter) in their boxes and starts; the runs listed in [`RECOVERING`] meet every criterion (barrier- and
//! relaxed-bounded states within their bounds, no more than 5 failed updates in a row, the plant
//! finite to the end, the delivered solution's ‖F‖ back within max(2× its level before each
//! event, 1e-3) within 200 ms).
//! The suite's other runs do not meet them yet (see the summary of `--example stress`); this
//! test fails if a listed run stops meeting them, or if an unlisted one starts to (list it).
//! Apart from those named in [`FAILING_IN_A_ROW`], no run fails more than 5 updates in a row.

use cgmres_examples::stress::{suite, MODELS};

/// The runs that meet every acceptance criterion.
const RECOVERING: &[&str] = &[
    "cartpole-setpoint-dummy-single",
    "cartpole-setpoint-dummy-multiple",
    "cartpole-mismatch+20-dummy-single",
    "cartpole-mismatch+20-dummy-multiple",
    "cartpole-mismatch-20-dummy-single",
    "cartpole-mismatch-20-dummy-multiple",
    "cartpole-nonfinite-dummy-single",
    "cartpole-nonfinite-dummy-multiple",
    "cartpole-setpoint-barrier-single",
    "cartpole-setpoint-barrier-multiple",
    "cartpole-impulse-barrier-single",
    "cartpole-impulse-barrier-multiple",
    "cartpole-mismatch+20-barrier-single",
    "cartpole-mismatch+20-barrier-multiple",
    "cartpole-mismatch-20-barrier-single",
    "cartpole-mismatch-20-barrier-multiple",
    "cartpole-nonfinite-barrier-single",
    "cartpole-nonfinite-barrier-multiple",
    "cartpole-setpoint-relaxed-single",
    "cartpole-setpoint-relaxed-multiple",
    "cartpole-impulse-relaxed-single",
    "cartpole-impulse-relaxed-multiple",
    "cartpole-mismatch+20-relaxed-single",
    "cartpole-mismatch+20-relaxed-multiple",
    "cartpole-mismatch-20-relaxed-single",
    "cartpole-mismatch-20-relaxed-multiple",
    "cartpole-nonfinite-relaxed-single",
    "cartpole-nonfinite-relaxed-multiple",
    "cartpole-setpoint-semismooth-single",
    "cartpole-setpoint-semismooth-multiple",
    "cartpole-impulse-semismooth-single",
    "cartpole-impulse-semismooth-multiple",
    "cartpole-mismatch+20-semismooth-single",
    "cartpole-mismatch+20-semismooth-multiple",
    "cartpole-mismatch-20-semismooth-single",
    "cartpole-mismatch-20-semismooth-multiple",
    "cartpole-nonfinite-semismooth-single",
    "cartpole-nonfinite-semismooth-multiple",
    "cartpole-setpoint-soft-single",
    "cartpole-setpoint-soft-multiple",
    "cartpole-impulse-soft-multiple",
    "cartpole-mismatch+20-soft-single",
    "cartpole-mismatch+20-soft-multiple",
    "cartpole-mismatch-20-soft-single",
    "cartpole-mismatch-20-soft-multiple",
    "cartpole-nonfinite-soft-single",
    "cartpole-nonfinite-soft-multiple",
    "hexacopter-impulse-dummy-single",
    "hexacopter-impulse-dummy-multiple",
    "hexacopter-mismatch+20-dummy-single",
    "hexacopter-waypoints-dummy-single",
    "hexacopter-waypoints-dummy-multiple",
    "hexacopter-mismatch+20-dummy-multiple",
    "hexacopter-mismatch-20-dummy-single",
    "hexacopter-mismatch-20-dummy-multiple",
    "hexacopter-nonfinite-dummy-single",
    "hexacopter-nonfinite-dummy-multiple",
    "hexacopter-waypoints-barrier-single",
    "hexacopter-waypoints-barrier-multiple",
    "hexacopter-impulse-barrier-single",
    "hexacopter-impulse-barrier-multiple",
    "hexacopter-mismatch+20-barrier-single",
    "hexacopter-mismatch+20-barrier-multiple",
    "hexacopter-mismatch-20-barrier-single",
    "hexacopter-mismatch-20-barrier-multiple",
    "hexacopter-nonfinite-barrier-single",
    "hexacopter-nonfinite-barrier-multiple",
    "hexacopter-waypoints-relaxed-single",
    "hexacopter-waypoints-relaxed-multiple",
    "hexacopter-impulse-relaxed-single",
    "hexacopter-impulse-relaxed-multiple",
    "hexacopter-mismatch+20-relaxed-single",
    "hexacopter-mismatch+20-relaxed-multiple",
    "hexacopter-mismatch-20-relaxed-single",
    "hexacopter-mismatch-20-relaxed-multiple",
    "hexacopter-nonfinite-relaxed-single",
    "hexacopter-nonfinite-relaxed-multiple",
    "hexacopter-waypoints-semismooth-single",
    "hexacopter-waypoints-semismooth-multiple",
    "hexacopter-impulse-semismooth-single",
    "hexacopter-impulse-semismooth-multiple",
    "hexacopter-mismatch+20-semismooth-single",
    "hexacopter-mismatch+20-semismooth-multiple",
    "hexacopter-mismatch-20-semismooth-single",
    "hexacopter-mismatch-20-semismooth-multiple",
    "hexacopter-nonfinite-semismooth-single",
    "hexacopter-nonfinite-semismooth-multiple",
    "hexacopter-waypoints-soft-single",
    "hexacopter-waypoints-soft-multiple",
    "hexacopter-impulse-soft-single",
    "hexacopter-impulse-soft-multiple",
    "hexacopter-mismatch+20-soft-single",
    "hexacopter-mismatch+20-soft-multiple",
    "hexacopter-mismatch-20-soft-single",
    "hexacopter-mismatch-20-soft-multiple",
    "hexacopter-nonfinite-soft-single",
    "hexacopter-nonfinite-soft-multiple",
    "cartpole-setpoint-dummy-multiple-closed",
    "cartpole-mismatch+20-dummy-multiple-closed",
    "cartpole-mismatch-20-dummy-multiple-closed",
    "cartpole-nonfinite-dummy-multiple-closed",
    "hexacopter-waypoints-dummy-multiple-closed",
    "hexacopter-impulse-dummy-multiple-closed",
    "hexacopter-mismatch+20-dummy-multiple-closed",
    "hexacopter-mismatch-20-dummy-multiple-closed",
    "hexacopter-nonfinite-dummy-multiple-closed",
    "flagship-torque-impulse-barrier-single",
    "flagship-torque-impulse-barrier-multiple",
    "flagship-torque-impulse-relaxed-single",
    "flagship-torque-impulse-relaxed-multiple",
    "cartpole-impulse-dummy-single",
    "cartpole-impulse-dummy-multiple",
    "cartpole-impulse-dummy-multiple-closed",
    "cartpole-impulse-soft-single",
    "flagship-torque-impulse-dummy-single",
    "flagship-torque-impulse-dummy-multiple-closed",
];

/// The runs that still fail more than 5 updates in a row; every other run, listed in
/// [`RECOVERING`] or not, fails at most 5 in a row. (None since the applied input is filtered,
/// `Solver::safe_input`: before, the flagship's plant left its gain barriers' domain after the
/// impulse, where no update or reset could start.)
const FAILING_IN_A_ROW: &[&str] = &[];

#[test]
fn the_stress_suite_meets_its_criteria_where_listed() {
    let outcomes = suite(&MODELS);
    assert_eq!(
        outcomes.len(),
        2 * 5 * 5 * 2 + 2 * 3 + 5 + 5 + 1,
        "every model × scenario × method × solver, and the dummy-bounded runs in multiple \
         shooting with closed-form dummies"
    );
    let mut newly = Vec::new();
    for o in &outcomes {
        let label = o.label();
        let v = o
            .verdict
            .as_ref()
            .unwrap_or_else(|| panic!("{label} did not start: {:?}", o.trace.as_ref().err()));
        assert_eq!(
            v.input_violation, 0.0,
            "{label}: an applied input left its box"
        );
        if !FAILING_IN_A_ROW.contains(&label.as_str()) {
            assert!(
                v.longest_failure <= 5,
                "{label}: {} failed updates in a row",
                v.longest_failure
            );
        }
        let listed = RECOVERING.contains(&label.as_str());
        if listed {
            assert!(v.holds(), "{label}: {v:?}");
        } else if v.holds() {
            newly.push(label);
        }
    }
    assert!(
        newly.is_empty(),
        "these runs now meet every criterion, list them: {newly:?}"
    );
}
