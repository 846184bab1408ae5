//! Property tests of the symbolic engine on random expression trees built from every supported
//! function: the graph's gradient against forward-mode dual numbers, and factoring and the
//! schedule of shared subexpressions against the graph's own value, to 1e-9 relative wherever
//! the expression is defined (finite) at the point.

use std::collections::HashMap;

use cgmres_symbolic::{factor, gradient, schedule, Func, Graph, Id, Sym};
use cgmres_testkit::dual::{Dual, Scalar};
use proptest::prelude::*;

type D = Dual<f64>;

/// An expression over three variables.
#[derive(Debug, Clone)]
enum E {
    X(usize),
    C(f64),
    Add(Box<E>, Box<E>),
    Sub(Box<E>, Box<E>),
    Mul(Box<E>, Box<E>),
    Div(Box<E>, Box<E>),
    Neg(Box<E>),
    Powi(Box<E>, i32),
    /// `(|a| + ½)^b`: a positive base.
    Powf(Box<E>, Box<E>),
    Func(Func, Box<E>),
    Atan2(Box<E>, Box<E>),
}

fn expr() -> impl Strategy<Value = E> {
    let leaf = prop_oneof![(0..3usize).prop_map(E::X), (-2.0..2.0f64).prop_map(E::C),];
    leaf.prop_recursive(5, 40, 2, |inner| {
        let b = |e: E| Box::new(e);
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| E::Add(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| E::Sub(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| E::Mul(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| E::Div(b(x), b(y))),
            inner.clone().prop_map(move |x| E::Neg(b(x))),
            (inner.clone(), -3..5i32).prop_map(move |(x, k)| E::Powi(b(x), k)),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| E::Powf(b(x), b(y))),
            (
                inner.clone(),
                prop_oneof![
                    Just(Func::Sin),
                    Just(Func::Cos),
                    Just(Func::Tan),
                    Just(Func::Exp),
                    Just(Func::Ln),
                    Just(Func::Sqrt),
                    Just(Func::Abs),
                    Just(Func::Tanh),
                    Just(Func::Sinh),
                    Just(Func::Cosh),
                    Just(Func::Asin),
                    Just(Func::Acos),
                    Just(Func::Softplus),
                    Just(Func::Logistic),
                ]
            )
                .prop_map(move |(x, f)| E::Func(f, b(x))),
            (inner.clone(), inner).prop_map(move |(y, x)| E::Atan2(b(y), b(x))),
        ]
    })
}

/// `a/(|a| + 1.5)`, in (−1, 1): the argument given to asin and acos.
fn unit(g: &mut Graph, a: Id) -> Id {
    let abs = g.func(Func::Abs, a);
    let c = g.constant(1.5);
    let d = g.add(&[abs, c]);
    g.div(a, d)
}

/// `|a| + ½`, the positive argument given to ln, sqrt and powf's base.
fn positive(g: &mut Graph, a: Id) -> Id {
    let abs = g.func(Func::Abs, a);
    let half = g.constant(0.5);
    g.add(&[abs, half])
}

fn build(g: &mut Graph, e: &E) -> Id {
    match e {
        E::X(i) => g.sym(Sym::X(*i)),
        E::C(c) => g.constant(*c),
        E::Add(a, b) => {
            let (a, b) = (build(g, a), build(g, b));
            g.add(&[a, b])
        }
        E::Sub(a, b) => {
            let (a, b) = (build(g, a), build(g, b));
            g.sub(a, b)
        }
        E::Mul(a, b) => {
            let (a, b) = (build(g, a), build(g, b));
            g.mul(&[a, b])
        }
        E::Div(a, b) => {
            let (a, b) = (build(g, a), build(g, b));
            g.div(a, b)
        }
        E::Neg(a) => {
            let a = build(g, a);
            g.neg(a)
        }
        E::Powi(a, k) => {
            let a = build(g, a);
            g.powi(a, *k)
        }
        E::Powf(a, b) => {
            let a = build(g, a);
            let a = positive(g, a);
            let b = build(g, b);
            g.powf(a, b)
        }
        E::Func(f @ (Func::Ln | Func::Sqrt), a) => {
            let a = build(g, a);
            let a = positive(g, a);
            g.func(*f, a)
        }
        E::Func(f @ (Func::Asin | Func::Acos), a) => {
            let a = build(g, a);
            let a = unit(g, a);
            g.func(*f, a)
        }
        E::Func(f, a) => {
            let a = build(g, a);
            g.func(*f, a)
        }
        E::Atan2(y, x) => {
            let (y, x) = (build(g, y), build(g, x));
            g.atan2(y, x)
        }
    }
}

/// The same expression on dual numbers, each function by an independent formula in terms of
/// sin, cos, exp, ln, sqrt and atan.
fn dual(e: &E, x: &[D; 3]) -> D {
    let one = D::from(1.0);
    let abs = |a: D| (a * a).sqrt();
    match e {
        E::X(i) => x[*i],
        E::C(c) => D::from(*c),
        E::Add(a, b) => dual(a, x) + dual(b, x),
        E::Sub(a, b) => dual(a, x) - dual(b, x),
        E::Mul(a, b) => dual(a, x) * dual(b, x),
        E::Div(a, b) => dual(a, x) / dual(b, x),
        E::Neg(a) => -dual(a, x),
        E::Powi(a, k) => {
            let a = dual(a, x);
            let p = (0..k.unsigned_abs()).fold(one, |p, _| p * a);
            if *k < 0 {
                one / p
            } else {
                p
            }
        }
        E::Powf(a, b) => {
            let a = abs(dual(a, x)) + D::from(0.5);
            (dual(b, x) * a.ln()).exp()
        }
        E::Func(f, a) => {
            let a = dual(a, x);
            match f {
                Func::Sin => a.sin(),
                Func::Cos => a.cos(),
                Func::Tan => a.sin() / a.cos(),
                Func::Exp => a.exp(),
                Func::Ln => (abs(a) + D::from(0.5)).ln(),
                Func::Sqrt => (abs(a) + D::from(0.5)).sqrt(),
                Func::Abs => abs(a),
                Func::Tanh => {
                    let e2 = (D::from(2.0) * a).exp();
                    (e2 - one) / (e2 + one)
                }
                Func::Sinh => D::from(0.5) * (a.exp() - (-a).exp()),
                Func::Cosh => D::from(0.5) * (a.exp() + (-a).exp()),
                Func::Asin | Func::Acos => {
                    let b = a / (abs(a) + D::from(1.5));
                    let asin = (b / (one - b * b).sqrt()).atan();
                    if *f == Func::Asin {
                        asin
                    } else {
                        D::from(std::f64::consts::FRAC_PI_2) - asin
                    }
                }
                Func::Softplus => (one + a.exp()).ln(),
                Func::Logistic => one / (one + (-a).exp()),
                Func::Signum => unreachable!("not generated"),
            }
        }
        E::Atan2(y, x_) => {
            // atan2 by quadrant, each branch a well-conditioned atan (the half-angle form
            // cancels for x < 0): atan(y/x) for x > 0, ±π/2 − atan(x/y) otherwise.
            let (y, xx) = (dual(y, x), dual(x_, x));
            let half_pi = std::f64::consts::FRAC_PI_2;
            if xx.value() > 0.0 {
                (y / xx).atan()
            } else if y.value() >= 0.0 {
                D::from(half_pi) - (xx / y).atan()
            } else {
                D::from(-half_pi) - (xx / y).atan()
            }
        }
    }
}

/// Equal to 1e-9 relative, or within rounding of the computation's size: 1e-13 of `scale`, the
/// largest magnitude among the values the graph computes on the way (a result that cancels to
/// near zero keeps the rounding of its larger terms).
fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()) + 1e-13 * scale
}

/// The largest magnitude among the values of the nodes below `roots` (at least 1).
fn scale(g: &Graph, roots: &[Id], p: [f64; 3]) -> f64 {
    g.reachable(roots)
        .into_iter()
        .map(|n| g.eval(n, &value_at(p)).abs())
        .fold(1.0, f64::max)
}

fn point() -> impl Strategy<Value = [f64; 3]> {
    [-1.5..1.5f64, -1.5..1.5f64, -1.5..1.5f64]
}

fn value_at(p: [f64; 3]) -> impl Fn(Sym) -> f64 {
    move |s| match s {
        Sym::X(i) => p[i],
        _ => f64::NAN,
    }
}

/// Whether the value and gradient at `p` are finite and away from the kinks (|·| at 0, atan2 on
/// the negative x axis) where the two sides differ.
fn well_defined(e: &E, p: [f64; 3]) -> bool {
    let x = [0, 1, 2].map(|i| D::seeded(p[i], 1.0));
    let d = dual(e, &x);
    d.v.is_finite() && d.d.is_finite() && d.v.abs() < 1e8 && d.d.abs() < 1e8 && !near_kink(e, &p)
}

fn near_kink(e: &E, p: &[f64; 3]) -> bool {
    let x = [0, 1, 2].map(|i| D::constant(p[i]));
    let v = |a: &E| dual(a, &x).v;
    match e {
        E::X(_) | E::C(_) => false,
        E::Add(a, b) | E::Sub(a, b) | E::Mul(a, b) | E::Div(a, b) => {
            near_kink(a, p) || near_kink(b, p)
        }
        E::Neg(a) | E::Powi(a, _) => near_kink(a, p),
        E::Powf(a, b) => v(a).abs() < 1e-6 || near_kink(a, p) || near_kink(b, p),
        E::Func(f, a) => {
            matches!(
                f,
                Func::Abs | Func::Ln | Func::Sqrt | Func::Asin | Func::Acos
            ) && v(a).abs() < 1e-6
                || near_kink(a, p)
        }
        E::Atan2(y, x_) => {
            (v(x_) < 0.0 && v(y).abs() < 1e-3) || near_kink(y, p) || near_kink(x_, p)
        }
    }
}

proptest! {
    // A fixed seed: CI runs the same 512 cases every time (a failure found by another seed is
    // added as a case, not left to chance).
    #![proptest_config(ProptestConfig {
        cases: 512,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20261215),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn the_graph_is_the_expression(e in expr(), p in point()) {
        prop_assume!(well_defined(&e, p));
        let mut g = Graph::default();
        let root = build(&mut g, &e);
        let x = [0, 1, 2].map(|i| D::constant(p[i]));
        let (v, w) = (g.eval(root, &value_at(p)), dual(&e, &x).v);
        prop_assert!(close(v, w, scale(&g, &[root], p)), "{v} vs {w}");
    }

    #[test]
    fn gradients_match_dual_numbers(e in expr(), p in point()) {
        prop_assume!(well_defined(&e, p));
        let mut g = Graph::default();
        let root = build(&mut g, &e);
        let grad = gradient(&mut g, root, &[Sym::X(0), Sym::X(1), Sym::X(2)]);
        let size = scale(&g, &grad, p);
        for (i, &d) in grad.iter().enumerate() {
            let mut x = [0, 1, 2].map(|k| D::constant(p[k]));
            x[i] = D::seeded(p[i], 1.0);
            let (got, want) = (g.eval(d, &value_at(p)), dual(&e, &x).d);
            prop_assert!(close(got, want, size), "∂/∂x{i}: {got} vs {want}");
        }
    }

    #[test]
    fn factoring_and_the_schedule_preserve_values(e in expr(), p in point()) {
        prop_assume!(well_defined(&e, p));
        let mut g = Graph::default();
        let root = build(&mut g, &e);
        let grad = gradient(&mut g, root, &[Sym::X(0), Sym::X(1), Sym::X(2)]);
        let mut memo = HashMap::new();
        let outputs: Vec<Id> = std::iter::once(root).chain(grad).collect();
        let factored: Vec<Id> = outputs.iter().map(|&o| factor(&mut g, o, &mut memo)).collect();
        let leaf = value_at(p);
        let size = scale(&g, &outputs, p).max(scale(&g, &factored, p));
        let s = schedule(&g, &factored);
        let temps = s.eval(&leaf, &[]);
        for (&o, &f) in outputs.iter().zip(&factored) {
            let want = g.eval(o, &leaf);
            let by_factor = g.eval(f, &leaf);
            let by_schedule = s.value(s.get(f), &temps, &leaf, &[]);
            prop_assert!(close(by_factor, want, size), "factored: {by_factor} vs {want}");
            prop_assert!(close(by_schedule, want, size), "scheduled: {by_schedule} vs {want}");
        }
    }
}

/// A case another seed found: atan2(x, x) is constant away from 0 (its gradient exactly 0), where
/// a half-angle reference formula cancelled to 4e-13.
#[test]
fn atan2_of_equal_arguments_has_a_zero_gradient() {
    let e = E::Powf(
        Box::new(E::Atan2(Box::new(E::X(0)), Box::new(E::X(0)))),
        Box::new(E::Powi(Box::new(E::C(1.8456864919340352)), 3)),
    );
    let p = [-1.0622836506529092, 0.0, 0.0];
    assert!(well_defined(&e, p));
    let mut g = Graph::default();
    let root = build(&mut g, &e);
    let grad = gradient(&mut g, root, &[Sym::X(0), Sym::X(1), Sym::X(2)]);
    let size = scale(&g, &grad, p);
    let mut x = [0, 1, 2].map(|k| D::constant(p[k]));
    x[0] = D::seeded(p[0], 1.0);
    let (got, want) = (g.eval(grad[0], &value_at(p)), dual(&e, &x).d);
    assert!(close(got, want, size), "{got} vs {want}");
}
