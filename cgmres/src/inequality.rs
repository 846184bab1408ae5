//! The terms an inequality adds: the log barrier, the dummy-input equality ψ(z) + s² = 0, or the
//! semi-smooth Fischer–Burmeister condition on a multiplier.

use crate::ocp::Inequality;

/// The barrier `−ε·[ln(z − lower) + ln(upper − z)]` (finite bounds only), or `None` outside its
/// domain.
pub(crate) fn barrier(spec: &Inequality, z: f64) -> Option<f64> {
    let eps = spec.method.weight();
    let mut b = 0.0;
    if spec.lower.is_finite() {
        let d = z - spec.lower;
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        b -= eps * d.ln();
    }
    if spec.upper.is_finite() {
        let d = spec.upper - z;
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        b -= eps * d.ln();
    }
    Some(b)
}

/// d(barrier)/dz, for z inside the domain.
pub(crate) fn barrier_slope(spec: &Inequality, z: f64) -> f64 {
    let eps = spec.method.weight();
    let mut g = 0.0;
    if spec.lower.is_finite() {
        g -= eps / (z - spec.lower);
    }
    if spec.upper.is_finite() {
        g += eps / (spec.upper - z);
    }
    g
}

/// ψ(z), non-positive exactly on the feasible set: `(z − lo)(z − hi)` for a box, `lo − z` or
/// `z − hi` for one bound.
pub(crate) fn psi(spec: &Inequality, z: f64) -> f64 {
    Psi::of(spec).value(z)
}

/// ψ in one branch-free form for the three kinds of bound, `ψ(z) = (z − p)·(q·z − r)`:
/// p = lo, q = 1, r = hi for a box; p = lo, q = 0, r = 1 for a lower bound (lo − z); p = hi,
/// q = 0, r = −1 for an upper one (z − hi). Each is exact: the stage loops read it without
/// asking which bounds are finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Psi {
    p: f64,
    q: f64,
    r: f64,
}

impl Psi {
    pub(crate) fn of(spec: &Inequality) -> Self {
        match (spec.lower.is_finite(), spec.upper.is_finite()) {
            (true, true) => Psi {
                p: spec.lower,
                q: 1.0,
                r: spec.upper,
            },
            (true, false) => Psi {
                p: spec.lower,
                q: 0.0,
                r: 1.0,
            },
            _ => Psi {
                p: spec.upper,
                q: 0.0,
                r: -1.0,
            },
        }
    }

    #[inline(always)]
    pub(crate) fn value(self, z: f64) -> f64 {
        (z - self.p) * (self.q * z - self.r)
    }

    #[inline(always)]
    pub(crate) fn slope(self, z: f64) -> f64 {
        2.0 * self.q * z - self.q * self.p - self.r
    }
}

/// The smallest magnitude a dummy input is given where its inequality is active or violated.
pub(crate) const S_MIN: f64 = 1e-3;

/// The consistent dummy input and multiplier for a given z: `s = √max(−ψ, s_min²)` and, from
/// ∂H/∂s = 2μs − r = 0, `μ = r / (2s)`.
pub(crate) fn consistent_dummy(spec: &Inequality, z: f64) -> (f64, f64) {
    let s = (-psi(spec, z)).max(S_MIN * S_MIN).sqrt();
    (s, spec.method.weight() / (2.0 * s))
}

/// The slack g of a one-sided inequality (z − lower, or upper − z) and dg/dz (±1).
pub(crate) fn slack(spec: &Inequality, z: f64) -> (f64, f64) {
    Slack::of(spec).at(z)
}

/// The slack in one branch-free form, `g = σ·(z − bound)` with σ = ±1 (exact for both sides).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Slack {
    bound: f64,
    sign: f64,
}

impl Slack {
    pub(crate) fn of(spec: &Inequality) -> Self {
        if spec.lower.is_finite() {
            Slack {
                bound: spec.lower,
                sign: 1.0,
            }
        } else {
            Slack {
                bound: spec.upper,
                sign: -1.0,
            }
        }
    }

    /// g and dg/dz.
    #[inline(always)]
    pub(crate) fn at(self, z: f64) -> (f64, f64) {
        (self.sign * (z - self.bound), self.sign)
    }
}

/// The smoothed Fischer–Burmeister function `ν + g − √(ν² + g² + ε)`.
pub(crate) fn fischer_burmeister(nu: f64, g: f64, eps: f64) -> f64 {
    nu + g - (nu * nu + g * g + eps).sqrt()
}

/// The multiplier on the smoothed complementarity curve for slack g: ν = ε/(2g), with g floored
/// at √ε where the guess violates the constraint.
pub(crate) fn consistent_multiplier(spec: &Inequality, z: f64) -> f64 {
    let eps = spec.method.weight();
    let g = slack(spec, z).0.max(eps.sqrt());
    eps / (2.0 * g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ocp::Method;

    fn slope_fd(f: impl Fn(f64) -> f64, z: f64) -> f64 {
        let h = 1e-6;
        (f(z + h) - f(z - h)) / (2.0 * h)
    }

    #[test]
    fn slopes_match_finite_differences() {
        let specs = [
            Inequality::new(-1.0, 2.0, Method::Barrier { weight: 0.3 }),
            Inequality::at_least(0.5, Method::Barrier { weight: 0.3 }),
            Inequality::at_most(0.5, Method::Barrier { weight: 0.3 }),
        ];
        for spec in specs {
            for z in [-0.4, 0.1, 0.3] {
                let fd = slope_fd(|z| barrier(&spec, z).unwrap_or(f64::NAN), z);
                if fd.is_finite() {
                    assert!((fd - barrier_slope(&spec, z)).abs() < 1e-6);
                }
                let fd = slope_fd(|z| psi(&spec, z), z);
                assert!((fd - Psi::of(&spec).slope(z)).abs() < 1e-8);
            }
        }
    }

    #[test]
    fn the_branch_free_forms_are_the_bounds_own() {
        let m = Method::Dummy { weight: 0.1 };
        for z in [-3.25, -0.5, 0.0, 0.7, 2.0, 11.5] {
            assert_eq!(
                psi(&Inequality::new(-1.0, 2.0, m), z),
                (z + 1.0) * (z - 2.0)
            );
            assert_eq!(psi(&Inequality::at_least(0.5, m), z), 0.5 - z);
            assert_eq!(psi(&Inequality::at_most(0.5, m), z), z - 0.5);
            assert_eq!(
                Psi::of(&Inequality::new(-1.0, 2.0, m)).slope(z),
                2.0 * z + 1.0 - 2.0
            );
            assert_eq!(Psi::of(&Inequality::at_least(0.5, m)).slope(z), -1.0);
            assert_eq!(Psi::of(&Inequality::at_most(0.5, m)).slope(z), 1.0);
            assert_eq!(slack(&Inequality::at_least(0.5, m), z), (z - 0.5, 1.0));
            assert_eq!(slack(&Inequality::at_most(0.5, m), z), (0.5 - z, -1.0));
        }
    }

    #[test]
    fn barrier_domain_and_feasible_sign() {
        let spec = Inequality::new(0.0, 1.0, Method::Dummy { weight: 0.1 });
        assert!(barrier(&spec, 0.0).is_none());
        assert!(barrier(&spec, 1.5).is_none());
        assert!(barrier(&spec, f64::NAN).is_none());
        assert!(psi(&spec, 0.5) < 0.0 && psi(&spec, 1.5) > 0.0);
        let fb = Inequality::at_least(1.0, Method::SemiSmooth { weight: 0.01 });
        for z in [1.5, 3.0, 0.5] {
            let nu = consistent_multiplier(&fb, z);
            let g = slack(&fb, z).0;
            if g > 0.0 {
                assert!(fischer_burmeister(nu, g, 0.01).abs() < 1e-15);
            } else {
                assert!(nu > 0.0 && nu.is_finite());
            }
        }
        assert_eq!(
            slack(&Inequality::at_most(2.0, fb.method), 0.5),
            (1.5, -1.0)
        );
        let (s, mu) = consistent_dummy(&spec, 0.5);
        assert!((psi(&spec, 0.5) + s * s).abs() < 1e-15);
        assert!((2.0 * mu * s - 0.1).abs() < 1e-15);
    }
}
