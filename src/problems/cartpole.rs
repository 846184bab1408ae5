//! Cart-pole swing-up, exactly as the reference C/GMRES benchmark poses it, with the physically
//! correct θ̇² terms. x = (y, θ, ẏ, θ̇), u = (force); |u| ≤ 15 by a dummy input.

use cgmres::{Horizon, Inequality, Method, Ocp, QuadraticModel, Settings};

use cgmres_testkit::dual::{Model, Scalar};

/// Parameters of the cart-pole.
#[derive(Debug, Clone, PartialEq)]
pub struct CartPole {
    /// Cart mass.
    pub m_c: f64,
    /// Pole mass.
    pub m_p: f64,
    /// Pole length.
    pub l: f64,
    /// Gravity.
    pub g: f64,
    /// State weights.
    pub q: [f64; 4],
    /// Terminal state weights.
    pub q_terminal: [f64; 4],
    /// Input weight.
    pub r: f64,
    /// Reference state.
    pub x_ref: [f64; 4],
    /// Input bound |u| ≤ u_max.
    pub u_max: f64,
    /// Dummy penalty of the input bound.
    pub dummy_weight: f64,
}

impl Default for CartPole {
    fn default() -> Self {
        CartPole {
            m_c: 2.0,
            m_p: 0.2,
            l: 0.5,
            g: 9.80665,
            q: [2.5, 10.0, 0.01, 0.01],
            q_terminal: [2.5, 10.0, 0.01, 0.01],
            r: 1.0,
            x_ref: [0.0, std::f64::consts::PI, 0.0, 0.0],
            u_max: 15.0,
            dummy_weight: 0.1,
        }
    }
}

/// The pieces of f and its derivatives at (θ, θ̇, u).
struct Terms {
    f2_th: f64,
    f2_om: f64,
    f2_u: f64,
    f3_th: f64,
    f3_om: f64,
    f3_u: f64,
}

impl CartPole {
    fn terms(&self, th: f64, om: f64, u: f64) -> Terms {
        let (s, c) = th.sin_cos();
        let (mp, mc, l, g) = (self.m_p, self.m_c, self.l, self.g);
        let d = mc + mp * s * s;
        let d_th = 2.0 * mp * s * c;
        let n2 = u + mp * s * (l * om * om + g * c);
        let n3 = -u * c - mp * l * om * om * c * s - (mc + mp) * g * s;
        let n2_th = mp * (c * l * om * om + g * (c * c - s * s));
        let n3_th = u * s - mp * l * om * om * (c * c - s * s) - (mc + mp) * g * c;
        let inv_d = 1.0 / d;
        let inv_ld = inv_d / l;
        Terms {
            f2_th: (n2_th - n2 * inv_d * d_th) * inv_d,
            f2_om: 2.0 * mp * s * l * om * inv_d,
            f2_u: inv_d,
            f3_th: (n3_th - n3 * inv_d * d_th) * inv_ld,
            f3_om: -2.0 * mp * l * om * c * s * inv_ld,
            f3_u: -c * inv_ld,
        }
    }
}

impl Ocp for CartPole {
    const NX: usize = 4;
    const NU: usize = 1;
    const NI: usize = 1;

    fn f(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64], dx: &mut [f64]) {
        let (s, c) = x[1].sin_cos();
        let (mp, mc, l, g) = (self.m_p, self.m_c, self.l, self.g);
        let d = mc + mp * s * s;
        let om2 = x[3] * x[3];
        dx[0] = x[2];
        dx[1] = x[3];
        dx[2] = (u[0] + mp * s * (l * om2 + g * c)) / d;
        dx[3] = (-u[0] * c - mp * l * om2 * c * s - (mc + mp) * g * s) / (l * d);
    }
    fn l_grad(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64], lx: &mut [f64], lu: &mut [f64]) {
        for i in 0..4 {
            lx[i] += self.q[i] * (x[i] - self.x_ref[i]);
        }
        lu[0] += self.r * u[0];
    }
    fn phi_x(&self, _t: f64, x: &[f64], _w: &[f64], out: &mut [f64]) {
        for i in 0..4 {
            out[i] += self.q_terminal[i] * (x[i] - self.x_ref[i]);
        }
    }
    fn f_vjp(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _w: &[f64],
        v: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        let k = self.terms(x[1], x[3], u[0]);
        out_x[1] += v[2] * k.f2_th + v[3] * k.f3_th;
        out_x[2] += v[0];
        out_x[3] += v[1] + v[2] * k.f2_om + v[3] * k.f3_om;
        out_u[0] += v[2] * k.f2_u + v[3] * k.f3_u;
    }
    fn h_grad(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        lambda: &[f64],
        _mu: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        self.l_grad(t, x, u, w, out_x, out_u);
        self.f_vjp(t, x, u, w, lambda, out_x, out_u);
    }
    fn inequality(&self, i: usize) -> Option<Inequality> {
        (i == 0).then(|| {
            Inequality::new(
                -self.u_max,
                self.u_max,
                Method::Dummy {
                    weight: self.dummy_weight,
                },
            )
        })
    }
    fn inequalities(&self, _t: f64, _x: &[f64], u: &[f64], _w: &[f64], z: &mut [f64]) {
        z[0] = u[0];
    }
    fn inequalities_vjp(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _w: &[f64],
        nu: &[f64],
        _out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        out_u[0] += nu[0];
    }
}

impl QuadraticModel for CartPole {
    fn stage_cost(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64]) -> f64 {
        let mut l = 0.5 * self.r * u[0] * u[0];
        for i in 0..4 {
            let e = x[i] - self.x_ref[i];
            l += 0.5 * self.q[i] * e * e;
        }
        l
    }
    fn terminal_cost(&self, _t: f64, x: &[f64], _w: &[f64]) -> f64 {
        (0..4)
            .map(|i| 0.5 * self.q_terminal[i] * (x[i] - self.x_ref[i]).powi(2))
            .sum()
    }
    fn f_x(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64], out: &mut [f64]) {
        let k = self.terms(x[1], x[3], u[0]);
        out.fill(0.0);
        out[2] = 1.0;
        out[7] = 1.0;
        out[9] = k.f2_th;
        out[11] = k.f2_om;
        out[13] = k.f3_th;
        out[15] = k.f3_om;
    }
    fn f_u(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64], out: &mut [f64]) {
        let k = self.terms(x[1], x[3], u[0]);
        out.copy_from_slice(&[0.0, 0.0, k.f2_u, k.f3_u]);
    }
    fn phi_xx(&self, _t: f64, _x: &[f64], _w: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for i in 0..4 {
            out[i * 5] = self.q_terminal[i];
        }
    }
    fn l_hessians(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _w: &[f64],
        lxx: &mut [f64],
        lxu: &mut [f64],
        luu: &mut [f64],
    ) {
        lxx.fill(0.0);
        for i in 0..4 {
            lxx[i * 5] = self.q[i];
        }
        lxu.fill(0.0);
        luu[0] = self.r;
    }
}

impl Model for CartPole {
    const NX: usize = 4;
    const NU: usize = 1;
    const NI: usize = 1;

    fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], dx: &mut [S]) {
        let (s, c) = (x[1].sin(), x[1].cos());
        let k = |v: f64| S::from(v);
        let d = k(self.m_c) + k(self.m_p) * s * s;
        let om2 = x[3] * x[3];
        dx[0] = x[2];
        dx[1] = x[3];
        dx[2] = (u[0] + k(self.m_p) * s * (k(self.l) * om2 + k(self.g) * c)) / d;
        dx[3] = (-(u[0] * c)
            - k(self.m_p * self.l) * om2 * c * s
            - k((self.m_c + self.m_p) * self.g) * s)
            / (k(self.l) * d);
    }
    fn l<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64]) -> S {
        let mut l = S::from(0.5 * self.r) * u[0] * u[0];
        for i in 0..4 {
            let e = x[i] - S::from(self.x_ref[i]);
            l = l + S::from(0.5 * self.q[i]) * e * e;
        }
        l
    }
    fn phi<S: Scalar>(&self, _t: f64, x: &[S], _w: &[f64]) -> S {
        let mut p = S::from(0.0);
        for i in 0..4 {
            let e = x[i] - S::from(self.x_ref[i]);
            p = p + S::from(0.5 * self.q_terminal[i]) * e * e;
        }
        p
    }
    fn z<S: Scalar>(&self, _t: f64, _x: &[S], u: &[S], _w: &[f64], z: &mut [S]) {
        z[0] = u[0];
    }
    fn inequality(&self, i: usize) -> Option<Inequality> {
        Ocp::inequality(self, i)
    }
}

/// The same cart-pole written as math with `#[derive(Ocp)]` (no hand-written derivative), with
/// the parameters of [`CartPole::default`].
pub use cgmres_embedded::CartPole as DerivedCartPole;

/// The example's single-shooting settings (the reference C/GMRES benchmark's): Δt = 1 ms,
/// ζ = 1000, T growing to 2 s, N = 100, kmax = 10, h = 1e-6 (at 1e-8 the badly conditioned F_U
/// makes the outcome depend on rounding, see tests/cartpole.rs); the no-std controller's
/// (`cgmres_embedded::settings`).
pub fn single_shooting_settings() -> Settings {
    cgmres_embedded::settings()
}

/// The example's multiple-shooting settings: T = 2 s fixed, kmax = 5, h = 1e-8, otherwise as
/// [`single_shooting_settings`].
pub fn multiple_shooting_settings() -> Settings {
    Settings {
        fd_step: 1e-8,
        kmax: 5,
        horizon: Horizon::fixed(2.0),
        ..single_shooting_settings()
    }
}
