//! Restart-free GMRES on a linear operator: modified Gram–Schmidt Arnoldi, Givens rotations, a
//! fixed iteration budget with an optional relative tolerance, and breakdown detection.

use crate::error::Error;
use crate::linalg::vector::{
    axpy, combine, dot, first_non_finite, norm, scale, subtract_dot, subtract_dot_self,
};
use crate::math;
use crate::status::GmresInfo;
use alloc::{vec, vec::Vec};

/// A square linear operator y = A·x, known only through its action.
pub trait LinearOperator {
    /// The dimension n of A.
    fn dim(&self) -> usize;
    /// Writes `y = A·x`. An error aborts the solve and is passed on.
    fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), Error>;
}

/// A GMRES workspace for n unknowns and at most kmax iterations, allocated once.
///
/// ```
/// use cgmres::{Error, LinearOperator, MatrixFreeGmres};
/// struct Diag;
/// impl LinearOperator for Diag {
///     fn dim(&self) -> usize { 3 }
///     fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), Error> {
///         for i in 0..3 { y[i] = (i + 1) as f64 * x[i]; }
///         Ok(())
///     }
/// }
/// let mut gmres = MatrixFreeGmres::new(3, 10);
/// let mut x = [0.0; 3];
/// let info = gmres.solve(&mut Diag, &[1.0, 2.0, 3.0], &mut x, 0.0).unwrap();
/// assert!(info.iterations <= 3);
/// for xi in x { assert!((xi - 1.0).abs() < 1e-12); }
/// ```
#[derive(Debug, Clone)]
pub struct MatrixFreeGmres {
    n: usize,
    kmax: usize,
    /// Krylov basis, (kmax + 1) vectors of length n.
    basis: Vec<f64>,
    /// Hessenberg matrix, column j at `j * (kmax + 1)`.
    hess: Vec<f64>,
    cos: Vec<f64>,
    sin: Vec<f64>,
    g: Vec<f64>,
    y: Vec<f64>,
    /// The number of coefficients of the last solve.
    last: usize,
    /// The norm of the last basis vector stored (1, or its unnormalised length where the solve
    /// stopped before normalising it).
    last_norm: f64,
}

impl MatrixFreeGmres {
    /// A workspace for `n` unknowns; `kmax` is clipped to `n` (and raised to 1).
    pub fn new(n: usize, kmax: usize) -> Self {
        let kmax = kmax.min(n).max(1);
        MatrixFreeGmres {
            n,
            kmax,
            basis: vec![0.0; (kmax + 1) * n],
            hess: vec![0.0; (kmax + 1) * kmax],
            cos: vec![0.0; kmax],
            sin: vec![0.0; kmax],
            g: vec![0.0; kmax + 1],
            y: vec![0.0; kmax],
            last: 0,
            last_norm: 1.0,
        }
    }

    /// The iteration budget after clipping.
    pub fn kmax(&self) -> usize {
        self.kmax
    }

    /// The coefficients y of the last solution x = Σⱼ yⱼ·vⱼ in the Krylov basis v₀, v₁, … (the
    /// vectors the operator was applied to, in order); empty before a solve or when b = 0.
    pub fn coefficients(&self) -> &[f64] {
        &self.y[..self.last]
    }

    /// Writes the residual vector `b − A·x` of the last solve into `r` (n values), from the
    /// Arnoldi data alone: no application of the operator. It is g_k·V_{k+1}·Qᵀ·e_{k+1}, the last
    /// Givens-rotated right-hand side component carried back through the rotations into the
    /// Krylov basis; its norm is [`GmresInfo::residual`]. Zero before a solve or when b = 0.
    ///
    /// ```
    /// # use cgmres::{Error, LinearOperator, MatrixFreeGmres};
    /// # struct Diag;
    /// # impl LinearOperator for Diag {
    /// #     fn dim(&self) -> usize { 3 }
    /// #     fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), Error> {
    /// #         for i in 0..3 { y[i] = (i + 1) as f64 * x[i]; }
    /// #         Ok(())
    /// #     }
    /// # }
    /// let mut gmres = MatrixFreeGmres::new(3, 1);
    /// let (b, mut x, mut r) = ([1.0, 1.0, 1.0], [0.0; 3], [0.0; 3]);
    /// gmres.solve(&mut Diag, &b, &mut x, 0.0)?;
    /// gmres.residual(&mut r);
    /// for i in 0..3 {
    ///     assert!((r[i] - (b[i] - (i + 1) as f64 * x[i])).abs() < 1e-14);
    /// }
    /// # Ok::<(), Error>(())
    /// ```
    pub fn residual(&self, r: &mut [f64]) {
        let (n, k) = (self.n, self.last);
        r.fill(0.0);
        if k == 0 {
            return;
        }
        // e = Q_kᵀ·(0, …, 0, g_k), rotation by rotation from the last, into r as it goes:
        // undoing rotation i, (e_i, e_{i+1}) ← (−s·carried, c·carried) finishes e_{i+1} and
        // carries e_i on. The last stored vector is v_k times its length where the solve stopped
        // before normalising it.
        let (c, s) = (self.cos[k - 1], self.sin[k - 1]);
        let tail = if self.last_norm > 0.0 {
            c * self.g[k] / self.last_norm
        } else {
            0.0
        };
        axpy(tail, &self.basis[k * n..(k + 1) * n], r);
        let mut carried = -s * self.g[k];
        for i in (0..k - 1).rev() {
            let (c, s) = (self.cos[i], self.sin[i]);
            axpy(c * carried, &self.basis[(i + 1) * n..(i + 2) * n], r);
            carried *= -s;
        }
        axpy(carried, &self.basis[..n], r);
    }

    /// Solves `A·x = b` from `x = 0` and writes the Krylov solution into `x`.
    ///
    /// Stops after kmax iterations, when the residual is at most `tolerance·‖b‖`, or at a lucky
    /// breakdown (the Krylov space holds the exact solution). Non-finite or singular Arnoldi data
    /// give [`Error::GmresBreakdown`]; an error of the operator is passed on. Allocates nothing.
    pub fn solve<A: LinearOperator + ?Sized>(
        &mut self,
        a: &mut A,
        b: &[f64],
        x: &mut [f64],
        tolerance: f64,
    ) -> Result<GmresInfo, Error> {
        self.solve_within(a, b, x, tolerance, self.kmax, (0, 0.0))
    }

    /// [`solve`](Self::solve) with `iterations` iterations, then up to `more` beyond them
    /// while the residual exceeds `above` (all clipped to kmax).
    pub(crate) fn solve_within<A: LinearOperator + ?Sized>(
        &mut self,
        a: &mut A,
        b: &[f64],
        x: &mut [f64],
        tolerance: f64,
        iterations: usize,
        (more, above): (usize, f64),
    ) -> Result<GmresInfo, Error> {
        let limit = (iterations + more).min(self.kmax);
        let n = self.n;
        for (what, len) in [("b", b.len()), ("x", x.len()), ("operator", a.dim())] {
            if len != n {
                return Err(Error::Dimension {
                    what,
                    expected: n,
                    got: len,
                });
            }
        }
        x.fill(0.0);
        self.last = 0;
        self.last_norm = 1.0;
        let beta = norm(b);
        if !beta.is_finite() {
            return Err(Error::GmresBreakdown { iteration: 0 });
        }
        if beta == 0.0 {
            return Ok(GmresInfo::default());
        }
        let ld = self.kmax + 1;
        for (v, bi) in self.basis[..n].iter_mut().zip(b) {
            *v = bi / beta;
        }
        self.g.fill(0.0);
        self.g[0] = beta;
        let mut k = 0;
        let mut residual = beta;
        while k < limit && (k < iterations || residual > above) {
            let j = k;
            let (done, rest) = self.basis.split_at_mut((j + 1) * n);
            let w = &mut rest[..n];
            a.apply(&done[j * n..], w)?;
            let col = &mut self.hess[j * ld..(j + 1) * ld];
            let hnext = orthogonalise(done, w, col, n, j)?;
            k = j + 1;
            residual = self.rotate(j)?;
            if hnext <= f64::EPSILON * beta || residual <= tolerance * beta {
                self.last_norm = hnext;
                break;
            }
            scale(1.0 / hnext, &mut self.basis[k * n..(k + 1) * n]);
        }
        self.back_substitute(k)?;
        self.last = k;
        combine(&self.y[..k], &self.basis, x);
        if first_non_finite(x).is_some() {
            return Err(Error::GmresBreakdown { iteration: k });
        }
        Ok(GmresInfo {
            iterations: k,
            residual,
            relative_residual: residual / beta,
        })
    }

    /// Applies the previous Givens rotations to Hessenberg column `j` (its entries 0..=j + 1 in
    /// `hess`), then the new rotation that zeroes its subdiagonal, to the column and to g.
    /// Returns the new residual norm |g[j + 1]|.
    #[inline(always)]
    fn rotate(&mut self, j: usize) -> Result<f64, Error> {
        let ld = self.kmax + 1;
        let col = &mut self.hess[j * ld..(j + 1) * ld];
        for i in 0..j {
            let (c, s) = (self.cos[i], self.sin[i]);
            let (hi, hi1) = (col[i], col[i + 1]);
            col[i] = c * hi + s * hi1;
            col[i + 1] = -s * hi + c * hi1;
        }
        let r = math::hypot(col[j], col[j + 1]);
        if r == 0.0 {
            return Err(Error::GmresBreakdown { iteration: j });
        }
        let (c, s) = (col[j] / r, col[j + 1] / r);
        self.cos[j] = c;
        self.sin[j] = s;
        col[j] = r;
        col[j + 1] = 0.0;
        self.g[j + 1] = -s * self.g[j];
        self.g[j] *= c;
        Ok(self.g[j + 1].abs())
    }

    /// The coefficients y of the k × k upper triangle's system R·y = g, by back substitution.
    #[inline(always)]
    fn back_substitute(&mut self, k: usize) -> Result<(), Error> {
        let ld = self.kmax + 1;
        for i in (0..k).rev() {
            let mut acc = self.g[i];
            for l in i + 1..k {
                acc -= self.hess[l * ld + i] * self.y[l];
            }
            let d = self.hess[i * ld + i];
            if d == 0.0 {
                return Err(Error::GmresBreakdown { iteration: i });
            }
            self.y[i] = acc / d;
        }
        Ok(())
    }
}

/// Modified Gram–Schmidt of `w` = A·v_j against the basis vectors v_0..v_j in `done` (n each),
/// each projection's removal fused with the next projection's dot product (and the last with
/// the norm): one pass over w per basis vector. Writes the projections into `col[..=j]` and
/// ‖w‖ (after them) into `col[j + 1]`, and returns it; a non-finite column is a breakdown.
#[inline(always)]
fn orthogonalise(
    done: &[f64],
    w: &mut [f64],
    col: &mut [f64],
    n: usize,
    j: usize,
) -> Result<f64, Error> {
    let mut hij = dot(w, &done[..n]);
    for i in 0..=j {
        col[i] = hij;
        let vi = &done[i * n..(i + 1) * n];
        hij = if i < j {
            subtract_dot(hij, vi, w, &done[(i + 1) * n..(i + 2) * n])
        } else {
            subtract_dot_self(hij, vi, w)
        };
    }
    let hnext = math::sqrt(hij);
    if !hnext.is_finite() || col[..=j].iter().any(|h| !h.is_finite()) {
        return Err(Error::GmresBreakdown { iteration: j });
    }
    col[j + 1] = hnext;
    Ok(hnext)
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Dense {
        n: usize,
        a: Vec<f64>,
    }

    impl LinearOperator for Dense {
        fn dim(&self) -> usize {
            self.n
        }
        fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), Error> {
            for (i, yi) in y.iter_mut().enumerate() {
                *yi = dot(&self.a[i * self.n..(i + 1) * self.n], x);
            }
            Ok(())
        }
    }

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// Records the vectors it is applied to.
    struct Recording {
        inner: Dense,
        seen: Vec<Vec<f64>>,
    }

    impl LinearOperator for Recording {
        fn dim(&self) -> usize {
            self.inner.n
        }
        fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), Error> {
            self.seen.push(x.to_vec());
            self.inner.apply(x, y)
        }
    }

    #[test]
    fn the_solution_is_the_coefficients_times_the_applied_vectors() {
        let n = 10;
        let mut seed = 3;
        let a: Vec<f64> = (0..n * n)
            .map(|k| lcg(&mut seed) + if k % (n + 1) == 0 { 4.0 } else { 0.0 })
            .collect();
        let b: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
        let mut op = Recording {
            inner: Dense { n, a },
            seen: Vec::new(),
        };
        let mut gmres = MatrixFreeGmres::new(n, 6);
        assert!(gmres.coefficients().is_empty());
        let mut x = vec![0.0; n];
        let info = gmres.solve(&mut op, &b, &mut x, 0.0).unwrap();
        assert_eq!(info.iterations, 6);
        assert_eq!(gmres.coefficients().len(), 6);
        assert_eq!(op.seen.len(), 6);
        for (i, xi) in x.iter().enumerate() {
            let sum: f64 = gmres
                .coefficients()
                .iter()
                .zip(&op.seen)
                .map(|(y, v)| y * v[i])
                .sum();
            assert!((xi - sum).abs() < 1e-12, "{xi} vs {sum}");
        }
    }

    /// `solve_within` runs its first iterations whatever the residual, then goes on only while
    /// the residual exceeds `above`, at most `more` iterations, and says so in its info.
    #[test]
    fn an_extended_solve_goes_on_while_the_residual_is_above_its_bound() {
        let n = 30;
        let mut seed = 11;
        let mut a: Vec<f64> = (0..n * n).map(|_| lcg(&mut seed)).collect();
        for i in 0..n {
            a[i * n + i] += 10.0;
        }
        let b: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
        let mut op = Dense { n, a };
        let mut gmres = MatrixFreeGmres::new(n, 20);
        let mut x = vec![0.0; n];
        let two = gmres
            .solve_within(&mut op, &b, &mut x, 0.0, 2, (0, 0.0))
            .unwrap();
        assert_eq!(two.iterations, 2);
        // Already below the bound at two iterations: no more.
        let above = 2.0 * two.residual;
        let info = gmres
            .solve_within(&mut op, &b, &mut x, 0.0, 2, (18, above))
            .unwrap();
        assert_eq!(info.iterations, 2);
        // A bound a thousand times lower: more iterations, stopping at the first below it.
        let above = 1e-3 * two.residual;
        let info = gmres
            .solve_within(&mut op, &b, &mut x, 0.0, 2, (18, above))
            .unwrap();
        assert!(info.iterations > 2 && info.iterations < 20, "{info:?}");
        assert!(info.residual <= above, "{info:?}");
        let one_less = gmres
            .solve_within(&mut op, &b, &mut x, 0.0, info.iterations - 1, (0, 0.0))
            .unwrap();
        assert!(one_less.residual > above);
        // The residual it reports is the true one, ‖b − A·x‖.
        let mut ax = vec![0.0; n];
        op.apply(&x, &mut ax).unwrap();
        let r: f64 = b
            .iter()
            .zip(&ax)
            .map(|(bi, y)| (bi - y).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!((r - one_less.residual).abs() < 1e-9 * (1.0 + r));
        // Capped by `more`.
        let capped = gmres
            .solve_within(&mut op, &b, &mut x, 0.0, 2, (3, 0.0))
            .unwrap();
        assert_eq!(capped.iterations, 5);
    }

    #[test]
    fn full_krylov_space_solves_a_nonsymmetric_system() {
        let n = 12;
        let mut seed = 7;
        let mut a: Vec<f64> = (0..n * n).map(|_| lcg(&mut seed)).collect();
        for i in 0..n {
            a[i * n + i] += 4.0;
        }
        let x_true: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
        let mut op = Dense { n, a };
        let mut b = vec![0.0; n];
        op.apply(&x_true, &mut b).unwrap();
        let mut gmres = MatrixFreeGmres::new(n, 40);
        assert_eq!(gmres.kmax(), n);
        let mut x = vec![0.0; n];
        let info = gmres.solve(&mut op, &b, &mut x, 0.0).unwrap();
        for (xi, ti) in x.iter().zip(&x_true) {
            assert!((xi - ti).abs() < 1e-10, "{xi} vs {ti}");
        }
        assert!(info.relative_residual < 1e-12);
    }

    #[test]
    fn residual_estimate_matches_true_residual_and_decreases() {
        let n = 30;
        let mut seed = 3;
        let mut a: Vec<f64> = (0..n * n).map(|_| 0.3 * lcg(&mut seed)).collect();
        for i in 0..n {
            a[i * n + i] += 2.0 + i as f64 * 0.1;
        }
        let b: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
        let mut op = Dense { n, a };
        let mut last = f64::INFINITY;
        for k in 1..8 {
            let mut gmres = MatrixFreeGmres::new(n, k);
            let mut x = vec![0.0; n];
            let info = gmres.solve(&mut op, &b, &mut x, 0.0).unwrap();
            let mut ax = vec![0.0; n];
            op.apply(&x, &mut ax).unwrap();
            let r: Vec<f64> = b.iter().zip(&ax).map(|(bi, ai)| bi - ai).collect();
            assert!((norm(&r) - info.residual).abs() < 1e-10 * norm(&b));
            assert!(info.residual <= last + 1e-14);
            last = info.residual;
        }
    }

    #[test]
    fn residual_vector_is_b_minus_a_x() {
        let n = 30;
        let mut seed = 11;
        let mut a: Vec<f64> = (0..n * n).map(|_| 0.3 * lcg(&mut seed)).collect();
        for i in 0..n {
            a[i * n + i] += 2.0 + i as f64 * 0.1;
        }
        let b: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
        let mut op = Dense { n, a };
        // Budgets that stop at kmax, a tolerance that stops early (the last basis vector left
        // unnormalised), and the full space (residual at rounding).
        for (k, tol) in [(1, 0.0), (4, 0.0), (9, 0.0), (30, 1e-3), (30, 0.0)] {
            let mut gmres = MatrixFreeGmres::new(n, k);
            let mut x = vec![0.0; n];
            let info = gmres.solve(&mut op, &b, &mut x, tol).unwrap();
            let mut ax = vec![0.0; n];
            op.apply(&x, &mut ax).unwrap();
            let mut r = vec![1.0; n];
            gmres.residual(&mut r);
            for i in 0..n {
                let exact = b[i] - ax[i];
                assert!((r[i] - exact).abs() < 1e-12, "k {k}: {} vs {exact}", r[i]);
            }
            assert!((norm(&r) - info.residual).abs() < 1e-12, "k {k}");
        }
        let mut r = vec![1.0; n];
        MatrixFreeGmres::new(n, 3).residual(&mut r);
        assert!(r.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn zero_rhs_gives_zero_and_singular_operator_breaks_down() {
        let mut op = Dense {
            n: 2,
            a: vec![0.0; 4],
        };
        let mut gmres = MatrixFreeGmres::new(2, 2);
        let mut x = [1.0, 1.0];
        let info = gmres.solve(&mut op, &[0.0, 0.0], &mut x, 0.0).unwrap();
        assert_eq!((info.iterations, x), (0, [0.0, 0.0]));
        let err = gmres.solve(&mut op, &[1.0, 0.0], &mut x, 0.0).unwrap_err();
        assert!(matches!(err, Error::GmresBreakdown { .. }));
        let err = gmres
            .solve(&mut op, &[f64::NAN, 0.0], &mut x, 0.0)
            .unwrap_err();
        assert!(matches!(err, Error::GmresBreakdown { iteration: 0 }));
    }

    #[test]
    fn tolerance_stops_early() {
        let n = 20;
        let a: Vec<f64> = (0..n * n)
            .map(|k| if k % (n + 1) == 0 { 1.0 } else { 1e-3 })
            .collect();
        let mut op = Dense { n, a };
        let b = vec![1.0; n];
        let mut gmres = MatrixFreeGmres::new(n, n);
        let mut x = vec![0.0; n];
        let info = gmres.solve(&mut op, &b, &mut x, 1e-6).unwrap();
        assert!(info.iterations < n);
        assert!(info.relative_residual <= 1e-6);
    }
}
