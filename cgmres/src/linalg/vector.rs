//! Named vector kernels: the dense operations on `&[f64]` that the solvers, GMRES and the
//! initialisers share. Each states its formula; none allocates.

use crate::math;

/// `a·b`.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    // Eight independent partial sums, lanes adjacent in memory (see `lanes`).
    let whole = a.len() / 8 * 8;
    let tail: f64 = a[whole..].iter().zip(&b[whole..]).map(|(x, y)| x * y).sum();
    total(&lanes::dot(&a[..whole], &b[..whole])) + tail
}

/// `w −= a·v`, then `w·u`, in one pass (the partial sums of [`dot`]).
#[inline]
pub(crate) fn subtract_dot(a: f64, v: &[f64], w: &mut [f64], u: &[f64]) -> f64 {
    let whole = w.len() / 8 * 8;
    let (w, w_tail) = w.split_at_mut(whole);
    let acc = lanes::subtract_dot(a, &v[..whole], w, &u[..whole]);
    let mut tail = 0.0;
    for ((wi, vi), ui) in w_tail.iter_mut().zip(&v[whole..]).zip(&u[whole..]) {
        *wi -= a * vi;
        tail += *wi * ui;
    }
    total(&acc) + tail
}

/// `w −= a·v`, then `w·w`, in one pass.
#[inline]
pub(crate) fn subtract_dot_self(a: f64, v: &[f64], w: &mut [f64]) -> f64 {
    let whole = w.len() / 8 * 8;
    let (w, w_tail) = w.split_at_mut(whole);
    let acc = lanes::subtract_dot_self(a, &v[..whole], w);
    let mut tail = 0.0;
    for (wi, vi) in w_tail.iter_mut().zip(&v[whole..]) {
        *wi -= a * vi;
        tail += *wi * *wi;
    }
    total(&acc) + tail
}

/// The eight partial sums of the dot-product kernels over whole chunks of eight: partial sum k
/// runs over the elements 8c + k. On x86-64 with `std`, where the CPU has AVX, in four-lane
/// registers (the baseline has two); each lane does the same multiplications and additions in
/// the same order (no FMA), so both give the same bits.
mod lanes {
    type Acc = [f64; 8];

    /// Σ_c a[8c + k]·b[8c + k].
    #[inline(always)]
    pub(super) fn dot(a: &[f64], b: &[f64]) -> Acc {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if std::is_x86_feature_detected!("avx") {
            // SAFETY: this CPU has AVX.
            return unsafe { avx::dot(a, b) };
        }
        portable::dot(a, b)
    }

    /// `w −= a·v`, then the partial sums of `w·u`.
    #[inline(always)]
    pub(super) fn subtract_dot(a: f64, v: &[f64], w: &mut [f64], u: &[f64]) -> Acc {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if std::is_x86_feature_detected!("avx") {
            // SAFETY: this CPU has AVX.
            return unsafe { avx::subtract_dot(a, v, w, Some(u)) };
        }
        portable::subtract_dot(a, v, w, u)
    }

    /// `w −= a·v`, then the partial sums of `w·w`.
    #[inline(always)]
    pub(super) fn subtract_dot_self(a: f64, v: &[f64], w: &mut [f64]) -> Acc {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if std::is_x86_feature_detected!("avx") {
            // SAFETY: this CPU has AVX.
            return unsafe { avx::subtract_dot(a, v, w, None) };
        }
        portable::subtract_dot_self(a, v, w)
    }

    /// The kernels in portable code (two lanes on baseline x86-64).
    pub(super) mod portable {
        use super::Acc;

        #[inline(always)]
        pub(crate) fn dot(a: &[f64], b: &[f64]) -> Acc {
            let mut acc = [0.0; 8];
            for (x, y) in a.chunks_exact(8).zip(b.chunks_exact(8)) {
                for k in 0..8 {
                    acc[k] += x[k] * y[k];
                }
            }
            acc
        }

        #[inline(always)]
        pub(crate) fn subtract_dot(a: f64, v: &[f64], w: &mut [f64], u: &[f64]) -> Acc {
            let mut acc = [0.0; 8];
            let chunks = w.chunks_exact_mut(8).zip(v.chunks_exact(8));
            for ((w8, v8), u8) in chunks.zip(u.chunks_exact(8)) {
                for k in 0..8 {
                    w8[k] -= a * v8[k];
                    acc[k] += w8[k] * u8[k];
                }
            }
            acc
        }

        #[inline(always)]
        pub(crate) fn subtract_dot_self(a: f64, v: &[f64], w: &mut [f64]) -> Acc {
            let mut acc = [0.0; 8];
            for (w8, v8) in w.chunks_exact_mut(8).zip(v.chunks_exact(8)) {
                for k in 0..8 {
                    w8[k] -= a * v8[k];
                    acc[k] += w8[k] * w8[k];
                }
            }
            acc
        }
    }

    /// The same kernels on AVX registers: partial sums 0–3 in one, 4–7 in the other.
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    pub(super) mod avx {
        use super::Acc;
        use core::arch::x86_64::{
            __m256d, _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd,
            _mm256_setzero_pd, _mm256_storeu_pd, _mm256_sub_pd,
        };

        /// Inlined into the AVX kernels (it takes AVX registers).
        #[inline(always)]
        fn spill(lo: __m256d, hi: __m256d) -> Acc {
            let mut acc = [0.0; 8];
            // SAFETY: `acc` holds eight values.
            unsafe {
                _mm256_storeu_pd(acc.as_mut_ptr(), lo);
                _mm256_storeu_pd(acc.as_mut_ptr().add(4), hi);
            }
            acc
        }

        /// Safety: the CPU must have AVX.
        #[target_feature(enable = "avx")]
        pub(crate) unsafe fn dot(a: &[f64], b: &[f64]) -> Acc {
            let (mut lo, mut hi) = (_mm256_setzero_pd(), _mm256_setzero_pd());
            for (x, y) in a.chunks_exact(8).zip(b.chunks_exact(8)) {
                // SAFETY: each chunk holds eight values.
                unsafe {
                    let (x, y) = (x.as_ptr(), y.as_ptr());
                    lo = _mm256_add_pd(lo, _mm256_mul_pd(_mm256_loadu_pd(x), _mm256_loadu_pd(y)));
                    hi = _mm256_add_pd(
                        hi,
                        _mm256_mul_pd(_mm256_loadu_pd(x.add(4)), _mm256_loadu_pd(y.add(4))),
                    );
                }
            }
            spill(lo, hi)
        }

        /// `w −= a·v`, then the partial sums of `w·u` (of `w·w` without `u`).
        ///
        /// Safety: the CPU must have AVX.
        #[target_feature(enable = "avx")]
        pub(crate) unsafe fn subtract_dot(
            a: f64,
            v: &[f64],
            w: &mut [f64],
            u: Option<&[f64]>,
        ) -> Acc {
            let av = _mm256_set1_pd(a);
            let (mut lo, mut hi) = (_mm256_setzero_pd(), _mm256_setzero_pd());
            let n = w.len() / 8 * 8;
            assert!(v.len() >= n && u.is_none_or(|u| u.len() >= n));
            for c in (0..n).step_by(8) {
                // SAFETY: c + 8 ≤ n ≤ the length of w, v and u.
                unsafe {
                    let (wp, vp) = (w.as_mut_ptr().add(c), v.as_ptr().add(c));
                    let w0 =
                        _mm256_sub_pd(_mm256_loadu_pd(wp), _mm256_mul_pd(av, _mm256_loadu_pd(vp)));
                    let w1 = _mm256_sub_pd(
                        _mm256_loadu_pd(wp.add(4)),
                        _mm256_mul_pd(av, _mm256_loadu_pd(vp.add(4))),
                    );
                    _mm256_storeu_pd(wp, w0);
                    _mm256_storeu_pd(wp.add(4), w1);
                    let (u0, u1) = match u {
                        Some(u) => {
                            let up = u.as_ptr().add(c);
                            (_mm256_loadu_pd(up), _mm256_loadu_pd(up.add(4)))
                        }
                        None => (w0, w1),
                    };
                    lo = _mm256_add_pd(lo, _mm256_mul_pd(w0, u0));
                    hi = _mm256_add_pd(hi, _mm256_mul_pd(w1, u1));
                }
            }
            spill(lo, hi)
        }
    }
}

/// The sum of eight partial sums, pairwise.
#[inline(always)]
fn total(acc: &[f64; 8]) -> f64 {
    ((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7]))
}

/// A kernel written once in portable Rust, compiled twice: for the baseline and, run where the
/// CPU has it, for AVX: the same operations in the same order on wider registers (no FMA), so
/// the same bits either way. `avx_kernel! { DOCS fn name / portable(args) BODY }` defines
/// `name` (dispatching) and `portable` (the baseline, for tests).
macro_rules! avx_kernel {
    ($(#[$doc:meta])* $vis:vis fn $name:ident / $portable:ident $(<$lt:lifetime>)?
        ($($arg:ident : $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$doc])*
        #[inline]
        $vis fn $name $(<$lt>)? ($($arg: $ty),*) $(-> $ret)? {
            #[cfg(all(feature = "std", target_arch = "x86_64"))]
            if std::is_x86_feature_detected!("avx") {
                /// Safety: the CPU must have AVX.
                #[target_feature(enable = "avx")]
                unsafe fn avx $(<$lt>)? ($($arg: $ty),*) $(-> $ret)? {
                    $portable($($arg),*)
                }
                // SAFETY: this CPU has AVX.
                return unsafe { avx($($arg),*) };
            }
            $portable($($arg),*)
        }

        #[inline(always)]
        fn $portable $(<$lt>)? ($($arg: $ty),*) $(-> $ret)? $body
    };
}

pub(crate) use avx_kernel;

/// `‖a‖₂`.
#[inline]
pub(crate) fn norm(a: &[f64]) -> f64 {
    math::sqrt(dot(a, a))
}

avx_kernel! {
    /// `y += alpha·x`.
    pub(crate) fn axpy / axpy_portable(alpha: f64, x: &[f64], y: &mut [f64]) {
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi += alpha * xi;
        }
    }
}

avx_kernel! {
    /// `y *= alpha`.
    pub(crate) fn scale / scale_portable(alpha: f64, y: &mut [f64]) {
        y.iter_mut().for_each(|yi| *yi *= alpha)
    }
}

avx_kernel! {
    /// `out = alpha·x` (the same bits as copying `x` and [`scale`]-ing it).
    pub(crate) fn scaled / scaled_portable(alpha: f64, x: &[f64], out: &mut [f64]) {
        for (o, xi) in out.iter_mut().zip(x) {
            *o = xi * alpha;
        }
    }
}

avx_kernel! {
    /// `x = Σⱼ y[j]·vⱼ` for the first `y.len()` vectors of `n = x.len()` values laid end to end
    /// in `basis`: the sums taken in the order of j from zero, sixteen values at a time held
    /// across the vectors, so that each value of `x` is stored once (the same bits as `x = 0`
    /// then an [`axpy`] per vector).
    pub(crate) fn combine / combine_portable(y: &[f64], basis: &[f64], x: &mut [f64]) {
        const W: usize = 16;
        let n = x.len();
        let whole = n / W * W;
        let vectors = || basis.chunks_exact(n.max(1)).zip(y);
        for start in (0..whole).step_by(W) {
            let mut acc = [0.0; W];
            for (v, &yj) in vectors() {
                let v: &[f64; W] = v[start..start + W].try_into().unwrap();
                for k in 0..W {
                    acc[k] += yj * v[k];
                }
            }
            x[start..start + W].copy_from_slice(&acc);
        }
        for e in whole..n {
            let mut acc = 0.0;
            for (v, &yj) in vectors() {
                acc += yj * v[e];
            }
            x[e] = acc;
        }
    }
}

avx_kernel! {
    /// `out = x + dt·xdot`.
    pub(crate) fn advance / advance_portable(x: &[f64], xdot: &[f64], dt: f64, out: &mut [f64]) {
        for ((o, xi), di) in out.iter_mut().zip(x).zip(xdot) {
            *o = xi + dt * di;
        }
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
fn scatter_add(index: &[usize], kept: &[f64], scale: f64, full: &mut [f64]) {
    if index.len() == full.len() {
        return axpy(scale, kept, full);
    }
    for (k, &i) in kept.iter().zip(index) {
        full[i] += scale * k;
    }
}

/// `out = base + scale·(kept scattered to full[index])`: one pass when every index is kept.
#[inline]
fn step_kept(index: &[usize], base: &[f64], kept: &[f64], scale: f64, out: &mut [f64]) {
    if index.len() == base.len() {
        return advance(base, kept, scale, out);
    }
    out.copy_from_slice(base);
    scatter_add(index, kept, scale, out);
}

/// The index of the first non-finite value in `v`, if any. The check itself is branch-free (it
/// vectorises); only a failing vector is searched.
#[inline]
pub(crate) fn first_non_finite(v: &[f64]) -> Option<usize> {
    if any_non_finite(v) {
        v.iter().position(|x| !x.is_finite())
    } else {
        None
    }
}

avx_kernel! {
    /// Whether a value of `v` is not finite, branch-free: 0·x is ±0 for a finite x and NaN
    /// otherwise, and a NaN stays in the sums it enters (eight of them, so that the additions
    /// are independent and vectorise).
    fn any_non_finite / any_non_finite_portable(v: &[f64]) -> bool {
        let mut acc = [0.0; 8];
        let chunks = v.chunks_exact(8);
        let tail = chunks.remainder();
        for c in chunks {
            for k in 0..8 {
                acc[k] += 0.0 * c[k];
            }
        }
        for (a, x) in acc.iter_mut().zip(tail) {
            *a += 0.0 * x;
        }
        acc.iter().any(|a| a.is_nan())
    }
}

/// `y = (y − base)/h`; the position of a non-finite entry of the original `y`, if any (the
/// check rides along in the same pass; only a failing vector is searched, and a non-finite
/// entry stays non-finite in the quotient).
#[inline]
pub(crate) fn quotient(y: &mut [f64], base: &[f64], h: f64) -> Option<usize> {
    if quotient_kernel(y, base, h) {
        first_non_finite(y)
    } else {
        None
    }
}

avx_kernel! {
    /// [`quotient`]'s pass: whether a value of the original `y` was not finite.
    fn quotient_kernel / quotient_portable(y: &mut [f64], base: &[f64], h: f64) -> bool {
        let inv_h = 1.0 / h;
        let mut bad = false;
        for (yi, fi) in y.iter_mut().zip(base) {
            bad |= !yi.is_finite();
            *yi = (*yi - fi) * inv_h;
        }
        bad
    }
}

/// One trajectory's expansion along U̇ = U̇₀ + Σⱼ yⱼ·vⱼ: the rates
/// `(T(G(U̇₀)) − T)/h + Σⱼ yⱼ·(T(G(U̇₀ + vⱼ)) − T(G(U̇₀)))/h` into `rate`, with `stored` = T,
/// `base` = T(G(U̇₀)) and `response(j)` = T(G(U̇₀ + vⱼ)). Sixteen values at a time, their sums
/// held across the responses, so that each rate is stored once (a pass per response stored each
/// ten times; scattered into U, the closed-form dummies' rates were the update's slowest loop
/// outside the evaluations and GMRES). Sixteen rather than eight halves the fetches of each
/// response's slice (0.8 % of the mobile robot's update in instructions); thirty-two spills.
/// The responses' slices are fetched once, up to [`HOISTED`] at a time (more are taken in
/// passes that carry the sums through `rate`: the same additions in the same order).
pub(crate) fn expand<'r>(
    rate: &mut [f64],
    stored: &[f64],
    base: &[f64],
    response: impl Fn(usize) -> &'r [f64],
    coefficients: &[f64],
    h: f64,
) {
    let mut slices: [&[f64]; HOISTED] = [&[]; HOISTED];
    for (pass, ys) in coefficients.chunks(HOISTED).enumerate() {
        for (k, s) in slices[..ys.len()].iter_mut().enumerate() {
            *s = response(pass * HOISTED + k);
        }
        expand_kernel(rate, stored, base, &slices[..ys.len()], ys, h, pass == 0);
    }
    if coefficients.is_empty() {
        expand_kernel(rate, stored, base, &[], &[], h, true);
    }
}

/// The responses whose slices [`expand`] fetches in one pass (kmax up to this, beyond the
/// usual, in one).
const HOISTED: usize = 32;

avx_kernel! {
    /// [`expand`] on the `responses` of the `coefficients`, from the stored rate's finite
    /// difference where `first`, else from the sums carried in `rate`.
    fn expand_kernel / expand_portable(
        rate: &mut [f64],
        stored: &[f64],
        base: &[f64],
        responses: &[&[f64]],
        coefficients: &[f64],
        h: f64,
        first: bool,
    ) {
        const W: usize = 16;
        let inv_h = 1.0 / h;
        let whole = rate.len() / W * W;
        for start in (0..whole).step_by(W) {
            let at = start..start + W;
            let rate: &mut [f64; W] = (&mut rate[at.clone()]).try_into().unwrap();
            let old: &[f64; W] = stored[at.clone()].try_into().unwrap();
            let b: &[f64; W] = base[at.clone()].try_into().unwrap();
            let mut acc = *rate;
            if first {
                for k in 0..W {
                    acc[k] = (b[k] - old[k]) * inv_h;
                }
            }
            for (r, &y) in responses.iter().zip(coefficients) {
                let r: &[f64; W] = r[at.clone()].try_into().unwrap();
                let c = y * inv_h;
                for k in 0..W {
                    acc[k] += c * (r[k] - b[k]);
                }
            }
            *rate = acc;
        }
        for e in whole..rate.len() {
            let mut acc = if first {
                (base[e] - stored[e]) * inv_h
            } else {
                rate[e]
            };
            for (r, &y) in responses.iter().zip(coefficients) {
                acc += y * inv_h * (r[e] - base[e]);
            }
            rate[e] = acc;
        }
    }
}

/// The rows GMRES keeps of a vector in U's layout: per stage of `stride` values the `blocks`
/// (offset in the stage, length), then every value after the `stages` stages; `index` lists the
/// same rows one by one. Kernels given the blocks as constants (the stage layout of a model that
/// fixes its methods, see `Ocp::STAGE_METHODS`) copy each block whole.
#[derive(Debug, Clone, Copy)]
pub(crate) struct KeptRows<'a> {
    pub(crate) index: &'a [usize],
    pub(crate) blocks: [(usize, usize); 3],
    pub(crate) stride: usize,
    pub(crate) stages: usize,
}

impl KeptRows<'_> {
    /// The kept rows of a stage.
    #[inline(always)]
    fn per_stage(&self) -> usize {
        self.blocks.iter().map(|b| b.1).sum()
    }
}

/// The rows GMRES keeps of a vector in U's layout, the one selection its kernels take: listed one
/// by one (every row, or any increasing list), or by their blocks per stage (the closed-form
/// dummies condensed out; whole blocks, constants where the model fixes its stage layout).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Kept<'a> {
    /// Rows `index[k]`.
    Index(&'a [usize]),
    /// The same rows by their stage blocks.
    Blocks(KeptRows<'a>),
}

impl Kept<'_> {
    /// `out[k] = full[i]` for the k-th kept row i.
    #[inline(always)]
    pub(crate) fn gather(self, full: &[f64], out: &mut [f64]) {
        match self {
            Kept::Index(index) => gather(index, full, out),
            Kept::Blocks(rows) => gather_blocks(rows, full, out),
        }
    }

    /// `full[i] += scale·values[k]` for the k-th kept row i.
    #[inline(always)]
    pub(crate) fn scatter_add(self, values: &[f64], scale: f64, full: &mut [f64]) {
        match self {
            Kept::Index(index) => scatter_add(index, values, scale, full),
            Kept::Blocks(rows) => scatter_add_blocks(rows, values, scale, full),
        }
    }

    /// `out = base`, then `out[i] += scale·values[k]` for the k-th kept row i.
    #[inline(always)]
    pub(crate) fn step(self, base: &[f64], values: &[f64], scale: f64, out: &mut [f64]) {
        match self {
            Kept::Index(index) => step_kept(index, base, values, scale, out),
            Kept::Blocks(rows) => step_blocks(rows, base, values, scale, out),
        }
    }
}

/// `out[k] = (y[i] − base[i])/h` for the k-th kept row i, by the blocks of `kept`, `base` finite;
/// the position in `y` of the first kept row whose quotient is not finite (a non-finite entry,
/// or a quotient that overflows), if any. The check is a pass over `out` that vectorises.
#[inline(always)]
pub(crate) fn gather_quotient_blocks(
    kept: KeptRows<'_>,
    y: &[f64],
    base: &[f64],
    h: f64,
    out: &mut [f64],
) -> Option<usize> {
    let inv_h = 1.0 / h;
    let (stride, width) = (kept.stride, kept.per_stage());
    debug_assert_eq!(kept.index.len(), out.len());
    debug_assert_eq!(
        out.len() - kept.stages * width,
        y.len() - kept.stages * stride
    );
    let (ys, y_tail) = y.split_at(kept.stages * stride);
    let (bs, b_tail) = base.split_at(kept.stages * stride);
    let (os, o_tail) = out.split_at_mut(kept.stages * width);
    let stages = ys
        .chunks_exact(stride.max(1))
        .zip(bs.chunks_exact(stride.max(1)))
        .zip(os.chunks_exact_mut(width.max(1)));
    for ((ys, bs), os) in stages {
        let mut at = 0;
        for &(start, len) in &kept.blocks {
            let (yb, bb) = (&ys[start..start + len], &bs[start..start + len]);
            for ((o, y), b) in os[at..at + len].iter_mut().zip(yb).zip(bb) {
                *o = (y - b) * inv_h;
            }
            at += len;
        }
    }
    for ((o, y), b) in o_tail.iter_mut().zip(y_tail).zip(b_tail) {
        *o = (y - b) * inv_h;
    }
    first_non_finite(out).map(|k| kept.index[k])
}

/// [`gather`] by the blocks of `kept`: `out[k] = full[i]` for the k-th kept row i.
#[inline(always)]
fn gather_blocks(kept: KeptRows<'_>, full: &[f64], out: &mut [f64]) {
    let (stride, width) = (kept.stride, kept.per_stage());
    debug_assert_eq!(kept.index.len(), out.len());
    let (fs, f_tail) = full.split_at(kept.stages * stride);
    let (os, o_tail) = out.split_at_mut(kept.stages * width);
    let stages = fs
        .chunks_exact(stride.max(1))
        .zip(os.chunks_exact_mut(width.max(1)));
    for (fs, os) in stages {
        let mut at = 0;
        for &(start, len) in &kept.blocks {
            os[at..at + len].copy_from_slice(&fs[start..start + len]);
            at += len;
        }
    }
    o_tail.copy_from_slice(f_tail);
}

/// [`scatter_add`] by the blocks of `kept`: `full[i] += scale·kept_values[k]` for the k-th kept
/// row i.
#[inline(always)]
fn scatter_add_blocks(kept: KeptRows<'_>, kept_values: &[f64], scale: f64, full: &mut [f64]) {
    let (stride, width) = (kept.stride, kept.per_stage());
    debug_assert_eq!(kept.index.len(), kept_values.len());
    let (fs, f_tail) = full.split_at_mut(kept.stages * stride);
    let (ks, k_tail) = kept_values.split_at(kept.stages * width);
    let stages = fs
        .chunks_exact_mut(stride.max(1))
        .zip(ks.chunks_exact(width.max(1)));
    for (fs, ks) in stages {
        let mut at = 0;
        for &(start, len) in &kept.blocks {
            for (f, k) in fs[start..start + len].iter_mut().zip(&ks[at..at + len]) {
                *f += scale * k;
            }
            at += len;
        }
    }
    for (f, k) in f_tail.iter_mut().zip(k_tail) {
        *f += scale * k;
    }
}

/// [`step_kept`] by the blocks of `kept`: `out = base`, then `scale·kept_values` added to the
/// kept rows.
#[inline(always)]
fn step_blocks(kept: KeptRows<'_>, base: &[f64], kept_values: &[f64], scale: f64, out: &mut [f64]) {
    out.copy_from_slice(base);
    scatter_add_blocks(kept, kept_values, scale, out);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Where the CPU has AVX, its kernels give the portable kernels' bits (the dot products of
    /// GMRES' Gram–Schmidt, whichever path a machine takes).
    #[test]
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    fn the_avx_kernels_give_the_portable_kernels_bits() {
        if !std::is_x86_feature_detected!("avx") {
            return;
        }
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for n in [8, 16, 200, 504] {
            let v: Vec<f64> = (0..n).map(|_| next()).collect();
            let u: Vec<f64> = (0..n).map(|_| next() * 1e3).collect();
            let w0: Vec<f64> = (0..n).map(|_| next() * 1e-3).collect();
            let a = next();
            // SAFETY: the CPU has AVX (checked above).
            let fast = unsafe { lanes::avx::dot(&v, &u) };
            assert_eq!(
                fast.map(f64::to_bits),
                lanes::portable::dot(&v, &u).map(f64::to_bits)
            );
            let (mut w, mut w_fast) = (w0.clone(), w0.clone());
            let slow = lanes::portable::subtract_dot(a, &v, &mut w, &u);
            // SAFETY: as above.
            let fast = unsafe { lanes::avx::subtract_dot(a, &v, &mut w_fast, Some(&u)) };
            assert_eq!(fast.map(f64::to_bits), slow.map(f64::to_bits));
            assert_eq!(w_fast, w);
            let (mut w, mut w_fast) = (w0.clone(), w0.clone());
            let slow = lanes::portable::subtract_dot_self(a, &v, &mut w);
            // SAFETY: as above.
            let fast = unsafe { lanes::avx::subtract_dot(a, &v, &mut w_fast, None) };
            assert_eq!(fast.map(f64::to_bits), slow.map(f64::to_bits));
            assert_eq!(w_fast, w);
            // `scaled` is a copy `scale`d, on either path.
            let mut by_copy = u.clone();
            scale(a, &mut by_copy);
            let (mut out, mut out_portable) = (vec![0.0; n], vec![0.0; n]);
            scaled(a, &u, &mut out);
            scaled_portable(a, &u, &mut out_portable);
            assert_eq!((&out, &out_portable), (&by_copy, &by_copy));
            // The expansion, over three responses (n − 3 rates: a tail past the sixteens).
            let m = n - 3;
            let responses = [&v[..m], &u[..m], &w[..m]];
            let (y, stored) = ([0.3, -1.2, 2.5], &u[3..]);
            let (mut slow, mut fast) = (vec![0.0; m], vec![0.0; m]);
            expand_portable(&mut slow, stored, &v[3..], &responses[..], &y, 1e-8, true);
            expand(&mut fast, stored, &v[3..], |j| responses[j], &y, 1e-8);
            assert_eq!(fast, slow);
            let direct: Vec<f64> = (0..m)
                .map(|e| {
                    let mut acc = (v[3 + e] - stored[e]) * 1e8;
                    for (j, r) in responses.iter().enumerate() {
                        acc += y[j] * 1e8 * (r[e] - v[3 + e]);
                    }
                    acc
                })
                .collect();
            for (a, b) in slow.iter().zip(&direct) {
                assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{a} {b}");
            }
            // The combination of three vectors, and a scaling: the bits of an axpy per vector
            // from zero, and of the loop, on either path.
            let basis: Vec<f64> = [&v[..m], &u[..m], &w0[..m]].concat();
            let mut by_axpy = vec![0.0; m];
            for (vj, &yj) in basis.chunks_exact(m).zip(&y) {
                axpy(yj, vj, &mut by_axpy);
            }
            let (mut slow, mut fast) = (vec![1.0; m], vec![1.0; m]);
            combine_portable(&y, &basis, &mut slow);
            combine(&y, &basis, &mut fast);
            assert_eq!(
                slow.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                by_axpy.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
            assert_eq!(
                fast.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                by_axpy.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
            let (mut slow, mut fast) = (u.clone(), u.clone());
            scale_portable(a, &mut slow);
            scale(a, &mut fast);
            let by_loop: Vec<f64> = u.iter().map(|x| x * a).collect();
            assert_eq!(slow, by_loop);
            assert_eq!(fast, by_loop);
            let (mut slow, mut fast) = (u.clone(), u.clone());
            axpy_portable(a, &v, &mut slow);
            axpy(a, &v, &mut fast);
            assert_eq!(fast, slow);
            advance_portable(&u, &v, a, &mut slow);
            advance(&u, &v, a, &mut fast);
            assert_eq!(fast, slow);
            let (mut slow, mut fast) = (u.clone(), u.clone());
            assert!(!quotient_portable(&mut slow, &v, 1e-8));
            assert!(!quotient_kernel(&mut fast, &v, 1e-8));
            assert_eq!(fast, slow);
            for bad in [f64::NAN, f64::INFINITY] {
                let mut w = u.clone();
                w[n / 2] = bad;
                assert!(any_non_finite(&w) && any_non_finite_portable(&w));
                assert_eq!(first_non_finite(&w), Some(n / 2));
                assert!(quotient_kernel(&mut w.clone(), &v, 1e-8));
                assert_eq!(quotient(&mut w, &v, 1e-8), Some(n / 2));
            }
            assert!(!any_non_finite(&u) && !any_non_finite_portable(&u));
        }
    }

    /// The expansion over more responses than one pass takes: the bits of its formula summed in
    /// the order of the responses, blocks and tail.
    #[test]
    fn the_expansion_in_passes_is_its_formula() {
        let (n, m) = (37, HOISTED + 9);
        let value = |j: usize, e: usize| ((j * 31 + e * 7) as f64 * 0.37).sin();
        let responses: Vec<Vec<f64>> = (0..m)
            .map(|j| (0..n).map(|e| value(j, e)).collect())
            .collect();
        let base: Vec<f64> = (0..n).map(|e| value(m, e)).collect();
        let stored: Vec<f64> = (0..n).map(|e| value(m + 1, e)).collect();
        let y: Vec<f64> = (0..m).map(|j| 1e-3 * value(m + 2, j)).collect();
        let h = 1e-8;
        let mut rate = vec![0.0; n];
        expand(&mut rate, &stored, &base, |j| &responses[j], &y, h);
        let inv_h = 1.0 / h;
        for e in 0..n {
            let mut acc = (base[e] - stored[e]) * inv_h;
            for (r, &yj) in responses.iter().zip(&y) {
                acc += yj * inv_h * (r[e] - base[e]);
            }
            assert_eq!(rate[e].to_bits(), acc.to_bits(), "{e}");
        }
        // No responses: the stored rate's finite difference alone.
        expand(&mut rate, &stored, &base, |j| &responses[j], &[], h);
        for e in 0..n {
            assert_eq!(rate[e], (base[e] - stored[e]) * inv_h);
        }
    }

    /// The kernels against their formulas, tails included.
    #[test]
    fn the_dot_kernels_compute_their_formulas() {
        for n in [0, 3, 8, 13, 29] {
            let v: Vec<f64> = (0..n).map(|i| 0.5 + i as f64).collect();
            let u: Vec<f64> = (0..n).map(|i| 2.0 - 0.25 * i as f64).collect();
            let w0: Vec<f64> = (0..n).map(|i| (i * i) as f64).collect();
            let exact = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>();
            assert_eq!(dot(&v, &u), exact(&v, &u), "{n}");
            // A non-finite value anywhere, in the chunks of eight or the tail, is found; huge
            // finite values are not taken for one.
            assert_eq!(first_non_finite(&[f64::MAX; 13]), None);
            for p in 0..n {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut x = v.clone();
                    x[p] = bad;
                    assert!(any_non_finite(&x) && any_non_finite_portable(&x), "{n} {p}");
                    assert_eq!(first_non_finite(&x), Some(p));
                }
            }
            let after: Vec<f64> = w0.iter().zip(&v).map(|(w, v)| w - 1.5 * v).collect();
            let mut w = w0.clone();
            assert_eq!(subtract_dot(1.5, &v, &mut w, &u), exact(&after, &u), "{n}");
            assert_eq!(w, after);
            let mut w = w0.clone();
            assert_eq!(
                subtract_dot_self(1.5, &v, &mut w),
                exact(&after, &after),
                "{n}"
            );
        }
    }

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

    /// One stage of four rows, keeping `blocks`.
    fn one_stage<'a>(index: &'a [usize], blocks: [(usize, usize); 3]) -> KeptRows<'a> {
        KeptRows {
            index,
            blocks,
            stride: 4,
            stages: 1,
        }
    }

    #[test]
    fn a_gathered_quotient_reads_only_its_rows() {
        let (y, base) = ([2.0, f64::NAN, 5.0, 9.0], [1.0; 4]);
        let mut out = [0.0; 2];
        // Row 1 is not read: its NaN does not count.
        let rows = one_stage(&[2, 3], [(2, 2), (0, 0), (0, 0)]);
        assert_eq!(gather_quotient_blocks(rows, &y, &base, 0.5, &mut out), None);
        assert_eq!(out, [8.0, 16.0]);
        let y = [2.0, f64::NAN, f64::INFINITY, 9.0];
        let rows = one_stage(&[0, 2, 3], [(0, 1), (2, 2), (0, 0)]);
        assert_eq!(
            gather_quotient_blocks(rows, &y, &base, 0.5, &mut [0.0; 3]),
            Some(2)
        );
        // Finite entries whose quotient overflows count too.
        let (y, base) = ([0.0, f64::MAX, 0.0, 0.0], [0.0, -f64::MAX, 0.0, 0.0]);
        let rows = one_stage(&[0, 1], [(0, 2), (0, 0), (0, 0)]);
        assert_eq!(
            gather_quotient_blocks(rows, &y, &base, 0.5, &mut [0.0; 2]),
            Some(1)
        );
    }
}
