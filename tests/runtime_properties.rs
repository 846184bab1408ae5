//! Random models, written as text and as a tree evaluated on dual numbers: the compiled and
//! the interpreted run-time model agree bit for bit, and both agree with the dual-number
//! oracle (`cgmres_testkit::dual::Auto`) in f, f's vector–Jacobian product, L's and φ's
//! gradients and H's gradient.

use cgmres::runtime::{Backend, Model};
use cgmres::Ocp;
use cgmres_testkit::dual::{Auto, Model as DualModel, Scalar};
use proptest::prelude::*;

/// An expression over the states x0, x1, the input u0 and the parameter p.
#[derive(Debug, Clone)]
enum Expr {
    Var(usize),
    Const(f64),
    Add(Box<Expr>, Box<Expr>),
    Sub(Box<Expr>, Box<Expr>),
    Mul(Box<Expr>, Box<Expr>),
    /// a / (b² + 1): a denominator kept away from zero.
    Div(Box<Expr>, Box<Expr>),
    Neg(Box<Expr>),
    Sin(Box<Expr>),
    Cos(Box<Expr>),
    /// exp(sin a): bounded.
    Exp(Box<Expr>),
    /// ln(a² + 1).
    Ln(Box<Expr>),
    /// sqrt(a² + 1).
    Sqrt(Box<Expr>),
    /// aᵏ, k ∈ {2, 3, 4}, and (a² + 1)⁻¹ for k = −1.
    Powi(Box<Expr>, i32),
}

const NAMES: [&str; 4] = ["x0", "x1", "u0", "p"];
/// Every name; the names a terminal cost may read.
const ALL: &[usize] = &[0, 1, 2, 3];
const NO_INPUT: &[usize] = &[0, 1, 3];

impl Expr {
    /// The expression in the derive's syntax.
    fn text(&self) -> String {
        use Expr::*;
        match self {
            Var(k) => NAMES[*k].into(),
            Const(c) => format!("({c:?})"),
            Add(a, b) => format!("({} + {})", a.text(), b.text()),
            Sub(a, b) => format!("({} - {})", a.text(), b.text()),
            Mul(a, b) => format!("({} * {})", a.text(), b.text()),
            Div(a, b) => format!("({} / ({}.powi(2) + 1.0))", a.text(), b.text()),
            Neg(a) => format!("(-{})", a.text()),
            Sin(a) => format!("{}.sin()", a.text()),
            Cos(a) => format!("{}.cos()", a.text()),
            Exp(a) => format!("{}.sin().exp()", a.text()),
            Ln(a) => format!("({}.powi(2) + 1.0).ln()", a.text()),
            Sqrt(a) => format!("({}.powi(2) + 1.0).sqrt()", a.text()),
            Powi(a, -1) => format!("({}.powi(2) + 1.0).powi(-1)", a.text()),
            Powi(a, k) => format!("{}.powi({k})", a.text()),
        }
    }

    /// Its value over any scalar.
    fn eval<S: Scalar>(&self, v: &[S; 4]) -> S {
        use Expr::*;
        let one = S::from(1.0);
        match self {
            Var(k) => v[*k],
            Const(c) => S::from(*c),
            Add(a, b) => a.eval(v) + b.eval(v),
            Sub(a, b) => a.eval(v) - b.eval(v),
            Mul(a, b) => a.eval(v) * b.eval(v),
            Div(a, b) => {
                let d = b.eval(v);
                a.eval(v) / (d * d + one)
            }
            Neg(a) => -a.eval(v),
            Sin(a) => a.eval(v).sin(),
            Cos(a) => a.eval(v).cos(),
            Exp(a) => a.eval(v).sin().exp(),
            Ln(a) => {
                let a = a.eval(v);
                (a * a + one).ln()
            }
            Sqrt(a) => {
                let a = a.eval(v);
                (a * a + one).sqrt()
            }
            Powi(a, -1) => {
                let a = a.eval(v);
                one / (a * a + one)
            }
            Powi(a, k) => {
                let a = a.eval(v);
                (1..*k).fold(a, |p, _| p * a)
            }
        }
    }
}

/// An expression over the names `vars` (indices into [`NAMES`]).
fn expr(vars: &'static [usize]) -> impl Strategy<Value = Expr> {
    let leaf = prop_oneof![
        proptest::sample::select(vars).prop_map(Expr::Var),
        (-2.0..2.0f64).prop_map(|c| Expr::Const((c * 8.0).round() / 8.0)),
    ];
    leaf.prop_recursive(4, 24, 2, |inner| {
        let b = |e: Expr| Box::new(e);
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Expr::Add(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Expr::Sub(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Expr::Mul(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Expr::Div(b(x), b(y))),
            inner.clone().prop_map(move |x| Expr::Neg(b(x))),
            inner.clone().prop_map(move |x| Expr::Sin(b(x))),
            inner.clone().prop_map(move |x| Expr::Cos(b(x))),
            inner.clone().prop_map(move |x| Expr::Exp(b(x))),
            inner.clone().prop_map(move |x| Expr::Ln(b(x))),
            inner.clone().prop_map(move |x| Expr::Sqrt(b(x))),
            (inner, prop_oneof![Just(-1), Just(2), Just(3), Just(4)])
                .prop_map(move |(x, k)| Expr::Powi(b(x), k)),
        ]
    })
}

/// The random problem: ẋ = (e₀, e₁), L = e₂, φ = e₃, with the parameter p.
#[derive(Debug, Clone)]
struct Tree {
    e: [Expr; 4],
    p: f64,
}

impl Tree {
    fn text(&self) -> String {
        // Every name is read at least once (a parameter nobody reads is not a parameter).
        format!(
            "#[ocp(states(x0, x1), inputs(u0), dynamics(x0 = {}, x1 = {}),\n\
             stage_cost = {} + 0.0 * (p + x0 + x1 + u0), terminal_cost = {} + 0.0 * (x0 + x1))]\n\
             struct Random {{ p: f64 }}",
            self.e[0].text(),
            self.e[1].text(),
            self.e[2].text(),
            self.e[3].text()
        )
    }

    fn values<S: Scalar>(&self, x: &[S], u: &[S]) -> [S; 4] {
        [x[0], x[1], u[0], S::from(self.p)]
    }
}

impl DualModel for Tree {
    const NX: usize = 2;
    const NU: usize = 1;
    fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], dx: &mut [S]) {
        let v = self.values(x, u);
        dx[0] = self.e[0].eval(&v);
        dx[1] = self.e[1].eval(&v);
    }
    fn l<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64]) -> S {
        self.e[2].eval(&self.values(x, u))
    }
    fn phi<S: Scalar>(&self, _t: f64, x: &[S], _w: &[f64]) -> S {
        self.e[3].eval(&self.values(x, &[S::from(0.0)]))
    }
}

/// `a` and `b` within `tol` of each other relative to their size (and at least 1).
fn near(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() <= tol * x.abs().max(y.abs()).max(1.0))
}

/// Every method the test compares, at (x, u) with seed v and costate λ: f, f_vjp, l_grad,
/// phi_x, h_grad, concatenated.
fn methods<O: Ocp>(m: &O, x: &[f64], u: &[f64], v: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; 2];
    m.f(0.0, x, u, &[], &mut out);
    let (mut gx, mut gu) = ([0.0; 2], [0.0; 1]);
    m.f_vjp(0.0, x, u, &[], v, &mut gx, &mut gu);
    out.extend(gx.iter().chain(&gu));
    let (mut gx, mut gu) = ([0.0; 2], [0.0; 1]);
    m.l_grad(0.0, x, u, &[], &mut gx, &mut gu);
    out.extend(gx.iter().chain(&gu));
    let mut px = [0.0; 2];
    m.phi_x(0.0, x, &[], &mut px);
    out.extend(px);
    let (mut gx, mut gu) = ([0.0; 2], [0.0; 1]);
    m.h_grad(0.0, x, u, &[], v, &[], &mut gx, &mut gu);
    out.extend(gx.iter().chain(&gu));
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn compiled_interpreted_and_dual_numbers_agree(
        e in [expr(ALL), expr(ALL), expr(ALL), expr(NO_INPUT)],
        p in -1.0..1.0f64,
        x in [-1.0..1.0f64, -1.0..1.0f64],
        u in -1.0..1.0f64,
        v in [-1.0..1.0f64, -1.0..1.0f64],
    ) {
        let tree = Tree { e, p };
        let text = tree.text();
        let mut jit = Model::from_text_with(&text, Backend::Jit).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let mut interpreted = Model::from_text_with(&text, Backend::Interpreter).unwrap();
        prop_assert_eq!(jit.backend(), Backend::Jit);
        jit.set("p", p).unwrap();
        interpreted.set("p", p).unwrap();
        let a = methods(&jit, &x, &[u], &v);
        let b = methods(&interpreted, &x, &[u], &v);
        let a_bits: Vec<u64> = a.iter().map(|v| v.to_bits()).collect();
        let b_bits: Vec<u64> = b.iter().map(|v| v.to_bits()).collect();
        prop_assert_eq!(a_bits, b_bits, "{}", text);
        let oracle = methods(&Auto(tree), &x, &[u], &v);
        prop_assert!(near(&a, &oracle, 1e-9), "{}\n{:?}\n{:?}", text, a, oracle);
    }
}
