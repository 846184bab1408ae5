//! `cgmres::math` as this crate builds it (`cargo test -p cgmres-embedded`: without std, every
//! function libm's, and `powi` by repeated squaring) against the standard library's functions.

use cgmres::math;

/// The relative difference, floored at 1 for values near zero.
fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 4.0 * f64::EPSILON * b.abs().max(1.0)
}

/// A function of one argument.
type Unary = fn(f64) -> f64;

#[test]
fn every_function_matches_the_standard_library() {
    let unary: [(&str, Unary, Unary, f64, f64); 14] = [
        ("sqrt", math::sqrt, f64::sqrt, 0.0, 50.0),
        ("exp", math::exp, f64::exp, -20.0, 20.0),
        ("ln", math::ln, f64::ln, 1e-3, 50.0),
        ("log10", math::log10, f64::log10, 1e-3, 50.0),
        ("tan", math::tan, f64::tan, -1.5, 1.5),
        ("asin", math::asin, f64::asin, -1.0, 1.0),
        ("acos", math::acos, f64::acos, -1.0, 1.0),
        ("atan", math::atan, f64::atan, -20.0, 20.0),
        ("sinh", math::sinh, f64::sinh, -5.0, 5.0),
        ("cosh", math::cosh, f64::cosh, -5.0, 5.0),
        ("tanh", math::tanh, f64::tanh, -5.0, 5.0),
        ("abs", math::abs, f64::abs, -5.0, 5.0),
        ("sin", math::sin, f64::sin, -20.0, 20.0),
        ("cos", math::cos, f64::cos, -20.0, 20.0),
    ];
    for (name, ours, std, lo, hi) in unary {
        for i in 0..=1000 {
            let x = lo + (hi - lo) * i as f64 / 1000.0;
            assert!(
                close(ours(x), std(x)),
                "{name}({x}): {} vs {}",
                ours(x),
                std(x)
            );
        }
    }
    for i in 0..=200 {
        let (x, y) = (-3.0 + 0.03 * i as f64, 2.0 - 0.02 * i as f64);
        assert!(close(math::atan2(x, y), x.atan2(y)), "atan2({x}, {y})");
        assert!(close(math::hypot(x, y), x.hypot(y)), "hypot({x}, {y})");
        assert!(
            close(math::powf(x.abs(), y), x.abs().powf(y)),
            "powf({x}, {y})"
        );
        for n in [-7, -2, -1, 0, 1, 2, 3, 5, 8, 13] {
            assert!(close(math::powi(x, n), x.powi(n)), "powi({x}, {n})");
        }
    }
    assert_eq!(math::signum(-0.0), -1.0);
    assert_eq!(math::signum(2.0), 1.0);
}
