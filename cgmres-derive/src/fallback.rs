//! The impl emitted beside the errors, so that the user sees only the errors the macro found.

use proc_macro2::TokenStream;
use quote::quote;
use syn::DeriveInput;

pub(crate) fn stub(input: &DeriveInput) -> TokenStream {
    let ident = &input.ident;
    quote! {
        const _: () = {
            #[automatically_derived]
            #[allow(unused_variables)]
            impl ::cgmres::__private::Ocp for #ident {
                const NX: usize = 0;
                const NU: usize = 0;
                fn f(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], dx: &mut [f64]) { unreachable!() }
                fn l_grad(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], out_x: &mut [f64], out_u: &mut [f64]) { unreachable!() }
                fn phi_x(&self, t: f64, x: &[f64], w: &[f64], out: &mut [f64]) { unreachable!() }
                fn f_vjp(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], v: &[f64], out_x: &mut [f64], out_u: &mut [f64]) { unreachable!() }
            }
            #[automatically_derived]
            #[allow(unused_variables)]
            impl ::cgmres::__private::QuadraticModel for #ident {
                fn stage_cost(&self, t: f64, x: &[f64], u: &[f64], w: &[f64]) -> f64 { unreachable!() }
                fn terminal_cost(&self, t: f64, x: &[f64], w: &[f64]) -> f64 { unreachable!() }
                fn f_x(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], out: &mut [f64]) { unreachable!() }
                fn f_u(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], out: &mut [f64]) { unreachable!() }
                fn phi_xx(&self, t: f64, x: &[f64], w: &[f64], out: &mut [f64]) { unreachable!() }
                fn l_hessians(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], lxx: &mut [f64], lxu: &mut [f64], luu: &mut [f64]) { unreachable!() }
            }
        };
    }
}
