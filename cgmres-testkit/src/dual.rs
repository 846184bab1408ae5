//! Forward-mode dual numbers and [`Auto`], an [`Ocp`] whose derivatives come from them.
//!
//! A [`Model`] writes f, L, φ, C and z once, generic over a [`Scalar`]; [`Auto`] evaluates them
//! on [`Dual`]s, one seed direction at a time, to get exact gradients, vector–Jacobian products,
//! Jacobians and (by nesting duals over finite-free second-order seeds) Hessians. It is slow and
//! meant as a reference.

use std::ops::{Add, Div, Mul, Neg, Sub};

use cgmres::{Inequality, Ocp, QuadraticModel};

/// The arithmetic a model is written in.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + From<f64>
{
    /// sin.
    fn sin(self) -> Self;
    /// cos.
    fn cos(self) -> Self;
    /// exp.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Arctangent.
    fn atan(self) -> Self;
    /// The value, dropping derivatives.
    fn value(self) -> f64;
}

impl Scalar for f64 {
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn exp(self) -> Self {
        f64::exp(self)
    }
    fn ln(self) -> Self {
        f64::ln(self)
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn atan(self) -> Self {
        f64::atan(self)
    }
    fn value(self) -> f64 {
        self
    }
}

/// A dual number `v + d·ε`, ε² = 0, over any scalar (nest it for second derivatives).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual<S> {
    /// Value.
    pub v: S,
    /// Derivative along the seed direction.
    pub d: S,
}

impl<S: Scalar> Dual<S> {
    /// A constant.
    pub fn constant(v: S) -> Self {
        Dual { v, d: S::from(0.0) }
    }
    /// A variable seeded with derivative `d`.
    pub fn seeded(v: S, d: f64) -> Self {
        Dual { v, d: S::from(d) }
    }
}

impl<S: Scalar> From<f64> for Dual<S> {
    fn from(v: f64) -> Self {
        Dual::constant(S::from(v))
    }
}

impl<S: Scalar> Add for Dual<S> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Dual {
            v: self.v + o.v,
            d: self.d + o.d,
        }
    }
}

impl<S: Scalar> Sub for Dual<S> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Dual {
            v: self.v - o.v,
            d: self.d - o.d,
        }
    }
}

impl<S: Scalar> Mul for Dual<S> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Dual {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
        }
    }
}

impl<S: Scalar> Div for Dual<S> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        Dual {
            v: self.v / o.v,
            d: (self.d * o.v - self.v * o.d) / (o.v * o.v),
        }
    }
}

impl<S: Scalar> Neg for Dual<S> {
    type Output = Self;
    fn neg(self) -> Self {
        Dual {
            v: -self.v,
            d: -self.d,
        }
    }
}

impl<S: Scalar> Scalar for Dual<S> {
    fn sin(self) -> Self {
        Dual {
            v: self.v.sin(),
            d: self.d * self.v.cos(),
        }
    }
    fn cos(self) -> Self {
        Dual {
            v: self.v.cos(),
            d: -(self.d * self.v.sin()),
        }
    }
    fn exp(self) -> Self {
        let e = self.v.exp();
        Dual {
            v: e,
            d: self.d * e,
        }
    }
    fn ln(self) -> Self {
        Dual {
            v: self.v.ln(),
            d: self.d / self.v,
        }
    }
    fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        Dual {
            v: r,
            d: self.d / (S::from(2.0) * r),
        }
    }
    fn atan(self) -> Self {
        Dual {
            v: self.v.atan(),
            d: self.d / (S::from(1.0) + self.v * self.v),
        }
    }
    fn value(self) -> f64 {
        self.v.value()
    }
}

/// A problem written once, generically. Slices have the lengths of the constants.
pub trait Model {
    /// States.
    const NX: usize;
    /// Inputs.
    const NU: usize;
    /// Equality constraints.
    const NC: usize = 0;
    /// Inequalities.
    const NI: usize = 0;
    /// Signals.
    const NW: usize = 0;
    /// Writes the signals at t.
    fn signals(&self, _t: f64, _w: &mut [f64]) {}
    /// ẋ = f.
    fn f<S: Scalar>(&self, t: f64, x: &[S], u: &[S], w: &[f64], dx: &mut [S]);
    /// L.
    fn l<S: Scalar>(&self, t: f64, x: &[S], u: &[S], w: &[f64]) -> S;
    /// φ.
    fn phi<S: Scalar>(&self, t: f64, x: &[S], w: &[f64]) -> S;
    /// C.
    fn c<S: Scalar>(&self, _t: f64, _x: &[S], _u: &[S], _w: &[f64], _c: &mut [S]) {}
    /// z.
    fn z<S: Scalar>(&self, _t: f64, _x: &[S], _u: &[S], _w: &[f64], _z: &mut [S]) {}
    /// Inequality i's bounds and method.
    fn inequality(&self, _i: usize) -> Option<Inequality> {
        None
    }
}

/// The largest NX + NU (and NC, NI) [`Auto`] supports.
pub const MAX: usize = 64;

/// An [`Ocp`] with exact derivatives of a [`Model`] by dual numbers.
#[derive(Debug, Clone)]
pub struct Auto<M>(pub M);

type D = Dual<f64>;
type DD = Dual<Dual<f64>>;

/// Seeds `[x; u]` as duals along the unit direction `k` (k ≥ NX + NU seeds nothing).
fn seed(x: &[f64], u: &[f64], k: usize, xs: &mut [D], us: &mut [D]) {
    for (i, (s, v)) in xs.iter_mut().zip(x).enumerate() {
        *s = Dual::seeded(*v, if i == k { 1.0 } else { 0.0 });
    }
    for (i, (s, v)) in us.iter_mut().zip(u).enumerate() {
        *s = Dual::seeded(*v, if x.len() + i == k { 1.0 } else { 0.0 });
    }
}

impl<M: Model> Auto<M> {
    /// Column k of the Jacobian of `g(x, u) ∈ R^m` along `[x; u]`, via `eval`.
    fn column(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        m: usize,
        eval: impl Fn(&[D], &[D], &mut [D]),
        out: &mut [f64],
    ) {
        let mut xs = [D::from(0.0); MAX];
        let mut us = [D::from(0.0); MAX];
        let mut ys = [D::from(0.0); MAX];
        seed(x, u, k, &mut xs[..x.len()], &mut us[..u.len()]);
        eval(&xs[..x.len()], &us[..u.len()], &mut ys[..m]);
        for (o, y) in out.iter_mut().zip(&ys[..m]) {
            *o = y.d;
        }
    }

    /// Adds `Jᵀ·v` for the vector function evaluated by `eval` (m outputs) to `out_x`, `out_u`.
    #[allow(clippy::too_many_arguments)]
    fn vjp(
        &self,
        x: &[f64],
        u: &[f64],
        m: usize,
        v: &[f64],
        eval: impl Fn(&[D], &[D], &mut [D]),
        out_x: Option<&mut [f64]>,
        out_u: Option<&mut [f64]>,
    ) {
        let (nx, nu) = (x.len(), u.len());
        let mut col = [0.0; MAX];
        let mut g = [0.0; MAX];
        for (k, gk) in g[..nx + nu].iter_mut().enumerate() {
            self.column(x, u, k, m, &eval, &mut col[..m]);
            *gk = col[..m].iter().zip(v).map(|(a, b)| a * b).sum();
        }
        if let Some(o) = out_x {
            for (oi, gi) in o.iter_mut().zip(&g[..nx]) {
                *oi += gi;
            }
        }
        if let Some(o) = out_u {
            for (oi, gi) in o.iter_mut().zip(&g[nx..nx + nu]) {
                *oi += gi;
            }
        }
    }
}

impl<M: Model> Ocp for Auto<M> {
    const NX: usize = M::NX;
    const NU: usize = M::NU;
    const NC: usize = M::NC;
    const NI: usize = M::NI;
    const NW: usize = M::NW;

    fn signals(&self, t: f64, w: &mut [f64]) {
        self.0.signals(t, w)
    }
    fn f(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], dx: &mut [f64]) {
        self.0.f(t, x, u, w, dx)
    }
    fn l_grad(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], lx: &mut [f64], lu: &mut [f64]) {
        let l = |x: &[D], u: &[D], y: &mut [D]| y[0] = self.0.l(t, x, u, w);
        self.vjp(x, u, 1, &[1.0], l, Some(lx), Some(lu));
    }
    fn phi_x(&self, t: f64, x: &[f64], w: &[f64], out: &mut [f64]) {
        let p = |x: &[D], _u: &[D], y: &mut [D]| y[0] = self.0.phi(t, x, w);
        self.vjp(x, &[], 1, &[1.0], p, Some(out), None);
    }
    fn f_vjp(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        v: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        let f = |x: &[D], u: &[D], y: &mut [D]| self.0.f(t, x, u, w, y);
        self.vjp(x, u, M::NX, v, f, Some(out_x), Some(out_u));
    }
    fn constraints(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], c: &mut [f64]) {
        self.0.c(t, x, u, w, c)
    }
    fn c_vjp(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        mu: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        let c = |x: &[D], u: &[D], y: &mut [D]| self.0.c(t, x, u, w, y);
        self.vjp(x, u, M::NC, mu, c, Some(out_x), Some(out_u));
    }
    fn inequality(&self, i: usize) -> Option<Inequality> {
        self.0.inequality(i)
    }
    fn inequalities(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], z: &mut [f64]) {
        self.0.z(t, x, u, w, z)
    }
    fn inequalities_vjp(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        nu: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        let z = |x: &[D], u: &[D], y: &mut [D]| self.0.z(t, x, u, w, y);
        self.vjp(x, u, M::NI, nu, z, Some(out_x), Some(out_u));
    }
}

impl<M: Model> QuadraticModel for Auto<M> {
    fn stage_cost(&self, t: f64, x: &[f64], u: &[f64], w: &[f64]) -> f64 {
        self.0.l(t, x, u, w)
    }
    fn terminal_cost(&self, t: f64, x: &[f64], w: &[f64]) -> f64 {
        self.0.phi(t, x, w)
    }
    fn f_x(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], out: &mut [f64]) {
        let n = M::NX;
        let mut col = [0.0; MAX];
        for k in 0..n {
            let f = |x: &[D], u: &[D], y: &mut [D]| self.0.f(t, x, u, w, y);
            self.column(x, u, k, n, f, &mut col[..n]);
            for i in 0..n {
                out[i * n + k] = col[i];
            }
        }
    }
    fn f_u(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], out: &mut [f64]) {
        let (n, m) = (M::NX, M::NU);
        let mut col = [0.0; MAX];
        for k in 0..m {
            let f = |x: &[D], u: &[D], y: &mut [D]| self.0.f(t, x, u, w, y);
            self.column(x, u, n + k, n, f, &mut col[..n]);
            for i in 0..n {
                out[i * m + k] = col[i];
            }
        }
    }
    fn phi_xx(&self, t: f64, x: &[f64], w: &[f64], out: &mut [f64]) {
        let n = M::NX;
        let mut xs = [DD::from(0.0); MAX];
        for a in 0..n {
            for b in a..n {
                for (i, s) in xs[..n].iter_mut().enumerate() {
                    let da = if i == a { 1.0 } else { 0.0 };
                    let db = if i == b { 1.0 } else { 0.0 };
                    *s = Dual {
                        v: Dual::seeded(x[i], db),
                        d: Dual::from(da),
                    };
                }
                let h = self.0.phi(t, &xs[..n], w).d.d;
                out[a * n + b] = h;
                out[b * n + a] = h;
            }
        }
    }
    fn l_hessians(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        lxx: &mut [f64],
        lxu: &mut [f64],
        luu: &mut [f64],
    ) {
        let (n, m) = (M::NX, M::NU);
        let mut xs = [DD::from(0.0); MAX];
        let mut us = [DD::from(0.0); MAX];
        for a in 0..n + m {
            for b in a..n + m {
                for (i, s) in xs[..n].iter_mut().enumerate() {
                    let da = if i == a { 1.0 } else { 0.0 };
                    let db = if i == b { 1.0 } else { 0.0 };
                    *s = Dual {
                        v: Dual::seeded(x[i], db),
                        d: Dual::from(da),
                    };
                }
                for (i, s) in us[..m].iter_mut().enumerate() {
                    let da = if n + i == a { 1.0 } else { 0.0 };
                    let db = if n + i == b { 1.0 } else { 0.0 };
                    *s = Dual {
                        v: Dual::seeded(u[i], db),
                        d: Dual::from(da),
                    };
                }
                let h = self.0.l(t, &xs[..n], &us[..m], w).d.d;
                match (a < n, b < n) {
                    (true, true) => {
                        lxx[a * n + b] = h;
                        lxx[b * n + a] = h;
                    }
                    (true, false) => lxu[a * m + (b - n)] = h,
                    _ => {
                        luu[(a - n) * m + (b - n)] = h;
                        luu[(b - n) * m + (a - n)] = h;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duals_differentiate_a_known_function() {
        // g(x) = sin(x)·exp(x)/sqrt(x) + ln(x)
        let g = |x: D| x.sin() * x.exp() / x.sqrt() + x.ln();
        let x = 0.7f64;
        let dg = g(Dual::seeded(x, 1.0)).d;
        let exact = (x.cos() * x.exp() + x.sin() * x.exp()) / x.sqrt()
            - 0.5 * x.sin() * x.exp() / x.powf(1.5)
            + 1.0 / x;
        assert!((dg - exact).abs() < 1e-13);
    }
}
