//! The chain of masses (the standard NMPC benchmark): M masses joined by springs, the first fixed
//! at the origin, the last moved by a velocity input u ∈ R³; the others free, with gravity.
//! nx = 3(M − 1) positions + 3(M − 2) velocities = 6M − 9. Written with the derive's arrays,
//! loops and sums, once for M = 3 and once for M = 10.

use cgmres::Ocp;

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
