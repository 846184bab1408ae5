//! The pendubot: a double pendulum actuated at the shoulder, swung up to both links upright;
//! written with `#[derive(Ocp)]`.
//!
//! θ₁ is the first link's angle from hanging down, θ₂ the second link's angle relative to the
//! first; x = [θ₁, θ₂, θ̇₁, θ̇₂] and upright is [π, 0, 0, 0]. With q = (θ₁, θ₂), the Lagrangian
//! gives M(q)·q̈ + c(q, q̇) + G(q) = (u, 0):
//!
//! ```text
//! M₁₁ = m₁d₁² + J₁ + m₂(l₁² + d₂² + 2l₁d₂·cos θ₂) + J₂,  M₁₂ = m₂(d₂² + l₁d₂·cos θ₂) + J₂,  M₂₂ = m₂d₂² + J₂
//! c = (−h·θ̇₂(2θ̇₁ + θ̇₂), h·θ̇₁²),  h = m₂l₁d₂·sin θ₂
//! G = (m₁gd₁·sin θ₁ + m₂g(l₁·sin θ₁ + d₂·sin(θ₁ + θ₂)), m₂gd₂·sin(θ₁ + θ₂))
//! ```
//!
//! d the distances of the centres of mass from the joints, J the inertias about them. The energy
//! E = ½q̇ᵀMq̇ − m₁gd₁·cos θ₁ − m₂g(l₁·cos θ₁ + d₂·cos(θ₁ + θ₂)) changes at the rate u·θ̇₁
//! ([`Pendubot::energy`]; `tests/pendubot.rs` checks it).

use cgmres::{Horizon, Ocp, Settings};

/// The pendubot swing-up.
#[derive(Ocp, Debug, Clone)]
#[ocp(states(th1, th2, dth1, dth2), inputs(u))]
#[ocp(
    let c2 = th2.cos(),
    let m11 = m1 * d1 * d1 + j1 + m2 * (l1 * l1 + d2 * d2 + 2.0 * l1 * d2 * c2) + j2,
    let m12 = m2 * (d2 * d2 + l1 * d2 * c2) + j2,
    let m22 = m2 * d2 * d2 + j2,
    let hh = m2 * l1 * d2 * th2.sin(),
    let s12 = (th1 + th2).sin(),
    let r1 = u + hh * dth2 * (2.0 * dth1 + dth2) - (m1 * d1 + m2 * l1) * g * th1.sin() - m2 * g * d2 * s12,
    let r2 = -hh * dth1 * dth1 - m2 * g * d2 * s12,
    let det = m11 * m22 - m12 * m12,
    dynamics(
        th1 = dth1,
        th2 = dth2,
        dth1 = (m22 * r1 - m12 * r2) / det,
        dth2 = (m11 * r2 - m12 * r1) / det,
    ),
    stage_cost = 0.5 * (q[0] * (th1 - f64::consts::PI).powi(2) + q[1] * th2.powi(2)
        + q[2] * dth1.powi(2) + q[3] * dth2.powi(2)) + 0.5 * r * u.powi(2),
    terminal_cost = 0.5 * (q_t[0] * (th1 - f64::consts::PI).powi(2) + q_t[1] * th2.powi(2)
        + q_t[2] * dth1.powi(2) + q_t[3] * dth2.powi(2)),
    inequality(u, lower = -u_max, upper = u_max, dummy = 0.1),
)]
// The fields are the parameters named in the module's text.
#[allow(missing_docs)]
pub struct Pendubot {
    pub m1: f64,
    pub m2: f64,
    pub l1: f64,
    pub d1: f64,
    pub d2: f64,
    pub j1: f64,
    pub j2: f64,
    pub g: f64,
    pub q: [f64; 4],
    pub q_t: [f64; 4],
    pub r: f64,
    pub u_max: f64,
}

impl Default for Pendubot {
    /// m₁ = 0.2, m₂ = 0.7, l₁ = 0.3, d₁ = 0.15, d₂ = 0.257, J₁ = 0.006, J₂ = 0.051, g = 9.80665,
    /// q = q_T = [1, 1, 0.1, 0.1], r = 0.1, |u| ≤ 5.
    fn default() -> Self {
        Pendubot {
            m1: 0.2,
            m2: 0.7,
            l1: 0.3,
            d1: 0.15,
            d2: 0.257,
            j1: 0.006,
            j2: 0.051,
            g: 9.80665,
            q: [1.0, 1.0, 0.1, 0.1],
            q_t: [1.0, 1.0, 0.1, 0.1],
            r: 0.1,
            u_max: 5.0,
        }
    }
}

impl Pendubot {
    /// The mechanical energy at x (kinetic plus potential, zero with both joints at the pivot's
    /// height), computed from positions and velocities, independently of the dynamics.
    pub fn energy(&self, x: &[f64]) -> f64 {
        let (t1, t12) = (x[0], x[0] + x[1]);
        let (w1, w12) = (x[2], x[2] + x[3]);
        // Centres of mass and their velocities.
        let v1 = (self.d1 * t1.cos() * w1, self.d1 * t1.sin() * w1);
        let v2 = (
            self.l1 * t1.cos() * w1 + self.d2 * t12.cos() * w12,
            self.l1 * t1.sin() * w1 + self.d2 * t12.sin() * w12,
        );
        let kinetic = 0.5 * self.m1 * (v1.0 * v1.0 + v1.1 * v1.1)
            + 0.5 * self.j1 * w1 * w1
            + 0.5 * self.m2 * (v2.0 * v2.0 + v2.1 * v2.1)
            + 0.5 * self.j2 * w12 * w12;
        let heights = (
            -self.d1 * t1.cos(),
            -self.l1 * t1.cos() - self.d2 * t12.cos(),
        );
        kinetic + self.g * (self.m1 * heights.0 + self.m2 * heights.1)
    }
}

/// The swing-up configuration: multiple shooting, T = 1 s, N = 50, kmax = 5, Δt = 1 ms,
/// h = 1e-8, ζ = 300, Euler prediction, no recovery (the reference implementation's algorithm,
/// as the measurements below were made).
///
/// ζ = 300 rather than the benchmark problems' 1000: the swing-up is chaotic in the solver's
/// rounding, and over 40 initial guesses 0.01·(1 + k·10⁻⁷) it reached upright (both links within
/// 1e-9 rad at 10 s) from all of them, settled by 2.2 s, with |u| at most 5.004. With ζ = 1000,
/// 37 of those 40 were upright at 10 s, the input overshot its bound by 14 % and the swing-up
/// took up to 8 s.
pub fn swing_up_settings() -> Settings {
    Settings {
        sampling_time: 1e-3,
        zeta: Some(300.0),
        fd_step: 1e-8,
        kmax: 5,
        stages: 50,
        horizon: Horizon::fixed(1.0),
        ..Settings::plain()
    }
}
