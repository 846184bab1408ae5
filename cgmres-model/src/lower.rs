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

#[derive(Clone)]
enum Binding {
    Sym(Sym),
    /// An array (a parameter, state, input, signal or `let`): its elements.
    Array(Vec<Id>),
    Let(Id),
    /// A name whose declaration or definition already has an error: its uses add none, so
    /// that one mistake gives one error.
    Poisoned,
}

struct Lowering<'a> {
    cx: &'a Ctxt,
    g: Graph,
    names: HashMap<String, Binding>,
    /// `const`s and the loop variables in scope: integers for lengths and indices.
    ints: HashMap<String, i64>,
    /// The loop variables in scope, innermost last, with their current values.
    loops: Vec<(String, i64)>,
    /// The fields marked `#[ocp(skip)]`, for a precise error when an expression reads one.
    skipped: Vec<String>,
}

/// Where a declared state, input or signal sits among the model's.
#[derive(Clone)]
struct Slot {
    name: String,
    span: proc_macro2::Span,
    offset: usize,
    len: usize,
    array: bool,
}

impl Slot {
    /// The name of element k (`p[3]`, or `x` for a scalar).
    fn element(&self, k: usize) -> String {
        if self.array {
            format!("{}[{k}]", self.name)
        } else {
            self.name.clone()
        }
    }
}

impl Lowering<'_> {
    /// Binds each declaration to its symbols, scalars and arrays in order.
    fn declare(&mut self, decls: &[crate::parse::Decl], sym: fn(usize) -> Sym) -> Vec<Slot> {
        let mut offset = 0;
        let mut slots = Vec::new();
        for d in decls {
            let (len, array) = match &d.len {
                None => (1, false),
                Some(e) => match self.int(e) {
                    Some(n) if n >= 1 => (n as usize, true),
                    Some(n) => {
                        self.cx.error(
                            e.span(),
                            format!("an array needs a positive length, not {n}"),
                        );
                        continue;
                    }
                    None => continue,
                },
            };
            let b = if array {
                Binding::Array((offset..offset + len).map(|i| self.g.sym(sym(i))).collect())
            } else {
                Binding::Sym(sym(offset))
            };
            self.names.insert(d.ident.to_string(), b);
            slots.push(Slot {
                name: d.ident.to_string(),
                span: d.ident.span(),
                offset,
                len,
                array,
            });
            offset += len;
        }
        slots
    }

    /// A `let`: a scalar `name = e`, or an array `name[i] = e for i in 0..n`. One that fails
    /// (its error recorded) binds its name as poisoned.
    fn define(&mut self, eq: &crate::parse::Equation) {
        let name = eq.ident.to_string();
        let declared = self.names.contains_key(&name);
        self.define_unchecked(eq);
        if !declared && !self.names.contains_key(&name) {
            self.names.insert(name, Binding::Poisoned);
        }
    }

    fn define_unchecked(&mut self, eq: &crate::parse::Equation) {
        match (&eq.index, &eq.range) {
            (None, None) => {
                if let Some(id) = self.expr(&eq.expr) {
                    self.names.insert(eq.ident.to_string(), Binding::Let(id));
                }
            }
            (Some(Expr::Path(ix)), Some(r)) if ix.path.is_ident(&r.var) => {
                let (lo, hi) = (self.int(&r.lo), self.int(&r.hi));
                if lo != Some(0) {
                    if lo.is_some() {
                        self.cx.error(
                            r.lo.span(),
                            "a `let` array starts at 0: `name[i] = .. for i in 0..n`",
                        );
                    }
                    return;
                }
                let Some(hi) = hi else { return };
                let mut ids = Vec::new();
                let done = self.each(Some(r), |lw| {
                    ids.push(lw.expr(&eq.expr)?);
                    Some(())
                });
                if done && ids.len() as i64 == hi {
                    self.names.insert(eq.ident.to_string(), Binding::Array(ids));
                }
            }
            _ => self.cx.error(
                eq.ident.span(),
                "a `let` is `name = ..`, or an array `name[i] = .. for i in 0..n`",
            ),
        }
    }

    /// Runs `body` once (no range) or once per value of the range's variable, bound in `ints`
    /// (shadowing, then restoring, any outer binding of its name). Returns whether every run
    /// gave `Some`.
    fn each(
        &mut self,
        range: Option<&crate::parse::Range>,
        mut body: impl FnMut(&mut Self) -> Option<()>,
    ) -> bool {
        let Some(r) = range else {
            return body(self).is_some();
        };
        let (Some(lo), Some(hi)) = (self.int(&r.lo), self.int(&r.hi)) else {
            return false;
        };
        let var = r.var.to_string();
        let outer = self.ints.get(&var).copied();
        let mut ok = true;
        for i in lo..hi {
            self.ints.insert(var.clone(), i);
            self.loops.push((var.clone(), i));
            ok &= body(self).is_some();
            self.loops.pop();
        }
        match outer {
            Some(v) => self.ints.insert(var, v),
            None => self.ints.remove(&var),
        };
        ok
    }

    /// The element index `ix` of array `name` of length `len`, checked.
    fn element(&self, ix: &Expr, name: &syn::Ident, len: usize) -> Option<usize> {
        let i = self.int(ix)?;
        if i < 0 || i as usize >= len {
            let at: Vec<String> = self
                .loops
                .iter()
                .map(|(v, k)| format!("{v} = {k}"))
                .collect();
            let note = if at.is_empty() {
                String::new()
            } else {
                format!("\nnote: at {}", at.join(", "))
            };
            self.cx.error(
                ix.span(),
                format!("index {i} is out of range for `{name}` of length {len}{note}"),
            );
            return None;
        }
        Some(i as usize)
    }

    /// An integer expression of literals, `const`s and loop variables (`+ - * / %`, unary
    /// `-`, parentheses), evaluated at compile time.
    fn int(&self, e: &Expr) -> Option<i64> {
        let fail = |span: proc_macro2::Span, msg: &str| {
            self.cx.error(span, msg);
            None
        };
        match e {
            Expr::Lit(syn::ExprLit {
                lit: Lit::Int(i), ..
            }) => match i.base10_parse::<i64>() {
                Ok(v) => Some(v),
                Err(e) => {
                    self.cx.syn_error(e);
                    None
                }
            },
            Expr::Path(p) => match p.path.get_ident().map(|i| i.to_string()) {
                Some(name) => match self.ints.get(&name) {
                    Some(v) => Some(*v),
                    None => fail(
                        e.span(),
                        &format!("`{name}` is not an integer `const` or loop variable\nhelp: lengths and indices are integer expressions of literals, `const NAME = n` items and loop variables"),
                    ),
                },
                None => fail(e.span(), "expected an integer expression"),
            },
            Expr::Paren(p) => self.int(&p.expr),
            Expr::Group(g) => self.int(&g.expr),
            Expr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => self.int(&u.expr).map(|v| -v),
            Expr::Binary(b) => {
                let (l, r) = (self.int(&b.left), self.int(&b.right));
                let (l, r) = (l?, r?);
                let v = match b.op {
                    BinOp::Add(_) => l.checked_add(r),
                    BinOp::Sub(_) => l.checked_sub(r),
                    BinOp::Mul(_) => l.checked_mul(r),
                    BinOp::Div(_) => l.checked_div(r),
                    BinOp::Rem(_) => l.checked_rem(r),
                    _ => return fail(b.op.span(), "integer expressions use `+ - * / %`"),
                };
                match v {
                    Some(v) => Some(v),
                    None => fail(e.span(), "integer overflow or division by zero"),
                }
            }
            _ => fail(
                e.span(),
                "expected an integer expression of literals, `const`s and loop variables",
            ),
        }
    }

    /// `sum(lo..hi, |i| expr)`: the terms for i = lo, …, hi − 1, unrolled (0 for an empty range).
    fn sum(&mut self, c: &syn::ExprCall) -> Option<Id> {
        let [range, body] = [&c.args[0], &c.args[1]];
        let Expr::Closure(cl) = body else {
            self.cx
                .error(body.span(), "expected `|i| expr`, the summand of index i");
            return None;
        };
        let var = match cl.inputs.iter().collect::<Vec<_>>().as_slice() {
            [syn::Pat::Ident(p)] => p.ident.clone(),
            _ => {
                self.cx
                    .error(cl.inputs.span(), "the summand takes one index, `|i| expr`");
                return None;
            }
        };
        let r = match crate::parse::Range::of(range, var) {
            Ok(r) => r,
            Err(e) => {
                self.cx.syn_error(e);
                return None;
            }
        };
        let mut terms = Vec::new();
        let ok = self.each(Some(&r), |lw| {
            terms.push(lw.expr(&cl.body)?);
            Some(())
        });
        ok.then(|| self.g.add(&terms))
    }
}

/// Lowers every expression (also after check errors, to report the expressions' own errors).
pub(crate) fn lower(cx: &Ctxt, p: &Problem) -> Option<Model> {
    let mut lw = Lowering {
        cx,
        g: Graph::default(),
        names: HashMap::new(),
        ints: HashMap::new(),
        loops: Vec::new(),
        skipped: p.skipped.iter().map(|i| i.to_string()).collect(),
    };
    for (n, e) in &p.consts {
        if let Some(v) = lw.int(e) {
            lw.ints.insert(n.to_string(), v);
        }
    }
    for (k, f) in p.fields.iter().enumerate() {
        let b = match f.len {
            None => Binding::Sym(Sym::Param(k, None)),
            Some(n) => Binding::Array((0..n).map(|i| lw.g.sym(Sym::Param(k, Some(i)))).collect()),
        };
        lw.names.insert(f.ident.to_string(), b);
    }
    for f in &p.rejected {
        lw.names.insert(f.to_string(), Binding::Poisoned);
    }
    let states = lw.declare(&p.states, Sym::X);
    let inputs = lw.declare(&p.inputs, Sym::U);
    let signals = lw.declare(&p.signals, Sym::W);
    for eq in &p.lets {
        lw.define(eq);
    }
    let nx = states.iter().map(|d| d.len).sum();
    let mut f: Vec<Option<Id>> = vec![None; nx];
    // Which elements an equation names (its expression may still fail to lower).
    let mut named = vec![false; nx];
    for eq in &p.dynamics {
        let Some(d) = states.iter().find(|d| eq.ident == d.name) else {
            continue;
        };
        let d = d.clone();
        lw.each(eq.range.as_ref(), |lw| {
            let k = match (&eq.index, d.array) {
                (Some(ix), true) => lw.element(ix, &eq.ident, d.len)?,
                (None, false) => 0,
                _ => return None,
            };
            let e = lw.expr(&eq.expr);
            if named[d.offset + k] {
                lw.cx.error(
                    eq.ident.span(),
                    format!("duplicate equation for state `{}`", d.element(k)),
                );
            } else {
                named[d.offset + k] = true;
                f[d.offset + k] = e;
            }
            Some(())
        });
    }
    for d in &states {
        for k in 0..d.len {
            if !named[d.offset + k] {
                let name = d.element(k);
                cx.error(
                    d.span,
                    format!(
                        "state `{name}` has no equation\nhelp: add `{name} = ..` to `dynamics(..)`"
                    ),
                );
            }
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
        lw.each(i.range.as_ref(), |lw| {
            let z = terminal(lw, &i.z);
            tineq.push(lower_inequality(lw, i, z)?);
            Some(())
        });
    }
    let mut ineq = Vec::new();
    for i in &p.inequalities {
        lw.each(i.range.as_ref(), |lw| {
            let z = lw.expr(&i.z);
            ineq.push(lower_inequality(lw, i, z)?);
            Some(())
        });
    }
    if cx.has_errors() {
        return None;
    }
    Some(Model {
        nx,
        nu: inputs.iter().map(|d| d.len).sum(),
        nw: signals.iter().map(|d| d.len).sum(),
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
        if let Some(&v) = self.ints.get(&s) {
            return Some(self.g.constant(v as f64));
        }
        match self.names.get(&s).cloned() {
            Some(Binding::Sym(sym)) => Some(self.g.sym(sym)),
            Some(Binding::Let(id)) => Some(id),
            Some(Binding::Array(elements)) => {
                let n = elements.len();
                self.cx.error(
                    ident.span(),
                    format!("`{s}` is an array of {n}\nhelp: index it with a literal, `{s}[0]`"),
                );
                None
            }
            Some(Binding::Poisoned) => None,
            None => {
                self.unknown(ident);
                None
            }
        }
    }

    /// The error for a name that is not declared: a field marked `#[ocp(skip)]`, or an unknown
    /// symbol, with the declared name it is closest to where one is close.
    fn unknown(&self, ident: &syn::Ident) {
        let s = ident.to_string();
        if self.skipped.contains(&s) {
            self.cx.error(
                ident.span(),
                format!("`{s}` is marked `#[ocp(skip)]`: not a parameter the model can read\nhelp: read it in the `signal_fn` method and pass what the model needs as a signal"),
            );
            return;
        }
        let help = match self.closest(&s) {
            Some(near) => format!("did you mean `{near}`?"),
            None => "declare it as a state, input, signal, `let` or field".to_string(),
        };
        self.cx
            .error(ident.span(), format!("unknown symbol `{s}`\nhelp: {help}"));
    }

    /// The declared name (or `t`) closest to `s` by edit distance, where `s` has at least three
    /// characters (any one letter is one edit from any other) and the distance is within a
    /// third of the longer name's length (at least one edit), the first in order on a tie.
    fn closest(&self, s: &str) -> Option<String> {
        if s.chars().count() < 3 {
            return None;
        }
        let mut names: Vec<&str> = self.names.keys().map(String::as_str).collect();
        names.push(TIME);
        names.sort_unstable();
        names
            .into_iter()
            .map(|n| (edit_distance(s, n), n))
            .filter(|&(d, n)| d > 0 && d <= (s.chars().count().max(n.chars().count()) / 3).max(1))
            .min_by_key(|&(d, _)| d)
            .map(|(_, n)| n.to_string())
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

    /// A string literal: an expression in Python's syntax (see `python`), read as the derive's
    /// syntax it rewrites to, every token of it at the literal's span.
    fn python(&mut self, s: &syn::LitStr) -> Option<Id> {
        let fail = |cx: &Ctxt, message: String| {
            cx.error(s.span(), message);
            None
        };
        let text = s.value();
        let rust = match crate::python::to_rust(&text) {
            Ok(rust) => rust,
            Err((at, message)) => {
                let near: String = text.chars().skip(at).take(12).collect();
                return fail(
                    self.cx,
                    format!("in the expression, at character {at} (`{near}`): {message}"),
                );
            }
        };
        let tokens: proc_macro2::TokenStream = match rust.parse() {
            Ok(t) => t,
            Err(e) => return fail(self.cx, format!("in the expression: {e}")),
        };
        match syn::parse2::<Expr>(respan(tokens, s.span())) {
            Ok(e) => self.expr(&e),
            Err(e) => fail(self.cx, format!("in the expression: {e}")),
        }
    }

    fn expr(&mut self, e: &Expr) -> Option<Id> {
        match e {
            Expr::Lit(syn::ExprLit {
                lit: Lit::Str(s), ..
            }) => self.python(s),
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
                unsupported(
                    "only arrays (parameters, states, inputs, signals, `let`s) can be indexed",
                ),
            );
            return None;
        };
        let len = match self.names.get(&name.to_string()) {
            Some(Binding::Array(elements)) => elements.len(),
            Some(Binding::Poisoned) => return None,
            None if !self.ints.contains_key(&name.to_string()) && name != TIME => {
                self.unknown(&name);
                return None;
            }
            _ => {
                self.cx
                    .error(name.span(), format!("`{name}` is not an array"));
                return None;
            }
        };
        let k = self.element(&ix.index, &name, len)?;
        match self.names.get(&name.to_string()) {
            Some(Binding::Array(elements)) => Some(elements[k]),
            _ => None,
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
        let is_sum = matches!(&*c.func, Expr::Path(p) if p.path.is_ident("sum"));
        if is_sum {
            if c.args.len() != 2 {
                self.cx.error(
                    c.func.span(),
                    "`sum` takes a range and a summand, `sum(lo..hi, |i| expr)`",
                );
                return None;
            }
            return self.sum(c);
        }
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

/// `tokens` with every span (through every group) set to `span`.
fn respan(tokens: proc_macro2::TokenStream, span: proc_macro2::Span) -> proc_macro2::TokenStream {
    use proc_macro2::{Group, TokenTree};
    tokens
        .into_iter()
        .map(|t| match t {
            TokenTree::Group(g) => {
                let mut inner = Group::new(g.delimiter(), respan(g.stream(), span));
                inner.set_span(span);
                TokenTree::Group(inner)
            }
            mut other => {
                other.set_span(span);
                other
            }
        })
        .collect()
}

/// Levenshtein's distance between two names, in characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let substitution = diagonal + usize::from(ca != cb);
            diagonal = row[j + 1];
            row[j + 1] = substitution.min(row[j] + 1).min(row[j + 1] + 1);
        }
    }
    row[b.len()]
}
