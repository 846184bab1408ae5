//! A problem's linear-quadratic model around one point, as an [`Ocp`] in its own right, so that
//! C/GMRES and the QP cross-check can solve exactly the same problem.

// Index loops read like the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

use crate::model::inequality::{cost, cost_curvature, cost_slope, Method};
use crate::model::ocp::{Dims, Ocp, QuadraticModel};

/// The linear-quadratic model of `O` around (t̄, x̄, ū) with the signals frozen at w(t̄):
///
/// ```text
/// f(x, u) = f̄ + A·δx + B·δu,   L(x, u) = L̄ + L_xᵀδx + L_uᵀδu + ½δxᵀL_xx δx + δxᵀL_xu δu + ½δuᵀL_uu δu,
/// φ(x) = φ̄ + φ_xᵀδx + ½δxᵀφ_xx δx,   δx = x − x̄, δu = u − ū
/// ```
///
/// The inequalities imposed as cost terms (log barrier, relaxed barrier, penalty; stage and
/// terminal) enter L and φ through their quadratic model at the point: for a term b(z(x, u)),
/// `b + b'·z_vᵀδv + ½b''·(z_vᵀδv)²` with v = (x, u), exact for a z affine in (x, u) (a bound on a
/// state or an input). Equality constraints, dummy-input and semi-smooth inequalities are not
/// carried over (NC = NI = 0): compare it with the QP where none of those is active.
///
/// ```
/// # use cgmres::{Ocp, Linearised, QuadraticModel};
/// # struct Pend;
/// # impl Ocp for Pend {
/// #   const NX: usize = 2; const NU: usize = 1;
/// #   fn f(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64], dx: &mut [f64]) { dx[0] = x[1]; dx[1] = -x[0].sin() + u[0]; }
/// #   fn l_grad(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64], ox: &mut [f64], ou: &mut [f64]) { ox[0] += 2.0 * x[0]; ou[0] += 2.0 * u[0]; }
/// #   fn phi_x(&self, _t: f64, x: &[f64], _w: &[f64], o: &mut [f64]) { o[1] += 2.0 * x[1]; }
/// #   fn f_vjp(&self, _t: f64, x: &[f64], _u: &[f64], _w: &[f64], v: &[f64], ox: &mut [f64], ou: &mut [f64]) { ox[0] -= x[0].cos() * v[1]; ox[1] += v[0]; ou[0] += v[1]; }
/// # }
/// # impl QuadraticModel for Pend {
/// #   fn stage_cost(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64]) -> f64 { x[0] * x[0] + u[0] * u[0] }
/// #   fn terminal_cost(&self, _t: f64, x: &[f64], _w: &[f64]) -> f64 { x[1] * x[1] }
/// #   fn f_x(&self, _t: f64, x: &[f64], _u: &[f64], _w: &[f64], o: &mut [f64]) { o.copy_from_slice(&[0.0, 1.0, -x[0].cos(), 0.0]); }
/// #   fn f_u(&self, _t: f64, _x: &[f64], _u: &[f64], _w: &[f64], o: &mut [f64]) { o.copy_from_slice(&[0.0, 1.0]); }
/// #   fn phi_xx(&self, _t: f64, _x: &[f64], _w: &[f64], o: &mut [f64]) { o.copy_from_slice(&[0.0, 0.0, 0.0, 2.0]); }
/// #   fn l_hessians(&self, _t: f64, _x: &[f64], _u: &[f64], _w: &[f64], a: &mut [f64], b: &mut [f64], c: &mut [f64]) {
/// #     a.copy_from_slice(&[2.0, 0.0, 0.0, 0.0]); b.fill(0.0); c[0] = 2.0; }
/// # }
/// let lin = Linearised::new(&Pend, 0.0, &[0.3, 0.0], &[0.0]);
/// let mut dx = [0.0; 2];
/// lin.f(0.0, &[0.3, 0.0], &[0.0], &[], &mut dx);
/// assert!((dx[1] + 0.3f64.sin()).abs() < 1e-15); // exact at the point
/// lin.f(0.0, &[0.4, 0.0], &[0.0], &[], &mut dx);
/// assert!((dx[1] + 0.3f64.sin() + 0.1 * 0.3f64.cos()).abs() < 1e-15); // affine around it
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Linearised<O> {
    x: Vec<f64>,
    u: Vec<f64>,
    f: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    l: f64,
    lx: Vec<f64>,
    lu: Vec<f64>,
    lxx: Vec<f64>,
    lxu: Vec<f64>,
    luu: Vec<f64>,
    phi: f64,
    phix: Vec<f64>,
    phixx: Vec<f64>,
    _problem: core::marker::PhantomData<fn() -> O>,
}

impl<O: QuadraticModel> Linearised<O> {
    /// The model of `ocp` around (t, x, u).
    pub fn new(ocp: &O, t: f64, x: &[f64], u: &[f64]) -> Self {
        let (nx, nu) = (ocp.dims().nx, ocp.dims().nu);
        let mut w = vec![0.0; ocp.dims().nw];
        ocp.signals(t, &mut w);
        let mut m = Linearised {
            x: x.to_vec(),
            u: u.to_vec(),
            f: vec![0.0; nx],
            a: vec![0.0; nx * nx],
            b: vec![0.0; nx * nu],
            l: ocp.stage_cost(t, x, u, &w),
            lx: vec![0.0; nx],
            lu: vec![0.0; nu],
            lxx: vec![0.0; nx * nx],
            lxu: vec![0.0; nx * nu],
            luu: vec![0.0; nu * nu],
            phi: ocp.terminal_cost(t, x, &w),
            phix: vec![0.0; nx],
            phixx: vec![0.0; nx * nx],
            _problem: core::marker::PhantomData,
        };
        ocp.f(t, x, u, &w, &mut m.f);
        ocp.f_x(t, x, u, &w, &mut m.a);
        ocp.f_u(t, x, u, &w, &mut m.b);
        ocp.l_grad(t, x, u, &w, &mut m.lx, &mut m.lu);
        ocp.l_hessians(t, x, u, &w, &mut m.lxx, &mut m.lxu, &mut m.luu);
        ocp.phi_x(t, x, &w, &mut m.phix);
        ocp.phi_xx(t, x, &w, &mut m.phixx);
        m.add_cost_inequalities(ocp, t, x, u, &w);
        m
    }

    /// Adds the quadratic models of the cost-term inequalities (see the type's documentation).
    fn add_cost_inequalities(&mut self, ocp: &O, t: f64, x: &[f64], u: &[f64], w: &[f64]) {
        let (nx, nu) = (ocp.dims().nx, ocp.dims().nu);
        let mut z = vec![0.0; ocp.dims().ni];
        ocp.inequalities(t, x, u, w, &mut z);
        for (j, &zj) in z.iter().enumerate() {
            let Some(spec) = ocp.inequality(j) else {
                continue;
            };
            if !matches!(
                spec.method,
                Method::Barrier { .. } | Method::RelaxedBarrier { .. } | Method::Penalty { .. }
            ) {
                continue;
            }
            let mut e = vec![0.0; ocp.dims().ni];
            e[j] = 1.0;
            let (mut gx, mut gu) = (vec![0.0; nx], vec![0.0; nu]);
            ocp.inequalities_vjp(t, x, u, w, &e, &mut gx, &mut gu);
            let value = cost(&spec, zj).unwrap_or(f64::NAN);
            let (slope, curv) = (cost_slope(&spec, zj), cost_curvature(&spec, zj));
            self.l += value;
            for a in 0..nx {
                self.lx[a] += slope * gx[a];
                for b in 0..nx {
                    self.lxx[a * nx + b] += curv * gx[a] * gx[b];
                }
                for b in 0..nu {
                    self.lxu[a * nu + b] += curv * gx[a] * gu[b];
                }
            }
            for a in 0..nu {
                self.lu[a] += slope * gu[a];
                for b in 0..nu {
                    self.luu[a * nu + b] += curv * gu[a] * gu[b];
                }
            }
        }
        let mut zt = vec![0.0; ocp.dims().nti];
        ocp.terminal_inequalities(t, x, w, &mut zt);
        for (j, &zj) in zt.iter().enumerate() {
            let Some(spec) = ocp.terminal_inequality(j) else {
                continue;
            };
            let mut e = vec![0.0; ocp.dims().nti];
            e[j] = 1.0;
            let mut gx = vec![0.0; nx];
            ocp.terminal_inequalities_vjp(t, x, w, &e, &mut gx);
            let value = cost(&spec, zj).unwrap_or(f64::NAN);
            let (slope, curv) = (cost_slope(&spec, zj), cost_curvature(&spec, zj));
            self.phi += value;
            for a in 0..nx {
                self.phix[a] += slope * gx[a];
                for b in 0..nx {
                    self.phixx[a * nx + b] += curv * gx[a] * gx[b];
                }
            }
        }
    }

    fn dx(&self, x: &[f64], k: usize) -> f64 {
        x[k] - self.x[k]
    }

    fn du(&self, u: &[f64], k: usize) -> f64 {
        u[k] - self.u[k]
    }
}

/// `out += Mᵀ·v` for a row-major r×c matrix.
fn mtv(m: &[f64], c: usize, v: &[f64], out: &mut [f64]) {
    for (row, vi) in m.chunks_exact(c).zip(v) {
        for (o, mij) in out.iter_mut().zip(row) {
            *o += mij * vi;
        }
    }
}

impl<O: QuadraticModel> Ocp for Linearised<O> {
    const NX: usize = O::NX;
    const NU: usize = O::NU;

    /// The linearised model's states and inputs, the model's (at run time too).
    fn dims(&self) -> Dims {
        Dims {
            nx: self.x.len(),
            nu: self.u.len(),
            ..Dims::default()
        }
    }

    fn f(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64], dx: &mut [f64]) {
        let (nx, nu) = (self.x.len(), self.u.len());
        dx.copy_from_slice(&self.f);
        for i in 0..nx {
            for j in 0..nx {
                dx[i] += self.a[i * nx + j] * self.dx(x, j);
            }
            for j in 0..nu {
                dx[i] += self.b[i * nu + j] * self.du(u, j);
            }
        }
    }
    fn l_grad(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _w: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        let (nx, nu) = (self.x.len(), self.u.len());
        for i in 0..nx {
            out_x[i] += self.lx[i];
            for j in 0..nx {
                out_x[i] += self.lxx[i * nx + j] * self.dx(x, j);
            }
            for j in 0..nu {
                out_x[i] += self.lxu[i * nu + j] * self.du(u, j);
            }
        }
        for i in 0..nu {
            out_u[i] += self.lu[i];
            for j in 0..nu {
                out_u[i] += self.luu[i * nu + j] * self.du(u, j);
            }
            for j in 0..nx {
                out_u[i] += self.lxu[j * nu + i] * self.dx(x, j);
            }
        }
    }
    fn phi_x(&self, _t: f64, x: &[f64], _w: &[f64], out: &mut [f64]) {
        let nx = self.x.len();
        for i in 0..nx {
            out[i] += self.phix[i];
            for j in 0..nx {
                out[i] += self.phixx[i * nx + j] * self.dx(x, j);
            }
        }
    }
    #[allow(clippy::too_many_arguments)]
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
        mtv(&self.a, self.x.len(), v, out_x);
        mtv(&self.b, self.u.len(), v, out_u);
    }
}

impl<O: QuadraticModel> QuadraticModel for Linearised<O> {
    fn stage_cost(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64]) -> f64 {
        let (nx, nu) = (self.x.len(), self.u.len());
        let mut l = self.l;
        for i in 0..nx {
            l += self.lx[i] * self.dx(x, i);
            for j in 0..nx {
                l += 0.5 * self.dx(x, i) * self.lxx[i * nx + j] * self.dx(x, j);
            }
            for j in 0..nu {
                l += self.dx(x, i) * self.lxu[i * nu + j] * self.du(u, j);
            }
        }
        for i in 0..nu {
            l += self.lu[i] * self.du(u, i);
            for j in 0..nu {
                l += 0.5 * self.du(u, i) * self.luu[i * nu + j] * self.du(u, j);
            }
        }
        l
    }
    fn terminal_cost(&self, _t: f64, x: &[f64], _w: &[f64]) -> f64 {
        let nx = self.x.len();
        let mut p = self.phi;
        for i in 0..nx {
            p += self.phix[i] * self.dx(x, i);
            for j in 0..nx {
                p += 0.5 * self.dx(x, i) * self.phixx[i * nx + j] * self.dx(x, j);
            }
        }
        p
    }
    fn f_x(&self, _t: f64, _x: &[f64], _u: &[f64], _w: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&self.a);
    }
    fn f_u(&self, _t: f64, _x: &[f64], _u: &[f64], _w: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&self.b);
    }
    fn phi_xx(&self, _t: f64, _x: &[f64], _w: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&self.phixx);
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
        lxx.copy_from_slice(&self.lxx);
        lxu.copy_from_slice(&self.lxu);
        luu.copy_from_slice(&self.luu);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn transposed_product() {
        let m = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // 2×3
        let mut out = [0.0; 3];
        super::mtv(&m, 3, &[1.0, 1.0], &mut out);
        assert_eq!(out, [5.0, 7.0, 9.0]);
    }
}
