//! The stress suite: closed loops that lose tracking on purpose (an unshaped setpoint step, an
//! impulse on the state, a plant whose parameters are ±20 % from the model's, one non-finite
//! measurement, a torque impulse on the flagship) under every way of imposing the bounds, in both
//! solvers, with bounded recovery on, dummy inputs preconditioned, the applied input through the
//! safety filter (`Solver::safe_input`), and the application's one-call reset where an update has
//! lost track for good ([`RESET`]). The `stress` example and `tests/stress.rs` run the same
//! code; [`Verdict`] says whether a run met the acceptance criteria.

pub mod models;

use cgmres::sim::{simulate_measured, ClosedLoop, Log, OnFailure, Reset};
use cgmres::{
    Dummies, HeldInput, Horizon, InitSettings, MultipleShooting, Ocp, Prediction, Recovery,
    Settings, SingleShooting, Solver,
};

use crate::haptic::model::{
    Cooperation, HapticBarrier, HapticModel, HapticRelaxed, HapticSlack, Mode,
};
use models::*;

pub use models::{Bounding, StressModel};

/// A fault or a command at a given time.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The setpoint moves at once (through `ocp_mut`, unshaped).
    Setpoint(Vec<f64>),
    /// The plant's state jumps: `x[index] += delta` (an impulse of force or torque).
    Impulse {
        /// The state that jumps.
        index: usize,
        /// By how much.
        delta: f64,
    },
    /// One measurement is NaN (the plant is unaffected); the application holds its last input.
    NonFinite,
}

/// A closed loop with events.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// A file-friendly name.
    pub name: &'static str,
    /// Simulated time (s).
    pub duration: f64,
    /// The plant's physical parameters are the model's times this (1 for a perfect model).
    pub plant_scale: f64,
    /// The events, in time order, each at least 0.3 s after the start and 0.3 s apart.
    pub events: Vec<(f64, Event)>,
}

/// How long after an event the delivered solution's ‖F‖ must be back (s).
pub const WINDOW: f64 = 0.2;
/// How many failed updates in a row a fault may cause.
pub const MAX_FAILURES: usize = 5;

/// Where an update fails (on a finite measurement) or leaves ‖F‖ after recovery above this
/// (a million times the recovery threshold), it has lost track beyond what its budget can pull
/// back: the application re-initialises the solver by the zero-horizon solution at the measured
/// state and updates again (`sim::Reset`, the one-call reset of `Solver::init_zero_horizon`;
/// its cost is in BENCHMARKS.md, "Initialisation").
pub const RESET: f64 = 1e3;

/// How a run met the acceptance criteria.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// Largest distance of an applied input outside its box (0 when inside).
    pub input_violation: f64,
    /// Largest distance of a plant state outside a bound the method holds hard (barrier and
    /// relaxed barrier; 0 when inside or when the method holds none).
    pub state_violation: f64,
    /// Failed updates.
    pub failures: usize,
    /// The longest run of failed updates in a row.
    pub longest_failure: usize,
    /// Per event: how ‖F‖ came back.
    pub events: Vec<Recovered>,
    /// Whether the plant's state stayed finite and the run reached its end.
    pub completed: bool,
    /// The largest recovery spend of an update.
    pub recovery_peak: usize,
    /// How many samples the application re-initialised the solver (see [`RESET`]).
    pub resets: usize,
    /// How many samples the safety filter moved the applied input.
    pub moves: usize,
}

/// How the delivered solution's ‖F‖ ([`Log::delivered`]) came back after one event.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovered {
    /// When the event happened.
    pub time: f64,
    /// The largest ‖F‖ in the 0.1 s before it.
    pub before: f64,
    /// The level to come back to: max(2·before, 1e-3).
    pub target: f64,
    /// The largest ‖F‖ after it (until the next event or the end).
    pub peak: f64,
    /// How long after the event ‖F‖ was at or below the target for good (until the next event or
    /// the end), if it was.
    pub back_after: Option<f64>,
}

impl Verdict {
    /// Whether every acceptance criterion holds.
    pub fn holds(&self) -> bool {
        self.completed
            && self.input_violation == 0.0
            && self.state_violation == 0.0
            && self.longest_failure <= MAX_FAILURES
            && self
                .events
                .iter()
                .all(|e| e.back_after.is_some_and(|d| d <= WINDOW + 1e-9))
    }
}

/// The run's settings beside the solver's: the plant's integration and the initial guess.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The plant's initial state.
    pub x0: Vec<f64>,
    /// Every stage's inputs for the initialiser.
    pub guess: Vec<f64>,
    /// RK4 steps of the plant per sample.
    pub plant_substeps: usize,
    /// Whether the plant receives the input the update started from (the flagship's
    /// convention) rather than the one it produced: the tuned runs' prediction assumes it, and
    /// the plant receives what the prediction assumes (`Solver::applied_input`).
    pub apply_current: bool,
}

/// The bounded recovery of the cart-pole's and hexacopter's stress runs: above ‖F‖ = 1e-3, at
/// most 50 residual evaluations per update, 40 GMRES iterations per Newton direction. With their
/// 1 ms sample and N = 50 (F about 1.8 and 4.5 µs, `cargo bench --bench update` on 2026-12-20),
/// the budget is about 9 % and 23 % of the sample.
pub const RECOVERY: Recovery = Recovery {
    threshold: 1e-3,
    budget: cgmres::Budget::Evaluations(50),
    krylov: 40,
    follow_path: true,
};

/// The flagship's: [`RECOVERY`] with a larger budget and Newton directions solved in full. Its
/// sample is 10 ms and its F (N = 10, RK4 with two sub-steps) about 4.6 µs, so 400 evaluations
/// are about 18 % of the sample; with its gain bounds as dummy inputs it has 60 unknowns (10
/// stages of two gain rates, two dummy inputs and two multipliers), so 60 GMRES iterations solve
/// a direction exactly. With 200 or 300 evaluations the dummy-bounded torque impulse in multiple
/// shooting comes back in 0.29–0.31 s, with 600 the barrier-bounded one in single shooting in
/// 0.41 s; with 400 every run within 200 ms.
pub const FLAGSHIP_RECOVERY: Recovery = Recovery {
    budget: cgmres::Budget::Evaluations(400),
    krylov: 60,
    ..RECOVERY
};

/// The prediction of the next state every stress run uses: RK4 over the sample, holding the
/// input the plant receives (the updated one, projected, unless the setup applies the current
/// one).
pub fn prediction(setup: &Setup) -> Prediction {
    Prediction::holding(if setup.apply_current {
        HeldInput::Current
    } else {
        HeldInput::Updated
    })
}

/// Runs `scenario` with `solver` (not yet initialised; it is initialised by dense Newton at
/// (0, x0)) against a plant that starts as a copy of the model, through `sim`: the events in
/// the hook (a setpoint through `ocp_mut`, an impulse on the plant) and the measurement (a NaN
/// sample), the last input held after a failed update, the safety filter on, and the reset
/// above [`RESET`].
pub fn run<S>(mut solver: S, setup: &Setup, scenario: &Scenario) -> Result<Log, cgmres::Error>
where
    S: Solver,
    S::Problem: StressModel,
{
    let init = InitSettings {
        tolerance: 1e-10,
        ..InitSettings::default()
    };
    solver.init_dense_newton(0.0, &setup.x0, &setup.guess, &init)?;
    let mut plant = solver.ocp().clone();
    plant.scale_parameters(scenario.plant_scale);
    let dt = solver.settings().sampling_time;
    let config = ClosedLoop {
        duration: scenario.duration,
        plant_substeps: setup.plant_substeps,
        on_failure: OnFailure::Hold,
        safety_filter: true,
        reset: Some(Reset {
            above: RESET,
            guess: setup.guess.clone(),
            init,
        }),
    };
    let mut w = vec![0.0; plant.dims().nw];
    let f = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| {
        plant.signals(t, &mut w);
        plant.f(t, x, u, &w, dx);
    };
    let at = |t: f64| {
        scenario
            .events
            .iter()
            .filter(move |(te, _)| (te - t).abs() < 0.5 * dt)
            .map(|(_, event)| event)
    };
    let hook = |t: f64, x: &mut [f64], solver: &mut S| {
        for event in at(t) {
            match event {
                Event::Setpoint(p) => solver.ocp_mut().set_setpoint(p),
                Event::Impulse { index, delta } => x[*index] += delta,
                Event::NonFinite => {}
            }
        }
    };
    let measure = |t: f64, x: &[f64], y: &mut [f64]| {
        y.copy_from_slice(x);
        if at(t).any(|e| *e == Event::NonFinite) {
            y.fill(f64::NAN);
        }
    };
    Ok(simulate_measured(
        &mut solver,
        f,
        0.0,
        &setup.x0,
        &config,
        hook,
        measure,
    ))
}

/// Judges the log of `scenario` run on a problem like `model`.
pub fn judge<O: StressModel>(model: &O, scenario: &Scenario, trace: &Log) -> Verdict {
    let n = trace.t.len();
    let mut input_violation = 0.0f64;
    for k in 0..n {
        for (j, &v) in trace.u[k * trace.nu..(k + 1) * trace.nu].iter().enumerate() {
            let (lo, hi) = model.input_bounds(j);
            input_violation = input_violation.max(lo - v).max(v - hi);
        }
    }
    let mut state_violation = 0.0f64;
    if O::BOUNDING.holds_states() {
        for k in 0..n {
            let x = &trace.x[k * trace.nx..(k + 1) * trace.nx];
            for &(i, lo, hi) in &model.state_bounds() {
                state_violation = state_violation.max(lo - x[i]).max(x[i] - hi);
            }
        }
    }
    let (mut failures, mut longest, mut streak) = (0, 0, 0);
    for e in &trace.error {
        if e.is_nan() {
            failures += 1;
            streak += 1;
            longest = longest.max(streak);
        } else {
            streak = 0;
        }
    }
    let events = scenario
        .events
        .iter()
        .enumerate()
        .map(|(j, (te, _))| {
            let end = scenario
                .events
                .get(j + 1)
                .map_or(f64::INFINITY, |(next, _)| *next);
            let before = (0..n)
                .filter(|&k| trace.t[k] < te - 1e-9 && trace.t[k] >= te - 0.1)
                .map(|k| trace.delivered(k))
                .filter(|e| !e.is_nan())
                .fold(0.0, f64::max);
            let target = (2.0 * before).max(1e-3);
            let after: Vec<usize> = (0..n)
                .filter(|&k| trace.t[k] >= te - 1e-9 && trace.t[k] < end - 1e-9)
                .collect();
            let peak = after
                .iter()
                .map(|&k| trace.delivered(k))
                .filter(|e| !e.is_nan())
                .fold(0.0, f64::max);
            // The last sample above the target (a failed update counts as above, and so does one
            // whose solution is for a state short of the measured one).
            let last_above = after
                .iter()
                .rev()
                .find(|&&k| {
                    let e = trace.delivered(k);
                    e.is_nan() || e > target || trace.state_fraction[k] < 1.0
                })
                .copied();
            let back_after = match last_above {
                None => Some(0.0),
                Some(k) if Some(&k) == after.last() => None,
                Some(k) => Some(trace.t[k + 1] - te),
            };
            Recovered {
                time: *te,
                before,
                target,
                peak,
                back_after,
            }
        })
        .collect();
    Verdict {
        input_violation,
        state_violation,
        failures,
        longest_failure: longest,
        events,
        completed: trace.diverged.is_none(),
        recovery_peak: trace
            .recovery_evaluations
            .iter()
            .copied()
            .max()
            .unwrap_or(0),
        resets: trace.reset.iter().filter(|r| **r).count(),
        moves: trace.moved_inputs(),
    }
}

/// The cart-pole's scenarios, from upright at rest at y = 0: cart position steps of 1 m (out and
/// back), a push on the pole (θ̇ += 1 rad/s), a step with the plant's masses and length
/// ±20 % from the model's, one NaN measurement.
pub fn cartpole_scenarios() -> Vec<Scenario> {
    let step = |y: f64| Event::Setpoint(vec![y]);
    vec![
        Scenario {
            name: "setpoint",
            duration: 3.5,
            plant_scale: 1.0,
            events: vec![(0.5, step(1.0)), (2.0, step(0.0))],
        },
        Scenario {
            name: "impulse",
            duration: 2.0,
            plant_scale: 1.0,
            events: vec![(
                0.5,
                Event::Impulse {
                    index: 3,
                    delta: 1.0,
                },
            )],
        },
        Scenario {
            name: "mismatch+20",
            duration: 2.5,
            plant_scale: 1.2,
            events: vec![(1.0, step(1.0))],
        },
        Scenario {
            name: "mismatch-20",
            duration: 2.5,
            plant_scale: 0.8,
            events: vec![(1.0, step(1.0))],
        },
        Scenario {
            name: "nonfinite",
            duration: 1.5,
            plant_scale: 1.0,
            events: vec![(0.5, Event::NonFinite)],
        },
    ]
}

/// The hexacopter's scenarios, from hover at (0, 0, 5): waypoints 2 m apart, a roll-rate
/// impulse (φ̇ += 1 rad/s), a waypoint with the plant's mass, arm and inertias
/// ±20 % from the model's, one
/// NaN measurement.
pub fn hexacopter_scenarios() -> Vec<Scenario> {
    let to = |x: f64, y: f64| Event::Setpoint(vec![x, y, 5.0]);
    vec![
        Scenario {
            name: "waypoints",
            duration: 4.5,
            plant_scale: 1.0,
            events: vec![(0.5, to(2.0, 0.0)), (2.5, to(2.0, 2.0))],
        },
        Scenario {
            name: "impulse",
            duration: 2.0,
            plant_scale: 1.0,
            events: vec![(
                0.5,
                Event::Impulse {
                    index: 9,
                    delta: 1.0,
                },
            )],
        },
        Scenario {
            name: "mismatch+20",
            duration: 3.0,
            plant_scale: 1.2,
            events: vec![(1.0, to(2.0, 0.0))],
        },
        Scenario {
            name: "mismatch-20",
            duration: 3.0,
            plant_scale: 0.8,
            events: vec![(1.0, to(2.0, 0.0))],
        },
        Scenario {
            name: "nonfinite",
            duration: 1.5,
            plant_scale: 1.0,
            events: vec![(0.5, Event::NonFinite)],
        },
    ]
}

/// The flagship's scenario: uncooperative active safety with a driver-torque impulse of
/// 0.1 N·m·s on the wheel at 5 s (10 N·m for 10 ms: θ̇_SW jumps by 0.1/(J_SW + J_H) ≈ 9.1
/// rad/s).
pub fn flagship_scenarios() -> Vec<Scenario> {
    vec![Scenario {
        name: "torque-impulse",
        duration: 7.0,
        plant_scale: 1.0,
        events: vec![(
            5.0,
            Event::Impulse {
                index: 1,
                delta: 0.1 / 0.011,
            },
        )],
    }]
}

/// Which solver a run used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shooting {
    /// [`SingleShooting`].
    Single,
    /// [`MultipleShooting`] (dummies as unknowns, its default).
    Multiple,
    /// [`MultipleShooting`] with its dummy inputs in closed form ([`Dummies::ClosedForm`]):
    /// GMRES sees only the inputs. Run for dummy-bounded problems only (elsewhere it is
    /// [`Multiple`](Shooting::Multiple)).
    MultipleClosed,
}

impl Shooting {
    /// Both solvers, at their defaults.
    pub const BOTH: [Shooting; 2] = [Shooting::Single, Shooting::Multiple];

    /// A short name.
    pub fn name(self) -> &'static str {
        match self {
            Shooting::Single => "single",
            Shooting::Multiple => "multiple",
            Shooting::MultipleClosed => "multiple-closed",
        }
    }

    /// The solvers a problem bounded by `bounding` runs in: both, and with dummy inputs
    /// multiple shooting with them in closed form too.
    pub fn for_bounding(bounding: Bounding) -> &'static [Shooting] {
        match bounding {
            Bounding::Dummy => &[
                Shooting::Single,
                Shooting::Multiple,
                Shooting::MultipleClosed,
            ],
            _ => &Shooting::BOTH,
        }
    }
}

/// One run of the suite.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The problem.
    pub model: &'static str,
    /// How its bounds are imposed.
    pub bounding: Bounding,
    /// The solver.
    pub shooting: Shooting,
    /// The scenario.
    pub scenario: Scenario,
    /// The record (or why the run could not start).
    pub trace: Result<Log, cgmres::Error>,
    /// The judgement (None when the run could not start).
    pub verdict: Option<Verdict>,
}

impl Outcome {
    /// A file-friendly name: model-scenario-bounding-shooting.
    pub fn label(&self) -> String {
        format!(
            "{}-{}-{}-{}",
            self.model,
            self.scenario.name,
            self.bounding.name(),
            self.shooting.name()
        )
    }

    /// Whether every acceptance criterion holds.
    pub fn holds(&self) -> bool {
        self.verdict.as_ref().is_some_and(Verdict::holds)
    }
}

/// How the suite's runs are configured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tuning {
    /// Each problem's settings as tuned for it: recovery with a budget sized to its sample,
    /// dummy inputs preconditioned, the prediction of the input the plant receives.
    Tuned,
    /// Only each problem's sampling time, stages, horizon and kmax set, everything else
    /// `Settings::default()`, as a new user starts (the plant receives the input the default
    /// prediction assumes, as in every run).
    Defaults,
    /// [`Tuning::Tuned`] with recovery off (`Recovery::OFF`): what recovery is measured against.
    TunedWithoutRecovery,
    /// [`Tuning::Defaults`] with recovery off (`Recovery::OFF`).
    DefaultsWithoutRecovery,
    /// [`Tuning::Defaults`] with the dummy rows never preconditioned
    /// (`Settings::precondition_dummies: Some(false)`; the default preconditions RK4 stages).
    DefaultsUnpreconditioned,
}

fn run_both<O: StressModel>(
    model: O,
    settings: Settings,
    setup: &Setup,
    scenarios: &[Scenario],
    (tuning, out): (Tuning, &mut Vec<Outcome>),
) {
    let (settings, setup) = match tuning {
        // The delivered solution's error is the error after where the plant receives the
        // updated input; dummy inputs as unknowns are preconditioned
        // (`Settings::precondition_dummies`).
        Tuning::Tuned | Tuning::TunedWithoutRecovery => (
            Settings {
                recovery: if tuning == Tuning::Tuned {
                    settings.recovery
                } else {
                    Recovery::OFF
                },
                prediction: prediction(setup),
                measure_error_after: settings.measure_error_after || !setup.apply_current,
                precondition_dummies: Some(true),
                ..settings
            },
            setup.clone(),
        ),
        Tuning::Defaults | Tuning::DefaultsWithoutRecovery | Tuning::DefaultsUnpreconditioned => {
            let defaults = Settings {
                sampling_time: settings.sampling_time,
                stages: settings.stages,
                horizon: settings.horizon,
                kmax: settings.kmax,
                ..Settings::default()
            };
            let defaults = match tuning {
                Tuning::DefaultsWithoutRecovery => Settings {
                    recovery: Recovery::OFF,
                    ..defaults
                },
                Tuning::DefaultsUnpreconditioned => Settings {
                    precondition_dummies: Some(false),
                    ..defaults
                },
                _ => defaults,
            };
            (defaults, setup.clone())
        }
    };
    let setup = &setup;
    for scenario in scenarios {
        for &shooting in Shooting::for_bounding(O::BOUNDING) {
            let trace = match shooting {
                Shooting::Single => SingleShooting::new(model.clone(), settings)
                    .and_then(|s| run(s, setup, scenario)),
                Shooting::Multiple => MultipleShooting::new(model.clone(), settings)
                    .and_then(|s| run(s, setup, scenario)),
                Shooting::MultipleClosed => MultipleShooting::new(model.clone(), settings)
                    .and_then(|mut s| {
                        s.set_dummies(Dummies::ClosedForm);
                        run(s, setup, scenario)
                    }),
            };
            let verdict = trace.as_ref().ok().map(|t| judge(&model, scenario, t));
            out.push(Outcome {
                model: O::NAME,
                bounding: O::BOUNDING,
                shooting,
                scenario: scenario.clone(),
                trace,
                verdict,
            });
        }
    }
}

/// The cart-pole's settings: T = 1 s, N = 50, kmax = 10, recovery on.
pub fn cartpole_settings() -> Settings {
    Settings {
        kmax: 10,
        stages: 50,
        horizon: Horizon::fixed(1.0),
        recovery: RECOVERY,
        ..Settings::default()
    }
}

/// The hexacopter's settings: T = 1 s, N = 50, kmax = 5, recovery on.
pub fn hexacopter_settings() -> Settings {
    Settings {
        kmax: 5,
        stages: 50,
        horizon: Horizon::fixed(1.0),
        recovery: RECOVERY,
        ..Settings::default()
    }
}

/// The cart-pole under every bounding, both solvers, every scenario.
pub fn cartpole_suite(tuning: Tuning, out: &mut Vec<Outcome>) {
    let setup = Setup {
        x0: vec![0.0, std::f64::consts::PI, 0.0, 0.0],
        guess: vec![0.0],
        plant_substeps: 10,
        apply_current: false,
    };
    let (s, sc) = (cartpole_settings(), cartpole_scenarios());
    run_both(CartPoleDummy::default(), s, &setup, &sc, (tuning, out));
    run_both(CartPoleBarrier::default(), s, &setup, &sc, (tuning, out));
    run_both(CartPoleRelaxed::default(), s, &setup, &sc, (tuning, out));
    run_both(CartPoleSemiSmooth::default(), s, &setup, &sc, (tuning, out));
    run_both(CartPoleSoft::default(), s, &setup, &sc, (tuning, out));
}

/// The hexacopter under every bounding, both solvers, every scenario.
pub fn hexacopter_suite(tuning: Tuning, out: &mut Vec<Outcome>) {
    let h = HexacopterDummy::default();
    let mut x0 = vec![0.0; 12];
    x0[2] = 5.0;
    let setup = Setup {
        x0,
        guess: vec![h.m * h.g / 6.0; 6],
        plant_substeps: 10,
        apply_current: false,
    };
    let (s, sc) = (hexacopter_settings(), hexacopter_scenarios());
    run_both(HexacopterDummy::default(), s, &setup, &sc, (tuning, out));
    run_both(HexacopterBarrier::default(), s, &setup, &sc, (tuning, out));
    run_both(HexacopterRelaxed::default(), s, &setup, &sc, (tuning, out));
    run_both(
        HexacopterSemiSmooth::default(),
        s,
        &setup,
        &sc,
        (tuning, out),
    );
    run_both(HexacopterSoft::default(), s, &setup, &sc, (tuning, out));
}

/// The flagship (uncooperative active safety) with its gain bounds as dummy inputs, barriers
/// and relaxed barriers, both solvers, at the flagship's own settings with recovery on.
pub fn flagship_suite(tuning: Tuning, out: &mut Vec<Outcome>) {
    let ctl = crate::haptic::scenario::Controller::default();
    let settings = Settings {
        recovery: FLAGSHIP_RECOVERY,
        ..ctl.settings()
    };
    let z = Mode::ActiveSafety.driver_gains();
    let setup = Setup {
        x0: vec![0.0, 0.0, 0.0, 0.0, z[0], z[1], z[0], z[1]],
        guess: vec![0.0, 0.0],
        plant_substeps: ctl.plant_substeps,
        apply_current: true,
    };
    fn prepare<M: HapticModel>(mut m: M, ctl: &crate::haptic::scenario::Controller) -> M {
        m.set_mode(Mode::ActiveSafety, Cooperation::Uncooperative);
        m.set_adaptive(true);
        m.set_stage_length(ctl.horizon / ctl.stages as f64);
        m
    }
    let sc = flagship_scenarios();
    run_both(
        prepare(HapticSlack::new(), &ctl),
        settings,
        &setup,
        &sc,
        (tuning, out),
    );
    run_both(
        prepare(HapticBarrier::new(), &ctl),
        settings,
        &setup,
        &sc,
        (tuning, out),
    );
    run_both(
        prepare(HapticRelaxed::new(), &ctl),
        settings,
        &setup,
        &sc,
        (tuning, out),
    );
}

/// The problems of the suite.
pub const MODELS: [&str; 3] = ["cartpole", "hexacopter", "flagship"];

/// Every run of the suite on the named problems (of [`MODELS`]), as tuned.
pub fn suite(models: &[&str]) -> Vec<Outcome> {
    suite_with(models, Tuning::Tuned)
}

/// Every run of the suite on the named problems (of [`MODELS`]), configured by `tuning`.
pub fn suite_with(models: &[&str], tuning: Tuning) -> Vec<Outcome> {
    let mut out = Vec::new();
    for m in models {
        match *m {
            "cartpole" => cartpole_suite(tuning, &mut out),
            "hexacopter" => hexacopter_suite(tuning, &mut out),
            "flagship" => flagship_suite(tuning, &mut out),
            _ => {}
        }
    }
    out
}
