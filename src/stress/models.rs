//! The stress suite's models: the cart-pole (a cart position setpoint, |u| ≤ 15, |y| ≤ 1.8) and
//! the hexacopter (a position setpoint, six thrusts in [0.144, 6], roll and pitch within ±0.6
//! rad), each written once per way of imposing its bounds.
//!
//! Their dynamics and physical parameters are the standard problems'
//! ([`cgmres_embedded::CartPole`], [`crate::problems::hexacopter::Hexacopter`]); their costs
//! (a setpoint rather than a reference trajectory) and their bounds are their own, and one
//! derive cannot take another's attributes, so the dynamics are written again here and
//! `tests/stress_models.rs` checks them equal to the standard problems' at random points.

use cgmres::Ocp;

use crate::haptic::model::{HapticBarrier, HapticRelaxed, HapticSlack};

/// How a stress model imposes its input and state bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bounding {
    /// Dummy inputs on every bound.
    Dummy,
    /// Log barriers on every bound.
    Barrier,
    /// Relaxed log barriers on every bound.
    Relaxed,
    /// Semi-smooth Fischer–Burmeister multipliers, one per one-sided bound.
    SemiSmooth,
    /// Log barriers on the inputs, soft (exterior penalty) state bounds.
    Soft,
}

impl Bounding {
    /// Every way, in the order the reports list them.
    pub const ALL: [Bounding; 5] = [
        Bounding::Dummy,
        Bounding::Barrier,
        Bounding::Relaxed,
        Bounding::SemiSmooth,
        Bounding::Soft,
    ];

    /// A short name.
    pub fn name(self) -> &'static str {
        match self {
            Bounding::Dummy => "dummy",
            Bounding::Barrier => "barrier",
            Bounding::Relaxed => "relaxed",
            Bounding::SemiSmooth => "semismooth",
            Bounding::Soft => "soft",
        }
    }

    /// Whether the state bounds are hard (barrier or relaxed barrier): the plant's states must
    /// stay within them.
    pub fn holds_states(self) -> bool {
        matches!(self, Bounding::Barrier | Bounding::Relaxed)
    }
}

/// What the stress runs need of a model beside its [`Ocp`]: its setpoint, its physical
/// parameters (to build a mismatched plant) and the state bounds it declares.
pub trait StressModel: Ocp + Clone {
    /// How this model imposes its bounds.
    const BOUNDING: Bounding;
    /// A short name of the problem.
    const NAME: &'static str;
    /// Moves the setpoint (the cart-pole: the cart position; the hexacopter: the position).
    fn set_setpoint(&mut self, setpoint: &[f64]);
    /// Scales the physical parameters (masses, inertias, lengths) by `factor`.
    fn scale_parameters(&mut self, factor: f64);
    /// The declared state bounds (index, lower, upper).
    fn state_bounds(&self) -> Vec<(usize, f64, f64)>;
}

macro_rules! cartpole {
    ($(#[$doc:meta])* $name:ident, $bounding:ident, $($bounds:tt)*) => {
        $(#[$doc])*
        #[derive(Ocp, Debug, Clone, PartialEq)]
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
            stage_cost = 0.5 * (q[0] * (y - y_ref).powi(2) + q[1] * (th - th_ref).powi(2)
                + q[2] * dy.powi(2) + q[3] * dth.powi(2)) + 0.5 * r * force.powi(2),
            terminal_cost = 0.5 * (q[0] * (y - y_ref).powi(2) + q[1] * (th - th_ref).powi(2)
                + q[2] * dy.powi(2) + q[3] * dth.powi(2)),
            $($bounds)*
        )]
        pub struct $name {
            /// Cart mass.
            pub m_c: f64,
            /// Pole mass.
            pub m_p: f64,
            /// Pole length.
            pub l: f64,
            /// Gravity.
            pub g: f64,
            /// Weights of y − y_ref, θ − π, ẏ, θ̇.
            pub q: [f64; 4],
            /// Input weight.
            pub r: f64,
            /// The cart position setpoint.
            pub y_ref: f64,
            /// π: upright.
            pub th_ref: f64,
            /// |u| ≤ u_max.
            pub u_max: f64,
            /// |y| ≤ y_max.
            pub y_max: f64,
        }

        /// The embedded controller's cart-pole (its parameters, weights and force bound), the
        /// cart held within ±1.8 m.
        impl Default for $name {
            fn default() -> Self {
                let c = cgmres_embedded::CartPole::new();
                $name {
                    m_c: c.m_c,
                    m_p: c.m_p,
                    l: c.l,
                    g: c.g,
                    q: c.q,
                    r: c.r,
                    y_ref: c.x_ref[0],
                    th_ref: c.x_ref[1],
                    u_max: c.u_max,
                    y_max: 1.8,
                }
            }
        }

        impl StressModel for $name {
            const BOUNDING: Bounding = Bounding::$bounding;
            const NAME: &'static str = "cartpole";
            fn set_setpoint(&mut self, setpoint: &[f64]) {
                self.y_ref = setpoint[0];
            }
            fn scale_parameters(&mut self, factor: f64) {
                self.m_c *= factor;
                self.m_p *= factor;
                self.l *= factor;
            }
            fn state_bounds(&self) -> Vec<(usize, f64, f64)> {
                vec![(0, -self.y_max, self.y_max)]
            }
        }
    };
}

cartpole!(
    /// The cart-pole with dummy-input bounds.
    CartPoleDummy, Dummy,
    inequality(force, lower = -u_max, upper = u_max, dummy = 0.1),
    inequality(y, lower = -y_max, upper = y_max, dummy = 0.1),
);
cartpole!(
    /// The cart-pole with log-barrier bounds.
    CartPoleBarrier, Barrier,
    inequality(force, lower = -u_max, upper = u_max, barrier = 1e-2),
    inequality(y, lower = -y_max, upper = y_max, barrier = 1e-2),
);
cartpole!(
    /// The cart-pole with relaxed log-barrier bounds.
    CartPoleRelaxed, Relaxed,
    inequality(force, lower = -u_max, upper = u_max, relaxed = 1e-2, delta = 0.1),
    inequality(y, lower = -y_max, upper = y_max, relaxed = 1e-2, delta = 0.05),
);
cartpole!(
    /// The cart-pole with semi-smooth bounds, one row per side.
    CartPoleSemiSmooth, SemiSmooth,
    inequality(force, lower = -u_max, semismooth = 1e-4),
    inequality(force, upper = u_max, semismooth = 1e-4),
    inequality(y, lower = -y_max, semismooth = 1e-4),
    inequality(y, upper = y_max, semismooth = 1e-4),
);
cartpole!(
    /// The cart-pole with a barrier on the force and a soft cart position bound.
    CartPoleSoft, Soft,
    inequality(force, lower = -u_max, upper = u_max, barrier = 1e-2),
    inequality(y, lower = -y_max, upper = y_max, penalty = 1e3),
);

macro_rules! hexacopter {
    ($(#[$doc:meta])* $name:ident, $bounding:ident, $($bounds:tt)*) => {
        $(#[$doc])*
        #[derive(Ocp, Debug, Clone, PartialEq)]
        #[ocp(
            states(px, py, pz, phi, theta, psi, vx, vy, vz, dphi, dtheta, dpsi),
            inputs(u0, u1, u2, u3, u4, u5)
        )]
        #[ocp(
            let u_1 = u0 + u1 + u2 + u3 + u4 + u5,
            let u_2 = l * (-u0 / 2.0 - u1 - u2 / 2.0 + u3 / 2.0 + u4 + u5 / 2.0),
            let u_3 = l * (3.0f64.sqrt() / 2.0) * (-u0 + u2 + u3 - u5),
            let u_4 = k * (-u0 + u1 - u2 + u3 - u4 + u5) - gamma * dpsi,
            let hover = m * g / 6.0,
            let e = 0.5 * (q[0] * (px - p_ref[0]).powi(2) + q[1] * (py - p_ref[1]).powi(2)
                + q[2] * (pz - p_ref[2]).powi(2) + q[3] * phi.powi(2) + q[4] * theta.powi(2)
                + q[5] * psi.powi(2) + q[6] * vx.powi(2) + q[7] * vy.powi(2) + q[8] * vz.powi(2)
                + q[9] * dphi.powi(2) + q[10] * dtheta.powi(2) + q[11] * dpsi.powi(2)),
            dynamics(
                px = vx, py = vy, pz = vz, phi = dphi, theta = dtheta, psi = dpsi,
                vx = (psi.cos() * theta.sin() * phi.cos() + psi.sin() * phi.sin()) * u_1 / m,
                vy = (psi.sin() * theta.sin() * phi.cos() - psi.cos() * phi.sin()) * u_1 / m,
                vz = -g + phi.cos() * theta.cos() * u_1 / m,
                dphi = ((i_yy - i_zz) / i_xx) * dtheta * dpsi + u_2 / i_xx,
                dtheta = ((i_zz - i_xx) / i_yy) * dphi * dpsi + u_3 / i_yy,
                dpsi = ((i_xx - i_yy) / i_zz) * dphi * dtheta + u_4 / i_zz,
            ),
            stage_cost = e + 0.5 * r * ((u0 - hover).powi(2) + (u1 - hover).powi(2)
                + (u2 - hover).powi(2) + (u3 - hover).powi(2) + (u4 - hover).powi(2)
                + (u5 - hover).powi(2)),
            terminal_cost = e,
            $($bounds)*
        )]
        pub struct $name {
            /// Mass.
            pub m: f64,
            /// Arm length.
            pub l: f64,
            /// Rotor drag coefficient.
            pub k: f64,
            /// Inertia about x.
            pub i_xx: f64,
            /// Inertia about y.
            pub i_yy: f64,
            /// Inertia about z.
            pub i_zz: f64,
            /// Yaw damping.
            pub gamma: f64,
            /// Gravity.
            pub g: f64,
            /// The position setpoint.
            pub p_ref: [f64; 3],
            /// State weights.
            pub q: [f64; 12],
            /// Input weight.
            pub r: f64,
            /// Thrust bounds.
            pub u_min: f64,
            /// Thrust bounds.
            pub u_max: f64,
            /// |φ|, |θ| ≤ tilt.
            pub tilt: f64,
        }

        impl Default for $name {
            fn default() -> Self {
                let h = crate::problems::hexacopter::hexacopter();
                $name {
                    m: h.m,
                    l: h.l,
                    k: h.k,
                    i_xx: h.i_xx,
                    i_yy: h.i_yy,
                    i_zz: h.i_zz,
                    gamma: h.gamma,
                    g: h.g,
                    p_ref: [0.0, 0.0, 5.0],
                    q: [1.0, 1.0, 1.0, 0.01, 0.01, 0.01, 0.1, 0.1, 0.1, 0.1, 0.1, 0.01],
                    r: h.r,
                    u_min: h.u_min,
                    u_max: h.u_max,
                    tilt: 0.6,
                }
            }
        }

        impl StressModel for $name {
            const BOUNDING: Bounding = Bounding::$bounding;
            const NAME: &'static str = "hexacopter";
            fn set_setpoint(&mut self, setpoint: &[f64]) {
                self.p_ref.copy_from_slice(&setpoint[..3]);
            }
            fn scale_parameters(&mut self, factor: f64) {
                self.m *= factor;
                self.l *= factor;
                self.i_xx *= factor;
                self.i_yy *= factor;
                self.i_zz *= factor;
            }
            fn state_bounds(&self) -> Vec<(usize, f64, f64)> {
                vec![(3, -self.tilt, self.tilt), (4, -self.tilt, self.tilt)]
            }
        }
    };
}

/// The rows of the hexacopter's bounds, one method for all (a box per row).
macro_rules! hexacopter_boxes {
    ($(#[$doc:meta])* $name:ident, $bounding:ident, [$($im:tt)*], [$($sm:tt)*]) => {
        hexacopter!(
            $(#[$doc])* $name, $bounding,
            inequality(u0, lower = u_min, upper = u_max, $($im)*),
            inequality(u1, lower = u_min, upper = u_max, $($im)*),
            inequality(u2, lower = u_min, upper = u_max, $($im)*),
            inequality(u3, lower = u_min, upper = u_max, $($im)*),
            inequality(u4, lower = u_min, upper = u_max, $($im)*),
            inequality(u5, lower = u_min, upper = u_max, $($im)*),
            inequality(phi, lower = -tilt, upper = tilt, $($sm)*),
            inequality(theta, lower = -tilt, upper = tilt, $($sm)*),
        );
    };
}

hexacopter_boxes!(
    /// The hexacopter with dummy-input bounds.
    HexacopterDummy, Dummy, [dummy = 0.1], [dummy = 0.1]
);
hexacopter_boxes!(
    /// The hexacopter with log-barrier bounds.
    HexacopterBarrier, Barrier, [barrier = 1e-2], [barrier = 1e-3]
);
hexacopter_boxes!(
    /// The hexacopter with relaxed log-barrier bounds.
    HexacopterRelaxed, Relaxed, [relaxed = 1e-2, delta = 0.05], [relaxed = 1e-3, delta = 0.05]
);
hexacopter_boxes!(
    /// The hexacopter with a barrier on the thrusts and soft attitude bounds.
    HexacopterSoft, Soft, [barrier = 1e-2], [penalty = 1e3]
);
hexacopter!(
    /// The hexacopter with semi-smooth bounds, one row per side.
    HexacopterSemiSmooth, SemiSmooth,
    inequality(u0, lower = u_min, semismooth = 1e-4),
    inequality(u0, upper = u_max, semismooth = 1e-4),
    inequality(u1, lower = u_min, semismooth = 1e-4),
    inequality(u1, upper = u_max, semismooth = 1e-4),
    inequality(u2, lower = u_min, semismooth = 1e-4),
    inequality(u2, upper = u_max, semismooth = 1e-4),
    inequality(u3, lower = u_min, semismooth = 1e-4),
    inequality(u3, upper = u_max, semismooth = 1e-4),
    inequality(u4, lower = u_min, semismooth = 1e-4),
    inequality(u4, upper = u_max, semismooth = 1e-4),
    inequality(u5, lower = u_min, semismooth = 1e-4),
    inequality(u5, upper = u_max, semismooth = 1e-4),
    inequality(phi, lower = -tilt, semismooth = 1e-4),
    inequality(phi, upper = tilt, semismooth = 1e-4),
    inequality(theta, lower = -tilt, semismooth = 1e-4),
    inequality(theta, upper = tilt, semismooth = 1e-4),
);

macro_rules! haptic {
    ($name:ident, $bounding:ident) => {
        impl StressModel for $name {
            const BOUNDING: Bounding = Bounding::$bounding;
            const NAME: &'static str = "flagship";
            fn set_setpoint(&mut self, _setpoint: &[f64]) {}
            fn scale_parameters(&mut self, factor: f64) {
                self.j_h *= factor;
                self.j_sw *= factor;
                self.j_s *= factor;
                self.j_m *= factor;
            }
            fn state_bounds(&self) -> Vec<(usize, f64, f64)> {
                vec![(6, 0.0, self.b_max), (7, 0.0, self.k_max)]
            }
        }
    };
}

haptic!(HapticSlack, Dummy);
haptic!(HapticBarrier, Barrier);
haptic!(HapticRelaxed, Relaxed);
