//! Schedules shared subexpressions: every node the outputs need is computed once, in
//! topological order, into a `let`; leaves are used in place. Also counts the arithmetic.

use std::collections::HashMap;

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::quote;

use crate::ir::{Func, Graph, Id, Node, Sym};
use crate::pairs::{share_pairs, Operand, Pairing};

/// The straight-line code for a set of outputs.
pub(crate) struct Block {
    /// The `let`s.
    pub(crate) lets: TokenStream,
    /// How to refer to each scheduled node.
    refs: HashMap<Id, TokenStream>,
    /// Arithmetic operations in the `let`s (a call of a special function counts one).
    pub(crate) ops: usize,
}

impl Block {
    /// The expression for node `id` (after the `let`s).
    pub(crate) fn get(&self, id: Id) -> TokenStream {
        self.refs[&id].clone()
    }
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

/// `b^k` for k ≥ 1 as products for small k.
fn power(b: &TokenStream, k: i32) -> (TokenStream, usize) {
    match k {
        1 => (b.clone(), 0),
        2 => (quote!((#b * #b)), 1),
        3 => (quote!((#b * #b * #b)), 2),
        _ => {
            let k = Literal::i32_suffixed(k);
            (quote!(#b.powi(#k)), 1)
        }
    }
}

/// The expression of a planned product's operand, making a shared pair's `let` (and those of
/// the pairs it is made of) at its first use.
fn operand(
    o: Operand,
    pairing: &Pairing,
    refs: &HashMap<Id, TokenStream>,
    made: &mut Vec<Option<TokenStream>>,
    lets: &mut TokenStream,
    ops: &mut usize,
) -> TokenStream {
    match o {
        Operand::Node(n) => refs[&n].clone(),
        Operand::Pair(k) => {
            if let Some(e) = &made[k] {
                return e.clone();
            }
            let (a, b) = pairing.pairs[k];
            let a = operand(a, pairing, refs, made, lets, ops);
            let b = operand(b, pairing, refs, made, lets, ops);
            let name = Ident::new(&format!("p{k}"), Span::call_site());
            lets.extend(quote!(let #name: f64 = #a * #b;));
            *ops += 1;
            made[k] = Some(quote!(#name));
            quote!(#name)
        }
    }
}

/// `a * b * c`.
fn product(factors: Vec<TokenStream>) -> TokenStream {
    let mut it = factors.into_iter();
    let first = it.next().unwrap_or_else(|| constant(1.0));
    it.fold(first, |acc, f| quote!(#acc * #f))
}

pub(crate) fn schedule(g: &Graph, roots: &[Id], leaf: &dyn Fn(Sym) -> TokenStream) -> Block {
    schedule_given(g, roots, leaf, &HashMap::new())
}

/// Like [`schedule`], with the nodes of `given` already available under the given expressions
/// (nothing below them is computed for their sake).
pub(crate) fn schedule_given(
    g: &Graph,
    roots: &[Id],
    leaf: &dyn Fn(Sym) -> TokenStream,
    given: &HashMap<Id, TokenStream>,
) -> Block {
    let mut refs: HashMap<Id, TokenStream> = HashMap::new();
    // The reciprocal of each base already computed, so that 1/b² is (1/b)² and not a division.
    let mut recips: HashMap<Id, TokenStream> = HashMap::new();
    let mut lets = TokenStream::new();
    let mut ops = 0;
    let order = g.reachable_until(roots, |n| given.contains_key(&n));
    let pairing = share_pairs(g, &order, |n| given.contains_key(&n));
    let mut made: Vec<Option<TokenStream>> = vec![None; pairing.pairs.len()];
    // sin a and cos a both needed: one `sin_cos` call.
    let mut sines: HashMap<Id, Id> = HashMap::new();
    let mut cosines: HashMap<Id, Id> = HashMap::new();
    for &n in &order {
        if given.contains_key(&n) {
            continue;
        }
        match g.node(n) {
            Node::Func(Func::Sin, a) => {
                sines.insert(*a, n);
            }
            Node::Func(Func::Cos, a) => {
                cosines.insert(*a, n);
            }
            _ => {}
        }
    }
    for n in order {
        if let Some(e) = given.get(&n) {
            refs.insert(n, e.clone());
            if let Node::Powi(b, -1) = g.node(n) {
                recips.insert(*b, e.clone());
            }
            continue;
        }
        let r = |i: &Id| refs[i].clone();
        let (expr, count) = match g.node(n) {
            Node::Const(b) => {
                refs.insert(n, constant(f64::from_bits(*b)));
                continue;
            }
            Node::Sym(s) => {
                refs.insert(n, leaf(*s));
                continue;
            }
            Node::Add(ts) => {
                let ts: Vec<TokenStream> = ts.iter().map(r).collect();
                (quote!(#(#ts)+*), ts.len() - 1)
            }
            Node::Mul(fs) => {
                // A reciprocal factor is its own shared `let` (one division, however many
                // products use it), so a product is multiplications only; pairs of factors
                // that several products share are multiplied once (see `pairs`).
                let coef = fs.iter().find_map(|&f| g.as_const(f)).unwrap_or(1.0);
                let mut factors = Vec::new();
                for &o in &pairing.products[&n] {
                    factors.push(operand(o, &pairing, &refs, &mut made, &mut lets, &mut ops));
                }
                let neg = coef == -1.0;
                if coef != 1.0 && !neg {
                    factors.insert(0, constant(coef));
                }
                let c = factors.len().saturating_sub(1) + usize::from(neg);
                let body = product(factors);
                (if neg { quote!(-(#body)) } else { body }, c)
            }
            Node::Powi(b, k) => {
                if *k > 0 {
                    power(&refs[b], *k)
                } else if *k == -1 {
                    match recips.get(b) {
                        Some(r) => (r.clone(), 0),
                        None => {
                            let rb = &refs[b];
                            (quote!(1.0f64 / #rb), 1)
                        }
                    }
                } else {
                    let (r, extra) = match recips.get(b) {
                        Some(r) => (r.clone(), 0),
                        None => {
                            let rb = &refs[b];
                            let name = Ident::new(&format!("r{n}"), Span::call_site());
                            lets.extend(quote!(let #name: f64 = 1.0f64 / #rb;));
                            recips.insert(*b, quote!(#name));
                            (quote!(#name), 1)
                        }
                    };
                    let (p, c) = power(&r, -k);
                    (p, c + extra)
                }
            }
            Node::Powf(a, b) => {
                let (a, b) = (r(a), r(b));
                (quote!(#a.powf(#b)), 1)
            }
            Node::Func(Func::Sin | Func::Cos, a)
                if sines.contains_key(a) && cosines.contains_key(a) =>
            {
                if refs.contains_key(&n) {
                    // Its partner's `sin_cos` defined it.
                    continue;
                }
                let (sn, cn) = (sines[a], cosines[a]);
                let (ns, nc) = (
                    Ident::new(&format!("t{sn}"), Span::call_site()),
                    Ident::new(&format!("t{cn}"), Span::call_site()),
                );
                let a = r(a);
                lets.extend(quote!(let (#ns, #nc): (f64, f64) = ::cgmres::__private::sin_cos(#a);));
                refs.insert(sn, quote!(#ns));
                refs.insert(cn, quote!(#nc));
                ops += 2;
                continue;
            }
            Node::Func(f @ (Func::Sin | Func::Cos), a) => {
                let a = r(a);
                let m = Ident::new(f.name(), Span::call_site());
                (quote!(::cgmres::__private::#m(#a)), 1)
            }
            Node::Func(f, a) => {
                let a = r(a);
                let m = Ident::new(f.name(), Span::call_site());
                (quote!(#a.#m()), 1)
            }
            Node::Atan2(y, x) => {
                let (y, x) = (r(y), r(x));
                (quote!(#y.atan2(#x)), 1)
            }
        };
        let name = Ident::new(&format!("t{n}"), Span::call_site());
        lets.extend(quote!(let #name: f64 = #expr;));
        refs.insert(n, quote!(#name));
        if let Node::Powi(b, -1) = g.node(n) {
            recips.insert(*b, quote!(#name));
        }
        ops += count;
    }
    Block { lets, refs, ops }
}
