//! The shooting core both solvers share: the problem, its settings, the NLP, the solution U and
//! its direction U̇, the start time, and the checks every entry point makes.

use crate::clock::{self, Clock};
use crate::continuation::precondition::DummyBlocks;
use crate::continuation::prediction::Predictor;
use crate::discretisation::layout::Layout;
use crate::error::{check_len, Error};
use crate::model::ocp::{project, Ocp};
use crate::nlp::{Nlp, Trajectory};
use crate::safeguards::path::{ParameterPath, StatePath};
use crate::safeguards::safety::SafetyFilter;
use crate::settings::{Integrator, Settings};
use crate::status::SafetyInfo;
use alloc::{vec, vec::Vec};

/// What an update's solution is, kept where its recovery runs, so that recovery never leaves an
/// update worse than the plain continuation step (see `update::relaxing`): U, U̇, the predicted
/// next state and the projected inputs, and for multiple shooting its trajectories and their
/// rates, in one buffer (empty with recovery off). Kept as the update starts its recovery, it is
/// exchanged with the solver's to run the plain step from the same start, and exchanged back
/// where the recovered update was the better.
#[derive(Debug, Clone)]
pub(crate) struct Start {
    values: Vec<f64>,
    /// Whether `values` holds this update's.
    kept: bool,
}

impl Start {
    /// Room for `len` values where recovery is on; none otherwise.
    pub(crate) fn new(len: usize, settings: &Settings) -> Self {
        let len = if settings.recovery_evaluations() > 0 {
            len
        } else {
            0
        };
        Start {
            values: vec![0.0; len],
            kept: false,
        }
    }

    /// A new update begins: nothing is kept for it yet.
    pub(crate) fn clear(&mut self) {
        self.kept = false;
    }

    /// Keeps `parts`, in order (their lengths summing to the room made).
    pub(crate) fn keep(&mut self, parts: &[&[f64]]) {
        let mut at = 0;
        for p in parts {
            self.values[at..at + p.len()].copy_from_slice(p);
            at += p.len();
        }
        self.kept = at == self.values.len() && at > 0;
    }

    /// Exchanges what was kept with `parts` (as given to [`keep`](Self::keep)); false (nothing
    /// exchanged) where nothing was kept this update.
    pub(crate) fn exchange<'a>(&mut self, parts: impl IntoIterator<Item = &'a mut [f64]>) -> bool {
        if !self.kept {
            return false;
        }
        let mut at = 0;
        for p in parts {
            let n = p.len();
            p.swap_with_slice(&mut self.values[at..at + n]);
            at += n;
        }
        true
    }
}

/// The times and stage lengths an update evaluates at: its own (t, Δτ), the forward-difference
/// point t + h, and the next sample t + Δt.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Times {
    pub(crate) dtau: f64,
    pub(crate) ts: f64,
    pub(crate) dtau_s: f64,
    pub(crate) t_next: f64,
    pub(crate) dtau_next: f64,
}

/// What [`SingleShooting`](crate::SingleShooting) and
/// [`MultipleShooting`](crate::MultipleShooting) hold alike; reached through
/// [`Solver`](crate::Solver). Not constructible outside the crate.
#[derive(Debug, Clone)]
pub struct Core<O: Ocp> {
    pub(crate) ocp: O,
    pub(crate) settings: Settings,
    pub(crate) nlp: Nlp,
    /// The solution U.
    pub(crate) u: Vec<f64>,
    /// Its continuation direction U̇.
    pub(crate) udot: Vec<f64>,
    /// The start of a growing horizon.
    pub(crate) t0: f64,
    pub(crate) initialized: bool,
    /// The first inputs projected onto their boxes (`Solver::projected_input`), then the first
    /// inputs the last update stepped from, projected (`Solver::current_input`): NU values each,
    /// in one buffer. (A separate allocation for the second shifted every buffer allocated after
    /// it and made the flagship's update 15 % slower, F itself 14 %: measured, alignment.)
    pub(crate) projected: Vec<f64>,
    /// Where elapsed times come from.
    pub(crate) clock: Clock,
    /// The prediction of the next measured state.
    pub(crate) predictor: Predictor,
    /// The dummy rows' right preconditioner.
    pub(crate) blocks: DummyBlocks,
    /// The safety filter's buffers (see `Solver::safe_input`).
    pub(crate) filter: SafetyFilter,
    /// The state the solution was made for, and recovery's path from it (see `path`).
    pub(crate) path: StatePath,
    /// The parameters the solution was made for, and the path to the application's (see
    /// `path::ParameterPath`).
    pub(crate) params: ParameterPath,
    /// The solution the update started from, where its recovery ran (see `Start`).
    pub(crate) start: Start,
}

/// Whether the continuation's GMRES is preconditioned on the dummy rows for stages integrated
/// by `integrator` (see `Settings::precondition_dummies`): as the settings say, by default with
/// RK4 stages.
pub(crate) fn preconditions(settings: &Settings, integrator: Integrator) -> bool {
    settings
        .precondition_dummies
        .unwrap_or(matches!(integrator, Integrator::Rk4 { .. }))
}

impl<O: Ocp> Core<O> {
    /// Validates the settings, the parameters and the inequalities, and sizes U.
    pub(crate) fn new(ocp: O, settings: Settings) -> Result<Self, Error> {
        settings.validate()?;
        if let Some(name) = ocp.nonfinite_parameter() {
            return Err(Error::NonFiniteParameter(name));
        }
        let nlp = Nlp::new(&ocp, settings.stages, settings.integrator)?;
        let d = ocp.dims();
        let dim = nlp.layout.dim();
        let nlp_layout = nlp.layout;
        let nlp_integrator = nlp.integrator();
        Ok(Core {
            ocp,
            settings,
            nlp,
            u: vec![0.0; dim],
            udot: vec![0.0; dim],
            t0: 0.0,
            initialized: false,
            projected: vec![0.0; 2 * d.nu],
            clock: clock::DEFAULT,
            predictor: Predictor::new(d, settings.prediction),
            blocks: DummyBlocks::new(nlp_layout, preconditions(&settings, nlp_integrator)),
            filter: SafetyFilter::new(d),
            path: StatePath::new(d.nx, dim),
            params: ParameterPath::new(d.np, d.nx),
            start: Start::new(2 * dim + d.nx + 2 * d.nu, &settings),
        })
    }

    pub(crate) fn layout(&self) -> Layout {
        self.nlp.layout
    }

    /// The stage length Δτ = T(t)/N.
    pub(crate) fn stage_length(&self, t: f64) -> f64 {
        self.settings.horizon.length(t, self.t0) / self.settings.stages as f64
    }

    /// The times and stage lengths of an update at t.
    pub(crate) fn times(&self, t: f64) -> Times {
        let s = &self.settings;
        let (ts, t_next) = (t + s.fd_step, t + s.sampling_time);
        Times {
            dtau: self.stage_length(t),
            ts,
            dtau_s: self.stage_length(ts),
            t_next,
            dtau_next: self.stage_length(t_next),
        }
    }

    /// Checks t, x and the parameters, and re-reads the inequalities.
    pub(crate) fn check_point(&mut self, t: f64, x: &[f64]) -> Result<(), Error> {
        if !t.is_finite() {
            return Err(Error::NonFiniteTime(t));
        }
        check_len("x", x.len(), self.ocp.dims().nx)?;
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

    /// [`check_point`](Self::check_point) for an update: also that an initialiser has run.
    pub(crate) fn check_update(&mut self, t: f64, x: &[f64]) -> Result<(), Error> {
        if !self.initialized {
            return Err(Error::NotInitialized);
        }
        self.check_point(t, x)
    }

    /// The first stage's inputs, each projected onto its box `Ocp::input_bounds` (max, then
    /// min: no panic for a NaN or an empty box).
    pub(crate) fn project(&mut self) -> &[f64] {
        let nu = self.ocp.dims().nu;
        project(&self.ocp, &self.u, &mut self.projected[..nu]);
        &self.projected[..nu]
    }

    /// `u` filtered for the plant at (t, x) (see `Solver::safe_input`).
    pub(crate) fn safe_input(
        &mut self,
        t: f64,
        x: &[f64],
        u: &mut [f64],
    ) -> Result<SafetyInfo, Error> {
        self.check_point(t, x)?;
        let times = (t, self.stage_length(t), self.settings.sampling_time);
        self.filter
            .apply(&self.ocp, &mut self.nlp, &mut self.predictor, times, x, u)
    }

    /// ‖F(U; t, x)‖ of the current inputs (see `Solver::stationarity`). F goes to a vector of
    /// its own, allocated here: a buffer beside the solver's would move the hot path's heap
    /// layout for a diagnostic.
    pub(crate) fn stationarity(&mut self, t: f64, x: &[f64]) -> Result<f64, Error> {
        self.check_point(t, x)?;
        let dtau = self.stage_length(t);
        let mut f = vec![0.0; self.u.len()];
        self.nlp.residual(&self.ocp, t, dtau, x, &self.u, &mut f)?;
        Ok(crate::linalg::vector::norm(&f))
    }

    /// The states the current inputs produce from (t, x), on the grid at t: one forward pass.
    pub(crate) fn rollout(&mut self, t: f64, x: &[f64]) -> Result<&[f64], Error> {
        self.check_point(t, x)?;
        let dtau = self.stage_length(t);
        self.nlp
            .forward(&self.ocp, t, dtau, x, &self.u, &mut Trajectory::Simulated)?;
        Ok(self.nlp.states())
    }

    /// Keeps U's first inputs, projected, as the current input (see `Solver::current_input`).
    pub(crate) fn keep_current(&mut self) {
        let nu = self.ocp.dims().nu;
        project(&self.ocp, &self.u, &mut self.projected[nu..]);
    }

    /// Exchanges U, U̇, the solver's predicted next state `x_next`, the projected inputs and the
    /// solver's `rest` with what the update kept as its recovery began (see [`Start`]), in the
    /// order the solver kept them; false where nothing was kept.
    pub(crate) fn exchange_start<const N: usize>(
        &mut self,
        x_next: &mut [f64],
        rest: [&mut [f64]; N],
    ) -> bool {
        let Core {
            u,
            udot,
            projected,
            start,
            ..
        } = self;
        let shared = [&mut u[..], &mut udot[..], x_next, &mut projected[..]];
        start.exchange(shared.into_iter().chain(rest))
    }

    /// The current input (see `Solver::current_input`).
    pub(crate) fn current(&self) -> &[f64] {
        &self.projected[self.ocp.dims().nu..]
    }

    /// Replaces U with a finite vector of its length and resets U̇.
    pub(crate) fn set_solution(&mut self, u: &[f64]) -> Result<(), Error> {
        check_len("solution", u.len(), self.u.len())?;
        if let Some(index) = u.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteInput {
                index,
                value: u[index],
            });
        }
        self.u.copy_from_slice(u);
        self.udot.fill(0.0);
        self.keep_current();
        self.path.forget();
        self.params.forget();
        Ok(())
    }

    /// The solution was just made for the problem's parameters as they are (an initialiser).
    pub(crate) fn made_for_parameters(&mut self) {
        let Core { params, ocp, .. } = self;
        params.restart(|p| ocp.parameters(p));
    }

    /// Whether this update follows a changed parameter ([`Settings::follow_parameters`]): the
    /// application's differ from those the solution was made for.
    pub(crate) fn parameters_changed(&mut self) -> bool {
        if !self.settings.follow_parameters || self.ocp.dims().np == 0 {
            return false;
        }
        let Core { params, ocp, .. } = self;
        params.read(|p| ocp.parameters(p))
    }

    /// Places the update on the parameter path given ‖F‖ at the application's parameters, and
    /// sets the problem's parameters to the point where it lies short of them. Returns the
    /// fraction of the remaining way.
    pub(crate) fn place_parameters(&mut self, error: f64) -> Result<f64, Error> {
        let s = self.params.place(error);
        if s < 1.0 {
            self.ocp.set_parameters(self.params.point());
            if let Err(e) = self.nlp.refresh(&self.ocp) {
                self.restore_parameters(s);
                return Err(e);
            }
        }
        Ok(s)
    }

    /// Puts the application's parameters back after an update that worked at the fraction `s`
    /// of the parameter path.
    pub(crate) fn restore_parameters(&mut self, s: f64) {
        if s < 1.0 {
            self.ocp.set_parameters(self.params.target());
            // (The application's parameters were valid when the update began.)
            let _ = self.nlp.refresh(&self.ocp);
        }
    }
}
