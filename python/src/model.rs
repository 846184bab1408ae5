//! `cgmres.Model`: a model given as text, compiled at run time, its parameters by name.

use std::sync::Mutex;

use cgmres::runtime::{Backend, Model};
use cgmres::{Ocp, QuadraticModel};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use pyo3::IntoPyObjectExt;

use crate::convert::{array1, array2, expect_len, lock, model_error, values};

/// A model read from text at run time: `Model(text, backend="jit", parameters=None)`.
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
}

impl PyModel {
    /// A model object holding `model`, read from `text`.
    pub(crate) fn wrap(model: Model, text: &str) -> Self {
        PyModel {
            model: Mutex::new(model),
            text: text.to_owned(),
        }
    }

    /// A copy of the model (its compiled code shared).
    pub(crate) fn model(&self) -> Model {
        lock(&self.model).clone()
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
    #[pyo3(signature = (text, *, backend = "jit", parameters = None))]
    fn new(
        py: Python<'_>,
        text: &str,
        backend: &str,
        parameters: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let backend = backend_of(backend)?;
        let mut model = py
            .detach(|| Model::from_text_with(text, backend))
            .map_err(|e| model_error(py, e, text))?;
        if let Some(p) = parameters {
            set_parameters(py, &mut model, text, p)?;
        }
        Ok(Self::wrap(model, text))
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
    fn copy(&self) -> Self {
        Self::wrap(self.model(), &self.text)
    }

    fn __copy__(&self) -> Self {
        self.copy()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.copy()
    }

    /// Pickling (for multiprocessing and Dask): the text, the backend and the parameters; the
    /// model is compiled again where it is unpickled.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let this = slf.get();
        let restore = slf.get_type().getattr("_restore")?;
        let args = (
            this.text.clone(),
            this.backend(),
            this.parameter_values(py)?,
        );
        PyTuple::new(py, [restore, args.into_bound_py_any(py)?])
    }

    /// The model from its pickled state (see `__reduce__`).
    #[staticmethod]
    fn _restore(
        py: Python<'_>,
        text: &str,
        backend: &str,
        parameters: &Bound<'_, PyDict>,
    ) -> PyResult<Self> {
        let mut model = Model::from_text_with(text, backend_of(backend)?)
            .map_err(|e| model_error(py, e, text))?;
        // An unset parameter pickles as NaN and is set so again.
        set_parameters(py, &mut model, text, parameters)?;
        Ok(Self::wrap(model, text))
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
        m.f(t, &x, &u, &[], &mut dx);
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
        m.f_x(t, &x, &u, &[], &mut out);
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
        m.f_u(t, &x, &u, &[], &mut out);
        array2(py, &out, u.len())
    }

    /// The stage cost L(t, x, u).
    fn stage_cost(&self, t: f64, x: &Bound<'_, PyAny>, u: &Bound<'_, PyAny>) -> PyResult<f64> {
        let m = lock(&self.model);
        let (x, u) = point(&m, x, u)?;
        Ok(m.stage_cost(t, &x, &u, &[]))
    }

    /// The terminal cost φ(t, x).
    fn terminal_cost(&self, t: f64, x: &Bound<'_, PyAny>) -> PyResult<f64> {
        let m = lock(&self.model);
        let x = values(x)?;
        expect_len("x", x.len(), m.dims().nx)?;
        Ok(m.terminal_cost(t, &x, &[]))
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
        m.h_grad(t, &x, &u, &[], &lmd, &mu, &mut hx, &mut hu);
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
