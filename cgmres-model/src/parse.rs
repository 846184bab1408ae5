//! Parses the struct and its `#[ocp(...)]` attributes into an AST that keeps spans.

use proc_macro2::Span;
use syn::parse::{Parse, ParseStream};
use syn::punctuated::Punctuated;
use syn::spanned::Spanned;
use syn::{Data, DeriveInput, Expr, Fields, Ident, Token, Type};

use crate::ctxt::Ctxt;
use crate::symbol::*;

/// A parameter: a field of type f64 or [f64; N].
pub struct Field {
    /// The field's name.
    pub ident: Ident,
    /// The array length, or None for a scalar.
    pub len: Option<usize>,
}

/// How an inequality is imposed, with its weight expression.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MethodKind {
    /// Ohtsuka's dummy input.
    Dummy,
    /// The log barrier.
    Barrier,
    /// The relaxed barrier; its `delta` is the inequality's own option.
    Relaxed,
    /// The soft penalty.
    Penalty,
    /// Fischer–Burmeister's semi-smooth condition.
    SemiSmooth,
}

/// An inequality as written.
pub struct Ineq {
    /// Where it is written.
    pub span: Span,
    /// `inequality(..) for i in lo..hi`: one inequality per i.
    pub range: Option<Range>,
    /// The constrained expression z.
    pub z: Expr,
    /// Its lower bound, if any.
    pub lower: Option<Expr>,
    /// Its upper bound, if any.
    pub upper: Option<Expr>,
    /// How it is imposed, with the weight's expression.
    pub method: Option<(MethodKind, Expr)>,
    /// `delta = ..` (the relaxed barrier's), with the span of its key.
    pub delta: Option<(Span, Expr)>,
}

/// Everything the attributes declare.
pub struct Problem {
    /// The struct's name.
    pub ident: Ident,
    /// Where it is written.
    pub span: Span,
    /// Its parameters (the `f64` and `[f64; N]` fields).
    pub fields: Vec<Field>,
    /// Fields marked `#[ocp(skip)]`: not parameters (any type, read by `signal_fn`).
    pub skipped: Vec<Ident>,
    /// Fields that could not be parameters (their error already recorded): their uses are not
    /// reported again.
    pub rejected: Vec<Ident>,
    /// `const NAME = n`: integer constants for lengths and indices.
    pub consts: Vec<(Ident, Expr)>,
    /// The states, in order.
    pub states: Vec<Decl>,
    /// The inputs, in order.
    pub inputs: Vec<Decl>,
    /// The signals, in order.
    pub signals: Vec<Decl>,
    /// `signal_fn = path`: the function that writes the signals.
    pub signal_fn: Option<syn::Path>,
    /// The `let` definitions, in order.
    pub lets: Vec<Equation>,
    /// One equation per state.
    pub dynamics: Vec<Equation>,
    /// The stage cost L.
    pub stage_cost: Option<Expr>,
    /// The terminal cost φ.
    pub terminal_cost: Option<Expr>,
    /// The equality constraints C = 0.
    pub equalities: Vec<Expr>,
    /// The stage inequalities.
    pub inequalities: Vec<Ineq>,
    /// `terminal_equality(..)`: Ψ(x(t + T)) = 0.
    pub terminal_equalities: Vec<Expr>,
    /// `terminal_inequality(..)`, on x(t + T).
    pub terminal_inequalities: Vec<Ineq>,
}

/// One comma-separated item of an `#[ocp(...)]` attribute.
#[allow(clippy::large_enum_variant)] // parsed once per attribute item
enum Item {
    Names(Ident, Punctuated<Decl, Token![,]>),
    SignalFn(syn::Path),
    Const(Ident, Expr),
    Let(Equation),
    Dynamics(Punctuated<Equation, Token![,]>),
    Cost(Ident, Expr),
    Equality(Expr),
    Inequality(Ineq),
    TerminalEquality(Expr),
    TerminalInequality(Ineq),
}

/// A state, input or signal: a scalar `name`, or an array `name[len]` or `name: [f64; len]`
/// (`len` an integer expression of literals and `const`s).
pub struct Decl {
    /// The declared name.
    pub ident: Ident,
    /// The array length, for an indexed declaration.
    pub len: Option<Expr>,
}

impl Parse for Decl {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let ident: Ident = input.parse()?;
        let len = if input.peek(syn::token::Bracket) {
            let content;
            syn::bracketed!(content in input);
            Some(content.parse()?)
        } else if input.peek(Token![:]) {
            // `name: [f64; len]`, the same as `name[len]`.
            input.parse::<Token![:]>()?;
            match input.parse::<Type>()? {
                Type::Array(a) if matches!(&*a.elem, Type::Path(p) if p.path.is_ident("f64")) => {
                    Some(a.len)
                }
                other => {
                    return Err(syn::Error::new(
                        other.span(),
                        "expected `[f64; len]`, or write `name[len]`",
                    ))
                }
            }
        } else {
            None
        };
        Ok(Decl { ident, len })
    }
}

/// `for var in lo..hi`: a compile-time loop, unrolled.
pub struct Range {
    /// The index variable.
    pub var: Ident,
    /// The first value.
    pub lo: Expr,
    /// One past the last value.
    pub hi: Expr,
}

impl Range {
    /// `for var in lo..hi`, after an equation.
    fn parse_suffix(input: ParseStream) -> syn::Result<Option<Range>> {
        if !input.peek(Token![for]) {
            return Ok(None);
        }
        input.parse::<Token![for]>()?;
        let var: Ident = input.parse()?;
        input.parse::<Token![in]>()?;
        let e: Expr = input.parse()?;
        Range::of(&e, var).map(Some)
    }

    /// The bounds of a half-open range expression `lo..hi`.
    pub fn of(e: &Expr, var: Ident) -> syn::Result<Range> {
        match e {
            Expr::Range(r) if matches!(r.limits, syn::RangeLimits::HalfOpen(_)) => {
                match (&r.start, &r.end) {
                    (Some(lo), Some(hi)) => Ok(Range {
                        var,
                        lo: (**lo).clone(),
                        hi: (**hi).clone(),
                    }),
                    _ => Err(syn::Error::new(
                        e.span(),
                        "a loop needs both bounds, `lo..hi`",
                    )),
                }
            }
            _ => Err(syn::Error::new(
                e.span(),
                "expected a half-open range `lo..hi` of integers",
            )),
        }
    }
}

/// `name = expr`, `name[index] = expr`, or `name[index] = expr for i in lo..hi` (one equation
/// per i; `let` arrays take `name[i] = .. for i in 0..n`).
pub struct Equation {
    /// The name defined (a `let`) or the state whose rate it is (a dynamics equation).
    pub ident: Ident,
    /// The index, where the name is an array.
    pub index: Option<Expr>,
    /// The right-hand side.
    pub expr: Expr,
    /// `for i in lo..hi`: one equation per i.
    pub range: Option<Range>,
}

impl Parse for Equation {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let ident: Ident = input.parse()?;
        let index = if input.peek(syn::token::Bracket) {
            let content;
            syn::bracketed!(content in input);
            Some(content.parse()?)
        } else {
            None
        };
        input.parse::<Token![=]>()?;
        let expr = input.parse()?;
        let range = Range::parse_suffix(input)?;
        Ok(Equation {
            ident,
            index,
            expr,
            range,
        })
    }
}

/// `key = expr` inside `inequality(...)`.
struct Option_(Ident, Expr);

impl Parse for Option_ {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let name: Ident = input.parse()?;
        input.parse::<Token![=]>()?;
        Ok(Option_(name, input.parse()?))
    }
}

impl Parse for Item {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        if input.peek(Token![let]) {
            input.parse::<Token![let]>()?;
            return Ok(Item::Let(input.parse()?));
        }
        if input.peek(Token![const]) {
            input.parse::<Token![const]>()?;
            let name: Ident = input.parse()?;
            input.parse::<Token![=]>()?;
            return Ok(Item::Const(name, input.parse()?));
        }
        let key: Ident = input.parse()?;
        let k = key.to_string();
        let parens = |input: ParseStream| -> syn::Result<proc_macro2::TokenStream> {
            let content;
            syn::parenthesized!(content in input);
            content.parse()
        };
        match k.as_str() {
            STATES | INPUTS | SIGNALS => {
                let content;
                syn::parenthesized!(content in input);
                Ok(Item::Names(key, content.parse_terminated(Decl::parse, Token![,])?))
            }
            SIGNAL_FN => {
                input.parse::<Token![=]>()?;
                Ok(Item::SignalFn(input.parse()?))
            }
            DYNAMICS => {
                let content;
                syn::parenthesized!(content in input);
                Ok(Item::Dynamics(content.parse_terminated(Equation::parse, Token![,])?))
            }
            STAGE_COST | TERMINAL_COST => {
                input.parse::<Token![=]>()?;
                Ok(Item::Cost(key, input.parse()?))
            }
            EQUALITY | TERMINAL_EQUALITY => {
                let tokens = parens(input)?;
                let e = syn::parse2(tokens)?;
                Ok(if key == EQUALITY {
                    Item::Equality(e)
                } else {
                    Item::TerminalEquality(e)
                })
            }
            INEQUALITY | TERMINAL_INEQUALITY => {
                let content;
                syn::parenthesized!(content in input);
                let z: Expr = content.parse()?;
                let mut ineq = Ineq {
                    span: key.span(),
                    range: None,
                    z,
                    lower: None,
                    upper: None,
                    method: None,
                    delta: None,
                };
                while !content.is_empty() {
                    content.parse::<Token![,]>()?;
                    if content.is_empty() {
                        break;
                    }
                    let Option_(name, e) = content.parse()?;
                    let slot_taken = |what: &str| {
                        syn::Error::new(name.span(), format!("duplicate `{what}` in `inequality(...)`"))
                    };
                    match name.to_string().as_str() {
                        LOWER if ineq.lower.is_none() => ineq.lower = Some(e),
                        UPPER if ineq.upper.is_none() => ineq.upper = Some(e),
                        DELTA if ineq.delta.is_none() => ineq.delta = Some((name.span(), e)),
                        DUMMY | BARRIER | RELAXED | PENALTY | SEMISMOOTH if ineq.method.is_some() => {
                            return Err(syn::Error::new(
                                name.span(),
                                "an inequality takes one method: `dummy = weight`, `barrier = weight`, `relaxed = weight` (with `delta = ..`), `penalty = weight` or `semismooth = epsilon`",
                            ))
                        }
                        DUMMY => ineq.method = Some((MethodKind::Dummy, e)),
                        BARRIER => ineq.method = Some((MethodKind::Barrier, e)),
                        RELAXED => ineq.method = Some((MethodKind::Relaxed, e)),
                        PENALTY => ineq.method = Some((MethodKind::Penalty, e)),
                        SEMISMOOTH => ineq.method = Some((MethodKind::SemiSmooth, e)),
                        LOWER | UPPER | DELTA => return Err(slot_taken(&name.to_string())),
                        other => {
                            return Err(syn::Error::new(
                                name.span(),
                                format!("unknown `inequality` option `{other}`\nhelp: expected `lower = ..`, `upper = ..`, `dummy = weight`, `barrier = weight`, `relaxed = weight` (with `delta = ..`), `penalty = weight` or `semismooth = epsilon`"),
                            ))
                        }
                    }
                }
                ineq.range = Range::parse_suffix(input)?;
                Ok(if key == INEQUALITY {
                    Item::Inequality(ineq)
                } else {
                    Item::TerminalInequality(ineq)
                })
            }
            other => Err(syn::Error::new(
                key.span(),
                format!(
                    "unknown `ocp` item `{other}`\nhelp: expected one of `states(..)`, `inputs(..)`, `signals(..)`, `signal_fn = path`, `let name = expr`, `dynamics(..)`, `stage_cost = expr`, `terminal_cost = expr`, `equality(expr)`, `inequality(expr, ..)`, `terminal_equality(expr)`, `terminal_inequality(expr, ..)`"
                ),
            )),
        }
    }
}

/// Whether a field carries `#[ocp(skip)]` (an error for any other `#[ocp(..)]` on a field).
fn is_skipped(cx: &Ctxt, f: &syn::Field) -> bool {
    let mut skip = false;
    for attr in f.attrs.iter().filter(|a| a.path().is_ident(OCP)) {
        let parsed = attr.parse_nested_meta(|meta| {
            if meta.path.is_ident(SKIP) {
                skip = true;
                Ok(())
            } else {
                Err(meta.error("unknown field attribute\nhelp: a field takes `#[ocp(skip)]` only"))
            }
        });
        if let Err(e) = parsed {
            cx.syn_error(e);
        }
    }
    skip
}

fn field_of(cx: &Ctxt, f: &syn::Field) -> Option<Field> {
    let ident = f.ident.clone()?;
    let is_f64 =
        |t: &Type| matches!(t, Type::Path(p) if p.qself.is_none() && p.path.is_ident("f64"));
    let len = match &f.ty {
        t if is_f64(t) => None,
        Type::Array(a) if is_f64(&a.elem) => match &a.len {
            Expr::Lit(syn::ExprLit {
                lit: syn::Lit::Int(n),
                ..
            }) => match n.base10_parse::<usize>() {
                Ok(n) => Some(n),
                Err(e) => {
                    cx.syn_error(e);
                    return None;
                }
            },
            other => {
                cx.error(other.span(), "array length must be an integer literal");
                return None;
            }
        },
        other => {
            cx.error(
                other.span(),
                format!(
                    "field `{ident}` is not f64\nhelp: parameters are `f64` or `[f64; N]` fields; mark a field the model does not read (for its `signal_fn`) `#[ocp(skip)]`"
                ),
            );
            return None;
        }
    };
    Some(Field { ident, len })
}

impl Problem {
    /// Reads the struct and its attributes; records every error and returns what it could read.
    pub(crate) fn from_input(cx: &Ctxt, input: &DeriveInput) -> Option<Problem> {
        if !input.generics.params.is_empty() {
            cx.error(
                input.generics.span(),
                "`#[derive(Ocp)]` does not support generic structs",
            );
        }
        let (mut skipped, mut rejected) = (Vec::new(), Vec::new());
        let fields = match &input.data {
            Data::Struct(s) => match &s.fields {
                Fields::Named(n) => n
                    .named
                    .iter()
                    .filter(|f| {
                        let skip = is_skipped(cx, f);
                        if skip {
                            skipped.extend(f.ident.clone());
                        }
                        !skip
                    })
                    .filter_map(|f| {
                        let field = field_of(cx, f);
                        if field.is_none() {
                            rejected.extend(f.ident.clone());
                        }
                        field
                    })
                    .collect(),
                Fields::Unit => Vec::new(),
                Fields::Unnamed(u) => {
                    cx.error(
                        u.span(),
                        "`#[derive(Ocp)]` needs named fields (the parameters)",
                    );
                    Vec::new()
                }
            },
            _ => {
                cx.error(
                    input.ident.span(),
                    "`#[derive(Ocp)]` applies to structs only",
                );
                return None;
            }
        };
        let mut p = Problem {
            ident: input.ident.clone(),
            span: input.ident.span(),
            fields,
            skipped,
            rejected,
            consts: Vec::new(),
            states: Vec::new(),
            inputs: Vec::new(),
            signals: Vec::new(),
            signal_fn: None,
            lets: Vec::new(),
            dynamics: Vec::new(),
            stage_cost: None,
            terminal_cost: None,
            equalities: Vec::new(),
            inequalities: Vec::new(),
            terminal_equalities: Vec::new(),
            terminal_inequalities: Vec::new(),
        };
        for attr in input.attrs.iter().filter(|a| a.path().is_ident(OCP)) {
            // Parse item by item, so that one bad item does not hide the others.
            let parsed = attr.parse_args_with(|input: ParseStream| {
                let mut items = Vec::new();
                while !input.is_empty() {
                    match input.parse::<Item>() {
                        Ok(item) => items.push(item),
                        Err(e) => {
                            cx.syn_error(e);
                            while !input.is_empty() && !input.peek(Token![,]) {
                                input.parse::<proc_macro2::TokenTree>()?;
                            }
                        }
                    }
                    if !input.is_empty() {
                        input.parse::<Token![,]>()?;
                    }
                }
                Ok(items)
            });
            match parsed {
                Ok(items) => {
                    for item in items {
                        p.take(cx, item);
                    }
                }
                Err(e) => cx.syn_error(e),
            }
        }
        Some(p)
    }

    fn take(&mut self, cx: &Ctxt, item: Item) {
        match item {
            Item::Names(key, names) => {
                let list = match key.to_string().as_str() {
                    STATES => &mut self.states,
                    INPUTS => &mut self.inputs,
                    _ => &mut self.signals,
                };
                if !list.is_empty() {
                    cx.error(key.span(), format!("duplicate `{key}(..)`"));
                }
                list.extend(names);
            }
            Item::SignalFn(path) => {
                if self.signal_fn.is_some() {
                    cx.error(path.span(), "duplicate `signal_fn`");
                }
                self.signal_fn = Some(path);
            }
            Item::Const(name, e) => self.consts.push((name, e)),
            Item::Let(eq) => self.lets.push(eq),
            Item::Dynamics(eqs) => self.dynamics.extend(eqs),
            Item::Cost(key, e) => {
                let slot = if key == STAGE_COST {
                    &mut self.stage_cost
                } else {
                    &mut self.terminal_cost
                };
                if slot.is_some() {
                    cx.error(key.span(), format!("duplicate `{key}`"));
                }
                *slot = Some(e);
            }
            Item::Equality(e) => self.equalities.push(e),
            Item::Inequality(i) => self.inequalities.push(i),
            Item::TerminalEquality(e) => self.terminal_equalities.push(e),
            Item::TerminalInequality(i) => self.terminal_inequalities.push(i),
        }
    }
}
