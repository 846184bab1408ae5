//! The continuation layer: the linear system F_U·U̇ = −ζF − F_x·ẋ − F_t, formed from the
//! residual alone by forward differences with step h.
//!
//! With `F = F(t, x, U)` and `F_1 = F(t + h, x + h·ẋ, U + h·U̇₀)` (U̇₀ the previous direction,
//! GMRES' warm start), the correction ΔU̇ = U̇ − U̇₀ solves
//!
//! ```text
//! A·ΔU̇ = b,   A·v ≈ (F(t + h, x + h·ẋ, U + h·U̇₀ + h·v) − F_1) / h,   b = −ζF − (F_1 − F) / h,
//! ```
//!
//! the Jacobian taken at U + h·U̇₀ rather than at U (the same to O(h·|U̇₀|), below the forward
//! differences' own error), so an update costs kmax + 2 residual evaluations.

use crate::error::Error;
use crate::gmres::LinearOperator;
use crate::nlp::{Nlp, Trajectory};
use crate::ocp::Ocp;
use crate::vector::advance;

/// `b = −ζF − (F_1 − F)/h`.
pub(crate) fn rhs(zeta: f64, h: f64, res: &[f64], res_shift: &[f64], b: &mut [f64]) {
    let inv_h = 1.0 / h;
    for ((bi, fi), f1i) in b.iter_mut().zip(res).zip(res_shift) {
        *bi = -zeta * fi - (f1i - fi) * inv_h;
    }
}

/// `A·v = (F(t_s, x_s, U_s + h·v) − F(t_s, x_s, U_s))/h` at the shifted time, state and
/// solution `U_s` (given as `u`, with its residual as `res_base`).
pub(crate) struct ForwardDifference<'a, O: Ocp> {
    pub(crate) ocp: &'a O,
    pub(crate) nlp: &'a mut Nlp,
    pub(crate) t: f64,
    pub(crate) dtau: f64,
    pub(crate) x: &'a [f64],
    pub(crate) u: &'a [f64],
    pub(crate) res_base: &'a [f64],
    pub(crate) u_trial: &'a mut [f64],
    pub(crate) h: f64,
}

impl<O: Ocp> LinearOperator for ForwardDifference<'_, O> {
    fn dim(&self) -> usize {
        self.u.len()
    }

    fn apply(&mut self, v: &[f64], y: &mut [f64]) -> Result<(), Error> {
        advance(self.u, v, self.h, self.u_trial);
        self.nlp.difference_quotient(
            self.ocp,
            self.t,
            self.dtau,
            self.x,
            self.u_trial,
            &mut Trajectory::Simulated,
            self.res_base,
            self.h,
            y,
        )
    }
}
