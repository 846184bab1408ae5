//! Bounded recovery: Newton–GMRES steps at a fixed (t, x) on the single-shooting residual, within
//! a budget of residual evaluations, for an update whose starting point has lost track.

use crate::continuation::{At, ForwardDifference};
use crate::discretisation::layout::keep_dummies_positive;
use crate::error::Error;
use crate::linalg::gmres::MatrixFreeGmres;
use crate::linalg::vector::{advance, norm};
use crate::model::inequality::{consistent_dummy, Role, S_MIN};
use crate::model::ocp::Ocp;
use crate::nlp::{Nlp, Stages, Trajectory};
use crate::safeguards::path::StatePath;
use crate::settings::Settings;
use alloc::{vec, vec::Vec};

/// The recovery's GMRES for `dim` unknowns: `krylov` iterations, or none when recovery is off.
pub(crate) fn recovery_gmres(dim: usize, settings: &Settings) -> MatrixFreeGmres {
    let r = settings.recovery;
    let n = if settings.recovery_evaluations() > 0 {
        dim
    } else {
        0
    };
    MatrixFreeGmres::new(n, r.krylov)
}

/// Whether an update whose ‖F‖ at the measured state is `error` recovers first: with a budget,
/// above the threshold (a NaN error does not).
pub(crate) fn recovers(settings: &Settings, error: f64) -> bool {
    settings.recovery_evaluations() > 0 && error > settings.recovery.threshold
}

/// The smallest budget with which recovery follows the state path (see `path`): the two
/// evaluations it keeps (F at the anchor or at the point, and at a retreat's point) and one for
/// Newton.
const FOLLOWS: usize = 3;

/// Recovery's Newton steps stop once ‖F‖ is at most this fraction of the threshold: further
/// steps spent evaluations past the goal (on the stress suite, without changing a verdict) that
/// the continuation's extension and the shorter-step guard can use.
pub(crate) const ENOUGH: f64 = 0.5;

/// A Newton direction's GMRES stops once the linear model's residual is at most this fraction
/// of the goal ‖F‖ ≤ `enough`.
pub(crate) const FORCING: f64 = 0.5;

/// Recovery's GMRES and vectors, owned by a solver (empty unless recovery is on).
#[derive(Debug, Clone)]
pub(crate) struct Workspace {
    gmres: MatrixFreeGmres,
    b: Vec<f64>,
    d: Vec<f64>,
    trial: Vec<f64>,
    candidate: Vec<f64>,
    residual: Vec<f64>,
    /// Single shooting's F along the way, for a solver whose own residual is another
    /// (multiple shooting's, with the defects): see [`with_residual`](Self::with_residual).
    f: Vec<f64>,
}

impl Workspace {
    /// The vectors for `dim` unknowns beside `gmres` (made by [`recovery_gmres`]); none where
    /// recovery is off.
    pub(crate) fn new(gmres: MatrixFreeGmres, dim: usize, settings: &Settings) -> Self {
        let n = if settings.recovery_evaluations() > 0 {
            dim
        } else {
            0
        };
        Workspace {
            gmres,
            b: vec![0.0; n],
            d: vec![0.0; n],
            trial: vec![0.0; n],
            candidate: vec![0.0; n],
            residual: vec![0.0; n],
            f: vec![0.0; n],
        }
    }

    /// The buffers lent to one recovery, and one for single shooting's F at U (recovery's
    /// `res`), for a solver that keeps another residual in its own.
    pub(crate) fn with_residual(&mut self) -> (Work<'_>, &mut [f64]) {
        let Workspace {
            gmres,
            b,
            d,
            trial,
            candidate,
            residual,
            f,
        } = self;
        let work = Work {
            gmres,
            b,
            d,
            trial,
            candidate,
            residual,
        };
        (work, f)
    }

    /// The buffers lent to one recovery.
    pub(crate) fn work(&mut self) -> Work<'_> {
        self.with_residual().0
    }
}

/// The buffers one recovery uses (each as long as U), lent by the solver.
pub(crate) struct Work<'a> {
    pub(crate) gmres: &'a mut MatrixFreeGmres,
    /// −F, GMRES' right-hand side.
    pub(crate) b: &'a mut [f64],
    /// The Newton direction.
    pub(crate) d: &'a mut [f64],
    /// The operator's trial point U + h·v.
    pub(crate) trial: &'a mut [f64],
    /// A point tried for a lower ‖F‖: U + α·d, or U with its dummies re-seated.
    pub(crate) candidate: &'a mut [f64],
    /// F at the candidate.
    pub(crate) residual: &'a mut [f64],
}

/// Damped Newton–GMRES on F(U; t, x) = 0 from U within `budget` residual evaluations, `res`
/// holding F(U) with norm `error` on entry, the residual taken where `at` says: each step solves
/// F_U·d = −F by GMRES on forward-difference products (as many evaluations as iterations: up to
/// `krylov`, fewer where the budget left pays for fewer and at least `shortest`), then tries
/// U + α·d for α = 1, ½, ¼, … (one evaluation each) and keeps the first that lowers ‖F‖. It
/// stops when ‖F‖ is at most `enough`, when the budget cannot pay for a direction and one
/// trial, when no trial helps, or at a GMRES breakdown or a failing evaluation. On exit `u` and
/// `res` hold the best point and its residual.
/// Returns the evaluations spent (at most `budget`) and the final ‖F‖. Never fails; allocates
/// nothing.
#[allow(clippy::too_many_arguments)]
pub(crate) fn recover<O: Ocp>(
    ocp: &O,
    nlp: &mut Nlp,
    w: Work<'_>,
    at: &mut At<'_>,
    u: &mut [f64],
    res: &mut [f64],
    mut error: f64,
    h: f64,
    (budget, enough, shortest, forcing): (usize, f64, usize, f64),
) -> (usize, f64) {
    let mut spent = 0;
    // Collapsed dummy inputs first (a forward pass and a residual, counted as two): Newton
    // cannot move them.
    if budget >= 2 {
        w.candidate.copy_from_slice(u);
        if let Ok(n) = reseat_dummies(ocp, nlp, (at.t, at.dtau, at.state()), w.candidate) {
            if n > 0 {
                spent += 2;
                take_if_lower(ocp, nlp, at, w.candidate, w.residual, u, res, &mut error);
            }
        }
    }
    let shortest = shortest.clamp(1, w.gmres.kmax());
    while error > enough && spent + shortest < budget {
        let iterations = w.gmres.kmax().min(budget - spent - 1);
        // An inexact Newton step: GMRES stops once the linear model's residual is a `forcing`
        // fraction of `enough`.
        let tolerance = forcing * enough / error;
        for (bi, ri) in w.b.iter_mut().zip(res.iter()) {
            *bi = -ri;
        }
        let mut op = ForwardDifference {
            ocp,
            nlp: &mut *nlp,
            at: &mut *at,
            u,
            res_base: res,
            u_trial: &mut *w.trial,
            h,
            blocks: None,
        };
        let solved = w
            .gmres
            .solve_within(&mut op, w.b, w.d, tolerance, iterations, (0, 0.0));
        match solved {
            Ok(info) => spent += info.iterations,
            Err(_) => {
                spent += iterations;
                break;
            }
        }
        let mut improved = false;
        keep_dummies_positive(&nlp.layout, u, w.d, 1.0);
        let mut alpha = 1.0;
        while spent < budget {
            advance(u, w.d, alpha, w.candidate);
            spent += 1;
            if take_if_lower(ocp, nlp, at, w.candidate, w.residual, u, res, &mut error) {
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

/// Recovery at the time and stage length `(t, Δτ)` from U = `u`, whose F at the measured state
/// `x` is in `res` with norm `error`: within `evaluations`, Newton–GMRES at `x`, or where
/// `follow` (and the budget is at least [`FOLLOWS`]) along the state path (see `path`): at the
/// path's point (one evaluation for F there, where it is short of `x`), two evaluations kept.
/// Where Newton there does not halve ‖F‖ (at the measured state: and U was at most half as far
/// from optimal at the anchor, one evaluation), U is restored and the point retreats (one
/// evaluation for F at the new point). Returns the evaluations spent, ‖F‖ after, and where it
/// followed the path the fraction of the way its point lies at; `u` and `res` then hold the
/// solution and F at that point, and the path's anchor is that point (or `x`), where U is now
/// made for, unless the point retreated (U is then the anchor's again). Fails only where F at a
/// point of the path fails (U is then as it was).
#[allow(clippy::too_many_arguments)]
pub(crate) fn recover_along<O: Ocp>(
    ocp: &O,
    nlp: &mut Nlp,
    w: Work<'_>,
    path: &mut StatePath,
    (t, dtau): (f64, f64),
    x: &[f64],
    (u, res, error): (&mut [f64], &mut [f64], f64),
    h: f64,
    (evaluations, enough, forcing): (usize, f64, f64),
    follow: bool,
) -> Result<(usize, f64, Option<f64>), Error> {
    let Work {
        gmres,
        b,
        d,
        trial,
        candidate,
        residual,
    } = w;
    // Newton–GMRES at `at` within `budget`.
    let mut newton = |nlp: &mut Nlp,
                      residual: &mut [f64],
                      at: &[f64],
                      u: &mut [f64],
                      res: &mut [f64],
                      e,
                      budget| {
        let work = Work {
            gmres: &mut *gmres,
            b: &mut *b,
            d: &mut *d,
            trial: &mut *trial,
            candidate: &mut *candidate,
            residual,
        };
        let mut at = At::fixed(t, dtau, at);
        recover(
            ocp,
            nlp,
            work,
            &mut at,
            u,
            res,
            e,
            h,
            (budget, enough, usize::MAX, forcing),
        )
    };
    let Some(reach) = path.begin(x, u, follow && evaluations >= FOLLOWS) else {
        let (spent, e) = newton(nlp, residual, x, u, res, error, evaluations);
        path.settle(None, x);
        return Ok((spent, e, None));
    };
    let (mut spent, mut start) = (0, error);
    if reach < 1.0 {
        nlp.residual(ocp, t, dtau, path.point(), u, res)?;
        (spent, start) = (1, norm(res));
    }
    // Kept: an evaluation for F at a retreat's point, and at the measured state one for F at
    // the anchor.
    let kept = if reach < 1.0 { 1 } else { 2 };
    let budget = evaluations - spent - kept;
    let (n, mut e) = newton(nlp, residual, path.point(), u, res, start, budget);
    spent += n;
    let mut fraction = Some(reach);
    let mut anchor_evaluations = 0;
    let mut at_anchor = |anchor: &[f64], saved: &[f64]| {
        anchor_evaluations += 1;
        let at = nlp.residual(ocp, t, dtau, anchor, saved, residual);
        at.ok().map(|()| norm(residual))
    };
    let retreat = path.judge(x, (start, e, enough), u, &mut at_anchor);
    spent += anchor_evaluations;
    match retreat {
        // U is the anchor's solution again: the anchor stays.
        Some(f) => {
            nlp.residual(ocp, t, dtau, path.point(), u, res)?;
            (spent, e, fraction) = (spent + 1, norm(res), Some(f));
        }
        None => path.settle(fraction, x),
    }
    Ok((spent, e, fraction))
}

/// Evaluates F at `trial` into `b` and, where ‖F‖ is below `error`, takes it: `u` and `res`
/// become the trial point and its residual. A trial whose evaluation fails (a barrier left, an
/// overflow) is no improvement.
#[allow(clippy::too_many_arguments)]
fn take_if_lower<O: Ocp>(
    ocp: &O,
    nlp: &mut Nlp,
    at: &mut At<'_>,
    trial: &[f64],
    b: &mut [f64],
    u: &mut [f64],
    res: &mut [f64],
    error: &mut f64,
) -> bool {
    if at.residual(ocp, nlp, trial, b).is_err() {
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

/// Re-seats collapsed dummy inputs: along the rollout of `u` from (t, x0), every dummy input
/// of an inactive inequality (−ψ(z) > s_min²) below a tenth of its consistent value
/// s = √(−ψ(z)) (it has fallen towards zero, or through it: a point where the dummy's rows of
/// F have no derivative in the dummy and its multiplier, so Newton cannot leave it) is set to
/// s, its multiplier to r/(2s). A small dummy of an active or violated inequality is where it
/// may be and is left. Returns how many were; allocates nothing.
fn reseat_dummies<O: Ocp>(
    ocp: &O,
    nlp: &mut Nlp,
    (t, dtau, x0): (f64, f64, &[f64]),
    u: &mut [f64],
) -> Result<usize, Error> {
    if nlp.layout.nd == 0 {
        return Ok(0);
    }
    nlp.forward(ocp, t, dtau, x0, u, &mut Trajectory::Simulated)?;
    let Stages {
        grid,
        layout,
        inequalities,
        z,
        ..
    } = nlp.stages(ocp, t, dtau)?;
    let mut count = 0;
    for i in 0..layout.stages {
        let (ti, xi, w0) = grid.at(i);
        ocp.inequalities(ti, xi, &u[layout.u(i)], w0, z);
        for (j, spec) in inequalities.specs().iter().enumerate() {
            if let Role::Dummy(k) = inequalities.role(j) {
                let (s, mu) = consistent_dummy(spec, z[j]);
                let (d, m) = (layout.dummy(i).start + k, layout.mu_d(i).start + k);
                if u[d] < 0.1 * s && s > S_MIN {
                    u[d] = s;
                    u[m] = mu;
                    count += 1;
                }
            }
        }
    }
    Ok(count)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovery_runs_above_its_threshold_with_a_budget() {
        let s = Settings::default();
        let plain = Settings::plain();
        assert!(!recovers(&plain, 1e9));
        assert!(recovers(&s, 2e-3));
        assert!(!recovers(&s, 1e-3));
        assert!(!recovers(&s, f64::NAN));
        // Its vectors are allocated only where it runs.
        assert_eq!(
            Workspace::new(recovery_gmres(7, &plain), 7, &plain).b.len(),
            0
        );
        assert_eq!(Workspace::new(recovery_gmres(7, &s), 7, &s).trial.len(), 7);
    }
}
