//! One stage of the prediction: explicit Euler or RK4 with sub-steps, and the exact discrete
//! adjoint of each.
//!
//! With the input held over a stage of length Δτ split into m steps of h = Δτ/m, RK4 stores the
//! four evaluation points of every step on a tape. The signals of a stage are sampled at the
//! half-steps: sample k is at `t + k·h/2`, k = 0..=2m.

use crate::model::ocp::{stored, Dims, Ocp};
use crate::settings::Integrator;
use alloc::{vec, vec::Vec};

/// The prediction's stage maps Φᵢ over a horizon of N stages: one forward step and one adjoint
/// step per stage, with what RK4's forward step records for its adjoint (its tape), allocated
/// once. An Euler step records the model's cache instead, in the block of NCACHE values the
/// caller passes (so that the stage loops walk the stages' blocks as chunks).
///
/// The signals of stage i are given as its samples (`samples()` of them, NW values each), and
/// for Euler the model's time values at tᵢ.
#[derive(Debug, Clone)]
pub(crate) struct Stepper {
    integrator: Integrator,
    /// RK4's evaluation points, 4·m·NX values a stage.
    tape: Vec<f64>,
    lam: Vec<f64>,
    sc: StageScratch,
}

impl Stepper {
    pub(crate) fn new(dims: Dims, integrator: Integrator, stages: usize) -> Self {
        let integrator = integrator.resolved();
        let tape = match integrator {
            Integrator::Euler | Integrator::Auto => 0,
            Integrator::Rk4 { substeps } => stages * 4 * substeps * dims.nx,
        };
        Stepper {
            integrator,
            tape: vec![0.0; tape],
            lam: vec![0.0; dims.nx],
            sc: StageScratch::new(dims.nx, dims.nu),
        }
    }

    /// Whether the stage map is explicit Euler (the stage loops are compiled for it apart).
    pub(crate) fn is_euler(&self) -> bool {
        self.integrator == Integrator::Euler
    }

    /// Signal samples per stage: 1 for Euler, 2m + 1 for RK4 (at the half-steps).
    pub(crate) fn samples(&self) -> usize {
        match self.integrator {
            Integrator::Euler | Integrator::Auto => 1,
            Integrator::Rk4 { substeps } => 2 * substeps + 1,
        }
    }

    /// `x_next = Φᵢ(x, u) + offset` over the stage [t, t + Δτ] (the offset NX values, or none),
    /// recording what the adjoint step needs (Euler: in `cache`, stage i's block). `EULER` says
    /// the caller knows the integrator is Euler ([`is_euler`](Self::is_euler)): the choice then
    /// folds away in its stage loop.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn forward<O: Ocp, const EULER: bool>(
        &mut self,
        ocp: &O,
        i: usize,
        t: f64,
        dtau: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        time: &[f64],
        offset: Option<&[f64]>,
        cache: &mut [f64],
        x_next: &mut [f64],
    ) {
        let integrator = if EULER {
            Integrator::Euler
        } else {
            self.integrator
        };
        match integrator {
            Integrator::Euler | Integrator::Auto => euler_step(
                ocp,
                t,
                dtau,
                x,
                u,
                w,
                time,
                offset,
                x_next,
                &mut cache[..ocp.dims().ncache],
            ),
            Integrator::Rk4 { substeps: m } => {
                let tape = &mut self.tape[tape_of(i, m, ocp.dims().nx)];
                rk4_stage(ocp, t, dtau, m, x, u, w, tape, &mut self.sc, x_next);
                if let Some(d) = offset {
                    for (a, d) in x_next.iter_mut().zip(d) {
                        *a += d;
                    }
                }
            }
        }
    }

    /// The adjoint of stage i's step at the point of its last forward step, with the stage's
    /// cost and equality terms: adds to `gx` and `gu` the gradients in x and u of
    /// L + μᵀC (Euler: of H = L + λᵀf + μᵀC, λ = `lam_next`), and returns the part of the
    /// costate recursion λᵢ = base + Δτ·gx that comes from the step itself (Euler: λᵢ₊₁; RK4:
    /// Φ_xᵀλᵢ₊₁, its Φ_uᵀλᵢ₊₁/Δτ added to `gu`). `EULER` as for [`forward`](Self::forward).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn adjoint<'a, O: Ocp, const EULER: bool>(
        &'a mut self,
        ocp: &O,
        i: usize,
        t: f64,
        dtau: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        time: &[f64],
        lam_next: &'a [f64],
        mu: &[f64],
        cache: &[f64],
        gx: &mut [f64],
        gu: &mut [f64],
    ) -> &'a [f64] {
        let w0 = &w[..ocp.dims().nw];
        let integrator = if EULER {
            Integrator::Euler
        } else {
            self.integrator
        };
        match integrator {
            Integrator::Euler | Integrator::Auto => {
                let cache = &cache[..ocp.dims().ncache];
                ocp.h_grad_cached(t, x, u, w0, time, lam_next, mu, cache, gx, gu);
                lam_next
            }
            Integrator::Rk4 { substeps: m } => {
                let tape = &self.tape[tape_of(i, m, ocp.dims().nx)];
                self.lam.copy_from_slice(lam_next);
                rk4_stage_adjoint(ocp, t, dtau, m, u, w, tape, &mut self.sc, &mut self.lam, gu);
                ocp.l_grad(t, x, u, w0, gx, gu);
                if ocp.dims().nc > 0 {
                    ocp.c_vjp(t, x, u, w0, mu, gx, gu);
                }
                &self.lam
            }
        }
    }

    /// The step's own vector–Jacobian product at the point of stage i's last forward step:
    /// `lam ← Φ_xᵀ·lam`, and Φ_uᵀ·lam / Δτ added to `gu` (allocates: for the QP, not the
    /// real-time path).
    #[cfg(feature = "qp")]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn vjp<O: Ocp>(
        &mut self,
        ocp: &O,
        i: usize,
        t: f64,
        dtau: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        lam: &mut [f64],
        gu: &mut [f64],
    ) {
        match self.integrator {
            Integrator::Euler | Integrator::Auto => {
                let mut gx = vec![0.0; ocp.dims().nx];
                ocp.f_vjp(t, x, u, &w[..ocp.dims().nw], lam, &mut gx, gu);
                for (l, g) in lam.iter_mut().zip(&gx) {
                    *l += dtau * g;
                }
            }
            Integrator::Rk4 { substeps: m } => {
                let tape = &self.tape[tape_of(i, m, ocp.dims().nx)];
                rk4_stage_adjoint(ocp, t, dtau, m, u, w, tape, &mut self.sc, lam, gu);
            }
        }
    }
}

/// Stage i's slice of RK4's tape: 4 evaluation points of NX values for each of m steps.
#[inline(always)]
fn tape_of(i: usize, m: usize, nx: usize) -> core::ops::Range<usize> {
    i * 4 * m * nx..(i + 1) * 4 * m * nx
}

/// Scratch vectors for one stage, allocated once.
#[derive(Debug, Clone)]
struct StageScratch {
    k: Vec<f64>,
    acc: Vec<f64>,
    xbar: Vec<f64>,
    kappa: Vec<f64>,
    xb: Vec<f64>,
    ub: Vec<f64>,
}

impl StageScratch {
    fn new(nx: usize, nu: usize) -> Self {
        StageScratch {
            k: vec![0.0; nx],
            acc: vec![0.0; nx],
            xbar: vec![0.0; nx],
            kappa: vec![0.0; nx],
            xb: vec![0.0; nx],
            ub: vec![0.0; nu],
        }
    }
}

/// `x_next = x + dt·f(t, x, u, w)`, with the model's time values at t, keeping its cache for
/// the adjoint.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn euler_step<O: Ocp>(
    ocp: &O,
    t: f64,
    dt: f64,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    time: &[f64],
    offset: Option<&[f64]>,
    x_next: &mut [f64],
    cache: &mut [f64],
) {
    let nx = ocp.dims().nx;
    if O::OUT_OF_LINE {
        // The step formed in the model's code; the offset added to it as read back.
        ocp.euler_cached(t, x, u, w, time, dt, x_next, cache);
        if let Some(d) = offset {
            let (d, x_next) = (&d[..nx], &mut x_next[..nx]);
            for j in 0..nx {
                x_next[j] = stored::<O>(&x_next[j]) + d[j];
            }
        }
        return;
    }
    ocp.f_cached(t, x, u, w, time, x_next, cache);
    // Fixed-length, so that the model's stores just above stay in registers; the offset in the
    // same pass, so that x_next is stored once (it is the next stage's x, on the recursion's
    // critical path).
    // (Sliced first: with a run-time length, indexing the whole slices kept a bounds check and
    // a reload of the length in each iteration.)
    let (x, x_next) = (&x[..nx], &mut x_next[..nx]);
    match offset {
        None => {
            for j in 0..nx {
                x_next[j] = x[j] + dt * x_next[j];
            }
        }
        Some(d) => {
            let d = &d[..nx];
            for j in 0..nx {
                x_next[j] = x[j] + dt * x_next[j] + d[j];
            }
        }
    }
}

/// Signal sample `k` of a stage (all signals of a stage, `nw` each).
#[inline(always)]
fn sample(w: &[f64], nw: usize, k: usize) -> &[f64] {
    &w[k * nw..(k + 1) * nw]
}

/// RK4 over one stage in `m` steps, recording the evaluation points (4·m·nx values) on `tape`.
/// Every vector is taken at the model's own lengths (`Ocp::dims`, constants for a compiled
/// model), so that the loops and copies have constant trip counts (unrolled, no calls to
/// `memcpy`).
#[allow(clippy::too_many_arguments)]
fn rk4_stage<O: Ocp>(
    ocp: &O,
    t: f64,
    dtau: f64,
    m: usize,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    tape: &mut [f64],
    sc: &mut StageScratch,
    x_next: &mut [f64],
) {
    let nx = ocp.dims().nx;
    let nw = ocp.dims().nw;
    let h = dtau / m as f64;
    let (x, u, x_next) = (&x[..nx], &u[..ocp.dims().nu], &mut x_next[..nx]);
    let (k, acc) = (&mut sc.k[..nx], &mut sc.acc[..nx]);
    x_next.copy_from_slice(x);
    for (j, pts) in tape.chunks_exact_mut(4 * nx).enumerate() {
        let tj = t + j as f64 * h;
        let (p1, rest) = pts.split_at_mut(nx);
        let (p2, rest) = rest.split_at_mut(nx);
        let (p3, p4) = rest.split_at_mut(nx);
        p1.copy_from_slice(x_next);
        ocp.f(tj, p1, u, sample(w, nw, 2 * j), k);
        acc.copy_from_slice(k);
        for i in 0..nx {
            p2[i] = p1[i] + 0.5 * h * k[i];
        }
        ocp.f(tj + 0.5 * h, p2, u, sample(w, nw, 2 * j + 1), k);
        for i in 0..nx {
            acc[i] += 2.0 * k[i];
            p3[i] = p1[i] + 0.5 * h * k[i];
        }
        ocp.f(tj + 0.5 * h, p3, u, sample(w, nw, 2 * j + 1), k);
        for i in 0..nx {
            acc[i] += 2.0 * k[i];
            p4[i] = p1[i] + h * k[i];
        }
        ocp.f(tj + h, p4, u, sample(w, nw, 2 * j + 2), k);
        for i in 0..nx {
            x_next[i] = p1[i] + h / 6.0 * (acc[i] + k[i]);
        }
    }
}

/// The adjoint of [`rk4_stage`]: on entry `lam` is λ⁺ (the adjoint of the stage's end state);
/// on exit it is Φ_xᵀλ⁺, and `u_out` has Φ_uᵀλ⁺ / Δτ added (finite as Δτ → 0, where it tends to
/// f_uᵀλ⁺).
#[allow(clippy::too_many_arguments)]
fn rk4_stage_adjoint<O: Ocp>(
    ocp: &O,
    t: f64,
    dtau: f64,
    m: usize,
    u: &[f64],
    w: &[f64],
    tape: &[f64],
    sc: &mut StageScratch,
    lam: &mut [f64],
    u_out: &mut [f64],
) {
    let (nx, nu) = (ocp.dims().nx, ocp.dims().nu);
    let nw = ocp.dims().nw;
    let h = dtau / m as f64;
    let inv_m = 1.0 / m as f64;
    let (u, lam, u_out) = (&u[..nu], &mut lam[..nx], &mut u_out[..nu]);
    let StageScratch {
        xbar,
        kappa,
        xb,
        ub,
        ..
    } = sc;
    let (xbar, kappa, xb, ub) = (
        &mut xbar[..nx],
        &mut kappa[..nx],
        &mut xb[..nx],
        &mut ub[..nu],
    );
    for (j, pts) in tape.chunks_exact(4 * nx).enumerate().rev() {
        let tj = t + j as f64 * h;
        xbar.copy_from_slice(lam);
        xb.fill(0.0);
        // (time offset, signal sample, coefficient of λ⁺ in κ, coefficient of the later X̄ in κ)
        let steps = [
            (h, 2 * j + 2, 1.0 / 6.0, 0.0),
            (0.5 * h, 2 * j + 1, 1.0 / 3.0, 1.0),
            (0.5 * h, 2 * j + 1, 1.0 / 3.0, 0.5),
            (0.0, 2 * j, 1.0 / 6.0, 0.5),
        ];
        for (s, &(dt, k, cl, cx)) in steps.iter().enumerate() {
            let p = &pts[(3 - s) * nx..(4 - s) * nx];
            for i in 0..nx {
                kappa[i] = cl * lam[i] + cx * xb[i];
            }
            xb.fill(0.0);
            ub.fill(0.0);
            ocp.f_vjp(tj + dt, p, u, sample(w, nw, k), kappa, xb, ub);
            for i in 0..nx {
                xb[i] *= h;
                xbar[i] += xb[i];
            }
            for i in 0..nu {
                u_out[i] += inv_m * ub[i];
            }
        }
        lam.copy_from_slice(xbar);
    }
}
