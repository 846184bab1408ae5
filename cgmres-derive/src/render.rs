//! Renders a [`Schedule`] of the symbolic engine as Rust: one `let` per step, leaves and given
//! values as the tokens the caller names.

use std::collections::HashMap;

use cgmres_symbolic::{Graph, Id, Op, Schedule, Step, Sym, Value};
use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::quote;

/// A schedule with its `let`s rendered.
pub(crate) struct Block {
    /// The `let`s.
    pub(crate) lets: TokenStream,
    schedule: Schedule,
    leaves: HashMap<Sym, TokenStream>,
    given: Vec<TokenStream>,
}

impl Block {
    /// The expression for node `id` (after the `let`s).
    pub(crate) fn get(&self, id: Id) -> TokenStream {
        self.value(self.schedule.get(id))
    }

    fn value(&self, v: Value) -> TokenStream {
        match v {
            Value::Const(c) => constant(c),
            Value::Leaf(s) => self.leaves[&s].clone(),
            Value::Temp(k) => temp(k),
            Value::Given(k) => self.given[k].clone(),
        }
    }
}

fn temp(k: usize) -> TokenStream {
    let name = Ident::new(&format!("t{k}"), Span::call_site());
    quote!(#name)
}

pub(crate) fn constant(v: f64) -> TokenStream {
    if v.is_nan() {
        quote!(::core::f64::NAN)
    } else if v.is_infinite() {
        if v > 0.0 {
            quote!(::core::f64::INFINITY)
        } else {
            quote!(::core::f64::NEG_INFINITY)
        }
    } else if v < 0.0 {
        let l = Literal::f64_suffixed(-v);
        quote!((-#l))
    } else {
        let l = Literal::f64_suffixed(v);
        quote!(#l)
    }
}

/// Renders `schedule`; `leaf` names each symbol, `given` the given values in order.
pub(crate) fn render(
    g: &Graph,
    schedule: Schedule,
    leaf: &dyn Fn(Sym) -> TokenStream,
    given: Vec<TokenStream>,
) -> Block {
    let leaves: HashMap<Sym, TokenStream> = (0..g.len())
        .filter_map(|n| match g.node(n) {
            cgmres_symbolic::Node::Sym(s) => Some((*s, leaf(*s))),
            _ => None,
        })
        .collect();
    let mut block = Block {
        lets: TokenStream::new(),
        schedule,
        leaves,
        given,
    };
    let mut lets = TokenStream::new();
    for step in &block.schedule.steps {
        match step {
            Step::Let { temp: k, op } => {
                let name = temp(*k);
                let expr = expression(&block, op);
                lets.extend(quote!(let #name: f64 = #expr;));
            }
            Step::SinCos { sin, cos, arg } => {
                let (s, c, a) = (temp(*sin), temp(*cos), block.value(*arg));
                lets.extend(
                    quote!(let (#s, #c): (f64, f64) = ::cgmres::__private::math::sin_cos(#a);),
                );
            }
        }
    }
    block.lets = lets;
    block
}

fn expression(b: &Block, op: &Op) -> TokenStream {
    let v = |x: &Value| b.value(*x);
    match op {
        Op::Add(ts) => {
            let ts: Vec<TokenStream> = ts.iter().map(v).collect();
            quote!(#(#ts)+*)
        }
        Op::Mul { factors, neg } => {
            let mut it = factors.iter().map(v);
            let first = it.next().unwrap_or_else(|| constant(1.0));
            let body = it.fold(first, |acc, f| quote!(#acc * #f));
            if *neg {
                quote!(-(#body))
            } else {
                body
            }
        }
        Op::Pow(base, k) => {
            let b = v(base);
            match k {
                1 => b,
                2 => quote!((#b * #b)),
                3 => quote!((#b * #b * #b)),
                _ => {
                    let k = Literal::i32_suffixed(*k);
                    quote!(::cgmres::__private::math::powi(#b, #k))
                }
            }
        }
        Op::Recip(base) => {
            let b = v(base);
            quote!(1.0f64 / #b)
        }
        Op::Powf(a, e) => {
            let (a, e) = (v(a), v(e));
            quote!(::cgmres::__private::math::powf(#a, #e))
        }
        // Every function through `cgmres::math`, which builds with and without `std`.
        Op::Func(f, a) => {
            let a = v(a);
            let m = Ident::new(f.name(), Span::call_site());
            quote!(::cgmres::__private::math::#m(#a))
        }
        Op::Atan2(y, x) => {
            let (y, x) = (v(y), v(x));
            quote!(::cgmres::__private::math::atan2(#y, #x))
        }
    }
}
