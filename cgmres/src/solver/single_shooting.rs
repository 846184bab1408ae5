//! The single-shooting C/GMRES solver: the facade that ties the NLP, the continuation operator
//! and GMRES together.

use alloc::{vec, vec::Vec};

use crate::continuation::{estimated_error, rhs, At, ForwardDifference};
use crate::error::{check_len, Error};
use crate::linalg::gmres::MatrixFreeGmres;
use crate::linalg::vector::{advance, first_non_finite, norm};
use crate::model::inequality::{cost, psi, slack, Role};
use crate::model::ocp::Ocp;
use crate::nlp::{domain_error, Domain, Nlp, Stages, Trajectory};
use crate::safeguards::recovery::{
    recover, recover_along, recovers, recovery_gmres, ENOUGH, FORCING,
};
use crate::settings::{HeldInput, Settings};
use crate::solver::core::{Core, Times};
use crate::solver::update::{
    continuation_reserve, relaxing, Buffers, Correction, Recovered, Shooting,
};
use crate::solver::Solver;
use crate::status::{GmresInfo, UpdateInfo};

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
    buffers: Buffers,
    /// The step's predicted next state, kept while the corrector's trials move `x_next`.
    x_stepped: Vec<f64>,
}

impl<O: Ocp> SingleShooting<O> {
    /// Validates the settings and the problem's inequalities, and allocates every work vector.
    pub fn new(ocp: O, settings: Settings) -> Result<Self, Error> {
        let nx = ocp.dims().nx;
        let core = Core::new(ocp, settings)?;
        let dim = core.u.len();
        let v = vec![0.0; dim];
        // (Allocated in this order: moving a buffer moves the hot path's heap layout.)
        let gmres = MatrixFreeGmres::new(dim, settings.kmax + continuation_reserve(&settings));
        let recovery_gmres = recovery_gmres(dim, &settings);
        let (res, u_shift, res_shift) = (v.clone(), v.clone(), v.clone());
        let (b, direction, u_trial) = (v.clone(), v.clone(), v);
        let (x_shift, x_stepped, xdot) = (vec![0.0; nx], vec![0.0; nx], vec![0.0; nx]);
        let buffers = Buffers::new(
            (gmres, recovery_gmres),
            (res, u_shift, res_shift),
            (b, direction, u_trial),
            (x_shift, xdot),
            &settings,
        );
        Ok(SingleShooting {
            core,
            buffers,
            x_stepped,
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
        lagrangian(&c.ocp, &mut c.nlp, (t, dtau, x), u)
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
        &self.buffers.x_next
    }

    fn anchor_prediction(&mut self) {
        self.core.path.anchor_at(&self.buffers.x_next);
    }

    fn exchange_start(&mut self) -> bool {
        self.core.exchange_start(&mut self.buffers.x_next, [])
    }

    fn predicted_states(&self) -> &[f64] {
        self.core.nlp.states()
    }

    fn optimality_error(&mut self, t: f64, x: &[f64]) -> Result<f64, Error> {
        self.core.check_point(t, x)?;
        let dtau = self.core.stage_length(t);
        self.error_before(t, dtau, x)
    }

    fn update(&mut self, t: f64, x: &[f64]) -> Result<UpdateInfo, Error> {
        relaxing(self, t, x)
    }
}

impl<O: Ocp> Shooting for SingleShooting<O> {
    const RELAX_WITHOUT_STEP: bool = false;
    const SHORTER_WITH_BARRIERS: bool = true;

    fn parts(&mut self) -> (&mut Core<O>, &mut Buffers) {
        (&mut self.core, &mut self.buffers)
    }

    fn error_before(&mut self, t: f64, dtau: f64, x: &[f64]) -> Result<f64, Error> {
        let Core { ocp, nlp, u, .. } = &mut self.core;
        let res = &mut self.buffers.res;
        nlp.residual(ocp, t, dtau, x, u, res)?;
        Ok(norm(res))
    }

    /// Newton at the measured state, or along the state path (see `recover_along`).
    fn recover(&mut self, t: f64, dtau: f64, x: &[f64], error: f64) -> Result<Recovered, Error> {
        let Core {
            ocp,
            settings: s,
            nlp,
            u,
            udot,
            projected,
            path,
            start,
            ..
        } = &mut self.core;
        if !recovers(s, error) {
            path.idle();
            return Ok(Recovered::default());
        }
        let b = &mut self.buffers;
        start.keep(&[u, udot, &b.x_next, projected]);
        let work = b.recovery.work();
        let r = s.recovery;
        let budget = (s.recovery_evaluations(), ENOUGH * r.threshold, FORCING);
        let (evaluations, e, fraction) = recover_along(
            ocp,
            nlp,
            work,
            path,
            (t, dtau),
            x,
            (u, &mut b.res, error),
            s.fd_step,
            budget,
            r.follow_path,
        )?;
        Ok(Recovered {
            evaluations,
            error: Some(e),
            fraction,
        })
    }

    /// U + h·U̇₀, F there, and b = −ζF − (F(U + h·U̇₀) − F)/h.
    fn linearise(&mut self, times: &Times) -> Result<(), Error> {
        let Core {
            ocp,
            settings: s,
            nlp,
            u,
            udot,
            ..
        } = &mut self.core;
        let b = &mut self.buffers;
        advance(u, udot, s.fd_step, &mut b.u_shift);
        let (ts, dtau_s) = (times.ts, times.dtau_s);
        nlp.residual(ocp, ts, dtau_s, &b.x_shift, &b.u_shift, &mut b.res_shift)?;
        rhs(s.zeta(), s.fd_step, &b.res, &b.res_shift, &mut b.b);
        Ok(())
    }

    /// GMRES on A·P⁻¹ (forward differences of F), the dummy rows preconditioned where they are
    /// (see `precondition`); the direction is U̇₀ + P⁻¹ times its solution.
    fn solve(&mut self, times: &Times, more: (usize, f64)) -> Result<GmresInfo, Error> {
        let Core {
            ocp,
            settings: s,
            nlp,
            udot,
            blocks,
            ..
        } = &mut self.core;
        let b = &mut self.buffers;
        let (ts, dtau_s) = (times.ts, times.dtau_s);
        let precondition = blocks.factor(ocp, nlp, ts, dtau_s, &b.u_shift);
        let mut op = ForwardDifference {
            ocp,
            nlp,
            at: &mut At::fixed(ts, dtau_s, &b.x_shift),
            u: &b.u_shift,
            res_base: &b.res_shift,
            u_trial: &mut b.u_trial,
            h: s.fd_step,
            blocks: precondition.then_some(&mut *blocks),
        };
        let delta = &mut b.direction;
        let (tolerance, kmax) = (s.gmres_tolerance, s.kmax);
        let info = b
            .gmres
            .solve_within(&mut op, &b.b, delta, tolerance, kmax, more)?;
        if precondition {
            blocks.apply_inverse(delta);
        }
        for (d, ud) in delta.iter_mut().zip(udot.iter()) {
            *d += ud;
        }
        if first_non_finite(delta).is_some() {
            return Err(Error::NonFiniteDirection);
        }
        Ok(info)
    }

    fn build(&mut self, fraction: f64, _x: &[f64]) {
        let dt = self.core.settings.sampling_time;
        let b = &mut self.buffers;
        advance(&self.core.u, &b.direction, fraction * dt, &mut b.candidate);
    }

    /// The candidate's prediction from the predicted next state.
    fn outside(&mut self, times: &Times) -> Result<Domain, Error> {
        let Core { ocp, nlp, .. } = &mut self.core;
        let b = &self.buffers;
        let (t, dtau) = (times.t_next, times.dtau_next);
        nlp.forward(
            ocp,
            t,
            dtau,
            &b.x_next,
            &b.candidate,
            &mut Trajectory::Simulated,
        )?;
        nlp.domain(ocp, t, dtau, None, &b.candidate)
    }

    fn estimate(&mut self, _start: f64) -> Option<f64> {
        let s = &self.core.settings;
        let b = &mut self.buffers;
        let f = b.res.iter().copied();
        estimated_error(s.zeta(), s.sampling_time, &b.gmres, f, || 0.0, &mut b.b)
    }

    fn error_after(&mut self, times: &Times) -> Result<f64, Error> {
        let Core { ocp, nlp, .. } = &mut self.core;
        let b = &mut self.buffers;
        let (t, dtau) = (times.t_next, times.dtau_next);
        nlp.residual(ocp, t, dtau, &b.x_next, &b.candidate, &mut b.res_next)?;
        Ok(norm(&b.res_next))
    }

    /// Newton at the next sample's (t, x), where the new solution will be used (see
    /// `newton_at_next`).
    fn correct(
        &mut self,
        at: (f64, &[f64], Option<f64>),
        times: &Times,
        (stepped_error, current): (f64, bool),
        spent: usize,
    ) -> Result<Correction, Error> {
        let left = self
            .core
            .settings
            .recovery_evaluations()
            .saturating_sub(spent);
        // F at the candidate, where the shorter steps' last evaluation was not of it (the
        // corrector is optional: a failing evaluation leaves the step as it is).
        let (fresh, left, evaluations) = if current {
            (true, left, 0)
        } else if left > 2 {
            (self.error_after(times).is_ok(), left - 1, 1)
        } else {
            (false, left, 0)
        };
        if !fresh || left < 2 {
            return Ok(Correction {
                evaluations,
                stepped: None,
            });
        }
        let (n, corrected) = self.newton_at_next(at, times, stepped_error, left)?;
        Ok(Correction {
            evaluations: evaluations + n,
            stepped: (n > 0).then_some((stepped_error, corrected)),
        })
    }
}

impl<O: Ocp> SingleShooting<O> {
    /// The corrector's Newton steps on the candidate at the next sample, from F there
    /// (`res_next`, norm `stepped_error`), within `left` evaluations; where the plant holds the
    /// updated input, the state it is used at moves with each trial's first inputs. Returns the
    /// evaluations spent and the error after.
    fn newton_at_next(
        &mut self,
        (t, x, fraction): (f64, &[f64], Option<f64>),
        times: &Times,
        stepped_error: f64,
        left: usize,
    ) -> Result<(usize, f64), Error> {
        let Core {
            ocp,
            settings: s,
            nlp,
            predictor,
            path,
            ..
        } = &mut self.core;
        let x = path.state(fraction, x);
        let b = &mut self.buffers;
        let (t_next, dtau_next) = (times.t_next, times.dtau_next);
        let dtau = times.dtau;
        let work = b.recovery.work();
        let budget = (left, ENOUGH * s.recovery.threshold, 1, FORCING);
        let dt = s.sampling_time;
        let updated = s.prediction.input == HeldInput::Updated;
        let xdot = &mut b.xdot;
        let mut predict = |nlp: &mut Nlp, trial: &[f64], next: &mut [f64]| {
            let first = &trial[..ocp.dims().nu];
            predictor.rate_holding(ocp, nlp, t, dtau, dt, x, first, xdot)?;
            advance(x, xdot, dt, next);
            Ok(())
        };
        // The prediction the step's error after was measured at, for a corrector that finds
        // nothing lower (its trials move `x_next`).
        if updated {
            self.x_stepped.copy_from_slice(&b.x_next);
        }
        let mut at = if updated {
            At {
                t: t_next,
                dtau: dtau_next,
                x,
                predict: Some((&mut predict, &mut b.x_next)),
            }
        } else {
            At::fixed(t_next, dtau_next, &b.x_next)
        };
        let (n, corrected) = recover(
            ocp,
            nlp,
            work,
            &mut at,
            &mut b.candidate,
            &mut b.res_next,
            stepped_error,
            s.fd_step,
            budget,
        );
        if updated {
            if corrected < stepped_error {
                // The prediction for the corrected solution's first input.
                let first = &b.candidate[..ocp.dims().nu];
                predictor.rate_holding(ocp, nlp, t, dtau, dt, x, first, &mut b.xdot)?;
                advance(x, &b.xdot, dt, &mut b.x_next);
            } else {
                b.x_next.copy_from_slice(&self.x_stepped);
            }
        }
        Ok((n, corrected))
    }
}

/// The discretised Lagrangian J(U; t, x0), whose gradient in U is Δτ·F.
fn lagrangian<O: crate::QuadraticModel>(
    ocp: &O,
    nlp: &mut Nlp,
    (t, dtau, x0): (f64, f64, &[f64]),
    u: &[f64],
) -> Result<f64, Error> {
    nlp.forward(ocp, t, dtau, x0, u, &mut Trajectory::Simulated)?;
    let Stages {
        grid,
        layout,
        inequalities,
        z,
        zt,
        ..
    } = nlp.stages(ocp, t, dtau)?;
    let n = layout.stages;
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(a, b)| a * b).sum::<f64>();
    let (tn, xn, wn) = grid.at(n);
    let mut j = ocp.terminal_cost(tn, xn, wn);
    // νᵀΨ(x_N) and the terminal inequalities' cost terms.
    let mut psi_t = vec![0.0; ocp.dims().ntc];
    ocp.terminal_constraints(tn, xn, wn, &mut psi_t);
    j += dot(&psi_t, &u[layout.terminal()]);
    ocp.terminal_inequalities(tn, xn, wn, zt);
    for (k, spec) in inequalities.terminal().iter().enumerate() {
        j += cost(spec, zt[k]).ok_or_else(|| domain_error(spec, n, ocp.dims().ni + k, zt[k]))?;
    }
    let mut c = vec![0.0; ocp.dims().nc];
    for i in 0..n {
        let (ti, xi, w0) = grid.at(i);
        let ui = &u[layout.u(i)];
        let mut l = ocp.stage_cost(ti, xi, ui, w0);
        ocp.constraints(ti, xi, ui, w0, &mut c);
        l += dot(&c, &u[layout.mu_c(i)]);
        ocp.inequalities(ti, xi, ui, w0, z);
        for (k, spec) in inequalities.specs().iter().enumerate() {
            match inequalities.role(k) {
                Role::Cost => {
                    l += cost(spec, z[k]).ok_or_else(|| domain_error(spec, i, k, z[k]))?
                }
                Role::Dummy(d) => {
                    let s = u[layout.dummy(i)][d];
                    let mu = u[layout.mu_d(i)][d];
                    l += mu * (psi(spec, z[k]) + s * s) - spec.method.weight() * s;
                }
                Role::SemiSmooth(f) => l -= u[layout.semismooth(i)][f] * slack(spec, z[k]).0,
            }
        }
        j += dtau * l;
    }
    Ok(j)
}
