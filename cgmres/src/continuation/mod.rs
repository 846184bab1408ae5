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
//!
//! The same linear model predicts the optimality error after the update for free: with
//! r = b − A·ΔU̇ the GMRES residual, (F_1 − F)/h + A·ΔU̇ = −ζF − r, so the full step gives
//!
//! ```text
//! F(t + Δt, x + Δt·ẋ, U + Δt·U̇) ≈ F + Δt·(−ζF − r) = (1 − ζΔt)·F − Δt·r
//! ```
//!
//! to first order in Δt ([`estimated_error`]). It leaves out the O(Δt²) curvature of F along the
//! step and the forward differences' error, which a measured error includes.

pub(crate) mod precondition;
pub(crate) mod prediction;

use crate::error::Error;
use crate::linalg::gmres::{LinearOperator, MatrixFreeGmres};
use crate::linalg::vector::{advance, avx_kernel};
use crate::math;
use crate::model::ocp::Ocp;
use crate::nlp::{Nlp, Trajectory};

/// Within this of ζΔt = 1 the linear model's estimate is not given: its (1 − ζΔt)·F term
/// vanishes and what is left, Δt·‖r‖, leaves out the O(Δt²) curvature that is then most of the
/// error after (on the cart-pole's swing-up in single shooting the estimate's median ratio to
/// the measured error was 0.001, no update within 2×; `tests/estimate.rs`).
pub(crate) const ESTIMATE_BAND: f64 = 0.05;

/// The continuation's linear model of ‖F‖ after a full step, √(‖(1 − ζΔt)·F_r − Δt·r‖² +
/// (1 − ζΔt)²·rest²): F_r the rows GMRES solved for (`f`, in the order of `r`, their GMRES
/// residual), `rest()` the norm of the remaining rows of the error the update started from (the
/// multiple-shooting defects and closed-form rows, which the continuation makes decay exactly at
/// ζ). `r` is overwritten as scratch. `None` within [`ESTIMATE_BAND`] of ζΔt = 1, where the
/// model is only a floor.
pub(crate) fn estimated_error(
    zeta: f64,
    dt: f64,
    gmres: &MatrixFreeGmres,
    f: impl Iterator<Item = f64>,
    rest: impl FnOnce() -> f64,
    r: &mut [f64],
) -> Option<f64> {
    let decay = 1.0 - zeta * dt;
    if decay.abs() <= ESTIMATE_BAND {
        return None;
    }
    gmres.residual(r);
    let sq: f64 = r
        .iter()
        .zip(f)
        .map(|(ri, fi)| {
            let e = decay * fi - dt * ri;
            e * e
        })
        .sum();
    let rest = rest();
    Some(math::sqrt(sq + decay * decay * rest * rest))
}

avx_kernel! {
    /// `b = −ζF − (F_1 − F)/h`.
    pub(crate) fn rhs / rhs_portable(zeta: f64, h: f64, res: &[f64], res_shift: &[f64], b: &mut [f64]) {
        let inv_h = 1.0 / h;
        for ((bi, fi), f1i) in b.iter_mut().zip(res).zip(res_shift) {
            *bi = -zeta * fi - (f1i - fi) * inv_h;
        }
    }
}

/// Re-predicts the state a residual is taken at from a trial's inputs: `(nlp, u, x)` writes
/// into `x` the state the plant reaches holding `u`'s first inputs.
pub(crate) type Predict<'a> = &'a mut dyn FnMut(&mut Nlp, &[f64], &mut [f64]) -> Result<(), Error>;

/// Where F is evaluated: at the time and stage length (t, Δτ) and the state `x`, or, with
/// `predict`, at the state it writes into its buffer from each trial's first inputs (the
/// corrector at the next sample, where the plant's state depends on the input it is given).
pub(crate) struct At<'a> {
    pub(crate) t: f64,
    pub(crate) dtau: f64,
    pub(crate) x: &'a [f64],
    pub(crate) predict: Option<(Predict<'a>, &'a mut [f64])>,
}

impl<'a> At<'a> {
    /// At (t, Δτ, x).
    pub(crate) fn fixed(t: f64, dtau: f64, x: &'a [f64]) -> Self {
        At {
            t,
            dtau,
            x,
            predict: None,
        }
    }

    /// The state of the last evaluation.
    pub(crate) fn state(&self) -> &[f64] {
        match &self.predict {
            Some((_, x)) => x,
            None => self.x,
        }
    }

    /// The state for `u`: predicted from its first inputs where `predict` says so.
    fn state_for(&mut self, nlp: &mut Nlp, u: &[f64]) -> Result<&[f64], Error> {
        match &mut self.predict {
            Some((predict, x)) => {
                predict(nlp, u, x)?;
                Ok(x)
            }
            None => Ok(self.x),
        }
    }

    /// F at `u` into `out`.
    pub(crate) fn residual<O: Ocp>(
        &mut self,
        ocp: &O,
        nlp: &mut Nlp,
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), Error> {
        let (t, dtau) = (self.t, self.dtau);
        let x = self.state_for(nlp, u)?;
        nlp.residual(ocp, t, dtau, x, u, out)
    }
}

/// The forward-difference operator `A·v = (F(U + h·v) − F(U))/h` of F at `at` (U given as `u`,
/// F(U) as `res_base`), or `A·P⁻¹·v` with the dummy rows' right preconditioner P where `blocks`
/// is given: the continuation's at the shifted point (t + h, x + h·ẋ, U + h·U̇₀), and Newton's
/// at a fixed one in recovery, the corrector and the initialisers.
pub(crate) struct ForwardDifference<'a, 'b, O: Ocp> {
    pub(crate) ocp: &'a O,
    pub(crate) nlp: &'a mut Nlp,
    pub(crate) at: &'a mut At<'b>,
    pub(crate) u: &'a [f64],
    pub(crate) res_base: &'a [f64],
    pub(crate) u_trial: &'a mut [f64],
    pub(crate) h: f64,
    pub(crate) blocks: Option<&'a mut crate::continuation::precondition::DummyBlocks>,
}

impl<O: Ocp> LinearOperator for ForwardDifference<'_, '_, O> {
    fn dim(&self) -> usize {
        self.u.len()
    }

    fn apply(&mut self, v: &[f64], y: &mut [f64]) -> Result<(), Error> {
        if let Some(p) = self.blocks.as_deref_mut() {
            p.step(self.u, v, self.h, self.u_trial);
        } else {
            advance(self.u, v, self.h, self.u_trial);
        }
        let (t, dtau) = (self.at.t, self.at.dtau);
        let x = self.at.state_for(self.nlp, self.u_trial)?;
        self.nlp.difference_quotient(
            self.ocp,
            t,
            dtau,
            x,
            self.u_trial,
            &mut Trajectory::Simulated,
            self.res_base,
            self.h,
            None,
            y,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The right-hand side against its formula, on either path (AVX where the CPU has it).
    #[test]
    fn the_right_hand_side_is_its_formula() {
        let n = 37;
        let res: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
        let shift: Vec<f64> = res.iter().map(|f| f + 1e-9 * (f * 3.0).cos()).collect();
        let (zeta, h) = (1000.0, 1e-8);
        let exact: Vec<f64> = res
            .iter()
            .zip(&shift)
            .map(|(f, f1)| -zeta * f - (f1 - f) * (1.0 / h))
            .collect();
        let (mut b, mut b_portable) = (vec![0.0; n], vec![0.0; n]);
        rhs(zeta, h, &res, &shift, &mut b);
        rhs_portable(zeta, h, &res, &shift, &mut b_portable);
        assert_eq!(b, exact);
        assert_eq!(b_portable, exact);
    }
}
