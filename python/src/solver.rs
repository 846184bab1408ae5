//! `cgmres.SingleShooting` and `cgmres.MultipleShooting`: the solvers over a run-time model,
//! their settings as Python data with serde's names, and what an update reports.

use std::sync::Mutex;

use cgmres::runtime::Model;
use cgmres::{InitInfo, InitSettings, MultipleShooting, Ocp, Settings, SingleShooting, Solver};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::closed_loop;
use crate::convert::{
    array1, array2, from_py, lock, read_into, solver_error, to_json, to_py, values,
};
use crate::model::{get_parameter, set_parameter, PyModel};

/// What an update did (`cgmres::UpdateInfo`): the optimality error before and after, GMRES's
/// iterations and residual, recovery's evaluations and the time it took.
#[pyclass(name = "UpdateInfo", module = "cgmres", frozen, get_all)]
pub(crate) struct PyUpdateInfo {
    /// ‖F‖ of the solution the update started from, at the measured (t, x).
    error_before: f64,
    /// ‖F‖ of the new solution at the predicted next time and state (None where not measured).
    error_after: Option<f64>,
    /// Where a corrector ran after the step: the step's own error after (None otherwise).
    error_stepped: Option<f64>,
    /// GMRES's first-order estimate of the error after, where it is one (None at ζΔt = 1).
    error_estimate: Option<f64>,
    /// GMRES iterations of the continuation step.
    gmres_iterations: usize,
    /// GMRES's residual ‖b − A·U̇‖.
    gmres_residual: f64,
    /// The fraction of the step taken (1 unless recovery shortened it).
    step: f64,
    /// Residual evaluations recovery spent (0 where it did not run).
    recovery_evaluations: usize,
    /// ‖F‖ after recovery at the measured (t, x), where it ran.
    error_recovered: Option<f64>,
    /// Where the update worked on the state path: the fraction of the way to the measured state.
    state_fraction: Option<f64>,
    /// Where a changed parameter is followed as a path: the fraction of the way to its value.
    parameter_fraction: Option<f64>,
    /// Whether the update ran again with its log barriers relaxed.
    relaxed: bool,
    /// Whether the plain continuation step was kept over a recovered update that was worse.
    recovery_undone: bool,
    /// The update's wall time, in seconds.
    elapsed: f64,
}

#[pymethods]
impl PyUpdateInfo {
    fn __repr__(&self) -> String {
        format!(
            "UpdateInfo(error_before={:.3e}, error_after={}, gmres_iterations={}, step={}, \
             recovery_evaluations={}, elapsed={:.3e})",
            self.error_before,
            self.error_after
                .map_or("None".into(), |e| format!("{e:.3e}")),
            self.gmres_iterations,
            self.step,
            self.recovery_evaluations,
            self.elapsed
        )
    }
}

impl From<cgmres::UpdateInfo> for PyUpdateInfo {
    fn from(i: cgmres::UpdateInfo) -> Self {
        PyUpdateInfo {
            error_before: i.error_before,
            error_after: i.error_after,
            error_stepped: i.error_stepped,
            error_estimate: i.error_estimate,
            gmres_iterations: i.gmres.iterations,
            gmres_residual: i.gmres.residual,
            step: i.step,
            recovery_evaluations: i.recovery_evaluations,
            error_recovered: i.error_recovered,
            state_fraction: i.state_fraction,
            parameter_fraction: i.parameter_fraction,
            relaxed: i.relaxed,
            recovery_undone: i.recovery_undone,
            elapsed: i.elapsed.as_secs_f64(),
        }
    }
}

/// What an initialiser did (`cgmres::InitInfo`).
#[pyclass(name = "InitInfo", module = "cgmres", frozen, get_all)]
pub(crate) struct PyInitInfo {
    /// Whether ‖F‖ reached the tolerance.
    converged: bool,
    /// Newton iterations taken.
    iterations: usize,
    /// ‖F‖ at the end.
    error: f64,
    /// Wall time, in seconds.
    elapsed: f64,
}

#[pymethods]
impl PyInitInfo {
    fn __repr__(&self) -> String {
        format!(
            "InitInfo(converged={}, iterations={}, error={:.3e}, elapsed={:.3e})",
            self.converged, self.iterations, self.error, self.elapsed
        )
    }
}

impl From<InitInfo> for PyInitInfo {
    fn from(i: InitInfo) -> Self {
        PyInitInfo {
            converged: i.converged,
            iterations: i.iterations,
            error: i.error,
            elapsed: i.elapsed.as_secs_f64(),
        }
    }
}

/// The default settings (`cgmres::Settings::default()`) as a dict with serde's names.
#[pyfunction]
pub(crate) fn default_settings(py: Python<'_>) -> PyResult<Py<PyAny>> {
    settings_dict(py, &Settings::default())
}

/// `cgmres::Settings::plain()` as a dict: the defaults with an Euler prediction and no
/// recovery, the reference implementation's algorithm.
#[pyfunction]
pub(crate) fn plain_settings(py: Python<'_>) -> PyResult<Py<PyAny>> {
    settings_dict(py, &Settings::plain())
}

/// `s` as a dict with serde's names.
pub(crate) fn settings_dict(py: Python<'_>, s: &Settings) -> PyResult<Py<PyAny>> {
    to_py(py, s)
}

/// Settings from a dict (`settings`, serde's names, every key optional) updated by keyword
/// arguments.
pub(crate) fn read_settings(
    settings: Option<&Bound<'_, PyAny>>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Settings> {
    let mut v = match settings {
        Some(s) => to_json(s)?,
        None => serde_json::Value::Object(Default::default()),
    };
    if let (Some(kw), serde_json::Value::Object(map)) = (kwargs, &mut v) {
        for (k, value) in kw.iter() {
            map.insert(k.extract()?, to_json(&value)?);
        }
    }
    crate::convert::from_value("settings", v)
}

/// Initialiser settings from keyword arguments (`tolerance`, `max_iterations`, `kmax`,
/// `fd_step`).
fn init_settings(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<InitSettings> {
    match kwargs {
        Some(kw) => from_py("initialiser settings", kw.as_any()),
        None => Ok(InitSettings::default()),
    }
}

/// A solver with the buffers its Python calls read measurements into.
pub(crate) struct Held<S> {
    pub(crate) solver: S,
    x: Vec<f64>,
    u: Vec<f64>,
}

/// Which initialiser.
#[derive(Clone, Copy)]
pub(crate) enum Init {
    NewtonGmres,
    ZeroHorizon,
    DenseNewton,
}

impl<S: Solver<Problem = Model> + Send> Held<S> {
    fn new(solver: S) -> Self {
        let nx = solver.ocp().dims().nx;
        Held {
            solver,
            x: Vec::with_capacity(nx),
            u: Vec::new(),
        }
    }

    fn update(&mut self, py: Python<'_>, t: f64, x: &Bound<'_, PyAny>) -> PyResult<PyUpdateInfo> {
        read_into(x, &mut self.x)?;
        let Held { solver, x, .. } = self;
        match py.detach(|| solver.update(t, x)) {
            Ok(info) => Ok(info.into()),
            Err(e) => Err(solver_error(py, e)),
        }
    }

    fn init(
        &mut self,
        py: Python<'_>,
        which: Init,
        t: f64,
        x: &Bound<'_, PyAny>,
        u: &Bound<'_, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<PyInitInfo> {
        let s = init_settings(kwargs)?;
        read_into(x, &mut self.x)?;
        read_into(u, &mut self.u)?;
        let Held { solver, x, u } = self;
        let r = py.detach(|| init(solver, which, t, x, u, &s));
        r.map(Into::into).map_err(|e| solver_error(py, e))
    }

    /// Reads a measured state into the solver's buffer.
    fn at(&mut self, x: &Bound<'_, PyAny>) -> PyResult<()> {
        read_into(x, &mut self.x)
    }
}

/// Runs initialiser `which` of `solver`.
pub(crate) fn init<S: Solver>(
    solver: &mut S,
    which: Init,
    t: f64,
    x: &[f64],
    u: &[f64],
    s: &InitSettings,
) -> Result<InitInfo, cgmres::Error> {
    match which {
        Init::NewtonGmres => solver.init_newton_gmres(t, x, u, s),
        Init::ZeroHorizon => solver.init_zero_horizon(t, x, u, s),
        Init::DenseNewton => solver.init_dense_newton(t, x, u, s),
    }
}

/// The two solver classes: the same methods over `SingleShooting<Model>` and
/// `MultipleShooting<Model>`.
macro_rules! solver_class {
    ($class:ident, $name:literal, $solver:ident, $doc:literal) => {
        #[doc = $doc]
        #[pyclass(name = $name, module = "cgmres", frozen)]
        pub(crate) struct $class {
            held: Mutex<Held<$solver<Model>>>,
            text: String,
            /// The model's Python signal function, where it has one (for `model`'s copies).
            signals: Option<Py<PyAny>>,
        }

        #[pymethods]
        impl $class {
            #[new]
            #[pyo3(signature = (model, settings = None, **kwargs))]
            fn new(
                py: Python<'_>,
                model: &PyModel,
                settings: Option<&Bound<'_, PyAny>>,
                kwargs: Option<&Bound<'_, PyDict>>,
            ) -> PyResult<Self> {
                let settings = read_settings(settings, kwargs)?;
                let solver =
                    $solver::new(model.model(), settings).map_err(|e| solver_error(py, e))?;
                Ok($class {
                    held: Mutex::new(Held::new(solver)),
                    text: model.text.clone(),
                    signals: model.signal_function(py),
                })
            }

            /// One continuation step at time `t` and measured state `x`; returns an
            /// `UpdateInfo`. Raises `SolverError` on failure, after which the solver keeps its
            /// last good solution and the next update may go on.
            fn update(
                &self,
                py: Python<'_>,
                t: f64,
                x: &Bound<'_, PyAny>,
            ) -> PyResult<PyUpdateInfo> {
                lock(&self.held).update(py, t, x)
            }

            /// Newton–GMRES at (t, x) from the input guess `u` (repeated over the horizon).
            /// Keyword arguments: `tolerance`, `max_iterations`, `kmax`, `fd_step`.
            #[pyo3(signature = (t, x, u, **kwargs))]
            fn init_newton_gmres(
                &self,
                py: Python<'_>,
                t: f64,
                x: &Bound<'_, PyAny>,
                u: &Bound<'_, PyAny>,
                kwargs: Option<&Bound<'_, PyDict>>,
            ) -> PyResult<PyInitInfo> {
                lock(&self.held).init(py, Init::NewtonGmres, t, x, u, kwargs)
            }

            /// The zero-horizon initialiser (for a growing horizon): Newton on one stage's
            /// conditions at (t, x) from `u`, repeated over the horizon.
            #[pyo3(signature = (t, x, u, **kwargs))]
            fn init_zero_horizon(
                &self,
                py: Python<'_>,
                t: f64,
                x: &Bound<'_, PyAny>,
                u: &Bound<'_, PyAny>,
                kwargs: Option<&Bound<'_, PyDict>>,
            ) -> PyResult<PyInitInfo> {
                lock(&self.held).init(py, Init::ZeroHorizon, t, x, u, kwargs)
            }

            /// Dense Newton at (t, x) from `u`: a forward-difference Jacobian, factorised.
            #[pyo3(signature = (t, x, u, **kwargs))]
            fn init_dense_newton(
                &self,
                py: Python<'_>,
                t: f64,
                x: &Bound<'_, PyAny>,
                u: &Bound<'_, PyAny>,
                kwargs: Option<&Bound<'_, PyDict>>,
            ) -> PyResult<PyInitInfo> {
                lock(&self.held).init(py, Init::DenseNewton, t, x, u, kwargs)
            }

            /// Starts from a given solution (its length: `len(solver.solution)`) at time t0.
            fn init_with_solution(
                &self,
                py: Python<'_>,
                t0: f64,
                solution: &Bound<'_, PyAny>,
            ) -> PyResult<()> {
                let u = values(solution)?;
                lock(&self.held)
                    .solver
                    .init_with_solution(t0, &u)
                    .map_err(|e| solver_error(py, e))
            }

            /// The first input of the current solution (a copy).
            #[getter]
            fn input<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                array1(py, lock(&self.held).solver.input())
            }

            /// The first input projected onto its bounds.
            fn projected_input<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                array1(py, lock(&self.held).solver.projected_input())
            }

            /// The input the last update started from (the one its prediction held), projected.
            #[getter]
            fn current_input<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                array1(py, lock(&self.held).solver.current_input())
            }

            /// The input the plant should receive, as the prediction assumes
            /// (`settings["prediction"]["input"]`).
            fn applied_input<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                array1(py, lock(&self.held).solver.applied_input())
            }

            /// The solution the solver holds (its unknowns: inputs, dummies, multipliers per
            /// stage; for multiple shooting also states and costates).
            #[getter]
            fn solution<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                array1(py, lock(&self.held).solver.solution())
            }

            /// Replaces the solution (same length as `solution`).
            fn set_solution(&self, py: Python<'_>, solution: &Bound<'_, PyAny>) -> PyResult<()> {
                let u = values(solution)?;
                lock(&self.held)
                    .solver
                    .set_solution(&u)
                    .map_err(|e| solver_error(py, e))
            }

            /// The last update's direction U̇.
            #[getter]
            fn direction<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                array1(py, lock(&self.held).solver.direction())
            }

            /// The states x₀..x_N that the current solution's inputs produce from x at t, as an
            /// (N + 1) × nx array.
            fn rollout<'py>(
                &self,
                py: Python<'py>,
                t: f64,
                x: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyArray2<f64>>> {
                let mut h = lock(&self.held);
                h.at(x)?;
                let Held { solver, x, .. } = &mut *h;
                let nx = solver.ocp().dims().nx;
                let r = solver.rollout(t, x).map_err(|e| solver_error(py, e))?;
                array2(py, r, nx)
            }

            /// The states the solver holds, (N + 1) × nx (see the Rust docs of
            /// `Solver::predicted_states`; `rollout` gives the current solution's prediction).
            #[getter]
            fn predicted_states<'py>(
                &self,
                py: Python<'py>,
            ) -> PyResult<Bound<'py, PyArray2<f64>>> {
                let h = lock(&self.held);
                array2(py, h.solver.predicted_states(), h.solver.ocp().dims().nx)
            }

            /// The state the last update predicted for the next sample.
            #[getter]
            fn predicted_next_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                array1(py, lock(&self.held).solver.predicted_next_state())
            }

            /// ‖F‖ of the current solution at (t, x), the residual this solver drives to zero.
            fn optimality_error(
                &self,
                py: Python<'_>,
                t: f64,
                x: &Bound<'_, PyAny>,
            ) -> PyResult<f64> {
                let mut h = lock(&self.held);
                h.at(x)?;
                let Held { solver, x, .. } = &mut *h;
                solver
                    .optimality_error(t, x)
                    .map_err(|e| solver_error(py, e))
            }

            /// ‖F‖ of the current inputs with the states simulated from x: the same measure for
            /// both solvers.
            fn stationarity(&self, py: Python<'_>, t: f64, x: &Bound<'_, PyAny>) -> PyResult<f64> {
                let mut h = lock(&self.held);
                h.at(x)?;
                let Held { solver, x, .. } = &mut *h;
                solver.stationarity(t, x).map_err(|e| solver_error(py, e))
            }

            /// The settings, as a dict with serde's names.
            #[getter]
            fn settings(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
                settings_dict(py, lock(&self.held).solver.settings())
            }

            /// The stage integrator the solver uses ("Euler" or {"Rk4": {"substeps": m}}), as
            /// the last initialiser chose it where the settings say "Auto".
            #[getter]
            fn integrator(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
                to_py(py, &lock(&self.held).solver.integrator())
            }

            /// A copy of the model the solver holds, with its current parameters.
            #[getter]
            fn model(&self, py: Python<'_>) -> PyModel {
                let model = PyModel::wrap(lock(&self.held).solver.ocp().clone(), &self.text);
                model.keep_signal_function(self.signals.as_ref().map(|f| f.clone_ref(py)));
                model
            }

            /// Parameter `name` of the solver's model.
            fn get(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
                get_parameter(py, lock(&self.held).solver.ocp(), &self.text, name)
            }

            /// Sets parameter `name` of the solver's model (a setpoint, a weight), taken up at
            /// the next update (followed as a path with `follow_parameters`).
            fn set(&self, py: Python<'_>, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
                set_parameter(
                    py,
                    lock(&self.held).solver.ocp_mut(),
                    &self.text,
                    name,
                    value,
                )
            }

            #[pyo3(signature = (x0, spec, plant = None, measure = None))]
            fn _simulate(
                &self,
                py: Python<'_>,
                x0: &Bound<'_, PyAny>,
                spec: &Bound<'_, PyAny>,
                plant: Option<&Bound<'_, PyAny>>,
                measure: Option<&Bound<'_, PyAny>>,
            ) -> PyResult<Py<PyAny>> {
                let mut h = lock(&self.held);
                closed_loop::simulate(py, &mut h.solver, &self.text, x0, spec, plant, measure)
            }

            fn __repr__(&self) -> String {
                let h = lock(&self.held);
                let s = h.solver.settings();
                format!(
                    "{}({}, stages={}, sampling_time={}, kmax={})",
                    $name,
                    h.solver.ocp().name(),
                    s.stages,
                    s.sampling_time,
                    s.kmax
                )
            }
        }
    };
}

solver_class!(
    PySingleShooting,
    "SingleShooting",
    SingleShooting,
    "Single-shooting C/GMRES over a run-time model: `SingleShooting(model, settings=None, \
     **kwargs)`, the settings a dict with serde's names (`sampling_time`, `stages`, `horizon`, \
     `kmax`, `recovery`, ...), updated by keyword arguments; every key optional. The unknowns \
     are the inputs (with dummies and multipliers); the states are simulated from the measured \
     state at each evaluation."
);
solver_class!(
    PyMultipleShooting,
    "MultipleShooting",
    MultipleShooting,
    "Multiple-shooting C/GMRES over a run-time model: `MultipleShooting(model, settings=None, \
     **kwargs)`, the settings as for `SingleShooting`. The states and costates are unknowns \
     beside the inputs, which makes long horizons and unstable models better conditioned."
);
