//! Closed-loop simulation: the plant integrated on its own (RK4 with fine sub-steps, the input
//! held over each sample), the controller updated at its sampling time, every step logged.

use std::io::Write;
use std::path::Path;

use crate::error::Error;
use crate::model::ocp::Ocp;
use crate::settings::{HeldInput, InitSettings};
use crate::solver::Solver;
use crate::status::UpdateInfo;

/// What [`simulate`] does when an update fails.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OnFailure {
    /// Stop the run: the log ends with the sample before, [`Log::failure`] says where and why.
    #[default]
    Stop,
    /// Hold the input applied last over the sample and go on, as a control loop must: the row's
    /// error is NaN, [`Log::failure`] keeps the first failure and [`Log::failed_updates`] counts
    /// them (the solver keeps its last good solution, see [`Error`]).
    Hold,
}

/// Where an update has lost track beyond what recovery can pull back, the application
/// re-initialises the solver at the measured state by the zero-horizon solution
/// ([`Solver::init_zero_horizon`]) and updates again, the one-call reset of the settings guide.
#[derive(Debug, Clone, PartialEq)]
pub struct Reset {
    /// An update has lost track where it failed on a finite measurement, or where ‖F‖ after its
    /// recovery ([`UpdateInfo::error_recovered`], else its error before) is above this.
    pub above: f64,
    /// One stage's inputs, the zero-horizon initialiser's first guess.
    pub guess: Vec<f64>,
    /// The initialiser's settings.
    pub init: InitSettings,
}

impl Reset {
    /// Whether `outcome`, an update's at the measurement `y`, has lost track.
    fn lost(&self, outcome: &Result<UpdateInfo, Error>, y: &[f64]) -> bool {
        match outcome {
            Ok(info) => info.error_recovered.unwrap_or(info.error_before) > self.above,
            Err(_) => y.iter().all(|v| v.is_finite()),
        }
    }
}

/// How long to simulate and how finely to integrate the plant.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoop {
    /// Simulated time after t0, in seconds.
    pub duration: f64,
    /// RK4 steps of the plant per controller sample (≥ 1).
    pub plant_substeps: usize,
    /// What a failed update does to the run. Default [`OnFailure::Stop`].
    pub on_failure: OnFailure,
    /// Whether the applied input ([`Solver::applied_input`], or the one held after a failed
    /// update) goes through the safety filter ([`Solver::safe_input`]) at the measured state:
    /// projected onto its box, and moved where the one-sample prediction would take a hard
    /// bound past its bound ([`Log::moved`] marks those samples). Default false.
    pub safety_filter: bool,
    /// Whether, and when, the application re-initialises the solver and updates again
    /// ([`Log::reset`] marks those samples). Default `None`: never.
    pub reset: Option<Reset>,
}

impl Default for ClosedLoop {
    fn default() -> Self {
        ClosedLoop {
            duration: 10.0,
            plant_substeps: 10,
            on_failure: OnFailure::Stop,
            safety_filter: false,
            reset: None,
        }
    }
}

/// One classical RK4 step of `dx = f(t, x, u)` over `dt`, in place. `work` holds 5·nx values.
pub fn rk4_step<F>(f: &mut F, t: f64, dt: f64, x: &mut [f64], u: &[f64], work: &mut [f64])
where
    F: FnMut(f64, &[f64], &[f64], &mut [f64]),
{
    let n = x.len();
    let (k1, rest) = work.split_at_mut(n);
    let (k2, rest) = rest.split_at_mut(n);
    let (k3, rest) = rest.split_at_mut(n);
    let (k4, xt) = rest.split_at_mut(n);
    let xt = &mut xt[..n];
    f(t, x, u, k1);
    for i in 0..n {
        xt[i] = x[i] + 0.5 * dt * k1[i];
    }
    f(t + 0.5 * dt, xt, u, k2);
    for i in 0..n {
        xt[i] = x[i] + 0.5 * dt * k2[i];
    }
    f(t + 0.5 * dt, xt, u, k3);
    for i in 0..n {
        xt[i] = x[i] + dt * k3[i];
    }
    f(t + dt, xt, u, k4);
    for i in 0..n {
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

/// The record of a closed-loop run: one row per controller sample.
#[derive(Debug, Clone, Default)]
pub struct Log {
    /// States per row.
    pub nx: usize,
    /// Inputs per row.
    pub nu: usize,
    /// Sample times.
    pub t: Vec<f64>,
    /// States at the sample times, row-major.
    pub x: Vec<f64>,
    /// Inputs applied from each sample time on, row-major.
    pub u: Vec<f64>,
    /// The updated solution's own first inputs ([`Solver::input`], unprojected; NaN where the
    /// update failed), row-major: beside [`u`](Self::u), how far the solution left its box.
    pub solution_u: Vec<f64>,
    /// ‖F‖ before each update (NaN where it failed).
    pub error: Vec<f64>,
    /// ‖F‖ after each update at its predicted next state
    /// ([`UpdateInfo::error_after`](crate::UpdateInfo::error_after); NaN where not measured or
    /// failed).
    pub error_after: Vec<f64>,
    /// The continuation's estimate of it
    /// ([`UpdateInfo::error_estimate`](crate::UpdateInfo::error_estimate); NaN where none).
    pub error_estimate: Vec<f64>,
    /// ‖F‖ after each update's recovery at the measured state
    /// ([`UpdateInfo::error_recovered`]; NaN where it did not recover or failed).
    pub error_recovered: Vec<f64>,
    /// Residual evaluations each update spent on recovery
    /// ([`UpdateInfo::recovery_evaluations`]; 0 where it failed).
    pub recovery_evaluations: Vec<usize>,
    /// Whether each update ran with its barriers relaxed ([`UpdateInfo::relaxed`]; false where
    /// it failed).
    pub relaxed: Vec<bool>,
    /// The fraction of the way to the measured state each update worked at
    /// ([`UpdateInfo::state_fraction`]; NaN where it did not follow the state path or failed).
    pub state_fraction: Vec<f64>,
    /// Whether the safety filter moved each sample's applied input ([`ClosedLoop::safety_filter`]).
    pub moved: Vec<bool>,
    /// Whether the application re-initialised the solver and updated again at each sample
    /// ([`ClosedLoop::reset`]); the row's other columns are the second update's.
    pub reset: Vec<bool>,
    /// The input the plant receives ([`Prediction::input`](crate::Prediction::input)): it says
    /// which error is the [`delivered`](Self::delivered) one.
    pub held: HeldInput,
    /// Wall-clock time of each update, in seconds.
    pub update_time: Vec<f64>,
    /// GMRES iterations of each update.
    pub gmres_iterations: Vec<usize>,
    /// The fraction of each update's step taken (see [`UpdateInfo::step`](crate::UpdateInfo)).
    pub step: Vec<f64>,
    /// The first failure, if any: the first failed update (where the run stopped, with
    /// [`OnFailure::Stop`]), or where the plant's state stopped being finite (where it stopped
    /// either way), whichever came first.
    pub failure: Option<(f64, Error)>,
    /// When the plant's state stopped being finite (the run ended there), if it did.
    pub diverged: Option<f64>,
    /// How many updates failed (at most 1 with [`OnFailure::Stop`]).
    pub failed_updates: usize,
}

impl Log {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the log has no rows.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The state of row `k`.
    pub fn state(&self, k: usize) -> &[f64] {
        &self.x[k * self.nx..(k + 1) * self.nx]
    }

    /// The input of row `k`.
    pub fn input(&self, k: usize) -> &[f64] {
        &self.u[k * self.nu..(k + 1) * self.nu]
    }

    /// The updated solution's own first input at row `k` (see [`solution_u`](Self::solution_u)).
    pub fn solution_input(&self, k: usize) -> &[f64] {
        &self.solution_u[k * self.nu..(k + 1) * self.nu]
    }

    /// ‖F‖ of the solution the plant's input at row `k` came from, at the time and state that
    /// solution was computed for: the updated one's at the predicted next state
    /// ([`error_after`](Self::error_after)) where the plant receives the updated input, the one
    /// after recovery at the measured state ([`error_recovered`](Self::error_recovered), else
    /// the [`error`](Self::error) before) where it receives the current one. NaN where the
    /// update failed (or the error after was not measured).
    pub fn delivered(&self, k: usize) -> f64 {
        match self.held {
            HeldInput::Updated => self.error_after[k],
            HeldInput::Current if self.error_recovered[k].is_nan() => self.error[k],
            HeldInput::Current => self.error_recovered[k],
        }
    }

    /// How many samples the safety filter moved the applied input.
    pub fn moved_inputs(&self) -> usize {
        self.moved.iter().filter(|m| **m).count()
    }

    /// Appends what an update reported (`None` where it failed) to the per-update columns.
    fn record(&mut self, info: Option<&UpdateInfo>) {
        let nan = f64::NAN;
        self.error.push(info.map_or(nan, |i| i.error_before));
        self.error_after
            .push(info.and_then(|i| i.error_after).unwrap_or(nan));
        self.error_estimate
            .push(info.and_then(|i| i.error_estimate).unwrap_or(nan));
        self.error_recovered
            .push(info.and_then(|i| i.error_recovered).unwrap_or(nan));
        self.recovery_evaluations
            .push(info.map_or(0, |i| i.recovery_evaluations));
        self.relaxed.push(info.is_some_and(|i| i.relaxed));
        self.state_fraction
            .push(info.and_then(|i| i.state_fraction).unwrap_or(nan));
        self.update_time
            .push(info.map_or(0.0, |i| i.elapsed.as_secs_f64()));
        self.gmres_iterations
            .push(info.map_or(0, |i| i.gmres.iterations));
        self.step.push(info.map_or(0.0, |i| i.step));
    }

    /// Writes the log as CSV: `t, x0.., u0.., error, update_us, gmres_iterations,
    /// solution_u0.., error_after, error_estimate, error_recovered, delivered,
    /// recovery_evaluations, relaxed, state_fraction, moved, reset` (the flags as 0 or 1).
    pub fn write_csv<W: Write>(&self, out: W) -> Result<(), csv::Error> {
        let mut w = csv::Writer::from_writer(out);
        let mut header = vec!["t".to_string()];
        header.extend((0..self.nx).map(|i| format!("x{i}")));
        header.extend((0..self.nu).map(|i| format!("u{i}")));
        header.extend(["error", "update_us", "gmres_iterations"].map(String::from));
        header.extend((0..self.nu).map(|i| format!("solution_u{i}")));
        header.extend(
            [
                "error_after",
                "error_estimate",
                "error_recovered",
                "delivered",
                "recovery_evaluations",
                "relaxed",
                "state_fraction",
                "moved",
                "reset",
            ]
            .map(String::from),
        );
        w.write_record(&header)?;
        for k in 0..self.len() {
            let mut row = vec![self.t[k].to_string()];
            row.extend(self.state(k).iter().map(f64::to_string));
            row.extend(self.input(k).iter().map(f64::to_string));
            row.push(self.error[k].to_string());
            row.push((self.update_time[k] * 1e6).to_string());
            row.push(self.gmres_iterations[k].to_string());
            row.extend(self.solution_input(k).iter().map(f64::to_string));
            row.push(self.error_after[k].to_string());
            row.push(self.error_estimate[k].to_string());
            row.push(self.error_recovered[k].to_string());
            row.push(self.delivered(k).to_string());
            row.push(self.recovery_evaluations[k].to_string());
            row.push(u8::from(self.relaxed[k]).to_string());
            row.push(self.state_fraction[k].to_string());
            row.push(u8::from(self.moved[k]).to_string());
            row.push(u8::from(self.reset[k]).to_string());
            w.write_record(&row)?;
        }
        Ok(w.flush()?)
    }

    /// Writes the log as CSV to a file.
    pub fn save_csv(&self, path: impl AsRef<Path>) -> Result<(), csv::Error> {
        let file = std::fs::File::create(path.as_ref())?;
        self.write_csv(std::io::BufWriter::new(file))
    }
}

/// Runs `solver` in closed loop with `plant` (`dx = plant(t, x, u)`) from (t0, x0), the
/// solver measuring the plant's state exactly; see [`simulate_measured`].
pub fn simulate<S, P, H>(
    solver: &mut S,
    plant: P,
    t0: f64,
    x0: &[f64],
    config: &ClosedLoop,
    hook: H,
) -> Log
where
    S: Solver,
    P: FnMut(f64, &[f64], &[f64], &mut [f64]),
    H: FnMut(f64, &mut [f64], &mut S),
{
    simulate_measured(solver, plant, t0, x0, config, hook, |_, x, y| {
        y.copy_from_slice(x)
    })
}

/// Runs `solver` in closed loop with `plant` (`dx = plant(t, x, u)`) from (t0, x0).
///
/// Before each update `hook(t, x, solver)` may change the plant state (a disturbance), the
/// problem's parameters through [`Solver::ocp_mut`] (a mode switch, a new setpoint), or the
/// solver itself (refine or re-initialise it). Then `measure(t, x, y)` writes the measurement
/// `y` the solver is updated with from the plant's state `x` (noise, a delay, a NaN sample):
/// the plant's own state is not changed by it. Where [`ClosedLoop::reset`] says the update has
/// lost track, the solver is re-initialised at the measurement and updated again. The plant
/// receives [`Solver::applied_input`], the input the solver's prediction assumes (the last one
/// applied where the update failed), through the safety filter if
/// [`ClosedLoop::safety_filter`]. The run stops early, with the reason in [`Log::failure`], when
/// the plant state stops being finite ([`Log::diverged`]), and when an update fails unless
/// [`ClosedLoop::on_failure`] holds the last input instead. The solver must be initialised.
pub fn simulate_measured<S, P, H, M>(
    solver: &mut S,
    mut plant: P,
    t0: f64,
    x0: &[f64],
    config: &ClosedLoop,
    mut hook: H,
    mut measure: M,
) -> Log
where
    S: Solver,
    P: FnMut(f64, &[f64], &[f64], &mut [f64]),
    H: FnMut(f64, &mut [f64], &mut S),
    M: FnMut(f64, &[f64], &mut [f64]),
{
    let dims = solver.ocp().dims();
    let (nx, nu) = (dims.nx, dims.nu);
    let dt = solver.settings().sampling_time;
    let steps = (config.duration / dt).round().max(0.0) as usize;
    let m = config.plant_substeps.max(1);
    let mut log = Log {
        nx,
        nu,
        held: solver.settings().prediction.input,
        ..Log::default()
    };
    let mut x = x0.to_vec();
    let mut y = x0.to_vec();
    let mut work = vec![0.0; 5 * nx];
    // Held should the first update fail: the initialised solution's first input, projected.
    let mut u = solver.current_input().to_vec();
    for k in 0..steps {
        let t = t0 + k as f64 * dt;
        hook(t, &mut x, solver);
        measure(t, &x, &mut y);
        let mut outcome = solver.update(t, &y);
        let reset = config.reset.as_ref().is_some_and(|r| {
            r.lost(&outcome, &y) && solver.init_zero_horizon(t, &y, &r.guess, &r.init).is_ok()
        });
        if reset {
            outcome = solver.update(t, &y);
        }
        let info = match outcome {
            Ok(info) => Some(info),
            Err(e) => {
                log.failed_updates += 1;
                if log.failure.is_none() {
                    log.failure = Some((t, e));
                }
                if config.on_failure == OnFailure::Stop {
                    break;
                }
                None
            }
        };
        if info.is_some() {
            u.copy_from_slice(solver.applied_input());
            log.solution_u.extend_from_slice(solver.input());
        } else {
            log.solution_u.extend(core::iter::repeat_n(f64::NAN, nu));
        }
        // The input updated, or the one held after a failed update (a state the filter cannot
        // read, or a parameter that is not finite, leaves it as it is).
        log.moved
            .push(config.safety_filter && solver.safe_input(t, &y, &mut u).is_ok_and(|s| s.moved));
        log.reset.push(reset);
        log.t.push(t);
        log.x.extend_from_slice(&x);
        log.u.extend_from_slice(&u);
        log.record(info.as_ref());
        let h = dt / m as f64;
        for j in 0..m {
            rk4_step(&mut plant, t + j as f64 * h, h, &mut x, &u, &mut work);
        }
        if let Some(index) = x.iter().position(|v| !v.is_finite()) {
            log.diverged = Some(t + dt);
            if log.failure.is_none() {
                log.failure = Some((
                    t + dt,
                    Error::NonFiniteState {
                        index,
                        value: x[index],
                    },
                ));
            }
            break;
        }
    }
    log
}
