//! The continuation update, written once for both shooting engines.
//!
//! [`step`] is one update with the barriers as they are (`solver::relaxing` runs it, again
//! relaxed where it must, and weighs a recovered update against the plain one): the error
//! before, bounded recovery, the rate prediction, the continuation operator's linearisation and
//! GMRES on it, the candidate along the direction, cut to keep the dummies positive and halved
//! to stay inside every barrier's domain, the error after, the shorter-step guard, the
//! corrector, and the commit. What the two engines do differently (their unknowns, the
//! operator's product, the expansion of the trajectories, the candidate, the optimality error)
//! is behind [`Shooting`], which [`SingleShooting`](crate::SingleShooting) and
//! [`MultipleShooting`](crate::MultipleShooting) implement.

use alloc::{vec, vec::Vec};
use core::time::Duration;

use crate::core::{fraction_to_boundary, keep_dummies_positive, shorter_step, Core, Times};
use crate::error::Error;
use crate::gmres::MatrixFreeGmres;
use crate::recovery::{continuation_more, Workspace};
use crate::settings::Settings;
use crate::solver::Solver;
use crate::status::{GmresInfo, UpdateInfo};
use crate::vector::advance;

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
    /// The buffers for `dim` unknowns and NX = `nx` around the given GMRES workspaces
    /// (allocated by the solver first, in its order: moving a buffer moves the hot path's heap
    /// layout); the rest are allocated here, after the solver's own.
    #[allow(clippy::too_many_arguments)]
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

/// What differs between the shooting engines in one update; [`step`] calls each method once,
/// in this order (`build` and `error_after` as often as the step's fraction is tried).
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
    fn outside(&mut self, times: &Times) -> Result<Option<Error>, Error>;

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
    let mut taken = judge(solver, &times, x, step, start, spent)?;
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
        if !solver.core().nlp.has_barriers() {
            return Ok(true);
        }
        let outside = solver.outside(times)?;
        let inside = outside.is_none();
        if left.is_none() {
            left = outside;
        }
        Ok(inside)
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
/// where the settings say), and the shorter-step guard (see `shorter_step`): where the step made
/// the error worse than `start` and the budget has evaluations left after the `spent` ones,
/// shorter fractions, the best of them built.
fn judge<S: Shooting>(
    solver: &mut S,
    times: &Times,
    x: &[f64],
    step: f64,
    start: f64,
    spent: usize,
) -> Result<Taken, Error> {
    let s = *solver.settings();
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
    let guard = S::SHORTER_WITH_BARRIERS || !solver.core().nlp.has_barriers();
    let guarded = taken.error_after.filter(|_| guard);
    let shorter = shorter_step(step, guarded, start, &s, spent, |fraction| {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Horizon, InitSettings, MultipleShooting, Ocp, Settings, SingleShooting};

    /// ẋ = x + u, L = ½(x² + u²), φ = ½x²: unstable without control, and linear-quadratic, so
    /// that single shooting's unknowns and multiple shooting's condensed ones are the same
    /// system.
    struct Unstable;

    impl Ocp for Unstable {
        const NX: usize = 1;
        const NU: usize = 1;
        fn f(&self, _: f64, x: &[f64], u: &[f64], _: &[f64], xdot: &mut [f64]) {
            xdot[0] = x[0] + u[0];
        }
        fn l_grad(&self, _: f64, x: &[f64], u: &[f64], _: &[f64], ox: &mut [f64], ou: &mut [f64]) {
            ox[0] += x[0];
            ou[0] += u[0];
        }
        fn phi_x(&self, _: f64, x: &[f64], _: &[f64], out: &mut [f64]) {
            out[0] += x[0];
        }
        #[allow(clippy::too_many_arguments)]
        fn f_vjp(
            &self,
            _: f64,
            _: &[f64],
            _: &[f64],
            _: &[f64],
            v: &[f64],
            ox: &mut [f64],
            ou: &mut [f64],
        ) {
            ox[0] += v[0];
            ou[0] += v[0];
        }
    }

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
}
