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
//!            C̄ᵢ + C_x δxᵢ + C_u δuᵢ = 0,   lower ≤ z̄ᵢ + z_x δxᵢ + z_u δuᵢ ≤ upper,
//!            Ψ̄ + Ψ_x δx_N = 0,   lower ≤ z̄_T + z_T,x δx_N ≤ upper
//! ```
//!
//! where Aᵢ, Bᵢ are the exact Jacobians of the stage map Φᵢ, taken row by row from the
//! solver's own stage step and its adjoint (Euler, or RK4 with its sub-steps, with the same
//! signal samples), and every inequality is kept as a hard one, whatever its method in the NMPC
//! problem.

use std::time::Duration;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};

use crate::discretisation::integrator::Stepper;
use crate::error::{check_len, Error, SettingsError};
use crate::horizon::Horizon;
use crate::model::inequality::{cost_curvature, cost_slope, Method};
use crate::model::ocp::QuadraticModel;
use crate::settings::{Integrator, Settings};
use crate::solver::Solver;

/// Why the QP cross-check gave no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    /// A malformed argument or problem (a length, the number of stages, an undeclared
    /// inequality).
    #[error(transparent)]
    Problem(#[from] Error),
    /// The nominal trajectory or its linearisation is not finite from this stage on.
    #[error("the linearisation is not finite at stage {stage}")]
    NonFinite {
        /// The first stage with a non-finite value.
        stage: usize,
    },
    /// Clarabel rejected the QP's data.
    #[error("Clarabel could not set up the QP: {0}")]
    Setup(String),
    /// Clarabel finished with a status other than solved (infeasible, iteration limit, ...).
    #[error("Clarabel did not solve the QP: {0}")]
    NotSolved(String),
}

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
    /// The discretisation of a solver with these settings, initialised at `t0` (an
    /// [`Integrator::Auto`] taken as Euler: for a solver that chose RK4, set
    /// [`integrator`](Self::integrator) to [`crate::Solver::integrator`]).
    pub fn of(settings: &Settings, t0: f64) -> Self {
        Discretisation {
            horizon: settings.horizon,
            stages: settings.stages,
            integrator: settings.integrator.resolved(),
            t0,
        }
    }
}

/// How the QP poses the inequalities C/GMRES imposes by cost terms (log barrier, relaxed
/// barrier, penalty). Dummy-input and semi-smooth inequalities are hard rows either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CostInequalities {
    /// As hard linearised bounds, rows of the QP: the problem the barriers approximate.
    Hard,
    /// By their quadratic model at the nominal point in the QP's cost, `b + b'·g·δv +
    /// ½b''·(g·δv)²` with g the row's gradient in v = (x, u) (exact for a z affine in (x, u)):
    /// the problem C/GMRES solves, so that around a C/GMRES solution with F = 0 the QP's
    /// solution is that solution.
    Modelled,
}

/// One stage of the nominal trajectory: its point, the stage map's Jacobians, and the stage
/// cost's gradient and Hessian in (x, u).
struct StageModel {
    t: f64,
    x: DVector<f64>,
    u: DVector<f64>,
    /// Signals at tᵢ.
    w: Vec<f64>,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    /// Δτ·∇L and Δτ·∇²L over (x, u).
    grad: DVector<f64>,
    hess: DMatrix<f64>,
}

/// The sparse QP's data, as triplets.
#[derive(Default)]
struct Triplets {
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
}

impl Triplets {
    /// Adds the nonzero entries of `m` at (r0, c0); with `upper`, only those on or above the
    /// diagonal of the whole matrix (the cost's P, as Clarabel reads it).
    fn block(&mut self, r0: usize, c0: usize, m: &DMatrix<f64>, upper: bool) {
        for c in 0..m.ncols() {
            for r in 0..m.nrows() {
                let v = m[(r, c)];
                if v != 0.0 && (!upper || r0 + r <= c0 + c) {
                    self.rows.push(r0 + r);
                    self.cols.push(c0 + c);
                    self.vals.push(v);
                }
            }
        }
    }

    /// Adds the nonzero entries of the row vector `g` in row r at columns c0...
    fn row(&mut self, r: usize, c0: usize, g: &[f64]) {
        for (k, &v) in g.iter().enumerate().filter(|(_, v)| **v != 0.0) {
            self.rows.push(r);
            self.cols.push(c0 + k);
            self.vals.push(v);
        }
    }

    fn matrix(self, m: usize, n: usize) -> CscMatrix<f64> {
        CscMatrix::new_from_triplets(m, n, self.rows, self.cols, self.vals)
    }
}

/// An inequality's declaration, or the error for a missing one.
fn declared(
    spec: Option<crate::model::inequality::Inequality>,
    index: usize,
) -> Result<crate::model::inequality::Inequality, Error> {
    spec.ok_or(Error::InvalidInequality {
        index,
        reason: "not declared (`Ocp::inequality` returned None)",
    })
}

/// Whether C/GMRES imposes the inequality by a term in the cost.
fn is_cost_term(spec: &crate::model::inequality::Inequality) -> bool {
    matches!(
        spec.method,
        Method::Barrier { .. } | Method::RelaxedBarrier { .. } | Method::Penalty { .. }
    )
}

/// The rows of a vector–Jacobian product's Jacobian, one unit seed each: (∂/∂x, ∂/∂u) of each
/// of `count` outputs.
fn jacobian_rows(
    count: usize,
    nx: usize,
    nu: usize,
    vjp: impl Fn(&[f64], &mut [f64], &mut [f64]),
) -> (DMatrix<f64>, DMatrix<f64>) {
    let (mut jx, mut ju) = (DMatrix::zeros(count, nx), DMatrix::zeros(count, nu));
    let mut seed = vec![0.0; count];
    let (mut gx, mut gu) = (vec![0.0; nx], vec![0.0; nu]);
    for r in 0..count {
        seed.fill(0.0);
        seed[r] = 1.0;
        gx.fill(0.0);
        gu.fill(0.0);
        vjp(&seed, &mut gx, &mut gu);
        for (k, g) in gx.iter().enumerate() {
            jx[(r, k)] = *g;
        }
        for (k, g) in gu.iter().enumerate() {
            ju[(r, k)] = *g;
        }
    }
    (jx, ju)
}

/// The nominal trajectory from x0 under `u_nominal` and each stage's model, through the
/// solver's own stage step.
fn stage_models<O: QuadraticModel>(
    ocp: &O,
    integrator: Integrator,
    t: f64,
    dtau: f64,
    x0: &[f64],
    u_nominal: &[f64],
) -> Result<(Vec<StageModel>, DVector<f64>), QpError> {
    let (nx, nu, nw) = (ocp.dims().nx, ocp.dims().nu, ocp.dims().nw);
    let n = u_nominal.len() / nu.max(1);
    let mut stepper = Stepper::new(ocp.dims(), integrator, 1);
    let m = integrator.substeps();
    let samples = stepper.samples();
    let mut w = vec![0.0; samples * nw];
    let mut time = vec![0.0; ocp.dims().ntime];
    let mut cache = vec![0.0; ocp.dims().ncache];
    let mut x = x0.to_vec();
    let mut x_next = vec![0.0; nx];
    let (mut lxx, mut lxu, mut luu) = (vec![0.0; nx * nx], vec![0.0; nx * nu], vec![0.0; nu * nu]);
    let mut models = Vec::with_capacity(n);
    for i in 0..n {
        let ti = t + i as f64 * dtau;
        for (k, wk) in w.chunks_exact_mut(nw.max(1)).enumerate().take(samples) {
            ocp.signals(ti + k as f64 * 0.5 * dtau / m as f64, &mut wk[..nw]);
        }
        ocp.time_values(ti, &w[..nw], &mut time);
        let u = &u_nominal[i * nu..(i + 1) * nu];
        stepper.forward::<O, false>(
            ocp,
            0,
            ti,
            dtau,
            &x,
            u,
            &w,
            &time,
            None,
            &mut cache,
            &mut x_next,
        );
        let (mut a, mut b) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
        let (mut lam, mut gu) = (vec![0.0; nx], vec![0.0; nu]);
        for r in 0..nx {
            lam.fill(0.0);
            lam[r] = 1.0;
            gu.fill(0.0);
            stepper.vjp(ocp, 0, ti, dtau, &x, u, &w, &mut lam, &mut gu);
            for (k, l) in lam.iter().enumerate() {
                a[(r, k)] = *l;
            }
            for (k, g) in gu.iter().enumerate() {
                b[(r, k)] = dtau * g;
            }
        }
        let w0 = w[..nw].to_vec();
        let (mut lx, mut lu) = (vec![0.0; nx], vec![0.0; nu]);
        ocp.l_grad(ti, &x, u, &w0, &mut lx, &mut lu);
        ocp.l_hessians(ti, &x, u, &w0, &mut lxx, &mut lxu, &mut luu);
        let lxu_m = DMatrix::from_row_slice(nx, nu, &lxu);
        let mut hess = DMatrix::zeros(nx + nu, nx + nu);
        hess.view_mut((0, 0), (nx, nx))
            .copy_from(&DMatrix::from_row_slice(nx, nx, &lxx));
        hess.view_mut((0, nx), (nx, nu)).copy_from(&lxu_m);
        hess.view_mut((nx, 0), (nu, nx))
            .copy_from(&lxu_m.transpose());
        hess.view_mut((nx, nx), (nu, nu))
            .copy_from(&DMatrix::from_row_slice(nu, nu, &luu));
        let grad = DVector::from_iterator(nx + nu, lx.into_iter().chain(lu));
        let model = StageModel {
            t: ti,
            x: DVector::from_column_slice(&x),
            u: DVector::from_column_slice(u),
            w: w0,
            a,
            b,
            grad: dtau * grad,
            hess: dtau * hess,
        };
        let finite = |v: &[f64]| v.iter().all(|v| v.is_finite());
        if !(finite(&x_next)
            && finite(model.a.as_slice())
            && finite(model.b.as_slice())
            && finite(model.grad.as_slice())
            && finite(model.hess.as_slice()))
        {
            return Err(QpError::NonFinite { stage: i });
        }
        models.push(model);
        x.copy_from_slice(&x_next);
    }
    Ok((models, DVector::from_column_slice(&x)))
}

/// Builds and solves the linearised-quadratic problem of `ocp` at time `t` from `x0` around
/// the nominal inputs `u_nominal` (N·NU values), on the discretisation `d`.
///
/// Returns an error value if an input is malformed, a linearisation is not finite, or Clarabel
/// does not report the QP solved (infeasible, non-convex, iteration limit, ...).
pub fn solve_linearised<O: QuadraticModel>(
    ocp: &O,
    d: &Discretisation,
    t: f64,
    x0: &[f64],
    u_nominal: &[f64],
) -> Result<QpSolution, QpError> {
    solve_linearised_with(ocp, d, t, x0, u_nominal, CostInequalities::Hard)
}

/// [`solve_linearised`] with the cost-term inequalities posed as `cost` says.
pub fn solve_linearised_with<O: QuadraticModel>(
    ocp: &O,
    d: &Discretisation,
    t: f64,
    x0: &[f64],
    u_nominal: &[f64],
    cost: CostInequalities,
) -> Result<QpSolution, QpError> {
    let (nx, nu, nc, ni, nw) = (
        ocp.dims().nx,
        ocp.dims().nu,
        ocp.dims().nc,
        ocp.dims().ni,
        ocp.dims().nw,
    );
    let modelled = |spec: &crate::model::inequality::Inequality| {
        cost == CostInequalities::Modelled && is_cost_term(spec)
    };
    let n = d.stages;
    check_len("x0", x0.len(), nx)?;
    check_len("u_nominal", u_nominal.len(), n * nu)?;
    if n == 0 {
        return Err(Error::Settings(SettingsError::Stages(0)).into());
    }
    let dtau = d.horizon.length(t, d.t0) / n as f64;
    let nvar = (n + 1) * nx + n * nu;
    let xi = |i: usize| i * nx;
    let ui = |i: usize| (n + 1) * nx + i * nu;
    let (mut models, xn) = stage_models(ocp, d.integrator, t, dtau, x0, u_nominal)?;
    if cost == CostInequalities::Modelled && ni > 0 {
        for m in models.iter_mut() {
            let (x, u) = (m.x.as_slice(), m.u.as_slice());
            let mut z = vec![0.0; ni];
            ocp.inequalities(m.t, x, u, &m.w, &mut z);
            let (zx, zu) = jacobian_rows(ni, nx, nu, |v, gx, gu| {
                ocp.inequalities_vjp(m.t, x, u, &m.w, v, gx, gu)
            });
            for (j, &zj) in z.iter().enumerate() {
                let spec = declared(ocp.inequality(j), j)?;
                if !modelled(&spec) {
                    continue;
                }
                let g = DVector::from_iterator(
                    nx + nu,
                    zx.row(j).iter().chain(zu.row(j).iter()).copied(),
                );
                m.grad += dtau * cost_slope(&spec, zj) * &g;
                m.hess += dtau * cost_curvature(&spec, zj) * &g * g.transpose();
            }
        }
    }
    // Cost ½vᵀPv + qᵀv: per stage Δτ·(½δᵀ∇²L δ + ∇Lᵀδ) with δ = (x − x̄, u − ū), so
    // q = Δτ·(∇L − ∇²L·(x̄, ū)); the terminal φ likewise.
    let mut p = Triplets::default();
    let mut q = vec![0.0; nvar];
    for (i, m) in models.iter().enumerate() {
        let (hxx, hxu, huu) = (
            m.hess.view((0, 0), (nx, nx)).clone_owned(),
            m.hess.view((0, nx), (nx, nu)).clone_owned(),
            m.hess.view((nx, nx), (nu, nu)).clone_owned(),
        );
        p.block(xi(i), xi(i), &hxx, true);
        p.block(xi(i), ui(i), &hxu, true);
        p.block(ui(i), ui(i), &huu, true);
        let point = DVector::from_iterator(nx + nu, m.x.iter().chain(m.u.iter()).copied());
        let g = &m.grad - &m.hess * point;
        q[xi(i)..xi(i) + nx].copy_from_slice(&g.as_slice()[..nx]);
        q[ui(i)..ui(i) + nu].copy_from_slice(&g.as_slice()[nx..]);
    }
    let tn = t + n as f64 * dtau;
    let mut w = vec![0.0; nw];
    ocp.signals(tn, &mut w);
    let (mut pxx, mut px) = (vec![0.0; nx * nx], vec![0.0; nx]);
    ocp.phi_xx(tn, xn.as_slice(), &w, &mut pxx);
    ocp.phi_x(tn, xn.as_slice(), &w, &mut px);
    let mut pxx = DMatrix::from_row_slice(nx, nx, &pxx);
    if cost == CostInequalities::Modelled && ocp.dims().nti > 0 {
        let mut z = vec![0.0; ocp.dims().nti];
        ocp.terminal_inequalities(tn, xn.as_slice(), &w, &mut z);
        let (zx, _) = jacobian_rows(ocp.dims().nti, nx, 0, |v, gx, _| {
            ocp.terminal_inequalities_vjp(tn, xn.as_slice(), &w, v, gx)
        });
        for (j, &zj) in z.iter().enumerate() {
            let spec = declared(ocp.terminal_inequality(j), ocp.dims().ni + j)?;
            if !modelled(&spec) {
                continue;
            }
            let g = zx.row(j).transpose();
            for (k, pk) in px.iter_mut().enumerate() {
                *pk += cost_slope(&spec, zj) * g[k];
            }
            pxx += cost_curvature(&spec, zj) * &g * g.transpose();
        }
    }
    p.block(xi(n), xi(n), &pxx, true);
    let g = DVector::from_column_slice(&px) - &pxx * &xn;
    q[xi(n)..xi(n) + nx].copy_from_slice(g.as_slice());
    // Constraints A·v + s = b: equalities first (zero cone), then inequalities (s ≥ 0).
    let mut a = Triplets::default();
    let mut b = Vec::new();
    // x₀ = x0.
    a.block(0, xi(0), &DMatrix::identity(nx, nx), false);
    b.extend_from_slice(x0);
    // x_{i+1} − Aᵢxᵢ − Bᵢuᵢ = x̄_{i+1} − Aᵢx̄ᵢ − Bᵢūᵢ.
    for (i, m) in models.iter().enumerate() {
        let row = b.len();
        a.block(row, xi(i + 1), &DMatrix::identity(nx, nx), false);
        a.block(row, xi(i), &-&m.a, false);
        a.block(row, ui(i), &-&m.b, false);
        let next = models.get(i + 1).map_or(&xn, |m| &m.x);
        b.extend((next - &m.a * &m.x - &m.b * &m.u).iter());
    }
    // C̄ + C_x(x − x̄) + C_u(u − ū) = 0  ⇔  C_x x + C_u u = C_x x̄ + C_u ū − C̄.
    for (i, m) in models.iter().enumerate().filter(|_| nc > 0) {
        let (x, u) = (m.x.as_slice(), m.u.as_slice());
        let mut c = vec![0.0; nc];
        ocp.constraints(m.t, x, u, &m.w, &mut c);
        let (cx, cu) = jacobian_rows(nc, nx, nu, |mu, gx, gu| {
            ocp.c_vjp(m.t, x, u, &m.w, mu, gx, gu)
        });
        let row = b.len();
        a.block(row, xi(i), &cx, false);
        a.block(row, ui(i), &cu, false);
        b.extend((&cx * &m.x + &cu * &m.u - DVector::from_vec(c)).iter());
    }
    // Ψ̄ + Ψ_x(x_N − x̄_N) = 0  ⇔  Ψ_x x_N = Ψ_x x̄_N − Ψ̄.
    if ocp.dims().ntc > 0 {
        let mut psi = vec![0.0; ocp.dims().ntc];
        ocp.terminal_constraints(tn, xn.as_slice(), &w, &mut psi);
        let (px, _) = jacobian_rows(ocp.dims().ntc, nx, 0, |v, gx, _| {
            ocp.terminal_constraints_vjp(tn, xn.as_slice(), &w, v, gx)
        });
        let row = b.len();
        a.block(row, xi(n), &px, false);
        b.extend((&px * &xn - DVector::from_vec(psi)).iter());
    }
    let n_eq = b.len();
    // lower ≤ z̄ + z_x(x − x̄) + z_u(u − ū) ≤ upper, each finite bound a row g·v ≤ h.
    for (i, m) in models.iter().enumerate().filter(|_| ni > 0) {
        let (x, u) = (m.x.as_slice(), m.u.as_slice());
        let mut z = vec![0.0; ni];
        ocp.inequalities(m.t, x, u, &m.w, &mut z);
        let (zx, zu) = jacobian_rows(ni, nx, nu, |nu_, gx, gu| {
            ocp.inequalities_vjp(m.t, x, u, &m.w, nu_, gx, gu)
        });
        for (j, &zj) in z.iter().enumerate() {
            let spec = declared(ocp.inequality(j), j)?;
            if modelled(&spec) {
                continue;
            }
            let (gx, gu) = (zx.row(j).transpose(), zu.row(j).transpose());
            let lin = gx.dot(&m.x) + gu.dot(&m.u);
            for (sign, bound) in [(1.0, spec.upper), (-1.0, spec.lower)] {
                if bound.is_finite() {
                    let row = b.len();
                    a.row(row, xi(i), (sign * &gx).as_slice());
                    a.row(row, ui(i), (sign * &gu).as_slice());
                    b.push(sign * (bound - zj + lin));
                }
            }
        }
    }
    // Terminal inequalities, likewise: lower ≤ z̄_T + z_T,x(x_N − x̄_N) ≤ upper.
    if ocp.dims().nti > 0 {
        let mut z = vec![0.0; ocp.dims().nti];
        ocp.terminal_inequalities(tn, xn.as_slice(), &w, &mut z);
        let (zx, _) = jacobian_rows(ocp.dims().nti, nx, 0, |v, gx, _| {
            ocp.terminal_inequalities_vjp(tn, xn.as_slice(), &w, v, gx)
        });
        for (j, &zj) in z.iter().enumerate() {
            let spec = declared(ocp.terminal_inequality(j), ocp.dims().ni + j)?;
            if modelled(&spec) {
                continue;
            }
            let gx = zx.row(j).transpose();
            let lin = gx.dot(&xn);
            for (sign, bound) in [(1.0, spec.upper), (-1.0, spec.lower)] {
                if bound.is_finite() {
                    let row = b.len();
                    a.row(row, xi(n), (sign * &gx).as_slice());
                    b.push(sign * (bound - zj + lin));
                }
            }
        }
    }
    let rows = b.len();
    if q.iter().chain(&b).any(|v| !v.is_finite()) {
        return Err(QpError::NonFinite { stage: 0 });
    }
    let p = p.matrix(nvar, nvar);
    let a = a.matrix(rows, nvar);
    let mut cones = vec![SupportedConeT::ZeroConeT(n_eq)];
    if rows > n_eq {
        cones.push(SupportedConeT::NonnegativeConeT(rows - n_eq));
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
        .map_err(|e| QpError::Setup(e.to_string()))?;
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        other => return Err(QpError::NotSolved(format!("{other:?}"))),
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

/// The QP of the linearisation around a solver's current inputs and the trajectory they
/// predict from (t, x), on the solver's own discretisation (a diagnostic; allocates).
pub fn cross_check<S>(solver: &S, t: f64, x: &[f64]) -> Result<QpSolution, QpError>
where
    S: Solver,
    S::Problem: QuadraticModel,
{
    cross_check_with(solver, t, x, CostInequalities::Hard)
}

/// [`cross_check`] with the cost-term inequalities posed as `cost` says: with
/// [`CostInequalities::Modelled`] around a converged solution (refine it first, for example by
/// [`Solver::refine_dense_newton`]) the QP's solution is that solution.
pub fn cross_check_with<S>(
    solver: &S,
    t: f64,
    x: &[f64],
    cost: CostInequalities,
) -> Result<QpSolution, QpError>
where
    S: Solver,
    S::Problem: QuadraticModel,
{
    let layout = solver.layout();
    let nominal: Vec<f64> = (0..layout.stages)
        .flat_map(|i| solver.solution()[layout.u(i)].to_vec())
        .collect();
    let d = Discretisation::of(solver.settings(), solver.initial_time());
    solve_linearised_with(solver.ocp(), &d, t, x, &nominal, cost)
}
