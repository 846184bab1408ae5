//! A right preconditioner for the dummy inputs' rows.
//!
//! A dummy-bounded inequality z ∈ [lo, hi] adds the unknowns (s, μ) and the rows `2μs − r` and
//! `ψ(z) + s²` to each stage, and μ·c to the stage's input rows, with c = ψ'(z)·∂z/∂u. Near
//! activity (s → 0, μ = r/(2s)) the pair's own entries spread like r/s, differently at every
//! stage, and GMRES needs an iteration for each: on the dummy-bounded stress runs it did not
//! converge in 40. GMRES can solve A·P⁻¹·w = b instead and take the step P⁻¹·w (right
//! preconditioning: the residual it minimises is A's own). Here P is, per stage, the block of
//! the stage's inputs and dummies
//!
//! ```text
//!       u            s          μ
//! [ a·I          0          Σ c ]   input rows
//! [ 0            2μ         2s  ]   2μs − r
//! [ cᵀ           2s         0   ]   ψ(z) + s²
//! ```
//!
//! with the identity elsewhere and a = [`INPUT_SCALE`] standing for the inputs' own curvature.
//! Solving it eliminates (s, μ) as the closed-form dummies do: the inputs see
//! M = a·I + Σ_k μ_k/(2s_k²)·c_k·c_kᵀ, factored once per solve (NU × NU per stage). Near
//! activity every eigenvalue of the preconditioned block tends to 1, whatever a is; away from
//! it the inputs' are their curvature over a. Read at a base point, allocated at construction.

use alloc::{vec, vec::Vec};

use crate::inequality::S_MIN;
use crate::layout::Layout;
use crate::nlp::Nlp;
use crate::ocp::Ocp;

/// a: the inputs' curvature the preconditioner assumes.
pub(crate) const INPUT_SCALE: f64 = 1.0;

/// P⁻¹ for a base point: the slopes c, the pairs (s, μ), the factors of M.
#[derive(Debug, Clone)]
pub(crate) struct DummyBlocks {
    layout: Layout,
    /// Per stage and dummy row, c (NU values).
    slopes: Vec<f64>,
    /// Per stage, `[s (ND) | μ⁺ (ND)]`, s kept at |s| ≥ S_MIN.
    pairs: Vec<f64>,
    /// Per stage, the Cholesky factor of M (NU × NU, lower, row-major).
    factors: Vec<f64>,
    /// A copy of the vector P⁻¹ is applied to.
    scratch: Vec<f64>,
}

impl DummyBlocks {
    /// P for `layout`'s dummy rows where `on` (`Settings::precondition_dummies`); otherwise,
    /// or without dummy rows, the identity, which allocates nothing.
    pub(crate) fn new(layout: Layout, on: bool) -> Self {
        let (n, nu, nd) = (layout.stages, layout.nu, layout.nd);
        let on = on && nd > 0;
        let layout = Layout {
            nd: if on { nd } else { 0 },
            ..layout
        };
        let sized = |len: usize| if on { vec![0.0; len] } else { Vec::new() };
        DummyBlocks {
            layout,
            slopes: sized(n * nd * nu),
            pairs: sized(n * 2 * nd),
            factors: sized(n * nu * nu),
            scratch: sized(layout.dim()),
        }
    }

    /// Whether P is the identity (off, or no dummy rows).
    fn is_identity(&self) -> bool {
        self.layout.nd == 0
    }

    /// Reads P at `u` on the grid (t, Δτ), with the states of `nlp`'s last forward pass.
    /// Returns whether P is in force for the solve that follows: not where it is the identity,
    /// nor where the slopes cannot be read (a signal that is not finite), and GMRES then runs on
    /// A itself.
    pub(crate) fn factor<O: Ocp>(
        &mut self,
        ocp: &O,
        nlp: &mut Nlp,
        t: f64,
        dtau: f64,
        u: &[f64],
    ) -> bool {
        if self.is_identity() || nlp.dummy_slopes(ocp, t, dtau, u, &mut self.slopes).is_err() {
            return false;
        }
        self.factor_slopes(u);
        true
    }

    /// Reads (s, μ) at `u` and factors M with the slopes in place.
    fn factor_slopes(&mut self, u: &[f64]) {
        let l = self.layout;
        let (nu, nd) = (l.nu, l.nd);
        for i in 0..l.stages {
            let pair = &mut self.pairs[i * 2 * nd..(i + 1) * 2 * nd];
            let (s, mu) = pair.split_at_mut(nd);
            for (k, (&sv, &mv)) in u[l.dummy(i)].iter().zip(&u[l.mu_d(i)]).enumerate() {
                s[k] = if sv.abs() < S_MIN {
                    S_MIN.copysign(sv)
                } else {
                    sv
                };
                mu[k] = mv.max(0.0);
            }
            let m = &mut self.factors[i * nu * nu..(i + 1) * nu * nu];
            m.fill(0.0);
            for r in 0..nu {
                m[r * nu + r] = INPUT_SCALE;
            }
            let slopes = &self.slopes[i * nd * nu..(i + 1) * nd * nu];
            for k in 0..nd {
                let w = mu[k] / (2.0 * s[k] * s[k]);
                let c = &slopes[k * nu..(k + 1) * nu];
                for r in 0..nu {
                    for q in 0..=r {
                        m[r * nu + q] += w * c[r] * c[q];
                    }
                }
            }
            cholesky(m, nu);
        }
    }

    /// `v ← P⁻¹·v` (laid out as U).
    pub(crate) fn apply_inverse(&mut self, v: &mut [f64]) {
        if self.is_identity() {
            return;
        }
        let l = self.layout;
        let (nu, nd) = (l.nu, l.nd);
        for i in 0..l.stages {
            let pair = &self.pairs[i * 2 * nd..(i + 1) * 2 * nd];
            let (s, mu) = pair.split_at(nd);
            let slopes = &self.slopes[i * nd * nu..(i + 1) * nd * nu];
            let (ds0, dm0) = (l.dummy(i).start, l.mu_d(i).start);
            let u_at = l.u(i);
            // The inputs: M·du = w_u − Σ c·(p/(2s) − μ·q/(2s²)).
            for k in 0..nd {
                let (p, q) = (v[ds0 + k], v[dm0 + k]);
                let coef = p / (2.0 * s[k]) - mu[k] * q / (2.0 * s[k] * s[k]);
                let c = &slopes[k * nu..(k + 1) * nu];
                for (vu, ci) in v[u_at.clone()].iter_mut().zip(c) {
                    *vu -= coef * ci;
                }
            }
            solve(
                &self.factors[i * nu * nu..(i + 1) * nu * nu],
                nu,
                &mut v[u_at.clone()],
            );
            // Then each pair: 2s·ds = q − cᵀ·du, 2μ·ds + 2s·dμ = p.
            for k in 0..nd {
                let c = &slopes[k * nu..(k + 1) * nu];
                let cdu: f64 = c.iter().zip(&v[u_at.clone()]).map(|(a, b)| a * b).sum();
                let (p, q) = (v[ds0 + k], v[dm0 + k]);
                let ds = (q - cdu) / (2.0 * s[k]);
                v[ds0 + k] = ds;
                v[dm0 + k] = (p - 2.0 * mu[k] * ds) / (2.0 * s[k]);
            }
        }
    }

    /// `out = u + h·P⁻¹·v`.
    pub(crate) fn step(&mut self, u: &[f64], v: &[f64], h: f64, out: &mut [f64]) {
        let mut scratch = core::mem::take(&mut self.scratch);
        let d: &[f64] = if self.is_identity() {
            v
        } else {
            scratch.copy_from_slice(v);
            self.apply_inverse(&mut scratch);
            &scratch
        };
        for ((o, ui), di) in out.iter_mut().zip(u).zip(d) {
            *o = ui + h * di;
        }
        self.scratch = scratch;
    }
}

/// In place, the lower Cholesky factor of the symmetric positive definite `m` (n × n,
/// row-major, its lower triangle read).
fn cholesky(m: &mut [f64], n: usize) {
    for j in 0..n {
        let mut d = m[j * n + j];
        for k in 0..j {
            d -= m[j * n + k] * m[j * n + k];
        }
        let d = crate::math::sqrt(d.max(f64::MIN_POSITIVE));
        m[j * n + j] = d;
        for r in j + 1..n {
            let mut e = m[r * n + j];
            for k in 0..j {
                e -= m[r * n + k] * m[j * n + k];
            }
            m[r * n + j] = e / d;
        }
    }
}

/// `b ← (L·Lᵀ)⁻¹·b` with L from [`cholesky`].
fn solve(l: &[f64], n: usize, b: &mut [f64]) {
    for r in 0..n {
        let mut e = b[r];
        for k in 0..r {
            e -= l[r * n + k] * b[k];
        }
        b[r] = e / l[r * n + r];
    }
    for r in (0..n).rev() {
        let mut e = b[r];
        for k in r + 1..n {
            e -= l[k * n + r] * b[k];
        }
        b[r] = e / l[r * n + r];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_inverse_inverts_the_stage_blocks() {
        let l = Layout {
            nu: 3,
            nd: 2,
            nc: 1,
            nf: 1,
            stages: 2,
            terminal: 0,
        };
        let mut seed = 7u64;
        let mut rand = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut p = DummyBlocks::new(l, true);
        let u: Vec<f64> = (0..l.dim()).map(|_| 1.0 + rand()).collect();
        for c in p.slopes.iter_mut() {
            *c = 3.0 * rand();
        }
        p.factor_slopes(&u);
        let w: Vec<f64> = (0..l.dim()).map(|_| rand()).collect();
        let mut v = w.clone();
        p.apply_inverse(&mut v);
        // P·v, from P's definition.
        let mut pv = v.clone();
        let (nu, nd) = (l.nu, l.nd);
        for i in 0..l.stages {
            let c = |k: usize| &p.slopes[(i * nd + k) * nu..(i * nd + k + 1) * nu];
            for r in 0..nu {
                let mut e = INPUT_SCALE * v[l.u(i).start + r];
                for k in 0..nd {
                    e += c(k)[r] * v[l.mu_d(i).start + k];
                }
                pv[l.u(i).start + r] = e;
            }
            for k in 0..nd {
                let (s, mu) = (u[l.dummy(i).start + k], u[l.mu_d(i).start + k]);
                let (ds, dm) = (v[l.dummy(i).start + k], v[l.mu_d(i).start + k]);
                let cdu: f64 = (0..nu).map(|r| c(k)[r] * v[l.u(i).start + r]).sum();
                pv[l.dummy(i).start + k] = 2.0 * mu * ds + 2.0 * s * dm;
                pv[l.mu_d(i).start + k] = cdu + 2.0 * s * ds;
            }
        }
        for (a, b) in pv.iter().zip(&w) {
            assert!((a - b).abs() < 1e-12, "{a} {b}");
        }
    }
}
