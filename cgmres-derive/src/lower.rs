//! Lowers the checked AST into the DAG: names resolved, `let`s inlined (and shared), every
//! unsupported construct reported at its token.

use std::collections::HashMap;

use syn::spanned::Spanned;
use syn::{BinOp, Expr, Lit, UnOp};

use crate::ctxt::Ctxt;
use crate::parse::{MethodKind, Problem};
use crate::symbol::{CONSTS, METHODS, TIME};
use cgmres_symbolic::{Func, Graph, Id, Sym};

/// An inequality, lowered: bounds and weight are expressions of parameters only.
pub(crate) struct IneqIr {
    pub(crate) z: Id,
    pub(crate) lower: Option<Id>,
    pub(crate) upper: Option<Id>,
    pub(crate) weight: Id,
    /// The relaxed barrier's δ.
    pub(crate) delta: Option<Id>,
    pub(crate) method: MethodKind,
}

/// The lowered problem.
pub(crate) struct Model {
    pub(crate) g: Graph,
    pub(crate) nx: usize,
    pub(crate) nu: usize,
    pub(crate) nw: usize,
    pub(crate) f: Vec<Id>,
    pub(crate) l: Id,
    pub(crate) phi: Id,
    pub(crate) c: Vec<Id>,
    pub(crate) ineq: Vec<IneqIr>,
    /// Terminal equalities Ψ and inequalities, functions of x, t, signals and parameters.
    pub(crate) tc: Vec<Id>,
    pub(crate) tineq: Vec<IneqIr>,
}

#[derive(Clone, Copy)]
enum Binding {
    Sym(Sym),
    Array(usize, usize),
    Let(Id),
}

struct Lowering<'a> {
    cx: &'a Ctxt,
    g: Graph,
    names: HashMap<String, Binding>,
    /// The fields marked `#[ocp(skip)]`, for a precise error when an expression reads one.
    skipped: Vec<String>,
}

/// Lowers every expression (also after check errors, to report the expressions' own errors).
pub(crate) fn lower(cx: &Ctxt, p: &Problem) -> Option<Model> {
    let mut lw = Lowering {
        cx,
        g: Graph::default(),
        names: HashMap::new(),
        skipped: p.skipped.iter().map(|i| i.to_string()).collect(),
    };
    for (k, f) in p.fields.iter().enumerate() {
        let b = match f.len {
            None => Binding::Sym(Sym::Param(k, None)),
            Some(n) => Binding::Array(k, n),
        };
        lw.names.insert(f.ident.to_string(), b);
    }
    for (i, n) in p.states.iter().enumerate() {
        lw.names.insert(n.to_string(), Binding::Sym(Sym::X(i)));
    }
    for (i, n) in p.inputs.iter().enumerate() {
        lw.names.insert(n.to_string(), Binding::Sym(Sym::U(i)));
    }
    for (i, n) in p.signals.iter().enumerate() {
        lw.names.insert(n.to_string(), Binding::Sym(Sym::W(i)));
    }
    for (n, e) in &p.lets {
        if let Some(id) = lw.expr(e) {
            lw.names.insert(n.to_string(), Binding::Let(id));
        }
    }
    let mut f = vec![None; p.states.len()];
    for (name, e) in &p.dynamics {
        if let Some(i) = p.states.iter().position(|s| s == name) {
            f[i] = lw.expr(e);
        }
    }
    let l = p.stage_cost.as_ref().and_then(|e| lw.expr(e));
    let phi = match &p.terminal_cost {
        Some(e) => lw.expr(e).inspect(|&id| {
            if lw.g.depends_on(id, |s| matches!(s, Sym::U(_))) {
                cx.error(e.span(), "the terminal cost cannot depend on the inputs");
            }
        }),
        None => Some(lw.g.constant(0.0)),
    };
    let c: Vec<Option<Id>> = p.equalities.iter().map(|e| lw.expr(e)).collect();
    // Terminal items constrain x(t + T), where there is no input.
    let terminal = |lw: &mut Lowering, e: &Expr| {
        lw.expr(e).inspect(|&id| {
            if lw.g.depends_on(id, |s| matches!(s, Sym::U(_))) {
                cx.error(
                    e.span(),
                    "a terminal constraint cannot depend on the inputs",
                );
            }
        })
    };
    let tc: Vec<Option<Id>> = p
        .terminal_equalities
        .iter()
        .map(|e| terminal(&mut lw, e))
        .collect();
    let mut tineq = Vec::new();
    for i in &p.terminal_inequalities {
        let z = terminal(&mut lw, &i.z);
        if let Some(q) = lower_inequality(&mut lw, i, z) {
            tineq.push(q);
        }
    }
    let mut ineq = Vec::new();
    for i in &p.inequalities {
        let z = lw.expr(&i.z);
        if let Some(q) = lower_inequality(&mut lw, i, z) {
            ineq.push(q);
        }
    }
    if cx.has_errors() {
        return None;
    }
    Some(Model {
        nx: p.states.len(),
        nu: p.inputs.len(),
        nw: p.signals.len(),
        f: f.into_iter().collect::<Option<Vec<_>>>()?,
        l: l?,
        phi: phi?,
        c: c.into_iter().collect::<Option<Vec<_>>>()?,
        ineq,
        tc: tc.into_iter().collect::<Option<Vec<_>>>()?,
        tineq,
        g: lw.g,
    })
}

/// An inequality's bounds, weight and δ lowered (expressions of parameters), with its quantity
/// `z` if that lowered.
fn lower_inequality(lw: &mut Lowering, i: &crate::parse::Ineq, z: Option<Id>) -> Option<IneqIr> {
    let lower = i.lower.as_ref().map(|e| lw.parameter_expr(e));
    let upper = i.upper.as_ref().map(|e| lw.parameter_expr(e));
    let (method, weight) = match &i.method {
        Some((kind, e)) => (*kind, lw.parameter_expr(e)),
        None => (MethodKind::Barrier, None),
    };
    let delta = i.delta.as_ref().map(|(_, e)| lw.parameter_expr(e));
    Some(IneqIr {
        z: z?,
        lower: lower.flatten(),
        upper: upper.flatten(),
        weight: weight?,
        delta: delta.flatten(),
        method,
    })
}

fn unsupported(what: &str) -> String {
    format!("{what}\nhelp: expressions use numbers, names, `+ - * /`, unary `-`, `.sin() .cos() .tan() .asin() .acos() .atan() .atan2(x) .sinh() .cosh() .tanh() .exp() .ln() .log10() .sqrt() .abs() .softplus() .hypot(y) .min(y) .max(y) .clamp(lo, hi) .powi(n) .powf(p)`, `f64::consts::*` and `t`")
}

impl Lowering<'_> {
    /// An expression of parameters and constants only (a bound or a weight).
    fn parameter_expr(&mut self, e: &Expr) -> Option<Id> {
        let id = self.expr(e)?;
        if self.g.depends_on(id, |s| !matches!(s, Sym::Param(..))) {
            self.cx.error(
                e.span(),
                "bounds and weights may use parameters and constants only",
            );
            return None;
        }
        Some(id)
    }

    fn name(&mut self, ident: &syn::Ident) -> Option<Id> {
        let s = ident.to_string();
        if s == TIME {
            return Some(self.g.sym(Sym::T));
        }
        match self.names.get(&s).copied() {
            Some(Binding::Sym(sym)) => Some(self.g.sym(sym)),
            Some(Binding::Let(id)) => Some(id),
            Some(Binding::Array(_, n)) => {
                self.cx.error(
                    ident.span(),
                    format!("`{s}` is an array of {n}\nhelp: index it with a literal, `{s}[0]`"),
                );
                None
            }
            None if self.skipped.contains(&s) => {
                self.cx.error(
                    ident.span(),
                    format!("`{s}` is marked `#[ocp(skip)]`: not a parameter the model can read\nhelp: read it in the `signal_fn` method and pass what the model needs as a signal"),
                );
                None
            }
            None => {
                self.cx.error(
                    ident.span(),
                    format!("unknown symbol `{s}`\nhelp: declare it as a state, input, signal, `let` or field"),
                );
                None
            }
        }
    }

    fn path(&mut self, path: &syn::Path) -> Option<Id> {
        if let Some(ident) = path.get_ident() {
            return self.name(ident);
        }
        let segs: Vec<String> = path.segments.iter().map(|s| s.ident.to_string()).collect();
        let n = segs.len();
        if n >= 3 && segs[n - 3] == "f64" && segs[n - 2] == "consts" {
            if let Some((_, v)) = CONSTS.iter().find(|(c, _)| *c == segs[n - 1]) {
                return Some(self.g.constant(*v));
            }
        }
        self.cx.error(
            path.span(),
            format!(
                "unknown symbol `{}`\nhelp: constants are `f64::consts::PI` and the like",
                segs.join("::")
            ),
        );
        None
    }

    fn literal(&mut self, lit: &Lit) -> Option<Id> {
        let v = match lit {
            Lit::Float(f) => f.base10_parse::<f64>(),
            Lit::Int(i) => i.base10_parse::<f64>(),
            other => {
                self.cx
                    .error(other.span(), unsupported("unsupported literal"));
                return None;
            }
        };
        match v {
            Ok(v) => Some(self.g.constant(v)),
            Err(e) => {
                self.cx.syn_error(e);
                None
            }
        }
    }

    /// An integer literal, possibly negated (the exponent of `powi`).
    fn int_literal(e: &Expr) -> Option<i32> {
        match e {
            Expr::Lit(syn::ExprLit {
                lit: Lit::Int(i), ..
            }) => i.base10_parse().ok(),
            Expr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => {
                Self::int_literal(&u.expr).map(|v| -v)
            }
            Expr::Paren(p) => Self::int_literal(&p.expr),
            _ => None,
        }
    }

    fn expr(&mut self, e: &Expr) -> Option<Id> {
        match e {
            Expr::Lit(l) => self.literal(&l.lit),
            Expr::Path(p) if p.qself.is_none() => self.path(&p.path),
            Expr::Paren(p) => self.expr(&p.expr),
            Expr::Group(g) => self.expr(&g.expr),
            Expr::Unary(u) => match u.op {
                UnOp::Neg(_) => {
                    let a = self.expr(&u.expr)?;
                    Some(self.g.neg(a))
                }
                _ => {
                    self.cx.error(u.span(), unsupported("unsupported operator"));
                    None
                }
            },
            Expr::Binary(b) => {
                if matches!(b.op, BinOp::Div(_))
                    && Self::int_literal(&b.left).is_some()
                    && Self::int_literal(&b.right).is_some()
                {
                    // Every number here is an f64: `1 / 2` would be 0.5, not Rust's 0.
                    self.cx.error(
                        b.op.span(),
                        "a division of two integer literals\nhelp: every number in a model is an f64, so this is a real division (`1 / 2` is 0.5, not 0 as in Rust); write it as `1.0 / 2.0`",
                    );
                    return None;
                }
                let (l, r) = (self.expr(&b.left), self.expr(&b.right));
                let (l, r) = (l?, r?);
                match b.op {
                    BinOp::Add(_) => Some(self.g.add(&[l, r])),
                    BinOp::Sub(_) => Some(self.g.sub(l, r)),
                    BinOp::Mul(_) => Some(self.g.mul(&[l, r])),
                    BinOp::Div(_) => Some(self.g.div(l, r)),
                    _ => {
                        self.cx
                            .error(b.op.span(), unsupported("unsupported operator"));
                        None
                    }
                }
            }
            Expr::Index(ix) => self.index(ix),
            Expr::Field(f) => match (&*f.base, &f.member) {
                (Expr::Path(p), syn::Member::Named(name)) if p.path.is_ident("self") => {
                    self.name(name)
                }
                _ => {
                    self.cx
                        .error(f.span(), unsupported("unsupported field access"));
                    None
                }
            },
            Expr::MethodCall(m) => self.method(m),
            Expr::Call(c) => self.call(c),
            other => {
                self.cx
                    .error(other.span(), unsupported("unsupported expression"));
                None
            }
        }
    }

    fn index(&mut self, ix: &syn::ExprIndex) -> Option<Id> {
        let name = match &*ix.expr {
            Expr::Path(p) => p.path.get_ident().cloned(),
            Expr::Field(f) => match &f.member {
                syn::Member::Named(n) => Some(n.clone()),
                _ => None,
            },
            _ => None,
        };
        let Some(name) = name else {
            self.cx.error(
                ix.expr.span(),
                unsupported("only array parameters can be indexed"),
            );
            return None;
        };
        let Some(Binding::Array(field, len)) = self.names.get(&name.to_string()).copied() else {
            self.cx
                .error(name.span(), format!("`{name}` is not an array parameter"));
            return None;
        };
        let i = match &*ix.index {
            Expr::Lit(syn::ExprLit {
                lit: Lit::Int(i), ..
            }) => i.base10_parse::<usize>().ok(),
            _ => None,
        };
        match i {
            Some(i) if i < len => Some(self.g.sym(Sym::Param(field, Some(i)))),
            Some(i) => {
                self.cx.error(
                    ix.index.span(),
                    format!("index {i} is out of range for `{name}` of length {len}"),
                );
                None
            }
            None => {
                self.cx
                    .error(ix.index.span(), "the index must be an integer literal");
                None
            }
        }
    }

    fn method(&mut self, m: &syn::ExprMethodCall) -> Option<Id> {
        let name = m.method.to_string();
        let Some(&(_, arity)) = METHODS.iter().find(|(n, _)| *n == name) else {
            self.cx.error(
                m.method.span(),
                unsupported(&format!("unsupported method `{name}`")),
            );
            return None;
        };
        if m.args.len() != arity {
            self.cx.error(
                m.method.span(),
                format!("`{name}` takes {arity} argument(s)"),
            );
            return None;
        }
        let recv = self.expr(&m.receiver);
        if name == "powi" {
            let Some(k) = Self::int_literal(&m.args[0]) else {
                self.cx.error(
                    m.args[0].span(),
                    "the exponent of `powi` must be an integer literal\nhelp: use `.powf(p)` for a computed exponent",
                );
                return None;
            };
            return Some(self.g.powi(recv?, k));
        }
        if arity == 2 {
            // clamp(lo, hi) = min(max(x, lo), hi).
            let (lo, hi) = (self.expr(&m.args[0]), self.expr(&m.args[1]));
            let (x, lo, hi) = (recv?, lo?, hi?);
            let above = self.max(x, lo);
            return Some(self.min(above, hi));
        }
        if arity == 1 {
            let arg = self.expr(&m.args[0]);
            let (a, b) = (recv?, arg?);
            return Some(match name.as_str() {
                "powf" => self.g.powf(a, b),
                "hypot" => {
                    let (a2, b2) = (self.g.powi(a, 2), self.g.powi(b, 2));
                    let s = self.g.add(&[a2, b2]);
                    self.g.func(Func::Sqrt, s)
                }
                "min" => self.min(a, b),
                "max" => self.max(a, b),
                _ => self.g.atan2(a, b),
            });
        }
        let a = recv?;
        let f = match name.as_str() {
            "sin" => Func::Sin,
            "cos" => Func::Cos,
            "tan" => Func::Tan,
            "exp" => Func::Exp,
            "ln" => Func::Ln,
            "sqrt" => Func::Sqrt,
            "abs" => Func::Abs,
            "sinh" => Func::Sinh,
            "cosh" => Func::Cosh,
            "asin" => Func::Asin,
            "acos" => Func::Acos,
            "softplus" => Func::Softplus,
            "atan" => {
                let one = self.g.constant(1.0);
                return Some(self.g.atan2(a, one));
            }
            "log10" => {
                let ln = self.g.func(Func::Ln, a);
                let c = self.g.constant(std::f64::consts::LOG10_E);
                return Some(self.g.mul(&[c, ln]));
            }
            _ => Func::Tanh,
        };
        Some(self.g.func(f, a))
    }

    /// min(a, b) = ½(a + b − |a − b|): exact but for rounding; at a = b its derivative is
    /// one-sided (that of b, as `signum(0) = 1` takes |·|'s right side).
    fn min(&mut self, a: Id, b: Id) -> Id {
        let (sum, gap) = self.sum_and_gap(a, b);
        let d = self.g.sub(sum, gap);
        let half = self.g.constant(0.5);
        self.g.mul(&[half, d])
    }

    /// max(a, b) = ½(a + b + |a − b|); at a = b its derivative is that of a.
    fn max(&mut self, a: Id, b: Id) -> Id {
        let (sum, gap) = self.sum_and_gap(a, b);
        let d = self.g.add(&[sum, gap]);
        let half = self.g.constant(0.5);
        self.g.mul(&[half, d])
    }

    fn sum_and_gap(&mut self, a: Id, b: Id) -> (Id, Id) {
        let sum = self.g.add(&[a, b]);
        let diff = self.g.sub(a, b);
        (sum, self.g.func(Func::Abs, diff))
    }

    fn call(&mut self, c: &syn::ExprCall) -> Option<Id> {
        let is_atan2 = matches!(&*c.func, Expr::Path(p) if p.path.segments.last().is_some_and(|s| s.ident == "atan2"));
        if !is_atan2 || c.args.len() != 2 {
            self.cx
                .error(c.func.span(), unsupported("unsupported function"));
            return None;
        }
        let (y, x) = (self.expr(&c.args[0]), self.expr(&c.args[1]));
        Some(self.g.atan2(y?, x?))
    }
}
