//! `cgmres.Model`: a model given as text, compiled at run time, its parameters by name.

use std::sync::Mutex;

use cgmres::runtime::{Backend, Model};
use cgmres::{Ocp, QuadraticModel};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use pyo3::IntoPyObjectExt;

use crate::convert::{array1, array2, expect_len, lock, model_error, values};

/// A model read from text at run time: `Model(text, backend="jit", parameters=None,
/// signals=None)`; `signals(t)` writes the values of the signals it declares.
///
/// The text is a struct with its `#[ocp(...)]` attributes, as written for `#[derive(Ocp)]`;
/// expressions may be given as strings in Python's syntax (`dynamics(v = "-g*sin(th)")`), so
/// SymPy's `str()` output is accepted as it is. The struct's `f64` and `[f64; N]` fields are the
/// parameters: NaN until set, by `set`, `model[name] = value` or `parameters={...}`.
/// `backend="jit"` compiles the model to machine code (Cranelift), `"interpreter"` evaluates
/// it without compiling. A copy (`copy()`, pickling) shares the compiled code.
#[pyclass(name = "Model", module = "cgmres", frozen)]
pub(crate) struct PyModel {
    pub(crate) model: Mutex<Model>,
    pub(crate) text: String,
    /// The Python function that writes the signals, where one was given (`set_signals`), kept
    /// for copies and pickling.
    signals: Mutex<Option<Py<PyAny>>>,
}

impl PyModel {
    /// A model object holding `model`, read from `text`.
    pub(crate) fn wrap(model: Model, text: &str) -> Self {
        PyModel {
            model: Mutex::new(model),
            text: text.to_owned(),
            signals: Mutex::new(None),
        }
    }

    /// A copy of the model (its compiled code shared).
    pub(crate) fn model(&self) -> Model {
        lock(&self.model).clone()
    }

    /// The Python function that writes the signals, where one was given.
    pub(crate) fn signal_function(&self, py: Python<'_>) -> Option<Py<PyAny>> {
        lock(&self.signals).as_ref().map(|f| f.clone_ref(py))
    }

    /// Keeps `f` as the function the model's signals come from (already the Rust model's), for
    /// copies and pickling.
    pub(crate) fn keep_signal_function(&self, f: Option<Py<PyAny>>) {
        *lock(&self.signals) = f;
    }
}

/// Sets parameter `name` of `model` to `value` (a number, or a sequence for an array field).
pub(crate) fn set_parameter(
    py: Python<'_>,
    model: &mut Model,
    text: &str,
    name: &str,
    value: &Bound<'_, PyAny>,
) -> PyResult<()> {
    let v = values(value)?;
    let r = match (model.parameter_len(name), v.as_slice()) {
        (Ok(None), [s]) => model.set(name, *s),
        _ => model.set_array(name, &v),
    };
    r.map_err(|e| model_error(py, e, text))
}

/// Parameter `name` of `model`: a float for a scalar field, an array for an array field.
pub(crate) fn get_parameter(
    py: Python<'_>,
    model: &Model,
    text: &str,
    name: &str,
) -> PyResult<Py<PyAny>> {
    let len = model
        .parameter_len(name)
        .map_err(|e| model_error(py, e, text))?;
    let v = model.get(name).map_err(|e| model_error(py, e, text))?;
    match len {
        None => v[0].into_py_any(py),
        Some(_) => array1(py, v).into_py_any(py),
    }
}

/// Sets every parameter of `parameters` (a dict of name → value).
pub(crate) fn set_parameters(
    py: Python<'_>,
    model: &mut Model,
    text: &str,
    parameters: &Bound<'_, PyDict>,
) -> PyResult<()> {
    for (k, v) in parameters.iter() {
        let name: String = k.extract()?;
        set_parameter(py, model, text, &name, &v)?;
    }
    Ok(())
}

/// Runs `body` with `m`'s signals at t (none for a model without signals; a model with signals
/// allocates their values).
pub(crate) fn with_signals<R>(m: &Model, t: f64, body: impl FnOnce(&[f64]) -> R) -> R {
    let nw = m.dims().nw;
    if nw == 0 {
        return body(&[]);
    }
    let mut w = vec![0.0; nw];
    m.signals(t, &mut w);
    body(&w)
}

/// f(t, x, u) of `m`, with its signals at t.
pub(crate) fn rate(m: &Model, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
    with_signals(m, t, |w| m.f(t, x, u, w, dx));
}

/// A Python function `signals(t) -> sequence` as the model's signal function: it takes the GIL
/// for each call. Where it raises or returns another number of values, the exception is
/// reported as unraisable (Python prints it) and the signals read NaN, which the solver
/// refuses.
fn python_signals(signals: Py<PyAny>) -> impl Fn(f64, &mut [f64]) + Send + Sync + 'static {
    move |t: f64, w: &mut [f64]| {
        Python::attach(|py| {
            let f = signals.bind(py);
            let read = f.call1((t,)).and_then(|v| values(&v)).and_then(|v| {
                if v.len() == w.len() {
                    Ok(v)
                } else {
                    Err(PyValueError::new_err(format!(
                        "the signal function returned {} values at t = {t}; the model has {} signals",
                        v.len(),
                        w.len()
                    )))
                }
            });
            match read {
                Ok(v) => w.copy_from_slice(&v),
                Err(e) => {
                    e.write_unraisable(py, Some(f));
                    w.fill(f64::NAN);
                }
            }
        });
    }
}

fn backend_of(name: &str) -> PyResult<Backend> {
    match name {
        "jit" => Ok(Backend::Jit),
        "interpreter" => Ok(Backend::Interpreter),
        _ => Err(PyValueError::new_err(format!(
            "backend must be \"jit\" or \"interpreter\", not {name:?}"
        ))),
    }
}

fn backend_name(b: Backend) -> &'static str {
    match b {
        Backend::Jit => "jit",
        Backend::Interpreter => "interpreter",
    }
}

#[pymethods]
impl PyModel {
    #[new]
    #[pyo3(signature = (text, *, backend = "jit", parameters = None, signals = None))]
    fn new(
        py: Python<'_>,
        text: &str,
        backend: &str,
        parameters: Option<&Bound<'_, PyDict>>,
        signals: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let backend = backend_of(backend)?;
        let mut model = py
            .detach(|| Model::from_text_with(text, backend))
            .map_err(|e| model_error(py, e, text))?;
        if let Some(p) = parameters {
            set_parameters(py, &mut model, text, p)?;
        }
        let this = Self::wrap(model, text);
        if let Some(f) = signals.filter(|f| !f.is_none()) {
            this.set_signals(py, f)?;
        }
        Ok(this)
    }

    /// The signals' names, in order.
    #[getter]
    fn signals(&self) -> Vec<String> {
        lock(&self.model).signal_names().to_vec()
    }

    /// Gives the function that writes the model's signals: `signals(t)` returns their values at
    /// time t (a sequence as long as `signals`). The solver calls it at the stages of each time
    /// grid an update evaluates on (a few grids an update), taking the GIL for each call. Until it is given the signals are NaN and the
    /// solver refuses them; where it raises, Python reports the exception and the update fails.
    fn set_signals(&self, py: Python<'_>, signals: &Bound<'_, PyAny>) -> PyResult<()> {
        if !signals.is_callable() {
            return Err(PyTypeError::new_err(
                "signals must be a function signals(t) -> sequence",
            ));
        }
        lock(&self.model)
            .set_signals(python_signals(signals.clone().unbind()))
            .map_err(|e| model_error(py, e, &self.text))?;
        self.keep_signal_function(Some(signals.clone().unbind()));
        Ok(())
    }

    /// The model's text, as given.
    #[getter]
    fn text(&self) -> &str {
        &self.text
    }

    /// The struct's name in the text.
    #[getter]
    fn name(&self) -> String {
        lock(&self.model).name().to_owned()
    }

    /// The states' names, in order.
    #[getter]
    fn states(&self) -> Vec<String> {
        lock(&self.model).state_names().to_vec()
    }

    /// The inputs' names, in order.
    #[getter]
    fn inputs(&self) -> Vec<String> {
        lock(&self.model).input_names().to_vec()
    }

    /// The parameters' names, in the order of the struct's fields.
    #[getter]
    fn parameters(&self) -> Vec<String> {
        lock(&self.model)
            .parameter_names()
            .map(str::to_owned)
            .collect()
    }

    /// `"jit"` where the model was compiled, `"interpreter"` otherwise.
    #[getter]
    fn backend(&self) -> &'static str {
        backend_name(lock(&self.model).backend())
    }

    /// The model's sizes: nx (states), nu (inputs), nc (equalities), ni (inequalities), ntc and
    /// nti (terminal equalities and inequalities), np (parameters' values).
    #[getter]
    fn dims<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = lock(&self.model).dims();
        let out = PyDict::new(py);
        for (k, v) in [
            ("nx", d.nx),
            ("nu", d.nu),
            ("nc", d.nc),
            ("ni", d.ni),
            ("ntc", d.ntc),
            ("nti", d.nti),
            ("np", d.np),
        ] {
            out.set_item(k, v)?;
        }
        Ok(out)
    }

    /// Parameter `name`: a float for a scalar field, an array (a copy) for an array field.
    fn get(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        get_parameter(py, &lock(&self.model), &self.text, name)
    }

    /// Sets parameter `name` to `value` (a number; a sequence of the field's length for an
    /// array field).
    fn set(&self, py: Python<'_>, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        set_parameter(py, &mut lock(&self.model), &self.text, name, value)
    }

    fn __getitem__(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        self.get(py, name)
    }

    fn __setitem__(&self, py: Python<'_>, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set(py, name, value)
    }

    /// Every parameter as a dict of name → value.
    fn parameter_values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let model = lock(&self.model);
        let out = PyDict::new(py);
        for name in model.parameter_names() {
            out.set_item(name, get_parameter(py, &model, &self.text, name)?)?;
        }
        Ok(out)
    }

    /// A copy: the same text and parameter values, sharing the compiled code.
    fn copy(&self, py: Python<'_>) -> Self {
        let copy = Self::wrap(self.model(), &self.text);
        copy.keep_signal_function(self.signal_function(py));
        copy
    }

    fn __copy__(&self, py: Python<'_>) -> Self {
        self.copy(py)
    }

    fn __deepcopy__(&self, py: Python<'_>, _memo: &Bound<'_, PyAny>) -> Self {
        self.copy(py)
    }

    /// Pickling (for multiprocessing and Dask): the text, the backend, the parameters and the
    /// signal function (pickled as Python pickles it: by name for a module's function); the
    /// model is compiled again where it is unpickled.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let this = slf.get();
        let restore = slf.get_type().getattr("_restore")?;
        let signals = this.signal_function(py);
        let args = (
            this.text.clone(),
            this.backend(),
            this.parameter_values(py)?,
            signals,
        );
        PyTuple::new(py, [restore, args.into_bound_py_any(py)?])
    }

    /// The model from its pickled state (see `__reduce__`).
    #[staticmethod]
    #[pyo3(signature = (text, backend, parameters, signals = None))]
    fn _restore(
        py: Python<'_>,
        text: &str,
        backend: &str,
        parameters: &Bound<'_, PyDict>,
        signals: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let mut model = Model::from_text_with(text, backend_of(backend)?)
            .map_err(|e| model_error(py, e, text))?;
        // An unset parameter pickles as NaN and is set so again.
        set_parameters(py, &mut model, text, parameters)?;
        let this = Self::wrap(model, text);
        if let Some(f) = signals.filter(|f| !f.is_none()) {
            this.set_signals(py, f)?;
        }
        Ok(this)
    }

    fn __repr__(&self) -> String {
        let m = lock(&self.model);
        format!(
            "Model({}: states {:?}, inputs {:?}, {})",
            m.name(),
            m.state_names(),
            m.input_names(),
            backend_name(m.backend())
        )
    }

    /// f(t, x, u): the state's rate.
    fn f<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let m = lock(&self.model);
        let (x, u) = point(&m, x, u)?;
        let mut dx = vec![0.0; x.len()];
        rate(&m, t, &x, &u, &mut dx);
        Ok(array1(py, &dx))
    }

    /// ∂f/∂x at (t, x, u), nx × nx.
    fn f_x<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = lock(&self.model);
        let (x, u) = point(&m, x, u)?;
        let mut out = vec![0.0; x.len() * x.len()];
        with_signals(&m, t, |w| m.f_x(t, &x, &u, w, &mut out));
        array2(py, &out, x.len())
    }

    /// ∂f/∂u at (t, x, u), nx × nu.
    fn f_u<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = lock(&self.model);
        let (x, u) = point(&m, x, u)?;
        let mut out = vec![0.0; x.len() * u.len()];
        with_signals(&m, t, |w| m.f_u(t, &x, &u, w, &mut out));
        array2(py, &out, u.len())
    }

    /// The stage cost L(t, x, u).
    fn stage_cost(&self, t: f64, x: &Bound<'_, PyAny>, u: &Bound<'_, PyAny>) -> PyResult<f64> {
        let m = lock(&self.model);
        let (x, u) = point(&m, x, u)?;
        Ok(with_signals(&m, t, |w| m.stage_cost(t, &x, &u, w)))
    }

    /// The terminal cost φ(t, x).
    fn terminal_cost(&self, t: f64, x: &Bound<'_, PyAny>) -> PyResult<f64> {
        let m = lock(&self.model);
        let x = values(x)?;
        expect_len("x", x.len(), m.dims().nx)?;
        Ok(with_signals(&m, t, |w| m.terminal_cost(t, &x, w)))
    }

    /// (H_x, H_u) at (t, x, u, λ, μ), H = L + λᵀf + μᵀC (μ: the equalities' multipliers, none
    /// by default).
    #[pyo3(signature = (t, x, u, lmd, mu = None))]
    fn h_grad<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
        lmd: &Bound<'py, PyAny>,
        mu: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Gradients<'py>> {
        let m = lock(&self.model);
        let (x, u) = point(&m, x, u)?;
        let lmd = values(lmd)?;
        let d = m.dims();
        expect_len("lmd", lmd.len(), d.nx)?;
        let mu = match mu {
            Some(mu) => values(mu)?,
            None => vec![0.0; d.nc],
        };
        expect_len("mu", mu.len(), d.nc)?;
        let (mut hx, mut hu) = (vec![0.0; d.nx], vec![0.0; d.nu]);
        with_signals(&m, t, |w| {
            m.h_grad(t, &x, &u, w, &lmd, &mu, &mut hx, &mut hu)
        });
        Ok((array1(py, &hx), array1(py, &hu)))
    }
}

/// H_x and H_u.
type Gradients<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// (x, u) read and checked against the model's sizes.
fn point(m: &Model, x: &Bound<'_, PyAny>, u: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let (x, u) = (values(x)?, values(u)?);
    let d = m.dims();
    expect_len("x", x.len(), d.nx)?;
    expect_len("u", u.len(), d.nu)?;
    Ok((x, u))
}
