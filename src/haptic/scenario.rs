//! The scenarios of the paper, the controller's settings and the runs' records: driver alone,
//! the four interaction modes, and the four modes in sequence. The adaptive closed loop itself
//! is the example's (`examples/haptic_steering/closed_loop.rs`); the non-adaptive baseline and
//! the driver alone, which optimise nothing, are here.

use cgmres::sim::{rk4_step, Log};
use cgmres::{Error, Horizon, InitSettings, Integrator, Ocp, Settings, SingleShooting, Solver};

use super::model::{Cooperation, HapticModel, Mode};

/// One interaction mode from a start time on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    /// When it starts (s).
    pub start: f64,
    /// Who should hold authority.
    pub mode: Mode,
    /// Whether the intents agree.
    pub cooperation: Cooperation,
}

/// A scenario: phases in time order, the first starting at 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// A file-friendly name.
    pub name: String,
    /// The phases.
    pub phases: Vec<Phase>,
    /// Simulated time (s).
    pub duration: f64,
    /// The intent's repetition period (s); 0 for one manoeuvre.
    pub period: f64,
}

impl Scenario {
    /// One mode over one manoeuvre (15 s).
    pub fn single(mode: Mode, cooperation: Cooperation) -> Self {
        Scenario {
            name: format!("{}-{}", mode.name(), cooperation.name()),
            phases: vec![Phase {
                start: 0.0,
                mode,
                cooperation,
            }],
            duration: 15.0,
            period: 0.0,
        }
    }

    /// The four single-mode scenarios.
    pub fn four_modes() -> Vec<Scenario> {
        let mut v = Vec::new();
        for mode in [Mode::Autopilot, Mode::ActiveSafety] {
            for c in [Cooperation::Cooperative, Cooperation::Uncooperative] {
                v.push(Scenario::single(mode, c));
            }
        }
        v
    }

    /// Cooperative-active safety, uncooperative-autopilot, uncooperative-active safety,
    /// cooperative-autopilot, one 15 s manoeuvre each.
    pub fn combined() -> Self {
        let seq = [
            (Mode::ActiveSafety, Cooperation::Cooperative),
            (Mode::Autopilot, Cooperation::Uncooperative),
            (Mode::ActiveSafety, Cooperation::Uncooperative),
            (Mode::Autopilot, Cooperation::Cooperative),
        ];
        Scenario {
            name: "combined".into(),
            phases: seq
                .iter()
                .enumerate()
                .map(|(k, &(mode, cooperation))| Phase {
                    start: 15.0 * k as f64,
                    mode,
                    cooperation,
                })
                .collect(),
            duration: 60.0,
            period: 15.0,
        }
    }

    /// `model` as the adaptive controller starts it: in the first phase's mode, Z_A adaptive,
    /// with the scenario's period and the stage length of `ctl` as the terminal weight.
    pub fn adaptive_model<M: HapticModel>(&self, model: M, ctl: &Controller) -> M {
        let first = self.phases[0];
        let mut ocp = model;
        ocp.set_mode(first.mode, first.cooperation);
        ocp.set_adaptive(true);
        ocp.set_period(self.period);
        ocp.set_stage_length(ctl.horizon / ctl.stages as f64);
        ocp
    }

    /// The phase in force at time t.
    pub fn phase_at(&self, t: f64) -> Phase {
        *self
            .phases
            .iter()
            .rev()
            .find(|p| p.start <= t + 1e-9)
            .unwrap_or(&self.phases[0])
    }
}

/// The controller's settings. Every value is a choice the paper leaves open or fixes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller {
    /// The prediction horizon (s): the paper's N_p = 10 stages of T_s = 0.01 s.
    pub horizon: f64,
    /// N.
    pub stages: usize,
    /// GMRES iterations per update (the paper's I_max = 12).
    pub kmax: usize,
    /// The prediction integrator: RK4 with 2 sub-steps per 10 ms stage. Euler at 10 ms amplifies
    /// the 426 rad/s torque-sensor mode 4.4× per step, and RK4 needs steps below 6.6 ms.
    pub integrator: Integrator,
    /// The sampling time T_s (s).
    pub sampling_time: f64,
    /// RK4 steps of the plant per sample (1 ms steps). The plant receives the input the
    /// default prediction assumes, the current one (`Solver::applied_input`).
    pub plant_substeps: usize,
}

impl Default for Controller {
    fn default() -> Self {
        Controller {
            horizon: 0.1,
            stages: 10,
            kmax: 12,
            integrator: Integrator::Rk4 { substeps: 2 },
            sampling_time: 0.01,
            plant_substeps: 10,
        }
    }
}

impl Controller {
    /// The solver settings: ζ = 1/Δt, h = 1e-8.
    pub fn settings(&self) -> Settings {
        Settings {
            sampling_time: self.sampling_time,
            zeta: None,
            fd_step: 1e-8,
            kmax: self.kmax,
            stages: self.stages,
            horizon: Horizon::fixed(self.horizon),
            integrator: self.integrator,
            gmres_tolerance: 0.0,
            measure_error_after: false,
            ..Settings::default()
        }
    }
}

/// A run's trajectory, one row per sample.
#[derive(Debug, Clone, Default)]
pub struct Run {
    /// Whether Z_A was modulated.
    pub adaptive: bool,
    /// Times (s).
    pub t: Vec<f64>,
    /// States x per row.
    pub x: Vec<[f64; 8]>,
    /// Signals w per row.
    pub w: Vec<[f64; 7]>,
    /// Inputs Γ_A per row.
    pub u: Vec<[f64; 2]>,
    /// ‖F‖ before each update (0 for non-adaptive).
    pub error: Vec<f64>,
    /// Update times (s).
    pub update_time: Vec<f64>,
    /// The fraction of each update's step taken (1 unless a barrier cut it).
    pub step: Vec<f64>,
    /// Why it stopped early, if it did.
    pub failure: Option<(f64, Error)>,
}

impl Run {
    /// The torques (τ_H, τ_A, τ_T) of row k.
    pub fn torques(&self, k: usize, k_t: f64, rho: f64) -> [f64; 3] {
        let (x, w) = (&self.x[k], &self.w[k]);
        let tau_h = x[4] * (w[1] - x[1]) + x[5] * (w[0] - x[0]);
        let tau_a = x[6] * (w[3] - rho * x[3]) + x[7] * (w[2] - rho * x[2]);
        [tau_h, tau_a, k_t * (x[0] - x[2])]
    }
}

/// Sets the driver's gains Z_H (and, `reset_automation`, Z_A) in a state.
pub fn set_gains(x: &mut [f64], mode: Mode, reset_automation: bool) {
    let z = mode.driver_gains();
    x[4] = z[0];
    x[5] = z[1];
    if reset_automation {
        x[6] = z[0];
        x[7] = z[1];
    }
}

/// The signals w of `m` at t.
pub fn signals<M: Ocp>(m: &M, t: f64) -> [f64; 7] {
    let mut w = [0.0; 7];
    m.signals(t, &mut w);
    w
}

impl Run {
    /// The adaptive run of `scenario` from its closed loop's log, with the signals each row
    /// saw (`model`'s, under that row's phase).
    pub fn from_log<M: HapticModel>(log: &Log, mut model: M, scenario: &Scenario) -> Run {
        let mut run = Run {
            adaptive: true,
            failure: log.failure.clone(),
            ..Run::default()
        };
        for k in 0..log.len() {
            let p = scenario.phase_at(log.t[k]);
            model.set_mode(p.mode, p.cooperation);
            let mut x = [0.0; 8];
            x.copy_from_slice(log.state(k));
            run.t.push(log.t[k]);
            run.x.push(x);
            run.w.push(signals(&model, log.t[k]));
            run.u.push([log.input(k)[0], log.input(k)[1]]);
            run.error.push(log.error[k]);
            run.update_time.push(log.update_time[k]);
            run.step.push(log.step[k]);
        }
        run
    }
}

/// The non-adaptive baseline: Z_A held at Z_H (α_A = 0, Γ_A = 0), no optimisation.
pub fn run_fixed<M: HapticModel>(model: M, scenario: &Scenario, ctl: &Controller) -> Run {
    let mut plant = model;
    plant.set_adaptive(false);
    plant.set_period(scenario.period);
    let mut x = [0.0; 8];
    let mut run = Run::default();
    let mut work = [0.0; 40];
    let steps = (scenario.duration / ctl.sampling_time).round() as usize;
    let h = ctl.sampling_time / ctl.plant_substeps as f64;
    for k in 0..steps {
        let t = k as f64 * ctl.sampling_time;
        let p = scenario.phase_at(t);
        plant.set_mode(p.mode, p.cooperation);
        if k == 0 || scenario.phase_at(t - ctl.sampling_time) != p {
            set_gains(&mut x, p.mode, true);
        }
        run.t.push(t);
        run.x.push(x);
        run.w.push(signals(&plant, t));
        run.u.push([0.0, 0.0]);
        run.error.push(0.0);
        run.update_time.push(0.0);
        run.step.push(1.0);
        let mut f = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| {
            let w = signals(&plant, t);
            plant.f(t, x, u, &w, dx);
        };
        for j in 0..ctl.plant_substeps {
            rk4_step(&mut f, t + j as f64 * h, h, &mut x, &[0.0, 0.0], &mut work);
        }
    }
    run
}

/// The driver alone (no automation: Z_A = 0) with gains Z_H over one manoeuvre: the error
/// e = |θ_H − θ_S| sampled every 10 ms from 0 to 15 s, as (mean, standard deviation).
pub fn driver_alone<M: HapticModel>(model: M, z_h: [f64; 2], ctl: &Controller) -> (f64, f64) {
    let mut plant = model;
    plant.set_adaptive(false);
    plant.set_period(0.0);
    let mut x = [0.0, 0.0, 0.0, 0.0, z_h[0], z_h[1], 0.0, 0.0];
    let mut work = [0.0; 40];
    let h = ctl.sampling_time / ctl.plant_substeps as f64;
    let mut errors = Vec::new();
    for k in 0..=1500 {
        let t = k as f64 * 0.01;
        errors.push((signals(&plant, t)[0] - x[2]).abs());
        let mut f = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| {
            let w = signals(&plant, t);
            plant.f(t, x, u, &w, dx);
        };
        for j in 0..ctl.plant_substeps {
            rk4_step(&mut f, t + j as f64 * h, h, &mut x, &[0.0, 0.0], &mut work);
        }
    }
    let n = errors.len() as f64;
    let mean = errors.iter().sum::<f64>() / n;
    let var = errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// How the gain bounds 0 ≤ B_A ≤ b_max, 0 ≤ K_A ≤ k_max are posed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bounds {
    /// Log barriers (ε = 1e-6), no extra unknowns: the formulation that holds every claim.
    Barrier,
    /// The paper's slack form with dummy inputs (penalty 1e-3).
    Slack,
}

impl Run {
    /// Writes the trajectory as CSV: t, θ_H, θ_A, θ_S, τ_H, τ_A, τ_T, B_H, K_H, B_A, K_A,
    /// Γ_bA, Γ_kA, ‖F‖, update time (µs).
    pub fn write_csv<W: std::io::Write>(
        &self,
        out: W,
        k_t: f64,
        rho: f64,
    ) -> Result<(), csv::Error> {
        let mut w = csv::Writer::from_writer(out);
        w.write_record([
            "t",
            "theta_h",
            "theta_a",
            "theta_s",
            "tau_h",
            "tau_a",
            "tau_t",
            "b_h",
            "k_h",
            "b_a",
            "k_a",
            "gamma_ba",
            "gamma_ka",
            "optimality_error",
            "update_us",
        ])?;
        for k in 0..self.t.len() {
            let (x, s, u) = (&self.x[k], &self.w[k], &self.u[k]);
            let tq = self.torques(k, k_t, rho);
            let row = [
                self.t[k],
                s[0],
                s[2],
                x[2],
                tq[0],
                tq[1],
                tq[2],
                x[4],
                x[5],
                x[6],
                x[7],
                u[0],
                u[1],
                self.error[k],
                self.update_time[k] * 1e6,
            ];
            w.write_record(row.iter().map(|v| v.to_string()))?;
        }
        w.flush()?;
        Ok(())
    }
}

/// At one check time: the controller's first input, that solution refined to F = 0 by Newton
/// steps, and the Clarabel QP of the same problem around it (the problem linearised along the
/// refined trajectory, the gain barriers' quadratic model in the cost:
/// [`cgmres::qp::CostInequalities::Modelled`]), whose solution is then the refined one.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossCheck {
    /// The time (s).
    pub t: f64,
    /// The controller's first input Γ_A, as the update left it.
    pub controller: [f64; 2],
    /// ‖F‖ of the controller's solution there.
    pub controller_error: f64,
    /// The first input of that solution refined by dense Newton on the nonlinear problem.
    pub cgmres: [f64; 2],
    /// ‖F‖ of the refined solution.
    pub error: f64,
    /// The QP's first input, or why it has none.
    pub qp: Result<[f64; 2], String>,
    /// The QP of the same linearisation with the gain bounds hard (no barrier): a different
    /// problem, shown for reference.
    pub hard_qp: Result<[f64; 2], String>,
}

/// Replays an adaptive run (the same solver from the same start sees the same states, so it
/// reproduces the run exactly) and cross-checks it every `every` seconds.
pub fn cross_check<M: HapticModel>(
    model: M,
    scenario: &Scenario,
    ctl: &Controller,
    run: &Run,
    every: f64,
) -> Result<Vec<CrossCheck>, Error> {
    let first = scenario.phases[0];
    let ocp = scenario.adaptive_model(model, ctl);
    let settings = ctl.settings();
    let mut solver = SingleShooting::new(ocp, settings)?;
    let init = InitSettings {
        tolerance: 1e-12,
        ..InitSettings::default()
    };
    solver.init_dense_newton(0.0, &run.x[0], &[0.0, 0.0], &init)?;
    let stride = ((every / ctl.sampling_time).round() as usize).max(1);
    let mut current = first;
    let mut out = Vec::new();
    let first_input = |u: &[f64]| [u[0], u[1]];
    for k in 0..run.t.len() {
        let p = scenario.phase_at(run.t[k]);
        if p != current {
            current = p;
            solver.ocp_mut().set_mode(p.mode, p.cooperation);
        }
        if k % stride == 0 && k > 0 {
            use cgmres::qp::{cross_check_with, CostInequalities};
            let (t, x) = (run.t[k], &run.x[k]);
            let controller_error = solver.optimality_error(t, x)?;
            let mut refined = solver.clone();
            let polish = InitSettings {
                tolerance: 1e-13,
                max_iterations: 10,
                ..init
            };
            refined.refine_dense_newton(t, x, &polish)?;
            let error = refined.optimality_error(t, x)?;
            let qp = |cost| {
                cross_check_with(&refined, t, x, cost)
                    .map(|s| first_input(&s.u))
                    .map_err(|e| e.to_string())
            };
            out.push(CrossCheck {
                t,
                controller: first_input(solver.input()),
                controller_error,
                cgmres: first_input(refined.input()),
                error,
                qp: qp(CostInequalities::Modelled),
                hard_qp: qp(CostInequalities::Hard),
            });
        }
        solver.update(run.t[k], &run.x[k])?;
    }
    Ok(out)
}
