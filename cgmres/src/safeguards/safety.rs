//! The safety filter on the input the plant is about to receive: where the model's prediction
//! over one sample from the measured state would take a hard inequality past one of its bounds,
//! the input is moved, as little as it can be, to where the prediction stays inside (see
//! [`Solver::safe_input`](crate::Solver::safe_input)).
//!
//! Hard here means every method but the exterior penalty, which is for constraints the plant may
//! have to break. The move is Gauss–Newton on the prediction's slacks: their Jacobian in the
//! input by forward differences (one prediction per input), then the least-norm move that
//! keeps every linearised slack at its target and the input in its box (Hildreth's dual
//! coordinate ascent, exact for that small QP), at most [`ROUNDS`] times.

use alloc::{vec, vec::Vec};

use crate::continuation::prediction::Predictor;
use crate::error::{check_len, Error};
use crate::linalg::vector::{advance, axpy, dot, first_non_finite};
use crate::math;
use crate::model::inequality::{slacks, Inequality, Method};
use crate::model::ocp::{project, Dims, Ocp};
use crate::nlp::Nlp;
use crate::status::SafetyInfo;

/// Gauss–Newton rounds the filter takes at most.
const ROUNDS: usize = 3;

/// What remains of a bound's slack at the measured state that a moved input aims to keep at the
/// next one: the interior-point rule's 0.5 % (see `layout::keep_dummies_positive`).
const TARGET: f64 = 0.005;

/// Sweeps of Hildreth's method per round (each a pass over the rows; it stops earlier once no
/// multiplier moves).
const SWEEPS: usize = 200;

/// One prediction's probe: the model's rate and next state (NX), the signals (NW) and the
/// inequalities there (NI).
#[derive(Debug, Clone)]
struct Probe {
    xdot: Vec<f64>,
    next: Vec<f64>,
    w: Vec<f64>,
    z: Vec<f64>,
}

/// The bounds the filter keeps: the inequalities as the update read them (NI), and per bound of
/// each (two rows per inequality, lower then upper) its slack at the measured state, or NaN
/// where the bound is infinite, the method soft or the slack not positive (such bounds are left
/// to the solution).
#[derive(Debug, Clone)]
struct Rows {
    specs: Vec<Inequality>,
    d0: Vec<f64>,
}

/// What a prediction needs: the problem, the NLP (Euler's signals), the predictor, (t, Δτ, Δt)
/// and the measured state.
struct Probing<'a, O> {
    ocp: &'a O,
    nlp: &'a mut Nlp,
    predictor: &'a mut Predictor,
    times: (f64, f64, f64),
    x: &'a [f64],
}

impl Probe {
    /// Predicts from (t, x) holding `u` over `dt` and writes each kept bound's slack there into
    /// `d1` (NaN elsewhere). Returns the violation `Σ max(0, TARGET·d0 − d1)` and whether every
    /// kept slack is positive; a prediction that fails counts as infinitely violating.
    fn slacks<O: Ocp>(
        &mut self,
        at: &mut Probing<'_, O>,
        u: &[f64],
        rows: &Rows,
        d1: &mut [f64],
    ) -> (f64, bool) {
        let (ocp, x, (t, dtau, dt)) = (at.ocp, at.x, at.times);
        if at
            .predictor
            .rate_holding(ocp, at.nlp, t, dtau, dt, x, u, &mut self.xdot)
            .is_err()
        {
            d1.fill(f64::NAN);
            return (f64::INFINITY, false);
        }
        advance(x, &self.xdot, dt, &mut self.next);
        ocp.signals(t + dt, &mut self.w);
        ocp.inequalities(t + dt, &self.next, u, &self.w, &mut self.z);
        let (mut violation, mut inside) = (0.0, true);
        for (i, spec) in rows.specs.iter().enumerate() {
            for (side, slack) in slacks(spec, self.z[i]).into_iter().enumerate() {
                let (b, d0) = (2 * i + side, rows.d0[2 * i + side]);
                // A kept bound is finite, so it has a slack.
                d1[b] = match slack {
                    Some(d) if !d0.is_nan() => d,
                    _ => f64::NAN,
                };
                if d0.is_nan() {
                    continue;
                }
                if d1[b].is_nan() {
                    return (f64::INFINITY, false);
                }
                inside &= d1[b] > 0.0;
                violation += (TARGET * d0 - d1[b]).max(0.0);
            }
        }
        (violation, inside)
    }
}

/// The filter's buffers, allocated once (see [`Probe`], [`Rows`]): the slacks at a trial input
/// and at its perturbation (a row each per bound), the Jacobian of the slacks in the input
/// (NU per bound), the multipliers of Hildreth's method (the bounds', then the input box's
/// 2·NU), the move, the trial input and the best one so far (NU each).
#[derive(Debug, Clone)]
pub(crate) struct SafetyFilter {
    probe: Probe,
    rows: Rows,
    d1: Vec<f64>,
    perturbed: Vec<f64>,
    jac: Vec<f64>,
    lambda: Vec<f64>,
    delta: Vec<f64>,
    trial: Vec<f64>,
}

impl SafetyFilter {
    pub(crate) fn new(dims: Dims) -> Self {
        let rows = 2 * dims.ni;
        SafetyFilter {
            probe: Probe {
                xdot: vec![0.0; dims.nx],
                next: vec![0.0; dims.nx],
                w: vec![0.0; dims.nw],
                z: vec![0.0; dims.ni],
            },
            rows: Rows {
                specs: Vec::with_capacity(dims.ni),
                d0: vec![0.0; rows],
            },
            d1: vec![0.0; rows],
            perturbed: vec![0.0; rows],
            jac: vec![0.0; rows * dims.nu],
            lambda: vec![0.0; rows + 2 * dims.nu],
            delta: vec![0.0; dims.nu],
            trial: vec![0.0; dims.nu],
        }
    }

    /// Filters `u` (NU values, the input the plant is about to hold over `dt` from the measured
    /// (t, x)) in place: projects it onto its box, then moves it where the prediction would
    /// leave a hard bound. The caller checks t and x and refreshes the inequalities.
    pub(crate) fn apply<O: Ocp>(
        &mut self,
        ocp: &O,
        nlp: &mut Nlp,
        predictor: &mut Predictor,
        times: (f64, f64, f64),
        x: &[f64],
        u: &mut [f64],
    ) -> Result<SafetyInfo, Error> {
        check_len("input", u.len(), ocp.dims().nu)?;
        if let Some(index) = first_non_finite(u) {
            return Err(Error::NonFiniteInput {
                index,
                value: u[index],
            });
        }
        self.trial.copy_from_slice(u);
        project(ocp, &self.trial, u);
        let t = times.0;
        // The bounds that hold at the measured state.
        let probe = &mut self.probe;
        ocp.signals(t, &mut probe.w);
        ocp.inequalities(t, x, u, &probe.w, &mut probe.z);
        let mut any = false;
        // (Within the capacity allocated for NI: no allocation.)
        self.rows.specs.clear();
        self.rows
            .specs
            .extend_from_slice(nlp.inequalities().specs());
        for (i, spec) in self.rows.specs.iter().enumerate() {
            let hard = !matches!(spec.method, Method::Penalty { .. });
            for (side, slack) in slacks(spec, probe.z[i]).into_iter().enumerate() {
                let kept = slack.filter(|d| hard && *d > 0.0);
                self.rows.d0[2 * i + side] = kept.unwrap_or(f64::NAN);
                any |= kept.is_some();
            }
        }
        let mut out = SafetyInfo {
            moved: false,
            inside: true,
            predictions: 0,
        };
        if !any {
            return Ok(out);
        }
        let mut at = Probing {
            ocp,
            nlp,
            predictor,
            times,
            x,
        };
        let (mut best, inside) = probe.slacks(&mut at, u, &self.rows, &mut self.d1);
        out.predictions = 1;
        if inside {
            return Ok(out);
        }
        out.inside = false;
        // Gauss–Newton from the projected input; the least violating trial is kept, the
        // projected input itself included.
        let nu = ocp.dims().nu;
        let rows = self.rows.d0.len();
        self.trial.copy_from_slice(u);
        for _ in 0..ROUNDS {
            // The Jacobian at the trial, whose slacks `d1` holds, by forward differences.
            for k in 0..nu {
                let base = self.trial[k];
                let (lo, hi) = ocp.input_bounds(k);
                let mut h = 1e-7 * base.abs().max(1.0);
                if base + h > hi {
                    h = -h;
                }
                self.trial[k] = base + h;
                let ok = base + h >= lo && base + h <= hi;
                if ok {
                    let probe = &mut self.probe;
                    probe.slacks(&mut at, &self.trial, &self.rows, &mut self.perturbed);
                    out.predictions += 1;
                }
                self.trial[k] = base;
                for b in 0..rows {
                    let slope = (self.perturbed[b] - self.d1[b]) / h;
                    self.jac[b * nu + k] = if ok && slope.is_finite() { slope } else { 0.0 };
                }
            }
            // The least-norm move to the linearised targets within the box.
            for (b, r) in self.perturbed.iter_mut().enumerate() {
                *r = TARGET * self.rows.d0[b] - self.d1[b];
            }
            hildreth(
                ocp,
                &self.jac,
                &self.perturbed,
                &self.trial,
                &mut self.lambda,
                &mut self.delta,
            );
            for (v, d) in self.trial.iter_mut().zip(&self.delta) {
                *v += d;
            }
            self.delta.copy_from_slice(&self.trial);
            project(ocp, &self.delta, &mut self.trial);
            let probe = &mut self.probe;
            let (violation, inside) = probe.slacks(&mut at, &self.trial, &self.rows, &mut self.d1);
            out.predictions += 1;
            if violation < best || inside {
                best = violation;
                u.copy_from_slice(&self.trial);
                out.moved = true;
            }
            if inside {
                out.inside = true;
                break;
            }
            if !violation.is_finite() {
                break;
            }
        }
        Ok(out)
    }
}

/// Hildreth's method for the move δ of least norm with `jac`·δ ≥ `r` on the rows where `r` is
/// not NaN (NU values a row) and the input `u + δ` inside its box: dual coordinate ascent, one
/// multiplier per row (`lambda`: the rows', then per input its lower and upper box bound's).
/// Rows with no slope (a bound the input cannot reach within a sample) are left out. Where the
/// rows cannot all hold, the multipliers grow and δ is whatever the sweeps reached (the box
/// bounds it, and the caller keeps a trial only if it violates less).
fn hildreth<O: Ocp>(
    ocp: &O,
    jac: &[f64],
    r: &[f64],
    u: &[f64],
    lambda: &mut [f64],
    delta: &mut [f64],
) {
    let nu = ocp.dims().nu;
    let rows = r.len();
    lambda.fill(0.0);
    delta.fill(0.0);
    for _ in 0..SWEEPS {
        let mut moved = 0.0f64;
        for b in 0..rows {
            if r[b].is_nan() {
                continue;
            }
            let a = &jac[b * nu..(b + 1) * nu];
            let norm2 = dot(a, a);
            if norm2.is_nan() || norm2 <= 1e-300 {
                continue;
            }
            let next = (lambda[b] + (r[b] - dot(a, delta)) / norm2).max(0.0);
            let change = next - lambda[b];
            if change != 0.0 {
                axpy(change, a, delta);
                lambda[b] = next;
                moved = moved.max(change.abs() * math::sqrt(norm2));
            }
        }
        for k in 0..nu {
            let (lo, hi) = ocp.input_bounds(k);
            for (slot, sign, room) in [
                (rows + 2 * k, 1.0, lo - u[k]),
                (rows + 2 * k + 1, -1.0, u[k] - hi),
            ] {
                if !room.is_finite() {
                    continue;
                }
                // sign·δ_k ≥ room.
                let next = (lambda[slot] + room - sign * delta[k]).max(0.0);
                let change = next - lambda[slot];
                if change != 0.0 {
                    delta[k] += sign * change;
                    lambda[slot] = next;
                    moved = moved.max(change.abs());
                }
            }
        }
        let scale = delta.iter().fold(1.0f64, |m, d| m.max(d.abs()));
        if moved <= 1e-14 * scale {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Unstable;

    /// Two inputs, the first at most 0.2 (the dynamics are not read: Hildreth is given its rows).
    struct TwoInputs;

    impl Ocp for TwoInputs {
        const NX: usize = 1;
        const NU: usize = 2;
        fn f(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], xdot: &mut [f64]) {
            Unstable.f(t, x, &u[..1], w, xdot);
        }
        fn l_grad(&self, _: f64, _: &[f64], _: &[f64], _: &[f64], _: &mut [f64], _: &mut [f64]) {}
        fn phi_x(&self, _: f64, _: &[f64], _: &[f64], _: &mut [f64]) {}
        #[allow(clippy::too_many_arguments)]
        fn f_vjp(
            &self,
            _: f64,
            _: &[f64],
            _: &[f64],
            _: &[f64],
            _: &[f64],
            _: &mut [f64],
            _: &mut [f64],
        ) {
        }
        fn input_bounds(&self, k: usize) -> (f64, f64) {
            [(f64::NEG_INFINITY, 0.2), (f64::NEG_INFINITY, f64::INFINITY)][k]
        }
    }

    /// Hildreth's move for rows `jac`·δ ≥ `r` from u = 0.
    fn moved(jac: &[f64], r: &[f64]) -> [f64; 2] {
        let mut lambda = vec![0.0; r.len() + 4];
        let mut delta = [0.0; 2];
        hildreth(&TwoInputs, jac, r, &[0.0, 0.0], &mut lambda, &mut delta);
        delta
    }

    #[test]
    fn hildreth_finds_the_least_norm_move_inside_the_box() {
        let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() + (a[1] - b[1]).abs() < 1e-10;
        // δ₁ + δ₂ ≥ 0.2: the least-norm move is along the row, (0.1, 0.1), inside the box.
        let d = moved(&[1.0, 1.0], &[0.2]);
        assert!(close(d, [0.1, 0.1]), "{d:?}");
        // δ₁ + δ₂ ≥ 1: along the row, δ₁ = 0.5 would leave the box; the KKT point of
        // min ½|δ|² with δ₁ + δ₂ ≥ 1 and δ₁ ≤ 0.2 is (0.2, 0.8).
        let d = moved(&[1.0, 1.0], &[1.0]);
        assert!(close(d, [0.2, 0.8]), "{d:?}");
        // A row already held, a row left out (NaN) and one the inputs cannot move (no slope)
        // leave the input where it is.
        let d = moved(&[1.0, 1.0, 3.0, -1.0, 0.0, 0.0], &[-1.0, f64::NAN, 5.0]);
        assert_eq!(d, [0.0, 0.0]);
        // Two rows that cannot both hold: the move stays in the box.
        let d = moved(&[1.0, 0.0, -1.0, 0.0], &[1.0, 1.0]);
        assert!(d[0] <= 0.2 + 1e-12 && d[1] == 0.0, "{d:?}");
    }
}
