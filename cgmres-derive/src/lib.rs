//! `#[derive(Ocp)]`: turns a problem written as plain math into an implementation of
//! `cgmres::Ocp` with symbolic derivatives, simplified and with common subexpressions shared,
//! emitted as straight-line Rust with no heap allocation.
//!
//! See the `cgmres` crate's documentation for the attribute syntax.
//!
//! Stages: [`parse`] the attributes into an AST that keeps spans, [`check`] it (every error is
//! collected), [`lower`] it into the hash-consed expression DAG of [`ir`] (which simplifies as it
//! builds), differentiate in reverse mode ([`diff`]), schedule the shared subexpressions
//! ([`cse`]) and emit the code ([`codegen`]). On any error the macro emits the errors and a stub
//! impl ([`fallback`]) so that no cascade of follow-up errors hides them.

mod check;
mod codegen;
mod cse;
mod ctxt;
mod diff;
mod fallback;
mod ir;
mod lower;
mod parse;
mod symbol;

use proc_macro::TokenStream;
use syn::{parse_macro_input, DeriveInput};

/// Derives `cgmres::Ocp` from `#[ocp(...)]` attributes; see the `cgmres` crate docs.
#[proc_macro_derive(Ocp, attributes(ocp))]
pub fn derive_ocp(input: TokenStream) -> TokenStream {
    let input = parse_macro_input!(input as DeriveInput);
    expand(&input).into()
}

fn expand(input: &DeriveInput) -> proc_macro2::TokenStream {
    let cx = ctxt::Ctxt::new();
    let problem = parse::Problem::from_input(&cx, input);
    if let Some(problem) = &problem {
        check::check(&cx, problem);
    }
    let lowered = problem.as_ref().and_then(|p| lower::lower(&cx, p));
    match (cx.check(), problem, lowered) {
        (Ok(()), Some(problem), Some(model)) => codegen::emit(&problem, model),
        (result, _, _) => {
            let errors = result.err().map(|e| e.to_compile_error());
            let stub = fallback::stub(input);
            quote::quote! { #errors #stub }
        }
    }
}
