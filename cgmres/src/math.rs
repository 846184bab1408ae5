//! Elementary functions for model code and the solver's kernels, the same with and without the
//! standard library.
//!
//! Sine and cosine are Rust, inlined into the solver's stage loops. For |x| ≤ π/4 they are a
//! polynomial pair of this module, within 0.77 ulp of the exact values (measured against
//! 200-bit arithmetic at 2·10⁵ points); the mobile robot's update is 3–5 % faster than through
//! `libm`. Beyond π/4 they are the `libm` crate's, within one ulp of the system library's
//! (`sin_cos` 9.5 against 10.9 ns a call in isolation, `cartpole_model/sin_cos_*` in the
//! benchmarks; switching the generated code to them made the derived cart-pole's update 7 %
//! faster). The others are the standard library's with the `std` feature and `libm`'s without
//! it (`no_std`). `#[derive(Ocp)]` writes every function
//! through this module; hand-written models can use it too, and then build either way.
//!
//! ```
//! let (s, c) = cgmres::math::sin_cos(0.5);
//! assert!((s - 0.5f64.sin()).abs() < 1e-15 && (c - 0.5f64.cos()).abs() < 1e-15);
//! assert_eq!(cgmres::math::powi(2.0, -3), 0.125);
//! ```

/// Functions of one argument: the standard library's method with `std`, `libm`'s without.
macro_rules! unary {
    ($($(#[$doc:meta])* $name:ident => $libm:ident;)*) => {$(
        $(#[$doc])*
        #[inline(always)]
        pub fn $name(x: f64) -> f64 {
            #[cfg(feature = "std")]
            {
                x.$name()
            }
            #[cfg(not(feature = "std"))]
            {
                libm::$libm(x)
            }
        }
    )*};
}

/// Functions of two arguments, likewise.
macro_rules! binary {
    ($($(#[$doc:meta])* $name:ident => $libm:ident;)*) => {$(
        $(#[$doc])*
        #[inline(always)]
        pub fn $name(x: f64, y: f64) -> f64 {
            #[cfg(feature = "std")]
            {
                x.$name(y)
            }
            #[cfg(not(feature = "std"))]
            {
                libm::$libm(x, y)
            }
        }
    )*};
}

unary! {
    /// √x.
    sqrt => sqrt;
    /// eˣ.
    exp => exp;
    /// ln x.
    ln => log;
    /// log₁₀ x.
    log10 => log10;
    /// tan x.
    tan => tan;
    /// asin x.
    asin => asin;
    /// acos x.
    acos => acos;
    /// atan x.
    atan => atan;
    /// sinh x.
    sinh => sinh;
    /// cosh x.
    cosh => cosh;
    /// tanh x.
    tanh => tanh;
}

binary! {
    /// atan2(x, y): the angle of the point (y, x), as `x.atan2(y)` writes it.
    atan2 => atan2;
    /// xʸ.
    powf => pow;
    /// √(x² + y²) without overflow.
    hypot => hypot;
}

/// |x|.
#[inline(always)]
pub fn abs(x: f64) -> f64 {
    x.abs()
}

/// The sign of x: 1 for +0 and positive x, −1 for −0 and negative x, NaN for NaN.
#[inline(always)]
pub fn signum(x: f64) -> f64 {
    x.signum()
}

/// xⁿ for an integer n (by repeated squaring without `std`).
#[inline(always)]
pub fn powi(x: f64, n: i32) -> f64 {
    #[cfg(feature = "std")]
    {
        x.powi(n)
    }
    #[cfg(not(feature = "std"))]
    {
        let (mut base, mut k, mut r) = (x, n.unsigned_abs(), 1.0);
        while k > 0 {
            if k & 1 == 1 {
                r *= base;
            }
            base *= base;
            k >>= 1;
        }
        if n < 0 {
            1.0 / r
        } else {
            r
        }
    }
}

/// sin x and cos x, sharing one argument reduction.
///
/// For |x| ≤ π/4 (no reduction needed) both come from one inlined polynomial pair; beyond it
/// they are `libm`'s. Tested within one ulp of the system library (measured: within 0.77 ulp
/// of the exact values up to π/4, see the module's documentation).
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if abs(x) <= core::f64::consts::FRAC_PI_4 {
        sin_cos_small(x)
    } else {
        libm::sincos(x)
    }
}

/// sin x.
#[inline(always)]
pub fn sin(x: f64) -> f64 {
    if abs(x) <= core::f64::consts::FRAC_PI_4 {
        sin_cos_small(x).0
    } else {
        libm::sin(x)
    }
}

/// cos x.
#[inline(always)]
pub fn cos(x: f64) -> f64 {
    if abs(x) <= core::f64::consts::FRAC_PI_4 {
        sin_cos_small(x).1
    } else {
        libm::cos(x)
    }
}

/// (sin y, cos y) for |y| ≤ π/4: Taylor polynomials through y¹⁷ and y¹⁶ (the first terms
/// left out are below 10⁻¹⁷ there), evaluated in Estrin's scheme: its shorter dependency
/// chain made the mobile robot's update faster where Horner's, with fewer instructions, did not
/// (BENCHMARKS.md, 2026-12-23 evening). cos y = 1 − y²/2 + …, with the rounding error of
/// 1 − y²/2 carried into the sum.
#[inline(always)]
fn sin_cos_small(y: f64) -> (f64, f64) {
    // Below 2⁻²⁷, sin y rounds to y and cos y to 1; this also keeps sin(−0) = −0.
    if abs(y) < SIN_COS_TINY {
        return (y, 1.0);
    }
    let [s1, s2, s3, s4, s5, s6, s7, s8] = SIN_TAYLOR;
    let [c1, c2, c3, c4, c5, c6, c7] = COS_TAYLOR;
    let z = y * y;
    let z2 = z * z;
    let z4 = z2 * z2;
    // sin y = y + y·z·(−1/3! + z/5! − z²/7! + …).
    let ps = (s1 + z * s2) + z2 * (s3 + z * s4) + z4 * ((s5 + z * s6) + z2 * (s7 + z * s8));
    let s = y + (y * z) * ps;
    // cos y = 1 − z/2 + z²·(1/4! − z/6! + …).
    let pc = (c1 + z * c2) + z2 * (c3 + z * c4) + z4 * ((c5 + z * c6) + z2 * c7);
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + (((1.0 - w) - hz) + z2 * pc);
    (s, c)
}

/// Below this |y|, [`sin_cos_small`] gives (y, 1).
pub(crate) const SIN_COS_TINY: f64 = 1.0 / 134_217_728.0;

/// sin y's Taylor coefficients from −1/3! to 1/17!, each 1/n! rounded once (n! is exact).
pub(crate) const SIN_TAYLOR: [f64; 8] = [
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5_040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
    1.0 / 355_687_428_096_000.0,
];

/// cos y's Taylor coefficients from 1/4! to 1/16!.
pub(crate) const COS_TAYLOR: [f64; 7] = [
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
];

/// softplus(x) = ln(1 + eˣ), the smooth ramp (→ 0 for x → −∞, → x for x → +∞), without
/// overflow or cancellation. `#[derive(Ocp)]` writes `x.softplus()` with it; its derivative is
/// [`logistic`].
///
/// ```
/// assert!((cgmres::math::softplus(0.0) - 2f64.ln()).abs() < 1e-16);
/// assert_eq!(cgmres::math::softplus(800.0), 800.0);
/// ```
#[inline]
pub fn softplus(x: f64) -> f64 {
    if x > 0.0 {
        x + libm::log1p(libm::exp(-x))
    } else {
        libm::log1p(libm::exp(x))
    }
}

/// logistic(x) = 1/(1 + e⁻ˣ), the derivative of [`softplus`], without overflow.
///
/// ```
/// assert_eq!(cgmres::math::logistic(0.0), 0.5);
/// assert_eq!(cgmres::math::logistic(-800.0), 0.0);
/// ```
#[inline]
pub fn logistic(x: f64) -> f64 {
    if x >= 0.0 {
        1.0 / (1.0 + libm::exp(-x))
    } else {
        let e = libm::exp(x);
        e / (1.0 + e)
    }
}

#[cfg(test)]
mod tests {
    /// The distance in ulps between two finite doubles of the same sign.
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn sine_and_cosine_are_within_one_ulp_of_the_system_library() {
        let mut worst = 0;
        for i in 0..400_001 {
            let x = -20.0 + i as f64 * 1e-4;
            let (s, c) = super::sin_cos(x);
            let (s0, c0) = x.sin_cos();
            for (a, b) in [(s, s0), (c, c0), (super::sin(x), s0), (super::cos(x), c0)] {
                // Across a sign change the bit distance means nothing; compare there by value.
                let d = if a.signum() == b.signum() {
                    ulps(a, b)
                } else {
                    u64::from((a - b).abs() > f64::EPSILON)
                };
                worst = worst.max(d);
            }
        }
        assert!(worst <= 1, "{worst} ulps");
    }

    #[test]
    fn the_inlined_polynomials_are_within_one_ulp_of_the_system_library_up_to_a_quarter_turn() {
        // Where the polynomials replace libm's (|x| ≤ π/4), densely, at its edges and at the
        // cut below which sin x is x.
        let quarter = core::f64::consts::FRAC_PI_4;
        let mut xs: Vec<f64> = (0..=200_000)
            .map(|i| quarter * (i as f64 / 100_000.0 - 1.0))
            .collect();
        for edge in [quarter, 1.0 / 134_217_728.0] {
            let b = edge.to_bits();
            xs.extend(
                (b - 8..=b + 8).flat_map(|bits| [f64::from_bits(bits), -f64::from_bits(bits)]),
            );
        }
        for x in xs {
            let (s, c) = super::sin_cos(x);
            assert_eq!(super::sin(x).to_bits(), s.to_bits(), "sin({x:e})");
            assert_eq!(super::cos(x).to_bits(), c.to_bits(), "cos({x:e})");
            let (s0, c0) = x.sin_cos();
            if s0 != 0.0 {
                assert!(ulps(s, s0) <= 1, "sin({x:e}) = {s:e}, not {s0:e}");
            }
            assert!(ulps(c, c0) <= 1, "cos({x:e}) = {c:e}, not {c0:e}");
        }
    }

    #[test]
    fn signed_zeros_subnormals_and_non_finite_arguments_are_the_system_librarys() {
        for x in [0.0, -0.0, f64::MIN_POSITIVE, -5e-324, 1e-300] {
            let (s, c) = super::sin_cos(x);
            assert_eq!(s.to_bits(), x.to_bits(), "sin({x:e})");
            assert_eq!(c, 1.0);
        }
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (s, c) = super::sin_cos(x);
            assert!(s.is_nan() && c.is_nan(), "sin_cos({x}) = ({s}, {c})");
        }
    }
}
