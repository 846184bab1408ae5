//! Emits the `Ocp` impl: each trait method as straight-line code over the scheduled DAG.

use proc_macro2::{Ident, Span, TokenStream};
use quote::quote;

use cgmres_symbolic::{factor, gradient, schedule, schedule_given, Graph, Id, Node, Sym};

use crate::lower::Model;
use crate::parse::MethodKind;
use crate::parse::Problem;
use crate::render::{render, Block};

use std::collections::HashMap;

/// The cached pair's bodies and lengths.
struct CachedPair {
    time_values: TokenStream,
    ntime: usize,
    f: TokenStream,
    h_grad: TokenStream,
    ncache: usize,
}

struct Gen<'a> {
    p: &'a Problem,
    g: Graph,
    counts: Vec<(String, usize)>,
    memo: HashMap<Id, Id>,
}

impl Gen<'_> {
    fn leaf(&self) -> impl Fn(Sym) -> TokenStream + '_ {
        move |s| {
            let i = |k: usize| proc_macro2::Literal::usize_unsuffixed(k);
            match s {
                Sym::T => quote!(t),
                Sym::X(k) => {
                    let k = i(k);
                    quote!(x[#k])
                }
                Sym::U(k) => {
                    let k = i(k);
                    quote!(u[#k])
                }
                Sym::W(k) => {
                    let k = i(k);
                    quote!(w[#k])
                }
                Sym::Lam(k) => {
                    let k = i(k);
                    quote!(lambda[#k])
                }
                Sym::Mu(k) => {
                    let k = i(k);
                    quote!(mu[#k])
                }
                Sym::V(k) => {
                    let k = i(k);
                    quote!(v[#k])
                }
                Sym::Nu(k) => {
                    let k = i(k);
                    quote!(nu[#k])
                }
                Sym::Param(f, None) => {
                    let name = &self.p.fields[f].ident;
                    quote!(self.#name)
                }
                Sym::Param(f, Some(k)) => {
                    let name = &self.p.fields[f].ident;
                    let k = i(k);
                    quote!(self.#name[#k])
                }
            }
        }
    }

    fn block(&mut self, name: &str, roots: &[Id]) -> Block {
        let roots: Vec<Id> = roots.iter().map(|&r| self.factored(r)).collect();
        let b = render(&self.g, schedule(&self.g, &roots), &self.leaf(), Vec::new());
        self.counts.push((name.to_string(), b.ops()));
        b
    }

    /// `out[i] += e_i` for the nonzero entries (`add`), or `out[i] = e_i` for all (`!add`).
    /// The factored form of `id` (see [`factor`]).
    fn factored(&mut self, id: Id) -> Id {
        factor(&mut self.g, id, &mut self.memo)
    }

    fn assign(&mut self, b: &Block, out: &Ident, exprs: &[Id], add: bool) -> TokenStream {
        let mut ts = TokenStream::new();
        for (i, &e) in exprs.iter().enumerate() {
            let e = self.factored(e);
            if add && self.g.as_const(e) == Some(0.0) {
                continue;
            }
            let v = b.get(e);
            let i = proc_macro2::Literal::usize_unsuffixed(i);
            ts.extend(if add {
                quote!(#out[#i] += #v;)
            } else {
                quote!(#out[#i] = #v;)
            });
        }
        ts
    }

    /// A method that writes several groups of outputs.
    fn body(&mut self, name: &str, groups: &[(&str, &[Id], bool)]) -> TokenStream {
        let roots: Vec<Id> = groups
            .iter()
            .flat_map(|(_, e, _)| e.iter().copied())
            .collect();
        let b = self.block(name, &roots);
        let lets = &b.lets;
        let mut out = quote!(#lets);
        for (target, exprs, add) in groups {
            out.extend(self.assign(&b, &Ident::new(target, Span::call_site()), exprs, *add));
        }
        out
    }

    /// `time_values`, `f_cached` and `h_grad_cached`. The largest subexpressions of the pair
    /// that depend on the time, signals and parameters only are computed by `time_values`, once
    /// per time grid, and read back from `time`; the special functions and reciprocals that
    /// both f and H's gradient need are computed by `f` and kept in `cache` for the gradient.
    fn cached_pair(&mut self, f: &[Id], hx: &[Id], hu: &[Id]) -> CachedPair {
        let froots: Vec<Id> = f.iter().map(|&r| self.factored(r)).collect();
        let hroots: Vec<Id> = hx.iter().chain(hu).map(|&r| self.factored(r)).collect();
        let all: Vec<Id> = froots.iter().chain(&hroots).copied().collect();
        let timed = self.time_only(&all);
        // Values the pair reads rather than computes: `time[k]`, then `cache[k]`.
        let mut given: HashMap<Id, usize> = HashMap::new();
        let mut names: Vec<TokenStream> = Vec::new();
        for (k, &n) in timed.iter().enumerate() {
            let k = proc_macro2::Literal::usize_unsuffixed(k);
            given.insert(n, names.len());
            names.push(quote!(time[#k]));
        }
        let b = render(&self.g, schedule(&self.g, &timed), &self.leaf(), Vec::new());
        self.counts.push(("time_values".to_string(), b.ops()));
        let lets = &b.lets;
        let mut tv = quote!(#lets);
        for (k, &n) in timed.iter().enumerate() {
            let v = b.get(n);
            let k = proc_macro2::Literal::usize_unsuffixed(k);
            tv.extend(quote!(out[#k] = #v;));
        }
        let stop = |n: Id| given.contains_key(&n);
        let in_f: std::collections::HashSet<Id> =
            self.g.reachable_until(&froots, stop).into_iter().collect();
        let expensive = |n: &Node| {
            matches!(
                n,
                Node::Func(..) | Node::Powf(..) | Node::Atan2(..) | Node::Powi(_, i32::MIN..=-1)
            )
        };
        let shared: Vec<Id> = self
            .g
            .reachable_until(&hroots, stop)
            .into_iter()
            .filter(|n| in_f.contains(n) && !stop(*n) && expensive(self.g.node(*n)))
            .collect();
        // f, with every kept node computed and stored.
        let roots: Vec<Id> = froots.iter().chain(&shared).copied().collect();
        let b = render(
            &self.g,
            schedule_given(&self.g, &roots, &given),
            &self.leaf(),
            names.clone(),
        );
        self.counts.push(("f_cached".to_string(), b.ops()));
        let lets = &b.lets;
        let mut fc = quote!(#lets);
        fc.extend(self.assign(&b, &Ident::new("dx", Span::call_site()), f, false));
        for (k, &n) in shared.iter().enumerate() {
            let v = b.get(n);
            let k = proc_macro2::Literal::usize_unsuffixed(k);
            fc.extend(quote!(cache[#k] = #v;));
            given.insert(n, names.len());
            names.push(quote!(cache[#k]));
        }
        // H's gradient, reading them back.
        let b = render(
            &self.g,
            schedule_given(&self.g, &hroots, &given),
            &self.leaf(),
            names,
        );
        self.counts.push(("h_grad_cached".to_string(), b.ops()));
        let lets = &b.lets;
        let mut hc = quote!(#lets);
        hc.extend(self.assign(&b, &Ident::new("out_x", Span::call_site()), hx, true));
        hc.extend(self.assign(&b, &Ident::new("out_u", Span::call_site()), hu, true));
        CachedPair {
            time_values: tv,
            ntime: timed.len(),
            f: fc,
            h_grad: hc,
            ncache: shared.len(),
        }
    }

    /// The largest subexpressions under `roots` that depend on the time or the signals and
    /// otherwise on parameters only (no state, input, multiplier or seed), in topological order.
    /// (Parameter-only ones stay in place: the same at every stage, a load would cost as much.)
    fn time_only(&self, roots: &[Id]) -> Vec<Id> {
        let order = self.g.reachable(roots);
        // Per node: free of the stage's variables, and depending on the time or a signal.
        let mut kind: HashMap<Id, (bool, bool)> = HashMap::new();
        for &n in &order {
            let k = match self.g.node(n) {
                Node::Sym(s) => match s {
                    Sym::T | Sym::W(_) => (true, true),
                    Sym::Param(..) => (true, false),
                    _ => (false, false),
                },
                Node::Const(_) => (true, false),
                _ => self
                    .g
                    .children(n)
                    .iter()
                    .fold((true, false), |(f, t), c| (f && kind[c].0, t || kind[c].1)),
            };
            kind.insert(n, k);
        }
        let leaf = |n: Id| matches!(self.g.node(n), Node::Sym(_) | Node::Const(_));
        let wanted = |n: &Id| kind[n] == (true, true) && !leaf(*n);
        let mut top: std::collections::HashSet<Id> = roots.iter().copied().filter(wanted).collect();
        for &n in order.iter().filter(|n| !kind[n].0) {
            top.extend(self.g.children(n).into_iter().filter(wanted));
        }
        let mut top: Vec<Id> = top.into_iter().collect();
        top.sort_unstable();
        top
    }

    fn scalar(&mut self, name: &str, e: Id) -> TokenStream {
        let b = self.block(name, &[e]);
        let lets = &b.lets;
        let v = b.get(self.factored(e));
        quote!(#lets #v)
    }
}

/// Reslices a method's slice arguments to their exact lengths: one bounds check per slice up
/// front, after which every constant index into them is known to be in range.
fn sized(slices: &[(&str, usize, bool)]) -> TokenStream {
    let mut ts = TokenStream::new();
    for &(name, len, mutable) in slices {
        let name = Ident::new(name, Span::call_site());
        let len = proc_macro2::Literal::usize_unsuffixed(len);
        ts.extend(if mutable {
            quote!(let #name = &mut #name[..#len];)
        } else {
            quote!(let #name = &#name[..#len];)
        });
    }
    ts
}

fn syms(n: usize, f: impl Fn(usize) -> Sym) -> Vec<Sym> {
    (0..n).map(f).collect()
}

/// Σ weights_i · exprs_i as one DAG node.
fn dot(g: &mut Graph, weights: &[Sym], exprs: &[Id]) -> Id {
    let terms: Vec<Id> = weights
        .iter()
        .zip(exprs)
        .map(|(w, e)| {
            let w = g.sym(*w);
            g.mul(&[w, *e])
        })
        .collect();
    g.add(&terms)
}

/// Splits a gradient over [x; u] into its parts.
fn split(v: Vec<Id>, nx: usize) -> (Vec<Id>, Vec<Id>) {
    let u = v[nx..].to_vec();
    let mut x = v;
    x.truncate(nx);
    (x, u)
}

pub(crate) fn emit(p: &Problem, mut model: Model) -> TokenStream {
    let (nx, nu, nw) = (model.nx, model.nu, model.nw);
    let mut gen = Gen {
        p,
        g: std::mem::take(&mut model.g),
        counts: Vec::new(),
        memo: HashMap::new(),
    };
    let m = &model;
    let nc = m.c.len();
    let ni = m.ineq.len();
    let xu: Vec<Sym> = syms(nx, Sym::X)
        .into_iter()
        .chain(syms(nu, Sym::U))
        .collect();
    let xs = syms(nx, Sym::X);
    let g = &mut gen.g;

    let (lx, lu) = split(gradient(g, m.l, &xu), nx);
    let phix = gradient(g, m.phi, &xs);
    let vf = dot(g, &syms(nx, Sym::V), &m.f);
    let (fxt, fut) = split(gradient(g, vf, &xu), nx);
    let muc = dot(g, &syms(nc, Sym::Mu), &m.c);
    let (cxt, cut) = split(gradient(g, muc, &xu), nx);
    let zs: Vec<Id> = m.ineq.iter().map(|i| i.z).collect();
    let nuz = dot(g, &syms(ni, Sym::Nu), &zs);
    let (zxt, zut) = split(gradient(g, nuz, &xu), nx);
    let lamf = dot(g, &syms(nx, Sym::Lam), &m.f);
    let h = g.add(&[m.l, lamf, muc]);
    let (hx, hu) = split(gradient(g, h, &xu), nx);
    let mut fx = Vec::new();
    let mut fu = Vec::new();
    for &fi in &m.f {
        let (a, b) = split(gradient(g, fi, &xu), nx);
        fx.extend(a);
        fu.extend(b);
    }
    let mut phixx = Vec::new();
    for &gk in &phix {
        phixx.extend(gradient(g, gk, &xs));
    }
    let (mut lxx, mut lxu, mut luu) = (Vec::new(), Vec::new(), Vec::new());
    for (k, &gk) in lx.iter().chain(&lu).enumerate() {
        let (a, b) = split(gradient(g, gk, &xu), nx);
        if k < nx {
            lxx.extend(a);
            lxu.extend(b);
        } else {
            luu.extend(b);
        }
    }

    let f_body = gen.body("f", &[("dx", &m.f, false)]);
    let l_body = gen.scalar("stage_cost", m.l);
    let phi_body = gen.scalar("terminal_cost", m.phi);
    let lgrad_body = gen.body("l_grad", &[("out_x", &lx, true), ("out_u", &lu, true)]);
    let phix_body = gen.body("phi_x", &[("out", &phix, true)]);
    let fvjp_body = gen.body("f_vjp", &[("out_x", &fxt, true), ("out_u", &fut, true)]);
    let c_body = gen.body("constraints", &[("c", &m.c, false)]);
    let cvjp_body = gen.body("c_vjp", &[("out_x", &cxt, true), ("out_u", &cut, true)]);
    let z_body = gen.body("inequalities", &[("z", &zs, false)]);
    let zvjp_body = gen.body(
        "inequalities_vjp",
        &[("out_x", &zxt, true), ("out_u", &zut, true)],
    );
    let hgrad_body = gen.body("h_grad", &[("out_x", &hx, true), ("out_u", &hu, true)]);
    let pair = gen.cached_pair(&m.f, &hx, &hu);
    let (ntime, ncache) = (pair.ntime, pair.ncache);
    let (tv_body, fcached_body, hcached_body) = (&pair.time_values, &pair.f, &pair.h_grad);
    let fx_body = gen.body("f_x", &[("out", &fx, false)]);
    let fu_body = gen.body("f_u", &[("out", &fu, false)]);
    let phixx_body = gen.body("phi_xx", &[("out", &phixx, false)]);
    let hess_body = gen.body(
        "l_hessians",
        &[
            ("lxx", &lxx, false),
            ("lxu", &lxu, false),
            ("luu", &luu, false),
        ],
    );

    // Each method's slices at their exact lengths (inputs, then outputs).
    let (x, u, w) = (("x", nx, false), ("u", nu, false), ("w", nw, false));
    let (lam, v, mu) = (("lambda", nx, false), ("v", nx, false), ("mu", nc, false));
    let out = |name, len| (name, len, true);
    let s_f = sized(&[x, u, w, out("dx", nx)]);
    let s_l = sized(&[x, u, w]);
    let s_phi = sized(&[x, w]);
    let s_lgrad = sized(&[x, u, w, out("out_x", nx), out("out_u", nu)]);
    let s_phix = sized(&[x, w, out("out", nx)]);
    let s_fvjp = sized(&[x, u, w, v, out("out_x", nx), out("out_u", nu)]);
    let s_c = sized(&[x, u, w, out("c", nc)]);
    let s_cvjp = sized(&[x, u, w, mu, out("out_x", nx), out("out_u", nu)]);
    let s_z = sized(&[x, u, w, out("z", ni)]);
    let s_zvjp = sized(&[
        x,
        u,
        w,
        ("nu", ni, false),
        out("out_x", nx),
        out("out_u", nu),
    ]);
    let s_hgrad = sized(&[x, u, w, lam, mu, out("out_x", nx), out("out_u", nu)]);
    let time = ("time", ntime, false);
    let s_tv = sized(&[w, out("out", ntime)]);
    let s_fcached = sized(&[x, u, w, time, out("dx", nx), out("cache", ncache)]);
    let s_hcached = sized(&[
        x,
        u,
        w,
        time,
        lam,
        mu,
        ("cache", ncache, false),
        out("out_x", nx),
        out("out_u", nu),
    ]);
    let s_fx = sized(&[x, u, w, out("out", nx * nx)]);
    let s_fu = sized(&[x, u, w, out("out", nx * nu)]);
    let s_phixx = sized(&[x, w, out("out", nx * nx)]);
    let s_hess = sized(&[
        x,
        u,
        w,
        out("lxx", nx * nx),
        out("lxu", nx * nu),
        out("luu", nu * nu),
    ]);

    let mut arms = TokenStream::new();
    for (i, q) in m.ineq.iter().enumerate() {
        let roots: Vec<Id> = [q.lower, q.upper, Some(q.weight)]
            .into_iter()
            .flatten()
            .collect();
        let b = render(&gen.g, schedule(&gen.g, &roots), &gen.leaf(), Vec::new());
        let lets = &b.lets;
        let lower = q
            .lower
            .map_or(quote!(::core::f64::NEG_INFINITY), |e| b.get(e));
        let upper = q.upper.map_or(quote!(::core::f64::INFINITY), |e| b.get(e));
        let weight = b.get(q.weight);
        let method = match q.method {
            MethodKind::Dummy => quote!(Dummy),
            MethodKind::Barrier => quote!(Barrier),
            MethodKind::SemiSmooth => quote!(SemiSmooth),
        };
        let i = proc_macro2::Literal::usize_unsuffixed(i);
        arms.extend(quote! {
            #i => {
                #lets
                ::core::option::Option::Some(::cgmres::__private::Inequality::new(
                    #lower, #upper, ::cgmres::__private::Method::#method { weight: #weight }))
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
    let count_names = gen.counts.iter().map(|(n, _)| n.clone());
    let count_values = gen.counts.iter().map(|(_, c)| *c);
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
                #[inline]
                fn signals(&self, t: f64, w: &mut [f64]) { #signals }
                #[inline]
                fn nonfinite_parameter(&self) -> ::core::option::Option<&'static str> {
                    #(#checks)*
                    ::core::option::Option::None
                }
                #[inline]
                fn operation_counts() -> &'static [(&'static str, usize)] {
                    &[#((#count_names, #count_values)),*]
                }
                #[inline]
                fn f(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], dx: &mut [f64]) { #s_f #f_body }
                #[inline]
                fn l_grad(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], out_x: &mut [f64], out_u: &mut [f64]) { #s_lgrad #lgrad_body }
                #[inline]
                fn phi_x(&self, t: f64, x: &[f64], w: &[f64], out: &mut [f64]) { #s_phix #phix_body }
                #[inline]
                fn f_vjp(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], v: &[f64], out_x: &mut [f64], out_u: &mut [f64]) { #s_fvjp #fvjp_body }
                #[inline]
                fn constraints(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], c: &mut [f64]) { #s_c #c_body }
                #[inline]
                fn c_vjp(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], mu: &[f64], out_x: &mut [f64], out_u: &mut [f64]) { #s_cvjp #cvjp_body }
                #[inline]
                fn inequality(&self, i: usize) -> ::core::option::Option<::cgmres::__private::Inequality> {
                    match i { #arms _ => ::core::option::Option::None }
                }
                #[inline]
                fn inequalities(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], z: &mut [f64]) { #s_z #z_body }
                #[inline]
                fn inequalities_vjp(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], nu: &[f64], out_x: &mut [f64], out_u: &mut [f64]) { #s_zvjp #zvjp_body }
                #[inline]
                fn h_grad(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], lambda: &[f64], mu: &[f64], out_x: &mut [f64], out_u: &mut [f64]) { #s_hgrad #hgrad_body }
                #[inline]
                fn time_values(&self, t: f64, w: &[f64], out: &mut [f64]) { #s_tv #tv_body }
                #[inline(always)]
                fn f_cached(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], time: &[f64], dx: &mut [f64], cache: &mut [f64]) { #s_fcached #fcached_body }
                #[inline(always)]
                fn h_grad_cached(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], time: &[f64], lambda: &[f64], mu: &[f64], cache: &[f64], out_x: &mut [f64], out_u: &mut [f64]) { #s_hcached #hcached_body }
            }

            #[automatically_derived]
            #[allow(unused_variables, clippy::all, clippy::pedantic)]
            impl ::cgmres::__private::QuadraticModel for #ident {
                #[inline]
                fn stage_cost(&self, t: f64, x: &[f64], u: &[f64], w: &[f64]) -> f64 { #s_l #l_body }
                #[inline]
                fn terminal_cost(&self, t: f64, x: &[f64], w: &[f64]) -> f64 { #s_phi #phi_body }
                #[inline]
                fn f_x(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], out: &mut [f64]) { #s_fx #fx_body }
                #[inline]
                fn f_u(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], out: &mut [f64]) { #s_fu #fu_body }
                #[inline]
                fn phi_xx(&self, t: f64, x: &[f64], w: &[f64], out: &mut [f64]) { #s_phixx #phixx_body }
                #[inline]
                fn l_hessians(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], lxx: &mut [f64], lxu: &mut [f64], luu: &mut [f64]) { #s_hess #hess_body }
            }
        };
    }
}
