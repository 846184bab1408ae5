//! Problems and helpers the tests share: a deterministic generator and a nonlinear problem
//! with every feature.

use cgmres::{Inequality, Method};

use crate::dual::{Model, Scalar};

/// A deterministic generator of uniform numbers in [lo, hi).
pub struct Lcg(pub u64);

impl Lcg {
    /// A uniform number in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A nonlinear problem with every feature: signals, an equality constraint, a dummy-method box
/// on an input and a barrier on a state combination.
#[derive(Debug, Clone)]
pub struct Rich {
    /// The weight of the input box (a dummy penalty, or a barrier weight).
    pub dummy_weight: f64,
    /// The weight of the state bound (a barrier weight, or the semi-smooth ε).
    pub barrier_weight: f64,
    /// The first signal is NaN after this time.
    pub nan_signal_after: f64,
    /// Impose the input box by a barrier instead of a dummy input.
    pub box_by_barrier: bool,
    /// Impose the state bound by the semi-smooth method instead of a barrier.
    pub state_bound_semismooth: bool,
}

impl Default for Rich {
    fn default() -> Self {
        Rich {
            dummy_weight: 0.05,
            barrier_weight: 1e-2,
            nan_signal_after: f64::INFINITY,
            box_by_barrier: false,
            state_bound_semismooth: false,
        }
    }
}

impl Model for Rich {
    const NX: usize = 3;
    const NU: usize = 2;
    const NC: usize = 1;
    const NI: usize = 2;
    const NW: usize = 2;

    fn signals(&self, t: f64, w: &mut [f64]) {
        w[0] = if t > self.nan_signal_after {
            f64::NAN
        } else {
            1.0 + 0.5 * (2.0 * t).sin()
        };
        w[1] = 0.3 * t.cos();
    }
    fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], w: &[f64], dx: &mut [S]) {
        dx[0] = x[1] + S::from(w[0]) * u[0];
        dx[1] = -x[0].sin() + x[2] * u[1];
        dx[2] = -x[2] + x[1].cos() * u[0] + S::from(w[1]);
    }
    fn l<S: Scalar>(&self, t: f64, x: &[S], u: &[S], _w: &[f64]) -> S {
        let half = S::from(0.5);
        half * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
            + half * S::from(1.0 + 0.1 * t.sin()) * (u[0] * u[0] + u[1] * u[1])
            + x[0] * x[1] * u[1]
    }
    fn phi<S: Scalar>(&self, _t: f64, x: &[S], _w: &[f64]) -> S {
        x[0] * x[0] + S::from(0.5) * x[1] * x[1] + x[2].exp()
    }
    fn c<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], w: &[f64], c: &mut [S]) {
        c[0] = u[0] - u[1] * x[0] - S::from(0.01 * w[0]);
    }
    fn z<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], z: &mut [S]) {
        z[0] = u[1];
        z[1] = x[0] + x[1] + S::from(3.0);
    }
    fn inequality(&self, i: usize) -> Option<Inequality> {
        match i {
            0 if self.box_by_barrier => Some(Inequality::new(
                -2.0,
                2.0,
                Method::Barrier {
                    weight: self.dummy_weight,
                },
            )),
            0 => Some(Inequality::new(
                -2.0,
                2.0,
                Method::Dummy {
                    weight: self.dummy_weight,
                },
            )),
            1 if self.state_bound_semismooth => Some(Inequality::at_least(
                0.0,
                Method::SemiSmooth {
                    weight: self.barrier_weight,
                },
            )),
            1 => Some(Inequality::at_least(
                0.0,
                Method::Barrier {
                    weight: self.barrier_weight,
                },
            )),
            _ => None,
        }
    }
}

/// The cart-pole swing-up of the reference C/GMRES benchmark, x = (y, θ, ẏ, θ̇), u = (force),
/// |u| ≤ 15 by a dummy input, written as math with `#[derive(Ocp)]`: the no-std crate's model.
pub use cgmres_embedded::CartPole;
