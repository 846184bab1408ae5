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
//! [ a·I          0          c   ]   input rows
//! [ 0            2μ         2s  ]   2μs − r
//! [ cᵀ           2s         0   ]   ψ(z) + s²
//! ```
//!
//! with the identity elsewhere and a = [`INPUT_SCALE`] standing for the inputs' own curvature.
//! Solving it eliminates (s, μ) as the closed-form dummies do: the inputs see
//! M = a·I + Σ_k μ_k/(2s_k²)·c_k·c_kᵀ, factored once per solve (NU × NU per stage; diagonal
//! where every c has at most one non-zero entry). Near activity every eigenvalue of the
//! preconditioned block tends to 1, whatever a is; away from it the inputs' are their curvature
//! over a. On the stress suite a = 0.1, 1 and 10 gave the same verdicts. Read at a base point,
//! allocated at construction.
//!
//! Only the continuation's GMRES is preconditioned. The pair's own block alone (c ignored)
//! turns the spread into complex pairs of eigenvalues of size √(μ/(2s²))·|c|, which was worse on
//! input bounds; and recovery's Newton directions, solved this exactly, were too long for any
//! trial along them to lower ‖F‖ (the truncated, unpreconditioned solve had damped them).

use alloc::{vec, vec::Vec};

use crate::discretisation::layout::Layout;
use crate::error::Error;
use crate::linalg::vector::advance;
use crate::model::inequality::S_MIN;
use crate::model::ocp::Ocp;
use crate::nlp::{Nlp, Stages};

/// a: the inputs' curvature the preconditioner assumes.
pub(crate) const INPUT_SCALE: f64 = 1.0;

/// One dummy row's part of P at the base point.
#[derive(Debug, Clone, Copy, Default)]
struct Pair {
    /// 1/(2s), s kept at |s| ≥ S_MIN.
    inv2s: f64,
    /// μ⁺.
    mu: f64,
    /// Where c has at most one non-zero entry (the common case: a bound on one input, or on the
    /// state where c is zero), that input and the entry.
    input: usize,
    c: f64,
}

/// A pair where M is diagonal, with where its entries are in its stage's part of U and
/// the products the application reads, formed once per factorisation in the order the
/// formulas multiply them (the same values bit for bit).
#[derive(Debug, Clone, Copy, Default)]
struct Placed {
    /// The input c applies to, the dummy input and its multiplier, as indices into the stage's
    /// entries of U.
    input: usize,
    s: usize,
    mu: usize,
    c: f64,
    /// c·(1/(2s)).
    c_inv2s: f64,
    /// 2μ⁺.
    two_mu: f64,
    inv2s: f64,
}

/// P⁻¹ for a base point: per stage and dummy row its pair and slope c; M diagonal where every c
/// has at most one non-zero entry, else its Cholesky factor.
#[derive(Debug, Clone)]
pub(crate) struct DummyBlocks {
    layout: Layout,
    /// Per stage and dummy row, c (NU values).
    slopes: Vec<f64>,
    pairs: Vec<Pair>,
    /// The pairs placed in U, where M is diagonal.
    placed: Vec<Placed>,
    /// Whether M is diagonal at every stage (then `factors` holds its inverse diagonal, NU per
    /// stage); otherwise its Cholesky factor per stage (NU × NU, lower, row-major).
    diagonal: bool,
    factors: Vec<f64>,
    /// A copy of the vector P⁻¹ is applied to.
    scratch: Vec<f64>,
}

impl DummyBlocks {
    /// P for `layout`'s dummy rows where `on` (`Settings::precondition_dummies`); otherwise,
    /// or without dummy rows, the identity, which allocates nothing.
    pub(crate) fn new(layout: Layout, on: bool) -> Self {
        let (n, nu, nd) = (layout.stages, layout.nu, layout.nd);
        let on = on && nd > 0 && nu > 0;
        let layout = Layout {
            nd: if on { nd } else { 0 },
            ..layout
        };
        let sized = |len: usize| if on { vec![0.0; len] } else { Vec::new() };
        DummyBlocks {
            layout,
            slopes: sized(n * nd * nu),
            pairs: if on {
                vec![Pair::default(); n * nd]
            } else {
                Vec::new()
            },
            placed: if on {
                vec![Placed::default(); n * nd]
            } else {
                Vec::new()
            },
            diagonal: true,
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
        if self.is_identity() || dummy_slopes(ocp, nlp, t, dtau, u, &mut self.slopes).is_err() {
            return false;
        }
        self.factor_slopes(u);
        true
    }

    /// Reads (s, μ) at `u` and factors M with the slopes in place.
    fn factor_slopes(&mut self, u: &[f64]) {
        let l = self.layout;
        let (nu, nd) = (l.nu, l.nd);
        self.diagonal = true;
        for i in 0..l.stages {
            let slopes = &self.slopes[i * nd * nu..(i + 1) * nd * nu];
            let pairs = &mut self.pairs[i * nd..(i + 1) * nd];
            let (s, mu) = (&u[l.dummy(i)], &u[l.mu_d(i)]);
            for (k, p) in pairs.iter_mut().enumerate() {
                let sk = if s[k].abs() < S_MIN {
                    S_MIN.copysign(s[k])
                } else {
                    s[k]
                };
                let c = &slopes[k * nu..(k + 1) * nu];
                let mut nonzero = c.iter().enumerate().filter(|(_, v)| **v != 0.0);
                let (input, value) = match (nonzero.next(), nonzero.next()) {
                    (None, _) => (0, 0.0),
                    (Some((j, &v)), None) => (j, v),
                    _ => {
                        self.diagonal = false;
                        (0, 0.0)
                    }
                };
                *p = Pair {
                    inv2s: 0.5 / sk,
                    mu: mu[k].max(0.0),
                    input,
                    c: value,
                };
            }
        }
        for i in 0..l.stages {
            let slopes = &self.slopes[i * nd * nu..(i + 1) * nd * nu];
            let pairs = &self.pairs[i * nd..(i + 1) * nd];
            let m = &mut self.factors[i * nu * nu..(i + 1) * nu * nu];
            // μ/(2s²) = 2μ·(1/(2s))², the weight of c·cᵀ in M.
            let weight = |p: &Pair| 2.0 * p.mu * p.inv2s * p.inv2s;
            if self.diagonal {
                let m = &mut m[..nu];
                m.fill(INPUT_SCALE);
                for p in pairs {
                    m[p.input] += weight(p) * p.c * p.c;
                }
                for v in m.iter_mut() {
                    *v = 1.0 / *v;
                }
                let placed = &mut self.placed[i * nd..(i + 1) * nd];
                for (k, (q, p)) in placed.iter_mut().zip(pairs).enumerate() {
                    *q = Placed {
                        input: p.input,
                        s: nu + k,
                        mu: nu + nd + l.nc + k,
                        c: p.c,
                        c_inv2s: p.c * p.inv2s,
                        two_mu: 2.0 * p.mu,
                        inv2s: p.inv2s,
                    };
                }
                continue;
            }
            m.fill(0.0);
            for r in 0..nu {
                m[r * nu + r] = INPUT_SCALE;
            }
            for (k, p) in pairs.iter().enumerate() {
                let w = weight(p);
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
        let (nu, nd, nc, sd) = (l.nu, l.nd, l.nc, l.stage_dim());
        if self.diagonal {
            let stages = v
                .chunks_exact_mut(sd)
                .zip(self.placed.chunks_exact(nd))
                .zip(self.factors.chunks_exact(nu * nu));
            for ((stage, placed), inv) in stages {
                inverse_placed(placed, &inv[..nu], stage);
            }
            return;
        }
        for i in 0..l.stages {
            // A stage's inputs, dummy inputs and dummy multipliers.
            let (du, rest) = v[i * sd..(i + 1) * sd].split_at_mut(nu);
            let (ds, rest) = rest.split_at_mut(nd);
            let dm = &mut rest[nc..nc + nd];
            let pairs = &self.pairs[i * nd..(i + 1) * nd];
            let m = &self.factors[i * nu * nu..(i + 1) * nu * nu];
            // The inputs: M·du = w_u − Σ c·(p/(2s) − μ·q/(2s²)), (p, q) a pair's entries.
            let slopes = &self.slopes[i * nd * nu..(i + 1) * nd * nu];
            for ((pair, c), (&p, &q)) in pairs
                .iter()
                .zip(slopes.chunks_exact(nu))
                .zip(ds.iter().zip(dm.iter()))
            {
                let coef = pair.inv2s * (p - 2.0 * pair.mu * q * pair.inv2s);
                for (d, ci) in du.iter_mut().zip(c) {
                    *d -= coef * ci;
                }
            }
            solve(m, nu, du);
            // Then each pair: 2s·ds = q − cᵀ·du, 2μ·ds + 2s·dμ = p.
            for ((pair, c), (p, q)) in pairs
                .iter()
                .zip(slopes.chunks_exact(nu))
                .zip(ds.iter_mut().zip(dm.iter_mut()))
            {
                let cdu: f64 = c.iter().zip(du.iter()).map(|(a, b)| a * b).sum();
                let s_step = (*q - cdu) * pair.inv2s;
                *q = (*p - 2.0 * pair.mu * s_step) * pair.inv2s;
                *p = s_step;
            }
        }
    }

    /// `out = u + h·P⁻¹·v`, while P is in force (after a [`factor`](Self::factor) that
    /// returned true).
    pub(crate) fn step(&mut self, u: &[f64], v: &[f64], h: f64, out: &mut [f64]) {
        debug_assert!(!self.is_identity());
        let mut scratch = core::mem::take(&mut self.scratch);
        scratch.copy_from_slice(v);
        self.apply_inverse(&mut scratch);
        advance(u, &scratch, h, out);
        self.scratch = scratch;
    }
}

/// A stage's P⁻¹ where M is diagonal (`inv` its inverse), on the stage's entries of U in `v`:
/// for each pair (p, q) its dummy input's and multiplier's entries on entry
/// and the step on exit. Eliminating the pairs first, `M·du = w_u − Σ c·(p/(2s) − μ·q/(2s²))`;
/// then each pair, `2s·ds = q − c·du` and `2μ·ds + 2s·dμ = p`.
#[inline]
fn inverse_placed(placed: &[Placed], inv: &[f64], v: &mut [f64]) {
    for p in placed {
        v[p.input] -= p.c_inv2s * (v[p.s] - p.two_mu * v[p.mu] * p.inv2s);
    }
    for (d, m) in v.iter_mut().zip(inv) {
        *d *= m;
    }
    for p in placed {
        let s_step = (v[p.mu] - p.c * v[p.input]) * p.inv2s;
        v[p.mu] = (v[p.s] - p.two_mu * s_step) * p.inv2s;
        v[p.s] = s_step;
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

/// For each stage i and dummy row k, c = ψ'(z)·∂z/∂u (NU values) of its inequality at the
/// states of `nlp`'s last forward pass and the inputs in `u`, into `out` (stage-major, then
/// row): a dummy's coupling to the inputs. Allocates nothing.
fn dummy_slopes<O: Ocp>(
    ocp: &O,
    nlp: &mut Nlp,
    t: f64,
    dtau: f64,
    u: &[f64],
    out: &mut [f64],
) -> Result<(), Error> {
    let (nu, nd) = (nlp.layout.nu, nlp.layout.nd);
    if nd == 0 {
        return Ok(());
    }
    let Stages {
        grid,
        layout,
        inequalities,
        z,
        z_weights,
        gx,
        ..
    } = nlp.stages(ocp, t, dtau)?;
    let rows = inequalities.rows();
    let z_weights = &mut z_weights[..ocp.dims().ni];
    z_weights.fill(0.0);
    let dummy_index = rows.indices(O::STAGE_METHODS).1;
    for i in 0..layout.stages {
        let (ti, xi, w0) = grid.at(i);
        let ui = &u[layout.u(i)];
        ocp.inequalities(ti, xi, ui, w0, &mut z[..ocp.dims().ni]);
        let stage = &mut out[i * nd * nu..(i + 1) * nd * nu];
        // One chunk of NU per dummy (none without inputs: nothing to couple).
        let chunks = stage.chunks_exact_mut(nu.max(1));
        for ((d, &j), c) in rows.dummies.iter().zip(dummy_index).zip(chunks) {
            c.fill(0.0);
            z_weights[j] = d.slope(z[j]);
            ocp.inequalities_vjp(ti, xi, ui, w0, z_weights, gx, c);
            z_weights[j] = 0.0;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// P·(P⁻¹·w) = w, P from its definition, for slopes made by `slope(stage, row, input)`.
    fn inverts(slope: impl Fn(usize, usize, usize, f64) -> f64, diagonal: bool) {
        let l = Layout {
            nu: 3,
            nd: 2,
            nc: 1,
            nf: 1,
            stages: 3,
            terminal: 0,
        };
        let mut seed = 7u64;
        let mut rand = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let (nu, nd) = (l.nu, l.nd);
        let mut p = DummyBlocks::new(l, true);
        let u: Vec<f64> = (0..l.dim()).map(|_| 1.0 + rand()).collect();
        for i in 0..l.stages {
            for k in 0..nd {
                for j in 0..nu {
                    p.slopes[(i * nd + k) * nu + j] = slope(i, k, j, 3.0 * rand());
                }
            }
        }
        p.factor_slopes(&u);
        assert_eq!(p.diagonal, diagonal);
        let w: Vec<f64> = (0..l.dim()).map(|_| rand()).collect();
        let mut v = w.clone();
        p.apply_inverse(&mut v);
        let mut pv = v.clone();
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

    #[test]
    fn the_inverse_inverts_the_stage_blocks() {
        // Dense slopes (a bound on a combination of inputs).
        inverts(|_, _, _, r| r, false);
        // A bound on one input (row k on input k, two rows on input 0 at stage 1) or on the
        // state (row 1 at stage 2): M diagonal.
        let single = |i: usize, k: usize, j: usize, r: f64| {
            let on = match (i, k) {
                (1, _) => 0,
                (2, 1) => usize::MAX,
                _ => k,
            };
            if j == on {
                r
            } else {
                0.0
            }
        };
        inverts(single, true);
    }
}
