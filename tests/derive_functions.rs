//! Every function the derive accepts beyond the first set (sinh, cosh, asin, acos, atan, log10,
//! softplus, hypot, min, max, clamp) against the same math on dual numbers, written with
//! independent formulas, at seeded random points away from the kinks of min, max and clamp.

mod common;

use cgmres::Ocp;
use cgmres_testkit::dual::{Auto, Model, Scalar};
use cgmres_testkit::fixtures::Lcg;
use common::compare_within;

#[derive(Ocp)]
#[ocp(states(a, b, c), inputs(u, v))]
#[ocp(
    dynamics(
        a = a.sinh() * b.cosh() + (0.5 * c).asin() - u.hypot(b),
        b = (0.4 * a).acos() * v + (a * b).atan() + c.abs().max(0.3).log10(),
        c = (a - b).softplus() + u.min(v) * c + (k * a).clamp(-0.5, 0.5),
    ),
    stage_cost = 0.5 * (a.powi(2) + b.powi(2) + c.powi(2)) + (u * v).softplus() + u.powi(2) + v.hypot(a),
    terminal_cost = (a.cosh() + b.sinh().powi(2)).log10() + c.max(a),
)]
struct Functions {
    k: f64,
}

struct Oracle;

fn min<S: Scalar>(a: S, b: S) -> S {
    if a.value() <= b.value() {
        a
    } else {
        b
    }
}

fn max<S: Scalar>(a: S, b: S) -> S {
    if a.value() >= b.value() {
        a
    } else {
        b
    }
}

fn sinh<S: Scalar>(a: S) -> S {
    S::from(0.5) * (a.exp() - (-a).exp())
}

fn cosh<S: Scalar>(a: S) -> S {
    S::from(0.5) * (a.exp() + (-a).exp())
}

fn asin<S: Scalar>(a: S) -> S {
    (a / (S::from(1.0) - a * a).sqrt()).atan()
}

fn softplus<S: Scalar>(a: S) -> S {
    (S::from(1.0) + a.exp()).ln()
}

fn hypot<S: Scalar>(a: S, b: S) -> S {
    (a * a + b * b).sqrt()
}

fn log10<S: Scalar>(a: S) -> S {
    a.ln() / S::from(std::f64::consts::LN_10)
}

fn abs<S: Scalar>(a: S) -> S {
    (a * a).sqrt()
}

const K: f64 = 1.7;

impl Model for Oracle {
    const NX: usize = 3;
    const NU: usize = 2;
    fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], dx: &mut [S]) {
        let (a, b, c) = (x[0], x[1], x[2]);
        let (p, q) = (u[0], u[1]);
        let half = S::from(0.5);
        dx[0] = sinh(a) * cosh(b) + asin(half * c) - hypot(p, b);
        let acos = S::from(std::f64::consts::FRAC_PI_2) - asin(S::from(0.4) * a);
        dx[1] = acos * q + (a * b).atan() + log10(max(abs(c), S::from(0.3)));
        let clamp = min(max(S::from(K) * a, S::from(-0.5)), S::from(0.5));
        dx[2] = softplus(a - b) + min(p, q) * c + clamp;
    }
    fn l<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64]) -> S {
        let (a, b, c) = (x[0], x[1], x[2]);
        S::from(0.5) * (a * a + b * b + c * c)
            + softplus(u[0] * u[1])
            + u[0] * u[0]
            + hypot(u[1], a)
    }
    fn phi<S: Scalar>(&self, _t: f64, x: &[S], _w: &[f64]) -> S {
        let (a, b, c) = (x[0], x[1], x[2]);
        let s = sinh(b);
        log10(cosh(a) + s * s) + max(c, a)
    }
}

/// Whether any min, max or clamp of the model is within `gap` of its kink at (x, u).
fn near_kink(x: &[f64; 3], u: &[f64; 2], gap: f64) -> bool {
    let [a, _, c] = *x;
    [
        c.abs() - 0.3,
        u[0] - u[1],
        K * a + 0.5,
        K * a - 0.5,
        c - a,
        c,
    ]
    .iter()
    .any(|d| d.abs() < gap)
}

#[test]
fn every_new_function_matches_the_dual_number_oracle() {
    let derived = Functions { k: K };
    let oracle = Auto(Oracle);
    let mut rng = Lcg(17);
    let mut checked = 0;
    while checked < 300 {
        let x = [
            rng.uniform(-1.2, 1.2),
            rng.uniform(-1.2, 1.2),
            rng.uniform(-1.5, 1.5),
        ];
        let u = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        if near_kink(&x, &u, 1e-3) {
            continue;
        }
        compare_within(&derived, &oracle, &x, &u, &[], 0.0, &mut rng, 1e-9);
        checked += 1;
    }
}

/// At a kink the derivative is one-sided, as documented: max(a, b) at a = b takes a's.
#[test]
fn a_kink_takes_the_documented_side() {
    #[derive(Ocp)]
    #[ocp(states(x, y), inputs(u), dynamics(x = x.max(y), y = x.min(y) + u), stage_cost = u * u)]
    struct Kink {}
    let m = Kink {};
    let (mut gx, mut gu) = ([0.0; 2], [0.0; 1]);
    // λ = (1, 0): ∂max(x, y)/∂(x, y) at x = y.
    m.f_vjp(0.0, &[0.7, 0.7], &[0.0], &[], &[1.0, 0.0], &mut gx, &mut gu);
    assert_eq!(gx, [1.0, 0.0]);
    // λ = (0, 1): ∂min(x, y)/∂(x, y) at x = y takes y's.
    let mut gx = [0.0; 2];
    m.f_vjp(0.0, &[0.7, 0.7], &[0.0], &[], &[0.0, 1.0], &mut gx, &mut gu);
    assert_eq!(gx, [0.0, 1.0]);
}
