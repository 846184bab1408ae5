//! Model files (features `runtime` and `serde`): the model text, its parameters' values, the
//! solver's settings and the closed loop to run, in one document (TOML, JSON, or any format
//! serde reads), every table closed to unknown keys: [`ModelFile`].

use alloc::{collections::BTreeMap, string::String, vec::Vec};

use serde::{Deserialize, Serialize};

use super::{Model, ModelError};
use crate::settings::Settings;

/// A parameter's value: a number, or the values of an array field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ParameterValue {
    /// A scalar field's value.
    Scalar(f64),
    /// An array field's values.
    Array(Vec<f64>),
}

impl ParameterValue {
    /// The values (one for a scalar).
    pub fn values(&self) -> &[f64] {
        match self {
            ParameterValue::Scalar(v) => core::slice::from_ref(v),
            ParameterValue::Array(v) => v,
        }
    }
}

/// Which solver runs the model.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolverKind {
    /// [`SingleShooting`](crate::SingleShooting): the inputs are the unknowns.
    #[default]
    SingleShooting,
    /// [`MultipleShooting`](crate::MultipleShooting): the states and costates too.
    MultipleShooting,
}

/// The closed loop a model file describes: where it starts and for how long it runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClosedLoopSpec {
    /// The initial state (NX values).
    pub x0: Vec<f64>,
    /// The initialiser's guess of the first inputs (NU values; empty: zeros).
    pub u_guess: Vec<f64>,
    /// Simulated time, s.
    pub duration: f64,
    /// The plant's RK4 steps per sample.
    pub plant_substeps: usize,
}

impl Default for ClosedLoopSpec {
    fn default() -> Self {
        ClosedLoopSpec {
            x0: Vec::new(),
            u_guess: Vec::new(),
            duration: 10.0,
            plant_substeps: 10,
        }
    }
}

/// A model file: the model's text (the derive's attribute syntax), every parameter's value
/// by name, the solver and its settings (the [`Settings`] table, each key optional), and the
/// closed loop to run.
///
/// ```
/// use cgmres::runtime::ModelFile;
///
/// let file: ModelFile = toml::from_str(r##"
///     model = """
///     #[ocp(states(p, v), inputs(a), dynamics(p = v, v = a),
///           stage_cost = 0.5 * (q * p.powi(2) + v.powi(2) + r * a.powi(2)))]
///     struct DoubleIntegrator { q: f64, r: f64 }
///     """
///     [parameters]
///     q = 1.0
///     r = 0.1
///     [settings]
///     sampling_time = 0.001
///     stages = 20
///     horizon = { final_length = 1.0, rate = 0.0 }
///     [closed_loop]
///     x0 = [1.0, 0.0]
///     duration = 2.0
/// "##)?;
/// let model = file.model()?;
/// assert_eq!(model.get("r")?, [0.1]);
/// assert_eq!(file.settings.stages, 20);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// The model, as it would be written for `#[derive(Ocp)]`.
    pub model: String,
    /// Each parameter's value, by the field's name.
    #[serde(default)]
    pub parameters: BTreeMap<String, ParameterValue>,
    /// The solver.
    #[serde(default)]
    pub solver: SolverKind,
    /// Its settings.
    #[serde(default)]
    pub settings: Settings,
    /// The closed loop.
    #[serde(default)]
    pub closed_loop: ClosedLoopSpec,
}

impl ModelFile {
    /// The model, with every parameter set: an error names a parameter the file misses, gives
    /// that the model does not have, or gives with the wrong number of values. A file cannot
    /// give signals: for a model that declares them the program gives the function that
    /// writes them ([`Model::set_signals`]; `run_model` refuses such a file).
    pub fn model(&self) -> Result<Model, ModelError> {
        let mut model = Model::from_text(&self.model)?;
        for (name, value) in &self.parameters {
            model.set_array(name, value.values())?;
        }
        let missing = model
            .parameter_names()
            .find(|n| !self.parameters.contains_key(*n));
        match missing {
            Some(name) => Err(ModelError::MissingParameter(name.into())),
            None => Ok(model),
        }
    }
}
