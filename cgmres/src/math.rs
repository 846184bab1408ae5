//! Elementary functions for model code and the solver's kernels, the same with and without the
//! standard library.
//!
//! Sine and cosine are the `libm` crate's, within one ulp of the system library's and, being
//! Rust, inlined into the solver's stage loops (`sin_cos` 9.5 against 10.9 ns a call in
//! isolation, `cartpole_model/sin_cos_*` in the benchmarks; switching the generated code to them
//! made the derived cart-pole's update 7 % faster). The others are the standard library's with
//! the `std` feature and `libm`'s without it (`no_std`). `#[derive(Ocp)]` writes every function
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
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

/// sin x.
#[inline(always)]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// cos x.
#[inline(always)]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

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
}
