//! # cgmres-embedded: a C/GMRES controller without the standard library
//!
//! A `#![no_std]` library (with `alloc`) that holds the cart-pole swing-up of the reference
//! C/GMRES benchmark, written as math with `#[derive(Ocp)]`, and runs it with `cgmres` built
//! with `default-features = false`: the derived model, [`SingleShooting`], its zero-horizon
//! initialiser and `update`, as a controller on a microcontroller would. The solver allocates
//! when it is built and never after; elapsed times come from the clock the application sets
//! ([`Solver::set_clock`]; without one they are zero).
//!
//! ```
//! let mut controller = cgmres_embedded::Controller::new()?;
//! let x = [0.0; 4];
//! assert!(controller.start(0.0, &x)?.converged);
//! let u = controller.update(0.0, &x)?;
//! assert!(u.abs() <= 15.0);
//! # Ok::<(), cgmres::Error>(())
//! ```
//!
//! With the `staticlib` feature the crate also exports the controller as C functions and brings
//! what a static library without `std` needs of its own: a panic handler that halts and a heap
//! in a static buffer. `size.sh` in this crate's directory builds it that way, links it into a C
//! program that runs it and reports the code size (BENCHMARKS.md).
#![no_std]
#![warn(missing_docs)]

extern crate alloc;

#[cfg(feature = "staticlib")]
mod c_api;

use cgmres::{Error, Horizon, InitInfo, InitSettings, Ocp, Settings, SingleShooting, Solver};

/// The cart-pole swing-up of the reference C/GMRES benchmark, x = (y, θ, ẏ, θ̇), u = (force),
/// |u| ≤ 15 by a dummy input, written as math with `#[derive(Ocp)]`.
#[derive(Ocp, Clone, Debug)]
#[ocp(states(y, th, dy, dth), inputs(force))]
#[ocp(
    let s = th.sin(),
    let c = th.cos(),
    let d = m_c + m_p * s * s,
    dynamics(
        y = dy,
        th = dth,
        dy = (force + m_p * s * (l * dth.powi(2) + g * c)) / d,
        dth = (-force * c - m_p * l * dth.powi(2) * c * s - (m_c + m_p) * g * s) / (l * d),
    ),
    stage_cost = 0.5 * (q[0] * (y - x_ref[0]).powi(2) + q[1] * (th - x_ref[1]).powi(2)
        + q[2] * (dy - x_ref[2]).powi(2) + q[3] * (dth - x_ref[3]).powi(2)) + 0.5 * r * force.powi(2),
    terminal_cost = 0.5 * (q_t[0] * (y - x_ref[0]).powi(2) + q_t[1] * (th - x_ref[1]).powi(2)
        + q_t[2] * (dy - x_ref[2]).powi(2) + q_t[3] * (dth - x_ref[3]).powi(2)),
    inequality(force, lower = -u_max, upper = u_max, dummy = dummy_weight),
)]
// The fields are the parameters named in the benchmark's text.
#[allow(missing_docs)]
pub struct CartPole {
    pub m_c: f64,
    pub m_p: f64,
    pub l: f64,
    pub g: f64,
    pub q: [f64; 4],
    pub q_t: [f64; 4],
    pub r: f64,
    pub x_ref: [f64; 4],
    pub u_max: f64,
    pub dummy_weight: f64,
}

impl CartPole {
    /// The reference benchmark's parameters.
    pub fn new() -> Self {
        CartPole {
            m_c: 2.0,
            m_p: 0.2,
            l: 0.5,
            g: 9.80665,
            q: [2.5, 10.0, 0.01, 0.01],
            q_t: [2.5, 10.0, 0.01, 0.01],
            r: 1.0,
            x_ref: [0.0, core::f64::consts::PI, 0.0, 0.0],
            u_max: 15.0,
            dummy_weight: 0.1,
        }
    }
}

impl Default for CartPole {
    fn default() -> Self {
        Self::new()
    }
}

/// The reference benchmark's single-shooting settings: Δt = 1 ms, ζ = 1000, T growing to 2 s,
/// N = 100, kmax = 10, h = 1e-6, and the reference implementation's algorithm (Euler
/// prediction, no recovery).
pub fn settings() -> Settings {
    Settings {
        sampling_time: 1e-3,
        zeta: Some(1000.0),
        fd_step: 1e-6,
        kmax: 10,
        stages: 100,
        horizon: Horizon::growing(2.0, 1.0),
        ..Settings::plain()
    }
}

/// The cart-pole controller: built once, started at the initial state, then updated at every
/// sample with the measured state.
#[derive(Debug, Clone)]
pub struct Controller {
    solver: SingleShooting<CartPole>,
}

impl Controller {
    /// The controller with the benchmark's parameters and [`settings`] (allocates here, and
    /// nowhere after).
    pub fn new() -> Result<Self, Error> {
        Ok(Controller {
            solver: SingleShooting::new(CartPole::new(), settings())?,
        })
    }

    /// Starts at time `t` and state `x` from the zero-horizon solution with a force guess of
    /// 0.01 N.
    pub fn start(&mut self, t: f64, x: &[f64; 4]) -> Result<InitInfo, Error> {
        self.solver
            .init_zero_horizon(t, x, &[0.01], &InitSettings::default())
    }

    /// One update at time `t` and measured state `x`; returns the force to apply (the first
    /// input, projected onto |u| ≤ 15). On `Err` the controller keeps its solution and the next
    /// update may go on.
    pub fn update(&mut self, t: f64, x: &[f64; 4]) -> Result<f64, Error> {
        self.solver.update(t, x)?;
        Ok(self.solver.projected_input()[0])
    }

    /// The solver, for its diagnostics.
    pub fn solver(&self) -> &SingleShooting<CartPole> {
        &self.solver
    }

    /// The solver, to set its clock or change the problem's parameters.
    pub fn solver_mut(&mut self) -> &mut SingleShooting<CartPole> {
        &mut self.solver
    }
}
