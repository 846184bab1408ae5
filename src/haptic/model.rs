//! The steering model (paper, eqs. 1–9) and the optimal control problem (eqs. 10–13), derived.
//!
//! State x = [θ_SW, θ̇_SW, θ_S, θ̇_S, B_H, K_H, B_A, K_A]; input u = [Γ_bA, Γ_kA]; signals
//! w = [θ_H, θ̇_H, θ_A, θ̇_A, τ_V, Γ_bH, Γ_kH], known over the horizon.
//!
//! Choices the paper leaves open, as named parameters (values in `HapticBarrier::new`):
//! - `r`: a regularising input penalty ½·r·|u|². The cost is linear in u, so without it H_uu = 0
//!   and F_U is singular. 1e-5 is the value the exact NLP reference used.
//! - `b_max`, `k_max`: upper bounds on B_A and K_A (2 and 5). Without them the uncooperative
//!   active-safety case drives K_A past 1e7 and the simulation diverges (measured with an exact
//!   NLP solver, HAPTIC_SPEC.md).
//! - `eps`: the weight of the log barrier on 0 ≤ B_A ≤ b_max and 0 ≤ K_A ≤ k_max (1e-6), or
//!   `dummy`: the dummy penalty of the paper's slack form (z − lo)(z − hi) + s² = 0 (1e-3).

use cgmres::{Ocp, QuadraticModel};

use super::intent::Intent;

/// Who should hold authority.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The driver's command suffices; the automation yields.
    Autopilot,
    /// The driver's command is insufficient; the automation takes over.
    ActiveSafety,
}

impl Mode {
    /// (w1, w2, w3, β_A) of the paper for this mode.
    pub fn weights(self) -> (f64, f64, f64, f64) {
        match self {
            Mode::Autopilot => (0.2, 0.0, 0.8, 0.1),
            Mode::ActiveSafety => (0.0, 0.8, 0.2, 1.0),
        }
    }

    /// The driver's biomechanics Z_H = [B_H, K_H] the paper pairs with this mode.
    pub fn driver_gains(self) -> [f64; 2] {
        match self {
            Mode::Autopilot => [0.5, 1.0],
            Mode::ActiveSafety => [0.1, 0.1],
        }
    }

    /// A short name.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Autopilot => "autopilot",
            Mode::ActiveSafety => "active-safety",
        }
    }
}

/// Whether the automation's intent agrees with the driver's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cooperation {
    /// θ_A = 0.9·θ_H.
    Cooperative,
    /// θ_A = −0.9·θ_H.
    Uncooperative,
}

impl Cooperation {
    /// +1 or −1.
    pub fn sign(self) -> f64 {
        match self {
            Cooperation::Cooperative => 1.0,
            Cooperation::Uncooperative => -1.0,
        }
    }

    /// A short name.
    pub fn name(self) -> &'static str {
        match self {
            Cooperation::Cooperative => "cooperative",
            Cooperation::Uncooperative => "uncooperative",
        }
    }
}

/// What the scenarios need to set on either formulation of the problem.
pub trait HapticModel: Ocp + QuadraticModel + Clone {
    /// Weights, β_A and θ_A's sign for a mode.
    fn set_mode(&mut self, mode: Mode, cooperation: Cooperation);
    /// α_A = −1 (the gains follow Γ_A) or 0 (Z_A held fixed).
    fn set_adaptive(&mut self, adaptive: bool);
    /// The intent's repetition period.
    fn set_period(&mut self, period: f64);
    /// The stage length Δτ that weights the terminal terms.
    fn set_stage_length(&mut self, dtau: f64);
    /// (b_max, k_max).
    fn gain_bounds(&self) -> (f64, f64);
    /// K_T.
    fn k_t(&self) -> f64;
    /// ρ.
    fn rho(&self) -> f64;
}

macro_rules! haptic_model {
    ($(#[$doc:meta])* $name:ident, $($bounds:tt)*) => {
        $(#[$doc])*
        #[derive(Ocp, Debug, Clone, PartialEq)]
        #[ocp(
            states(th_sw, dth_sw, th_s, dth_s, b_h, k_h, b_a, k_a),
            inputs(g_ba, g_ka),
            signals(th_h, dth_h, th_a, dth_a, tau_v, g_bh, g_kh),
            signal_fn = signals_at,
        )]
        #[ocp(
            let tau_t = k_t * (th_sw - th_s),
            dynamics(
                th_sw = dth_sw,
                dth_sw = (b_h * (dth_h - dth_sw) + k_h * (th_h - th_sw) - tau_t) / (j_sw + j_h),
                th_s = dth_s,
                dth_s = (rho * b_a * (dth_a - rho * dth_s) + rho * k_a * (th_a - rho * th_s) + tau_t + tau_v)
                    / (j_s + rho * rho * j_m),
                b_h = alpha_bh * b_h + beta_bh * g_bh,
                k_h = alpha_kh * k_h + beta_kh * g_kh,
                b_a = alpha_ba * b_a + beta_ba * g_ba,
                k_a = alpha_ka * k_a + beta_ka * g_ka,
            ),
            stage_cost = w1 * (th_h - th_s).powi(2) + w2 * (th_a - th_s).powi(2) + w3 * tau_t.powi(2)
                + 0.5 * r * (g_ba.powi(2) + g_ka.powi(2)),
            // The last stage's state is costed too: Δτ·ℓ(x_N), so the whole horizon counts.
            terminal_cost = terminal_weight
                * (w1 * (th_h - th_s).powi(2) + w2 * (th_a - th_s).powi(2) + w3 * tau_t.powi(2)),
            $($bounds)*
        )]
        pub struct $name {
            /// J_H, the driver's arm inertia (kg·m²).
            pub j_h: f64,
            /// J_SW, the steering wheel's inertia.
            pub j_sw: f64,
            /// J_S, the steering column's inertia.
            pub j_s: f64,
            /// J_M, the motor's inertia.
            pub j_m: f64,
            /// K_T, the torque sensor's stiffness (N·m/rad).
            pub k_t: f64,
            /// ρ = r_S/r_M.
            pub rho: f64,
            /// α_bH, α_kH: the driver's gain dynamics.
            pub alpha_bh: f64,
            /// α_kH.
            pub alpha_kh: f64,
            /// β_bH, β_kH.
            pub beta_bh: f64,
            /// β_kH.
            pub beta_kh: f64,
            /// α_bA, α_kA: the automation's gain dynamics (−1; 0 holds Z_A fixed).
            pub alpha_ba: f64,
            /// α_kA.
            pub alpha_ka: f64,
            /// β_bA, β_kA: 1 in active safety, 0.1 in autopilot.
            pub beta_ba: f64,
            /// β_kA.
            pub beta_ka: f64,
            /// w1: weight of (θ_H − θ_S)².
            pub w1: f64,
            /// w2: weight of (θ_A − θ_S)².
            pub w2: f64,
            /// w3: weight of τ_T².
            pub w3: f64,
            /// r: the regularising input penalty.
            pub r: f64,
            /// Upper bound on B_A.
            pub b_max: f64,
            /// Upper bound on K_A.
            pub k_max: f64,
            /// The bound method's weight: barrier ε or dummy penalty.
            pub bound_weight: f64,
            /// θ_A = cooperation·0.9·θ_H: +1 cooperative, −1 uncooperative.
            pub cooperation: f64,
            /// Intent T1 (s).
            pub t1: f64,
            /// Intent T2 (s).
            pub t2: f64,
            /// Intent T3 (s).
            pub t3: f64,
            /// Intent W (rad).
            pub width: f64,
            /// The intent repeats with this period (s); 0 for one manoeuvre.
            pub period: f64,
            /// Δτ, the weight of the terminal cost ℓ(x_N) (and, with barriers, of the gain bounds
            /// at x_N): the stage length, T/N (> 0).
            pub terminal_weight: f64,
        }

        impl $name {
            fn signals_at(&self, t: f64, w: &mut [f64]) {
                let intent = Intent { t1: self.t1, t2: self.t2, t3: self.t3, w: self.width };
                let tau = if self.period > 0.0 { t.rem_euclid(self.period) } else { t };
                let (th, dth) = intent.at(tau);
                w[0] = th;
                w[1] = dth;
                w[2] = self.cooperation * 0.9 * th;
                w[3] = self.cooperation * 0.9 * dth;
                w[4] = 0.0;
                w[5] = 0.0;
                w[6] = 0.0;
            }

            /// The paper's Table 1 with the choices above; autopilot-cooperative weights.
            pub fn new() -> Self {
                let i = Intent::default();
                $name {
                    j_h: 1e-3, j_sw: 1e-2, j_s: 1e-2, j_m: 1e-3, k_t: 1000.0, rho: 1.0,
                    alpha_bh: 0.0, alpha_kh: 0.0, beta_bh: 0.0, beta_kh: 0.0,
                    alpha_ba: -1.0, alpha_ka: -1.0, beta_ba: 0.1, beta_ka: 0.1,
                    w1: 0.2, w2: 0.0, w3: 0.8, r: 1e-5, b_max: 2.0, k_max: 5.0,
                    bound_weight: $name::DEFAULT_BOUND_WEIGHT, cooperation: 1.0,
                    t1: i.t1, t2: i.t2, t3: i.t3, width: i.w, period: 0.0,
                    // The flagship's T/N = 0.1 s / 10.
                    terminal_weight: 0.01,
                }
            }
        }

        impl HapticModel for $name {
            fn set_mode(&mut self, mode: Mode, cooperation: Cooperation) {
                let (w1, w2, w3, beta) = mode.weights();
                self.w1 = w1;
                self.w2 = w2;
                self.w3 = w3;
                self.beta_ba = beta;
                self.beta_ka = beta;
                self.cooperation = cooperation.sign();
            }
            fn set_adaptive(&mut self, adaptive: bool) {
                let alpha = if adaptive { -1.0 } else { 0.0 };
                self.alpha_ba = alpha;
                self.alpha_ka = alpha;
            }
            fn set_period(&mut self, period: f64) {
                self.period = period;
            }
            fn set_stage_length(&mut self, dtau: f64) {
                self.terminal_weight = dtau;
            }
            fn gain_bounds(&self) -> (f64, f64) {
                (self.b_max, self.k_max)
            }
            fn k_t(&self) -> f64 {
                self.k_t
            }
            fn rho(&self) -> f64 {
                self.rho
            }
        }

        impl Default for $name {
            fn default() -> Self {
                Self::new()
            }
        }
    };
}

haptic_model!(
    /// The problem with the gain bounds as log barriers (no extra unknowns).
    HapticBarrier,
    inequality(b_a, lower = 0.0, upper = b_max, barrier = bound_weight),
    inequality(k_a, lower = 0.0, upper = k_max, barrier = bound_weight),
    terminal_inequality(b_a, lower = 0.0, upper = b_max, barrier = terminal_weight * bound_weight),
    terminal_inequality(k_a, lower = 0.0, upper = k_max, barrier = terminal_weight * bound_weight),
);

haptic_model!(
    /// The problem with the paper's slack form: one dummy input per gain.
    HapticSlack,
    inequality(b_a, lower = 0.0, upper = b_max, dummy = bound_weight),
    inequality(k_a, lower = 0.0, upper = k_max, dummy = bound_weight),
);

haptic_model!(
    /// The problem with the gain bounds as relaxed log barriers (δ = 0.01): defined for every
    /// gain, so no prediction can leave their domain.
    HapticRelaxed,
    inequality(b_a, lower = 0.0, upper = b_max, relaxed = bound_weight, delta = 0.01),
    inequality(k_a, lower = 0.0, upper = k_max, relaxed = bound_weight, delta = 0.01),
    terminal_inequality(b_a, lower = 0.0, upper = b_max, relaxed = terminal_weight * bound_weight, delta = 0.01),
    terminal_inequality(k_a, lower = 0.0, upper = k_max, relaxed = terminal_weight * bound_weight, delta = 0.01),
);

impl HapticRelaxed {
    /// ε = 1e-6, as the barrier's.
    pub const DEFAULT_BOUND_WEIGHT: f64 = 1e-6;
}

impl HapticBarrier {
    /// ε = 1e-6.
    pub const DEFAULT_BOUND_WEIGHT: f64 = 1e-6;
}

impl HapticSlack {
    /// The dummy penalty 1e-3.
    pub const DEFAULT_BOUND_WEIGHT: f64 = 1e-3;
}
