//! Bounded recovery: Newton–GMRES steps at a fixed (t, x) on the single-shooting residual, within
//! a budget of residual evaluations, for an update whose starting point has lost track.

use crate::continuation::ForwardDifference;
use crate::core::keep_dummies_positive;
use crate::gmres::MatrixFreeGmres;
use crate::nlp::Nlp;
use crate::ocp::Ocp;
use crate::settings::Settings;
use crate::vector::{advance, norm};

/// The recovery's GMRES for `dim` unknowns: `krylov` iterations, or none when recovery is off.
pub(crate) fn recovery_gmres(dim: usize, settings: &Settings) -> MatrixFreeGmres {
    let r = settings.recovery;
    let n = if r.evaluations > 0 { dim } else { 0 };
    MatrixFreeGmres::new(n, r.krylov)
}

/// The most GMRES iterations beyond kmax that a continuation step may take with recovery on:
/// up to `krylov` iterations in all (0 with recovery off). The solvers size GMRES for them.
pub(crate) fn continuation_reserve(settings: &Settings) -> usize {
    let r = settings.recovery;
    if r.evaluations == 0 {
        return 0;
    }
    r.krylov.saturating_sub(settings.kmax)
}

/// The continuation's extension beyond kmax for an update that starts (after recovery) at ‖F‖ =
/// `start`, `spent` recovery evaluations gone: up to [`continuation_reserve`] more GMRES
/// iterations, within what is left of the budget (one evaluation each), while the residual r
/// exceeds half the recovery threshold over Δt. With ζ·Δt = 1 the error after the step is
/// Δt·‖r‖ to first order, so the extension stops where that is half the threshold. None where
/// `start` exceeds [`FAR`] times the threshold.
pub(crate) fn continuation_more(settings: &Settings, spent: usize, start: f64) -> (usize, f64) {
    let r = settings.recovery;
    // (A NaN start is not near either.)
    let near = start <= FAR * r.threshold;
    if !near {
        return (0, f64::INFINITY);
    }
    let more = continuation_reserve(settings).min(r.evaluations.saturating_sub(spent));
    (more, 0.5 * r.threshold / settings.sampling_time)
}

/// Above this many times the recovery threshold, the continuation's GMRES is not extended: far
/// from the solution the first-order model the extension sharpens is not what limits the step,
/// and a more exact step along it can overshoot. Measured on the stress suite
/// (`examples/stress.rs`, 106 runs), the runs that meet every criterion: 88 at 10, 91 at 100,
/// 92 at 1000, 91 without the bound (where a pushed cart-pole with semi-smooth bounds in
/// multiple shooting bang-banged into twelve resets); 79 without the extension. The runs that
/// change between 100 and 1000 are dummy-bounded ones at the margin.
pub(crate) const FAR: f64 = 1e3;

/// Recovery's Newton steps stop once ‖F‖ is at most this fraction of the threshold: further
/// steps spent evaluations past the goal (on the stress suite, without changing a verdict) that
/// the continuation's extension and the shorter-step guard can use.
pub(crate) const ENOUGH: f64 = 0.5;

/// The buffers one recovery uses (each as long as U), lent by the solver.
pub(crate) struct Work<'a> {
    pub(crate) gmres: &'a mut MatrixFreeGmres,
    /// −F, GMRES' right-hand side, then the trial point's residual.
    pub(crate) b: &'a mut [f64],
    /// The Newton direction.
    pub(crate) d: &'a mut [f64],
    /// The operator's trial point, then the Newton step's.
    pub(crate) trial: &'a mut [f64],
}

/// Damped Newton–GMRES on F(U; t, x) = 0 from U within `budget` residual evaluations, `res`
/// holding F(U) with norm `error` on entry: each step solves F_U·d = −F by GMRES on
/// forward-difference products (as many evaluations as iterations), then tries U + α·d for
/// α = 1, ½, ¼, … (one evaluation each) and keeps the first that lowers ‖F‖. It stops when ‖F‖
/// is at most `enough`, when the budget cannot pay for a direction and one trial, when no trial
/// helps, or at a GMRES breakdown or a failing evaluation. On exit `u` and `res` hold the best
/// point and its residual. Returns the evaluations spent (at most `budget`) and the final ‖F‖.
/// Never fails; allocates nothing.
#[allow(clippy::too_many_arguments)]
pub(crate) fn recover<O: Ocp>(
    ocp: &O,
    nlp: &mut Nlp,
    w: Work<'_>,
    t: f64,
    dtau: f64,
    x: &[f64],
    u: &mut [f64],
    res: &mut [f64],
    mut error: f64,
    h: f64,
    (budget, enough): (usize, f64),
) -> (usize, f64) {
    let mut spent = 0;
    // Collapsed dummy inputs first (a forward pass and a residual, counted as two): Newton
    // cannot move them.
    if budget >= 2 {
        w.trial.copy_from_slice(u);
        if let Ok(n) = nlp.reseat_dummies(ocp, t, dtau, x, w.trial) {
            if n > 0 {
                spent += 2;
                take_if_lower(ocp, nlp, (t, dtau, x), w.trial, w.b, u, res, &mut error);
            }
        }
    }
    while error > enough && spent + w.gmres.kmax() < budget {
        for (bi, ri) in w.b.iter_mut().zip(res.iter()) {
            *bi = -ri;
        }
        let mut op = ForwardDifference {
            ocp,
            nlp: &mut *nlp,
            t,
            dtau,
            x,
            u,
            res_base: res,
            u_trial: &mut *w.trial,
            h,
        };
        match w.gmres.solve(&mut op, w.b, w.d, 0.0) {
            Ok(info) => spent += info.iterations,
            Err(_) => {
                spent += w.gmres.kmax();
                break;
            }
        }
        let mut improved = false;
        keep_dummies_positive(&nlp.layout, u, w.d, 1.0);
        let mut alpha = 1.0;
        while spent < budget {
            advance(u, w.d, alpha, w.trial);
            spent += 1;
            if take_if_lower(ocp, nlp, (t, dtau, x), w.trial, w.b, u, res, &mut error) {
                improved = true;
                break;
            }
            alpha *= 0.5;
        }
        if !improved {
            break;
        }
    }
    (spent, error)
}

/// Evaluates F at `trial` into `b` and, where ‖F‖ is below `error`, takes it: `u` and `res`
/// become the trial point and its residual. A trial whose evaluation fails (a barrier left, an
/// overflow) is no improvement.
#[allow(clippy::too_many_arguments)]
fn take_if_lower<O: Ocp>(
    ocp: &O,
    nlp: &mut Nlp,
    (t, dtau, x): (f64, f64, &[f64]),
    trial: &[f64],
    b: &mut [f64],
    u: &mut [f64],
    res: &mut [f64],
    error: &mut f64,
) -> bool {
    if nlp.residual(ocp, t, dtau, x, trial, b).is_err() {
        return false;
    }
    let e = norm(b);
    if e < *error {
        u.copy_from_slice(trial);
        res.copy_from_slice(b);
        *error = e;
        return true;
    }
    false
}
