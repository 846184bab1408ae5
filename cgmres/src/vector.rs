//! Named vector kernels: the dense operations on `&[f64]` that the solvers, GMRES and the
//! initialisers share. Each states its formula; none allocates.

use crate::math;

/// `a·b`.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    // Eight independent partial sums, lanes adjacent in memory: four two-wide chains.
    let mut acc = [0.0; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        let (x, y): (&[f64; 8], &[f64; 8]) = (x.try_into().unwrap(), y.try_into().unwrap());
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    total(&acc) + tail
}

/// `w −= a·v`, then `w·u`, in one pass (the partial sums of [`dot`]).
#[inline]
pub(crate) fn subtract_dot(a: f64, v: &[f64], w: &mut [f64], u: &[f64]) -> f64 {
    let mut acc = [0.0; 8];
    let mut cw = w.chunks_exact_mut(8);
    let (mut cv, mut cu) = (v.chunks_exact(8), u.chunks_exact(8));
    for ((w8, v8), u8) in (&mut cw).zip(&mut cv).zip(&mut cu) {
        for k in 0..8 {
            w8[k] -= a * v8[k];
            acc[k] += w8[k] * u8[k];
        }
    }
    let mut tail = 0.0;
    for ((wi, vi), ui) in cw
        .into_remainder()
        .iter_mut()
        .zip(cv.remainder())
        .zip(cu.remainder())
    {
        *wi -= a * vi;
        tail += *wi * ui;
    }
    total(&acc) + tail
}

/// `w −= a·v`, then `w·w`, in one pass.
#[inline]
pub(crate) fn subtract_dot_self(a: f64, v: &[f64], w: &mut [f64]) -> f64 {
    let mut acc = [0.0; 8];
    let mut cw = w.chunks_exact_mut(8);
    let mut cv = v.chunks_exact(8);
    for (w8, v8) in (&mut cw).zip(&mut cv) {
        for k in 0..8 {
            w8[k] -= a * v8[k];
            acc[k] += w8[k] * w8[k];
        }
    }
    let mut tail = 0.0;
    for (wi, vi) in cw.into_remainder().iter_mut().zip(cv.remainder()) {
        *wi -= a * vi;
        tail += *wi * *wi;
    }
    total(&acc) + tail
}

/// The sum of eight partial sums, pairwise.
#[inline(always)]
fn total(acc: &[f64; 8]) -> f64 {
    ((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7]))
}

/// `‖a‖₂`.
#[inline]
pub(crate) fn norm(a: &[f64]) -> f64 {
    math::sqrt(dot(a, a))
}

/// `y += alpha·x`.
#[inline]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// `out = x + dt·xdot`.
#[inline]
pub(crate) fn advance(x: &[f64], xdot: &[f64], dt: f64, out: &mut [f64]) {
    for ((o, xi), di) in out.iter_mut().zip(x).zip(xdot) {
        *o = xi + dt * di;
    }
}

/// `kept[k] = full[index[k]]`. (Increasing indices: as many as `full` holds is the identity.)
#[inline]
pub(crate) fn gather(index: &[usize], full: &[f64], kept: &mut [f64]) {
    if index.len() == full.len() {
        kept.copy_from_slice(full);
        return;
    }
    for (k, &i) in kept.iter_mut().zip(index) {
        *k = full[i];
    }
}

/// `full[index[k]] += scale·kept[k]`. (Increasing indices, as in [`gather`].)
#[inline]
pub(crate) fn scatter_add(index: &[usize], kept: &[f64], scale: f64, full: &mut [f64]) {
    if index.len() == full.len() {
        for (f, k) in full.iter_mut().zip(kept) {
            *f += scale * k;
        }
        return;
    }
    for (k, &i) in kept.iter().zip(index) {
        full[i] += scale * k;
    }
}

/// `out = base + scale·(kept scattered to full[index])`: one pass when every index is kept.
#[inline]
pub(crate) fn step_kept(index: &[usize], base: &[f64], kept: &[f64], scale: f64, out: &mut [f64]) {
    if index.len() == base.len() {
        for ((o, b), k) in out.iter_mut().zip(base).zip(kept) {
            *o = b + scale * k;
        }
        return;
    }
    out.copy_from_slice(base);
    scatter_add(index, kept, scale, out);
}

/// The index of the first non-finite value in `v`, if any. The check itself is branch-free (it
/// vectorises); only a failing vector is searched.
#[inline]
pub(crate) fn first_non_finite(v: &[f64]) -> Option<usize> {
    if v.iter().fold(false, |bad, x| bad | !x.is_finite()) {
        v.iter().position(|x| !x.is_finite())
    } else {
        None
    }
}

/// `y = (y − base)/h`; the position of a non-finite entry of the original `y`, if any (the
/// check rides along in the same pass; only a failing vector is searched, and a non-finite
/// entry stays non-finite in the quotient).
#[inline]
pub(crate) fn quotient(y: &mut [f64], base: &[f64], h: f64) -> Option<usize> {
    let inv_h = 1.0 / h;
    let mut bad = false;
    for (yi, fi) in y.iter_mut().zip(base) {
        bad |= !yi.is_finite();
        *yi = (*yi - fi) * inv_h;
    }
    if bad {
        first_non_finite(y)
    } else {
        None
    }
}

/// `out[k] = (y[index[k]] − base[index[k]])/h`; the position in `y` of a non-finite entry
/// among those read, if any (checked in the same pass, as in [`quotient`]).
#[inline]
pub(crate) fn gather_quotient(
    index: &[usize],
    y: &[f64],
    base: &[f64],
    h: f64,
    out: &mut [f64],
) -> Option<usize> {
    let inv_h = 1.0 / h;
    let mut bad = false;
    for (o, &i) in out.iter_mut().zip(index) {
        let yi = y[i];
        bad |= !yi.is_finite();
        *o = (yi - base[i]) * inv_h;
    }
    if bad {
        index.iter().copied().find(|&i| !y[i].is_finite())
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quotient_finds_the_non_finite_entry_it_was_given() {
        let base = [1.0, 1.0, 1.0];
        let mut y = [2.0, 3.0, 5.0];
        assert_eq!(quotient(&mut y, &base, 0.5), None);
        assert_eq!(y, [2.0, 4.0, 8.0]);
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut y = [2.0, 3.0, bad, 1.0];
            assert_eq!(quotient(&mut y, &[1.0; 4], 0.5), Some(2), "{bad}");
        }
    }

    #[test]
    fn a_gathered_quotient_reads_only_its_rows() {
        let (y, base) = ([2.0, f64::NAN, 5.0, 9.0], [1.0; 4]);
        let mut out = [0.0; 2];
        // Row 1 is not read: its NaN does not count.
        assert_eq!(gather_quotient(&[2, 3], &y, &base, 0.5, &mut out), None);
        assert_eq!(out, [8.0, 16.0]);
        let y = [2.0, f64::NAN, f64::INFINITY, 9.0];
        assert_eq!(
            gather_quotient(&[0, 2, 3], &y, &base, 0.5, &mut [0.0; 3]),
            Some(2)
        );
    }
}
