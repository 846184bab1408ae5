//! The continuation update, written once for both shooting engines.
//!
//! [`step`] is one update with the barriers as they are ([`relaxing`] runs it, again
//! relaxed where it must, and weighs a recovered update against the plain one): the error
//! before, bounded recovery, the rate prediction, the continuation operator's linearisation and
//! GMRES on it, the candidate along the direction, cut to keep the dummies positive and halved
//! to stay inside every barrier's domain, the error after, the shorter-step guard, the
//! corrector, and the commit. What the two engines do differently (their unknowns, the
//! operator's product, the expansion of the trajectories, the candidate, the optimality error)
//! is behind [`Shooting`], which [`SingleShooting`](crate::SingleShooting) and
//! [`MultipleShooting`](crate::MultipleShooting) implement.
//!
//! The update's policies live here too: the relaxed rerun and the parameter path around it
//! ([`relaxing`]), recovery weighed against the plain step (`undoing_recovery`), the fraction to
//! the boundary, the shorter-step guard, and the continuation's GMRES beyond kmax
//! ([`continuation_more`], which also sizes the solvers' GMRES).

use alloc::{vec, vec::Vec};
use core::time::Duration;

use crate::clock::Stopwatch;
use crate::discretisation::layout::keep_dummies_positive;
use crate::error::Error;
use crate::linalg::gmres::MatrixFreeGmres;
use crate::linalg::vector::advance;
use crate::nlp::Domain;
use crate::safeguards::recovery::Workspace;
use crate::settings::{Budget, HeldInput, Settings};
use crate::solver::core::{Core, Times};
use crate::solver::Solver;
use crate::status::{GmresInfo, UpdateInfo};

/// The buffers an update works in, alike for both engines (each as long as U unless said).
#[derive(Debug, Clone)]
pub(crate) struct Buffers {
    /// GMRES on the unknowns the continuation solves for, with its vectors.
    pub(crate) gmres: MatrixFreeGmres,
    /// F at the update's (t, x, U) (multiple shooting: F_U at its trajectories).
    pub(crate) res: Vec<f64>,
    /// U + h·U̇₀, where the continuation operator is linearised, and F there.
    pub(crate) u_shift: Vec<f64>,
    pub(crate) res_shift: Vec<f64>,
    /// The continuation's right-hand side over all of U.
    pub(crate) b: Vec<f64>,
    /// The update's direction U̇ over all of U.
    pub(crate) direction: Vec<f64>,
    /// The continuation operator's trial point U + h·U̇₀ + h·v.
    pub(crate) u_trial: Vec<f64>,
    /// x + h·ẋ (NX), where the continuation operator is linearised.
    pub(crate) x_shift: Vec<f64>,
    /// ẋ, the measured state's predicted rate (NX).
    pub(crate) xdot: Vec<f64>,
    /// The predicted next state x + Δt·ẋ (NX), where the new solution will be used.
    pub(crate) x_next: Vec<f64>,
    /// The candidate solution along the direction, and F at it at the next sample.
    pub(crate) candidate: Vec<f64>,
    pub(crate) res_next: Vec<f64>,
    /// Recovery's and the corrector's GMRES and vectors.
    pub(crate) recovery: Workspace,
}

impl Buffers {
    /// The buffers around the given GMRES workspaces and vectors, allocated by the solver first
    /// in its order (moving a buffer moves the hot path's heap layout); the rest, sized as U
    /// (`res`) and the state (`xdot`), are allocated here, after the solver's own.
    pub(crate) fn new(
        (gmres, recovery_gmres): (MatrixFreeGmres, MatrixFreeGmres),
        (res, u_shift, res_shift): (Vec<f64>, Vec<f64>, Vec<f64>),
        (b, direction, u_trial): (Vec<f64>, Vec<f64>, Vec<f64>),
        (x_shift, xdot): (Vec<f64>, Vec<f64>),
        settings: &Settings,
    ) -> Self {
        let (dim, nx) = (res.len(), xdot.len());
        Buffers {
            gmres,
            res,
            u_shift,
            res_shift,
            b,
            direction,
            u_trial,
            x_shift,
            xdot,
            x_next: vec![0.0; nx],
            candidate: vec![0.0; dim],
            res_next: vec![0.0; dim],
            recovery: Workspace::new(recovery_gmres, dim, settings),
        }
    }
}

/// What recovery did at the start of an update.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Recovered {
    /// The residual evaluations it spent.
    pub(crate) evaluations: usize,
    /// The error after it, where it ran.
    pub(crate) error: Option<f64>,
    /// Where it followed the state path, the fraction of the way to the measured state that the
    /// update works at (see `path`).
    pub(crate) fraction: Option<f64>,
}

/// What a corrector did after the step (see [`Shooting::correct`]).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Correction {
    /// The residual evaluations it spent.
    pub(crate) evaluations: usize,
    /// The error after of the step before the corrector, and after the corrector, where it ran.
    pub(crate) stepped: Option<(f64, f64)>,
}

/// What differs between the shooting engines in one update; [`step`] calls the methods in this
/// order, each at most once, except `build`, `outside` and `error_after`, which run for each
/// step fraction tried.
pub(crate) trait Shooting: Solver {
    /// Whether an update that finds no step fraction inside every barrier's domain fails with
    /// the first domain left (and runs again relaxed), rather than keeping the solution as it
    /// was for the next update to decide.
    const RELAX_WITHOUT_STEP: bool;
    /// Whether the shorter-step guard also runs with exact log barriers.
    const SHORTER_WITH_BARRIERS: bool;

    /// The core and the update's buffers.
    fn parts(&mut self) -> (&mut Core<Self::Problem>, &mut Buffers);

    /// Readies the update's start at (t, Δτ, x) and returns its optimality error, F at it in
    /// `res`.
    fn error_before(&mut self, t: f64, dtau: f64, x: &[f64]) -> Result<f64, Error>;

    /// Bounded recovery (see `Recovery`) from an error before of `error`, where it runs.
    fn recover(&mut self, t: f64, dtau: f64, x: &[f64], error: f64) -> Result<Recovered, Error>;

    /// The continuation operator's base point at (t + h, x + h·ẋ) (`x_shift`) and GMRES'
    /// right-hand side.
    fn linearise(&mut self, times: &Times) -> Result<(), Error>;

    /// GMRES on the continuation operator, within `more` iterations beyond kmax (see
    /// `continuation_more`), and the update's direction over all of U from its solution,
    /// checked finite.
    fn solve(&mut self, times: &Times, more: (usize, f64)) -> Result<GmresInfo, Error>;

    /// Builds the candidate of the step fraction `fraction` along the direction into `candidate`
    /// (and the engine's trajectories), `x` the measured state.
    fn build(&mut self, fraction: f64, x: &[f64]);

    /// The first barrier's domain the candidate built last leaves at the next sample, if any.
    fn outside(&mut self, times: &Times) -> Result<Domain, Error>;

    /// The continuation's linear model of the error after a full step that started at
    /// `start` (see `continuation::estimated_error`).
    fn estimate(&mut self, start: f64) -> Option<f64>;

    /// The optimality error of the candidate built last at the next sample, F there in
    /// `res_next`.
    fn error_after(&mut self, times: &Times) -> Result<f64, Error>;

    /// A corrector for the candidate of an update at (t, x) (at the state path's `fraction`)
    /// whose error after, `error`, is still above the recovery threshold, within what is left of
    /// the budget after `spent` evaluations; `current` says whether `res_next` holds F at the
    /// candidate. It may change the candidate. None by default.
    fn correct(
        &mut self,
        (_t, _x, _fraction): (f64, &[f64], Option<f64>),
        _times: &Times,
        (_error, _current): (f64, bool),
        _spent: usize,
    ) -> Result<Correction, Error> {
        Ok(Correction::default())
    }

    /// Takes the candidate as the solution (U is set by [`step`]); the engine's own part.
    fn commit(&mut self) {}
}

/// One update of `solver` at (t, x) with the barriers as they are: U ← U + α·Δt·U̇ for the
/// largest fraction α that keeps the prediction inside every barrier's domain (see
/// [`UpdateInfo`]). On `Err` the solution is left as it was.
pub(crate) fn step<S: Shooting>(solver: &mut S, t: f64, x: &[f64]) -> Result<UpdateInfo, Error> {
    let s = *solver.settings();
    let times = solver.core().times(t);
    let error_before = solver.error_before(t, times.dtau, x)?;
    let recovered = solver.recover(t, times.dtau, x, error_before)?;
    let fraction = recovered.fraction;
    predict_rate(solver, t, &times, x, fraction)?;
    solver.linearise(&times)?;
    // Within what recovery left of the budget, GMRES goes on beyond kmax while its residual says
    // the error after would exceed half the threshold (see `continuation_more`).
    let start = recovered.error.unwrap_or(error_before);
    let more = continuation_more(&s, recovered.evaluations, start);
    let gmres = solver.solve(&times, more)?;
    let spent = recovered.evaluations + gmres.iterations.saturating_sub(s.kmax);
    let step = fraction_inside(solver, &times, x, fraction)?;
    let mut taken = judge(solver, &s, (&times, x), step, (start, spent))?;
    // The rate U moved at: the direction times the fraction of it taken.
    let (core, b) = solver.parts();
    for (ud, d) in core.udot.iter_mut().zip(b.direction.iter()) {
        *ud = taken.step * d;
    }
    // The corrector: an error after still above the threshold gets what is left of the budget.
    let mut error_stepped = None;
    if let Some(e) = taken.error_after.filter(|e| *e > s.recovery.threshold) {
        let at = (t, x, fraction);
        let c = solver.correct(at, &times, (e, taken.current), taken.evaluations)?;
        taken.evaluations += c.evaluations;
        if let Some((stepped, corrected)) = c.stepped {
            error_stepped = Some(stepped);
            taken.error_estimate = None;
            taken.error_after = Some(corrected);
        }
    }
    let (core, b) = solver.parts();
    core.u.copy_from_slice(&b.candidate);
    solver.commit();
    Ok(UpdateInfo {
        error_before,
        error_after: taken.error_after,
        error_stepped,
        error_estimate: taken.error_estimate,
        gmres,
        step: taken.step,
        recovery_evaluations: taken.evaluations,
        error_recovered: recovered.error,
        state_fraction: fraction,
        parameter_fraction: None,
        relaxed: false,
        recovery_undone: false,
        // Measured by `relaxing`.
        elapsed: Duration::ZERO,
    })
}

/// Keeps the input the update steps from (`current_input`), and predicts the measured state's
/// rate ẋ (at the state path's point at `fraction` where recovery followed it) and
/// `x_shift` = x + h·ẋ.
fn predict_rate<S: Shooting>(
    solver: &mut S,
    t: f64,
    times: &Times,
    x: &[f64],
    fraction: Option<f64>,
) -> Result<(), Error> {
    let (core, b) = solver.parts();
    core.keep_current();
    let Core {
        ocp,
        settings,
        nlp,
        u,
        udot,
        predictor,
        path,
        ..
    } = core;
    let (h, dt) = (settings.fd_step, settings.sampling_time);
    let x = path.state(fraction, x);
    predictor.rate(ocp, nlp, t, times.dtau, dt, x, u, udot, &mut b.xdot)?;
    advance(x, &b.xdot, h, &mut b.x_shift);
    Ok(())
}

/// The step fraction to take along the direction: `x_next`, the predicted next state, where the
/// new solution will be used; the direction keeps the dummy inputs positive (see
/// `keep_dummies_positive`), and the fraction is halved from 1 until the candidate's
/// prediction stays inside every barrier's domain (see `fraction_to_boundary`), its candidate
/// built. Where none does, 0, or the first domain left for an engine that then runs relaxed.
fn fraction_inside<S: Shooting>(
    solver: &mut S,
    times: &Times,
    x: &[f64],
    fraction: Option<f64>,
) -> Result<f64, Error> {
    let (core, b) = solver.parts();
    let dt = core.settings.sampling_time;
    let predicted = core.path.state(fraction, x);
    advance(predicted, &b.xdot, dt, &mut b.x_next);
    let layout = core.nlp.stage_layout(&core.ocp);
    keep_dummies_positive(&layout, &core.u, &mut b.direction, dt);
    let mut left = None;
    let step = fraction_to_boundary(|fraction| {
        solver.build(fraction, x);
        if !solver.core().nlp.inequalities().has_barriers() {
            return Ok(true);
        }
        match solver.outside(times)? {
            Domain::Inside => Ok(true),
            Domain::Outside(e) => {
                left.get_or_insert(e);
                Ok(false)
            }
        }
    })?;
    match left {
        Some(e) if S::RELAX_WITHOUT_STEP && step == 0.0 => Err(e),
        _ => Ok(step),
    }
}

/// The step an update takes and what is known of its error after.
struct Taken {
    /// The fraction of the direction taken.
    step: f64,
    /// The linear model's estimate of the error after (a full step's only).
    error_estimate: Option<f64>,
    /// The error after, where measured.
    error_after: Option<f64>,
    /// Whether `res_next` holds F at the candidate.
    current: bool,
    /// The recovery evaluations spent so far.
    evaluations: usize,
}

/// The error after of the candidate of fraction `step` (estimated for a full step, measured
/// where the settings `s` say), and the shorter-step guard (see `shorter_step`): where the step
/// made the error worse than `start` and the budget has evaluations left after the `spent`
/// ones, shorter fractions, the best of them built.
fn judge<S: Shooting>(
    solver: &mut S,
    s: &Settings,
    (times, x): (&Times, &[f64]),
    step: f64,
    (start, spent): (f64, usize),
) -> Result<Taken, Error> {
    let mut taken = Taken {
        step,
        error_estimate: if step == 1.0 {
            solver.estimate(start)
        } else {
            None
        },
        error_after: if s.measure_error_after {
            Some(solver.error_after(times)?)
        } else {
            None
        },
        current: true,
        evaluations: spent,
    };
    let guard = S::SHORTER_WITH_BARRIERS || !solver.core().nlp.inequalities().has_barriers();
    let guarded = taken.error_after.filter(|_| guard);
    let shorter = shorter_step(step, guarded, start, s, spent, |fraction| {
        solver.build(fraction, x);
        solver.error_after(times).ok()
    });
    if let Some((fraction, error, used)) = shorter {
        solver.build(fraction, x);
        if fraction != step {
            taken.error_estimate = None;
        }
        (taken.step, taken.error_after) = (fraction, Some(error));
        taken.evaluations += used;
        // (The shorter steps evaluated others.)
        taken.current = false;
    }
    Ok(taken)
}

/// An update that cannot leave a log barrier's domain for good: runs [`step`], and where it fails
/// because a prediction left a barrier's domain (a disturbance, a changed setpoint or a mismatched
/// plant carried the measured state, or the solution's prediction from it, outside), runs it once
/// more with every barrier evaluated as its relaxed extension (see `Nlp::relax`) and reports
/// [`UpdateInfo::relaxed`]. The barriers are exact again for the next update. Around it, a
/// changed parameter is followed as a path (see `path::ParameterPath`: one evaluation of F at the
/// application's parameters before, and one for the error after where the update measured none).
/// At most twice the work of one update and those two evaluations; allocates nothing.
pub(crate) fn relaxing<S: Shooting>(
    solver: &mut S,
    t: f64,
    x: &[f64],
) -> Result<UpdateInfo, Error> {
    let watch = Stopwatch::start(solver.core().clock);
    // Bad input (dimensions, a non-finite state or time) changes nothing.
    solver.core_mut().check_update(t, x)?;
    // A changed parameter is followed as a path: the update works at a point of it where ‖F‖ is
    // about the path's level (see `path::ParameterPath`).
    let parameters = if solver.core_mut().parameters_changed() {
        let error = solver.optimality_error(t, x).unwrap_or(f64::INFINITY);
        Some(solver.core_mut().place_parameters(error)?)
    } else {
        None
    };
    let (out, measured) = undoing_recovery(solver, t, x);
    // The path judges its step by the error after; where the update neither measured nor
    // estimated it, it is measured here, at the point's parameters (one evaluation).
    let measured = match &out {
        Ok(info) if parameters.is_some() && measured.is_none() => error_after(solver, t, info),
        _ => measured,
    };
    let core = solver.core_mut();
    core.nlp.inequalities_mut().unrelax();
    if let Some(s) = parameters {
        core.restore_parameters(s);
    }
    // A direction that failed is no start for the next continuation step: it starts afresh.
    match &out {
        Err(_) => core.udot.fill(0.0),
        Ok(info) => {
            let before = info.error_recovered.unwrap_or(info.error_before);
            let after = info.error_after.or(info.error_estimate).or(measured);
            core.params.done(parameters.is_some(), before, after);
            solver.anchor_prediction();
        }
    }
    out.map(|info| UpdateInfo {
        elapsed: watch.elapsed(),
        parameter_fraction: parameters,
        ..info
    })
}

/// One attempt at the update: [`step`], run again with the barriers relaxed where a prediction
/// left a barrier's domain (see [`UpdateInfo::relaxed`]).
fn attempt<S: Shooting>(solver: &mut S, t: f64, x: &[f64]) -> Result<UpdateInfo, Error> {
    match step(solver, t, x) {
        Err(Error::BarrierDomain { .. }) if solver.core_mut().nlp.inequalities_mut().relax() => {
            step(solver, t, x).map(|info| UpdateInfo {
                relaxed: true,
                ..info
            })
        }
        other => other,
    }
}

/// The update, with recovery never leaving it worse than the plain continuation step: where
/// recovery ran and the update failed, or where it is judged by its error after
/// ([`judged_by_after`]) and that (measured, estimated, or else measured here: one evaluation)
/// is above the recovery threshold, the update runs again from the same start as the plain step,
/// recovery off, and the one with the lower error after is kept (see
/// [`UpdateInfo::recovery_undone`]). Also returns the error after where it measured one for the
/// update it returns.
fn undoing_recovery<S: Shooting>(
    solver: &mut S,
    t: f64,
    x: &[f64],
) -> (Result<UpdateInfo, Error>, Option<f64>) {
    solver.core_mut().start.clear();
    let recovered = attempt(solver, t, x);
    let threshold = solver.settings().recovery.threshold;
    let (after, judged) = match &recovered {
        Ok(info) if info.error_recovered.is_none() || !judged_by_after(solver, info) => {
            return (recovered, None)
        }
        Ok(info) => {
            let after = error_after(solver, t, info);
            let judged = after.unwrap_or(f64::INFINITY);
            if judged <= threshold {
                return (recovered, after);
            }
            (after, judged)
        }
        Err(_) => (None, f64::INFINITY),
    };
    // The recovered update is set aside (exchanged with the start), and the plain one runs.
    if !solver.exchange_start() {
        return (recovered, after);
    }
    let core = solver.core_mut();
    let reach = core.path.reach();
    core.nlp.inequalities_mut().unrelax();
    let (recovery, budget) = (core.settings.recovery, core.settings.recovery_evaluations());
    core.settings.recovery.budget = Budget::Evaluations(0);
    let plain = attempt(solver, t, x);
    solver.core_mut().settings.recovery = recovery;
    let plain_after = match &plain {
        Ok(info) => error_after(solver, t, info),
        Err(_) => None,
    };
    let plain_merit = plain_after.unwrap_or(f64::INFINITY);
    match (plain, recovered) {
        (Ok(info), recovered) if plain_merit < judged || recovered.is_err() => {
            let spent = recovered.map_or(budget, |r| r.recovery_evaluations);
            let info = UpdateInfo {
                recovery_evaluations: info.recovery_evaluations + spent,
                recovery_undone: true,
                ..info
            };
            (Ok(info), plain_after)
        }
        // The plain step did no better, or failed: the recovered update stands and is
        // exchanged back (where both failed, the recovered solution is kept, as an update that
        // fails after its recovery keeps it).
        (_, recovered) => {
            solver.exchange_start();
            solver.core_mut().path.set_reach(reach);
            (recovered, after)
        }
    }
}

/// Whether an update that recovered is weighed against the plain step, by its error after (the
/// new solution's optimality error at the predicted next state): where the plant receives the
/// updated input ([`HeldInput::Updated`]), and the update worked at the measured state.
///
/// Where the plant receives the input the update stepped from, that is the recovered
/// solution's, whose ‖F‖ recovery only lowers, and the recovered update stands. Weighed there,
/// the flagship's torque impulse on the stress suite (the one problem run so) lost its return
/// within 200 ms in 3 to 6 runs, whether by the error after alone (keeping the recovered input
/// for the plant), by the larger of it and the recovered error, or only where the error after
/// exceeded the error before. An update along the state path works at a point short of the
/// measured state, for a plan over several updates that the path judges (see `path`): it
/// stands too.
fn judged_by_after<S: Solver>(solver: &S, info: &UpdateInfo) -> bool {
    solver.settings().prediction.input == HeldInput::Updated
        && !info.state_fraction.is_some_and(|s| s < 1.0)
}

/// The error after of an update that returned `info`: measured, or estimated, or else measured
/// here at the predicted next state (one evaluation; `None` where that fails).
fn error_after<S: Solver>(solver: &mut S, t: f64, info: &UpdateInfo) -> Option<f64> {
    if let Some(e) = info.error_after.or(info.error_estimate) {
        return Some(e);
    }
    let t_next = t + solver.settings().sampling_time;
    let mut next = core::mem::take(&mut solver.core_mut().params.next);
    next.copy_from_slice(solver.predicted_next_state());
    let e = solver.optimality_error(t_next, &next).ok();
    solver.core_mut().params.next = next;
    e
}

/// The smallest step fraction an update tries (fraction to the boundary) before it takes none.
const MIN_STEP: f64 = 1.0 / 1024.0;

/// Fraction to the boundary: `candidate(α)` builds an update's candidate for the step fraction
/// α and says whether it stays inside every log barrier's domain. α is halved from 1 until it
/// does; when no fraction down to [`MIN_STEP`] does, the candidate of α = 0 (the solution as it
/// was) is built and 0 returned: single shooting keeps it, and the next update, at the measured
/// state, decides (relaxing the barriers if it must, see [`relaxing`]); multiple shooting
/// runs the update relaxed at once. Returns the fraction taken.
#[inline(always)]
fn fraction_to_boundary(
    mut candidate: impl FnMut(f64) -> Result<bool, Error>,
) -> Result<f64, Error> {
    let mut step = 1.0;
    loop {
        if candidate(step)? {
            return Ok(step);
        }
        if step < MIN_STEP {
            candidate(0.0)?;
            return Ok(0.0);
        }
        step *= 0.5;
    }
}

/// The recovery budget's guard on the continuation step (see `Recovery`): where `error_after`
/// (measured) exceeds the threshold and twice `start`, the error the step of fraction `step`
/// started from, and the budget has evaluations left after the `spent` ones, a quarter of the
/// fraction, then a quarter of that, at most three times, each `error_at(fraction)` one
/// evaluation (`None` where it fails), until one is within twice `start`. Returns the fraction
/// with the lowest error after, that error, and the evaluations spent, or `None` where the step
/// stands; the caller builds the returned fraction's candidate again.
fn shorter_step(
    step: f64,
    error_after: Option<f64>,
    start: f64,
    settings: &Settings,
    spent: usize,
    mut error_at: impl FnMut(f64) -> Option<f64>,
) -> Option<(f64, f64, usize)> {
    let threshold = settings.recovery.threshold;
    let full = error_after.filter(|e| *e > 2.0 * start && *e > threshold)?;
    let budget = settings.recovery_evaluations().saturating_sub(spent).min(3);
    if budget == 0 {
        return None;
    }
    let (mut best, mut trial, mut used) = ((step, full), step, 0);
    while used < budget && best.1 > 2.0 * start {
        trial *= 0.25;
        used += 1;
        if let Some(e) = error_at(trial).filter(|e| *e < best.1) {
            best = (trial, e);
        }
    }
    Some((best.0, best.1, used))
}

/// The most GMRES iterations beyond kmax that a continuation step may take with recovery on:
/// up to `krylov` iterations in all (0 with recovery off). The solvers size GMRES for them.
pub(crate) fn continuation_reserve(settings: &Settings) -> usize {
    let r = settings.recovery;
    if settings.recovery_evaluations() == 0 {
        return 0;
    }
    r.krylov.saturating_sub(settings.kmax)
}

/// The continuation's extension beyond kmax for an update that starts (after recovery) at ‖F‖ =
/// `start`, `spent` recovery evaluations gone: up to [`continuation_reserve`] more GMRES
/// iterations, within what is left of the budget (one evaluation each), while the residual r
/// exceeds half the recovery threshold over Δt. With ζ·Δt = 1 the error after the step is
/// Δt·‖r‖ to first order, so the extension stops where that is half the threshold. None where
/// `start` exceeds [`FAR`] times the threshold.
fn continuation_more(settings: &Settings, spent: usize, start: f64) -> (usize, f64) {
    let r = settings.recovery;
    // (A NaN start is not near either.)
    let near = start <= FAR * r.threshold;
    if !near {
        return (0, f64::INFINITY);
    }
    let left = settings.recovery_evaluations().saturating_sub(spent);
    let more = continuation_reserve(settings).min(left);
    (more, 0.5 * r.threshold / settings.sampling_time)
}

/// Above this many times the recovery threshold, the continuation's GMRES is not extended: far
/// from the solution the first-order model the extension sharpens is not what limits the step,
/// and a more exact step along it can overshoot. Measured on the stress suite
/// (`examples/stress.rs`, 106 runs), the runs that meet every criterion: 88 at 10, 91 at 100,
/// 92 at 1000, 91 without the bound (where a pushed cart-pole with semi-smooth bounds in
/// multiple shooting bang-banged into twelve resets); 79 without the extension. The runs that
/// change between 100 and 1000 are dummy-bounded ones at the margin.
const FAR: f64 = 1e3;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::settings::Recovery;
    use crate::testing::Unstable;
    use crate::{Horizon, InitSettings, MultipleShooting, Settings, SingleShooting};

    fn settings() -> Settings {
        Settings {
            sampling_time: 1e-3,
            stages: 20,
            horizon: Horizon::fixed(1.0),
            kmax: 20,
            ..Settings::plain()
        }
    }

    /// One update from the exact solution at x = 1 to the measured state 0.99: the solution it
    /// leaves, the error after, and U_new = U + Δt·U̇ with U̇ the direction it reports.
    fn one_update<S: Solver>(mut solver: S) -> (Vec<f64>, UpdateInfo) {
        solver
            .init_dense_newton(0.0, &[1.0], &[0.0], &InitSettings::default())
            .unwrap();
        let before = solver.solution().to_vec();
        let info = solver.update(0.0, &[0.99]).unwrap();
        let dt = solver.settings().sampling_time;
        for ((new, old), rate) in solver
            .solution()
            .iter()
            .zip(&before)
            .zip(solver.direction())
        {
            assert!(
                (new - (old + dt * rate)).abs() <= 1e-15,
                "{new} {old} {rate}"
            );
        }
        (solver.solution().to_vec(), info)
    }

    /// Written once, the update takes the same step in both engines where their systems agree
    /// (measured: identical here), the full step, and the error after small in both.
    #[test]
    fn both_engines_take_the_same_step_on_a_linear_quadratic_problem() {
        let (ss, ss_info) = one_update(SingleShooting::new(Unstable, settings()).unwrap());
        let (ms, ms_info) = one_update(MultipleShooting::new(Unstable, settings()).unwrap());
        for info in [&ss_info, &ms_info] {
            assert_eq!(info.step, 1.0);
            assert_eq!(info.recovery_evaluations, 0);
            assert!(
                info.error_after.unwrap() < 1e-3 * info.error_before.max(1e-3),
                "{info:?}"
            );
        }
        let gap = ss
            .iter()
            .zip(&ms)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(gap < 1e-6, "single and multiple shooting differ by {gap:e}");
    }

    #[test]
    fn the_step_is_halved_until_its_candidate_is_inside_and_else_none_is_taken() {
        let mut tried = Vec::new();
        let step = fraction_to_boundary(|a| {
            tried.push(a);
            Ok(a <= 0.3)
        });
        assert_eq!(step.unwrap(), 0.25);
        assert_eq!(tried, [1.0, 0.5, 0.25]);
        // Nothing down to MIN_STEP is inside: the candidate of 0 (the solution as it was) is
        // built last.
        tried.clear();
        let step = fraction_to_boundary(|a| {
            tried.push(a);
            Ok(false)
        });
        assert_eq!(step.unwrap(), 0.0);
        assert_eq!(tried.last(), Some(&0.0));
        assert!(tried[tried.len() - 2] < MIN_STEP);
        // A failing evaluation ends it with its error.
        let failed = fraction_to_boundary(|_| Err(Error::NonFiniteDirection));
        assert!(matches!(failed, Err(Error::NonFiniteDirection)));
    }

    #[test]
    fn a_step_that_made_the_error_worse_is_cut_by_quarters_within_the_budget() {
        let s = Settings {
            recovery: Recovery::ON,
            ..Settings::default()
        };
        // The error after grows with the fraction: 40·α from a start of 1. A quarter gives 10,
        // a sixteenth 2.5, a sixty-fourth 0.625 (within twice the start: it stops there).
        let mut tried = Vec::new();
        let cut = shorter_step(1.0, Some(40.0), 1.0, &s, 0, |a| {
            tried.push(a);
            Some(40.0 * a)
        });
        assert_eq!(cut, Some((1.0 / 64.0, 0.625, 3)));
        assert_eq!(tried, [0.25, 1.0 / 16.0, 1.0 / 64.0]);
        // Within twice the start, not measured, below the threshold, without recovery or its
        // budget spent: the step stands.
        let never = |_: f64| -> Option<f64> { unreachable!() };
        assert_eq!(shorter_step(1.0, Some(1.5), 1.0, &s, 0, never), None);
        assert_eq!(shorter_step(1.0, None, 1.0, &s, 0, never), None);
        assert_eq!(shorter_step(1.0, Some(9e-4), 1e-5, &s, 0, never), None);
        let off = Settings {
            recovery: Recovery::OFF,
            ..s
        };
        assert_eq!(shorter_step(1.0, Some(40.0), 1.0, &off, 0, never), None);
        let spent = s.recovery_evaluations();
        assert_eq!(shorter_step(1.0, Some(40.0), 1.0, &s, spent, never), None);
        // One evaluation left: one quarter, kept where it is lower, else the full step stands.
        let one = shorter_step(1.0, Some(40.0), 1.0, &s, spent - 1, |a| Some(40.0 * a));
        assert_eq!(one, Some((0.25, 10.0, 1)));
        let worse = shorter_step(1.0, Some(40.0), 1.0, &s, spent - 1, |_| Some(50.0));
        assert_eq!(worse, Some((1.0, 40.0, 1)));
    }

    #[test]
    fn the_continuation_goes_beyond_kmax_only_near_the_solution_and_within_the_budget() {
        let s = Settings {
            kmax: 10,
            ..Settings::default()
        };
        // Recovery::ON: 40 iterations in all, so 30 beyond kmax.
        assert_eq!(continuation_reserve(&s), 30);
        let (more, above) = continuation_more(&s, 0, 1e-2);
        assert_eq!(more, 30);
        assert_eq!(above, 0.5 * 1e-3 / s.sampling_time);
        let budget = s.recovery_evaluations();
        assert_eq!(budget, 16 * (10 + 2));
        assert_eq!(continuation_more(&s, budget - 5, 1e-2).0, 5);
        assert_eq!(continuation_more(&s, budget + 5, 1e-2).0, 0);
        // Far from the solution (beyond FAR times the threshold), or at a NaN error: none.
        assert_eq!(continuation_more(&s, 0, 2.0).0, 0);
        assert_eq!(continuation_more(&s, 0, f64::NAN).0, 0);
        // Without recovery, none.
        let plain = Settings::plain();
        assert_eq!(continuation_reserve(&plain), 0);
        assert_eq!(continuation_more(&plain, 0, 1e-2).0, 0);
    }
}
