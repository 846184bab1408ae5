//! The mobile robot of `BENCH_PROBLEMS.md` (nx = 3, nu = 2): it follows x₀ = 0.4·t past two
//! circular obstacles, kept out of them by the semi-smooth Fischer–Burmeister method; written
//! with `#[derive(Ocp)]`.

use cgmres::{Horizon, Ocp, Settings};

/// The mobile robot with two obstacles (centre X, Y and radius R each).
#[derive(Ocp, Debug, Clone)]
#[ocp(states(px, py, heading), inputs(v, w))]
#[ocp(
    dynamics(px = v * heading.cos(), py = v * heading.sin(), heading = w),
    stage_cost = 0.5 * (q[0] * (px - speed * t).powi(2) + q[1] * py.powi(2) + q[2] * heading.powi(2))
        + 0.5 * (r[0] * (v * heading.cos() - speed).powi(2) + r[1] * w.powi(2)),
    terminal_cost = 0.5 * (q[0] * (px - speed * t).powi(2) + q[1] * py.powi(2) + q[2] * heading.powi(2)),
    inequality((px - obstacle1[0]).powi(2) + (py - obstacle1[1]).powi(2),
        lower = obstacle1[2].powi(2), semismooth = fb_epsilon),
    inequality((px - obstacle2[0]).powi(2) + (py - obstacle2[1]).powi(2),
        lower = obstacle2[2].powi(2), semismooth = fb_epsilon),
    inequality(v, lower = -v_max, upper = v_max, dummy = 0.1),
    inequality(w, lower = -w_max, upper = w_max, dummy = 0.1),
)]
// The fields are the parameters named in the benchmark's text.
#[allow(missing_docs)]
pub struct MobileRobot {
    pub speed: f64,
    pub q: [f64; 3],
    pub r: [f64; 2],
    pub obstacle1: [f64; 3],
    pub obstacle2: [f64; 3],
    pub fb_epsilon: f64,
    pub v_max: f64,
    pub w_max: f64,
}

impl Default for MobileRobot {
    /// The benchmark's parameters: reference speed 0.4, q = [10, 1, 0.01], r = [0.1, 0.1],
    /// obstacles (1, 0.25, 0.5) and (2, −0.25, 0.5), ε = 0.01, |u₀|, |u₁| ≤ 1.
    fn default() -> Self {
        MobileRobot {
            speed: 0.4,
            q: [10.0, 1.0, 0.01],
            r: [0.1, 0.1],
            obstacle1: [1.0, 0.25, 0.5],
            obstacle2: [2.0, -0.25, 0.5],
            fb_epsilon: 0.01,
            v_max: 1.0,
            w_max: 1.0,
        }
    }
}

impl MobileRobot {
    /// The distance from (x₀, x₁) into the nearest obstacle: positive outside both.
    pub fn clearance(&self, x: &[f64]) -> f64 {
        [self.obstacle1, self.obstacle2]
            .iter()
            .map(|o| ((x[0] - o[0]).powi(2) + (x[1] - o[1]).powi(2)).sqrt() - o[2])
            .fold(f64::INFINITY, f64::min)
    }
}

/// The example's settings (those of BENCH_PROBLEMS.md): Δt = 1 ms, ζ = 1000, T growing to
/// 1.5 s, N = 50, kmax = 10, and the reference implementation's algorithm (Euler prediction,
/// no recovery).
pub fn example_settings() -> Settings {
    Settings {
        sampling_time: 1e-3,
        zeta: Some(1000.0),
        fd_step: 1e-8,
        kmax: 10,
        stages: 50,
        horizon: Horizon::growing(1.5, 1.0),
        ..Settings::plain()
    }
}
