//! Models given at run time (feature `runtime`): a problem written in `#[derive(Ocp)]`'s
//! attribute syntax, read from text by the derive's own front end (`cgmres-model`: the same
//! rules and the same messages, at line and column), analysed into the derive's schedules, and
//! evaluated by a [`Model`] that implements [`Ocp`] and [`QuadraticModel`], so that both
//! solvers, `sim` and the QP cross-check take it.
//!
//! ```
//! use cgmres::runtime::Model;
//! use cgmres::{Horizon, Settings, SingleShooting, Solver};
//!
//! let mut model = Model::from_text(r#"
//!     #[ocp(states(p, v), inputs(a), dynamics(p = v, v = a),
//!           stage_cost = 0.5 * (q * p.powi(2) + v.powi(2) + r * a.powi(2)),
//!           terminal_cost = 0.5 * (p.powi(2) + v.powi(2)))]
//!     struct DoubleIntegrator { q: f64, r: f64 }
//! "#)?;
//! // Parameters are set by name; one never set is NaN, which the solver refuses.
//! model.set("q", 1.0)?;
//! model.set("r", 0.1)?;
//! let settings = Settings {
//!     sampling_time: 1e-3,
//!     stages: 20,
//!     horizon: Horizon::fixed(1.0),
//!     ..Settings::default()
//! };
//! let mut solver = SingleShooting::new(model, settings)?;
//! solver.init_newton_gmres(0.0, &[1.0, 0.0], &[0.0], &Default::default())?;
//! let info = solver.update(0.0, &[1.0, 0.0])?;
//! assert!(info.error_before < 1e-3 && solver.input()[0] < 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Signals (`signals(..)` with `signal_fn = name`, as the derive takes them) are written by a
//! function the application gives with [`Model::set_signals`]: text cannot name a Rust
//! function, so the text's `signal_fn` only names the one the application supplies.
//!
//! Each method's schedule is a straight-line program: the sums, products, powers
//! and functions of the derived code in the derived code's order, through [`crate::math`], so
//! that a run-time model computes the derived model's values bit for bit. Evaluations allocate
//! nothing: the interpreter's temporaries are allocated when the model is built.

#[cfg(feature = "serde")]
mod file;
#[cfg(feature = "jit")]
mod jit;
mod program;

#[cfg(feature = "serde")]
pub use file::{ClosedLoopSpec, ModelFile, ParameterValue, SolverKind};

use alloc::{boxed::Box, format, string::String, sync::Arc, vec, vec::Vec};
use core::cell::RefCell;
use std::collections::HashSet;
use std::sync::Mutex;

use cgmres_model::analysis::{Bound, Plan};
use cgmres_model::parse::{MethodKind, Problem};
use cgmres_model::Diagnostic;

use crate::model::inequality::{Inequality, Method};
use crate::model::ocp::{Dims, Ocp, QuadraticModel};
use program::{Operand, Program};

/// Why a run-time model could not be built or changed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The text is not a valid model: every mistake, with its line and column, in the
    /// derive's words ([`Diagnostic::render`] shows each with its line and a caret).
    #[error("{}", render(.0))]
    Invalid(Vec<Diagnostic>),
    /// No parameter (field) has this name.
    #[error("the model has no parameter `{0}`")]
    UnknownParameter(String),
    /// A parameter was given a number of values other than its own.
    #[error("parameter `{name}` has {expected} values, given {given}")]
    ParameterLength {
        /// The parameter.
        name: String,
        /// Its number of values (1 for a scalar).
        expected: usize,
        /// The number given.
        given: usize,
    },
    /// Signals were given to a model that declares none.
    #[error(
        "the model declares no signals: declare them with `signals(..)` and `signal_fn = name`"
    )]
    NoSignals,
    /// A model file gives no value for this parameter.
    #[error("the model file gives no value for parameter `{0}`")]
    MissingParameter(String),
}

fn render(d: &[Diagnostic]) -> String {
    let lines: Vec<String> = d.iter().map(|d| d.to_string()).collect();
    lines.join("\n")
}

/// A parameter: a field of the model's struct, scalar or array.
#[derive(Debug, Clone)]
struct Field {
    name: &'static str,
    offset: usize,
    len: Option<usize>,
}

/// The methods of [`Ocp`] and [`QuadraticModel`] a model evaluates, in the order of
/// the model's programs.
const METHODS: [&str; 24] = [
    "f",
    "l_grad",
    "phi_x",
    "f_vjp",
    "constraints",
    "c_vjp",
    "inequalities",
    "inequalities_vjp",
    "h_grad",
    "time_values",
    "terminal_constraints",
    "terminal_constraints_vjp",
    "terminal_inequalities",
    "terminal_inequalities_vjp",
    "f_cached",
    "h_grad_cached",
    "stage_cost",
    "terminal_cost",
    "f_x",
    "f_u",
    "phi_xx",
    "l_hessians",
    // (Not schedules of the analysis: f_cached's program with the Euler step, and
    // h_grad_cached's with inequalities_vjp's and the Euler costate step, see
    // `Program::euler_step` and `Program::costate_step`.)
    "euler_cached",
    "costate_euler_cached",
];

/// Indices into [`METHODS`].
#[derive(Debug, Clone, Copy)]
#[repr(usize)]
enum M {
    F,
    LGrad,
    PhiX,
    FVjp,
    Constraints,
    CVjp,
    Inequalities,
    InequalitiesVjp,
    HGrad,
    TimeValues,
    TerminalConstraints,
    TerminalConstraintsVjp,
    TerminalInequalities,
    TerminalInequalitiesVjp,
    FCached,
    HGradCached,
    StageCost,
    TerminalCost,
    FX,
    FU,
    PhiXx,
    LHessians,
    EulerCached,
    CostateEulerCached,
}

/// A run-time model's signal function: writes w(t) into its slice.
type SignalFn = dyn Fn(f64, &mut [f64]) + Send + Sync;

/// An inequality's declaration: the program of its bounds, weight and δ (parameters only).
#[derive(Debug, Clone)]
struct Declaration {
    program: Program,
    lower: Option<Operand>,
    upper: Option<Operand>,
    weight: Operand,
    delta: Option<Operand>,
    method: MethodKind,
}

/// A problem given at run time, evaluated from its analysed schedules (see the [module
/// documentation](self)). It implements [`Ocp`] and [`QuadraticModel`]; its sizes are
/// [`dims`](Ocp::dims) (the trait's constants are 0).
pub struct Model {
    name: String,
    /// The states', the inputs' and the signals' names.
    names: [Vec<String>; 3],
    /// What writes the signals w(t), where the application gave it ([`Model::set_signals`]).
    signals: Option<Arc<SignalFn>>,
    dims: Dims,
    fields: Vec<Field>,
    params: Vec<f64>,
    programs: Vec<Program>,
    bounds: Vec<Declaration>,
    terminal_bounds: Vec<Declaration>,
    input_boxes: Vec<Vec<usize>>,
    /// The interpreter's temporaries, as many as the longest program needs. Boxed, so that
    /// the model holds no cell inline: a shared borrow of it is then read-only to the
    /// optimiser, which keeps its sizes and entry points out of memory across the calls into
    /// compiled code (12 % fewer instructions per cart-pole update).
    temps: Box<RefCell<Vec<f64>>>,
    /// The programs as machine code, where they were compiled (the code's owner), and each
    /// method's entry point with the lengths it reads, by [`M`].
    #[cfg(feature = "jit")]
    compiled: Option<Arc<jit::Compiled>>,
    #[cfg(feature = "jit")]
    entries: [Option<jit::Entry>; METHODS.len()],
}

/// A copy shares the compiled code; its parameters are its own.
impl Clone for Model {
    fn clone(&self) -> Self {
        Model {
            name: self.name.clone(),
            names: self.names.clone(),
            signals: self.signals.clone(),
            dims: self.dims,
            fields: self.fields.clone(),
            params: self.params.clone(),
            programs: self.programs.clone(),
            bounds: self.bounds.clone(),
            terminal_bounds: self.terminal_bounds.clone(),
            input_boxes: self.input_boxes.clone(),
            temps: Box::new(RefCell::new(vec![0.0; self.temps.borrow().len()])),
            #[cfg(feature = "jit")]
            compiled: self.compiled.clone(),
            #[cfg(feature = "jit")]
            entries: self.entries,
        }
    }
}

/// How a [`Model`] evaluates its methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// Machine code compiled in-process by Cranelift when the model is built (feature `jit`):
    /// the default where it is available.
    Jit,
    /// The portable interpreter of the same programs, with the same results.
    Interpreter,
}

impl core::fmt::Debug for Model {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Model")
            .field("name", &self.name)
            .field("dims", &self.dims)
            .field("params", &self.params)
            .finish_non_exhaustive()
    }
}

/// A parameter's name, kept for the life of the program (the solver reports a non-finite
/// parameter by a `&'static str`): each distinct name is stored once.
fn intern(name: &str) -> &'static str {
    static NAMES: Mutex<Option<HashSet<&'static str>>> = Mutex::new(None);
    let mut names = NAMES.lock().unwrap_or_else(|e| e.into_inner());
    let names = names.get_or_insert_with(HashSet::new);
    if let Some(n) = names.get(name) {
        return n;
    }
    let n: &'static str = Box::leak(name.into());
    names.insert(n);
    n
}

impl Model {
    /// Reads a model from text: a struct with its `#[ocp(...)]` attributes, as it would be
    /// written for `#[derive(Ocp)]` (its `f64` and `[f64; N]` fields are the parameters, each NaN
    /// until [`set`](Self::set)).
    ///
    /// With the feature `jit` its methods are compiled to machine code (the chain of 10
    /// masses in tens of milliseconds); without it, or where the host has no Cranelift back
    /// end, they are interpreted ([`backend`](Self::backend) says which).
    pub fn from_text(text: &str) -> Result<Self, ModelError> {
        Self::from_text_with(text, Backend::Jit)
    }

    /// [`from_text`](Self::from_text) with the backend chosen: [`Backend::Interpreter`]
    /// compiles nothing (the JIT's reference, and the choice where compile time matters more
    /// than evaluation time).
    pub fn from_text_with(text: &str, backend: Backend) -> Result<Self, ModelError> {
        let (problem, plan) = cgmres_model::from_text(text).map_err(ModelError::Invalid)?;
        #[allow(unused_mut)]
        let mut model = Self::from_plan(&problem, &plan)?;
        #[cfg(feature = "jit")]
        if backend == Backend::Jit {
            let programs: Vec<&Program> = model.programs.iter().collect();
            // (A host Cranelift cannot compile for keeps the interpreter.)
            if let Ok(compiled) = jit::Compiled::new(&programs) {
                for (k, entry) in model.entries.iter_mut().enumerate() {
                    *entry = Some(compiled.entry(k, &model.programs[k]));
                }
                model.compiled = Some(Arc::new(compiled));
            }
        }
        let _ = backend;
        Ok(model)
    }

    /// How the model evaluates its methods: [`Backend::Jit`] where they were compiled.
    pub fn backend(&self) -> Backend {
        #[cfg(feature = "jit")]
        if self.compiled.is_some() {
            return Backend::Jit;
        }
        Backend::Interpreter
    }

    fn from_plan(problem: &Problem, plan: &Plan) -> Result<Self, ModelError> {
        let mut offset = 0;
        let fields: Vec<Field> = problem
            .fields
            .iter()
            .map(|f| {
                let field = Field {
                    name: intern(&f.ident.to_string()),
                    offset,
                    len: f.len,
                };
                offset += f.len.unwrap_or(1);
                field
            })
            .collect();
        let param = |f: usize, e: Option<usize>| fields[f].offset + e.unwrap_or(0);
        let mut programs: Vec<Program> = METHODS
            .iter()
            .map(|name| {
                let method = plan.methods.iter().find(|m| m.name == *name);
                method.map_or_else(Program::default, |m| Program::new(m, &param))
            })
            .collect();
        // f_cached's slices: x, u, w, time; xdot, cache.
        programs[M::EulerCached as usize] = programs[M::FCached as usize].euler_step(0, 0);
        programs[M::CostateEulerCached as usize] =
            programs[M::HGradCached as usize].costate_step(&programs[M::InequalitiesVjp as usize]);
        let declare = |b: &Bound| {
            let program = Program::new(&bound_method(b), &param);
            let at = |id| program_operand(b, id, &param);
            Declaration {
                lower: b.lower.map(at),
                upper: b.upper.map(at),
                weight: at(b.weight),
                delta: b.delta.map(at),
                method: b.method,
                program,
            }
        };
        let bounds: Vec<Declaration> = plan.bounds.iter().map(declare).collect();
        let terminal_bounds: Vec<Declaration> = plan.terminal_bounds.iter().map(declare).collect();
        let temps = programs
            .iter()
            .chain(bounds.iter().map(|b| &b.program))
            .chain(terminal_bounds.iter().map(|b| &b.program))
            .map(|p| p.temps)
            .max()
            .unwrap_or(0);
        // Declared names where each is one value; `x[k]` and `u[k]` where arrays are declared.
        let names = |decls: &[cgmres_model::parse::Decl], n: usize, fallback: &str| {
            if decls.len() == n && decls.iter().all(|d| d.len.is_none()) {
                decls.iter().map(|d| d.ident.to_string()).collect()
            } else {
                (0..n).map(|k| format!("{fallback}[{k}]")).collect()
            }
        };
        Ok(Model {
            name: problem.ident.to_string(),
            names: [
                names(&problem.states, plan.nx, "x"),
                names(&problem.inputs, plan.nu, "u"),
                names(&problem.signals, plan.nw, "w"),
            ],
            signals: None,
            dims: Dims {
                nx: plan.nx,
                nu: plan.nu,
                nc: plan.nc,
                ni: plan.ni,
                nw: plan.nw,
                ntc: plan.ntc,
                nti: plan.nti,
                np: offset,
                ncache: plan.ncache,
                ntime: plan.ntime,
            },
            fields,
            params: vec![f64::NAN; offset],
            programs,
            bounds,
            terminal_bounds,
            input_boxes: plan.input_boxes.clone(),
            temps: Box::new(RefCell::new(vec![0.0; temps])),
            #[cfg(feature = "jit")]
            compiled: None,
            #[cfg(feature = "jit")]
            entries: [None; METHODS.len()],
        })
    }

    /// The struct's name in the text.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The states' names, in order (`x[k]` where the model declares arrays).
    pub fn state_names(&self) -> &[String] {
        &self.names[0]
    }

    /// The inputs' names, in order (`u[k]` where the model declares arrays).
    pub fn input_names(&self) -> &[String] {
        &self.names[1]
    }

    /// The signals' names, in order (`w[k]` where the model declares arrays).
    pub fn signal_names(&self) -> &[String] {
        &self.names[2]
    }

    /// Gives the function that writes the signals w(t) (as many values as
    /// [`signal_names`](Self::signal_names)) for a model that declares signals: the text's
    /// `signal_fn = name` names it, and a model read at run time takes it here. A copy of the
    /// model shares it. Until it is given every signal reads NaN, which the solver refuses
    /// ([`Error::NonFiniteSignal`](crate::Error::NonFiniteSignal)). The solver samples it at
    /// the stages of each time grid an update evaluates on (with RK4 stages also at the
    /// sub-steps) and keeps the samples for the other evaluations on that grid: for an update
    /// that allocates nothing, it allocates nothing either. A model without signals refuses it
    /// ([`ModelError::NoSignals`]).
    pub fn set_signals(
        &mut self,
        signals: impl Fn(f64, &mut [f64]) + Send + Sync + 'static,
    ) -> Result<(), ModelError> {
        if self.dims.nw == 0 {
            return Err(ModelError::NoSignals);
        }
        self.signals = Some(Arc::new(signals));
        Ok(())
    }

    /// The parameters' names, in field order.
    pub fn parameter_names(&self) -> impl Iterator<Item = &str> + '_ {
        self.fields.iter().map(|f| f.name)
    }

    fn field(&self, name: &str) -> Result<&Field, ModelError> {
        self.fields
            .iter()
            .find(|f| f.name == name)
            .ok_or_else(|| ModelError::UnknownParameter(name.into()))
    }

    /// The length of parameter `name`: `Some(n)` for an array field `[f64; n]`, `None` for a
    /// scalar.
    pub fn parameter_len(&self, name: &str) -> Result<Option<usize>, ModelError> {
        Ok(self.field(name)?.len)
    }

    /// The values of parameter `name` (one for a scalar).
    pub fn get(&self, name: &str) -> Result<&[f64], ModelError> {
        let f = self.field(name)?;
        Ok(&self.params[f.offset..f.offset + f.len.unwrap_or(1)])
    }

    /// Sets the scalar parameter `name` (an array's values are set by
    /// [`set_array`](Self::set_array)).
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ModelError> {
        self.set_array(name, &[value])
    }

    /// Sets parameter `name` to `values` (as many as it has: one for a scalar).
    pub fn set_array(&mut self, name: &str, values: &[f64]) -> Result<(), ModelError> {
        let f = self.field(name)?;
        let (offset, expected) = (f.offset, f.len.unwrap_or(1));
        if values.len() != expected {
            return Err(ModelError::ParameterLength {
                name: name.into(),
                expected,
                given: values.len(),
            });
        }
        self.params[offset..offset + expected].copy_from_slice(values);
        Ok(())
    }

    /// Runs method `m` with the interpreter (out of line: the methods inline only their
    /// compiled path, see `run!`).
    #[inline(never)]
    fn interpret<const I: usize, const O: usize>(
        &self,
        m: M,
        t: f64,
        inputs: [&[f64]; I],
        mut outputs: [&mut [f64]; O],
    ) -> f64 {
        let mut temps = self.temps.borrow_mut();
        self.programs[m as usize].run(t, &inputs, &mut outputs, &self.params, &mut temps)
    }

    /// The bounds and method of a declaration, with its parameters as they are.
    fn declared(&self, d: &Declaration) -> Inequality {
        let mut temps = self.temps.borrow_mut();
        d.program.run(0.0, &[], &mut [], &self.params, &mut temps);
        let v = |o: Operand| match o {
            Operand::Const(c) => c,
            Operand::Param(k) => self.params[k],
            Operand::Temp(k) => temps[k],
            // (Declarations read parameters only: the analysis checks them so.)
            Operand::T | Operand::Input { .. } => f64::NAN,
        };
        let lower = d.lower.map_or(f64::NEG_INFINITY, v);
        let upper = d.upper.map_or(f64::INFINITY, v);
        let weight = v(d.weight);
        let method = match d.method {
            MethodKind::Dummy => Method::Dummy { weight },
            MethodKind::Barrier => Method::Barrier { weight },
            MethodKind::Relaxed => Method::RelaxedBarrier {
                weight,
                delta: d.delta.map_or(f64::NAN, v),
            },
            MethodKind::Penalty => Method::Penalty { weight },
            MethodKind::SemiSmooth => Method::SemiSmooth { weight },
        };
        Inequality::new(lower, upper, method)
    }
}

/// A bound's schedule as a method without slices, so that [`Program::new`] takes it.
fn bound_method(b: &Bound) -> cgmres_model::analysis::Method {
    cgmres_model::analysis::Method {
        name: "declaration",
        of: cgmres_model::analysis::Trait::Ocp,
        always: false,
        slices: Vec::new(),
        outputs: cgmres_model::analysis::Outputs::Slices(Vec::new()),
        given: Vec::new(),
        schedule: b.schedule.clone(),
    }
}

/// Where a declaration's value `id` is after its program.
fn program_operand(b: &Bound, id: usize, param: &dyn Fn(usize, Option<usize>) -> usize) -> Operand {
    use cgmres_symbolic::{Sym, Value};
    match b.schedule.get(id) {
        Value::Const(c) => Operand::Const(c),
        Value::Temp(k) => Operand::Temp(k),
        Value::Leaf(Sym::Param(f, e)) => Operand::Param(param(f, e)),
        Value::Leaf(_) | Value::Given(_) => Operand::Const(f64::NAN),
    }
}

/// Runs method `$m` of `$model` with its inputs and outputs in signature order: its compiled
/// code where it has it, else the interpreter. (A macro, so that each branch builds its own
/// arguments: the compiled path passes only the slices' addresses.)
macro_rules! run {
    ($model:expr, $m:expr, $t:expr, [$($i:expr),*], [$($o:expr),*]) => {{
        let model: &Model = $model;
        #[cfg(feature = "jit")]
        if let Some(entry) = &model.entries[$m as usize] {
            entry.call($t, [$($i),*], [$($o),*], &model.params)
        } else {
            model.interpret($m, $t, [$($i),*], [$($o),*])
        }
        #[cfg(not(feature = "jit"))]
        model.interpret($m, $t, [$($i),*], [$($o),*])
    }};
}

impl Ocp for Model {
    const NX: usize = 0;
    const NU: usize = 0;
    // Compiled or interpreted, every method is a call.
    const OUT_OF_LINE: bool = true;

    #[inline(always)]
    fn dims(&self) -> Dims {
        self.dims
    }

    fn signals(&self, t: f64, w: &mut [f64]) {
        match &self.signals {
            Some(signals) => signals(t, w),
            None => w.fill(f64::NAN),
        }
    }

    fn nonfinite_parameter(&self) -> Option<&'static str> {
        self.fields
            .iter()
            .find(|f| {
                let values = &self.params[f.offset..f.offset + f.len.unwrap_or(1)];
                values.iter().any(|v| !v.is_finite())
            })
            .map(|f| f.name)
    }

    fn parameters(&self, p: &mut [f64]) {
        p.copy_from_slice(&self.params);
    }

    fn set_parameters(&mut self, p: &[f64]) {
        self.params.copy_from_slice(p);
    }

    #[inline(always)]
    fn f(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], xdot: &mut [f64]) {
        run!(self, M::F, t, [x, u, w], [xdot]);
    }

    #[inline(always)]
    fn l_grad(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        run!(self, M::LGrad, t, [x, u, w], [out_x, out_u]);
    }

    #[inline(always)]
    fn phi_x(&self, t: f64, x: &[f64], w: &[f64], out: &mut [f64]) {
        run!(self, M::PhiX, t, [x, w], [out]);
    }

    #[inline(always)]
    fn f_vjp(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        v: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        run!(self, M::FVjp, t, [x, u, w, v], [out_x, out_u]);
    }

    #[inline(always)]
    fn constraints(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], c: &mut [f64]) {
        run!(self, M::Constraints, t, [x, u, w], [c]);
    }

    #[inline(always)]
    fn c_vjp(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        mu: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        run!(self, M::CVjp, t, [x, u, w, mu], [out_x, out_u]);
    }

    fn inequality(&self, i: usize) -> Option<Inequality> {
        self.bounds.get(i).map(|d| self.declared(d))
    }

    fn input_bounds(&self, k: usize) -> (f64, f64) {
        let mut b = (f64::NEG_INFINITY, f64::INFINITY);
        for &i in self.input_boxes.get(k).into_iter().flatten() {
            let q = self.declared(&self.bounds[i]);
            b = (b.0.max(q.lower), b.1.min(q.upper));
        }
        b
    }

    #[inline(always)]
    fn inequalities(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], z: &mut [f64]) {
        run!(self, M::Inequalities, t, [x, u, w], [z]);
    }

    #[inline(always)]
    fn inequalities_vjp(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        v: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        run!(self, M::InequalitiesVjp, t, [x, u, w, v], [out_x, out_u]);
    }

    #[inline(always)]
    fn terminal_constraints(&self, t: f64, x: &[f64], w: &[f64], psi: &mut [f64]) {
        run!(self, M::TerminalConstraints, t, [x, w], [psi]);
    }

    #[inline(always)]
    fn terminal_constraints_vjp(&self, t: f64, x: &[f64], w: &[f64], v: &[f64], out: &mut [f64]) {
        run!(self, M::TerminalConstraintsVjp, t, [x, w, v], [out]);
    }

    fn terminal_inequality(&self, i: usize) -> Option<Inequality> {
        self.terminal_bounds.get(i).map(|d| self.declared(d))
    }

    #[inline(always)]
    fn terminal_inequalities(&self, t: f64, x: &[f64], w: &[f64], z: &mut [f64]) {
        run!(self, M::TerminalInequalities, t, [x, w], [z]);
    }

    #[inline(always)]
    fn terminal_inequalities_vjp(&self, t: f64, x: &[f64], w: &[f64], v: &[f64], out: &mut [f64]) {
        run!(self, M::TerminalInequalitiesVjp, t, [x, w, v], [out]);
    }

    #[inline(always)]
    fn h_grad(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        lambda: &[f64],
        mu: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        run!(self, M::HGrad, t, [x, u, w, lambda, mu], [out_x, out_u]);
    }

    #[inline(always)]
    fn time_values(&self, t: f64, w: &[f64], out: &mut [f64]) {
        run!(self, M::TimeValues, t, [w], [out]);
    }

    #[inline(always)]
    fn f_cached(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        time: &[f64],
        xdot: &mut [f64],
        cache: &mut [f64],
    ) {
        run!(self, M::FCached, t, [x, u, w, time], [xdot, cache]);
    }

    #[inline(always)]
    fn euler_cached(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        time: &[f64],
        dt: f64,
        x_next: &mut [f64],
        cache: &mut [f64],
    ) {
        let dt = [dt];
        run!(
            self,
            M::EulerCached,
            t,
            [x, u, w, time, &dt],
            [x_next, cache]
        );
    }

    #[inline(always)]
    fn costate_euler_cached(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        time: &[f64],
        lambda_next: &[f64],
        mu: &[f64],
        cache: &[f64],
        nu: &[f64],
        dtau: f64,
        _gx: &mut [f64],
        out_u: &mut [f64],
        lambda: &mut [f64],
    ) {
        let dtau = [dtau];
        run!(
            self,
            M::CostateEulerCached,
            t,
            [x, u, w, time, lambda_next, mu, cache, nu, &dtau],
            [out_u, lambda]
        );
    }

    #[inline(always)]
    fn h_grad_cached(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        time: &[f64],
        lambda: &[f64],
        mu: &[f64],
        cache: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        run!(
            self,
            M::HGradCached,
            t,
            [x, u, w, time, lambda, mu, cache],
            [out_x, out_u]
        );
    }
}

impl QuadraticModel for Model {
    fn stage_cost(&self, t: f64, x: &[f64], u: &[f64], w: &[f64]) -> f64 {
        run!(self, M::StageCost, t, [x, u, w], [])
    }

    fn terminal_cost(&self, t: f64, x: &[f64], w: &[f64]) -> f64 {
        run!(self, M::TerminalCost, t, [x, w], [])
    }

    fn f_x(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], out: &mut [f64]) {
        run!(self, M::FX, t, [x, u, w], [out]);
    }

    fn f_u(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], out: &mut [f64]) {
        run!(self, M::FU, t, [x, u, w], [out]);
    }

    fn phi_xx(&self, t: f64, x: &[f64], w: &[f64], out: &mut [f64]) {
        run!(self, M::PhiXx, t, [x, w], [out]);
    }

    fn l_hessians(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        lxx: &mut [f64],
        lxu: &mut [f64],
        luu: &mut [f64],
    ) {
        run!(self, M::LHessians, t, [x, u, w], [lxx, lxu, luu]);
    }
}

/// A model moves between threads (a sweep's workers, Python's released GIL).
const _: () = {
    const fn send<T: Send>() {}
    send::<Model>();
};
