//! Whether the stage discretisation is stable for the model: checked where an initialiser
//! starts, with the Jacobian of f at the initial state and input.
//!
//! Explicit Euler over a stage of length τ maps a mode of f's Jacobian with eigenvalue λ by
//! 1 + τλ, which exceeds 1 in modulus for every undamped oscillation and for any mode with
//! |τλ| large: a chain of masses with ~20 rad/s modes over 30 ms stages grows by 1.17 a stage,
//! 2e3 over 50 stages, where the model itself neither grows nor decays, and the residual the
//! solver drives to zero is then that of a divergent rollout (on such a chain ‖F‖ reached 4e9
//! and every update from 0.22 s on failed). The check compares the growth over the whole horizon
//! of the solver's stage map with that of the model's own flow (RK4 over steps short against
//! the Jacobian's norm), both as ‖M^N‖ in the Frobenius norm by repeated squaring: NX + 1
//! evaluations of f and O(NX³·log N) arithmetic, once per initialisation.

use alloc::{vec, vec::Vec};

use crate::math;
use crate::model::ocp::Ocp;
use crate::settings::Integrator;

/// How many times more than the model's own flow the stage discretisation may amplify a mode
/// over the horizon (and at least how much in all) before an initialiser refuses it.
pub(crate) const MARGIN: f64 = 10.0;

/// The reference flow's RK4 step is at most this over the Jacobian's Frobenius norm.
const REFERENCE_STEP: f64 = 0.25;

/// The growth over the horizon, as natural logarithms of ‖M^N‖_F.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Growth {
    /// Of the solver's stage map.
    pub(crate) discretised: f64,
    /// Of the model's own flow.
    pub(crate) model: f64,
}

impl Growth {
    /// Whether the discretisation amplifies beyond [`MARGIN`] times the model.
    pub(crate) fn unstable(&self) -> bool {
        let margin = math::ln(MARGIN);
        self.discretised > self.model + margin && self.discretised > margin
    }
}

/// `out = x·y` for n×n matrices, row-major.
fn product(n: usize, x: &[f64], y: &[f64], out: &mut [f64]) {
    for i in 0..n {
        let row = &mut out[i * n..(i + 1) * n];
        row.fill(0.0);
        for k in 0..n {
            let xik = x[i * n + k];
            if xik != 0.0 {
                for (o, ykj) in row.iter_mut().zip(&y[k * n..(k + 1) * n]) {
                    *o += xik * ykj;
                }
            }
        }
    }
}

/// The RK4 map over one step h of ẋ = A·x: I + hA + (hA)²/2 + (hA)³/6 + (hA)⁴/24, by Horner
/// (I + hA·(I + hA/2·(I + hA/3·(I + hA/4)))), into `out`.
fn rk4_map(n: usize, a: &[f64], h: f64, out: &mut [f64]) {
    let mut scaled = vec![0.0; n * n];
    let mut next = vec![0.0; n * n];
    out.fill(0.0);
    for i in 0..n {
        out[i * n + i] = 1.0;
    }
    for c in [4.0, 3.0, 2.0, 1.0] {
        for (sv, av) in scaled.iter_mut().zip(a) {
            *sv = h / c * av;
        }
        product(n, &scaled, out, &mut next);
        for i in 0..n {
            next[i * n + i] += 1.0;
        }
        out.copy_from_slice(&next);
    }
}

/// ln‖m^p‖_F for an n×n matrix, by repeated squaring, renormalised at every product.
fn log_power(n: usize, m: &[f64], mut p: usize) -> f64 {
    let mut result = vec![0.0; n * n];
    for i in 0..n {
        result[i * n + i] = 1.0;
    }
    let (mut base, mut tmp) = (m.to_vec(), vec![0.0; n * n]);
    let (mut log_result, mut log_base) = (0.0, 0.0);
    normalise(&mut base, &mut log_base);
    while p > 0 {
        if p & 1 == 1 {
            product(n, &result, &base, &mut tmp);
            core::mem::swap(&mut result, &mut tmp);
            log_result += log_base;
            normalise(&mut result, &mut log_result);
        }
        p >>= 1;
        if p > 0 {
            product(n, &base, &base, &mut tmp);
            core::mem::swap(&mut base, &mut tmp);
            log_base *= 2.0;
            normalise(&mut base, &mut log_base);
        }
    }
    log_result + math::ln(frobenius(&result))
}

fn frobenius(m: &[f64]) -> f64 {
    math::sqrt(m.iter().map(|v| v * v).sum())
}

/// Divides `m` by its norm and adds the norm's logarithm to `log` (a zero matrix stays).
fn normalise(m: &mut [f64], log: &mut f64) {
    let norm = frobenius(m);
    if norm > 0.0 && norm.is_finite() {
        for v in m.iter_mut() {
            *v /= norm;
        }
        *log += math::ln(norm);
    }
}

/// f's Jacobian ∂f/∂x at (t, x, u) by forward differences, row-major (NX + 1 evaluations of f,
/// once per initialisation; every check below reads it); `None` where it is not finite.
pub(crate) fn jacobian<O: Ocp>(ocp: &O, (t, x, u): (f64, &[f64], &[f64])) -> Option<Vec<f64>> {
    let n = ocp.dims().nx;
    let mut w = vec![0.0; ocp.dims().nw];
    ocp.signals(t, &mut w);
    let (mut f0, mut f1, mut xt) = (vec![0.0; n], vec![0.0; n], x.to_vec());
    ocp.f(t, x, u, &w, &mut f0);
    let mut a = vec![0.0; n * n];
    for j in 0..n {
        let h = 1e-7 * x[j].abs().max(1.0);
        xt[j] = x[j] + h;
        f1.fill(0.0);
        ocp.f(t, &xt, u, &w, &mut f1);
        xt[j] = x[j];
        for i in 0..n {
            a[i * n + j] = (f1[i] - f0[i]) / h;
        }
    }
    a.iter().all(|v| v.is_finite()).then_some(a)
}

/// The most RK4 sub-steps the prediction over one sample takes.
const MOST_PREDICTION_SUBSTEPS: usize = 64;

/// The RK4 sub-steps of the prediction over the sample `dt` ([`Integrator::Auto`] as the
/// prediction integrator): the fewest m for which dt/m·ρ ≤ 1, ρ the bound
/// [`spectral_radius_bound`] gives for the n×n Jacobian `a`, so that every mode of the
/// linearised model is integrated accurately (RK4's map differs from e^z by less than 1e-2 for
/// |z| ≤ 1), at most [`MOST_PREDICTION_SUBSTEPS`].
pub(crate) fn prediction_substeps(a: &[f64], n: usize, dt: f64) -> usize {
    let reach = dt * spectral_radius_bound(n, a);
    (1..MOST_PREDICTION_SUBSTEPS)
        .find(|&m| reach <= m as f64)
        .unwrap_or(MOST_PREDICTION_SUBSTEPS)
}

/// An upper bound of the spectral radius of the n×n matrix `a`: the least of ‖a^p‖_F^(1/p) for
/// p = 1, 2, 4, … 64 (each bounds it, and they approach it as p grows: ‖a‖_F alone is about ω²
/// for an oscillator of ω rad/s, whose radius is ω).
fn spectral_radius_bound(n: usize, a: &[f64]) -> f64 {
    let (mut base, mut tmp) = (a.to_vec(), vec![0.0; n * n]);
    let (mut log_base, mut best) = (0.0, f64::INFINITY);
    for k in 0..7 {
        // ‖a^p‖_F = e^log_base · ‖base‖_F, and ‖base‖_F = 1 once normalised (or 0).
        normalise(&mut base, &mut log_base);
        if frobenius(&base) == 0.0 {
            return 0.0;
        }
        best = best.min(math::exp(log_base / f64::from(1u32 << k)));
        product(n, &base, &base, &mut tmp);
        core::mem::swap(&mut base, &mut tmp);
        log_base *= 2.0;
    }
    best
}

/// The growth over `stages` stages of length `tau` of `integrator`'s stage map and of the
/// model's flow, linearised with the n×n Jacobian `a`.
pub(crate) fn growth(
    a: &[f64],
    n: usize,
    (integrator, tau, stages): (Integrator, f64, usize),
) -> Growth {
    let norm = frobenius(a);
    let mut map = vec![0.0; n * n];
    let discretised = match integrator.resolved() {
        Integrator::Euler | Integrator::Auto => {
            for (m, av) in map.iter_mut().zip(a) {
                *m = tau * av;
            }
            for i in 0..n {
                map[i * n + i] += 1.0;
            }
            log_power(n, &map, stages)
        }
        Integrator::Rk4 { substeps } => {
            rk4_map(n, a, tau / substeps as f64, &mut map);
            log_power(n, &map, stages.saturating_mul(substeps))
        }
    };
    // (The cast truncates; one more step rounds up. At most 2^20 steps a stage.)
    let fine = ((tau * norm / REFERENCE_STEP) as usize).min(1 << 20) + 1;
    rk4_map(n, a, tau / fine as f64, &mut map);
    let model = log_power(n, &map, stages.saturating_mul(fine));
    Growth { discretised, model }
}

/// The fewest RK4 sub-steps (of 1, 2, 4, … 64) whose stage map is stable by [`Growth`]'s
/// measure, if any.
pub(crate) fn stable_rk4(a: &[f64], n: usize, (tau, stages): (f64, usize)) -> Option<usize> {
    (0..7)
        .map(|k| 1usize << k)
        .find(|&substeps| !growth(a, n, (Integrator::Rk4 { substeps }, tau, stages)).unstable())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_radius_bound_is_close_above_the_radius() {
        // An oscillator of 300 rad/s, lightly damped: |λ|² = det A = ω².
        let (w, c) = (300.0f64, 10.0);
        let a = [0.0, 1.0, -w * w, -c];
        let bound = spectral_radius_bound(2, &a);
        assert!(frobenius(&a) > 250.0 * w, "‖A‖_F alone is far off");
        assert!(bound >= w * (1.0 - 1e-12) && bound < 1.2 * w, "{bound}");
        // A diagonal matrix: the bound tends to its largest modulus.
        let d = [-3.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0];
        let bound = spectral_radius_bound(3, &d);
        assert!((3.0 - 1e-12..3.1).contains(&bound), "{bound}");
        // A nilpotent one.
        assert_eq!(spectral_radius_bound(2, &[0.0, 1.0, 0.0, 0.0]), 0.0);
    }
}
