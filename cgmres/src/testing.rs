//! A model the unit tests share (compiled only for them).

use crate::model::ocp::Ocp;

/// ẋ = x + u, L = ½(x² + u²), φ = ½x²: unstable without control, and linear-quadratic, so that
/// single shooting's unknowns and multiple shooting's condensed ones are the same system, and
/// its discretised conditions can be written out by hand.
pub(crate) struct Unstable;

impl Ocp for Unstable {
    const NX: usize = 1;
    const NU: usize = 1;
    fn f(&self, _: f64, x: &[f64], u: &[f64], _: &[f64], xdot: &mut [f64]) {
        xdot[0] = x[0] + u[0];
    }
    fn l_grad(&self, _: f64, x: &[f64], u: &[f64], _: &[f64], ox: &mut [f64], ou: &mut [f64]) {
        ox[0] += x[0];
        ou[0] += u[0];
    }
    fn phi_x(&self, _: f64, x: &[f64], _: &[f64], out: &mut [f64]) {
        out[0] += x[0];
    }
    #[allow(clippy::too_many_arguments)]
    fn f_vjp(
        &self,
        _: f64,
        _: &[f64],
        _: &[f64],
        _: &[f64],
        v: &[f64],
        ox: &mut [f64],
        ou: &mut [f64],
    ) {
        ox[0] += v[0];
        ou[0] += v[0];
    }
}
