//! The chain of masses (the standard NMPC benchmark): M masses joined by springs, the first fixed
//! at the origin, the last moved by a velocity input u ∈ R³; the others free, with gravity.
//! nx = 3(M − 1) positions + 3(M − 2) velocities = 6M − 9. Written with the derive's arrays,
//! loops and sums, once for M = 3 and once for M = 10.

use cgmres::{Horizon, Integrator, Ocp, Settings};

macro_rules! chain {
    ($(#[$doc:meta])* $name:ident, $m:literal) => {
        $(#[$doc])*
        #[derive(Ocp, Debug, Clone, PartialEq)]
        #[ocp(
            const M = $m,
            // p[3k + a]: coordinate a of mass k + 1; v likewise for the masses 1..M − 2.
            states(p[3 * (M - 1)], v[3 * (M - 2)]),
            inputs(u[3]),
        )]
        #[ocp(
            // Links 1..M − 2 (mass k + 1 to k + 2) and link 0 (the origin to mass 1).
            let dx[i] = p[i + 3] - p[i] for i in 0..3 * (M - 2),
            let len0 = (p[0].powi(2) + p[1].powi(2) + p[2].powi(2)).sqrt(),
            let len[k] = sum(0..3, |a| dx[3 * k + a].powi(2)).sqrt() for k in 0..M - 2,
            // Spring force over length: D·(1 − L/|d|).
            let s0 = d * (1.0 - l / len0),
            let s[k] = d * (1.0 - l / len[k]) for k in 0..M - 2,
            dynamics(
                p[i] = v[i] for i in 0..3 * (M - 2),
                p[3 * (M - 2) + a] = u[a] for a in 0..3,
                v[a] = (s[0] * dx[a] - s0 * p[a]) / m + grav[a] for a in 0..3,
                v[i] = (s[i / 3] * dx[i] - s[i / 3 - 1] * dx[i - 3]) / m + grav[i % 3]
                    for i in 3..3 * (M - 2),
            ),
            stage_cost = q_v * sum(0..3 * (M - 2), |i| v[i].powi(2))
                + q_end * sum(0..3, |a| (p[3 * (M - 2) + a] - end[a]).powi(2))
                + r * sum(0..3, |a| u[a].powi(2)),
            terminal_cost = q_v * sum(0..3 * (M - 2), |i| v[i].powi(2))
                + q_end * sum(0..3, |a| (p[3 * (M - 2) + a] - end[a]).powi(2)),
            // The wall: every free mass stays on its side, y ≥ wall.
            inequality(p[3 * k + 1], lower = wall, relaxed = 1e-3, delta = 0.01) for k in 0..M - 1,
        )]
        pub struct $name {
            /// Mass of each ball (kg).
            pub m: f64,
            /// Spring constant (N/m).
            pub d: f64,
            /// Rest length of each spring (m).
            pub l: f64,
            /// Gravity (m/s²), per axis.
            pub grav: [f64; 3],
            /// Weight of the velocities.
            pub q_v: f64,
            /// Weight of the end mass' distance to `end`.
            pub q_end: f64,
            /// Where the end mass should rest.
            pub end: [f64; 3],
            /// Input weight.
            pub r: f64,
            /// The wall: y ≥ wall.
            pub wall: f64,
        }

        impl Default for $name {
            fn default() -> Self {
                $name {
                    m: 0.03,
                    d: 10.0,
                    l: 0.033,
                    grav: [0.0, 0.0, -9.81],
                    q_v: 1.0,
                    q_end: 10.0,
                    end: [1.0, 0.0, 0.0],
                    r: 0.01,
                    wall: -0.1,
                }
            }
        }
    };
}

chain!(
    /// The chain of 3 masses (nx = 9).
    Chain3, 3
);
chain!(
    /// The chain of 10 masses (nx = 51).
    Chain10, 10
);
chain!(
    /// The chain of 4 masses (nx = 15).
    Chain4, 4
);
chain!(
    /// The chain of 5 masses (nx = 21).
    Chain5, 5
);
chain!(
    /// The chain of 6 masses (nx = 27).
    Chain6, 6
);
chain!(
    /// The chain of 7 masses (nx = 33).
    Chain7, 7
);
chain!(
    /// The chain of 8 masses (nx = 39).
    Chain8, 8
);
chain!(
    /// The chain of 9 masses (nx = 45).
    Chain9, 9
);

/// The chain's controller settings: Δt = 5 ms, T = 1 s, N = 20, kmax = 10, RK4 stages (the
/// springs' 18 rad/s would make 50 ms Euler stages unstable), the plain update
/// ([`Settings::plain`]) that its benchmark measures.
pub fn settings() -> Settings {
    Settings {
        sampling_time: 5e-3,
        zeta: Some(200.0),
        kmax: 10,
        stages: 20,
        horizon: Horizon::fixed(1.0),
        integrator: Integrator::Rk4 { substeps: 1 },
        ..Settings::plain()
    }
}

/// A chain (any of the types above) hanging at rest with its end at (1, 0, 0): the steady state
/// with zero input, found by Newton on the positions of the masses between the ends from a
/// straight line.
pub fn rest_state<O: Ocp>(model: &O) -> Vec<f64> {
    let nx = model.dims().nx;
    let free = (nx + 9) / 6 - 1;
    let np = 3 * free;
    let mut x = vec![0.0; nx];
    for k in 0..free {
        x[3 * k] = (k + 1) as f64 / free as f64;
    }
    let acc = |x: &[f64]| {
        let mut dx = vec![0.0; nx];
        model.f(0.0, x, &[0.0; 3], &[], &mut dx);
        dx[np..].to_vec()
    };
    let n = 3 * (free - 1);
    for _ in 0..50 {
        let r = acc(&x);
        if r.iter().map(|v| v * v).sum::<f64>().sqrt() < 1e-12 {
            break;
        }
        let mut jac = nalgebra::DMatrix::<f64>::zeros(n, n);
        for j in 0..n {
            let mut xp = x.clone();
            xp[j] += 1e-7;
            let rp = acc(&xp);
            for i in 0..n {
                jac[(i, j)] = (rp[i] - r[i]) / 1e-7;
            }
        }
        let rhs = nalgebra::DVector::from_fn(n, |i, _| -r[i]);
        let Some(step) = jac.lu().solve(&rhs) else {
            break;
        };
        for j in 0..n {
            x[j] += step[j];
        }
    }
    x
}
