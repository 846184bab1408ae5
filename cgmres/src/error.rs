//! Error types: one enum per domain, wrapped by [`Error`](enum@Error).

use thiserror::Error;

/// A setting that failed validation. Each variant names the field.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SettingsError {
    /// `stages` (N) must be at least 1.
    #[error("`stages` must be at least 1, got {0}")]
    Stages(usize),
    /// `kmax` must be at least 1.
    #[error("`kmax` must be at least 1, got {0}")]
    Kmax(usize),
    /// A setting that must be finite and strictly positive is not.
    #[error("`{name}` must be finite and > 0, got {value}")]
    NotPositive {
        /// The field's name.
        name: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// A setting that must be finite and non-negative is not.
    #[error("`{name}` must be finite and >= 0, got {value}")]
    Negative {
        /// The field's name.
        name: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// An RK4 integrator (of the stages, or of the prediction over a sample) needs at least one
    /// sub-step.
    #[error("`{name}`: RK4 needs at least 1 sub-step, got {value}")]
    Substeps {
        /// The field's name.
        name: &'static str,
        /// The rejected value.
        value: usize,
    },
}

/// Everything that can go wrong in `cgmres`.
///
/// Numerical trouble found during an update (non-finite values, a GMRES breakdown, a prediction
/// that leaves a barrier's domain) is reported here and leaves the solver's last good solution in
/// place, so the caller may go on with the next sample.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// Invalid settings.
    #[error("invalid settings: {0}")]
    Settings(#[from] SettingsError),
    /// A slice passed in has the wrong length.
    #[error("`{what}` has length {got}, expected {expected}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Its expected length.
        expected: usize,
        /// Its actual length.
        got: usize,
    },
    /// The time passed in is NaN or infinite.
    #[error("the time is not finite ({0})")]
    NonFiniteTime(f64),
    /// An entry of the state passed in is NaN or infinite.
    #[error("state entry {index} is not finite ({value})")]
    NonFiniteState {
        /// Index of the entry.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// An entry of an input vector passed in is NaN or infinite.
    #[error("input entry {index} is not finite ({value})")]
    NonFiniteInput {
        /// Index of the entry.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A problem parameter is NaN or infinite.
    #[error("parameter `{0}` is not finite")]
    NonFiniteParameter(&'static str),
    /// An exogenous signal evaluated over the horizon is NaN or infinite.
    #[error("signal {index} is not finite at t = {time}")]
    NonFiniteSignal {
        /// Index of the signal.
        index: usize,
        /// The time at which it was evaluated.
        time: f64,
    },
    /// The optimality residual F is NaN or infinite (the prediction blew up).
    #[error("the optimality residual is not finite (first at stage {stage})")]
    NonFiniteResidual {
        /// The first stage whose residual is not finite.
        stage: usize,
    },
    /// A given state or costate trajectory holds NaN or infinity.
    #[error("trajectory value {index} is not finite ({value})")]
    NonFiniteTrajectory {
        /// Index into the states followed by the costates.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The continuation direction U̇ came out NaN or infinite.
    #[error("the update direction is not finite")]
    NonFiniteDirection,
    /// GMRES broke down: the Krylov basis or its Hessenberg matrix became singular or non-finite.
    /// At iteration 0 the right-hand side itself is not finite: in an update, the residual's
    /// change over the difference step overflowed (a diverging prediction).
    #[error("GMRES broke down at iteration {iteration}")]
    GmresBreakdown {
        /// The Arnoldi iteration at which it happened.
        iteration: usize,
    },
    /// A sampled reference's data are malformed (see [`Sampled::new`](crate::Sampled::new)).
    #[error("invalid samples: {0}")]
    InvalidSamples(&'static str),
    /// A predicted trajectory left the domain of a log barrier.
    #[error("stage {stage} leaves the domain of the barrier on inequality {constraint} (value {value}, bounds [{lower}, {upper}])")]
    BarrierDomain {
        /// The stage of the horizon.
        stage: usize,
        /// The inequality's index.
        constraint: usize,
        /// The constrained quantity's value.
        value: f64,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
    },
    /// An inequality's bounds or weight are invalid.
    #[error("inequality {index}: {reason}")]
    InvalidInequality {
        /// The inequality's index.
        index: usize,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// An inequality's method (dummy or barrier) differs from the one at construction, which fixed
    /// the number of unknowns.
    #[error("inequality {0} changed method after construction")]
    MethodChanged(usize),
    /// A dense Newton step met a singular Jacobian.
    #[error("the Jacobian of the optimality residual is singular")]
    SingularJacobian,
    /// The stage discretisation is unstable for the model at the initial state: over the
    /// final horizon, the integrator's stage map (stages of `stage_length` seconds) amplifies f's
    /// linearisation by e^`growth`, more than ten times the e^`model` of the model's own flow
    /// (explicit Euler over stages too long for the model's fastest modes: every undamped
    /// oscillation grows by √(1 + (ωτ)²) a stage). The residual would be that of a divergent
    /// rollout. `rk4_substeps` is the fewest RK4 sub-steps (of 1, 2, 4, … 64) that are stable
    /// there; more stages or a shorter horizon also help.
    #[error(
        "{integrator} ({substeps} step(s) a stage) over stages of {stage_length:.3e} s amplifies the model's linearisation \
         at the initial state by e^{growth:.1} over the horizon, where the model itself does by \
         e^{model:.1}: the rollout diverges. {advice}",
        advice = match rk4_substeps {
            Some(n) => alloc::format!(
                "Set `integrator: Integrator::Rk4 {{ substeps: {n} }}` (stable here), or use \
                 more stages or a shorter horizon"
            ),
            None => "Use more stages or a shorter horizon".into(),
        }
    )]
    UnstableDiscretisation {
        /// The integrator of `Settings::integrator`: "Euler" or "Rk4".
        integrator: &'static str,
        /// Its steps per stage.
        substeps: usize,
        /// The final horizon's stage length T/N, in seconds.
        stage_length: f64,
        /// ln of the growth of the discretised rollout over the horizon.
        growth: f64,
        /// ln of the growth of the model's own flow over the horizon.
        model: f64,
        /// The fewest RK4 sub-steps that are stable, if any of 1 to 64.
        rk4_substeps: Option<usize>,
    },
    /// An initialiser was asked to meet terminal equality constraints over a horizon of zero
    /// length (the zero-horizon initialiser, or a growing horizon at the time it starts from):
    /// there Ψ(x(t + T)) = Ψ(x₀), which no input can change, so the optimality conditions have
    /// no solution and their Jacobian is singular. Initialise where the horizon has a length
    /// (`init_newton_gmres` or `init_dense_newton` with a fixed horizon), or state the terminal
    /// condition as a terminal cost or a `terminal_inequality` with a penalty while the horizon
    /// grows.
    #[error(
        "terminal equality constraints cannot be met over a horizon of zero length ({0}): \
         initialise over a fixed horizon by init_newton_gmres or init_dense_newton, or write the \
         terminal condition as a terminal cost or a penalised terminal_inequality"
    )]
    TerminalEqualityWithoutHorizon(&'static str),
    /// `update` was called before an initialiser.
    #[error("the solver has not been initialised (call an `init_*` method first)")]
    NotInitialized,
}

/// `Err(Error::Dimension)` unless `got == expected`.
pub(crate) fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), Error> {
    if got == expected {
        Ok(())
    } else {
        Err(Error::Dimension {
            what,
            expected,
            got,
        })
    }
}

/// `Err(SettingsError::NotPositive)` unless `value` is finite and > 0.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<(), SettingsError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SettingsError::NotPositive { name, value })
    }
}

/// `Err(SettingsError::Negative)` unless `value` is finite and ≥ 0.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<(), SettingsError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(SettingsError::Negative { name, value })
    }
}
