//! The hexacopter of BENCH_PROBLEMS.md (nx = 12, nu = 6), written with `#[derive(Ocp)]`.

use cgmres::{Horizon, Ocp, Settings};

const G: f64 = 9.80665;

/// The hexacopter of BENCH_PROBLEMS.md, with its time-varying reference.
#[derive(Ocp, Debug, Clone)]
#[ocp(
    states(px, py, pz, phi, theta, psi, vx, vy, vz, dphi, dtheta, dpsi),
    inputs(u0, u1, u2, u3, u4, u5)
)]
#[ocp(
    let u_1 = u0 + u1 + u2 + u3 + u4 + u5,
    let u_2 = l * (-u0 / 2.0 - u1 - u2 / 2.0 + u3 / 2.0 + u4 + u5 / 2.0),
    let u_3 = l * (3.0f64.sqrt() / 2.0) * (-u0 + u2 + u3 - u5),
    let u_4 = k * (-u0 + u1 - u2 + u3 - u4 + u5) - gamma * dpsi,
    let xr = (2.0 * t).sin(),
    let yr = 1.0 - (2.0 * t).cos(),
    let zr = z_ref + 2.0 * t.sin(),
    let vxr = 2.0 * (2.0 * t).cos(),
    let vyr = 2.0 * (2.0 * t).sin(),
    let vzr = 2.0 * t.cos(),
    let hover = m * g / 6.0,
    dynamics(
        px = vx, py = vy, pz = vz, phi = dphi, theta = dtheta, psi = dpsi,
        vx = (psi.cos() * theta.sin() * phi.cos() + psi.sin() * phi.sin()) * u_1 / m,
        vy = (psi.sin() * theta.sin() * phi.cos() - psi.cos() * phi.sin()) * u_1 / m,
        vz = -g + phi.cos() * theta.cos() * u_1 / m,
        dphi = ((i_yy - i_zz) / i_xx) * dtheta * dpsi + u_2 / i_xx,
        dtheta = ((i_zz - i_xx) / i_yy) * dphi * dpsi + u_3 / i_yy,
        dpsi = ((i_xx - i_yy) / i_zz) * dphi * dtheta + u_4 / i_zz,
    ),
    stage_cost = 0.5 * (q[0] * (px - xr).powi(2) + q[1] * (py - yr).powi(2) + q[2] * (pz - zr).powi(2)
        + q[3] * phi.powi(2) + q[4] * theta.powi(2) + q[5] * psi.powi(2)
        + q[6] * (vx - vxr).powi(2) + q[7] * (vy - vyr).powi(2) + q[8] * (vz - vzr).powi(2)
        + q[9] * dphi.powi(2) + q[10] * dtheta.powi(2) + q[11] * dpsi.powi(2))
        + 0.5 * r * ((u0 - hover).powi(2) + (u1 - hover).powi(2) + (u2 - hover).powi(2)
        + (u3 - hover).powi(2) + (u4 - hover).powi(2) + (u5 - hover).powi(2)),
    terminal_cost = 0.5 * (q[0] * (px - xr).powi(2) + q[1] * (py - yr).powi(2) + q[2] * (pz - zr).powi(2)
        + q[3] * phi.powi(2) + q[4] * theta.powi(2) + q[5] * psi.powi(2)
        + q[6] * (vx - vxr).powi(2) + q[7] * (vy - vyr).powi(2) + q[8] * (vz - vzr).powi(2)
        + q[9] * dphi.powi(2) + q[10] * dtheta.powi(2) + q[11] * dpsi.powi(2)),
    inequality(u0, lower = u_min, upper = u_max, dummy = 0.1),
    inequality(u1, lower = u_min, upper = u_max, dummy = 0.1),
    inequality(u2, lower = u_min, upper = u_max, dummy = 0.1),
    inequality(u3, lower = u_min, upper = u_max, dummy = 0.1),
    inequality(u4, lower = u_min, upper = u_max, dummy = 0.1),
    inequality(u5, lower = u_min, upper = u_max, dummy = 0.1),
)]
// The fields are the parameters named in the benchmark's text.
#[allow(missing_docs)]
pub struct Hexacopter {
    pub m: f64,
    pub l: f64,
    pub k: f64,
    pub i_xx: f64,
    pub i_yy: f64,
    pub i_zz: f64,
    pub gamma: f64,
    pub g: f64,
    pub z_ref: f64,
    pub q: [f64; 12],
    pub r: f64,
    pub u_min: f64,
    pub u_max: f64,
}

/// The state weights of the benchmark.
pub const HEX_Q: [f64; 12] = [
    1.0, 1.0, 1.0, 0.01, 0.01, 0.0, 0.01, 0.01, 0.01, 0.1, 0.1, 0.001,
];

/// The benchmark's parameters.
pub fn hexacopter() -> Hexacopter {
    Hexacopter {
        m: 1.44,
        l: 0.23,
        k: 1.6e-9,
        i_xx: 0.0348,
        i_yy: 0.0459,
        i_zz: 0.0977,
        gamma: 0.01,
        g: G,
        z_ref: 5.0,
        q: HEX_Q,
        r: 0.01,
        u_min: 0.144,
        u_max: 6.0,
    }
}

/// The example's settings (those of BENCH_PROBLEMS.md): Δt = 1 ms, ζ = 1000, T growing to 1 s,
/// N = 50, kmax = 5, and the reference implementation's algorithm (Euler prediction, no
/// recovery).
pub fn example_settings() -> Settings {
    Settings {
        sampling_time: 1e-3,
        zeta: Some(1000.0),
        fd_step: 1e-8,
        kmax: 5,
        stages: 50,
        horizon: Horizon::growing(1.0, 1.0),
        ..Settings::plain()
    }
}
