//! Rules that span several attributes, one function per rule.

use std::collections::HashMap;

use proc_macro2::Span;

use crate::ctxt::Ctxt;
use crate::parse::{MethodKind, Problem};
use crate::symbol::TIME;
use syn::spanned::Spanned;

pub(crate) fn check(cx: &Ctxt, p: &Problem) {
    unique_names(cx, p);
    one_equation_per_state(cx, p);
    required_items(cx, p);
    signals_have_a_source(cx, p);
    inequalities_have_a_method(cx, p);
    terminal_inequalities_are_cost_terms(cx, p);
}

/// A name means one thing: states, inputs, signals, `let`s, parameters and `t` never share one.
/// A duplicate is reported at its second declaration.
fn unique_names(cx: &Ctxt, p: &Problem) {
    let mut seen: HashMap<String, &'static str> = HashMap::new();
    let mut declare = |name: &syn::Ident, what: &'static str| {
        let s = name.to_string();
        if s == TIME {
            cx.error(name.span(), "`t` is the time and cannot be redeclared");
        } else if let Some(first) = seen.get(&s) {
            cx.error(
                name.span(),
                format!("duplicate name `{s}` (already a {first})"),
            );
        } else {
            seen.insert(s, what);
        }
    };
    for f in &p.fields {
        declare(&f.ident, "parameter");
    }
    for (n, _) in &p.consts {
        declare(n, "`const`");
    }
    for d in &p.states {
        declare(&d.ident, "state");
    }
    for d in &p.inputs {
        declare(&d.ident, "input");
    }
    for d in &p.signals {
        declare(&d.ident, "signal");
    }
    for eq in &p.lets {
        declare(&eq.ident, "`let` definition");
    }
}

/// `dynamics(..)` names states only, each scalar state without an index and each array state
/// with one. (That every element has exactly one equation is checked where the indices are
/// known, in lowering.)
fn one_equation_per_state(cx: &Ctxt, p: &Problem) {
    for eq in &p.dynamics {
        let s = eq.ident.to_string();
        let Some(d) = p.states.iter().find(|d| d.ident == s) else {
            cx.error(
                eq.ident.span(),
                format!("`{s}` is not a state\nhelp: declare it in `states(..)`"),
            );
            continue;
        };
        match (&d.len, &eq.index) {
            (None, Some(ix)) => cx.error(
                ix.span(),
                format!("`{s}` is a scalar state\nhelp: write `{s} = ..`"),
            ),
            (Some(_), None) => cx.error(
                eq.ident.span(),
                format!("`{s}` is an array state\nhelp: write `{s}[i] = .. for i in 0..n`, or one equation per element `{s}[0] = ..`"),
            ),
            _ => {}
        }
        if let (None, Some(r)) = (&eq.index, &eq.range) {
            cx.error(
                r.var.span(),
                "a loop needs an indexed equation, `name[i] = .. for i in lo..hi`",
            );
        }
    }
}

/// States, inputs and a stage cost are required.
fn required_items(cx: &Ctxt, p: &Problem) {
    let missing = |what: &str, help: &str| {
        cx.error(p.span, format!("missing `#[ocp({what})]`\nhelp: {help}"));
    };
    if p.states.is_empty() {
        missing("states(..)", "name the states, for example `states(x, v)`");
    }
    if p.inputs.is_empty() {
        missing("inputs(..)", "name the inputs, for example `inputs(force)`");
    }
    if p.stage_cost.is_none() {
        missing("stage_cost = ..", "write the stage cost L as an expression");
    }
}

/// Declared signals need a function that computes them, and the function needs signals.
fn signals_have_a_source(cx: &Ctxt, p: &Problem) {
    match (&p.signals.first(), &p.signal_fn) {
        (Some(first), None) => cx.error(
            first.ident.span(),
            "signals need `signal_fn = method`\nhelp: a method `fn(&self, t: f64, w: &mut [f64])` that writes them",
        ),
        (None, Some(path)) => cx.error(
            syn::spanned::Spanned::span(path),
            "`signal_fn` without `signals(..)`",
        ),
        _ => {}
    }
}

/// A terminal inequality is a cost term on x(t + T): it has no stage to carry a dummy input or a
/// semi-smooth multiplier.
fn terminal_inequalities_are_cost_terms(cx: &Ctxt, p: &Problem) {
    for i in &p.terminal_inequalities {
        if let Some((MethodKind::Dummy | MethodKind::SemiSmooth, e)) = &i.method {
            cx.error(
                e.span(),
                "a terminal inequality is a cost term\nhelp: use `barrier = weight`, `relaxed = weight, delta = ..` or `penalty = weight`",
            );
        }
    }
}

/// Every inequality names its method and at least one bound.
fn inequalities_have_a_method(cx: &Ctxt, p: &Problem) {
    for i in p.inequalities.iter().chain(&p.terminal_inequalities) {
        let span: Span = i.span;
        if i.method.is_none() {
            cx.error(
                span,
                "an inequality needs a method\nhelp: add `dummy = weight`, `barrier = weight`, `relaxed = weight` (with `delta = ..`), `penalty = weight` or `semismooth = epsilon`",
            );
        }
        // The relaxed barrier's quadratic starts at a slack δ: it needs one, and no other method
        // takes one.
        match (&i.method, &i.delta) {
            (Some((MethodKind::Relaxed, e)), None) => cx.error(
                e.span(),
                "`relaxed` needs `delta = ..`\nhelp: the slack below which the barrier is quadratic, for example `delta = 0.1`",
            ),
            (Some((m, _)), Some((span, _))) if *m != MethodKind::Relaxed => cx.error(
                *span,
                "`delta` belongs to the relaxed barrier\nhelp: write `relaxed = weight, delta = ..`, or remove `delta`",
            ),
            _ => {}
        }
        // The Fischer–Burmeister condition pairs one multiplier with one slack.
        if matches!(i.method, Some((MethodKind::SemiSmooth, _)))
            && i.lower.is_some()
            && i.upper.is_some()
        {
            cx.error(
                span,
                "`semismooth` takes one bound\nhelp: write a box as two inequalities, one with `lower = ..` and one with `upper = ..`",
            );
        }
        if i.lower.is_none() && i.upper.is_none() {
            cx.error(
                span,
                "an inequality needs a bound\nhelp: add `lower = ..` and/or `upper = ..`",
            );
        }
    }
}
