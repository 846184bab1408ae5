//! The linearised-quadratic problem around a nominal trajectory, solved as a sparse QP by
//! Clarabel: an independent check of C/GMRES (feature `qp`).
//!
//! Around the nominal inputs ū (and the states x̄ they give from x0 through the solver's own
//! integrator), with variables x₀..x_N and u₀..u_{N−1}:
//!
//! ```text
//! minimise   Σᵢ Δτ·[ ½δxᵢᵀL_xx δxᵢ + δxᵢᵀL_xu δuᵢ + ½δuᵢᵀL_uu δuᵢ + L_xᵀδxᵢ + L_uᵀδuᵢ ]
//!            + ½δx_Nᵀφ_xx δx_N + φ_xᵀδx_N                      (δx = x − x̄, δu = u − ū)
//! subject to x₀ = x0,  x_{i+1} = Φᵢ(x̄ᵢ, ūᵢ) + Aᵢδxᵢ + Bᵢδuᵢ,
//!            C̄ᵢ + C_x δxᵢ + C_u δuᵢ = 0,   lower ≤ z̄ᵢ + z_x δxᵢ + z_u δuᵢ ≤ upper
//! ```
//!
//! where Aᵢ, Bᵢ are the exact Jacobians of the stage map Φᵢ (Euler, or RK4 with its sub-steps)
//! and every inequality is kept as a hard one, whatever its method in the NMPC problem.

// Index loops read like the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

use std::time::Duration;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use faer::Mat;

use crate::error::Error;
use crate::horizon::Horizon;
use crate::ocp::Ocp;
use crate::settings::Integrator;

/// The QP's solution.
#[derive(Debug, Clone, PartialEq)]
pub struct QpSolution {
    /// States x₀..x_N, (N + 1)·NX values, stage-major.
    pub x: Vec<f64>,
    /// Inputs u₀..u_{N−1}, N·NU values.
    pub u: Vec<f64>,
    /// Clarabel's status (`Solved` or `AlmostSolved`; anything else is an error).
    pub status: String,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Clarabel's solve time.
    pub solve_time: Duration,
    /// The QP's objective (without its constant term).
    pub objective: f64,
}

/// One stage's linearisation.
struct StageModel {
    a: Mat<f64>,
    b: Mat<f64>,
}

/// Dense f_x, f_u at a point, as faer matrices.
fn jacobians<O: Ocp>(ocp: &O, t: f64, x: &[f64], u: &[f64], w: &[f64]) -> (Mat<f64>, Mat<f64>) {
    let (nx, nu) = (O::NX, O::NU);
    let mut fx = vec![0.0; nx * nx];
    let mut fu = vec![0.0; nx * nu];
    ocp.f_x(t, x, u, w, &mut fx);
    ocp.f_u(t, x, u, w, &mut fu);
    (
        Mat::from_fn(nx, nx, |i, j| fx[i * nx + j]),
        Mat::from_fn(nx, nu, |i, j| fu[i * nu + j]),
    )
}

/// The stage map Φ and its exact Jacobians, by tangent propagation through the integrator.
#[allow(clippy::too_many_arguments)]
fn stage<O: Ocp>(
    ocp: &O,
    integrator: Integrator,
    t: f64,
    dtau: f64,
    x: &[f64],
    u: &[f64],
    x_next: &mut [f64],
) -> StageModel {
    let (nx, nu) = (O::NX, O::NU);
    let mut w = vec![0.0; O::NW];
    let mut k = vec![0.0; nx];
    // M = [S | T]: the sensitivity of the current state to (x, u).
    let mut s = Mat::<f64>::identity(nx, nx);
    let mut tm = Mat::<f64>::zeros(nx, nu);
    x_next.copy_from_slice(x);
    let m = integrator.substeps();
    let h = dtau / m as f64;
    for j in 0..m {
        let tj = t + j as f64 * h;
        match integrator {
            Integrator::Euler => {
                ocp.signals(tj, &mut w);
                let (fx, fu) = jacobians(ocp, tj, x_next, u, &w);
                ocp.f(tj, x_next, u, &w, &mut k);
                let ds = &fx * &s;
                let dt = &fx * &tm + &fu;
                s += h * ds;
                tm += h * dt;
                for (xi, ki) in x_next.iter_mut().zip(&k) {
                    *xi += h * ki;
                }
            }
            Integrator::Rk4 { .. } => {
                let x0 = x_next.to_vec();
                let (mut ps, mut pt) = (s.clone(), tm.clone());
                let mut acc = vec![0.0; nx];
                let (mut acc_s, mut acc_t) = (Mat::<f64>::zeros(nx, nx), Mat::<f64>::zeros(nx, nu));
                let mut point = x0.clone();
                for (stage, (dt_off, weight, next)) in [
                    (0.0, 1.0, 0.5),
                    (0.5, 2.0, 0.5),
                    (0.5, 2.0, 1.0),
                    (1.0, 1.0, 0.0),
                ]
                .into_iter()
                .enumerate()
                {
                    let ts = tj + dt_off * h;
                    ocp.signals(ts, &mut w);
                    let (fx, fu) = jacobians(ocp, ts, &point, u, &w);
                    ocp.f(ts, &point, u, &w, &mut k);
                    let dks = &fx * &ps;
                    let dkt = &fx * &pt + &fu;
                    for i in 0..nx {
                        acc[i] += weight * k[i];
                    }
                    acc_s += weight * &dks;
                    acc_t += weight * &dkt;
                    if stage < 3 {
                        for i in 0..nx {
                            point[i] = x0[i] + next * h * k[i];
                        }
                        ps = &s + (next * h) * &dks;
                        pt = &tm + (next * h) * &dkt;
                    }
                }
                for i in 0..nx {
                    x_next[i] = x0[i] + h / 6.0 * acc[i];
                }
                s += (h / 6.0) * &acc_s;
                tm += (h / 6.0) * &acc_t;
            }
        }
    }
    StageModel { a: s, b: tm }
}

/// The discretisation the QP shares with the solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Discretisation {
    /// The horizon.
    pub horizon: Horizon,
    /// N.
    pub stages: usize,
    /// The stage integrator.
    pub integrator: Integrator,
    /// The time a growing horizon started from.
    pub t0: f64,
}

impl Discretisation {
    /// The discretisation of a solver with these settings, initialised at `t0`.
    pub fn of(settings: &crate::Settings, t0: f64) -> Self {
        Discretisation {
            horizon: settings.horizon,
            stages: settings.stages,
            integrator: settings.integrator,
            t0,
        }
    }
}

type Vjp<'a> = &'a dyn Fn(&[f64], &mut [f64], &mut [f64]);

/// Builds and solves the linearised-quadratic problem of `ocp` at time `t` from `x0` around
/// the nominal inputs `u_nominal` (N·NU values), on the discretisation `d`.
///
/// Returns an error value if an input is malformed, a linearisation is not finite, or Clarabel
/// does not report the QP solved (infeasible, non-convex, iteration limit, ...).
pub fn solve_linearised<O: Ocp>(
    ocp: &O,
    d: &Discretisation,
    t: f64,
    x0: &[f64],
    u_nominal: &[f64],
) -> Result<QpSolution, Error> {
    let (horizon, stages, integrator, t0) = (&d.horizon, d.stages, d.integrator, d.t0);
    let (nx, nu, nc, ni) = (O::NX, O::NU, O::NC, O::NI);
    crate::single_shooting::check_len("x0", x0.len(), nx)?;
    crate::single_shooting::check_len("u_nominal", u_nominal.len(), stages * nu)?;
    if stages == 0 {
        return Err(Error::Settings(crate::error::SettingsError::Stages(0)));
    }
    let dtau = horizon.length(t, t0) / stages as f64;
    let n = stages;
    let nvar = (n + 1) * nx + n * nu;
    let xi = |i: usize, k: usize| i * nx + k;
    let ui = |i: usize, k: usize| (n + 1) * nx + i * nu + k;
    // Nominal trajectory and stage models.
    let mut xbar = vec![0.0; (n + 1) * nx];
    xbar[..nx].copy_from_slice(x0);
    let mut models = Vec::with_capacity(n);
    for i in 0..n {
        let (done, rest) = xbar.split_at_mut((i + 1) * nx);
        let model = stage(
            ocp,
            integrator,
            t + i as f64 * dtau,
            dtau,
            &done[i * nx..],
            &u_nominal[i * nu..(i + 1) * nu],
            &mut rest[..nx],
        );
        models.push(model);
    }
    if xbar.iter().any(|v| !v.is_finite()) {
        return Err(Error::NonFiniteResidual { stage: 0 });
    }
    // Cost: P (upper triangle, as triplets) and q.
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    let mut q = vec![0.0; nvar];
    let upper = |r: usize,
                 c: usize,
                 v: f64,
                 pi: &mut Vec<usize>,
                 pj: &mut Vec<usize>,
                 pv: &mut Vec<f64>| {
        if v != 0.0 && r <= c {
            pi.push(r);
            pj.push(c);
            pv.push(v);
        }
    };
    let mut w = vec![0.0; O::NW];
    let (mut lxx, mut lxu, mut luu) = (vec![0.0; nx * nx], vec![0.0; nx * nu], vec![0.0; nu * nu]);
    let (mut lx, mut lu) = (vec![0.0; nx], vec![0.0; nu]);
    for i in 0..n {
        let ti = t + i as f64 * dtau;
        ocp.signals(ti, &mut w);
        let (x, u) = (
            &xbar[i * nx..(i + 1) * nx],
            &u_nominal[i * nu..(i + 1) * nu],
        );
        ocp.l_hessians(ti, x, u, &w, &mut lxx, &mut lxu, &mut luu);
        lx.fill(0.0);
        lu.fill(0.0);
        ocp.l_x(ti, x, u, &w, &mut lx);
        ocp.l_u(ti, x, u, &w, &mut lu);
        for r in 0..nx {
            let mut g = lx[r];
            for c in 0..nx {
                upper(
                    xi(i, r),
                    xi(i, c),
                    dtau * lxx[r * nx + c],
                    &mut pi,
                    &mut pj,
                    &mut pv,
                );
                g -= lxx[r * nx + c] * x[c];
            }
            for c in 0..nu {
                upper(
                    xi(i, r),
                    ui(i, c),
                    dtau * lxu[r * nu + c],
                    &mut pi,
                    &mut pj,
                    &mut pv,
                );
                g -= lxu[r * nu + c] * u[c];
            }
            q[xi(i, r)] += dtau * g;
        }
        for r in 0..nu {
            let mut g = lu[r];
            for c in 0..nu {
                upper(
                    ui(i, r),
                    ui(i, c),
                    dtau * luu[r * nu + c],
                    &mut pi,
                    &mut pj,
                    &mut pv,
                );
                g -= luu[r * nu + c] * u[c];
            }
            for c in 0..nx {
                g -= lxu[c * nu + r] * x[c];
            }
            q[ui(i, r)] += dtau * g;
        }
    }
    let tn = t + n as f64 * dtau;
    ocp.signals(tn, &mut w);
    let xn = &xbar[n * nx..];
    let mut pxx = vec![0.0; nx * nx];
    let mut px = vec![0.0; nx];
    ocp.phi_xx(tn, xn, &w, &mut pxx);
    ocp.phi_x(tn, xn, &w, &mut px);
    for r in 0..nx {
        let mut g = px[r];
        for c in 0..nx {
            upper(
                xi(n, r),
                xi(n, c),
                pxx[r * nx + c],
                &mut pi,
                &mut pj,
                &mut pv,
            );
            g -= pxx[r * nx + c] * xn[c];
        }
        q[xi(n, r)] += g;
    }
    // Constraints A·v + s = b: equalities first (zero cone), then inequalities (s ≥ 0).
    let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::new();
    let mut row = 0;
    for k in 0..nx {
        ai.push(row);
        aj.push(xi(0, k));
        av.push(1.0);
        b.push(x0[k]);
        row += 1;
    }
    for (i, m) in models.iter().enumerate() {
        // x_{i+1} − A δx_i − B δu_i = Φ(x̄, ū)  ⇔  x_{i+1} − A x_i − B u_i = x̄_{i+1} − A x̄_i − B ū_i
        for r in 0..nx {
            let mut rhs = xbar[xi(i + 1, r)];
            ai.push(row);
            aj.push(xi(i + 1, r));
            av.push(1.0);
            for c in 0..nx {
                let a = m.a[(r, c)];
                if a != 0.0 {
                    ai.push(row);
                    aj.push(xi(i, c));
                    av.push(-a);
                }
                rhs -= a * xbar[xi(i, c)];
            }
            for c in 0..nu {
                let bb = m.b[(r, c)];
                if bb != 0.0 {
                    ai.push(row);
                    aj.push(ui(i, c));
                    av.push(-bb);
                }
                rhs -= bb * u_nominal[i * nu + c];
            }
            b.push(rhs);
            row += 1;
        }
    }
    // Linearised equality constraints and inequalities, with dense Jacobians from the
    // vector–Jacobian products (one unit vector per row).
    let jac_rows = |count: usize, vjp: Vjp| -> Vec<(Vec<f64>, Vec<f64>)> {
        (0..count)
            .map(|r| {
                let mut e = vec![0.0; count];
                e[r] = 1.0;
                let (mut gx, mut gu) = (vec![0.0; nx], vec![0.0; nu]);
                vjp(&e, &mut gx, &mut gu);
                (gx, gu)
            })
            .collect()
    };
    let mut n_eq_c = 0;
    let mut ineq_rows: Vec<(usize, Vec<f64>, Vec<f64>, f64)> = Vec::new(); // (stage, gx, gu, rhs)
    for i in 0..n {
        let ti = t + i as f64 * dtau;
        ocp.signals(ti, &mut w);
        let (x, u) = (
            &xbar[i * nx..(i + 1) * nx],
            &u_nominal[i * nu..(i + 1) * nu],
        );
        if nc > 0 {
            let mut c = vec![0.0; nc];
            ocp.constraints(ti, x, u, &w, &mut c);
            let rows = jac_rows(nc, &|mu, gx, gu| {
                ocp.c_x_t(ti, x, u, &w, mu, gx);
                ocp.c_u_t(ti, x, u, &w, mu, gu);
            });
            for (r, (gx, gu)) in rows.iter().enumerate() {
                // C̄ + C_x(x − x̄) + C_u(u − ū) = 0  ⇔  C_x x + C_u u = C_x x̄ + C_u ū − C̄
                let mut rhs = -c[r];
                for k in 0..nx {
                    ai.push(row);
                    aj.push(xi(i, k));
                    av.push(gx[k]);
                    rhs += gx[k] * x[k];
                }
                for k in 0..nu {
                    ai.push(row);
                    aj.push(ui(i, k));
                    av.push(gu[k]);
                    rhs += gu[k] * u[k];
                }
                b.push(rhs);
                row += 1;
                n_eq_c += 1;
            }
        }
        if ni > 0 {
            let mut z = vec![0.0; ni];
            ocp.inequalities(ti, x, u, &w, &mut z);
            let rows = jac_rows(ni, &|nu_, gx, gu| {
                ocp.inequalities_vjp(ti, x, u, &w, nu_, gx, gu)
            });
            for (j, (gx, gu)) in rows.into_iter().enumerate() {
                let spec = ocp.inequality(j).ok_or(Error::InvalidInequality {
                    index: j,
                    reason: "not declared (`Ocp::inequality` returned None)",
                })?;
                let lin = gx.iter().zip(x).map(|(a, b)| a * b).sum::<f64>()
                    + gu.iter().zip(u).map(|(a, b)| a * b).sum::<f64>();
                // z̄ + g·(v − v̄) ≤ upper  ⇔  g·v ≤ upper − z̄ + g·v̄
                if spec.upper.is_finite() {
                    ineq_rows.push((i, gx.clone(), gu.clone(), spec.upper - z[j] + lin));
                }
                // z̄ + g·(v − v̄) ≥ lower  ⇔  −g·v ≤ −lower + z̄ − g·v̄
                if spec.lower.is_finite() {
                    let (nx_, nu_): (Vec<f64>, Vec<f64>) = (
                        gx.iter().map(|v| -v).collect(),
                        gu.iter().map(|v| -v).collect(),
                    );
                    ineq_rows.push((i, nx_, nu_, -spec.lower + z[j] - lin));
                }
            }
        }
    }
    let n_eq = (n + 1) * nx + n_eq_c;
    for (i, gx, gu, rhs) in &ineq_rows {
        for k in 0..nx {
            if gx[k] != 0.0 {
                ai.push(row);
                aj.push(xi(*i, k));
                av.push(gx[k]);
            }
        }
        for k in 0..nu {
            if gu[k] != 0.0 {
                ai.push(row);
                aj.push(ui(*i, k));
                av.push(gu[k]);
            }
        }
        b.push(*rhs);
        row += 1;
    }
    if pv
        .iter()
        .chain(&av)
        .chain(&q)
        .chain(&b)
        .any(|v| !v.is_finite())
    {
        return Err(Error::NonFiniteResidual { stage: 0 });
    }
    let p = CscMatrix::new_from_triplets(nvar, nvar, pi, pj, pv);
    let a = CscMatrix::new_from_triplets(row, nvar, ai, aj, av);
    let mut cones = vec![SupportedConeT::ZeroConeT(n_eq)];
    if !ineq_rows.is_empty() {
        cones.push(SupportedConeT::NonnegativeConeT(ineq_rows.len()));
    }
    // A cross-check: tighter than Clarabel's default 1e-8 gaps, so that the QP's own error
    // stays below the differences it is meant to find.
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
        .map_err(|e| Error::Qp(e.to_string()))?;
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        other => return Err(Error::Qp(format!("{other:?}"))),
    }
    Ok(QpSolution {
        x: sol.x[..(n + 1) * nx].to_vec(),
        u: sol.x[(n + 1) * nx..].to_vec(),
        status: format!("{:?}", sol.status),
        iterations: sol.iterations,
        solve_time: Duration::from_secs_f64(sol.solve_time),
        objective: sol.obj_val,
    })
}

impl<O: Ocp> crate::SingleShooting<O> {
    /// The QP of the linearisation around the solver's current inputs and the trajectory they
    /// predict from (t, x), on the solver's own discretisation (a diagnostic; allocates).
    pub fn cross_check(&self, t: f64, x: &[f64]) -> Result<QpSolution, Error> {
        let layout = self.layout();
        let nominal: Vec<f64> = (0..layout.stages)
            .flat_map(|i| self.solution()[layout.u(i)].to_vec())
            .collect();
        let d = Discretisation::of(self.settings(), self.initial_time());
        solve_linearised(self.ocp(), &d, t, x, &nominal)
    }
}
