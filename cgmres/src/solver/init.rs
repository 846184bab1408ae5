//! Initialisers: a consistent initial guess, Newton–GMRES on the full horizon, dense Newton
//! (forward-difference Jacobian factorised by faer; feature `dense`) and the zero-horizon problem.

use alloc::{vec, vec::Vec};
#[cfg(feature = "dense")]
use faer::{linalg::solvers::Solve, Mat};

use crate::clock::{Clock, Stopwatch};
use crate::continuation::precondition::DummyBlocks;
use crate::continuation::{At, ForwardDifference};
use crate::discretisation::stability;
use crate::error::{check_len, Error};
use crate::linalg::gmres::MatrixFreeGmres;
use crate::linalg::vector::norm;
use crate::model::inequality::Role;
use crate::model::inequality::{consistent_dummy, consistent_multiplier};
use crate::model::ocp::Ocp;
use crate::nlp::{Nlp, Trajectory};
use crate::settings::{InitSettings, Integrator};
use crate::solver::core::Core;
use crate::status::InitInfo;

/// How a Newton step's direction is found.
enum Direction {
    /// Matrix-free GMRES on forward-difference products.
    Gmres(MatrixFreeGmres),
    /// A dense forward-difference Jacobian, LU-factorised with full pivoting.
    #[cfg(feature = "dense")]
    Dense,
}

/// The problem at one fixed point, as Newton sees it.
struct Fixed<'a, O: Ocp> {
    ocp: &'a O,
    nlp: &'a mut Nlp,
    at: At<'a>,
}

impl<O: Ocp> Fixed<'_, O> {
    fn residual(&mut self, u: &[f64], out: &mut [f64]) -> Result<(), Error> {
        self.at.residual(self.ocp, self.nlp, u, out)
    }
}

/// Writes a Newton direction `dir` with `J·dir = −F`.
fn direction<O: Ocp>(
    how: &mut Direction,
    fixed: &mut Fixed<'_, O>,
    u: &[f64],
    f: &[f64],
    dir: &mut [f64],
    s: &InitSettings,
) -> Result<(), Error> {
    let n = u.len();
    let mut trial = vec![0.0; n];
    let neg_f: Vec<f64> = f.iter().map(|v| -v).collect();
    match how {
        Direction::Gmres(gmres) => {
            // The step scales with U, which an initialiser's guess does not bound.
            let h = s.fd_step * u.iter().map(|x| x.abs()).fold(1.0, f64::max);
            let mut jac = ForwardDifference {
                ocp: fixed.ocp,
                nlp: &mut *fixed.nlp,
                at: &mut fixed.at,
                u,
                res_base: f,
                u_trial: &mut trial,
                h,
                blocks: None,
            };
            gmres.solve(&mut jac, &neg_f, dir, 0.0)?;
        }
        #[cfg(feature = "dense")]
        Direction::Dense => {
            let mut jac = Mat::<f64>::zeros(n, n);
            let mut col = vec![0.0; n];
            trial.copy_from_slice(u);
            for j in 0..n {
                let h = s.fd_step * u[j].abs().max(1.0);
                trial[j] = u[j] + h;
                fixed.residual(&trial, &mut col)?;
                trial[j] = u[j];
                for i in 0..n {
                    jac[(i, j)] = (col[i] - f[i]) / h;
                }
            }
            let lu = jac.full_piv_lu();
            let mut rhs = Mat::<f64>::from_fn(n, 1, |i, _| neg_f[i]);
            lu.solve_in_place(&mut rhs);
            for (i, d) in dir.iter_mut().enumerate() {
                *d = rhs[(i, 0)];
            }
            if dir.iter().any(|v| !v.is_finite()) {
                return Err(Error::SingularJacobian);
            }
        }
    }
    Ok(())
}

/// Damped Newton on F(U) = 0 at a fixed point: a full step, halved until ‖F‖ decreases.
fn newton<O: Ocp>(
    fixed: &mut Fixed<'_, O>,
    u: &mut [f64],
    how: &mut Direction,
    s: &InitSettings,
    clock: Clock,
) -> Result<InitInfo, Error> {
    let watch = Stopwatch::start(clock);
    let n = u.len();
    let (mut f, mut dir, mut trial, mut f_trial) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    fixed.residual(u, &mut f)?;
    let mut error = norm(&f);
    let mut iterations = 0;
    while error > s.tolerance && iterations < s.max_iterations {
        iterations += 1;
        direction(how, fixed, u, &f, &mut dir, s)?;
        let mut alpha = 1.0;
        let mut accepted = false;
        for _ in 0..30 {
            for ((t, ui), di) in trial.iter_mut().zip(u.iter()).zip(&dir) {
                *t = ui + alpha * di;
            }
            if fixed.residual(&trial, &mut f_trial).is_ok() {
                let e = norm(&f_trial);
                if e < (1.0 - 1e-4 * alpha) * error {
                    u.copy_from_slice(&trial);
                    f.copy_from_slice(&f_trial);
                    error = e;
                    accepted = true;
                    break;
                }
            }
            alpha *= 0.5;
        }
        if !accepted {
            break;
        }
    }
    Ok(InitInfo {
        converged: error <= s.tolerance,
        iterations,
        error,
        elapsed: watch.elapsed(),
    })
}

/// The Newton direction of the one-stage problem (`n` unknowns with the terminal multipliers):
/// dense LU with the `dense` feature; without it GMRES with as many iterations as unknowns, which
/// solves the small system exactly in exact arithmetic (and to rounding in practice).
fn zero_horizon_direction(n: usize) -> Direction {
    #[cfg(feature = "dense")]
    {
        let _ = n;
        Direction::Dense
    }
    #[cfg(not(feature = "dense"))]
    {
        Direction::Gmres(MatrixFreeGmres::new(n, n))
    }
}

/// Writes a U with every stage's inputs `u_guess`, the equality multipliers zero, and each
/// dummy input and multiplier consistent with the predicted trajectory: s = √(−ψ(z)) (floored)
/// and μ = r/(2s), so that ∂H/∂s = 0 and ψ(z) + s² = 0 hold where the guess is feasible; each
/// semi-smooth multiplier on its complementarity curve, ν = ε/(2g).
fn consistent_guess<O: Ocp>(
    fixed: &mut Fixed<'_, O>,
    u_guess: &[f64],
    u: &mut [f64],
) -> Result<(), Error> {
    let layout = fixed.nlp.layout;
    u.fill(0.0);
    for i in 0..layout.stages {
        u[layout.u(i)].copy_from_slice(u_guess);
    }
    if layout.nd + layout.nf == 0 {
        return Ok(());
    }
    let (t, dtau) = (fixed.at.t, fixed.at.dtau);
    fixed.nlp.forward(
        fixed.ocp,
        t,
        dtau,
        fixed.at.x,
        u,
        &mut Trajectory::Simulated,
    )?;
    let nx = fixed.ocp.dims().nx;
    let mut z = vec![0.0; fixed.ocp.dims().ni];
    let mut w = vec![0.0; fixed.ocp.dims().nw];
    for i in 0..layout.stages {
        let ti = t + i as f64 * dtau;
        fixed.ocp.signals(ti, &mut w);
        let xi = &fixed.nlp.states()[i * nx..(i + 1) * nx];
        fixed.ocp.inequalities(ti, xi, u_guess, &w, &mut z);
        for (j, spec) in fixed.nlp.inequalities().specs().iter().enumerate() {
            match fixed.nlp.inequalities().role(j) {
                Role::Dummy(k) => {
                    let (s, mu) = consistent_dummy(spec, z[j]);
                    u[layout.dummy(i).start + k] = s;
                    u[layout.mu_d(i).start + k] = mu;
                }
                Role::SemiSmooth(k) => {
                    u[layout.semismooth(i).start + k] = consistent_multiplier(spec, z[j]);
                }
                Role::Cost => {}
            }
        }
    }
    Ok(())
}

/// The initialisers, documented where [`Solver`](crate::Solver) offers them.
impl<O: Ocp> Core<O> {
    fn start(
        &mut self,
        t0: f64,
        x0: &[f64],
        u_guess: &[f64],
        s: &InitSettings,
    ) -> Result<(), Error> {
        s.validate()?;
        self.t0 = t0;
        self.check_point(t0, x0)?;
        let length = self.stage_length(t0);
        if self.ocp.dims().ntc > 0 && (length.is_nan() || length <= 0.0) {
            return Err(Error::TerminalEqualityWithoutHorizon(
                "a growing horizon at the initial time",
            ));
        }
        check_len("u_guess", u_guess.len(), self.ocp.dims().nu)?;
        if let Some(index) = u_guess.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteInput {
                index,
                value: u_guess[index],
            });
        }
        self.check_discretisation(t0, x0, u_guess)
    }

    /// Refuses a stage discretisation that is unstable for the model at (t0, x0, u) over the
    /// final horizon (see `discretisation`); for [`Integrator::Auto`], chooses Euler where it is
    /// stable and otherwise the fewest RK4 sub-steps that are, and rebuilds the NLP for it.
    /// A prediction left to [`Integrator::Auto`] gets its RK4 sub-steps here too (see
    /// `stability::prediction_substeps`).
    fn check_discretisation(&mut self, t0: f64, x0: &[f64], u: &[f64]) -> Result<(), Error> {
        let s = self.settings;
        let tau = s.horizon.final_length / s.stages as f64;
        let n = self.ocp.dims().nx;
        // (Not finite: no check can be made, and the prediction keeps one sub-step.)
        let Some(a) = stability::jacobian(&self.ocp, (t0, x0, u)) else {
            self.predictor.choose(1);
            return self.use_integrator(s.integrator.resolved());
        };
        self.predictor
            .choose(stability::prediction_substeps(&a, n, s.sampling_time));
        let tried = s.integrator.resolved();
        let g = stability::growth(&a, n, (tried, tau, s.stages));
        if !g.unstable() {
            return self.use_integrator(tried);
        }
        let rk4_substeps = stability::stable_rk4(&a, n, (tau, s.stages));
        if let (Integrator::Auto, Some(substeps)) = (s.integrator, rk4_substeps) {
            return self.use_integrator(Integrator::Rk4 { substeps });
        }
        Err(Error::UnstableDiscretisation {
            integrator: match tried {
                Integrator::Rk4 { .. } => "Rk4",
                Integrator::Euler | Integrator::Auto => "Euler",
            },
            substeps: tried.substeps(),
            stage_length: tau,
            growth: g.discretised,
            model: g.model,
            rk4_substeps,
        })
    }

    /// Evaluates the NLP by `integrator` from now on (rebuilt where it is another).
    fn use_integrator(&mut self, integrator: Integrator) -> Result<(), Error> {
        if self.nlp.integrator() != integrator {
            self.nlp = Nlp::new(&self.ocp, self.settings.stages, integrator)?;
            let on = crate::solver::core::preconditions(&self.settings, integrator);
            self.blocks = DummyBlocks::new(self.nlp.layout, on);
        }
        Ok(())
    }

    fn finish(&mut self, x: &[f64], u: &[f64], info: InitInfo) -> InitInfo {
        self.u.copy_from_slice(u);
        self.path.restart(x);
        self.made_for_parameters();
        self.udot.fill(0.0);
        self.keep_current();
        self.initialized = true;
        info
    }

    fn init_full(
        &mut self,
        t0: f64,
        x0: &[f64],
        u_guess: &[f64],
        s: &InitSettings,
        mut how: Direction,
    ) -> Result<InitInfo, Error> {
        self.start(t0, x0, u_guess, s)?;
        let dtau = self.stage_length(t0);
        let mut u = vec![0.0; self.u.len()];
        let mut fixed = Fixed {
            ocp: &self.ocp,
            nlp: &mut self.nlp,
            at: At::fixed(t0, dtau, x0),
        };
        consistent_guess(&mut fixed, u_guess, &mut u)?;
        let info = newton(&mut fixed, &mut u, &mut how, s, self.clock)?;
        Ok(self.finish(x0, &u, info))
    }

    pub(crate) fn init_newton_gmres(
        &mut self,
        t0: f64,
        x0: &[f64],
        u_guess: &[f64],
        s: &InitSettings,
    ) -> Result<InitInfo, Error> {
        let how = Direction::Gmres(MatrixFreeGmres::new(self.u.len(), s.kmax));
        self.init_full(t0, x0, u_guess, s, how)
    }

    #[cfg(feature = "dense")]
    pub(crate) fn init_dense_newton(
        &mut self,
        t0: f64,
        x0: &[f64],
        u_guess: &[f64],
        s: &InitSettings,
    ) -> Result<InitInfo, Error> {
        self.init_full(t0, x0, u_guess, s, Direction::Dense)
    }

    pub(crate) fn init_zero_horizon(
        &mut self,
        t0: f64,
        x0: &[f64],
        u_guess: &[f64],
        s: &InitSettings,
    ) -> Result<InitInfo, Error> {
        self.start(t0, x0, u_guess, s)?;
        if self.ocp.dims().ntc > 0 {
            return Err(Error::TerminalEqualityWithoutHorizon(
                "the zero-horizon initialiser",
            ));
        }
        let mut one = Nlp::new(&self.ocp, 1, self.nlp.integrator())?;
        let d = one.layout.stage_dim();
        let mut u = vec![0.0; one.layout.dim()];
        let mut fixed = Fixed {
            ocp: &self.ocp,
            nlp: &mut one,
            at: At::fixed(t0, 0.0, x0),
        };
        consistent_guess(&mut fixed, u_guess, &mut u)?;
        let mut how = zero_horizon_direction(u.len());
        let info = newton(&mut fixed, &mut u, &mut how, s, self.clock)?;
        // Every stage takes the one stage's unknowns, the terminal multipliers its own.
        let (stage, terminal) = u.split_at(d);
        let stages = self.nlp.layout.stages;
        let full: Vec<f64> = (0..stages)
            .flat_map(|_| stage.iter().copied())
            .chain(terminal.iter().copied())
            .collect();
        Ok(self.finish(x0, &full, info))
    }

    #[cfg(feature = "dense")]
    pub(crate) fn refine_dense_newton(
        &mut self,
        t: f64,
        x: &[f64],
        s: &InitSettings,
    ) -> Result<InitInfo, Error> {
        s.validate()?;
        self.check_point(t, x)?;
        let dtau = self.stage_length(t);
        let mut u = self.u.clone();
        let mut fixed = Fixed {
            ocp: &self.ocp,
            nlp: &mut self.nlp,
            at: At::fixed(t, dtau, x),
        };
        let info = newton(&mut fixed, &mut u, &mut Direction::Dense, s, self.clock)?;
        Ok(self.finish(x, &u, info))
    }

    pub(crate) fn init_with_solution(&mut self, t0: f64, u: &[f64]) -> Result<(), Error> {
        if !t0.is_finite() {
            return Err(Error::NonFiniteTime(t0));
        }
        self.set_solution(u)?;
        self.t0 = t0;
        self.initialized = true;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::testing::Unstable;
    use crate::{Horizon, InitSettings, Settings, SingleShooting, Solver};

    /// At a zero-length horizon the one stage's conditions are u + λ = 0 with λ = φ_x(x₀) = x₀:
    /// every stage starts at u = −x₀ (to Newton's tolerance, 1e-8: its Jacobian is a forward
    /// difference).
    #[test]
    fn the_zero_horizon_initialiser_solves_the_one_stage_problem() {
        let s = Settings {
            stages: 10,
            horizon: Horizon::growing(1.0, 1.0),
            ..Settings::plain()
        };
        let mut solver = SingleShooting::new(Unstable, s).unwrap();
        let info = solver
            .init_zero_horizon(0.0, &[0.7], &[0.0], &InitSettings::default())
            .unwrap();
        assert!(info.converged, "{info:?}");
        for v in solver.solution() {
            assert!((v + 0.7).abs() < 1e-8, "{v}");
        }
    }

    /// Newton–GMRES and dense Newton from the same guess reach the same solution of the
    /// discretised problem, where ‖F‖ is below the tolerance.
    #[test]
    fn newton_by_gmres_and_by_dense_lu_agree() {
        let s = Settings {
            stages: 20,
            horizon: Horizon::fixed(1.0),
            ..Settings::plain()
        };
        let init = InitSettings {
            kmax: 20,
            ..InitSettings::default()
        };
        let mut by_gmres = SingleShooting::new(Unstable, s).unwrap();
        let mut by_lu = SingleShooting::new(Unstable, s).unwrap();
        let a = by_gmres
            .init_newton_gmres(0.0, &[1.0], &[0.0], &init)
            .unwrap();
        let b = by_lu.init_dense_newton(0.0, &[1.0], &[0.0], &init).unwrap();
        assert!(a.converged && b.converged, "{a:?} {b:?}");
        assert!(by_gmres.optimality_error(0.0, &[1.0]).unwrap() <= init.tolerance);
        for (x, y) in by_gmres.solution().iter().zip(by_lu.solution()) {
            assert!((x - y).abs() < 1e-8, "{x} {y}");
        }
    }
}
