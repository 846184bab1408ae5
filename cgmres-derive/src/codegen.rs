//! Prints the analysed model ([`Plan`]): each row of its method table as a method of `Ocp` or
//! `QuadraticModel` (signature and exact slice lengths from the row's slices, body from its
//! schedule), and the items that are not expressions (constants, signals, parameter checks,
//! inequality declarations).

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::quote;

use cgmres_symbolic::Sym;

use crate::render::{render, Block};
use cgmres_model::analysis::{Given, Method, Outputs, Plan, Trait};
use cgmres_model::parse::{MethodKind, Problem};

/// How the generated code names each symbol.
fn leaf(p: &Problem) -> impl Fn(Sym) -> TokenStream + '_ {
    move |s| {
        let i = |k: usize| Literal::usize_unsuffixed(k);
        let indexed = |name: &str, k: usize| {
            let name = Ident::new(name, Span::call_site());
            let k = i(k);
            quote!(#name[#k])
        };
        match s {
            Sym::T => quote!(t),
            Sym::X(k) => indexed("x", k),
            Sym::U(k) => indexed("u", k),
            Sym::W(k) => indexed("w", k),
            Sym::Lam(k) => indexed("lambda", k),
            Sym::Mu(k) => indexed("mu", k),
            Sym::V(k) => indexed("v", k),
            Sym::Param(f, None) => {
                let name = &p.fields[f].ident;
                quote!(self.#name)
            }
            Sym::Param(f, Some(k)) => {
                let name = &p.fields[f].ident;
                let k = i(k);
                quote!(self.#name[#k])
            }
        }
    }
}

/// One method of the table: signature, slices resized to their exact lengths (one bounds check
/// per slice up front, after which every constant index is in range), `let`s and outputs.
fn method(p: &Problem, plan: &Plan, m: &Method) -> TokenStream {
    let given = m
        .given
        .iter()
        .map(|g| {
            let (name, k) = match *g {
                Given::Time(k) => ("time", k),
                Given::Cache(k) => ("cache", k),
            };
            let (name, k) = (
                Ident::new(name, Span::call_site()),
                Literal::usize_unsuffixed(k),
            );
            quote!(#name[#k])
        })
        .collect();
    let block = render(&plan.g, m.schedule.clone(), &leaf(p), given);
    let name = Ident::new(m.name, Span::call_site());
    let mut params = TokenStream::new();
    let mut sized = TokenStream::new();
    for s in &m.slices {
        let id = Ident::new(s.name, Span::call_site());
        let len = Literal::usize_unsuffixed(s.len);
        if s.out {
            params.extend(quote!(, #id: &mut [f64]));
            sized.extend(quote!(let #id = &mut #id[..#len];));
        } else {
            params.extend(quote!(, #id: &[f64]));
            sized.extend(quote!(let #id = &#id[..#len];));
        }
    }
    let lets = &block.lets;
    let inline = if m.always {
        quote!(#[inline(always)])
    } else {
        quote!(#[inline])
    };
    match &m.outputs {
        Outputs::Scalar(e) => {
            let v = block.get(*e);
            quote! {
                #inline
                fn #name(&self, t: f64 #params) -> f64 { #sized #lets #v }
            }
        }
        Outputs::Slices(groups) => {
            let writes = groups
                .iter()
                .map(|(target, exprs, add)| assign(plan, &block, target, exprs, *add));
            quote! {
                #inline
                fn #name(&self, t: f64 #params) { #sized #lets #(#writes)* }
            }
        }
    }
}

/// `out[i] += e_i` for the nonzero entries (`add`), or `out[i] = e_i` for all (`!add`).
fn assign(
    plan: &Plan,
    b: &Block,
    out: &str,
    exprs: &[cgmres_symbolic::Id],
    add: bool,
) -> TokenStream {
    let out = Ident::new(out, Span::call_site());
    let mut ts = TokenStream::new();
    for (i, &e) in exprs.iter().enumerate() {
        if add && plan.g.as_const(e) == Some(0.0) {
            continue;
        }
        let v = b.get(e);
        let i = Literal::usize_unsuffixed(i);
        ts.extend(if add {
            quote!(#out[#i] += #v;)
        } else {
            quote!(#out[#i] = #v;)
        });
    }
    ts
}

/// The match arms `i => Some(Inequality::new(lower, upper, method))` of `bounds`.
fn declarations(p: &Problem, plan: &Plan, bounds: &[cgmres_model::analysis::Bound]) -> TokenStream {
    let mut arms = TokenStream::new();
    for (i, q) in bounds.iter().enumerate() {
        let b = render(&plan.g, q.schedule.clone(), &leaf(p), Vec::new());
        let lets = &b.lets;
        let lower = q
            .lower
            .map_or(quote!(::core::f64::NEG_INFINITY), |e| b.get(e));
        let upper = q.upper.map_or(quote!(::core::f64::INFINITY), |e| b.get(e));
        let weight = b.get(q.weight);
        let delta = q.delta.map_or(quote!(::core::f64::NAN), |e| b.get(e));
        let method = match q.method {
            MethodKind::Dummy => quote!(Dummy { weight: #weight }),
            MethodKind::Barrier => quote!(Barrier { weight: #weight }),
            MethodKind::Relaxed => quote!(RelaxedBarrier { weight: #weight, delta: #delta }),
            MethodKind::Penalty => quote!(Penalty { weight: #weight }),
            MethodKind::SemiSmooth => quote!(SemiSmooth { weight: #weight }),
        };
        let i = Literal::usize_unsuffixed(i);
        arms.extend(quote! {
            #i => {
                #lets
                ::core::option::Option::Some(::cgmres::__private::Inequality::new(
                    #lower, #upper, ::cgmres::__private::Method::#method))
            }
        });
    }
    arms
}

pub(crate) fn emit(p: &Problem, plan: &Plan) -> TokenStream {
    let (nx, nu, nw, nc, ni) = (plan.nx, plan.nu, plan.nw, plan.nc, plan.ni);
    let (ntime, ncache) = (plan.ntime, plan.ncache);
    let (ntc, nti) = (plan.ntc, plan.nti);
    let of = |t: Trait| {
        plan.methods
            .iter()
            .filter(move |m| m.of == t)
            .map(|m| method(p, plan, m))
            .collect::<Vec<_>>()
    };
    let (ocp_methods, qm_methods) = (of(Trait::Ocp), of(Trait::QuadraticModel));
    let count_names = plan.methods.iter().map(|m| m.name);
    let count_values = plan.methods.iter().map(|m| m.schedule.ops);
    let arms = declarations(p, plan, &plan.bounds);
    // Each method's stage inequalities by index, in order (the stage loop's constant indices).
    let indices = |of: fn(MethodKind) -> bool| {
        let at = plan.bounds.iter().enumerate();
        let at = at.filter(move |(_, b)| of(b.method));
        at.map(|(i, _)| Literal::usize_unsuffixed(i))
            .collect::<Vec<_>>()
    };
    let dummies = indices(|k| k == MethodKind::Dummy);
    let semismooth = indices(|k| k == MethodKind::SemiSmooth);
    let costs = indices(|k| !matches!(k, MethodKind::Dummy | MethodKind::SemiSmooth));
    let terminal_arms = declarations(p, plan, &plan.terminal_bounds);
    // Each input's box: the intersection of its inequalities' bounds, each in its own block
    // (their schedules' temporaries would collide).
    let mut boxes = TokenStream::new();
    for (k, list) in plan
        .input_boxes
        .iter()
        .enumerate()
        .filter(|(_, l)| !l.is_empty())
    {
        let mut body = TokenStream::new();
        let mut names = Vec::new();
        for (n, &i) in list.iter().enumerate() {
            let q = &plan.bounds[i];
            let b = render(&plan.g, q.schedule.clone(), &leaf(p), Vec::new());
            let lets = &b.lets;
            let lower = q
                .lower
                .map_or(quote!(::core::f64::NEG_INFINITY), |e| b.get(e));
            let upper = q.upper.map_or(quote!(::core::f64::INFINITY), |e| b.get(e));
            let name = Ident::new(&format!("b{n}"), Span::call_site());
            body.extend(quote!(let #name: (f64, f64) = { #lets (#lower, #upper) };));
            names.push(name);
        }
        let first = &names[0];
        let rest = &names[1..];
        let k = Literal::usize_unsuffixed(k);
        boxes.extend(quote! {
            #k => {
                #body
                (#first.0 #(.max(#rest.0))*, #first.1 #(.min(#rest.1))*)
            }
        });
    }
    let signals = match &p.signal_fn {
        Some(path) if path.get_ident().is_some() => quote!(Self::#path(self, t, w)),
        Some(path) => quote!(#path(self, t, w)),
        None => quote!(),
    };
    let checks = p.fields.iter().map(|f| {
        let name = &f.ident;
        let lit = name.to_string();
        match f.len {
            None => quote!(if !self.#name.is_finite() { return ::core::option::Option::Some(#lit); }),
            Some(_) => quote!(if self.#name.iter().any(|v| !v.is_finite()) { return ::core::option::Option::Some(#lit); }),
        }
    });
    // The continuous parameters, scalars and array elements in field order.
    let np: usize = p.fields.iter().map(|f| f.len.unwrap_or(1)).sum();
    let mut offset = 0usize;
    let (mut reads, mut writes) = (Vec::new(), Vec::new());
    for f in &p.fields {
        let name = &f.ident;
        let at = Literal::usize_unsuffixed(offset);
        match f.len {
            None => {
                reads.push(quote!(p[#at] = self.#name;));
                writes.push(quote!(self.#name = p[#at];));
                offset += 1;
            }
            Some(n) => {
                let end = Literal::usize_unsuffixed(offset + n);
                reads.push(quote!(p[#at..#end].copy_from_slice(&self.#name);));
                writes.push(quote!(self.#name.copy_from_slice(&p[#at..#end]);));
                offset += n;
            }
        }
    }
    let np = Literal::usize_unsuffixed(np);
    let ident = &p.ident;
    quote! {
        const _: () = {
            #[automatically_derived]
            #[allow(unused_variables, clippy::all, clippy::pedantic)]
            impl ::cgmres::__private::Ocp for #ident {
                const NX: usize = #nx;
                const NU: usize = #nu;
                const NC: usize = #nc;
                const NI: usize = #ni;
                const NW: usize = #nw;
                const NCACHE: usize = #ncache;
                const NTIME: usize = #ntime;
                const STAGE_METHODS: ::core::option::Option<::cgmres::__private::StageMethods> =
                    ::core::option::Option::Some(::cgmres::__private::StageMethods {
                        costs: &[#(#costs),*],
                        dummies: &[#(#dummies),*],
                        semismooth: &[#(#semismooth),*],
                    });
                const NTC: usize = #ntc;
                const NTI: usize = #nti;
                #[inline]
                fn signals(&self, t: f64, w: &mut [f64]) { #signals }
                #[inline]
                fn nonfinite_parameter(&self) -> ::core::option::Option<&'static str> {
                    #(#checks)*
                    ::core::option::Option::None
                }
                const NP: usize = #np;
                #[inline]
                fn parameters(&self, p: &mut [f64]) { #(#reads)* }
                #[inline]
                fn set_parameters(&mut self, p: &[f64]) { #(#writes)* }
                #[inline]
                fn operation_counts() -> &'static [(&'static str, usize)] {
                    &[#((#count_names, #count_values)),*]
                }
                #[inline]
                fn inequality(&self, i: usize) -> ::core::option::Option<::cgmres::__private::Inequality> {
                    match i { #arms _ => ::core::option::Option::None }
                }
                #[inline]
                fn terminal_inequality(&self, i: usize) -> ::core::option::Option<::cgmres::__private::Inequality> {
                    match i { #terminal_arms _ => ::core::option::Option::None }
                }
                #[inline]
                fn input_bounds(&self, k: usize) -> (f64, f64) {
                    match k { #boxes _ => (::core::f64::NEG_INFINITY, ::core::f64::INFINITY) }
                }
                #(#ocp_methods)*
            }

            #[automatically_derived]
            #[allow(unused_variables, clippy::all, clippy::pedantic)]
            impl ::cgmres::__private::QuadraticModel for #ident {
                #(#qm_methods)*
            }
        };
    }
}
