//! [`Solver`]: what both C/GMRES solvers offer, so that code driving a controller (a control
//! loop, the `sim` feature's closed loop, a benchmark) is written once for either.

pub(crate) mod core;
pub(crate) mod init;
pub(crate) mod multiple_shooting;
pub(crate) mod single_shooting;
pub(crate) mod update;

use crate::discretisation::layout::Layout;
use crate::error::Error;
use crate::model::ocp::Ocp;
use crate::settings::{InitSettings, Settings};
use crate::solver::core::Core;
use crate::status::{InitInfo, SafetyInfo, UpdateInfo};

use crate::clock::Clock;

/// A Continuation/GMRES solver: [`SingleShooting`](crate::SingleShooting) or
/// [`MultipleShooting`](crate::MultipleShooting).
///
/// Build one with its `new`, start it with an initialiser, then call [`update`](Self::update)
/// once per sample and apply [`input`](Self::input). The trait is implemented by the crate's
/// two solvers only (its hidden methods reach their shared core).
///
/// ```
/// use cgmres::{InitSettings, MultipleShooting, Ocp, Settings, SingleShooting, Solver};
///
/// #[derive(Ocp)]
/// #[ocp(states(p), inputs(u), dynamics(p = u),
///       stage_cost = 0.5 * (p.powi(2) + u.powi(2)), terminal_cost = 0.5 * p.powi(2))]
/// struct Integrator {}
///
/// /// One control loop for either solver.
/// fn regulate<S: Solver>(mut solver: S) -> Result<f64, cgmres::Error> {
///     let mut x = [1.0];
///     solver.init_dense_newton(0.0, &x, &[0.0], &InitSettings::default())?;
///     for k in 0..1000 {
///         solver.update(k as f64 * 1e-3, &x)?;
///         x[0] += 1e-3 * solver.input()[0];
///     }
///     Ok(x[0])
/// }
///
/// let settings = Settings { stages: 20, ..Settings::default() };
/// assert!(regulate(SingleShooting::new(Integrator {}, settings)?)?.abs() < 0.5);
/// assert!(regulate(MultipleShooting::new(Integrator {}, settings)?)?.abs() < 0.5);
/// # Ok::<(), cgmres::Error>(())
/// ```
pub trait Solver {
    /// The problem it solves.
    type Problem: Ocp;

    /// One continuation step at time `t` and measured state `x`: U ← U + Δt·U̇ (after a bounded
    /// recovery, where [`Settings::recovery`] asks for one).
    ///
    /// On `Err` the solution is left as it was before the continuation step (a recovery that
    /// improved it is kept), and the next call may go on: after bad input (a wrong length, a
    /// non-finite state or time) nothing has changed; after a failure of the step itself its
    /// direction U̇ is zero, so that the next update does not start from the direction that
    /// failed. Allocates nothing.
    fn update(&mut self, t: f64, x: &[f64]) -> Result<UpdateInfo, Error>;

    /// The optimality error of the current solution at (t, x): ‖F‖₂ (for multiple shooting,
    /// with the trajectories' defects), the residual the solver drives to zero and its updates
    /// report. The two solvers' differ: multiple shooting's takes F_U along its stored
    /// trajectories and adds their defects, so the same inputs read differently in each; compare
    /// solvers by [`stationarity`](Self::stationarity).
    fn optimality_error(&mut self, t: f64, x: &[f64]) -> Result<f64, Error>;

    /// ‖F(U; t, x)‖₂ of the current inputs U with the states simulated from the measured x (the
    /// gradient of the problem condensed onto the inputs, single shooting's residual): one
    /// measure of optimality for both solvers, the same number for the same U. One residual
    /// evaluation and one vector of U's length allocated; a diagnostic, not part of `update`.
    ///
    /// ```
    /// use cgmres::{Horizon, InitSettings, MultipleShooting, Ocp, Settings, SingleShooting, Solver};
    ///
    /// #[derive(Ocp)]
    /// #[ocp(states(p, v), inputs(u), dynamics(p = v, v = u),
    ///       stage_cost = 0.5 * (p.powi(2) + v.powi(2) + u.powi(2)))]
    /// struct Cart {}
    ///
    /// let s = Settings { stages: 10, horizon: Horizon::fixed(1.0), ..Settings::default() };
    /// let (mut ms, mut ss) = (MultipleShooting::new(Cart {}, s)?, SingleShooting::new(Cart {}, s)?);
    /// let mut x = [1.0, 0.0];
    /// ms.init_dense_newton(0.0, &x, &[0.0], &InitSettings::default())?;
    /// for k in 0..20 {
    ///     ms.update(k as f64 * 1e-3, &x)?;
    ///     x[1] += 1e-3 * (ms.input()[0] + 0.5); // a plant unlike the model
    /// }
    /// ss.init_with_solution(0.0, ms.solution())?;
    /// let (a, b) = (ms.stationarity(0.02, &x)?, ss.stationarity(0.02, &x)?);
    /// assert!((a - b).abs() <= 1e-12 * b.max(1e-300));
    /// assert_eq!(b, ss.optimality_error(0.02, &x)?);
    /// # Ok::<(), cgmres::Error>(())
    /// ```
    fn stationarity(&mut self, t: f64, x: &[f64]) -> Result<f64, Error> {
        self.core_mut().stationarity(t, x)
    }

    /// The states x₀..x_N the solver holds, (N + 1)·NX values, stage-major: for single
    /// shooting those of its last residual evaluation (after an update, that may be a GMRES
    /// probe or the step check rather than the new solution), for multiple shooting the stored
    /// trajectory (empty before the first update). For the prediction of the current solution,
    /// use [`rollout`](Self::rollout).
    fn predicted_states(&self) -> &[f64];

    /// The state the last update predicted for the next sample, x(t + Δt) (see
    /// [`Prediction`](crate::Prediction)): where its new solution is meant to be used and its
    /// `error_after` measured. Compare it with the next measurement to see how far the model and
    /// the prediction are from the plant. NX values; meaningful after an update that returned
    /// `Ok` (zeros before the first).
    fn predicted_next_state(&self) -> &[f64];

    /// The rollout of the current solution: the states x₀..x_N ((N + 1)·NX values,
    /// stage-major) that its inputs produce from the state `x` at time `t`, on the horizon's
    /// grid at t, through the solver's own integrator. One forward pass; allocates nothing.
    fn rollout(&mut self, t: f64, x: &[f64]) -> Result<&[f64], Error> {
        self.core_mut().rollout(t, x)
    }

    #[doc(hidden)]
    fn core(&self) -> &Core<Self::Problem>;

    #[doc(hidden)]
    fn core_mut(&mut self) -> &mut Core<Self::Problem>;

    /// Called whenever U is replaced from outside the continuation (an initialiser,
    /// [`set_solution`](Self::set_solution)).
    #[doc(hidden)]
    fn solution_replaced(&mut self) {}

    /// Called after an update that returned `Ok`: its new solution is made for the predicted
    /// next state (the anchor of recovery's state path).
    #[doc(hidden)]
    fn anchor_prediction(&mut self) {}

    /// Exchanges the solution (with its predicted next state and projected inputs) with what
    /// this update kept as its recovery began; false where recovery did not run in it.
    #[doc(hidden)]
    fn exchange_start(&mut self) -> bool;

    /// The stage integrator the solver evaluates by: [`Settings::integrator`], with
    /// [`Integrator::Auto`](crate::Integrator::Auto) as the last initialiser chose it (Euler
    /// before one has run).
    fn integrator(&self) -> crate::settings::Integrator {
        self.core().nlp.integrator()
    }

    /// The problem.
    fn ocp(&self) -> &Self::Problem {
        &self.core().ocp
    }

    /// The problem, to change its parameters between updates.
    fn ocp_mut(&mut self) -> &mut Self::Problem {
        &mut self.core_mut().ocp
    }

    /// Sets the clock [`UpdateInfo::elapsed`] and [`InitInfo::elapsed`] are read from (see
    /// [`Clock`]): the application's own time base, for example a cycle counter without `std`,
    /// where there is no default clock and the elapsed times are zero until one is set.
    ///
    /// ```
    /// use cgmres::{Ocp, Settings, SingleShooting, Solver};
    /// #[derive(Ocp)]
    /// #[ocp(states(x), inputs(u), dynamics(x = u), stage_cost = 0.5 * (x * x + u * u))]
    /// struct Scalar;
    /// use core::sync::atomic::{AtomicU64, Ordering};
    /// use core::time::Duration;
    /// // A stand-in for a hardware counter: 5 µs pass between two readings.
    /// static MICROS: AtomicU64 = AtomicU64::new(0);
    /// let mut solver = SingleShooting::new(Scalar, Settings::default())?;
    /// solver.set_clock(|| Duration::from_micros(MICROS.fetch_add(5, Ordering::Relaxed)));
    /// solver.init_with_solution(0.0, &vec![0.0; solver.solution().len()])?;
    /// assert_eq!(solver.update(0.0, &[0.0])?.elapsed, Duration::from_micros(5));
    /// # Ok::<(), cgmres::Error>(())
    /// ```
    fn set_clock(&mut self, clock: Clock) {
        self.core_mut().clock = clock;
    }

    /// The settings (fixed at construction).
    fn settings(&self) -> &Settings {
        &self.core().settings
    }

    /// Where each stage's unknowns sit in [`solution`](Self::solution).
    fn layout(&self) -> Layout {
        self.core().layout()
    }

    /// The whole solution U.
    fn solution(&self) -> &[f64] {
        &self.core().u
    }

    /// The continuation direction U̇ of the last update: the rate its step moved U at (GMRES'
    /// direction times [`UpdateInfo::step`]); zero after an update that failed.
    fn direction(&self) -> &[f64] {
        &self.core().udot
    }

    /// The input to apply now: the first stage's inputs.
    fn input(&self) -> &[f64] {
        &self.core().u[..self.ocp().dims().nu]
    }

    /// The input to apply now, each entry projected onto its box ([`Ocp::input_bounds`]).
    ///
    /// [`input`](Self::input) is the solution itself: right for the solver's own bookkeeping
    /// and for plants that clip nothing, but while C/GMRES tracks a sudden change (a setpoint
    /// step, a disturbance) a dummy-input or semi-smooth bound holds only approximately and the
    /// solution may leave its box. Send an actuator this one.
    ///
    /// ```
    /// use cgmres::{Ocp, Settings, SingleShooting, Solver};
    ///
    /// #[derive(Ocp)]
    /// #[ocp(states(x), inputs(u), dynamics(x = u), stage_cost = u.powi(2),
    ///       inequality(u, lower = -1.0, upper = 1.0, dummy = 0.1))]
    /// struct Bounded {}
    ///
    /// let mut solver = SingleShooting::new(Bounded {}, Settings { stages: 2, ..Settings::default() })?;
    /// // u, s, μ per stage: a first input past its bound.
    /// solver.init_with_solution(0.0, &[1.2, 0.1, 1.0, 0.5, 0.1, 1.0])?;
    /// assert_eq!(solver.input(), &[1.2]);
    /// assert_eq!(solver.projected_input(), &[1.0]);
    /// # Ok::<(), cgmres::Error>(())
    /// ```
    fn projected_input(&mut self) -> &[f64] {
        self.core_mut().project()
    }

    /// The first inputs of the solution the last update stepped from (after its recovery), each
    /// projected onto its box: the input the default prediction of the next state assumes
    /// ([`HeldInput::Current`](crate::HeldInput)), the optimal input for the measured state.
    /// After an initialiser, the first inputs it found.
    ///
    /// [`projected_input`](Self::projected_input) is the updated solution's (meant for
    /// t + Δt, as AutoGenU applies it). Where the optimality error is sensitive to the state
    /// (single shooting over a long horizon of an unstable plant) the prediction must assume the
    /// input the plant receives: on the cart-pole after a 1 m step, with the default prediction,
    /// ‖F‖ at the next sample stays at 5e-5 when the plant receives this input and jumps to
    /// 1.2e-2 with the updated one; to apply the updated one, predict with
    /// [`HeldInput::Updated`](crate::HeldInput) and RK4 (see [`Prediction`](crate::Prediction)).
    fn current_input(&self) -> &[f64] {
        self.core().current()
    }

    /// The input the plant should hold over the next sample: the one the update's prediction of
    /// the next state assumed ([`Prediction::input`](crate::Prediction::input)), so that the
    /// plant goes where the new solution is made for. [`current_input`](Self::current_input) with
    /// [`HeldInput::Current`](crate::HeldInput::Current) (the default),
    /// [`projected_input`](Self::projected_input) with
    /// [`HeldInput::Updated`](crate::HeldInput::Updated). One setting, the prediction's input,
    /// decides both what is predicted and what is applied; `sim::simulate` applies this.
    ///
    /// ```
    /// use cgmres::{HeldInput, Ocp, Prediction, Settings, SingleShooting, Solver};
    ///
    /// #[derive(Ocp)]
    /// #[ocp(states(x), inputs(u), dynamics(x = u), stage_cost = u.powi(2),
    ///       inequality(u, lower = -1.0, upper = 1.0, dummy = 0.1))]
    /// struct Bounded {}
    ///
    /// let updated = Settings {
    ///     stages: 2,
    ///     prediction: Prediction::holding(HeldInput::Updated),
    ///     ..Settings::default()
    /// };
    /// let mut solver = SingleShooting::new(Bounded {}, updated)?;
    /// solver.init_with_solution(0.0, &[1.2, 0.1, 1.0, 0.5, 0.1, 1.0])?;
    /// assert_eq!(solver.applied_input(), &[1.0]);
    /// # Ok::<(), cgmres::Error>(())
    /// ```
    fn applied_input(&mut self) -> &[f64] {
        match self.settings().prediction.input {
            crate::settings::HeldInput::Current => self.current_input(),
            crate::settings::HeldInput::Updated => self.projected_input(),
        }
    }

    /// Filters `u`, the input the plant is about to hold over the next sample from the measured
    /// state `x` at `t` (for example [`projected_input`](Self::projected_input) or
    /// [`current_input`](Self::current_input)), in place: a safety filter for the bounds the
    /// problem holds hard (every [`Method`](crate::Method) but the exterior penalty).
    ///
    /// The input is projected onto its box. Then the model's prediction over one sample (the
    /// solver's [`Prediction`](crate::Prediction) integrator, holding `u`) is checked against
    /// every bound whose slack is positive at (t, x) and u; where one would not be, `u` moves as
    /// little as it can (Gauss–Newton on the prediction's slacks, at most
    /// [`SafetyInfo::predictions`] = 1 + 3·(NU + 1) predictions) to where each such slack keeps
    /// 0.5 % of its value at (t, x), inside the input's box. Bounds already broken at (t, x)
    /// are left to the solution.
    ///
    /// Why: the solution keeps its prediction inside a bound only as far as it is optimal and
    /// converged. While the solver tracks a sudden change, or while an update runs with its
    /// barriers relaxed ([`UpdateInfo::relaxed`](crate::UpdateInfo::relaxed)), its first input
    /// can drive a state past a bound within one sample. On the flagship after a driver-torque
    /// impulse, the relaxed update's gain rates took the automation's damping and stiffness
    /// negative and the plant diverged; with this filter on the applied input, its barrier- and
    /// relaxed-barrier-bounded gains held their bounds in both solvers (the stress suite,
    /// `examples/stress.rs`). The filter looks one sample ahead only: a bound the
    /// input reaches through an integrator chain (a position bound under a force) it can only
    /// push against, not keep (`inside` is then false), and it does not change the solution U.
    ///
    /// ```
    /// use cgmres::{Ocp, Settings, SingleShooting, Solver};
    ///
    /// #[derive(Ocp)]
    /// #[ocp(states(x), inputs(u), dynamics(x = u), stage_cost = u.powi(2),
    ///       inequality(x, upper = 1.0, barrier = 1e-3))]
    /// struct Capped {}
    ///
    /// let settings = Settings { sampling_time: 0.01, stages: 2, ..Settings::default() };
    /// let mut solver = SingleShooting::new(Capped {}, settings)?;
    /// // At x = 0.99, u = 5 would reach 1.04 within the sample.
    /// let mut u = [5.0];
    /// let safety = solver.safe_input(0.0, &[0.99], &mut u)?;
    /// assert!(safety.moved && safety.inside);
    /// // x + Δt·u keeps 0.5 % of the slack 0.01.
    /// assert!((u[0] - 0.995).abs() < 1e-6);
    /// # Ok::<(), cgmres::Error>(())
    /// ```
    fn safe_input(&mut self, t: f64, x: &[f64], u: &mut [f64]) -> Result<SafetyInfo, Error> {
        self.core_mut().safe_input(t, x, u)
    }

    /// The inputs of stage `i` (`None` past the horizon).
    fn stage_input(&self, i: usize) -> Option<&[f64]> {
        let core = self.core();
        let layout = core.layout();
        (i < layout.stages).then(|| &core.u[layout.u(i)])
    }

    /// The time the solver was initialised at (t0 of a growing horizon).
    fn initial_time(&self) -> f64 {
        self.core().t0
    }

    /// The stage length Δτ = T(t)/N.
    fn stage_length(&self, t: f64) -> f64 {
        self.core().stage_length(t)
    }

    /// Replaces the whole solution U (for example with one computed elsewhere) and resets U̇.
    fn set_solution(&mut self, u: &[f64]) -> Result<(), Error> {
        self.core_mut().set_solution(u)?;
        self.solution_replaced();
        Ok(())
    }

    /// Newton–GMRES on the full horizon at (t0, x0) from a consistent guess with every stage's
    /// inputs `u_guess`: matrix-free, `s.kmax` GMRES iterations per step, damped.
    ///
    /// The solver takes the result (converged or not, see [`InitInfo`]) and t0 as its start.
    fn init_newton_gmres(
        &mut self,
        t0: f64,
        x0: &[f64],
        u_guess: &[f64],
        s: &InitSettings,
    ) -> Result<InitInfo, Error> {
        let info = self.core_mut().init_newton_gmres(t0, x0, u_guess, s)?;
        self.solution_replaced();
        Ok(info)
    }

    /// Dense Newton on the full horizon: the Jacobian of F by forward differences (one residual
    /// per unknown), factorised by faer. The robust reference for problems small enough to form
    /// it. Feature `dense` (on by default).
    #[cfg(feature = "dense")]
    fn init_dense_newton(
        &mut self,
        t0: f64,
        x0: &[f64],
        u_guess: &[f64],
        s: &InitSettings,
    ) -> Result<InitInfo, Error> {
        let info = self.core_mut().init_dense_newton(t0, x0, u_guess, s)?;
        self.solution_replaced();
        Ok(info)
    }

    /// Solves the zero-length-horizon problem at (t0, x0) (one stage, λ = φ_x, exact for a
    /// horizon that grows from zero) by Newton, and copies it to every stage. The Newton
    /// directions are dense LU solves with the `dense` feature and, without it, GMRES with as
    /// many iterations as the stage has unknowns (exact up to rounding).
    ///
    /// Also the one-call reset where an update has lost track beyond what recovery can pull
    /// back (it failed on a finite measurement, or left ‖F‖ orders of magnitude above
    /// [`Recovery::threshold`](crate::Recovery)): re-initialise at the measured state and update
    /// again: it costs less than an update (BENCHMARKS.md, "Initialisation"), and after a
    /// driver-torque impulse with relaxed gain barriers it ends the runs of failed updates that
    /// otherwise diverged the loop (the stress suite resets above ‖F‖ = 1e3).
    fn init_zero_horizon(
        &mut self,
        t0: f64,
        x0: &[f64],
        u_guess: &[f64],
        s: &InitSettings,
    ) -> Result<InitInfo, Error> {
        let info = self.core_mut().init_zero_horizon(t0, x0, u_guess, s)?;
        self.solution_replaced();
        Ok(info)
    }

    /// Dense Newton on the single-shooting residual from the current U (for example after a
    /// parameter change, or to follow a homotopy), at (t, x); the solver takes the result and
    /// U̇ = 0 (multiple shooting simulates its trajectories from it at the next update).
    /// Feature `dense` (on by default).
    #[cfg(feature = "dense")]
    fn refine_dense_newton(
        &mut self,
        t: f64,
        x: &[f64],
        s: &InitSettings,
    ) -> Result<InitInfo, Error> {
        let info = self.core_mut().refine_dense_newton(t, x, s)?;
        self.solution_replaced();
        Ok(info)
    }

    /// Starts from a given solution U at time t0 (for example a stored one), with U̇ = 0.
    fn init_with_solution(&mut self, t0: f64, u: &[f64]) -> Result<(), Error> {
        self.core_mut().init_with_solution(t0, u)?;
        self.solution_replaced();
        Ok(())
    }
}
