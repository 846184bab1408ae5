//! The single-shooting C/GMRES solver: the facade that ties the NLP, the continuation operator
//! and GMRES together.

pub(crate) mod nlp;

use std::time::Instant;

use crate::continuation::{rhs, ForwardDifference};
use crate::error::{first_non_finite, Error};
use crate::gmres::{norm, MatrixFreeGmres};
use crate::layout::Layout;
use crate::ocp::Ocp;
use crate::settings::Settings;
use crate::status::UpdateInfo;
use nlp::Nlp;

/// Single-shooting Continuation/GMRES (Ohtsuka 2004) for an [`Ocp`].
///
/// The unknowns U stack, per stage, the inputs, the dummy inputs and the multipliers (see
/// [`Layout`]). Each [`update`](Self::update) integrates U̇ from `F_U·U̇ = −ζF − F_x·ẋ − F_t`
/// over one sampling time, at the cost of kmax + 2 residual evaluations (one more with
/// `measure_error_after`), and allocates nothing.
///
/// Build it with [`new`](Self::new), start it with an initialiser
/// ([`init_newton_gmres`](Self::init_newton_gmres), [`init_dense_newton`](Self::init_dense_newton)
/// or [`init_zero_horizon`](Self::init_zero_horizon)), then call `update` once per sample and
/// apply [`input`](Self::input).
#[derive(Debug, Clone)]
pub struct SingleShooting<O: Ocp> {
    pub(crate) ocp: O,
    pub(crate) settings: Settings,
    pub(crate) nlp: Nlp,
    pub(crate) gmres: MatrixFreeGmres,
    pub(crate) u: Vec<f64>,
    pub(crate) udot: Vec<f64>,
    pub(crate) f: Vec<f64>,
    /// U + h·U̇₀, where the continuation operator is linearised.
    pub(crate) u_shift: Vec<f64>,
    pub(crate) f1: Vec<f64>,
    pub(crate) b: Vec<f64>,
    pub(crate) delta: Vec<f64>,
    pub(crate) u_trial: Vec<f64>,
    pub(crate) x_shift: Vec<f64>,
    pub(crate) xdot: Vec<f64>,
    pub(crate) t0: f64,
    pub(crate) initialized: bool,
}

impl<O: Ocp> SingleShooting<O> {
    /// Validates the settings and the problem's inequalities, and allocates every work vector.
    pub fn new(ocp: O, settings: Settings) -> Result<Self, Error> {
        settings.validate()?;
        if let Some(name) = ocp.nonfinite_parameter() {
            return Err(Error::NonFiniteParameter(name));
        }
        let nlp = Nlp::new(&ocp, settings.stages, settings.integrator)?;
        let dim = nlp.layout.dim();
        let v = vec![0.0; dim];
        Ok(SingleShooting {
            ocp,
            settings,
            gmres: MatrixFreeGmres::new(dim, settings.kmax),
            nlp,
            u: v.clone(),
            udot: v.clone(),
            f: v.clone(),
            u_shift: v.clone(),
            f1: v.clone(),
            b: v.clone(),
            delta: v.clone(),
            u_trial: v,
            x_shift: vec![0.0; O::NX],
            xdot: vec![0.0; O::NX],
            t0: 0.0,
            initialized: false,
        })
    }

    /// The problem.
    pub fn ocp(&self) -> &O {
        &self.ocp
    }

    /// The problem, to change its parameters between updates.
    pub fn ocp_mut(&mut self) -> &mut O {
        &mut self.ocp
    }

    /// The settings (fixed at construction).
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Where each stage's unknowns sit in [`solution`](Self::solution).
    pub fn layout(&self) -> Layout {
        self.nlp.layout
    }

    /// The whole solution U.
    pub fn solution(&self) -> &[f64] {
        &self.u
    }

    /// The continuation direction U̇ of the last update.
    pub fn direction(&self) -> &[f64] {
        &self.udot
    }

    /// The input to apply now: the first stage's inputs.
    pub fn input(&self) -> &[f64] {
        &self.u[..O::NU]
    }

    /// The inputs of stage `i` (`None` past the horizon).
    pub fn stage_input(&self, i: usize) -> Option<&[f64]> {
        (i < self.nlp.layout.stages).then(|| &self.u[self.nlp.layout.u(i)])
    }

    /// The time the solver was initialised at (t0 of a growing horizon).
    pub fn initial_time(&self) -> f64 {
        self.t0
    }

    /// Replaces the whole solution U (for example with one computed elsewhere) and resets U̇.
    pub fn set_solution(&mut self, u: &[f64]) -> Result<(), Error> {
        check_len("solution", u.len(), self.u.len())?;
        if let Some(index) = u.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteInput {
                index,
                value: u[index],
            });
        }
        self.u.copy_from_slice(u);
        self.udot.fill(0.0);
        Ok(())
    }

    /// The stage length Δτ = T(t)/N.
    pub fn stage_length(&self, t: f64) -> f64 {
        self.settings.horizon.length(t, self.t0) / self.settings.stages as f64
    }

    /// Checks t, x and the parameters, and re-reads the inequalities.
    pub(crate) fn check_point(&mut self, t: f64, x: &[f64]) -> Result<(), Error> {
        if !t.is_finite() {
            return Err(Error::NonFiniteTime(t));
        }
        check_len("x", x.len(), O::NX)?;
        if let Some(index) = x.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteState {
                index,
                value: x[index],
            });
        }
        if let Some(name) = self.ocp.nonfinite_parameter() {
            return Err(Error::NonFiniteParameter(name));
        }
        self.nlp.refresh(&self.ocp)
    }

    /// Writes F(U; t, x) for any U (a diagnostic; not real-time).
    pub fn evaluate_residual(
        &mut self,
        t: f64,
        x: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), Error> {
        self.check_point(t, x)?;
        check_len("U", u.len(), self.u.len())?;
        check_len("out", out.len(), self.u.len())?;
        let dtau = self.stage_length(t);
        self.nlp.residual(&self.ocp, t, dtau, x, u, out)
    }

    /// The discretised Lagrangian J(U; t, x), whose gradient in U is Δτ·F (a diagnostic).
    pub fn evaluate_lagrangian(&mut self, t: f64, x: &[f64], u: &[f64]) -> Result<f64, Error> {
        self.check_point(t, x)?;
        check_len("U", u.len(), self.u.len())?;
        let dtau = self.stage_length(t);
        self.nlp.lagrangian(&self.ocp, t, dtau, x, u)
    }

    /// ‖F(U; t, x)‖₂ of the current solution.
    pub fn optimality_error(&mut self, t: f64, x: &[f64]) -> Result<f64, Error> {
        self.check_point(t, x)?;
        let dtau = self.stage_length(t);
        self.nlp
            .residual(&self.ocp, t, dtau, x, &self.u, &mut self.f)?;
        Ok(norm(&self.f))
    }

    /// The states predicted by the last residual evaluation, (N + 1)·NX values, stage-major.
    pub fn predicted_states(&self) -> &[f64] {
        self.nlp.states()
    }

    /// One continuation step at time `t` and measured state `x`: U ← U + Δt·U̇.
    ///
    /// On `Err` the solution and direction are left as they were, and the next call may go on.
    /// Allocates nothing.
    pub fn update(&mut self, t: f64, x: &[f64]) -> Result<UpdateInfo, Error> {
        let start = Instant::now();
        if !self.initialized {
            return Err(Error::NotInitialized);
        }
        self.check_point(t, x)?;
        let s = self.settings;
        let h = s.fd_step;
        let dtau = self.stage_length(t);
        let ts = t + h;
        let dtau_s = self.stage_length(ts);
        let t_next = t + s.sampling_time;
        let dtau_next = self.stage_length(t_next);
        let Self {
            ocp,
            nlp,
            gmres,
            u,
            udot,
            f,
            u_shift,
            f1,
            b,
            delta,
            u_trial,
            x_shift,
            xdot,
            ..
        } = self;
        nlp.residual(ocp, t, dtau, x, u, f)?;
        let error_before = norm(f);
        state_rate(ocp, nlp, t, dtau, x, &u[..O::NU], xdot)?;
        advance(x, xdot, h, x_shift);
        advance(u, udot, h, u_shift);
        nlp.residual(ocp, ts, dtau_s, x_shift, u_shift, f1)?;
        rhs(s.zeta, h, f, f1, b);
        let mut op = ForwardDifference {
            ocp,
            nlp,
            t: ts,
            dtau: dtau_s,
            x: x_shift,
            u: u_shift,
            f_base: f1,
            u_trial,
            h,
        };
        let gmres_info = gmres.solve(&mut op, b, delta, s.gmres_tolerance)?;
        // Candidate direction and solution, committed only if finite.
        for (d, ud) in delta.iter_mut().zip(udot.iter()) {
            *d += ud;
        }
        if first_non_finite(delta).is_some() {
            return Err(Error::NonFiniteDirection);
        }
        // The predicted next state, where the new solution will be used.
        advance(x, xdot, s.sampling_time, x_shift);
        // Fraction to the boundary: halve the step until the new solution's prediction from the
        // predicted next state stays inside every barrier's domain. When no fraction does (the
        // state's own motion carries the prediction out), the full step is kept and the next
        // update, at the measured state, decides.
        let mut step = 1.0;
        loop {
            for ((ut, ui), d) in u_trial.iter_mut().zip(u.iter()).zip(delta.iter()) {
                *ut = ui + step * s.sampling_time * d;
            }
            if !nlp.has_barriers()
                || nlp
                    .barrier_violation(ocp, t_next, dtau_next, x_shift, u_trial)?
                    .is_none()
            {
                break;
            }
            if step < MIN_STEP {
                step = 1.0;
                for ((ut, ui), d) in u_trial.iter_mut().zip(u.iter()).zip(delta.iter()) {
                    *ut = ui + s.sampling_time * d;
                }
                break;
            }
            step *= 0.5;
        }
        let error_after = if s.measure_error_after {
            nlp.residual(ocp, t_next, dtau_next, x_shift, u_trial, f1)?;
            Some(norm(f1))
        } else {
            None
        };
        u.copy_from_slice(u_trial);
        udot.copy_from_slice(delta);
        Ok(UpdateInfo {
            error_before,
            error_after,
            gmres: gmres_info,
            step,
            elapsed: start.elapsed(),
        })
    }
}

/// ẋ = f(t, x, u₀, w(t)), the model's rate of the measured state, which must be finite.
pub(crate) fn state_rate<O: Ocp>(
    ocp: &O,
    nlp: &mut Nlp,
    t: f64,
    dtau: f64,
    x: &[f64],
    u0: &[f64],
    xdot: &mut [f64],
) -> Result<(), Error> {
    let w = nlp.signals_now(ocp, t, dtau)?;
    ocp.f(t, x, u0, w, xdot);
    match xdot.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFiniteState {
            index,
            value: xdot[index],
        }),
        None => Ok(()),
    }
}

/// `out = x + dt·xdot`.
pub(crate) fn advance(x: &[f64], xdot: &[f64], dt: f64, out: &mut [f64]) {
    for ((o, xi), di) in out.iter_mut().zip(x).zip(xdot) {
        *o = xi + dt * di;
    }
}

/// The smallest step fraction tried before a barrier violation is reported.
const MIN_STEP: f64 = 1.0 / 1024.0;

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
