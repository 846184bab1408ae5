//! Linear-quadratic problems `ẋ = A·x + B·u`, `L = ½xᵀQx + ½uᵀRu`, `φ = ½xᵀQ_f x`, whose
//! discretised solution is known by a Riccati recursion.

use cgmres::{Ocp, QuadraticModel};

/// A linear-quadratic problem with `X` states and `U` inputs (matrices row-major; Q, R, Q_f
/// symmetric).
#[derive(Debug, Clone, PartialEq)]
pub struct Lq<const X: usize, const U: usize> {
    /// A.
    pub a: [[f64; X]; X],
    /// B.
    pub b: [[f64; U]; X],
    /// Q.
    pub q: [[f64; X]; X],
    /// R.
    pub r: [[f64; U]; U],
    /// Q_f.
    pub qf: [[f64; X]; X],
}

impl Lq<2, 1> {
    /// The double integrator ṗ = v, v̇ = u with Q = Q_f = I and R = 0.1.
    pub fn double_integrator() -> Self {
        Lq {
            a: [[0.0, 1.0], [0.0, 0.0]],
            b: [[0.0], [1.0]],
            q: [[1.0, 0.0], [0.0, 1.0]],
            r: [[0.1]],
            qf: [[1.0, 0.0], [0.0, 1.0]],
        }
    }
}

fn mat_vec<const N: usize>(m: &[[f64; N]], v: &[f64], out: &mut [f64]) {
    for (o, row) in out.iter_mut().zip(m) {
        *o += row.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
    }
}

fn quad<const N: usize>(m: &[[f64; N]], v: &[f64]) -> f64 {
    let mut out = [0.0; N];
    mat_vec(m, v, &mut out);
    0.5 * out.iter().zip(v).map(|(a, b)| a * b).sum::<f64>()
}

/// Adds `Mᵀ·v` for an R×C matrix.
fn mat_t_vec<const C: usize>(m: &[[f64; C]], v: &[f64], out: &mut [f64]) {
    for (row, vi) in m.iter().zip(v) {
        for (o, mij) in out.iter_mut().zip(row) {
            *o += mij * vi;
        }
    }
}

impl<const X: usize, const U: usize> Ocp for Lq<X, U> {
    const NX: usize = X;
    const NU: usize = U;

    fn nonfinite_parameter(&self) -> Option<&'static str> {
        let bad = |m: &[f64]| m.iter().any(|v| !v.is_finite());
        [
            ("a", self.a.iter().any(|r| bad(r))),
            ("b", self.b.iter().any(|r| bad(r))),
            ("q", self.q.iter().any(|r| bad(r))),
            ("r", self.r.iter().any(|r| bad(r))),
            ("qf", self.qf.iter().any(|r| bad(r))),
        ]
        .into_iter()
        .find_map(|(name, b)| b.then_some(name))
    }

    fn f(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64], dx: &mut [f64]) {
        dx.fill(0.0);
        mat_vec(&self.a, x, dx);
        mat_vec(&self.b, u, dx);
    }
    fn l_grad(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64], lx: &mut [f64], lu: &mut [f64]) {
        mat_vec(&self.q, x, lx);
        mat_vec(&self.r, u, lu);
    }
    fn phi_x(&self, _t: f64, x: &[f64], _w: &[f64], out: &mut [f64]) {
        mat_vec(&self.qf, x, out);
    }
    fn f_vjp(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _w: &[f64],
        v: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        mat_t_vec(&self.a, v, out_x);
        mat_t_vec(&self.b, v, out_u);
    }
}

impl<const X: usize, const U: usize> QuadraticModel for Lq<X, U> {
    fn stage_cost(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64]) -> f64 {
        quad(&self.q, x) + quad(&self.r, u)
    }
    fn terminal_cost(&self, _t: f64, x: &[f64], _w: &[f64]) -> f64 {
        quad(&self.qf, x)
    }
    fn f_x(&self, _t: f64, _x: &[f64], _u: &[f64], _w: &[f64], out: &mut [f64]) {
        for (o, a) in out.chunks_exact_mut(X).zip(&self.a) {
            o.copy_from_slice(a);
        }
    }
    fn f_u(&self, _t: f64, _x: &[f64], _u: &[f64], _w: &[f64], out: &mut [f64]) {
        for (o, b) in out.chunks_exact_mut(U).zip(&self.b) {
            o.copy_from_slice(b);
        }
    }
    fn phi_xx(&self, _t: f64, _x: &[f64], _w: &[f64], out: &mut [f64]) {
        for (o, q) in out.chunks_exact_mut(X).zip(&self.qf) {
            o.copy_from_slice(q);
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
        for (o, q) in lxx.chunks_exact_mut(X).zip(&self.q) {
            o.copy_from_slice(q);
        }
        lxu.fill(0.0);
        for (o, r) in luu.chunks_exact_mut(U).zip(&self.r) {
            o.copy_from_slice(r);
        }
    }
}
