//! The words of the `#[ocp(...)]` syntax.

pub(crate) const OCP: &str = "ocp";
pub(crate) const STATES: &str = "states";
pub(crate) const INPUTS: &str = "inputs";
pub(crate) const SIGNALS: &str = "signals";
pub(crate) const SIGNAL_FN: &str = "signal_fn";
pub(crate) const DYNAMICS: &str = "dynamics";
pub(crate) const STAGE_COST: &str = "stage_cost";
pub(crate) const TERMINAL_COST: &str = "terminal_cost";
pub(crate) const EQUALITY: &str = "equality";
pub(crate) const INEQUALITY: &str = "inequality";
pub(crate) const TERMINAL_EQUALITY: &str = "terminal_equality";
pub(crate) const TERMINAL_INEQUALITY: &str = "terminal_inequality";
pub(crate) const LOWER: &str = "lower";
pub(crate) const UPPER: &str = "upper";
pub(crate) const DUMMY: &str = "dummy";
pub(crate) const BARRIER: &str = "barrier";
pub(crate) const SEMISMOOTH: &str = "semismooth";
pub(crate) const RELAXED: &str = "relaxed";
pub(crate) const DELTA: &str = "delta";
pub(crate) const PENALTY: &str = "penalty";
/// `#[ocp(skip)]` on a field.
pub(crate) const SKIP: &str = "skip";
/// The time, usable in every expression.
pub(crate) const TIME: &str = "t";

/// The methods an expression may call, with their arities after the receiver.
pub(crate) const METHODS: &[(&str, usize)] = &[
    ("sin", 0),
    ("cos", 0),
    ("tan", 0),
    ("exp", 0),
    ("ln", 0),
    ("sqrt", 0),
    ("abs", 0),
    ("tanh", 0),
    ("sinh", 0),
    ("cosh", 0),
    ("asin", 0),
    ("acos", 0),
    ("atan", 0),
    ("log10", 0),
    ("softplus", 0),
    ("powi", 1),
    ("powf", 1),
    ("atan2", 1),
    ("hypot", 1),
    ("min", 1),
    ("max", 1),
    ("clamp", 2),
];

/// The constants of `f64::consts` (also usable as `std::f64::consts::NAME`).
pub(crate) const CONSTS: &[(&str, f64)] = &[
    ("PI", std::f64::consts::PI),
    ("TAU", std::f64::consts::TAU),
    ("E", std::f64::consts::E),
    ("SQRT_2", std::f64::consts::SQRT_2),
    ("FRAC_PI_2", std::f64::consts::FRAC_PI_2),
    ("FRAC_PI_4", std::f64::consts::FRAC_PI_4),
    ("LN_2", std::f64::consts::LN_2),
    ("LN_10", std::f64::consts::LN_10),
];
