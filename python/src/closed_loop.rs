//! Closed loops in Rust: `cgmres.simulate` (one solver, its plant a run-time model or a Python
//! function) and `cgmres.sweep` (many runs of one model on every core, each described by plain
//! data), both through `cgmres::sim::simulate_measured`.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::Mutex;
use std::time::Duration;

use cgmres::runtime::{Model, ParameterValue, SolverKind};
use cgmres::sim::{simulate_measured, ClosedLoop, Log, OnFailure};
use cgmres::{InitSettings, MultipleShooting, Ocp, Settings, SingleShooting, Solver};
use numpy::PyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use pyo3::IntoPyObjectExt;
use rayon::prelude::*;
use serde::Deserialize;
use serde_json::Value;

use crate::convert::{
    array1, array2, expect_len, from_value, kind, lock, model_error, to_json, values,
};
use crate::model::{rate, PyModel};
use crate::solver::{init, Init};

/// What a failed update does to the run (`cgmres::sim::OnFailure`).
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Failure {
    #[default]
    Stop,
    Hold,
}

/// A parameter change at a time: `(time, name, value)`, applied to the controller's model at
/// the first sample at or after `time`.
#[derive(Debug, Clone, Deserialize)]
struct Event(f64, String, ParameterValue);

fn ten() -> usize {
    10
}

/// How a closed loop runs, after the solver is initialised.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct LoopSpec {
    /// The time of the first sample.
    #[serde(default)]
    t0: f64,
    /// Simulated time after t0, s.
    duration: f64,
    /// The plant's RK4 steps per sample.
    #[serde(default = "ten")]
    plant_substeps: usize,
    #[serde(default)]
    on_failure: Failure,
    /// Whether the applied input goes through the safety filter.
    #[serde(default)]
    safety_filter: bool,
    /// Parameter changes of the controller's model.
    #[serde(default)]
    events: Vec<Event>,
    /// Parameters of the plant that differ from the controller's model (model mismatch).
    #[serde(default)]
    plant_parameters: BTreeMap<String, ParameterValue>,
}

/// How a run of a sweep builds and starts its solver.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct CaseHead {
    #[serde(default)]
    solver: SolverKind,
    #[serde(default)]
    settings: Settings,
    /// The controller model's parameters (over the sweep model's own values).
    #[serde(default)]
    parameters: BTreeMap<String, ParameterValue>,
    x0: Vec<f64>,
    /// The initialiser's input guess (empty: zeros).
    #[serde(default)]
    u_guess: Vec<f64>,
    #[serde(default)]
    init: InitChoice,
    #[serde(default)]
    init_settings: InitSettings,
}

/// The keys of a sweep's run that [`CaseHead`] reads; the others are the [`LoopSpec`]'s.
const HEAD_KEYS: [&str; 7] = [
    "solver",
    "settings",
    "parameters",
    "x0",
    "u_guess",
    "init",
    "init_settings",
];

/// Which initialiser a run starts with; `auto`: the zero-horizon one for a growing horizon,
/// Newton–GMRES for a fixed one.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
enum InitChoice {
    #[default]
    Auto,
    ZeroHorizon,
    NewtonGmres,
    DenseNewton,
}

/// Sets each of `parameters` on `model`.
fn apply(
    py: Python<'_>,
    model: &mut Model,
    text: &str,
    parameters: &BTreeMap<String, ParameterValue>,
) -> PyResult<()> {
    for (name, v) in parameters {
        model
            .set_array(name, v.values())
            .map_err(|e| model_error(py, e, text))?;
    }
    Ok(())
}

/// Checks that every event names a parameter of `model` with the right length.
fn check_events(py: Python<'_>, model: &Model, text: &str, events: &[Event]) -> PyResult<()> {
    let mut probe = model.clone();
    for Event(time, name, v) in events {
        if !time.is_finite() {
            return Err(PyValueError::new_err(format!(
                "event time {time} is not finite"
            )));
        }
        probe
            .set_array(name, v.values())
            .map_err(|e| model_error(py, e, text))?;
    }
    Ok(())
}

/// Runs the closed loop of an initialised `solver` from `x0` as `spec` says: the events applied
/// at their samples, `stop()` asked every 64 samples (a run asked to stop ends at once, its
/// plant state set to NaN, which ends any run).
fn run<S, P, M>(
    solver: &mut S,
    x0: &[f64],
    spec: &LoopSpec,
    plant: P,
    measure: M,
    stop: &dyn Fn() -> bool,
) -> Log
where
    S: Solver<Problem = Model>,
    P: FnMut(f64, &[f64], &[f64], &mut [f64]),
    M: FnMut(f64, &[f64], &mut [f64]),
{
    let config = ClosedLoop {
        duration: spec.duration,
        plant_substeps: spec.plant_substeps,
        on_failure: match spec.on_failure {
            Failure::Stop => OnFailure::Stop,
            Failure::Hold => OnFailure::Hold,
        },
        safety_filter: spec.safety_filter,
        reset: None,
    };
    let mut events: Vec<&Event> = spec.events.iter().collect();
    events.sort_by(|a, b| a.0.total_cmp(&b.0));
    let dt = solver.settings().sampling_time;
    let (mut next, mut sample) = (0, 0usize);
    let hook = |t: f64, x: &mut [f64], s: &mut S| {
        while let Some(Event(time, name, v)) = events.get(next) {
            if *time > t + 1e-9 * dt {
                break;
            }
            // Checked by `check_events`.
            let _ = s.ocp_mut().set_array(name, v.values());
            next += 1;
        }
        sample += 1;
        if sample % 64 == 0 && stop() {
            x.fill(f64::NAN);
        }
    };
    simulate_measured(solver, plant, spec.t0, x0, &config, hook, measure)
}

/// The plant of a closed loop.
enum Plant<'py> {
    /// A run-time model's f.
    Model(Box<Model>),
    /// A Python function `f(t, x, u) -> dx`.
    Python(Bound<'py, PyAny>),
}

/// `solver._simulate(x0, spec, plant, measure)`: the closed loop of an initialised solver, as a
/// dict of arrays.
pub(crate) fn simulate<S: Solver<Problem = Model> + Send>(
    py: Python<'_>,
    solver: &mut S,
    text: &str,
    x0: &Bound<'_, PyAny>,
    spec: &Bound<'_, PyAny>,
    plant: Option<&Bound<'_, PyAny>>,
    measure: Option<&Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let spec: LoopSpec = from_value("simulate", to_json(spec)?)?;
    let x0 = values(x0)?;
    let nx = solver.ocp().dims().nx;
    expect_len("x0", x0.len(), nx)?;
    check_events(py, solver.ocp(), text, &spec.events)?;
    let plant = match plant {
        None => Plant::Model(Box::new(solver.ocp().clone())),
        Some(p) => match p.cast::<PyModel>() {
            Ok(m) => Plant::Model(Box::new(m.get().model())),
            Err(_) if p.is_callable() => Plant::Python(p.clone()),
            Err(_) => {
                return Err(PyTypeError::new_err(
                    "plant must be a cgmres.Model or a function f(t, x, u) -> dx",
                ))
            }
        },
    };
    if let Plant::Model(m) = &plant {
        let (d, own) = (m.dims(), solver.ocp().dims());
        if (d.nx, d.nu) != (own.nx, own.nu) {
            return Err(PyValueError::new_err(format!(
                "the plant has {} states and {} inputs, the controller's model {} and {}",
                d.nx, d.nu, own.nx, own.nu
            )));
        }
    }
    let interrupt: Mutex<Option<PyErr>> = Mutex::new(None);
    let python_error: Mutex<Option<PyErr>> = Mutex::new(None);
    let log = match (plant, measure) {
        (Plant::Model(mut m), None) => {
            apply(py, &mut m, text, &spec.plant_parameters)?;
            let stop = || match Python::attach(|py| py.check_signals()) {
                Ok(()) => false,
                Err(e) => {
                    *lock(&interrupt) = Some(e);
                    true
                }
            };
            py.detach(move || {
                let f = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| rate(&m, t, x, u, dx);
                run(solver, &x0, &spec, f, |_, x, y| y.copy_from_slice(x), &stop)
            })
        }
        (plant, measure) => {
            // Python is called at every step: the loop holds the GIL.
            let (model_plant, python_plant) = match plant {
                Plant::Model(mut m) => {
                    apply(py, &mut m, text, &spec.plant_parameters)?;
                    (Some(m), None)
                }
                Plant::Python(_) if !spec.plant_parameters.is_empty() => {
                    return Err(PyValueError::new_err(
                        "plant_parameters need a model plant, not a function",
                    ))
                }
                Plant::Python(f) => (None, Some(f)),
            };
            // A Python error ends the run (its plant state NaN) and is raised after it.
            let fail = |e: PyErr| {
                lock(&python_error).get_or_insert(e);
            };
            let f = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| match (
                &model_plant,
                &python_plant,
            ) {
                (Some(m), _) => rate(m, t, x, u, dx),
                (None, Some(f)) => {
                    let r = f.call1((t, array1(py, x), array1(py, u)));
                    if let Err(e) = r.and_then(|v| read_exact(&v, dx, "the plant's dx")) {
                        fail(e);
                        dx.fill(f64::NAN);
                    }
                }
                (None, None) => dx.fill(f64::NAN),
            };
            let m = |t: f64, x: &[f64], y: &mut [f64]| match measure {
                None => y.copy_from_slice(x),
                Some(g) => {
                    let r = g.call1((t, array1(py, x)));
                    if let Err(e) = r.and_then(|v| read_exact(&v, y, "the measurement")) {
                        fail(e);
                        y.fill(f64::NAN);
                    }
                }
            };
            let stop = || {
                if let Err(e) = py.check_signals() {
                    *lock(&interrupt) = Some(e);
                }
                lock(&interrupt).is_some() || lock(&python_error).is_some()
            };
            run(solver, &x0, &spec, f, m, &stop)
        }
    };
    if let Some(e) = lock(&interrupt).take() {
        return Err(e);
    }
    if let Some(e) = lock(&python_error).take() {
        return Err(e);
    }
    log_dict(py, &log)
}

/// The values of `v` into `out`, which must be filled exactly.
fn read_exact(v: &Bound<'_, PyAny>, out: &mut [f64], what: &str) -> PyResult<()> {
    let got = values(v)?;
    if got.len() != out.len() {
        return Err(PyValueError::new_err(format!(
            "{what} has {} values, expected {}",
            got.len(),
            out.len()
        )));
    }
    out.copy_from_slice(&got);
    Ok(())
}

/// A log as a dict of arrays: `t` (K), `x` (K × nx), `u` (the applied inputs, K × nu),
/// `solution_u` (the solutions' raw first inputs, NaN where an update failed), `error`,
/// `error_after`, `error_estimate`, `error_recovered`, `delivered`, `update_time` (s),
/// `gmres_iterations`, `step`, `recovery_evaluations`, `relaxed`, `state_fraction`, `moved`,
/// and `failed_updates`, `moved_inputs`, `failure` (None, or (t, kind, message)), `diverged`
/// (None, or t).
fn log_dict(py: Python<'_>, log: &Log) -> PyResult<Py<PyAny>> {
    let d = PyDict::new(py);
    d.set_item("t", array1(py, &log.t))?;
    d.set_item("x", array2(py, &log.x, log.nx)?)?;
    d.set_item("u", array2(py, &log.u, log.nu)?)?;
    d.set_item("solution_u", array2(py, &log.solution_u, log.nu)?)?;
    d.set_item("error", array1(py, &log.error))?;
    d.set_item("error_after", array1(py, &log.error_after))?;
    d.set_item("error_estimate", array1(py, &log.error_estimate))?;
    d.set_item("error_recovered", array1(py, &log.error_recovered))?;
    let delivered: Vec<f64> = (0..log.len()).map(|k| log.delivered(k)).collect();
    d.set_item("delivered", PyArray1::from_vec(py, delivered))?;
    d.set_item("update_time", array1(py, &log.update_time))?;
    d.set_item("gmres_iterations", counts(py, &log.gmres_iterations))?;
    d.set_item("step", array1(py, &log.step))?;
    d.set_item(
        "recovery_evaluations",
        counts(py, &log.recovery_evaluations),
    )?;
    d.set_item("relaxed", PyArray1::from_slice(py, &log.relaxed))?;
    d.set_item("state_fraction", array1(py, &log.state_fraction))?;
    d.set_item("moved", PyArray1::from_slice(py, &log.moved))?;
    d.set_item("failed_updates", log.failed_updates)?;
    d.set_item("moved_inputs", log.moved_inputs())?;
    d.set_item("diverged", log.diverged)?;
    let failure = match &log.failure {
        None => py.None(),
        Some((t, e)) => (*t, kind(e), e.to_string()).into_py_any(py)?,
    };
    d.set_item("failure", failure)?;
    d.into_py_any(py)
}

/// Counts as a numpy int64 array.
fn counts<'py>(py: Python<'py>, values: &[usize]) -> Bound<'py, PyArray1<i64>> {
    PyArray1::from_vec(py, values.iter().map(|&k| k as i64).collect())
}

/// One run of a sweep, read and checked: its controller and plant models, how it starts and
/// how its loop runs.
struct Case {
    head: CaseHead,
    spec: LoopSpec,
    model: Model,
    plant: Model,
}

/// A run's end: its log, or the initialiser's failure.
enum Outcome {
    Ran(Box<Log>),
    NotStarted(f64, cgmres::Error),
}

fn read_case(
    py: Python<'_>,
    base: &Model,
    text: &str,
    case: &Bound<'_, PyAny>,
    what: &str,
) -> PyResult<Case> {
    let Value::Object(map) = to_json(case)? else {
        return Err(PyTypeError::new_err("a run is a dict"));
    };
    let (head, rest): (serde_json::Map<String, Value>, _) = map
        .into_iter()
        .partition(|(k, _)| HEAD_KEYS.contains(&k.as_str()));
    let head: CaseHead = from_value(what, Value::Object(head))?;
    let spec: LoopSpec = from_value(what, Value::Object(rest.into_iter().collect()))?;
    let mut model = base.clone();
    apply(py, &mut model, text, &head.parameters)?;
    let d = model.dims();
    expect_len("x0", head.x0.len(), d.nx)?;
    if !head.u_guess.is_empty() {
        expect_len("u_guess", head.u_guess.len(), d.nu)?;
    }
    check_events(py, &model, text, &spec.events)?;
    let mut plant = model.clone();
    apply(py, &mut plant, text, &spec.plant_parameters)?;
    Ok(Case {
        head,
        spec,
        model,
        plant,
    })
}

fn run_case(case: Case, stop: &AtomicBool) -> Outcome {
    let Case {
        head,
        spec,
        model,
        plant,
    } = case;
    let stop = || stop.load(Ordering::Relaxed);
    let f = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| rate(&plant, t, x, u, dx);
    let copy = |_: f64, x: &[f64], y: &mut [f64]| y.copy_from_slice(x);
    let which = match head.init {
        InitChoice::Auto if head.settings.horizon.rate > 0.0 => Init::ZeroHorizon,
        InitChoice::Auto | InitChoice::NewtonGmres => Init::NewtonGmres,
        InitChoice::ZeroHorizon => Init::ZeroHorizon,
        InitChoice::DenseNewton => Init::DenseNewton,
    };
    let guess = match head.u_guess.is_empty() {
        true => vec![0.0; model.dims().nu],
        false => head.u_guess.clone(),
    };
    let t0 = spec.t0;
    macro_rules! go {
        ($solver:ident) => {
            match $solver::new(model, head.settings) {
                Err(e) => Outcome::NotStarted(t0, e),
                Ok(mut s) => match init(&mut s, which, t0, &head.x0, &guess, &head.init_settings) {
                    Err(e) => Outcome::NotStarted(t0, e),
                    Ok(_) => Outcome::Ran(Box::new(run(&mut s, &head.x0, &spec, f, copy, &stop))),
                },
            }
        };
    }
    match head.solver {
        SolverKind::SingleShooting => go!(SingleShooting),
        SolverKind::MultipleShooting => go!(MultipleShooting),
    }
}

fn outcome_dict(py: Python<'_>, o: &Outcome) -> PyResult<Py<PyAny>> {
    match o {
        Outcome::Ran(log) => log_dict(py, log),
        Outcome::NotStarted(t0, e) => {
            let log = Log::default();
            let d = log_dict(py, &log)?;
            let failure = (*t0, kind(e), format!("initialisation: {e}"));
            d.bind(py).set_item("failure", failure)?;
            Ok(d)
        }
    }
}

/// `_sweep(model, runs, threads=None, progress=None)`: every run (a dict: `solver`,
/// `settings`, `parameters`, `x0`, `u_guess`, `init`, `init_settings`, and the closed loop's
/// `t0`, `duration`, `plant_substeps`, `on_failure`, `safety_filter`, `events`,
/// `plant_parameters`) of `model`, on `threads` threads (all cores by default), the GIL
/// released. `progress(done)` is called as runs end. Returns (the runs' logs in order, None
/// for runs that did not finish, and whether Ctrl-C interrupted the sweep).
#[pyfunction]
#[pyo3(signature = (model, runs, threads = None, progress = None))]
pub(crate) fn sweep(
    py: Python<'_>,
    model: &PyModel,
    runs: &Bound<'_, PyList>,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<(Vec<Py<PyAny>>, bool)> {
    let base = model.model();
    let mut cases = Vec::with_capacity(runs.len());
    for (i, run) in runs.iter().enumerate() {
        let what = format!("run {i}");
        let case = read_case(py, &base, &model.text, &run, &what).map_err(|e| {
            let message = e.value(py).str().map(|s| s.to_string()).unwrap_or_default();
            match message.starts_with(&what) {
                true => e,
                false => PyErr::from_type(e.get_type(py), format!("{what}: {message}")),
            }
        })?;
        cases.push(case);
    }
    let pool = match threads {
        None => None,
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n.max(1))
                .build()
                .map_err(|e| PyValueError::new_err(e.to_string()))?,
        ),
    };
    let n = cases.len();
    let slots: Vec<Mutex<Option<Outcome>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let stop = AtomicBool::new(false);
    let (tx, mut rx) = mpsc::channel::<()>();
    let mut interrupted = false;
    let mut callback_error = None;
    std::thread::scope(|s| {
        let (slots, stop, pool) = (&slots, &stop, &pool);
        s.spawn(move || {
            let work = move || {
                cases
                    .into_par_iter()
                    .enumerate()
                    .for_each_with(tx, |tx, (i, case)| {
                        if stop.load(Ordering::Relaxed) {
                            return;
                        }
                        let out = run_case(case, stop);
                        // A run cut short by a stop is not kept.
                        if !stop.load(Ordering::Relaxed) {
                            *lock(&slots[i]) = Some(out);
                        }
                        let _ = tx.send(());
                    })
            };
            match pool {
                Some(p) => p.install(work),
                None => work(),
            }
        });
        let mut done = 0usize;
        loop {
            let (r, back) = py.detach(move || (rx.recv_timeout(Duration::from_millis(100)), rx));
            rx = back;
            match r {
                Ok(()) => {
                    done += 1;
                    if let Some(cb) = progress.filter(|_| callback_error.is_none()) {
                        if let Err(e) = cb.call1((done,)) {
                            callback_error = Some(e);
                            stop.store(true, Ordering::Relaxed);
                        }
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            if !interrupted && py.check_signals().is_err() {
                interrupted = true;
                stop.store(true, Ordering::Relaxed);
            }
        }
    });
    if let Some(e) = callback_error {
        return Err(e);
    }
    let mut out = Vec::with_capacity(n);
    for slot in &slots {
        out.push(match &*lock(slot) {
            Some(o) => outcome_dict(py, o)?,
            None => py.None(),
        });
    }
    Ok((out, interrupted))
}
