//! The prediction of the next measured state: ẋ, the model's mean rate over one sample, from the
//! measured state and the input the plant is assumed to hold (see [`Prediction`]).

use alloc::{vec, vec::Vec};

use crate::error::Error;
use crate::model::ocp::{project, Dims, Ocp};
use crate::nlp::Nlp;
use crate::settings::{HeldInput, Integrator, Prediction};

/// RK4's nodes: (time as a fraction of the step, weight of the rate, where the next node's
/// point lies along this rate as a fraction of the step).
const RK4_NODES: [(f64, f64, f64); 4] = [
    (0.0, 1.0, 0.5),
    (0.5, 2.0, 0.5),
    (0.5, 2.0, 1.0),
    (1.0, 1.0, 0.0),
];

/// The predictor's settings and work buffers, allocated once.
#[derive(Debug, Clone)]
pub(crate) struct Predictor {
    /// The prediction in effect (`Integrator::Auto` resolved).
    prediction: Prediction,
    /// Whether the settings left the integrator to the initialiser (`Integrator::Auto`).
    auto: bool,
    /// [`HeldInput::Updated`]: the first inputs shifted by Δt·u̇₀, then projected (NU each;
    /// empty otherwise).
    shifted: Vec<f64>,
    /// The input held, projected (NU).
    held: Vec<f64>,
    work: Rk4Work,
}

/// RK4's buffers: a sub-step's start, its stage point, a stage's rate, the weighted sum of the
/// rates (NX each), the signals (NW); empty for Euler.
#[derive(Debug, Clone)]
struct Rk4Work {
    start: Vec<f64>,
    point: Vec<f64>,
    rate: Vec<f64>,
    sum: Vec<f64>,
    w: Vec<f64>,
}

impl Predictor {
    pub(crate) fn new(dims: Dims, prediction: Prediction) -> Self {
        let auto = prediction.integrator == Integrator::Auto;
        let prediction = Prediction {
            integrator: match prediction.integrator {
                Integrator::Auto => Integrator::Rk4 { substeps: 1 },
                other => other,
            },
            ..prediction
        };
        let (nx, nw) = match prediction.integrator {
            Integrator::Euler | Integrator::Auto => (0, 0),
            Integrator::Rk4 { .. } => (dims.nx, dims.nw),
        };
        let nu = match prediction.input {
            HeldInput::Current => 0,
            HeldInput::Updated => dims.nu,
        };
        Predictor {
            prediction,
            auto,
            shifted: vec![0.0; nu],
            held: vec![0.0; dims.nu],
            work: Rk4Work {
                start: vec![0.0; nx],
                point: vec![0.0; nx],
                rate: vec![0.0; nx],
                sum: vec![0.0; nx],
                w: vec![0.0; nw],
            },
        }
    }

    /// Where the integrator was left to the initialiser ([`Integrator::Auto`]), RK4 with
    /// `substeps` from now on.
    pub(crate) fn choose(&mut self, substeps: usize) {
        if self.auto {
            self.prediction.integrator = Integrator::Rk4 { substeps };
        }
    }

    /// Writes into `xdot` the model's mean rate over the sample `dt` from (t, x) under the held
    /// input, so that x + dt·ẋ is the predicted next state, and checks that it is finite. `u` and
    /// `udot` are the solution and its direction (their first NU values are read); `dtau` is the
    /// stage length of the grid at t, whose signals Euler reads.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn rate<O: Ocp>(
        &mut self,
        ocp: &O,
        nlp: &mut Nlp,
        t: f64,
        dtau: f64,
        dt: f64,
        x: &[f64],
        u: &[f64],
        udot: &[f64],
        xdot: &mut [f64],
    ) -> Result<(), Error> {
        let held: &[f64] = match self.prediction.input {
            HeldInput::Current => &u[..ocp.dims().nu],
            HeldInput::Updated => {
                for ((s, ui), di) in self.shifted.iter_mut().zip(u).zip(udot) {
                    *s = ui + dt * di;
                }
                project(ocp, &self.shifted, &mut self.held);
                &self.held
            }
        };
        let integrator = self.prediction.integrator;
        self.work
            .integrate(integrator, ocp, nlp, (t, dtau, dt), x, held, xdot)
    }

    /// [`rate`](Self::rate) with the plant holding `first` (NU values), projected onto the input
    /// boxes: the state the next sample's solution is used at, for a solution whose first inputs
    /// are `first` (with [`HeldInput::Updated`]; the corrector re-predicts with it).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn rate_holding<O: Ocp>(
        &mut self,
        ocp: &O,
        nlp: &mut Nlp,
        t: f64,
        dtau: f64,
        dt: f64,
        x: &[f64],
        first: &[f64],
        xdot: &mut [f64],
    ) -> Result<(), Error> {
        project(ocp, first, &mut self.held);
        let integrator = self.prediction.integrator;
        self.work
            .integrate(integrator, ocp, nlp, (t, dtau, dt), x, &self.held, xdot)
    }
}

impl Rk4Work {
    /// The model's mean rate over `dt` from (t, x) holding `held`, into `xdot`, checked finite.
    #[allow(clippy::too_many_arguments)]
    fn integrate<O: Ocp>(
        &mut self,
        integrator: Integrator,
        ocp: &O,
        nlp: &mut Nlp,
        (t, dtau, dt): (f64, f64, f64),
        x: &[f64],
        held: &[f64],
        xdot: &mut [f64],
    ) -> Result<(), Error> {
        let Rk4Work {
            start,
            point,
            rate,
            sum,
            w,
        } = self;
        match integrator {
            Integrator::Euler | Integrator::Auto => {
                let w = nlp.signals().now(ocp, t, dtau)?;
                ocp.f(t, x, held, w, xdot);
            }
            Integrator::Rk4 { substeps } => {
                let m = substeps.max(1);
                let h = dt / m as f64;
                xdot.fill(0.0);
                for j in 0..m {
                    let t0 = t + j as f64 * h;
                    // The sub-step starts at x + dt·ẋ, ẋ summed over the sub-steps before.
                    for ((s, xi), d) in start.iter_mut().zip(x).zip(xdot.iter()) {
                        *s = xi + dt * d;
                    }
                    point.copy_from_slice(start);
                    sum.fill(0.0);
                    for (c, weight, next) in RK4_NODES {
                        let tn = t0 + c * h;
                        ocp.signals(tn, w);
                        ocp.f(tn, point, held, w, rate);
                        for (((a, p), s), k) in sum
                            .iter_mut()
                            .zip(point.iter_mut())
                            .zip(start.iter())
                            .zip(rate.iter())
                        {
                            *a += weight * k;
                            *p = s + next * h * k;
                        }
                    }
                    for (d, a) in xdot.iter_mut().zip(sum.iter()) {
                        *d += a / (6.0 * m as f64);
                    }
                }
            }
        }
        match xdot.iter().position(|v| !v.is_finite()) {
            Some(index) => Err(Error::NonFiniteState {
                index,
                value: xdot[index],
            }),
            None => Ok(()),
        }
    }
}
