//! `#[derive(Ocp)]`: turns a problem written as plain math into an implementation of
//! `cgmres::Ocp` with symbolic derivatives, simplified and with common subexpressions shared,
//! emitted as straight-line Rust with no heap allocation.
//!
//! See the `cgmres` crate's documentation for the attribute syntax.
//!
//! The language itself is the library `cgmres-model`: it parses the attributes into an AST
//! that keeps spans, checks it (every error is collected), lowers it into the hash-consed
//! expression DAG of the symbolic engine (`cgmres-symbolic`, which simplifies as it builds) and
//! analyses it: every decision (reverse-mode derivatives, factoring, time values, the cached
//! pair, the schedule of each method) as one table of methods. This crate is the back end that
//! prints the table row by row as Rust (`codegen`; `render` prints a schedule). On any error
//! the macro emits the errors and a stub impl (`fallback`) so that no cascade of follow-up
//! errors hides them.

mod codegen;
mod fallback;
mod render;

use proc_macro::TokenStream;
use syn::{parse_macro_input, DeriveInput};

/// Derives `cgmres::Ocp` from `#[ocp(...)]` attributes; see the `cgmres` crate docs.
#[proc_macro_derive(Ocp, attributes(ocp))]
pub fn derive_ocp(input: TokenStream) -> TokenStream {
    let input = parse_macro_input!(input as DeriveInput);
    expand(&input).into()
}

fn expand(input: &DeriveInput) -> proc_macro2::TokenStream {
    match cgmres_model::from_input(input) {
        Ok((problem, plan)) => codegen::emit(&problem, &plan),
        Err(e) => {
            let errors = e.to_compile_error();
            let stub = fallback::stub(input);
            quote::quote! { #errors #stub }
        }
    }
}

#[cfg(test)]
mod tests {
    /// The cart-pole's generated code, for reading (`cargo test -p cgmres-derive -- --nocapture`).
    #[test]
    fn cartpole_expansion_is_straight_line() {
        let input: syn::DeriveInput = syn::parse_str(
            r#"
            #[ocp(states(y, th, dy, dth), inputs(force))]
            #[ocp(
                let s = th.sin(),
                let c = th.cos(),
                let d = m_c + m_p * s * s,
                dynamics(
                    y = dy,
                    th = dth,
                    dy = (force + m_p * s * (l * dth.powi(2) + g * c)) / d,
                    dth = (-force * c - m_p * l * dth.powi(2) * c * s - (m_c + m_p) * g * s) / (l * d),
                ),
                stage_cost = 0.5 * (q[0] * y.powi(2) + q[1] * (th - 3.0).powi(2)) + 0.5 * r * force.powi(2),
            )]
            struct CartPole { m_c: f64, m_p: f64, l: f64, g: f64, q: [f64; 4], r: f64 }
            "#,
        )
        .unwrap();
        let out = super::expand(&input).to_string();
        assert!(!out.contains("compile_error"), "{out}");
        assert!(
            !out.contains("Vec") && !out.contains("vec !"),
            "no heap allocation"
        );
        if let Some(h) = out.find("fn h_grad") {
            println!("{}", &out[h..h + out[h..].find("fn f_x").unwrap_or(2000)]);
        }
    }
}
