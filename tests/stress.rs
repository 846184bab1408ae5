//! The stress suite's acceptance criteria, for every run: the applied inputs (projected, then
//! through the safety filter) in their boxes, barrier- and relaxed-bounded states within their
//! bounds, no more than 5 failed updates in a row, the plant finite to the end, and the
//! delivered solution's ‖F‖ back within max(2× its level before each event, 1e-3) within
//! 200 ms (see the summary of `--example stress`).

use cgmres_examples::stress::{suite, suite_with, Outcome, Recovered, Tuning, MODELS};
use std::sync::OnceLock;

/// The tuned suite, run once for the tests that read it.
fn tuned() -> &'static [Outcome] {
    static TUNED: OnceLock<Vec<Outcome>> = OnceLock::new();
    TUNED.get_or_init(|| suite(&MODELS))
}

#[test]
fn every_stress_run_meets_its_criteria() {
    let outcomes = tuned();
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

/// The suite at defaults (`Tuning::Defaults`), run once for the tests that read it.
fn defaults() -> &'static [Outcome] {
    static DEFAULTS: OnceLock<Vec<Outcome>> = OnceLock::new();
    DEFAULTS.get_or_init(|| suite_with(&MODELS, Tuning::Defaults))
}

/// The suite at defaults with recovery off (`Tuning::DefaultsWithoutRecovery`), run once.
fn defaults_without_recovery() -> &'static [Outcome] {
    static OFF: OnceLock<Vec<Outcome>> = OnceLock::new();
    OFF.get_or_init(|| suite_with(&MODELS, Tuning::DefaultsWithoutRecovery))
}

/// Whether a run kept its plant: finite to the end, the applied inputs in their boxes, at most 5
/// failed updates in a row.
fn kept(o: &Outcome) -> bool {
    o.verdict
        .as_ref()
        .is_some_and(|v| v.completed && v.input_violation == 0.0 && v.longest_failure <= 5)
}

/// The runs that the default's preconditioning of the dummy rows with RK4 stages brings back
/// within 200 ms: the flagship's torque impulse with dummy-input bounds, in single shooting
/// and in multiple shooting with the dummies as unknowns. Unpreconditioned, both track at ‖F‖
/// near the recovery threshold before the impulse, the corrector or recovery spending the
/// budget at most updates, and are back in 1.92 s and 0.99 s.
const PRECONDITIONED_BY_DEFAULT: [&str; 2] = [
    "flagship-torque-impulse-dummy-single",
    "flagship-torque-impulse-dummy-multiple",
];

/// The suite again with only each problem's sampling time, stages, horizon and kmax set
/// (`Tuning::Defaults`), as a new user starts: every run keeps its plant and meets every
/// criterion (117 of 117), and no run is worse than at defaults with recovery off (where one flagship run loses its plant: the barrier-bounded
/// torque impulse in single shooting fails 197 updates in a row). The flagship, whose 426 rad/s torque-sensor mode explicit Euler
/// cannot integrate over 10 ms stages, runs RK4 with two sub-steps there, its own settings'
/// choice, by the default `Integrator::Auto`, and ζ = 1/Δt by default.
#[test]
fn default_settings_keep_every_plant_and_bring_back_every_run() {
    let outcomes = defaults();
    assert_eq!(outcomes.len(), 117);
    let mut wrong = worse_than(outcomes, defaults_without_recovery());
    for o in outcomes {
        let label = o.label();
        if !kept(o) {
            wrong.push(format!("{label} lost its plant: {:?}", o.verdict));
        } else if !o.holds() {
            wrong.push(format!("{label} misses a criterion: {:?}", o.verdict));
        }
    }
    assert!(wrong.is_empty(), "at defaults:\n{}", wrong.join("\n"));
}

/// What the default's preconditioning of RK4 stages does (`Settings::precondition_dummies`,
/// as its doc says): with the dummy rows never preconditioned, the runs of
/// [`PRECONDITIONED_BY_DEFAULT`] keep their plant but miss their return, and every other
/// flagship run still meets every criterion.
#[test]
fn without_the_default_preconditioning_two_flagship_runs_miss_their_return() {
    let outcomes = suite_with(&["flagship"], Tuning::DefaultsUnpreconditioned);
    for o in &outcomes {
        let slow = PRECONDITIONED_BY_DEFAULT.contains(&o.label().as_str());
        assert!(kept(o), "{}: {:?}", o.label(), o.verdict);
        assert_eq!(o.holds(), !slow, "{}: {:?}", o.label(), o.verdict);
    }
    assert!(PRECONDITIONED_BY_DEFAULT
        .iter()
        .all(|slow| outcomes.iter().any(|o| o.label() == *slow)));
}

/// What makes a run with recovery worse than the same run without (`off`): the plant lost only
/// with recovery, a criterion missed only with it (unless the run without it was, before an
/// event, already above the peak of the run with it: its criterion, relative to that level,
/// then holds without tracking), or after an event both a higher peak of the delivered ‖F‖ and
/// a later return.
fn worse_than(on: &[Outcome], off: &[Outcome]) -> Vec<String> {
    assert_eq!(on.len(), off.len());
    let mut worse = Vec::new();
    for (a, b) in on.iter().zip(off) {
        assert_eq!(a.label(), b.label());
        if kept(b) && !kept(a) {
            worse.push(format!(
                "{}: the plant is lost only with recovery",
                a.label()
            ));
        }
        let (Some(va), Some(vb)) = (&a.verdict, &b.verdict) else {
            continue;
        };
        // A run without recovery that was already above the peak of the run with it before an
        // event meets its return criterion (relative to its own level) without tracking.
        let untracked = va
            .events
            .iter()
            .zip(&vb.events)
            .any(|(ea, eb)| eb.before > ea.peak);
        if b.holds() && !a.holds() && !untracked {
            worse.push(format!(
                "{}: misses a criterion only with recovery",
                a.label()
            ));
        }
        let back = |e: &Recovered| e.back_after.unwrap_or(f64::INFINITY);
        for (ea, eb) in va.events.iter().zip(&vb.events) {
            let higher = ea.peak > eb.peak * (1.0 + 1e-9);
            let later = back(ea) > back(eb) + 1e-9;
            if higher && later {
                worse.push(format!(
                    "{} at {} s: peak {:.3e} against {:.3e}, back after {:?} against {:?}",
                    a.label(),
                    ea.time,
                    ea.peak,
                    eb.peak,
                    ea.back_after,
                    eb.back_after
                ));
            }
        }
    }
    worse
}

/// Every tuned run again with recovery off (`Tuning::TunedWithoutRecovery`): recovery is never
/// worse than none. Where the run without it keeps its plant, so does the run with it; where it
/// meets every criterion, so does the run with it; and after each event the run with recovery is
/// not worse in both the peak of the delivered ‖F‖ and the time it takes to come back at once.
/// Two runs trade one for the other: the pushed cart-pole with semi-smooth bounds in single
/// shooting peaks lower (176 against 664) and is back 4 ms later (11 against 7 ms); the
/// flagship's torque impulse with closed-form dummies peaks 8 % higher and is back in 0.12 s
/// against 0.61 s (which misses the 200 ms criterion).
#[test]
fn recovery_is_never_worse_than_none() {
    let off = suite_with(&MODELS, Tuning::TunedWithoutRecovery);
    let worse = worse_than(tuned(), &off);
    assert!(
        worse.is_empty(),
        "recovery made runs worse:\n{}",
        worse.join("\n")
    );
}
