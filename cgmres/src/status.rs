//! What an update or an initialisation reports.

use core::time::Duration;

/// What GMRES did in one solve.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct GmresInfo {
    /// Arnoldi iterations run.
    pub iterations: usize,
    /// The final residual ‖b − A·x‖ (the Givens estimate).
    pub residual: f64,
    /// The final residual relative to ‖b‖ (0 when b = 0).
    pub relative_residual: f64,
}

/// Diagnostics of one continuation update.
///
/// ```
/// # use cgmres::UpdateInfo;
/// let info = UpdateInfo::default();
/// assert!(info.error_before == 0.0 && info.error_after.is_none());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct UpdateInfo {
    /// ‖F(t, x, U)‖₂, the optimality error of the solution the update started from.
    pub error_before: f64,
    /// ‖F(t + Δt, x + Δt·ẋ, U⁺)‖₂, the optimality error of the new solution at the predicted next
    /// time and state; `None` unless `Settings::measure_error_after`.
    pub error_after: Option<f64>,
    /// Where the corrector ran (single shooting with a recovery budget, see
    /// [`Recovery`](crate::Recovery)), the error after of the continuation step itself, before
    /// the corrector's Newton steps at the predicted next time and state; [`error_after`] is then
    /// the corrected solution's. `None` otherwise.
    ///
    /// [`error_after`]: Self::error_after
    pub error_stepped: Option<f64>,
    /// The optimality error after the update as the continuation's linear model predicts it,
    /// from what the update already has (F before, the GMRES residual; no evaluation of F):
    /// ‖(1 − ζΔt)·F − Δt·r‖, r the GMRES residual vector (k vector updates of U's length). It is
    /// first order: it leaves out the O(Δt²) curvature of F along the step. With ζΔt ≤ 0.5 it
    /// was within 2× of [`error_after`](Self::error_after) at 99.8 % or more of the updates of
    /// the closed loops measured (cart-pole, hexacopter, pendubot; `tests/estimate.rs` in the
    /// repository has the table). `None` within 0.05 of ζΔt = 1 (the default, ζ = 1/Δt): there
    /// the model's only term is Δt·‖r‖ (Δt times [`GmresInfo::residual`]), a floor the curvature
    /// exceeds (on the cart-pole's swing-up in single shooting a median 0.001 of it), so
    /// read [`error_after`](Self::error_after) (`Settings::measure_error_after`, on by default).
    /// `None` also where the step was shortened ([`step`](Self::step) < 1).
    pub error_estimate: Option<f64>,
    /// The GMRES solve of the continuation equation (kmax iterations, or more within a recovery
    /// budget: see [`Recovery`](crate::Recovery)).
    pub gmres: GmresInfo,
    /// The fraction of the step Δt·U̇ taken: 1, or less where the full step's prediction from
    /// the predicted next state (multiple shooting: the new stored trajectory) would have left a
    /// barrier's domain (halved until it does not; when no fraction down to 1/1024 helps, 0 in
    /// single shooting, the solution kept, and in multiple shooting the update runs again with
    /// the barriers relaxed, see [`relaxed`](Self::relaxed)), or where a recovery budget found a
    /// shorter step with a lower error after (see [`Recovery`](crate::Recovery)). The direction
    /// kept for the next update ([`Solver::direction`]) is the rate the solution moved at, this
    /// fraction of GMRES' direction.
    ///
    /// [`Solver::direction`]: crate::Solver::direction
    pub step: f64,
    /// Residual evaluations spent on recovery (0 unless `Settings::recovery` has a budget): before
    /// the continuation step, where ‖F‖ exceeded its threshold; in it, on GMRES iterations
    /// beyond kmax ([`gmres`](Self::gmres) says how many ran); and after it, on shorter steps
    /// where the full one left the error after above the threshold and more than twice the
    /// error before, and in single shooting on the corrector where the error after is still
    /// above the threshold (see [`Recovery`](crate::Recovery)).
    pub recovery_evaluations: usize,
    /// ‖F‖ after recovery, where the update recovered (the continuation then starts from it).
    /// Where [`state_fraction`](Self::state_fraction) is below 1, at that point of the path.
    /// `None` where it did not recover, where multiple shooting put the recovery back (its own
    /// residual, with the defects, did not fall; [`recovery_evaluations`] still counts what it
    /// spent), or where the plain step replaced it ([`recovery_undone`](Self::recovery_undone)).
    ///
    /// [`recovery_evaluations`]: Self::recovery_evaluations
    pub error_recovered: Option<f64>,
    /// Where the update recovered along the state path (single shooting; a recovery budget of at
    /// least 3, a solution made for a known state, the last update's prediction or the initialiser's, and
    /// a measured state away from it): the fraction s of the way from that state x₀ to the
    /// measured x at which the update worked, at x₀ + s·(x − x₀). 1 where recovery at x itself
    /// at least halved ‖F‖ (or reached its goal), or where U was no nearer optimal at x₀ (a
    /// changed parameter, not the state's jump, is then what Newton could not cross); otherwise
    /// U is restored and the point retreats to a quarter of the way (down to 1/64), and each
    /// update that halves ‖F‖ at its point tries twice as far the next time. The new solution
    /// and its prediction are then for that point: the plan follows a state the solution could not reach at once (the pushed
    /// cart-pole with dummy-input bounds, where Newton at the measured state stalled with the
    /// force at the wrong bound) over a few updates. `None` where the update did not follow the
    /// path.
    pub state_fraction: Option<f64>,
    /// Where the update followed a changed parameter (see
    /// [`Settings::follow_parameters`](crate::Settings::follow_parameters)): the fraction s of
    /// the remaining way from the parameters the solution was made for, p₀, to the
    /// application's, p, at which it worked, p₀ + s·(p − p₀). 1 where it reached p. The
    /// errors of this update (before, after, estimated) are then those at that point. `None`
    /// where the parameters were those of the solution.
    pub parameter_fraction: Option<f64>,
    /// Whether the update evaluated its log barriers relaxed: a prediction had left a barrier's
    /// domain (in multiple shooting also: no fraction of the step kept the new stored
    /// trajectory inside it), so the update ran again with each barrier continued below 1 % of
    /// its bounds' scale by the relaxed barrier's quadratic (defined everywhere). The next
    /// update tries the exact barriers first.
    pub relaxed: bool,
    /// Whether recovery ran and was undone: the update it led to failed, or ended with an error
    /// after above [`error_before`](Self::error_before), so the solution the update started
    /// from was put back and the update ran again as the plain continuation step, recovery off
    /// (what it is with recovery off; the other fields describe that step). A recovered
    /// solution is kept only where its update ends lower than it began.
    /// [`recovery_evaluations`](Self::recovery_evaluations) then counts the undone attempt's
    /// too (for a failed attempt, the budget, which bounds it).
    pub recovery_undone: bool,
    /// Wall-clock time of the update.
    pub elapsed: Duration,
}

/// What an initialiser reports.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct InitInfo {
    /// Whether ‖F‖ reached the tolerance.
    pub converged: bool,
    /// Newton iterations run.
    pub iterations: usize,
    /// The final ‖F‖₂.
    pub error: f64,
    /// Wall-clock time.
    pub elapsed: Duration,
}

impl InitInfo {
    /// Whether ‖F‖ reached the tolerance.
    pub fn has_converged(&self) -> bool {
        self.converged
    }
}

/// What [`Solver::safe_input`](crate::Solver::safe_input) did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SafetyInfo {
    /// Whether the input was moved (beyond its projection onto the box).
    pub moved: bool,
    /// Whether the prediction from the returned input keeps every hard bound that holds at the
    /// measured state (false where no input within reach of the filter does: a bound the input
    /// cannot affect within one sample, or a box too small).
    pub inside: bool,
    /// Predictions over one sample the filter ran (1 where the input was inside already; at
    /// most 1 + 3·(NU + 1): three Gauss–Newton rounds).
    pub predictions: usize,
}
