//! The single-shooting C/GMRES solver: the facade that ties the NLP, the continuation operator
//! and GMRES together.

use alloc::{vec, vec::Vec};
use core::time::Duration;

use crate::continuation::{estimated_error, rhs, ForwardDifference};
use crate::core::{fraction_to_boundary, keep_dummies_positive, shorter_step, Core, Times};
use crate::error::{check_len, Error};
use crate::gmres::MatrixFreeGmres;
use crate::nlp::Nlp;
use crate::ocp::{project, Ocp};
use crate::recovery::{
    continuation_more, continuation_reserve, recover, recover_along, recovers, recovery_gmres, At,
    Work, ENOUGH, FORCING,
};
use crate::settings::{HeldInput, Settings};
use crate::solver::{relaxing, Solver};
use crate::status::UpdateInfo;
use crate::vector::{advance, first_non_finite, norm};

/// Single-shooting Continuation/GMRES (Ohtsuka 2004) for an [`Ocp`].
///
/// The unknowns U stack, per stage, the inputs, the dummy inputs and the multipliers (see
/// [`Layout`](crate::Layout)). Each [`update`](Solver::update) integrates U̇ from
/// `F_U·U̇ = −ζF − F_x·ẋ − F_t` over one sampling time, at the cost of kmax + 2 residual
/// evaluations (one more with `measure_error_after`), and allocates nothing. Where the step's
/// prediction would leave a barrier's domain, the step is shortened (see
/// [`UpdateInfo::step`]).
///
/// Build it with [`new`](Self::new), start it with an initialiser of [`Solver`], then call
/// `update` once per sample and apply [`input`](Solver::input).
#[derive(Debug, Clone)]
pub struct SingleShooting<O: Ocp> {
    core: Core<O>,
    gmres: MatrixFreeGmres,
    /// GMRES for the recovery's Newton directions (empty unless recovery is on).
    recovery_gmres: MatrixFreeGmres,
    /// F at the update's (t, x, U).
    res: Vec<f64>,
    /// U + h·U̇₀, where the continuation operator is linearised, and F there.
    u_shift: Vec<f64>,
    res_shift: Vec<f64>,
    /// GMRES' right-hand side and correction ΔU̇.
    b: Vec<f64>,
    delta: Vec<f64>,
    /// The operator's trial point, then the candidate solution.
    u_trial: Vec<f64>,
    /// x + h·ẋ, then the predicted next state x + Δt·ẋ.
    x_shift: Vec<f64>,
    /// The step's predicted next state, kept while the corrector's trials move `x_shift`.
    x_stepped: Vec<f64>,
    xdot: Vec<f64>,
}

impl<O: Ocp> SingleShooting<O> {
    /// Validates the settings and the problem's inequalities, and allocates every work vector.
    pub fn new(ocp: O, settings: Settings) -> Result<Self, Error> {
        let nx = ocp.dims().nx;
        let core = Core::new(ocp, settings)?;
        let dim = core.u.len();
        let v = vec![0.0; dim];
        Ok(SingleShooting {
            core,
            gmres: MatrixFreeGmres::new(dim, settings.kmax + continuation_reserve(&settings)),
            recovery_gmres: recovery_gmres(dim, &settings),
            res: v.clone(),
            u_shift: v.clone(),
            res_shift: v.clone(),
            b: v.clone(),
            delta: v.clone(),
            u_trial: v,
            x_shift: vec![0.0; nx],
            x_stepped: vec![0.0; nx],
            xdot: vec![0.0; nx],
        })
    }

    /// Writes F(U; t, x) for any U (a diagnostic; not real-time).
    pub fn evaluate_residual(
        &mut self,
        t: f64,
        x: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), Error> {
        let c = &mut self.core;
        c.check_point(t, x)?;
        check_len("U", u.len(), c.u.len())?;
        check_len("out", out.len(), c.u.len())?;
        let dtau = c.stage_length(t);
        c.nlp.residual(&c.ocp, t, dtau, x, u, out)
    }

    /// The discretised Lagrangian J(U; t, x), whose gradient in U is Δτ·F (a diagnostic).
    pub fn evaluate_lagrangian(&mut self, t: f64, x: &[f64], u: &[f64]) -> Result<f64, Error>
    where
        O: crate::QuadraticModel,
    {
        let c = &mut self.core;
        c.check_point(t, x)?;
        check_len("U", u.len(), c.u.len())?;
        let dtau = c.stage_length(t);
        c.nlp.lagrangian(&c.ocp, t, dtau, x, u)
    }
}

impl<O: Ocp> Solver for SingleShooting<O> {
    type Problem = O;

    fn core(&self) -> &Core<O> {
        &self.core
    }

    fn core_mut(&mut self) -> &mut Core<O> {
        &mut self.core
    }

    fn predicted_next_state(&self) -> &[f64] {
        &self.x_shift
    }

    fn anchor_prediction(&mut self) {
        self.core.path.anchor_at(&self.x_shift);
    }

    fn exchange_start(&mut self) -> bool {
        self.core.exchange_start(&mut self.x_shift, [])
    }

    fn predicted_states(&self) -> &[f64] {
        self.core.nlp.states()
    }

    fn optimality_error(&mut self, t: f64, x: &[f64]) -> Result<f64, Error> {
        let c = &mut self.core;
        c.check_point(t, x)?;
        let dtau = c.stage_length(t);
        c.nlp.residual(&c.ocp, t, dtau, x, &c.u, &mut self.res)?;
        Ok(norm(&self.res))
    }

    fn update(&mut self, t: f64, x: &[f64]) -> Result<UpdateInfo, Error> {
        relaxing(self, t, x, Self::step)
    }
}

impl<O: Ocp> SingleShooting<O> {
    /// One update with the barriers as they are (see `relaxing`).
    fn step(&mut self, t: f64, x: &[f64]) -> Result<UpdateInfo, Error> {
        let s = self.core.settings;
        let h = s.fd_step;
        let Times {
            dtau,
            ts,
            dtau_s,
            t_next,
            dtau_next,
        } = self.core.times(t);
        let Self {
            core,
            gmres,
            recovery_gmres,
            res,
            u_shift,
            res_shift,
            b,
            delta,
            u_trial,
            x_shift,
            x_stepped,
            xdot,
        } = self;
        let Core {
            ocp,
            nlp,
            u,
            udot,
            projected,
            predictor,
            blocks,
            path,
            start,
            ..
        } = core;
        nlp.residual(ocp, t, dtau, x, u, res)?;
        let error_before = norm(res);
        let r = s.recovery;
        let evaluations = s.recovery_evaluations();
        let (recovery_evaluations, error_recovered, fraction) = if recovers(&s, error_before) {
            start.keep(&[u, udot, x_shift, projected]);
            let work = Work {
                gmres: &mut *recovery_gmres,
                b: &mut *b,
                d: &mut *delta,
                trial: &mut *u_trial,
            };
            let budget = (evaluations, ENOUGH * r.threshold, FORCING);
            let (spent, e, fraction) = recover_along(
                ocp,
                nlp,
                work,
                path,
                (t, dtau),
                x,
                (u, res, error_before),
                h,
                budget,
                r.follow_path,
            )?;
            (spent, Some(e), fraction)
        } else {
            path.idle();
            (0, None, None)
        };
        // The rest of the update works at the path's point where recovery followed it.
        let x = path.state(fraction, x);
        // The input the update steps from (`current_input`).
        project(ocp, u, &mut projected[ocp.dims().nu..]);
        predictor.rate(ocp, nlp, t, dtau, s.sampling_time, x, u, udot, xdot)?;
        advance(x, xdot, h, x_shift);
        advance(u, udot, h, u_shift);
        nlp.residual(ocp, ts, dtau_s, x_shift, u_shift, res_shift)?;
        rhs(s.zeta(), h, res, res_shift, b);
        // GMRES on A·P⁻¹ where the dummy rows are preconditioned (see `precondition`).
        let precondition = blocks.factor(ocp, nlp, ts, dtau_s, u_shift);
        let mut op = ForwardDifference {
            ocp,
            nlp,
            t: ts,
            dtau: dtau_s,
            x: x_shift,
            u: u_shift,
            res_base: res_shift,
            u_trial,
            h,
            blocks: precondition.then_some(&mut *blocks),
        };
        // Within what recovery left of the budget, GMRES goes on beyond kmax while its residual
        // says the error after would exceed half the threshold (see `continuation_more`).
        let start = error_recovered.unwrap_or(error_before);
        let more = continuation_more(&s, recovery_evaluations, start);
        let gmres_info = gmres.solve_within(&mut op, b, delta, s.gmres_tolerance, s.kmax, more)?;
        let recovery_evaluations =
            recovery_evaluations + gmres_info.iterations.saturating_sub(s.kmax);
        if precondition {
            // The step is P⁻¹ times GMRES' solution.
            blocks.apply_inverse(delta);
        }
        // Candidate direction and solution, committed only if finite.
        for (d, ud) in delta.iter_mut().zip(udot.iter()) {
            *d += ud;
        }
        if first_non_finite(delta).is_some() {
            return Err(Error::NonFiniteDirection);
        }
        // The predicted next state, where the new solution will be used.
        advance(x, xdot, s.sampling_time, x_shift);
        // The new solution keeps its dummy inputs positive (see `keep_dummies_positive`) and
        // its prediction from the predicted next state inside every barrier's domain (see
        // `fraction_to_boundary`).
        keep_dummies_positive(&nlp.stage_layout(ocp), u, delta, s.sampling_time);
        let stepped = |fraction: f64, u_trial: &mut [f64]| {
            advance(u, delta, fraction * s.sampling_time, u_trial);
        };
        let step = fraction_to_boundary(|step| {
            stepped(step, u_trial);
            Ok(!nlp.has_barriers()
                || nlp
                    .barrier_violation(ocp, t_next, dtau_next, x_shift, u_trial)?
                    .is_none())
        })?;
        let mut error_estimate = if step == 1.0 {
            let f = res.iter().copied();
            estimated_error(s.zeta(), s.sampling_time, gmres, f, || 0.0, b)
        } else {
            None
        };
        let mut error_after = if s.measure_error_after {
            nlp.residual(ocp, t_next, dtau_next, x_shift, u_trial, res_shift)?;
            Some(norm(res_shift))
        } else {
            None
        };
        // A step that made the error worse, with a recovery budget left: shorter ones.
        let mut step = step;
        let mut recovery_evaluations = recovery_evaluations;
        let shorter = shorter_step(
            step,
            error_after,
            start,
            &s,
            recovery_evaluations,
            |fraction| {
                stepped(fraction, u_trial);
                let at = nlp.residual(ocp, t_next, dtau_next, x_shift, u_trial, res_shift);
                at.ok().map(|()| norm(res_shift))
            },
        );
        // Whether `res_shift` holds F at the candidate (the shorter steps evaluated others).
        let current = shorter.is_none();
        if let Some((fraction, error, spent)) = shorter {
            stepped(fraction, u_trial);
            if fraction != step {
                error_estimate = None;
            }
            (step, error_after) = (fraction, Some(error));
            recovery_evaluations += spent;
        }
        // The rate U moved at: the direction times the fraction of it taken.
        for (ud, d) in udot.iter_mut().zip(delta.iter()) {
            *ud = step * d;
        }
        // The corrector: an error after still above the threshold gets what is left of the
        // budget, Newton at the next sample's (t, x), where the new solution will be used.
        let mut error_stepped = None;
        if let Some(stepped_error) = error_after.filter(|e| *e > r.threshold) {
            let left = evaluations.saturating_sub(recovery_evaluations);
            // F at the candidate, where the shorter steps' last evaluation was not of it.
            let (fresh, left) = if current {
                (true, left)
            } else if left > 2 {
                // (The corrector is optional: a failing evaluation leaves the step as it is.)
                let at = nlp.residual(ocp, t_next, dtau_next, x_shift, u_trial, res_shift);
                recovery_evaluations += 1;
                (at.is_ok(), left - 1)
            } else {
                (false, left)
            };
            if fresh && left >= 2 {
                let work = Work {
                    gmres: &mut *recovery_gmres,
                    b: &mut *b,
                    d: &mut *delta,
                    trial: &mut *u_shift,
                };
                let budget = (left, ENOUGH * r.threshold, 1, FORCING);
                let dt = s.sampling_time;
                // Where the plant holds the updated input, the state the new solution is used
                // at moves with its first inputs.
                let updated = s.prediction.input == HeldInput::Updated;
                let mut predict = |nlp: &mut Nlp, trial: &[f64], next: &mut [f64]| {
                    predictor.rate_holding(
                        ocp,
                        nlp,
                        t,
                        dtau,
                        dt,
                        x,
                        &trial[..ocp.dims().nu],
                        xdot,
                    )?;
                    advance(x, xdot, dt, next);
                    Ok(())
                };
                // The prediction the step's error after was measured at, for a corrector that
                // finds nothing lower (its trials move `x_shift`).
                if updated {
                    x_stepped.copy_from_slice(x_shift);
                }
                let mut at = if updated {
                    At {
                        t: t_next,
                        dtau: dtau_next,
                        x,
                        predict: Some((&mut predict, &mut *x_shift)),
                    }
                } else {
                    At {
                        t: t_next,
                        dtau: dtau_next,
                        x: &*x_shift,
                        predict: None,
                    }
                };
                let (spent, corrected) = recover(
                    ocp,
                    nlp,
                    work,
                    &mut at,
                    u_trial,
                    res_shift,
                    stepped_error,
                    h,
                    budget,
                );
                recovery_evaluations += spent;
                if spent > 0 {
                    error_stepped = Some(stepped_error);
                    error_estimate = None;
                    error_after = Some(corrected);
                }
                if updated {
                    if corrected < stepped_error {
                        // The prediction for the corrected solution's first input.
                        let first = &u_trial[..ocp.dims().nu];
                        predictor.rate_holding(ocp, nlp, t, dtau, dt, x, first, xdot)?;
                        advance(x, xdot, dt, x_shift);
                    } else {
                        x_shift.copy_from_slice(x_stepped);
                    }
                }
            }
        }
        u.copy_from_slice(u_trial);
        Ok(UpdateInfo {
            error_before,
            error_after,
            error_stepped,
            error_estimate,
            gmres: gmres_info,
            step,
            recovery_evaluations,
            error_recovered,
            state_fraction: fraction,
            parameter_fraction: None,
            relaxed: false,
            recovery_undone: false,
            // Measured by `relaxing`.
            elapsed: Duration::ZERO,
        })
    }
}
