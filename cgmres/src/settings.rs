//! Solver settings, validated once at construction.

use crate::error::{non_negative, positive, SettingsError};
use crate::horizon::Horizon;

/// How the prediction model is discretised over one stage of the horizon.
///
/// Both come with their exact discrete adjoint, so the residual the solver drives to zero is the
/// true gradient of the discretised problem.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Integrator {
    /// Explicit Euler, `x⁺ = x + Δτ·f(t, x, u)`: Ohtsuka's and AutoGenU's discretisation.
    Euler,
    /// Classical fourth-order Runge–Kutta with `substeps` equal steps per stage, the input held
    /// constant over the stage. Use it for stiff models where Euler is unstable at the stage length.
    Rk4 {
        /// Number of RK4 steps per stage (≥ 1).
        substeps: usize,
    },
    /// The default stage map: explicit Euler where it is stable for the model, otherwise RK4
    /// with the fewest sub-steps (1, 2, 4, … 64) that are, decided by each initialiser from f's
    /// Jacobian at its initial state and guess (the check `Error::UnstableDiscretisation`
    /// reports for an integrator set explicitly; `init_with_solution`, which has no state, keeps
    /// the choice before it, Euler at first). [`Solver::integrator`](crate::Solver::integrator)
    /// says which it chose. Models that Euler integrates stably keep Euler's cost; a chain of
    /// masses whose modes Euler cannot integrate over the stage runs RK4 instead of diverging.
    /// As the prediction integrator ([`Prediction::integrator`], its default) it is RK4 over the
    /// sample with the fewest sub-steps m (at most 64) for which Δt/m·ρ ≤ 1, ρ an upper bound
    /// of the spectral radius of ∂f/∂x at the initialiser's state and guess (one sub-step
    /// until an initialiser from a state has decided; `init_with_solution` keeps the choice
    /// before it).
    Auto,
}

impl Integrator {
    /// Steps per stage (`Auto` before an initialiser resolves it: Euler's one).
    pub(crate) fn substeps(self) -> usize {
        match self {
            Integrator::Euler | Integrator::Auto => 1,
            Integrator::Rk4 { substeps } => substeps,
        }
    }

    /// The integrator as a solver starts with it: `Auto` is Euler until an initialiser decides.
    pub(crate) fn resolved(self) -> Integrator {
        match self {
            Integrator::Auto => Integrator::Euler,
            other => other,
        }
    }
}

/// Which input the plant holds over the sample [t, t + Δt) after an update at t, as the
/// update's prediction of the next measured state assumes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum HeldInput {
    /// The first input of the solution the update steps from (after any recovery), as it is:
    /// Ohtsuka's and AutoGenU's prediction ẋ = f(t, x, u(t)).
    /// [`Solver::current_input`](crate::Solver::current_input) is its projection onto the box
    /// (the same inside it). The default.
    #[default]
    Current,
    /// The updated solution's first input, projected onto its box: what
    /// [`Solver::projected_input`](crate::Solver::projected_input) returns after the update (the
    /// input AutoGenU applies), predicted to first order as u₀ + Δt·u̇₀ from the direction the
    /// update starts with.
    Updated,
}

/// How an update predicts the measured state at the next sample, x(t + Δt): the point its
/// continuation step aims at (through ẋ, the mean rate over the sample) and where
/// `error_after` is measured.
///
/// The default is RK4 over the sample ([`Integrator::Auto`]: sub-steps enough for the model's
/// fastest rates) holding the current input. The reference implementation predicts by explicit
/// Euler, whose error, about Δt²/2·ẍ plus Δt²·f_u·u̇ when the plant receives the updated input,
/// is invisible where the optimality error depends little on the state; single shooting over
/// the horizon of an unstable plant amplifies it. On the cart-pole balancing after a 1 m
/// setpoint step (T = 1 s, N = 50, the plant receiving the updated input), ‖F‖ at the start of
/// each update is a median 340 times the `error_after` the update before measured at its
/// predicted state with Euler, 2.3 times with RK4 and [`HeldInput::Updated`]
/// (`tests/prediction.rs`). RK4 costs four evaluations of f per sub-step instead of one,
/// negligible beside F. `input` also decides what the plant should receive: [`Solver::applied_input`](crate::Solver::applied_input) returns that input,
/// and `sim::simulate` applies it.
///
/// ```
/// use cgmres::{HeldInput, Integrator, Prediction, Settings};
/// let s = Settings {
///     prediction: Prediction {
///         integrator: Integrator::Rk4 { substeps: 1 },
///         input: HeldInput::Updated,
///     },
///     ..Settings::default()
/// };
/// assert!(s.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct Prediction {
    /// How the model is integrated over the sampling time (RK4's `substeps` per sample).
    /// Default [`Integrator::Auto`]: RK4 with sub-steps chosen by the initialiser.
    pub integrator: Integrator,
    /// The input held over the sample. Default [`HeldInput::Current`].
    pub input: HeldInput,
}

impl Prediction {
    /// Explicit Euler over the sample holding the current input, ẋ = f(t, x, u(t)): Ohtsuka's
    /// and the reference implementation's prediction.
    pub const EULER: Prediction = Prediction {
        integrator: Integrator::Euler,
        input: HeldInput::Current,
    };

    /// RK4 over the sample (one step), holding `input`: the exact prediction of a plant that
    /// holds that input, as [`Solver::applied_input`](crate::Solver::applied_input) gives it.
    pub fn holding(input: HeldInput) -> Self {
        Prediction {
            integrator: Integrator::Rk4 { substeps: 1 },
            input,
        }
    }
}

impl Default for Prediction {
    fn default() -> Self {
        Prediction {
            integrator: Integrator::Auto,
            input: HeldInput::default(),
        }
    }
}

/// Settings of the continuation solver.
///
/// ```
/// use cgmres::{Horizon, Integrator, Settings};
/// let s = Settings {
///     sampling_time: 1e-3,
///     stages: 100,
///     horizon: Horizon::growing(2.0, 1.0),
///     integrator: Integrator::Euler,
///     ..Settings::default()
/// };
/// assert!(s.validate().is_ok());
/// assert!(Settings { stages: 0, ..s }.validate().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct Settings {
    /// Δt: the time between two updates, in seconds (> 0). Default 1e-3.
    pub sampling_time: f64,
    /// ζ: the continuation's stabilisation gain, in 1/s (> 0); F decays like e^(−ζt). Default
    /// `None`: ζ = 1/Δt, whatever the sampling time (see [`zeta`](Self::zeta)). Each update
    /// multiplies F by about 1 − ζΔt to first order, so ζΔt ≥ 2 makes it grow; below 1 it
    /// converges more slowly and more safely far from the solution (a swing-up).
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub zeta: Option<f64>,
    /// h: the forward-difference step of the matrix-free products (> 0). Default 1e-8.
    pub fd_step: f64,
    /// kmax: the number of GMRES iterations per update (≥ 1; clipped to the number of unknowns).
    /// Default 10.
    pub kmax: usize,
    /// Relative GMRES residual at which the iterations stop before kmax (≥ 0; 0 runs all kmax).
    /// Default 0.
    pub gmres_tolerance: f64,
    /// N: the number of stages of the horizon (≥ 1). Default 50.
    pub stages: usize,
    /// The horizon length as a function of time. Default fixed, 1 s.
    pub horizon: Horizon,
    /// The stage integrator. Default [`Integrator::Auto`]: Euler where it is stable for the
    /// model, RK4 where it is not.
    pub integrator: Integrator,
    /// Whether `update` also evaluates ‖F‖ for the new solution at the predicted next time and
    /// state (one more residual evaluation). Default true.
    pub measure_error_after: bool,
    /// Bounded recovery when tracking is lost. Default [`Recovery::ON`].
    pub recovery: Recovery,
    /// How the next measured state is predicted. Default: RK4 over the sample with the
    /// initialiser's sub-steps ([`Integrator::Auto`]), holding the current input.
    pub prediction: Prediction,
    /// Whether the continuation's GMRES is right-preconditioned on the dummy inputs' rows:
    /// `Some(true)` at every update, `Some(false)` never. Default `None`: where the stages are
    /// RK4 (set, or chosen by [`Integrator::Auto`]), not with Euler stages.
    ///
    /// Each stage's block of inputs, dummy inputs s and multipliers μ is solved as the
    /// closed-form dummies eliminate it, read at the update's base point: GMRES then solves
    /// A·P⁻¹·w = b and the step is P⁻¹·w, with the same residual. Near an active bound
    /// (s → 0, μ = r/(2s)) a dummy's rows spread A's spectrum like r/s, a different value at
    /// every stage, and unpreconditioned GMRES needs an iteration for each: the continuation's
    /// step then raises ‖F‖ where it should lower it, and recovery spends its budget at most
    /// updates. With it, every run of the stress suite comes back within 200 ms at defaults;
    /// without it the flagship's dummy-bounded torque impulse takes 1.9 s in single shooting
    /// and 1.0 s in multiple shooting (`tests/stress.rs`). Its exact solve can overshoot far
    /// from the solution; recovery's guard ([`Settings::recovery`]) shortens a step that makes
    /// the error worse. Recovery's own Newton directions are not preconditioned.
    ///
    /// **Its cost** per update: per stage, a vector–Jacobian product of the inequalities for
    /// each dummy and M's factorisation (diagonal where each bound is on one input or on the
    /// state, an NU × NU Cholesky otherwise); per GMRES iteration, one pass over U. An RK4
    /// stage costs four evaluations of f and their adjoints, and this is about 5 % more
    /// instructions per update (the cart-pole with RK4 stages); an Euler stage is cheap beside
    /// it, and on the hexacopter and the cart-pole in multiple shooting it is about a third
    /// more (BENCHMARKS.md), which is why Euler stages are not preconditioned by default.
    /// **Choose `Some(true)`** where Euler-stage dummy-bounded inputs sit at their bounds while
    /// the loop tracks (the stress suite's tuned runs). Nothing without dummy inputs, nor in
    /// multiple shooting with [`Dummies::ClosedForm`](crate::Dummies::ClosedForm), which has no
    /// dummy unknowns.
    pub precondition_dummies: Option<bool>,
    /// Whether a changed parameter ([`Ocp::parameters`](crate::Ocp::parameters): a setpoint, a
    /// weight or a bound set through `ocp_mut` between updates) is followed as a path from the
    /// values the solution was made for, over as many updates as the continuation needs to keep
    /// tracking, rather than jumped to. Default true.
    ///
    /// Each update then works at a point p₀ + s·(p − p₀) where ‖F‖ is about a level that grows
    /// while the continuation contracts F well and shrinks where it does not
    /// ([`UpdateInfo::parameter_fraction`](crate::UpdateInfo::parameter_fraction) says where);
    /// a small change is taken at once. It costs one residual evaluation at each update whose
    /// parameters differ from the solution's, nothing otherwise. Turn it off where a parameter
    /// must take effect at the next sample whatever the optimality error (and shape the change
    /// yourself, for example with [`RateLimited`](crate::RateLimited)).
    pub follow_parameters: bool,
}

/// Bounded recovery inside `update`, for an update whose starting point has lost track: when
/// the optimality error of the solution it starts from exceeds `threshold`, the update spends at
/// most its [`budget`](Self::budget) of extra residual evaluations, at the measured (t, x),
/// before and after its continuation step.
///
/// - **Newton first.** Damped Newton–GMRES on the single-shooting residual: each direction up to
///   `krylov` products (in single shooting inexact: GMRES stops once its model of F is at a
///   quarter of the threshold), then trial points along it (the full step, halved while ‖F‖
///   does not fall), each one evaluation, until ‖F‖ is at most half the threshold. A point is
///   taken only where it lowers ‖F‖. Before that, a dummy input collapsed below a tenth of its
///   consistent value √(−ψ(z)) (a point Newton cannot leave) is set back to it where that
///   lowers ‖F‖. Multiple shooting then takes its trajectories from the recovered inputs.
/// - **The state path** ([`follow_path`](Self::follow_path), single shooting): where Newton at
///   the measured state does not halve ‖F‖ and the solution was at most half as far from
///   optimal at the state it was made for, U is restored and the update works at a point
///   between the two, going further at each update that succeeds
///   ([`UpdateInfo::state_fraction`] says where).
/// - **The continuation step's GMRES** may go on beyond kmax, up to `krylov` iterations in all,
///   while its residual says the error after would exceed half the threshold (at every update
///   whose error is below 1000 times the threshold).
/// - **A step that made things worse** (error after above the threshold and twice the error it
///   started from, with `measure_error_after`) is shortened to a quarter, a sixteenth, a
///   sixty-fourth, the lowest kept ([`UpdateInfo::step`]); not in multiple shooting with exact
///   log barriers.
/// - **The corrector** (single shooting): an error after still above the threshold gets what is
///   left of the budget, Newton at the predicted next time and state
///   ([`UpdateInfo::error_stepped`] is then the step's own error after,
///   [`UpdateInfo::error_after`] the corrected one).
/// - **Never worse than the plain step.** Multiple shooting puts the recovered inputs and
///   trajectories back where its own residual, with the defects, did not fall (a jump of the
///   measured state sits in the first defect, which its continuation takes away). Where the
///   plant receives the updated input ([`HeldInput::Updated`]), an update that recovered at the
///   measured state and ends with an error after above the threshold, or fails, runs again from
///   the same start as the plain continuation step (recovery off), and the one with the lower
///   error after is kept
///   ([`UpdateInfo::recovery_undone`] says when that was the plain one). Where the plant
///   receives the input the update started from ([`HeldInput::Current`]) that input is the
///   recovered solution's, whose ‖F‖ recovery only lowered; a failed update runs again plain.
///
/// **Choosing it.** The default is [`Recovery::ON`], for a model nobody tuned. To tune it, size
/// the [`budget`](Self::budget) to the share of the sample the loop can spend (a residual
/// evaluation costs about one forward and one backward pass over the horizon), `krylov` to the
/// number of unknowns where they are few, so that a direction is solved in full, and the
/// threshold above the ‖F‖ the loop tracks at. The stress suite's tuned runs
/// (`examples/stress.rs`) spend 50 evaluations on the cart-pole and hexacopter (1 ms samples)
/// and 400 with `krylov` = 60 on the flagship (10 ms). [`Recovery::OFF`] makes every update the
/// plain step.
///
/// **The worst case is fixed**: at most the budget's residual evaluations beyond the update
/// without recovery, plus, where the recovered update is weighed against the plain step, one
/// plain update more and one evaluation for each error after not measured; in time, GMRES's own
/// Gram–Schmidt work grows with the square of its iterations on top
/// (`cargo bench --bench update -- recovery`). With log barriers, an update that runs again
/// relaxed ([`UpdateInfo::relaxed`]) can take twice that.
///
/// [`UpdateInfo::step`]: crate::UpdateInfo::step
/// [`UpdateInfo::relaxed`]: crate::UpdateInfo::relaxed
/// [`UpdateInfo::error_stepped`]: crate::UpdateInfo::error_stepped
/// [`UpdateInfo::error_after`]: crate::UpdateInfo::error_after
/// [`UpdateInfo::state_fraction`]: crate::UpdateInfo::state_fraction
/// [`UpdateInfo::recovery_undone`]: crate::UpdateInfo::recovery_undone
///
/// ```
/// use cgmres::{Budget, Recovery, Settings};
/// let s = Settings {
///     recovery: Recovery {
///         threshold: 1.0,
///         budget: Budget::Evaluations(50),
///         krylov: 40,
///         follow_path: true,
///     },
///     ..Settings::default()
/// };
/// assert!(s.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct Recovery {
    /// ‖F‖ above which an update recovers first (≥ 0). Default 1e-3; +∞ never recovers. In a
    /// configuration file +∞ is `inf` in TOML and `null` in JSON (which has no infinity), and
    /// `null` reads back as +∞.
    #[cfg_attr(feature = "serde", serde(with = "infinite_as_null"))]
    pub threshold: f64,
    /// The most extra residual evaluations an update may spend on recovery (see [`Budget`]).
    /// Default `Budget::Updates(16)`.
    pub budget: Budget,
    /// GMRES iterations per Newton direction, and the most a continuation step's GMRES may run
    /// (≥ 1; clipped to the number of unknowns). Default 40.
    pub krylov: usize,
    /// Whether recovery in single shooting may follow the state path (with a budget of at least
    /// 3; multiple shooting takes a jump of the measured state into its first defect, which its
    /// continuation takes away at the rate ζ, and needs none): where Newton
    /// at the measured state does not halve ‖F‖ and the solution was at most half as far from
    /// optimal at the state it was made for, the update works at a point between that state and
    /// the measured one, and goes further at each update that succeeds (see
    /// [`UpdateInfo::state_fraction`]). Two evaluations of the budget are kept for that (F at
    /// the state the solution was made for, and at the point). Default true.
    ///
    /// [`UpdateInfo::state_fraction`]: crate::UpdateInfo::state_fraction
    pub follow_path: bool,
}

/// How many extra residual evaluations an update may spend on recovery ([`Recovery::budget`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Budget {
    /// At most this many (0: recovery off).
    Evaluations(usize),
    /// At most this many plain updates' worth: m·(kmax + 2) evaluations, so that the worst-case
    /// update is a known multiple of the nominal one whatever the problem.
    Updates(usize),
}

impl Budget {
    /// The evaluations this budget allows with `kmax` GMRES iterations per update.
    ///
    /// ```
    /// use cgmres::Budget;
    /// assert_eq!(Budget::Updates(16).evaluations(10), 192);
    /// assert_eq!(Budget::Evaluations(50).evaluations(10), 50);
    /// ```
    pub fn evaluations(self, kmax: usize) -> usize {
        match self {
            Budget::Evaluations(n) => n,
            Budget::Updates(m) => m.saturating_mul(kmax.saturating_add(2)),
        }
    }
}

impl Default for Recovery {
    /// [`Recovery::ON`].
    fn default() -> Self {
        Recovery::ON
    }
}

impl Recovery {
    /// No recovery: every update is the plain continuation step, its cost fixed at kmax + 2
    /// evaluations of F (one more with `measure_error_after`), as in the reference
    /// implementation. For a loop whose worst-case update must be the nominal one, and for
    /// comparing with other C/GMRES implementations on identical work.
    pub const OFF: Recovery = Recovery {
        threshold: f64::INFINITY,
        budget: Budget::Evaluations(0),
        krylov: 40,
        follow_path: true,
    };

    /// The default, recovery for a model nobody has tuned: above ‖F‖ = 1e-3, at most 16 plain
    /// updates' worth of evaluations ([`Budget::Updates`]), 40 GMRES iterations per direction,
    /// the state path followed. With nothing but each problem's Δt, N, T and kmax set, every run
    /// of the stress suite keeps its plant and all 117 come back within 200 ms (53 with
    /// [`Recovery::OFF`]), and no run is worse than with it off (`tests/stress.rs`).
    ///
    /// Its threshold is absolute: an update that starts or ends above 1e-3 spends, and a loop
    /// that tracks above it by design spends at every update. Its worst case is about 18 plain
    /// updates, GMRES's own work on directions of 40 products included (BENCHMARKS.md has what
    /// it costs on the standard problems); where the sample cannot hold that, size the budget
    /// to it or raise the threshold above the ‖F‖ the loop tracks at.
    pub const ON: Recovery = Recovery {
        threshold: 1e-3,
        budget: Budget::Updates(16),
        krylov: 40,
        follow_path: true,
    };
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            sampling_time: 1e-3,
            zeta: None,
            fd_step: 1e-8,
            kmax: 10,
            gmres_tolerance: 0.0,
            stages: 50,
            horizon: Horizon::default(),
            integrator: Integrator::Auto,
            measure_error_after: true,
            recovery: Recovery::default(),
            prediction: Prediction::default(),
            precondition_dummies: None,
            follow_parameters: true,
        }
    }
}

impl Settings {
    /// The defaults with the plain C/GMRES update of Ohtsuka's method and the reference
    /// implementation: the next state predicted by explicit Euler holding the current input
    /// ([`Prediction::EULER`]) and no recovery ([`Recovery::OFF`]), so that every update costs
    /// kmax + 2 evaluations of F (one more with `measure_error_after`). For comparing with other
    /// C/GMRES implementations on identical work, and for a loop whose worst-case update must
    /// be its nominal one.
    ///
    /// ```
    /// use cgmres::{Prediction, Recovery, Settings};
    /// let s = Settings { kmax: 5, ..Settings::plain() };
    /// assert_eq!((s.prediction, s.recovery), (Prediction::EULER, Recovery::OFF));
    /// ```
    pub fn plain() -> Settings {
        Settings {
            prediction: Prediction::EULER,
            recovery: Recovery::OFF,
            ..Settings::default()
        }
    }

    /// The evaluations recovery may spend per update: [`Recovery::budget`] at this kmax.
    pub fn recovery_evaluations(&self) -> usize {
        self.recovery.budget.evaluations(self.kmax)
    }

    /// ζ in effect: [`zeta`](Self::zeta) where set, 1/Δt otherwise.
    ///
    /// ```
    /// use cgmres::Settings;
    /// let s = Settings { sampling_time: 0.01, ..Settings::default() };
    /// assert_eq!(s.zeta(), 100.0);
    /// assert_eq!(Settings { zeta: Some(50.0), ..s }.zeta(), 50.0);
    /// ```
    pub fn zeta(&self) -> f64 {
        self.zeta.unwrap_or(1.0 / self.sampling_time)
    }

    /// Checks every field; the solver's constructor calls this.
    pub fn validate(&self) -> Result<(), SettingsError> {
        positive("sampling_time", self.sampling_time)?;
        if let Some(zeta) = self.zeta {
            positive("zeta", zeta)?;
        }
        positive("fd_step", self.fd_step)?;
        non_negative("gmres_tolerance", self.gmres_tolerance)?;
        if self.recovery.krylov == 0 {
            return Err(SettingsError::Kmax(0));
        }
        if self.recovery.threshold.is_nan() || self.recovery.threshold < 0.0 {
            return Err(SettingsError::Negative {
                name: "recovery.threshold",
                value: self.recovery.threshold,
            });
        }
        if self.kmax == 0 {
            return Err(SettingsError::Kmax(self.kmax));
        }
        if self.stages == 0 {
            return Err(SettingsError::Stages(self.stages));
        }
        if let Integrator::Rk4 { substeps: 0 } = self.integrator {
            return Err(SettingsError::Substeps {
                name: "integrator",
                value: 0,
            });
        }
        if let Integrator::Rk4 { substeps: 0 } = self.prediction.integrator {
            return Err(SettingsError::Substeps {
                name: "prediction.integrator",
                value: 0,
            });
        }
        self.horizon.validate()
    }
}

/// Settings of the initialisers (Newton–GMRES, zero-horizon and dense Newton).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct InitSettings {
    /// Stop when ‖F‖ ≤ this (> 0). Default 1e-8.
    pub tolerance: f64,
    /// The most Newton iterations (≥ 1). Default 50.
    pub max_iterations: usize,
    /// GMRES iterations per Newton step of the Newton–GMRES initialiser (≥ 1; clipped to the
    /// number of unknowns). Default 50.
    pub kmax: usize,
    /// Forward-difference step for Jacobian products or columns (> 0). Default 1e-8.
    pub fd_step: f64,
}

impl Default for InitSettings {
    fn default() -> Self {
        InitSettings {
            tolerance: 1e-8,
            max_iterations: 50,
            kmax: 50,
            fd_step: 1e-8,
        }
    }
}

impl InitSettings {
    /// Checks every field; every initialiser calls this.
    pub fn validate(&self) -> Result<(), SettingsError> {
        positive("tolerance", self.tolerance)?;
        positive("fd_step", self.fd_step)?;
        if self.kmax == 0 {
            return Err(SettingsError::Kmax(self.kmax));
        }
        if self.max_iterations == 0 {
            return Err(SettingsError::NotPositive {
                name: "max_iterations",
                value: 0.0,
            });
        }
        Ok(())
    }
}

/// A threshold that may be +∞, written as a number and read back from a number or from `null`
/// as +∞ (JSON has no infinity: serde_json writes +∞ as `null`, which would not read back as a
/// number; TOML writes `inf`).
#[cfg(feature = "serde")]
mod infinite_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    /// As a number: TOML writes +∞ as `inf`, JSON (which has no infinity) as `null`.
    pub(super) fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(*v)
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}
